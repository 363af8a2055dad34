//! The command line: one `clap` derive, one variant per subcommand; the
//! `///` above each is its help.
// The `///` comments here are clap's help texts, printed as written
// (`<seed>`, `[params]`), not Markdown for rustdoc.
#![allow(rustdoc::broken_intra_doc_links, rustdoc::invalid_html_tags, rustdoc::bare_urls)]

use crate::config;
use crate::log::LogLevel;
use crate::outdir::shard::Shard;
use clap::{Args, Parser, Subcommand};
use imsim_systems::Condition;
use std::path::PathBuf;

/// imsim: a deterministic ECS batch simulator for intrinsic-motivation research.
#[derive(Debug, Parser)]
#[command(name = "imsim", version, about)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a batch of replications of one condition and write their results.
    Run(RunArgs),
    /// Measure each task's difficulty with lone experts and check the layout (docs/model.md §1).
    Calibrate(CalibrateArgs),
    /// Run every cell of an experiment file (default: the paper's matrix) and draw Figures 3–5.
    Experiment(ExperimentArgs),
    /// Redraw the figures of an experiment directory, or Figures 4–5 of one replication's log.
    Plot(PlotArgs),
    /// Print what an imsim log (FILE.mcap) holds and the run's numbers recomputed from it.
    Inspect(InspectArgs),
    /// Continue an interrupted `run` or `experiment` from its checkpoints (results bit-identical to an uninterrupted run).
    Resume(ResumeArgs),
    /// Put the shards of an experiment (`experiment --shard K/N`) together: the results one machine writes, byte for byte.
    Merge(MergeArgs),
    /// Rebuild the evaluations table (every /eval record: one row per replication, evaluation and task) from the logs of a finished run or experiment.
    Export(ExportArgs),
}

/// Checkpoint options of the commands that can be interrupted and resumed.
#[derive(Debug, Args)]
pub struct CheckpointArgs {
    /// Write each group's state every N training trials (per replication;
    /// 0: only on SIGINT/SIGTERM). `imsim resume DIR` continues from it.
    #[arg(long, value_name = "N", default_value_t = crate::runner::checkpoint::DEFAULT_EVERY)]
    pub checkpoint_every: u64,
    /// Testing: behave as if SIGINT arrived once a group has made N moves.
    #[arg(long, value_name = "N", hide = true)]
    pub halt_after: Option<u64>,
}

/// `imsim resume`.
#[derive(Debug, Args)]
pub struct ResumeArgs {
    /// The output directory of the interrupted run (it holds checkpoint/manifest.json).
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: Option<u32>,
    /// Testing: behave as if SIGINT arrived once a group has made N moves.
    #[arg(long, value_name = "N", hide = true)]
    pub halt_after: Option<u64>,
    /// Live view options, as the interrupted command's.
    #[command(flatten)]
    pub live: LiveArgs,
}

/// Options every simulating command shares.
#[derive(Debug, Args)]
pub struct ModelArgs {
    /// A TOML file overriding the embedded default configuration.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Override one configuration key, e.g. --set selector.tau=0.02 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: Option<u32>,
    /// Master seed of the run.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Replications per group (the runner's unit: a group runs to completion
    /// on one thread and checkpoints as one file). Results do not depend on it.
    #[arg(long, default_value_t = crate::runner::DEFAULT_GROUP_SIZE, value_parser = group_size)]
    pub group_size: usize,
}

/// Parses a group size: a whole number ≥ 1.
fn group_size(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(format!("expected a whole number >= 1, got '{s}'")),
    }
}

/// `imsim run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Condition: tp, tp-pi, sp, sap, sp-td, sap-td or random.
    #[arg(long, default_value = "tp")]
    pub condition: Condition,
    /// Predictor learning rate η_p (default: the config's predictor.lr).
    #[arg(long)]
    pub predictor_lr: Option<f64>,
    /// Replications.
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u32).range(1..))]
    pub replications: u32,
    /// Training trials per replication (1 to 10¹²).
    #[arg(long, default_value_t = 400_000, value_parser = clap::value_parser!(u64).range(1..=config::MAX_TRIALS))]
    pub trials: u64,
    /// Run only part K of N of the replications (contiguous, by index), e.g.
    /// on N machines; each replication's row is the one the whole run gives.
    #[arg(long, value_name = "K/N", value_parser = clap::value_parser!(Shard))]
    pub shard: Option<Shard>,
    /// Output directory (default: out/run-<condition>-lr-<η_p>-seed-<seed>).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Overwrite an output directory that already holds results.
    #[arg(long)]
    pub force: bool,
    /// Log level of the MCAP logs written under DIR/logs (one per replication).
    #[arg(long, value_enum, default_value_t = LogLevel::Summary)]
    pub log: LogLevel,
    /// With --log steps: log the arm channels of one training trial in N.
    #[arg(long, value_name = "N", default_value_t = 1000, value_parser = clap::value_parser!(u64).range(1..))]
    pub log_every: u64,
    /// Model options.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Checkpoint options.
    #[command(flatten)]
    pub checkpoints: CheckpointArgs,
    /// Live view options.
    #[command(flatten)]
    pub live: LiveArgs,
}

