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
        /// The fault bits (`pmsm_control::Fault.0`).
        fault: u16,
        /// The fault bits in words, comma separated, e.g. `"input beyond bounds"`.
        message: String,
    },
}

/// The names of the bits of a `pmsm_control::Fault` set, comma separated (unknown bits as
/// `bit N`); `"none"` for an empty set.
pub(crate) fn fault_names(fault: u16) -> String {
    use pmsm_control::Fault;
    const NAMES: [(Fault, &str); 6] = [
        (Fault::NON_FINITE_INPUT, "non-finite input"),
        (Fault::ABSURD_INPUT, "input beyond bounds"),
        (Fault::NON_FINITE_STATE, "non-finite internal state"),
        (Fault::FOLLOWING_ERROR, "following error beyond its bound"),
        (Fault::OVERSPEED, "overspeed"),
        (Fault::STALE_MEASUREMENT, "stale measurement"),
    ];
    let known = NAMES.iter().fold(0u16, |a, (f, _)| a | f.0);
    let mut parts: Vec<String> = NAMES
        .iter()
        .filter(|(f, _)| Fault(fault).contains(*f))
        .map(|(_, n)| n.to_string())
        .collect();
    parts.extend((0..16).filter(|b| fault & !known & (1 << b) != 0).map(|b| format!("bit {b}")));
    if parts.is_empty() {
        "none".into()
    } else {
        parts.join(", ")
    }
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

    /// A [`SimError::ControllerFault`] at `time` for the fault bits `fault`.
    pub fn controller_fault(time: f64, fault: u16) -> Self {
        SimError::ControllerFault { time, fault, message: fault_names(fault) }
    }

    /// The dotted key path for [`SimError::Invalid`], `None` for a run failure.
    pub fn path(&self) -> Option<&str> {
        match self {
            SimError::Invalid { path, .. } => Some(path),
            SimError::Diverged { .. } | SimError::ControllerFault { .. } => None,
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
            SimError::ControllerFault { time, fault, message } => {
                write!(
                    f,
                    "controller fault at t = {time:.6} s: {message} (fault bits {fault:#06x})"
                )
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fault_names_name_every_bit() {
        assert_eq!(fault_names(0), "none");
        assert_eq!(fault_names(1 << 1), "input beyond bounds");
        // Bits 0, 2 and 10 are named; bit 5 is unknown to this version.
        assert_eq!(
            fault_names(1 | 1 << 2 | 1 << 5 | 1 << 10),
            "non-finite input, non-finite internal state, stale measurement, bit 5"
        );
    }
}
