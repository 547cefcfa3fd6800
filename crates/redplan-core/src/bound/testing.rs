//! What the bound's tests share: random numbers, the eta'' the planners' own model admits at a
//! point (what every enclosure must hold), and a wrong model (what the checks must catch).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use super::interval::Interval;
use super::model::ArmModel;
use super::problem::{Limits, Problem};
use crate::planar::kinematics::Elbow;
use crate::planar::path::Path;
use crate::planner::profile::{Orientation, TorqueModel};
use crate::scenario::Scenario;
use crate::task::PlanarTask;

/// The proof's problem of a (planar 3-link) scenario on `path`.
pub(crate) fn problem_of<'a>(scenario: &Scenario, path: &'a Path) -> Problem<'a> {
    Problem {
        arm: ArmModel::new(scenario.arm.planar().expect("a planar arm")).unwrap(),
        limits: Limits::of(scenario.arm.planar().expect("a planar arm")),
        path,
        columns: Default::default(),
    }
}

/// The planners' task of a (planar 3-link) scenario on `path`, both elbow branches.
pub(crate) fn planar_task(scenario: &Scenario, path: &Path) -> PlanarTask<3> {
    PlanarTask::<3>::new(
        scenario.arm.planar().expect("a planar arm"),
        &scenario.task,
        path,
        &Elbow::BOTH,
    )
    .unwrap()
}

/// The elbow branch of random trial `trial`: the two branches in turn.
pub(crate) fn alternate_elbow(trial: usize) -> Elbow {
    if trial.is_multiple_of(2) {
        Elbow::Positive
    } else {
        Elbow::Negative
    }
}

/// The next number of a 64-bit linear congruential generator, uniform in [0, 1).
pub(crate) fn lcg(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*state >> 11) as f64) / ((1u64 << 53) as f64)
}

/// The numbers of [`lcg`] from `seed`.
pub(crate) fn uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || lcg(&mut state)
}

/// The eta'' the planners' own model admits at the point z = (s, eta, eta') at hand speed v
/// (lo <= t0 + (t1 - t0) u <= hi for every joint, the joint rates within their limits);
/// `None` when none is, or the point has no configuration.
pub(crate) fn point_admitted(
    tm: &TorqueModel<3, PlanarTask<3>>,
    limits: &Limits,
    elbow: Elbow,
    z: [f64; 3],
    v: f64,
) -> Option<Interval> {
    let state = |ddeta: f64| {
        let o = Orientation {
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

/// A wrong model of `arm`: every mass and inertia `factor` times its own. Its enclosures hold the
/// torques of a heavier arm, not those of the arm, so a proof with it is no proof.
pub(crate) fn heavier(arm: ArmModel, factor: f64) -> ArmModel {
    ArmModel {
        m: arm.m.map(|m| m * factor),
        inertia: arm.inertia.map(|i| i * factor),
        ..arm
    }
}
