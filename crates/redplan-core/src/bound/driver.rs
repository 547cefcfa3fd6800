//! The search for the bound: the eta' range, then per refinement level a proven-infeasible speed,
//! a descent from it and a bisection of the bracket it leaves (docs/bound.md, "Bisection, levels
//! and the anytime curve" and "Aimed at a plan").

use std::time::Instant;

use rayon::prelude::*;

use super::cascade::{Cascade, Memory};
use super::guess::speed_guess;
use super::model::ArmModel;
use super::problem::{Limits, Problem, SpeedRange};
use super::rates::{RATE_RANGES, RateRange, range_holds, rate_range};
use super::reach;
use super::report::{BoundPoint, BoundReport, relaxations};
use super::settings::BoundSettings;
use crate::error::{Error, Result, compact};
use crate::motion::plan_bound::Resolution;
use crate::planar::kinematics::Elbow;
use crate::planar::path::Path;
use crate::planner::Progress;
use crate::scenario::Scenario;

/// First relative step of the descent from a proven speed at each level (doubled after each
/// proof, at most 1/2); also the gap aimed at above a known motion.
pub(super) const DESCENT_STEP: f64 = 0.02;

/// Above a known motion the first test is this much faster (relative): high enough to be proven
/// at the first level on the default, where the aim usually is not.
pub(super) const FIRST_ABOVE_FEASIBLE: f64 = 0.1;

/// Most cells along a side, or stages, of a refinement level.
const MAX_REFINED: usize = 1 << 20;

/// Speeds above this (m/s) are not tried.
pub(super) const MAX_SPEED: f64 = 1e3;

/// The proven upper bound on the constant hand speed of any motion of the scenario (within the
/// scenario's elbow branches), refined until `settings.time_budget_s` or `settings.levels`.
pub fn upper_bound(
    scenario: &Scenario,
    settings: &BoundSettings,
    progress: &dyn Progress,
) -> Result<BoundReport> {
    upper_bound_with(scenario, settings, None, progress)
}

/// [`upper_bound`] when a motion at `feasible` (m/s) is known, a certified plan's speed: no speed
/// at or below it is tested (none could be proven); when an early bound lies near it, the first
/// test is the speed 2 % above it on every elbow branch, then (when that survives) the early
/// bound, cut to the aim's sets; the first level that cannot prove the aim leaves it to the
/// next, once (docs/bound.md, "Aimed at a plan"). Every bound reported is still proven: a wrong
/// `feasible` can only make it looser.
pub fn upper_bound_above(
    scenario: &Scenario,
    settings: &BoundSettings,
    feasible: f64,
    progress: &dyn Progress,
) -> Result<BoundReport> {
    upper_bound_with(scenario, settings, Some(feasible), progress)
}

/// [`upper_bound`] or [`upper_bound_above`].
pub(super) fn upper_bound_with(
    scenario: &Scenario,
    settings: &BoundSettings,
    feasible: Option<f64>,
    progress: &dyn Progress,
) -> Result<BoundReport> {
    let start = Instant::now();
    let (arm, limits) = checked_model(scenario, settings, feasible)?;
    bound_with_model(scenario, arm, limits, settings, feasible, progress, start)
}

/// Checks the inputs and gives the interval model of the scenario's arm and its limits: an error
/// when the settings, the scenario or the known speed are invalid, or the arm is not a planar
/// 3-link one.
fn checked_model(
    scenario: &Scenario,
    settings: &BoundSettings,
    feasible: Option<f64>,
) -> Result<(ArmModel, Limits)> {
    settings.validate()?;
    scenario.validate()?;
    if let Some(c) = feasible
        && !(c.is_finite() && c > 0.0 && c < MAX_SPEED)
    {
        return Err(Error::invalid(
            "feasible",
            c,
            format!("a known feasible speed must be a finite speed above 0 and below {MAX_SPEED} m/s"),
        ));
    }
    let Some(planar) = scenario.arm.planar() else {
        return Err(Error::Unsupported {
            what: "a bound for a spatial (URDF) arm: the proven bound covers planar 3-link arms only"
                .to_string(),
        });
    };
    let arm = ArmModel::new(planar).ok_or_else(|| Error::Unsupported {
        what: format!(
            "a bound for an arm with {} links: the bound handles the 3-link redundant arm",
            planar.dof()
        ),
    })?;
    Ok((arm, Limits::of(planar)))
}

