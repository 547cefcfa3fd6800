//! `redplan.plan`, `redplan.evaluate`, and the `Plan` and `Verdict` they return.

use std::sync::Arc;

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use redplan_core::planner::{
    PlannerKind, SpeedFailure, SpeedVerdict, evaluate_speed, most_headroom_at_speed,
};
use redplan_core::scenario::ArmSpec;
use redplan_core::{NoProgress, Plan, Sample, Scenario};

use crate::convert::{json_to_py, py_to_json, to_py};
use crate::errors::{IntoPyResult, infeasible_error};
use crate::scenario::{PyScenario, with_planner_settings};

/// A motion of the arm along the path at one constant hand speed, as the CLI writes it. Arrays
/// are float64: `t`, `s`, `x`, `y`, `eta`, `rv`, `ra`, `ra_min` (F), `ra_max` (G) of shape (N,),
/// and `q`, `qd`, `qdd`, `tau` of shape (N, n).
#[pyclass(module = "redplan", name = "Plan", frozen)]
#[derive(Debug, Clone)]
pub struct PyPlan {
    pub(crate) inner: Arc<Plan>,
}

impl PyPlan {
    fn column<'py>(&self, py: Python<'py>, f: impl Fn(&Sample) -> f64) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.inner.samples.iter().map(f).collect())
    }

    fn matrix<'py>(
        &self,
        py: Python<'py>,
        f: impl Fn(&Sample) -> &[f64],
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        // One value per joint of the samples (a spatial arm's joints are not `arm.links`).
        let n = self.inner.samples.first().map_or(0, |s| f(s).len());
        let rows = self.inner.samples.len();
        let flat: Vec<f64> = self
            .inner
            .samples
            .iter()
            .flat_map(|s| f(s).iter().copied())
            .collect();
        let array = Array2::from_shape_vec((rows, n), flat)
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        Ok(array.into_pyarray(py))
    }
}

fn write(path: &std::path::Path, text: &str) -> PyResult<()> {
    std::fs::write(path, text)
        .map_err(|e| pyo3::exceptions::PyOSError::new_err(format!("{}: {e}", path.display())))
}

#[pymethods]
impl PyPlan {
    /// Reads a plan file written by `to_json` or by `redplan plan --out`.
    #[staticmethod]
    fn from_json(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Self> {
        crate::errors::file_must_exist(&path)?;
        Plan::from_file(&path)
            .py_err(py)
            .map(|p| PyPlan { inner: Arc::new(p) })
    }

    /// A plan from JSON text as `to_json_string` gives.
    #[staticmethod]
    fn from_json_string(py: Python<'_>, text: &str) -> PyResult<Self> {
        Plan::from_json_str(text, "<string>")
            .py_err(py)
            .map(|p| PyPlan { inner: Arc::new(p) })
    }

    /// Pickles as its JSON text.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let rebuild = py.get_type::<PyPlan>().getattr("from_json_string")?;
        Ok((rebuild, (self.inner.to_json_string(),)))
    }

    /// A plan from a dict as `to_dict` gives.
    #[staticmethod]
    fn from_dict(py: Python<'_>, data: &Bound<'_, PyAny>) -> PyResult<Self> {
        let text = py_to_json(data)?;
        Plan::from_json_str(&text, "<dict>")
            .py_err(py)
            .map(|p| PyPlan { inner: Arc::new(p) })
    }

    /// The certified constant hand speed (m/s); for a motion that fails its certificate, the
    /// speed it was written at.
    #[getter]
    fn speed(&self) -> f64 {
        self.inner.speed
    }

    /// Planner name: paper, global, pinv or fixed.
    #[getter]
    fn planner(&self) -> String {
        self.inner.planner.clone()
    }

