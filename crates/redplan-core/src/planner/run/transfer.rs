//! Transfers (docs/design.md, "Transfers"): a motion from rest to rest that starts from a given
//! joint configuration (`run.start`) reaches the run-in's first configuration by a straight line
//! in joint space, from rest to rest, and one that ends at a given configuration (`run.end`)
//! leaves the run-out's last the same way. The speed along the line is timed optimally under the
//! task's torque and joint-speed limits ([`topp`]); the hand has no path to follow there.
//!
//! A straight line between two configurations inside box position limits stays inside them; its
//! clearance is measured on the timing's grid and proven between the samples by the certificate.

use super::topp::{self, Shortfall, Stage, TorqueRow};
use crate::collision::Model;
use crate::error::{Error, Result, compact};
use crate::motion::certificate::CheckedModel;
use crate::motion::{RunTimes, Sample};
use crate::scenario::Scenario;
use crate::scenario::run::list_text;
use crate::task::{ArmTask, JointLimits};

/// Grid of a transfer's timing: steps of at most this joint travel (rad or m), and the fewest
/// and most steps.
const GRID_TRAVEL: f64 = 1e-3;
const MIN_STEPS: usize = 200;
const MAX_STEPS: usize = 4000;

/// How the failure of a transfer begins.
const FAILURE: &str = "the straight";

/// True for the failure of a transfer: a slower seam moves the run-in's start too little to
/// change it, so the planner does not try one.
pub fn is_failure(error: &Error) -> bool {
    matches!(error, Error::NoMotionFound { reason } if reason.starts_with(FAILURE))
}

/// Refuses what a transfer cannot be planned for: torque-rate limits (the transfer's path
/// acceleration jumps, so its torques do) and a model-error box (it is timed against the
/// nominal model). Ok without `run.start` and `run.end`.
pub fn check_supported(scenario: &Scenario) -> Result<()> {
    let run = &scenario.run;
    let Some((field, q)) = run.configurations().next() else {
        return Ok(());
    };
    if scenario.arm.has_torque_rate_limits() {
        return Err(Error::invalid(
            field,
            list_text(q),
            "a transfer's path acceleration jumps, so its torques do: remove the torque_rate_max limits or leave out run.start and run.end",
        ));
    }
    if scenario.planner.model_error.is_some() {
        return Err(Error::invalid(
            field,
            list_text(q),
            "a transfer is timed against the nominal model: remove [planner.model_error] or leave out run.start and run.end",
        ));
    }
    Ok(())
}

/// A configuration in a message about a place along a transfer: `[0.1235, -1.6423]`.
fn rounded(q: &[f64]) -> String {
    let values: Vec<String> = q.iter().map(|x| compact(*x)).collect();
    format!("[{}]", values.join(", "))
}

/// One written row of a transfer: time from its start and the joint state.
struct Row {
    t: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
}

