//! Forward and inverse kinematics, Jacobians against finite differences of FK, and the
//! null-space vector U.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::f64::consts::{PI, TAU};

use common::{Rng, derivative, max_diff, random_arm, repeated};
use nalgebra::{Matrix2, Vector2, Vector3};
use redplan_core::planar::kinematics::{
    Arm3, augmented_jacobian, forward_kinematics, jacobian, jdot_qd, joint_positions, null_vector,
    pseudo_inverse,
};
use redplan_core::task::{ArmTask, PlanarTask};
use redplan_core::{Arm, Elbow, Path, PathSpec, TaskSpec};

/// Hand position along q + t dq.
fn hand_along(arm: &Arm, q: &[f64], dq: &[f64], t: f64) -> [f64; 2] {
    let qt: Vec<f64> = q.iter().zip(dq).map(|(a, b)| a + t * b).collect();
    forward_kinematics(arm, &qt)
}

fn angle_gap(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(TAU);
    d.min(TAU - d)
}

#[test]
fn forward_kinematics_is_the_last_joint_position() {
    let mut rng = Rng::new(10);
    for n in 2..=6 {
        let arm = random_arm(&mut rng, n, 0.0);
        let q = rng.vector(n, -PI, PI);
        let joints = joint_positions(&arm, &q);
        assert_eq!(joints.len(), n + 1);
        assert_eq!(joints[0], [0.0, 0.0]);
        assert_eq!(joints[n], forward_kinematics(&arm, &q));
        for (i, link) in arm.links.iter().enumerate() {
            let d = ((joints[i + 1][0] - joints[i][0]).powi(2) + (joints[i + 1][1] - joints[i][1]).powi(2))
                .sqrt();
            assert!((d - link.length).abs() < 1e-12, "link {i} has length {d}");
        }
    }
}

#[test]
fn jacobian_and_jdot_qd_agree_with_finite_differences_of_forward_kinematics() {
    let mut rng = Rng::new(11);
    for n in repeated(2..=6, 10) {
        let arm = random_arm(&mut rng, n, 0.0);
        let q = rng.vector(n, -PI, PI);
        let qd = rng.vector(n, -3.0, 3.0);
        let (jx, jy) = jacobian(&arm, &q);
        for j in 0..n {
            let mut e = vec![0.0; n];
            e[j] = 1.0;
            let dx = derivative(1e-4, |t| hand_along(&arm, &q, &e, t)[0]);
            let dy = derivative(1e-4, |t| hand_along(&arm, &q, &e, t)[1]);
            assert!(
                (jx[j] - dx).abs() < 1e-9 && (jy[j] - dy).abs() < 1e-9,
                "n = {n}: column {j} of J is ({}, {}) but FK gives ({dx}, {dy})",
                jx[j],
                jy[j]
            );
        }
        // With qdd = 0 the hand acceleration d2/dt2 FK(q + t qd) is Jdot qd.
        let second = |axis: usize| {
            let h = 2e-3;
            let f = |t: f64| hand_along(&arm, &q, &qd, t)[axis];
            (-f(2.0 * h) + 16.0 * f(h) - 30.0 * f(0.0) + 16.0 * f(-h) - f(-2.0 * h)) / (12.0 * h * h)
        };
        let want = [second(0), second(1)];
        let got = jdot_qd(&arm, &q, &qd);
        let scale = want[0].hypot(want[1]).max(1e-3);
        assert!(
            max_diff(&got, &want) < 1e-7 * scale,
            "n = {n}: Jdot qd = {got:?} but FK gives {want:?}"
        );
    }
}

/// A random horizontal 3-link arm and its closed-form kinematics.
fn random_arm3(rng: &mut Rng) -> (Arm, Arm3) {
    let arm = random_arm(rng, 3, 0.0);
    let arm3 = Arm3::new(&arm).expect("three links");
    (arm, arm3)
}

