//! `redplan.prohibited_area`: F and G of Ra over an (eta, Rv) grid, the configuration space of
//! the paper's Fig. 4, with the prohibited area where F > G.

use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArrayDyn, PyArrayLike1};
use pyo3::prelude::*;
use redplan_core::ArcLengthPath;
use redplan_core::prohibited::configuration_slice;
use redplan_core::{Elbow, Error};

use crate::errors::{IntoPyResult, to_py_err};
use crate::scenario::PyScenario;

/// F and G of the redundant acceleration Ra on a grid of (eta, Rv) at one or more arc lengths s
/// and hand speed `speed`. Arrays have shape (len(eta), len(rv)) for a single s and
/// (len(s), len(eta), len(rv)) for an array of s; `prohibited` is True where no Ra keeps every
/// torque within its limit (F > G) or the arm does not reach; F and G are NaN where it does not
/// reach.
#[pyclass(module = "redplan", name = "ProhibitedArea", frozen)]
#[derive(Debug)]
pub struct PyProhibitedArea {
    s: Vec<f64>,
    scalar_s: bool,
    speed: f64,
    elbow: Elbow,
    eta: Vec<f64>,
    rv: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    prohibited: Vec<bool>,
}

impl PyProhibitedArea {
    fn shaped<'py, T: numpy::Element + Clone>(
        &self,
        py: Python<'py>,
        values: &[T],
    ) -> PyResult<Bound<'py, PyArrayDyn<T>>> {
        let (ne, nr) = (self.eta.len(), self.rv.len());
        let shape_err =
            |e: numpy::ndarray::ShapeError| pyo3::exceptions::PyRuntimeError::new_err(e.to_string());
        Ok(if self.scalar_s {
            Array2::from_shape_vec((ne, nr), values.to_vec())
                .map_err(shape_err)?
                .into_dyn()
                .into_pyarray(py)
        } else {
            Array3::from_shape_vec((self.s.len(), ne, nr), values.to_vec())
                .map_err(shape_err)?
                .into_dyn()
                .into_pyarray(py)
        })
    }
}

#[pymethods]
impl PyProhibitedArea {
    /// F, the largest lower bound on Ra (rad/s^2).
    #[allow(non_snake_case)]
    #[getter]
    fn F<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        self.shaped(py, &self.lower)
    }

    /// G, the smallest upper bound on Ra (rad/s^2).
    #[allow(non_snake_case)]
    #[getter]
    fn G<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        self.shaped(py, &self.upper)
    }

    /// True in the prohibited area.
    #[getter]
    fn prohibited<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<bool>>> {
        self.shaped(py, &self.prohibited)
    }

    /// The arc length(s) (m): a float or an array, as given.
    #[getter]
    fn s<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        if self.scalar_s {
            Ok(self.s[0].into_pyobject(py)?.into_any())
        } else {
            Ok(PyArray1::from_slice(py, &self.s).into_any())
        }
    }

    /// Hand speed (m/s).
    #[getter]
    fn speed(&self) -> f64 {
        self.speed
    }

    /// Elbow branch of the inverse kinematics.
    #[getter]
    fn elbow(&self) -> &'static str {
        match self.elbow {
            Elbow::Positive => "positive",
            Elbow::Negative => "negative",
        }
    }

    /// The orientation grid (rad).
    #[getter]
    fn eta<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Array1::from_vec(self.eta.clone()).into_pyarray(py)
    }

    /// The redundant-velocity grid (rad/s).
    #[getter]
    fn rv<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Array1::from_vec(self.rv.clone()).into_pyarray(py)
    }

    fn __repr__(&self) -> String {
        format!(
            "ProhibitedArea(s={}, speed={} m/s, elbow={:?}, eta: {} values, rv: {} values)",
            if self.scalar_s {
                format!("{}", self.s[0])
            } else {
                format!("{} values", self.s.len())
            },
            self.speed,
            self.elbow(),
            self.eta.len(),
            self.rv.len()
        )
    }
}

fn grid(py: Python<'_>, field: &str, values: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let array: PyArrayLike1<'_, f64, AllowTypeChange> = values.extract().map_err(|_| {
        to_py_err(
            py,
            &Error::invalid(field, values, "must be a number sequence (1-D)"),
        )
    })?;
    let v = array.as_array().to_vec();
    if v.is_empty() {
        return Err(to_py_err(py, &Error::invalid(field, "[]", "must not be empty")));
    }
    if let Some(bad) = v.iter().find(|x| !x.is_finite()) {
        return Err(to_py_err(
            py,
            &Error::invalid(field, bad, "every value must be a finite number"),
        ));
    }
    Ok(v)
}

/// F and G on a grid of (eta, rv) at arc length(s) `s` and hand speed `speed`, and where they
/// leave no Ra (see `ProhibitedArea`).
#[pyfunction]
#[pyo3(signature = (scenario, s, speed, eta, rv, elbow = "positive"))]
pub fn prohibited_area(
    py: Python<'_>,
    scenario: PyRef<'_, PyScenario>,
    s: &Bound<'_, PyAny>,
    speed: f64,
    eta: &Bound<'_, PyAny>,
    rv: &Bound<'_, PyAny>,
    elbow: &str,
) -> PyResult<PyProhibitedArea> {
    let scenario = scenario.inner.clone();
    let elbow = match elbow {
        "positive" => Elbow::Positive,
        "negative" => Elbow::Negative,
        other => {
            return Err(to_py_err(
                py,
                &Error::invalid("elbow", other, "must be \"positive\" or \"negative\""),
            ));
        }
    };
    if !(speed.is_finite() && speed >= 0.0) {
        return Err(to_py_err(
            py,
            &Error::invalid("speed", speed, "must be a finite number >= 0"),
        ));
    }
    let (s_values, scalar_s) = match s.extract::<f64>() {
        Ok(x) => (vec![x], true),
        Err(_) => (grid(py, "s", s)?, false),
    };
    let eta = grid(py, "eta", eta)?;
    let rv = grid(py, "rv", rv)?;
    let (task, path) = redplan_core::task::prepare(&scenario).py_err(py)?;
    let length = path.length();
    let tolerance = 1e-9 * (1.0 + length);
    if let Some(bad) = s_values
        .iter()
        .find(|&&x| !(x.is_finite() && x >= -tolerance && x <= length + tolerance))
    {
        return Err(to_py_err(
            py,
            &Error::invalid("s", bad, format!("must lie on the path, in [0, {length}] m")),
        ));
    }
    let slices = py.detach(|| {
        s_values
            .iter()
            .map(|&sk| configuration_slice(&task, &path, elbow, sk.clamp(0.0, length), speed, &eta, &rv))
            .collect::<redplan_core::Result<Vec<_>>>()
    });
    let slices = slices.py_err(py)?;
    let mut out = PyProhibitedArea {
        s: s_values,
        scalar_s,
        speed,
        elbow,
        eta,
        rv,
        lower: Vec::new(),
        upper: Vec::new(),
        prohibited: Vec::new(),
    };
    for slice in slices {
        out.lower.extend(slice.lower);
        out.upper.extend(slice.upper);
        out.prohibited.extend(slice.prohibited);
    }
    Ok(out)
}
