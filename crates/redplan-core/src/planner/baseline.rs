//! The baselines a user compares against: the pseudo-inverse controller (the seed's k1 = 0) and a
//! constant hand orientation. Both are geometric (the joint path does not depend on the speed),
//! so their fastest speed follows from time scaling.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::motion::{Motion, RedundancyState};
use crate::planar::kinematics::Elbow;
use crate::planner::profile::{Checks, Orientation, Profile, TorqueModel, stage_knots};
use crate::planner::{Found, Progress};
use crate::scenario::{Scenario, orientation_grid};
use crate::task::ArmTask;
use crate::task::path::ArcLengthPath;

/// Orientations along the path: (s, eta, eta', eta'').
type GeometricStates = Vec<(f64, Orientation)>;

/// Golden-section iterations that refine the best grid orientation.
const REFINE_ITERATIONS: usize = 40;
/// The orientation grid and the golden-section search run on every SCREEN_DIVISOR-th path
/// sample (at least SCREEN_SAMPLES of them); the best few grid points and the refined orientation
/// are then judged on every sample, and only that full-resolution speed is reported.
const SCREEN_DIVISOR: usize = 4;
/// See [`SCREEN_DIVISOR`].
const SCREEN_SAMPLES: usize = 48;
/// Grid points of the screening judged on every sample: its ranking is nearly, not exactly, the
/// full resolution's.
const SCREEN_KEPT: usize = 8;

/// The path samples a screening looks at: a quarter of `samples`, unless that is too few.
fn screen_samples(samples: usize) -> usize {
    (samples / SCREEN_DIVISOR).max(SCREEN_SAMPLES).min(samples)
}

/// How [`best_orientation`] judges an orientation: `screen` cheaply (fewer samples) and `full`
/// on every sample.
struct Judges<S, F> {
    screen: S,
    full: F,
}

