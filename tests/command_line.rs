//! What the command line says to a mistake (issues 37 and 38): a mistyped
//! option or `--set` key gets the nearest one; every enumerated key given
//! a value of the wrong type names the strings it takes; a bad condition
//! is an unknown condition, in an experiment file too; a missing path is
//! said to be missing, whatever the command. Each one line, exit 2.

use crate::common::{experiment_file, imsim, scratch};

/// A one-line refusal, exit 2, holding each of `what`.
fn refused(args: &[&str], what: &[&str]) -> String {
    let e = imsim(args).refused(2, what[0]);
    for w in &what[1..] {
        assert!(e.contains(w), "{args:?}: expected {w:?} in {e}");
    }
    e
}

#[test]
fn issue_37_a_mistyped_option_or_key_gets_the_nearest_one() {
    for (args, nearest) in [
        (&["run", "--replication", "2"][..], "'--replications'"),
        (&["run", "--trails", "100"], "'--trials'"),
        (&["experiment", "--trial", "100"], "'--trials'"),
        (&["export", "DIR", "--formats", "csv"], "'--format'"),
        (&["resume", "DIR", "--thread", "2"], "'--threads'"),
        (&["run", "--live-replicaton", "1"], "'--live-replication'"),
    ] {
        refused(args, &["similar argument exists", nearest]);
    }
    for (set, nearest) in [
        ("tau=0.02", "`selector.tau`"),
        ("selector.tua=0.02", "`selector.tau`"),
        ("rbf_sigma_deg=5", "`expert.rbf_sigma_deg`"),
        ("predictor.sginal=last", "`predictor.signal`"),
        ("max_move=3", "`arm.max_moves`"),
    ] {
        refused(&["run", "--trials", "10", "--set", set], &["unknown key", "did you mean", nearest]);
    }
    let dir = scratch("issue-37-keys");
    let file = experiment_file(&dir, "e.toml", "[params]\ntau = 0.1\n[[cells]]\ncondition = \"tp\"\n");
    refused(&["experiment", file.to_str().unwrap()], &["did you mean `params.selector.tau`"]);
}

#[test]
fn issue_38_every_enumerated_key_of_the_wrong_type_names_its_strings() {
    let choices = imsim::config::choices();
    let keys: Vec<&str> = choices.iter().map(|(k, _)| k.as_str()).collect();
    for known in [
        "arm.start",
        "expert.timeout",
        "predictor.state",
        "predictor.target",
        "predictor.signal",
        "evaluation.start",
        "objects[].class",
    ] {
        assert!(keys.contains(&known), "{known} is enumerated: {keys:?}");
    }
    let dir = scratch("issue-38-enum-keys");
    for (key, allowed) in choices {
        assert!(allowed.len() >= 2, "{key}: {allowed:?}");
        let quoted: Vec<String> = allowed.iter().map(|a| format!("\"{a}\"")).collect();
        for bad in ["true", "1", "[1]", "2.5", "\"nope\"", "{ a = 1 }"] {
            let mut expect: Vec<&str> = quoted.iter().map(String::as_str).collect();
            let e = if let Some((array, field)) = key.split_once("[].") {
                // A key of each entry of an array of tables: in a config file.
                let config = dir.join("c.toml");
                std::fs::write(
                    &config,
                    format!("[[{array}]]\nx = 0.5\ny = 0.5\nr = 0.05\n{field} = {bad}\n"),
                )
                .unwrap();
                expect.push("[0].");
                refused(&["run", "--trials", "10", "--config", config.to_str().unwrap()], &expect)
            } else {
                expect.push(key);
                refused(&["run", "--trials", "10", "--set", &format!("{key}={bad}")], &expect)
            };
            assert!(!e.contains("variant") && !e.contains("invalid type"), "{key}={bad}: {e}");
        }
    }
}

#[test]
fn issue_37_a_bad_condition_is_an_unknown_condition() {
    let dir = scratch("issue-37-condition");
    for (text, at) in [
        ("trials = 10\nreplications = 1\n[[cells]]\ncondition = \"tpp\"\n", "cells[0].condition"),
        (
            "trials = 10\nreplications = 1\n[[cells]]\ncondition = \"tp\"\n[[cells]]\ncondition = \"TP\"\n",
            "cells[1].condition",
        ),
    ] {
        let file = experiment_file(&dir, "e.toml", text);
        let e = refused(&["experiment", file.to_str().unwrap()], &[at, "unknown condition", "sap-td"]);
        assert!(!e.contains("variant"), "{e}");
    }
    let e = refused(&["run", "--condition", "tpp"], &["unknown condition 'tpp'"]);
    assert!(!e.contains("variant"), "{e}");
}

#[test]
fn issue_37_a_missing_path_is_said_to_be_missing() {
    let dir = scratch("issue-37-absent");
    let nope = dir.join("nope");
    let n = nope.to_str().unwrap();
    let mcap = format!("{n}.mcap");
    let toml = format!("{n}.toml");
    for args in [
        &["plot", n][..],
        &["plot", &mcap],
        &["export", n],
        &["inspect", &mcap],
        &["resume", n],
        &["merge", n, "--out", dir.join("merged").to_str().unwrap()],
        &["experiment", &toml],
        &["run", "--config", &toml],
    ] {
        let e = imsim(args).refused(2, "");
        assert!(e.contains("missing") || e.contains("No such file"), "{args:?}: {e}");
        assert!(e.contains(n), "{args:?}: names the path: {e}");
    }
    // A path that is there but of the wrong kind is not said to be missing.
    let file = dir.join("file.txt");
    std::fs::write(&file, "x").unwrap();
    let e = refused(&["export", file.to_str().unwrap()], &["is a file, not a directory"]);
    assert!(!e.contains("missing"), "{e}");
    let e = refused(&["plot", file.to_str().unwrap()], &["not an experiment directory"]);
    assert!(!e.contains("missing"), "{e}");
}
