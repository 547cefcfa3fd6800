//! The eta' range: |eta'| proven out of reach of every motion at the speeds of a proof, which
//! bounds the grids of the reachable set.

use std::time::Instant;

use rayon::prelude::*;

use super::admissible::admissible;
use super::interval::Interval;
use super::jets::{knots, path_box};
use super::model;
use super::problem::{Problem, SpeedRange};
use crate::planar::kinematics::Elbow;

/// Proves that no motion at a speed of `speed` ever has |eta'| >= `y` on `elbow`: for every path
/// stretch, orientation and eta'' the torques (divided by eta'^2, with w = 1 / eta' in
/// [-1/y, 1/y]) leave their limits. Boxes of (stretch, eta, w) are split until refuted or until
/// `budget` evaluations are spent (then `false`).
pub fn prove_rate_range(
    problem: &Problem,
    elbow: Elbow,
    y: f64,
    speed: &SpeedRange,
    budget: &mut Spend,
) -> bool {
    let refutation = Refutation {
        problem,
        elbow,
        speed,
    };
    let stretches = knots(problem.path, 16);
    let w = 1.0 / y * (1.0 + 1e-12);
    let cells = 64;
    let d = std::f64::consts::TAU / cells as f64;
    for k in 0..stretches.len() - 1 {
        for i in 0..cells {
            let eta = Interval::new(
                -std::f64::consts::PI + i as f64 * d,
                -std::f64::consts::PI + (i + 1) as f64 * d,
            )
            .inflate(1e-12);
            for wbox in [Interval::new(-w, 0.0), Interval::new(0.0, w)] {
                if !refutation.refute((stretches[k], stretches[k + 1]), eta, wbox, 0, budget) {
                    return false;
                }
            }
        }
    }
    true
}

/// What every box of one eta' range proof shares: the problem, the elbow branch and the speeds.
struct Refutation<'a> {
    problem: &'a Problem<'a>,
    elbow: Elbow,
    speed: &'a SpeedRange,
}

impl Refutation<'_> {
    /// Whether no motion has a state in the box (stretch `s`) x `eta` x `w` (w = 1 / eta'): its
    /// enclosure admits nothing, or each half of it (eta, w and s split in turn by `depth`) is
    /// refuted; false at depth 24 or when `budget` runs out.
    fn refute(&self, s: (f64, f64), eta: Interval, w: Interval, depth: usize, budget: &mut Spend) -> bool {
        if !budget.take() {
            return false;
        }
        let problem = self.problem;
        let pb = path_box(problem.path, s.0, s.1);
        let Some(enc) = model::enclose(&problem.arm, self.elbow.sign(), &pb, eta, w, Interval::point(1.0))
        else {
            return true;
        };
        if admissible(&enc, &problem.limits, self.speed, w).is_none() {
            return true;
        }
        if depth >= 24 {
            return false;
        }
        // Split eta, w and s in turn.
        match depth % 3 {
            0 => {
                let m = eta.mid();
                self.refute(s, Interval::new(eta.lo, m), w, depth + 1, budget)
                    && self.refute(s, Interval::new(m, eta.hi), w, depth + 1, budget)
            }
            1 => {
                let m = w.mid();
                self.refute(s, eta, Interval::new(w.lo, m), depth + 1, budget)
                    && self.refute(s, eta, Interval::new(m, w.hi), depth + 1, budget)
            }
            _ => {
                let m = 0.5 * (s.0 + s.1);
                self.refute((s.0, m), eta, w, depth + 1, budget)
                    && self.refute((m, s.1), eta, w, depth + 1, budget)
            }
        }
    }
}

/// Candidate eta' ranges (rad/m), ascending (`rate_range` bisects over them).
pub(super) const RATE_RANGES: [f64; 10] = [
    200.0, 300.0, 400.0, 600.0, 800.0, 1600.0, 3200.0, 6400.0, 12800.0, 25600.0,
];
/// Evaluations a range proof may spend before it gives up.
const RATE_BUDGET: u64 = 300_000;

/// What a range proof may still spend: evaluations, and time until the bound's deadline.
#[derive(Debug)]
pub struct Spend {
    left: u64,
    deadline: Instant,
    out_of_time: bool,
}

impl Spend {
    /// `evaluations` at most, until `deadline`.
    pub fn new(evaluations: u64, deadline: Instant) -> Self {
        Spend {
            left: evaluations,
            deadline,
            out_of_time: false,
        }
    }

    /// Takes one evaluation; false when none is left or the deadline has passed (looked at every
    /// 256 evaluations: a clock read costs a fair part of one).
    fn take(&mut self) -> bool {
        if self.left == 0 || self.out_of_time {
            return false;
        }
        if self.left.is_multiple_of(256) && Instant::now() > self.deadline {
            self.out_of_time = true;
            return false;
        }
        self.left -= 1;
        true
    }
}

/// The outcome of [`rate_range`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RateRange {
    /// |eta'| at or above this (rad/m) is proven out of reach.
    Proven(f64),
    /// Not even the largest candidate was proven.
    Unproven,
    /// The deadline passed before a range was proven.
    OutOfTime,
}

/// The smallest candidate eta' range proven for every elbow branch at speeds >= `speed`, found
/// by bisection over the candidates: a range proven at y holds at every larger one, and a proof
/// costs far less than a failure, which spends its whole budget, so a bisection's few tries
/// beat walking down from the largest (on the default, proven at 400 rad/m and not at 300, it
/// tries three of the ten).
pub fn rate_range(problem: &Problem, elbows: &[Elbow], speed: f64, deadline: Instant) -> RateRange {
    let range = SpeedRange::from(speed);
    // Candidates below `failed` are taken as unproven, those from `proven` up as proven.
    let (mut failed, mut proven) = (0, RATE_RANGES.len());
    let smallest_proven =
        |proven: usize, none: RateRange| RATE_RANGES.get(proven).map_or(none, |&y| RateRange::Proven(y));
    while failed < proven {
        let i = failed + (proven - failed) / 2;
        match range_holds(problem, elbows, RATE_RANGES[i], &range, deadline) {
            // A smaller range already proven still holds; none proven yet means no bound at all.
            None => return smallest_proven(proven, RateRange::OutOfTime),
            Some(true) => proven = i,
            Some(false) => failed = i + 1,
        }
    }
    smallest_proven(proven, RateRange::Unproven)
}

/// Whether |eta'| >= `y` is proven out of reach on every elbow branch at the speeds of `range`,
/// each with a budget of [`RATE_BUDGET`] evaluations; `None` when the deadline passed first.
pub fn range_holds(
    problem: &Problem,
    elbows: &[Elbow],
    y: f64,
    range: &SpeedRange,
    deadline: Instant,
) -> Option<bool> {
    // The branches in parallel (each its own budget, so the outcome does not depend on the
    // thread count); the range holds when it holds on all.
    let outcomes: Vec<(bool, bool)> = elbows
        .par_iter()
        .map(|&e| {
            let mut budget = Spend::new(RATE_BUDGET, deadline);
            let ok = prove_rate_range(problem, e, y, range, &mut budget);
            (ok, budget.out_of_time)
        })
        .collect();
    if outcomes.iter().any(|o| o.1) {
        return None;
    }
    Some(outcomes.iter().all(|o| o.0))
}
