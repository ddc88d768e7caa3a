//! # pmsm-py
//!
//! The native part of the Python package `pmsm_servo` (built with maturin as the extension
//! module `pmsm_servo._native`; the pure-Python part, the Gymnasium wrappers and the type
//! stubs are under `crates/py/python/`).
//!
//! Every call goes through the crates the `pmsm` command uses, nothing is re-implemented:
//! loading a scenario and its `--set` overrides ([`pmsm_scenario::load()`], with the same
//! located errors), runs ([`pmsm_sim::Simulation::run_trace`]), sweeps ([`pmsm_sweep::run()`]),
//! tuning ([`pmsm_tune::tune()`]) and the controllers ([`pmsm_sim::ControllerConfig::build`],
//! the same schema as a scenario's `[[controllers]]` table).
//!
//! Entry points release the GIL while Rust works ([`Python::detach`]). A Rust panic never
//! crosses into the interpreter as an abort: pyo3 catches it at every entry point and raises
//! `pyo3_runtime.PanicException`.

mod controllers;
mod convert;

mod env;
mod errors;
mod scenario;
mod studies;

use pyo3::prelude::*;

/// The extension module `pmsm_servo._native`; `pmsm_servo` re-exports everything in it.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ScenarioError", py.get_type::<errors::ScenarioError>())?;
    m.add("SimulationError", py.get_type::<errors::SimulationError>())?;
    m.add("ConfigError", py.get_type::<errors::ConfigError>())?;
    m.add_function(wrap_pyfunction!(scenario::scenario, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::builtins, m)?)?;
    m.add_class::<scenario::Scenario>()?;
    m.add_class::<scenario::RunResult>()?;
    m.add_function(wrap_pyfunction!(studies::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(studies::tune, m)?)?;
    m.add_class::<studies::SweepResult>()?;
    m.add_class::<studies::TuneResult>()?;
    controllers::register(m)?;
    m.add_class::<env::PositionCore>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
