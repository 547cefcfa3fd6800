//! The prohibited area (the seed's eq. 13-16): at a given state, the torque limits bound the
//! redundant acceleration Ra to an interval [F, G]. The searches see only this interval, never the
//! torques, so a new limit plugs in here without touching them.

use crate::error::{Error, Result};
use crate::planar::kinematics::Elbow;
use crate::planar::path::PathPoint;
use crate::task::path::ArcLengthPath;
use crate::task::{ArmTask, Joints, Pose, PreparedTask};

/// The admissible interval of Ra at one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RaBounds {
    /// F, the largest lower bound.
    pub lower: f64,
    /// G, the smallest upper bound.
    pub upper: f64,
    /// False when a joint that Ra cannot influence, or a joint speed, is already out of its limit.
    pub reachable: bool,
    /// Joint (0-based) whose limit gives F.
    pub lower_joint: usize,
    /// Joint (0-based) whose limit gives G.
    pub upper_joint: usize,
}

impl RaBounds {
    /// E = G - F, the seed's evaluation (eq. 22); negative inside the prohibited area.
    pub fn margin(&self) -> f64 {
        if self.reachable {
            self.upper - self.lower
        } else {
            f64::NEG_INFINITY
        }
    }

    /// True when the state is in the prohibited area (no Ra keeps every torque within limits).
    pub fn is_prohibited(&self) -> bool {
        !self.reachable || self.lower > self.upper
    }

    /// True when `ra` keeps every torque within its limit.
    pub fn admits(&self, ra: f64) -> bool {
        self.reachable && self.lower <= ra && ra <= self.upper
    }

    /// No bound (yet): every Ra admitted.
    pub fn unbounded() -> Self {
        RaBounds {
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            reachable: true,
            lower_joint: 0,
            upper_joint: 0,
        }
    }

    /// Intersects with joint `joint`'s admissible interval [lo, hi].
    fn narrow(&mut self, lo: f64, hi: f64, joint: usize) {
        if lo > self.lower {
            self.lower = lo;
            self.lower_joint = joint;
        }
        if hi < self.upper {
            self.upper = hi;
            self.upper_joint = joint;
        }
    }
}

/// Below this |c1_i| (N m per rad/s^2, relative to the joint's limit) joint i does not bound Ra.
const C1_NEGLIGIBLE: f64 = 1e-12;

/// F and G at joint rates `qd` with `qdd_free` the joint acceleration at Ra = 0 and U the pose's
/// unit null vector: tau = c1 Ra + c2, c1 = M U, c2 = M qdd_free + H (+ gravity).
pub fn ra_bounds<const N: usize, T: ArmTask<N>>(
    task: &T,
    pose: &Pose<N, T::Cache>,
    qd: &Joints<N>,
    qdd_free: &Joints<N>,
) -> RaBounds {
    if task.is_robust() {
        return robust_ra_bounds(task, pose, qd, qdd_free);
    }
    // M U is the torque of qdd = U at rest without gravity.
    let c1 = task.torques(pose, &Joints::<N>::zeros(), &pose.null, false);
    let c2 = task.torques(pose, qd, qdd_free, true);
    let mut bounds = RaBounds::unbounded();
    for (i, limit) in task.limits().iter().enumerate() {
        if let Some(vmax) = limit.velocity_max
            && qd[i].abs() > vmax
        {
            bounds.reachable = false;
        }
        let scale = limit.torque_max - limit.torque_min;
        if c1[i].abs() <= C1_NEGLIGIBLE * scale {
            if c2[i] < limit.torque_min || c2[i] > limit.torque_max {
                bounds.reachable = false;
                bounds.lower_joint = i;
                bounds.upper_joint = i;
            }
            continue;
        }
        let a = (limit.torque_min - c2[i]) / c1[i];
        let b = (limit.torque_max - c2[i]) / c1[i];
        let (lo, hi) = if c1[i] > 0.0 { (a, b) } else { (b, a) };
        bounds.narrow(lo, hi, i);
    }
    bounds
}

