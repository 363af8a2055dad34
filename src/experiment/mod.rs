//! An experiment: cells (condition × η_p, each with its replications and run
//! length) under one model configuration and master seed. Every cell's
//! replications go through the runner (`crate::runner`): groups of
//! `--group-size` replications, cells sharing groups, run side by side on the
//! worker threads; replication k of a cell is seeded exactly as in
//! `imsim run`, so its row does not depend on the grouping (docs/model.md §7).

pub mod cell;
pub mod file;
pub mod inits;

pub use cell::Cell;

use crate::console::progress::Feed;
use crate::error::{Error, Result};
use crate::log::{self, LogIdentity, LogLevel};
use crate::runner::batch::{Outcome, RecordSink, Recording};
use crate::runner::checkpoint::Checkpointing;
use crate::runner::watch::Watch;
use crate::runner::{self, GroupSink, Plan, Ran};
use imsim_systems::components::Model;
use imsim_systems::records::{EvalRecord, MoveRecord, TrialRecord};
use imsim_systems::snapshot::{Decoder, Encoder, SnapshotError};
use imsim_systems::{Condition, Params};
use inits::ExperimentInits;
use serde::{Deserialize, Serialize};
use std::ops::Range;
use std::path::Path;

/// Figures 4–5 show the first this many trials.
pub const FIG45_TRIALS: u64 = 150_000;

/// A resolved experiment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Experiment {
    /// Short name (the file's stem; `paper` for the embedded one).
    pub name: String,
    /// The name of the file it was read from, without its directory (so
    /// that `experiment.json` does not depend on how the path was spelled).
    pub source: String,
    /// Master seed.
    pub seed: u64,
    /// The model configuration, `[params]` and `--set` applied.
    pub params: Params,
    /// The cells, in file order (each `[[cells]]` entry expanded by η_p).
    pub cells: Vec<Cell>,
    /// Model variants: when present, every cell runs once under each
    /// variant's configuration (and not under `params` alone).
    pub variants: Vec<Variant>,
}

/// A named model configuration the whole matrix of cells runs under, e.g.
/// one touch probability ρ of the stochastic study. A replication's seed does
/// not depend on the variant: every variant sees the same random streams.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Variant {
    /// Name, also the variant's output directory.
    pub name: String,
    /// `[params]`, then the variant's `params`, then `--set`, over the default.
    pub params: Params,
}

impl Experiment {
    /// Every replication's init, made on demand: cells in order and
    /// replications by index within each.
    pub fn inits(&self) -> ExperimentInits {
        ExperimentInits::new(&self.cells, self.seed)
    }

    /// Training trials over all replications (saturating).
    pub fn total_trials(&self) -> u64 {
        self.cells
            .iter()
            .fold(0u64, |sum, c| sum.saturating_add(c.trials.saturating_mul(u64::from(c.replications))))
    }

    /// Checks everything an experiment file is checked for, for an
    /// experiment from elsewhere (a checkpoint manifest): valid parameters
    /// (base and every variant's), at least one cell, every cell's
    /// replications, run length and η_p in range (0 without a predictor),
    /// no cell twice, and variant names that are plain, distinct directory
    /// names. The first problem, as one line naming where it is.
    pub fn validate(&self) -> std::result::Result<(), String> {
        self.params.validate().map_err(|e| e.to_string())?;
        if self.cells.is_empty() {
            return Err("no cells".into());
        }
        for (i, c) in self.cells.iter().enumerate() {
            if c.replications == 0 {
                return Err(format!("cells[{i}]: replications must be >= 1, got 0"));
            }
            if c.trials == 0 || c.trials > crate::config::MAX_TRIALS {
                return Err(format!(
                    "cells[{i}]: trials must be in [1, {}], got {}",
                    crate::config::MAX_TRIALS,
                    c.trials
                ));
            }
            let lr = c.predictor_lr;
            c.condition.check_predictor_lr(&format!("cells[{i}].predictor_lr"), lr)?;
            if self.cells[..i].iter().any(|d| d.condition == c.condition && d.predictor_lr == lr) {
                return Err(format!("cells[{i}]: the cell ({}, η_p = {lr}) is listed twice", c.condition));
            }
        }
        for (i, v) in self.variants.iter().enumerate() {
            check_variant_name(&v.name).map_err(|why| format!("variants[{i}].name must be {why}"))?;
            if self.variants[..i].iter().any(|w| w.name == v.name) {
                return Err(format!("variants[{i}]: the name {:?} is used twice", v.name));
            }
            v.params.validate().map_err(|e| format!("variants[{i}] ({}): {e}", v.name))?;
        }
        Ok(())
    }

