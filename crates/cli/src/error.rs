//! The command's error type and its mapping to exit status.
//!
//! Exit status contract (README "Output contract"): `0` success, `2` bad input or usage
//! (unreadable or invalid scenario, bad `--set`, unknown command or flag), `1` run failure
//! (the simulation diverged, or an output file could not be written).

use std::fmt;
use std::process::ExitCode;

/// Which class of failure, deciding the exit status.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorClass {
    /// Bad input or usage: exit status 2.
    Input,
    /// The run itself failed (divergence, I/O while writing results): exit status 1.
    Run,
}

/// An error the command reports on stderr before exiting.
#[derive(Debug)]
pub struct CliError {
    /// Input or run failure.
    pub class: ErrorClass,
    /// Complete, human-readable message (may span several lines).
    pub message: String,
}

impl CliError {
    /// A bad-input error (exit status 2).
    pub fn input(message: impl Into<String>) -> Self {
        CliError { class: ErrorClass::Input, message: message.into() }
    }

    /// A run failure (exit status 1).
    pub fn run(message: impl Into<String>) -> Self {
        CliError { class: ErrorClass::Run, message: message.into() }
    }

    /// The process exit status for this error.
    pub fn exit_code(&self) -> ExitCode {
        match self.class {
            ErrorClass::Input => ExitCode::from(2),
            ErrorClass::Run => ExitCode::from(1),
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for CliError {}

/// A located document error is bad input (exit status 2).
impl From<pmsm_scenario::LocatedError> for CliError {
    fn from(e: pmsm_scenario::LocatedError) -> Self {
        CliError::input(e.to_string())
    }
}

/// Result alias used by every command.
pub type Result<T> = std::result::Result<T, CliError>;
