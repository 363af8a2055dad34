//! The evaluations table (issue 24): `evaluations.parquet` holds every
//! `/eval` record of a job's logs, one row per (replication, evaluation,
//! task), and is the same bytes however the job was made (threads, group
//! sizes, shards and merge, interrupt and resume); `imsim export` rebuilds
//! those bytes from the logs (and the same rows as CSV), and refuses a
//! damaged log in one line.

use crate::common::{experiment_file, imsim, merge, scratch};
use imsim::outdir::layout::EVALUATIONS_PARQUET as EVALUATIONS;
use imsim::table::{COLUMNS, ROW_GROUP_ROWS};
use parquet::basic::{IntType, LogicalType, Type as Physical};
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::record::RowAccessor;
use std::path::{Path, PathBuf};

/// 60 replications × 301 evaluations × 8 tasks = 144,480 rows: two row groups.
const RUN: &[&str] = &[
    "run",
    "--condition",
    "sap",
    "--replications",
    "60",
    "--trials",
    "300",
    "--set",
    "evaluation.every=1",
    "--set",
    "evaluation.trials=1",
    "--checkpoint-every",
    "100",
];

/// [`RUN`] into `out`, with `extra` arguments.
fn run_into(out: &Path, extra: &[&str]) -> crate::common::Imsim {
    imsim(RUN).args(["--out", out.to_str().unwrap()]).args(extra)
}

fn table(dir: &Path) -> Vec<u8> {
    std::fs::read(dir.join(EVALUATIONS)).unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
}

/// One row as text, field by field, floats as their bits: what the
/// Parquet file holds, to compare with the logs and the CSV.
fn parquet_rows(path: &Path) -> Vec<Vec<String>> {
    let reader = SerializedFileReader::new(std::fs::File::open(path).unwrap()).unwrap();
    reader
        .get_row_iter(None)
        .unwrap()
        .map(|row| {
            let row = row.unwrap();
            let f = |i: usize| format!("{:016x}", row.get_double(i).unwrap().to_bits());
            vec![
                row.get_string(0).unwrap().clone(),
                row.get_string(1).unwrap().clone(),
                f(2),
                row.get_long(3).unwrap().to_string(),
                row.get_ulong(4).unwrap().to_string(),
                row.get_long(5).unwrap().to_string(),
                row.get_long(6).unwrap().to_string(),
                row.get_long(7).unwrap().to_string(),
                row.get_ubyte(8).unwrap().to_string(),
                row.get_string(9).unwrap().clone(),
                f(10),
                f(11),
                f(12),
                f(13),
                f(14),
            ]
        })
        .collect()
}

/// The rows the logs of `dirs` (variant name, directory; in job order) give,
/// in the table's order, from `replications.csv` and `read_log` alone.
fn log_rows(dirs: &[(&str, PathBuf)]) -> Vec<Vec<String>> {
    let mut rows = Vec::new();
    for (variant, dir) in dirs {
        let csv = std::fs::read_to_string(dir.join("replications.csv")).unwrap();
        for line in csv.lines().skip(1) {
            let f: Vec<&str> = line.split(',').collect();
            let (condition, lr, k) =
                (f[0].parse().unwrap(), f[1].parse::<f64>().unwrap(), f[2].parse().unwrap());
            let log = imsim::log::read_log(&imsim::log::replication_log_path(dir, condition, lr, k)).unwrap();
            assert_eq!(log.identity.seed.to_string(), f[3]);
            let b = |x: f64| format!("{:016x}", x.to_bits());
            for (e, eval) in log.evals.iter().enumerate() {
                for t in 0..usize::from(eval.n_tasks) {
                    rows.push(vec![
                        variant.to_string(),
                        f[0].to_string(),
                        b(lr),
                        f[2].to_string(),
                        f[3].to_string(),
                        e.to_string(),
                        eval.trial.to_string(),
                        eval.moves.to_string(),
                        t.to_string(),
                        log.params.objects[t].class.name().to_string(),
                        b(eval.performance[t]),
                        b(eval.probability[t]),
                        b(eval.k[t]),
                        b(eval.share[t]),
                        b(eval.predictor[t]),
                    ]);
                }
            }
        }
    }
    rows
}

