//! `redplan.verify`: the rapier replay of a plan (rapier2d for a planar arm, rapier3d from the
//! same URDF for a spatial one), and the `Replay` it returns.

use std::sync::Arc;

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use redplan_core::replay::{ReplayKind, ReplayReport, ReplaySample, ReplaySettings, replay};

use crate::convert::to_py;
use crate::errors::{IntoPyResult, scenario_err};
use crate::plan::PyPlan;

/// The verdict of the rapier replay on a plan, planar or spatial: rapier's torques for the
/// planned motion against the plan's and the limits, and the open-loop drift when the plan's
/// torques alone drive the arm. Per-joint results are float64 arrays of shape (n,); the series
/// `t` (N,), `tau_engine` (N, n), `q_replay` (N, n) and `hand_replay` (N, 2) for a planar arm or
/// (N, 3) for a spatial arm's tool point have one row per plan sample.
#[pyclass(module = "redplan", name = "Replay", frozen)]
#[derive(Debug, Clone)]
pub struct PyReplay {
    report: Arc<ReplayReport>,
}

impl PyReplay {
    fn per_joint<'py>(py: Python<'py>, values: &[f64]) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, values)
    }

    fn series<'py>(
        &self,
        py: Python<'py>,
        columns: usize,
        row: impl Fn(&ReplaySample) -> &[f64],
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let series = &self.report.series;
        let flat: Vec<f64> = series.iter().flat_map(|s| row(s).iter().copied()).collect();
        let array = Array2::from_shape_vec((series.len(), columns), flat)
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        Ok(array.into_pyarray(py))
    }

    fn dof(&self) -> usize {
        self.report.torque_difference.len()
    }

    /// Coordinates of the replayed hand (2) or tool point (3).
    fn point_dimension(&self) -> usize {
        self.report.kind.point_columns().len()
    }
}

#[pymethods]
impl PyReplay {
    /// True when rapier's torques agree with the plan's (within 1 % of each limit for a planar
    /// arm, 1e-6 for a spatial one), stay within the limits where they are judged (planar), and
    /// the open-loop hand (tool point) stays within 0.1 mm of the plan; see `limits`.
    #[getter]
    fn ok(&self) -> bool {
        self.report.ok()
    }

