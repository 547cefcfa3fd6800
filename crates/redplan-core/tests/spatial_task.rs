//! The tool-axis task of a 6-axis arm on a 3D seam: IK by damped Newton with continuation, joint
//! rates and accelerations from the linear systems against finite differences of IK solutions,
//! and the null vector of the 5-row task Jacobian.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::f64::consts::PI;
use std::path::PathBuf;

use common::{assert_errors_below, central_difference_errors, circle_through, no_point};
use nalgebra::{DVector, Vector3};
use redplan_core::Elbow;
use redplan_core::spatial::{ChainSpec, Seam3, SeamSpec3, SpatialArm, ToolOffset};
use redplan_core::task::ArmTask;
use redplan_core::task::{ToolAxisSeamTask, ToolAxisTask};

const Q0: [f64; 6] = [0.3, -1.2, 1.5, -1.9, -1.57, 0.2];
const RADIUS: f64 = 0.04;

/// The UR5 fixture with a 15 cm torch, a circle of radius 4 cm through the tool point at Q0 in
/// the plane perpendicular to the tool axis there, the tool axis held along it.
fn task() -> (ToolAxisTask, f64) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/ur5.urdf");
    let mut spec = ChainSpec::new("base_link", "tool0");
    spec.tool_offset = Some(ToolOffset {
        xyz: [0.0, 0.0, 0.15],
        rpy: [0.0; 3],
    });
    let arm = SpatialArm::from_urdf_file(&path, &spec).unwrap();
    let pose = arm.tool_pose(&Q0).unwrap();
    let d = pose.rotation * Vector3::z();
    let u = (pose.rotation * Vector3::x()).normalize();
    let seam = circle_through(pose.translation.vector, d, u, RADIUS);
    let task = ToolAxisTask::new(arm, seam, [d.x, d.y, d.z], "tool_axis").unwrap();
    let eta0 = task.roll(&Q0).unwrap();
    (task, eta0)
}

fn pose_error(task: &ToolAxisTask, q: &[f64], s: f64, eta: f64) -> f64 {
    let target = task.target(s, eta);
    let pose = task.arm().tool_pose(q).unwrap();
    (target.to_homogeneous() - pose.to_homogeneous()).amax()
}

fn eta_profile(eta0: f64, s: f64) -> f64 {
    eta0 + 0.4 * (s / (2.0 * PI * RADIUS) * 2.0 * PI).sin()
}

#[test]
fn continuation_follows_the_whole_circle_on_one_branch() {
    let (task, eta0) = task();
    assert!(
        pose_error(&task, &Q0, 0.0, eta0) < 1e-14,
        "Q0 is on the seam at eta0"
    );
    let l = task.seam().length();
    let points: Vec<(f64, f64)> = (0..=60)
        .map(|k| {
            let s = l * k as f64 / 60.0;
            (s, eta_profile(eta0, s))
        })
        .collect();
    let qs = task.track(&points, &Q0, 0.3).unwrap();
    let mut worst = 0.0f64;
    for (q, &(s, eta)) in qs.iter().zip(&points) {
        worst = worst.max(pose_error(&task, q.as_slice(), s, eta));
        // The tool axis is the commanded one, and the roll is eta.
        let roll = task.roll(q.as_slice()).unwrap();
        assert!(((roll - eta + PI).rem_euclid(2.0 * PI) - PI).abs() < 1e-10);
    }
    eprintln!("IK along the circle: worst pose error {worst:.2e}");
    assert!(worst < 1e-11);
    // Closed seam, eta back to eta0: the same configuration (the branch was kept).
    let back = (&qs[0] - &qs[60]).amax();
    assert!(
        back < 1e-9,
        "the arm came back {back:.3e} rad away from where it started"
    );
    // Neighbouring solutions are close: no branch jump.
    for w in qs.windows(2) {
        assert!((&w[1] - &w[0]).amax() < 0.3);
    }
}

