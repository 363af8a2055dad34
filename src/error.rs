//! The application's errors: typed where a caller adds context or a test
//! asks what went wrong (a configuration key, a file that cannot be
//! written, a run whose work is kept), each one line, and the exit code it
//! maps to.

use imsim_systems::params::ParamsError;
use std::path::PathBuf;

/// What went wrong, classed by who can fix it.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A configuration key with a bad value, or one imsim does not know
    /// (exit code 2): in a config or experiment file, `--set`, or a manifest.
    #[error("{0}")]
    Config(Box<ConfigError>),
    /// An input file that cannot be read (exit code 2): its role (e.g.
    /// "config", "experiment"; may be empty), the file, what the system said.
    #[error("cannot read {}{}: {source}", if what.is_empty() { String::new() } else { format!("{what} ") }, path.display())]
    Unreadable {
        /// The file's role in the command, for the message.
        what: String,
        /// The file.
        path: PathBuf,
        /// What the system said.
        source: std::io::Error,
    },
    /// Bad input of another kind: an argument, a file's content (exit code 2).
    #[error("{0}")]
    Input(String),
    /// A file or directory that could not be written, created, removed or
    /// locked (exit code 1), with what the system said.
    #[error("cannot {action} {}: {source}", path.display())]
    Io {
        /// What imsim tried, e.g. "write", "create output directory".
        action: String,
        /// The file or directory.
        path: PathBuf,
        /// What the system said (e.g. "No space left on device").
        source: std::io::Error,
    },
    /// The run could not write or finish its results (exit code 1).
    #[error("{0}")]
    Output(String),
    /// A run stopped by an error after its groups checkpointed: the cause,
    /// and the command that goes on once it is fixed (the cause's exit code).
    #[error("{cause}; the work up to each group's last checkpoint is kept: fix the cause, then {resume}")]
    Kept {
        /// What stopped the run.
        cause: Box<Error>,
        /// The command that continues it (`imsim resume DIR`).
        resume: String,
    },
    /// A check the command performs failed, e.g. the calibration rule (exit code 1).
    #[error("{0}")]
    Check(String),
    /// A signal stopped the run after a checkpoint (exit code 128 + the signal).
    #[error("{message}")]
    Interrupted {
        /// What happened and how to go on.
        message: String,
        /// The signal.
        signal: i32,
    },
}

impl Error {
    /// The process exit code for this error.
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::Config(_) | Error::Unreadable { .. } | Error::Input(_) => 2,
            Error::Io { .. } | Error::Output(_) | Error::Check(_) => 1,
            Error::Kept { cause, .. } => cause.exit_code(),
            Error::Interrupted { signal, .. } => exit_status(*signal),
        }
    }
}

/// A signal's conventional exit status (128 + its number).
pub fn exit_status(signal: i32) -> u8 {
    u8::try_from(128 + signal).unwrap_or(1)
}

/// A rejected configuration: where it was read, under which variant of an
/// experiment, the key and what is wrong with it.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{file}: {}{problem}", within.as_ref().map_or(String::new(), |(i, name)| format!("variants[{i}] ({name}): ")))]
pub struct ConfigError {
    /// The file (or `--set`, `config`) the value came from.
    pub file: String,
    /// The experiment variant (index, name) whose parameters hold the value,
    /// when the key path does not say it.
    pub within: Option<(usize, String)>,
    /// What is wrong.
    pub problem: Problem,
}

/// What is wrong with a configuration key, as one message naming the key.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Problem {
    /// A value out of its allowed range: key, range and value.
    #[error("{0}")]
    Range(ParamsError),
    /// A key that must hold a table holds another type.
    #[error("{key} must be a table, got {got}")]
    NotATable {
        /// The dotted key.
        key: String,
        /// The TOML type given.
        got: String,
    },
    /// A key imsim does not know, with the nearest known one.
    #[error("unknown key `{key}`{}", suggestion.as_ref().map_or(String::new(), |s| format!(" (did you mean `{s}`?)")))]
    Unknown {
        /// The dotted key.
        key: String,
        /// The nearest known key, dotted.
        suggestion: Option<String>,
    },
    /// An enumerated key given something other than one of its strings.
    #[error("{key} must be one of {} (a string), got {got}", choice_list(allowed))]
    Choice {
        /// The dotted key.
        key: String,
        /// The strings it takes.
        allowed: Vec<String>,
        /// What was given: a quoted string, or the TOML type and value.
        got: String,
    },
    /// A value of the wrong type or form for its key.
    #[error("{key}: {message} (got {got})")]
    Type {
        /// The dotted key.
        key: String,
        /// What the parser said.
        message: String,
        /// The TOML type given.
        got: String,
    },
    /// Text that is not TOML.
    #[error("invalid TOML{}: {message}", line.map_or(String::new(), |l| format!(" at line {l}")))]
    Syntax {
        /// The line of the error, when the parser says.
        line: Option<usize>,
        /// What the parser said.
        message: String,
    },
    /// Anything else, as the parser or check says it.
    #[error("{0}")]
    Other(String),
}

