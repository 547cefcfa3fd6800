//! The rapier3d-f64 replay of spatial plans (`replay::spatial`): on a smooth motion of the UR5 and of the
//! Panda (fingers locked and, in rapier, separate bodies on fixed joints) the torques the engine
//! needs agree with our RNEA's to 1e-6 of the limits and the open-loop replay of those torques
//! keeps the tool on the planned one; a wrong plan (torques 5 % high, or a link 5 % heavier in
//! the planner's model) is caught.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::path::PathBuf;

use common::fixture_chain;
use nalgebra::Vector3;
use redplan_core::replay::spatial::TORQUE_AGREEMENT;
use redplan_core::replay::{ReplayReport, ReplaySettings, SpatialSample, replay_spatial};
use redplan_core::spatial::{ChainSpec, SpatialArm, UrdfSource};

const GRAVITY: [f64; 3] = [0.0, 0.0, -9.81];

/// A model of the repository's `models/`, or the 7-axis test fixture (oblique axes, rotated
/// inertials, combined rpy, fixed joints with mass on the chain, bodies off the chain).
fn model(name: &str) -> PathBuf {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    if name == "arm7.urdf" {
        root.join("tests/data/arm7.urdf")
    } else {
        root.join("../../models").join(name)
    }
}

fn ur5_spec() -> ChainSpec {
    ChainSpec::new("base_link", "tool0")
}

fn panda_spec() -> ChainSpec {
    let mut spec = ChainSpec::new("panda_link0", "panda_hand_tcp");
    spec.locked.insert("panda_finger_joint1".into(), 0.03);
    spec
}

/// q_i(t) = q0_i + a_i sin(w_i t + phi_i) over 0.4 s, with its exact rates and accelerations,
/// and the torques of `arm` (our RNEA) for it.
fn smooth_motion(arm: &SpatialArm, q0: &[f64]) -> Vec<SpatialSample> {
    let n = q0.len();
    let samples = 81;
    let duration = 0.4;
    (0..samples)
        .map(|k| {
            let t = duration * k as f64 / (samples - 1) as f64;
            let mut q = vec![0.0; n];
            let mut qd = vec![0.0; n];
            let mut qdd = vec![0.0; n];
            for i in 0..n {
                let (a, w, phi) = (0.3 - 0.02 * i as f64, 2.0 + 0.7 * i as f64, 0.4 * i as f64);
                q[i] = q0[i] + a * (w * t + phi).sin();
                qd[i] = a * w * (w * t + phi).cos();
                qdd[i] = -a * w * w * (w * t + phi).sin();
            }
            let tau = arm.rnea(&q, &qd, &qdd, &Vector3::from(GRAVITY)).unwrap();
            SpatialSample {
                t,
                q,
                qd,
                qdd,
                tau: tau.iter().copied().collect(),
            }
        })
        .collect()
}

const UR5_Q0: [f64; 6] = [0.3, -1.2, 1.5, -1.9, -1.57, 0.2];
const PANDA_Q0: [f64; 7] = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];
const FIXTURE_Q0: [f64; 7] = [0.98, -0.19, -1.84, 1.33, -1.28, 1.88, 0.75];

fn replay(file: &str, spec: &ChainSpec, samples: &[SpatialSample]) -> ReplayReport {
    replay_spatial(
        &UrdfSource::Path(model(file)),
        spec,
        GRAVITY,
        samples,
        &ReplaySettings::quick(),
    )
    .unwrap()
}

fn worst(values: &[f64]) -> f64 {
    values.iter().copied().fold(0.0, f64::max)
}

#[test]
fn engine_agrees_with_the_plan_on_a_smooth_motion_of_the_ur5_the_panda_and_the_fixture() {
    for (file, spec, q0) in [
        ("ur5.urdf", ur5_spec(), UR5_Q0.to_vec()),
        ("panda.urdf", panda_spec(), PANDA_Q0.to_vec()),
        ("arm7.urdf", fixture_chain(), FIXTURE_Q0.to_vec()),
    ] {
        let text = std::fs::read_to_string(model(file)).unwrap();
        let arm = SpatialArm::from_urdf_str(&text, file, &spec).unwrap();
        let samples = smooth_motion(&arm, &q0);
        let source = UrdfSource::Text {
            text,
            name: file.to_string(),
        };
        let report = replay_spatial(&source, &spec, GRAVITY, &samples, &ReplaySettings::quick()).unwrap();
        println!(
            "{file}: torque difference {:?} of the limits, engine ratio {:.4}, tool drift {:.3e} m / {:.3e} rad, joint drift {:.3e} rad, {} steps",
            report.torque_difference,
            report.worst_engine_torque_ratio(),
            report.hand_drift,
            report.rotation_drift.unwrap_or(f64::NAN),
            worst(&report.joint_drift),
            report.steps
        );
        assert!(
            worst(&report.torque_difference) < TORQUE_AGREEMENT,
            "{file}: the engine's torques differ from RNEA's by {:?} of the limits",
            report.torque_difference
        );
        assert!(
            report.hand_drift < 1e-4,
            "{file}: the tool drifts {:e} m",
            report.hand_drift
        );
        assert!(report.ok(), "{file}: {:?}", report.failures());
        // The engine needs real torques: not everything is zero.
        assert!(
            report.worst_engine_torque_ratio() > 0.05,
            "{file}: {}",
            report.worst_engine_torque_ratio()
        );
    }
}