/// The bound on a checked scenario with `arm` and `limits` as its model (the tests hand in a
/// wrong one to show that a wrong proof is caught), timed from `start`.
pub(super) fn bound_with_model(
    scenario: &Scenario,
    arm: ArmModel,
    limits: Limits,
    settings: &BoundSettings,
    feasible: Option<f64>,
    progress: &dyn Progress,
    start: Instant,
) -> Result<BoundReport> {
    let path = scenario.build_path()?;
    let elbows: Vec<Elbow> = scenario.planner.elbow.branches().to_vec();
    let deadline = start + settings.time_budget()?;
    let run = |problem: &Problem, relaxed, ymax| {
        bound_on_path(
            scenario,
            problem,
            relaxed,
            &elbows,
            ymax,
            settings,
            feasible,
            progress,
            (start, deadline),
        )
    };
    progress.phase("bound: eta' range", 0);
    let problem = Problem::new(arm, limits, &path);
    // Where the elbow can straighten or fold on the path, a box of the proof holds that point
    // and is never refuted, so the proof over the whole path is not tried.
    let range = if singular_within_reach(&arm, &path) {
        RateRange::Unproven
    } else {
        rate_range(&problem, &elbows, floor(&problem, &elbows), deadline)
    };
    let ymax = match range {
        RateRange::Proven(y) => Some(y),
        RateRange::OutOfTime => None,
        RateRange::Unproven => {
            // Prove the bound on a stretch kept clear of the elbow singularities, which every
            // motion of the path also travels (docs/bound.md, "Near the reach"). From the widest
            // margin (the shortest stretch, the likeliest proven), the range proven there, then
            // each longer stretch while that range holds on it too.
            let mut stretches: Vec<(f64, f64)> = CLEAR_Q2
                .iter()
                .rev()
                .filter_map(|&m| clear_stretch(&arm, &path, m))
                .collect();
            stretches.dedup();
            let none_clear = stretches.is_empty();
            // The whole path has been tried (or must fail).
            stretches.retain(|&(a, b)| a > 0.0 || b < path.length());
            let mut best: Option<(f64, (f64, f64))> = None;
            for &(a, b) in &stretches {
                let part = path.stretch(a, b);
                let problem = Problem::new(arm, limits, &part);
                let floor = floor(&problem, &elbows);
                match best {
                    None => match rate_range(&problem, &elbows, floor, deadline) {
                        RateRange::Proven(y) => best = Some((y, (a, b))),
                        RateRange::Unproven => {}
                        RateRange::OutOfTime => break,
                    },
                    Some((y, _)) => {
                        match range_holds(&problem, &elbows, y, &SpeedRange::from(floor), deadline) {
                            Some(true) => best = Some((y, (a, b))),
                            _ => break,
                        }
                    }
                }
            }
            let Some((y, (a, b))) = best else {
                if Instant::now() > deadline {
                    return Ok(run(&problem, relaxations(scenario), None));
                }
                return Err(Error::Unsupported {
                    what: format!(
                        "a bound on this scenario: no eta' range up to {} rad/m is proven out of reach ({})",
                        RATE_RANGES[RATE_RANGES.len() - 1],
                        if none_clear {
                            format!(
                                "no stretch of the path keeps every hand orientation from straightening or folding the elbow by {} rad or more: near q2 = 0 or pi the enclosures of the joint rates are unbounded",
                                CLEAR_Q2[0]
                            )
                        } else {
                            "the path may come too near an elbow singularity".to_string()
                        }
                    ),
                });
            };
            let mut relaxed = relaxations(scenario);
            relaxed.push(format!(
                "the path outside s in [{}, {}] m, where the elbow can come near straight or folded (the bound covers that stretch alone)",
                compact(a),
                compact(b)
            ));
            let part = path.stretch(a, b);
            return Ok(run(&Problem::new(arm, limits, &part), relaxed, Some(y)));
        }
    };
    Ok(run(&problem, relaxations(scenario), ymax))
}

/// The lowest speed the eta' range is proven for: half a quick feasible-speed guess. The
/// bisection never looks lower unless a proof reaches down there, and then the range is proven
/// again.
fn floor(problem: &Problem, elbows: &[Elbow]) -> f64 {
    let guess = speed_guess(problem, elbows);
    if guess > 0.0 { 0.5 * guess } else { 0.05 }
}

/// Least distances (rad) of q2 from 0 and from pi, at every hand orientation, of the stretches
/// [`clear_stretch`] gives (near the singular configurations the proof of the eta' range fails),
/// ascending: each leaves a stretch no longer than the one before.
const CLEAR_Q2: [f64; 5] = [0.3, 0.45, 0.6, 0.75, 0.9];
/// Points of the path [`clear_stretch`] looks at.
const CLEAR_SAMPLES: usize = 1024;

/// Whether at some sampled point of the path a hand orientation straightens or folds the elbow
/// (q2 = 0 or pi), strictly: the wrist's distance from the base takes every value from
/// ||f| - l3| to |f| + l3 as the orientation turns.
fn singular_within_reach(arm: &ArmModel, path: &Path) -> bool {
    let [l1, l2, l3] = arm.l;
    (0..=CLEAR_SAMPLES).any(|i| {
        let d = path
            .at(path.length() * i as f64 / CLEAR_SAMPLES as f64)
            .position
            .norm();
        d + l3 > l1 + l2 || (d - l3).abs() < (l1 - l2).abs()
    })
}

