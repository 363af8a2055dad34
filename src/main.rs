//! The `imsim` binary: parse, run, and turn the outcome into an exit code.
//! This is the single place that prints an error and chooses the exit status.
#![forbid(unsafe_code)]

use clap::Parser;
use clap::error::ErrorKind;
use std::io::Write;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = match imsim::cli::Cli::try_parse() {
        Ok(cli) => cli,
        Err(e)
            if matches!(
                e.kind(),
                ErrorKind::DisplayHelp
                    | ErrorKind::DisplayVersion
                    | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            ) =>
        {
            e.exit()
        }
        Err(e) => {
            error(&format!("{} (see imsim --help)", imsim::cli::one_line(&e)));
            return ExitCode::from(2);
        }
    };
    match imsim::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            error(&e.to_string());
            ExitCode::from(e.exit_code())
        }
    }
}

/// Prints the one error line (a value it echoes kept on one line and short);
/// a stderr that cannot be written is no reason to panic.
fn error(message: &str) {
    let _ = writeln!(std::io::stderr(), "imsim: error: {}", imsim::console::print::one_line(message));
}
