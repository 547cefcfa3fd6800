//! The 7-axis full-pose task on the Franka Panda (models/panda.urdf) and on the oblique 7-axis
//! fixture: poses hold the seam point and the tool orientation, U spans the null space of the
//! 6 x 7 Jacobian, the joint rates and accelerations of the linear systems match finite
//! differences of IK solutions along a redundancy profile, and the poses are continuous along
//! the seam and close on themselves round a circle. Also the models' limits.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::path::PathBuf;
use std::sync::OnceLock;

use common::no_point;
use nalgebra::{Rotation3, Vector3};
use redplan_core::Elbow;
use redplan_core::spatial::{ChainSpec, SpatialArm, ToolOffset};
use redplan_core::task::{ArmTask, Joints};
use redplan_core::task::{FullPoseSeamTask, FullPoseTask};

fn models() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../models")
}

fn panda() -> SpatialArm {
    let mut spec = ChainSpec::new("panda_link0", "panda_hand_tcp");
    spec.locked.insert("panda_finger_joint1".into(), 0.03);
    spec.locked.insert("panda_finger_joint2".into(), 0.03);
    SpatialArm::from_urdf_file(&models().join("panda.urdf"), &spec).unwrap()
}

fn fixture() -> SpatialArm {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/arm7.urdf");
    let mut spec = ChainSpec::new("base", "tcp");
    spec.tool_offset = Some(ToolOffset {
        xyz: [0.01, -0.02, 0.03],
        rpy: [0.1, 0.2, -0.3],
    });
    spec.locked.insert("left_finger_joint".into(), 0.02);
    SpatialArm::from_urdf_file(&path, &spec).unwrap()
}

/// The Panda's "ready" configuration: tool pointing down in front of the robot.
const PANDA_SEED: [f64; 7] = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];
/// A configuration of the fixture far from its singularities (the best of 3000 random ones by
/// the smallest singular value of J and of A = [J; e_3^T]: 0.074).
const FIXTURE_SEED: [f64; 7] = [0.98, -0.19, -1.84, 1.33, -1.28, 1.88, 0.75];
const RADIUS: f64 = 0.05;
/// eta on the Panda: joint 7's angle (index 6), as in Franka's analytic IK. Round this circle
/// it reaches q7 in [-0.57, 2.29] at s = 2 pi r / 5, where joint 3 (index 2) only reaches
/// [-0.55, 0.55] (the self-motion folds back in q3 there) and joint 1 (index 0) all of [-1.5, 1.5].
const PANDA_ETA_JOINT: usize = 6;
/// eta on the fixture: joint 3's angle (index 2).
const FIXTURE_ETA_JOINT: usize = 2;

/// A circle of radius 5 cm through the tool point at the seed, in the plane perpendicular to
/// `normal`, the tool orientation held at the seed's.
fn task(
    arm: SpatialArm,
    seed: &[f64; 7],
    normal: Option<Vector3<f64>>,
    eta_joint: usize,
) -> FullPoseSeamTask {
    let pose = arm.tool_pose(seed).unwrap();
    let n = normal.unwrap_or_else(|| pose.rotation * Vector3::z());
    let pick = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let u = (pick - n * pick.dot(&n)).normalize();
    let seam = common::circle_through(pose.translation.vector, n, u, RADIUS);
    let orientation: Rotation3<f64> = pose.rotation.to_rotation_matrix();
    let task = FullPoseTask::new(arm, seam, orientation, eta_joint).unwrap();
    FullPoseSeamTask::new(task, seed, Vector3::new(0.0, 0.0, -9.81), false).unwrap()
}

/// Built once for all tests (the atlas takes a few seconds).
fn panda_task() -> &'static FullPoseSeamTask {
    static TASK: OnceLock<FullPoseSeamTask> = OnceLock::new();
    TASK.get_or_init(|| task(panda(), &PANDA_SEED, Some(Vector3::z()), PANDA_ETA_JOINT))
}

fn fixture_task() -> &'static FullPoseSeamTask {
    static TASK: OnceLock<FullPoseSeamTask> = OnceLock::new();
    TASK.get_or_init(|| task(fixture(), &FIXTURE_SEED, None, FIXTURE_ETA_JOINT))
}

/// Name, task and the seed's eta.
fn both() -> [(&'static str, &'static FullPoseSeamTask, f64); 2] {
    [
        ("panda", panda_task(), PANDA_SEED[PANDA_ETA_JOINT]),
        ("fixture", fixture_task(), FIXTURE_SEED[FIXTURE_ETA_JOINT]),
    ]
}

#[test]
fn models_carry_the_reference_limits() {
    assert_eq!(
        panda().effort_limits(),
        vec![87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]
    );
    let ur5 = SpatialArm::from_urdf_file(&models().join("ur5.urdf"), &ChainSpec::new("base_link", "tool0"))
        .unwrap();
    assert_eq!(ur5.effort_limits(), vec![150.0, 150.0, 150.0, 28.0, 28.0, 28.0]);
    assert_eq!(panda().lumped_links(), ["panda_leftfinger", "panda_rightfinger"]);
}

