//! The tool axis along the seam plane's normal with a travel (tilt) and a work angle
//! (`axis = "seam_normal"`): the axis field against its definition and finite differences, the
//! 6-axis UR5's and the 7-axis Panda's joint rates and accelerations against finite differences
//! of their poses on a tilted circle, the solved tool axis against d(s), tilt = 0 against the
//! fixed axis -n, and the scenario syntax and its refusals.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::PathBuf;
use std::sync::OnceLock;

mod common;

use nalgebra::{Rotation3, Vector3};
use redplan_core::planner::PlannerKind;
use redplan_core::spatial::{
    AxisField, AxisSpec, ChainSpec, Seam3, SeamPiece3, SeamSpec3, SpatialArm, ToolAxisSpec, ToolOffset,
};
use redplan_core::task::{ArmTask, PreparedTask};
use redplan_core::task::{FullPoseSeamTask, FullPoseTask, ToolAxisSeamTask, ToolAxisTask};
use redplan_core::{Elbow, NoProgress, Scenario, TaskSpec, plan};

const TILT: f64 = 0.3;
const WORK: f64 = 0.1;
const UR5_Q0: [f64; 6] = [0.3, -1.2, 1.5, -1.9, -1.57, 0.2];
const PANDA_SEED: [f64; 7] = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];
const PANDA_ETA_JOINT: usize = 6;

fn ur5() -> SpatialArm {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/ur5.urdf");
    let mut spec = ChainSpec::new("base_link", "tool0");
    spec.tool_offset = Some(ToolOffset {
        xyz: [0.0, 0.0, 0.15],
        rpy: [0.0; 3],
    });
    SpatialArm::from_urdf_file(&path, &spec).unwrap()
}

fn panda() -> SpatialArm {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../models/panda.urdf");
    let mut spec = ChainSpec::new("panda_link0", "panda_hand_tcp");
    spec.locked.insert("panda_finger_joint1".into(), 0.03);
    spec.locked.insert("panda_finger_joint2".into(), 0.03);
    SpatialArm::from_urdf_file(&path, &spec).unwrap()
}

fn seam_normal(tilt: f64, work_angle: f64) -> ToolAxisSpec {
    ToolAxisSpec {
        axis: AxisSpec::SeamNormal,
        tilt,
        work_angle,
        plane_normal: None,
    }
}

/// A circle of `radius` through the tool point at q whose plane and start tangent are chosen so
/// that the seam-normal axis with (TILT, WORK) is the tool axis at q: with v the axis in the
/// frame (t, n x t, n), M the rotation taking v to the tool axis, t0 = M x and n = M z.
fn tilted_circle(arm: &SpatialArm, q: &[f64], radius: f64) -> Seam3 {
    let pose = arm.tool_pose(q).unwrap();
    let z0 = pose.rotation * Vector3::z();
    let v = Vector3::new(TILT.sin(), TILT.cos() * WORK.sin(), -TILT.cos() * WORK.cos());
    let m = Rotation3::rotation_between(&v, &z0).unwrap();
    let (t0, n) = (m * Vector3::x(), m * Vector3::z());
    let u = t0.cross(&n);
    let c = pose.translation.vector - u * radius;
    Seam3::from_spec(
        &SeamSpec3::Circle {
            center: [c.x, c.y, c.z],
            normal: [n.x, n.y, n.z],
            radius,
            start_direction: [u.x, u.y, u.z],
        },
        "seam",
    )
    .unwrap()
}

/// The axis by its definition, from the seam's tangent alone: d = sin(tilt) t + cos(tilt)
/// sin(work) (n x t) - cos(tilt) cos(work) n.
fn defined_axis(seam: &Seam3, n: &Vector3<f64>, s: f64) -> Vector3<f64> {
    let t = seam.at(s).tangent;
    t * TILT.sin() + n.cross(&t) * (TILT.cos() * WORK.sin()) - n * (TILT.cos() * WORK.cos())
}

fn plane_normal(seam: &Seam3) -> Vector3<f64> {
    seam.planes()[0].normal.unwrap()
}

use common::no_point;

