//! The position controllers of pmsm-control as Python classes, for users who drive their
//! own plant or a hardware loop from Python.
//!
//! A controller is configured exactly like a scenario's `[[controllers]]` table: the
//! keyword arguments are that table's keys, read by the same serde types
//! ([`pmsm_sim::ControllerConfig`]) and built by the same constructor
//! ([`pmsm_sim::ControllerConfig::build`], which validates with the sample period), so an
//! invalid gain raises `ConfigError` naming the field as the Rust error does.

use pmsm_control::{
    Measurement, PositionController, Reference, SlidingModeConfig, SuperTwistingConfig,
    Telemetry as Tel,
};
use pmsm_scenario::Document;
use pmsm_sim::{AnyController, ControllerConfig, ControllerLaw, SimError};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyMapping};
use pyo3::PyClassInitializer;

use crate::convert::{json, table};
use crate::errors;

/// A position controller (base class of `SlidingMode`, `Pid`, `Cascade`, `SuperTwisting`):
/// one `update` per sample period `ts`.
#[pyclass(module = "pmsm_servo", subclass)]
pub struct Controller {
    pub(crate) config: ControllerConfig,
    pub(crate) ts: f64,
    ctl: AnyController,
}

/// The output of one `Controller.update`.
#[pyclass(module = "pmsm_servo", frozen, get_all)]
#[derive(Clone)]
pub struct Command {
    /// q-axis current command i_q*, A, after the controller's output limit (0 on a fault).
    iq_ref: f64,
    /// True if the unlimited command exceeded the output limit and was clipped.
    saturated: bool,
    /// Fault bits (0 when healthy): 1 non-finite input, 2 input beyond bounds, 4 non-finite
    /// internal state, 8 following error, 16 overspeed, 32 stale measurement.
    fault: u16,
    /// The controller's internal signals for this sample.
    telemetry: Telemetry,
}

/// Internal signals of one update; None where the controller has no such quantity.
#[pyclass(module = "pmsm_servo", frozen, get_all)]
#[derive(Clone)]
pub struct Telemetry {
    /// Sliding variable s = C e + ė (paper eq. 38), rad/s.
    s: Option<f64>,
    /// Adaptive switching gain Ê (eq. 35), A.
    e_hat: Option<f64>,
    /// Equivalent control u_eq (eq. 39), A.
    u_eq: Option<f64>,
    /// Switching term (Q sgn(s), Q sat(s/φ), Q|s|^α sgn(s), Ê sgn(s); super-twisting
    /// k₁|s|^½ sgn(s) + v), A.
    u_sw: Option<f64>,
    /// Proportional reaching term K·s (eqs. 23, 41–42), A; u_eq + u_sw + u_ks is the
    /// command before the output limit.
    u_ks: Option<f64>,
    /// Proportional, integral and derivative parts of a PID/PI output, A.
    p: Option<f64>,
    i: Option<f64>,
    d: Option<f64>,
}

impl From<Tel<f64>> for Telemetry {
    fn from(t: Tel<f64>) -> Self {
        Telemetry {
            s: t.s,
            e_hat: t.e_hat,
            u_eq: t.u_eq,
            u_sw: t.u_sw,
            u_ks: t.u_ks,
            p: t.p,
            i: t.i,
            d: t.d,
        }
    }
}

#[pymethods]
impl Telemetry {
    fn __repr__(&self) -> String {
        let f = |x: Option<f64>| x.map_or("None".to_string(), |v| format!("{v}"));
        format!(
            "Telemetry(s={}, e_hat={}, u_eq={}, u_sw={}, u_ks={}, p={}, i={}, d={})",
            f(self.s),
            f(self.e_hat),
            f(self.u_eq),
            f(self.u_sw),
            f(self.u_ks),
            f(self.p),
            f(self.i),
            f(self.d)
        )
    }
}