#[test]
fn a_runs_table_holds_every_eval_record_in_typed_columns() {
    let dir = scratch("table-run");
    let out = dir.join("run");
    run_into(&out, &["--threads", "2"]).ok();
    let path = out.join(EVALUATIONS);
    let reader = SerializedFileReader::new(std::fs::File::open(&path).unwrap()).unwrap();
    let meta = reader.metadata();
    let rows: usize = 60 * 301 * 8;
    assert_eq!(meta.file_metadata().num_rows(), rows as i64);
    assert_eq!(meta.num_row_groups(), rows.div_ceil(ROW_GROUP_ROWS));
    assert_eq!(meta.row_group(0).num_rows(), ROW_GROUP_ROWS as i64);
    assert_eq!(meta.file_metadata().created_by(), Some(concat!("imsim ", env!("CARGO_PKG_VERSION"))));
    let schema = meta.file_metadata().schema_descr();
    let types: Vec<(String, Physical, Option<LogicalType>)> = (0..schema.num_columns())
        .map(|i| {
            let c = schema.column(i);
            (c.name().to_string(), c.physical_type(), c.logical_type_ref().cloned())
        })
        .collect();
    let string = Some(LogicalType::String);
    let unsigned = |bit_width| Some(LogicalType::Integer(IntType { bit_width, is_signed: false }));
    let expected = [
        ("variant", Physical::BYTE_ARRAY, string.clone()),
        ("condition", Physical::BYTE_ARRAY, string.clone()),
        ("predictor_lr", Physical::DOUBLE, None),
        ("replication", Physical::INT64, None),
        ("seed", Physical::INT64, unsigned(64)),
        ("evaluation", Physical::INT64, None),
        ("trial", Physical::INT64, None),
        ("moves", Physical::INT64, None),
        ("task", Physical::INT32, unsigned(8)),
        ("task_class", Physical::BYTE_ARRAY, string),
        ("performance", Physical::DOUBLE, None),
        ("probability", Physical::DOUBLE, None),
        ("k", Physical::DOUBLE, None),
        ("share", Physical::DOUBLE, None),
        ("predictor", Physical::DOUBLE, None),
    ];
    let expected: Vec<_> = expected.into_iter().map(|(n, p, l)| (n.to_string(), p, l)).collect();
    assert_eq!(types, expected);
    // COLUMNS (and so docs/tables.md) names the file's columns and types.
    let named = |(name, p, l): &(String, Physical, Option<LogicalType>)| {
        let t = match (p, l) {
            (Physical::BYTE_ARRAY, Some(LogicalType::String)) => "string",
            (Physical::DOUBLE, None) => "double",
            (Physical::INT64, None) => "int64",
            (Physical::INT64, Some(_)) => "uint64",
            (Physical::INT32, Some(_)) => "uint8",
            other => panic!("{other:?}"),
        };
        (name.clone(), t.to_string())
    };
    let listed: Vec<(String, String)> = COLUMNS.iter().map(|(n, t)| (n.to_string(), t.to_string())).collect();
    assert_eq!(expected.iter().map(named).collect::<Vec<_>>(), listed);
    // Every value equals its /eval record's, bit for bit, in the table's order.
    let got = parquet_rows(&path);
    assert_eq!(got.len(), rows);
    assert_eq!(got, log_rows(&[("", out.clone())]));
    let classes: Vec<&str> = got[..8].iter().map(|r| r[9].as_str()).collect();
    assert_eq!(
        classes,
        ["easy", "easy", "difficult", "difficult", "impossible", "impossible", "impossible", "impossible"]
    );

    // The same bytes at 1 thread, at group sizes 1 and 3, and stopped twice and resumed.
    for (name, extra) in [
        ("t1-g64", vec!["--threads", "1"]),
        ("t2-g3", vec!["--threads", "2", "--group-size", "3"]),
        ("t1-g1", vec!["--threads", "1", "--group-size", "1"]),
    ] {
        let other = dir.join(name);
        run_into(&other, &extra).ok();
        assert!(table(&other) == table(&out), "{name}: another evaluations.parquet");
    }
    let stopped = dir.join("stopped");
    run_into(&stopped, &["--threads", "2", "--group-size", "7", "--halt-after", "1500"]).interrupted(130);
    assert!(!stopped.join(EVALUATIONS).exists(), "no table before the job is done");
    imsim(["resume", stopped.to_str().unwrap(), "--threads", "1", "--halt-after", "2500"]).interrupted(130);
    imsim(["resume", stopped.to_str().unwrap()]).ok();
    assert!(table(&stopped) == table(&out), "resumed: another evaluations.parquet");

    // export: the same bytes from the logs, and the same rows as CSV.
    let exported = dir.join("exported.parquet");
    let said = imsim(["export", out.to_str().unwrap(), "--out", exported.to_str().unwrap()]).stdout();
    assert!(said.contains(&format!("{rows} rows written to")), "{said}");
    assert!(std::fs::read(&exported).unwrap() == table(&out));
    let csv_path = dir.join("exported.csv");
    imsim(["export", out.to_str().unwrap(), "--format", "csv", "--out", csv_path.to_str().unwrap()]).ok();
    let csv = std::fs::read_to_string(&csv_path).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next().unwrap(), COLUMNS.map(|c| c.0).join(","));
    let floats = [2, 10, 11, 12, 13, 14];
    let from_csv: Vec<Vec<String>> = lines
        .map(|l| {
            l.split(',')
                .enumerate()
                .map(|(i, f)| {
                    if floats.contains(&i) {
                        format!("{:016x}", f.parse::<f64>().unwrap().to_bits())
                    } else {
                        f.to_string()
                    }
                })
                .collect()
        })
        .collect();
    assert_eq!(from_csv, got, "the CSV gives back every value exactly");
}

