//! The experiment file: shared settings, `[[cells]]` and `[params]`, read
//! key by key so that every rejection is one line naming the file and key.

use super::{Cell, Experiment, Variant};
use crate::config::{self, Overrides, one_line, unknown_key_among};
use crate::error::{ConfigError, Error, Problem, Result};
use imsim_systems::Condition;
use imsim_systems::params::check_predictor_lr;
use serde::de::DeserializeOwned;
use std::path::Path;
use toml::Table;

/// The paper's experiment (docs/model.md §6), embedded: what `imsim experiment` runs
/// without a file.
pub const PAPER_TOML: &str = include_str!("../../experiments/paper.toml");

/// The name the embedded experiment goes by in messages and paths.
pub const PAPER_NAME: &str = "paper";

const TOP_KEYS: [&str; 7] =
    ["seed", "trials", "replications", "predictor_lrs", "cells", "params", "variants"];
const VARIANT_KEYS: [&str; 2] = ["name", "params"];
const CELL_KEYS: [&str; 4] = ["condition", "predictor_lrs", "replications", "trials"];

/// What the command line may override in a loaded experiment.
#[derive(Clone, Debug, Default)]
pub struct Overriding {
    /// `--seed`: the master seed.
    pub seed: Option<u64>,
    /// `--trials`: every cell's run length.
    pub trials: Option<u64>,
    /// `--replications`: every cell's replication count.
    pub replications: Option<u32>,
    /// `--set key=value`: model keys, applied after `[params]`.
    pub sets: Vec<String>,
}

/// Reads the experiment file at `path`, or the embedded paper experiment.
pub fn load(path: Option<&Path>, overriding: &Overriding) -> Result<Experiment> {
    match path {
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| Error::unreadable("experiment", p, e))?;
            let stem = p.file_stem().and_then(|s| s.to_str()).unwrap_or("experiment");
            let mut experiment = parse(&text, &p.display().to_string(), stem, overriding)?;
            // The file's name only: how its path was spelled (`./e.toml`,
            // `e.toml`, an absolute path) is not part of the experiment, and
            // no file a job writes may depend on it.
            experiment.source = p.file_name().map_or(String::new(), |n| n.to_string_lossy().into_owned());
            Ok(experiment)
        }
        None => parse(PAPER_TOML, "the embedded paper.toml", PAPER_NAME, overriding),
    }
}

/// Reads the experiment file at `path` as if it were named `source`
/// (`experiment --source`): errors and `experiment.json` say `source`, and
/// its stem is the experiment's name.
pub fn load_as(path: &Path, source: &str, overriding: &Overriding) -> Result<Experiment> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::unreadable("experiment", path, e))?;
    let stem = Path::new(source).file_stem().and_then(|s| s.to_str()).unwrap_or("experiment");
    parse(&text, source, stem, overriding)
}

