//! `sp-td`: the State Predictor trained by TD. y(s) is computed when s is
//! reached (fresh at the trial's start) and reused; the target is 1 after a
//! success, 0 after a failed contact, else γ_p u_e·φ(s') with the weights
//! before the update (bootstrapped at the time-out too).

use super::common::{add_error, begin_error, outcome, report};
use crate::components::{Fault, Model, SpTdPredictor, TrialPhase, TrialState};
use crate::model::lanes::{all_finite, axpy, dot};
use bevy_ecs::prelude::*;

/// Predicts and learns one move.
pub fn sp_td(model: Res<Model>, mut q: Query<(&mut TrialState, &mut SpTdPredictor)>) {
    let model = &*model;
    q.iter_mut().for_each(|(mut trial, mut pred)| {
        if trial.phase != TrialPhase::Moving {
            return;
        }
        let pred = &mut *pred;
        let trial = &mut *trial;
        begin_error(model, trial);
        let w = &mut pred.w[trial.task as usize];
        let y = if trial.moves == 0 { dot(w, &trial.phi) } else { pred.y };
        let target = if trial.contact {
            outcome(trial.touched)
        } else {
            pred.y = dot(w, &trial.phi_next);
            model.predictor_gamma * pred.y
        };
        let d = target - y;
        axpy(w, pred.lr * d, &trial.phi);
        add_error(model, trial, d);
        report(model, trial, y);
        if trial.ended && !all_finite(&pred.w[trial.task as usize]) {
            trial.fault = Some(Fault::Predictor(trial.task));
        }
    });
}
