//! The fused lockstep move of one packet: act, sense, reward, TD update and
//! predictor step, in the order of the per-replication systems, every lane
//! executing exactly their IEEE operations (docs/model.md §2, §4, §7). Lanes that are
//! not active compute garbage that is never stored; their streams do not move.

use super::packet::{MovePredictor, Packet, bit};
use crate::components::{Model, NXI};
use crate::model::kinematics::DEG;
use crate::model::random::{uniform, uniform_in};
use crate::model::rbf::{GRID, NF, Rbf2};
use crate::params::PredictorSignal;
use crate::simd::{F8, Isa, L, Lane, exp, sincos};

/// The features of a 10×10 RBF grid from its two 1-D Gaussians: element
/// f = i·GRID + j is x_i · y_j, the one multiplication of
/// `Rbf2::features_into`, so every element has its bits. The grid is never
/// written out (a packet's working set stays in the first-level cache); the
/// loops below walk it row by row, so no element index is divided.
#[derive(Clone, Copy)]
pub(super) struct Grid<'a> {
    /// The Gaussians of the first input.
    pub(super) x: &'a [F8; GRID],
    /// The Gaussians of the second input.
    pub(super) y: &'a [F8; GRID],
}

/// Adds a[f] · g[f], in order, for every element f of the grid whose
/// partial sum of `lanes::dot` over a vector whose element `B + f` it is,
/// (B + f) mod 8, is one of `K`..`K + N`, into that sum; an element at or
/// past `E` (the end of the dot's 8-wide body) goes into the tail instead,
/// in the pass with `K` = 0. A pass keeps `N` sums live ([`Lane::SUMS`]):
/// every element is in exactly one pass, so the passes together make the
/// dot's operations, each sum's in its order.
#[inline(always)]
fn grid_pass<V: Lane, const B: usize, const E: usize, const K: usize, const N: usize>(
    acc: &mut [V; 8],
    tail: &mut V,
    a: &[F8],
    g: Grid,
) {
    for i in 0..GRID {
        let x = V::load(&g.x[i]);
        let row = &a[i * GRID..][..GRID];
        // (B + 10 i) mod 8 = (B + 2 i) mod 8, the sum of the row's first element.
        match (B + 2 * i) % 8 {
            0 => row_pass::<V, 0, B, E, K, N>(acc, tail, row, x, g.y, i),
            2 => row_pass::<V, 2, B, E, K, N>(acc, tail, row, x, g.y, i),
            4 => row_pass::<V, 4, B, E, K, N>(acc, tail, row, x, g.y, i),
            _ => row_pass::<V, 6, B, E, K, N>(acc, tail, row, x, g.y, i),
        }
    }
}

/// Row `i` of [`grid_pass`], whose first element goes into partial sum `S`.
#[inline(always)]
fn row_pass<V: Lane, const S: usize, const B: usize, const E: usize, const K: usize, const N: usize>(
    acc: &mut [V; 8],
    tail: &mut V,
    row: &[F8],
    x: V,
    y: &[F8; GRID],
    i: usize,
) {
    for j in 0..GRID {
        let s = (S + j) % 8;
        if B + i * GRID + j < E {
            if (K..K + N).contains(&s) {
                acc[s] = acc[s] + V::load(&row[j]) * (x * V::load(&y[j]));
            }
        } else if K == 0 {
            *tail = *tail + V::load(&row[j]) * (x * V::load(&y[j]));
        }
    }
}

/// The partial sums `K`..`K + N` of `lanes::dot(a, ξ)` (and the tail when
/// `K` = 0) for ξ = φ, or [φ; ψ] when `psi` is given, both by factors.
#[inline(always)]
fn pass<V: Lane, const E: usize, const K: usize, const N: usize>(
    acc: &mut [V; 8],
    tail: &mut V,
    a: &[F8],
    phi: Grid,
    psi: Option<Grid>,
) {
    grid_pass::<V, 0, E, K, N>(acc, tail, &a[..NF], phi);
    if let Some(psi) = psi {
        grid_pass::<V, NF, E, K, N>(acc, tail, &a[NF..NXI], psi);
    }
}

