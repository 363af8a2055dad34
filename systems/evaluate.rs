//! `evaluate`: competence evaluations (docs/model.md §5). Each evaluated expert runs
//! `eval_trials` trials on its own task from the start posture, with noise
//! and no learning, drawing only from the evaluation stream. Then the
//! criterion is checked and the record pushed to the outbox.

use crate::components::{
    Competence, Experts, Model, Outbox, SelectionRule, Selector, Signals, Streams, TpPiPredictor,
    TpPredictor, TrialPhase, TrialState,
};
use crate::digest::Digest;
use crate::model::MAX_TASKS;
use crate::model::expert::Expert;
use crate::model::rbf::NF;
use crate::model::softmax::probabilities;
use crate::records::{EvalRecord, Record};
use bevy_ecs::prelude::*;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::sync::atomic::Ordering;

/// Runs the evaluations that are due and finishes the runs that are over.
pub fn evaluate(
    model: Res<Model>,
    signals: Res<Signals>,
    mut q: Query<(
        &mut TrialState,
        &mut Competence,
        &mut Streams,
        &mut Outbox,
        &Experts,
        &Selector,
        Option<&TpPredictor>,
        Option<&TpPiPredictor>,
    )>,
) {
    q.iter_mut().for_each(
        |(mut trial, mut competence, mut streams, mut outbox, experts, selector, tp, pi)| {
            if competence.eval_due {
                let task_u = tp.map(|p| &p.u).or(pi.map(|p| &p.u));
                evaluate_one(
                    &model,
                    &signals,
                    &mut trial,
                    &mut competence,
                    &mut streams,
                    &mut outbox,
                    experts,
                    selector,
                    task_u,
                );
            }
        },
    );
}

/// The evaluation of one replication that is due: the record, the
/// criterion check, and the end of a run that is over.
#[allow(clippy::too_many_arguments)]
pub(crate) fn evaluate_one(
    model: &Model,
    signals: &Signals,
    trial: &mut TrialState,
    c: &mut Competence,
    streams: &mut Streams,
    outbox: &mut Outbox,
    experts: &Experts,
    selector: &Selector,
    task_u: Option<&[f64; MAX_TASKS]>,
) {
    let record = evaluation(model, c, experts, selector, task_u, &mut streams.eval);
    c.eval_due = false;
    c.evaluations += 1;
    c.performance = record.performance;
    let reached = (0..model.n_tasks)
        .filter(|&t| model.learnable[t] && evaluated(selector, t))
        .all(|t| record.performance[t] >= model.criterion);
    if reached && c.trials_to_criterion.is_none() {
        c.trials_to_criterion = Some(c.trials_done);
    }
    c.record_digest = digest_record(c.record_digest, &record);
    c.window_trials = [0; MAX_TASKS];
    c.window_prediction = [0.0; MAX_TASKS];
    outbox.0.push(Record::Eval(record));
    signals.outbox_pending.store(true, Ordering::Relaxed);
    if c.trials_done >= c.trials_target || (c.stop_at_criterion && reached) {
        trial.phase = TrialPhase::Finished;
        signals.finished.fetch_add(1, Ordering::Relaxed);
    }
}

/// Whether task `t` is evaluated: every task, or a lone expert's own task.
fn evaluated(selector: &Selector, t: usize) -> bool {
    match selector.rule {
        SelectionRule::Fixed(own) => own as usize == t,
        _ => true,
    }
}

/// The evaluation record of the current state (performances measured now).
fn evaluation(
    model: &Model,
    c: &Competence,
    experts: &Experts,
    selector: &Selector,
    task_u: Option<&[f64; MAX_TASKS]>,
    rng: &mut Xoshiro256PlusPlus,
) -> EvalRecord {
    let n = model.n_tasks;
    let mut performance = [0.0; MAX_TASKS];
    for (t, perf) in performance.iter_mut().enumerate().take(n) {
        if evaluated(selector, t) {
            *perf = performance_of(model, &experts.0[t], t, rng);
        }
    }
    let mut probability = [0.0; MAX_TASKS];
    match selector.rule {
        SelectionRule::Softmax => probabilities(&selector.k[..n], model.tau, &mut probability[..n]),
        SelectionRule::Uniform => probability[..n].fill(1.0 / n as f64),
        SelectionRule::Fixed(t) => probability[t as usize] = 1.0,
    }
    let window: u32 = c.window_trials[..n].iter().sum();
    let mut share = [0.0; MAX_TASKS];
    let mut predictor = [0.0; MAX_TASKS];
    for t in 0..n {
        let trials = c.window_trials[t];
        if window > 0 {
            share[t] = f64::from(trials) / f64::from(window);
        }
        predictor[t] = match task_u {
            Some(u) => u[t],
            None if trials > 0 => c.window_prediction[t] / f64::from(trials),
            None => 0.0,
        };
    }
    EvalRecord {
        trial: c.trials_done,
        moves: c.moves_done,
        n_tasks: n as u8,
        performance,
        probability,
        k: selector.k,
        share,
        predictor,
    }
}

/// Touches / trials of `expert` on task `task`, noise on, no learning.
fn performance_of(model: &Model, expert: &Expert, task: usize, rng: &mut Xoshiro256PlusPlus) -> f64 {
    let mut phi = [0.0; NF];
    let mut touches = 0u32;
    for _ in 0..model.eval_trials {
        let mut angles = model.start_posture(model.eval_start, rng);
        for _ in 0..model.max_moves {
            model.state_rbf.features_into(angles[0], angles[1], &mut phi);
            let (_, step) = model.explore(expert, &phi, rng);
            model.geometry.apply_move(&mut angles, step);
            if model.touches(model.geometry.forward(angles).1, task) {
                touches += 1;
                break;
            }
        }
    }
    f64::from(touches) / f64::from(model.eval_trials)
}

/// Folds every number of an evaluation record into a running digest.
fn digest_record(seed: u64, r: &EvalRecord) -> u64 {
    let mut d = Digest::default();
    d.word(seed);
    d.word(r.trial);
    d.word(r.moves);
    let n = r.n_tasks as usize;
    for xs in [&r.performance, &r.probability, &r.k, &r.share, &r.predictor] {
        d.floats(&xs[..n]);
    }
    d.value()
}
