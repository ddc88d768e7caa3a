//! The command's error type: one variant per cause, each keeping the library error it came
//! from as its [`std::error::Error::source`]. Which exit status a variant gets is decided in
//! one place, `exit_code` in `main.rs`.

use pmsm_output::OutputError;
use pmsm_scenario::LocatedError;
use pmsm_sim::SimError;
use pmsm_sweep::SweepError;
use pmsm_tune::TuneError;

/// An error the command reports on stderr before exiting.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Bad command-line input found by the command itself: an option value, an unknown
    /// built-in, an unreadable file.
    #[error("{0}")]
    Usage(String),
    /// A scenario document is invalid, located in it (file, line, column, key path).
    #[error(transparent)]
    Document(#[from] LocatedError),
    /// A simulation of the scenario `scenario` failed while running (divergence, a
    /// controller fault; a configuration error found by the simulator is a
    /// [`CliError::Document`] instead).
    #[error("{scenario}: {source}")]
    Sim {
        /// The scenario's name.
        scenario: String,
        /// The simulator's error.
        source: SimError,
    },
    /// An error with where it happened appended (`(scenario `fig3`, controller `cvsc`)`).
    #[error("{source} {context}")]
    Context {
        /// Where, in words.
        context: String,
        /// The error.
        source: Box<CliError>,
    },
    /// An output file or directory could not be written, or a plot drawn.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// Results could not be serialised.
    #[error("cannot serialise {what}: {source}")]
    Serialise {
        /// What was being serialised.
        what: &'static str,
        /// The serialiser's error.
        source: serde_json::Error,
    },
    /// `pmsm sweep` failed.
    #[error(transparent)]
    Sweep(#[from] SweepError),
    /// `pmsm analyze` failed: an option out of range, or the analysed loop's simulation.
    #[error(transparent)]
    Analyze(#[from] pmsm_analyze::AnalyzeError),
    /// `pmsm tune` failed.
    #[error(transparent)]
    Tune(#[from] TuneError),
    /// The command failed while running for a reason outside the libraries: an external
    /// program (QEMU for `pmsm pil`), the operating system (a path that cannot be resolved).
    #[error("{0}")]
    Failed(String),
}

impl CliError {
    /// [`CliError::Usage`] from any message.
    pub fn usage(message: impl Into<String>) -> Self {
        CliError::Usage(message.into())
    }

    /// [`CliError::Failed`] from any message.
    pub fn failed(message: impl Into<String>) -> Self {
        CliError::Failed(message.into())
    }

    /// The same error with `context` appended to its message.
    pub fn context(self, context: String) -> Self {
        CliError::Context { context, source: Box::new(self) }
    }
}

/// Result alias used by every command.
pub type Result<T> = std::result::Result<T, CliError>;
