//! Frozen trials: a training trial whose every move provably changes no
//! weight, made move by move on the replication's components without the
//! lane kernel (docs/model.md §7, "Frozen trials"). The result is the bits
//! of the full moves, which the lockstep-vs-reference tests check.
//!
//! A trial is frozen when its task's object is unreachable (no posture can
//! touch it, [`Model::unreachable`]) and its expert and per-move predictor
//! row are all +0.0. Then every move has R = 0 and V(s) = V(s′) = +0.0, so
//! δ = +0.0 and every update adds ±0.0 to a weight that is not −0.0 (no
//! weight ever is: they start at +0.0 or away from zero, and x + y is −0.0
//! only when both are), which leaves it as it is; the actor's outputs are
//! logistic(+0.0) = 0.5 whatever the state; every prediction is +0.0 and
//! every predictor update adds ±0.0. What is left of a move is its two noise
//! draws, the joint clamp and the counters; the posture's forward
//! kinematics and features are computed once, after the last move.

use super::packet::Replica;
use crate::components::{Exchange, Model};
use crate::model::expert::logistic;
use crate::model::rbf::NF;
use crate::params::PredictorSignal;

/// Whether the trial replication `r` is inside is frozen (see the module
/// documentation) and not recorded move by move (a recorded trial's moves
/// need their postures).
pub(super) fn frozen(model: &Model, exchange: &Exchange, r: &Replica<'_>) -> bool {
    let task = r.trial.task as usize;
    // An OR of all the bits (no early exit: it runs in vectors), 0 exactly
    // when every value is +0.0.
    let zero = |xs: &[f64]| xs.iter().fold(0, |bits, x| bits | x.to_bits()) == 0;
    let e = &r.experts.0[task];
    model.unreachable[task]
        && r.trace.is_none()
        && !exchange.records_moves_of(r.competence.trials_done + 1)
        && zero(&e.critic)
        && zero(e.actor.as_flattened())
        && zero(&e.bias)
        && r.row(task).is_none_or(|(_, row)| zero(row))
}

/// Makes up to `moves` moves of `r`'s frozen trial on its components, as
/// the per-replication systems would leave them after the same moves;
/// returns the moves made (the trial ended with the last one when
/// `r.trial.ended`).
pub(super) fn fast_forward(model: &Model, r: &mut Replica<'_>, moves: u64) -> u64 {
    let task = r.trial.task as usize;
    let per_move = r.row(task).is_some();
    let t = &mut *r.trial;
    let n = u64::from(model.max_moves - t.moves).min(moves);
    let mut angles = r.arm.angles;
    // The posture before the trial's latest move that did not end it, and
    // that move: sap-td's pending input.
    let mut waited = None;
    // The expert's weights are +0.0, so its dot products with φ(s) are +0.0
    // for any φ ≥ 0, and so is bias + dot: `Expert::output` is logistic(+0.0)
    // at every move, whatever the posture.
    let out = [logistic(0.0); 2];
    for _ in 0..n {
        let (action, step) = model.perturb(out, &mut r.streams.train);
        let before = angles;
        model.geometry.apply_move(&mut angles, step);
        let ended = t.moves + 1 >= model.max_moves;
        if !ended {
            waited = Some((before, step));
        }
        if per_move {
            if model.signal == PredictorSignal::MeanError && t.moves == 0 {
                t.error = 0.0;
            }
            if model.signal != PredictorSignal::First || t.moves == 0 {
                t.prediction = 0.0;
            }
        }
        t.action = action;
        t.delta = step;
        t.contact = false;
        t.touched = false;
        t.ended = ended;
        t.value = 0.0;
        t.moves += 1;
        r.competence.moves_done += 1;
    }
    let (elbow, hand) = model.geometry.forward(angles);
    *r.arm = crate::components::Arm { angles, elbow, hand };
    model.state_rbf.features_into(angles[0], angles[1], &mut t.phi_next);
    t.phi = t.phi_next;
    if let Some(p) = &mut r.sp_td {
        p.y = 0.0;
    }
    if let Some(p) = &mut r.sap_td {
        if let Some((before, step)) = waited {
            let mut phi = [0.0; NF];
            model.state_rbf.features_into(before[0], before[1], &mut phi);
            p.pending = crate::predict::state_action(model, &phi, step);
            p.pending_y = 0.0;
        }
        p.has_pending = !t.ended;
    }
    n
}