/// The live view of `run`, `experiment` and `resume` (docs/logs.md, "Watching a run live").
#[derive(Debug, Args)]
pub struct LiveArgs {
    /// Serve a live view over the Foxglove WebSocket protocol (Lichtblick,
    /// Foxglove) at ADDR = HOST:PORT (default 127.0.0.1:8765; port 0 picks a
    /// free port and prints it). It only reads: results and logs are the same.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = crate::live::DEFAULT_ADDRESS)]
    pub live: Option<crate::live::Address>,
    /// Allow --live an address that is not loopback (e.g. 0.0.0.0:8765):
    /// anyone who can reach it can watch the run (the protocol has no password).
    #[arg(long, requires = "live")]
    pub live_public: bool,
    /// Let the web page at URL (SCHEME://HOST[:PORT]) connect too (repeatable);
    /// loopback pages, the desktop apps and https://app.foxglove.dev always may.
    #[arg(long = "live-origin", value_name = "URL", requires = "live", value_parser = origin)]
    pub live_origins: Vec<String>,
    /// The replication the live view shows move by move: its index (run), or
    /// its position in the experiment's list of replications (cells in file order).
    #[arg(long, value_name = "N", default_value_t = 0, requires = "live")]
    pub live_replication: u64,
    /// Pace the shown replication at FACTOR × real time (1: 20 moves a
    /// second; from 0.01 to 1000000) for a person watching; only its group waits (default 1).
    #[arg(long, value_name = "FACTOR", num_args = 0..=1, default_missing_value = "1", requires = "live", value_parser = pace)]
    pub live_pace: Option<f64>,
}

impl LiveArgs {
    /// The live view asked for, if any.
    pub fn options(&self) -> Option<crate::live::Options> {
        self.live.clone().map(|address| crate::live::Options {
            address,
            public: self.live_public,
            origins: crate::live::Origins { named: self.live_origins.clone() },
            replication: self.live_replication,
            pace: self.live_pace,
        })
    }
}

/// The slowest pace: 0.01 × real time, a move every 5 s.
pub const MIN_PACE: f64 = 0.01;
/// The fastest pace: 10⁶ × real time.
pub const MAX_PACE: f64 = 1e6;

/// Parses a pace: a number from [`MIN_PACE`] to [`MAX_PACE`].
fn pace(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if (MIN_PACE..=MAX_PACE).contains(&x) => Ok(x),
        _ => Err(format!(
            "expected a number from 0.01 (a move every 5 s) to 1000000 (1: real time, 20 moves a second), got '{s}'"
        )),
    }
}

/// Parses a web page's origin for `--live-origin`.
fn origin(s: &str) -> Result<String, String> {
    crate::live::gate::normalise(s)
}

/// `imsim experiment`.
#[derive(Debug, Args)]
pub struct ExperimentArgs {
    /// The experiment file (default: the embedded paper experiment, experiments/paper.toml).
    #[arg(value_name = "FILE.toml")]
    pub file: Option<PathBuf>,
    /// Output directory (default: out/experiment-<file stem>-seed-<seed>).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Embedding (the Python package's experiments given as a dict or
    /// text, in a temporary file): the name FILE.toml is recorded and
    /// reported under instead of its path; its stem names the experiment.
    #[arg(long, value_name = "NAME", hide = true, requires = "file")]
    pub source: Option<String>,
    /// Overwrite an output directory that already holds a finished experiment.
    #[arg(long)]
    pub force: bool,
    /// Override the file's master seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Override every cell's training trials (e.g. for a quick trial run; 1 to 10¹²).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=config::MAX_TRIALS))]
    pub trials: Option<u64>,
    /// Override every cell's replications.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub replications: Option<u32>,
    /// Override one model key after the file's [params], e.g. --set selector.tau=0.02 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: Option<u32>,
    /// Replications per group (cells share groups). Results do not depend on it.
    #[arg(long, default_value_t = crate::runner::DEFAULT_GROUP_SIZE, value_parser = group_size)]
    pub group_size: usize,
    /// Run only part K of N of the whole replication list (variants, then
    /// cells, then replications, in file order; contiguous), e.g. one Slurm
    /// array task each; `imsim merge` puts the parts together.
    #[arg(long, value_name = "K/N", value_parser = clap::value_parser!(Shard))]
    pub shard: Option<Shard>,
    /// Checkpoint options.
    #[command(flatten)]
    pub checkpoints: CheckpointArgs,
    /// Live view options.
    #[command(flatten)]
    pub live: LiveArgs,
}

