//! A proven upper bound on the constant hand speed of any motion (docs/bound.md).
//!
//! A motion here is what every planner produces: one elbow branch and a C^1 redundancy profile
//! eta(s) (hand orientation against arc length) with piecewise-continuous eta''. At hand speed v
//! the torques are `v^2 (a(s, eta, eta') + c(s, eta) eta'') + g(s, eta)`; a speed is proven
//! infeasible when an over-approximation of the (eta, eta') reachable along the path under the
//! torque limits becomes empty before the end of the path. The over-approximation uses interval
//! enclosures of the torque model ([`model`]) over grid cells and path stages ([`reach`]), so a
//! "no" is a proof, not a sample. The smallest proven-infeasible speed is the bound; it holds for
//! every speed above it as well, since each proof covers all speeds v >= V at once (the torque
//! limits enter as (T - g) / v^2 with 1 / v^2 in [0, 1 / V^2]).

pub use crate::motion::plan_bound::{BoundStatus, PlanBound, Resolution};

pub mod affine;
pub mod column;
pub mod dual;
pub mod interval;
pub mod model;
pub mod polygon;
pub mod reach;

use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::planar::kinematics::Elbow;
use crate::planar::path::Path;
use crate::planner::Progress;
use crate::scenario::Scenario;
use dual::{Dual, Dual2, PAIRS, Scalar, VARS};
use interval::Interval;
use model::{ArmModel, Enclosure, PathBox};

/// Settings of the bound (docs/bound.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BoundSettings {
    /// Wall-clock budget (s); the bound reached when it runs out is reported.
    pub time_budget_s: f64,
    /// Orientation cells over [-pi, pi) at the first level.
    pub eta_cells: usize,
    /// Cells of eta' over the proven range at the first level.
    pub deta_cells: usize,
    /// Path stages at the first level.
    pub stages: usize,
    /// Refinement levels at most; each doubles the cells in eta and eta' and quadruples the
    /// stages (docs/bound.md says why both).
    pub levels: usize,
    /// The bisection on the speed stops at this relative width at the last level (each coarser
    /// level at twice the next's, at most the descent's 2 % step).
    pub tolerance: f64,
    /// Forward and backward passes per level (1: the forward pass alone).
    pub passes: usize,
}

impl Default for BoundSettings {
    fn default() -> Self {
        BoundSettings {
            time_budget_s: 10.0,
            eta_cells: 512,
            deta_cells: 256,
            stages: 64,
            levels: 4,
            tolerance: 2e-3,
            passes: 3,
        }
    }
}

impl BoundSettings {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        if !(self.time_budget_s.is_finite() && self.time_budget_s > 0.0) {
            return Err(Error::invalid(
                "bound.time_budget_s",
                self.time_budget_s,
                "must be a finite number of seconds above 0",
            ));
        }
        for (name, value, min) in [
            ("bound.eta_cells", self.eta_cells, 4),
            ("bound.deta_cells", self.deta_cells, 2),
            ("bound.stages", self.stages, 1),
            ("bound.levels", self.levels, 1),
            ("bound.passes", self.passes, 1),
        ] {
            if value < min || value > 1 << 16 {
                return Err(Error::invalid(
                    name,
                    value,
                    format!("must be between {min} and 65536"),
                ));
            }
        }
        if !(self.tolerance.is_finite() && self.tolerance > 1e-6 && self.tolerance < 0.5) {
            return Err(Error::invalid(
                "bound.tolerance",
                self.tolerance,
                "must be a relative width between 1e-6 and 0.5",
            ));
        }
        Ok(())
    }
}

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
    /// at it ([`upper_bound_above`]): no speed at or below it was tested.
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

impl PlanBound {
    /// The block of a plan certified at `speed` (m/s) on `scenario`, computed with `settings`
    /// (its `time_budget_s` is the bound's budget; 0 skips the computation).
    pub fn compute(
        scenario: &Scenario,
        speed: f64,
        settings: &BoundSettings,
        progress: &dyn Progress,
    ) -> Self {
        if settings.time_budget_s == 0.0 {
            return PlanBound {
                why: "not computed (bound time budget 0)".to_string(),
                ..PlanBound::default()
            };
        }
        let mut block = PlanBound {
            time_budget_s: settings.time_budget_s,
            ..PlanBound::default()
        };
        // Aimed at the plan: the gap it is asked for is tested first (any bound is still proven).
        let report = if speed.is_finite() && speed > 0.0 && speed < MAX_SPEED {
            upper_bound_above(scenario, settings, speed, progress)
        } else {
            upper_bound(scenario, settings, progress)
        };
        match report {
            Ok(report) => {
                block.time_s = report.time_s;
                block.resolution = report.resolution;
                match report.upper_bound {
                    Some(b) => {
                        block.status = BoundStatus::Proven;
                        block.upper_bound = Some(b);
                        block.gap = Some(1.0 - speed / b);
                    }
                    None => {
                        block.status = BoundStatus::NotProven;
                        block.why = format!(
                            "no speed proven infeasible within {} s ({} refinement level(s) completed; docs/bound.md says why the over-approximation can survive)",
                            settings.time_budget_s, report.levels_completed
                        );
                    }
                }
            }
            Err(e) => {
                block.status = BoundStatus::Unsupported;
                block.why = e.to_string();
            }
        }
        block
    }
}

/// Torque and joint-speed limits.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// Lowest torques (N m).
    pub lo: [f64; 3],
    /// Highest torques (N m).
    pub hi: [f64; 3],
    /// Joint speed limits (rad/s).
    pub vmax: [Option<f64>; 3],
}

impl Limits {
    /// The limits of a 3-link arm's links.
    pub fn of(arm: &crate::planar::arm::Arm) -> Self {
        let l = &arm.links;
        Limits {
            lo: [l[0].torque_min, l[1].torque_min, l[2].torque_min],
            hi: [l[0].torque_max, l[1].torque_max, l[2].torque_max],
            vmax: [l[0].velocity_max, l[1].velocity_max, l[2].velocity_max],
        }
    }
}

