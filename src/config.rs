//! Loading the model configuration: the embedded default (the paper's
//! setting), then a user TOML file, then `--set key=value` overrides, then
//! validation. Every rejection is one line naming the source, the key and
//! what is allowed.

use crate::error::{ConfigError, Error, Problem, Result};
use imsim_systems::Params;
use imsim_systems::params::DEFAULT_TOML;
use serde::Deserialize;
use std::path::Path;
use toml::{Table, Value};

/// A table of model-config overrides and where it came from.
#[derive(Clone, Debug)]
pub struct Overrides {
    /// The keys to merge onto the default, shaped like `systems/default.toml`.
    pub table: Table,
    /// Where the table came from (a file name), for error messages.
    pub source: String,
    /// The key path of the table inside its source (e.g. `params`), or empty.
    pub prefix: String,
}

/// Loads the configuration: defaults, then `file`, then each `key=value` of `sets`.
pub fn load(file: Option<&Path>, sets: &[String]) -> Result<Params> {
    let overrides = match file {
        Some(path) => Some(Overrides {
            table: read_table(path, "config")?,
            source: path.display().to_string(),
            prefix: String::new(),
        }),
        None => None,
    };
    load_with(overrides.as_slice(), sets)
}

/// Reads a TOML file into a table; `what` names the file's role in errors.
pub fn read_table(path: &Path, what: &str) -> Result<Table> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| Error::unreadable(what, path, e))?;
    parse_table(&text, &name)
}

/// Parses TOML text into a table; errors name `source` and the line.
pub fn parse_table(text: &str, source: &str) -> Result<Table> {
    text.parse().map_err(|e: toml::de::Error| {
        let line = e.span().map(|s| text[..s.start.min(text.len())].lines().count().max(1));
        let problem = Problem::Syntax { line, message: one_line(e.message()) };
        ConfigError::new(source, problem).into()
    })
}

/// Loads the configuration: defaults, then each layer of `layers` in order
/// (merged exactly like a `--config` file), then each `key=value` of `sets`,
/// then validation.
pub fn load_with(layers: &[Overrides], sets: &[String]) -> Result<Params> {
    let mut table: Table = DEFAULT_TOML.parse().expect("the embedded default.toml parses");
    for o in layers {
        merge(&mut table, o.table.clone(), &o.prefix, &o.source)?;
    }
    for set in sets {
        apply_set(&mut table, set)?;
    }
    let source = layers.last().map_or_else(|| "config".to_string(), |o| o.source.clone());
    let params = Params::deserialize(Value::Table(table))
        .map_err(|e| ConfigError::new(&source, Problem::Other(one_line(&e.to_string()))))?;
    params.validate().map_err(|e| ConfigError::new(&source, Problem::Range(e)))?;
    Ok(params)
}

/// Merges `user` into `base`: tables key by key, anything else replaced.
/// A key the default does not have is rejected, with the nearest known key.
fn merge(base: &mut Table, user: Table, prefix: &str, source: &str) -> Result<()> {
    for (key, value) in user {
        let path = if prefix.is_empty() { key.clone() } else { format!("{prefix}.{key}") };
        match base.get_mut(&key) {
            None => return Err(unknown_key(source, &path, &key, base)),
            Some(Value::Table(inner)) => match value {
                Value::Table(user_inner) => merge(inner, user_inner, &path, source)?,
                other => {
                    let problem = Problem::NotATable { key: path, got: other.type_str().to_string() };
                    return Err(ConfigError::new(source, problem).into());
                }
            },
            Some(slot) => *slot = value,
        }
    }
    Ok(())
}

/// Applies one `key=value` override; the value is read as TOML, or as a
/// string when it is not valid TOML (so `arm.start=random` works).
fn apply_set(table: &mut Table, set: &str) -> Result<()> {
    let Some((key, raw)) = set.split_once('=') else {
        return Err(Error::Input(format!("--set {set}: expected key=value, e.g. --set selector.tau=0.02")));
    };
    let (key, raw) = (key.trim(), raw.trim());
    let value = format!("v = {raw}")
        .parse::<Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| Value::String(raw.to_string()));
    let mut nested = Table::new();
    let mut parts: Vec<&str> = key.split('.').collect();
    let last = parts.pop().unwrap_or_default();
    let mut leaf = Table::new();
    leaf.insert(last.to_string(), value);
    for part in parts.iter().rev() {
        let mut outer = Table::new();
        outer.insert((*part).to_string(), Value::Table(leaf));
        leaf = outer;
    }
    nested.extend(leaf);
    merge(table, nested, "", "--set")
}

fn unknown_key(source: &str, path: &str, key: &str, known: &Table) -> Error {
    unknown_key_among(source, path, key, known.keys().map(String::as_str))
}

/// The one-line error for key `key` (at `path`) that is none of `known`,
/// with the nearest known key as a suggestion.
pub fn unknown_key_among<'a>(
    source: &str,
    path: &str,
    key: &str,
    known: impl Iterator<Item = &'a str>,
) -> Error {
    let suggestion =
        known.map(|k| (edit_distance(k, key), k)).filter(|(d, k)| *d <= 2.max(k.len() / 3)).min().map(
            |(_, k)| {
                let parent = path.rsplit_once('.').map_or(String::new(), |(p, _)| format!("{p}."));
                format!("{parent}{k}")
            },
        );
    ConfigError::new(source, Problem::Unknown { key: path.to_string(), suggestion }).into()
}

/// Levenshtein distance between two short strings.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != *cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

/// The longest run, in training trials per replication: 10¹² (the paper's
/// is 400,000; a replication makes at most 10¹⁵ moves, far from any counter's end).
pub const MAX_TRIALS: u64 = 1_000_000_000_000;

/// Collapses a multi-line parser message into one line.
pub fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(sets: &[&str]) -> Result<Params> {
        load(None, &sets.iter().map(|s| s.to_string()).collect::<Vec<_>>())
    }

    #[test]
    fn defaults_load_and_sets_override() {
        assert_eq!(set(&[]).unwrap(), Params::default());
        let p = set(&["selector.tau=0.02", "arm.start=random", "expert.rbf_sigma_deg=10"]).unwrap();
        assert_eq!(p.selector.tau, 0.02);
        assert_eq!(p.arm.start, imsim_systems::params::StartPosture::Random);
        assert_eq!(p.expert.rbf_sigma_deg, 10.0);
    }

    #[test]
    fn errors_are_one_line_and_name_the_key() {
        let e = set(&["selector.taux=1"]).unwrap_err().to_string();
        assert_eq!(e, "--set: unknown key `selector.taux` (did you mean `selector.tau`?)");
        let e = set(&["selector.tau=0"]).unwrap_err().to_string();
        assert_eq!(e, "config: selector.tau must be > 0, got 0");
        let e = set(&["selector.tau=\"fast\""]).unwrap_err().to_string();
        assert!(e.starts_with("config: ") && e.contains("tau") && !e.contains('\n'), "{e}");
        let e = set(&["selector=3"]).unwrap_err().to_string();
        assert_eq!(e, "--set: selector must be a table, got integer");
    }

    #[test]
    fn edit_distance_counts_edits() {
        assert_eq!(edit_distance("tau", "taux"), 1);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
    }
}