/// `lanes::dot(a, ξ)` in every lane, ξ = φ or [φ; ψ] (`psi` given), in
/// passes of [`Lane::SUMS`] partial sums each; the sums combined pairwise,
/// the tail last, as `lanes::dot` does.
#[inline(always)]
fn dot_of<V: Lane, const E: usize>(a: &[F8], phi: Grid, psi: Option<Grid>) -> V {
    let (mut acc, mut tail) = ([V::splat(0.0); 8], V::splat(0.0));
    match V::SUMS {
        8 => pass::<V, E, 0, 8>(&mut acc, &mut tail, a, phi, psi),
        4 => {
            pass::<V, E, 0, 4>(&mut acc, &mut tail, a, phi, psi);
            pass::<V, E, 4, 4>(&mut acc, &mut tail, a, phi, psi);
        }
        2 => {
            pass::<V, E, 0, 2>(&mut acc, &mut tail, a, phi, psi);
            pass::<V, E, 2, 2>(&mut acc, &mut tail, a, phi, psi);
            pass::<V, E, 4, 2>(&mut acc, &mut tail, a, phi, psi);
            pass::<V, E, 6, 2>(&mut acc, &mut tail, a, phi, psi);
        }
        _ => {
            pass::<V, E, 0, 1>(&mut acc, &mut tail, a, phi, psi);
            pass::<V, E, 1, 1>(&mut acc, &mut tail, a, phi, psi);
            pass::<V, E, 2, 1>(&mut acc, &mut tail, a, phi, psi);
            pass::<V, E, 3, 1>(&mut acc, &mut tail, a, phi, psi);
            pass::<V, E, 4, 1>(&mut acc, &mut tail, a, phi, psi);
            pass::<V, E, 5, 1>(&mut acc, &mut tail, a, phi, psi);
            pass::<V, E, 6, 1>(&mut acc, &mut tail, a, phi, psi);
            pass::<V, E, 7, 1>(&mut acc, &mut tail, a, phi, psi);
        }
    }
    (((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]))) + tail
}

/// `lanes::dot(a, φ)` in every lane, φ given by its factors: a call of
/// [`dot_on`], so the unrolled passes are one copy in the instruction
/// cache however many dots a move makes (inlined, the path of one `tp`
/// move was ≈ 24 KB of code).
#[inline(always)]
pub(super) fn dot<V: Lane>(a: &[F8], phi: Grid) -> V {
    V::load(&dot_on(V::ISA, a, phi))
}

/// `lanes::dot(a, ξ)` in every lane for ξ = [φ; ψ], both given by factors,
/// a call of [`dot_xi_on`] as [`dot`] is.
#[inline(always)]
fn dot_xi<V: Lane>(a: &[F8], phi: Grid, psi: Grid) -> V {
    V::load(&dot_xi_on(V::ISA, a, phi, psi))
}

/// [`dot`]'s passes.
#[inline(always)]
fn dot_phi<V: Lane>(a: &[F8], phi: Grid) -> F8 {
    let mut out = F8::default();
    dot_of::<V, { NF / 8 * 8 }>(a, phi, None).store(&mut out);
    out
}

/// [`dot_xi`]'s passes.
#[inline(always)]
fn dot_phi_psi<V: Lane>(a: &[F8], phi: Grid, psi: Grid) -> F8 {
    let mut out = F8::default();
    dot_of::<V, { NXI / 8 * 8 }>(a, phi, Some(psi)).store(&mut out);
    out
}

crate::simd::lanes_entry! {
    /// `lanes::dot(a, φ)` in every lane on the instruction set `isa`.
    fn dot_on(a: &[F8], phi: Grid) -> F8 = dot_phi;
}

crate::simd::lanes_entry! {
    /// `lanes::dot(a, [φ; ψ])` in every lane on the instruction set `isa`.
    fn dot_xi_on(a: &[F8], phi: Grid, psi: Grid) -> F8 = dot_phi_psi;
}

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

