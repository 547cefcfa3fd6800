//! Run-in and run-out (docs/design.md, "Run-in and run-out"): a motion that starts and ends at
//! rest around a seam planned at its constant speed v. Before the seam the hand runs along the
//! seam's tangent line at s = 0 extended backwards, after it along the tangent line at s = L;
//! the redundancy continues from the seam's eta, d eta/ds and d2 eta/ds2 at its ends by a cubic
//! that is flat at the far end; the speed along each line is timed optimally under the task's
//! limits ([`topp`]), with an optional stretch at the seam speed next to the seam (`run.lead_in`,
//! `run.lead_out`).
//! The shortest run-in that reaches v is found by bisection on its length.

mod smooth;
pub mod topp;
pub mod transfer;

use crate::error::{Error, Result, compact};
use crate::motion::certificate::{INTEGRATION_TOLERANCE, integration_residual, rate_scales};
use crate::motion::{Motion, RunTimes, Sample};
use crate::planar::kinematics::Elbow;
use crate::planar::path::PathPoint;
use crate::prohibited::ra_bounds;
use crate::scenario::Scenario;
use crate::scenario::run::MAX_RUN_LENGTH;
use crate::task::path::ArcLengthPath;
use crate::task::{ArmTask, Joints, Pose};
use topp::{Shortfall, Stage, TorqueRow};

/// Grid step (m) of the run-in's timing, and the fewest and most steps.
const GRID_STEP: f64 = 1e-4;
const MIN_STEPS: usize = 200;
const MAX_STEPS: usize = 2000;
/// The shortest run-in tried (m), and the bisection steps of the search for the shortest.
const SHORTEST_TRIED: f64 = 1e-3;
const LENGTH_BISECTIONS: usize = 12;
/// The longest time between two rows of a run-in, in the seam's mean time between samples.
const ROW_SPACING: f64 = 2.0;

/// Refuses what a motion from rest to rest cannot be planned for; Ok for the seam alone.
pub fn check_supported(scenario: &Scenario) -> Result<()> {
    if !scenario.run.at_rest() {
        return Ok(());
    }
    if scenario.is_spatial() {
        let seam = scenario.build_seam()?;
        let field = scenario.task.axis_field(&seam)?;
        let turns = |s: f64| field.at(s).omega.norm() > 0.0;
        if turns(0.0) || turns(seam.length()) {
            return Err(Error::invalid(
                "run.ends",
                "rest",
                "the held tool axis turns with the seam at its ends but is held still on the straight run-in and run-out, so the joint rates would jump there: lean the axis on a seam that starts and ends straight, hold it fixed, or plan the seam alone (run.ends = \"seam\")",
            ));
        }
    }
    if let crate::scenario::TaskSpec::PositionAndAngle {
        relative_to: crate::scenario::AngleReference::Tangent,
        ..
    } = scenario.task
        && curved_at_ends(scenario)?
    {
        return Err(Error::invalid(
            "run.ends",
            "rest",
            "a hand angle held to the tangent turns with the seam's curvature at its ends but not on the straight run-in and run-out, so the joint rates would jump there: hold the angle relative to the world, or plan the seam alone (run.ends = \"seam\")",
        ));
    }
    if scenario.arm.has_torque_rate_limits() && curved_at_ends(scenario)? {
        return Err(Error::invalid(
            "run.ends",
            "rest",
            "the seam is curved at its ends and the run-in and run-out are straight, so the hand's acceleration and the torques jump there, which the torque_rate_max limits forbid: start and end the seam with a line, remove the torque_rate_max limits, or plan the seam alone (run.ends = \"seam\")",
        ));
    }
    Ok(())
}

/// True when the planar path bends at its start or end.
fn curved_at_ends(scenario: &Scenario) -> Result<bool> {
    let path = scenario.build_path()?;
    let bends = |p: PathPoint| p.curvature.norm() > 0.0;
    Ok(bends(path.at(0.0)) || bends(path.at_left(path.length())))
}

/// The joint path at distance `w` from the seam's end on a side of total length `total`, or
/// the failure that names where the line leaves the arm's reach.
fn knot_or_fail<const N: usize, T: ArmTask<N>>(
    task: &T,
    elbow: Elbow,
    side: &Side,
    w: f64,
    total: f64,
) -> Result<Knot<N, T::Cache>> {
    side.knot(task, elbow, w, total)
        .ok_or_else(|| Error::NoMotionFound {
            reason: format!(
                "the line beyond the seam leaves the arm's reach at s = {} m",
                compact(side.s_end + side.away * w)
            ),
        })
}

