//! The documents' tables and numbers that copy the code, held by it (issue
//! 34): docs/tables.md's columns, docs/logs.md's channels (the one channel
//! table), docs/model.md's parameter defaults, and the numbers of
//! docs/model.md and the README that a constant decides. A new table, or a
//! number in prose that the code decides, gets its check here.

use imsim::log::channels;
use imsim::table::COLUMNS;
use std::path::Path;

/// The rows of the first table under `heading` in `docs/<doc>` whose first
/// cell is backquoted, split into trimmed cells.
fn table_rows(doc: &str, heading: &str, header: &str) -> Vec<Vec<String>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("docs").join(doc)).unwrap();
    let section = text.split(heading).nth(1).unwrap_or_else(|| panic!("docs/{doc}: no {heading:?}"));
    section
        .lines()
        .skip_while(|l| !l.starts_with(header))
        .skip(2)
        .take_while(|l| l.starts_with("| `"))
        .map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            cells[1..cells.len() - 1].iter().map(|c| c.to_string()).collect()
        })
        .collect()
}

#[test]
fn docs_tables_md_lists_the_columns_the_file_has() {
    let documented: Vec<(String, String)> = table_rows("tables.md", "## `evaluations.parquet`", "| column")
        .into_iter()
        .map(|cells| (cells[0].trim_matches('`').to_string(), cells[1].clone()))
        .collect();
    let columns: Vec<(String, String)> =
        COLUMNS.iter().map(|(n, t)| (n.to_string(), t.to_string())).collect();
    assert_eq!(documented, columns);
}

/// docs/logs.md's channel table is the one table of the channels (docs/model.md
/// §8 points to it): a row per channel of `log::channels::all`, in the order
/// a log adds them, each with its schema, its encoding and, for imsim's own
/// JSON channels, the file in `schemas/` that is the very schema the log holds.
#[test]
fn docs_logs_md_lists_the_channels_a_log_has() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let documented: Vec<(String, String)> = table_rows("logs.md", "## Logs", "| topic")
        .into_iter()
        .map(|cells| (cells[0].trim_matches('`').to_string(), cells[1].clone()))
        .collect();
    let channels: Vec<(String, String)> = channels::all()
        .iter()
        .map(|c| {
            let name = &c.schema.name;
            let schema = match c.message_encoding.as_str() {
                "json" => {
                    let file = format!("schemas/{name}.json");
                    let bytes = std::fs::read(root.join(&file)).unwrap_or_else(|e| panic!("{file}: {e}"));
                    assert!(bytes == *c.schema.data, "{file} is the schema {} holds", c.topic);
                    assert_eq!(c.schema.encoding, "jsonschema", "{}", c.topic);
                    format!("`{name}` (JSON, `{file}`)")
                }
                "protobuf" => format!("`{name}` (protobuf)"),
                other => panic!("{}: an encoding the table does not name: {other}", c.topic),
            };
            (c.topic.to_string(), schema)
        })
        .collect();
    assert_eq!(documented, channels);
    // docs/model.md §8 does not copy it.
    let model = std::fs::read_to_string(root.join("docs/model.md")).unwrap();
    let logs = model.split("## 8. Logs").nth(1).unwrap().split("\n## ").next().unwrap();
    assert!(!logs.contains("| topic"), "docs/model.md §8 holds a channel table: point to docs/logs.md");
}

/// The numbers in `text` in order: decimals, thousands written `1,000`,
/// and fractions `25/9` as their value.
fn numbers(text: &str) -> Vec<f64> {
    let chars: Vec<char> = text.chars().collect();
    let mut found = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let starts = chars[i].is_ascii_digit() && (i == 0 || !chars[i - 1].is_alphanumeric());
        if !starts {
            i += 1;
            continue;
        }
        let mut word = String::new();
        while i < chars.len() {
            let c = chars[i];
            let thousands = c == ','
                && chars.get(i + 1..i + 4).is_some_and(|d| d.iter().all(char::is_ascii_digit))
                && chars.get(i + 4).is_none_or(|d| !d.is_ascii_digit());
            let point = (c == '.' || c == '/') && chars.get(i + 1).is_some_and(char::is_ascii_digit);
            if c.is_ascii_digit() || point {
                word.push(c);
            } else if !thousands {
                break;
            }
            i += 1;
        }
        found.push(match word.split_once('/') {
            Some((a, b)) => a.parse::<f64>().unwrap() / b.parse::<f64>().unwrap(),
            None => word.parse().unwrap(),
        });
    }
    found
}