/// The TD update of the selected expert, in every lane: critic += c_v · φ,
/// actor_j += c_j · φ (three `lanes::axpy`, one walk over φ). Returns the
/// sum of the weights it stores, as [`axpy`].
#[inline(always)]
fn td_update<V: Lane>(critic: &mut [F8; NF], actor: &mut [[F8; NF]; 2], cv: V, ca: [V; 2], phi: Grid) -> V {
    let mut sums = [V::splat(0.0); 3];
    for i in 0..GRID {
        let x = V::load(&phi.x[i]);
        for j in 0..GRID {
            let f = i * GRID + j;
            let g = x * V::load(&phi.y[j]);
            let v = [
                V::load(&critic[f]) + cv * g,
                V::load(&actor[0][f]) + ca[0] * g,
                V::load(&actor[1][f]) + ca[1] * g,
            ];
            v[0].store(&mut critic[f]);
            v[1].store(&mut actor[0][f]);
            v[2].store(&mut actor[1][f]);
            for k in 0..3 {
                sums[k] = sums[k] + v[k];
            }
        }
    }
    (sums[0] + sums[1]) + sums[2]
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

    // act: actor, noise (q₁ then q₂ per lane), clamp, move, joint clamp.
    let out = output::<V>(p, Grid { x: &p.gx[cur], y: &p.gy[cur] });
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
    let (phi, phi_next) = (Grid { x: &p.gx[cur], y: &p.gy[cur] }, Grid { x: &p.gx[nxt], y: &p.gy[nxt] });
    let next_value = V::select(V::mask(terminal), zero, dot::<V>(&p.critic, phi_next));
    let reward = V::select(V::mask(touched), one, zero);
    let delta = reward + V::splat(m.rates.gamma) * next_value - V::load(&p.value);
    let (mut ca, mut bias) = ([zero; 2], [zero; 2]);
    for j in 0..2 {
        let o = out[j];
        ca[j] = V::splat(m.rates.actor) * delta * (noisy[j] - o) * o * (one - o);
        bias[j] = V::load(&p.bias[j]) + ca[j];
        bias[j].store(&mut p.bias[j]);
    }
    let sum = td_update(&mut p.critic, &mut p.actor, V::splat(m.rates.critic) * delta, ca, phi);
    (sum + (bias[0] + bias[1])).store(&mut p.expert_sum);
    next_value.store(&mut p.value);

    // The condition's predictor (and the readings of docs/model.md §4).
    let outcome = reward;
    let first = first_moves(&p.moves);
    match p.kind {
        MovePredictor::None => {}
        MovePredictor::Sp => {
            let x = if m.sp_reached { phi_next } else { phi };
            let y = dot::<V>(&p.w, x);
            let d = if m.trial_target { zero } else { outcome } - y;
            let lr = V::load(&p.lr);
            let mut sum = axpy(&mut p.w[..NF], lr * d, x, None);
            if m.trial_target {
                trace_add::<V>(&mut p.trace[..NF], x, first);
                sum = axpy_masked(&mut p.w[..NF], lr, &p.trace[..NF], V::mask(touched));
            }
            sum.store(&mut p.row_sum);
            signal(m, &mut p.error, &mut p.prediction, first, y, Some(d));
        }
        MovePredictor::SpTd => {
            let fresh = dot::<V>(&p.w, phi);
            let y = V::select(V::mask(first), fresh, V::load(&p.y));
            let y_next = dot::<V>(&p.w, phi_next);
            let c = V::mask(contact);
            let target = V::select(c, outcome, V::splat(m.predictor_gamma) * y_next);
            V::blend_store(!c, y_next, &mut p.y);
            let d = target - y;
            axpy(&mut p.w[..NF], V::load(&p.lr) * d, phi, None).store(&mut p.row_sum);
            signal(m, &mut p.error, &mut p.prediction, first, y, Some(d));
        }
        MovePredictor::Sap => {
            let (hx, hy) = move_factors(m, step);
            let psi = Grid { x: &hx, y: &hy };
            let y = dot_xi::<V>(&p.w, phi, psi);
            let d = if m.trial_target { zero } else { outcome } - y;
            let lr = V::load(&p.lr);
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
