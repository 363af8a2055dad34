//! `trial_end`: the move's bookkeeping and, when the trial ends, the selector
//! update with R_s (docs/model.md §3), the Task Predictor update (docs/model.md §4) and the
//! trial's records.

use crate::components::{
    Arm, Competence, Exchange, Experts, Fault, Model, Outbox, SelectionRule, Selector, TpPiPredictor,
    TpPredictor, TrialPhase, TrialState,
};
use crate::params::PredictorSignal;
use crate::records::{MoveRecord, Record, TrialRecord};
use bevy_ecs::prelude::*;
use std::sync::atomic::Ordering;

/// Advances the move count and closes the trials that ended (in the
/// reference form, after its move systems).
pub fn trial_end(
    model: Res<Model>,
    exchange: Res<Exchange>,
    mut q: Query<(
        &mut TrialState,
        &mut Selector,
        &mut Competence,
        &mut Outbox,
        &Arm,
        &Experts,
        Option<&mut TpPredictor>,
        Option<&mut TpPiPredictor>,
    )>,
) {
    let model = &*model;
    let exchange = &*exchange;
    q.iter_mut().for_each(|(mut trial, mut selector, mut competence, mut outbox, arm, experts, tp, pi)| {
        if trial.phase != TrialPhase::Moving {
            return;
        }
        let trial = &mut *trial;
        trial.moves += 1;
        competence.moves_done += 1;
        trial.phi = trial.phi_next;
        let index = competence.trials_done + 1;
        if exchange.records_moves_of(index) {
            exchange.record_move(&mut outbox, move_record(trial, arm, index, competence.moves_done));
        }
        if trial.ended {
            let expert_finite = experts.0[trial.task as usize].is_finite();
            close(
                model,
                exchange,
                trial,
                &mut selector,
                &mut competence,
                &mut outbox,
                expert_finite,
                tp.map(Mut::into_inner),
                pi.map(Mut::into_inner),
            );
        }
    });
}

/// The end of a trial: the Task Predictor's prediction and update, the
/// selector update with R_s, the fault check (`expert_finite`: whether
/// every weight of the trial's expert is finite), the counters and the records.
#[allow(clippy::too_many_arguments)]
pub(crate) fn close(
    model: &Model,
    exchange: &Exchange,
    trial: &mut TrialState,
    selector: &mut Selector,
    competence: &mut Competence,
    outbox: &mut Outbox,
    expert_finite: bool,
    tp: Option<&mut TpPredictor>,
    pi: Option<&mut TpPiPredictor>,
) {
    let index = competence.trials_done + 1;
    let task = trial.task as usize;
    let touched = if trial.touched { 1.0 } else { 0.0 };
    // TP (and tp-pi) predict u_e at the trial's start; u_e has not moved since.
    let (prediction, reinforcement) = match (tp, pi) {
        (Some(tp), _) => {
            let u = tp.u[task];
            tp.u[task] += tp.lr * (touched - u);
            (u, if trial.touched { 1.0 - u.clamp(0.0, 1.0) } else { 0.0 })
        }
        (None, Some(pi)) => {
            let u = pi.u[task];
            pi.u[task] += pi.lr * (touched - u);
            (u, pi.windows[task].push((touched - u).abs(), model.pi_window))
        }
        (None, None) => {
            let p = trial.prediction;
            let r = match model.signal {
                PredictorSignal::MeanError => trial.error / f64::from(trial.moves),
                _ if trial.touched => 1.0 - p.clamp(0.0, 1.0),
                _ => 0.0,
            };
            (p, r)
        }
    };
    if selector.rule == SelectionRule::Softmax {
        selector.k[task] += model.alpha * (reinforcement - selector.k[task]);
    }
    let t = trial.task;
    let fault = trial
        .fault
        .or_else(|| (!expert_finite).then_some(Fault::Expert(t)))
        .or_else(|| (!selector.k[task].is_finite()).then_some(Fault::Selector(t)))
        .or_else(|| (!prediction.is_finite()).then_some(Fault::Predictor(t)));
    if let Some(fault) = fault {
        competence.fault = Some((index, fault));
        trial.phase = TrialPhase::Finished;
        exchange.finished.fetch_add(1, Ordering::Relaxed);
        return;
    }
    let c = &mut *competence;
    c.trials_done += 1;
    c.window_prediction[task] += prediction;
    if trial.touched && c.first_touch[task].is_none() {
        c.first_touch[task] = Some(c.trials_done);
    }
    if exchange.record_trials {
        outbox.0.push(Record::Trial(TrialRecord {
            trial: c.trials_done,
            moves_total: c.moves_done,
            task: trial.task,
            touched: trial.touched,
            moves: trial.moves,
            prediction,
            reinforcement,
        }));
        exchange.outbox_pending.store(true, Ordering::Relaxed);
    }
    c.eval_due = c.trials_done.is_multiple_of(model.eval_every) || c.trials_done >= c.trials_target;
    trial.phase = TrialPhase::Between;
}

