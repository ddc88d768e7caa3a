//! `pmsm_servo.sweep()` and `pmsm_servo.tune()`: `pmsm sweep` and `pmsm tune` through the
//! same library calls, with their files read back as numpy arrays and dicts.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{mpsc, Arc};
use std::time::Duration;

use numpy::PyArray1;
use pmsm_scenario::{Kind, LocatedError};
use pmsm_sweep::{ProgressMode, Shard, SweepError, SweepOptions};
use pmsm_tune::{TuneError, TuneOptions};
use pyo3::exceptions::{PyKeyboardInterrupt, PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::json;
use crate::errors;
use crate::scenario::open;

/// A finished `pmsm_servo.sweep()`.
#[pyclass(module = "pmsm_servo", frozen)]
pub struct SweepResult {
    /// runs.csv, column by column (its header names, in order): integer columns as int64,
    /// `true`/`false` columns as bool, numeric columns as float64 (an empty cell is NaN),
    /// text columns (`controller`, `status`, `message`) as object arrays of str.
    #[pyo3(get)]
    runs: Py<PyDict>,
    /// summary.json as a dict (None for a shard: merge the shards with `pmsm sweep merge`).
    #[pyo3(get)]
    summary: Py<PyAny>,
    /// summary.md, the table `pmsm sweep` prints ('' for a shard).
    #[pyo3(get)]
    summary_markdown: String,
    /// Rows of runs.csv.
    #[pyo3(get)]
    rows: u64,
    /// Rows that diverged (or whose controller faulted).
    #[pyo3(get)]
    diverged: u64,
    /// Rows whose sampled plant the simulator rejected.
    #[pyo3(get)]
    invalid: u64,
    /// Wall time, s.
    #[pyo3(get)]
    elapsed: f64,
    /// The output directory if `out` was given (else the files were written to a temporary
    /// directory, read and deleted), and the files written in it.
    #[pyo3(get)]
    out: Option<PathBuf>,
    #[pyo3(get)]
    files: Vec<PathBuf>,
}

#[pymethods]
impl SweepResult {
    fn __repr__(&self) -> String {
        format!(
            "SweepResult(rows={}, diverged={}, invalid={}, elapsed={:.3})",
            self.rows, self.diverged, self.invalid, self.elapsed
        )
    }
}

/// A sweep or tuning error as the Python exception of its class.
fn sweep_error(py: Python<'_>, e: SweepError) -> PyErr {
    match e {
        SweepError::Spec(l) => errors::located(py, &l),
        SweepError::Usage(m) => PyValueError::new_err(m),
        SweepError::Interrupted { .. } => PyKeyboardInterrupt::new_err(e.to_string()),
        other @ (SweepError::Io { .. } | SweepError::Json { .. } | SweepError::Output(_)) => {
            PyOSError::new_err(other.to_string())
        }
    }
}

/// Runs `work` on another thread with the GIL released; meanwhile the calling thread checks
/// for Python signals every 50 ms (briefly taking the GIL) and, on Ctrl-C, sets `cancel` to
/// SIGINT's number (the sweep's stop request, as the CLI's signal handler does)
/// and keeps the `KeyboardInterrupt` to raise once `work` has stopped.
fn interruptible<T: Send>(
    py: Python<'_>,
    cancel: &AtomicUsize,
    work: impl FnOnce() -> T + Send,
) -> (T, Option<PyErr>) {
    py.detach(|| {
        std::thread::scope(|s| {
            let (tx, rx) = mpsc::channel();
            let worker = s.spawn(move || {
                let out = work();
                let _ = tx.send(());
                out
            });
            let mut interrupt = None;
            while let Err(mpsc::RecvTimeoutError::Timeout) =
                rx.recv_timeout(Duration::from_millis(50))
            {
                if interrupt.is_none() {
                    if let Err(e) = Python::attach(|py| py.check_signals()) {
                        cancel.store(2, Ordering::Relaxed); // SIGINT
                        interrupt = Some(e);
                    }
                }
            }
            match worker.join() {
                Ok(out) => (out, interrupt),
                Err(panic) => std::panic::resume_unwind(panic),
            }
        })
    })
}

/// Where the files go: `out`, or a temporary directory deleted when the result is read.
fn out_dir(out: Option<PathBuf>) -> PyResult<(PathBuf, Option<tempfile::TempDir>)> {
    match out {
        Some(p) => Ok((p, None)),
        None => {
            let t = tempfile::Builder::new().prefix("pmsm-servo-").tempdir().map_err(|e| {
                PyOSError::new_err(format!("cannot create a temporary directory: {e}"))
            })?;
            Ok((t.path().to_path_buf(), Some(t)))
        }
    }
}

fn read_text(p: &Path) -> PyResult<String> {
    std::fs::read_to_string(p).map_err(|e| PyOSError::new_err(format!("{}: {e}", p.display())))
}

/// A parsed `K/M` shard: a string `"2/8"` or a tuple `(2, 8)`.
fn shard_arg(shard: Option<&Bound<'_, PyAny>>) -> PyResult<Option<Shard>> {
    let Some(s) = shard.filter(|s| !s.is_none()) else { return Ok(None) };
    let text = match s.extract::<(u64, u64)>() {
        Ok((k, m)) => format!("{k}/{m}"),
        Err(_) => s.extract::<String>()?,
    };
    text.parse::<Shard>().map(Some).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// sweep(spec, runs=None, seed=None, jobs=None, shard=None, out=None, plots=False) -> SweepResult
///
/// Runs a robustness sweep exactly as `pmsm sweep SPEC [--runs N] [--seed S] [--jobs J]
/// [--shard K/M] [--out DIR] [--no-plots]`: `spec` is a built-in sweep (`fig3-robust`) or a
/// spec file. The same seed gives the same rows whatever `jobs`. Returns runs.csv as numpy
/// columns and the summary. The GIL is released; Ctrl-C stops the sweep after the
/// simulations under way and raises KeyboardInterrupt (no runs.csv is written).
#[pyfunction]
#[pyo3(signature = (spec, runs = None, seed = None, jobs = None, shard = None, out = None, plots = false))]
#[allow(clippy::too_many_arguments)]
pub fn sweep(
    py: Python<'_>,
    spec: &Bound<'_, PyAny>,
    runs: Option<u64>,
    seed: Option<u64>,
    jobs: Option<usize>,
    shard: Option<&Bound<'_, PyAny>>,
    out: Option<PathBuf>,
    plots: bool,
) -> PyResult<SweepResult> {
    let shard = shard_arg(shard)?;
    if jobs == Some(0) {
        return Err(PyValueError::new_err("`jobs` must be >= 1"));
    }
    if runs == Some(0) {
        return Err(PyValueError::new_err("`runs` must be >= 1"));
    }
    let src = open(py, Kind::Sweep, spec)?;
    let given = out.clone();
    let (dir, tmp) = out_dir(out)?;
    let cancel = Arc::new(AtomicUsize::new(0));
    let opts = SweepOptions {
        runs,
        seed,
        jobs,
        shard,
        progress: ProgressMode::Off,
        no_plots: !plots,
        stop: Some(cancel.clone()),
    };
    let (report, interrupt) = interruptible(py, &cancel, || {
        pmsm_sweep::run(&src.text, &src.name, src.path.as_deref(), &opts, &dir)
    });
    if let Some(e) = interrupt {
        return Err(e);
    }
    let report = report.map_err(|e| sweep_error(py, e))?;
    let csv = read_text(&dir.join("runs.csv"))?;
    let runs = runs_columns(py, &csv)?;
    let summary = if report.summary.is_some() {
        json(py, &read_text(&dir.join("summary.json"))?)?.unbind()
    } else {
        py.None()
    };
    drop(tmp);
    Ok(SweepResult {
        runs: runs.unbind(),
        summary,
        summary_markdown: report.summary_markdown,
        rows: report.rows,
        diverged: report.diverged,
        invalid: report.invalid,
        elapsed: report.elapsed,
        files: if given.is_some() { report.files } else { Vec::new() },
        out: given,
    })
}

/// runs.csv's columns, each typed by its cells: all `true`/`false` → bool; all integers →
/// int64; all numbers or empty → float64 (empty = NaN); else text (object array of str).
fn runs_columns<'py>(py: Python<'py>, csv: &str) -> PyResult<Bound<'py, PyDict>> {
    let bad = |m: String| PyValueError::new_err(format!("runs.csv: {m}"));
    let mut lines = csv.lines();
    let header = pmsm_sweep::record::split_csv(lines.next().unwrap_or("")).map_err(bad)?;
    let mut cells: Vec<Vec<String>> = vec![Vec::new(); header.len()];
    for (n, line) in lines.enumerate() {
        let row = pmsm_sweep::record::split_csv(line).map_err(bad)?;
        if row.len() != header.len() {
            return Err(bad(format!(
                "row {} has {} fields, not {}",
                n + 1,
                row.len(),
                header.len()
            )));
        }
        for (col, cell) in cells.iter_mut().zip(row) {
            col.push(cell);
        }
    }
    let d = PyDict::new(py);
    for (name, col) in header.iter().zip(cells) {
        d.set_item(name, typed_column(py, col)?)?;
    }
    Ok(d)
}