/// q' and q'' of the task along a tilted circle of length `length` against central differences
/// of its IK (relative errors).
fn assert_rates_match_finite_differences<const N: usize, T: ArmTask<N>>(task: &T, eta0: f64, length: f64) {
    let (qd, qdd) = common::finite_difference_errors(task, eta0, length, 12);
    assert!(qd < 1e-6, "qd off finite differences by {qd:e} (relative)");
    assert!(qdd < 1e-4, "qdd off finite differences by {qdd:e} (relative)");
}

/// The arm, the tilted circle of `radius` through its tool point at `seed`, and the tool axis
/// defined on it.
fn tilted_with_axis(arm: SpatialArm, seed: &[f64], radius: f64) -> (SpatialArm, Seam3, AxisField) {
    let seam = tilted_circle(&arm, seed, radius);
    let axis = AxisField::new(&seam_normal(TILT, WORK), &seam).unwrap();
    (arm, seam, axis)
}

fn ur5_task() -> &'static (ToolAxisSeamTask, f64) {
    static TASK: OnceLock<(ToolAxisSeamTask, f64)> = OnceLock::new();
    TASK.get_or_init(|| {
        let (arm, seam, axis) = tilted_with_axis(ur5(), &UR5_Q0, 0.04);
        let task = ToolAxisTask::with_axis(arm, seam, axis).unwrap();
        let eta0 = task.roll(&UR5_Q0).unwrap();
        let seam_task = ToolAxisSeamTask::new(task, &UR5_Q0, Vector3::new(0.0, 0.0, -9.81), true).unwrap();
        (seam_task, eta0)
    })
}

fn panda_task() -> &'static (FullPoseSeamTask, f64) {
    static TASK: OnceLock<(FullPoseSeamTask, f64)> = OnceLock::new();
    TASK.get_or_init(|| {
        let (arm, seam, axis) = tilted_with_axis(panda(), &PANDA_SEED, 0.05);
        // The roll that puts the seed's tool frame on R(0) Rz(roll).
        let x = arm.tool_pose(&PANDA_SEED).unwrap().rotation * Vector3::x();
        let local = axis.reference().inverse() * x;
        let roll = local.y.atan2(local.x);
        let task = FullPoseTask::with_axis(arm, seam, axis, roll, PANDA_ETA_JOINT).unwrap();
        let seam_task =
            FullPoseSeamTask::new(task, &PANDA_SEED, Vector3::new(0.0, 0.0, -9.81), false).unwrap();
        (seam_task, PANDA_SEED[PANDA_ETA_JOINT])
    })
}

#[test]
fn the_axis_field_is_its_definition_and_its_rates_are_exact() {
    let arm = ur5();
    let seam = tilted_circle(&arm, &UR5_Q0, 0.04);
    let n = plane_normal(&seam);
    let field = AxisField::new(&seam_normal(TILT, WORK), &seam).unwrap();
    assert!(!field.is_constant());
    let l = seam.length();
    let h = 1e-5;
    let mut worst = [0.0f64; 6];
    for k in 0..=24 {
        let s = 0.02 * l + 0.96 * l * k as f64 / 24.0;
        let at = field.at(s);
        worst[0] = worst[0].max((at.axis - defined_axis(&seam, &n, s)).norm());
        worst[1] = worst[1].max((at.frame * Vector3::z() - at.axis).norm());
        let d_fd = (field.at(s + h).axis - field.at(s - h).axis) / (2.0 * h);
        let dd_fd = (field.at(s + h).axis - 2.0 * at.axis + field.at(s - h).axis) / (h * h);
        worst[2] = worst[2].max((at.axis_rate - d_fd).norm() / at.axis_rate.norm());
        worst[3] = worst[3].max((at.axis_accel - dd_fd).norm() / at.axis_accel.norm());
        // omega from the frame: R(s + h) R(s - h)^T = Rot(2 h omega) to first order.
        let w_fd = (field.frame(s + h) * field.frame(s - h).inverse()).scaled_axis() / (2.0 * h);
        worst[4] = worst[4].max((at.omega - w_fd).norm() / at.omega.norm());
        let wd_fd = (field.at(s + h).omega - field.at(s - h).omega) / (2.0 * h);
        worst[5] = worst[5].max((at.omega_rate - wd_fd).norm() / at.omega_rate.norm());
    }
    assert!(worst[0] < 1e-12 && worst[1] < 1e-12, "axis {worst:?}");
    assert!(
        worst[2] < 1e-7 && worst[4] < 1e-7 && worst[5] < 1e-7,
        "rates {worst:?}"
    );
    assert!(worst[3] < 1e-4, "d'' {worst:?}");
    // The frame closes after the full circle, so a closed seam gives a closed task.
    let gap = (field.frame(l) * field.frame(0.0).inverse()).angle();
    assert!(gap < 1e-12, "R(L) R(0)^T turns by {gap:e} rad");
}

