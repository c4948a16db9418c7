//! Conversions between Python objects and the library's types (directions, TOML parameters),
//! and errors as `ValueError`.

use btf_core::{Direction, Sampling};
use numpy::PyArray2;
use numpy::prelude::*;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString};

/// A `ValueError` with `message`.
pub fn py_value_error(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

/// A library error as a `ValueError` with its one-line message (the CLI's).
pub fn value_error(e: impl std::error::Error + Send + Sync + 'static) -> PyErr {
    PyValueError::new_err(experiments::one_line(&anyhow::Error::new(e)))
}

/// A sampling name (`"ubo81"`, `"grid:8x16"`, `"list:..."`) or a sequence / array of (θ, φ)
/// pairs in degrees → directions. `what` names the argument in errors.
pub fn parse_directions(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<Direction>> {
    if obj.is_none() {
        return Err(py_value_error(format!(
            "{what}: required (a sampling name such as \"ubo81\" or a list of (theta, phi) pairs in degrees)"
        )));
    }
    if let Ok(s) = obj.cast::<PyString>() {
        let text = s.to_str()?;
        let sampling = Sampling::parse(text).map_err(|e| py_value_error(format!("{what}: {e}")))?;
        return Ok(sampling.directions());
    }
    // numpy arrays (and anything else with tolist) become nested lists first.
    let list = if obj.hasattr("tolist")? {
        obj.call_method0("tolist")?
    } else {
        obj.clone()
    };
    let bad = || {
        py_value_error(format!(
            "{what}: expected a sampling name or a sequence of (theta, phi) pairs in degrees"
        ))
    };
    let pairs: Vec<Vec<f64>> = list.extract().map_err(|_| bad())?;
    let mut dirs = Vec::with_capacity(pairs.len());
    for p in &pairs {
        if p.len() != 2 {
            return Err(bad());
        }
        dirs.push(Direction::from_degrees(p[0], p[1]));
    }
    // Sampling::list checks θ in [0°, 90°), finite φ and at least one direction.
    Sampling::list(dirs.clone()).map_err(|e| py_value_error(format!("{what}: {e}")))?;
    Ok(dirs)
}

/// Directions as a float64 array [n, 2] of (θ, φ) in degrees.
pub fn directions_array<'py>(py: Python<'py>, dirs: &[Direction]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = dirs
        .iter()
        .flat_map(|d| {
            let (t, p) = d.to_degrees();
            [t, p]
        })
        .collect();
    numpy::PyArray1::from_vec(py, flat)
        .reshape([dirs.len(), 2])
        .expect("a vector of 2 n values reshapes to [n, 2]")
}

/// A TOML value as a Python object.
fn to_py_value<'py>(py: Python<'py>, v: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        toml::Value::String(s) => s.into_pyobject(py)?.into_any(),
        toml::Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        toml::Value::Float(f) => f.into_pyobject(py)?.into_any(),
        toml::Value::Boolean(b) => PyBool::new(py, *b).to_owned().into_any(),
        toml::Value::Datetime(d) => d.to_string().into_pyobject(py)?.into_any(),
        toml::Value::Array(a) => {
            let list = PyList::empty(py);
            for x in a {
                list.append(to_py_value(py, x)?)?;
            }
            list.into_any()
        }
        toml::Value::Table(t) => to_py_table(py, t)?.into_any(),
    })
}

/// A TOML table as a Python dict.
pub fn to_py_table<'py>(py: Python<'py>, t: &toml::Table) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in t {
        d.set_item(k, to_py_value(py, v)?)?;
    }
    Ok(d)
}

/// A Python object as a TOML value; `key` names it in errors.
fn from_py_value(obj: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
    // bool before int: Python's bool is an int.
    if let Ok(b) = obj.cast::<PyBool>() {
        return Ok(toml::Value::Boolean(b.is_true()));
    }
    if obj.is_instance_of::<PyInt>() {
        let i: i64 = obj
            .extract()
            .map_err(|_| py_value_error(format!("parameter {key}: integer out of range")))?;
        return Ok(toml::Value::Integer(i));
    }
    if obj.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(obj.extract()?));
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(toml::Value::String(s.to_str()?.to_string()));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        return Ok(toml::Value::Table(from_py_params(d)?));
    }
    // numpy scalars: their Python equivalent.
    if obj.hasattr("item")? && !obj.hasattr("__len__")? {
        return from_py_value(&obj.call_method0("item")?, key);
    }
    if let Ok(items) = obj.extract::<Vec<Bound<'_, PyAny>>>() {
        let values = items
            .iter()
            .map(|x| from_py_value(x, key))
            .collect::<PyResult<Vec<_>>>()?;
        return Ok(toml::Value::Array(values));
    }
    Err(py_value_error(format!(
        "parameter {key}: cannot use a {} as a codec parameter (expected bool, int, float, str, list or dict)",
        obj.get_type().name()?
    )))
}

/// A dict of codec parameters as the TOML table the registry takes.
pub fn from_py_params(d: &Bound<'_, PyDict>) -> PyResult<toml::Table> {
    let mut t = toml::Table::new();
    for (k, v) in d.iter() {
        let key: String = k
            .extract()
            .map_err(|_| py_value_error("codec parameters: keys must be strings"))?;
        let value = from_py_value(&v, &key)?;
        t.insert(key, value);
    }
    Ok(t)
}