#[pymethods]
impl Command {
    fn __repr__(&self) -> String {
        format!(
            "Command(iq_ref={}, saturated={}, fault={})",
            self.iq_ref,
            if self.saturated { "True" } else { "False" },
            self.fault
        )
    }
}

fn sim_config_error(py: Python<'_>, e: &SimError) -> PyErr {
    match e.invalid_value() {
        Some((path, message)) => errors::config(py, path, &message),
        None => errors::config(py, "", &e.to_string()),
    }
}

impl Controller {
    /// Builds `config` for sample period `ts` (s).
    pub(crate) fn from_config(py: Python<'_>, config: ControllerConfig, ts: f64) -> PyResult<Self> {
        let ctl = config.build(ts, "").map_err(|e| sim_config_error(py, &e))?;
        Ok(Controller { config, ts, ctl })
    }

    /// A controller of `kind` from keyword arguments: the keys of a `[[controllers]]`
    /// table (TOML units: SI, angles in rad).
    fn from_kwargs(
        py: Python<'_>,
        kind: &str,
        ts: f64,
        name: Option<String>,
        gains: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let mut t = match gains {
            Some(g) => table(g.cast::<PyMapping>()?, "gains")?,
            None => toml::Table::new(),
        };
        t.insert("kind".into(), toml::Value::String(kind.into()));
        if let Some(n) = name {
            t.insert("name".into(), toml::Value::String(n));
        }
        let text = toml::to_string(&t)
            .map_err(|e| PyTypeError::new_err(format!("cannot write the gains as TOML: {e}")))?;
        let doc =
            Document::parse("gains", &text).map_err(|e| errors::config(py, &e.path, &e.message))?;
        let config: ControllerConfig =
            doc.deserialize().map_err(|e| errors::config(py, &e.path, &e.message))?;
        Controller::from_config(py, config, ts)
    }
}

#[pymethods]
impl Controller {
    /// update(theta_ref, omega_ref, alpha_ref, theta, omega, i_d=None, i_q=None) -> Command
    ///
    /// One sample: the reference θ_d (rad), θ̇_d (rad/s), θ̈_d (rad/s²) and the measured θ
    /// (rad), ω (rad/s) and, in a drive, the measured currents i_d, i_q (A). Returns the
    /// q-axis current command i_q* (A) with the telemetry. A non-finite or absurd input
    /// gives i_q* = 0 with a fault bit; nothing raises.
    #[pyo3(signature = (theta_ref, omega_ref, alpha_ref, theta, omega, i_d = None, i_q = None))]
    #[allow(clippy::too_many_arguments)]
    fn update(
        &mut self,
        theta_ref: f64,
        omega_ref: f64,
        alpha_ref: f64,
        theta: f64,
        omega: f64,
        i_d: Option<f64>,
        i_q: Option<f64>,
    ) -> Command {
        let r = Reference { theta: theta_ref, omega: omega_ref, alpha: alpha_ref };
        let currents = match (i_d, i_q) {
            (None, None) => None,
            (d, q) => Some(pmsm_control::Dq { d: d.unwrap_or(0.0), q: q.unwrap_or(0.0) }),
        };
        let m = Measurement { theta, omega, currents };
        let c = self.ctl.update(&r, &m);
        Command {
            iq_ref: c.iq_ref,
            saturated: c.saturated,
            fault: c.fault.0,
            telemetry: self.ctl.telemetry().into(),
        }
    }

    /// reset()
    ///
    /// Clears the dynamic state (integrators, Ê, filters); the configuration is kept.
    fn reset(&mut self) {
        self.ctl.reset();
    }

    /// telemetry() -> Telemetry
    ///
    /// The internal signals of the last update.
    fn telemetry(&self) -> Telemetry {
        self.ctl.telemetry().into()
    }

    /// Sample period T_s, s.
    #[getter]
    fn ts(&self) -> f64 {
        self.ts
    }

    /// The controller's name (as in a scenario's outputs).
    #[getter]
    fn name(&self) -> &str {
        &self.config.name
    }

