//! The error type of a sweep: a bad spec (naming the key path, file, line and column), a bad
//! invocation or inconsistent shard outputs, or an I/O failure while writing results.

use std::fmt;

/// Why a sweep could not run or finish. Divergent simulations are *not* errors: they are
/// recorded in `runs.csv` and counted in the summary.
#[derive(Clone, Debug, PartialEq)]
pub enum SweepError {
    /// A spec (or base scenario) value is invalid: exit status 2.
    Spec {
        /// File the value is in (the spec, the base scenario), as named by the caller.
        source: String,
        /// Dotted key path of the value in that file, e.g. `vary[1].low`; empty for a
        /// syntax error or a missing top-level key.
        path: String,
        /// 1-based line, if the value is located in the file.
        line: Option<usize>,
        /// 1-based column (in characters), if located.
        column: Option<usize>,
        /// What is wrong and what was expected, plus a source snippet if located.
        message: String,
    },
    /// Bad options or inconsistent inputs (a shard string, shard outputs that do not belong
    /// together): exit status 2.
    Usage(String),
    /// Reading or writing a file failed: exit status 1.
    Io(String),
}

impl SweepError {
    /// The process exit status the `pmsm` command uses for this error (README contract:
    /// 2 bad input or usage, 1 run failure).
    pub fn exit_code(&self) -> u8 {
        match self {
            SweepError::Spec { .. } | SweepError::Usage(_) => 2,
            SweepError::Io(_) => 1,
        }
    }

    /// The key path for [`SweepError::Spec`].
    pub fn path(&self) -> Option<&str> {
        match self {
            SweepError::Spec { path, .. } => Some(path),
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
            SweepError::Spec { source, path, line, column, message } => {
                write!(f, "{source}")?;
                if let (Some(l), Some(c)) = (line, column) {
                    write!(f, ":{l}:{c}")?;
                }
                if path.is_empty() {
                    write!(f, ": {message}")
                } else {
                    write!(f, ": `{path}`: {message}")
                }
            }
            SweepError::Usage(m) | SweepError::Io(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for SweepError {}
