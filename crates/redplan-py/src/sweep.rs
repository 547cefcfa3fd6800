//! `redplan.sweep`: many scenarios planned at once, in parallel with the GIL released, as a
//! table of result records (one dict per scenario, in the order given).

use std::sync::Arc;
use std::time::Instant;

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rayon::prelude::*;
use redplan_core::planner::PlannerKind;
use redplan_core::{Error, NoProgress, Plan, Scenario};
use serde::Serialize;

use crate::convert::to_py;
use crate::errors::{Fault, IntoPyResult, scenario_err_with, to_py_err};
use crate::plan::PyPlan;
use crate::scenario::{PyScenario, with_planner_settings};

/// One scenario's result.
#[derive(Debug, Clone, Serialize)]
struct Record {
    index: usize,
    scenario: String,
    planner: &'static str,
    feasible: bool,
    speed: Option<f64>,
    elbow: Option<&'static str>,
    max_torque_ratio: Option<Vec<f64>>,
    rollouts: Option<u64>,
    wall_time_s: f64,
    reason: Option<String>,
}

/// Plans one scenario: a record, the plan when there is one, or the bad-input error.
fn plan_one(index: usize, scenario: &Scenario, kind: PlannerKind) -> Result<(Record, Option<Plan>), Error> {
    let started = Instant::now();
    let result = redplan_core::plan(scenario, kind, &NoProgress);
    let wall_time_s = started.elapsed().as_secs_f64();
    let mut record = Record {
        index,
        scenario: scenario.name.clone(),
        planner: kind.name(),
        feasible: false,
        speed: None,
        elbow: None,
        max_torque_ratio: None,
        rollouts: None,
        wall_time_s,
        reason: None,
    };
    match result {
        Ok(plan) => {
            record.feasible = true;
            record.speed = Some(plan.speed);
            record.elbow = Some(plan.elbow.name());
            record.max_torque_ratio = Some(plan.certificate.max_torque_ratio.clone());
            record.rollouts = Some(plan.stats.rollouts);
            Ok((record, Some(plan)))
        }
        Err(e) if !e.is_bad_input() => {
            record.reason = Some(e.to_string());
            Ok((record, None))
        }
        Err(e) => Err(e),
    }
}

/// A pool of `workers` threads; None for rayon's global pool (one thread per core).
pub fn worker_pool(py: Python<'_>, workers: Option<usize>) -> PyResult<Option<rayon::ThreadPool>> {
    match workers {
        Some(0) => Err(to_py_err(py, &Error::invalid("workers", 0, "must be at least 1"))),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map(Some)
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string())),
        None => Ok(None),
    }
}

/// Plans every scenario with `planner` and returns one record per scenario, in order: a dict with
/// `index`, `scenario` (its name), `planner`, `feasible`, `speed` (m/s, certified; None when no
/// motion keeps the limits), `elbow`, `max_torque_ratio` (per joint), `rollouts`, `wall_time_s`
/// and `reason` (why there is no motion), and `plan` (the `Plan`, or None) with
/// `keep_plans=True`. An infeasible scenario is a record, not an error; bad input raises
/// `ScenarioError` naming the scenario's index. The planning runs with the GIL released, on
/// `workers` threads (default: one per core); the speeds do not depend on their number. Keywords
/// override the planner's settings as for `plan`.
#[pyfunction]
#[pyo3(signature = (scenarios, planner = "global", workers = None, keep_plans = false, **settings))]
pub fn sweep<'py>(
    py: Python<'py>,
    scenarios: Vec<PyRef<'py, PyScenario>>,
    planner: &str,
    workers: Option<usize>,
    keep_plans: bool,
    settings: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyList>> {
    let kind: PlannerKind = planner.parse().py_err(py)?;
    let scenarios: Vec<Scenario> = scenarios
        .iter()
        .map(|s| with_planner_settings(py, &s.inner, kind, settings))
        .collect::<PyResult<_>>()?;
    let pool = worker_pool(py, workers)?;
    let results: Vec<Result<(Record, Option<Plan>), Error>> = py.detach(|| {
        let run = || {
            scenarios
                .par_iter()
                .enumerate()
                .map(|(i, s)| plan_one(i, s, kind))
                .collect()
        };
        match &pool {
            Some(pool) => pool.install(run),
            None => run(),
        }
    });
    let out = PyList::empty(py);
    for (i, result) in results.into_iter().enumerate() {
        let (record, plan) = result.map_err(|e| {
            // The fault within the scenario, its field named from the list given.
            let fault = Fault::of(&e);
            let field = match fault.field {
                Some(f) => format!("scenarios[{i}].{f}"),
                None => format!("scenarios[{i}]"),
            };
            scenario_err_with(
                py,
                format!("scenarios[{i}]: {e}"),
                Fault {
                    field: Some(field),
                    ..fault
                },
            )
        })?;
        let dict = to_py(py, &record)?;
        if keep_plans {
            let plan = plan.map(|p| PyPlan { inner: Arc::new(p) });
            dict.set_item("plan", plan)?;
        }
        out.append(dict)?;
    }
    Ok(out)
}
