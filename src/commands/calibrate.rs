//! `imsim calibrate`: the paper's difficulty estimate (docs/model.md §1). For each
//! reachable task, lone experts trained only on it; trials until their
//! evaluation reaches the criterion. Impossible tasks are checked by sampling
//! the joint square. Fails when the layout breaks docs/model.md §1's rule.

use crate::cli::CalibrateArgs;
use crate::config;
use crate::console::progress::{self, Feed};
use crate::error::{Error, Result};
use crate::runner::batch::History;
use crate::runner::threads;
use crate::runner::{self, Plan};
use imsim_systems::components::Model;
use imsim_systems::model::random::replication_seed;
use imsim_systems::params::TaskClass;
use imsim_systems::snapshot::Decoder;
use imsim_systems::spawn::{ReplicationInit, Role};

/// Joint-square samples per joint for the reachability check (0.25° apart
/// over the default range).
const REACH_SAMPLES: usize = 721;

/// One task's calibration.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskCalibration {
    /// Task index.
    pub task: usize,
    /// Declared class.
    pub class: TaskClass,
    /// Closest the hand gets to the object's edge (≤ 0: reachable).
    pub reach_margin: f64,
    /// Trials to criterion of each seed that reached it.
    pub trials: Vec<u64>,
    /// First-touch trial of each seed that touched.
    pub first_touch: Vec<u64>,
    /// Trials from first touch to criterion, per seed that reached it.
    pub learning: Vec<u64>,
    /// Seeds trained.
    pub seeds: u32,
}

impl TaskCalibration {
    /// Whether the sampled joint square reaches the object.
    pub fn reachable(&self) -> bool {
        self.reach_margin <= 0.0
    }

    /// Mean trials to criterion over the seeds that reached it.
    pub fn mean_trials(&self) -> Option<f64> {
        mean(&self.trials)
    }
}

fn mean(xs: &[u64]) -> Option<f64> {
    (!xs.is_empty()).then(|| xs.iter().sum::<u64>() as f64 / xs.len() as f64)
}

/// Runs the calibration, prints its table and checks docs/model.md §1's rule.
pub fn calibrate(args: &CalibrateArgs) -> Result<()> {
    let mut params = config::load(args.model.config.as_deref(), &args.model.sets)?;
    params.evaluation.every = args.eval_every;
    let threads = threads::init(args.model.threads);
    let model = Model::new(&params);
    let n = model.n_tasks;
    let margins: Vec<f64> = (0..n).map(|t| reach_margin(&model, t)).collect();

    let reachable = margins.iter().filter(|m| **m <= 0.0).count() as u64;
    crate::runner::memory::check(
        reachable.saturating_mul(u64::from(args.seeds)),
        args.model.group_size,
        threads,
    )?;
    let mut inits = Vec::new();
    for (task, margin) in margins.iter().enumerate() {
        if *margin > 0.0 {
            continue;
        }
        for k in 0..args.seeds {
            inits.push(ReplicationInit {
                id: inits.len() as u32,
                seed: replication_seed(args.model.seed, "lone-expert", task as f64, k),
                role: Role::LoneExpert(task as u8),
                trials: args.max_trials,
                stop_at_criterion: true,
            });
        }
    }
    let plan = Plan { group_size: args.model.group_size, threads, recording: Default::default() };
    let total = args.max_trials.saturating_mul(inits.len() as u64);
    let feed = Feed::new(inits.len() as u64, total, progress::stderr("calibrate")?);
    let sink = |r: std::ops::Range<usize>, _: Option<&mut Decoder>| Ok(History::new(r.len()));
    let ran = runner::run(&model, &inits, plan, None, sink, &feed, None);
    feed.finish();
    let Some(runner::RunOutput { outcomes, .. }) = ran?.done() else {
        unreachable!("a run without checkpoints is never interrupted");
    };

    let mut tasks: Vec<TaskCalibration> = (0..n)
        .map(|t| TaskCalibration {
            task: t,
            class: params.objects[t].class,
            reach_margin: margins[t],
            trials: Vec::new(),
            first_touch: Vec::new(),
            learning: Vec::new(),
            seeds: if margins[t] <= 0.0 { args.seeds } else { 0 },
        })
        .collect();
    for (init, o) in inits.iter().zip(&outcomes) {
        let Role::LoneExpert(task) = init.role else { continue };
        let cal = &mut tasks[task as usize];
        let first = o.first_touch[task as usize];
        if let Some(f) = first {
            cal.first_touch.push(f);
        }
        if let Some(t) = o.trials_to_criterion {
            cal.trials.push(t);
            cal.learning.push(t.saturating_sub(first.unwrap_or(0)));
        }
    }
    crate::out!("{}", calibration_table(&tasks, args));
    check_rule(&tasks, args.max_trials)
}

