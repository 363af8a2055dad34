//! Per-cell aggregation of an experiment's replications (`cells.csv`): how
//! many reached the criterion, the mean trials to criterion over those that
//! did and the mean final learnable performance over all, each with a seeded
//! 95% percentile bootstrap interval over replications.

use super::representatives::{RepKey, read_rep_keys};
use crate::error::{Error, Result};
use crate::experiment::{Cell, Experiment};
use crate::outdir::holds::{Holds, holds};
use crate::outdir::layout::{CELLS_CSV, REPLICATIONS_CSV, RESULTS_JSON, VARIANTS_CSV};
use crate::outdir::write_atomic;
use crate::report::stats::{MeanCi, RESAMPLES, bootstrap_mean};
use imsim_systems::Condition;
use imsim_systems::model::random::{fnv1a, replication_seed, splitmix64};
use std::path::Path;

/// The header of `cells.csv`. `ttc_*` summarise trials to criterion over the
/// replications that reached it (`reached` of `n`); `final_learnable_*`
/// summarise the final mean performance of the learnable tasks over all `n`.
pub const CELLS_HEADER: &str = "condition,predictor_lr,n,reached,trials,ttc_mean_reached,ttc_ci_low,ttc_ci_high,\
final_learnable_mean,final_learnable_ci_low,final_learnable_ci_high";

/// One cell's summary.
#[derive(Clone, Debug, PartialEq)]
pub struct CellSummary {
    /// Condition.
    pub condition: Condition,
    /// Predictor learning rate η_p.
    pub predictor_lr: f64,
    /// Replications.
    pub n: usize,
    /// Replications that reached the criterion.
    pub reached: usize,
    /// Run length in training trials.
    pub trials: u64,
    /// Trials to criterion over the replications that reached it.
    pub trials_to_criterion: Option<MeanCi>,
    /// Final mean learnable performance over all replications.
    pub final_learnable: Option<MeanCi>,
}

/// The bootstrap seed of statistic `stat` of cell (`condition`, `lr`) under
/// `master`: fixed by those alone.
pub fn bootstrap_seed(master: u64, condition: Condition, lr: f64, stat: &str) -> u64 {
    splitmix64(replication_seed(master, condition.name(), lr, u32::MAX) ^ fnv1a(stat))
}

/// Summarises one cell from its replications' keys (in replication order).
pub fn summarize_cell(master: u64, cell: &Cell, rows: &[&RepKey]) -> CellSummary {
    let (c, lr) = (cell.condition, cell.predictor_lr);
    let ttc: Vec<f64> = rows.iter().filter_map(|r| r.trials_to_criterion).map(|t| t as f64).collect();
    let perf: Vec<f64> = rows.iter().map(|r| r.final_learnable_mean).collect();
    CellSummary {
        condition: c,
        predictor_lr: lr,
        n: rows.len(),
        reached: ttc.len(),
        trials: cell.trials,
        trials_to_criterion: bootstrap_mean(
            &ttc,
            RESAMPLES,
            bootstrap_seed(master, c, lr, "trials_to_criterion"),
        ),
        final_learnable: bootstrap_mean(&perf, RESAMPLES, bootstrap_seed(master, c, lr, "final_learnable")),
    }
}

/// Summarises every cell of `experiment` from the keys of all its
/// replications (the rows of its `replications.csv`).
pub fn summarize(experiment: &Experiment, rows: &[RepKey]) -> Vec<CellSummary> {
    experiment
        .cells
        .iter()
        .map(|cell| {
            let mut of: Vec<&RepKey> = rows
                .iter()
                .filter(|r| r.condition == cell.condition && r.predictor_lr == cell.predictor_lr)
                .collect();
            of.sort_by_key(|r| r.replication);
            summarize_cell(experiment.seed, cell, &of)
        })
        .collect()
}

fn ci_cols(ci: &Option<MeanCi>) -> [String; 3] {
    match ci {
        Some(c) => [c.mean.to_string(), c.low.to_string(), c.high.to_string()],
        None => [String::new(), String::new(), String::new()],
    }
}

/// `cells.csv` as text (empty fields where a cell has no value).
pub fn cells_csv(cells: &[CellSummary]) -> String {
    let mut text = format!("{CELLS_HEADER}\n");
    for c in cells {
        let mut cols = vec![
            c.condition.name().to_string(),
            c.predictor_lr.to_string(),
            c.n.to_string(),
            c.reached.to_string(),
        ];
        cols.push(c.trials.to_string());
        cols.extend(ci_cols(&c.trials_to_criterion));
        cols.extend(ci_cols(&c.final_learnable));
        text.push_str(&cols.join(","));
        text.push('\n');
    }
    text
}

