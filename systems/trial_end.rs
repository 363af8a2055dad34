//! `trial_end`: the move's bookkeeping and, when the trial ends, the selector
//! update with R_s (SPEC §3), the Task Predictor update (SPEC §4) and the
//! trial's records.

use crate::components::{
    Competence, Model, Outbox, SelectionRule, Selector, Signals, TpPredictor, TrialPhase, TrialState,
};
use crate::records::TrialRecord;
use bevy_ecs::prelude::*;
use std::sync::atomic::Ordering;

/// Advances the move count and closes the trials that ended.
pub fn trial_end(
    model: Res<Model>,
    signals: Res<Signals>,
    mut q: Query<(&mut TrialState, &mut Selector, &mut Competence, &mut Outbox, Option<&mut TpPredictor>)>,
) {
    let model = &*model;
    let signals = &*signals;
    q.par_iter_mut().batching_strategy(crate::BATCHING).for_each(
        |(mut trial, mut selector, mut competence, mut outbox, tp)| {
            if trial.phase != TrialPhase::Moving {
                return;
            }
            let trial = &mut *trial;
            trial.moves += 1;
            competence.moves_done += 1;
            trial.phi = trial.phi_next;
            if !trial.ended {
                return;
            }
            let task = trial.task as usize;
            let touched = if trial.touched { 1.0 } else { 0.0 };
            // TP predicts u_e at the trial's start; u_e has not moved since.
            let prediction = tp.as_ref().map_or(trial.prediction, |tp| tp.u[task]);
            let reinforcement = if trial.touched { 1.0 - prediction.clamp(0.0, 1.0) } else { 0.0 };
            if selector.rule == SelectionRule::Softmax {
                selector.k[task] += model.alpha * (reinforcement - selector.k[task]);
            }
            if let Some(mut tp) = tp {
                let lr = tp.lr;
                tp.u[task] += lr * (touched - tp.u[task]);
            }
            let c = &mut *competence;
            c.trials_done += 1;
            c.window_prediction[task] += prediction;
            if trial.touched && c.first_touch[task].is_none() {
                c.first_touch[task] = Some(c.trials_done);
            }
            if signals.record_trials {
                outbox.trials.push(TrialRecord {
                    trial: c.trials_done,
                    moves_total: c.moves_done,
                    task: trial.task,
                    touched: trial.touched,
                    moves: trial.moves,
                    prediction,
                    reinforcement,
                });
                signals.outbox_pending.store(true, Ordering::Relaxed);
            }
            c.eval_due = c.trials_done % model.eval_every == 0 || c.trials_done >= c.trials_target;
            trial.phase = TrialPhase::Between;
        },
    );
}