/// The time-optimal motion from rest at `from` to rest at `to` along the straight line between
/// them, its rows in time order from t = 0 (none when the two are the same); `what` names it in
/// messages.
fn transfer(
    model: &CheckedModel,
    collision: Option<&Model>,
    limits: &[JointLimits],
    (from, to): (&[f64], &[f64]),
    reserve: f64,
    what: &str,
) -> Result<Vec<Row>> {
    let n = from.len();
    let dq: Vec<f64> = from.iter().zip(to).map(|(a, b)| b - a).collect();
    let travel = dq.iter().fold(0.0_f64, |m, d| m.max(d.abs()));
    if travel == 0.0 {
        return Ok(Vec::new());
    }
    let steps = ((travel / GRID_TRAVEL).ceil() as usize).clamp(MIN_STEPS, MAX_STEPS);
    let step = 1.0 / steps as f64;
    let at = |j: usize| -> Vec<f64> {
        if j == steps {
            return to.to_vec();
        }
        let sigma = j as f64 * step;
        from.iter().zip(&dq).map(|(a, d)| a + sigma * d).collect()
    };
    let zero = vec![0.0; n];
    let mut x_max = f64::INFINITY;
    for (limit, d) in limits.iter().zip(&dq) {
        if let Some(vmax) = limit.velocity_max
            && *d != 0.0
        {
            x_max = x_max.min((vmax * (1.0 - reserve) / d).powi(2));
        }
    }
    let mut stages = Vec::with_capacity(steps + 1);
    for j in 0..=steps {
        let q = at(j);
        if let Some(model) = collision
            && let Some(c) = model.too_close(&q)
        {
            return Err(Error::NoMotionFound {
                reason: format!(
                    "{FAILURE} {what} passes {} ({} m away) at {} % of the way, q = {}: choose another {}",
                    crate::collision::describe(model.names(&c.pair), &c.pair, model.clearance()),
                    compact(c.distance),
                    compact(100.0 * j as f64 * step),
                    rounded(&q),
                    if what.contains("run.start") {
                        "run.start"
                    } else {
                        "run.end"
                    }
                ),
            });
        }
        // tau = a u + b x + c along q(sigma) = from + sigma dq, sigma_dot^2 = x.
        let c = model.torques(&q, &zero, &zero);
        let a = model.torques(&q, &zero, &dq);
        let b = model.torques(&q, &dq, &zero);
        let rows = limits
            .iter()
            .enumerate()
            .map(|(i, limit)| TorqueRow {
                a: a[i] - c[i],
                b: b[i] - c[i],
                c: c[i],
                terms: Vec::new(),
                limits: (
                    limit.torque_min * (1.0 - reserve),
                    limit.torque_max * (1.0 - reserve),
                ),
            })
            .collect();
        stages.push(Stage { rows, x_max });
    }
    let profile = topp::from_rest(&stages, step, 0.0).map_err(|e| {
        let k = match e {
            Shortfall::Blocked(k) => k,
            Shortfall::TooShort(_) => steps,
        };
        Error::NoMotionFound {
            reason: format!(
                "{FAILURE} {what} cannot keep the torque limits at {} % of the way, q = {} (the arm cannot be held or moved on there)",
                compact(100.0 * k as f64 * step),
                rounded(&at(k))
            ),
        }
    })?;
    let mut rows: Vec<Row> = Vec::with_capacity(2 * steps + 2);
    let mut t = 0.0;
    for j in 0..=steps {
        let q = at(j);
        let sd = profile.x[j].sqrt();
        let before = j.checked_sub(1).map(|k| profile.u[k]);
        let after = profile.u.get(j).copied();
        let mut last_u = None;
        for u in [before, after].into_iter().flatten() {
            if last_u == Some(u) {
                continue;
            }
            last_u = Some(u);
            rows.push(Row {
                t,
                q: q.clone(),
                qd: dq.iter().map(|d| d * sd).collect(),
                qdd: dq.iter().map(|d| d * u).collect(),
            });
        }
        if j < steps {
            t += 2.0 * step / (sd + profile.x[j + 1].sqrt());
        }
    }
    Ok(rows)
}

/// The written sample of a transfer row: the hand where q puts it, at the arc length and eta of
/// the path's sample `end` it joins, not moving along the path (sd = sdd = 0).
fn sample<const N: usize, T: ArmTask<N>>(task: &T, model: &CheckedModel, row: Row, end: &Sample) -> Sample {
    let tau = model.torques(&row.q, &row.qd, &row.qdd);
    let hand = model.hand(&row.q).unwrap_or([f64::NAN; 3]);
    let (s, eta) = (end.s, end.eta);
    Sample {
        t: row.t,
        s,
        sd: Some(0.0),
        sdd: Some(0.0),
        x: hand[0],
        y: hand[1],
        z: end.z.map(|_| hand[2]),
        orientation: task.tool_orientation(&row.q, None),
        eta,
        rv: 0.0,
        ra: 0.0,
        ra_min: 0.0,
        ra_max: 0.0,
        q: row.q,
        qd: row.qd,
        qdd: row.qdd,
        tau,
    }
}

