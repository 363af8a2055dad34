//! The `imsim` binary: parse, run, and turn the outcome into an exit code.
//! This is the single place that prints an error and chooses the exit status.

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    match imsim::run(imsim::cli::Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("imsim: error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