/// Asserts that the table cell `cell` gives `value`, the default of `key`:
/// a string as its backquoted self first, numbers as the cell's first numbers.
fn assert_gives(cell: &str, value: &toml::Value, key: &str) {
    let wanted: Vec<f64> = match value {
        toml::Value::String(s) => {
            assert!(
                cell.starts_with(&format!("`{s}`")),
                "docs/model.md: {key} is `{s}` by default, not {cell:?}"
            );
            return;
        }
        toml::Value::Array(items) => {
            items.iter().map(|v| v.as_float().or(v.as_integer().map(|i| i as f64)).unwrap()).collect()
        }
        v => vec![v.as_float().or(v.as_integer().map(|i| i as f64)).unwrap()],
    };
    let given = numbers(cell);
    let same = given.len() >= wanted.len()
        && wanted.iter().zip(&given).all(|(w, g)| (w - g).abs() <= 1e-12 * w.abs().max(1.0));
    assert!(same, "docs/model.md: {key} is {value} by default (systems/default.toml), not {cell:?}");
}

/// Every parameter row of docs/model.md's tables (`| what | symbol |
/// default | `key` | …`) gives the default `systems/default.toml` holds,
/// and the sensitivity table's bold value of each key is that default.
#[test]
fn docs_model_md_gives_the_defaults_the_parameters_have() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let model = std::fs::read_to_string(root.join("docs/model.md")).unwrap();
    let defaults: toml::Table = imsim_systems::params::DEFAULT_TOML.parse().unwrap();
    let default = |key: &str| {
        let (section, name) = key.split_once('.')?;
        defaults.get(section)?.get(name)
    };
    // The first backquoted word of a cell that starts with one: its key.
    let single_key = |cell: &str| {
        let key = cell.strip_prefix('`')?.split('`').next()?;
        (!key.contains(' ')).then(|| key.to_string())
    };
    let (mut parameters, mut bold) = (Vec::new(), Vec::new());
    for line in model.lines().filter(|l| l.starts_with("| ")) {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        // A parameter row: the key (then perhaps its options) in the fourth column.
        if let Some(key) = cells.get(4).and_then(|c| single_key(c))
            && let Some(value) = default(&key)
        {
            assert_gives(cells[3], value, &key);
            parameters.push(key);
            continue;
        }
        // A sensitivity row: `key` | values, the default in bold | finding.
        if let Some(key) = cells.get(1).filter(|c| c.matches('`').count() == 2).and_then(|c| single_key(c))
            && let (Some(value), Some(strong)) = (default(&key), cells[2].split("**").nth(1))
        {
            assert_gives(strong, value, &key);
            bold.push(key);
        }
    }
    assert!(parameters.len() >= 28, "the parameter rows read: {parameters:?}");
    assert!(bold.len() >= 5, "the sensitivity rows read: {bold:?}");
}

/// Numbers docs/model.md and the README write in prose that constants of
/// the code decide: each phrase, made from its constant, is in the text.
#[test]
fn the_numbers_the_docs_write_are_the_constants_of_the_code() {
    use imsim::log::{EPOCH_NS, MOVE_NS};
    use imsim::runner::batch::{BURST, CHUNK};
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let prose = |doc: &str| {
        let text = std::fs::read_to_string(root.join(doc)).unwrap();
        text.split_whitespace().collect::<Vec<_>>().join(" ")
    };
    let thousands = |n: u64| {
        let digits = n.to_string();
        let mut out = String::new();
        for (i, c) in digits.chars().enumerate() {
            if i > 0 && (digits.len() - i).is_multiple_of(3) {
                out.push(',');
            }
            out.push(c);
        }
        out
    };
    let chunk_kib = imsim::log::writer::MCAP_CHUNK_SIZE / 1024;
    let level = imsim::log::writer::ZSTD_LEVEL;
    let lanes = imsim_systems::simd::L;
    let decimals = imsim::log::messages::TRIAL_DECIMALS;
    let (model, readme) = (prose("docs/model.md"), prose("README.md"));
    for (doc, text, phrase) in [
        (
            "docs/model.md",
            &model,
            format!("{} s + {} ms", thousands(EPOCH_NS / 1_000_000_000), MOVE_NS / 1_000_000),
        ),
        ("docs/model.md", &model, format!("simulated epoch is {} s", thousands(EPOCH_NS / 1_000_000_000))),
        ("docs/model.md", &model, format!("chunks (level {level}, {chunk_kib} KiB), a summary section")),
        ("docs/model.md", &model, format!("brings a chunk to {chunk_kib} KiB")),
        ("docs/model.md", &model, format!("{BURST} moves per run (`runner::batch::BURST`)")),
        ("docs/model.md", &model, format!("up to {lanes} replications of one")),
        ("docs/model.md", &model, format!("runs {lanes} of them side by side in lanes")),
        ("docs/model.md", &model, format!("chunks of {CHUNK} (")),
        ("docs/model.md", &model, format!("rounded to {decimals} decimal places")),
        ("README.md", &readme, format!("in chunks of {CHUNK}, one bevy world each")),
        ("README.md", &readme, format!("up to {BURST} moves of every unfinished replication")),
        ("README.md", &readme, format!("a bevy `World` of up to {CHUNK} replications")),
        ("README.md", &readme, format!("one f64 of an {lanes}-wide vector")),
    ] {
        assert!(text.contains(&phrase), "{doc} should say {phrase:?} (the code's constant)");
    }
}
