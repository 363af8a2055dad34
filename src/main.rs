//! The `imsim` binary: parse, run, and turn the outcome into an exit code.
//! This is the single place that prints an error and chooses the exit status.
#![forbid(unsafe_code)]

use clap::Parser;
use clap::error::ErrorKind;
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
            imsim::console::notice::error(&format!("{} (see imsim --help)", imsim::cli::one_line(&e)));
            return ExitCode::from(2);
        }
    };
    match imsim::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        // An interruption is no error: the line says what was kept.
        Err(e @ imsim::error::Error::Interrupted { .. }) => {
            imsim::console::notice::note(&e.to_string());
            ExitCode::from(e.exit_code())
        }
        Err(e) => {
            imsim::console::notice::error(&e.to_string());
            ExitCode::from(e.exit_code())
        }
    }
}
