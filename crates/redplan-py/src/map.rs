//! `redplan.map`: the scenario's path placed over a grid of the workspace and every placement
//! planned, in parallel with the GIL released; the rows as dicts, optionally in the resumable CSV
//! that `redplan map` writes.

use std::path::PathBuf;

use pyo3::prelude::*;
use redplan_core::map::{Axis, Grid, MapError, MapRun, Row, Status, best, check_rotations};
use redplan_core::{Error, NoProgress, PlannerKind};
use serde::Serialize;

use crate::convert::to_py;
use crate::errors::{IntoPyResult, scenario_err, to_py_err};
use crate::scenario::PyScenario;
use crate::sweep::worker_pool;

/// One row as Python sees it.
#[derive(Debug, Serialize)]
struct PyRow<'a> {
    ix: usize,
    iy: usize,
    k: usize,
    x: f64,
    y: f64,
    angle: f64,
    status: &'static str,
    speed: Option<f64>,
    elbow: Option<&'static str>,
    reason: Option<&'a str>,
}

impl<'a> From<&'a Row> for PyRow<'a> {
    fn from(row: &'a Row) -> Self {
        let p = row.placement;
        let (elbow, reason) = match &row.status {
            Status::Certified { elbow, .. } => (Some(elbow.name()), None),
            Status::Unreachable(r) | Status::NoMotion(r) => (None, Some(r.as_str())),
        };
        PyRow {
            ix: p.ix,
            iy: p.iy,
            k: p.k,
            x: p.x,
            y: p.y,
            angle: p.angle,
            status: row.status.name(),
            speed: row.status.speed(),
            elbow,
            reason,
        }
    }
}

/// What Python gets back.
#[derive(Debug, Serialize)]
struct PyMap<'a> {
    rows: Vec<PyRow<'a>>,
    best: Option<PyRow<'a>>,
    resumed: usize,
}

/// A grid count from Python: a negative one is refused like zero.
fn count(n: i64) -> usize {
    usize::try_from(n).unwrap_or(0)
}

/// The axis `name` from `(min, max, n)`; a bad one is a `ScenarioError` naming it.
fn axis(py: Python<'_>, name: &str, (min, max, n): (f64, f64, i64)) -> PyResult<Axis> {
    Axis::new(min, max, count(n))
        .map_err(|e| match e {
            Error::InvalidParameter { reason, .. } => {
                Error::invalid(name, format!("({min}, {max}, {n})"), reason)
            }
            e => e,
        })
        .py_err(py)
}

fn map_err(py: Python<'_>, e: MapError) -> PyErr {
    match e {
        MapError::Core(e) => to_py_err(py, &e),
        e @ (MapError::Placement { .. } | MapError::Foreign { .. }) => scenario_err(py, e.to_string()),
        e @ (MapError::Write { .. } | MapError::Replace { .. }) => {
            pyo3::exceptions::PyOSError::new_err(e.to_string())
        }
    }
}

/// The native half of `redplan.map`: the grid, the planner and the CSV as given, the result as
/// plain dicts (the typed rows and the user's documentation are in `python/redplan/_map.py`).
#[pyfunction]
#[pyo3(signature = (scenario, x, y, rotations = 1, planner = "global", csv = None, workers = None))]
#[allow(clippy::too_many_arguments)]
pub fn map<'py>(
    py: Python<'py>,
    scenario: PyRef<'py, PyScenario>,
    x: (f64, f64, i64),
    y: (f64, f64, i64),
    rotations: i64,
    planner: &str,
    csv: Option<PathBuf>,
    workers: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    let kind: PlannerKind = planner.parse().py_err(py)?;
    let (x, y) = (axis(py, "x", x)?, axis(py, "y", y)?);
    check_rotations(count(rotations))
        .map_err(|e| match e {
            Error::InvalidParameter { reason, .. } => Error::invalid("rotations", rotations, reason),
            e => e,
        })
        .py_err(py)?;
    let grid = Grid::new(x, y, count(rotations)).py_err(py)?;
    let pool = worker_pool(py, workers)?;
    let scenario = scenario.inner.clone();
    let result: Result<(Vec<Row>, usize), MapError> = py.detach(|| {
        // Within the pool: resuming from a CSV plans its fastest row again.
        let run = || {
            let map = match &csv {
                Some(file) => MapRun::with_csv(scenario, kind, grid, file)?,
                None => MapRun::new(scenario, kind, grid)?,
            };
            let resumed = map.resumed();
            Ok((map.run(&NoProgress)?, resumed))
        };
        match &pool {
            Some(pool) => pool.install(run),
            None => run(),
        }
    });
    let (rows, resumed) = result.map_err(|e| map_err(py, e))?;
    let out = PyMap {
        rows: rows.iter().map(PyRow::from).collect(),
        best: best(&rows).map(|(r, _)| PyRow::from(r)),
        resumed,
    };
    to_py(py, &out)
}