/// Writes `cells.csv` into `dir`.
pub fn write_cells(dir: &Path, cells: &[CellSummary]) -> Result<()> {
    write_atomic(&dir.join(CELLS_CSV), cells_csv(cells).as_bytes())
}

/// Reads a `cells.csv` written by [`write_cells`].
pub fn read_cells(path: &Path) -> Result<Vec<CellSummary>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::unreadable("", path, e))?;
    let name = path.display();
    let mut lines = text.lines();
    if lines.next() != Some(CELLS_HEADER) {
        return Err(Error::Input(format!("{name}: not a {CELLS_CSV} of this imsim (unexpected header)")));
    }
    lines
        .enumerate()
        .filter(|(_, l)| !l.is_empty())
        .map(|(i, line)| parse_cell(line).map_err(|e| Error::Input(format!("{name}: line {}: {e}", i + 2))))
        .collect()
}

/// The cell of the finished run in `dir` (`imsim run`, not one `--shard`
/// of it; `None` for anything else), summarised as `cells.csv` summarises
/// the same cell of an experiment with the run's master seed: a run is
/// one cell, and its replications are that cell's. imsim writes no cells
/// file for a run; the Python package's `.cells` of a run is this.
pub fn of_run(dir: &Path) -> Result<Option<CellSummary>> {
    if !matches!(holds(dir)?, Holds::Finished { file: RESULTS_JSON, .. }) {
        return Ok(None);
    }
    let path = dir.join(RESULTS_JSON);
    let text = std::fs::read_to_string(&path).map_err(|e| Error::unreadable("", &path, e))?;
    let bad = |what: &str| {
        Error::Input(format!("{}: no {what}: not a {RESULTS_JSON} of this imsim", path.display()))
    };
    let json: serde_json::Value = serde_json::from_str(&text).map_err(|_| bad("JSON"))?;
    let field = |key: &str| json.get(key).ok_or_else(|| bad(key));
    let number = |key: &str| field(key)?.as_u64().ok_or_else(|| bad(key));
    let mut rows = read_rep_keys(&dir.join(REPLICATIONS_CSV))?;
    rows.sort_by_key(|r| r.replication);
    let cell = Cell {
        condition: field("condition")?
            .as_str()
            .and_then(|c| c.parse().ok())
            .ok_or_else(|| bad("condition"))?,
        predictor_lr: field("predictor_lr")?.as_f64().ok_or_else(|| bad("predictor_lr"))?,
        replications: rows.len() as u32,
        trials: number("trials")?,
    };
    Ok(Some(summarize_cell(number("master_seed")?, &cell, &rows.iter().collect::<Vec<_>>())))
}

/// Reads a `variants.csv` (every variant's cells, a `variant` column
/// first) as each variant's cells, variants in order of first appearance.
pub fn read_variants(path: &Path) -> Result<Vec<(String, Vec<CellSummary>)>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::unreadable("", path, e))?;
    let name = path.display();
    let mut lines = text.lines();
    if lines.next() != Some(format!("variant,{CELLS_HEADER}").as_str()) {
        return Err(Error::Input(format!("{name}: not a {VARIANTS_CSV} of this imsim (unexpected header)")));
    }
    let mut variants: Vec<(String, Vec<CellSummary>)> = Vec::new();
    for (i, line) in lines.enumerate().filter(|(_, l)| !l.is_empty()) {
        let bad = |e: String| Error::Input(format!("{name}: line {}: {e}", i + 2));
        let (variant, cell) = line.split_once(',').ok_or_else(|| bad("no variant".into()))?;
        let cell = parse_cell(cell).map_err(bad)?;
        match variants.iter_mut().find(|(v, _)| v == variant) {
            Some((_, cells)) => cells.push(cell),
            None => variants.push((variant.to_string(), vec![cell])),
        }
    }
    Ok(variants)
}

