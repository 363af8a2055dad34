//! `sp`: the State Predictor. y = u_e·φ(s) before the move; after it,
//! u_e += η_p (touch − y) φ(s).

use super::common::outcome;
use crate::components::{Fault, SpPredictor, TrialPhase, TrialState};
use crate::model::lanes::{all_finite, axpy, dot};
use bevy_ecs::prelude::*;

/// Predicts and learns one move.
pub fn sp(mut q: Query<(&mut TrialState, &mut SpPredictor)>) {
    q.iter_mut().for_each(|(mut trial, mut pred)| {
        if trial.phase != TrialPhase::Moving {
            return;
        }
        let lr = pred.lr;
        let w = &mut pred.w[trial.task as usize];
        let y = dot(w, &trial.phi);
        axpy(w, lr * (outcome(trial.touched) - y), &trial.phi);
        trial.prediction = y;
        if trial.ended && !all_finite(&pred.w[trial.task as usize]) {
            trial.fault = Some(Fault::Predictor(trial.task));
        }
    });
}