#[test]
fn rates_and_accelerations_on_the_tilted_circles_match_finite_differences() {
    let (ur5, eta0) = ur5_task();
    assert_rates_match_finite_differences(ur5, *eta0, ur5.task().seam().length());
    let (panda, eta0) = panda_task();
    assert_rates_match_finite_differences(panda, *eta0, panda.task().seam().length());
}

#[test]
fn ur5_poses_hold_the_tilted_axis_and_the_roll_is_eta() {
    let (task, eta0) = ur5_task();
    let seam = task.task().seam();
    let n = plane_normal(seam);
    let mut worst = (0.0f64, 0.0f64, 0.0f64);
    for k in 0..=32 {
        let s = seam.length() * k as f64 / 32.0;
        let eta = eta0 + 0.5 * (k as f64).sin();
        let pose = task.pose(s, &no_point(), eta, Elbow::Positive).unwrap();
        let tool = task.task().arm().tool_pose(pose.q.as_slice()).unwrap();
        let z = tool.rotation * Vector3::z();
        worst.0 = worst.0.max((z - defined_axis(seam, &n, s)).norm());
        worst.1 = worst
            .1
            .max((tool.translation.vector - seam.at(s).position).norm());
        let roll = task.task().roll_at(pose.q.as_slice(), s).unwrap();
        let gap = roll - eta;
        worst.2 = worst
            .2
            .max((gap - std::f64::consts::TAU * (gap / std::f64::consts::TAU).round()).abs());
    }
    assert!(worst.0 < 1e-10, "tool axis off d(s) by {:e}", worst.0);
    assert!(worst.1 < 1e-10, "tool point off the seam by {:e} m", worst.1);
    assert!(worst.2 < 1e-10, "roll off eta by {:e} rad", worst.2);
}

#[test]
fn panda_poses_hold_the_tilted_frame() {
    let (task, eta0) = panda_task();
    let seam = task.task().seam();
    let n = plane_normal(seam);
    let mut worst = (0.0f64, 0.0f64);
    for k in 0..=32 {
        let s = seam.length() * k as f64 / 32.0;
        let pose = task.pose(s, &no_point(), eta0 + 0.1, Elbow::Positive).unwrap();
        let tool = task.task().arm().tool_pose(pose.q.as_slice()).unwrap();
        let z = tool.rotation * Vector3::z();
        worst.0 = worst.0.max((z - defined_axis(seam, &n, s)).norm());
        let (pose_error, _) = task.task().pose_error(&pose.q, s, eta0 + 0.1).unwrap();
        worst.1 = worst.1.max(pose_error);
    }
    assert!(worst.0 < 1e-10, "tool axis off d(s) by {:e}", worst.0);
    assert!(worst.1 < 1e-9, "tool frame off R(s) Rz(roll) by {:e}", worst.1);
}

fn with_seam_normal(mut s: Scenario, tilt: f64) -> Scenario {
    s.task = match s.task {
        TaskSpec::ToolAxis { .. } => TaskSpec::ToolAxis {
            axis: AxisSpec::SeamNormal,
            tilt,
            work_angle: 0.0,
            plane_normal: None,
        },
        TaskSpec::FullPose { roll, eta_joint, .. } => TaskSpec::FullPose {
            axis: AxisSpec::SeamNormal,
            tilt,
            work_angle: 0.0,
            plane_normal: None,
            roll,
            eta_joint,
        },
        other => other,
    };
    s
}