    /// Elbow branch: "positive" (q2 >= 0) or "negative".
    #[getter]
    fn elbow(&self) -> &'static str {
        self.inner.elbow.name()
    }

    /// True when the certificate passed: every torque within its limit (to its tolerance).
    #[getter]
    fn feasible(&self) -> bool {
        self.inner.certificate.ok
    }

    /// The independent check of the written motion as a dict: ok, max_torque_ratio (per joint),
    /// worst_t, worst_joint, failures, ...
    #[getter]
    fn certificate<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.certificate)
    }

    /// Search statistics: rollouts, wall_time_s, threads.
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.stats)
    }

    /// The plan's bound block as a dict: upper_bound (m/s or None), gap (1 - speed / bound),
    /// resolution, time_s, time_budget_s, status ("proven", "not_proven", "unsupported",
    /// "skipped") and why. Skipped unless computed (`with_bound`, or `redplan plan`).
    #[getter]
    fn bound<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.bound)
    }

    /// The same plan with its bound block computed within `time_budget` seconds (0 to 3600; 0
    /// skips it). Raises `ScenarioError` for a budget outside that range.
    #[pyo3(signature = (time_budget = 1.0))]
    fn with_bound(&self, py: Python<'_>, time_budget: f64) -> PyResult<Self> {
        crate::bound::plan_with_bound(py, &self.inner, time_budget).map(|p| PyPlan { inner: Arc::new(p) })
    }

    /// The scenario planned (a copy).
    #[getter]
    fn scenario(&self) -> PyScenario {
        PyScenario {
            inner: self.inner.scenario.clone(),
        }
    }

    /// Duration of the motion (s).
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.samples.last().map_or(0.0, |s| s.t)
    }

    /// Time (s).
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.column(py, |s| s.t)
    }

    /// Arc length (m).
    #[getter]
    fn s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.column(py, |s| s.s)
    }

    /// Hand x (m).
    #[getter]
    fn x<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.column(py, |s| s.x)
    }

    /// Hand y (m).
    #[getter]
    fn y<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.column(py, |s| s.y)
    }

    /// Tool point z (m) of a spatial arm's plan; NaN for a planar arm (which has no z).
    #[getter]
    fn z<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.column(py, |s| s.z.unwrap_or(f64::NAN))
    }

    /// Hand orientation eta (rad).
    #[getter]
    fn eta<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.column(py, |s| s.eta)
    }

    /// Redundant velocity Rv = U^T qd (rad/s).
    #[getter]
    fn rv<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.column(py, |s| s.rv)
    }

    /// Redundant acceleration Ra = U^T qdd (rad/s^2).
    #[getter]
    fn ra<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.column(py, |s| s.ra)
    }

    /// F, the largest lower bound on Ra from the torque limits (rad/s^2).
    #[getter]
    fn ra_min<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.column(py, |s| s.ra_min)
    }

    /// G, the smallest upper bound on Ra from the torque limits (rad/s^2).
    #[getter]
    fn ra_max<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.column(py, |s| s.ra_max)
    }

    /// Joint angles (rad), shape (N, n).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.matrix(py, |s| &s.q)
    }

    /// Joint rates (rad/s), shape (N, n).
    #[getter]
    fn qd<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.matrix(py, |s| &s.qd)
    }

    /// Joint accelerations (rad/s^2), shape (N, n).
    #[getter]
    fn qdd<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.matrix(py, |s| &s.qdd)
    }

    /// Joint torques (N m), shape (N, n).
    #[getter]
    fn tau<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.matrix(py, |s| &s.tau)
    }

    /// |tau_i| / limit_i on the side of the limit tau_i is on (1 = at the limit), shape (N, n).
    #[getter]
    fn torque_ratio<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let limits = match &self.inner.scenario.arm {
            ArmSpec::Urdf(urdf) => urdf.joint_limits().py_err(py)?,
            ArmSpec::Planar(arm) => arm.joint_limits(),
        };
        let n = limits.len();
        let rows = self.inner.samples.len();
        let flat: Vec<f64> = self
            .inner
            .samples
            .iter()
            .flat_map(|s| s.tau.iter().zip(&limits).map(|(&t, l)| l.torque_ratio(t)))
            .collect();
        let array = Array2::from_shape_vec((rows, n), flat)
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        Ok(array.into_pyarray(py))
    }

    /// The whole plan as plain dicts and lists (the JSON file's structure).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &self.inner.to_json_string())
    }

    /// Writes the plan as JSON, as `redplan plan --out` does.
    fn to_json(&self, path: std::path::PathBuf) -> PyResult<()> {
        write(&path, &self.inner.to_json_string())
    }

    /// Writes the samples as CSV, as `redplan plan --csv` does.
    fn to_csv(&self, path: std::path::PathBuf) -> PyResult<()> {
        write(&path, &self.inner.to_csv_string())
    }

    /// The plan as JSON text.
    fn to_json_string(&self) -> String {
        self.inner.to_json_string()
    }

    /// The samples as CSV text.
    fn to_csv_string(&self) -> String {
        self.inner.to_csv_string()
    }

    /// For a motion from rest to rest (`run.ends = "rest"`): seam_interval [t0, t1] (s), the
    /// run-in, run-out, lead-in and lead-out lengths (m) and the duration (s); None for the seam
    /// alone.
    #[getter]
    fn run<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.inner.run.as_ref().map(|r| to_py(py, r)).transpose()
    }

    /// The hand's path speed ds/dt per sample (m/s): the plan's speed throughout for the seam
    /// alone, from 0 up to it and back on a run-in and run-out.
    #[getter]
    fn sd<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let speed = self.inner.speed;
        self.column(py, |s| s.sd.unwrap_or(speed))
    }

    /// The joints' names, base to tool: a URDF arm's own, `joint1..n` for a planar arm.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.inner.joint_names.clone()
    }

    /// The tool frame's orientation per sample, unit quaternions [x, y, z, w] of shape (N, 4),
    /// for a spatial arm; None for a planar arm.
    #[getter]
    fn orientation<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        if !self.inner.scenario.is_spatial() {
            return Ok(None);
        }
        let rows: Vec<[f64; 4]> = self
            .inner
            .samples
            .iter()
            .map(|s| s.orientation.unwrap_or([f64::NAN; 4]))
            .collect();
        let flat: Vec<f64> = rows.iter().flatten().copied().collect();
        let array = Array2::from_shape_vec((rows.len(), 4), flat)
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        Ok(Some(array.into_pyarray(py)))
    }

    /// The plan as a controller takes it, sampled every `period` seconds from t = 0 and
    /// certified again at those instants, as `redplan export` writes it: `format` "ros2-yaml",
    /// "ros2-json" or "csv". Returns the text, or writes it to `path` and returns None. Raises
    /// `ScenarioError` for a bad format or period, `InfeasibleError` when the plan or the
    /// exported instants fail their certificate, or the plan does not start and end at rest
    /// (unless `allow_moving_ends`).
    #[pyo3(signature = (format, period, path = None, allow_moving_ends = false))]
    fn export(
        &self,
        py: Python<'_>,
        format: &str,
        period: f64,
        path: Option<std::path::PathBuf>,
        allow_moving_ends: bool,
    ) -> PyResult<Option<String>> {
        use redplan_core::motion::export::{ExportFormat, export};
        let format: ExportFormat = format.parse().py_err(py)?;
        let refused = |reason: String| -> PyResult<Option<String>> {
            Err(PyErr::from_type(
                infeasible_error(py)?,
                format!("not exported: {reason}"),
            ))
        };
        if !self.inner.certificate.ok {
            return refused(format!(
                "the plan fails its certificate ({})",
                redplan_core::motion::plan_file::first_failures(&self.inner.certificate.failures)
            ));
        }
        let exported = export(&self.inner, period, allow_moving_ends).py_err(py)?;
        if !exported.ok() {
            return refused(exported.failure_text());
        }
        let text = exported.to_format(format);
        match path {
            Some(path) => write(&path, &text).map(|()| None),
            None => Ok(Some(text)),
        }
    }

    fn __len__(&self) -> usize {
        self.inner.samples.len()
    }

    fn __repr__(&self) -> String {
        let ratios: Vec<String> = self
            .inner
            .certificate
            .max_torque_ratio
            .iter()
            .map(|r| format!("{r:.4}"))
            .collect();
        format!(
            "Plan(planner={:?}, speed={:.6} m/s, elbow={:?}, feasible={}, samples={}, max_torque_ratio=[{}])",
            self.inner.planner,
            self.inner.speed,
            self.inner.elbow.name(),
            if self.inner.certificate.ok {
                "True"
            } else {
                "False"
            },
            self.inner.samples.len(),
            ratios.join(", ")
        )
    }
}

