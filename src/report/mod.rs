//! What an experiment writes once its replications are done (after a run,
//! and when `imsim merge` puts shards together): `experiment.json`, then,
//! once `replications.csv` is written, `fig3.png`, each condition's
//! `fig4-5-<condition>.png`, then `cells.csv` (whose presence marks the
//! directory finished); for an experiment with variants, `variants.csv` and
//! `fig-variants.png` over the variants' cells.

pub mod cells;
pub mod colours;
pub mod curves;
pub mod fig45;
pub mod plot;
pub mod representatives;
pub mod results;
pub mod stats;

use crate::error::{Error, Result};
use crate::experiment::Experiment;
use crate::log::{read_log, replication_log_path};
use crate::outdir::layout::{EXPERIMENT_JSON, FIG_VARIANTS_PNG, FIG3_PNG, VARIANTS_CSV};
use crate::outdir::write_atomic;
use cells::{CellSummary, cells_csv, summarize, write_cells};
use representatives::{RepKey, representatives};
use serde::Serialize;
use std::path::Path;

/// What `experiment.json` holds: the resolved experiment.
#[derive(Serialize)]
struct ExperimentFile<'a> {
    imsim_version: &'static str,
    command: &'static str,
    #[serde(flatten)]
    experiment: &'a Experiment,
}

/// Writes `experiment.json`: the resolved experiment.
pub fn write_experiment_json(dir: &Path, experiment: &Experiment) -> Result<()> {
    let file = ExperimentFile { imsim_version: env!("CARGO_PKG_VERSION"), command: "experiment", experiment };
    let json = serde_json::to_vec_pretty(&file)
        .map_err(|e| Error::Output(format!("cannot encode the experiment: {e}")))?;
    write_atomic(&dir.join(EXPERIMENT_JSON), &json)
}

/// Writes the report of one experiment without variants into `dir`, whose
/// `replications.csv` and logs are written: the figures, then `cells.csv`.
/// `rows` are the keys of its replications in [`Experiment::inits`] order;
/// each representative's Figures 4–5 are drawn from its MCAP log. Returns
/// the cells.
pub fn write(dir: &Path, experiment: &Experiment, rows: &[RepKey]) -> Result<Vec<CellSummary>> {
    let cells = summarize(experiment, rows);
    plot::fig3(&dir.join(FIG3_PNG), &cells)?;
    for i in representatives(rows) {
        let k = &rows[i];
        let log = read_log(&replication_log_path(dir, k.condition, k.predictor_lr, k.replication))?;
        fig45::replication_figure(
            &dir.join(fig45::fig45_name(k)),
            &experiment.params,
            &log.identity,
            &log.evals,
        )?;
    }
    write_cells(dir, &cells)?;
    Ok(cells)
}

/// Writes `fig-variants.png` (per condition, one bar per variant and η_p)
/// and then `variants.csv` (every variant's cells, a `variant` column
/// first), which marks the experiment finished.
pub fn write_variants(dir: &Path, summaries: &[(String, Vec<CellSummary>)]) -> Result<()> {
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
    draw_variants(dir, summaries)?;
    write_atomic(&dir.join(VARIANTS_CSV), text.as_bytes())
}

/// Draws `fig-variants.png` into `dir`: every variant's cells side by side,
/// grouped by condition.
pub fn draw_variants(dir: &Path, summaries: &[(String, Vec<CellSummary>)]) -> Result<()> {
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
    plot::bar_panels(&dir.join(FIG_VARIANTS_PNG), &cells, &labels, ("variant", "variant"), None).map(drop)
}
