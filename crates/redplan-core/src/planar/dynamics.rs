//! Inverse dynamics of the planar chain by the recursive Newton-Euler algorithm.
//!
//! Angles are relative (q_i is link i against link i-1); the absolute angle of link i is
//! theta_i = q_1 + ... + q_i. Gravity, when the arm has it, acts along -y and is modelled as an
//! upward acceleration of the base.

use crate::planar::arm::Arm;

/// Joint torques `tau = M(q) qdd + H(q, qd) + g(q)` for any number of links.
///
/// `tau` must have the arm's length; no allocation happens here (this is the planners' hot path).
pub fn inverse_dynamics(arm: &Arm, q: &[f64], qd: &[f64], qdd: &[f64], tau: &mut [f64]) {
    rnea(arm, arm.gravity, q, qd, qdd, tau);
}

/// [`inverse_dynamics`] with gravity switched off, whatever the arm says: `M(q) qdd + H(q, qd)`.
pub fn inverse_dynamics_no_gravity(arm: &Arm, q: &[f64], qd: &[f64], qdd: &[f64], tau: &mut [f64]) {
    rnea(arm, 0.0, q, qd, qdd, tau);
}

/// Largest chain the stack buffers hold; longer chains fall back to the heap.
const STACK_LINKS: usize = 8;

/// Unit directions (cos theta_i, sin theta_i) of the links, theta_i = q_1 + ... + q_i.
pub fn link_directions(q: &[f64], dirs: &mut [[f64; 2]]) {
    let mut theta = 0.0;
    for (qi, d) in q.iter().zip(dirs.iter_mut()) {
        theta += qi;
        let (sin, cos) = theta.sin_cos();
        *d = [cos, sin];
    }
}

fn rnea(arm: &Arm, gravity: f64, q: &[f64], qd: &[f64], qdd: &[f64], tau: &mut [f64]) {
    let n = arm.links.len();
    if n <= STACK_LINKS {
        let mut dirs = [[0.0; 2]; STACK_LINKS];
        link_directions(q, &mut dirs[..n]);
        inverse_dynamics_from_directions(arm, gravity, &dirs[..n], qd, qdd, tau);
    } else {
        let mut dirs = vec![[0.0; 2]; n];
        link_directions(q, &mut dirs);
        inverse_dynamics_from_directions(arm, gravity, &dirs, qd, qdd, tau);
    }
}

/// RNEA from the link directions of [`link_directions`], for callers that already have them
/// (the planners evaluate several torques at one configuration). `gravity` acts along -y.
pub fn inverse_dynamics_from_directions(
    arm: &Arm,
    gravity: f64,
    dirs: &[[f64; 2]],
    qd: &[f64],
    qdd: &[f64],
    tau: &mut [f64],
) {
    let n = arm.links.len();
    if n <= STACK_LINKS {
        let mut com_acc = [[0.0; 2]; STACK_LINKS];
        let mut alphas = [0.0; STACK_LINKS];
        rnea_passes(
            arm,
            gravity,
            dirs,
            qd,
            qdd,
            tau,
            &mut com_acc[..n],
            &mut alphas[..n],
        );
    } else {
        let mut com_acc = vec![[0.0; 2]; n];
        let mut alphas = vec![0.0; n];
        rnea_passes(arm, gravity, dirs, qd, qdd, tau, &mut com_acc, &mut alphas);
    }
}

#[allow(clippy::too_many_arguments)]
fn rnea_passes(
    arm: &Arm,
    gravity: f64,
    dirs: &[[f64; 2]],
    qd: &[f64],
    qdd: &[f64],
    tau: &mut [f64],
    com_acc: &mut [[f64; 2]],
    alphas: &mut [f64],
) {
    let n = arm.links.len();
    // Forward pass: angular accelerations and centre-of-mass accelerations.
    let (mut omega, mut alpha) = (0.0, 0.0);
    let mut joint_acc = [0.0, gravity];
    for i in 0..n {
        omega += qd[i];
        alpha += qdd[i];
        let e = dirs[i];
        let perp = [-e[1], e[0]];
        let link = &arm.links[i];
        let w2 = omega * omega;
        let rel = [alpha * perp[0] - w2 * e[0], alpha * perp[1] - w2 * e[1]];
        com_acc[i] = [joint_acc[0] + link.com * rel[0], joint_acc[1] + link.com * rel[1]];
        joint_acc = [
            joint_acc[0] + link.length * rel[0],
            joint_acc[1] + link.length * rel[1],
        ];
        alphas[i] = alpha;
    }
    // Backward pass: force f from the previous link and the joint torque, from the hand inwards.
    let mut force = [0.0, 0.0];
    let mut torque = 0.0;
    for i in (0..n).rev() {
        let link = &arm.links[i];
        let e = dirs[i];
        let inertial = [link.mass * com_acc[i][0], link.mass * com_acc[i][1]];
        // Moments about joint i: the link's own inertia, its inertial force at the centre of mass,
        // and the force the outer link exerts at joint i+1.
        torque += link.inertia * alphas[i] + link.com * cross(e, inertial) + link.length * cross(e, force);
        force = [force[0] + inertial[0], force[1] + inertial[1]];
        tau[i] = torque;
    }
}

#[inline]
fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

/// The joint-space inertia matrix, row-major n x n: column j is the torque for qdd = e_j at rest.
pub fn mass_matrix(arm: &Arm, q: &[f64]) -> Vec<f64> {
    let n = arm.dof();
    let zero = vec![0.0; n];
    let mut unit = vec![0.0; n];
    let mut column = vec![0.0; n];
    let mut m = vec![0.0; n * n];
    for j in 0..n {
        unit.iter_mut().for_each(|u| *u = 0.0);
        unit[j] = 1.0;
        inverse_dynamics_no_gravity(arm, q, &zero, &unit, &mut column);
        for i in 0..n {
            m[i * n + j] = column[i];
        }
    }
    m
}

/// Coriolis and centrifugal torques H(q, qd) (without gravity).
pub fn bias_torques(arm: &Arm, q: &[f64], qd: &[f64]) -> Vec<f64> {
    let n = arm.dof();
    let mut h = vec![0.0; n];
    inverse_dynamics_no_gravity(arm, q, qd, &vec![0.0; n], &mut h);
    h
}

/// Gravity torques g(q).
pub fn gravity_torques(arm: &Arm, q: &[f64]) -> Vec<f64> {
    let mut g = vec![0.0; arm.dof()];
    gravity_torques_into(arm, q, &mut g);
    g
}

/// Gravity torques g(q) written into `g`, without allocating for chains of up to 8 links.
pub fn gravity_torques_into(arm: &Arm, q: &[f64], g: &mut [f64]) {
    let n = arm.dof();
    if n <= STACK_LINKS {
        let zero = [0.0; STACK_LINKS];
        inverse_dynamics(arm, q, &zero[..n], &zero[..n], g);
    } else {
        let zero = vec![0.0; n];
        inverse_dynamics(arm, q, &zero, &zero, g);
    }
}
