//! `redplan.SpatialArm`: a spatial serial arm loaded from URDF, with its rigid-body dynamics
//! (RNEA, mass matrix, tool pose, geometric Jacobian, Jdot*qd).

use std::collections::BTreeMap;
use std::path::PathBuf;

use nalgebra::Vector3;
use numpy::ndarray::{Array1, Array2};
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLike1};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use redplan_core::Error;
use redplan_core::spatial::urdf::urdf_transform;
use redplan_core::spatial::{ArmGeometry, ChainSpec, Obstacles, Shape, SpatialArm, ToolOffset, WorldShape};

use crate::errors::{IntoPyResult, to_py_err};

/// A serial arm of revolute joints from a base link (fixed in the world) to a tool frame, read
/// from URDF. Fixed joints on the chain are merged; bodies hanging off the chain are lumped onto
/// the link they hang from, their joints locked at `locked` (0 when not given; a joint with a
/// URDF `<mimic>` follows the joint it mimics). Poses, gravity
/// and Jacobians are in the base link's frame; Jacobian rows are the tool point's linear
/// velocity, then the angular velocity.
#[pyclass(module = "redplan", name = "SpatialArm", frozen)]
#[derive(Debug)]
pub struct PySpatialArm {
    inner: SpatialArm,
}

fn vector(py: Python<'_>, field: &str, values: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let array: PyArrayLike1<'_, f64, AllowTypeChange> = values.extract().map_err(|_| {
        to_py_err(
            py,
            &Error::invalid(field, values, "must be a number sequence (1-D)"),
        )
    })?;
    Ok(array.as_array().to_vec())
}

fn triple(py: Python<'_>, field: &str, values: Option<&Bound<'_, PyAny>>) -> PyResult<[f64; 3]> {
    let Some(values) = values else {
        return Ok([0.0; 3]);
    };
    let v = vector(py, field, values)?;
    match v.as_slice() {
        &[x, y, z] => Ok([x, y, z]),
        _ => Err(to_py_err(
            py,
            &Error::invalid(field, values, "must have three numbers"),
        )),
    }
}

fn spec(
    py: Python<'_>,
    base_link: &str,
    tool_link: &str,
    tool_xyz: Option<&Bound<'_, PyAny>>,
    tool_rpy: Option<&Bound<'_, PyAny>>,
    locked: Option<BTreeMap<String, f64>>,
) -> PyResult<ChainSpec> {
    let mut spec = ChainSpec::new(base_link, tool_link);
    if tool_xyz.is_some() || tool_rpy.is_some() {
        spec.tool_offset = Some(ToolOffset {
            xyz: triple(py, "tool_xyz", tool_xyz)?,
            rpy: triple(py, "tool_rpy", tool_rpy)?,
        });
    }
    spec.locked = locked.unwrap_or_default();
    Ok(spec)
}

fn matrix<'py>(
    py: Python<'py>,
    rows: usize,
    cols: usize,
    at: impl Fn(usize, usize) -> f64,
) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((rows, cols), |(i, j)| at(i, j)).into_pyarray(py)
}

impl PySpatialArm {
    fn joints(&self, py: Python<'_>, field: &str, values: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        vector(py, field, values)
    }
}

/// An obstacle given as a dict: `name`, `shape` (sphere, box, cylinder, capsule, plane),
/// `position`, optional `rpy`, and the shape's `radius`, `size`, `length` or `normal`.
fn obstacle(py: Python<'_>, i: usize, item: &Bound<'_, PyAny>) -> PyResult<WorldShape> {
    let field = format!("obstacles[{i}]");
    let bad =
        |what: &str, reason: &str| to_py_err(py, &Error::invalid(format!("{field}.{what}"), item, reason));
    let dict = item
        .cast::<PyDict>()
        .map_err(|_| to_py_err(py, &Error::invalid(&field, item, "must be a dict")))?;
    let get = |key: &str| dict.get_item(key).ok().flatten();
    let number = |key: &str| -> PyResult<f64> {
        get(key)
            .and_then(|v| v.extract::<f64>().ok())
            .ok_or_else(|| bad(key, "must be a number"))
    };
    let three = |key: &str| -> PyResult<[f64; 3]> {
        let f = format!("{field}.{key}");
        get(key).map_or(Ok([0.0; 3]), |v| triple(py, &f, Some(&v)))
    };
    let name: String = get("name")
        .and_then(|v| v.extract().ok())
        .unwrap_or_else(|| format!("obstacle {}", i + 1));
    let kind: String = get("shape")
        .and_then(|v| v.extract().ok())
        .ok_or_else(|| bad("shape", "must be a shape name"))?;
    let shape = match kind.as_str() {
        "sphere" => Shape::Sphere {
            radius: number("radius")?,
        },
        "box" => Shape::Box { size: three("size")? },
        "cylinder" => Shape::Cylinder {
            radius: number("radius")?,
            length: number("length")?,
        },
        "capsule" => Shape::Capsule {
            radius: number("radius")?,
            length: number("length")?,
        },
        "plane" => Shape::HalfSpace {
            normal: three("normal")?,
        },
        _ => return Err(bad("shape", "must be sphere, box, cylinder, capsule or plane")),
    };
    Ok(WorldShape {
        name,
        shape,
        pose: urdf_transform(three("position")?, three("rpy")?),
    })
}

