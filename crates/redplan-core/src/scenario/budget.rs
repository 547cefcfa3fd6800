//! The work and memory a search will need, estimated from the settings before it starts, and
//! refused over the caps in `planner.budget`.
//!
//! The unit of work is one *torque evaluation*: the inverse dynamics (or the prohibited-area
//! bounds) of the arm in one state. The estimate is an order of magnitude, not a promise: it counts
//! what the settings ask for (grid sizes, steps along the path, speed levels, refinement rounds)
//! with the planners' fixed factors, so that settings asking for years of work or terabytes of
//! memory are refused in milliseconds with the setting to change, rather than discovered by an
//! abort or a search that never ends. It is the same whatever the thread count.

use serde::{Deserialize, Serialize};

use super::PlannerKind;
use crate::error::{Error, Result};
use crate::scenario::{GlobalSettings, PaperSettings, Scenario};

/// The caps on the estimated work and memory of a search.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BudgetSettings {
    /// Largest estimated number of torque evaluations one search may need.
    pub max_evaluations: f64,
    /// Largest estimated memory one search may need (MB).
    pub max_memory_mb: f64,
}

impl Default for BudgetSettings {
    fn default() -> Self {
        BudgetSettings {
            max_evaluations: 1.0e10,
            max_memory_mb: 1000.0,
        }
    }
}

impl BudgetSettings {
    pub(crate) fn validate(&self) -> Result<()> {
        for (field, value) in [
            ("planner.budget.max_evaluations", self.max_evaluations),
            ("planner.budget.max_memory_mb", self.max_memory_mb),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(Error::invalid(field, value, "must be a finite number above 0"));
            }
        }
        Ok(())
    }
}

/// What one planner's search is estimated to need.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// Which search, in words (`paper search`, `global search`, ...).
    pub search: String,
    /// Torque evaluations.
    pub evaluations: f64,
    /// Peak memory (bytes).
    pub memory_bytes: f64,
    /// The setting that drives the estimate most, named in a refusal.
    pub driver: &'static str,
    /// Its value.
    pub value: String,
}

/// Bytes of one written sample of a 3-link arm (9 numbers, 4 vectors of 3 and their headers).
const SAMPLE_BYTES: f64 = 9.0 * 8.0 + 4.0 * (24.0 + 3.0 * 8.0);
/// Output points per path-finding step or per stage.
const OUTPUT_POINTS: f64 = PaperSettings::OUTPUT_POINTS as f64;
/// RK4 stages per paper-planner substep.
const RK4_STAGES: f64 = 4.0;
const KEPT_LEVELS: f64 = PaperSettings::KEPT_LEVELS as f64;
const GLOBAL_ROUNDS: f64 = GlobalSettings::SPEED_ROUNDS as f64;
const GLOBAL_WIDENINGS: f64 = GlobalSettings::WIDENINGS as f64;
/// Bytes of one node of the global planner's dynamic programme (plus its candidate entry).
const NODE_BYTES: f64 = 96.0;
/// Interior-point iterations per linear programme of the refinement, and rows per check point.
const LP_ITERATIONS: f64 = 30.0;
/// Refinement rounds of the baselines' orientation search.
const BASELINE_REFINE: f64 = 82.0;
/// Retimings the certification may try per candidate, and candidates it may try.
const CERTIFY_TRIES: f64 = 7.0 * 3.0;

/// Length of the default path (m), the reference of the path's share of an estimate.
const DEFAULT_LENGTH: f64 = 0.01 * std::f64::consts::PI;

/// A count setting as a candidate driver: its name, `value / default` (0 of either counted as 1)
/// and its value.
fn count(name: &'static str, value: usize, default: usize) -> (&'static str, f64, String) {
    (
        name,
        value.max(1) as f64 / default.max(1) as f64,
        value.to_string(),
    )
}

/// A step or resolution setting as a candidate driver: its name, `default / value` (finer is
/// more work) and its value.
fn fineness(name: &'static str, value: f64, default: f64) -> (&'static str, f64, String) {
    (name, default / value, value.to_string())
}

