//! `imsim experiment`: every cell of an experiment file (default: the paper's
//! matrix), its per-replication and per-cell results, and Figures 3–5.

use crate::checkpoint::{self, Checkpointing};
use crate::cli::ExperimentArgs;
use crate::commands::resume::Job;
use crate::commands::run::{interrupted, kept, refuse_interrupted};
use crate::error::{Error, Result};
use crate::experiment::cells::{CellSummary, cells_csv, read_cells, summarize, table, write_cells};
use crate::experiment::file::{self, Overriding};
use crate::experiment::{
    self, Experiment, FIG45_TRIALS, Progress, RepKey, learnable_tasks, open_logs, representatives,
};
use crate::lock::OutputLock;
use crate::results::{ReplicationResult, fault_error, prepare_out_dir, write_atomic, write_csv};
use crate::{interrupt, memory, paths, plot, threads};
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What `experiment.json` holds: the resolved experiment.
#[derive(Serialize)]
struct ExperimentFile<'a> {
    imsim_version: &'static str,
    command: &'static str,
    #[serde(flatten)]
    experiment: &'a Experiment,
}

/// A resolved `imsim experiment`, as the checkpoint manifest stores it for
/// `imsim resume`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExperimentJob {
    /// The experiment, every override applied.
    pub experiment: Experiment,
    /// Replications per world (a checkpoint holds whole worlds).
    pub world_size: usize,
    /// `--checkpoint-every`.
    pub checkpoint_every: u64,
}

/// Runs the experiment: every cell (under each variant, if the file has
/// variants, each into its own sub-directory), then the summaries.
pub fn experiment(args: &ExperimentArgs) -> Result<()> {
    let overriding = Overriding {
        seed: args.seed,
        trials: args.trials,
        replications: args.replications,
        sets: args.sets.clone(),
    };
    let experiment = file::load(args.file.as_deref(), &overriding)?;
    let out = args.out.clone().unwrap_or_else(|| {
        PathBuf::from(format!("out/experiment-{}-seed-{}", experiment.name, experiment.seed))
    });
    let marker = if experiment.variants.is_empty() { "cells.csv" } else { "variants.csv" };
    let job = ExperimentJob {
        experiment,
        world_size: args.world_size,
        checkpoint_every: args.checkpoints.checkpoint_every,
    };
    memory::check_job(&Job::Experiment(job.clone()), args.threads)?;
    let _lock = OutputLock::acquire(&out)?;
    prepare_out_dir(&out, marker, args.force)?;
    refuse_interrupted(&out, args.force)?;
    if args.force {
        checkpoint::remove(&checkpoint::dir_of(&out))?;
        for (name, _) in job.experiment.variant_runs() {
            let dir = name.map_or_else(|| Ok(out.clone()), |n| paths::child(&out, &n))?;
            checkpoint::remove(&checkpoint::dir_of(&dir))?;
            std::fs::remove_file(dir.join("cells.csv")).or_else(|e| match e.kind() {
                std::io::ErrorKind::NotFound => Ok(()),
                _ => Err(Error::Output(format!("cannot remove old results in {}: {e}", dir.display()))),
            })?;
        }
    }
    checkpoint::write_manifest(&checkpoint::dir_of(&out), &Job::Experiment(job.clone()))?;
    execute(&job, &out, args.threads, false, args.checkpoints.halt_after)
}

/// Runs (or, with `resume`, continues from its checkpoints) a resolved
/// experiment into `out`. A variant whose `cells.csv` is written is done and
/// is not run again on resume.
pub fn execute(
    job: &ExperimentJob,
    out: &Path,
    threads: Option<u32>,
    resume: bool,
    halt_after: Option<u64>,
) -> Result<()> {
    let threads = threads::init(threads);
    let experiment = &job.experiment;
    let hash = checkpoint::job_hash(&Job::Experiment(job.clone()));
    let ctx = Context { job, out, threads, resume, halt_after, hash };
    let result = if experiment.variants.is_empty() {
        run_one(experiment, out, &ctx).map(|(_, fault)| fault)
    } else {
        run_variants(out, &ctx)
    };
    let fault = result?;
    checkpoint::remove(&checkpoint::dir_of(out))?;
    fault.map_or(Ok(()), Err)
}

