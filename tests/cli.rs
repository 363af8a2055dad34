//! The binary: exit codes, one-line errors, written results.

use crate::common::{column, imsim, scratch};

#[test]
fn run_writes_results_and_refuses_to_overwrite_them() {
    let dir = scratch("cli-run");
    let d = dir.to_str().unwrap();
    let args = ["run", "--condition", "sp", "--replications", "3", "--trials", "300", "--out", d];
    let stdout = imsim(args).stdout();
    assert!(stdout.contains("reached the criterion: 0 of 3"), "{stdout}");
    let csv = std::fs::read_to_string(dir.join("replications.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 4);
    assert!(lines[0].starts_with("condition,predictor_lr,replication,seed,trials_to_criterion,perf_0"));
    assert!(lines[1].starts_with("sp,0.05,0,"));
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("results.json")).unwrap()).unwrap();
    assert_eq!(json["replications"].as_array().unwrap().len(), 3);
    assert_eq!(json["params"]["selector"]["tau"], 0.01);

    imsim(args).refused(2, "already holds the results of `imsim run` (results.json); pass --force");
    imsim(args).args(["--force"]).ok();

    // Shards of the run give exactly its rows, part by part.
    let mut parts = Vec::new();
    for k in ["1/2", "2/2"] {
        let part = dir.join(format!("shard-{}", &k[..1]));
        imsim(&args[..args.len() - 1]).args([part.to_str().unwrap(), "--shard", k]).ok();
        let csv = std::fs::read_to_string(part.join("replications.csv")).unwrap();
        parts.extend(csv.lines().skip(1).map(String::from).collect::<Vec<_>>());
    }
    let whole = std::fs::read_to_string(dir.join("replications.csv")).unwrap();
    assert_eq!(parts, whole.lines().skip(1).map(String::from).collect::<Vec<_>>());
}

#[test]
fn bad_input_is_a_one_line_error_with_exit_code_2() {
    let dir = scratch("cli-bad");
    let bad_toml = dir.join("bad.toml");
    std::fs::write(&bad_toml, "[selector\ntau = 1\n").unwrap();
    let unknown = dir.join("unknown.toml");
    std::fs::write(&unknown, "[expert]\nrbf_sigma = 7.0\n").unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["--set".into(), "selector.tau=0".into()], "selector.tau must be > 0, got 0"),
        (vec!["--set".into(), "evaluation.trials=0".into()], "evaluation.trials must be >= 1, got 0"),
        (vec!["--config".into(), bad_toml.display().to_string()], "invalid TOML"),
        (
            vec!["--config".into(), unknown.display().to_string()],
            "unknown key `expert.rbf_sigma` (did you mean `expert.rbf_sigma_deg`?)",
        ),
        (vec!["--config".into(), dir.join("missing.toml").display().to_string()], "cannot read config"),
        (vec!["--predictor-lr=-1".into()], "--predictor-lr must be in [0, 1], got -1"),
    ];
    for (extra, expected) in cases {
        imsim(["run", "--trials", "10", "--replications", "1", "--out", dir.join("out").to_str().unwrap()])
            .args(extra)
            .refused(2, expected);
    }
    imsim(["run", "--condition", "tp3"]).refused(2, "unknown condition 'tp3'");
}

#[test]
fn calibrate_passes_on_the_default_layout_and_fails_on_a_reachable_impossible_object() {
    let stdout = imsim(["calibrate", "--seeds", "2", "--max-trials", "40000"]).stdout();
    assert!(stdout.contains("layout meets docs/model.md §1"), "{stdout}");
    assert_eq!(stdout.lines().filter(|l| l.contains("impossible") && l.contains("no (")).count(), 4);

    let dir = scratch("cli-calibrate");
    let text = imsim_systems::params::DEFAULT_TOML.replacen("x = 1.10\ny = 0.35", "x = 0.70\ny = 0.35", 1);
    assert_ne!(text, imsim_systems::params::DEFAULT_TOML);
    let file = dir.join("reachable.toml");
    std::fs::write(&file, text).unwrap();
    imsim(["calibrate", "--seeds", "1", "--max-trials", "2000", "--config", file.to_str().unwrap()])
        .refused(1, "task 4 is declared impossible but reachable");
}

#[test]
fn a_non_finite_weight_stops_that_replication_and_the_run_says_which() {
    let dir = scratch("cli-nonfinite");
    let d = dir.to_str().unwrap();
    // A critic rate of 1e308 overflows the critic within a few touches.
    let err =
        imsim("run --condition tp --replications 2 --trials 500 --set expert.critic_lr=1e308".split(' '))
            .args(["--out", d])
            .refused(1, "2 of 2 replications stopped early (first: tp replication 0 with seed");
    assert!(err.contains("a weight of expert") && err.contains("became non-finite at trial"), "{err}");
    let csv = std::fs::read_to_string(dir.join("replications.csv")).unwrap();
    assert_eq!(csv.lines().filter(|l| l.contains("became non-finite at trial")).count(), 2, "{csv}");
}

/// The tour's numbers (README, "A five-minute tour") are what its own
/// command gives (issue 37: the README said 82k where the run gave 79k):
/// the command is read from the README and run, and the README's sentence
/// on it rebuilt from the run's `replications.csv` and looked for.
#[test]
fn issue_37_the_readme_tour_quotes_what_its_run_gives() {
    let readme = include_str!("../README.md");
    let command = readme
        .lines()
        .find(|l| l.starts_with("imsim run ") && l.ends_with("--out out/tour"))
        .expect("the tour's run in the README");
    let dir = scratch("readme-tour");
    let mut args: Vec<&str> = command.split_whitespace().skip(1).collect();
    let n = args.len();
    args[n - 1] = dir.to_str().unwrap();
    args.push("--force");
    imsim(args).ok();
    let csv = std::fs::read_to_string(dir.join("replications.csv")).unwrap();
    let rows: Vec<Option<u64>> = column(&csv, "trials_to_criterion").iter().map(|v| v.parse().ok()).collect();
    let reached: Vec<u64> = rows.iter().flatten().copied().collect();
    let mean_k = (reached.iter().sum::<u64>() as f64 / reached.len() as f64 / 1000.0).round();
    let sentence = format!(
        "Here {} of {} replications reach the criterion (mean {mean_k}k trials among those;",
        reached.len(),
        rows.len()
    );
    let prose = readme.split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(prose.contains(&sentence), "the README should say: {sentence}");
}