/// Shifts every sample's joint i by the whole turns that bring the first sample's nearest
/// `start`, where the angles are known only up to whole turns and the shift keeps the motion
/// inside the joint's position limits.
fn turn_towards(samples: &mut [Sample], start: &[f64], limits: &[JointLimits]) {
    let Some(first) = samples.first() else { return };
    let tau = std::f64::consts::TAU;
    let shifts: Vec<f64> = (0..start.len())
        .map(|i| {
            let shift = tau * ((start[i] - first.q[i]) / tau).round();
            let inside = samples.iter().all(|x| limits[i].admits_position(x.q[i] + shift));
            if inside { shift } else { 0.0 }
        })
        .collect();
    for sample in samples.iter_mut() {
        for (qi, shift) in sample.q.iter_mut().zip(&shifts) {
            *qi += shift;
        }
    }
}

/// The motion from rest to rest with its transfers from `run.start` and to `run.end` added; the
/// run's times with the transfers' intervals and the seam interval shifted by the first.
pub fn add_transfers<const N: usize, T: ArmTask<N>>(
    task: &T,
    scenario: &Scenario,
    mut samples: Vec<Sample>,
    mut times: RunTimes,
) -> Result<(Vec<Sample>, RunTimes)> {
    let run = &scenario.run;
    if run.start.is_none() && run.end.is_none() {
        return Ok((samples, times));
    }
    let limits = task.limits();
    if let Some(start) = &run.start
        && task.angles_up_to_turns()
    {
        turn_towards(&mut samples, start, limits);
    }
    let (Some(first), Some(last)) = (samples.first().cloned(), samples.last().cloned()) else {
        return Err(Error::NoMotionFound {
            reason: "the motion from rest to rest has no samples".to_string(),
        });
    };
    let model = CheckedModel::of(scenario)?;
    let collision = Model::of(scenario)?.filter(|m| !m.is_empty());
    let reserve = 0.25 * scenario.planner.certificate.tolerance;
    let mut out = Vec::with_capacity(samples.len());
    let mut shift = 0.0;
    if let Some(start) = &run.start {
        let rows = transfer(
            &model,
            collision.as_ref(),
            limits,
            (start, &first.q),
            reserve,
            "transfer from run.start to the run-in's start",
        )?;
        shift = rows.last().map_or(0.0, |r| r.t);
        times.transfer_in = (!rows.is_empty()).then_some([0.0, shift]);
        out.extend(rows.into_iter().map(|r| sample(task, &model, r, &first)));
    }
    let t_end = last.t + shift;
    out.extend(samples.into_iter().map(|mut x| {
        x.t += shift;
        x
    }));
    if let Some(end) = &run.end {
        let rows = transfer(
            &model,
            collision.as_ref(),
            limits,
            (&last.q, end),
            reserve,
            "transfer from the run-out's end to run.end",
        )?;
        if let Some(r) = rows.last() {
            times.transfer_out = Some([t_end, t_end + r.t]);
        }
        out.extend(rows.into_iter().map(|mut r| {
            r.t += t_end;
            sample(task, &model, r, &last)
        }));
    }
    continuous_orientation(&mut out);
    times.seam_interval = [times.seam_interval[0] + shift, times.seam_interval[1] + shift];
    times.duration = out.last().map_or(0.0, |x| x.t);
    Ok((out, times))
}

/// The tool quaternions' signs: the first sample's with w >= 0, then continuous.
fn continuous_orientation(samples: &mut [Sample]) {
    let mut previous: Option<[f64; 4]> = None;
    for sample in samples.iter_mut() {
        let Some(o) = sample.orientation.as_mut() else {
            continue;
        };
        let flip = match previous {
            None => o[3] < 0.0,
            Some(p) => o.iter().zip(&p).map(|(a, b)| a * b).sum::<f64>() < 0.0,
        };
        if flip {
            o.iter_mut().for_each(|x| *x = -*x);
        }
        previous = Some(*o);
    }
}