#[test]
fn a_wrong_plan_is_caught() {
    let spec = ur5_spec();
    let arm = SpatialArm::from_urdf_file(&model("ur5.urdf"), &spec).unwrap();
    // Torques 5 % high.
    let mut samples = smooth_motion(&arm, &UR5_Q0);
    for s in &mut samples {
        for t in &mut s.tau {
            *t *= 1.05;
        }
    }
    // A wrong plan fails the replay, its torques off the engine's by more than 1e-3 of a limit.
    let caught = |samples: &[SpatialSample], what: &str| {
        let report = replay("ur5.urdf", &spec, samples);
        assert!(!report.ok(), "{what} passes");
        let difference = worst(&report.torque_difference);
        assert!(difference > 1e-3, "{what}: {:?}", report.torque_difference);
        report
    };
    let report = caught(&samples, "torques 5 % high");
    assert!(
        report.hand_drift > 1e-4,
        "the open-loop tool should leave the plan: {:e}",
        report.hand_drift
    );

    // The planner's model has the forearm 5 % heavier than the URDF the engine reads.
    let text = std::fs::read_to_string(model("ur5.urdf")).unwrap();
    let heavier = text.replacen("<mass value=\"2.275\"/>", "<mass value=\"2.38875\"/>", 1);
    assert_ne!(text, heavier, "the forearm's mass is in the file");
    let wrong = SpatialArm::from_urdf_str(&heavier, "heavier.urdf", &spec).unwrap();
    let samples = smooth_motion(&wrong, &UR5_Q0);
    caught(&samples, "a 5 % heavier forearm");
}

#[test]
fn bad_samples_are_refused_naming_the_field() {
    let spec = ur5_spec();
    let arm = SpatialArm::from_urdf_file(&model("ur5.urdf"), &spec).unwrap();
    let mut samples = smooth_motion(&arm, &UR5_Q0);
    samples[3].qd.pop();
    // The message of the replay's refusal of `samples` on the chain `spec` of the model `urdf`.
    let refusal = |urdf: &str, spec: &ChainSpec, samples: &[SpatialSample], settings: &ReplaySettings| {
        let source = UrdfSource::Path(model(urdf));
        replay_spatial(&source, spec, GRAVITY, samples, settings)
            .unwrap_err()
            .to_string()
    };
    let quick = ReplaySettings::quick();
    let err = refusal("ur5.urdf", &spec, &samples, &quick);
    assert!(err.contains("samples[3].qd"), "{err}");
    let err = refusal("nope.urdf", &spec, &samples, &quick);
    assert!(err.contains("nope.urdf"), "{err}");
    let settings = ReplaySettings { step: 0.0, ..quick };
    let err = refusal("ur5.urdf", &spec, &samples, &settings);
    assert!(err.contains("replay.step"), "{err}");
    // The fixture's hand with products of inertia too large for its moments: no rigid body has
    // that tensor (rapier could not represent it), and the replay refuses it naming the link.
    let fixture = SpatialArm::from_urdf_file(&model("arm7.urdf"), &fixture_chain()).unwrap();
    let samples = smooth_motion(&fixture, &FIXTURE_Q0);
    let text = std::fs::read_to_string(model("arm7.urdf")).unwrap();
    let hand = r#"<inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0025" iyz="0" izz="0.0017"/>"#;
    assert!(text.contains(hand), "the hand's tensor is in the file");
    let source = UrdfSource::Text {
        text: text.replace(
            hand,
            r#"<inertia ixx="0.001" ixy="0.0011" ixz="-0.0007" iyy="0.0025" iyz="0.0005" izz="0.0017"/>"#,
        ),
        name: "unphysical.urdf".to_string(),
    };
    let err = replay_spatial(&source, &fixture_chain(), GRAVITY, &samples, &quick)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("unphysical.urdf: link 'hand'") && err.contains("not a rigid body's inertia"),
        "{err}"
    );
}