/// The setting furthest above its default (as a ratio), named in a refusal with its value.
fn furthest_above_default(candidates: &[(&'static str, f64, String)]) -> (&'static str, String) {
    candidates
        .iter()
        .fold(None::<&(&'static str, f64, String)>, |best, c| match best {
            Some(b) if b.1 >= c.1 => Some(b),
            _ => Some(c),
        })
        .map_or(("planner", String::new()), |c| (c.0, c.2.clone()))
}

/// Steps the paper planner takes over the path at `speed`.
fn paper_steps(scenario: &Scenario, length: f64, speed: f64) -> f64 {
    (length / (speed * scenario.planner.paper.dt)).ceil().max(1.0)
}

/// The certification of a motion of `samples` written samples.
fn certify_work(scenario: &Scenario, samples: f64) -> f64 {
    CERTIFY_TRIES * samples * (scenario.planner.certificate.subsamples as f64 + 1.0)
}

/// The paper planner at one speed (its speed search tries several).
fn paper_level(scenario: &Scenario, length: f64, speed: f64) -> (f64, f64, f64) {
    let p = &scenario.planner.paper;
    let branches = scenario.planner.elbow.branches().len() as f64;
    let seeds = p.eta_count as f64 * p.rv_count as f64 * branches;
    // Densification adds the 8 neighbours of fewer than `min_successes` successes per level.
    let rollouts = seeds + 8.0 * p.min_successes as f64 * p.densify_levels as f64;
    let steps = paper_steps(scenario, length, speed);
    let evaluations = rollouts * steps * p.substeps as f64 * RK4_STAGES;
    // Every success keeps its controls; the written motion has OUTPUT_POINTS samples per step.
    let memory = KEPT_LEVELS * rollouts * steps * 8.0 + steps * OUTPUT_POINTS * SAMPLE_BYTES;
    (evaluations, memory, steps)
}

/// The paper planner's search from `speed_start`.
fn paper_search(scenario: &Scenario, length: f64) -> Estimate {
    let p = &scenario.planner.paper;
    let (level, memory, steps) = paper_level(scenario, length, p.speed_start);
    // Levels: the start, the halvings of the increment down to the resolution, and the increments
    // up to twice the start speed. (A start speed at which nothing succeeds is halved, up to 8
    // times, at up to 2^8 times the steps: not counted, since it only happens when the start
    // speed is far too fast for the arm.)
    let halvings = (p.speed_step / p.speed_resolution).log2().max(0.0).ceil();
    let upward = (p.speed_start / p.speed_step).ceil();
    let evaluations = level * (1.0 + halvings + upward) + certify_work(scenario, steps * OUTPUT_POINTS);
    let d = PaperSettings::default();
    let (driver, value) = furthest_above_default(&[
        fineness("planner.paper.dt", p.dt, d.dt),
        count("planner.paper.substeps", p.substeps, d.substeps),
        count("planner.paper.eta_count", p.eta_count, d.eta_count),
        count("planner.paper.rv_count", p.rv_count, d.rv_count),
        fineness("planner.paper.speed_step", p.speed_step, d.speed_step),
        fineness(
            "planner.paper.speed_resolution",
            p.speed_resolution,
            d.speed_resolution,
        ),
        fineness("planner.paper.speed_start", p.speed_start, d.speed_start),
        ("path", length / DEFAULT_LENGTH, format!("a path of {length} m")),
    ]);
    Estimate {
        search: "paper search".to_string(),
        evaluations,
        memory_bytes: memory,
        driver,
        value,
    }
}

/// The global planner's dynamic programme and refinement.
fn global_search(scenario: &Scenario) -> Estimate {
    let g = &scenario.planner.global;
    let branches = scenario.planner.elbow.branches().len() as f64;
    let bins = g.eta_cells as f64 * g.deta_cells as f64;
    let stages = g.stages as f64;
    let checks = g.checks_per_stage as f64;
    // Torques that scale with v^2 need one speed round; gravity or speed limits up to six.
    let homogeneous = scenario
        .arm
        .planar()
        .is_none_or(|arm| arm.gravity == 0.0 && !arm.has_velocity_limits());
    let rounds = if homogeneous { 1.0 } else { GLOBAL_ROUNDS } + GLOBAL_WIDENINGS;
    // A screening pass on a grid half as fine, then the full grid, per round and branch.
    let dp = rounds * 1.25 * branches * stages * bins * g.controls as f64 * checks;
    // The refinement works on at most 1024 stages (planner::global).
    let fine = (stages * g.refine_subdivisions as f64).min(1024.0_f64.max(stages));
    // Each of the two passes refines up to `candidates` winners per branch on the first level
    // (twice the coarse stages), then its leader on the finer levels, whose stages add up to
    // about twice the finest; the refined other planners' motion is one more such leader.
    let first = (2.0 * stages).min(fine);
    let entrants = g.candidates.max(1) as f64 * branches;
    let per_pass = entrants * first + 2.0 * fine;
    let passes = 2.0 * rounds + 1.0;
    let lp = passes * g.refine_iterations as f64 * per_pass * checks * 3.0 * LP_ITERATIONS;
    let samples = fine * OUTPUT_POINTS;
    let evaluations = dp + lp + certify_work(scenario, samples);
    // The programme keeps every layer; the refinement's matrices grow with the finest stages.
    let memory =
        (stages + 1.0) * bins * NODE_BYTES + fine * checks * 3.0 * 64.0 * 4.0 + samples * SAMPLE_BYTES;
    let d = GlobalSettings::default();
    let (driver, value) = furthest_above_default(&[
        count("planner.global.stages", g.stages, d.stages),
        count("planner.global.eta_cells", g.eta_cells, d.eta_cells),
        count("planner.global.deta_cells", g.deta_cells, d.deta_cells),
        count("planner.global.controls", g.controls, d.controls),
        count(
            "planner.global.checks_per_stage",
            g.checks_per_stage,
            d.checks_per_stage,
        ),
        count(
            "planner.global.refine_iterations",
            g.refine_iterations,
            d.refine_iterations,
        ),
        count(
            "planner.global.refine_subdivisions",
            g.refine_subdivisions,
            d.refine_subdivisions,
        ),
        count("planner.global.candidates", g.candidates, d.candidates),
    ]);
    Estimate {
        search: "global search".to_string(),
        evaluations,
        memory_bytes: memory,
        driver,
        value,
    }
}

/// The pseudo-inverse and fixed-orientation baselines.
fn baseline_search(scenario: &Scenario) -> Estimate {
    let b = &scenario.planner.baseline;
    let branches = scenario.planner.elbow.branches().len() as f64;
    let samples = b.samples as f64;
    let evaluations = 2.0 * branches * (b.eta_count as f64 + BASELINE_REFINE) * samples
        + certify_work(scenario, samples * OUTPUT_POINTS);
    Estimate {
        search: "baselines' search".to_string(),
        evaluations,
        memory_bytes: samples * OUTPUT_POINTS * SAMPLE_BYTES * 2.0,
        driver: if b.eta_count > b.samples {
            "planner.baseline.eta_count"
        } else {
            "planner.baseline.samples"
        },
        value: b.eta_count.max(b.samples).to_string(),
    }
}

/// The estimates of every planner's search on the scenario (path of length `length`).
pub fn estimates(scenario: &Scenario, length: f64) -> Vec<Estimate> {
    vec![
        paper_search(scenario, length),
        global_search(scenario),
        baseline_search(scenario),
    ]
}

/// The paper planner's path finding at one given speed (`plan --speed V`).
pub fn paper_at_speed(scenario: &Scenario, length: f64, speed: f64) -> Estimate {
    let (evaluations, memory_bytes, steps) = paper_level(scenario, length, speed);
    Estimate {
        search: format!("paper planner's path finding at {speed} m/s"),
        evaluations: evaluations + certify_work(scenario, steps * OUTPUT_POINTS),
        memory_bytes,
        driver: "speed",
        value: speed.to_string(),
    }
}

/// Refuses an estimate over the scenario's caps, naming the setting that drives it, the estimate
/// and the cap.
pub fn check(scenario: &Scenario, estimate: &Estimate) -> Result<()> {
    let caps = &scenario.planner.budget;
    let mb = estimate.memory_bytes / 1e6;
    let over = |what: &str, cap_field: &str, value: f64, cap: f64| {
        let advice = match estimate.driver {
            "speed" => "ask for a faster speed, a longer planner.paper.dt, or raise the cap".to_string(),
            "path" => "plan a shorter path, use a longer planner.paper.dt, or raise the cap".to_string(),
            field => format!("change {field} towards its default (or raise the cap)"),
        };
        Error::invalid(
            estimate.driver,
            &estimate.value,
            format!(
                "the {} would need about {value:.3e} {what}, over the cap {cap_field} = {cap:e}; {advice}",
                estimate.search
            ),
        )
    };
    // NaN counts as over.
    if !at_most(mb, caps.max_memory_mb) {
        return Err(over(
            "MB of memory",
            "planner.budget.max_memory_mb",
            mb,
            caps.max_memory_mb,
        ));
    }
    if !at_most(estimate.evaluations, caps.max_evaluations) {
        return Err(over(
            "torque evaluations",
            "planner.budget.max_evaluations",
            estimate.evaluations,
            caps.max_evaluations,
        ));
    }
    Ok(())
}

/// Checks every planner's estimate (the scenario validation calls this).
pub(crate) fn check_all(scenario: &Scenario, length: f64) -> Result<()> {
    scenario.planner.budget.validate()?;
    for estimate in estimates(scenario, length) {
        check(scenario, &estimate)?;
    }
    Ok(())
}

/// Checks the speed of a one-speed check and, for the paper planner (whose path finding takes
/// more steps the slower it goes), its estimate; the other planners' work does not depend on it.
pub fn check_speed(scenario: &Scenario, kind: PlannerKind, speed: f64) -> Result<()> {
    if !(speed.is_finite() && speed > 0.0) {
        return Err(Error::invalid("speed", speed, "must be a finite number above 0"));
    }
    if kind != PlannerKind::Paper {
        return Ok(());
    }
    let length = scenario.path_length()?;
    check(scenario, &paper_at_speed(scenario, length, speed))
}

/// `value <= limit`, false for NaN.
fn at_most(value: f64, limit: f64) -> bool {
    value <= limit
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    fn length(s: &Scenario) -> f64 {
        s.build_path().expect("path").length()
    }

    #[test]
    fn the_defaults_fit_well_within_the_caps() {
        let s = Scenario::paper();
        for e in estimates(&s, length(&s)) {
            assert!(e.evaluations < s.planner.budget.max_evaluations / 10.0, "{e:?}");
            assert!(
                e.memory_bytes / 1e6 < s.planner.budget.max_memory_mb / 10.0,
                "{e:?}"
            );
        }
        check_speed(&s, PlannerKind::Paper, 0.5).expect("an ordinary speed");
    }

    #[test]
    fn the_estimate_grows_with_what_the_settings_ask() {
        let s = Scenario::paper();
        let base = paper_search(&s, length(&s)).evaluations;
        let mut finer = s.clone();
        finer.planner.paper.dt /= 10.0;
        let e = paper_search(&finer, length(&finer)).evaluations;
        assert!(e > 9.0 * base && e < 11.0 * base, "{e} vs {base}");
        let mut wider = s.clone();
        wider.planner.global.eta_cells *= 4;
        // The programme's layers grow with the bins; the refinement's and the samples' part does not.
        assert!(global_search(&wider).memory_bytes > 2.5 * global_search(&s).memory_bytes);
    }

    #[test]
    fn a_tiny_speed_is_refused_naming_the_cap() {
        let s = Scenario::paper();
        let message = check_speed(&s, PlannerKind::Paper, 1e-6)
            .expect_err("1e-6 m/s")
            .to_string();
        for w in ["speed", "planner.budget.max_", "at 0.000001 m/s", "got 0.000001"] {
            assert!(message.contains(w), "`{w}` missing from {message}");
        }
    }
}