/// The answer to "can the arm run this path at this speed with this planner?".
#[pyclass(module = "redplan", name = "Verdict", frozen)]
#[derive(Debug, Clone)]
pub struct PyVerdict {
    speed: f64,
    planner: PlannerKind,
    plan: Option<PyPlan>,
    motion: Option<PyPlan>,
    failure: Option<SpeedFailure>,
}

#[pymethods]
impl PyVerdict {
    /// The speed asked (m/s).
    #[getter]
    fn speed(&self) -> f64 {
        self.speed
    }

    /// Planner name.
    #[getter]
    fn planner(&self) -> &'static str {
        self.planner.name()
    }

    /// True when a certified motion at exactly this speed exists.
    #[getter]
    fn feasible(&self) -> bool {
        self.plan.is_some()
    }

    /// The certified plan at this speed, or None.
    #[getter]
    fn plan(&self) -> Option<PyPlan> {
        self.plan.clone()
    }

    /// The planner's motion at this speed whether or not it keeps the limits (its certificate
    /// tells), for comparisons such as the paper's Fig. 8; None when the planner found no motion
    /// at all.
    #[getter]
    fn motion(&self) -> Option<PyPlan> {
        self.motion.clone()
    }

    /// Where and why the speed fails: a dict with s, joints, ratio and reason; None when feasible.
    #[getter]
    fn failure<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.failure.as_ref().map(|f| to_py(py, f)).transpose()
    }

    fn __repr__(&self) -> String {
        let reason = self
            .failure
            .as_ref()
            .map_or(String::new(), |f| format!(", failure={:?}", f.reason));
        format!(
            "Verdict(planner={:?}, speed={:.6} m/s, feasible={}{reason})",
            self.planner.name(),
            self.speed,
            if self.plan.is_some() { "True" } else { "False" }
        )
    }
}

