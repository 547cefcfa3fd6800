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
