//! The one error type of the simulator: a bad configuration (naming the dotted key path of
//! the scenario file), a run that diverged or a run whose controller faulted (both naming
//! the simulated time).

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
    /// A controller configuration was refused by the controller core (`pmsm_control`):
    /// `path` is the dotted key path of the field (`"controllers[0].switching.q"`), the
    /// core's error is the [`std::error::Error::source`].
    Control {
        /// Dotted key path of the offending field.
        path: String,
        /// The core's error (field, value, what was expected).
        source: pmsm_control::ConfigError,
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
    /// The run stopped at the first sample where the controller raised a fault
    /// (`pmsm_control::Fault`: a non-finite or out-of-bounds reference or measurement, a
    /// non-finite internal state, a supervisor trip). A faulted controller outputs the safe
    /// command (0 A), so a run that carried on would silently measure a dead drive.
    ControllerFault {
        /// Time of the faulted sample, s (its row, with the fault bits and the 0 A safe
        /// command, is the last one the sink received).
        time: f64,
        /// The fault bits; their `Display` names them, e.g. `input beyond bounds`.
        fault: pmsm_control::Fault,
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
        SimError::Control { path, source: e }
    }

    /// A [`SimError::ControllerFault`] at `time` for the fault bits `fault`.
    pub fn controller_fault(time: f64, fault: pmsm_control::Fault) -> Self {
        SimError::ControllerFault { time, fault }
    }

    /// The dotted key path for [`SimError::Invalid`] and [`SimError::Control`], `None` for
    /// a run failure.
    pub fn path(&self) -> Option<&str> {
        match self {
            SimError::Invalid { path, .. } | SimError::Control { path, .. } => Some(path),
            SimError::Diverged { .. } | SimError::ControllerFault { .. } => None,
        }
    }

    /// For a configuration error ([`SimError::Invalid`], [`SimError::Control`]): the key
    /// path and what is wrong with it; `None` for a run failure.
    pub fn invalid_value(&self) -> Option<(&str, String)> {
        match self {
            SimError::Invalid { path, message } => Some((path, message.clone())),
            SimError::Control { path, source } => Some((path, source.to_string())),
            SimError::Diverged { .. } | SimError::ControllerFault { .. } => None,
        }
    }
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::Invalid { path, message } => write!(f, "invalid `{path}`: {message}"),
            SimError::Control { path, source } => write!(f, "invalid `{path}`: {source}"),
            SimError::Diverged { time, message } => {
                write!(f, "simulation diverged at t = {time:.6} s: {message}")
            }
            SimError::ControllerFault { time, fault } => {
                write!(
                    f,
                    "controller fault at t = {time:.6} s: {fault} (fault bits {:#06x})",
                    fault.0
                )
            }
        }
    }
}

impl std::error::Error for SimError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            SimError::Control { source, .. } => Some(source),
            SimError::Invalid { .. }
            | SimError::Diverged { .. }
            | SimError::ControllerFault { .. } => None,
        }
    }
}

/// Validation helpers: each returns `SimError::Invalid` naming `path`.
pub(crate) mod check {
    use super::SimError;
    use pmsm_control::Short;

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
            Err(SimError::invalid(path, format!("must be >= 0, got {}", Short(v))))
        }
    }

    pub fn in_range(path: &str, v: f64, lo: f64, hi: f64) -> Result<f64, SimError> {
        finite(path, v)?;
        if v >= lo && v <= hi {
            Ok(v)
        } else {
            let (lo, hi, v) = (Short(lo), Short(hi), Short(v));
            Err(SimError::invalid(path, format!("must be in [{lo}, {hi}], got {v}")))
        }
    }
}
