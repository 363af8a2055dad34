//! The fused lockstep move of one packet: act, sense, reward, TD update and
//! predictor step, in the order of the per-replication systems, every lane
//! executing exactly their IEEE operations (docs/model.md §2, §4, §7). Lanes that are
//! not active compute garbage that is never stored; their streams do not move.

use super::grid::{Grid, dot, dot_xi, learn, walks};
use super::packet::{MovePredictor, Packet, bit};
use crate::components::Model;
use crate::model::kinematics::DEG;
use crate::model::random::{uniform, uniform_in};
use crate::model::rbf::{GRID, NF, Rbf2};
use crate::params::{PredictorSignal, StartPosture};
use crate::simd::{F8, Isa, L, Lane, exp, sincos};

/// `lanes::axpy` in every lane, y += c · g, in the lanes of `m` only (the
/// others keep their bits; `None`: every lane). The others add −0.0, which
/// leaves every value's bits as they are (x + −0.0 = x, −0.0 included), so
/// every lane is stored in full: no masked store (AVX2's `vmaskmovpd` is
/// microcoded on AMD Zen 2/3). Returns the sum of the values stored, in any
/// order: finite only if every one is (see [`Packet::expert_sum`]; the adds
/// are idle pipes in a loop bound by its stores, and dead code where unused).
#[inline(always)]
fn axpy<V: Lane>(y: &mut [F8], c: V, g: Grid, m: Option<V::Mask>) -> V {
    let none = V::splat(-0.0);
    let mut sum = V::splat(0.0);
    for i in 0..GRID {
        let x = V::load(&g.x[i]);
        for j in 0..GRID {
            let yi = &mut y[i * GRID + j];
            let step = c * (x * V::load(&g.y[j]));
            let step = match m {
                Some(m) => V::select(m, step, none),
                None => step,
            };
            let v = V::load(yi) + step;
            v.store(yi);
            sum = sum + v;
        }
    }
    sum
}

/// y += c · x in the lanes of `m` only, x stored; the others add −0.0.
/// Returns the sum of the values stored (see [`axpy`]).
#[inline(always)]
fn axpy_masked<V: Lane>(y: &mut [F8], c: V, x: &[F8], m: V::Mask) -> V {
    let none = V::splat(-0.0);
    let mut sum = V::splat(0.0);
    for (yi, xi) in y.iter_mut().zip(x) {
        let v = V::load(yi) + V::select(m, c * V::load(xi), none);
        v.store(yi);
        sum = sum + v;
    }
    sum
}

/// The factors of an RBF grid's features at (x, y), into `gx` and `gy`.
#[inline(always)]
pub(super) fn factors<V: Lane>(rbf: &Rbf2, x: V, y: V, gx: &mut [F8; GRID], gy: &mut [F8; GRID]) {
    rbf.first.eval_lanes_into(x, gx);
    rbf.second.eval_lanes_into(y, gy);
}

/// The logistic 1 / (1 + e⁻ˣ).
#[inline(always)]
pub(super) fn logistic<V: Lane>(x: V) -> V {
    V::splat(1.0) / (V::splat(1.0) + exp(-x))
}

/// The actor's noise-free outputs from features `phi`.
#[inline(always)]
fn output<V: Lane>(p: &Packet, phi: Grid) -> [V; 2] {
    output_of(p, [dot::<V>(&p.actor[0], phi), dot::<V>(&p.actor[1], phi)])
}