    /// The inits of the replications `range` of [`Experiment::inits`];
    /// an error if they are not all in the experiment.
    pub fn inits_within(&self, range: Range<usize>) -> Result<ExperimentInits> {
        if range.start > range.end || range.end > self.total_replications() {
            return Err(Error::Input(format!(
                "replications {range:?} are not all in the experiment's {}",
                self.total_replications()
            )));
        }
        Ok(self.inits().within(range))
    }

    /// Replications over all cells.
    pub fn total_replications(&self) -> usize {
        self.cells.iter().map(|c| c.replications as usize).sum()
    }

    /// The experiment as each variant runs it (the experiment itself when it
    /// has no variants): the variant's name and parameters, no variants.
    pub fn variant_runs(&self) -> Vec<(Option<String>, Experiment)> {
        if self.variants.is_empty() {
            return vec![(None, self.clone())];
        }
        self.variants
            .iter()
            .map(|v| {
                let name = format!("{}-{}", self.name, v.name);
                let run = Experiment { name, params: v.params.clone(), variants: Vec::new(), ..self.clone() };
                (Some(v.name.clone()), run)
            })
            .collect()
    }
}

/// Why `name` cannot name a variant (a directory under the output
/// directory), if it cannot: it must be a plain name ([`crate::outdir::paths::plain_name`])
/// of letters, digits, `.`, `_` and `-`.
pub fn check_variant_name(name: &str) -> std::result::Result<(), String> {
    crate::outdir::paths::plain_name(name)?;
    if !name.chars().all(|c| c.is_ascii_alphanumeric() || "._-".contains(c)) {
        return Err(format!(
            "letters, digits, '.', '_' or '-' (it names a directory), got {}",
            crate::console::print::quoted(name)
        ));
    }
    Ok(())
}

/// What an experiment's run returns: the final state of each replication
/// it ran, in [`Experiment::inits`] order (their evaluations are in their
/// logs, where the figures read them).
#[derive(Debug)]
pub struct ExperimentOutput {
    /// The final state of each replication (its row: `crate::report::results::experiment_rows`).
    pub outcomes: Vec<Outcome>,
}

/// What an experiment's [`run`] feeds besides its rows, each optional.
#[derive(Clone, Copy, Default)]
pub struct Hooks<'a> {
    /// The logs (one sink per group).
    pub logs: Option<&'a OpenLogs>,
    /// The checkpoints.
    pub checkpoints: Option<&'a Checkpointing>,
    /// The live view, which only reads (`crate::runner::watch`).
    pub watch: Option<&'a dyn Watch>,
}

/// Runs the replications `replications` of `experiment` (indices into
/// [`Experiment::inits`]; all of them for `0..total_replications()`, a
/// `--shard`'s share otherwise) through the runner: groups of at most
/// `group_size` consecutive replications (cells share groups) on `threads`
/// workers; feeds the [`Hooks`] (logs, checkpoints, the live view) and
/// `progress` from the workers. Neither the grouping, the thread count, the
/// live view nor an interruption and resume changes a result.
pub fn run(
    experiment: &Experiment,
    replications: Range<usize>,
    group_size: usize,
    threads: usize,
    hooks: Hooks<'_>,
    progress: &Feed,
) -> Result<Ran<ExperimentOutput>> {
    let Hooks { logs, checkpoints, watch } = hooks;
    let inits = experiment.inits_within(replications)?;
    let plan = Plan { group_size: group_size.max(1), threads, recording: Recording::default() };
    let make_sink = |range: Range<usize>, saved: Option<&mut Decoder>| {
        let mut sink = ExperimentSink { logs: None };
        match saved {
            None => sink.logs = logs.map(|open| open(range.clone(), None)).transpose()?,
            Some(d) => {
                let bad = |e: SnapshotError| {
                    Error::Input(format!("cannot resume the experiment: bad checkpoint ({e})"))
                };
                if d.bool().map_err(bad)? {
                    let open = logs.ok_or_else(|| {
                        Error::Input("cannot resume: the checkpoint has logs, the run none".into())
                    })?;
                    sink.logs = Some(open(range.clone(), Some(d))?);
                }
            }
        }
        Ok(sink)
    };
    let model = Model::new(&experiment.params);
    Ok(match runner::run(&model, &inits, plan, checkpoints, make_sink, progress, watch)? {
        Ran::Done(done) => Ran::Done(ExperimentOutput { outcomes: done.outcomes }),
        Ran::Interrupted(signal) => Ran::Interrupted(signal),
    })
}

