//! The application's error: a one-line message and the exit code it maps to.

/// What went wrong, classed by who can fix it.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input: a config, an argument, a file to read (exit code 2).
    #[error("{0}")]
    Input(String),
    /// The run could not write or finish its results (exit code 1).
    #[error("{0}")]
    Output(String),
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
            Error::Input(_) => 2,
            Error::Output(_) | Error::Check(_) => 1,
            Error::Interrupted { signal, .. } => crate::interrupt::exit_status(*signal),
        }
    }
}

/// Result with the application's error.
pub type Result<T, E = Error> = std::result::Result<T, E>;