/// `"a"`, `"b"` or `"c"`.
fn choice_list(allowed: &[String]) -> String {
    let quoted: Vec<String> = allowed.iter().map(|a| format!("\"{a}\"")).collect();
    match quoted.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
        _ => quoted.join(""),
    }
}

impl ConfigError {
    /// An error in `source`.
    pub fn new(file: &str, problem: Problem) -> Self {
        Self { file: file.to_string(), within: None, problem }
    }
}

impl Error {
    /// The error of `action` (e.g. "write") on `path`.
    pub fn io(action: &str, path: &std::path::Path, source: std::io::Error) -> Self {
        Error::Io { action: action.to_string(), path: path.to_path_buf(), source }
    }

    /// The error of reading `path` (a `what`, e.g. "config"; or "").
    pub fn unreadable(what: &str, path: &std::path::Path, source: std::io::Error) -> Self {
        Error::Unreadable { what: what.to_string(), path: path.to_path_buf(), source }
    }

    /// The error, said of variant `i` (`name`) of an experiment when the
    /// key path does not already say which variant it is in.
    pub fn in_variant(self, i: usize, name: &str) -> Self {
        match self {
            Error::Config(mut c) if c.within.is_none() && !c.problem.names_variant() => {
                c.within = Some((i, name.to_string()));
                Error::Config(c)
            }
            e => e,
        }
    }
}

impl From<ConfigError> for Error {
    fn from(e: ConfigError) -> Self {
        Error::Config(Box::new(e))
    }
}

impl Problem {
    /// Whether the key path already names an experiment variant.
    fn names_variant(&self) -> bool {
        match self {
            Problem::NotATable { key, .. }
            | Problem::Unknown { key, .. }
            | Problem::Type { key, .. }
            | Problem::Choice { key, .. } => key.starts_with("variants["),
            _ => false,
        }
    }
}

/// Result with the application's error.
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_config_error_names_the_file_the_variant_the_key_and_the_value() {
        let range = ParamsError { field: "selector.tau".into(), allowed: "> 0".into(), got: "-1".into() };
        let e = Error::from(ConfigError::new("x.toml", Problem::Range(range)));
        assert_eq!(e.to_string(), "x.toml: selector.tau must be > 0, got -1");
        assert_eq!(e.exit_code(), 2);
        let e = e.in_variant(2, "rho-0.7");
        assert_eq!(e.to_string(), "x.toml: variants[2] (rho-0.7): selector.tau must be > 0, got -1");
        let unknown = Problem::Unknown { key: "variants[0].params.selector.taux".into(), suggestion: None };
        let e = Error::from(ConfigError::new("x.toml", unknown)).in_variant(0, "v");
        assert_eq!(e.to_string(), "x.toml: unknown key `variants[0].params.selector.taux`", "said once");
        let e = Error::from(ConfigError::new("f", Problem::Syntax { line: Some(3), message: "m".into() }));
        assert_eq!(e.to_string(), "f: invalid TOML at line 3: m");
    }

    #[test]
    fn kept_work_says_how_to_go_on_with_its_cause_exit_code() {
        let cause = Error::io("write", std::path::Path::new("d/r.csv"), std::io::Error::other("disk full"));
        assert_eq!(cause.exit_code(), 1);
        let e = Error::Kept { cause: Box::new(cause), resume: "`imsim resume d`".into() };
        assert_eq!(
            e.to_string(),
            "cannot write d/r.csv: disk full; the work up to each group's last checkpoint is kept: fix the cause, then `imsim resume d`"
        );
        assert_eq!(e.exit_code(), 1);
    }
}
