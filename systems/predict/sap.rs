//! `sap`: the State-Action Predictor. y = u_e·[φ(s); ψ(Δ)] for the executed
//! move; u_e += η_p (touch − y) [φ(s); ψ(Δ)], or with
//! `predictor.target = "trial"` towards the trial's outcome (docs/model.md §4).

use super::common::{add_error, begin_error, outcome, report, state_action, trial_trace};
use crate::components::{Fault, Model, SapPredictor, TrialPhase, TrialState, TrialTrace};
use crate::model::lanes::{all_finite, axpy, dot};
use bevy_ecs::prelude::*;

/// Predicts and learns one move.
pub fn sap(model: Res<Model>, mut q: Query<(&mut TrialState, &mut SapPredictor, Option<&mut TrialTrace>)>) {
    let model = &*model;
    q.iter_mut().for_each(|(mut trial, mut pred, trace)| {
        if trial.phase != TrialPhase::Moving {
            return;
        }
        let trial = &mut *trial;
        begin_error(model, trial);
        let xi = state_action(model, &trial.phi, trial.delta);
        let lr = pred.lr;
        let w = &mut pred.w[trial.task as usize];
        let y = dot(w, &xi);
        let d = if model.trial_target { 0.0 } else { outcome(trial.touched) } - y;
        axpy(w, lr * d, &xi);
        // Present exactly with `predictor.target = "trial"` (spawn).
        if let Some(mut trace) = trace {
            trial_trace(&mut trace.0, trial.moves == 0, trial.touched, w, lr, &xi);
        }
        add_error(model, trial, d);
        report(model, trial, y);
        if trial.ended && !all_finite(&pred.w[trial.task as usize]) {
            trial.fault = Some(Fault::Predictor(trial.task));
        }
    });
}
