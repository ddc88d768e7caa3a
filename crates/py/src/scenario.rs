//! `pmsm_servo.scenario()`: a scenario loaded like `pmsm run` loads it, and its runs.

use pmsm_scenario::{Kind, Loaded, Source};
use pmsm_sim::{CurrentMode, Metrics, SimError, Trace};
use pyo3::exceptions::{PyIndexError, PyKeyError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rayon::prelude::*;

use crate::convert::{columns, json, set_args};
use crate::errors;

/// A scenario read, overridden and validated exactly as `pmsm run FILE --set ...` does.
#[pyclass(module = "pmsm_servo", frozen)]
pub struct Scenario {
    source: Source,
    sets: Vec<String>,
    pub(crate) loaded: Loaded,
}

impl Scenario {
    /// Loads `source` with the `--set` arguments `sets`; errors as `ScenarioError`.
    pub(crate) fn load(py: Python<'_>, source: Source, sets: Vec<String>) -> PyResult<Self> {
        let loaded = pmsm_scenario::load(&source.name, &source.text, &sets)
            .and_then(|l| l.check_trace_size().map(|()| l))
            .map_err(|e| errors::located(py, &e))?;
        Ok(Scenario { source, sets, loaded })
    }

    /// Whether the scenario runs the dq drive model (its CSV traces have the drive columns).
    pub(crate) fn is_drive(&self) -> bool {
        matches!(self.loaded.config().current, CurrentMode::Dq(_))
    }

    /// The index of the controller named or numbered by `c`.
    pub(crate) fn controller_index(&self, c: &Bound<'_, PyAny>) -> PyResult<usize> {
        let cfg = self.loaded.config();
        if let Ok(i) = c.extract::<usize>() {
            return if i < cfg.controllers.len() {
                Ok(i)
            } else {
                Err(PyIndexError::new_err(format!(
                    "controller index {i} out of range: the scenario has {} controller(s)",
                    cfg.controllers.len()
                )))
            };
        }
        let name: String = c.extract().map_err(|_| {
            PyTypeError::new_err("`controller` must be a controller's name or index")
        })?;
        cfg.controllers.iter().position(|x| x.name == name).ok_or_else(|| {
            let names: Vec<&str> = cfg.controllers.iter().map(|x| x.name.as_str()).collect();
            PyKeyError::new_err(format!(
                "no controller `{name}` in the scenario; it has: {}",
                names.join(", ")
            ))
        })
    }
}

/// Opens `name_or_path` (a built-in name such as `fig3`, or a path ending in `.toml` or
/// containing `/`) as `pmsm` does.
pub(crate) fn open(
    py: Python<'_>,
    kind: Kind,
    name_or_path: &Bound<'_, PyAny>,
) -> PyResult<Source> {
    let reference: String = match name_or_path.extract::<String>() {
        Ok(s) => s,
        Err(_) => name_or_path.call_method0("__fspath__")?.extract()?,
    };
    pmsm_scenario::open(kind, &reference, None)
        .map_err(|m| errors::located(py, &pmsm_scenario::LocatedError::argument(m)))
}

/// scenario(name_or_path, set=None) -> Scenario
///
/// Loads a scenario: a built-in (`fig3`, `fig4`, `fig5`, `fig6`, `fig3-drive`) or a TOML
/// file (a path ending in `.toml` or containing `/`). `set` maps key paths to values, like
/// `pmsm run --set KEY=VALUE` (`{"motor.j": 2e-3, "controllers[0].k": 10.0}`; units are the
/// scenario file's: SI, angles in rad). Raises `ScenarioError` (a `ValueError`) with the
/// key path, line and column, exactly as the command prints them.
#[pyfunction]
#[pyo3(signature = (name_or_path, set = None))]
pub fn scenario(
    py: Python<'_>,
    name_or_path: &Bound<'_, PyAny>,
    set: Option<&Bound<'_, PyAny>>,
) -> PyResult<Scenario> {
    let source = open(py, Kind::Scenario, name_or_path)?;
    Scenario::load(py, source, set_args(set)?)
}

/// builtins(kind="scenario") -> list[str]
///
/// The names of the built-in scenarios (`kind="scenario"`), sweeps (`"sweep"`) or tuning
/// specs (`"tune"`).
#[pyfunction]
#[pyo3(signature = (kind = "scenario"))]
pub fn builtins(kind: &str) -> PyResult<Vec<&'static str>> {
    let k = match kind {
        "scenario" => Kind::Scenario,
        "sweep" => Kind::Sweep,
        "tune" => Kind::Tune,
        other => {
            return Err(PyKeyError::new_err(format!(
                "no kind `{other}`; expected scenario, sweep or tune"
            )))
        }
    };
    Ok(pmsm_scenario::builtins(k).map(|b| b.name).collect())
}

#[pymethods]
impl Scenario {
    /// The scenario's `name`.
    #[getter]
    fn name(&self) -> &str {
        &self.loaded.config().name
    }

    /// The scenario's `description`.
    #[getter]
    fn description(&self) -> &str {
        &self.loaded.config().description
    }