/// [`ra_bounds`] over the task's model-error box: with the regressor affine in Ra,
/// `Y(Ra) = Y(0, U) Ra + Y(qd, qdd_free)`, each joint's worst torque `c1 Ra + c2 +- sum_k
/// |p_k Ra + r_k|` is convex and piecewise linear in Ra, so the Ra that keep it within the limits
/// for every parameter of the box form an interval, found exactly at its kinks.
fn robust_ra_bounds<const N: usize, T: ArmTask<N>>(
    task: &T,
    pose: &Pose<N, T::Cache>,
    qd: &Joints<N>,
    qdd_free: &Joints<N>,
) -> RaBounds {
    let mut bounds = RaBounds::unbounded();
    let (Some(slope), Some(offset)) = (
        task.torque_spread(pose, &Joints::<N>::zeros(), &pose.null, false),
        task.torque_spread(pose, qd, qdd_free, true),
    ) else {
        bounds.reachable = false;
        return bounds;
    };
    let mut terms = [(0.0, 0.0); crate::planar::robust::MAX_PARAMS];
    for (i, limit) in task.limits().iter().enumerate() {
        if let Some(vmax) = limit.velocity_max
            && qd[i].abs() > vmax
        {
            bounds.reachable = false;
        }
        for (k, term) in terms.iter_mut().enumerate().take(slope.count) {
            *term = (slope.weighted[i][k], offset.weighted[i][k]);
        }
        match crate::planar::robust::robust_interval(
            slope.center[i],
            offset.center[i],
            &terms[..slope.count],
            limit.torque_min,
            limit.torque_max,
        ) {
            Some((lo, hi)) => bounds.narrow(lo, hi, i),
            None => {
                bounds.reachable = false;
                bounds.lower_joint = i;
                bounds.upper_joint = i;
            }
        }
    }
    bounds
}

/// The paper's decomposition at a pose (eq. 10-11): joint rates `J+ f' v + U Rv` and the
/// joint acceleration at Ra = 0, `J+ (f'' v^2 - Jdot qd)`, both from the task's own rates (the
/// minimum-norm part of any solution is its component orthogonal to U).
pub fn paper_decomposition<const N: usize, T: ArmTask<N>>(
    task: &T,
    pose: &Pose<N, T::Cache>,
    point: &PathPoint,
    speed: f64,
    rv: f64,
) -> (Joints<N>, Joints<N>) {
    let u = pose.null;
    let any = task.joint_rates(pose, point, speed, 0.0);
    let qd = any - u * u.dot(&any) + u * rv;
    let qdd = task.joint_accelerations(pose, point, speed, &qd, 0.0);
    (qd, qdd - u * u.dot(&qdd))
}

/// F and G over a grid of (eta, Rv) at one point of the path: the configuration space of the
/// seed's Fig. 4 at hand speed `speed`. Row-major `eta x rv`; NaN where the arm does not reach.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigurationSlice {
    /// Arc length of the slice (m).
    pub s: f64,
    /// Hand speed (m/s).
    pub speed: f64,
    /// Orientations (rad).
    pub eta: Vec<f64>,
    /// Redundant velocities (rad/s).
    pub rv: Vec<f64>,
    /// F per grid point, `eta.len() * rv.len()` values, eta-major.
    pub lower: Vec<f64>,
    /// G per grid point.
    pub upper: Vec<f64>,
    /// True where the state is prohibited (F > G, or out of reach).
    pub prohibited: Vec<bool>,
}

/// Evaluates [`ra_bounds`] on a grid of (eta, Rv) at arc length `s` of a task with one redundant
/// degree of freedom.
pub fn configuration_slice(
    task: &PreparedTask,
    path: &dyn ArcLengthPath,
    elbow: Elbow,
    s: f64,
    speed: f64,
    eta: &[f64],
    rv: &[f64],
) -> Result<ConfigurationSlice> {
    if task.redundancy() == 0 {
        return Err(Error::Unsupported {
            what: "the configuration space of a task without redundancy (there is no eta or Rv)".to_string(),
        });
    }
    Ok(crate::with_task!(task, t => slice_of(t, path, elbow, s, speed, eta, rv)))
}

