//! `redplan.bound`: the proven upper bound on the constant hand speed of any motion.

use pyo3::prelude::*;
use redplan_core::NoProgress;
use redplan_core::Plan;
use redplan_core::bound::{BoundSettings, PlanBound, upper_bound, upper_bound_above};

use crate::convert::to_py;
use crate::errors::{IntoPyResult, field_err};
use crate::scenario::PyScenario;

fn count(py: Python<'_>, name: &str, value: Option<i64>, default: usize) -> PyResult<usize> {
    match value {
        None => Ok(default),
        Some(n) => usize::try_from(n).map_err(|_| {
            field_err(
                py,
                name,
                Some(n.to_string()),
                format!("{n} must be a positive count"),
            )
        }),
    }
}

/// The proven upper bound (a dict): `upper_bound` (m/s, or None when nothing was proven within
/// the budget), `unresolved_below`, `eta_rate_range`, `eta_rate_range_speed`, `resolution`,
/// `levels_completed`, `time_s`, `history` (list of {time_s, bound}), `periodic_relaxed`,
/// `elbows`, `known_feasible`, `relaxed` (what of the scenario the proof leaves out, in words).
/// No constant hand speed at or above `upper_bound` keeps every torque
/// within its limit, whatever the redundancy profile. `feasible`: a speed a motion is known to
/// reach (a certified plan's): the bound is aimed at the gap above it and never tests below it.
#[pyfunction]
#[pyo3(signature = (scenario, time_budget = None, eta_cells = None, deta_cells = None, stages = None, levels = None, passes = None, feasible = None))]
#[allow(clippy::too_many_arguments)]
pub fn bound<'py>(
    py: Python<'py>,
    scenario: PyRef<'_, PyScenario>,
    time_budget: Option<f64>,
    eta_cells: Option<i64>,
    deta_cells: Option<i64>,
    stages: Option<i64>,
    levels: Option<i64>,
    passes: Option<i64>,
    feasible: Option<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let d = BoundSettings::default();
    let settings = BoundSettings {
        time_budget_s: time_budget.unwrap_or(d.time_budget_s),
        eta_cells: count(py, "eta_cells", eta_cells, d.eta_cells)?,
        deta_cells: count(py, "deta_cells", deta_cells, d.deta_cells)?,
        stages: count(py, "stages", stages, d.stages)?,
        levels: count(py, "levels", levels, d.levels)?,
        passes: count(py, "passes", passes, d.passes)?,
        ..d
    };
    let scenario = scenario.inner.clone();
    let report = py
        .detach(|| match feasible {
            Some(c) => upper_bound_above(&scenario, &settings, c, &NoProgress),
            None => upper_bound(&scenario, &settings, &NoProgress),
        })
        .py_err(py)?;
    to_py(py, &report)
}

/// `plan` with its bound block computed within `time_budget` seconds (0 skips it).
pub fn plan_with_bound(py: Python<'_>, plan: &Plan, time_budget: f64) -> PyResult<Plan> {
    if !(time_budget.is_finite() && (0.0..=3600.0).contains(&time_budget)) {
        return Err(field_err(
            py,
            "time_budget",
            Some(time_budget.to_string()),
            format!("{time_budget} must be a number of seconds from 0 (skip the bound) to 3600"),
        ));
    }
    let settings = BoundSettings {
        time_budget_s: time_budget,
        ..BoundSettings::default()
    };
    let mut plan = plan.clone();
    let block = py.detach(|| PlanBound::compute(&plan.scenario, plan.speed, &settings, &NoProgress));
    plan.bound = block;
    Ok(plan)
}