    /// `"planar"` (rapier2d) or `"spatial"` (rapier3d, from the same URDF).
    #[getter]
    fn kind(&self) -> &'static str {
        match self.report.kind {
            ReplayKind::Planar => "planar",
            ReplayKind::Spatial => "spatial",
        }
    }

    /// The engine: `"rapier2d"` or `"rapier3d"`.
    #[getter]
    fn engine(&self) -> &'static str {
        self.report.kind.engine()
    }

    /// The chain's joint names, base to tool (a spatial arm's URDF joints); empty for a planar
    /// arm.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.report.joint_names.clone()
    }

    /// What the verdict holds the replay to: torque_agreement (a fraction of each limit),
    /// torque_tolerance (None when the engine's torque ratios are not judged), hand_drift (m),
    /// joint_drift (rad, None when not judged), first_order_extrapolation.
    #[getter]
    fn limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.report.limits)
    }

    /// Why `ok` is False, one message per failed check; empty when it is True.
    #[getter]
    fn failures(&self) -> Vec<String> {
        self.report.failures()
    }

    /// Worst |tau_engine - tau_plan| per joint as a fraction of the joint's smaller limit
    /// magnitude, shape (n,).
    #[getter]
    fn torque_difference<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Self::per_joint(py, &self.report.torque_difference)
    }

    /// Worst |tau_engine| / limit per joint (on the side of the limit the torque is on), shape
    /// (n,).
    #[getter]
    fn engine_torque_ratio<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Self::per_joint(py, &self.report.engine_torque_ratio)
    }

    /// True when every engine torque ratio is at most 1 + `tolerance`; None when the ratios are
    /// not judged (a spatial replay).
    #[getter]
    fn within_limits(&self) -> Option<bool> {
        self.report.within_limits
    }

    /// Allowed excess of the engine torque ratios over 1 (the certificate's tolerance); None when
    /// the ratios are not judged.
    #[getter]
    fn tolerance(&self) -> Option<f64> {
        self.report.limits.torque_tolerance
    }

    /// Worst |q_replay - q_plan| per joint over the open-loop replay (rad), shape (n,).
    #[getter]
    fn joint_drift<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Self::per_joint(py, &self.report.joint_drift)
    }

    /// Worst distance of the replayed hand (a spatial arm's tool point) from the planned one at
    /// the same time (m).
    #[getter]
    fn hand_drift(&self) -> f64 {
        self.report.hand_drift
    }

    /// Worst distance of the replayed hand from the path (m); None for a spatial replay.
    #[getter]
    fn path_drift(&self) -> Option<f64> {
        self.report.path_drift
    }

    /// Worst angle between the replayed and the planned tool frames (rad); None for a planar
    /// replay.
    #[getter]
    fn rotation_drift(&self) -> Option<f64> {
        self.report.rotation_drift
    }

    /// Time of the worst hand drift (s).
    #[getter]
    fn worst_drift_t(&self) -> f64 {
        self.report.worst_drift_t
    }

    /// rapier pipeline steps taken by the open-loop replay.
    #[getter]
    fn steps(&self) -> usize {
        self.report.steps
    }

    /// The integration settings used: step, substeps, probe_step.
    #[getter]
    fn settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.report.settings)
    }

    /// Time of each plan sample (s), shape (N,).
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.report.series.iter().map(|s| s.t).collect())
    }

    /// Joint torques rapier needs for the planned (q, qd, qdd) (N m), shape (N, n).
    #[getter]
    fn tau_engine<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.series(py, self.dof(), |s| &s.tau_engine)
    }

    /// Joint angles of the open-loop replay (rad), shape (N, n).
    #[getter]
    fn q_replay<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.series(py, self.dof(), |s| &s.q_replay)
    }

    /// Hand position (x, y) of the open-loop replay from rapier's link poses (m), shape (N, 2);
    /// a spatial arm's tool point (x, y, z) in its base frame, shape (N, 3).
    #[getter]
    fn hand_replay<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.series(py, self.point_dimension(), |s| &s.hand_replay)
    }

    /// The whole report as plain dicts and lists, with `ok` and `failures` added.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let data = to_py(py, &*self.report)?;
        let dict = data.cast::<PyDict>()?;
        dict.set_item("ok", self.report.ok())?;
        dict.set_item("failures", self.report.failures())?;
        Ok(data)
    }

    /// Writes the series as CSV (t,tau_engine1..n,q_replay1..n, then hand_x,hand_y or
    /// tool_x,tool_y,tool_z), as `redplan verify --csv` does.
    fn to_csv(&self, path: std::path::PathBuf) -> PyResult<()> {
        std::fs::write(&path, self.report.to_csv_string())
            .map_err(|e| pyo3::exceptions::PyOSError::new_err(format!("{}: {e}", path.display())))
    }

    /// The series as CSV text.
    fn to_csv_string(&self) -> String {
        self.report.to_csv_string()
    }

    fn __len__(&self) -> usize {
        self.report.series.len()
    }

    fn __repr__(&self) -> String {
        let list = |values: &[f64], fmt: &dyn Fn(f64) -> String| {
            values.iter().map(|v| fmt(*v)).collect::<Vec<_>>().join(", ")
        };
        let report = &self.report;
        let path = report
            .path_drift
            .map(|d| format!("path_drift={d:.3e} m, "))
            .unwrap_or_default();
        let rotation = report
            .rotation_drift
            .map(|d| format!("rotation_drift={d:.3e} rad, "))
            .unwrap_or_default();
        format!(
            "Replay(ok={}, torque_difference=[{}], engine_torque_ratio=[{}], hand_drift={:.3e} m, \
             {path}{rotation}samples={}, steps={})",
            if report.ok() { "True" } else { "False" },
            list(&report.torque_difference, &|d| format!("{d:.2e}")),
            list(&report.engine_torque_ratio, &|r| format!("{r:.4}")),
            report.hand_drift,
            report.series.len(),
            report.steps
        )
    }
}

/// Replays `plan` in the rapier physics engine, a second check independent of redplan's
/// dynamics (the paper's Fig. 11): a planar arm in rapier2d, a spatial (URDF) arm in rapier3d
/// from the same URDF. rapier's inverse dynamics give the torques the planned motion needs,
/// compared with the plan's (and, for a planar arm, with the limits), and the plan's torques
/// alone drive the arm open loop, whose hand (tool point) is compared with the plan. `step` (s, default 1e-5) is the longest
/// pipeline step of that replay and `substeps` (default 10) rapier's substeps per step, as
/// `redplan verify --replay-step/--replay-substeps`. A rejected plan is not an error: `ok` is
/// False and `failures` says why. Raises `ScenarioError` for bad settings or a malformed plan.
#[pyfunction]
#[pyo3(signature = (plan, step = None, substeps = None))]
pub fn verify(
    py: Python<'_>,
    plan: PyRef<'_, PyPlan>,
    step: Option<f64>,
    substeps: Option<i64>,
) -> PyResult<PyReplay> {
    let defaults = ReplaySettings::default();
    let substeps = match substeps {
        None => defaults.substeps,
        Some(n) => {
            usize::try_from(n).map_err(|_| scenario_err(py, format!("substeps: {n} must be at least 1")))?
        }
    };
    let settings = ReplaySettings {
        step: step.unwrap_or(defaults.step),
        substeps,
        ..defaults
    };
    let plan = Arc::clone(&plan.inner);
    let report = py.detach(|| replay(&plan, &settings)).py_err(py)?;
    Ok(PyReplay {
        report: Arc::new(report),
    })
}
