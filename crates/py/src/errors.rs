//! The package's exceptions, built from the Rust errors with their fields as attributes.

use pmsm_scenario::{Document, LocatedError};
use pmsm_sim::SimError;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(
    pmsm_servo,
    ScenarioError,
    PyValueError,
    "A bad scenario, spec or override: the message is the `pmsm` command's \
     (`FILE:LINE:COL: `key.path`: what is wrong` and a source snippet); attributes `path` \
     (dotted key path, '' if none), `line`, `column` (1-based, None if unknown), `file` \
     (document name, '' for an argument), `reason` (what is wrong) and `snippet`."
);
pyo3::create_exception!(
    pmsm_servo,
    SimulationError,
    PyRuntimeError,
    "A run that stopped: it diverged or its controller faulted (`pmsm run` exits 1). \
     Attributes `time` (s, simulated), `kind` ('diverged' or 'controller_fault'), `fault` \
     (the fault bits, 0 for a divergence), `controller` (its name) and `reason`."
);
pyo3::create_exception!(
    pmsm_servo,
    ConfigError,
    PyValueError,
    "An invalid controller gain or option: attribute `field` names it as in Rust \
     (`switching.q`, `adaptation.gamma`, `ts`), `reason` says what was expected."
);

/// A [`LocatedError`] as a `ScenarioError` with its parts as attributes.
pub fn located(py: Python<'_>, e: &LocatedError) -> PyErr {
    with_attrs(py, ScenarioError::new_err(e.to_string()), |v| {
        v.setattr("path", &e.path)?;
        v.setattr("line", e.line)?;
        v.setattr("column", e.column)?;
        v.setattr("file", &e.source)?;
        v.setattr("reason", &e.message)?;
        v.setattr("snippet", &e.snippet)
    })
}

/// `err` with attributes set by `set` (or the error setting them raised).
fn with_attrs(
    py: Python<'_>,
    err: PyErr,
    set: impl FnOnce(&Bound<'_, pyo3::exceptions::PyBaseException>) -> PyResult<()>,
) -> PyErr {
    match set(err.value(py)) {
        Ok(()) => err,
        Err(other) => other,
    }
}

/// A simulator error of a run of controller `controller` of the document `doc`: a
/// validation error as a located `ScenarioError`, a divergence or a controller fault as a
/// `SimulationError` whose message is the one `pmsm run` prints.
pub fn simulation(py: Python<'_>, doc: &Document, controller: &str, e: &SimError) -> PyErr {
    let (time, kind, fault, reason) = match e {
        SimError::Invalid { .. } | SimError::Control { .. } => {
            return located(py, &doc.sim_error(e))
        }
        SimError::Diverged { time, message } => (*time, "diverged", 0, message.clone()),
        SimError::ControllerFault { time, fault } => {
            (*time, "controller_fault", fault.0, fault.to_string())
        }
    };
    let err = SimulationError::new_err(format!("{}: {e} (controller `{controller}`)", doc.name()));
    with_attrs(py, err, |v| {
        v.setattr("time", time)?;
        v.setattr("kind", kind)?;
        v.setattr("fault", fault)?;
        v.setattr("controller", controller)?;
        v.setattr("reason", reason)
    })
}

/// A configuration error about `field` as a `ConfigError`.
pub fn config(py: Python<'_>, field: &str, reason: &str) -> PyErr {
    with_attrs(py, ConfigError::new_err(format!("invalid `{field}`: {reason}")), |v| {
        v.setattr("field", field)?;
        v.setattr("reason", reason)
    })
}
