//! The prohibited area (the seed's eq. 13-16): at a given state, the torque limits bound the
//! redundant acceleration Ra to an interval [F, G]. The searches see only this interval, never the
//! torques, so a new limit plugs in here without touching them.

use nalgebra::Vector3;

use crate::arm::Arm;
use crate::dynamics::{inverse_dynamics_from_directions, link_directions};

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
}

/// Below this |c1_i| (N m per rad/s^2, relative to the joint's limit) joint i does not bound Ra.
const C1_NEGLIGIBLE: f64 = 1e-12;

/// F and G at joint state (q, qd) with `qdd_free` the joint acceleration at Ra = 0 and `null` the
/// unit null-space vector U: tau = c1 Ra + c2, c1 = M U, c2 = M qdd_free + H (+ gravity).
pub fn ra_bounds(
    arm: &Arm,
    q: &Vector3<f64>,
    qd: &Vector3<f64>,
    qdd_free: &Vector3<f64>,
    null: &Vector3<f64>,
) -> RaBounds {
    let mut dirs = [[0.0; 2]; 3];
    link_directions(q.as_slice(), &mut dirs);
    ra_bounds_from_directions(arm, &dirs, qd, qdd_free, null)
}

/// [`ra_bounds`] from the link directions of [`link_directions`].
pub fn ra_bounds_from_directions(
    arm: &Arm,
    dirs: &[[f64; 2]; 3],
    qd: &Vector3<f64>,
    qdd_free: &Vector3<f64>,
    null: &Vector3<f64>,
) -> RaBounds {
    let mut c1 = [0.0; 3];
    let mut c2 = [0.0; 3];
    // M U is the torque of qdd = U at rest without gravity.
    inverse_dynamics_from_directions(arm, 0.0, dirs, &[0.0; 3], null.as_slice(), &mut c1);
    let (qd, qdd_free) = (qd.as_slice(), qdd_free.as_slice());
    inverse_dynamics_from_directions(arm, arm.gravity, dirs, qd, qdd_free, &mut c2);
    let mut bounds = RaBounds {
        lower: f64::NEG_INFINITY,
        upper: f64::INFINITY,
        reachable: true,
        lower_joint: 0,
        upper_joint: 0,
    };
    for (i, link) in arm.links.iter().enumerate() {
        if let Some(vmax) = link.velocity_max
            && qd[i].abs() > vmax
        {
            bounds.reachable = false;
        }
        let scale = link.torque_max - link.torque_min;
        if c1[i].abs() <= C1_NEGLIGIBLE * scale {
            if c2[i] < link.torque_min || c2[i] > link.torque_max {
                bounds.reachable = false;
                bounds.lower_joint = i;
                bounds.upper_joint = i;
            }
            continue;
        }
        let a = (link.torque_min - c2[i]) / c1[i];
        let b = (link.torque_max - c2[i]) / c1[i];
        let (lo, hi) = if c1[i] > 0.0 { (a, b) } else { (b, a) };
        if lo > bounds.lower {
            bounds.lower = lo;
            bounds.lower_joint = i;
        }
        if hi < bounds.upper {
            bounds.upper = hi;
            bounds.upper_joint = i;
        }
    }
    bounds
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

/// Evaluates [`ra_bounds`] on a grid of (eta, Rv) at arc length `s` for a three-link arm.
pub fn configuration_slice(
    arm: &Arm,
    path: &crate::path::Path,
    elbow: crate::kinematics::Elbow,
    s: f64,
    speed: f64,
    eta: &[f64],
    rv: &[f64],
) -> Option<ConfigurationSlice> {
    use crate::kinematics::{Arm3, null_vector, pseudo_inverse};
    let arm3 = Arm3::new(arm)?;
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
        let pose = arm3.inverse_kinematics(point.position, e, elbow).and_then(|q| {
            let j = arm3.jacobian(&q);
            pseudo_inverse(&j).map(|jp| (q, jp, null_vector(&j)))
        });
        for &r in rv {
            match pose {
                Some((q, jp, null)) => {
                    let qd = jp * (point.tangent * speed) + null * r;
                    let qdd_free = jp * (point.curvature * (speed * speed) - arm3.jdot_qd(&q, &qd));
                    let b = ra_bounds(arm, &q, &qd, &qdd_free, &null);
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
    Some(slice)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use crate::dynamics::inverse_dynamics;
    use crate::kinematics::{Arm3, Elbow, null_vector, pseudo_inverse};
    use crate::path::{Path, PathSpec};

    /// A state on the paper's circle: (q, qd, qdd at Ra = 0, U).
    type State = (Vector3<f64>, Vector3<f64>, Vector3<f64>, Vector3<f64>);

    fn state(arm: &Arm, s: f64, eta: f64, rv: f64, speed: f64, elbow: Elbow) -> Option<State> {
        let arm3 = Arm3::new(arm)?;
        let path = Path::from_spec(&PathSpec::paper_circle(), "path").ok()?;
        let point = path.at(s);
        let q = arm3.inverse_kinematics(point.position, eta, elbow)?;
        let j = arm3.jacobian(&q);
        let jp = pseudo_inverse(&j)?;
        let null = null_vector(&j);
        let qd = jp * (point.tangent * speed) + null * rv;
        let qdd_free = jp * (point.curvature * (speed * speed) - arm3.jdot_qd(&q, &qd));
        Some((q, qd, qdd_free, null))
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
                        let b = ra_bounds(arm, &st.0, &st.1, &st.2, &st.3);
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
        let flat = ra_bounds(&Arm::paper(), &st.0, &st.1, &st.2, &st.3);
        let heavy = ra_bounds(&arm, &st.0, &st.1, &st.2, &st.3);
        assert!((flat.upper - heavy.upper).abs() > 1e-3 * flat.upper.abs());
    }

    #[test]
    fn a_joint_speed_beyond_its_limit_makes_the_state_prohibited() {
        let mut arm = Arm::paper();
        let st = state(&arm, 0.01, 0.5, 30.0, 0.4, Elbow::Positive).expect("state");
        assert!(ra_bounds(&arm, &st.0, &st.1, &st.2, &st.3).reachable);
        let fastest = st.1.amax();
        for link in &mut arm.links {
            link.velocity_max = Some(0.99 * fastest);
        }
        let b = ra_bounds(&arm, &st.0, &st.1, &st.2, &st.3);
        assert!(!b.reachable && b.is_prohibited() && b.margin() == f64::NEG_INFINITY);
    }
}
