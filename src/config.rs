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
        merge(
            &mut table,
            o.table.clone(),
            &Path2 { shown: o.prefix.clone(), key: String::new() },
            &o.source,
        )?;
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

/// Where a table being merged is: its dotted path as errors show it (with
/// its source's prefix, e.g. `params.`) and as a model key (none).
struct Path2 {
    shown: String,
    key: String,
}

impl Path2 {
    fn join(&self, key: &str) -> Path2 {
        let dot = |p: &str| if p.is_empty() { key.to_string() } else { format!("{p}.{key}") };
        Path2 { shown: dot(&self.shown), key: dot(&self.key) }
    }
}

/// Merges `user` into `base`: tables key by key, anything else replaced.
/// A key the default does not have is rejected, with the nearest known
/// key; an enumerated key's value must be one of its strings ([`choices`]).
fn merge(base: &mut Table, user: Table, at: &Path2, source: &str) -> Result<()> {
    for (key, value) in user {
        let path = at.join(&key);
        match base.get_mut(&key) {
            None => return Err(unknown_key(source, &path, &key, base, at)),
            Some(Value::Table(inner)) => match value {
                Value::Table(user_inner) => merge(inner, user_inner, &path, source)?,
                other => {
                    let problem = Problem::NotATable { key: path.shown, got: other.type_str().to_string() };
                    return Err(ConfigError::new(source, problem).into());
                }
            },
            Some(slot) => {
                check_choice(&path.key, &path.shown, &value, source)?;
                if let Value::Array(items) = &value {
                    for (i, item) in items.iter().enumerate() {
                        for (k, v) in item.as_table().into_iter().flatten() {
                            let shown = format!("{}[{i}].{k}", path.shown);
                            check_choice(&format!("{}[].{k}", path.key), &shown, v, source)?;
                        }
                    }
                }
                *slot = value;
            }
        }
    }
    Ok(())
}

/// Refuses `value` for the model key `key` (shown as `shown`) if the key
/// is enumerated and the value is not one of its strings.
fn check_choice(key: &str, shown: &str, value: &Value, source: &str) -> Result<()> {
    let Some((_, allowed)) = choices().iter().find(|(k, _)| k == key) else { return Ok(()) };
    if value.as_str().is_some_and(|v| allowed.iter().any(|a| a == v)) {
        return Ok(());
    }
    let got = match value {
        // Cut, when long, by the one-line printer.
        Value::String(v) => format!("\"{v}\""),
        other => format!("{} {}", other.type_str(), one_line(&other.to_string())),
    };
    let problem = Problem::Choice { key: shown.to_string(), allowed: allowed.clone(), got };
    Err(ConfigError::new(source, problem).into())
}

/// Every enumerated model key (dotted; `objects[].class` for a key of each
/// entry of an array of tables) with its allowed strings, in the order the
/// model declares them. Found from the default itself: a string key is
/// enumerated when the model refuses a string it does not know there, and
/// its allowed strings are the ones the refusal lists.
pub fn choices() -> &'static [(String, Vec<String>)] {
    static CHOICES: std::sync::OnceLock<Vec<(String, Vec<String>)>> = std::sync::OnceLock::new();
    CHOICES.get_or_init(|| {
        let default: Table = DEFAULT_TOML.parse().expect("the embedded default.toml parses");
        let mut found = Vec::new();
        let mut leaves = Vec::new();
        string_leaves(&default, &[], &mut leaves);
        for steps in leaves {
            let mut probe = default.clone();
            set_leaf(&mut probe, &steps, Value::String("\u{1}".into()));
            let Err(e) = Params::deserialize(Value::Table(probe)) else { continue };
            let message = e.to_string();
            let Some(list) = message.split_once("unknown variant").map(|(_, l)| l) else { continue };
            let Some((_, expected)) = list.split_once("expected") else { continue };
            // "one of `a`, `b`, `c`" or "`a` or `b`", perhaps followed by more.
            let parts: Vec<&str> = expected.split('`').collect();
            let mut allowed = Vec::new();
            for (i, item) in parts.iter().enumerate().skip(1).step_by(2) {
                allowed.push(item.to_string());
                if !matches!(parts.get(i + 1), Some(&(", " | " or " | ", or "))) {
                    break;
                }
            }
            let key = steps.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(".").replace(".[]", "[]");
            found.push((key, allowed));
        }
        found
    })
}

/// The paths of every string value under `table` (an array of tables: its
/// first entry's, as `[]`).
fn string_leaves(table: &Table, at: &[String], out: &mut Vec<Vec<String>>) {
    for (k, v) in table {
        let mut here = at.to_vec();
        here.push(k.clone());
        match v {
            Value::String(_) => out.push(here),
            Value::Table(t) => string_leaves(t, &here, out),
            Value::Array(items) => {
                if let Some(Value::Table(t)) = items.first() {
                    here.push("[]".into());
                    string_leaves(t, &here, out);
                }
            }
            _ => {}
        }
    }
}

/// Sets the value at `steps` (as [`string_leaves`] gives them) in `table`.
fn set_leaf(table: &mut Table, steps: &[String], value: Value) {
    let Some((first, rest)) = steps.split_first() else { return };
    let Some(slot) = table.get_mut(first) else { return };
    match (slot, rest.split_first()) {
        (slot, None) => *slot = value,
        (Value::Table(t), Some(_)) => set_leaf(t, rest, value),
        (Value::Array(items), Some((_, after))) => {
            if let Some(Value::Table(t)) = items.first_mut() {
                set_leaf(t, after, value);
            }
        }
        _ => {}
    }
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
    merge(table, nested, &Path2 { shown: String::new(), key: String::new() }, "--set")
}

/// The error for `key` (at `path`) that `known` (the table at `at`) does
/// not have, with the nearest of its keys as a suggestion, or else the
/// model key anywhere whose last part is nearest (`tau`: `selector.tau`).
fn unknown_key(source: &str, path: &Path2, key: &str, known: &Table, at: &Path2) -> Error {
    let e = unknown_key_among(source, &path.shown, key, known.keys().map(String::as_str));
    let Error::Config(mut c) = e else { return e };
    if let Problem::Unknown { suggestion: suggestion @ None, .. } = &mut c.problem {
        let default: Table = DEFAULT_TOML.parse().expect("the embedded default.toml parses");
        let mut leaves = Vec::new();
        all_keys(&default, "", &mut leaves);
        let layer = at.shown.strip_suffix(&at.key).unwrap_or("").trim_end_matches('.');
        *suggestion = leaves
            .iter()
            .filter_map(|k| {
                let last = k.rsplit('.').next().unwrap_or(k);
                let d = edit_distance(last, key);
                (d <= 2.max(last.len() / 3) && k.len() > last.len()).then_some((d, k))
            })
            .min()
            .map(|(_, k)| if layer.is_empty() { k.clone() } else { format!("{layer}.{k}") });
    }
    Error::Config(c)
}

/// Every dotted key of the values under `table` (not of its tables).
fn all_keys(table: &Table, at: &str, out: &mut Vec<String>) {
    for (k, v) in table {
        let here = if at.is_empty() { k.clone() } else { format!("{at}.{k}") };
        match v {
            Value::Table(t) => all_keys(t, &here, out),
            _ => out.push(here),
        }
    }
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
