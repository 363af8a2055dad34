//! `sp`: the State Predictor. y = u_e·x with x = φ(s) (the state before the
//! move; φ(s′) with `predictor.state = "reached"`); after the move,
//! u_e += η_p (touch − y) x, or with `predictor.target = "trial"` towards
//! the trial's outcome (docs/model.md §4).

use super::common::{add_error, begin_error, outcome, report, trial_trace};
use crate::components::{Fault, Model, SpPredictor, TrialPhase, TrialState, TrialTrace};
use crate::model::lanes::{all_finite, axpy, dot};
use crate::model::rbf::NF;
use bevy_ecs::prelude::*;

/// Predicts and learns one move.
pub fn sp(model: Res<Model>, mut q: Query<(&mut TrialState, &mut SpPredictor, Option<&mut TrialTrace>)>) {
    let model = &*model;
    q.iter_mut().for_each(|(mut trial, mut pred, trace)| {
        if trial.phase != TrialPhase::Moving {
            return;
        }
        let trial = &mut *trial;
        begin_error(model, trial);
        let lr = pred.lr;
        let w = &mut pred.w[trial.task as usize];
        let x = if model.sp_reached { &trial.phi_next } else { &trial.phi };
        let y = dot(w, x);
        let d = if model.trial_target { 0.0 } else { outcome(trial.touched) } - y;
        axpy(w, lr * d, x);
        // Present exactly with `predictor.target = "trial"` (spawn).
        if let Some(mut trace) = trace {
            let trace: &mut [f64; NF] = (&mut trace.0[..NF]).try_into().expect("NXI > NF");
            trial_trace(trace, trial.moves == 0, trial.touched, w, lr, x);
        }
        add_error(model, trial, d);
        report(model, trial, y);
        if trial.ended && !all_finite(&pred.w[trial.task as usize]) {
            trial.fault = Some(Fault::Predictor(trial.task));
        }
    });
}
