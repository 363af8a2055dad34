//! `imsim experiment`: every cell of an experiment file (default: the paper's
//! matrix), its per-replication and per-cell results, and Figures 3–5.

use crate::cli::ExperimentArgs;
use crate::error::{Error, Result};
use crate::experiment::cells::{summarize, table, write_cells};
use crate::experiment::file::{self, Overriding};
use crate::experiment::{
    self, Experiment, FIG45_TRIALS, Progress, RepKey, learnable_tasks, open_logs, representatives,
};
use crate::results::{ReplicationResult, fault_error, write_atomic, write_csv};
use crate::{plot, threads};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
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

/// Runs the experiment and writes `replications.csv`, the figures, then
/// `cells.csv` (whose presence marks the directory finished).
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
    prepare_out_dir(&out, args.force)?;
    let threads = threads::init(args.threads);
    let file = ExperimentFile {
        imsim_version: env!("CARGO_PKG_VERSION"),
        command: "experiment",
        experiment: &experiment,
    };
    let json = serde_json::to_vec_pretty(&file)
        .map_err(|e| Error::Output(format!("cannot encode the experiment: {e}")))?;
    write_atomic(&out.join("experiment.json"), &json)?;

    let total = experiment.total_replications();
    let bar = bar(experiment.total_trials(), total);
    let start = Instant::now();
    let logs = open_logs(&out, &experiment);
    let (finished, logs) = experiment::run(
        &experiment,
        args.world_size,
        threads,
        FIG45_TRIALS,
        logs.as_deref(),
        &|p: Progress| {
            bar.set_position(p.trials);
            bar.set_message(format!("{}/{total} replications", p.replications));
        },
    );
    bar.finish_and_clear();
    for l in logs {
        l.finish()?;
    }
    let (rows, evals) = (finished.rows, finished.evals);
    let wall = start.elapsed().as_secs_f64();

    write_csv(&out, &rows, experiment.params.objects.len())?;
    let cells = summarize(&experiment, &rows);
    plot::fig3(&out.join("fig3.png"), &cells)?;
    let keys: Vec<RepKey> = rows.iter().map(RepKey::from).collect();
    let tasks = learnable_tasks(&experiment.params);
    for i in representatives(&keys) {
        let path = out.join(fig45_name(&keys[i]));
        plot::fig45(&path, &evals[i], &tasks, &fig45_title(&keys[i]), FIG45_TRIALS)?;
    }
    write_cells(&out, &cells)?;

    print!("{}", table(&cells));
    let steps: u64 = rows.iter().map(|r: &ReplicationResult| r.steps).sum();
    println!(
        "{total} replications in {} cells in {wall:.1} s on {threads} threads: {:.2} M training moves/s",
        cells.len(),
        steps as f64 / wall.max(1e-9) / 1e6
    );
    println!("results written to {}", out.display());
    fault_error(&rows, &out).map_or(Ok(()), Err)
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

/// Creates `dir`, refusing one that holds a finished experiment unless `force`.
fn prepare_out_dir(dir: &Path, force: bool) -> Result<()> {
    if dir.join("cells.csv").exists() && !force {
        return Err(Error::Input(format!(
            "{} already holds a finished experiment; pass --force to overwrite it or choose another --out",
            dir.display()
        )));
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| Error::Output(format!("cannot create output directory {}: {e}", dir.display())))
}
