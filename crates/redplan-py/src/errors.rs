//! The exception tree: `RedplanError` at the root, `ScenarioError` (also a `ValueError`) for bad
//! input and `InfeasibleError` when no motion keeps the torques within their limits. A file that
//! does not exist raises Python's own `FileNotFoundError` (an `OSError`, outside the tree); any
//! other file that cannot be read (a directory, a device, too large) is a `ScenarioError`.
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
) -> PyResult<Py<PyType>> {
    let namespace = PyDict::new(py);
    namespace.set_item("__module__", "redplan")?;
    namespace.set_item("__doc__", doc)?;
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
            )
        })
        .map(|t| t.bind(py).clone())
}

/// `redplan.ScenarioError`: the input is wrong (the message names the field and the reason).
pub fn scenario_error(py: Python<'_>) -> PyResult<Bound<'_, PyType>> {
    SCENARIO_ERROR
        .get_or_try_init(py, || {
            new_exception_type(
                py,
                "ScenarioError",
                "Bad input: a scenario, setting or argument redplan cannot use. The message names \
                 the field and the reason.",
                vec![redplan_error(py)?, py.get_type::<PyValueError>()],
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
            )
        })
        .map(|t| t.bind(py).clone())
}

/// A `ScenarioError` with this message.
pub fn scenario_err(py: Python<'_>, message: impl Into<String>) -> PyErr {
    match scenario_error(py) {
        Ok(ty) => PyErr::from_type(ty, message.into()),
        Err(e) => e,
    }
}

/// The Python exception of a core error: the same rule as the CLI's exit codes (bad input is a
/// `ScenarioError`, no motion found an `InfeasibleError`), with the core's message.
pub fn to_py_err(py: Python<'_>, error: &Error) -> PyErr {
    let message = error.to_string();
    let ty = if error.is_bad_input() {
        scenario_error(py)
    } else {
        infeasible_error(py)
    };
    match ty {
        Ok(ty) => PyErr::from_type(ty, message),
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