#[test]
fn tilt_zero_on_the_seam_normal_is_the_fixed_axis() {
    // ur5-torch-circle: the circle's normal is +z and the fixed axis -z.
    let fixed = Scenario::example("ur5-torch-circle").unwrap();
    let normal = with_seam_normal(fixed.clone(), 0.0);
    normal.validate().unwrap();
    let (PreparedTask::Spatial6(a), PreparedTask::Spatial6(b)) = (
        redplan_core::task::prepare(&fixed).unwrap().0,
        redplan_core::task::prepare(&normal).unwrap().0,
    ) else {
        panic!("a 6-axis task");
    };
    let eta0 = a.task().roll(&fixed.arm.urdf().unwrap().seed).unwrap();
    let l = a.task().seam().length();
    for k in 0..=16 {
        let (s, eta) = (l * k as f64 / 16.0, eta0 + 0.2 * (k as f64).cos());
        let pa = a.pose(s, &no_point(), eta, Elbow::Positive).unwrap();
        let pb = b.pose(s, &no_point(), eta, Elbow::Positive).unwrap();
        assert_eq!(pa.q, pb.q, "poses at s = {s}");
        let sa = a.joint_state(&pa, &no_point(), 0.3, 0.7, -1.1);
        let sb = b.joint_state(&pb, &no_point(), 0.3, 0.7, -1.1);
        assert_eq!((sa.qd, sa.qdd), (sb.qd, sb.qdd), "rates at s = {s}");
    }
    let pa = plan(&fixed, PlannerKind::Pinv, &NoProgress).unwrap();
    let pb = plan(&normal, PlannerKind::Pinv, &NoProgress).unwrap();
    assert!(pa.certificate.ok && pb.certificate.ok);
    assert_eq!(pa.speed, pb.speed, "pinv speed");
}

fn refusal(task: TaskSpec, seam: Option<SeamSpec3>) -> String {
    let mut s = Scenario::example("ur5-torch-circle").unwrap();
    s.task = task;
    if let Some(seam) = seam {
        s.path = redplan_core::PathSpec::Spatial { seam };
    }
    s.validate().expect_err("refused").to_string()
}

fn tool_axis(axis: AxisSpec, tilt: f64, work_angle: f64, plane_normal: Option<[f64; 3]>) -> TaskSpec {
    TaskSpec::ToolAxis {
        axis,
        tilt,
        work_angle,
        plane_normal,
    }
}

