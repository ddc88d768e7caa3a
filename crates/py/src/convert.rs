//! Conversions between Python values and the TOML / JSON / column data of the Rust crates.

use numpy::PyArray1;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyMapping, PyString, PyTuple};

/// A Python value as a TOML value: bool, int, float, str, a mapping (table) or a list or
/// tuple (array) of those. `what` names the value in the error.
pub fn to_toml(v: &Bound<'_, PyAny>, what: &str) -> PyResult<toml::Value> {
    // bool before int: Python's bool is an int.
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return Ok(toml::Value::Integer(v.extract()?));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if let Ok(m) = v.cast::<PyMapping>() {
        return Ok(toml::Value::Table(table(m, what)?));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let items: PyResult<Vec<toml::Value>> = v.try_iter()?.map(|x| to_toml(&x?, what)).collect();
        return Ok(toml::Value::Array(items?));
    }
    // numpy scalars and other numbers: anything float() accepts.
    if let Ok(x) = v.extract::<f64>() {
        return Ok(toml::Value::Float(x));
    }
    Err(PyTypeError::new_err(format!(
        "{what}: cannot express a {} in TOML (expected bool, int, float, str, dict or list)",
        v.get_type().name()?
    )))
}

/// A mapping with string keys as a TOML table.
pub fn table(m: &Bound<'_, PyMapping>, what: &str) -> PyResult<toml::Table> {
    let mut t = toml::Table::new();
    for item in m.items()?.iter() {
        let (k, v): (String, Bound<'_, PyAny>) = item.extract()?;
        let inner = format!("{what}[{k:?}]");
        let value = to_toml(&v, &inner)?;
        t.insert(k, value);
    }
    Ok(t)
}

/// `set={"motor.j": 2e-3}` as the `--set KEY=VALUE` arguments of the `pmsm` command (the
/// value written in TOML syntax), in the mapping's order.
pub fn set_args(set: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<String>> {
    let Some(set) = set.filter(|s| !s.is_none()) else { return Ok(Vec::new()) };
    let m = set.cast::<PyMapping>().map_err(|_| {
        PyTypeError::new_err(
            "`set` must be a mapping of key paths to values, e.g. {\"motor.j\": 2e-3}",
        )
    })?;
    let mut out = Vec::new();
    for item in m.items()?.iter() {
        let (k, v): (String, Bound<'_, PyAny>) = item.extract()?;
        let value = to_toml(&v, &format!("set[{k:?}]"))?;
        out.push(format!("{k}={value}"));
    }
    Ok(out)
}

/// A JSON text (as written to metrics.json, summary.json, comparison.json) as Python data.
pub fn json<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// Named `f64` columns as a dict of 1-D float64 numpy arrays, in order.
pub fn columns<'py, 'a>(
    py: Python<'py>,
    cols: impl IntoIterator<Item = (&'a str, &'a [f64])>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, v) in cols {
        d.set_item(name, PyArray1::from_slice(py, v))?;
    }
    Ok(d)
}
