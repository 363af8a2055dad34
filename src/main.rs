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
        // An interruption is no error: the line says what was kept.
        Err(e @ imsim::error::Error::Interrupted { .. }) => {
            say(&e.to_string());
            ExitCode::from(e.exit_code())
        }
        Err(e) => {
            say(&format!("error: {e}"));
            ExitCode::from(e.exit_code())
        }
    }
}

/// Prints the one error line.
fn error(message: &str) {
    say(&format!("error: {message}"));
}

/// Prints the one closing line (a value it echoes kept on one line and
/// short); a stderr that cannot be written is no reason to panic.
fn say(message: &str) {
    let _ = writeln!(std::io::stderr(), "imsim: {}", imsim::console::print::one_line(message));
}