/// Everything a proof needs about the scenario.
#[derive(Debug, Clone)]
pub struct Problem<'a> {
    /// The arm.
    pub arm: ArmModel,
    /// Its limits.
    pub limits: Limits,
    /// The path.
    pub path: &'a Path,
    /// The column forms of the grids used so far ([`column`]), shared by the passes and speeds.
    pub columns: column::Cache,
}

/// The speeds one proof covers: every v >= `speed`.
#[derive(Debug, Clone, Copy)]
pub struct SpeedRange {
    /// 1 / v^2 over the range: [0, 1 / V^2] rounded outwards.
    pub kappa: Interval,
    /// 1 / V rounded up (for joint speed limits).
    pub inv_speed: f64,
}

impl SpeedRange {
    /// Every speed from `speed` (m/s) up.
    pub fn from(speed: f64) -> Self {
        let inv = interval::next_up(1.0 / speed);
        SpeedRange {
            kappa: Interval::new(0.0, interval::next_up(inv * inv)),
            inv_speed: inv,
        }
    }
}

/// Enclosure of f, f', f'' over [s0, s1], a stretch inside one piece of the path (a line or an
/// arc): |f'| = 1, |f''| = kappa and |f'''| = kappa^2 there, so each lies within its value at the
/// midpoint plus the half-length times that rate. A margin of 1e-12 (relative to 1 + |value|)
/// covers the rounding of the path's own evaluation.
pub fn path_box(path: &Path, s0: f64, s1: f64) -> PathBox {
    path_stretch(path, s0, s1).0
}

/// The same stretch with the derivatives along the path: d/ds of f, f', f'' are f', f'' and
/// f''' = -kappa^2 f' (on a line and on an arc alike), enclosed over the stretch.
pub fn path_jet(path: &Path, s0: f64, s1: f64) -> PathBox<Dual> {
    let (pb, jerk) = path_stretch(path, s0, s1);
    let along = |v: Interval, d: Interval| {
        let mut ds = [Interval::point(0.0); VARS];
        ds[0] = d;
        Dual::new(v, ds)
    };
    PathBox {
        position: std::array::from_fn(|k| along(pb.position[k], pb.tangent[k])),
        tangent: std::array::from_fn(|k| along(pb.tangent[k], pb.curvature[k])),
        curvature: std::array::from_fn(|k| along(pb.curvature[k], jerk[k])),
    }
}

/// The same stretch with first and second derivatives along the path: f''' = -kappa^2 f' and
/// f'''' = -kappa^2 f'' (lines and arcs), enclosed over the stretch.
pub fn path_jet2(path: &Path, s0: f64, s1: f64) -> PathBox<Dual2> {
    let (pb, jerk) = path_stretch(path, s0, s1);
    let k2 = {
        let p = path.at(0.5 * (s0 + s1));
        let k = p.curvature.norm();
        Interval::point(k * k).inflate(1e-12 * k * k)
    };
    let along = |v: Interval, d: Interval, dd: Interval| {
        let mut ds = [Interval::point(0.0); VARS];
        ds[0] = d;
        let mut h = [Interval::point(0.0); PAIRS];
        h[dual::pair(0, 0)] = dd;
        Dual2::new(v, ds, h)
    };
    PathBox {
        position: std::array::from_fn(|k| along(pb.position[k], pb.tangent[k], pb.curvature[k])),
        tangent: std::array::from_fn(|k| along(pb.tangent[k], pb.curvature[k], jerk[k])),
        curvature: std::array::from_fn(|k| along(pb.curvature[k], jerk[k], -(k2 * pb.curvature[k]))),
    }
}

/// The path box of a stretch and an enclosure of f''' over it.
fn path_stretch(path: &Path, s0: f64, s1: f64) -> (PathBox, [Interval; 2]) {
    let mid = 0.5 * (s0 + s1);
    let half = 0.5 * (s1 - s0).abs();
    let p = path.at(mid);
    let kappa = p.curvature.norm();
    let around = |x: f64, r: f64| Interval::around(x, r + 1e-12 * (1.0 + x.abs()));
    let k2 = kappa * kappa;
    let pb = PathBox {
        position: [around(p.position.x, half), around(p.position.y, half)],
        tangent: [
            around(p.tangent.x, kappa * half),
            around(p.tangent.y, kappa * half),
        ],
        curvature: [around(p.curvature.x, k2 * half), around(p.curvature.y, k2 * half)],
    };
    // f''' = -kappa^2 f' moves at |f''''| = kappa^3; kappa^2 is rounded, covered by 1e-12 of it.
    let jerk = [
        around(-k2 * p.tangent.x, k2 * kappa * half + 1e-12 * k2),
        around(-k2 * p.tangent.y, k2 * kappa * half + 1e-12 * k2),
    ];
    (pb, jerk)
}

/// Stage boundaries: `stages` equal ones plus the path's joints (a stage never straddles a
/// joint, so [`path_box`] applies).
pub fn knots(path: &Path, stages: usize) -> Vec<f64> {
    let l = path.length();
    let mut k: Vec<f64> = (0..=stages).map(|i| l * i as f64 / stages as f64).collect();
    for &j in path.joints() {
        k.retain(|&x| (x - j).abs() > 1e-9 * l);
        k.push(j);
    }
    k.sort_by(f64::total_cmp);
    k
}

