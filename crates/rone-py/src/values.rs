//! Python values to the library's and back: keyword arguments to the keys of a TOML
//! section, JSON values to Python objects, and arrays of numbers checked for shape.

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

/// The keyword arguments `keys` (from `origin`, named in errors) as the keys of a TOML
/// section; a key given `None` is left out (its default applies).
pub fn toml_table(origin: &str, keys: Option<&Bound<'_, PyDict>>) -> PyResult<toml::Table> {
    let mut table = toml::Table::new();
    let Some(keys) = keys else {
        return Ok(table);
    };
    for (key, value) in keys.iter() {
        let key: String = key.extract().map_err(|_| {
            PyTypeError::new_err(format!("{origin}: the keys must be str, not {key:?}"))
        })?;
        if value.is_none() {
            continue;
        }
        let value = toml_value(origin, &key, &value)?;
        table.insert(key, value);
    }
    Ok(table)
}

/// The Python `value` of `key` as a TOML value: a bool, an int, a float, a str, a list or
/// tuple of them, or a dict (a table, whose keys are named `key.name` in errors).
fn toml_value(origin: &str, key: &str, value: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    Ok(if value.is_instance_of::<PyBool>() {
        toml::Value::Boolean(value.extract()?)
    } else if value.is_instance_of::<PyInt>() {
        let v: i64 = value.extract().map_err(|_| {
            PyValueError::new_err(format!(
                "{origin}: {key} = {value} is not allowed: expected an integer of 64 bits"
            ))
        })?;
        toml::Value::Integer(v)
    } else if value.is_instance_of::<PyFloat>() {
        toml::Value::Float(value.extract()?)
    } else if value.is_instance_of::<PyString>() {
        toml::Value::String(value.extract()?)
    } else if let Ok(dict) = value.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (name, item) in dict.iter() {
            let name: String = name.extract().map_err(|_| {
                PyTypeError::new_err(format!("{origin}: the keys of {key} must be str"))
            })?;
            if !item.is_none() {
                let item = toml_value(origin, &format!("{key}.{name}"), &item)?;
                table.insert(name, item);
            }
        }
        toml::Value::Table(table)
    } else if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        let items = value
            .try_iter()?
            .enumerate()
            .map(|(i, item)| toml_value(origin, &format!("{key}[{i}]"), &item?))
            .collect::<PyResult<Vec<_>>>()?;
        toml::Value::Array(items)
    } else if let Ok(v) = value.extract::<i64>() {
        // numpy's integers and floats, which are not Python's.
        toml::Value::Integer(v)
    } else if let Ok(v) = value.extract::<f64>() {
        toml::Value::Float(v)
    } else {
        return Err(PyTypeError::new_err(format!(
            "{origin}: {key} must be a bool, an int, a float, a str, a list or a dict, not {}",
            value.get_type().name()?
        )));
    })
}

/// A JSON value as the Python object it reads as (`json.loads` would give the same).
pub fn to_python<'py>(py: Python<'py>, value: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value as V;
    Ok(match value {
        V::Null => py.None().into_bound(py),
        V::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        V::Number(n) => match (n.as_i64(), n.as_u64(), n.as_f64()) {
            (Some(i), _, _) => i.into_pyobject(py)?.into_any(),
            (None, Some(u), _) => u.into_pyobject(py)?.into_any(),
            (None, None, f) => f.unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        V::String(s) => PyString::new(py, s).into_any(),
        V::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(to_python(py, item)?)?;
            }
            list.into_any()
        }
        V::Object(map) => {
            let dict = PyDict::new(py);
            for (key, item) in map {
                dict.set_item(key, to_python(py, item)?)?;
            }
            dict.into_any()
        }
    })
}

/// `value` as a one-dimensional float64 array: itself if it is one, else numpy's
/// conversion of it; `what` names it in errors.
pub fn float_vector<'py>(value: &Bound<'py, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    let py = value.py();
    let array: PyReadonlyArray1<'py, f64> = match value.extract() {
        Ok(array) => array,
        Err(_) => {
            let numpy = py.import("numpy")?;
            let converted = numpy
                .call_method1("asarray", (value, "float64"))
                .map_err(|e| {
                    PyTypeError::new_err(format!("{what} must be an array of numbers: {e}"))
                })?;
            let ndim: usize = converted.getattr("ndim")?.extract()?;
            if ndim != 1 {
                let shape = converted.getattr("shape")?;
                return Err(PyValueError::new_err(format!(
                    "{what} must be one-dimensional, not of shape {shape}"
                )));
            }
            converted.cast_into::<PyArray1<f64>>()?.readonly()
        }
    };
    Ok(match array.as_slice() {
        Ok(slice) => slice.to_vec(),
        Err(_) => array.as_array().to_vec(),
    })
}

/// Checks that `values` has `expected` entries.
pub fn check_length(values: &[f64], expected: usize, what: &str) -> PyResult<()> {
    if values.len() != expected {
        return Err(PyValueError::new_err(format!(
            "{what} has {} entries, expected {expected}",
            values.len()
        )));
    }
    Ok(())
}

/// The TOML `text` (from `origin`, named in errors) as Python values, for the
/// `config.toml` of a run folder (Python before 3.11 has no TOML reader).
#[pyfunction]
pub fn toml_loads<'py>(py: Python<'py>, text: &str, origin: &str) -> PyResult<Bound<'py, PyAny>> {
    let value: serde_json::Value = toml::from_str(text)
        .map_err(|e| PyValueError::new_err(format!("{origin}: not valid TOML: {e}")))?;
    to_python(py, &value)
}
