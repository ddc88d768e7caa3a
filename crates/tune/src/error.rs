//! The crate's error type: a bad tuning spec or base scenario, or a failure while running or
//! writing results. Which exit status each variant gets is the CLI's policy, not this crate's.
//!
//! A candidate gain set that makes the simulation invalid or diverge is *not* an error: it
//! is penalised ([`crate::objective`]).

use pmsm_output::OutputError;
use pmsm_scenario::LocatedError;

/// Why [`crate::tune`] failed.
#[derive(Debug, thiserror::Error)]
pub enum TuneError {
    /// The spec or its base scenario is unreadable or invalid, located: the message starts
    /// with `FILE:LINE:COLUMN: ` and the key path when one is known.
    #[error(transparent)]
    Spec(#[from] LocatedError),
    /// The spec is invalid in a way no single key is to blame for (the budget override, the
    /// start gains giving an invalid scenario).
    #[error("{0}")]
    InvalidSpec(String),
    /// The worker threads could not be started.
    #[error("cannot start threads: {0}")]
    Threads(#[from] rayon::ThreadPoolBuildError),
    /// An output file could not be written or a plot drawn.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The results could not be serialised.
    #[error("{0}")]
    Json(#[from] serde_json::Error),
    /// The tuned scenario could not be built or does not read back (a bug, not bad input).
    #[error("{0}")]
    Internal(String),
    /// The tuning was stopped by the signal `signal` (its number, e.g. 2 for SIGINT; the
    /// value of [`crate::TuneOptions::stop`]) before it finished: nothing was written.
    #[error("interrupted by signal {signal}: stopped, nothing written")]
    Interrupted {
        /// The signal number.
        signal: i32,
    },
}
