//! Between Python objects and the core's serde types.
//!
//! Dicts come in through `toml::Value` rather than JSON because TOML carries NaN and infinities,
//! so a NaN in a dict reaches the core's validation and gets its message, and because its
//! deserializer names the dotted field of a type error.

use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use redplan_core::{Error, Scenario};
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::errors::{IntoPyResult, field_err};

/// A Python value as TOML; `field` names it in messages. `None` means "absent" and is only
/// allowed as a dict value (the key is then left out, so the default applies).
pub fn to_toml(value: &Bound<'_, PyAny>, field: &str) -> PyResult<Option<toml::Value>> {
    let py = value.py();
    if value.is_none() {
        return Ok(None);
    }
    if value.is_instance_of::<PyBool>() {
        return Ok(Some(toml::Value::Boolean(value.extract()?)));
    }
    if value.is_instance_of::<PyInt>() {
        let i: i64 = value.extract().map_err(|_| {
            field_err(
                py,
                field,
                Some(value.to_string()),
                format!("the integer {value} is too large"),
            )
        })?;
        return Ok(Some(toml::Value::Integer(i)));
    }
    if value.is_instance_of::<PyFloat>() {
        return Ok(Some(toml::Value::Float(value.extract()?)));
    }
    if let Ok(s) = value.cast::<PyString>() {
        return Ok(Some(toml::Value::String(s.to_cow()?.into_owned())));
    }
    if let Ok(d) = value.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, v) in d.iter() {
            let key: String = k.extract().map_err(|_| {
                field_err(
                    py,
                    field,
                    Some(format!("{k:?}")),
                    format!("keys must be strings, not {k:?}"),
                )
            })?;
            let name = if field.is_empty() {
                key.clone()
            } else {
                format!("{field}.{key}")
            };
            if let Some(v) = to_toml(&v, &name)? {
                table.insert(key, v);
            }
        }
        return Ok(Some(toml::Value::Table(table)));
    }
    // NumPy arrays and scalars (and anything else with `tolist`) as plain Python values.
    if value.hasattr("tolist")? {
        return to_toml(&value.call_method0("tolist")?, field);
    }
    if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        let mut items = Vec::new();
        for (k, item) in value.try_iter()?.enumerate() {
            let name = format!("{field}[{k}]");
            match to_toml(&item?, &name)? {
                Some(v) => items.push(v),
                None => {
                    return Err(field_err(
                        py,
                        name,
                        Some("None".to_string()),
                        "None is not allowed inside a list",
                    ));
                }
            }
        }
        return Ok(Some(toml::Value::Array(items)));
    }
    let type_name = value.get_type().name()?;
    Err(field_err(
        py,
        field,
        value.repr().ok().map(|r| r.to_string()),
        format!("a {type_name} cannot be read (use numbers, strings, booleans, lists and dicts)"),
    ))
}

/// Deserializes a core type from TOML; a failure names the dotted field, as the core does.
pub fn from_toml<T: DeserializeOwned>(value: toml::Value, what: &str) -> Result<T, Error> {
    T::deserialize(value).map_err(|e| {
        // The toml deserializer ends its message with "\nin `dotted.path`".
        let text = e.to_string();
        let text = text.trim();
        match text.rsplit_once("\nin `") {
            Some((message, path)) => Error::Parse {
                source_name: path.trim_end_matches('`').to_string(),
                message: message.trim().to_string(),
            },
            None => Error::Parse {
                source_name: what.to_string(),
                message: text.to_string(),
            },
        }
    })
}

/// A core value as TOML, for editing.
pub fn serialize_toml<T: Serialize>(value: &T, what: &str) -> Result<toml::Value, Error> {
    toml::Value::try_from(value).map_err(|e| Error::Parse {
        source_name: what.to_string(),
        message: format!("cannot be represented: {e}"),
    })
}

/// A scenario from a dict: parsed, then validated by the core.
pub fn scenario_from_dict(data: &Bound<'_, PyAny>) -> PyResult<Scenario> {
    let py = data.py();
    if !data.is_instance_of::<PyDict>() {
        let type_name = data.get_type().name()?;
        return Err(field_err(
            py,
            "scenario",
            data.repr().ok().map(|r| r.to_string()),
            format!("expected a dict, got {type_name}"),
        ));
    }
    let value = to_toml(data, "")?.unwrap_or_else(|| toml::Value::Table(toml::Table::new()));
    scenario_from_toml_value(py, value)
}

/// A scenario from a TOML value: parsed, then validated by the core.
pub fn scenario_from_toml_value(py: Python<'_>, value: toml::Value) -> PyResult<Scenario> {
    let written = serde_json::to_value(&value).unwrap_or_default();
    let mut scenario: Scenario = from_toml(value, "scenario").py_err(py)?;
    scenario.take_arm_defaults(&written);
    scenario.validate().py_err(py)?;
    Ok(scenario)
}

/// A JSON text as Python objects (`json.loads`), so dicts equal what the JSON files hold.
pub fn json_to_py<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// A Python object as JSON text (`json.dumps`, refusing NaN, which JSON cannot carry).
pub fn py_to_json(value: &Bound<'_, PyAny>) -> PyResult<String> {
    let py = value.py();
    let kwargs = PyDict::new(py);
    kwargs.set_item("allow_nan", false)?;
    py.import("json")?
        .call_method("dumps", (value,), Some(&kwargs))?
        .extract()
}

/// `serde_json` value of a serializable core type, as Python objects.
pub fn to_py<'py, T: Serialize>(py: Python<'py>, value: &T) -> PyResult<Bound<'py, PyAny>> {
    let text =
        serde_json::to_string(value).map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    json_to_py(py, &text)
}
