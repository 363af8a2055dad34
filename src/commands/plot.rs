//! `imsim plot`: redraws an experiment's figures from the files in its
//! directory, a run's `curves.png` from its logs, or Figures 4–5 of one
//! replication from its MCAP log.

use crate::cli::PlotArgs;
use crate::error::{Error, Result};
use crate::log::LogIdentity;
use crate::log::replication_log_path;
use crate::outdir::layout::{
    CELLS_CSV, CURVES_PNG, FIG_VARIANTS_PNG, FIG3_PNG, MCAP_EXT, PNG_EXT, REPLICATIONS_CSV, RESULTS_JSON,
    VARIANTS_CSV, variant_dirs,
};
use crate::report::cells::{read_cells, read_variants};
use crate::report::representatives::{read_rep_keys, representatives};
use crate::report::{fig45, plot};
use imsim_systems::Params;
use serde::Deserialize;
use std::path::Path;

/// Redraws the figures of `args.path` (an experiment's or a run's directory, or a `.mcap` log).
pub fn plot(args: &PlotArgs) -> Result<()> {
    let path = &args.path;
    super::must_exist(path)?;
    if path.is_dir() {
        plot_dir(path)
    } else if path.extension().is_some_and(|e| e == MCAP_EXT) {
        let log = crate::log::read_log(path)?;
        let png = path.with_extension(PNG_EXT);
        fig45::replication_figure(&png, &log.params, &log.identity, &log.evals)?;
        crate::outln!("wrote {}", png.display());
        Ok(())
    } else {
        Err(Error::Input(format!(
            "{}: not an experiment directory or a .mcap log; give `imsim plot DIR` or `imsim plot FILE.mcap`",
            path.display()
        )))
    }
}

/// fig3 from `cells.csv`, then each condition's fig4-5 from its
/// representative replication's MCAP log; for an experiment with variants,
/// each variant's figures, then `fig-variants.png` (from `variants.csv`
/// alone when the variants' directories are not there); for a run,
/// `curves.png`.
fn plot_dir(dir: &Path) -> Result<()> {
    let variants = match dir.join(CELLS_CSV).exists() {
        true => Vec::new(),
        false => variant_dirs(dir),
    };
    if !variants.is_empty() {
        let mut summaries = Vec::new();
        for name in variants {
            let sub = crate::outdir::paths::child(dir, &name)?;
            plot_dir(&sub)?;
            summaries.push((name, read_cells(&sub.join(CELLS_CSV))?));
        }
        crate::report::draw_variants(dir, &summaries)?;
        crate::outln!("wrote {}", dir.join(FIG_VARIANTS_PNG).display());
        return Ok(());
    }
    if dir.join(RESULTS_JSON).exists() && !dir.join(CELLS_CSV).exists() {
        return plot_run(dir);
    }
    if dir.join(VARIANTS_CSV).exists() && !dir.join(CELLS_CSV).exists() {
        // The variants' summary alone (as docs/results/ keeps it).
        crate::report::draw_variants(dir, &read_variants(&dir.join(VARIANTS_CSV))?)?;
        crate::outln!("wrote {}", dir.join(FIG_VARIANTS_PNG).display());
        return Ok(());
    }
    let cells = read_cells(&dir.join(CELLS_CSV))?;
    let fig3 = dir.join(FIG3_PNG);
    plot::fig3(&fig3, &cells)?;
    crate::outln!("wrote {}", fig3.display());
    let keys = read_rep_keys(&dir.join(REPLICATIONS_CSV))?;
    for i in representatives(&keys) {
        let k = &keys[i];
        let log =
            crate::log::read_log(&replication_log_path(dir, k.condition, k.predictor_lr, k.replication))?;
        let png = dir.join(fig45::fig45_name(k));
        fig45::replication_figure(&png, &log.params, &log.identity, &log.evals)?;
        crate::outln!("wrote {}", png.display());
    }
    Ok(())
}

/// A run's `curves.png`, from its `results.json` (the model) and its
/// replications' logs.
fn plot_run(dir: &Path) -> Result<()> {
    let results = dir.join(RESULTS_JSON);
    let json = read_json(&results)?;
    let params = Params::deserialize(&json["params"])
        .map_err(|e| Error::Input(format!("{}: params: {e}", results.display())))?;
    let ids = Vec::<LogIdentity>::deserialize(&json["replications"])
        .map_err(|e| Error::Input(format!("{}: replications: {e}", results.display())))?;
    crate::report::curves::write_run(dir, &params, &ids)?;
    crate::outln!("wrote {}", dir.join(CURVES_PNG).display());
    Ok(())
}

/// An experiment directory's `experiment.json`, parsed.
fn read_json(path: &Path) -> Result<serde_json::Value> {
    let bytes = std::fs::read(path).map_err(|e| Error::unreadable("", path, e))?;
    serde_json::from_slice(&bytes).map_err(|e| Error::Input(format!("{}: invalid JSON: {e}", path.display())))
}