fn to_verdict(kind: PlannerKind, verdict: SpeedVerdict) -> PyVerdict {
    let plan = verdict.plan.map(|p| PyPlan { inner: Arc::new(p) });
    let motion = match (&plan, verdict.motion) {
        (Some(p), _) => Some(p.clone()),
        (None, m) => m.map(|m| PyPlan { inner: Arc::new(m) }),
    };
    PyVerdict {
        speed: verdict.speed,
        planner: kind,
        plan,
        motion,
        failure: verdict.failure,
    }
}

/// The core's answer at one speed: the first motion found ([`evaluate_speed`]) or the one with
/// the most torque headroom ([`most_headroom_at_speed`]).
type AtSpeed = fn(&Scenario, PlannerKind, f64, &NoProgress) -> redplan_core::Result<SpeedVerdict>;

/// Runs `at_speed` with the GIL released.
fn run_evaluate(
    py: Python<'_>,
    scenario: Scenario,
    kind: PlannerKind,
    speed: f64,
    at_speed: AtSpeed,
) -> PyResult<PyVerdict> {
    let verdict = py
        .detach(|| at_speed(&scenario, kind, speed, &NoProgress))
        .py_err(py)?;
    Ok(to_verdict(kind, verdict))
}

/// Plans the scenario: the fastest certified constant hand speed with `planner` ("paper",
/// "global", "pinv" or "fixed"), or, with `speed`, a certified plan at exactly that speed: the
/// one with the most torque headroom (`stats["headroom"]`), as `redplan plan --speed` gives.
/// Keywords override the planner's settings (e.g. `dt=1e-4, eta_count=24` for the paper planner;
/// `eta_count`, `samples` for pinv and fixed; `elbow`, `periodic` for any). Raises
/// `ScenarioError` for bad input and `InfeasibleError` when no motion keeps the limits.
#[pyfunction]
#[pyo3(signature = (scenario, planner = "paper", speed = None, **settings))]
pub fn plan(
    py: Python<'_>,
    scenario: PyRef<'_, PyScenario>,
    planner: &str,
    speed: Option<f64>,
    settings: Option<&Bound<'_, PyDict>>,
) -> PyResult<PyPlan> {
    let kind: PlannerKind = planner.parse().py_err(py)?;
    let scenario = with_planner_settings(py, &scenario.inner, kind, settings)?;
    match speed {
        None => {
            let plan = py
                .detach(|| redplan_core::plan(&scenario, kind, &NoProgress))
                .py_err(py)?;
            Ok(PyPlan {
                inner: Arc::new(plan),
            })
        }
        Some(v) => {
            let verdict = run_evaluate(py, scenario, kind, v, |s, k, v, p| {
                most_headroom_at_speed(s, k, v, p)
            })?;
            match verdict.plan {
                Some(p) => Ok(p),
                None => {
                    let reason = verdict.failure.map_or_else(
                        || "the planner found no motion at this speed".to_string(),
                        |f| f.reason,
                    );
                    Err(PyErr::from_type(
                        infeasible_error(py)?,
                        format!("no motion found: {v} m/s is not feasible with the {kind} planner: {reason}"),
                    ))
                }
            }
        }
    }
}

/// Evaluates one hand speed: a `Verdict` with the certified plan when the speed is feasible, and
/// the planner's motion at that speed in any case (e.g. the pseudo-inverse motion that breaks the
/// limits). Keywords as for `plan`.
#[pyfunction]
#[pyo3(signature = (scenario, planner, speed, **settings))]
pub fn evaluate(
    py: Python<'_>,
    scenario: PyRef<'_, PyScenario>,
    planner: &str,
    speed: f64,
    settings: Option<&Bound<'_, PyDict>>,
) -> PyResult<PyVerdict> {
    let kind: PlannerKind = planner.parse().py_err(py)?;
    let scenario = with_planner_settings(py, &scenario.inner, kind, settings)?;
    run_evaluate(py, scenario, kind, speed, |s, k, v, p| evaluate_speed(s, k, v, p))
}