fn typed_column(py: Python<'_>, col: Vec<String>) -> PyResult<Bound<'_, PyAny>> {
    let all = |f: &dyn Fn(&str) -> bool| !col.is_empty() && col.iter().all(|c| f(c));
    if all(&|c| c == "true" || c == "false") {
        let v: Vec<bool> = col.iter().map(|c| c == "true").collect();
        return Ok(PyArray1::from_vec(py, v).into_any());
    }
    if all(&|c| c.parse::<i64>().is_ok()) {
        let v: Vec<i64> = col.iter().map(|c| c.parse().unwrap_or(0)).collect();
        return Ok(PyArray1::from_vec(py, v).into_any());
    }
    let number = |c: &str| if c.is_empty() { Some(f64::NAN) } else { c.parse::<f64>().ok() };
    if let Some(v) = col.iter().map(|c| number(c)).collect::<Option<Vec<f64>>>() {
        return Ok(PyArray1::from_vec(py, v).into_any());
    }
    let objects = PyList::new(py, col)?;
    py.import("numpy")?.call_method1("array", (objects, "object"))
}

/// A finished `pmsm_servo.tune()`.
#[pyclass(module = "pmsm_servo", frozen)]
pub struct TuneResult {
    /// Gain key paths (`controllers[3].k`), in the spec's order.
    #[pyo3(get)]
    paths: Vec<String>,
    /// Start gains, by path.
    #[pyo3(get)]
    start: Py<PyDict>,
    /// Tuned (best) gains, by path.
    #[pyo3(get)]
    best: Py<PyDict>,
    /// Objective J at the start and at the tuned gains.
    #[pyo3(get)]
    start_objective: f64,
    #[pyo3(get)]
    best_objective: f64,
    /// Every evaluation, as history.csv: `eval`, `generation`, `objective`, `best`,
    /// `failed_samples` and one column per gain path (numpy arrays).
    #[pyo3(get)]
    history: Py<PyDict>,
    /// DE generations evaluated.
    #[pyo3(get)]
    generations: u32,
    /// True if the wall-time budget stopped the search.
    #[pyo3(get)]
    stopped_by_time: bool,
    /// Wall time of the search, s.
    #[pyo3(get)]
    search_seconds: f64,
    /// comparison.md: start vs tuned.
    #[pyo3(get)]
    summary: String,
    /// comparison.json as a dict.
    #[pyo3(get)]
    comparison: Py<PyAny>,
    /// tuned.toml: the base scenario with the tuned gains (`pmsm_servo.scenario()` and
    /// `pmsm run` accept it).
    #[pyo3(get)]
    tuned_toml: String,
    /// The output directory if `out` was given, and the files written in it.
    #[pyo3(get)]
    out: Option<PathBuf>,
    #[pyo3(get)]
    files: Vec<PathBuf>,
}

#[pymethods]
impl TuneResult {
    fn __repr__(&self) -> String {
        format!(
            "TuneResult(paths={:?}, start_objective={}, best_objective={}, generations={})",
            self.paths, self.start_objective, self.best_objective, self.generations
        )
    }
}

/// tune(spec, jobs=None, seed=None, max_evals=None, max_time=None, out=None) -> TuneResult
///
/// Tunes the gains of one controller exactly as `pmsm tune SPEC [--jobs J] [--seed S]
/// [--max-evals N] [--max-time SECONDS] [--out DIR]`: `spec` is a built-in tuning spec
/// (`fig3-drive-adaptive`) or a spec file. Same seed, same result whatever `jobs`. The GIL
/// is released during the search; `max_time` (s) bounds it. Ctrl-C stops it after the
/// simulations under way and raises KeyboardInterrupt (nothing is written).
#[pyfunction]
#[pyo3(signature = (spec, jobs = None, seed = None, max_evals = None, max_time = None, out = None))]
pub fn tune(
    py: Python<'_>,
    spec: &Bound<'_, PyAny>,
    jobs: Option<usize>,
    seed: Option<u64>,
    max_evals: Option<u64>,
    max_time: Option<f64>,
    out: Option<PathBuf>,
) -> PyResult<TuneResult> {
    if jobs == Some(0) {
        return Err(PyValueError::new_err("`jobs` must be >= 1"));
    }
    let src = open(py, Kind::Tune, spec)?;
    let given = out.clone();
    let (dir, tmp) = out_dir(out)?;
    let cancel = Arc::new(AtomicUsize::new(0));
    let opts = TuneOptions {
        jobs,
        seed,
        max_evals,
        max_time,
        progress: false,
        stop: Some(cancel.clone()),
    };
    // A built-in is read as if it were its file in the repository, as `pmsm tune` does.
    let path = src.path.clone().unwrap_or_else(|| PathBuf::from(&src.name));
    let (report, interrupt) =
        interruptible(py, &cancel, || pmsm_tune::tune(&src.text, &path, &opts, &dir));
    if let Some(e) = interrupt {
        return Err(e);
    }
    let report = report.map_err(|e| match e {
        TuneError::Spec(l) => errors::located(py, &l),
        TuneError::InvalidSpec(m) => errors::located(py, &LocatedError::argument(m)),
        TuneError::Interrupted { .. } => PyKeyboardInterrupt::new_err(e.to_string()),
        other @ (TuneError::Threads(_)
        | TuneError::Output(_)
        | TuneError::Json(_)
        | TuneError::Internal(_)) => PyOSError::new_err(other.to_string()),
    })?;
    let gains = |g: &[f64]| -> PyResult<Py<PyDict>> {
        let d = PyDict::new(py);
        for (p, x) in report.paths.iter().zip(g) {
            d.set_item(p, x)?;
        }
        Ok(d.unbind())
    };
    let h = &report.history;
    let history = PyDict::new(py);
    let ints = |f: &dyn Fn(&pmsm_tune::HistoryRow) -> i64| {
        PyArray1::from_vec(py, h.iter().map(f).collect::<Vec<i64>>())
    };
    let floats = |f: &dyn Fn(&pmsm_tune::HistoryRow) -> f64| {
        PyArray1::from_vec(py, h.iter().map(f).collect::<Vec<f64>>())
    };
    history.set_item("eval", ints(&|r| r.eval as i64))?;
    history.set_item("generation", ints(&|r| i64::from(r.generation)))?;
    history.set_item("objective", floats(&|r| r.objective))?;
    history.set_item("best", floats(&|r| r.best))?;
    history.set_item("failed_samples", ints(&|r| r.failed_samples as i64))?;
    for (k, p) in report.paths.iter().enumerate() {
        history.set_item(p, floats(&|r| r.gains.get(k).copied().unwrap_or(f64::NAN)))?;
    }
    let comparison = json(py, &read_text(&dir.join("comparison.json"))?)?.unbind();
    let tuned_toml = read_text(&dir.join("tuned.toml"))?;
    drop(tmp);
    Ok(TuneResult {
        start: gains(&report.start)?,
        best: gains(&report.best)?,
        start_objective: report.start_objective,
        best_objective: report.best_objective,
        history: history.unbind(),
        generations: report.generations,
        stopped_by_time: report.stopped_by_time,
        search_seconds: report.search_seconds,
        summary: report.summary,
        comparison,
        tuned_toml,
        files: if given.is_some() { report.files.clone() } else { Vec::new() },
        out: given,
        paths: report.paths,
    })
}