/// Parses an experiment from `text`; `source` names it in errors and `name`
/// is its short name (the file stem).
pub fn parse(text: &str, source: &str, name: &str, overriding: &Overriding) -> Result<Experiment> {
    let mut top = config::parse_table(text, source)?;
    let at = Keys { source, at: String::new() };
    let seed = overriding.seed.or(at.take(&mut top, "seed")?).unwrap_or(1);
    let trials: Option<u64> = at.take(&mut top, "trials")?;
    let replications: Option<u32> = at.take(&mut top, "replications")?;
    let shared_lrs: Option<Vec<f64>> = at.take(&mut top, "predictor_lrs")?;
    let entries: Option<Vec<Table>> = at.take(&mut top, "cells")?;
    let params_table: Option<Table> = at.take(&mut top, "params")?;
    let variant_entries: Option<Vec<Table>> = at.take(&mut top, "variants")?;
    at.reject_rest(&top, &TOP_KEYS)?;

    let overrides = Overrides {
        table: params_table.unwrap_or_default(),
        source: source.to_string(),
        prefix: "params".into(),
    };
    let params = config::load_with(std::slice::from_ref(&overrides), &overriding.sets)?;
    let mut variants: Vec<Variant> = Vec::new();
    for (i, mut entry) in variant_entries.unwrap_or_default().into_iter().enumerate() {
        let at = Keys { source, at: format!("variants[{i}].") };
        let name: String = at.take(&mut entry, "name")?.ok_or_else(|| {
            Error::Input(format!("{source}: variants[{i}] needs a name, e.g. name = \"rho-0.7\""))
        })?;
        super::check_variant_name(&name)
            .map_err(|why| Error::Input(format!("{source}: variants[{i}].name must be {why}")))?;
        if variants.iter().any(|v| v.name == name) {
            return Err(Error::Input(format!("{source}: variants[{i}]: the name {name:?} is used twice")));
        }
        let table: Option<Table> = at.take(&mut entry, "params")?;
        at.reject_rest(&entry, &VARIANT_KEYS)?;
        let layer = Overrides {
            table: table.unwrap_or_default(),
            source: source.to_string(),
            prefix: format!("variants[{i}].params"),
        };
        // A value out of range names the variant it is wrong in.
        let params = config::load_with(&[overrides.clone(), layer], &overriding.sets)
            .map_err(|e| e.in_variant(i, &name))?;
        variants.push(Variant { name, params });
    }

    let entries = entries.unwrap_or_default();
    if entries.is_empty() {
        return Err(Error::Input(format!(
            "{source}: no [[cells]]: add at least one, e.g. condition = \"tp\""
        )));
    }
    let mut cells: Vec<Cell> = Vec::new();
    for (i, mut entry) in entries.into_iter().enumerate() {
        let at = Keys { source, at: format!("cells[{i}].") };
        let condition: String = at.take(&mut entry, "condition")?.ok_or_else(|| {
            Error::Input(format!("{source}: cells[{i}] needs a condition, e.g. condition = \"tp\""))
        })?;
        // Parsed by name (serde would call a bad one an "unknown variant",
        // and a variant is something else here).
        let condition: Condition = condition
            .parse()
            .map_err(|e: String| Error::Input(format!("{source}: cells[{i}].condition: {e}")))?;
        let lrs: Option<Vec<f64>> = at.take(&mut entry, "predictor_lrs")?;
        let reps: Option<u32> = at.take(&mut entry, "replications")?;
        let cell_trials: Option<u64> = at.take(&mut entry, "trials")?;
        at.reject_rest(&entry, &CELL_KEYS)?;

        let lrs = if condition.has_predictor() {
            let (lrs, key) = match (lrs, &shared_lrs) {
                (Some(l), _) => (l, format!("cells[{i}].predictor_lrs")),
                (None, Some(l)) => (l.clone(), "predictor_lrs".to_string()),
                (None, None) => (vec![params.predictor.lr], "params.predictor.lr".to_string()),
            };
            if lrs.is_empty() {
                return Err(Error::Input(format!("{source}: {key} is empty; give at least one η_p")));
            }
            for &lr in &lrs {
                check_predictor_lr(&key, lr).map_err(|why| Error::Input(format!("{source}: {why}")))?;
            }
            // −0 is 0: the same seeds, results and directory.
            lrs.into_iter().map(|l| if l == 0.0 { 0.0 } else { l }).collect()
        } else {
            vec![0.0]
        };
        let replications = overriding.replications.or(reps).or(replications).ok_or_else(|| {
            Error::Input(format!(
                "{source}: no replications for cells[{i}]: set `replications` at the top or in the cell"
            ))
        })?;
        let trials = overriding.trials.or(cell_trials).or(trials).ok_or_else(|| {
            Error::Input(format!(
                "{source}: no trials for cells[{i}]: set `trials` at the top or in the cell"
            ))
        })?;
        if replications == 0 {
            return Err(Error::Input(format!("{source}: cells[{i}]: replications must be >= 1, got 0")));
        }
        if trials == 0 {
            return Err(Error::Input(format!("{source}: cells[{i}]: trials must be >= 1, got 0")));
        }
        for lr in lrs {
            if let Some(dup) = cells.iter().find(|c| c.condition == condition && c.predictor_lr == lr) {
                return Err(Error::Input(format!(
                    "{source}: cells[{i}]: the cell ({condition}, η_p = {}) is listed twice",
                    dup.predictor_lr
                )));
            }
            cells.push(Cell { condition, predictor_lr: lr, replications, trials });
        }
    }
    let experiment =
        Experiment { name: name.to_string(), source: source.to_string(), seed, params, cells, variants };
    // What a checkpoint manifest's experiment goes through too (no-op for a file read here).
    experiment.validate().map_err(|e| Error::Input(format!("{source}: {e}")))?;
    Ok(experiment)
}