/// One tangent line beyond an end of the seam, and the redundancy continued onto it.
#[derive(Debug, Clone, Copy)]
struct Side {
    /// The seam's end (0 or L).
    s_end: f64,
    /// +1 on the run-out (s grows away from the seam), -1 on the run-in.
    away: f64,
    /// The seam's point at its end (position and tangent).
    end: PathPoint,
    /// eta at the seam's end and its derivatives with respect to the distance w from it.
    eta: [f64; 3],
    /// The stretch at the seam speed next to the seam (m).
    lead: f64,
    /// Where the redundancy settles, as a fraction of the side's length, and the slope d eta/dw
    /// it settles to: `None`, the cubic that is flat at the rest end; `Some((f, slope))`, the
    /// quartic that brings d eta/dw to `slope` and d2 eta/dw2 to 0 at f of the length, eta
    /// straight beyond.
    hold: Option<(f64, f64)>,
}

/// The joint path at one point of a side, and its derivatives with respect to s.
#[derive(Debug, Clone, Copy)]
struct Knot<const N: usize, C> {
    /// Distance from the seam's end (m).
    w: f64,
    s: f64,
    point: PathPoint,
    eta: f64,
    pose: Pose<N, C>,
    /// dq/ds.
    q1: Joints<N>,
    /// d2q/ds2.
    q2: Joints<N>,
}

impl Side {
    /// The same line with d2 eta/dw2 = `g2` at the seam's end.
    fn with_curvature(&self, g2: f64) -> Side {
        Side {
            eta: [self.eta[0], self.eta[1], g2],
            ..*self
        }
    }

    /// The same line with the redundancy settled to `slope` at `fraction` of its length.
    fn held(&self, fraction: f64, slope: f64) -> Side {
        Side {
            hold: Some((fraction, slope)),
            ..*self
        }
    }

    /// eta and its first two derivatives with respect to w, on a side of total length `total`:
    /// with the seam's eta, eta', eta'' at w = 0, the cubic with eta' = 0 at w = total, or the
    /// quartic with eta' = eta'' = 0 where the redundancy stops (eta held beyond).
    fn eta_at(&self, w: f64, total: f64) -> [f64; 3] {
        let [e0, g1, g2] = self.eta;
        if let Some((fraction, slope)) = self.hold {
            // eta - slope w settles: its slope g1 - slope goes to 0 with its curvature.
            let d = fraction * total;
            let (r, g1) = (w.min(d), g1 - slope);
            let c2 = -(2.0 * g2 * d + 3.0 * g1) / (d * d);
            let c3 = (2.0 * g1 + g2 * d) / (d * d * d);
            return [
                e0 + slope * w + r * (g1 + r * (g2 / 2.0 + r * (c2 / 3.0 + r * c3 / 4.0))),
                slope + g1 + r * (g2 + r * (c2 + r * c3)),
                g2 + r * (2.0 * c2 + r * 3.0 * c3),
            ];
        }
        let g3 = -2.0 * (g1 + g2 * total) / (total * total);
        [
            e0 + w * (g1 + w * (g2 / 2.0 + w * g3 / 6.0)),
            g1 + w * (g2 + w * g3 / 2.0),
            g2 + w * g3,
        ]
    }

    fn knot<const N: usize, T: ArmTask<N>>(
        &self,
        task: &T,
        elbow: Elbow,
        w: f64,
        total: f64,
    ) -> Option<Knot<N, T::Cache>> {
        let s = self.s_end + self.away * w;
        let point = PathPoint::on_line(self.end.position, self.end.tangent, self.away * w);
        let [eta, deta, ddeta] = self.eta_at(w, total);
        let pose = task.pose(s, &point, eta, elbow)?;
        // d/ds = away d/dw.
        let q1 = task.joint_rates(&pose, &point, 1.0, self.away * deta);
        let q2 = task.joint_accelerations(&pose, &point, 1.0, &q1, ddeta);
        let finite = |v: &Joints<N>| v.iter().all(|x| x.is_finite());
        (finite(&q1) && finite(&q2)).then_some(Knot {
            w,
            s,
            point,
            eta,
            pose,
            q1,
            q2,
        })
    }
}

/// What the timing of a side keeps of the limits: the share of every limit held back for the
/// certificate's tolerance, and the fraction of the torque limits it may use.
#[derive(Debug, Clone, Copy)]
struct Reserve {
    share: f64,
    torques: f64,
}