#[test]
fn the_scenario_syntax_parses_round_trips_and_refuses_bad_input() {
    let text = Scenario::example("ur5-torch-circle").unwrap().to_toml_string();
    // The fixed form is unchanged.
    assert!(
        text.contains("axis = [\n    0.0,\n    0.0,\n    -1.0,\n]")
            || text.contains("axis = [0.0, 0.0, -1.0]"),
        "{text}"
    );
    assert!(!text.contains("tilt"), "{text}");
    let tilted = Scenario::example("ur5-tilted-circle").unwrap();
    let text = tilted.to_toml_string();
    assert!(text.contains("axis = \"seam_normal\""), "{text}");
    let back = Scenario::from_toml_str(&text, "tilted").unwrap();
    assert_eq!(back, tilted);
    let old = text
        .replace("axis = \"seam_normal\"", "axis = [0, 0, -1]")
        .replace(&format!("tilt = {}\n", 15f64.to_radians()), "");
    assert_eq!(
        Scenario::from_toml_str(&old, "old").unwrap().task,
        TaskSpec::tool_axis([0.0, 0.0, -1.0])
    );
    let bad = text.replace("axis = \"seam_normal\"", "axis = \"normal\"");
    let m = Scenario::from_toml_str(&bad, "bad").unwrap_err().to_string();
    assert!(m.contains("seam_normal") && m.contains("task.axis"), "{m}");

    let fixed = AxisSpec::Fixed([0.0, 0.0, -1.0]);
    let m = refusal(tool_axis(fixed, 0.2, 0.0, None), None);
    assert!(m.contains("task.tilt") && m.contains("seam_normal"), "{m}");
    let m = refusal(tool_axis(fixed, 0.0, 0.0, Some([0.0, 0.0, 1.0])), None);
    assert!(m.contains("task.plane_normal"), "{m}");
    let normal = AxisSpec::SeamNormal;
    let m = refusal(tool_axis(normal, 1.6, 0.0, None), None);
    assert!(m.contains("task.tilt"), "{m}");
    let m = refusal(tool_axis(normal, 0.0, f64::NAN, None), None);
    assert!(m.contains("task.work_angle"), "{m}");
    // A line has no plane of its own.
    let line = SeamSpec3::Line {
        start: [0.45, -0.15, 0.2],
        end: [0.45, 0.15, 0.2],
    };
    let m = refusal(tool_axis(normal, 0.2, 0.0, None), Some(line.clone()));
    assert!(m.contains("task.plane_normal") && m.contains("(missing)"), "{m}");
    let m = refusal(
        tool_axis(normal, 0.2, 0.0, Some([0.0, 1.0, 0.0])),
        Some(line.clone()),
    );
    assert!(
        m.contains("task.plane_normal") && m.contains("not in the plane"),
        "{m}"
    );
    let mut ok = Scenario::example("ur5-weld-line").unwrap();
    ok.task = tool_axis(normal, 0.2, 0.0, Some([0.0, 0.0, 1.0]));
    ok.validate().unwrap();
    // A chain whose curvature jumps (line then arc): refused when the axis leans, accepted
    // when it does not.
    let chain = SeamSpec3::Chain {
        pieces: vec![
            SeamPiece3::Line {
                start: [0.45, -0.15, 0.2],
                end: [0.45, -0.05, 0.2],
            },
            SeamPiece3::Arc {
                center: [0.4, -0.05, 0.2],
                normal: [0.0, 0.0, 1.0],
                radius: 0.05,
                start_direction: [1.0, 0.0, 0.0],
                sweep: 1.0,
            },
        ],
    };
    let m = refusal(tool_axis(normal, 0.2, 0.0, None), Some(chain.clone()));
    assert!(m.contains("task.tilt") && m.contains("curvature jumps"), "{m}");
    let mut ok = Scenario::example("ur5-weld-line").unwrap();
    ok.path = redplan_core::PathSpec::Spatial { seam: chain };
    ok.task = tool_axis(normal, 0.0, 0.0, None);
    ok.validate().unwrap();
    // Two arcs meeting tangentially in two planes (a horizontal one, then the vertical plane
    // through its end tangent): the axis would jump.
    let (r, c1) = (0.05, Vector3::new(0.45, -0.1, 0.2));
    let end = c1 + (Vector3::x() * 1f64.sin() - Vector3::y() * 1f64.cos()) * r;
    let n2 = Vector3::new(-(1f64.sin()), 1f64.cos(), 0.0);
    let c2 = end - Vector3::z() * r;
    let bent = SeamSpec3::Chain {
        pieces: vec![
            SeamPiece3::Arc {
                center: [c1.x, c1.y, c1.z],
                normal: [0.0, 0.0, 1.0],
                radius: r,
                start_direction: [0.0, -1.0, 0.0],
                sweep: 1.0,
            },
            SeamPiece3::Arc {
                center: [c2.x, c2.y, c2.z],
                normal: [n2.x, n2.y, n2.z],
                radius: r,
                start_direction: [0.0, 0.0, 1.0],
                sweep: 1.0,
            },
        ],
    };
    Seam3::from_spec(&bent, "seam").unwrap();
    let m = refusal(tool_axis(normal, 0.0, 0.0, None), Some(bent));
    assert!(m.contains("task.axis") && m.contains("another plane"), "{m}");
}

/// `ur5-tilted-circle` plans certified (the cheapest planner), its plan file reads back, and
/// the certificate holds the tool to the tilted axis: the same samples under the scenario with
/// the torch upright (tilt 0) or leaning 5 % more are refused.
#[test]
fn the_tilted_example_plans_certified_and_the_certificate_holds_the_tilt() {
    let scenario = Scenario::example("ur5-tilted-circle").unwrap();
    let p = plan(&scenario, PlannerKind::Fixed, &NoProgress).unwrap_or_else(|e| panic!("{e}"));
    assert!(p.certificate.ok, "{:?}", p.certificate.failures);
    assert!(p.speed > 0.0);
    redplan_core::Plan::from_json_str(&p.to_json_string(), "plan.json").unwrap();
    let tilt = 15f64.to_radians();
    for edited in [0.0, 1.05 * tilt] {
        let s = with_seam_normal(scenario.clone(), edited);
        let c = redplan_core::motion::certificate::certify(&s, p.speed, &p.samples);
        assert!(
            !c.ok,
            "tilt {edited}: the certificate accepts samples of tilt {tilt}"
        );
        let mut q = p.clone();
        q.scenario = s;
        assert!(
            redplan_core::Plan::from_json_str(&q.to_json_string(), "plan.json").is_err(),
            "tilt {edited}: the plan file reads back"
        );
    }
}
