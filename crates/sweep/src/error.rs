//! The error type of a sweep: a bad spec (naming the key path, file, line and column), a bad
//! invocation or inconsistent shard outputs, or an I/O failure while writing results.

use std::fmt;

use pmsm_scenario::LocatedError;

/// Why a sweep could not run or finish. Divergent simulations are *not* errors: they are
/// recorded in `runs.csv` and counted in the summary.
#[derive(Clone, Debug, PartialEq)]
pub enum SweepError {
    /// A spec (or base scenario) value is invalid: exit status 2. The error names the file
    /// (the spec, or the base scenario), the key path in it (e.g. `vary[1].low`; empty for
    /// a syntax error or a missing top-level key), the line and column when located, and
    /// what is wrong.
    Spec(LocatedError),
    /// Bad options or inconsistent inputs (a shard string, shard outputs that do not belong
    /// together): exit status 2.
    Usage(String),
    /// Reading or writing a file failed: exit status 1.
    Io(String),
    /// Stopped through [`crate::SweepOptions::cancel`] before the end (exit status 1):
    /// nothing after the interruption was written.
    Interrupted,
}

impl SweepError {
    /// The process exit status the `pmsm` command uses for this error (README contract:
    /// 2 bad input or usage, 1 run failure).
    pub fn exit_code(&self) -> u8 {
        match self {
            SweepError::Spec(_) | SweepError::Usage(_) => 2,
            SweepError::Io(_) | SweepError::Interrupted => 1,
        }
    }

    /// The key path for [`SweepError::Spec`].
    pub fn path(&self) -> Option<&str> {
        match self {
            SweepError::Spec(e) => Some(&e.path),
            _ => None,
        }
    }

    pub(crate) fn io(what: impl fmt::Display, e: impl fmt::Display) -> Self {
        SweepError::Io(format!("{what}: {e}"))
    }
}

impl fmt::Display for SweepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SweepError::Spec(e) => e.fmt(f),
            SweepError::Usage(m) | SweepError::Io(m) => f.write_str(m),
            SweepError::Interrupted => f.write_str("the sweep was interrupted"),
        }
    }
}

impl std::error::Error for SweepError {}

impl From<LocatedError> for SweepError {
    fn from(e: LocatedError) -> Self {
        SweepError::Spec(e)
    }
}