/// The limits at a knot in the timing's coordinate sigma, which runs from the rest end towards
/// the seam (sigma = s on the run-in, -s on the run-out): dq/dsigma = -away dq/ds.
fn stage<const N: usize, T: ArmTask<N>>(
    task: &T,
    side: &Side,
    knot: &Knot<N, T::Cache>,
    reserve: Reserve,
) -> Stage {
    let zero = Joints::<N>::zeros();
    let dq = knot.q1 * -side.away;
    let pose = &knot.pose;
    let (a, b, c) = (
        task.torques(pose, &zero, &dq, false),
        task.torques(pose, &dq, &knot.q2, false),
        task.torques(pose, &zero, &zero, true),
    );
    let spreads = (
        task.torque_spread(pose, &zero, &dq, false),
        task.torque_spread(pose, &dq, &knot.q2, false),
        task.torque_spread(pose, &zero, &zero, true),
    );
    let mut x_max = f64::INFINITY;
    let rows = task
        .limits()
        .iter()
        .enumerate()
        .map(|(i, limit)| {
            if let Some(vmax) = limit.velocity_max
                && knot.q1[i] != 0.0
            {
                x_max = x_max.min((vmax * (1.0 - reserve.share) / knot.q1[i]).powi(2));
            }
            let scale = reserve.torques * (1.0 - reserve.share);
            let limits = (limit.torque_min * scale, limit.torque_max * scale);
            match &spreads {
                (Some(sa), Some(sb), Some(sc)) => TorqueRow {
                    a: sa.center[i],
                    b: sb.center[i],
                    c: sc.center[i],
                    terms: (0..sa.count)
                        .map(|k| [sa.weighted[i][k], sb.weighted[i][k], sc.weighted[i][k]])
                        .collect(),
                    limits,
                },
                _ => TorqueRow {
                    a: a[i],
                    b: b[i],
                    c: c[i],
                    terms: Vec::new(),
                    limits,
                },
            }
        })
        .collect();
    Stage { rows, x_max }
}

/// A side timed: its knots from the rest end to the seam's end, the profile, and the length
/// on which the hand changes speed.
struct Timed<const N: usize, C> {
    /// The line and the continuation of eta that was timed.
    side: Side,
    knots: Vec<Knot<N, C>>,
    profile: topp::Profile,
    length: f64,
}

/// Why a side of a given length cannot be timed.
#[derive(Debug, Clone)]
enum SideFailure {
    /// The fastest motion reaches only this speed (m/s) at the seam's speed point.
    TooSlow(f64),
    /// At s the limits leave no path acceleration.
    Blocked(f64),
    /// At s the arm does not reach the line (or is singular there, or too close to an
    /// obstacle); the joint (from 0) that passes its position limit there, when one does.
    OutOfReach(f64, Option<usize>),
}

impl SideFailure {
    fn text(&self, what: &str, length: f64) -> String {
        match self {
            SideFailure::TooSlow(v) => format!(
                "the {what} of {} m reaches only {} m/s",
                compact(length),
                compact(*v)
            ),
            SideFailure::Blocked(s) => format!(
                "on the {what} of {} m the limits leave no path acceleration at s = {} m",
                compact(length),
                compact(*s)
            ),
            SideFailure::OutOfReach(s, Some(joint)) => format!(
                "the {what} of {} m takes joint {} past its position limit at s = {} m",
                compact(length),
                joint + 1,
                compact(*s)
            ),
            SideFailure::OutOfReach(s, None) => format!(
                "the {what} of {} m leaves the arm's reach (or meets a singularity or an obstacle's clearance) at s = {} m",
                compact(length),
                compact(*s)
            ),
        }
    }
}

/// Times one side of length `length` (besides its lead) from rest to the seam speed.
fn time_side<const N: usize, T: ArmTask<N>>(
    task: &T,
    elbow: Elbow,
    side: &Side,
    speed: f64,
    length: f64,
    reserve: Reserve,
) -> std::result::Result<Timed<N, T::Cache>, SideFailure> {
    let total = length + side.lead;
    let steps = ((length / GRID_STEP).ceil() as usize).clamp(MIN_STEPS, MAX_STEPS);
    let step = length / steps as f64;
    let mut knots = Vec::with_capacity(steps + 1);
    for j in 0..=steps {
        // From the rest end (w = total) towards the lead-in/out's end (w = side.lead), the last
        // exactly there.
        let w = if j == steps {
            side.lead
        } else {
            total - j as f64 * step
        };
        let Some(knot) = side.knot(task, elbow, w, total) else {
            return Err(out_of_reach(task, elbow, side, total, step));
        };
        knots.push(knot);
    }
    let stages: Vec<Stage> = knots.iter().map(|k| stage(task, side, k, reserve)).collect();
    match topp::from_rest(&stages, step, speed * speed) {
        Ok(profile) => Ok(Timed {
            side: *side,
            knots,
            profile,
            length,
        }),
        Err(Shortfall::TooShort(x)) => Err(SideFailure::TooSlow(x.sqrt())),
        Err(Shortfall::Blocked(k)) => Err(SideFailure::Blocked(knots[k].s)),
    }
}

