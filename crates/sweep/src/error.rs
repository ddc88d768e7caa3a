//! The error type of a sweep: a bad spec (naming the key path, file, line and column), a bad
//! invocation or inconsistent shard outputs, or an I/O failure while writing results. Which
//! exit status each variant gets is the CLI's policy, not this crate's.

use std::path::PathBuf;

use pmsm_output::OutputError;
use pmsm_scenario::LocatedError;

/// Why a sweep could not run or finish. Divergent simulations are *not* errors: they are
/// recorded in `runs.csv` and counted in the summary.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A spec (or base scenario) value is invalid. The error names the file (the spec, or
    /// the base scenario), the key path in it (e.g. `vary[1].low`; empty for a syntax error
    /// or a missing top-level key), the line and column when located, and what is wrong.
    #[error(transparent)]
    Spec(#[from] LocatedError),
    /// Bad options or inconsistent inputs (a shard string, shard outputs that do not belong
    /// together).
    #[error("{0}")]
    Usage(String),
    /// Reading or writing `path` failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A manifest could not be serialised.
    #[error("{}: {source}", path.display())]
    Json {
        /// The file that was to be written.
        path: PathBuf,
        /// The serialiser's error.
        source: serde_json::Error,
    },
    /// An output file could not be written atomically or a plot drawn.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The sweep was stopped by the signal `signal` (its number, e.g. 2 for SIGINT) before it
    /// finished; its temporary files were removed and no output was changed.
    #[error("interrupted by signal {signal}: stopped, temporary files removed, nothing written")]
    Interrupted {
        /// The signal number.
        signal: i32,
    },
}

impl SweepError {
    /// The key path for [`SweepError::Spec`].
    pub fn path(&self) -> Option<&str> {
        match self {
            SweepError::Spec(e) => Some(&e.path),
            _ => None,
        }
    }

    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        SweepError::Io { path: path.to_path_buf(), source }
    }
}