/// The longest stretch [a, b] of the path (a < b) on whose sampled points no hand orientation
/// brings q2 within `margin` of 0 or pi: the wrist, l3 from the hand, is between
/// ||f| - l3| and |f| + l3 from the base, and q2 follows from that distance. `None` when no two
/// neighbouring samples are clear. A choice of where to prove, not part of the proof: the bound on
/// any stretch holds for the whole path.
fn clear_stretch(arm: &ArmModel, path: &Path, margin: f64) -> Option<(f64, f64)> {
    let [l1, l2, l3] = arm.l;
    let reach = |q2: f64| (l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * q2.cos()).sqrt();
    let (far, near) = (reach(margin), reach(std::f64::consts::PI - margin));
    let length = path.length();
    let at = |i: usize| length * i as f64 / CLEAR_SAMPLES as f64;
    let clear = |i: usize| {
        let d = path.at(at(i)).position.norm();
        d + l3 <= far && (d - l3).abs() >= near
    };
    let (mut best, mut run): (Option<(usize, usize)>, Option<usize>) = (None, None);
    for i in 0..=CLEAR_SAMPLES {
        if clear(i) {
            let first = *run.get_or_insert(i);
            if i > first && best.is_none_or(|(a, b)| i - first > b - a) {
                best = Some((first, i));
            }
        } else {
            run = None;
        }
    }
    best.map(|(a, b)| (at(a), at(b)))
}

/// The bound along the problem's path (the scenario's, or a stretch of it) in the proven eta'
/// range `ymax` (`None`: the budget ran out before it was proven, and nothing is), with `relaxed`
/// as the report's relaxations.
#[allow(clippy::too_many_arguments)]
fn bound_on_path(
    scenario: &Scenario,
    problem: &Problem,
    relaxed: Vec<String>,
    elbows: &[Elbow],
    ymax: Option<f64>,
    settings: &BoundSettings,
    feasible: Option<f64>,
    progress: &dyn Progress,
    (start, deadline): (Instant, Instant),
) -> BoundReport {
    let reversed = problem.path.reversed();
    let backward = Problem::new(problem.arm, problem.limits, &reversed);
    let problem = Problem::new(problem.arm, problem.limits, problem.path);
    let elbows = elbows.to_vec();
    let guess = speed_guess(&problem, &elbows);
    let floor = floor(&problem, &elbows);
    let mut report = BoundReport {
        upper_bound: None,
        unresolved_below: None,
        eta_rate_range: None,
        eta_rate_range_speed: floor,
        resolution: None,
        levels_completed: 0,
        time_s: 0.0,
        history: Vec::new(),
        periodic_relaxed: scenario.planner.periodic,
        elbows: elbows.clone(),
        known_feasible: feasible,
        relaxed,
    };
    let Some(ymax) = ymax else {
        report.time_s = start.elapsed().as_secs_f64();
        return report;
    };
    report.eta_rate_range = Some(ymax);
    let search = Search {
        memory: elbows.iter().map(|_| Memory::default()).collect(),
        forward: problem,
        backward,
        elbows,
        settings,
        feasible,
        // The early bound above a known motion (FIRST_ABOVE_FEASIBLE above it, at least twice
        // the guess).
        early: feasible.map(|c| (c * (1.0 + FIRST_ABOVE_FEASIBLE)).max(2.0 * guess)),
        ymax,
        start,
        deadline,
        progress,
        grids: Vec::new(),
        resolution: None,
        hi: None,
        lo: match feasible {
            Some(c) => c,
            None if guess > 0.0 => guess,
            None => floor,
        },
        lo_tested: false,
        // With a known motion: the speed of a gap of DESCENT_STEP, tested next when the first
        // proof lies near the motion.
        aim: feasible.map(|c| c * (1.0 + DESCENT_STEP)),
        aim_left: false,
        floor,
        report,
    };
    search.levels()
}

/// The search over the refinement levels: what it tests with, and where it stands.
struct Search<'a> {
    forward: Problem<'a>,
    /// The reversed path's problem, for the backward passes.
    backward: Problem<'a>,
    elbows: Vec<Elbow>,
    settings: &'a BoundSettings,
    /// A speed a motion is known to reach (m/s).
    feasible: Option<f64>,
    /// The first speed tested above a known motion.
    early: Option<f64>,
    /// The proven eta' range (rad/m) the grids cover.
    ymax: f64,
    start: Instant,
    deadline: Instant,
    progress: &'a dyn Progress,
    /// The cascade's grids: level r has 2^r times the first level's cells along each side and
    /// 4^r times its stages; a speed is tested at level r by passes on every level up to r, each
    /// cut to the sets the level before it left (docs/bound.md, "Forward and backward passes")
    /// and to what a lower speed's test left on each elbow branch (`memory`).
    grids: Vec<reach::Grid>,
    /// The resolution of the last grid.
    resolution: Option<Resolution>,
    /// Per elbow branch, what its tests proved.
    memory: Vec<Memory>,
    /// Bracket [lo, hi]: hi proven infeasible (when Some), lo not proven at the current level.
    hi: Option<f64>,
    lo: f64,
    /// Whether `lo` was tested at the current level.
    lo_tested: bool,
    /// The speed aimed at above a known motion, while aiming.
    aim: Option<f64>,
    /// Whether a level has left the aim to the next (once only).
    aim_left: bool,
    /// The lowest speed the eta' range is proven for.
    floor: f64,
    report: BoundReport,
}