/// The smallest distance from the hand to the object's edge over a grid of
/// postures covering the joint square (negative or zero when it is reached).
pub fn reach_margin(model: &Model, task: usize) -> f64 {
    let g = &model.geometry;
    let step = (g.joint_max - g.joint_min) / (REACH_SAMPLES - 1) as f64;
    let [cx, cy] = model.centres[task];
    let mut best = f64::INFINITY;
    for i in 0..REACH_SAMPLES {
        for j in 0..REACH_SAMPLES {
            let angles = [g.joint_min + step * i as f64, g.joint_min + step * j as f64];
            let hand = g.forward(angles).1;
            let (dx, dy) = (hand[0] - cx, hand[1] - cy);
            let d = (dx * dx + dy * dy).sqrt();
            best = best.min(d);
        }
    }
    best - model.radii[task]
}

fn calibration_table(tasks: &[TaskCalibration], args: &CalibrateArgs) -> String {
    let mut s = format!(
        "lone experts: {} seeds per reachable task, evaluated every {} trials, at most {} trials\n",
        args.seeds, args.eval_every, args.max_trials
    );
    s.push_str(&format!(
        "{:>4}  {:<10}  {:>9}  {:>7}  {:>8}  {:>7}  {:>7}  {:>11}  {:>12}\n",
        "task", "class", "reachable", "reached", "mean", "min", "max", "first touch", "then learning"
    ));
    for t in tasks {
        let fmt = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.0}"));
        let reached = if t.reachable() { format!("{}/{}", t.trials.len(), t.seeds) } else { "-".into() };
        s.push_str(&format!(
            "{:>4}  {:<10}  {:>9}  {:>7}  {:>8}  {:>7}  {:>7}  {:>11}  {:>12}\n",
            t.task,
            t.class.name(),
            if t.reachable() { "yes".to_string() } else { format!("no ({:+.3})", t.reach_margin) },
            reached,
            fmt(t.mean_trials()),
            fmt(t.trials.iter().min().map(|&v| v as f64)),
            fmt(t.trials.iter().max().map(|&v| v as f64)),
            fmt(mean(&t.first_touch)),
            fmt(mean(&t.learning)),
        ));
    }
    s
}

/// docs/model.md §1: impossible tasks unreachable, learnable ones reached by every
/// seed, and every difficult task at least 3× slower (mean) than every easy one.
pub fn check_rule(tasks: &[TaskCalibration], max_trials: u64) -> Result<()> {
    let mut problems = Vec::new();
    for t in tasks {
        match (t.class, t.reachable()) {
            (TaskClass::Impossible, true) => {
                problems.push(format!("task {} is declared impossible but reachable", t.task))
            }
            (TaskClass::Impossible, false) => {}
            (_, false) => {
                problems.push(format!("task {} is declared {} but unreachable", t.task, t.class.name()))
            }
            (_, true) if (t.trials.len() as u32) < t.seeds => problems.push(format!(
                "task {} ({}): only {} of {} lone experts reached the criterion within {max_trials} trials",
                t.task,
                t.class.name(),
                t.trials.len(),
                t.seeds
            )),
            _ => {}
        }
    }
    let means =
        |class| tasks.iter().filter(move |t| t.class == class).filter_map(TaskCalibration::mean_trials);
    let slowest_easy = means(TaskClass::Easy).fold(f64::NAN, f64::max);
    let fastest_difficult = means(TaskClass::Difficult).fold(f64::NAN, f64::min);
    if fastest_difficult < 3.0 * slowest_easy {
        problems.push(format!(
            "the fastest difficult task takes {fastest_difficult:.0} trials, less than 3× the slowest easy task ({slowest_easy:.0})"
        ));
    }
    if problems.is_empty() {
        crate::outln!(
            "layout meets docs/model.md §1: difficult/easy = {:.1}× (fastest difficult mean / slowest easy mean)",
            fastest_difficult / slowest_easy
        );
        Ok(())
    } else {
        Err(Error::Check(format!("the layout breaks docs/model.md §1's rule: {}", problems.join("; "))))
    }
}