/// The actor's noise-free outputs from the dots of its weights with φ.
#[inline(always)]
fn output_of<V: Lane>(p: &Packet, dots: [V; 2]) -> [V; 2] {
    [logistic(V::load(&p.bias[0]) + dots[0]), logistic(V::load(&p.bias[1]) + dots[1])]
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

/// The factors of ψ(Δ), the move's features.
#[inline(always)]
fn move_factors<V: Lane>(m: &Model, step: [V; 2]) -> ([F8; GRID], [F8; GRID]) {
    let (mut hx, mut hy) = ([F8::default(); GRID], [F8::default(); GRID]);
    factors(&m.move_rbf, step[0], step[1], &mut hx, &mut hy);
    (hx, hy)
}

/// One move of every active lane of `p`.
#[inline(always)]
pub(super) fn advance<V: Lane>(p: &mut Packet, m: &Model) {
    let (cur, nxt) = (p.cur, 1 - p.cur);
    let active = p.active;

    // act: actor (its dots made by the last move's learning walk when every
    // active lane has them), noise (q₁ then q₂ per lane), clamp, move, joint clamp.
    let fresh = active & !p.ready != 0;
    let out = if fresh {
        output::<V>(p, Grid { x: &p.gx[cur], y: &p.gy[cur] })
    } else {
        output_of(p, [V::load(&p.dots[0]), V::load(&p.dots[1])])
    };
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
        step[j].store(&mut p.delta[j]);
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
    factors(&m.state_rbf, a0, a1, &mut p.gx[nxt], &mut p.gy[nxt]);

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
    let next_value =
        V::select(V::mask(terminal), zero, dot::<V>(&p.critic, Grid { x: &p.gx[nxt], y: &p.gy[nxt] }));
    let reward = V::select(V::mask(touched), one, zero);
    let delta = reward + V::splat(m.rates.gamma) * next_value - V::load(&p.value);
    let (mut ca, mut bias) = ([zero; 2], [zero; 2]);
    for j in 0..2 {
        let o = out[j];
        ca[j] = V::splat(m.rates.actor) * delta * (noisy[j] - o) * o * (one - o);
        bias[j] = V::load(&p.bias[j]) + ca[j];
        bias[j].store(&mut p.bias[j]);
    }
    let cv = V::splat(m.rates.critic) * delta;
    next_value.store(&mut p.value);
    let outcome = reward;
    let first = first_moves(&p.moves);

    // The learning walk's h: the features of each lane's next φ(s), φ(s′),
    // or for a lane whose trial ended with a fixed start to come (`starts`),
    // φ(s₀). When the walk makes every dot ([`walks`]) it makes the next
    // move's dots and, for those lanes, the next trial's dots and V(s₀) of a
    // resident expert. Else the walk is the update alone, the dots are made
    // at the move (`fresh`) and V(s₀) at the start (`Packet::value_of`): on
    // AVX2 a dot of 8 lanes costs about as much as 3 one-lane dots, and its
    // lanes are about 3 of 8 in `sp`, fewer elsewhere.
    let walk = walks::<V>();
    let starts = if walk && m.start == StartPosture::Fixed { ended } else { 0 };
    if starts != 0 {
        let s = V::mask(starts);
        for k in 0..2 {
            let g = if k == 0 { &p.gx[nxt] } else { &p.gy[nxt] };
            for (i, n) in p.next[k].iter_mut().enumerate() {
                V::select(s, V::splat(m.start_state.factors[k][i]), V::load(&g[i])).store(n);
            }
        }
    }
    let (phi, h) = (
        Grid { x: &p.gx[cur], y: &p.gy[cur] },
        if starts == 0 {
            Grid { x: &p.gx[nxt], y: &p.gy[nxt] }
        } else {
            Grid { x: &p.next[0], y: &p.next[1] }
        },
    );
    let [a0, a1] = &mut p.actor;
    let lr = V::load(&p.lr);
    // The TD update (critic += c_v · φ, actor_j += c_j · φ) in one walk
    // with the next move's actor dots and V(s₀), and, for `sp` (φ(s), the
    // move's target) and `sp-td`, the predictor's update and next y; what
    // the walk returns for each array is a witness of its finiteness
    // ([`Packet::expert_sum`], `grid::learn`).
    // `sp` learns in the walk when it reads φ(s) with the move's target.
    let sp_walks = !m.sp_reached && !m.trial_target;
    let (dots, critic_dot) = match p.kind {
        MovePredictor::Sp if sp_walks => {
            let row = p.w.first_chunk_mut::<NF>().expect("NXI ≥ NF");
            let y = if fresh { dot::<V>(row, phi) } else { V::load(&p.next_y) };
            let d = outcome - y;
            let [d0, d1, dw, dc] =
                learn::<V, 4>(&mut [a0, a1, row, &mut p.critic], [ca[0], ca[1], lr * d, cv], phi, h);
            dw.store(&mut p.next_y);
            dw.store(&mut p.row_sum);
            signal(m, &mut p.error, &mut p.prediction, first, y, Some(d));
            ([d0, d1], dc)
        }
        MovePredictor::SpTd => {
            let row = p.w.first_chunk_mut::<NF>().expect("NXI ≥ NF");
            let y = if first & active == 0 {
                V::load(&p.y)
            } else {
                let at_first =
                    if first & active & !p.ready == 0 { V::load(&p.next_y) } else { dot::<V>(row, phi) };
                V::select(V::mask(first), at_first, V::load(&p.y))
            };
            let y_next = dot::<V>(row, Grid { x: &p.gx[nxt], y: &p.gy[nxt] });
            let c = V::mask(contact);
            let target = V::select(c, outcome, V::splat(m.predictor_gamma) * y_next);
            V::blend_store(!c, y_next, &mut p.y);
            let d = target - y;
            let [d0, d1, dc, dw] =
                learn::<V, 4>(&mut [a0, a1, &mut p.critic, row], [ca[0], ca[1], cv, lr * d], phi, h);
            dw.store(&mut p.next_y);
            dw.store(&mut p.row_sum);
            signal(m, &mut p.error, &mut p.prediction, first, y, Some(d));
            ([d0, d1], dc)
        }
        _ => {
            let [d0, d1, dc] = learn::<V, 3>(&mut [a0, a1, &mut p.critic], [ca[0], ca[1], cv], phi, h);
            ([d0, d1], dc)
        }
    };
    for (d, to) in dots.iter().zip(&mut p.dots) {
        d.store(to);
    }
    critic_dot.store(&mut p.start_value);
    (((dots[0] + dots[1]) + critic_dot) + (bias[0] + bias[1])).store(&mut p.expert_sum);
    p.ready = if walk { active & !ended } else { 0 };
    p.start_ready = starts;

    // The other predictors (and the readings of docs/model.md §4).
    let (phi, phi_next) = (Grid { x: &p.gx[cur], y: &p.gy[cur] }, Grid { x: &p.gx[nxt], y: &p.gy[nxt] });
    match p.kind {
        MovePredictor::None | MovePredictor::SpTd => {}
        MovePredictor::Sp if sp_walks => {}
        MovePredictor::Sp => {
            let x = if m.sp_reached { phi_next } else { phi };
            let y = dot::<V>(&p.w, x);
            let d = if m.trial_target { zero } else { outcome } - y;
            let mut sum = axpy(&mut p.w[..NF], lr * d, x, None);
            if m.trial_target {
                trace_add::<V>(&mut p.trace[..NF], x, first);
                sum = axpy_masked(&mut p.w[..NF], lr, &p.trace[..NF], V::mask(touched));
            }
            sum.store(&mut p.row_sum);
            signal(m, &mut p.error, &mut p.prediction, first, y, Some(d));
        }
        MovePredictor::Sap => {
            let (hx, hy) = move_factors(m, step);
            let psi = Grid { x: &hx, y: &hy };
            let y = dot_xi::<V>(&p.w, phi, psi);
            let d = if m.trial_target { zero } else { outcome } - y;
            let (w_phi, w_psi) = p.w.split_at_mut(NF);
            let mut sum = axpy(w_phi, lr * d, phi, None) + axpy(w_psi, lr * d, psi, None);
            if m.trial_target {
                let (t_phi, t_psi) = p.trace.split_at_mut(NF);
                trace_add::<V>(t_phi, phi, first);
                trace_add::<V>(t_psi, psi, first);
                sum = axpy_masked(&mut p.w, lr, &p.trace, V::mask(touched));
            }
            sum.store(&mut p.row_sum);
            signal(m, &mut p.error, &mut p.prediction, first, y, Some(d));
        }
        MovePredictor::SapTd => sap_td(p, m, step, outcome, contact, ended),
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
    let (hx, hy) = move_factors(m, step);
    let (phi, psi) = (Grid { x: &p.gx[cur], y: &p.gy[cur] }, Grid { x: &hx, y: &hy });
    let y = dot_xi::<V>(&p.w, phi, psi);
    let first = first_moves(&p.moves);
    let mean_error = m.signal == PredictorSignal::MeanError;
    let mut error = V::select(V::mask(first), V::splat(0.0), V::load(&p.error));
    if p.has_pending & p.active != 0 {
        let d = gamma * y - V::load(&p.pending_y);
        axpy_masked(&mut p.w, lr * d, &p.pending, V::mask(p.has_pending));
        error = V::select(V::mask(p.has_pending), error + d.abs(), error);
    }
    let timed_out = ended & !contact;
    let mut d = outcome - y;
    if timed_out != 0 {
        // Δ′: the expert's noise-free move from s′ (weights after this move's update).
        let phi_next = Grid { x: &p.gx[nxt], y: &p.gy[nxt] };
        let out = output::<V>(p, phi_next);
        let next_step = [
            (out[0] - V::splat(0.5)) * V::splat(m.move_range),
            (out[1] - V::splat(0.5)) * V::splat(m.move_range),
        ];
        let (nx, ny) = move_factors(m, next_step);
        let y_next = dot_xi::<V>(&p.w, phi_next, Grid { x: &nx, y: &ny });
        d = V::select(V::mask(timed_out), gamma * y_next - y, d);
    }
    let c = lr * d;
    let learn = contact | ended;
    if learn != 0 {
        // Every ended lane learns here, the row's last write of the move.
        let mask = Some(V::mask(learn));
        let (w_phi, w_psi) = p.w.split_at_mut(NF);
        (axpy(w_phi, c, phi, mask) + axpy(w_psi, c, psi, mask)).store(&mut p.row_sum);
    }
    // The lanes that wait keep ξ for the next move's update.
    let wait = p.active & !learn;
    let keep = V::mask(wait);
    let (pending_phi, pending_psi) = p.pending.split_at_mut(NF);
    for (pending, g) in [(pending_phi, phi), (pending_psi, psi)] {
        for i in 0..GRID {
            let x = V::load(&g.x[i]);
            for j in 0..GRID {
                V::blend_store(keep, x * V::load(&g.y[j]), &mut pending[i * GRID + j]);
            }
        }
    }
    V::blend_store(keep, y, &mut p.pending_y);
    p.has_pending = (p.has_pending & !p.active) | wait;
    p.pending_written |= wait;
    if mean_error {
        V::select(V::mask(learn), error + d.abs(), error).store(&mut p.error);
    }
    signal(m, &mut p.error, &mut p.prediction, first, y, None);
}

/// The lanes at their trial's first move.
#[inline(always)]
fn first_moves(moves: &[u32; L]) -> u8 {
    (0..L).fold(0u8, |b, i| b | (u8::from(moves[i] == 0) << i))
}

/// `predictor.target = "trial"`: trace = g on a lane's first move (`first`),
/// else trace + g, over one grid's features.
#[inline(always)]
fn trace_add<V: Lane>(trace: &mut [F8], g: Grid, first: u8) {
    let first = V::mask(first);
    for i in 0..GRID {
        let x = V::load(&g.x[i]);
        for j in 0..GRID {
            let t = &mut trace[i * GRID + j];
            let f = x * V::load(&g.y[j]);
            V::select(first, f, V::load(t) + f).store(t);
        }
    }
}

/// The per-move part of `predictor.signal` (docs/model.md §4): with
/// `mean-error` the trial's error sum gains |d|, d = target − y (`None`:
/// already added); the trial's p is y, or with `first` only on the first move.
#[inline(always)]
fn signal<V: Lane>(m: &Model, error: &mut F8, prediction: &mut F8, first: u8, y: V, d: Option<V>) {
    if let (PredictorSignal::MeanError, Some(d)) = (m.signal, d) {
        let base = V::select(V::mask(first), V::splat(0.0), V::load(error));
        (base + d.abs()).store(error);
    }
    if m.signal == PredictorSignal::First {
        V::blend_store(V::mask(first), y, prediction);
    } else {
        y.store(prediction);
    }
}

crate::simd::lanes_entry! {
    /// One move of every active lane of `p` on the instruction set `isa`.
    pub(super) fn advance_on(p: &mut Packet, m: &Model) = advance;
}

/// The lanes whose working expert has every weight finite
/// (`Expert::is_finite`), all lanes in one pass: x · 0 is ±0 for a finite x
/// and NaN otherwise, so a lane's sum of them is 0 exactly when all its
/// weights are finite, in whatever order it is summed.
#[inline(always)]
fn finite<V: Lane>(p: &Packet) -> u8 {
    let zero = V::splat(0.0);
    let mut acc = [zero; 4];
    for xs in [&p.critic[..], &p.actor[0][..], &p.actor[1][..], &p.bias[..]] {
        let (body, tail) = xs.as_chunks::<4>();
        for c in body {
            for k in 0..4 {
                acc[k] = acc[k] + V::load(&c[k]) * zero;
            }
        }
        for x in tail {
            acc[0] = acc[0] + V::load(x) * zero;
        }
    }
    V::bits(((acc[0] + acc[1]) + (acc[2] + acc[3])).eq(zero))
}

crate::simd::lanes_entry! {
    /// See [`finite`], on the instruction set `isa`.
    pub(super) fn finite_on(p: &Packet) -> u8 = finite;
}

/// The lanes of `lanes` whose working expert is all finite, as
/// `Expert::is_finite`, after the latest move: those whose
/// [`Packet::expert_sum`] is finite, or, if any lane's is not, the exact
/// pass over every weight ([`finite_on`]).
pub(super) fn expert_finite(isa: Isa, p: &Packet, lanes: u8) -> u8 {
    let proven = (0..L).fold(0u8, |b, i| b | u8::from(p.expert_sum.0[i].is_finite()) << i);
    if lanes & !proven == 0 { proven } else { finite_on(isa, p) }
}
