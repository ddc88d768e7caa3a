//! The one error type of the simulator: a bad configuration (naming the dotted key path of
//! the scenario file) or a run that diverged (naming the simulated time).

use std::fmt;

/// Why a simulation could not be built or did not finish.
#[derive(Clone, Debug, PartialEq)]
pub enum SimError {
    /// A configuration value is invalid. `path` is the dotted key path in the scenario
    /// file (`"motor.j"`, `"events[1].time"`, `"controllers[0].switching.q"`), so a
    /// front end can point at the line; `message` says what was expected.
    Invalid {
        /// Dotted key path of the offending value.
        path: String,
        /// What is wrong and what was expected (type, range).
        message: String,
    },
    /// The run stopped because the plant state became non-finite or exceeded a runaway
    /// bound ([`crate::RunawayLimits`]).
    Diverged {
        /// Simulated time at which the divergence was detected, s (the end of the sample
        /// interval in which it happened).
        time: f64,
        /// Which quantity and its value, e.g. `"|omega| = 3.2e5 rad/s > 1e4"`.
        message: String,
    },
}

impl SimError {
    /// An [`SimError::Invalid`] for `path`.
    pub fn invalid(path: impl Into<String>, message: impl Into<String>) -> Self {
        SimError::Invalid { path: path.into(), message: message.into() }
    }

    /// Converts a controller-core [`pmsm_control::ConfigError`] found under `prefix`
    /// (e.g. `"controllers[0]"`): the field path becomes `"controllers[0].switching.q"`.
    pub fn from_control(prefix: &str, e: pmsm_control::ConfigError) -> Self {
        let path =
            if prefix.is_empty() { e.field.to_string() } else { format!("{prefix}.{}", e.field) };
        // The control crate's Display already names the field; keep only what follows it.
        SimError::Invalid { path, message: e.to_string() }
    }

    /// The dotted key path for [`SimError::Invalid`], `None` for a divergence.
    pub fn path(&self) -> Option<&str> {
        match self {
            SimError::Invalid { path, .. } => Some(path),
            SimError::Diverged { .. } => None,
        }
    }
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::Invalid { path, message } => write!(f, "invalid `{path}`: {message}"),
            SimError::Diverged { time, message } => {
                write!(f, "simulation diverged at t = {time:.6} s: {message}")
            }
        }
    }
}

impl std::error::Error for SimError {}

/// Validation helpers: each returns `SimError::Invalid` naming `path`.
pub(crate) mod check {
    use super::SimError;

    pub fn finite(path: &str, v: f64) -> Result<f64, SimError> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(SimError::invalid(path, format!("must be a finite number, got {v}")))
        }
    }

    pub fn positive(path: &str, v: f64) -> Result<f64, SimError> {
        finite(path, v)?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err(SimError::invalid(path, format!("must be > 0, got {v}")))
        }
    }

    pub fn non_negative(path: &str, v: f64) -> Result<f64, SimError> {
        finite(path, v)?;
        if v >= 0.0 {
            Ok(v)
        } else {
            Err(SimError::invalid(path, format!("must be >= 0, got {v}")))
        }
    }

    pub fn in_range(path: &str, v: f64, lo: f64, hi: f64) -> Result<f64, SimError> {
        finite(path, v)?;
        if v >= lo && v <= hi {
            Ok(v)
        } else {
            Err(SimError::invalid(path, format!("must be in [{lo}, {hi}], got {v}")))
        }
    }
}
