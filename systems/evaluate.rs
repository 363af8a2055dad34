//! `evaluate`: competence evaluations (docs/model.md §5). Each evaluated expert runs
//! `eval_trials` trials on its own task from the start posture, with noise
//! and no learning, each trial on its own evaluation stream (one after the
//! other here; side by side in the lockstep form's lanes, with the same
//! bits). A task no posture can touch scores 0 without a move. Then the
//! criterion is checked and the record pushed to the outbox.

use crate::components::{
    Competence, Exchange, Experts, Model, Outbox, SelectionRule, Selector, Streams, TpPiPredictor,
    TpPredictor, TrialPhase, TrialState,
};
use crate::digest::Digest;
use crate::model::MAX_TASKS;
use crate::model::expert::Expert;
use crate::model::random::eval_stream;
use crate::model::rbf::NF;
use crate::model::softmax::probabilities;
use crate::records::{EvalRecord, Record};
use bevy_ecs::prelude::*;
use std::sync::atomic::Ordering;

/// Runs the evaluations that are due and finishes the runs that are over.
pub fn evaluate(
    model: Res<Model>,
    exchange: Res<Exchange>,
    mut q: Query<(
        &mut TrialState,
        &mut Competence,
        &Streams,
        &mut Outbox,
        &Experts,
        &Selector,
        Option<&TpPredictor>,
        Option<&TpPiPredictor>,
    )>,
) {
    q.iter_mut().for_each(|(mut trial, mut competence, streams, mut outbox, experts, selector, tp, pi)| {
        if competence.eval_due {
            let task_u = tp.map(|p| &p.u).or(pi.map(|p| &p.u));
            let performance =
                performances(&model, streams.eval_key, competence.evaluations, experts, selector);
            evaluate_one(
                &model,
                &exchange,
                &mut trial,
                &mut competence,
                &mut outbox,
                selector,
                task_u,
                performance,
            );
        }
    });
}

/// The evaluation of one replication that is due, its tasks' `performance`
/// measured: the record, the criterion check, and the end of a run that is
/// over.
#[allow(clippy::too_many_arguments)]
pub(crate) fn evaluate_one(
    model: &Model,
    exchange: &Exchange,
    trial: &mut TrialState,
    c: &mut Competence,
    outbox: &mut Outbox,
    selector: &Selector,
    task_u: Option<&[f64; MAX_TASKS]>,
    performance: [f64; MAX_TASKS],
) {
    let record = evaluation(model, c, selector, task_u, performance);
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
    exchange.outbox_pending.store(true, Ordering::Relaxed);
    if c.trials_done >= c.trials_target || (c.stop_at_criterion && reached) {
        trial.phase = TrialPhase::Finished;
        exchange.finished.fetch_add(1, Ordering::Relaxed);
    }
}

/// The tasks an evaluation simulates, in task order: those evaluated (see
/// [`evaluated`]) whose object some posture can touch (an unreachable one
/// scores 0 without a move, docs/model.md §5).
pub(crate) fn simulated(model: &Model, selector: &Selector) -> impl Iterator<Item = usize> {
    (0..model.n_tasks).filter(move |&t| evaluated(selector, t) && !model.unreachable[t])
}

/// The performance of every task at evaluation `evaluation` of the
/// replication of key `key` (0 for the tasks not simulated), one
/// evaluation trial after the other: the reference of the lanes'
/// evaluation, which gives the same bits.
pub(crate) fn performances(
    model: &Model,
    key: u64,
    evaluation: u32,
    experts: &Experts,
    selector: &Selector,
) -> [f64; MAX_TASKS] {
    let mut performance = [0.0; MAX_TASKS];
    for t in simulated(model, selector) {
        performance[t] = performance_of(model, &experts.0[t], t, key, evaluation);
    }
    performance
}

/// Whether task `t` is evaluated: every task, or a lone expert's own task.
fn evaluated(selector: &Selector, t: usize) -> bool {
    match selector.rule {
        SelectionRule::Fixed(own) => own as usize == t,
        _ => true,
    }
}

