//! Run-in and run-out for an arm with torque-rate limits (docs/design.md, "Run-in and run-out"):
//! the time-optimal timing's path acceleration jumps, and with it the torques, so the hand's
//! speed instead follows a smooth step in time, sd = v (3 r^2 - 2 r^3) for r = t / T from rest,
//! whose path acceleration is continuous and 0 at rest and at the seam. The shortest T whose
//! rows keep the torque, joint speed and torque-rate limits is found by doubling and bisection:
//! the shortest within this family, not the time-optimal motion.

use super::{
    Knot, LENGTH_BISECTIONS, MAX_STEPS, MIN_STEPS, Reserve, SHORTEST_TRIED, Scales, Side, knot_or_fail,
    lead_rows, refine, row,
};
use crate::error::{Error, Result, compact};
use crate::motion::Sample;
use crate::planar::kinematics::Elbow;
use crate::scenario::run::MAX_RUN_LENGTH;
use crate::task::ArmTask;
use crate::task::path::ArcLengthPath;

/// Rows per millimetre of the side, within [`MIN_STEPS`] and [`MAX_STEPS`].
const ROWS_PER_MM: f64 = 20.0;
/// The share of a torque-rate limit the rate between two rows may use: the interpolant's rate
/// inside the interval can exceed its mean.
const RATE_SHARE: f64 = 0.95;

/// The smooth step's speed, its rate and the distance it covers, at r in [0, 1] of a side
/// taking `duration` s at the seam speed `v` at its end.
fn step(r: f64, v: f64, duration: f64) -> (f64, f64, f64) {
    (
        v * r * r * (3.0 - 2.0 * r),
        v * 6.0 * r * (1.0 - r) / duration,
        v * duration * r * r * r * (1.0 - r / 2.0),
    )
}

/// Why a length does not do.
enum Miss {
    /// The limits are broken somewhere: a longer side is gentler.
    Limits(String),
    /// The arm does not reach the line at s.
    Reach(f64),
}

/// The rows of a side of `length` (besides its lead), from the rest end towards the seam with
/// their times, or why it does not do.
fn rows_of<const N: usize, T: ArmTask<N>>(
    task: &T,
    path: &dyn ArcLengthPath,
    elbow: Elbow,
    side: &Side,
    speed: f64,
    length: f64,
    reserve: Reserve,
) -> std::result::Result<Vec<(f64, Sample)>, Miss> {
    let total = length + side.lead;
    let duration = 2.0 * length / speed;
    let n = ((length * 1e3 * ROWS_PER_MM).ceil() as usize).clamp(MIN_STEPS, MAX_STEPS);
    let limits = task.limits();
    let scale = reserve.torques * (1.0 - reserve.share);
    let mut rows: Vec<(f64, Sample)> = Vec::with_capacity(n + 1);
    for k in 0..=n {
        let r = k as f64 / n as f64;
        let (sd, sdd, covered) = step(r, speed, duration);
        let w = if k == n { side.lead } else { total - covered };
        let s = side.s_end + side.away * w;
        let knot: Knot<N, T::Cache> = side.knot(task, elbow, w, total).ok_or(Miss::Reach(s))?;
        let t = r * duration;
        let sample = row(task, path, &knot, sd, -side.away * sdd);
        for (i, limit) in limits.iter().enumerate() {
            let tau = sample.tau[i];
            if tau > limit.torque_max * scale || tau < limit.torque_min * scale {
                return Err(Miss::Limits(format!(
                    "joint {}'s torque at s = {} m",
                    i + 1,
                    compact(s)
                )));
            }
            if limit
                .velocity_max
                .is_some_and(|vmax| sample.qd[i].abs() > vmax * (1.0 - reserve.share))
            {
                return Err(Miss::Limits(format!(
                    "joint {}'s speed at s = {} m",
                    i + 1,
                    compact(s)
                )));
            }
            if let (Some(rate), Some((tl, last))) = (limit.torque_rate_max, rows.last()) {
                let mean = (tau - last.tau[i]).abs() / (t - tl);
                if mean > rate * RATE_SHARE * (1.0 - reserve.share) {
                    return Err(Miss::Limits(format!(
                        "joint {}'s torque rate at s = {} m",
                        i + 1,
                        compact(s)
                    )));
                }
            }
        }
        rows.push((t, sample));
    }
    Ok(rows)
}

/// The rows of the side of the given length, or of the shortest that keeps the limits, with
/// its lead, in the order of [`super::side_rows`]; and the length.
#[allow(clippy::too_many_arguments)]
pub(super) fn side_rows<const N: usize, T: ArmTask<N>>(
    task: &T,
    path: &dyn ArcLengthPath,
    elbow: Elbow,
    side: &Side,
    speed: f64,
    given: Option<f64>,
    reserve: Reserve,
    (scales, what): (Scales, &str),
) -> Result<(Vec<(f64, Sample)>, f64)> {
    let fail = |why: String| Error::NoMotionFound {
        reason: format!(
            "no {what} with a smooth path acceleration reaches the seam speed {} m/s within the torque-rate limits: {why} (set run.{}_length, or plan the seam alone)",
            compact(speed),
            if side.away < 0.0 { "run_in" } else { "run_out" }
        ),
    };
    let attempt = |length: f64| rows_of(task, path, elbow, side, speed, length, reserve);
    let text = |miss: Miss, length: f64| match miss {
        Miss::Limits(what_breaks) => format!("the {what} of {} m breaks {what_breaks}", compact(length)),
        Miss::Reach(s) => format!(
            "the {what} of {} m leaves the arm's reach at s = {} m",
            compact(length),
            compact(s)
        ),
    };
    let (mut found, length) = match given {
        Some(length) => (attempt(length).map_err(|m| fail(text(m, length)))?, length),
        None => {
            let (mut short, mut length) = (0.0, SHORTEST_TRIED);
            let mut rows = loop {
                match attempt(length) {
                    Ok(rows) => break rows,
                    Err(Miss::Limits(_)) if 2.0 * length <= MAX_RUN_LENGTH => {
                        short = length;
                        length *= 2.0;
                    }
                    Err(miss) => return Err(fail(text(miss, length))),
                }
            };
            let mut long = length;
            for _ in 0..LENGTH_BISECTIONS {
                if short == 0.0 {
                    break;
                }
                let mid = 0.5 * (short + long);
                match attempt(mid) {
                    Ok(r) => {
                        rows = r;
                        long = mid;
                    }
                    Err(_) => short = mid,
                }
            }
            (rows, long)
        }
    };
    // Rows in between where the integration check needs them: s(t) is the smooth step's.
    let total = length + side.lead;
    let duration = 2.0 * length / speed;
    let at_time = |t: f64| -> Result<(f64, Sample)> {
        let (sd, sdd, covered) = step((t / duration).clamp(0.0, 1.0), speed, duration);
        let knot = knot_or_fail(task, elbow, side, total - covered, total)?;
        Ok((t, row(task, path, &knot, sd, -side.away * sdd)))
    };
    let mut rows = Vec::with_capacity(found.len());
    for end in found.drain(..) {
        refine(&mut rows, &end, scales, &at_time)?;
        rows.push(end);
    }
    let at = |w: f64| knot_or_fail(task, elbow, side, w, total);
    lead_rows(task, path, side, speed, scales, &at, &mut rows)?;
    Ok((rows, length))
}