#[test]
fn poses_hold_the_seam_point_the_orientation_and_eta() {
    for (name, task, eta0) in both() {
        let l = task.task().seam().length();
        let mut worst = (0.0f64, 0.0f64);
        for k in 0..=20 {
            let s = l * k as f64 / 20.0;
            for e in -3..=3 {
                let eta = eta0 + 0.2 * e as f64;
                let pose = task
                    .pose(s, &no_point(), eta, Elbow::Positive)
                    .unwrap_or_else(|| panic!("{name}: no pose at s = {s}, eta = {eta}"));
                let (pose_error, eta_error) = task.task().pose_error(&pose.q, s, eta).unwrap();
                worst = (worst.0.max(pose_error), worst.1.max(eta_error));
            }
        }
        assert!(
            worst.0 < 1e-9,
            "{name}: tool off the target by {:e} (m + rad)",
            worst.0
        );
        assert!(worst.1 < 1e-12, "{name}: eta joint off eta by {:e} rad", worst.1);
        assert!(
            task.pose(0.0, &no_point(), eta0, Elbow::Negative).is_none(),
            "{name}: one branch only"
        );
    }
}

#[test]
fn null_vector_spans_the_null_space_of_the_jacobian() {
    for (name, task, eta0) in both() {
        let l = task.task().seam().length();
        let mut previous: Option<Joints<7>> = None;
        for k in 0..=40 {
            let s = l * k as f64 / 40.0;
            let pose = task.pose(s, &no_point(), eta0 + 0.1, Elbow::Positive).unwrap();
            let j = task.task().arm().jacobian(pose.q.as_slice()).unwrap();
            let u = nalgebra::DVector::from_column_slice(pose.null.as_slice());
            assert!(
                (pose.null.norm() - 1.0).abs() < 1e-12,
                "{name}: |U| = {}",
                pose.null.norm()
            );
            assert!(
                (&j * &u).amax() < 1e-12,
                "{name}: J U = {:e} at s = {s}",
                (&j * &u).amax()
            );
            // eta_column is d qd / d eta_dot: it keeps the tool still and moves eta by one.
            let g = nalgebra::DVector::from_column_slice(pose.eta_column.as_slice());
            assert!(
                (&j * &g).amax() < 1e-10 && (g[task.task().eta_joint()] - 1.0).abs() < 1e-12,
                "{name}: eta column"
            );
            // U is a smooth function of q: it never flips between neighbouring poses.
            if let Some(p) = previous {
                assert!(p.dot(&pose.null) > 0.9, "{name}: U flipped at s = {s}");
            }
            previous = Some(pose.null);
        }
    }
}

#[test]
fn rates_and_accelerations_match_finite_differences_along_a_profile() {
    // eta(t) = eta0 + a sin(w t) at 0.2 m/s: the joint motion q(t) from the poses alone,
    // differentiated numerically, against the task's linear systems.
    for (name, task, eta0) in both() {
        let worst = common::finite_difference_errors(task, eta0, task.task().seam().length(), 10);
        assert!(
            worst.0 < 1e-6,
            "{name}: qd off finite differences by {:e} (relative)",
            worst.0
        );
        assert!(
            worst.1 < 1e-4,
            "{name}: qdd off finite differences by {:e} (relative)",
            worst.1
        );
    }
}

#[test]
fn poses_are_continuous_along_the_seam_and_close_round_the_circle() {
    for (name, task, eta0) in both() {
        let l = task.task().seam().length();
        let steps = 400;
        let first = task.pose(0.0, &no_point(), eta0, Elbow::Positive).unwrap().q;
        let mut previous = first;
        let mut largest_step = 0.0f64;
        for k in 1..=steps {
            let s = l * k as f64 / steps as f64;
            let q = task.pose(s, &no_point(), eta0, Elbow::Positive).unwrap().q;
            largest_step = largest_step.max((q - previous).amax());
            previous = q;
        }
        // ds = 0.8 mm: joints move by a few mrad; a branch switch would move them by tenths.
        assert!(
            largest_step < 0.02,
            "{name}: a joint jumps {largest_step} rad between neighbouring poses"
        );
        assert!(
            (previous - first).amax() < 1e-9,
            "{name}: the circle does not close on the same configuration"
        );
    }
}

#[test]
fn bad_input_is_refused_naming_the_field() {
    let arm = panda();
    let seam = panda_task().task().seam().clone();
    let err = FullPoseTask::new(arm.clone(), seam.clone(), Rotation3::identity(), 7).unwrap_err();
    assert!(err.to_string().contains("task.eta_joint"), "{err}");
    let err = FullPoseTask::with_tool_axis(
        arm.clone(),
        seam.clone(),
        [0.0, 0.0, 2.0],
        0.0,
        2,
        "task.tool_axis",
    )
    .unwrap_err();
    assert!(err.to_string().contains("task.tool_axis"), "{err}");
    let ur5 = SpatialArm::from_urdf_file(&models().join("ur5.urdf"), &ChainSpec::new("base_link", "tool0"))
        .unwrap();
    let err = FullPoseTask::new(ur5, seam.clone(), Rotation3::identity(), 2).unwrap_err();
    assert!(err.to_string().contains("7 joints"), "{err}");
    // A seed from which Newton cannot reach the seam's start at the commanded orientation.
    let task = FullPoseTask::with_tool_axis(arm, seam, [1.0, 0.0, 0.0], 0.0, 2, "task.tool_axis").unwrap();
    let err = FullPoseSeamTask::new(task, &[0.0; 7], Vector3::zeros(), false).unwrap_err();
    assert!(err.to_string().contains("seed"), "{err}");
}
