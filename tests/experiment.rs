//! `imsim experiment` and `imsim plot`: a small matrix end to end, rows equal
//! to `imsim run`'s bit for bit, grouping-independence, figures.

use crate::common::{
    TWO_VARIANTS, experiment_file, imsim, init, paired_experiment, params_every, run, scratch,
};
use imsim::console::progress::Feed;
use imsim::experiment::file::{Overriding, parse};
use imsim::experiment::{self, FIG45_TRIALS, learnable_tasks};
use imsim::report::fig45::{FIG45_SIZE, fig45};
use imsim::report::plot::fig3_size;
use imsim::report::results::experiment_rows;
use imsim_systems::Condition;
use std::path::Path;

/// 2 conditions × 2 η_p × 2 replications × 2,000 trials.
const SMALL: &str = "seed = 3\ntrials = 2000\nreplications = 2\npredictor_lrs = [0.02, 0.05]\n\
[[cells]]\ncondition = \"tp\"\n[[cells]]\ncondition = \"sap-td\"\n";

/// The width and height of a PNG, after checking its signature, its IHDR
/// and that it decodes.
fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", path.display());
    assert_eq!(&bytes[12..16], b"IHDR");
    let decoder = png::Decoder::new(std::io::Cursor::new(&bytes));
    let mut reader = decoder.read_info().expect("a valid PNG header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("a decodable PNG");
    assert!(buf.iter().any(|&b| b != 255), "not blank");
    (info.width, info.height)
}

#[test]
fn a_small_experiment_runs_end_to_end_and_its_rows_equal_imsim_run() {
    let dir = scratch("experiment-small");
    let file = experiment_file(&dir, "small.toml", SMALL);
    let out = dir.join("out");
    let (f, o) = (file.to_str().unwrap(), out.to_str().unwrap());
    let stdout = imsim(["experiment", f, "--out", o, "--group-size", "3"]).stdout();
    assert!(stdout.contains("8 replications in 4 cells"), "{stdout}");

    let csv = std::fs::read_to_string(out.join("replications.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 9);
    // Every cell's rows equal `imsim run`'s for the same cell and seed, bit for bit.
    for (c, (condition, lr)) in
        [("tp", "0.02"), ("tp", "0.05"), ("sap-td", "0.02"), ("sap-td", "0.05")].iter().enumerate()
    {
        let run_dir = dir.join(format!("run-{condition}-{lr}"));
        imsim([
            "run",
            "--condition",
            condition,
            "--predictor-lr",
            lr,
            "--replications",
            "2",
            "--trials",
            "2000",
        ])
        .args(["--seed", "3", "--out", run_dir.to_str().unwrap()])
        .ok();
        let run_csv = std::fs::read_to_string(run_dir.join("replications.csv")).unwrap();
        let run_lines: Vec<&str> = run_csv.lines().collect();
        assert_eq!(run_lines[0], lines[0]);
        assert_eq!(run_lines[1..], lines[1 + 2 * c..3 + 2 * c], "{condition} {lr}");
    }

    let cells = std::fs::read_to_string(out.join("cells.csv")).unwrap();
    let cell_lines: Vec<&str> = cells.lines().collect();
    assert_eq!(cell_lines.len(), 5);
    assert!(cell_lines[0].starts_with("condition,predictor_lr,n,reached,trials,ttc_mean_reached,"));
    assert!(cell_lines[1].starts_with("tp,0.02,2,0,2000,,,,"), "{cells}");
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("experiment.json")).unwrap()).unwrap();
    assert_eq!(json["seed"], 3);
    assert_eq!(json["cells"].as_array().unwrap().len(), 4);
    assert_eq!(json["cells"][3]["condition"], "sap-td");
    assert_eq!(json["params"]["selector"]["tau"], 0.01);

    assert_eq!(png_size(&out.join("fig3.png")), fig3_size(2, 2));
    for c in ["tp", "sap-td"] {
        assert_eq!(png_size(&out.join(format!("fig4-5-{c}.png"))), FIG45_SIZE);
    }

    // A finished directory is not overwritten without --force.
    imsim(["experiment", f, "--out", o]).refused(
        2,
        "already holds the results of `imsim experiment` or `imsim merge` (cells.csv); pass --force",
    );

    // `imsim plot DIR` redraws every figure from the files in DIR, the same
    // bytes: fig3 from cells.csv, Figures 4–5 from the representative
    // replications' MCAP logs (level summary, one per replication).
    let figures = ["fig3.png", "fig4-5-tp.png", "fig4-5-sap-td.png"];
    let before: Vec<Vec<u8>> = figures.iter().map(|f| std::fs::read(out.join(f)).unwrap()).collect();
    for f in figures {
        std::fs::remove_file(out.join(f)).unwrap();
    }
    imsim(["plot", o]).ok();
    for (f, bytes) in figures.iter().zip(&before) {
        assert_eq!(&std::fs::read(out.join(f)).unwrap(), bytes, "{f} redrawn from the files in DIR");
    }
    assert_eq!(std::fs::read_dir(out.join("logs/tp/lr-0.02")).unwrap().count(), 2);

    // `imsim plot FILE.mcap` draws one replication's Figures 4–5 beside it.
    let log = out.join("logs/sap-td/lr-0.05/rep-1.mcap");
    imsim(["plot", log.to_str().unwrap()]).ok();
    assert_eq!(png_size(&log.with_extension("png")), FIG45_SIZE);
}