/// Reads typed keys out of one table, naming the file and key path in errors.
struct Keys<'a> {
    source: &'a str,
    at: String,
}

impl Keys<'_> {
    /// Removes `key` from `table` and converts it, if present.
    fn take<T: DeserializeOwned>(&self, table: &mut Table, key: &str) -> Result<Option<T>> {
        let Some(value) = table.remove(key) else { return Ok(None) };
        let kind = value.type_str();
        T::deserialize(value).map(Some).map_err(|e| {
            let key = format!("{}{key}", self.at);
            let problem = Problem::Type { key, message: one_line(&e.to_string()), got: kind.to_string() };
            ConfigError::new(self.source, problem).into()
        })
    }

    /// Rejects any key left in `table` (none of `known`).
    fn reject_rest(&self, table: &Table, known: &[&str]) -> Result<()> {
        match table.keys().next() {
            None => Ok(()),
            Some(key) => {
                Err(unknown_key_among(self.source, &format!("{}{key}", self.at), key, known.iter().copied()))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse_text(text: &str) -> Result<Experiment> {
        parse(text, "x.toml", "x", &Overriding::default())
    }

    fn err(text: &str) -> String {
        let e = parse_text(text).unwrap_err().to_string();
        assert!(!e.contains('\n'), "one line: {e}");
        e
    }

    #[test]
    fn the_embedded_paper_experiment_is_the_spec_matrix() {
        let e = load(None, &Overriding::default()).unwrap();
        assert_eq!(e.seed, 1);
        assert_eq!(e.cells.len(), 26, "5 conditions × 5 η_p, and one random cell");
        let conditions: Vec<&str> = e.cells.iter().step_by(5).map(|c| c.condition.name()).collect();
        assert_eq!(conditions, ["sap", "sp", "sap-td", "sp-td", "tp", "random"]);
        assert_eq!((e.cells[25].predictor_lr, e.cells[25].replications), (0.0, 20));
        let lrs: Vec<f64> = e.cells[..5].iter().map(|c| c.predictor_lr).collect();
        assert_eq!(lrs, [0.005, 0.01, 0.02, 0.05, 0.1]);
        assert!(e.cells.iter().all(|c| c.replications == 20 && c.trials == 400_000));
        assert_eq!(e.params, imsim_systems::Params::default());
    }

    #[test]
    fn cells_override_shared_settings_and_random_has_no_lr() {
        let e = parse_text(
            "trials = 100\nreplications = 2\npredictor_lrs = [0.1]\n\
             [[cells]]\ncondition = \"tp\"\npredictor_lrs = [0.01, 0.02]\ntrials = 50\n\
             [[cells]]\ncondition = \"random\"\npredictor_lrs = [0.3]\nreplications = 3\n\
             [[cells]]\ncondition = \"sp\"\n\
             [params]\nselector.tau = 0.02\n",
        )
        .unwrap();
        let cells: Vec<(Condition, f64, u32, u64)> =
            e.cells.iter().map(|c| (c.condition, c.predictor_lr, c.replications, c.trials)).collect();
        assert_eq!(
            cells,
            [
                (Condition::Tp, 0.01, 2, 50),
                (Condition::Tp, 0.02, 2, 50),
                (Condition::Random, 0.0, 3, 100),
                (Condition::Sp, 0.1, 2, 100),
            ]
        );
        assert_eq!(e.params.selector.tau, 0.02);
        let o = Overriding { trials: Some(7), sets: vec!["selector.tau=0.5".into()], ..Default::default() };
        let e =
            parse("trials = 100\nreplications = 1\n[[cells]]\ncondition = \"tp\"\n", "y", "y", &o).unwrap();
        assert_eq!((e.cells[0].trials, e.cells[0].predictor_lr, e.params.selector.tau), (7, 0.05, 0.5));
    }

    #[test]
    fn bad_files_are_one_line_errors_naming_file_and_key() {
        let base = "trials = 10\nreplications = 1\n";
        let cases = [
            (
                "seeds = 1\n[[cells]]\ncondition = \"tp\"",
                "x.toml: unknown key `seeds` (did you mean `seed`?)",
            ),
            ("[[cells]]\nconditon = \"tp\"", "x.toml: cells[0] needs a condition"),
            (
                "[[cells]]\ncondition = \"tp\"\nconditon = 1",
                "x.toml: unknown key `cells[0].conditon` (did you mean `cells[0].condition`?)",
            ),
            ("[[cells]]\ncondition = \"tpx\"", "x.toml: cells[0].condition: unknown condition 'tpx'"),
            ("[[cells]]\ncondition = \"tp\"\ntrials = -3", "x.toml: cells[0].trials: "),
            ("[[cells]]\ncondition = \"tp\"\ntrials = 0", "x.toml: cells[0]: trials must be >= 1, got 0"),
            ("[[cells]]\ncondition = \"tp\"\npredictor_lrs = []", "x.toml: cells[0].predictor_lrs is empty"),
            ("[[cells]]\ncondition = \"tp\"\npredictor_lrs = [-1.0]", "must be in [0, 1], got -1"),
            (
                "[[cells]]\ncondition = \"tp\"\n[[cells]]\ncondition = \"tp\"",
                "cells[1]: the cell (tp, η_p = 0.05) is listed twice",
            ),
            (
                "[[cells]]\ncondition = \"tp\"\n[params]\nexpert.rbf_sigma = 7.0",
                "x.toml: unknown key `params.expert.rbf_sigma` (did you mean `params.expert.rbf_sigma_deg`?)",
            ),
            (
                "[[cells]]\ncondition = \"tp\"\n[params]\nselector.tau = 0",
                "x.toml: selector.tau must be > 0, got 0",
            ),
            ("", "x.toml: no [[cells]]"),
            ("[[cells]]\ncondition = \"tp\"\n[[variants]]\nparams = {}", "x.toml: variants[0] needs a name"),
            (
                "[[cells]]\ncondition = \"tp\"\n[[variants]]\nname = \"a/b\"",
                "variants[0].name must be a plain name without '/'",
            ),
            (
                "[[cells]]\ncondition = \"tp\"\n[[variants]]\nname = \"..\"",
                "x.toml: variants[0].name must be a plain name, not \"..\"",
            ),
            (
                "[[cells]]\ncondition = \"tp\"\n[[variants]]\nname = \".\"",
                "variants[0].name must be a plain name",
            ),
            ("[[cells]]\ncondition = \"tp\"\n[[variants]]\nname = \"\"", "variants[0].name must be a name"),
            (
                "[[cells]]\ncondition = \"tp\"\npredictor_lrs = [1e308]",
                "cells[0].predictor_lrs must be in [0, 1], got 1e308",
            ),
            (
                "[[cells]]\ncondition = \"tp\"\n[[variants]]\nname = \"v\"\nparams = { selector.taux = 1 }",
                "x.toml: unknown key `variants[0].params.selector.taux` (did you mean `variants[0].params.selector.tau`?)",
            ),
            (
                "[[cells]]\ncondition = \"tp\"\n[[variants]]\nname = \"v\"\nparams = { environment.touch_probability = 2 }",
                "x.toml: variants[0] (v): environment.touch_probability must be in [0, 1], got 2",
            ),
            ("[[cells]\n", "x.toml: invalid TOML at line 3"),
            ("cells = 3", "x.toml: cells: "),
        ];
        for (text, expected) in cases {
            let e = err(&format!("{base}{text}"));
            assert!(e.contains(expected), "{text:?}: {e}");
        }
        let e = err("[[cells]]\ncondition = \"tp\"\n");
        assert!(e.contains("no replications for cells[0]"), "{e}");
    }
}