#[pymethods]
impl PySpatialArm {
    /// Loads the chain from `base_link` to `tool_link` of a URDF file; `tool_xyz` / `tool_rpy`
    /// place the tool frame (TCP) in the tool link's frame, `locked` gives positions of joints off
    /// the chain (a joint with a `<mimic>` follows the joint it mimics).
    #[staticmethod]
    #[pyo3(signature = (path, base_link, tool_link, *, tool_xyz = None, tool_rpy = None, locked = None))]
    fn from_urdf(
        py: Python<'_>,
        path: PathBuf,
        base_link: &str,
        tool_link: &str,
        tool_xyz: Option<&Bound<'_, PyAny>>,
        tool_rpy: Option<&Bound<'_, PyAny>>,
        locked: Option<BTreeMap<String, f64>>,
    ) -> PyResult<Self> {
        let spec = spec(py, base_link, tool_link, tool_xyz, tool_rpy, locked)?;
        let inner = SpatialArm::from_urdf_file(&path, &spec).py_err(py)?;
        Ok(PySpatialArm { inner })
    }

    /// As `from_urdf`, from the URDF text itself.
    #[staticmethod]
    #[pyo3(signature = (text, base_link, tool_link, *, tool_xyz = None, tool_rpy = None, locked = None))]
    fn from_urdf_string(
        py: Python<'_>,
        text: &str,
        base_link: &str,
        tool_link: &str,
        tool_xyz: Option<&Bound<'_, PyAny>>,
        tool_rpy: Option<&Bound<'_, PyAny>>,
        locked: Option<BTreeMap<String, f64>>,
    ) -> PyResult<Self> {
        let spec = spec(py, base_link, tool_link, tool_xyz, tool_rpy, locked)?;
        let inner = SpatialArm::from_urdf_str(text, "<string>", &spec).py_err(py)?;
        Ok(PySpatialArm { inner })
    }

    /// The robot's name in the URDF.
    #[getter]
    fn name(&self) -> String {
        self.inner.name().to_string()
    }

    /// The link fixed in the world.
    #[getter]
    fn base_link(&self) -> String {
        self.inner.base_link().to_string()
    }

    /// The link carrying the tool.
    #[getter]
    fn tool_link(&self) -> String {
        self.inner.tool_link().to_string()
    }

    /// Number of moving joints.
    #[getter]
    fn dof(&self) -> usize {
        self.inner.dof()
    }

