//! RNEA against the Euler-Lagrange equations of energies written here independently, and the
//! structure of the mass matrix.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{Rng, derivative, max_abs, max_diff, random_arm, repeated};
use nalgebra::DMatrix;
use redplan_core::Arm;
use redplan_core::planar::dynamics::{
    bias_torques, gravity_torques, inverse_dynamics, inverse_dynamics_no_gravity, mass_matrix,
};

/// Kinetic energy sum 1/2 m |v_c|^2 + 1/2 I w^2 and potential sum m g y_c of the chain, from the
/// velocities of the centres of mass (not from RNEA's accelerations).
fn energies(arm: &Arm, gravity: f64, q: &[f64], qd: &[f64]) -> (f64, f64) {
    let (mut theta, mut omega) = (0.0, 0.0);
    let (mut joint, mut joint_vel) = ([0.0, 0.0], [0.0, 0.0]);
    let (mut kinetic, mut potential) = (0.0, 0.0);
    for (i, link) in arm.links.iter().enumerate() {
        theta += q[i];
        omega += qd[i];
        let (s, c) = f64::sin_cos(theta);
        let com = [joint[0] + link.com * c, joint[1] + link.com * s];
        let com_vel = [
            joint_vel[0] - link.com * omega * s,
            joint_vel[1] + link.com * omega * c,
        ];
        kinetic +=
            0.5 * link.mass * (com_vel[0].powi(2) + com_vel[1].powi(2)) + 0.5 * link.inertia * omega * omega;
        potential += link.mass * gravity * com[1];
        joint = [joint[0] + link.length * c, joint[1] + link.length * s];
        joint_vel = [
            joint_vel[0] - link.length * omega * s,
            joint_vel[1] + link.length * omega * c,
        ];
    }
    (kinetic, potential)
}

fn shifted(x: &[f64], i: usize, h: f64) -> Vec<f64> {
    let mut y = x.to_vec();
    y[i] += h;
    y
}

/// tau_i = d/dt dT/dqd_i - dT/dq_i + dV/dq_i by finite differences. T is quadratic in qd, so the
/// qd-derivative is exact for any step; d/dt is the derivative along (q + e qd, qd + e qdd), which
/// is d2T/dqd dq * qd + d2T/dqd2 * qdd.
fn euler_lagrange(arm: &Arm, gravity: f64, q: &[f64], qd: &[f64], qdd: &[f64]) -> Vec<f64> {
    let kinetic = |q: &[f64], qd: &[f64]| energies(arm, gravity, q, qd).0;
    let potential = |q: &[f64]| energies(arm, gravity, q, qd).1;
    let momentum = |i: usize, q: &[f64], qd: &[f64]| derivative(0.5, |h| kinetic(q, &shifted(qd, i, h)));
    (0..arm.dof())
        .map(|i| {
            let along = |e: f64| -> (Vec<f64>, Vec<f64>) {
                let qe = q.iter().zip(qd).map(|(a, b)| a + e * b).collect();
                let qde = qd.iter().zip(qdd).map(|(a, b)| a + e * b).collect();
                (qe, qde)
            };
            let dp_dt = derivative(1e-3, |e| {
                let (qe, qde) = along(e);
                momentum(i, &qe, &qde)
            });
            let dt_dq = derivative(1e-3, |h| kinetic(&shifted(q, i, h), qd));
            let dv_dq = derivative(1e-3, |h| potential(&shifted(q, i, h)));
            dp_dt - dt_dq + dv_dq
        })
        .collect()
}

fn rnea(arm: &Arm, q: &[f64], qd: &[f64], qdd: &[f64]) -> Vec<f64> {
    let mut tau = vec![0.0; arm.dof()];
    inverse_dynamics(arm, q, qd, qdd, &mut tau);
    tau
}

fn assert_close(what: &str, got: &[f64], want: &[f64], rel: f64) {
    let scale = max_abs(want).max(1e-6);
    let err = max_diff(got, want);
    assert!(
        err <= rel * scale,
        "{what}: RNEA {got:?} vs Euler-Lagrange {want:?} (max error {err:.3e}, scale {scale:.3e})"
    );
}

/// Random states for n links: generic ones and ones that isolate each term (inertia, velocity
/// products, gravity).
fn states(rng: &mut Rng, n: usize) -> Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let mut out = Vec::new();
    for _ in 0..6 {
        let q = rng.vector(n, -3.2, 3.2);
        let qd = rng.vector(n, -3.0, 3.0);
        let qdd = rng.vector(n, -10.0, 10.0);
        out.push((q.clone(), qd.clone(), qdd.clone()));
        out.push((q.clone(), vec![0.0; n], qdd));
        out.push((q.clone(), qd, vec![0.0; n]));
        out.push((q, vec![0.0; n], vec![0.0; n]));
    }
    out
}