/// The eta'' (or, scaled, eta'' / eta'^2) that some point of an enclosed box could use while
/// every torque stays within its limit at some speed of `speed`; `None` when none can. `sigma` is
/// the hand-speed scale of the evaluation (1, or 1 / eta' for the eta' range proof).
pub fn admissible(enc: &Enclosure, limits: &Limits, speed: &SpeedRange, sigma: Interval) -> Option<Interval> {
    let sig_abs = sigma.lo.abs().max(sigma.hi.abs());
    for i in 0..3 {
        if let Some(vmax) = limits.vmax[i] {
            let b = interval::next_up(vmax * speed.inv_speed * sig_abs);
            enc.qd[i].intersect(Interval::new(-b, b))?;
        }
    }
    let s2 = sigma.sqr();
    let mut u = Interval::ENTIRE;
    for i in 0..3 {
        let target = (Interval::new(limits.lo[i], limits.hi[i]) - enc.g[i]) * speed.kappa * s2;
        let d = target - enc.a[i];
        let c = enc.c[i];
        let ui = if c.lo > 0.0 || c.hi < 0.0 {
            d / c
        } else if d.contains(0.0) || !d.is_bounded() {
            Interval::ENTIRE
        } else {
            // c u must reach d with c of either sign (or 0): two rays at most, whose hull is the
            // whole line.
            Interval::ENTIRE
        };
        u = u.intersect(ui)?;
    }
    // Joints whose coefficient straddles 0 give no interval of their own, but with eta'' now
    // bounded by the others each must still reach its target.
    if u.is_bounded() {
        for i in 0..3 {
            let target = (Interval::new(limits.lo[i], limits.hi[i]) - enc.g[i]) * speed.kappa * s2;
            (enc.a[i] + enc.c[i] * u).intersect(target)?;
        }
    }
    Some(u)
}

/// A stretch of path as [`admissible_centred`] needs it: the path with its derivatives over the
/// stretch and the path at its midpoint (each tube asks several times of one stretch).
#[derive(Debug, Clone)]
pub struct Stretch {
    /// [s0, s1].
    pub s: (f64, f64),
    /// [`path_jet`] over it.
    pub jet: PathBox<Dual>,
    /// [`path_box`] at its midpoint.
    pub centre: PathBox,
    /// [`path_jet2`] over it.
    pub jet2: PathBox<Dual2>,
    /// [`path_jet`] at its midpoint.
    pub centre_jet: PathBox<Dual>,
}

impl Stretch {
    /// The stretch [s0, s1] of `path`.
    pub fn new(path: &Path, s0: f64, s1: f64) -> Self {
        let mid = 0.5 * (s0 + s1);
        Stretch {
            s: (s0, s1),
            jet: path_jet(path, s0, s1),
            centre: path_box(path, mid, mid),
            jet2: path_jet2(path, s0, s1),
            centre_jet: path_jet(path, mid, mid),
        }
    }
}

/// An enclosure of one joint's limit F on eta'' over a box that is affine in the point: for z in
/// the box, F(z) lies in `value` + sum_k `slope[k]` (z_k - centre_k) (the second-order Taylor
/// form, [`dual::taylor`]; the box's centre is [`Admitted::centre`]).
#[derive(Debug, Clone, Copy)]
pub struct Slope {
    /// F at the centre, widened by the Taylor remainder over the box.
    pub value: Interval,
    /// dF/ds, dF/d eta, dF/d eta' at the centre.
    pub slope: [Interval; VARS],
}

/// The eta'' admitted in a box (stretch x eta x eta'), as an interval over the whole box and as
/// affine bounds in the point, joint by joint ([`admitted_taylor`]).
#[derive(Debug, Clone, Copy)]
pub struct Admitted {
    /// The eta'' admitted somewhere in the box.
    pub u: Interval,
    /// The box's centre (s, eta, eta').
    pub centre: [f64; VARS],
    /// The box: s, eta, eta'.
    pub range: [Interval; VARS],
    /// For each joint whose limits give one smooth upper bound on eta'' over the box: at every
    /// point z of it, every admitted eta'' <= that bound.
    pub upper: [Option<Slope>; 3],
    /// Likewise, lower bounds.
    pub lower: [Option<Slope>; 3],
}

/// The eta'' admitted somewhere in the box (stretch [s0, s1]) x `eta` x `rate` (eta'), as
/// [`admissible`] gives it from the plain enclosure, cut by centred forms ([`dual::centred`]) of
/// each joint's limits on eta'': for a joint whose c keeps its sign over the box, the eta''
/// admitted at a point lies between -a / c (kappa = 0) and ((T -+ g) K - a) / c (kappa = K, the
/// largest 1 / v^2), since each end moves linearly in kappa, and the centred form encloses each
/// of these three functions over the box with an excess that shrinks with the square of the
/// box. `None` when no eta'' is admitted anywhere in the box.
pub fn admissible_centred(
    problem: &Problem,
    elbow_sign: f64,
    speed: &SpeedRange,
    stretch: &Stretch,
    eta: Interval,
    rate: Interval,
) -> Option<Interval> {
    let arm = &problem.arm;
    let s = stretch.s;
    let over = model::enclose(
        arm,
        elbow_sign,
        &stretch.jet,
        Dual::variable(eta, 1),
        Dual::constant(1.0),
        Dual::variable(rate, 2),
    )?;
    let plain = admissible(&over.values(), &problem.limits, speed, Interval::point(1.0))?;
    if !plain.is_bounded() {
        return Some(plain);
    }
    let centre = (0.5 * (s.0 + s.1), eta.mid(), rate.mid());
    let Some(at) = model::enclose(
        arm,
        elbow_sign,
        &stretch.centre,
        Interval::point(centre.1),
        Interval::point(1.0),
        Interval::point(centre.2),
    ) else {
        return Some(plain);
    };
    let offsets = [
        Interval::new(s.0, s.1) - centre.0,
        eta - centre.1,
        rate - centre.2,
    ];
    let k = speed.kappa.hi;
    let limits = &problem.limits;
    let mut u = plain;
    for i in 0..3 {
        let c = over.c[i].v;
        if !(c.lo > 0.0 || c.hi < 0.0) {
            continue;
        }
        // ((T - g) kappa - a) / c at the centre and over the box, for kappa = 0 and for kappa = K
        // at each limit T.
        let end = |t: f64, kappa: f64| {
            let over_box = ((Dual::constant(t) - over.g[i]) * kappa - over.a[i]) / over.c[i];
            let centre = ((Interval::point(t) - at.g[i]) * kappa - at.a[i]) / at.c[i];
            dual::centred(centre, over_box, offsets)
        };
        let joint = end(0.0, 0.0)
            .hull(end(limits.lo[i], k))
            .hull(end(limits.hi[i], k));
        u = u.intersect(joint)?;
    }
    Some(u)
}