/// The full-pose task's own motion (tool on a 100 mm circle, pointing down, eta = q7 swinging)
/// at 0.25 m/s with gravity, over the first quarter of the circle: its torques are the engine's
/// too, and the open-loop tool stays on the planned one. (Over the whole circle, 1.26 s, the
/// open-loop drift is rapier's first-order integration error: 1.9e-3 m at 0.1 ms steps, 1.6e-4 m
/// at 10 us, 3.0e-5 m at 2.5 us, 4 substeps each, 1001 samples; the refinement the replay does
/// by itself is shown here on the quarter.)
#[test]
fn a_full_pose_motion_of_the_panda_replays_in_the_engine() {
    use redplan_core::Elbow;
    use redplan_core::task::ArmTask;
    use redplan_core::task::{FullPoseSeamTask, FullPoseTask};
    let spec = panda_spec();
    let arm = SpatialArm::from_urdf_file(&model("panda.urdf"), &spec).unwrap();
    let pose = arm.tool_pose(&PANDA_Q0).unwrap();
    let seam = common::circle_through(pose.translation.vector, Vector3::z(), Vector3::x(), 0.05);
    let task = FullPoseTask::new(arm, seam, pose.rotation.to_rotation_matrix(), 6).unwrap();
    let task = FullPoseSeamTask::new(task, &PANDA_Q0, Vector3::from(GRAVITY), false).unwrap();
    let (v, eta0) = (0.25, PANDA_Q0[6]);
    let lap = task.task().seam().length() / v;
    let duration = lap / 4.0;
    let point = common::no_point();
    let count = 250;
    let samples: Vec<SpatialSample> = (0..=count)
        .map(|k| {
            let t = duration * k as f64 / count as f64;
            let w = std::f64::consts::TAU / lap;
            let (eta, eta_dot, eta_ddot) = (
                eta0 + 0.4 * (w * t).sin(),
                0.4 * w * (w * t).cos(),
                -0.4 * w * w * (w * t).sin(),
            );
            let pose = task.pose(v * t, &point, eta, Elbow::Positive).unwrap();
            let state = task.joint_state(&pose, &point, v, eta_dot, eta_ddot);
            let tau = task.torques(&pose, &state.qd, &state.qdd, true);
            SpatialSample {
                t,
                q: state.q.as_slice().to_vec(),
                qd: state.qd.as_slice().to_vec(),
                qdd: state.qdd.as_slice().to_vec(),
                tau: tau.as_slice().to_vec(),
            }
        })
        .collect();
    let report = replay("panda.urdf", &spec, &samples);
    println!(
        "panda full-pose quarter circle: torque difference {:.3e} of the limits, engine ratio {:.4}, tool drift {:.3e} m / {:.3e} rad over {duration:.3} s, drift by step {:?}",
        worst(&report.torque_difference),
        report.worst_engine_torque_ratio(),
        report.hand_drift,
        report.rotation_drift.unwrap_or(f64::NAN),
        report.drift_by_step
    );
    assert!(worst(&report.torque_difference) < TORQUE_AGREEMENT);
    assert!(report.ok(), "{:?}", report.failures());
}

/// A 5 kg payload off-centre on the UR5's tool (tool offset and rotated frame): our loader lumps
/// it onto the last body, rapier adds it to the tool link's body; they agree to 1e-6 of the
/// limits, and a replay without the payload disagrees with the payload's plan by far more.
#[test]
fn a_payload_at_the_tool_is_the_same_body_in_the_planner_and_in_rapier() {
    let mut spec = ur5_spec();
    spec.tool_offset = Some(redplan_core::spatial::ToolOffset {
        xyz: [0.01, 0.0, 0.15],
        rpy: [0.2, -0.1, 0.3],
    });
    spec.payload = Some(redplan_core::spatial::Payload {
        mass: 5.0,
        com: [0.0, 0.05, -0.08],
        inertia: redplan_core::spatial::PayloadInertia {
            ixx: 0.012,
            iyy: 0.011,
            izz: 0.004,
            ixy: 0.001,
            ..Default::default()
        },
    });
    let arm = SpatialArm::from_urdf_file(&model("ur5.urdf"), &spec).unwrap();
    let samples = smooth_motion(&arm, &UR5_Q0);
    let with = replay("ur5.urdf", &spec, &samples);
    assert!(
        worst(&with.torque_difference) < TORQUE_AGREEMENT,
        "{:?}",
        with.torque_difference
    );
    assert!(with.ok(), "{:?}", with.failures());
    let without = ChainSpec {
        payload: None,
        ..spec.clone()
    };
    let report = replay("ur5.urdf", &without, &samples);
    assert!(
        worst(&report.torque_difference) > 1e-2,
        "{:?}",
        report.torque_difference
    );
}