/// 2 variants × (tp 2 + random 2 replications), as tests/shards.rs.
const VARIANTS: &str = "seed = 5\ntrials = 1200\nreplications = 2\npredictor_lrs = [0.05]\n\
    [[cells]]\ncondition = \"tp\"\n[[cells]]\ncondition = \"random\"\n\
    [[variants]]\nname = \"a\"\n[[variants]]\nname = \"b\"\nparams = { selector.tau = 0.05 }\n";

#[test]
fn an_experiments_table_is_one_file_over_its_variants_however_it_was_made() {
    let dir = scratch("table-experiment");
    let file = experiment_file(&dir, "v.toml", VARIANTS);
    let experiment = |out: &Path, extra: &[&str]| {
        imsim(["experiment", file.to_str().unwrap(), "--out", out.to_str().unwrap()]).args(extra)
    };
    let whole = dir.join("whole");
    experiment(&whole, &["--threads", "1"]).ok();
    let rows = parquet_rows(&whole.join(EVALUATIONS));
    assert_eq!(rows, log_rows(&[("a", whole.join("a")), ("b", whole.join("b"))]));
    assert_eq!(rows.len(), 2 * 4 * 3 * 8, "2 variants × 4 replications × 3 evaluations × 8 tasks");
    assert!(!whole.join("a").join(EVALUATIONS).exists(), "one table per job");

    for (name, extra) in [
        ("t2-g1", ["--threads", "2", "--group-size", "1"]),
        ("t2-g3", ["--threads", "2", "--group-size", "3"]),
    ] {
        let other = dir.join(name);
        experiment(&other, &extra).ok();
        assert!(table(&other) == table(&whole), "{name}");
    }
    // 3 shards (the second across the variants), each with its own rows; merged: the same bytes.
    let mut parts = Vec::new();
    let mut shard_rows = Vec::new();
    for k in 1..=3 {
        let out = dir.join(format!("shard-{k}"));
        experiment(&out, &["--shard", &format!("{k}/3")]).ok();
        shard_rows.extend(parquet_rows(&out.join(EVALUATIONS)));
        parts.push(out);
    }
    assert_eq!(shard_rows, rows, "the shards' tables, in order, are the whole table");
    let merged = dir.join("merged");
    merge(&parts, &merged).ok();
    assert!(table(&merged) == table(&whole), "merged");
    // Stopped inside variant a, resumed.
    let stopped = dir.join("stopped");
    experiment(&stopped, &["--threads", "1", "--halt-after", "3000", "--checkpoint-every", "300"])
        .interrupted(130);
    imsim(["resume", stopped.to_str().unwrap()]).ok();
    assert!(table(&stopped) == table(&whole), "resumed");

    // export rebuilds it, in place too (a directory from before the table existed).
    for d in [&whole, &merged] {
        let before = table(d);
        std::fs::remove_file(d.join(EVALUATIONS)).unwrap();
        imsim(["export", d.to_str().unwrap()]).ok();
        assert!(table(d) == before, "{}", d.display());
    }
}

/// 3 `tp` replications of 500 trials, `--out` to follow.
const SMALL: &str = "run --condition tp --replications 3 --trials 500";

#[test]
fn export_refuses_a_damaged_log_or_an_unfinished_job_in_one_line() {
    let dir = scratch("table-refusals");
    let out = dir.join("run");
    imsim(SMALL.split(' ')).args(["--out", out.to_str().unwrap()]).ok();
    let before = table(&out);
    let log = out.join("logs/tp/lr-0.05/rep-1.mcap");
    let bytes = std::fs::read(&log).unwrap();
    let dir_arg = out.to_str().unwrap();
    std::fs::write(&log, &bytes[..bytes.len() / 2]).unwrap();
    imsim(["export", dir_arg]).refused(2, "rep-1.mcap: truncated or damaged MCAP file");
    imsim(["export", dir_arg, "--format", "csv"]).refused(2, "rep-1.mcap: truncated or damaged MCAP file");
    assert!(table(&out) == before, "a refused export leaves the table as it was");
    assert!(!out.join("evaluations.csv").exists() && !out.join("evaluations.csv.tmp").exists());
    std::fs::remove_file(&log).unwrap();
    imsim(["export", dir_arg]).refused(2, "rep-1.mcap: missing");
    std::fs::write(&log, &bytes).unwrap();
    imsim(["export", dir_arg]).ok();
    assert!(table(&out) == before);

    imsim(["export", dir.join("nowhere").to_str().unwrap()]).refused(2, "nowhere: missing");
    imsim(["export", dir.to_str().unwrap()])
        .refused(2, "is not the output directory of an imsim run or experiment");
    let stopped = dir.join("stopped");
    imsim(SMALL.split(' '))
        .args(["--halt-after", "100", "--out", stopped.to_str().unwrap()])
        .interrupted(130);
    imsim(["export", stopped.to_str().unwrap()]).refused(2, "holds an interrupted job");
}