/// Where a side of total length `total` first leaves the arm's reach going out from the seam
/// (in steps of `step`), and the joint whose position limit it passes there, when the last pose
/// within reach, moved on at its rates, passes one.
fn out_of_reach<const N: usize, T: ArmTask<N>>(
    task: &T,
    elbow: Elbow,
    side: &Side,
    total: f64,
    step: f64,
) -> SideFailure {
    let mut last: Option<Knot<N, T::Cache>> = None;
    let mut w = 0.0;
    while w <= total + 0.5 * step {
        let at = w.min(total);
        let s = side.s_end + side.away * at;
        match side.knot(task, elbow, at, total) {
            Some(knot) => last = Some(knot),
            None => {
                let joint = last.and_then(|k| {
                    task.limits().iter().enumerate().position(|(i, limit)| {
                        let q = k.pose.q[i] + k.q1[i] * (s - k.s);
                        limit.has_position_limits() && !limit.admits_planned(q, task.angles_up_to_turns())
                    })
                });
                return SideFailure::OutOfReach(s, joint);
            }
        }
        w += step;
    }
    SideFailure::OutOfReach(side.s_end + side.away * total, None)
}

/// [`time_side`] with each of `sides` in turn (the same line, other continuations of eta): the
/// first that times, or the first one's failure.
fn time_side_any<const N: usize, T: ArmTask<N>>(
    task: &T,
    elbow: Elbow,
    sides: &[Side],
    speed: f64,
    length: f64,
    reserve: Reserve,
) -> std::result::Result<Timed<N, T::Cache>, SideFailure> {
    let mut first = None;
    let mut past_limit = None;
    for side in sides {
        match time_side(task, elbow, side, speed, length, reserve) {
            Ok(timed) => return Ok(timed),
            Err(f) => {
                if let SideFailure::OutOfReach(_, joint) = f {
                    past_limit = Some(joint);
                }
                first.get_or_insert(f);
            }
        }
    }
    // Continued on, the redundancy carries the arm out of its limits or into an obstacle: let
    // it settle sooner, held or steering the joint off its limit. One that only falls short of
    // the speed says a longer line may do.
    if let Some(joint) = past_limit {
        let mut slow: Option<SideFailure> = None;
        for fraction in HOLD_FRACTIONS {
            for slope in settling_slopes(task, elbow, &sides[0], joint) {
                for side in sides {
                    match time_side(task, elbow, &side.held(fraction, slope), speed, length, reserve) {
                        Ok(timed) => return Ok(timed),
                        Err(SideFailure::TooSlow(v)) => {
                            if !matches!(slow, Some(SideFailure::TooSlow(best)) if best >= v) {
                                slow = Some(SideFailure::TooSlow(v));
                            }
                        }
                        Err(_) => {}
                    }
                }
            }
        }
        if let Some(slow) = slow {
            return Err(slow);
        }
    }
    Err(first.unwrap_or(SideFailure::Blocked(sides.first().map_or(0.0, |s| s.s_end))))
}

/// Where the redundancy settles on a side whose smooth continuation leaves the arm's reach, as
/// fractions of its length, tried in order (the latest is the gentlest).
const HOLD_FRACTIONS: [f64; 4] = [1.0, 0.5, 0.25, 0.125];

/// The slopes d eta/dw the redundancy may settle to on a side: 0 (eta held), then, for the
/// joint that passes its position limit, the slope that holds it still at the seam's end as the
/// hand runs on along the line (the redundancy steering it off its limit).
fn settling_slopes<const N: usize, T: ArmTask<N>>(
    task: &T,
    elbow: Elbow,
    side: &Side,
    joint: Option<usize>,
) -> Vec<f64> {
    let mut slopes = vec![0.0];
    let (Some(i), Some(knot)) = (joint, side.knot(task, elbow, 0.0, 1.0)) else {
        return slopes;
    };
    // dq/dw = away dq/ds at fixed eta + dq/deta d eta/dw.
    let along = task.joint_rates(&knot.pose, &knot.point, 1.0, 0.0)[i] * side.away;
    let per_eta = task.joint_rates(&knot.pose, &knot.point, 0.0, 1.0)[i];
    let slope = -along / per_eta;
    if slope.is_finite() && slope != 0.0 {
        slopes.push(slope);
    }
    slopes
}

/// Ternary-search steps of [`balanced_curvature`] and the ranges they search (rad/m^2, m/s^2).
const BALANCE_STEPS: usize = 200;
const BALANCE_RANGE: f64 = 1e7;