impl Search<'_> {
    /// Every level in turn, until the levels, the finest grid or the time run out.
    fn levels(mut self) -> BoundReport {
        for level in 0..self.settings.levels {
            if self.level(level).is_none() {
                break;
            }
        }
        self.report.time_s = self.start.elapsed().as_secs_f64();
        self.report
    }

    /// One refinement level: its grid, a proven-infeasible speed (when there is none yet), the
    /// descent from it and the bisection. `None` when the search stops: out of time, beyond the
    /// finest grid, or the eta' range not proven for a lower speed.
    fn level(&mut self, level: usize) -> Option<()> {
        self.add_grid(level)?;
        self.lo_tested = false;
        self.test_aim_first(level)?;
        if self.hi.is_none() {
            self.find_infeasible()?;
        }
        let Some(h) = self.hi else {
            return Some(());
        };
        let (h, lo) = self.descend(level, h)?;
        self.lo = lo;
        // The first level that cannot prove the aim leaves it to the next: its bisection would
        // only tighten a bound above the aim, which the next level's first test replaces. When
        // the next cannot prove it either, the plan is likely further from the optimum than the
        // aim: aiming stops and that level bisects as usual.
        if self.aim == Some(self.lo) {
            if !self.aim_left && level + 1 < self.settings.levels {
                self.aim_left = true;
                self.complete(level, h);
                return Some(());
            }
            self.aim = None;
        }
        let h = self.bisect(level, h)?;
        self.complete(level, h);
        Some(())
    }

    /// Adds the grid of `level`; `None` when it would be finer than [`MAX_REFINED`] cells or
    /// stages along any side (beyond any budget).
    fn add_grid(&mut self, level: usize) -> Option<()> {
        let scaled = |n: usize, shift: usize| n.checked_mul(1 << shift.min(40)).filter(|&m| m <= MAX_REFINED);
        let (Some(eta_cells), Some(deta_cells), Some(stages)) = (
            scaled(self.settings.eta_cells, level),
            scaled(self.settings.deta_cells, level),
            scaled(self.settings.stages, 2 * level),
        ) else {
            return None;
        };
        let resolution = Resolution {
            eta_cells,
            deta_cells,
            stages,
        };
        self.grids
            .push(reach::Grid::new(&self.forward, resolution, self.ymax));
        self.resolution = Some(resolution);
        self.progress.phase(
            &format!(
                "bound: level {level} ({} x {} cells, {} stages)",
                resolution.eta_cells, resolution.deta_cells, resolution.stages
            ),
            0,
        );
        Some(())
    }

    /// Whether the aim `a` is worth testing after a proof at `h`: near the known motion.
    fn near(&self, a: f64, h: f64) -> bool {
        self.feasible
            .is_some_and(|c| a < h && h <= c * (1.0 + 2.0 * FIRST_ABOVE_FEASIBLE))
    }

    /// Above a known motion whose aim would be tested right after the early bound (the two
    /// near each other), the first level tests the aim first, on every elbow branch: when it
    /// survives, its sets cut every later test above it (`Memory`), so the early bound then
    /// carries only the cells the aim's passes left, not a free start's. Further from the early
    /// bound the plan is likely weak: its aim would survive at a cost far above the early
    /// bound's, which then dies early from a free start.
    fn test_aim_first(&mut self, level: usize) -> Option<()> {
        let first = self
            .aim
            .filter(|&a| self.hi.is_none() && level == 0 && self.early.is_some_and(|e| self.near(a, e)));
        if let Some(a) = first {
            if self.test(a, true)? {
                self.hi = Some(a);
                self.proven(a);
            } else {
                self.lo = a;
                self.lo_tested = true;
            }
        }
        Some(())
    }

    /// Finds a proven-infeasible speed when there is none yet, doubling from the guess (or from
    /// the early bound above a known motion).
    fn find_infeasible(&mut self) -> Option<()> {
        let mut v = self.early.unwrap_or(2.0 * self.lo.max(self.floor));
        while v < MAX_SPEED {
            if self.test(v, false)? {
                self.hi = Some(v);
                self.proven(v);
                break;
            }
            self.lo = v;
            self.lo_tested = true;
            v *= 2.0;
        }
        Some(())
    }

    /// Down from the top `h` in steps of DESCENT_STEP, doubled after every proof, until a speed
    /// is not proven at this level: a speed the level cannot prove costs a run over the whole
    /// path, a proof usually stops early, so this finds the level's reach with few failures. A
    /// finer level starts at the speed the last one left open. With a known motion no speed at
    /// or below it is tested, and the aim comes first when the lowest proof so far is near it
    /// (within twice FIRST_ABOVE_FEASIBLE of the motion). Gives the lowest speed proven and the
    /// bracket's new low end.
    fn descend(&mut self, level: usize, mut h: f64) -> Option<(f64, f64)> {
        let mut step = DESCENT_STEP;
        let mut v = match self.aim {
            Some(a) if self.near(a, h) && (!self.lo_tested || self.lo == a) => a,
            _ if level > 0 && !self.lo_tested => self.lo,
            _ => h * (1.0 - step),
        };
        let known = self.lo_tested.then_some(self.lo).or(self.feasible);
        loop {
            if let Some(u) = known
                && v <= u
            {
                return Some((h, u));
            }
            if v < self.floor {
                self.lower_floor(v)?;
            }
            // The aim is tested on every branch at every level (also after one survives).
            if !self.test(v, self.aim == Some(v))? {
                return Some((h, v));
            }
            h = v;
            self.proven(h);
            v = h * (1.0 - step);
            step = (2.0 * step).min(0.5);
        }
    }

    /// Proves the eta' range again for half of `v`, below the speeds it was proven for; `None`
    /// when it is not proven there within the range the grids cover.
    fn lower_floor(&mut self, v: f64) -> Option<()> {
        self.floor = 0.5 * v;
        match rate_range(&self.forward, &self.elbows, self.floor, self.deadline) {
            RateRange::Proven(y) if y <= self.ymax => {
                self.report.eta_rate_range_speed = self.floor;
                Some(())
            }
            _ => None,
        }
    }

    /// Bisection of [lo, h] to `tolerance` at the last level, to twice that at the one before,
    /// and so on (at most the descent's first step): a coarse level is not worth a fine
    /// bisection. Gives the lowest speed proven.
    fn bisect(&mut self, level: usize, mut h: f64) -> Option<f64> {
        let coarser = (self.settings.levels - 1 - level).min(30) as i32;
        let level_tolerance = (self.settings.tolerance * 2f64.powi(coarser)).min(DESCENT_STEP);
        while h - self.lo > level_tolerance * h {
            let m = 0.5 * (self.lo + h);
            if self.test(m, false)? {
                h = m;
                self.proven(h);
            } else {
                self.lo = m;
            }
        }
        Some(h)
    }

    /// Ends a level with the bracket [lo, h].
    fn complete(&mut self, level: usize, h: f64) {
        self.hi = Some(h);
        self.report.unresolved_below = Some(self.lo);
        self.report.levels_completed = level + 1;
    }

    /// Records a proof at `v` at the current level's resolution.
    fn proven(&mut self, v: f64) {
        let report = &mut self.report;
        if report.upper_bound.is_none_or(|b| v < b) {
            // A finer level may prove speeds the last completed one left open.
            if report.unresolved_below.is_some_and(|u| v <= u) {
                report.unresolved_below = None;
            }
            report.upper_bound = Some(v);
            report.resolution = self.resolution;
            report.history.push(BoundPoint {
                time_s: self.start.elapsed().as_secs_f64(),
                bound: v,
            });
        }
    }

    /// Tests every speed >= v on the grids so far: Some(true) when proven infeasible, Some(false)
    /// when not, None when out of time. Without `every` the branches go one after the other and
    /// the first survivor ends the test; with `every`, every branch is tested (its sets then cut
    /// the later tests above v on it too), the branches at once: each is its own work, so the
    /// outcome does not depend on the thread count, and one branch's stage merges and thin last
    /// stages leave a core idle that the other's work fills.
    fn test(&mut self, v: f64, every: bool) -> Option<bool> {
        let cascade = Cascade {
            forward: &self.forward,
            backward: &self.backward,
            grids: &self.grids,
            passes: self.settings.passes,
            deadline: self.deadline,
            progress: self.progress,
        };
        let run = |e: Elbow, memory: &mut Memory| {
            (!memory.dead.is_some_and(|d| d <= v)).then(|| cascade.test(e, v, memory))
        };
        let outcomes: Vec<Option<reach::Outcome>> = if every {
            self.elbows
                .par_iter()
                .zip(self.memory.par_iter_mut())
                .map(|(&e, m)| run(e, m))
                .collect()
        } else {
            let mut outcomes = Vec::new();
            for (&e, m) in self.elbows.iter().zip(self.memory.iter_mut()) {
                let outcome = run(e, m);
                let ends = !matches!(outcome, None | Some(reach::Outcome::Dies { .. }));
                outcomes.push(outcome);
                if ends {
                    break;
                }
            }
            outcomes
        };
        let mut dies = true;
        for outcome in outcomes.into_iter().flatten() {
            match outcome {
                reach::Outcome::Dies { .. } => {}
                reach::Outcome::Survives => dies = false,
                reach::Outcome::OutOfTime => return None,
            }
        }
        Some(dies)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use crate::planner::{NoProgress, PlannerKind};
    use crate::scenario::PathSpec;

    /// The default arm and circle with a joint speed limit on every joint (which makes high
    /// speeds infeasible point by point, so coarse grids already prove a bound).
    fn speed_limited(vmax: f64) -> Scenario {
        let mut s = Scenario::paper();
        for link in &mut s.arm.planar_mut().expect("a planar arm").links {
            link.velocity_max = Some(vmax);
        }
        s.name = format!("paper arm, 5 mm circle, |qd| <= {vmax} rad/s");
        s
    }

    fn coarse(levels: usize) -> BoundSettings {
        BoundSettings {
            time_budget_s: 600.0,
            eta_cells: 64,
            deta_cells: 32,
            stages: 8,
            levels,
            tolerance: 0.01,
            ..BoundSettings::default()
        }
    }

    fn certified(scenario: &Scenario) -> f64 {
        crate::plan(scenario, PlannerKind::Global, &NoProgress)
            .unwrap()
            .speed
    }

    #[test]
    fn the_bound_is_above_the_global_planners_certified_speed_with_joint_speed_limits() {
        let scenario = speed_limited(12.0);
        let speed = certified(&scenario);
        let report = upper_bound(&scenario, &coarse(1), &NoProgress).unwrap();
        let bound = report.upper_bound.expect("a bound at the coarse level");
        println!("certified {speed:.4} m/s, bound {bound:.4} m/s ({report:?})");
        assert!(bound >= speed, "bound {bound} below the certified speed {speed}");
        // The history only goes down and ends at the bound.
        assert!(report.history.windows(2).all(|w| w[1].bound <= w[0].bound));
        assert_eq!(report.history.last().map(|p| p.bound), Some(bound));
    }

    /// The same check as above with a wrong model, the joints taken as ten times slower than
    /// they are: the "bound" it gives falls below a speed the global planner certifies, so the
    /// check above catches it. Aimed at a known speed below the certified one as well: the aim
    /// only orders the tests.
    #[test]
    fn a_wrong_model_gives_a_bound_below_a_certified_motion() {
        let scenario = speed_limited(12.0);
        let speed = certified(&scenario);
        let wrong = |feasible: Option<f64>| {
            let arm = ArmModel::new(scenario.arm.planar().expect("a planar arm")).unwrap();
            let mut limits = Limits::of(scenario.arm.planar().expect("a planar arm"));
            limits.vmax = limits.vmax.map(|v| v.map(|v| 0.1 * v));
            let report = bound_with_model(
                &scenario,
                arm,
                limits,
                &coarse(1),
                feasible,
                &NoProgress,
                Instant::now(),
            )
            .unwrap();
            report.upper_bound.expect("the wrong model proves something")
        };
        let bound = wrong(None);
        println!("certified {speed:.4} m/s, wrong bound {bound:.4} m/s");
        assert!(
            bound < speed,
            "the wrong bound {bound} is not caught by the certified {speed}"
        );
        let bound = wrong(Some(0.5 * speed));
        println!("aimed at {:.4} m/s: wrong bound {bound:.4} m/s", 0.5 * speed);
        assert!(bound < speed, "the aimed wrong bound {bound} is not caught");
    }

    /// Each requirement the proof leaves out is named in the report (a report cut short by
    /// the budget too), and the default leaves out none.
    #[test]
    fn the_report_names_what_the_bound_leaves_out() {
        let tiny = BoundSettings {
            time_budget_s: 1e-6,
            ..BoundSettings::default()
        };
        let default = upper_bound(&Scenario::paper(), &tiny, &NoProgress).unwrap();
        assert!(default.relaxed.is_empty(), "{:?}", default.relaxed);
        for (name, word) in [
            ("paper-margin", "torque margin"),
            ("paper-rate-limited", "torque-rate"),
            ("planar3-held-angle", "hand angle"),
        ] {
            let scenario = Scenario::example(name).unwrap();
            let report = upper_bound(&scenario, &tiny, &NoProgress).unwrap();
            assert!(
                report.relaxed.iter().any(|r| r.contains(word)),
                "{name}: {:?}",
                report.relaxed
            );
        }
        let mut periodic = Scenario::paper();
        periodic.planner.periodic = true;
        let report = upper_bound(&periodic, &tiny, &NoProgress).unwrap();
        assert!(report.periodic_relaxed);
        assert_eq!(
            report.relaxed,
            vec!["the loop condition of a periodic motion".to_string()]
        );
    }

    /// Determinism: the same scenario gives the same proven speeds, bound and open end with 1
    /// thread and with 2, unaimed and aimed (the live cells are carried in chunks over the
    /// threads and merged by an order-free maximum; every branch of the aimed first test is run
    /// whatever the others give).
    #[test]
    fn the_bound_is_the_same_with_one_thread_and_with_two() {
        let scenario = speed_limited(12.0);
        let run = |threads: usize, feasible: Option<f64>| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| upper_bound_with(&scenario, &coarse(1), feasible, &NoProgress))
                .unwrap()
        };
        let proven = |r: &BoundReport| {
            (
                r.history.iter().map(|p| p.bound).collect::<Vec<_>>(),
                r.upper_bound,
                r.unresolved_below,
            )
        };
        let one = run(1, None);
        assert!(one.upper_bound.is_some(), "{one:?}");
        assert_eq!(proven(&one), proven(&run(2, None)));
        let known = 0.9 * one.upper_bound.unwrap();
        let aimed = run(1, Some(known));
        assert!(aimed.upper_bound.is_some(), "{aimed:?}");
        assert_eq!(proven(&aimed), proven(&run(2, Some(known))));
    }

    /// Aimed at a known speed: the first proof is FIRST_ABOVE_FEASIBLE above it (tested after the
    /// aim, which the first level cannot prove, and cut to its sets), the second the aim (a gap
    /// of DESCENT_STEP), proven by the second level where the first cannot; no speed at or below
    /// the known one is tested. The known speed here is a made-up one above the
    /// scenario's optimum (0.95 of what the first level alone proves), so the bound stays
    /// between it and the aim: still proven, only as loose as the hint.
    #[test]
    fn an_aimed_bound_tests_the_gap_first_and_nothing_below_the_known_speed() {
        let scenario = speed_limited(12.0);
        let first = upper_bound(&scenario, &coarse(1), &NoProgress).unwrap();
        let reach = first.upper_bound.expect("a bound at the coarse level");
        let unresolved = first.unresolved_below.expect("a bracket at the coarse level");
        let known = 0.95 * reach;
        let aim = known * (1.0 + DESCENT_STEP);
        assert!(
            aim < unresolved,
            "the aim {aim} is not beyond the first level's reach {unresolved}"
        );
        let report = upper_bound_above(&scenario, &coarse(2), known, &NoProgress).unwrap();
        println!("first level alone {reach:.4} (open {unresolved:.4}); aimed at {known:.4}: {report:?}");
        let speeds: Vec<f64> = report.history.iter().map(|p| p.bound).collect();
        assert_eq!(speeds[0], known * (1.0 + FIRST_ABOVE_FEASIBLE));
        assert_eq!(speeds[1], aim);
        assert_eq!(report.known_feasible, Some(known));
        let bound = report.upper_bound.unwrap();
        assert!(
            bound > known && bound <= aim,
            "bound {bound} outside ({known}, {aim}]"
        );
        assert_eq!(
            report.resolution.map(|r| r.eta_cells),
            Some(2 * coarse(1).eta_cells)
        );
        assert!(report.unresolved_below.is_some_and(|u| u >= known));
        // An invalid known speed is refused by name.
        let err = upper_bound_above(&scenario, &coarse(1), f64::NAN, &NoProgress).unwrap_err();
        assert!(err.to_string().contains("feasible"), "{err}");
    }

    #[test]
    fn refining_the_resolution_never_raises_the_bound() {
        let scenario = speed_limited(12.0);
        let one = upper_bound(&scenario, &coarse(1), &NoProgress).unwrap();
        let two = upper_bound(&scenario, &coarse(2), &NoProgress).unwrap();
        // An independent run on the finer grid (the second level of `coarse(2)`) alone.
        let fine = BoundSettings {
            eta_cells: 128,
            deta_cells: 64,
            stages: 32,
            ..coarse(1)
        };
        let finer = upper_bound(&scenario, &fine, &NoProgress).unwrap();
        let (a, b, c) = (
            one.upper_bound.unwrap(),
            two.upper_bound.unwrap(),
            finer.upper_bound.unwrap(),
        );
        println!("coarse {a:.4}, coarse then fine {b:.4}, fine alone {c:.4}");
        assert!(b <= a);
        // Bisection stops at a relative width of `tolerance`, so allow that much.
        assert!(c <= a * (1.0 + coarse(1).tolerance), "fine {c} above coarse {a}");
    }

    /// The paper's arm on a circle of `radius` around `center` (m).
    fn circle(center: [f64; 2], radius: f64) -> Scenario {
        let mut s = Scenario::paper();
        s.path = PathSpec::Circle {
            center,
            radius,
            start_angle: 0.0,
            direction: crate::planar::path::Direction::Ccw,
            turns: 1.0,
        };
        s
    }

    /// A circle whose outer part lets the elbow straighten: no eta' range is proven over the
    /// whole path, so the bound is proven on the stretch kept clear of the singularity, names
    /// that relaxation, and still lies above the speed the global planner certifies on the
    /// whole circle (unaimed, so a wrong bound could show here).
    #[test]
    fn a_circle_near_the_reach_is_bounded_on_its_clear_stretch() {
        let scenario = circle([0.292, 0.0], 0.01);
        let speed = certified(&scenario);
        // One coarse level, finished whatever the machine's load: the same bound every run.
        let settings = BoundSettings {
            time_budget_s: 600.0,
            eta_cells: 256,
            deta_cells: 128,
            stages: 32,
            levels: 1,
            ..BoundSettings::default()
        };
        let report = upper_bound(&scenario, &settings, &NoProgress).unwrap();
        println!("certified {speed:.4} m/s, {report:?}");
        assert_eq!(report.levels_completed, 1);
        let bound = report.upper_bound.expect("a bound on the clear stretch");
        assert!(bound >= speed, "bound {bound} below the certified speed {speed}");
        assert!(
            report
                .relaxed
                .iter()
                .any(|r| r.starts_with("the path outside s in [")),
            "{:?}",
            report.relaxed
        );
    }

    /// Where every point of the path lets the elbow straighten, the bound refuses and says why.
    #[test]
    fn circles_at_the_reach_are_refused_naming_the_singularity() {
        for center in [[0.35, 0.0], [0.3, 0.1]] {
            let settings = BoundSettings::default();
            match upper_bound(&circle(center, 0.005), &settings, &NoProgress) {
                Err(Error::Unsupported { what }) => {
                    assert!(what.contains("straightening or folding the elbow"), "{what}")
                }
                other => panic!("{center:?}: {other:?}"),
            }
        }
    }

    #[test]
    fn the_default_bound_is_above_every_certified_speed() {
        // The finer refinement of the global planner certifies 1.1368 m/s on the default.
        let settings = BoundSettings {
            time_budget_s: 5.0,
            ..BoundSettings::default()
        };
        let report = upper_bound(&Scenario::paper(), &settings, &NoProgress).unwrap();
        println!("{report:?}");
        if let Some(b) = report.upper_bound {
            assert!(b >= 1.1368, "bound {b} below a certified speed");
        }
        assert!(
            report
                .eta_rate_range
                .is_some_and(|y| y > 0.0 && y <= RATE_RANGES[RATE_RANGES.len() - 1])
        );
    }

    #[test]
    #[ignore = "slow (minutes in release): the global planner and the bound on six scenarios"]
    fn the_bound_is_above_the_certified_speed_off_default() {
        let mut cases = Vec::new();
        for (center, radius) in [([0.22, 0.05], 0.004), ([0.28, -0.03], 0.008), ([0.2, 0.1], 0.01)] {
            let mut s = Scenario::paper();
            s.path = PathSpec::Circle {
                center,
                radius,
                start_angle: 0.3,
                direction: crate::planar::path::Direction::Ccw,
                turns: 1.0,
            };
            cases.push(s);
        }
        let mut line = Scenario::paper();
        line.path = PathSpec::Line {
            start: [0.22, -0.01],
            end: [0.27, 0.02],
        };
        cases.push(line);
        let mut arc = Scenario::paper();
        arc.path = PathSpec::Arc {
            center: [0.25, 0.0],
            radius: 0.01,
            start_angle: -0.5,
            sweep: 2.0,
        };
        cases.push(arc);
        let mut vertical = Scenario::paper();
        vertical.arm.planar_mut().expect("a planar arm").gravity = 9.81;
        for link in &mut vertical.arm.planar_mut().expect("a planar arm").links {
            link.torque_min *= 2.0;
            link.torque_max *= 2.0;
        }
        cases.push(vertical);
        cases.push(speed_limited(8.0));
        let settings = BoundSettings {
            time_budget_s: 30.0,
            ..BoundSettings::default()
        };
        let mut proven = 0;
        for scenario in cases {
            let speed = certified(&scenario);
            // Refusing (no eta' range proven) is allowed; a wrong bound is not.
            let report = match upper_bound(&scenario, &settings, &NoProgress) {
                Ok(r) => r,
                Err(e @ Error::Unsupported { .. }) => {
                    println!("{:?}: certified {speed:.4}, refused: {e}", scenario.path);
                    continue;
                }
                Err(e) => panic!("{e}"),
            };
            println!(
                "{:?} (gravity {}): certified {speed:.4}, bound {:?}",
                scenario.path,
                scenario.arm.planar().expect("a planar arm").gravity,
                report.upper_bound
            );
            if let Some(b) = report.upper_bound {
                assert!(
                    b >= speed,
                    "bound {b} below the certified {speed} on {:?}",
                    scenario.path
                );
                proven += 1;
            }
        }
        // The speed-limited case at least gives a bound.
        assert!(proven >= 1);
    }
}