/// One group's sink: its logs, if the run has them.
struct ExperimentSink {
    logs: Option<Box<dyn GroupSink>>,
}

impl RecordSink for ExperimentSink {
    fn eval(&mut self, index: usize, record: &EvalRecord) {
        if let Some(l) = self.logs.as_mut() {
            l.eval(index, record);
        }
    }

    fn trial(&mut self, index: usize, record: &TrialRecord) {
        if let Some(l) = self.logs.as_mut() {
            l.trial(index, record);
        }
    }

    fn movement(&mut self, index: usize, record: &MoveRecord) {
        if let Some(l) = self.logs.as_mut() {
            l.movement(index, record);
        }
    }

    fn end(&mut self, index: usize, posture: &MoveRecord) {
        if let Some(l) = self.logs.as_mut() {
            l.end(index, posture);
        }
    }
}

impl GroupSink for ExperimentSink {
    fn save(&mut self, e: &mut Encoder) -> Result<()> {
        e.bool(self.logs.is_some());
        self.logs.as_mut().map_or(Ok(()), |l| l.save(e))
    }

    fn close(&mut self, interrupted: Option<&str>) -> Result<()> {
        self.logs.as_mut().map_or(Ok(()), |l| l.close(interrupted))
    }
}

/// The learnable tasks (index and class) of a configuration, in task order.
pub fn learnable_tasks(params: &Params) -> Vec<(usize, imsim_systems::params::TaskClass)> {
    params
        .objects
        .iter()
        .enumerate()
        .filter(|(_, o)| o.class.learnable())
        .map(|(i, o)| (i, o.class))
        .collect()
}

/// The MCAP log hook of a [`run`] of the replications `replications` of
/// `experiment`: opens (or, given a checkpoint's state, resumes) the logs of
/// the group holding replications `range` (indices into `replications`) in `dir`,
/// one file per replication at [`crate::log::log_path`], level summary. The
/// log directories are created (and checked) now, so a directory that
/// cannot be written fails before anything runs.
pub fn open_logs(dir: &Path, experiment: &Experiment, replications: Range<usize>) -> Result<Box<OpenLogs>> {
    let inits = experiment.inits_within(replications)?;
    let cells: Vec<(Condition, f64)> =
        inits.cells().map(|c| (experiment.cells[c].condition, experiment.cells[c].predictor_lr)).collect();
    let all = experiment.cells.clone();
    let identity = move |i: usize| {
        let (c, init) = inits.cell_of(i);
        LogIdentity::of(all[c].condition, all[c].predictor_lr, &init)
    };
    let open =
        log::opener(dir.to_path_buf(), experiment.params.clone(), LogLevel::Summary, 1, &cells, identity)?;
    Ok(Box::new(move |range: Range<usize>, saved: Option<&mut Decoder>| {
        Ok(Box::new(open(range, saved)?) as Box<dyn GroupSink>)
    }))
}

/// Opens (or resumes from a checkpoint's state) the logs of the group
/// holding the replications of a range; they take indices local to the group.
pub type OpenLogs = dyn Fn(Range<usize>, Option<&mut Decoder>) -> Result<Box<dyn GroupSink>> + Sync;
