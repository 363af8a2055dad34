//! The fused lockstep move of one packet: act, sense, reward, TD update and
//! predictor step, in the order of the per-replication systems, every lane
//! executing exactly their IEEE operations (SPEC §2, §4, §7). Lanes that are
//! not active compute garbage that is never stored; their streams do not move.

use super::packet::{Kind, Packet, bit};
use crate::components::{Model, NXI};
use crate::model::kinematics::DEG;
use crate::model::random::{uniform, uniform_in};
use crate::model::rbf::NF;
use crate::simd::{F8, L, Lane, exp, sincos};

/// `lanes::dot` in every lane: 8 partial sums (element i into sum i mod 8),
/// combined pairwise, the tail added last.
#[inline(always)]
fn dot<V: Lane>(a: &[F8], b: &[F8]) -> V {
    let n = a.len().min(b.len());
    let body = n / 8 * 8;
    let mut acc = [V::splat(0.0); 8];
    for c in (0..body).step_by(8) {
        for k in 0..8 {
            acc[k] = acc[k] + V::load(&a[c + k]) * V::load(&b[c + k]);
        }
    }
    let mut tail = V::splat(0.0);
    for i in body..n {
        tail = tail + V::load(&a[i]) * V::load(&b[i]);
    }
    (((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]))) + tail
}

/// `lanes::axpy` in every lane: y += c · x.
#[inline(always)]
fn axpy<V: Lane>(y: &mut [F8], c: V, x: &[F8]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        (V::load(yi) + c * V::load(xi)).store(yi);
    }
}

/// y += c · x in the lanes of `m` only (the others keep their bits).
#[inline(always)]
fn axpy_masked<V: Lane>(y: &mut [F8], c: V, x: &[F8], m: V::Mask) {
    for (yi, xi) in y.iter_mut().zip(x) {
        let old = V::load(yi);
        V::select(m, old + c * V::load(xi), old).store(yi);
    }
}

/// The logistic 1 / (1 + e⁻ˣ).
#[inline(always)]
fn logistic<V: Lane>(x: V) -> V {
    V::splat(1.0) / (V::splat(1.0) + exp(-x))
}

/// The actor's noise-free outputs from features `phi`.
#[inline(always)]
fn output<V: Lane>(p: &Packet, phi: &[F8]) -> [V; 2] {
    [
        logistic(V::load(&p.bias[0]) + dot::<V>(&p.actor[0], phi)),
        logistic(V::load(&p.bias[1]) + dot::<V>(&p.actor[1], phi)),
    ]
}

/// One uniform draw per active lane from `draw` (0 in the others).
#[inline(always)]
fn draws(p: &mut Packet, mut draw: impl FnMut(&mut rand_xoshiro::Xoshiro256PlusPlus) -> f64) -> F8 {
    let mut f = F8::default();
    for i in 0..L {
        if bit(p.active, i) {
            f.0[i] = draw(&mut p.rng[i]);
        }
    }
    f
}

/// [φ; ψ(Δ)] of features `phi` and move `step` into `xi`.
#[inline(always)]
fn state_action<V: Lane>(m: &Model, phi: &[F8], step: [V; 2], xi: &mut [F8; NXI]) {
    xi[..NF].copy_from_slice(phi);
    m.move_rbf.features_lanes(step[0], step[1], &mut xi[NF..]);
}