#[test]
fn rows_do_not_depend_on_the_grouping_into_groups() {
    let e = parse(SMALL, "small", "small", &Overriding { trials: Some(1500), ..Default::default() }).unwrap();
    let run = |group_size: usize, threads: usize| {
        let feed = Feed::quiet();
        let done = experiment::run(&e, 0..8, group_size, threads, Default::default(), &feed);
        let done = done.unwrap().done().expect("not interrupted");
        let fed = feed.status();
        assert_eq!((fed.trials, fed.replications), (8 * 1500, 8), "every trial and replication fed");
        done
    };
    let all = run(usize::MAX, 1);
    assert_eq!(all.outcomes.len(), 8);
    for (group_size, threads) in [(1, 2), (3, 2), (3, 1)] {
        let other = run(group_size, threads);
        assert_eq!(other.outcomes, all.outcomes, "group size {group_size}, {threads} threads");
    }
    let rows = experiment_rows(&e, 0..8, &all.outcomes).unwrap();
    let ids: Vec<(String, u32)> = rows.iter().map(|r| (r.condition.to_string(), r.replication)).collect();
    assert_eq!(ids[..3], [("tp".into(), 0), ("tp".into(), 1), ("tp".into(), 0)]);
}

#[test]
fn fig45_draws_one_replication_from_its_evaluations() {
    let e =
        parse(SMALL, "small", "small", &Overriding { replications: Some(1), ..Default::default() }).unwrap();
    let tp = init(0, Condition::Tp, 0.02, 0, 2000);
    let (_, history, _) = run(&params_every(500), &[tp], false);
    let evals = &history.evals[0];
    assert_eq!(evals.len(), 5, "evaluations at trials 0, 500, …, 2000");
    let dir = scratch("experiment-fig45");
    let path = dir.join("fig.png");
    let classes: Vec<_> = e.params.objects.iter().map(|o| o.class).collect();
    fig45(&path, evals, &learnable_tasks(&e.params), &classes, "tp", None, FIG45_TRIALS).unwrap();
    assert_eq!(png_size(&path), FIG45_SIZE);
    let bad = fig45(&dir.join("missing/fig.png"), evals, &[], &[], "x", None, 10).unwrap_err().to_string();
    assert!(bad.starts_with("cannot draw ") && !bad.contains('\n'), "{bad}");
}

#[test]
fn experiment_and_plot_input_errors_are_one_line_with_exit_code_2() {
    let dir = scratch("experiment-bad");
    let bad = experiment_file(
        &dir,
        "bad.toml",
        "trials = 10\nreplications = 1\n[[cells]]\ncondition = \"tp\"\npredictor_lr = [0.1]\n",
    );
    let cases: Vec<(Vec<String>, String)> = vec![
        (
            vec!["experiment".into(), bad.display().to_string()],
            format!(
                "{}: unknown key `cells[0].predictor_lr` (did you mean `cells[0].predictor_lrs`?)",
                bad.display()
            ),
        ),
        (
            vec!["experiment".into(), dir.join("none.toml").display().to_string()],
            "cannot read experiment".into(),
        ),
        (
            vec!["experiment".into(), "--set".into(), "selector.tau=0".into()],
            "the embedded paper.toml: selector.tau must be > 0, got 0".into(),
        ),
        (vec!["plot".into(), dir.display().to_string()], "cells.csv: No such file".into()),
        (vec!["plot".into(), bad.display().to_string()], "not an experiment directory or a .mcap log".into()),
        (vec!["plot".into(), dir.join("x.mcap").display().to_string()], "x.mcap: missing".into()),
    ];
    for (args, expected) in cases {
        imsim(&args).refused(2, &expected);
    }
}

