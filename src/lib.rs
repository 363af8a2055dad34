//! imsim: the application around the ECS model of `imsim-systems`: the
//! configuration, batches (chunks of replications and the stepping loop),
//! the runner (groups of replications on threads, checkpoints), the jobs
//! (`run`, `experiment`) and their results, MCAP logs, the live view and
//! the command line.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod cli;
pub mod commands;
pub mod config;
pub mod console;
pub mod error;
pub mod experiment;
pub mod job;
pub mod live;
pub mod log;
pub mod outdir;
pub mod report;
pub mod runner;
pub mod table;

use error::Result;

/// Runs the parsed command line; the binary maps the result to an exit code.
pub fn run(cli: cli::Cli) -> Result<()> {
    runner::isa::choose_from_env()?;
    let done = match cli.command {
        cli::Command::Run(args) => commands::run::run(&args),
        cli::Command::Calibrate(args) => commands::calibrate::calibrate(&args),
        cli::Command::Experiment(args) => commands::experiment::experiment(&args),
        cli::Command::Plot(args) => commands::plot::plot(&args),
        cli::Command::Inspect(args) => commands::inspect::inspect(&args),
        cli::Command::Resume(args) => commands::resume::resume(&args),
        cli::Command::Merge(args) => commands::merge::merge(&args),
        cli::Command::Export(args) => commands::export::export(&args),
    };
    done.and(console::print::finish())
}