/// What every variant's run shares.
struct Context<'a> {
    job: &'a ExperimentJob,
    /// The experiment's output directory (what `imsim resume` takes).
    out: &'a Path,
    threads: usize,
    resume: bool,
    halt_after: Option<u64>,
    /// The job's [`checkpoint::job_hash`].
    hash: u64,
}

fn run_variants(out: &Path, ctx: &Context) -> Result<Option<Error>> {
    let experiment = &ctx.job.experiment;
    write_experiment_json(out, experiment)?;
    let mut summaries = Vec::new();
    let mut first_fault = None;
    for (name, run) in experiment.variant_runs() {
        let name = name.unwrap_or_default();
        let dir = paths::child(out, &name)?;
        if ctx.resume && dir.join("cells.csv").exists() && !checkpoint::dir_of(&dir).exists() {
            crate::outln!("variant {name}: done before the interruption");
            summaries.push((name, read_cells(&dir.join("cells.csv"))?));
            continue;
        }
        crate::outln!("variant {name}:");
        prepare_out_dir(&dir, "cells.csv", true)?;
        let (cells, fault) = run_one(&run, &dir, ctx)?;
        checkpoint::remove(&checkpoint::dir_of(&dir))?;
        first_fault = first_fault.or(fault);
        summaries.push((name, cells));
    }
    write_variants(out, &summaries)?;
    Ok(first_fault)
}

/// Writes `experiment.json`: the resolved experiment.
fn write_experiment_json(dir: &Path, experiment: &Experiment) -> Result<()> {
    let file = ExperimentFile { imsim_version: env!("CARGO_PKG_VERSION"), command: "experiment", experiment };
    let json = serde_json::to_vec_pretty(&file)
        .map_err(|e| Error::Output(format!("cannot encode the experiment: {e}")))?;
    write_atomic(&dir.join("experiment.json"), &json)
}

/// Writes `variants.csv` (every variant's cells, a `variant` column first)
/// and `fig-variants.png` (per condition, one bar per variant and η_p).
fn write_variants(dir: &Path, summaries: &[(String, Vec<CellSummary>)]) -> Result<()> {
    let mut text = String::new();
    for (i, (name, cells)) in summaries.iter().enumerate() {
        for (j, line) in cells_csv(cells).lines().enumerate() {
            match (i, j) {
                (0, 0) => text.push_str(&format!("variant,{line}\n")),
                (_, 0) => {}
                _ => text.push_str(&format!("{name},{line}\n")),
            }
        }
    }
    write_atomic(&dir.join("variants.csv"), text.as_bytes())?;
    let mut cells = Vec::new();
    let mut labels = Vec::new();
    for (name, of) in summaries {
        for c in of {
            let lr = if of.iter().filter(|o| o.condition == c.condition).count() > 1 {
                format!(" η={}", c.predictor_lr)
            } else {
                String::new()
            };
            labels.push(format!("{name}{lr}"));
            cells.push(c.clone());
        }
    }
    // Group the bars by condition, variants in file order within each.
    let mut order: Vec<usize> = (0..cells.len()).collect();
    let first_of = |i: usize| cells.iter().position(|c| c.condition == cells[i].condition).unwrap_or(i);
    order.sort_by_key(|&i| (first_of(i), i));
    let cells: Vec<CellSummary> = order.iter().map(|&i| cells[i].clone()).collect();
    let labels: Vec<String> = order.iter().map(|&i| labels[i].clone()).collect();
    plot::bar_panels(&dir.join("fig-variants.png"), &cells, &labels, "variant", None)?;
    crate::outln!("variants summarised in {}", dir.join("variants.csv").display());
    Ok(())
}