#[test]
fn three_link_specialisation_matches_the_general_kinematics() {
    let mut rng = Rng::new(12);
    for _ in 0..20 {
        let (arm, arm3) = random_arm3(&mut rng);
        let q = Vector3::from_vec(rng.vector(3, -PI, PI));
        let qd = Vector3::from_vec(rng.vector(3, -3.0, 3.0));
        let (jx, jy) = jacobian(&arm, q.as_slice());
        let j3 = arm3.jacobian(&q);
        for c in 0..3 {
            assert!((j3[(0, c)] - jx[c]).abs() < 1e-14 && (j3[(1, c)] - jy[c]).abs() < 1e-14);
        }
        let a = jdot_qd(&arm, q.as_slice(), qd.as_slice());
        let a3 = arm3.jdot_qd(&q, &qd);
        assert!(max_diff(&a, &[a3.x, a3.y]) < 1e-13);
        let p = forward_kinematics(&arm, q.as_slice());
        let p3 = arm3.forward(&q);
        assert!(max_diff(&p, &[p3.x, p3.y]) < 1e-15);
    }
    let mut rng = Rng::new(13);
    for n in [2, 4, 5] {
        assert!(Arm3::new(&random_arm(&mut rng, n, 0.0)).is_none());
    }
}

#[test]
fn inverse_kinematics_round_trips_through_forward_kinematics_on_both_elbows() {
    let mut rng = Rng::new(14);
    let mut arms = vec![Arm::paper()];
    arms.extend((0..9).map(|_| random_arm(&mut rng, 3, 0.0)));
    for arm in &arms {
        let arm3 = Arm3::new(arm).expect("three links");
        for _ in 0..50 {
            // A reachable (hand, eta): the FK of random joint angles away from the straight elbow.
            let q2 = rng.uniform(0.05, PI - 0.05) * if rng.uniform(0.0, 1.0) < 0.5 { -1.0 } else { 1.0 };
            let original = Vector3::new(rng.uniform(-PI, PI), q2, rng.uniform(-PI, PI));
            let hand = arm3.forward(&original);
            let eta = original.sum();
            let mut solutions = Vec::new();
            for elbow in Elbow::BOTH {
                let q = arm3
                    .inverse_kinematics(hand, eta, elbow)
                    .unwrap_or_else(|| panic!("{elbow:?}: no IK for a reachable hand {hand}"));
                let back = arm3.forward(&q);
                assert!(
                    (back - hand).norm() < 1e-12,
                    "{elbow:?}: FK(IK) = {back} but the hand is at {hand}"
                );
                assert!(
                    (q.sum() - eta).abs() < 1e-12,
                    "{elbow:?}: sum q = {} != {eta}",
                    q.sum()
                );
                assert!(
                    elbow.sign() * q[1] > 0.0,
                    "{elbow:?}: q2 = {} has the wrong sign",
                    q[1]
                );
                solutions.push(q);
            }
            // The branch with the original's elbow sign gives back the original angles.
            let same = if q2 > 0.0 { solutions[0] } else { solutions[1] };
            for i in 0..3 {
                assert!(
                    angle_gap(same[i], original[i]) < 1e-9,
                    "IK {same} does not recover {original}"
                );
            }
        }
        // Beyond the reach of the first two links there is no solution.
        let far = Vector2::new(arm3.l.iter().sum::<f64>() + 0.01, 0.0);
        assert!(arm3.inverse_kinematics(far, 0.0, Elbow::Positive).is_none());
    }
}