/// The d2 eta/dw2 at the seam's end that leaves the most torque there at the seam speed, with
/// the best path acceleration: the seam's curvature stops at its end, and with it the joint
/// accelerations its eta'' was balanced for. Torques are linear in (path acceleration, eta''),
/// so the worst torque ratio is convex in both: nested ternary searches find its minimum.
fn balanced_curvature<const N: usize, T: ArmTask<N>>(task: &T, elbow: Elbow, side: &Side, speed: f64) -> f64 {
    let at = |g2: f64| side.with_curvature(g2).knot(task, elbow, 0.0, 1.0);
    let (Some(k0), Some(k1)) = (at(0.0), at(1.0)) else {
        return side.eta[2];
    };
    let zero = Joints::<N>::zeros();
    let dq = k0.q1 * -side.away;
    let a = task.torques(&k0.pose, &zero, &dq, false);
    let b0 = task.torques(&k0.pose, &dq, &k0.q2, false) * (speed * speed);
    let bg = task.torques(&k0.pose, &dq, &k1.q2, false) * (speed * speed) - b0;
    let c = task.torques(&k0.pose, &zero, &zero, true);
    let limits = task.limits();
    let worst = |u: f64, g2: f64| {
        (0..N)
            .map(|i| {
                let tau = a[i] * u + b0[i] + bg[i] * g2 + c[i];
                if tau >= 0.0 {
                    tau / limits[i].torque_max
                } else {
                    tau / limits[i].torque_min
                }
            })
            .fold(0.0, f64::max)
    };
    let minimise = |f: &dyn Fn(f64) -> f64| {
        let (mut lo, mut hi) = (-BALANCE_RANGE, BALANCE_RANGE);
        for _ in 0..BALANCE_STEPS {
            let (m1, m2) = (lo + (hi - lo) / 3.0, hi - (hi - lo) / 3.0);
            if f(m1) <= f(m2) {
                hi = m2;
            } else {
                lo = m1;
            }
        }
        0.5 * (lo + hi)
    };
    let best_over_u = |g2: f64| {
        let u = minimise(&|u| worst(u, g2));
        worst(u, g2)
    };
    minimise(&best_over_u)
}

/// The side of the given length, or the shortest that reaches the speed: doubling from
/// [`SHORTEST_TRIED`] until one does, then bisection. A line that leaves the arm's reach ends
/// the doubling (a longer one reaches farther out): the lengths between it and the longest that
/// fell short are searched for one that reaches the speed within reach.
fn shortest_side<const N: usize, T: ArmTask<N>>(
    task: &T,
    elbow: Elbow,
    side: &Side,
    speed: f64,
    given: Option<f64>,
    reserve: Reserve,
    what: &str,
) -> Result<Timed<N, T::Cache>> {
    let fail = |failure: SideFailure, length: f64, field: &str| Error::NoMotionFound {
        reason: format!(
            "no {what} reaches the seam speed {} m/s: {} ({field})",
            compact(speed),
            failure.text(what, length)
        ),
    };
    let field = if side.away < 0.0 {
        "set run.run_in_length, run.lead_in, or plan the seam alone"
    } else {
        "set run.run_out_length, run.lead_out, or plan the seam alone"
    };
    // The seam's own eta'' first (the smoothest continuation), then the one that leaves the
    // most torque at the seam's end.
    let sides = &[
        *side,
        side.with_curvature(balanced_curvature(task, elbow, side, speed)),
    ];
    if let Some(length) = given {
        return time_side_any(task, elbow, sides, speed, length, reserve).map_err(|f| fail(f, length, field));
    }
    let mut short = 0.0;
    let mut length = SHORTEST_TRIED;
    let mut shortfall: Option<(SideFailure, f64)> = None;
    let mut found = loop {
        match time_side_any(task, elbow, sides, speed, length, reserve) {
            Ok(timed) => break timed,
            Err(f @ SideFailure::OutOfReach(..)) => {
                let Some((mut slow, short_length)) = shortfall else {
                    return Err(fail(f, length, field));
                };
                // A line between the longest that fell short and this one may reach the speed
                // before it leaves the arm's reach.
                let (mut lo, mut hi) = (short_length, length);
                let mut within = None;
                for _ in 0..LENGTH_BISECTIONS {
                    let mid = 0.5 * (lo + hi);
                    match time_side_any(task, elbow, sides, speed, mid, reserve) {
                        Ok(timed) => {
                            within = Some(timed);
                            break;
                        }
                        Err(SideFailure::OutOfReach(..)) => hi = mid,
                        Err(other) => (slow, lo) = (other, mid),
                    }
                }
                match within {
                    Some(timed) => break timed,
                    None => {
                        return Err(Error::NoMotionFound {
                            reason: format!(
                                "no {what} reaches the seam speed {} m/s: {}, and {} ({field})",
                                compact(speed),
                                slow.text(what, lo),
                                f.text(what, length)
                            ),
                        });
                    }
                }
            }
            Err(f) if 2.0 * length > MAX_RUN_LENGTH => return Err(fail(f, length, field)),
            Err(f) => {
                shortfall = Some((f, length));
                short = length;
                length *= 2.0;
            }
        }
    };
    let mut long = found.length;
    for _ in 0..LENGTH_BISECTIONS {
        if short == 0.0 {
            break;
        }
        let mid = 0.5 * (short + long);
        match time_side_any(task, elbow, sides, speed, mid, reserve) {
            Ok(timed) => {
                found = timed;
                long = mid;
            }
            Err(_) => short = mid,
        }
    }
    Ok(found)
}