/// Runs one experiment (no variants) into `out`: `experiment.json`,
/// `replications.csv`, the figures, then `cells.csv` (whose presence marks
/// the directory finished). Returns the cells and, if some replications
/// stopped on a non-finite value, the error to report once all is written.
fn run_one(experiment: &Experiment, out: &Path, ctx: &Context) -> Result<(Vec<CellSummary>, Option<Error>)> {
    write_experiment_json(out, experiment)?;
    let total = experiment.total_replications();
    let bar = bar(experiment.total_trials(), total);
    let start = Instant::now();
    let logs = open_logs(out, experiment)?;
    let checkpoints = Checkpointing {
        dir: checkpoint::dir_of(out),
        every: ctx.job.checkpoint_every,
        resume: ctx.resume,
        halt_after: ctx.halt_after,
        job: ctx.hash,
    };
    interrupt::install();
    let finished = experiment::run(
        experiment,
        ctx.job.world_size,
        ctx.threads,
        FIG45_TRIALS,
        Some(&*logs),
        Some(&checkpoints),
        &|p: Progress| {
            bar.set_position(p.trials);
            bar.set_message(format!("{}/{total} replications", p.replications));
        },
    );
    bar.finish_and_clear();
    let Some(finished) = finished.map_err(|e| kept(e, ctx.out))? else {
        let signal = interrupt::requested().unwrap_or(signal_hook::consts::SIGINT);
        return Err(interrupted(signal, ctx.out));
    };
    let (rows, evals) = (finished.rows, finished.evals);
    let wall = start.elapsed().as_secs_f64();

    write_csv(out, &rows, experiment.params.objects.len())?;
    let cells = summarize(experiment, &rows);
    plot::fig3(&out.join("fig3.png"), &cells)?;
    let keys: Vec<RepKey> = rows.iter().map(RepKey::from).collect();
    let tasks = learnable_tasks(&experiment.params);
    for i in representatives(&keys) {
        let path = out.join(fig45_name(&keys[i]));
        plot::fig45(&path, &evals[i], &tasks, &fig45_title(&keys[i]), FIG45_TRIALS)?;
    }
    write_cells(out, &cells)?;

    crate::out!("{}", table(&cells));
    let steps: u64 = rows.iter().map(|r: &ReplicationResult| r.steps).sum();
    crate::outln!(
        "{total} replications in {} cells in {wall:.1} s on {} threads: {:.2} M training moves/s",
        cells.len(),
        ctx.threads,
        steps as f64 / wall.max(1e-9) / 1e6
    );
    crate::outln!("results written to {}", out.display());
    Ok((cells, fault_error(&rows, out)))
}

/// One bar over every training trial of the experiment, with the
/// replications done; hidden when stderr is not a terminal.
fn bar(trials: u64, replications: usize) -> ProgressBar {
    let bar = ProgressBar::new(trials);
    if let Ok(style) = ProgressStyle::with_template(
        "experiment {bar:40} {msg}  {human_pos}/{human_len} trials  {per_sec}  eta {eta}",
    ) {
        bar.set_style(style);
    }
    bar.set_message(format!("0/{replications} replications"));
    bar
}

/// The file name of a representative replication's Figures 4–5.
pub fn fig45_name(key: &RepKey) -> String {
    format!("fig4-5-{}.png", key.condition.name())
}

/// The title of a representative replication's Figures 4–5.
pub fn fig45_title(key: &RepKey) -> String {
    let outcome = key.trials_to_criterion.map_or_else(
        || format!("95% not reached (final {:.2})", key.final_learnable_mean),
        |t| format!("95% at {t} trials"),
    );
    format!("{}, η = {}, replication {}: {outcome}", key.condition.name(), key.predictor_lr, key.replication)
}