fn parse_cell(line: &str) -> std::result::Result<CellSummary, String> {
    let f: Vec<&str> = line.split(',').collect();
    if f.len() != 11 {
        return Err(format!("expected 11 fields, got {}", f.len()));
    }
    let num = |s: &str, what: &str| s.parse::<f64>().map_err(|_| format!("{what} `{s}` is not a number"));
    let int = |s: &str, what: &str| s.parse::<u64>().map_err(|_| format!("{what} `{s}` is not a count"));
    let ci = |s: &[&str], what: &str| -> std::result::Result<Option<MeanCi>, String> {
        if s.iter().all(|x| x.is_empty()) {
            return Ok(None);
        }
        Ok(Some(MeanCi { mean: num(s[0], what)?, low: num(s[1], what)?, high: num(s[2], what)? }))
    };
    Ok(CellSummary {
        condition: f[0].parse()?,
        predictor_lr: num(f[1], "predictor_lr")?,
        n: int(f[2], "n")? as usize,
        reached: int(f[3], "reached")? as usize,
        trials: int(f[4], "trials")?,
        trials_to_criterion: ci(&f[5..8], "ttc")?,
        final_learnable: ci(&f[8..11], "final_learnable")?,
    })
}

/// The per-cell table printed at the end of an experiment.
pub fn table(cells: &[CellSummary]) -> String {
    let mut s = format!(
        "{:<8} {:>7} {:>8}  {:>28}  {:>22}\n",
        "cond", "η_p", "reached", "trials to 95% [95% CI]", "final perf [95% CI]"
    );
    for c in cells {
        let ttc = c
            .trials_to_criterion
            .map_or("-".to_string(), |t| format!("{:.0} [{:.0}, {:.0}]", t.mean, t.low, t.high));
        let perf = c
            .final_learnable
            .map_or("-".to_string(), |p| format!("{:.3} [{:.3}, {:.3}]", p.mean, p.low, p.high));
        s.push_str(&format!(
            "{:<8} {:>7} {:>8}  {:>28}  {:>22}\n",
            c.condition.name(),
            c.predictor_lr,
            format!("{}/{}", c.reached, c.n),
            ttc,
            perf
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(k: u32, ttc: Option<u64>, perf: f64) -> RepKey {
        RepKey {
            condition: Condition::Tp,
            predictor_lr: 0.05,
            replication: k,
            trials_to_criterion: ttc,
            final_learnable_mean: perf,
        }
    }

    const CELL: Cell = Cell { condition: Condition::Tp, predictor_lr: 0.05, replications: 3, trials: 1000 };

    #[test]
    fn a_cell_counts_reached_and_averages_over_the_right_replications() {
        let rows = [row(0, Some(400), 1.0), row(1, None, 0.5), row(2, Some(400), 0.75)];
        let s = summarize_cell(1, &CELL, &rows.iter().collect::<Vec<_>>());
        assert_eq!((s.n, s.reached, s.trials), (3, 2, 1000));
        // Both reached at 400: the interval collapses.
        assert_eq!(s.trials_to_criterion, Some(MeanCi { mean: 400.0, low: 400.0, high: 400.0 }));
        let p = s.final_learnable.unwrap();
        assert_eq!(p.mean, 0.75);
        assert!(p.low >= 0.5 && p.high <= 1.0 && p.low < p.high, "{p:?}");
    }

    #[test]
    fn a_cell_where_none_reached_has_no_trials_to_criterion() {
        let rows = [row(0, None, 0.5), row(1, None, 0.5)];
        let s = summarize_cell(1, &CELL, &rows.iter().collect::<Vec<_>>());
        assert_eq!((s.reached, s.trials_to_criterion), (0, None));
        assert_eq!(s.final_learnable, Some(MeanCi { mean: 0.5, low: 0.5, high: 0.5 }));
    }

    #[test]
    fn cells_csv_round_trips() {
        let rows = [row(0, Some(123), 0.9), row(1, None, 0.37), row(2, Some(4567), 0.99)];
        let a = summarize_cell(7, &CELL, &rows.iter().collect::<Vec<_>>());
        let none = summarize_cell(7, &CELL, &[&rows[1]]);
        let dir = std::env::temp_dir().join(format!("imsim-cells-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        write_cells(&dir, &[a.clone(), none.clone()]).unwrap();
        let text = std::fs::read_to_string(dir.join("cells.csv")).unwrap();
        assert!(text.lines().nth(2).unwrap().starts_with("tp,0.05,1,0,1000,,,,0.37,"), "{text}");
        assert_eq!(read_cells(&dir.join("cells.csv")).unwrap(), [a, none]);
        std::fs::write(dir.join("bad.csv"), format!("{CELLS_HEADER}\ntp,x,1,0,1,,,,1,1,1\n")).unwrap();
        let e = read_cells(&dir.join("bad.csv")).unwrap_err().to_string();
        assert!(e.ends_with("bad.csv: line 2: predictor_lr `x` is not a number"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