/// The eta'' admitted in the box (stretch x `eta` x `rate`) by second-order Taylor forms of each
/// joint's limits ([`dual::taylor`]: value and first derivatives at the box's centre, second
/// derivatives over the box), as an interval and as affine bounds in the point whose remainder
/// is of second order in the box ([`Admitted`]); the interval is cut by the plain enclosure.
pub fn admitted_taylor(
    problem: &Problem,
    elbow_sign: f64,
    speed: &SpeedRange,
    stretch: &Stretch,
    eta: Interval,
    rate: Interval,
) -> Option<Admitted> {
    let arm = &problem.arm;
    let s = stretch.s;
    let over = model::enclose(
        arm,
        elbow_sign,
        &stretch.jet2,
        Dual2::variable(eta, 1),
        Dual2::constant(1.0),
        Dual2::variable(rate, 2),
    )?;
    let plain = admissible(&over.values(), &problem.limits, speed, Interval::point(1.0))?;
    let centre = [0.5 * (s.0 + s.1), eta.mid(), rate.mid()];
    let range = [Interval::new(s.0, s.1), eta, rate];
    let mut admitted = Admitted {
        u: plain,
        centre,
        range,
        upper: [None; 3],
        lower: [None; 3],
    };
    if !plain.is_bounded() {
        return Some(admitted);
    }
    let Some(at) = model::enclose(
        arm,
        elbow_sign,
        &stretch.centre_jet,
        Dual::variable(Interval::point(centre[1]), 1),
        Dual::constant(1.0),
        Dual::variable(Interval::point(centre[2]), 2),
    ) else {
        return Some(admitted);
    };
    let offsets: [Interval; VARS] = std::array::from_fn(|k| range[k] - centre[k]);
    let k = speed.kappa.hi;
    let limits = &problem.limits;
    let mut u = plain;
    for i in 0..3 {
        let c = over.c[i].v;
        if !(c.lo > 0.0 || c.hi < 0.0) {
            continue;
        }
        // ((T - g) kappa - a) / c: value and slope at the centre, remainder over the box.
        let end = |t: f64, kappa: f64| {
            let at_centre = ((Dual::constant(t) - at.g[i]) * kappa - at.a[i]) / at.c[i];
            let over_box = ((Dual2::constant(t) - over.g[i]) * kappa - over.a[i]) / over.c[i];
            let (value, slope) = dual::taylor(at_centre, &over_box, offsets);
            let range = slope.iter().zip(offsets).fold(value, |f, (&d, o)| f + d * o);
            column::End {
                slope: Slope { value, slope },
                range: range.intersect(over_box.v).unwrap_or(over_box.v),
            }
        };
        // Each end once: the interval and the affine bounds below both use them.
        let ends = (end(0.0, 0.0), end(limits.lo[i], k), end(limits.hi[i], k));
        let (joint, upper, lower) = column::joint_bounds(limits, i, c, over.g[i].v, ends);
        u = u.intersect(joint)?;
        admitted.upper[i] = upper;
        admitted.lower[i] = lower;
    }
    admitted.u = u;
    Some(admitted)
}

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
                if !refute(
                    problem,
                    elbow,
                    (stretches[k], stretches[k + 1]),
                    eta,
                    wbox,
                    speed,
                    0,
                    budget,
                ) {
                    return false;
                }
            }
        }
    }
    true
}

#[allow(clippy::too_many_arguments)]
fn refute(
    problem: &Problem,
    elbow: Elbow,
    s: (f64, f64),
    eta: Interval,
    w: Interval,
    speed: &SpeedRange,
    depth: usize,
    budget: &mut Spend,
) -> bool {
    if !budget.take() {
        return false;
    }
    let pb = path_box(problem.path, s.0, s.1);
    let Some(enc) = model::enclose(&problem.arm, elbow.sign(), &pb, eta, w, Interval::point(1.0)) else {
        return true;
    };
    if admissible(&enc, &problem.limits, speed, w).is_none() {
        return true;
    }
    if depth >= 24 {
        return false;
    }
    // Split eta, w and s in turn.
    match depth % 3 {
        0 => {
            let m = eta.mid();
            refute(
                problem,
                elbow,
                s,
                Interval::new(eta.lo, m),
                w,
                speed,
                depth + 1,
                budget,
            ) && refute(
                problem,
                elbow,
                s,
                Interval::new(m, eta.hi),
                w,
                speed,
                depth + 1,
                budget,
            )
        }
        1 => {
            let m = w.mid();
            refute(
                problem,
                elbow,
                s,
                eta,
                Interval::new(w.lo, m),
                speed,
                depth + 1,
                budget,
            ) && refute(
                problem,
                elbow,
                s,
                eta,
                Interval::new(m, w.hi),
                speed,
                depth + 1,
                budget,
            )
        }
        _ => {
            let m = 0.5 * (s.0 + s.1);
            refute(problem, elbow, (s.0, m), eta, w, speed, depth + 1, budget)
                && refute(problem, elbow, (m, s.1), eta, w, speed, depth + 1, budget)
        }
    }
}

