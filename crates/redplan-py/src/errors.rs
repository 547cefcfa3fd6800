//! The exception tree: `RedplanError` at the root, `ScenarioError` (also a `ValueError`) for bad
//! input and `InfeasibleError` when no motion keeps the torques within their limits. A file that
//! does not exist raises Python's own `FileNotFoundError` (an `OSError`, outside the tree); any
//! other file that cannot be read (a directory, a device, too large) is a `ScenarioError`.
//!
//! A `ScenarioError` also says what was wrong in three attributes, from the core error's own
//! fields: `field` (the dotted name of the input at fault), `value` (what was given, as written)
//! and `reason` (why it is refused); each is None where the error does not know it.
//!
//! The types are made at run time with Python's `type()`, because `ScenarioError` has two bases,
//! which `create_exception!` cannot express.

use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};
use redplan_core::Error;

static REDPLAN_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static SCENARIO_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static INFEASIBLE_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();

/// Makes a new exception class in module `redplan`.
fn new_exception_type<'py>(
    py: Python<'py>,
    name: &str,
    doc: &str,
    bases: Vec<Bound<'py, PyType>>,
    attributes: &[&str],
) -> PyResult<Py<PyType>> {
    let namespace = PyDict::new(py);
    namespace.set_item("__module__", "redplan")?;
    namespace.set_item("__doc__", doc)?;
    // Class-level defaults, so an instance raised without them (or made in Python) has them too.
    for name in attributes {
        namespace.set_item(*name, py.None())?;
    }
    let bases = PyTuple::new(py, bases)?;
    let class = py
        .get_type::<PyType>()
        .call1((name, bases, namespace))?
        .cast_into::<PyType>()?;
    Ok(class.unbind())
}