    /// The document's name in messages (its path, or `scenarios/fig3.toml` for a built-in).
    #[getter]
    fn file(&self) -> &str {
        &self.source.name
    }

    /// The names of its controllers, in order.
    #[getter]
    fn controllers(&self) -> Vec<String> {
        self.loaded.config().controllers.iter().map(|c| c.name.clone()).collect()
    }

    /// Position sample period T_s, s.
    #[getter]
    fn ts(&self) -> f64 {
        self.loaded.config().timing.ts
    }

    /// Simulated duration, s.
    #[getter]
    fn duration(&self) -> f64 {
        self.loaded.config().timing.duration
    }

    /// True for the dq drive model (`current.kind = "dq"`), False for the paper's ideal
    /// current source.
    #[getter]
    fn drive(&self) -> bool {
        self.is_drive()
    }

    /// The `--set` overrides applied, as `KEY=VALUE` arguments.
    #[getter]
    fn overrides(&self) -> Vec<String> {
        self.sets.clone()
    }

    /// to_toml() -> str
    ///
    /// The scenario as TOML with the overrides written in and the comments kept; `pmsm run`
    /// and `pmsm_servo.scenario()` accept it unchanged.
    fn to_toml(&self) -> String {
        self.loaded.doc.to_toml()
    }

    /// with_set(set) -> Scenario
    ///
    /// A new scenario: these overrides applied after the ones already given (a later value
    /// at the same key wins). This scenario is unchanged.
    fn with_set(&self, py: Python<'_>, set: &Bound<'_, PyAny>) -> PyResult<Scenario> {
        let mut sets = self.sets.clone();
        sets.extend(set_args(Some(set))?);
        Scenario::load(py, self.source.clone(), sets)
    }

    /// run(controller=None) -> list[RunResult] | RunResult
    ///
    /// Runs every controller (in parallel, as `pmsm run`; the GIL is released), or only
    /// `controller` (its name or index), and returns one `RunResult` each (a single one
    /// when `controller` is given). Raises `SimulationError` (with `.time`, s) if a run
    /// diverges or its controller faults.
    #[pyo3(signature = (controller = None))]
    fn run(&self, py: Python<'_>, controller: Option<&Bound<'_, PyAny>>) -> PyResult<Py<PyAny>> {
        let only = controller.map(|c| self.controller_index(c)).transpose()?;
        let picked: Vec<usize> = match only {
            Some(i) => vec![i],
            None => (0..self.loaded.config().controllers.len()).collect(),
        };
        let sim = &self.loaded.sim;
        let outcomes: Vec<Result<(Trace, Metrics), SimError>> =
            py.detach(|| picked.par_iter().map(|&i| sim.run_trace(i)).collect());
        let drive = self.is_drive();
        let mut results = Vec::with_capacity(picked.len());
        for (&i, outcome) in picked.iter().zip(outcomes) {
            let name = self.loaded.config().controllers[i].name.clone();
            let (trace, metrics) =
                outcome.map_err(|e| errors::simulation(py, &self.loaded.doc, &name, &e))?;
            results.push(RunResult::new(py, name, &trace, &metrics, drive)?);
        }
        if only.is_some() {
            let r = results.pop().ok_or_else(|| PyIndexError::new_err("no run"))?;
            return Ok(Py::new(py, r)?.into_any());
        }
        Ok(PyList::new(
            py,
            results.into_iter().map(|r| Py::new(py, r)).collect::<PyResult<Vec<_>>>()?,
        )?
        .into_any()
        .unbind())
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario({:?}, controllers={:?}, overrides={:?})",
            self.source.name,
            self.controllers(),
            self.sets
        )
    }
}

/// One controller's run: `trace` and `metrics` as `pmsm run` writes them.
#[pyclass(module = "pmsm_servo", frozen)]
pub struct RunResult {
    /// The controller's name in the scenario.
    #[pyo3(get)]
    controller: String,
    /// The CSV columns (same names, same order) as 1-D float64 arrays.
    #[pyo3(get)]
    trace: Py<PyDict>,
    /// The controller's entry of metrics.json.
    #[pyo3(get)]
    metrics: Py<PyAny>,
}

impl RunResult {
    fn new(
        py: Python<'_>,
        controller: String,
        trace: &Trace,
        metrics: &Metrics,
        drive: bool,
    ) -> PyResult<Self> {
        let text = serde_json::to_string(metrics)
            .map_err(|e| PyTypeError::new_err(format!("cannot serialise the metrics: {e}")))?;
        Ok(RunResult {
            controller,
            trace: columns(py, trace.csv_columns(drive))?.unbind(),
            metrics: json(py, &text)?.unbind(),
        })
    }
}

#[pymethods]
impl RunResult {
    fn __repr__(&self, py: Python<'_>) -> String {
        let rows = self
            .trace
            .bind(py)
            .get_item("t")
            .ok()
            .flatten()
            .and_then(|t| t.len().ok())
            .unwrap_or(0);
        format!("RunResult(controller={:?}, rows={rows})", self.controller)
    }
}