#[test]
fn variants_run_every_cell_under_each_configuration() {
    let dir = scratch("experiment-variants");
    let file = experiment_file(
        &dir,
        "rho.toml",
        "seed = 2\ntrials = 1500\nreplications = 2\npredictor_lrs = [0.05]\n\
         [[cells]]\ncondition = \"tp\"\n[[cells]]\ncondition = \"tp-pi\"\n\
         [[variants]]\nname = \"rho-1.0\"\nparams = { environment.touch_probability = 1.0 }\n\
         [[variants]]\nname = \"rho-0.5\"\nparams = { environment.touch_probability = 0.5 }\n",
    );
    let out = dir.join("out");
    imsim(["experiment", file.to_str().unwrap(), "--out", out.to_str().unwrap()]).ok();
    let csv = std::fs::read_to_string(out.join("variants.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert!(lines[0].starts_with("variant,condition,predictor_lr,n,reached"), "{csv}");
    let cells: Vec<String> =
        lines[1..].iter().map(|l| l.split(',').take(2).collect::<Vec<_>>().join(",")).collect();
    assert_eq!(cells, ["rho-1.0,tp", "rho-1.0,tp-pi", "rho-0.5,tp", "rho-0.5,tp-pi"]);
    assert_eq!(png_size(&out.join("fig-variants.png")), fig3_size(2, 2));
    // `variants.csv` alone (as docs/results/ keeps it) redraws the same figure.
    let kept = dir.join("kept");
    std::fs::create_dir_all(&kept).unwrap();
    std::fs::copy(out.join("variants.csv"), kept.join("variants.csv")).unwrap();
    imsim(["plot", kept.to_str().unwrap()]).ok();
    assert_eq!(
        std::fs::read(kept.join("fig-variants.png")).unwrap(),
        std::fs::read(out.join("fig-variants.png")).unwrap()
    );
    // ρ = 1.0 is the default: its rows are `imsim run`'s with no option at all.
    let rows = |path: &Path| {
        std::fs::read_to_string(path).unwrap().lines().skip(1).map(String::from).collect::<Vec<_>>()
    };
    let run_dir = dir.join("run");
    imsim("run --condition tp --replications 2 --trials 1500 --seed 2".split(' '))
        .args(["--out", run_dir.to_str().unwrap()])
        .ok();
    let variant_rows = rows(&out.join("rho-1.0/replications.csv"));
    assert_eq!(variant_rows[..2], rows(&run_dir.join("replications.csv"))[..]);
    // ρ = 0.5 changes the trajectories (same seeds, different touches).
    assert_ne!(rows(&out.join("rho-0.5/replications.csv"))[..2], variant_rows[..2]);
    // A finished directory is refused without --force.
    imsim(["experiment", file.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .refused(2, "already holds the results of `imsim experiment` (with variants)");
}

/// A run draws `curves.png` (issue 37), and `imsim plot RUN_DIR` redraws it
/// from the logs, the same bytes.
#[test]
fn a_run_draws_its_learning_curves_and_plot_redraws_them() {
    let dir = scratch("run-curves");
    let d = dir.to_str().unwrap();
    imsim(["run", "--condition", "tp", "--replications", "3", "--trials", "2000", "--out", d]).ok();
    let curves = dir.join("curves.png");
    assert_eq!(png_size(&curves), imsim::report::curves::CURVES_SIZE);
    let drawn = std::fs::read(&curves).unwrap();
    std::fs::remove_file(&curves).unwrap();
    let said = imsim(["plot", d]).stdout();
    assert!(said.contains("curves.png"), "{said}");
    assert_eq!(std::fs::read(&curves).unwrap(), drawn);
}

/// `imsim plot` of an experiment with variants (issue 23) redraws every
/// figure byte for byte, and changes nothing else.
#[test]
fn plot_redraws_an_experiment_with_variants_byte_for_byte() {
    let dir = scratch("issue-23-plot");
    let spec = experiment_file(&dir, "variants.toml", TWO_VARIANTS);
    let out = dir.join("out");
    paired_experiment(&spec, &out, &[]).ok();
    let figures = ["fig-variants.png", "a/fig3.png", "b/fig3.png", "a/fig4-5-tp.png"];
    let drawn: Vec<Vec<u8>> = figures.iter().map(|f| std::fs::read(out.join(f)).unwrap()).collect();
    for f in figures {
        std::fs::remove_file(out.join(f)).unwrap();
    }
    let csv = std::fs::read(out.join("variants.csv")).unwrap();
    imsim(["plot", out.to_str().unwrap()]).ok();
    for (f, bytes) in figures.iter().zip(&drawn) {
        assert!(std::fs::read(out.join(f)).unwrap() == *bytes, "{f} redrawn byte for byte");
    }
    assert_eq!(std::fs::read(out.join("variants.csv")).unwrap(), csv, "plot only draws");
}