/// `redplan.RedplanError`, the base of every error redplan raises.
pub fn redplan_error(py: Python<'_>) -> PyResult<Bound<'_, PyType>> {
    REDPLAN_ERROR
        .get_or_try_init(py, || {
            new_exception_type(
                py,
                "RedplanError",
                "Base class of every error redplan raises.",
                vec![py.get_type::<PyException>()],
                &[],
            )
        })
        .map(|t| t.bind(py).clone())
}

/// The attributes of a `ScenarioError`.
const FAULT_ATTRIBUTES: [&str; 3] = ["field", "value", "reason"];

/// `redplan.ScenarioError`: the input is wrong (the message names the field and the reason).
pub fn scenario_error(py: Python<'_>) -> PyResult<Bound<'_, PyType>> {
    SCENARIO_ERROR
        .get_or_try_init(py, || {
            new_exception_type(
                py,
                "ScenarioError",
                "Bad input: a scenario, setting or argument redplan cannot use. The message names \
                 the field and the reason; so do the attributes `field` (the dotted name of the \
                 input at fault, e.g. 'arm.links[1].mass'), `value` (what was given, as written) \
                 and `reason` (why it is refused), each None where the error does not know it.",
                vec![redplan_error(py)?, py.get_type::<PyValueError>()],
                &FAULT_ATTRIBUTES,
            )
        })
        .map(|t| t.bind(py).clone())
}

/// `redplan.InfeasibleError`: no motion keeps the torques within their limits.
pub fn infeasible_error(py: Python<'_>) -> PyResult<Bound<'_, PyType>> {
    INFEASIBLE_ERROR
        .get_or_try_init(py, || {
            new_exception_type(
                py,
                "InfeasibleError",
                "The planner found no motion that keeps every joint torque within its limits.",
                vec![redplan_error(py)?],
                &[],
            )
        })
        .map(|t| t.bind(py).clone())
}

/// What a `ScenarioError` says about the input besides its message; `None` where unknown.
#[derive(Debug, Clone, Default)]
pub struct Fault {
    /// Dotted name of the input at fault, e.g. `arm.links[1].mass`.
    pub field: Option<String>,
    /// What was given, as written.
    pub value: Option<String>,
    /// Why it is refused.
    pub reason: Option<String>,
}

impl Fault {
    /// The fault a core error names, from its own fields. A file or dict that does not parse
    /// names where (a file, or the dotted field of a dict) and the parser's message; a URDF
    /// error the element and why; a file that cannot be read the path (as the value) and what
    /// the system said.
    pub fn of(error: &Error) -> Self {
        let some = |s: &str| Some(s.to_string());
        match error {
            Error::InvalidParameter { field, value, reason } => Fault {
                field: some(field),
                value: some(value),
                reason: some(reason),
            },
            Error::Parse { source_name, message } => Fault {
                field: some(source_name),
                value: None,
                reason: some(message),
            },
            Error::Unreachable { .. } => {
                let message = error.to_string();
                Fault {
                    field: some("path"),
                    value: None,
                    reason: some(message.strip_prefix("path: ").unwrap_or(&message)),
                }
            }
            Error::Urdf { element, reason, .. } => Fault {
                field: some(element),
                value: None,
                reason: some(reason),
            },
            Error::Io { path, message } => Fault {
                field: None,
                value: some(path),
                reason: some(message),
            },
            Error::Unsupported { what } => Fault {
                field: None,
                value: None,
                reason: some(what),
            },
            Error::NoMotionFound { reason } => Fault {
                field: None,
                value: None,
                reason: some(reason),
            },
        }
    }
}

/// A `ScenarioError` with `message` and the attributes of `fault`.
pub fn scenario_err_with(py: Python<'_>, message: impl Into<String>, fault: Fault) -> PyErr {
    let made = scenario_error(py).and_then(|ty| {
        let error = ty.call1((message.into(),))?;
        for (name, part) in FAULT_ATTRIBUTES
            .into_iter()
            .zip([fault.field, fault.value, fault.reason])
        {
            error.setattr(name, part)?;
        }
        Ok(PyErr::from_value(error))
    });
    made.unwrap_or_else(|e| e)
}

/// A `ScenarioError` about `field` (None when empty: the top level of a dict), with the message
/// `field: reason`; `value` is what was given where the reason quotes it.
pub fn field_err(
    py: Python<'_>,
    field: impl Into<String>,
    value: Option<String>,
    reason: impl Into<String>,
) -> PyErr {
    let (field, reason) = (field.into(), reason.into());
    let message = format!("{field}: {reason}");
    scenario_err_with(
        py,
        message,
        Fault {
            field: (!field.is_empty()).then_some(field),
            value,
            reason: Some(reason),
        },
    )
}

/// A `ScenarioError` with this message alone (its attributes None): [`field_err`] or
/// [`to_py_err`] say more.
pub fn scenario_err(py: Python<'_>, message: impl Into<String>) -> PyErr {
    scenario_err_with(py, message, Fault::default())
}

/// The Python exception of a core error: the same rule as the CLI's exit codes (bad input is a
/// `ScenarioError` with the error's [`Fault`], no motion found an `InfeasibleError`), with the
/// core's message.
pub fn to_py_err(py: Python<'_>, error: &Error) -> PyErr {
    if error.is_bad_input() {
        return scenario_err_with(py, error.to_string(), Fault::of(error));
    }
    match infeasible_error(py) {
        Ok(ty) => PyErr::from_type(ty, error.to_string()),
        Err(e) => e,
    }
}

/// Extension to turn core results into Python results.
pub trait IntoPyResult<T> {
    /// Maps the error with [`to_py_err`].
    fn py_err(self, py: Python<'_>) -> PyResult<T>;
}

impl<T> IntoPyResult<T> for Result<T, Error> {
    fn py_err(self, py: Python<'_>) -> PyResult<T> {
        self.map_err(|e| to_py_err(py, &e))
    }
}

/// `FileNotFoundError` naming `path` when nothing is there.
pub fn file_must_exist(path: &std::path::Path) -> PyResult<()> {
    if path.exists() {
        Ok(())
    } else {
        Err(pyo3::exceptions::PyFileNotFoundError::new_err((
            2,
            "No such file or directory",
            path.display().to_string(),
        )))
    }
}