/// The written rows of a timed side in the order of sigma (from the rest end to the seam) and
/// their times from the rest end: the timed knots (two rows where the path acceleration
/// changes), rows inside every step longer than `longest` s (where the hand is slow, near
/// rest: s(t) is known exactly inside a step), then the lead-in/out stretch at the seam speed,
/// the last row at the seam's end.
fn side_rows<const N: usize, T: ArmTask<N>>(
    task: &T,
    path: &dyn ArcLengthPath,
    elbow: Elbow,
    timed: &Timed<N, T::Cache>,
    speed: f64,
    (longest, rates): (f64, (f64, f64)),
) -> Result<Vec<(f64, Sample)>> {
    let Timed {
        side, knots, profile, ..
    } = timed;
    let scales = Scales {
        rates,
        reversed: side.away > 0.0,
    };
    let total = timed.length + side.lead;
    let at = |w: f64| knot_or_fail(task, elbow, side, w, total);
    let mut rows: Vec<(f64, Sample)> = Vec::new();
    let mut t = 0.0;
    let n = knots.len();
    for (j, knot) in knots.iter().enumerate() {
        let sd = profile.x[j].sqrt();
        // The path acceleration before and after the knot (in sigma): 0 on the lead.
        let before = j.checked_sub(1).map(|k| profile.u[k]);
        let after = profile.u.get(j).copied().or((side.lead > 0.0).then_some(0.0));
        for u in [before, after].into_iter().flatten() {
            let sdd = -side.away * u;
            if rows.last().is_some_and(|(tl, r)| *tl == t && r.sdd == Some(sdd)) {
                continue;
            }
            rows.push((t, row(task, path, knot, sd, sdd)));
        }
        let Some(next) = knots.get(j + 1) else { break };
        let u = profile.u[j];
        let h = 2.0 * (knot.w - next.w) / (sd + profile.x[j + 1].sqrt());
        let inside = (h / longest).ceil().max(1.0) as usize;
        let t0 = t;
        let at_tau = |tau: f64| -> Result<(f64, Sample)> {
            let w = knot.w - (sd * tau + u * tau * tau / 2.0);
            Ok((t0 + tau, row(task, path, &at(w)?, sd + u * tau, -side.away * u)))
        };
        for i in 1..=inside {
            let end = if i == inside {
                (
                    t0 + h,
                    row(task, path, next, profile.x[j + 1].sqrt(), -side.away * u),
                )
            } else {
                at_tau(h * i as f64 / inside as f64)?
            };
            refine(&mut rows, &end, scales, &|t: f64| at_tau(t - t0))?;
            if i < inside {
                rows.push(end);
            }
        }
        t += h;
    }
    if n > 0 {
        lead_rows(task, path, side, speed, scales, &at, &mut rows)?;
    }
    Ok(rows)
}

/// The rows of a side's lead at the seam speed after `rows` (the last at the lead's far end), in
/// steps no longer than the grid's; `at` gives the joint path at a distance from the seam.
fn lead_rows<const N: usize, T: ArmTask<N>>(
    task: &T,
    path: &dyn ArcLengthPath,
    side: &Side,
    speed: f64,
    scales: Scales,
    at: &dyn Fn(f64) -> Result<Knot<N, T::Cache>>,
    rows: &mut Vec<(f64, Sample)>,
) -> Result<()> {
    if side.lead == 0.0 {
        return Ok(());
    }
    let steps = ((side.lead / GRID_STEP).ceil() as usize).max(2);
    let h = side.lead / steps as f64;
    let t_lead = rows.last().map_or(0.0, |(t, _)| *t);
    let mut t = t_lead;
    let at_t = |t: f64| -> Result<(f64, Sample)> {
        let w = (side.lead - speed * (t - t_lead)).max(0.0);
        Ok((t, row(task, path, &at(w)?, speed, 0.0)))
    };
    for m in 1..=steps {
        let w = if m == steps { 0.0 } else { side.lead - m as f64 * h };
        t += h / speed;
        let end = (t, row(task, path, &at(w)?, speed, 0.0));
        refine(rows, &end, scales, &at_t)?;
        rows.push(end);
    }
    Ok(())
}

