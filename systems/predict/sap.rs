//! `sap`: the State-Action Predictor. y = u_e·[φ(s); ψ(Δ)] for the executed
//! move; u_e += η_p (touch − y) [φ(s); ψ(Δ)].

use super::common::{outcome, state_action};
use crate::components::{Fault, Model, SapPredictor, TrialPhase, TrialState};
use crate::model::lanes::{all_finite, axpy, dot};
use bevy_ecs::prelude::*;

/// Predicts and learns one move.
pub fn sap(model: Res<Model>, mut q: Query<(&mut TrialState, &mut SapPredictor)>) {
    let model = &*model;
    q.iter_mut().for_each(|(mut trial, mut pred)| {
        if trial.phase != TrialPhase::Moving {
            return;
        }
        let xi = state_action(model, &trial.phi, trial.delta);
        let lr = pred.lr;
        let w = &mut pred.w[trial.task as usize];
        let y = dot(w, &xi);
        axpy(w, lr * (outcome(trial.touched) - y), &xi);
        trial.prediction = y;
        if trial.ended && !all_finite(&pred.w[trial.task as usize]) {
            trial.fault = Some(Fault::Predictor(trial.task));
        }
    });
}