/// Candidate eta' ranges (rad/m), ascending (`rate_range` bisects over them).
const RATE_RANGES: [f64; 10] = [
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
/// costs far less than a failure, which spends its whole budget (on the default 31 000 and
/// 83 000 evaluations per branch at 1600 and 400 rad/m, 300 000 failing at 300), so few tries
/// beat walking down from the largest (3 instead of 10 on the default).
pub fn rate_range(problem: &Problem, elbows: &[Elbow], speed: f64, deadline: Instant) -> RateRange {
    let range = SpeedRange::from(speed);
    // Candidates below `failed` are taken as unproven, those from `proven` up as proven.
    let (mut failed, mut proven) = (0, RATE_RANGES.len());
    let smallest_proven =
        |proven: usize, none: RateRange| RATE_RANGES.get(proven).map_or(none, |&y| RateRange::Proven(y));
    while failed < proven {
        let i = failed + (proven - failed) / 2;
        let y = RATE_RANGES[i];
        // The branches in parallel (each its own budget, so the outcome does not depend on the
        // thread count); the range holds when it holds on all.
        let outcomes: Vec<(bool, bool)> = elbows
            .par_iter()
            .map(|&e| {
                let mut budget = Spend::new(RATE_BUDGET, deadline);
                let ok = prove_rate_range(problem, e, y, &range, &mut budget);
                (ok, budget.out_of_time)
            })
            .collect();
        if outcomes.iter().any(|o| o.1) {
            // A smaller range already proven still holds; none proven yet means no bound at all.
            return smallest_proven(proven, RateRange::OutOfTime);
        }
        if outcomes.iter().all(|o| o.0) {
            proven = i;
        } else {
            failed = i + 1;
        }
    }
    smallest_proven(proven, RateRange::Unproven)
}

/// A quick guess of a feasible speed (not a claim): the best constant orientation, sampled.
pub fn speed_guess(problem: &Problem, elbows: &[Elbow]) -> f64 {
    let l = problem.path.length();
    let limits = &problem.limits;
    let mut best: f64 = 0.0;
    for &elbow in elbows {
        for i in 0..64 {
            let eta =
                Interval::point(-std::f64::consts::PI + (i as f64 + 0.5) * std::f64::consts::TAU / 64.0);
            // The torque at unit speed, gravity and the joint rates at each sample (none where
            // the arm cannot reach), evaluated once: the bisection on v below only scales them.
            let samples: Option<Vec<[[f64; 3]; 3]>> = (0..=64)
                .map(|k| {
                    let s = l * k as f64 / 64.0;
                    let pb = path_box(problem.path, s, s);
                    let enc = model::enclose(
                        &problem.arm,
                        elbow.sign(),
                        &pb,
                        eta,
                        Interval::point(1.0),
                        Interval::point(0.0),
                    )?;
                    Some([
                        enc.a.map(|x| x.mid()),
                        enc.g.map(|x| x.mid()),
                        enc.qd.map(|x| x.mid().abs()),
                    ])
                })
                .collect();
            let Some(samples) = samples else { continue };
            // Whether every sampled torque and joint speed is within its limits at speed v.
            let ok = |v: f64| {
                samples.iter().all(|[a, g, qd]| {
                    (0..3).all(|j| {
                        let t = a[j] * v * v + g[j];
                        t >= limits.lo[j]
                            && t <= limits.hi[j]
                            && limits.vmax[j].is_none_or(|m| qd[j] * v <= m)
                    })
                })
            };
            if !ok(1e-4) {
                continue;
            }
            let (mut lo, mut hi) = (1e-4, 1e-4);
            while ok(hi) && hi < 1e3 {
                lo = hi;
                hi *= 2.0;
            }
            for _ in 0..30 {
                let m = 0.5 * (lo + hi);
                if ok(m) { lo = m } else { hi = m }
            }
            best = best.max(lo);
        }
    }
    best
}

/// The proven upper bound on the constant hand speed of any motion of the scenario (within the
/// scenario's elbow branches), refined until `settings.time_budget_s` or `settings.levels`.
pub fn upper_bound(
    scenario: &Scenario,
    settings: &BoundSettings,
    progress: &dyn Progress,
) -> Result<BoundReport> {
    upper_bound_with(scenario, settings, None, progress, false)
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
    upper_bound_with(scenario, settings, Some(feasible), progress, false)
}

/// [`upper_bound`] or [`upper_bound_above`]; `broken` shrinks the torque enclosure (a test-only
/// fault, to show that the tests catch a wrong one).
pub(crate) fn upper_bound_with(
    scenario: &Scenario,
    settings: &BoundSettings,
    feasible: Option<f64>,
    progress: &dyn Progress,
    broken: bool,
) -> Result<BoundReport> {
    let start = Instant::now();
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
    let mut arm = ArmModel::new(planar).ok_or_else(|| Error::Unsupported {
        what: format!(
            "a bound for an arm with {} links: the bound handles the 3-link redundant arm",
            planar.dof()
        ),
    })?;
    arm.broken = broken;
    let path = scenario.build_path()?;
    let reversed = path.reversed();
    let backward = Problem {
        arm,
        limits: Limits::of(planar),
        path: &reversed,
        columns: Default::default(),
    };
    let problem = Problem {
        arm,
        limits: Limits::of(planar),
        path: &path,
        columns: Default::default(),
    };
    let elbows: Vec<Elbow> = scenario.planner.elbow.branches().to_vec();
    let deadline = start + std::time::Duration::from_secs_f64(settings.time_budget_s);
    progress.phase("bound: eta' range", 0);
    let guess = speed_guess(&problem, &elbows);
    // The eta' range is proven for every speed from half the guess up; the bisection never
    // looks lower unless a proof reaches down there, and then the range is proven again.
    let mut floor = if guess > 0.0 { 0.5 * guess } else { 0.05 };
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
        relaxed: relaxations(scenario),
    };
    let ymax = match rate_range(&problem, &elbows, floor, deadline) {
        RateRange::Proven(y) => y,
        RateRange::Unproven => {
            return Err(Error::Unsupported {
                what: format!(
                    "a bound on this scenario: no eta' range up to {} rad/m is proven out of reach (the path may come too near an elbow singularity)",
                    RATE_RANGES[RATE_RANGES.len() - 1]
                ),
            });
        }
        RateRange::OutOfTime => {
            report.time_s = start.elapsed().as_secs_f64();
            return Ok(report);
        }
    };
    report.eta_rate_range = Some(ymax);
    // Bracket [lo, hi]: hi proven infeasible (when Some), lo not proven at the current level.
    let mut hi: Option<f64> = None;
    let mut lo = match feasible {
        Some(c) => c,
        None if guess > 0.0 => guess,
        None => floor,
    };
    // With a known motion: the speed of a gap of DESCENT_STEP, tested next when the first proof
    // lies near the motion.
    let mut aim = feasible.map(|c| c * (1.0 + DESCENT_STEP));
    // Whether a level has left the aim to the next (once only).
    let mut aim_left = false;
    // Whether the aim a is worth testing after a proof at h: near the known motion.
    let near =
        |a: f64, h: f64| feasible.is_some_and(|c| a < h && h <= c * (1.0 + 2.0 * FIRST_ABOVE_FEASIBLE));
    // The early bound above a known motion (FIRST_ABOVE_FEASIBLE above it, at least twice the
    // guess).
    let early = feasible.map(|c| (c * (1.0 + FIRST_ABOVE_FEASIBLE)).max(2.0 * guess));
    // The cascade's grids: level r has 2^r times the first level's cells along each side and
    // 4^r times its stages; a speed is tested at level r by passes on every level up to r, each
    // cut to the sets the level before it left (docs/bound.md, "Forward and backward passes")
    // and to what a lower speed's test left on each elbow branch (`Memory`).
    let mut grids: Vec<reach::Grid> = Vec::new();
    let mut memory: Vec<Memory> = elbows.iter().map(|_| Memory::default()).collect();
    'levels: for level in 0..settings.levels {
        // Finer than MAX_REFINED cells or stages along any side is beyond any budget: stop there.
        let scaled = |n: usize, shift: usize| n.checked_mul(1 << shift.min(40)).filter(|&m| m <= MAX_REFINED);
        let (Some(eta_cells), Some(deta_cells), Some(stages)) = (
            scaled(settings.eta_cells, level),
            scaled(settings.deta_cells, level),
            scaled(settings.stages, 2 * level),
        ) else {
            break;
        };
        let resolution = Resolution {
            eta_cells,
            deta_cells,
            stages,
        };
        grids.push(reach::Grid::new(&problem, resolution, ymax));
        progress.phase(
            &format!(
                "bound: level {level} ({} x {} cells, {} stages)",
                resolution.eta_cells, resolution.deta_cells, resolution.stages
            ),
            0,
        );
        // Some(true): every speed >= v proven infeasible; Some(false): not proven; None: out of
        // time. Without `every` the branches go one after the other and the first survivor ends
        // the test; with `every`, every branch is tested (its sets then cut the later tests above
        // v on it too), the branches at once: each is its own work, so the outcome does not
        // depend on the thread count, and one branch's stage merges and thin last stages leave a
        // core idle that the other's work fills.
        let mut test = |v: f64, every: bool| -> Option<bool> {
            let run = |e: Elbow, memory: &mut Memory| {
                (!memory.dead.is_some_and(|d| d <= v)).then(|| {
                    cascade(
                        &problem,
                        &backward,
                        &grids,
                        e,
                        v,
                        settings.passes,
                        memory,
                        deadline,
                        progress,
                    )
                })
            };
            let outcomes: Vec<Option<reach::Outcome>> = if every {
                elbows
                    .par_iter()
                    .zip(memory.par_iter_mut())
                    .map(|(&e, m)| run(e, m))
                    .collect()
            } else {
                let mut outcomes = Vec::new();
                for (&e, m) in elbows.iter().zip(memory.iter_mut()) {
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
        };
        let proven = |v: f64, report: &mut BoundReport| {
            if report.upper_bound.is_none_or(|b| v < b) {
                // A finer level may prove speeds the last completed one left open.
                if report.unresolved_below.is_some_and(|u| v <= u) {
                    report.unresolved_below = None;
                }
                report.upper_bound = Some(v);
                report.resolution = Some(resolution);
                report.history.push(BoundPoint {
                    time_s: start.elapsed().as_secs_f64(),
                    bound: v,
                });
            }
        };
        let mut lo_tested = false;
        // Above a known motion whose aim would be tested right after the early bound (the two
        // near each other), the first level tests the aim first, on every elbow branch: when it
        // survives, its sets cut every later test above it (`Memory`), so the early bound then
        // carries only the cells the aim's passes left instead of a free start's. Further from
        // the early bound the plan is likely weak: its aim would survive at a cost far above the
        // early bound's, which then dies early from a free start.
        if let Some(a) = aim.filter(|&a| hi.is_none() && level == 0 && early.is_some_and(|e| near(a, e))) {
            match test(a, true) {
                Some(true) => {
                    hi = Some(a);
                    proven(a, &mut report);
                }
                Some(false) => {
                    lo = a;
                    lo_tested = true;
                }
                None => break 'levels,
            }
        }
        // Find a proven-infeasible speed when there is none yet, doubling from the guess (or from
        // the early bound above a known motion).
        if hi.is_none() {
            let mut v = early.unwrap_or(2.0 * lo.max(floor));
            while v < MAX_SPEED {
                match test(v, false) {
                    Some(true) => {
                        hi = Some(v);
                        proven(v, &mut report);
                        break;
                    }
                    Some(false) => {
                        lo = v;
                        lo_tested = true;
                        v *= 2.0;
                    }
                    None => break 'levels,
                }
            }
        }
        let Some(mut h) = hi else { continue };
        // Down from the top in steps of DESCENT_STEP, doubled after every proof, until a speed is
        // not proven at this level: a speed the level cannot prove costs a run over the whole
        // path, a proof usually stops early, so this finds the level's reach with few failures.
        // A finer level starts at the speed the last one left open.
        // With a known motion no speed at or below it is tested, and the aim comes first when
        // the lowest proof so far is near it (within twice FIRST_ABOVE_FEASIBLE of the motion).
        let mut step = DESCENT_STEP;
        let mut v = match aim {
            Some(a) if near(a, h) && (!lo_tested || lo == a) => a,
            _ if level > 0 && !lo_tested => lo,
            _ => h * (1.0 - step),
        };
        let known = lo_tested.then_some(lo).or(feasible);
        lo = loop {
            if let Some(u) = known
                && v <= u
            {
                break u;
            }
            if v < floor {
                floor = 0.5 * v;
                match rate_range(&problem, &elbows, floor, deadline) {
                    RateRange::Proven(y) if y <= ymax => report.eta_rate_range_speed = floor,
                    _ => break 'levels,
                }
            }
            // The aim is tested on every branch at every level (also after one survives).
            match test(v, aim == Some(v)) {
                Some(true) => {
                    h = v;
                    proven(h, &mut report);
                    v = h * (1.0 - step);
                    step = (2.0 * step).min(0.5);
                }
                Some(false) => break v,
                None => break 'levels,
            }
        };
        // The first level that cannot prove the aim leaves it to the next: its bisection would
        // only tighten a bound above the aim, which the next level's first test replaces. When
        // the next cannot prove it either, the plan is likely further from the optimum than the
        // aim: aiming stops and that level bisects as usual.
        if aim == Some(lo) {
            if !aim_left && level + 1 < settings.levels {
                aim_left = true;
                hi = Some(h);
                report.unresolved_below = Some(lo);
                report.levels_completed = level + 1;
                continue;
            }
            aim = None;
        }
        // Bisection to `tolerance` at the last level, to twice that at the one before, and so on
        // (at most the descent's first step): a coarse level is not worth a fine bisection.
        let coarser = (settings.levels - 1 - level).min(30) as i32;
        let level_tolerance = (settings.tolerance * 2f64.powi(coarser)).min(DESCENT_STEP);
        while h - lo > level_tolerance * h {
            let m = 0.5 * (lo + h);
            match test(m, false) {
                Some(true) => {
                    h = m;
                    proven(h, &mut report);
                }
                Some(false) => lo = m,
                None => break 'levels,
            }
        }
        hi = Some(h);
        report.unresolved_below = Some(lo);
        report.levels_completed = level + 1;
    }
    report.time_s = start.elapsed().as_secs_f64();
    Ok(report)
}

/// What the tests of one elbow branch at earlier speeds proved, kept for the later ones
/// (docs/bound.md, "Reuse across speeds"). A test at w covers every speed >= w (the limits
/// enter through 1 / v^2 in [0, 1 / w^2]): a proof at w holds at every higher speed, and the
/// sets a test at w left hold every state of every motion at any speed >= w, so they may cut
/// the passes of a test at any v >= w.
#[derive(Debug, Default)]
struct Memory {
    /// The lowest speed proven infeasible.
    dead: Option<f64>,
    /// Per level: speeds whose passes at that level survived, ascending, each with the sets they
    /// left (the lowest, the latest and the highest: a test above the aim may survive too, and
    /// the aim's own sets still serve the aim's test on the next level). A test at v is cut to
    /// those of the highest speed up to v.
    survived: Vec<Vec<(f64, reach::Within)>>,
}

/// Tests every speed from `speed` up on one elbow branch by passes on every grid of `grids` in
/// turn, coarse to fine, each cut to the sets the last one left (refined to its cells) and to
/// the sets a test at a lower speed left on it (`memory`): `Dies` as soon as one grid's passes
/// empty, `Survives` when the finest grid's do not. `memory` learns what the test proved.
#[allow(clippy::too_many_arguments)]
fn cascade(
    forward: &Problem,
    backward: &Problem,
    grids: &[reach::Grid],
    elbow: Elbow,
    speed: f64,
    passes: usize,
    memory: &mut Memory,
    deadline: Instant,
    progress: &dyn Progress,
) -> reach::Outcome {
    let range = SpeedRange::from(speed);
    let mut within = reach::Within::default();
    for (r, grid) in grids.iter().enumerate() {
        if r > 0 {
            within = within.refined(&grids[r - 1], grid);
        }
        if let Some((w, sets)) = memory
            .survived
            .get(r)
            .and_then(|s| s.iter().rev().find(|(w, _)| *w <= speed))
        {
            within = within.meet(sets);
            // A test at this very speed survived on this grid before: its sets are what passes
            // here would start from, and a finer grid follows, so they go down as they are (more
            // passes would tighten them a little, at 1 to 1.5 s per branch at the default's aim,
            // and the finer level did not run faster for it once cells were carried in fours).
            if *w == speed && r + 1 < grids.len() {
                continue;
            }
        }
        match reach::run_passes(
            forward, backward, grid, elbow, &range, passes, within, deadline, progress,
        ) {
            (reach::Outcome::Survives, Some(sets)) => {
                if memory.survived.len() <= r {
                    memory.survived.resize_with(r + 1, Vec::new);
                }
                let kept = &mut memory.survived[r];
                // A test at a speed already kept was cut to its sets: the new ones replace them.
                match kept.binary_search_by(|(w, _)| w.total_cmp(&speed)) {
                    Ok(i) => kept[i].1 = sets.clone(),
                    Err(i) => kept.insert(i, (speed, sets.clone())),
                }
                // The lowest (the aim's, when aimed), this one (the later tests of a bisection lie
                // near it) and the highest: a fine level's sets are large, so the others go.
                let (low, high) = (kept[0].0, kept[kept.len() - 1].0);
                kept.retain(|(w, _)| *w == low || *w == speed || *w == high);
                within = sets;
            }
            (outcome @ reach::Outcome::Dies { .. }, _) => {
                memory.dead = Some(memory.dead.map_or(speed, |d| d.min(speed)));
                return outcome;
            }
            (outcome, _) => return outcome,
        }
    }
    reach::Outcome::Survives
}

/// First relative step of the descent from a proven speed at each level (doubled after each
/// proof, at most 1/2); also the gap aimed at above a known motion.
const DESCENT_STEP: f64 = 0.02;

/// Above a known motion the first test is this much faster (relative): high enough to be proven
/// at the first level on the default (a bound within a minute), where the aim usually is not.
const FIRST_ABOVE_FEASIBLE: f64 = 0.1;

/// Most cells along a side, or stages, of a refinement level.
const MAX_REFINED: usize = 1 << 20;

/// Speeds above this (m/s) are not tried.
const MAX_SPEED: f64 = 1e3;

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use crate::planner::{NoProgress, PlannerKind};
    use crate::scenario::PathSpec;

    /// The eta'' the planners' own model admits at the point z = (s, eta, eta') at hand speed v
    /// (lo <= t0 + (t1 - t0) u <= hi for every joint, the joint rates within their limits);
    /// `None` when none is, or the point has no configuration.
    pub(crate) fn point_admitted(
        tm: &crate::planner::profile::TorqueModel<3, crate::task::PlanarTask<3>>,
        limits: &Limits,
        elbow: Elbow,
        z: [f64; 3],
        v: f64,
    ) -> Option<Interval> {
        let state = |ddeta: f64| {
            let o = crate::planner::profile::Orientation {
                eta: z[1],
                deta: z[2],
                ddeta,
            };
            tm.geometric_state(z[0], &o, elbow)
                .map(|g| (tm.torques(&g, v), g.dq))
        };
        let ((t0, dq), (t1, _)) = (state(0.0)?, state(1.0)?);
        if (0..3).any(|i| limits.vmax[i].is_some_and(|m| dq[i].abs() > m)) {
            return None;
        }
        let mut range = Interval::ENTIRE;
        for i in 0..3 {
            let (a, c) = (t0[i], t1[i] - t0[i]);
            range = range.intersect(Interval::new((limits.lo[i] - a) / c, (limits.hi[i] - a) / c))?;
        }
        Some(range)
    }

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

    #[test]
    fn a_broken_enclosure_gives_a_bound_below_a_certified_motion() {
        // The same check as above with the enclosure deliberately shrunk: the "bound" it gives
        // falls below a speed the global planner certifies, so the check above would catch it.
        let scenario = speed_limited(12.0);
        let speed = certified(&scenario);
        let broken = upper_bound_with(&scenario, &coarse(1), None, &NoProgress, true).unwrap();
        let bound = broken.upper_bound.expect("the broken enclosure proves something");
        println!("certified {speed:.4} m/s, broken bound {bound:.4} m/s");
        assert!(
            bound < speed,
            "the broken bound {bound} is not caught by the certified {speed}"
        );
        // Aimed at a known speed below the certified one, the broken bound is caught as well:
        // the aim only orders the tests.
        let aimed = upper_bound_with(&scenario, &coarse(1), Some(0.5 * speed), &NoProgress, true).unwrap();
        let bound = aimed
            .upper_bound
            .expect("the aimed broken enclosure proves something");
        println!("aimed at {:.4} m/s: broken bound {bound:.4} m/s", 0.5 * speed);
        assert!(bound < speed, "the aimed broken bound {bound} is not caught");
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
                .install(|| upper_bound_with(&scenario, &coarse(1), feasible, &NoProgress, false))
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

    /// The centred enclosure of the admitted eta'' holds, at random points of random boxes along
    /// the default circle (with and without gravity, speeds from V up), every eta'' that the
    /// planners' own torque model admits there, and it is tighter than the plain enclosure on most
    /// boxes of a few cells where that is bounded.
    #[test]
    fn the_centred_eta_acceleration_range_holds_every_admitted_one() {
        use crate::planner::profile::TorqueModel;
        use crate::task::PlanarTask;
        use std::f64::consts::{PI, TAU};
        let mut st: u64 = 7;
        let mut lcg = move || {
            st = st
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((st >> 11) as f64) / ((1u64 << 53) as f64)
        };
        for gravity in [0.0, 9.81] {
            let mut scenario = Scenario::paper();
            scenario.arm.planar_mut().expect("a planar arm").gravity = gravity;
            let path = scenario.build_path().unwrap();
            let task = PlanarTask::<3>::new(
                scenario.arm.planar().expect("a planar arm"),
                &scenario.task,
                &path,
                &Elbow::BOTH,
            )
            .unwrap();
            let tm = TorqueModel::new(&task, &path);
            let problem = Problem {
                arm: ArmModel::new(scenario.arm.planar().expect("a planar arm")).unwrap(),
                limits: Limits::of(scenario.arm.planar().expect("a planar arm")),
                path: &path,
                columns: Default::default(),
            };
            let (mut boxes, mut tighter, mut admitted) = (0, 0, 0);
            for trial in 0..600 {
                let elbow = if trial % 2 == 0 {
                    Elbow::Positive
                } else {
                    Elbow::Negative
                };
                let v_min = 0.8 + 0.6 * lcg();
                let speed = SpeedRange::from(v_min);
                let s0 = lcg() * path.length() * 0.99;
                let s = (s0, (s0 + 2e-4 * lcg()).min(path.length()));
                let e0 = -PI + TAU * lcg();
                let eta = Interval::new(e0, e0 + 0.03 * lcg());
                let y0 = -100.0 + 200.0 * lcg();
                let rate = Interval::new(y0, y0 + 4.0 * lcg());
                let centred = admissible_centred(
                    &problem,
                    elbow.sign(),
                    &speed,
                    &Stretch::new(&path, s.0, s.1),
                    eta,
                    rate,
                );
                let plain = model::enclose(
                    &problem.arm,
                    elbow.sign(),
                    &path_box(&path, s.0, s.1),
                    eta,
                    Interval::point(1.0),
                    rate,
                )
                .and_then(|enc| admissible(&enc, &problem.limits, &speed, Interval::point(1.0)));
                match (centred, plain) {
                    (Some(c), Some(p)) => {
                        boxes += usize::from(p.is_bounded());
                        assert!(p.intersect(c) == Some(c), "{c:?} not inside the plain {p:?}");
                        if c.width() < 0.9 * p.width() {
                            tighter += 1;
                        }
                    }
                    (Some(c), None) => panic!("centred {c:?} where the plain enclosure admits none"),
                    _ => {}
                }
                for _ in 0..20 {
                    let x = (
                        s.0 + (s.1 - s.0) * lcg(),
                        eta.lo + eta.width() * lcg(),
                        rate.lo + rate.width() * lcg(),
                    );
                    let v = v_min * (1.0 + 2.0 * lcg());
                    let Some(range) = point_admitted(&tm, &problem.limits, elbow, [x.0, x.1, x.2], v) else {
                        continue;
                    };
                    admitted += 1;
                    let c = centred.unwrap_or_else(|| panic!("no eta'' in the box, but {range:?} at {x:?}"));
                    let slack = 1e-9 * (1.0 + range.lo.abs().max(range.hi.abs()));
                    assert!(
                        c.inflate(slack).lo <= range.lo && range.hi <= c.inflate(slack).hi,
                        "{range:?} at {x:?} (v {v}) outside the centred {c:?}"
                    );
                }
            }
            println!(
                "gravity {gravity}: {tighter} of {boxes} bounded boxes tighter, {admitted} admitted points"
            );
            assert!(admitted > 500, "only {admitted} admitted points checked");
            assert!(
                tighter > boxes / 2,
                "centred tighter on only {tighter} of {boxes} boxes"
            );
        }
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