/// The evaluation record of the current state, the tasks' performances
/// measured.
fn evaluation(
    model: &Model,
    c: &Competence,
    selector: &Selector,
    task_u: Option<&[f64; MAX_TASKS]>,
    performance: [f64; MAX_TASKS],
) -> EvalRecord {
    let n = model.n_tasks;
    let mut probability = [0.0; MAX_TASKS];
    match selector.rule {
        SelectionRule::Softmax => probability = probabilities(&selector.k, n, model.tau),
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

/// Touches / trials of `expert` on task `task` at evaluation `evaluation`,
/// every evaluation trial simulated in full (noise on, no learning), each
/// on its own stream ([`eval_stream`]).
pub(crate) fn performance_of(model: &Model, expert: &Expert, task: usize, key: u64, evaluation: u32) -> f64 {
    let mut phi = [0.0; NF];
    let mut touches = 0u32;
    for trial in 0..model.eval_trials {
        let rng = &mut eval_stream(key, evaluation, task, trial);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::kinematics::inside;
    use crate::model::random::uniform_in;
    use crate::params::{EvalStart, Params};
    use rand_xoshiro::Xoshiro256PlusPlus;
    use rand_xoshiro::rand_core::SeedableRng;

    /// Random arms, joint ranges and objects just beyond the shortcut's
    /// bound, experts with large random weights (moves that sweep the whole
    /// range), random start postures: every evaluation trial simulated in
    /// full touches nothing, and the posture aimed straight at each object
    /// with the arm stretched (the nearest the hand can come) misses it.
    #[test]
    fn an_object_beyond_the_bound_is_never_touched() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(22);
        let mut simulated_moves = 0u64;
        for case in 0..60 {
            let mut params = Params::default();
            params.arm.upper_length = uniform_in(&mut rng, 0.05, 2.0);
            params.arm.fore_length = uniform_in(&mut rng, 0.05, 2.0);
            let lo = uniform_in(&mut rng, -360.0, 90.0);
            params.arm.joint_range_deg = [lo, lo + uniform_in(&mut rng, 30.0, 360.0)];
            params.evaluation.start = EvalStart::Random;
            let reach = params.arm.upper_length + params.arm.fore_length;
            for o in &mut params.objects {
                o.r = uniform_in(&mut rng, 0.001, 0.5);
                let d = (reach + o.r) * (1.0 + 2e-9 + uniform_in(&mut rng, 0.0, 1e-6));
                let angle = uniform_in(&mut rng, 0.0, 2.0 * core::f64::consts::PI);
                (o.x, o.y) = (d * libm::cos(angle), d * libm::sin(angle));
            }
            let model = Model::new(&params);
            let mut expert = Expert::default();
            for w in expert.actor.as_flattened_mut().iter_mut().chain(expert.bias.iter_mut()) {
                *w = uniform_in(&mut rng, -30.0, 30.0);
            }
            for (t, o) in params.objects.iter().enumerate() {
                assert!(model.unreachable[t], "case {case}: task {t} is past the bound");
                assert_eq!(performance_of(&model, &expert, t, case, 3), 0.0, "case {case}, task {t}");
                let aim = libm::atan2(o.y, o.x) / crate::model::kinematics::DEG;
                let hand = model.geometry.forward([aim, 180.0]).1;
                assert!(!inside(hand, [o.x, o.y], o.r), "case {case}: the stretched arm touches {t}");
            }
            simulated_moves += u64::from(model.eval_trials * model.max_moves) * 8;
        }
        assert!(simulated_moves >= 60 * 8 * 20);
    }

    /// Random arms, joint ranges narrower than a turn and objects within
    /// L1 + L2 + r, each centred on the hand of a posture outside the
    /// range: those proven out of the joints' reach (most are) are touched
    /// by no evaluation trial simulated in full (random experts and starts)
    /// and by no posture of a 301 × 301 grid of the joint square, its edges
    /// and corners included.
    #[test]
    fn an_object_beyond_the_joints_reach_is_never_touched() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(23);
        let (mut proven, mut tried) = (0, 0);
        for case in 0..40 {
            let mut params = Params::default();
            params.arm.upper_length = uniform_in(&mut rng, 0.05, 2.0);
            params.arm.fore_length = uniform_in(&mut rng, 0.05, 2.0);
            let lo = uniform_in(&mut rng, -200.0, 90.0);
            let hi = lo + uniform_in(&mut rng, 30.0, 300.0);
            params.arm.joint_range_deg = [lo, hi];
            params.arm.start_deg = [(lo + hi) / 2.0; 2];
            params.evaluation.start = EvalStart::Random;
            // The arm alone (the objects are placed below).
            let geometry = Model::new(&params).geometry;
            for o in &mut params.objects {
                // A posture with one joint past the range by 5°–60°.
                let out = |rng: &mut Xoshiro256PlusPlus| {
                    let past = uniform_in(rng, 5.0, 60.0);
                    if uniform_in(rng, 0.0, 1.0) < 0.5 { lo - past } else { hi + past }
                };
                let inner = uniform_in(&mut rng, lo, hi);
                let posture = if uniform_in(&mut rng, 0.0, 1.0) < 0.5 {
                    [out(&mut rng), inner]
                } else {
                    [inner, out(&mut rng)]
                };
                let hand = geometry.forward(posture).1;
                o.r = uniform_in(&mut rng, 0.001, 0.05) * (params.arm.upper_length + params.arm.fore_length);
                (o.x, o.y) = (hand[0], hand[1]);
            }
            let model = Model::new(&params);
            let mut expert = Expert::default();
            for w in expert.actor.as_flattened_mut().iter_mut().chain(expert.bias.iter_mut()) {
                *w = uniform_in(&mut rng, -30.0, 30.0);
            }
            for (t, o) in params.objects.iter().enumerate() {
                tried += 1;
                if !model.unreachable[t] {
                    continue;
                }
                assert!(
                    !geometry.out_of_reach([o.x, o.y], o.r),
                    "case {case}: task {t} is within L1 + L2 + r"
                );
                proven += 1;
                assert_eq!(performance_of(&model, &expert, t, case, 3), 0.0, "case {case}, task {t}");
                for i in 0..=300 {
                    for j in 0..=300 {
                        let at = |k: i32| if k == 300 { hi } else { lo + (hi - lo) * f64::from(k) / 300.0 };
                        let hand = geometry.forward([at(i), at(j)]).1;
                        assert!(!inside(hand, [o.x, o.y], o.r), "case {case}: task {t} touched at {i}, {j}");
                    }
                }
            }
        }
        assert!(proven * 2 > tried, "only {proven} of {tried} objects proven out of reach");
    }

    /// The bound is tight: an object a little inside it is touched by the
    /// stretched arm aimed at it, and is simulated; in the default layout
    /// the shortcut skips the four impossible tasks: 4 and 5 are beyond
    /// L1 + L2 + r, 6 and 7 out of the joints' range.
    #[test]
    fn the_bound_is_tight_and_the_default_skips_the_impossible_tasks() {
        let model = Model::new(&Params::default());
        assert_eq!(model.unreachable, [false, false, false, false, true, true, true, true]);
        let lengths_only = |t: usize| model.geometry.out_of_reach(model.centres[t], model.radii[t]);
        assert_eq!(
            (0..8).map(lengths_only).collect::<Vec<_>>(),
            [false, false, false, false, true, true, false, false]
        );
        let mut params = Params::default();
        for (k, o) in params.objects.iter_mut().enumerate() {
            let angle = (10.0 + 20.0 * k as f64) * crate::model::kinematics::DEG;
            let d = (1.0 + o.r) * (1.0 - 1e-6);
            (o.x, o.y) = (d * libm::cos(angle), d * libm::sin(angle));
        }
        let model = Model::new(&params);
        for (t, o) in params.objects.iter().enumerate() {
            assert!(!model.unreachable[t], "task {t} is inside the bound");
            let aim = 10.0 + 20.0 * t as f64;
            assert!(inside(model.geometry.forward([aim, 180.0]).1, [o.x, o.y], o.r), "task {t}");
        }
    }

    /// An evaluation skips the draws of an unreachable task: the other
    /// tasks' performances are those of the same evaluation with that task
    /// simulated in full (each trial has its own stream).
    #[test]
    fn skipping_a_task_changes_no_other_task() {
        let model = Model::new(&Params::default());
        let mut experts = Experts::default();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        for w in experts.0.iter_mut().flat_map(|e| e.actor.as_flattened_mut().iter_mut()) {
            *w = uniform_in(&mut rng, -3.0, 3.0);
        }
        let selector = Selector { k: [0.0; MAX_TASKS], rule: SelectionRule::Softmax };
        let skipped = performances(&model, 9, 4, &experts, &selector);
        let mut full = [0.0; MAX_TASKS];
        for (t, p) in full.iter_mut().enumerate() {
            *p = performance_of(&model, &experts.0[t], t, 9, 4);
        }
        assert_eq!(skipped.map(f64::to_bits), full.map(f64::to_bits));
        assert!(full.iter().any(|&p| p > 0.0), "some task is touched");
    }
}