/// `imsim merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shard directories (`imsim experiment --shard K/N --out SHARD_DIR`), in any order.
    #[arg(value_name = "SHARD_DIR", required = true)]
    pub shards: Vec<PathBuf>,
    /// Where the whole experiment's results go.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Overwrite an output directory that already holds a finished experiment.
    #[arg(long)]
    pub force: bool,
}

/// `imsim export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The output directory of a finished run, experiment, shard or merge.
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
    /// The file format: parquet (zstd) or csv (floats in shortest round-trip form).
    #[arg(long, value_enum, default_value_t = crate::table::Format::Parquet)]
    pub format: crate::table::Format,
    /// Where to write it (default: DIR/evaluations.parquet, or DIR/evaluations.csv):
    /// a regular file outside DIR, never a file of the job or a special file.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Replace the --out FILE if it exists.
    #[arg(long, requires = "out")]
    pub force: bool,
}

/// `imsim plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// An experiment's output directory (redraws every figure) or one replication's FILE.mcap (its Figures 4–5, written beside it as FILE.png).
    #[arg(value_name = "DIR|FILE.mcap")]
    pub path: PathBuf,
}

/// `imsim inspect`.
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// The log to inspect.
    #[arg(value_name = "FILE.mcap")]
    pub file: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `imsim calibrate`.
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// Seeds (lone experts) per task.
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u32).range(1..))]
    pub seeds: u32,
    /// Training trials after which a lone expert counts as never reaching 95% (1 to 10¹²).
    #[arg(long, default_value_t = 100_000, value_parser = clap::value_parser!(u64).range(1..=config::MAX_TRIALS))]
    pub max_trials: u64,
    /// Evaluate the lone experts every this many trials.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
    pub eval_every: u64,
    /// Model options.
    #[command(flatten)]
    pub model: ModelArgs,
}