/// Best (speed, orientation) over the grid, refined by golden-section search in the neighbouring
/// cells: the grid and the golden section are screened, the best grid points and the refined
/// orientation judged in full, and the best full speed wins. Ties keep the first grid point, so
/// the result does not depend on thread count. Returns (speed, orientation, full evaluations).
fn best_orientation<S, F>(count: usize, judges: Judges<S, F>, progress: &dyn Progress) -> (f64, f64, usize)
where
    S: Fn(f64) -> f64 + Sync,
    F: Fn(f64) -> f64 + Sync,
{
    let Judges { screen, full } = judges;
    let grid: Vec<f64> = orientation_grid(count).collect();
    let screened: Vec<f64> = grid
        .par_iter()
        .map(|&eta| {
            let v = screen(eta);
            progress.advance(1);
            v
        })
        .collect();
    // The best few screened grid points (ties: the first), judged in full.
    let mut order: Vec<usize> = (0..grid.len()).collect();
    order.sort_by(|&i, &j| screened[j].total_cmp(&screened[i]).then(i.cmp(&j)));
    order.truncate(SCREEN_KEPT);
    let kept: Vec<(f64, f64)> = order.par_iter().map(|&i| (full(grid[i]), grid[i])).collect();
    let mut best = kept.iter().copied().fold(
        (f64::NEG_INFINITY, 0.0),
        |acc, x| if x.0 > acc.0 { x } else { acc },
    );
    let cell = std::f64::consts::TAU / count as f64;
    let (mut a, mut b) = (best.1 - cell, best.1 + cell);
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    let (mut c, mut d) = (b - phi * (b - a), a + phi * (b - a));
    let (mut fc, mut fd) = (screen(c), screen(d));
    for _ in 0..REFINE_ITERATIONS {
        if fc > fd {
            b = d;
            d = c;
            fd = fc;
            c = b - phi * (b - a);
            fc = screen(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + phi * (b - a);
            fd = screen(d);
        }
    }
    let refined = if fc > fd { c } else { d };
    let v = full(refined);
    if v > best.0 {
        best = (v, refined);
    }
    (best.0, best.1, kept.len() + 1)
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
    let screen_knots = stage_knots(path, screen_samples(settings.samples));
    let screen_checks = Checks::new(path, screen_knots.clone(), 1);
    for &elbow in branches {
        let speed_of = |eta: f64| checks.speed(&model, &Profile::constant(elbow, knots.clone(), eta));
        let (v, eta) = if task.redundancy() == 0 {
            rollouts += 1;
            (speed_of(0.0), 0.0)
        } else {
            let screen =
                |eta: f64| screen_checks.speed(&model, &Profile::constant(elbow, screen_knots.clone(), eta));
            let (v, eta, full) = best_orientation(
                eta_count,
                Judges {
                    screen,
                    full: speed_of,
                },
                progress,
            );
            rollouts += (eta_count + 2 * REFINE_ITERATIONS + 2 + full) as u64;
            (v, eta)
        };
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

/// The fastest speed of a motion through geometric states, in closed form (each state's limits
/// bound v^2, as [`Checks::speed`] does); 0 when it breaks a limit at any speed.
fn states_speed<const N: usize, T: ArmTask<N>>(
    model: &TorqueModel<N, T>,
    states: &[(f64, Orientation)],
    elbow: Elbow,
) -> f64 {
    let mut v2_max = f64::INFINITY;
    for (s, o) in states {
        match model.geometric_state(*s, o, elbow).and_then(|g| model.v2_max(&g)) {
            Some(v2) => v2_max = v2_max.min(v2),
            None => return 0.0,
        }
    }
    if v2_max.is_finite() { v2_max.sqrt() } else { 0.0 }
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
    let screen_knots = stage_knots(path, screen_samples(settings.samples));
    for &elbow in branches {
        let speed_on = |knots: &[f64], eta0: f64| {
            pseudo_inverse_states(&model, knots, elbow, eta0)
                .map_or(0.0, |st| states_speed(&model, &st, elbow))
        };
        let judges = Judges {
            screen: |eta0| speed_on(&screen_knots, eta0),
            full: |eta0| speed_on(&knots, eta0),
        };
        let (v, eta0, full) = best_orientation(settings.eta_count, judges, progress);
        rollouts += (settings.eta_count + 2 * REFINE_ITERATIONS + 2 + full) as u64;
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

#[cfg(test)]
#[allow(clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use crate::planner::profile::fastest_by_bisection;
    use crate::task::PreparedTask;

    /// The paper's arm and circle, with gravity when asked, as a prepared 3-link task.
    fn default_task(
        gravity: f64,
    ) -> (
        Scenario,
        crate::task::PreparedTask,
        crate::task::path::ScenarioPath,
    ) {
        let mut s = Scenario::paper();
        s.arm.planar_mut().expect("a planar arm").gravity = gravity;
        let (task, path) = crate::task::prepare(&s).expect("task");
        (s, task, path)
    }

    /// With gravity the torques are not v^2 times those at unit speed; the closed-form speed of a
    /// pseudo-inverse motion is still the one a bisection on its worst ratio finds.
    #[test]
    fn the_closed_form_speed_of_states_is_the_bisection_speed() {
        let (s, task, path) = default_task(9.81);
        let PreparedTask::Planar3(task) = task else {
            panic!("the paper's arm is a 3-link task")
        };
        let model = TorqueModel::new(&task, &path);
        assert!(!model.homogeneous);
        let knots = stage_knots(&path, s.planner.baseline.samples);
        let mut compared = 0;
        for eta0 in [-2.0, -0.5, 0.4, 1.3, 2.7] {
            let Some(states) = pseudo_inverse_states(&model, &knots, Elbow::Positive, eta0) else {
                continue;
            };
            let closed = states_speed(&model, &states, Elbow::Positive);
            let g: Vec<_> = states
                .iter()
                .map(|(s, o)| model.geometric_state(*s, o, Elbow::Positive).expect("in reach"))
                .collect();
            let bisected = fastest_by_bisection(|v| g.iter().map(|x| model.ratio(x, v)).fold(0.0, f64::max));
            assert!(closed > 0.0);
            assert!(
                (closed - bisected).abs() <= 1e-6 * bisected,
                "closed form {closed}, bisection {bisected}"
            );
            compared += 1;
        }
        assert!(compared >= 3, "{compared} start orientations in reach");
    }

    /// Screening on a quarter of the samples loses nothing on the default: the pseudo-inverse
    /// planner is at least as fast as the best of its whole grid judged on every sample.
    #[test]
    #[cfg_attr(debug_assertions, ignore = "seconds unoptimised: run with --release")]
    fn the_screened_pseudo_inverse_is_no_slower_than_the_full_grid() {
        let (s, task, path) = default_task(0.0);
        let PreparedTask::Planar3(task) = task else {
            panic!("the paper's arm is a 3-link task")
        };
        let model = TorqueModel::new(&task, &path);
        let knots = stage_knots(&path, s.planner.baseline.samples);
        let full_grid = task
            .branches()
            .iter()
            .flat_map(|&elbow| orientation_grid(s.planner.baseline.eta_count).map(move |eta0| (elbow, eta0)))
            .collect::<Vec<_>>()
            .par_iter()
            .map(|&(elbow, eta0)| {
                pseudo_inverse_states(&model, &knots, elbow, eta0)
                    .map_or(0.0, |st| states_speed(&model, &st, elbow))
            })
            .reduce(|| 0.0, f64::max);
        let found = pseudo_inverse(&task, &s, &path, &crate::planner::NoProgress).expect("pinv motion");
        let speed = found.candidates[0].speed;
        assert!(full_grid > 0.0);
        assert!(
            speed >= full_grid * (1.0 - 1e-9),
            "screened {speed} < full grid {full_grid}"
        );
    }
}
