//! What a bound computation reports: the bound, the bracket it leaves open, the resolution that
//! proved it and the anytime curve, and what of the scenario the proof leaves out.

use serde::{Deserialize, Serialize};

use crate::motion::plan_bound::Resolution;
use crate::planar::kinematics::Elbow;
use crate::scenario::Scenario;

/// One point of the anytime curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BoundPoint {
    /// Seconds since the start.
    pub time_s: f64,
    /// The bound proven by then (m/s).
    pub bound: f64,
}

/// What the bound computation proved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoundReport {
    /// No constant hand speed at or above this (m/s) keeps every torque (and joint speed) within
    /// its limits; `None` when nothing was proven within the budget.
    pub upper_bound: Option<f64>,
    /// The largest speed the last completed level could not rule out (m/s): at that resolution
    /// the bound cannot go below it. `None` before any level brackets the bound, or when a finer
    /// (unfinished) level has already proven a bound below it.
    pub unresolved_below: Option<f64>,
    /// |eta'| (rad/m) proven out of reach of any motion at a speed >= the lowest speed tested;
    /// `None` when the budget ran out before this proof ended (then nothing else is proven).
    pub eta_rate_range: Option<f64>,
    /// The lowest speed the eta' range is proven for (m/s).
    pub eta_rate_range_speed: f64,
    /// The resolution of the proof that gave the bound.
    pub resolution: Option<Resolution>,
    /// Refinement levels completed (bisection finished).
    pub levels_completed: usize,
    /// Wall-clock time (s).
    pub time_s: f64,
    /// The bound as it tightened.
    pub history: Vec<BoundPoint>,
    /// True when the scenario asks for a periodic motion: the bound ignores the loop condition
    /// (a relaxation, so it is still a valid bound, possibly a looser one).
    pub periodic_relaxed: bool,
    /// The elbow branches covered.
    pub elbows: Vec<Elbow>,
    /// A speed a motion was known to reach (a certified plan's, m/s), when the bound was aimed
    /// at it ([`upper_bound_above`](super::upper_bound_above)): no speed at or below it was tested.
    #[serde(default)]
    pub known_feasible: Option<f64>,
    /// What of the scenario the bound leaves out ([`relaxations`]): each makes the bound cover
    /// more motions than the plans may use, so it still holds for them, only possibly looser.
    #[serde(default)]
    pub relaxed: Vec<String>,
}

/// The scenario's requirements the proof does not model, in words: the bound covers every motion
/// of the free redundancy within the torque (and joint speed) limits, a superset of the motions
/// these requirements allow (docs/bound.md, "Not covered").
pub fn relaxations(scenario: &Scenario) -> Vec<String> {
    let planner = &scenario.planner;
    let mut out = Vec::new();
    if planner.periodic {
        out.push("the loop condition of a periodic motion".to_string());
    }
    if let crate::scenario::TaskSpec::PositionAndAngle { .. } = scenario.task {
        out.push("the hand angle the task holds (the bound lets it vary)".to_string());
    }
    if scenario.arm.has_torque_rate_limits() {
        out.push("the torque-rate limits".to_string());
    }
    if planner.torque_margin > 0.0 {
        out.push("the planners' torque margin (the bound uses the full limits)".to_string());
    }
    if planner.model_error.is_some() {
        out.push("the inertial-parameter error box (the bound is for the nominal model)".to_string());
    }
    out
}