/// One move of every active lane of `p`.
#[inline(always)]
pub(super) fn advance<V: Lane>(p: &mut Packet, m: &Model) {
    let (cur, nxt) = (p.cur, 1 - p.cur);
    let active = p.active;

    // act: actor, noise (q₁ then q₂ per lane), clamp, move, joint clamp.
    let out = output::<V>(p, &p.phi[cur]);
    let q0 = draws(p, |r| uniform_in(r, -m.noise, m.noise));
    let q1 = draws(p, |r| uniform_in(r, -m.noise, m.noise));
    let (zero, one) = (V::splat(0.0), V::splat(1.0));
    let noisy = [(out[0] + V::load(&q0)).clamp(zero, one), (out[1] + V::load(&q1)).clamp(zero, one)];
    let step = [
        (noisy[0] - V::splat(0.5)) * V::splat(m.move_range),
        (noisy[1] - V::splat(0.5)) * V::splat(m.move_range),
    ];
    let (lo, hi) = (V::splat(m.geometry.joint_min), V::splat(m.geometry.joint_max));
    let a0 = (V::load(&p.angles[0]) + step[0]).clamp(lo, hi);
    let a1 = (V::load(&p.angles[1]) + step[1]).clamp(lo, hi);
    for j in 0..2 {
        out[j].store(&mut p.out[j]);
        noisy[j].store(&mut p.noisy[j]);
        step[j].store(&mut p.step[j]);
    }
    a0.store(&mut p.angles[0]);
    a1.store(&mut p.angles[1]);

    // sense: forward kinematics and φ(s′).
    let (sa, ca) = sincos(a0 * V::splat(DEG));
    let (upper, fore) = (V::splat(m.geometry.upper), V::splat(m.geometry.fore));
    let elbow = [upper * ca, upper * sa];
    let (sg, cg) = sincos((a0 + a1 - V::splat(180.0)) * V::splat(DEG));
    let hand = [elbow[0] + fore * cg, elbow[1] + fore * sg];
    for j in 0..2 {
        elbow[j].store(&mut p.elbow[j]);
        hand[j].store(&mut p.hand[j]);
    }
    m.state_rbf.features_lanes(a0, a1, &mut p.phi[nxt]);

    // reward: the touch test, the ρ draw of a contact, the trial's end.
    let dx = hand[0] - V::load(&p.centre[0]);
    let dy = hand[1] - V::load(&p.centre[1]);
    let r = V::load(&p.radius);
    let contact = V::bits((dx * dx + dy * dy).le(r * r)) & active;
    let mut touched = contact;
    if m.touch_probability < 1.0 {
        for i in 0..L {
            if bit(contact, i) && uniform(&mut p.rng[i]) >= m.touch_probability {
                touched &= !(1 << i);
            }
        }
    }
    let mut ended = contact;
    for i in 0..L {
        if p.moves[i] + 1 >= m.max_moves {
            ended |= 1 << i;
        }
    }
    ended &= active;
    p.contact = contact;
    p.touched = touched;
    p.ended = ended;

    // TD update of the selected expert; V(s′) with the weights before it.
    let terminal = if m.timeout_terminal { contact | ended } else { contact };
    let next_value = V::select(V::mask(terminal), zero, dot::<V>(&p.critic, &p.phi[nxt]));
    let reward = V::select(V::mask(touched), one, zero);
    let delta = reward + V::splat(m.rates.gamma) * next_value - V::load(&p.value);
    let phi = &p.phi[cur];
    axpy(&mut p.critic, V::splat(m.rates.critic) * delta, phi);
    for j in 0..2 {
        let o = out[j];
        let c = V::splat(m.rates.actor) * delta * (noisy[j] - o) * o * (one - o);
        axpy(&mut p.actor[j], c, phi);
        (V::load(&p.bias[j]) + c).store(&mut p.bias[j]);
    }
    next_value.store(&mut p.value);

    // The condition's predictor.
    let outcome = reward;
    match p.kind {
        Kind::None => {}
        Kind::Sp => {
            let y = dot::<V>(&p.w[..NF], phi);
            axpy(&mut p.w[..NF], V::load(&p.lr) * (outcome - y), phi);
            y.store(&mut p.prediction);
        }
        Kind::SpTd => {
            let fresh = dot::<V>(&p.w[..NF], phi);
            let first = (0..L).fold(0u8, |b, i| b | (u8::from(p.moves[i] == 0) << i));
            let y = V::select(V::mask(first), fresh, V::load(&p.y));
            let y_next = dot::<V>(&p.w[..NF], &p.phi[nxt]);
            let c = V::mask(contact);
            let target = V::select(c, outcome, V::splat(m.predictor_gamma) * y_next);
            V::select(c, V::load(&p.y), y_next).store(&mut p.y);
            axpy(&mut p.w[..NF], V::load(&p.lr) * (target - y), phi);
            y.store(&mut p.prediction);
        }
        Kind::Sap => {
            let mut xi = [F8::default(); NXI];
            state_action(m, phi, step, &mut xi);
            let y = dot::<V>(&p.w, &xi);
            axpy(&mut p.w, V::load(&p.lr) * (outcome - y), &xi);
            y.store(&mut p.prediction);
        }
        Kind::SapTd => sap_td(p, m, step, outcome, contact, ended),
    }

    // trial_end's per-move part: counters, φ(s) ← φ(s′).
    for i in 0..L {
        if bit(active, i) {
            p.moves[i] += 1;
            p.moves_done[i] += 1;
        }
    }
    p.cur = nxt;
}

/// `sap-td`'s step: predict this move, complete the pending update of the
/// previous one, then learn this move at a contact or the time-out, else
/// leave it pending.
#[inline(always)]
fn sap_td<V: Lane>(p: &mut Packet, m: &Model, step: [V; 2], outcome: V, contact: u8, ended: u8) {
    let (cur, nxt) = (p.cur, 1 - p.cur);
    let lr = V::load(&p.lr);
    let gamma = V::splat(m.predictor_gamma);
    let mut xi = [F8::default(); NXI];
    state_action(m, &p.phi[cur], step, &mut xi);
    let y = dot::<V>(&p.w, &xi);
    if p.has_pending & p.active != 0 {
        let c = lr * (gamma * y - V::load(&p.pending_y));
        axpy_masked(&mut p.w, c, &p.pending, V::mask(p.has_pending));
    }
    let timed_out = ended & !contact;
    let mut c = lr * (outcome - y);
    if timed_out != 0 {
        // Δ′: the expert's noise-free move from s′ (weights after this move's update).
        let out = output::<V>(p, &p.phi[nxt]);
        let next_step = [
            (out[0] - V::splat(0.5)) * V::splat(m.move_range),
            (out[1] - V::splat(0.5)) * V::splat(m.move_range),
        ];
        let mut xi_next = [F8::default(); NXI];
        state_action(m, &p.phi[nxt], next_step, &mut xi_next);
        let y_next = dot::<V>(&p.w, &xi_next);
        c = V::select(V::mask(timed_out), lr * (gamma * y_next - y), c);
    }
    let learn = contact | ended;
    if learn != 0 {
        axpy_masked(&mut p.w, c, &xi, V::mask(learn));
    }
    let wait = p.active & !learn;
    let keep = V::mask(wait);
    for (pi, xi) in p.pending.iter_mut().zip(&xi) {
        V::select(keep, V::load(xi), V::load(pi)).store(pi);
    }
    V::select(keep, y, V::load(&p.pending_y)).store(&mut p.pending_y);
    p.has_pending = (p.has_pending & !p.active) | wait;
    y.store(&mut p.prediction);
}

crate::simd::lanes_entry! {
    /// One move of every active lane of `p` on the instruction set `isa`.
    pub(super) fn advance_on(p: &mut Packet, m: &Model) = advance;
}