#[test]
fn joint_rates_and_accelerations_match_finite_differences_of_ik() {
    let (task, eta0) = task();
    let l = task.seam().length();
    let (v, eta_dot, eta_ddot) = (0.07, 0.9, -2.5);
    let mut worst_qd = 0.0f64;
    let mut worst_qdd = 0.0f64;
    let mut q_prev = DVector::from_column_slice(&Q0);
    for k in 0..8 {
        // Inside (0, L): the seam is clamped at its ends.
        let s = l * (k as f64 + 0.5) / 8.0;
        let eta = eta0 + 0.2 * k as f64;
        let q = task.solve(s, eta, q_prev.as_slice()).unwrap().unwrap();
        let at = |t: f64| {
            task.solve(
                s + v * t,
                eta + eta_dot * t + 0.5 * eta_ddot * t * t,
                q.as_slice(),
            )
            .unwrap()
            .unwrap()
        };
        let qd = task.joint_rates(q.as_slice(), s, v, eta_dot).unwrap();
        let qdd = task
            .joint_accelerations(q.as_slice(), qd.as_slice(), s, v, eta_ddot)
            .unwrap();
        let (e_qd, e_qdd) = central_difference_errors(at, &q, &qd, &qdd, 1e-3);
        worst_qd = worst_qd.max(e_qd);
        worst_qdd = worst_qdd.max(e_qdd);
        q_prev = q;
    }
    assert_rates_match("tool-axis task", worst_qd, worst_qdd);
}

/// The joint rates and accelerations match finite differences of the poses.
fn assert_rates_match(name: &str, worst_qd: f64, worst_qdd: f64) {
    assert_errors_below(
        name,
        &[("qd vs FD", worst_qd, 1e-6), ("qdd vs FD", worst_qdd, 1e-4)],
    );
}

#[test]
fn null_vector_rolls_the_tool_about_its_axis_only() {
    let (task, eta0) = task();
    let q = task.solve(0.05, eta0 + 0.3, &Q0).unwrap().unwrap();
    let u = task.null_vector(q.as_slice(), 0.05).unwrap();
    assert!((u.norm() - 1.0).abs() < 1e-14);
    let jac = task.arm().jacobian(q.as_slice()).unwrap();
    let twist = &jac * &u;
    let d = task.arm().tool_pose(q.as_slice()).unwrap().rotation * Vector3::z();
    let w = Vector3::new(twist[3], twist[4], twist[5]);
    assert!(
        Vector3::new(twist[0], twist[1], twist[2]).norm() < 1e-12,
        "the tool point moves"
    );
    assert!(w.cross(&d).norm() < 1e-12, "the tool axis turns");
    assert!(w.dot(&d) > 0.0, "U turns the tool with positive eta");
    // It is the direction in which IK solutions move with eta at fixed s.
    let h = 1e-5;
    let plus = task.solve(0.05, eta0 + 0.3 + h, q.as_slice()).unwrap().unwrap();
    let minus = task.solve(0.05, eta0 + 0.3 - h, q.as_slice()).unwrap().unwrap();
    let dq = (plus - minus).normalize();
    assert!((dq - &u).amax() < 1e-6);
}

#[test]
fn refusals() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/arm7.urdf");
    let arm7 = SpatialArm::from_urdf_file(&path, &ChainSpec::new("base", "tcp")).unwrap();
    let seam = Seam3::from_spec(
        &SeamSpec3::Line {
            start: [0.0; 3],
            end: [0.1, 0.0, 0.0],
        },
        "seam",
    )
    .unwrap();
    assert!(ToolAxisTask::new(arm7, seam.clone(), [0.0, 0.0, -1.0], "tool_axis").is_err());
    let arm6 = SpatialArm::from_urdf_file(&path, &ChainSpec::new("base", "link6")).unwrap();
    let err = ToolAxisTask::new(arm6, seam, [0.0, 0.0, -2.0], "tool_axis").unwrap_err();
    assert!(err.to_string().starts_with("tool_axis:"), "{err}");
    // A seam far out of reach: tracking says where.
    let (task, eta0) = task();
    let far = Seam3::from_spec(
        &SeamSpec3::Line {
            start: [5.0, 0.0, 0.0],
            end: [5.1, 0.0, 0.0],
        },
        "seam",
    )
    .unwrap();
    let task_far = ToolAxisTask::new(task.arm().clone(), far, [0.0, 0.0, -1.0], "tool_axis").unwrap();
    assert!(task_far.track(&[(0.0, eta0)], &Q0, 0.3).is_err());
    assert!(task.solve(0.0, eta0, &Q0).unwrap().is_some());
}

fn seam_task() -> ToolAxisSeamTask {
    let (task, _) = task();
    ToolAxisSeamTask::new(task, &Q0, Vector3::new(0.0, 0.0, -9.81), true).unwrap()
}