#[test]
fn rnea_equals_euler_lagrange_without_gravity() {
    let mut rng = Rng::new(1);
    for n in repeated([2, 3, 4, 5, 6, 9], 3) {
        let arm = random_arm(&mut rng, n, 0.0);
        for (q, qd, qdd) in states(&mut rng, n) {
            if max_abs(&qd) == 0.0 && max_abs(&qdd) == 0.0 {
                continue;
            }
            let want = euler_lagrange(&arm, 0.0, &q, &qd, &qdd);
            assert_close(&format!("n = {n}"), &rnea(&arm, &q, &qd, &qdd), &want, 1e-6);
        }
    }
}

#[test]
fn rnea_equals_euler_lagrange_with_gravity() {
    let mut rng = Rng::new(2);
    for n in repeated([2, 3, 4, 5, 6, 9], 3) {
        let g = rng.uniform(1.0, 12.0);
        let arm = random_arm(&mut rng, n, g);
        for (q, qd, qdd) in states(&mut rng, n) {
            let want = euler_lagrange(&arm, g, &q, &qd, &qdd);
            let what = format!("n = {n}, g = {g}");
            assert_close(&what, &rnea(&arm, &q, &qd, &qdd), &want, 1e-6);
            // Switching gravity off leaves the arm's other terms.
            let mut tau = vec![0.0; n];
            inverse_dynamics_no_gravity(&arm, &q, &qd, &qdd, &mut tau);
            if max_abs(&qd) > 0.0 || max_abs(&qdd) > 0.0 {
                let want = euler_lagrange(&arm, 0.0, &q, &qd, &qdd);
                assert_close(&format!("{what}, gravity off"), &tau, &want, 1e-6);
            }
        }
    }
}

#[test]
fn torque_splits_into_mass_matrix_bias_and_gravity() {
    let mut rng = Rng::new(3);
    for n in 2..=6 {
        let arm = random_arm(&mut rng, n, 9.81);
        let q = rng.vector(n, -3.2, 3.2);
        let qd = rng.vector(n, -3.0, 3.0);
        let qdd = rng.vector(n, -10.0, 10.0);
        let m = mass_matrix(&arm, &q);
        let h = bias_torques(&arm, &q, &qd);
        let g = gravity_torques(&arm, &q);
        let sum: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| m[i * n + j] * qdd[j]).sum::<f64>() + h[i] + g[i])
            .collect();
        assert_close(
            &format!("n = {n}: M qdd + H + g"),
            &sum,
            &rnea(&arm, &q, &qd, &qdd),
            1e-12,
        );
    }
}

#[test]
fn mass_matrix_is_symmetric_positive_definite_and_the_hessian_of_kinetic_energy() {
    let mut rng = Rng::new(4);
    for n in repeated(2..=6, 5) {
        let arm = random_arm(&mut rng, n, 9.81);
        let q = rng.vector(n, -3.2, 3.2);
        let m = DMatrix::from_row_slice(n, n, &mass_matrix(&arm, &q));
        let scale = m.amax();
        let asymmetry = (&m - m.transpose()).amax();
        assert!(
            asymmetry <= 1e-12 * scale,
            "n = {n}: M is not symmetric (by {asymmetry:.3e})\n{m}"
        );
        let eigen = m.clone().symmetric_eigen();
        let lowest = eigen.eigenvalues.min();
        assert!(lowest > 0.0, "n = {n}: M has eigenvalue {lowest:.3e}\n{m}");
        assert!(m.clone().cholesky().is_some(), "n = {n}: no Cholesky\n{m}");

        // d2T / dqd_i dqd_j by central differences; exact for a quadratic form.
        let qd = rng.vector(n, -3.0, 3.0);
        let kinetic = |qd: &[f64]| energies(&arm, 0.0, &q, qd).0;
        let step = 0.5;
        let hessian = DMatrix::from_fn(n, n, |i, j| {
            let t = |a: f64, b: f64| kinetic(&shifted(&shifted(&qd, i, a), j, b));
            (t(step, step) - t(step, -step) - t(-step, step) + t(-step, -step)) / (4.0 * step * step)
        });
        let err = (&hessian - &m).amax();
        assert!(
            err <= 1e-9 * scale,
            "n = {n}: M differs from the Hessian of T by {err:.3e}\nM = {m}\nHessian = {hessian}"
        );
    }
}