/// A clap error as one line: its message without the "error:" prefix, the
/// usage block and the help hint (its first paragraph, lines joined, so a
/// value holding a newline does not cut it short), then its tips (e.g. "a
/// similar argument exists: '--replications'"), after a `;`.
pub fn one_line(e: &clap::Error) -> String {
    let text = e.render().to_string();
    let mut paragraphs = text.split("\n\n");
    let join = |p: &str| p.lines().map(str::trim).collect::<Vec<_>>().join(" ");
    let first = join(paragraphs.next().unwrap_or_default());
    let mut line = first.trim_start_matches("error:").trim().to_string();
    for tip in paragraphs.map(join).filter(|p| p.starts_with("tip:")) {
        line.push_str("; ");
        line.push_str(&tip);
    }
    line
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::error::ErrorKind;

    #[test]
    fn parses_the_documented_run_command() {
        let cli = Cli::try_parse_from([
            "imsim",
            "run",
            "--condition",
            "sap-td",
            "--predictor-lr",
            "0.05",
            "--replications",
            "20",
            "--trials",
            "400000",
            "--seed",
            "1",
            "--threads",
            "2",
            "--out",
            "DIR",
        ])
        .unwrap();
        let Command::Run(run) = cli.command else { panic!("not run") };
        assert_eq!(run.condition, Condition::SapTd);
        assert_eq!(run.model.threads, Some(2));
        assert_eq!((run.log, run.log_every), (LogLevel::Summary, 1000), "the documented defaults");
    }

    #[test]
    fn parses_log_options_and_inspect() {
        let cli = Cli::try_parse_from(["imsim", "run", "--log", "steps", "--log-every", "50"]).unwrap();
        let Command::Run(run) = cli.command else { panic!("not run") };
        assert_eq!((run.log, run.log_every), (LogLevel::Steps, 50));
        let cli = Cli::try_parse_from(["imsim", "inspect", "a.mcap", "--json"]).unwrap();
        let Command::Inspect(i) = cli.command else { panic!("not inspect") };
        assert_eq!((i.file, i.json), (PathBuf::from("a.mcap"), true));
        let kind = |args: &[&str]| Cli::try_parse_from(args).unwrap_err().kind();
        assert_eq!(kind(&["imsim", "run", "--log", "everything"]), ErrorKind::InvalidValue);
        assert_eq!(kind(&["imsim", "run", "--log-every", "0"]), ErrorKind::ValueValidation);
        assert_eq!(kind(&["imsim", "inspect"]), ErrorKind::MissingRequiredArgument);
    }

    #[test]
    fn parses_the_experiment_command() {
        let cli = Cli::try_parse_from(["imsim", "experiment"]).unwrap();
        let Command::Experiment(e) = cli.command else { panic!("not experiment") };
        assert_eq!((e.file, e.group_size, e.force), (None, crate::runner::DEFAULT_GROUP_SIZE, false));
        let cli = Cli::try_parse_from([
            "imsim",
            "experiment",
            "small.toml",
            "--out",
            "DIR",
            "--group-size",
            "3",
            "--set",
            "selector.tau=0.02",
            "--trials",
            "2000",
            "--force",
        ])
        .unwrap();
        let Command::Experiment(e) = cli.command else { panic!("not experiment") };
        assert_eq!(e.file.as_deref(), Some(std::path::Path::new("small.toml")));
        assert_eq!((e.group_size, e.trials, e.sets.len(), e.force), (3, Some(2000), 1, true));
    }

    #[test]
    fn parses_the_live_options() {
        let live = |args: &[&str]| {
            let cli = Cli::try_parse_from([&["imsim", "run"], args].concat()).unwrap();
            let Command::Run(run) = cli.command else { panic!("not run") };
            run.live.options()
        };
        assert_eq!(live(&[]), None);
        let default = live(&["--live"]).unwrap();
        assert_eq!(
            (default.address.to_string(), default.replication, default.pace),
            ("127.0.0.1:8765".into(), 0, None)
        );
        let o = live(&["--live", "127.0.0.1:0", "--live-replication", "3", "--live-pace"]).unwrap();
        assert_eq!((o.address.port, o.replication, o.pace), (0, 3, Some(1.0)));
        assert_eq!(live(&["--live-pace", "2.5", "--live=localhost:9000"]).unwrap().pace, Some(2.5));
        let cli = Cli::try_parse_from(["imsim", "experiment", "e.toml", "--live", "[::1]:1"]).unwrap();
        let Command::Experiment(e) = cli.command else { panic!("not experiment") };
        assert_eq!(e.live.options().unwrap().address.host, "[::1]");
        let err = |args: &[&str]| Cli::try_parse_from([&["imsim", "run"], args].concat()).unwrap_err();
        assert_eq!(err(&["--live", "8765"]).kind(), ErrorKind::ValueValidation);
        assert!(one_line(&err(&["--live", "nohost"])).contains("expected HOST:PORT"));
        assert_eq!(err(&["--live-replication", "1"]).kind(), ErrorKind::MissingRequiredArgument);
        for bad in ["0", "inf", "NaN", "x"] {
            assert_eq!(err(&["--live", "--live-pace", bad]).kind(), ErrorKind::ValueValidation, "{bad}");
        }
    }

    #[test]
    fn rejects_bad_arguments() {
        let kind = |args: &[&str]| Cli::try_parse_from(args).unwrap_err().kind();
        assert_eq!(kind(&["imsim", "run", "--condition", "nope"]), ErrorKind::ValueValidation);
        assert_eq!(kind(&["imsim", "run", "--threads", "0"]), ErrorKind::ValueValidation);
        assert_eq!(kind(&["imsim", "run", "--replications", "0"]), ErrorKind::ValueValidation);
        assert_eq!(kind(&["imsim", "frobnicate"]), ErrorKind::InvalidSubcommand);
        assert_eq!(kind(&["imsim", "experiment", "--group-size", "0"]), ErrorKind::ValueValidation);
        assert_eq!(kind(&["imsim", "experiment", "--trials", "0"]), ErrorKind::ValueValidation);
        assert_eq!(kind(&["imsim", "plot"]), ErrorKind::MissingRequiredArgument);
    }

    #[test]
    fn clap_errors_become_one_line() {
        let e = Cli::try_parse_from(["imsim", "run", "--threads", "0"]).unwrap_err();
        let line = one_line(&e);
        assert!(line.starts_with("invalid value '0' for '--threads"), "{line}");
        assert!(!line.contains('\n'));
        let e = Cli::try_parse_from(["imsim", "run", "--condition", "tp\nsap"]).unwrap_err();
        let line = one_line(&e);
        assert!(line.starts_with("invalid value 'tp sap' for '--condition"), "{line}");
        let e = Cli::try_parse_from(["imsim", "run", "--trials", "0"]).unwrap_err();
        assert!(one_line(&e).contains("0 is not in 1..=1000000000000"), "{}", one_line(&e));
    }
}
