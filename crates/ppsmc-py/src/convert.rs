//! Conversions between Python values and the engine's: errors, JSON-shaped values,
//! a dict as scenario TOML, columns as numpy arrays.

use crate::ScenarioError;
use numpy::PyArray1;
use ppsmc_engine::Error;
use ppsmc_engine::scenario::ScenarioError as EngineScenarioError;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use serde::Serialize;

/// A scenario error as `ppsmc.ScenarioError`, with its parts as attributes.
pub fn scenario_error(py: Python<'_>, e: &EngineScenarioError) -> PyErr {
    let err = ScenarioError::new_err(e.to_string());
    let v = err.value(py);
    // Setting attributes on a fresh exception instance cannot fail in practice; if it
    // did, the message still says everything.
    let _ = v.setattr("source_name", &e.source_name);
    let _ = v.setattr("line", e.line);
    let _ = v.setattr("key", e.key.clone());
    let _ = v.setattr("detail", &e.message);
    err
}

/// An engine error as a Python exception: input -> `ScenarioError`, I/O -> `OSError`,
/// a failed run -> `RuntimeError`.
pub fn engine_error(py: Python<'_>, e: Error) -> PyErr {
    match e {
        Error::Input(s) => scenario_error(py, &s),
        e @ Error::Io { .. } => PyOSError::new_err(e.to_string()),
        e => PyRuntimeError::new_err(e.to_string()),
    }
}

/// A serializable value as Python objects (through JSON: `json.loads`).
pub fn to_python<'py, T: Serialize>(py: Python<'py>, value: &T) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value)
        .map_err(|e| PyRuntimeError::new_err(format!("serialising: {e}")))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// A JSON-shaped Python value (`json.dumps`) deserialized as `T`; errors name `what`.
pub fn from_python<T: serde::de::DeserializeOwned>(
    value: &Bound<'_, PyAny>,
    what: &str,
) -> PyResult<T> {
    let text: String = value
        .py()
        .import("json")?
        .call_method1("dumps", (value,))?
        .extract()?;
    serde_json::from_str(&text)
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(format!("{what}: {e}")))
}

/// A Python dict as a TOML table (keys kept in order); `path` names the place in errors.
pub fn toml_value(v: &Bound<'_, PyAny>, path: &str) -> PyResult<toml::Value> {
    let here = |p: &str| {
        if p.is_empty() {
            "the scenario".to_string()
        } else {
            format!("`{p}`")
        }
    };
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
    if let Ok(d) = v.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, item) in d.iter() {
            let k: String = k.extract().map_err(|_| {
                PyTypeError::new_err(format!("{}: keys must be strings", here(path)))
            })?;
            let p = if path.is_empty() {
                k.clone()
            } else {
                format!("{path}.{k}")
            };
            if item.is_none() {
                // TOML has no null: a key set to None is left out (its default applies).
                continue;
            }
            t.insert(k, toml_value(&item, &p)?);
        }
        return Ok(toml::Value::Table(t));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let items: Vec<Bound<'_, PyAny>> = v.try_iter()?.collect::<PyResult<_>>()?;
        let arr = items
            .iter()
            .enumerate()
            .map(|(i, item)| toml_value(item, &format!("{path}.{i}")))
            .collect::<PyResult<_>>()?;
        return Ok(toml::Value::Array(arr));
    }
    // numpy scalars and other numbers.
    if let Ok(i) = v.extract::<i64>() {
        return Ok(toml::Value::Integer(i));
    }
    if let Ok(x) = v.extract::<f64>() {
        return Ok(toml::Value::Float(x));
    }
    Err(PyTypeError::new_err(format!(
        "{}: a {} cannot be written in TOML (use dict, list, str, int, float or bool)",
        here(path),
        v.get_type().name()?
    )))
}

/// An f64 column as a numpy array.
pub fn array<'py, T: numpy::Element>(py: Python<'py>, v: Vec<T>) -> Bound<'py, PyAny> {
    PyArray1::from_vec(py, v).into_any()
}