/// The motion's (qd, qdd) scales of the integration residual, and whether a side's rows run
/// against time (the run-out's, from its rest end towards the seam).
#[derive(Debug, Clone, Copy)]
struct Scales {
    rates: (f64, f64),
    reversed: bool,
}

/// The share of the certificate's integration tolerance the rows of a run-in keep between them
/// (the certificate's scales, over the whole motion, are at least the seam's used here).
const REFINED_RESIDUAL: f64 = 0.25;
/// The most halvings of an interval between two rows.
const MOST_HALVINGS: usize = 16;

/// Rows between the last of `rows` and `end` (not pushed) where integrating the written rates
/// between them misses by more than [`REFINED_RESIDUAL`] of the certificate's tolerance: near
/// rest a joint path that bends fast in s makes qdd vary faster in time than a few of the
/// seam's sample spacings resolve. `at` writes the row at a time inside.
fn refine(
    rows: &mut Vec<(f64, Sample)>,
    end: &(f64, Sample),
    scales: Scales,
    at: &dyn Fn(f64) -> Result<(f64, Sample)>,
) -> Result<()> {
    fn fill(
        rows: &mut Vec<(f64, Sample)>,
        (a, b): (&(f64, Sample), &(f64, Sample)),
        scales: Scales,
        at: &dyn Fn(f64) -> Result<(f64, Sample)>,
        depth: usize,
    ) -> Result<()> {
        let (mut sa, mut sb) = (a.1.clone(), b.1.clone());
        (sa.t, sb.t) = (a.0, b.0);
        if scales.reversed {
            // The run-out's rows run against time.
            std::mem::swap(&mut sa, &mut sb);
            (sa.t, sb.t) = (-b.0, -a.0);
        }
        let residual = integration_residual(&sa, &sb, scales.rates);
        if depth == 0 || b.0 <= a.0 || residual <= REFINED_RESIDUAL * INTEGRATION_TOLERANCE {
            return Ok(());
        }
        let mid = at(0.5 * (a.0 + b.0))?;
        fill(rows, (a, &mid), scales, at, depth - 1)?;
        rows.push(mid.clone());
        fill(rows, (&mid, b), scales, at, depth - 1)
    }
    let Some(start) = rows.last().cloned() else {
        return Ok(());
    };
    fill(rows, (&start, end), scales, at, MOST_HALVINGS)
}

/// The written sample at a knot at path speed `sd` and acceleration `sdd` (along s, in time).
fn row<const N: usize, T: ArmTask<N>>(
    task: &T,
    path: &dyn ArcLengthPath,
    knot: &Knot<N, T::Cache>,
    sd: f64,
    sdd: f64,
) -> Sample {
    let pose = &knot.pose;
    let qd = knot.q1 * sd;
    let qdd = knot.q1 * sdd + knot.q2 * (sd * sd);
    let tau = task.torques(pose, &qd, &qdd, true);
    let ra = pose.null.dot(&qdd);
    let (ra_min, ra_max) = if task.redundancy() == 0 {
        (0.0, 0.0)
    } else {
        let bounds = ra_bounds(task, pose, &qd, &(qdd - pose.null * ra));
        (bounds.lower, bounds.upper)
    };
    // A 3D seam writes its own point (continued beyond its ends), a planar path the line's.
    let (x, y, z) = match path.position3(knot.s) {
        Some([x, y, z]) => (x, y, Some(z)),
        None => (knot.point.position.x, knot.point.position.y, None),
    };
    Sample {
        t: 0.0,
        s: knot.s,
        sd: Some(sd),
        sdd: Some(sdd),
        x,
        y,
        z,
        orientation: task.tool_orientation(pose.q.as_slice(), None),
        eta: knot.eta,
        rv: pose.null.dot(&qd),
        ra,
        ra_min,
        ra_max,
        q: pose.q.iter().copied().collect(),
        qd: qd.iter().copied().collect(),
        qdd: qdd.iter().copied().collect(),
        tau: tau.iter().copied().collect(),
    }
}

/// Shifts each angle by whole turns to lie within pi of the reference.
fn unwrap_towards(q: &mut [f64], reference: &[f64]) {
    for (qi, ri) in q.iter_mut().zip(reference) {
        *qi = ri + crate::angle::wrap_angle(*qi - ri);
    }
}

/// The largest ratio of a written torque of the seam to the task's limit on its side.
fn seam_torque_ratio<const N: usize, T: ArmTask<N>>(task: &T, seam: &[Sample]) -> f64 {
    let limits = task.limits();
    seam.iter()
        .flat_map(|sample| {
            sample.tau.iter().zip(limits).map(|(tau, limit)| {
                if *tau >= 0.0 {
                    tau / limit.torque_max
                } else {
                    tau / limit.torque_min
                }
            })
        })
        .fold(0.0, f64::max)
}