fn slice_of<const N: usize, T: ArmTask<N>>(
    task: &T,
    path: &dyn ArcLengthPath,
    elbow: Elbow,
    s: f64,
    speed: f64,
    eta: &[f64],
    rv: &[f64],
) -> ConfigurationSlice {
    let point = path.at(s);
    let mut slice = ConfigurationSlice {
        s,
        speed,
        eta: eta.to_vec(),
        rv: rv.to_vec(),
        lower: Vec::with_capacity(eta.len() * rv.len()),
        upper: Vec::with_capacity(eta.len() * rv.len()),
        prohibited: Vec::with_capacity(eta.len() * rv.len()),
    };
    for &e in eta {
        let pose = task.pose(s, &point, e, elbow);
        for &r in rv {
            match &pose {
                Some(pose) => {
                    let (qd, qdd_free) = paper_decomposition(task, pose, &point, speed, r);
                    let b = ra_bounds(task, pose, &qd, &qdd_free);
                    slice.lower.push(b.lower);
                    slice.upper.push(b.upper);
                    slice.prohibited.push(b.is_prohibited());
                }
                None => {
                    slice.lower.push(f64::NAN);
                    slice.upper.push(f64::NAN);
                    slice.prohibited.push(true);
                }
            }
        }
    }
    slice
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use nalgebra::Vector3;

    use super::*;
    use crate::planar::arm::Arm;
    use crate::planar::dynamics::inverse_dynamics;
    use crate::planar::kinematics::{Arm3, null_vector, pseudo_inverse};
    use crate::scenario::PathSpec;
    use crate::scenario::TaskSpec;
    use crate::task::PlanarTask;

    /// A state on the paper's circle: (q, qd, qdd at Ra = 0, U).
    type State = (Vector3<f64>, Vector3<f64>, Vector3<f64>, Vector3<f64>);

    fn state(arm: &Arm, s: f64, eta: f64, rv: f64, speed: f64, elbow: Elbow) -> Option<State> {
        let arm3 = Arm3::new(arm)?;
        let path = PathSpec::paper_circle().build("path").ok()?;
        let point = path.at(s);
        let q = arm3.inverse_kinematics(point.position, eta, elbow)?;
        let j = arm3.jacobian(&q);
        let jp = pseudo_inverse(&j)?;
        let null = null_vector(&j);
        let qd = jp * (point.tangent * speed) + null * rv;
        let qdd_free = jp * (point.curvature * (speed * speed) - arm3.jdot_qd(&q, &qd));
        Some((q, qd, qdd_free, null))
    }

    /// F and G through the task seam at the state `st` (computed independently above) of arc
    /// length `s`, orientation `eta`.
    fn ra_bounds_at(arm: &Arm, s: f64, eta: f64, elbow: Elbow, st: &State) -> RaBounds {
        let path = PathSpec::paper_circle().build("path").expect("path");
        let task = PlanarTask::<3>::new(arm, &TaskSpec::Position, &path, &Elbow::BOTH).expect("task");
        let point = path.at(s);
        let pose = task.pose(s, &point, eta, elbow).expect("pose");
        assert!(
            (pose.null - st.3).norm() < 1e-12,
            "the seam's U is the cross product of J's rows"
        );
        ra_bounds(&task, &pose, &st.1, &st.2)
    }

    /// Torques by RNEA of the full acceleration qdd = qdd_free + U Ra.
    fn torques(arm: &Arm, st: &State, ra: f64) -> [f64; 3] {
        let (q, qd, qdd_free, null) = st;
        let qdd = qdd_free + null * ra;
        let mut tau = [0.0; 3];
        inverse_dynamics(arm, q.as_slice(), qd.as_slice(), qdd.as_slice(), &mut tau);
        tau
    }

    /// How far the worst joint is beyond its limit, as a fraction of the limit (<= 0 within).
    fn excess(arm: &Arm, tau: &[f64; 3]) -> f64 {
        arm.links
            .iter()
            .zip(tau)
            .map(|(l, &t)| l.torque_ratio(t) - 1.0)
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The joint torque `tau` sits on one of the joint's limits.
    fn on_limit(arm: &Arm, joint: usize, tau: f64) -> bool {
        let link = &arm.links[joint];
        let tol = 1e-9 * (link.torque_max - link.torque_min);
        (tau - link.torque_max).abs() < tol || (tau - link.torque_min).abs() < tol
    }

    fn check_states(arm: &Arm) -> (usize, usize) {
        let (mut open, mut prohibited) = (0, 0);
        let length = 2.0 * std::f64::consts::PI * 0.005;
        for elbow in Elbow::BOTH {
            for i in 0..12 {
                for j in 0..9 {
                    for speed in [0.05, 0.4, 1.2] {
                        let s = length * (i as f64 + 0.3) / 12.0;
                        let eta = -3.0 + 6.0 * (i as f64 * 0.37 + j as f64 / 9.0).fract();
                        let rv = -60.0 + 15.0 * j as f64;
                        let Some(st) = state(arm, s, eta, rv, speed, elbow) else {
                            continue;
                        };
                        let b = ra_bounds_at(arm, s, eta, elbow, &st);
                        assert!(b.reachable, "every joint of the paper arm is bound by Ra");
                        let what = format!("{elbow:?} s = {s} eta = {eta} rv = {rv} v = {speed}");
                        if b.is_prohibited() {
                            prohibited += 1;
                            // No Ra keeps every torque within its limits.
                            let mid = 0.5 * (b.lower + b.upper);
                            for ra in [b.lower, b.upper, mid, 2.0 * b.lower - mid, 2.0 * b.upper - mid] {
                                assert!(
                                    excess(arm, &torques(arm, &st, ra)) > 0.0,
                                    "{what}: Ra = {ra} is admissible inside the prohibited area"
                                );
                            }
                            continue;
                        }
                        open += 1;
                        let delta = 1e-6 * (b.upper - b.lower).max(b.upper.abs().max(b.lower.abs())).max(1.0);
                        for (ra, joint, beyond) in [
                            (b.upper, b.upper_joint, b.upper + delta),
                            (b.lower, b.lower_joint, b.lower - delta),
                        ] {
                            let tau = torques(arm, &st, ra);
                            assert!(
                                on_limit(arm, joint, tau[joint]),
                                "{what}: at Ra = {ra} joint {joint} has tau = {} (limits {} {})",
                                tau[joint],
                                arm.links[joint].torque_min,
                                arm.links[joint].torque_max
                            );
                            assert!(
                                excess(arm, &tau) < 1e-9,
                                "{what}: at Ra = {ra} a limit is exceeded: {tau:?}"
                            );
                            let tau = torques(arm, &st, beyond);
                            assert!(
                                excess(arm, &tau) > 0.0,
                                "{what}: at Ra = {beyond}, beyond the bound {ra}, no limit is exceeded: {tau:?}"
                            );
                        }
                        assert!(b.admits(0.5 * (b.lower + b.upper)));
                        assert!(!b.admits(b.upper + delta) && !b.admits(b.lower - delta));
                        assert!(b.margin() >= 0.0);
                    }
                }
            }
        }
        (open, prohibited)
    }

    #[test]
    fn at_f_and_g_the_binding_joint_is_on_its_limit_and_beyond_them_a_limit_is_exceeded() {
        let (open, prohibited) = check_states(&Arm::paper());
        assert!(open > 100, "only {open} open states");
        assert!(prohibited > 10, "only {prohibited} prohibited states");
    }

    #[test]
    fn bounds_account_for_gravity() {
        let mut arm = Arm::paper();
        arm.gravity = 9.81;
        let (open, _) = check_states(&arm);
        assert!(open > 100, "only {open} open states");
        // Gravity moves the bounds of a state at rest.
        let st = state(&Arm::paper(), 0.01, 0.5, 0.0, 0.05, Elbow::Positive).expect("state");
        let flat = ra_bounds_at(&Arm::paper(), 0.01, 0.5, Elbow::Positive, &st);
        let heavy = ra_bounds_at(&arm, 0.01, 0.5, Elbow::Positive, &st);
        assert!((flat.upper - heavy.upper).abs() > 1e-3 * flat.upper.abs());
    }

    #[test]
    fn a_joint_speed_beyond_its_limit_makes_the_state_prohibited() {
        let mut arm = Arm::paper();
        let st = state(&arm, 0.01, 0.5, 30.0, 0.4, Elbow::Positive).expect("state");
        assert!(ra_bounds_at(&arm, 0.01, 0.5, Elbow::Positive, &st).reachable);
        let fastest = st.1.amax();
        for link in &mut arm.links {
            link.velocity_max = Some(0.99 * fastest);
        }
        let b = ra_bounds_at(&arm, 0.01, 0.5, Elbow::Positive, &st);
        assert!(!b.reachable && b.is_prohibited() && b.margin() == f64::NEG_INFINITY);
    }

    #[test]
    fn robust_bounds_put_the_worst_corner_of_the_box_on_the_limit() {
        use crate::planar::robust::{MAX_PARAMS, ModelError, ParameterBox, planar_regressor};
        let arm = Arm::paper();
        let error = ModelError::uniform(0.05);
        let bx = ParameterBox::of_arm(&arm, &error).expect("box");
        let path = PathSpec::paper_circle().build("path").expect("path");
        let mut task = PlanarTask::<3>::new(&arm, &TaskSpec::Position, &path, &Elbow::BOTH).expect("task");
        task.apply_torque_settings(0.0, Some(&error)).expect("robust");
        // The extreme torque of joint i over every corner of the box at Ra, by brute force.
        let extremes = |st: &State, ra: f64, i: usize| {
            let qdd = st.2 + st.3 * ra;
            let mut rows = [[0.0; MAX_PARAMS]; 3];
            planar_regressor(
                &arm,
                st.0.as_slice(),
                st.1.as_slice(),
                qdd.as_slice(),
                false,
                &mut rows,
            );
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for corner in 0..1u32 << bx.len() {
                let tau: f64 = (0..bx.len())
                    .map(|k| {
                        let sign = if corner >> k & 1 == 1 { 1.0 } else { -1.0 };
                        rows[i][k] * (bx.center[k] + sign * bx.half_width[k])
                    })
                    .sum();
                lo = lo.min(tau);
                hi = hi.max(tau);
            }
            (lo, hi)
        };
        let mut open = 0;
        let length = 2.0 * std::f64::consts::PI * 0.005;
        for i in 0..10 {
            for j in 0..6 {
                let (s, eta, rv) = (
                    length * (i as f64 + 0.3) / 10.0,
                    -3.0 + 0.6 * i as f64 + 0.1 * j as f64,
                    -40.0 + 16.0 * j as f64,
                );
                let Some(st) = state(&arm, s, eta, rv, 0.3, Elbow::Positive) else {
                    continue;
                };
                let point = path.at(s);
                let pose = task.pose(s, &point, eta, Elbow::Positive).expect("pose");
                let b = ra_bounds(&task, &pose, &st.1, &st.2);
                let nominal = ra_bounds_at(&arm, s, eta, Elbow::Positive, &st);
                if b.is_prohibited() {
                    continue;
                }
                open += 1;
                assert!(
                    b.lower >= nominal.lower && b.upper <= nominal.upper,
                    "the robust interval is inside the nominal one"
                );
                let delta = 1e-6 * (b.upper - b.lower).max(1.0);
                for (ra, joint, beyond) in [
                    (b.upper, b.upper_joint, b.upper + delta),
                    (b.lower, b.lower_joint, b.lower - delta),
                ] {
                    let limit = &arm.links[joint];
                    let (lo, hi) = extremes(&st, ra, joint);
                    let tol = 1e-9 * (limit.torque_max - limit.torque_min);
                    assert!(
                        (hi - limit.torque_max).abs() < tol || (lo - limit.torque_min).abs() < tol,
                        "joint {joint} at Ra = {ra}: [{lo}, {hi}] does not touch its limits"
                    );
                    for k in 0..3 {
                        let (lo, hi) = extremes(&st, ra, k);
                        assert!(lo >= arm.links[k].torque_min - tol && hi <= arm.links[k].torque_max + tol);
                    }
                    let (lo, hi) = extremes(&st, beyond, joint);
                    assert!(
                        lo < limit.torque_min || hi > limit.torque_max,
                        "beyond the bound the box stays within"
                    );
                }
            }
        }
        assert!(open > 20, "only {open} open states");
    }
}
