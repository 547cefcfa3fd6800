//! The baselines a user compares against: the pseudo-inverse controller (the seed's k1 = 0) and a
//! constant hand orientation. Both are geometric (the joint path does not depend on the speed),
//! so their fastest speed follows from time scaling.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::kinematics::Elbow;
use crate::motion::{Motion, RedundancyState};
use crate::path::ArcLengthPath;
use crate::planner::profile::{Checks, Orientation, Profile, TorqueModel, stage_knots};
use crate::planner::{Found, Progress};
use crate::scenario::{Scenario, orientation_grid};
use crate::task::ArmTask;

/// Orientations along the path: (s, eta, eta', eta'').
type GeometricStates = Vec<(f64, Orientation)>;

/// Golden-section iterations that refine the best grid orientation.
const REFINE_ITERATIONS: usize = 40;

/// Best (speed, orientation) over the grid, refined by golden-section search in the neighbouring
/// cells. Ties keep the first grid point, so the result does not depend on thread count.
fn best_orientation(
    count: usize,
    speed_of: impl Fn(f64) -> f64 + Sync,
    progress: &dyn Progress,
) -> (f64, f64) {
    let grid: Vec<f64> = orientation_grid(count).collect();
    let speeds: Vec<f64> = grid
        .par_iter()
        .map(|&eta| {
            let v = speed_of(eta);
            progress.advance(1);
            v
        })
        .collect();
    let (best, _) =
        speeds.iter().enumerate().fold(
            (0, f64::NEG_INFINITY),
            |(bi, bv), (i, &v)| {
                if v > bv { (i, v) } else { (bi, bv) }
            },
        );
    let cell = std::f64::consts::TAU / count as f64;
    let (mut a, mut b) = (grid[best] - cell, grid[best] + cell);
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    let (mut c, mut d) = (b - phi * (b - a), a + phi * (b - a));
    let (mut fc, mut fd) = (speed_of(c), speed_of(d));
    for _ in 0..REFINE_ITERATIONS {
        if fc > fd {
            b = d;
            d = c;
            fd = fc;
            c = b - phi * (b - a);
            fc = speed_of(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + phi * (b - a);
            fd = speed_of(d);
        }
    }
    [(speeds[best], grid[best]), (fc, c), (fd, d)]
        .into_iter()
        .fold(
            (f64::NEG_INFINITY, 0.0),
            |acc, x| if x.0 > acc.0 { x } else { acc },
        )
}

/// The best constant hand orientation over the task's branches. A task without redundancy has
/// one joint path per branch, whose fastest speed is time scaling alone.
pub fn fixed_orientation<const N: usize, T: ArmTask<N>>(
    task: &T,
    scenario: &Scenario,
    path: &dyn ArcLengthPath,
    progress: &dyn Progress,
) -> Result<Found> {
    let model = TorqueModel::new(task, path);
    let settings = &scenario.planner.baseline;
    let knots = stage_knots(path, settings.samples);
    let branches = task.branches();
    let eta_count = if task.redundancy() == 0 {
        1
    } else {
        settings.eta_count
    };
    progress.phase("fixed orientation", (eta_count * branches.len()) as u64);
    let mut best: Option<(f64, Profile)> = None;
    let mut rollouts = 0;
    // Each sample's state once, its speed bound in closed form (not a bisection re-solving the
    // kinematics at every trial speed: a spatial pose is a Newton solve).
    let checks = Checks::new(path, knots.clone(), 1);
    for &elbow in branches {
        let speed_of = |eta: f64| checks.speed(&model, &Profile::constant(elbow, knots.clone(), eta));
        let (v, eta) = if task.redundancy() == 0 {
            (speed_of(0.0), 0.0)
        } else {
            rollouts += (2 * REFINE_ITERATIONS + 2) as u64;
            best_orientation(eta_count, speed_of, progress)
        };
        rollouts += eta_count as u64;
        if v > 0.0 && best.as_ref().is_none_or(|(bv, _)| v > *bv) {
            best = Some((v, Profile::constant(elbow, knots.clone(), eta)));
        }
    }
    let (v, profile) = best.ok_or_else(|| Error::NoMotionFound {
        reason: "no constant hand orientation keeps the arm within reach and the torques within limits at any speed".to_string(),
    })?;
    Ok(Found {
        candidates: vec![profile.to_motion(v, 3)],
        rollouts,
        resolution: String::new(),
    })
}

/// The pseudo-inverse motion from one initial orientation: q' = J+ f', so
/// eta' = sum(J+ f'), integrated along s; `None` where it leaves the arm's reach.
/// At a path joint the curvature jumps, and the state appears twice: left and right limits.
pub fn pseudo_inverse_states<const N: usize, T: ArmTask<N>>(
    model: &TorqueModel<N, T>,
    knots: &[f64],
    elbow: Elbow,
    eta0: f64,
) -> Option<Vec<(f64, Orientation)>> {
    // The pseudo-inverse joint rates J+ f' are the component of any solution orthogonal to U;
    // eta' is what they do to eta, read off the eta column (qd = qd_0 + eta_column eta').
    let task = model.task;
    let rate = |s: f64, eta: f64| -> Option<f64> {
        let point = model.path.at(s);
        let pose = task.pose(s, &point, eta, elbow)?;
        let any = task.joint_rates(&pose, &point, 1.0, 0.0);
        let u = pose.null;
        Some(-u.dot(&any) / u.dot(&pose.eta_column))
    };
    let (es, ee) = (1e-7 * model.path.length(), 1e-6);
    // eta'' = d/ds eta'(s, eta(s)) along the solution, by differences over [s + lo, s + hi].
    let ddeta = |s: f64, eta: f64, deta: f64, lo: f64, hi: f64| -> Option<f64> {
        let d_ds = (rate(s + hi, eta)? - rate(s + lo, eta)?) / (hi - lo);
        let d_deta = (rate(s, eta + ee)? - rate(s, eta - ee)?) / (2.0 * ee);
        Some(d_ds + d_deta * deta)
    };
    let joints = model.path.joints();
    let mut out = Vec::with_capacity(knots.len() + joints.len());
    let mut eta = eta0;
    for (k, &s) in knots.iter().enumerate() {
        let deta = rate(s, eta)?;
        let (lo, hi) = match k {
            0 => (0.0, es),
            _ if k == knots.len() - 1 => (-es, 0.0),
            _ => (-es, es),
        };
        if joints.iter().any(|j| (j - s).abs() < 1e-12 * model.path.length()) {
            out.push((
                s,
                Orientation {
                    eta,
                    deta,
                    ddeta: ddeta(s, eta, deta, -es, -es / 2.0)?,
                },
            ));
            out.push((
                s,
                Orientation {
                    eta,
                    deta,
                    ddeta: ddeta(s, eta, deta, es / 2.0, es)?,
                },
            ));
        } else {
            out.push((
                s,
                Orientation {
                    eta,
                    deta,
                    ddeta: ddeta(s, eta, deta, lo, hi)?,
                },
            ));
        }
        if let Some(&next) = knots.get(k + 1) {
            // Classical Runge-Kutta over the stage.
            let h = next - s;
            let k1 = deta;
            let k2 = rate(s + h / 2.0, eta + h / 2.0 * k1)?;
            let k3 = rate(s + h / 2.0, eta + h / 2.0 * k2)?;
            let k4 = rate(next, eta + h * k3)?;
            eta += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
    }
    Some(out)
}

fn states_speed<const N: usize, T: ArmTask<N>>(
    model: &TorqueModel<N, T>,
    states: &[(f64, Orientation)],
    elbow: Elbow,
) -> f64 {
    let geometric: Option<Vec<_>> = states
        .iter()
        .map(|(s, o)| model.geometric_state(*s, o, elbow))
        .collect();
    match geometric {
        Some(g) => model.fastest_speed(|v| g.iter().map(|x| model.ratio(x, v)).fold(0.0, f64::max)),
        None => 0.0,
    }
}

/// The pseudo-inverse controller from the best initial orientation over the task's branches.
pub fn pseudo_inverse<const N: usize, T: ArmTask<N>>(
    task: &T,
    scenario: &Scenario,
    path: &dyn ArcLengthPath,
    progress: &dyn Progress,
) -> Result<Found> {
    if task.redundancy() == 0 {
        // No null space: the pseudo-inverse motion is the task's only motion.
        return fixed_orientation(task, scenario, path, progress);
    }
    let model = TorqueModel::new(task, path);
    let settings = &scenario.planner.baseline;
    let knots = stage_knots(path, settings.samples);
    let branches = task.branches();
    progress.phase("pseudo-inverse", (settings.eta_count * branches.len()) as u64);
    let mut best: Option<(f64, Elbow, GeometricStates)> = None;
    let mut rollouts = 0;
    for &elbow in branches {
        let speed_of = |eta0: f64| {
            pseudo_inverse_states(&model, &knots, elbow, eta0)
                .map_or(0.0, |st| states_speed(&model, &st, elbow))
        };
        let (v, eta0) = best_orientation(settings.eta_count, speed_of, progress);
        rollouts += (settings.eta_count + 2 * REFINE_ITERATIONS + 2) as u64;
        if v > 0.0
            && best.as_ref().is_none_or(|(bv, _, _)| v > *bv)
            && let Some(states) = pseudo_inverse_states(&model, &knots, elbow, eta0)
        {
            best = Some((v, elbow, states));
        }
    }
    let (v, elbow, states) = best.ok_or_else(|| Error::NoMotionFound {
        reason: "the pseudo-inverse motion leaves the arm's reach or exceeds the torque limits from every initial orientation".to_string(),
    })?;
    Ok(Found {
        candidates: vec![states_motion(&states, elbow, v)],
        rollouts,
        resolution: String::new(),
    })
}

/// A motion through geometric states, split into smooth pieces at the path's joints.
/// A repeated s starts a new piece.
pub fn states_motion(states: &[(f64, Orientation)], elbow: Elbow, v: f64) -> Motion {
    let mut pieces: Vec<Vec<RedundancyState>> = vec![Vec::new()];
    for (s, o) in states {
        let state = o.at_speed(*s, v);
        let current = pieces.len() - 1;
        if pieces[current].last().is_some_and(|prev| prev.s == *s) {
            pieces.push(vec![state]);
        } else {
            pieces[current].push(state);
        }
    }
    Motion {
        speed: v,
        elbow,
        pieces,
    }
}