    /// The `kind` tag: cascade, pid, sliding_mode or super_twisting.
    #[getter]
    fn kind(&self) -> &'static str {
        self.config.law.kind()
    }

    /// The configuration as a dict (the keys of a `[[controllers]]` table).
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = serde_json::to_string(&self.config)
            .map_err(|e| PyTypeError::new_err(format!("cannot serialise the config: {e}")))?;
        json(py, &text)
    }

    /// to_toml() -> str
    ///
    /// The configuration as a `[[controllers]]` table for a scenario file.
    fn to_toml(&self) -> PyResult<String> {
        let mut root = toml::Table::new();
        let value = toml::Value::try_from(&self.config)
            .map_err(|e| PyTypeError::new_err(format!("cannot write the config: {e}")))?;
        root.insert("controllers".into(), toml::Value::Array(vec![value]));
        toml::to_string(&root)
            .map_err(|e| PyTypeError::new_err(format!("cannot write the config: {e}")))
    }

    fn __repr__(&self) -> String {
        format!("{}(name={:?}, ts={})", self.class_name(), self.config.name, self.ts)
    }
}

impl Controller {
    fn class_name(&self) -> &'static str {
        match self.config.law {
            ControllerLaw::Cascade(_) => "Cascade",
            ControllerLaw::Pid(_) => "Pid",
            ControllerLaw::SlidingMode(_) => "SlidingMode",
            ControllerLaw::SuperTwisting(_) => "SuperTwisting",
        }
    }
}