#[test]
fn seam_task_poses_cover_the_seam_and_every_roll_on_one_branch() {
    let t = seam_task();
    let (task, point) = (t.task(), no_point());
    let l = task.seam().length();
    let mut worst = 0.0f64;
    let mut count = 0;
    for i in 0..=20 {
        let s = l * i as f64 / 20.0;
        let mut prev: Option<DVector<f64>> = None;
        // Over (-pi, pi): at +-pi one joint has turned a whole turn more on one side (the cut).
        for k in 0..48 {
            let eta = -PI + 2.0 * PI * k as f64 / 48.0 + 0.013;
            let pose = t
                .pose(s, &point, eta, Elbow::Positive)
                .unwrap_or_else(|| panic!("no pose at s = {s}, eta = {eta}"));
            count += 1;
            worst = worst.max(pose_error(task, pose.q.as_slice(), s, eta));
            let q = DVector::from_column_slice(pose.q.as_slice());
            if let Some(p) = &prev {
                // Neighbouring rolls, neighbouring configurations: one branch.
                assert!((&q - p).amax() < 0.5, "jump at s = {s}, eta = {eta}");
            }
            prev = Some(q);
            // U is unit, spans the task's null space, and is parallel to eta_column.
            assert!((pose.null.norm() - 1.0).abs() < 1e-12);
            assert!(pose.null.dot(&pose.eta_column) > 0.0);
        }
    }
    eprintln!("{count} poses, worst pose error {worst:.2e}");
    assert!(worst < 1e-11);
    assert!(t.pose(0.1, &point, 0.0, Elbow::Negative).is_none());
    assert_eq!(t.redundancy(), 1);
    assert!(t.has_gravity());
    assert_eq!(t.limits()[0].torque_max, 150.0);
    assert_eq!(t.limits()[5].torque_min, -28.0);
}

#[test]
fn seam_task_rates_accelerations_and_torques_are_exact() {
    let t = seam_task();
    let point = no_point();
    let l = t.task().seam().length();
    let (v, eta_dot, eta_ddot) = (0.05, -0.7, 1.9);
    let mut worst_qd = 0.0f64;
    let mut worst_qdd = 0.0f64;
    for k in 0..10 {
        let s = l * (k as f64 + 0.5) / 10.0;
        let eta = -2.0 + 0.4 * k as f64;
        let pose = t.pose(s, &point, eta, Elbow::Positive).unwrap();
        let at = |h: f64| {
            DVector::from_column_slice(
                t.pose(
                    s + v * h,
                    &point,
                    eta + eta_dot * h + 0.5 * eta_ddot * h * h,
                    Elbow::Positive,
                )
                .unwrap()
                .q
                .as_slice(),
            )
        };
        let q = DVector::from_column_slice(pose.q.as_slice());
        let state = t.joint_state(&pose, &point, v, eta_dot, eta_ddot);
        let qd = DVector::from_column_slice(state.qd.as_slice());
        let qdd = DVector::from_column_slice(state.qdd.as_slice());
        let (e_qd, e_qdd) = central_difference_errors(at, &q, &qd, &qdd, 1e-3);
        worst_qd = worst_qd.max(e_qd);
        worst_qdd = worst_qdd.max(e_qdd);
        // Ra = U^T qdd moves only the roll: the redundant part of qdd is U Ra.
        let tau = t.torques(&pose, &state.qd, &state.qdd, true);
        let reference = t
            .task()
            .arm()
            .rnea(
                pose.q.as_slice(),
                state.qd.as_slice(),
                state.qdd.as_slice(),
                &Vector3::new(0.0, 0.0, -9.81),
            )
            .unwrap();
        for j in 0..6 {
            assert!((tau[j] - reference[j]).abs() < 1e-12);
        }
    }
    assert_rates_match("seam task", worst_qd, worst_qdd);
}

#[test]
fn seam_task_is_deterministic() {
    let (a, b) = (seam_task(), seam_task());
    let point = no_point();
    for k in 0..10 {
        let s = 0.02 * k as f64;
        let pa = a.pose(s, &point, 0.3 * k as f64 - 1.0, Elbow::Positive).unwrap();
        let pb = b.pose(s, &point, 0.3 * k as f64 - 1.0, Elbow::Positive).unwrap();
        assert_eq!(pa.q, pb.q);
    }
}