    /// Names of the moving joints, base to tool.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.inner.joint_names()
    }

    /// Links off the chain whose mass was lumped onto it.
    #[getter]
    fn lumped_links(&self) -> Vec<String> {
        self.inner.lumped_links().to_vec()
    }

    /// Torque limits (N m).
    #[getter]
    fn effort_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Array1::from(self.inner.effort_limits()).into_pyarray(py)
    }

    /// Speed limits (rad/s).
    #[getter]
    fn velocity_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Array1::from(self.inner.velocity_limits()).into_pyarray(py)
    }

    /// Lower position limits (rad; -inf for continuous joints).
    #[getter]
    fn lower_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Array1::from_iter(self.inner.joints().iter().map(|j| j.lower)).into_pyarray(py)
    }

    /// Upper position limits (rad; +inf for continuous joints).
    #[getter]
    fn upper_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Array1::from_iter(self.inner.joints().iter().map(|j| j.upper)).into_pyarray(py)
    }

    /// Masses of the moving bodies (kg), lumped parts included.
    #[getter]
    fn body_masses<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Array1::from_iter(self.inner.joints().iter().map(|j| j.body.mass)).into_pyarray(py)
    }

    /// Joint torques M(q) qdd + h(q, qd) + g(q) (N m); `gravity` in the base frame (m/s^2).
    #[pyo3(signature = (q, qd, qdd, gravity = None))]
    fn rnea<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        qdd: &Bound<'py, PyAny>,
        gravity: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let g = match gravity {
            None => [0.0, 0.0, -9.81],
            Some(g) => triple(py, "gravity", Some(g))?,
        };
        let tau = self
            .inner
            .rnea(
                &self.joints(py, "q", q)?,
                &self.joints(py, "qd", qd)?,
                &self.joints(py, "qdd", qdd)?,
                &Vector3::from(g),
            )
            .py_err(py)?;
        Ok(Array1::from_iter(tau.iter().copied()).into_pyarray(py))
    }

    /// The joint-space mass matrix M(q), shape (n, n).
    fn mass_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let m = self.inner.mass_matrix(&self.joints(py, "q", q)?).py_err(py)?;
        Ok(matrix(py, m.nrows(), m.ncols(), |i, j| m[(i, j)]))
    }

    /// The tool frame in the base frame as a 4 x 4 homogeneous matrix.
    fn tool_pose<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let t = self
            .inner
            .tool_pose(&self.joints(py, "q", q)?)
            .py_err(py)?
            .to_homogeneous();
        Ok(matrix(py, 4, 4, |i, j| t[(i, j)]))
    }

    /// The geometric Jacobian of the tool frame, shape (6, n): tool point velocity, then angular
    /// velocity, in the base frame.
    fn jacobian<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let jac = self.inner.jacobian(&self.joints(py, "q", q)?).py_err(py)?;
        Ok(matrix(py, 6, jac.ncols(), |i, j| jac[(i, j)]))
    }

    /// Jdot(q, qd) qd, shape (6,): the tool point's acceleration and the angular acceleration
    /// when qdd = 0.
    fn jdot_qd<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let a = self
            .inner
            .jdot_qd(&self.joints(py, "q", q)?, &self.joints(py, "qd", qd)?)
            .py_err(py)?;
        Ok(Array1::from_iter(a.iter().copied()).into_pyarray(py))
    }

    /// The distances (m) at `q` from every body with URDF collision geometry to every obstacle,
    /// and between every two bodies checked for self-collision (not parent and child, not in
    /// `exclude`, pairs of link names; a link and an obstacle's name in `exclude` leave that pair
    /// out too): a list of (link, obstacle or link, distance), the links
    /// named by their chain link (the base link for what is fixed in the world).
    #[pyo3(signature = (q, obstacles = None, exclude = None))]
    fn distances(
        &self,
        py: Python<'_>,
        q: &Bound<'_, PyAny>,
        obstacles: Option<Vec<Bound<'_, PyAny>>>,
        exclude: Option<Vec<(String, String)>>,
    ) -> PyResult<Vec<(String, String, f64)>> {
        let exclude: Vec<[String; 2]> = exclude
            .unwrap_or_default()
            .into_iter()
            .map(|(a, b)| [a, b])
            .collect();
        let shapes = obstacles
            .unwrap_or_default()
            .iter()
            .enumerate()
            .map(|(i, o)| obstacle(py, i, o))
            .collect::<PyResult<Vec<_>>>()?;
        let names: Vec<String> = shapes.iter().map(|o| o.name.clone()).collect();
        let geometry = ArmGeometry::new(&self.inner, &exclude, &names, "exclude").py_err(py)?;
        let obstacles = Obstacles::new(&shapes, "obstacles").py_err(py)?;
        let frames = ArmGeometry::frames(&self.inner, &self.joints(py, "q", q)?).py_err(py)?;
        Ok(geometry
            .all_distances(&frames, &obstacles)
            .iter()
            .map(|c| {
                let [a, b] = geometry.pair_names(c, &obstacles);
                (a, b, c.distance)
            })
            .collect())
    }

    fn __repr__(&self) -> String {
        format!(
            "SpatialArm(name={:?}, base_link={:?}, tool_link={:?}, dof={})",
            self.inner.name(),
            self.inner.base_link(),
            self.inner.tool_link(),
            self.inner.dof()
        )
    }
}