/// The motion from rest to rest around the seam's written samples: the run-in, the seam
/// shifted in time, the run-out; and where each part lies. With `keep_headroom` (a motion at a
/// process speed) the run-in and run-out use no more of the torque limits than the seam does,
/// so the whole motion keeps the seam's torque headroom.
pub fn add_ends<const N: usize, T: ArmTask<N>>(
    task: &T,
    scenario: &Scenario,
    path: &dyn ArcLengthPath,
    motion: &Motion,
    seam: Vec<Sample>,
    keep_headroom: bool,
) -> Result<(Vec<Sample>, RunTimes)> {
    let v = motion.speed;
    let length = path.length();
    let (Some(first), Some(last)) = (
        motion.pieces.first().and_then(|p| p.first()),
        motion.pieces.last().and_then(|p| p.last()),
    ) else {
        return Err(Error::NoMotionFound {
            reason: "the seam's motion has no states".to_string(),
        });
    };
    let (Some(seam_first), Some(seam_last)) = (seam.first().cloned(), seam.last().cloned()) else {
        return Err(Error::NoMotionFound {
            reason: "the seam's motion has no samples".to_string(),
        });
    };
    let run = &scenario.run;
    let reserve = Reserve {
        share: 0.25 * scenario.planner.certificate.tolerance,
        torques: if keep_headroom {
            seam_torque_ratio(task, &seam).clamp(f64::MIN_POSITIVE, 1.0)
        } else {
            1.0
        },
    };
    // d eta/dw = -d eta/ds on the run-in (w = -s), +d eta/ds on the run-out.
    let run_in = Side {
        s_end: 0.0,
        away: -1.0,
        end: path.at(0.0),
        eta: [first.eta, -first.eta_dot / v, first.eta_ddot / (v * v)],
        lead: run.lead_in,
        hold: None,
    };
    let run_out = Side {
        s_end: length,
        away: 1.0,
        end: path.at_left(length),
        eta: [last.eta, last.eta_dot / v, last.eta_ddot / (v * v)],
        lead: run.lead_out,
        hold: None,
    };
    let elbow = motion.elbow;
    // Rows near rest no farther apart in time than a few of the seam's.
    let longest = ROW_SPACING * seam_last.t / seam.len().max(1) as f64;
    let spacing = (longest, rate_scales(&seam));
    let rows_of = |side: &Side, given: Option<f64>, what: &str| -> Result<(Vec<(f64, Sample)>, f64)> {
        if task.limits().iter().any(|l| l.torque_rate_max.is_some()) {
            let scales = Scales {
                rates: spacing.1,
                reversed: side.away > 0.0,
            };
            return smooth::side_rows(task, path, elbow, side, v, given, reserve, (scales, what));
        }
        let timed = shortest_side(task, elbow, side, v, given, reserve, what)?;
        Ok((side_rows(task, path, elbow, &timed, v, spacing)?, timed.length))
    };
    let (rows_in, run_in_length) = rows_of(&run_in, run.run_in_length, "run-in")?;
    let (rows_out, run_out_length) = rows_of(&run_out, run.run_out_length, "run-out")?;
    let t_in = rows_in.last().map_or(0.0, |(t, _)| *t);
    let t_out = rows_out.last().map_or(0.0, |(t, _)| *t);
    let mut out: Vec<Sample> = Vec::with_capacity(rows_in.len() + seam.len() + rows_out.len());
    // The run-in in time order, its angles continuous into the seam's.
    let mut reference = seam_first.q.clone();
    let mut before: Vec<Sample> = rows_in
        .into_iter()
        .rev()
        .map(|(t, mut r)| {
            unwrap_towards(&mut r.q, &reference);
            reference = r.q.clone();
            r.t = t;
            r
        })
        .collect();
    before.reverse();
    out.extend(before);
    out.extend(seam.into_iter().map(|mut r| {
        r.t += t_in;
        r.sd = Some(v);
        r.sdd = Some(0.0);
        r
    }));
    let t1 = t_in + seam_last.t;
    let mut reference = seam_last.q.clone();
    out.extend(rows_out.into_iter().rev().map(|(t, mut r)| {
        unwrap_towards(&mut r.q, &reference);
        reference = r.q.clone();
        r.t = t1 + (t_out - t);
        r
    }));
    let duration = t1 + t_out;
    let times = RunTimes {
        seam_interval: [t_in + seam_first.t, t1],
        run_in_length,
        run_out_length,
        lead_in: run.lead_in,
        lead_out: run.lead_out,
        duration,
        transfer_in: None,
        transfer_out: None,
    };
    Ok((out, times))
}