#[test]
fn null_vector_is_unit_and_orthogonal_to_the_jacobian_rows() {
    let mut rng = Rng::new(15);
    for _ in 0..200 {
        let (_, arm3) = random_arm3(&mut rng);
        let q = Vector3::new(
            rng.uniform(-PI, PI),
            rng.uniform(0.1, PI - 0.1),
            rng.uniform(-PI, PI),
        );
        let j = arm3.jacobian(&q);
        let u = null_vector(&j);
        assert!((u.norm() - 1.0).abs() < 1e-14, "|U| = {}", u.norm());
        let scale = j.norm();
        assert!((j * u).norm() < 1e-14 * scale, "J U = {}", j * u);
        // The pseudo-inverse: J J+ = I, U^T J+ = 0, so Rv = U^T qd exactly.
        let jp = pseudo_inverse(&j).expect("full rank");
        assert!((j * jp - Matrix2::identity()).norm() < 1e-10);
        assert!((u.transpose() * jp).norm() < 1e-10 * jp.norm());
        // The augmented Jacobian maps qd to (hand velocity, eta rate).
        let qd = Vector3::from_vec(rng.vector(3, -3.0, 3.0));
        let a = augmented_jacobian(&j) * qd;
        let v = j * qd;
        assert!((a - Vector3::new(v.x, v.y, qd.sum())).norm() < 1e-14);
    }
}

/// The paper's arm on its circle: its closed-form kinematics, the path and the position task.
fn paper_task() -> (Arm3, Path, PlanarTask<3>) {
    let arm = Arm::paper();
    let path = PathSpec::paper_circle().build("path").expect("default path");
    let task = PlanarTask::<3>::new(&arm, &TaskSpec::Position, &path, &Elbow::BOTH).expect("task");
    (Arm3::new(&arm).expect("three links"), path, task)
}

#[test]
fn null_vector_keeps_its_sign_along_the_default_circle() {
    let (arm3, path, task) = paper_task();
    let length = path.length();
    // A smooth orientation that swings by +-2.5 rad and turns once more over the circle.
    let eta = |s: f64| 0.3 + 2.5 * (TAU * s / length).sin() + TAU * s / length;
    let steps = 2000;
    for elbow in Elbow::BOTH {
        let mut previous: Option<Vector3<f64>> = None;
        for k in 0..=steps {
            let s = length * k as f64 / steps as f64;
            let point = path.at(s);
            let pose = task
                .pose(s, &point, eta(s), elbow)
                .unwrap_or_else(|| panic!("{elbow:?}: no pose at s = {s}"));
            let u = pose.null;
            assert!((arm3.jacobian(&pose.q) * u).norm() < 1e-14);
            if let Some(p) = previous {
                assert!(
                    p.dot(&u) > 0.99,
                    "{elbow:?}: U flips between steps {} and {k}: {p} then {u}",
                    k - 1
                );
            }
            previous = Some(u);
        }
    }
}

#[test]
fn pose_rates_keep_the_hand_on_the_path_with_the_chosen_orientation_rates() {
    let (arm3, path, task) = paper_task();
    let mut rng = Rng::new(16);
    for _ in 0..50 {
        let s = rng.uniform(0.0, path.length());
        let point = path.at(s);
        let (v, eta_dot, eta_ddot) = (
            rng.uniform(0.1, 2.0),
            rng.uniform(-50.0, 50.0),
            rng.uniform(-1e4, 1e4),
        );
        let elbow = if rng.uniform(0.0, 1.0) < 0.5 {
            Elbow::Positive
        } else {
            Elbow::Negative
        };
        let pose = task
            .pose(s, &point, rng.uniform(-PI, PI), elbow)
            .expect("reachable");
        let state = task.joint_state(&pose, &point, v, eta_dot, eta_ddot);
        let j = arm3.jacobian(&state.q);
        assert!((j * state.qd - point.tangent * v).norm() < 1e-12 * v);
        assert!((state.qd.sum() - eta_dot).abs() < 1e-9);
        let acc = j * state.qdd + arm3.jdot_qd(&state.q, &state.qd);
        let want = point.curvature * v * v;
        assert!((acc - want).norm() < 1e-9 * (want.norm() + eta_ddot.abs() * 0.4));
        assert!((state.qdd.sum() - eta_ddot).abs() < 1e-9 * eta_ddot.abs().max(1.0));
    }
}