/// One subclass of `Controller` per law: `Class(ts, name=None, **gains)` reads `gains` as a
/// `kind = "<kind>"` table; `$extra` are its other methods (presets, getters).
macro_rules! law_class {
    ($(#[$doc:meta])* $class:ident, $kind:literal, { $($extra:tt)* }) => {
        $(#[$doc])*
        #[pyclass(module = "pmsm_servo", extends = Controller)]
        pub struct $class;

        #[pymethods]
        impl $class {
            #[new]
            #[pyo3(signature = (ts, name = None, **gains))]
            fn new(
                py: Python<'_>,
                ts: f64,
                name: Option<String>,
                gains: Option<&Bound<'_, PyDict>>,
            ) -> PyResult<PyClassInitializer<Self>> {
                let base = Controller::from_kwargs(py, $kind, ts, name, gains)?;
                Ok(PyClassInitializer::from(base).add_subclass($class))
            }

            $($extra)*
        }

        impl $class {
            /// A preset `law` named `name` for sample period `ts`.
            #[allow(dead_code)]
            fn preset(py: Python<'_>, name: &str, law: ControllerLaw, ts: f64) -> PyResult<Py<Self>> {
                let base = Controller::from_config(py, ControllerConfig::new(name, law), ts)?;
                Py::new(py, PyClassInitializer::from(base).add_subclass($class))
            }
        }
    };
}

law_class!(
    /// The sliding-mode family (paper eqs. 35–42): CVSC, two-phase, boundary layer, power
    /// rate and adaptive two-phase VSC.
    ///
    /// `SlidingMode(ts, name=None, **gains)`: `gains` are the keys of a
    /// `kind = "sliding_mode"` table, e.g. `c=100.0, k=5.0,
    /// switching={"kind": "adaptive", "gamma": 2000.0},
    /// model={"j": 1.32e-3, "b": 0.093e-3, "kt": 0.6732, "tl": 0.0}, limit={"max": 30.0}`
    /// (C in 1/s, K in A·s/rad, Q in A, J in kg·m², B in N·m·s/rad, K_t in N·m/A).
    SlidingMode, "sliding_mode", {
        /// paper_adaptive(ts) -> SlidingMode
        ///
        /// The paper's adaptive two-phase VSC (eq. 42, §5 gains: C = 100, K₃ = 5, γ = 2000).
        #[staticmethod]
        fn paper_adaptive(py: Python<'_>, ts: f64) -> PyResult<Py<Self>> {
            let law = ControllerLaw::SlidingMode(SlidingModeConfig::paper_adaptive());
            Self::preset(py, "adaptive", law, ts)
        }

        /// paper_cvsc(ts) -> SlidingMode
        ///
        /// The paper's conventional VSC (eq. 40, §5 gains: C = 100, Q₁ = 40 A).
        #[staticmethod]
        fn paper_cvsc(py: Python<'_>, ts: f64) -> PyResult<Py<Self>> {
            Self::preset(py, "CVSC", ControllerLaw::SlidingMode(SlidingModeConfig::paper_cvsc()), ts)
        }

        /// paper_two_phase(ts) -> SlidingMode
        ///
        /// The paper's two-phase VSC (eq. 41, §5 gains: C = 100, Q₂ = 10 A, K₂ = 0.5 A·s/rad).
        #[staticmethod]
        fn paper_two_phase(py: Python<'_>, ts: f64) -> PyResult<Py<Self>> {
            let law = ControllerLaw::SlidingMode(SlidingModeConfig::paper_two_phase());
            Self::preset(py, "two-phase", law, ts)
        }

        /// Ê, A (None unless the switching is adaptive).
        #[getter]
        fn e_hat(slf: PyRef<'_, Self>) -> Option<f64> {
            slf.as_super().ctl.telemetry().e_hat
        }
    }
);

law_class!(
    /// PID `i_q* = K_P e + K_I ∫e + K_D ė` (paper Fig. 6 baseline; the defaults are its
    /// gains 200, 10, 10).
    ///
    /// `Pid(ts, name=None, **gains)`: the keys of a `kind = "pid"` table (`kp` A/rad, `ki`
    /// A/(rad·s), `kd` A·s/rad, `tf` s, `derivative_on`, `anti_windup`, `limit`, `bounds`).
    Pid, "pid", {}
);

law_class!(
    /// P-position / PI-speed cascade `ω* = K_pθ e`, `i_q* = K_pω(ω* − ω) + K_iω∫(ω* − ω)`
    /// (paper Fig. 3 baseline; the defaults are its gains 10; 5, 50).
    ///
    /// `Cascade(ts, name=None, **gains)`: the keys of a `kind = "cascade"` table (`kp_pos`
    /// 1/s, `kp_speed` A·s/rad, `ki_speed` A/rad, `speed_feedforward`, `speed_limit` rad/s,
    /// `anti_windup`, `limit`, `bounds`).
    Cascade, "cascade", {}
);

law_class!(
    /// Super-twisting second-order SMC (Levant 2003, paper ref. \[9\]):
    /// `u = u_eq + k₁|s|^½ sgn(s) + v`, `v̇ = k₂ sgn(s)`.
    ///
    /// `SuperTwisting(ts, name=None, **gains)`: the keys of a `kind = "super_twisting"`
    /// table (`c` 1/s, `model`, `k1` A·(s/rad)^½, `k2` A/s, `limit`, `bounds`).
    SuperTwisting, "super_twisting", {
        /// paper_comparison(ts) -> SuperTwisting
        ///
        /// The preset used beside the paper's controllers: C = 100, Table 1 nominal model,
        /// Levant's gains for a disturbance-rate bound of 1000 A/s.
        #[staticmethod]
        fn paper_comparison(py: Python<'_>, ts: f64) -> PyResult<Py<Self>> {
            let law = ControllerLaw::SuperTwisting(SuperTwistingConfig::paper_comparison());
            Self::preset(py, "super-twisting", law, ts)
        }
    }
);

/// Adds the controller classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Controller>()?;
    m.add_class::<Command>()?;
    m.add_class::<Telemetry>()?;
    m.add_class::<SlidingMode>()?;
    m.add_class::<Pid>()?;
    m.add_class::<Cascade>()?;
    m.add_class::<SuperTwisting>()?;
    Ok(())
}
