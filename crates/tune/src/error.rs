//! The crate's error type: a bad tuning spec or base scenario (the CLI's exit-2 class), or a
//! failure while running or writing results (exit-1 class).
//!
//! A candidate gain set that makes the simulation invalid or diverge is *not* an error: it
//! is penalised ([`crate::objective`]).

use std::fmt;

/// Which class of failure.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// The spec or its base scenario is unreadable or invalid (exit status 2 in the CLI).
    /// The message starts with `FILE:LINE:COLUMN: ` and the key path when one is known.
    Spec,
    /// The tuning could not be carried out or its results not written (exit status 1).
    Run,
}

/// Why [`crate::tune`] failed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TuneError {
    /// Spec error or run failure.
    pub kind: ErrorKind,
    /// Complete, human-readable message (may span several lines).
    pub message: String,
}

impl TuneError {
    /// A spec (bad input) error.
    pub fn spec(message: impl Into<String>) -> Self {
        Self { kind: ErrorKind::Spec, message: message.into() }
    }

    /// A run failure.
    pub fn run(message: impl Into<String>) -> Self {
        Self { kind: ErrorKind::Run, message: message.into() }
    }

    /// True for [`ErrorKind::Spec`].
    pub fn is_spec(&self) -> bool {
        self.kind == ErrorKind::Spec
    }
}

impl fmt::Display for TuneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for TuneError {}

/// A located spec or scenario error is a spec error (exit status 2 in the CLI).
impl From<pmsm_scenario::LocatedError> for TuneError {
    fn from(e: pmsm_scenario::LocatedError) -> Self {
        TuneError::spec(e.to_string())
    }
}