/// The move record of the arm's current posture in trial `trial`.
pub(crate) fn move_record(trial: &TrialState, arm: &Arm, trial_index: u64, moves_total: u64) -> MoveRecord {
    MoveRecord {
        trial: trial_index,
        moves_total,
        move_in_trial: trial.moves,
        task: trial.task,
        angles: arm.angles,
        elbow: arm.elbow,
        hand: arm.hand,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::components::SelectionRule;
    use crate::model::MAX_TASKS;
    use crate::params::Params;
    use bevy_ecs::system::RunSystemOnce;

    #[test]
    fn a_touch_reinforces_the_selector_with_one_minus_the_prediction() {
        let mut w = World::new();
        w.insert_resource(Model::new(&Params::default()));
        w.insert_resource(Exchange { record_trials: true, ..Default::default() });
        let trial = TrialState {
            phase: TrialPhase::Moving,
            task: 3,
            moves: 4,
            ended: true,
            touched: true,
            contact: true,
            ..Default::default()
        };
        let mut tp = TpPredictor { lr: 0.1, u: [0.0; MAX_TASKS] };
        tp.u[3] = 0.25;
        let selector = Selector { k: [0.0; MAX_TASKS], rule: SelectionRule::Softmax };
        let e = w
            .spawn((
                trial,
                selector,
                Competence::new(10, false),
                Outbox::default(),
                Arm::default(),
                Experts::default(),
                tp,
            ))
            .id();
        w.run_system_once(trial_end).unwrap();
        // R_s = 1 − 0.25; K₃ = 0.35·0.75; u₃ = 0.25 + 0.1·(1 − 0.25).
        assert_eq!(w.get::<Selector>(e).unwrap().k[3], 0.35 * (1.0 - 0.25));
        assert_eq!(w.get::<TpPredictor>(e).unwrap().u[3], 0.25 + 0.1 * (1.0 - 0.25));
        let c = w.get::<Competence>(e).unwrap();
        assert_eq!((c.trials_done, c.moves_done, c.first_touch[3], c.eval_due), (1, 1, Some(1), false));
        let t = w.get::<TrialState>(e).unwrap();
        assert_eq!((t.phase, t.moves), (TrialPhase::Between, 5));
        let Record::Trial(r) = w.get::<Outbox>(e).unwrap().0[0] else { panic!("a trial record") };
        assert_eq!((r.trial, r.task, r.moves, r.touched), (1, 3, 5, true));
        assert_eq!((r.prediction, r.reinforcement), (0.25, 0.75));
    }

    #[test]
    fn a_miss_gives_zero_reinforcement_and_the_last_trial_is_evaluated() {
        let mut w = World::new();
        w.insert_resource(Model::new(&Params::default()));
        w.insert_resource(Exchange::default());
        let mut k = [0.0; MAX_TASKS];
        k[0] = 0.5;
        let trial =
            TrialState { phase: TrialPhase::Moving, task: 0, moves: 19, ended: true, ..Default::default() };
        let e = w
            .spawn((
                trial,
                Selector { k, rule: SelectionRule::Softmax },
                Competence::new(1, false),
                Outbox::default(),
                Arm::default(),
                Experts::default(),
            ))
            .id();
        w.run_system_once(trial_end).unwrap();
        assert_eq!(w.get::<Selector>(e).unwrap().k[0], 0.5 + 0.35 * (0.0 - 0.5));
        assert!(
            w.get::<Competence>(e).unwrap().eval_due,
            "the run's last trial triggers the final evaluation"
        );
        assert!(w.get::<Outbox>(e).unwrap().0.is_empty(), "trial records are off");
    }
}

#[cfg(test)]
mod signal_tests {
    use super::*;
    use crate::components::SelectionRule;
    use crate::model::MAX_TASKS;
    use crate::params::{Params, PredictorSignal};
    use bevy_ecs::system::RunSystemOnce;

    #[test]
    fn mean_error_reinforces_with_the_trials_mean_error_touch_or_not() {
        let mut params = Params::default();
        params.predictor.signal = PredictorSignal::MeanError;
        for touched in [false, true] {
            let mut w = World::new();
            w.insert_resource(Model::new(&params));
            w.insert_resource(Exchange::default());
            let trial = TrialState {
                phase: TrialPhase::Moving,
                task: 2,
                moves: 3,
                ended: true,
                touched,
                contact: touched,
                prediction: 0.9,
                error: 1.5,
                ..Default::default()
            };
            let selector = Selector { k: [0.0; MAX_TASKS], rule: SelectionRule::Softmax };
            let e = w
                .spawn((
                    trial,
                    selector,
                    Competence::new(10, false),
                    Outbox::default(),
                    Arm::default(),
                    Experts::default(),
                ))
                .id();
            w.run_system_once(trial_end).unwrap();
            // 4 moves: R_s = 1.5 / 4, whatever the touch and p.
            assert_eq!(w.get::<Selector>(e).unwrap().k[2], 0.35 * (1.5 / 4.0), "touched {touched}");
        }
    }
}

#[cfg(test)]
mod tp_pi_tests {
    use super::*;
    use crate::components::SelectionRule;
    use crate::model::MAX_TASKS;
    use crate::params::Params;
    use bevy_ecs::system::RunSystemOnce;

    /// Ends one trial of task 1 (touched or not) for a tp-pi replication.
    fn end_trial(w: &mut World, e: Entity, touched: bool) {
        let mut t = w.get_mut::<TrialState>(e).unwrap();
        *t = TrialState {
            phase: TrialPhase::Moving,
            task: 1,
            ended: true,
            touched,
            contact: touched,
            ..Default::default()
        };
        w.run_system_once(trial_end).unwrap();
    }

    #[test]
    fn tp_pi_reinforces_with_the_error_improvement_after_two_windows() {
        let mut params = Params::default();
        params.predictor.window = 2;
        let mut w = World::new();
        w.insert_resource(Model::new(&params));
        w.insert_resource(Exchange::default());
        let pi = TpPiPredictor { lr: 0.5, u: [0.0; MAX_TASKS], windows: Default::default() };
        let selector = Selector { k: [0.0; MAX_TASKS], rule: SelectionRule::Softmax };
        let e = w
            .spawn((
                TrialState::default(),
                selector,
                Competence::new(100, false),
                Outbox::default(),
                Arm::default(),
                Experts::default(),
                pi,
            ))
            .id();
        // u: 0 → 0.5 → 0.75 → 0.875; errors |1 − u|: 1, 0.5, 0.25, then 0.125.
        for _ in 0..3 {
            end_trial(&mut w, e, true);
            assert_eq!(w.get::<Selector>(e).unwrap().k[1], 0.0, "0 until the task has 2W = 4 trials");
        }
        end_trial(&mut w, e, true);
        // R_s = mean(1, 0.5) − mean(0.25, 0.125) = 0.5625; K = 0.35 · 0.5625.
        let r = (1.0 + 0.5) / 2.0 - (0.25 + 0.125) / 2.0;
        assert_eq!(w.get::<Selector>(e).unwrap().k[1], 0.35 * r);
        assert_eq!(w.get::<TpPiPredictor>(e).unwrap().u[1], 0.875 + 0.5 * (1.0 - 0.875));
        // A miss: error |0 − 0.9375| grows: the signal is max(0, ·) = 0.
        end_trial(&mut w, e, false);
        let k = 0.35 * r;
        assert_eq!(w.get::<Selector>(e).unwrap().k[1], k + 0.35 * (0.0 - k));
    }
}
