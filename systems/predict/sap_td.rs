//! `sap-td`: the State-Action Predictor trained SARSA-style. The target of
//! move (s, Δ) is 1 after a success, 0 after a failed contact, else
//! γ_p y(s', Δ'), where Δ' is the next move; so a move's update waits for the
//! next move, whose y is computed first, with the weights of that moment. At
//! the time-out Δ' is the expert's noise-free move from s' (with the expert's
//! weights after this move's TD update).

use super::common::{add_error, begin_error, outcome, report, state_action};
use crate::components::{Experts, Fault, Model, SapTdPredictor, TrialPhase, TrialState};
use crate::model::lanes::{all_finite, axpy, dot};
use bevy_ecs::prelude::*;

/// Predicts this move, completes the previous move's update, and learns the
/// move itself when the trial ends.
pub fn sap_td(model: Res<Model>, mut q: Query<(&mut TrialState, &mut SapTdPredictor, &Experts)>) {
    let model = &*model;
    q.iter_mut().for_each(|(mut trial, mut pred, experts)| {
        if trial.phase != TrialPhase::Moving {
            return;
        }
        let pred = &mut *pred;
        let trial = &mut *trial;
        begin_error(model, trial);
        let task = trial.task as usize;
        let xi = state_action(model, &trial.phi, trial.delta);
        let w = &mut pred.w[task];
        let y = dot(w, &xi);
        if pred.has_pending {
            let d = model.predictor_gamma * y - pred.pending_y;
            axpy(w, pred.lr * d, &pred.pending);
            add_error(model, trial, d);
        }
        if trial.contact {
            let d = outcome(trial.touched) - y;
            axpy(w, pred.lr * d, &xi);
            add_error(model, trial, d);
            pred.has_pending = false;
        } else if trial.ended {
            let out = experts.0[task].output(&trial.phi_next);
            let step = [model.step_of(out[0]), model.step_of(out[1])];
            let y_next = dot(w, &state_action(model, &trial.phi_next, step));
            let d = model.predictor_gamma * y_next - y;
            axpy(w, pred.lr * d, &xi);
            add_error(model, trial, d);
            pred.has_pending = false;
        } else {
            pred.pending = xi;
            pred.pending_y = y;
            pred.has_pending = true;
        }
        report(model, trial, y);
        if trial.ended && !all_finite(&pred.w[trial.task as usize]) {
            trial.fault = Some(Fault::Predictor(trial.task));
        }
    });
}
