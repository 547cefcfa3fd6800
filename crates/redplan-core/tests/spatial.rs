//! The spatial arm from URDF: RNEA against the Euler-Lagrange equations of energies written here
//! independently (from the velocities of the links, not from RNEA's recursion), the mass matrix
//! against the kinetic energy, the Jacobian and Jdot*qd against finite differences of the tool
//! pose, the lumping of bodies off the chain, and the loader's refusals.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::collections::BTreeMap;
use std::path::PathBuf;

use nalgebra::{DVector, Isometry3, Rotation3, UnitQuaternion, Vector3};
use redplan_core::Error;
use redplan_core::spatial::urdf::urdf_transform;
use redplan_core::spatial::{ChainSpec, SpatialArm, ToolOffset};

use common::{Rng, assert_errors_below, fixture_chain};

fn fixture() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/arm7.urdf")
}

fn fixture_text() -> String {
    std::fs::read_to_string(fixture()).unwrap()
}

fn arm() -> SpatialArm {
    SpatialArm::from_urdf_file(&fixture(), &fixture_chain()).unwrap()
}

const GRAVITY: [f64; 3] = [0.7, -1.3, -9.6];

fn gravity() -> Vector3<f64> {
    Vector3::from(GRAVITY)
}

/// Kinetic energy sum 1/2 m |v_c|^2 + 1/2 w^T I w and potential energy -sum m g . c, from the
/// velocities of the centres of mass: v_c = sum_j z_j x (c - p_j) qd_j, w = sum_j z_j qd_j.
fn energies(arm: &SpatialArm, q: &[f64], qd: &[f64]) -> (f64, f64) {
    let mut frames = Vec::new();
    let mut frame = Isometry3::identity();
    for (joint, &qi) in arm.joints().iter().zip(q) {
        frame *= joint.transform(qi);
        frames.push(frame);
    }
    let axes: Vec<(Vector3<f64>, Vector3<f64>)> = frames
        .iter()
        .zip(arm.joints())
        .map(|(f, j)| (f.rotation * j.axis.into_inner(), f.translation.vector))
        .collect();
    let (mut kinetic, mut potential) = (0.0, 0.0);
    for (i, (frame, joint)) in frames.iter().zip(arm.joints()).enumerate() {
        let body = &joint.body;
        let c = frame * nalgebra::Point3::from(body.com);
        let mut v = Vector3::zeros();
        let mut w = Vector3::zeros();
        for (j, (z, p)) in axes.iter().take(i + 1).enumerate() {
            v += z.cross(&(c.coords - p)) * qd[j];
            w += z * qd[j];
        }
        let r = frame.rotation.to_rotation_matrix();
        let inertia = r.matrix() * body.inertia * r.matrix().transpose();
        kinetic += 0.5 * body.mass * v.norm_squared() + 0.5 * w.dot(&(inertia * w));
        potential -= body.mass * gravity().dot(&c.coords);
    }
    (kinetic, potential)
}

fn lagrangian(arm: &SpatialArm, q: &[f64], qd: &[f64]) -> f64 {
    let (t, v) = energies(arm, q, qd);
    t - v
}

fn shifted(x: &[f64], i: usize, h: f64) -> Vec<f64> {
    let mut y = x.to_vec();
    y[i] += h;
    y
}

/// dL/dqd_i (exact up to rounding by central differences: L is quadratic in qd).
fn momentum(arm: &SpatialArm, q: &[f64], qd: &[f64], i: usize) -> f64 {
    let h = 1e-2;
    (lagrangian(arm, q, &shifted(qd, i, h)) - lagrangian(arm, q, &shifted(qd, i, -h))) / (2.0 * h)
}

/// tau_i = d/dt dL/dqd_i - dL/dq_i along q(t) = q + qd t + qdd t^2 / 2.
fn euler_lagrange(arm: &SpatialArm, q: &[f64], qd: &[f64], qdd: &[f64]) -> Vec<f64> {
    let n = q.len();
    let dt = 1e-4;
    let at = |t: f64| -> (Vec<f64>, Vec<f64>) {
        (
            (0..n).map(|k| q[k] + qd[k] * t + 0.5 * qdd[k] * t * t).collect(),
            (0..n).map(|k| qd[k] + qdd[k] * t).collect(),
        )
    };
    let (qp, qdp) = at(dt);
    let (qm, qdm) = at(-dt);
    let hq = 1e-6;
    (0..n)
        .map(|i| {
            let ddt = (momentum(arm, &qp, &qdp, i) - momentum(arm, &qm, &qdm, i)) / (2.0 * dt);
            let dq = (lagrangian(arm, &shifted(q, i, hq), qd) - lagrangian(arm, &shifted(q, i, -hq), qd))
                / (2.0 * hq);
            ddt - dq
        })
        .collect()
}

#[test]
fn rnea_matches_euler_lagrange_of_the_energies() {
    let arm = arm();
    assert_eq!(arm.dof(), 7);
    let mut rng = Rng::new(11);
    let mut worst = 0.0f64;
    for _ in 0..10 {
        let q = rng.vector(7, -2.5, 2.5);
        let qd = rng.vector(7, -2.0, 2.0);
        let qdd = rng.vector(7, -4.0, 4.0);
        let tau = arm.rnea(&q, &qd, &qdd, &gravity()).unwrap();
        let reference = euler_lagrange(&arm, &q, &qd, &qdd);
        for i in 0..7 {
            let err = (tau[i] - reference[i]).abs() / (1.0 + reference[i].abs());
            worst = worst.max(err);
        }
    }
    assert_errors_below("RNEA", &[("relative difference to Euler-Lagrange", worst, 1e-6)]);
}

#[test]
fn mass_matrix_is_the_kinetic_energy_and_positive_definite() {
    let arm = arm();
    let mut rng = Rng::new(5);
    for _ in 0..10 {
        let q = rng.vector(7, -3.0, 3.0);
        let m = arm.mass_matrix(&q).unwrap();
        // The raw columns (unit accelerations through RNEA) are symmetric on their own.
        let zero = vec![0.0; 7];
        for i in 0..7 {
            let ci = arm
                .rnea(&q, &zero, &shifted(&zero, i, 1.0), &Vector3::zeros())
                .unwrap();
            for j in 0..7 {
                let cj = arm
                    .rnea(&q, &zero, &shifted(&zero, j, 1.0), &Vector3::zeros())
                    .unwrap();
                assert!((ci[j] - cj[i]).abs() < 1e-12, "M[{i},{j}] != M[{j},{i}]");
            }
        }
        assert!(
            m.clone().cholesky().is_some(),
            "M is not positive definite at {q:?}"
        );
        for _ in 0..5 {
            let qd = rng.vector(7, -2.0, 2.0);
            let v = DVector::from_column_slice(&qd);
            let from_m = 0.5 * (v.transpose() * &m * &v)[0];
            let (kinetic, _) = energies(&arm, &q, &qd);
            assert!(
                (from_m - kinetic).abs() < 1e-12 * (1.0 + kinetic),
                "1/2 qd^T M qd = {from_m}, kinetic energy {kinetic}"
            );
        }
        // Gravity torques are the gradient of the potential energy.
        let g = arm.rnea(&q, &zero, &zero, &gravity()).unwrap();
        for i in 0..7 {
            let h = 1e-6;
            let dv = (energies(&arm, &shifted(&q, i, h), &zero).1
                - energies(&arm, &shifted(&q, i, -h), &zero).1)
                / (2.0 * h);
            assert!(
                (g[i] - dv).abs() < 1e-7 * (1.0 + dv.abs()),
                "g[{i}] = {} vs dV/dq = {dv}",
                g[i]
            );
        }
    }
}

/// The rotation vector of a rotation (axis times angle).
fn rotation_vector(r: &UnitQuaternion<f64>) -> Vector3<f64> {
    r.scaled_axis()
}

#[test]
fn jacobian_matches_finite_differences_of_the_tool_pose() {
    let arm = arm();
    let mut rng = Rng::new(3);
    let h = 1e-6;
    let mut worst = 0.0f64;
    for _ in 0..10 {
        let q = rng.vector(7, -3.0, 3.0);
        let jac = arm.jacobian(&q).unwrap();
        for i in 0..7 {
            let plus = arm.tool_pose(&shifted(&q, i, h)).unwrap();
            let minus = arm.tool_pose(&shifted(&q, i, -h)).unwrap();
            let lin = (plus.translation.vector - minus.translation.vector) / (2.0 * h);
            let ang = rotation_vector(&(plus.rotation * minus.rotation.inverse())) / (2.0 * h);
            for k in 0..3 {
                worst = worst.max((jac[(k, i)] - lin[k]).abs());
                worst = worst.max((jac[(k + 3, i)] - ang[k]).abs());
            }
        }
    }
    assert_errors_below("Jacobian", &[("vs finite differences", worst, 1e-8)]);
}

#[test]
fn jdot_qd_matches_finite_differences_of_the_jacobian() {
    let arm = arm();
    let mut rng = Rng::new(9);
    let dt = 1e-6;
    let mut worst = 0.0f64;
    for _ in 0..10 {
        let q = rng.vector(7, -3.0, 3.0);
        let qd = rng.vector(7, -2.0, 2.0);
        let v = DVector::from_column_slice(&qd);
        let qp: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + b * dt).collect();
        let qm: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a - b * dt).collect();
        let fd = (arm.jacobian(&qp).unwrap() * &v - arm.jacobian(&qm).unwrap() * &v) / (2.0 * dt);
        let exact = arm.jdot_qd(&q, &qd).unwrap();
        for k in 0..6 {
            worst = worst.max((fd[k] - exact[k]).abs() / (1.0 + exact[k].abs()));
        }
        // The tool point's acceleration is also RNEA-free: d^2/dt^2 of its position.
        let p = |t: f64| {
            let qt: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + b * t).collect();
            arm.tool_pose(&qt).unwrap().translation.vector
        };
        let h = 1e-4;
        let acc = (p(h) - p(0.0) * 2.0 + p(-h)) / (h * h);
        for k in 0..3 {
            assert!(
                (acc[k] - exact[k]).abs() < 1e-5 * (1.0 + acc[k].abs()),
                "{acc} vs {exact}"
            );
        }
    }
    assert_errors_below("Jdot qd", &[("relative to finite differences", worst, 1e-7)]);
}

#[test]
fn loader_reads_the_chain_limits_and_urdf_rotations() {
    let arm = arm();
    assert_eq!(arm.name(), "test_arm7");
    assert_eq!(arm.joint_names(), ["j1", "j2", "j3", "j4", "j5", "j6", "j7"]);
    assert_eq!(arm.effort_limits(), [90.0, 90.0, 80.0, 80.0, 15.0, 12.0, 12.0]);
    assert_eq!(arm.velocity_limits(), [2.0, 2.0, 2.2, 2.2, 2.6, 2.6, 3.0]);
    assert!(arm.joints()[3].lower.is_infinite() && arm.joints()[3].upper.is_infinite());
    assert_eq!((arm.joints()[0].lower, arm.joints()[0].upper), (-2.9, 2.9));
    // The axis "0.2 0.1 1" is normalised.
    assert!((arm.joints()[2].axis.norm() - 1.0).abs() < 1e-15);
    // URDF rpy is R = Rz(yaw) Ry(pitch) Rx(roll).
    let (r, p, y) = (0.3, -0.7, 1.1);
    let t = urdf_transform([0.0; 3], [r, p, y]);
    let expected = Rotation3::from_axis_angle(&Vector3::z_axis(), y)
        * Rotation3::from_axis_angle(&Vector3::y_axis(), p)
        * Rotation3::from_axis_angle(&Vector3::x_axis(), r);
    assert!((t.rotation.to_rotation_matrix().matrix() - expected.matrix()).norm() < 1e-15);
    // Everything below the base is on some body: the total mass is the sum of the links' masses
    // (base excluded): 4 + 3.5 + 2.7 + 0.4 + 2.2 + 1.4 + 1.1 + 0.6 + 0.7 + 2 * 0.05 + 0.2.
    let total: f64 = arm.joints().iter().map(|j| j.body.mass).sum();
    assert!((total - 16.9).abs() < 1e-12, "total mass {total}");
    let mut lumped = arm.lumped_links().to_vec();
    lumped.sort();
    assert_eq!(lumped, ["camera", "left_finger", "right_finger"]);
}

/// The fingers locked at 0.02 m are the same as fingers written as fixed joints 0.02 m further
/// out, and the camera locked at 0.3 rad the same as a camera fixed at that angle; the cover on a
/// fixed joint is the same as its inertia merged by hand would be (checked through the dynamics).
#[test]
fn lumped_bodies_equal_the_same_bodies_on_fixed_joints() {
    let locked = arm();
    let text = fixture_text()
        .replace(
            r#"<joint name="left_finger_joint" type="prismatic"><parent link="hand"/><child link="left_finger"/><origin xyz="0 0 0.0584" rpy="0 0 0"/>"#,
            r#"<joint name="left_finger_joint" type="fixed"><parent link="hand"/><child link="left_finger"/><origin xyz="0 0.02 0.0584" rpy="0 0 0"/>"#,
        )
        .replace(
            r#"<joint name="camera_joint" type="revolute"><parent link="link5"/><child link="camera"/><origin xyz="0.03 0 0.05" rpy="0 0 0.2"/>"#,
            r#"<joint name="camera_joint" type="fixed"><parent link="link5"/><child link="camera"/><origin xyz="0.03 0 0.05" rpy="0.3 0 0.2"/>"#,
        );
    assert_ne!(text, fixture_text());
    let mut spec = ChainSpec::new("base", "tcp");
    spec.tool_offset = Some(ToolOffset {
        xyz: [0.01, -0.02, 0.03],
        rpy: [0.1, 0.2, -0.3],
    });
    let fixed = SpatialArm::from_urdf_str(&text, "<fixed>", &spec).unwrap();
    // The camera's rpy composition equals rotating about its x axis only because the joint's
    // rotation about x comes after rpy = (0, 0, 0.2): Rz(0.2) Rx(0.3) = rpy(0.3, 0, 0.2).
    let mut rng = Rng::new(21);
    for _ in 0..5 {
        let q = rng.vector(7, -2.0, 2.0);
        let qd = rng.vector(7, -2.0, 2.0);
        let qdd = rng.vector(7, -2.0, 2.0);
        let a = locked.rnea(&q, &qd, &qdd, &gravity()).unwrap();
        let b = fixed.rnea(&q, &qd, &qdd, &gravity()).unwrap();
        assert!((a - b).amax() < 1e-12);
    }
    // Unlocked (all at 0) the fingers sit elsewhere and the torques differ.
    let zero = SpatialArm::from_urdf_file(&fixture(), &spec).unwrap();
    let q = vec![0.3; 7];
    let a = zero.rnea(&q, &[0.0; 7], &[0.0; 7], &gravity()).unwrap();
    let b = fixed.rnea(&q, &[0.0; 7], &[0.0; 7], &gravity()).unwrap();
    assert!((a - b).amax() > 1e-4);
}

#[test]
fn tool_offset_and_tool_link_move_the_tool_frame() {
    let with = arm();
    let without = SpatialArm::from_urdf_file(&fixture(), &ChainSpec::new("base", "tcp")).unwrap();
    let q = [0.1, -0.2, 0.3, 0.4, -0.5, 0.6, 0.7];
    let a = with.tool_pose(&q).unwrap();
    let b = without.tool_pose(&q).unwrap() * urdf_transform([0.01, -0.02, 0.03], [0.1, 0.2, -0.3]);
    assert!((a.to_homogeneous() - b.to_homogeneous()).amax() < 1e-14);
    let flange = SpatialArm::from_urdf_file(&fixture(), &ChainSpec::new("base", "flange")).unwrap();
    let c = flange.tool_pose(&q).unwrap() * urdf_transform([0.0, 0.0, 0.1034], [0.0; 3]);
    assert!((c.to_homogeneous() - without.tool_pose(&q).unwrap().to_homogeneous()).amax() < 1e-14);
    // With the tool link at the flange the hand and fingers hang off the chain: same dynamics.
    let qd = [0.5; 7];
    let t1 = flange.rnea(&q, &qd, &qd, &gravity()).unwrap();
    let t2 = without.rnea(&q, &qd, &qd, &gravity()).unwrap();
    assert!((t1 - t2).amax() < 1e-12);
}

fn urdf_error(result: Result<SpatialArm, Error>) -> (String, String) {
    match result {
        Err(Error::Urdf { element, reason, .. }) => (element, reason),
        other => panic!("expected a URDF error, got {other:?}"),
    }
}

#[test]
fn loader_refuses_what_it_cannot_handle_naming_the_element() {
    let text = fixture_text();
    let spec = ChainSpec::new("base", "tcp");
    // Missing file.
    let missing = SpatialArm::from_urdf_file(&PathBuf::from("/nonexistent/arm.urdf"), &spec);
    assert!(matches!(missing, Err(Error::Io { ref path, .. }) if path.contains("nonexistent")));
    // Not a URDF.
    let bad = SpatialArm::from_urdf_str("<robot name='x'><link name=", "bad.urdf", &spec);
    assert!(matches!(bad, Err(Error::Parse { ref source_name, .. }) if source_name == "bad.urdf"));
    // Unknown links.
    let unknown = SpatialArm::from_urdf_str(&text, "a.urdf", &ChainSpec::new("base", "nope"));
    assert!(matches!(unknown, Err(Error::InvalidParameter { ref field, .. }) if field == "chain.tool_link"));
    // No chain: the camera is not below link7.
    let (element, reason) = urdf_error(SpatialArm::from_urdf_str(
        &text,
        "a.urdf",
        &ChainSpec::new("link7", "camera"),
    ));
    assert_eq!(element, "link 'camera'");
    assert!(
        reason.contains("no chain") && reason.contains("link7"),
        "{reason}"
    );
    // A prismatic joint on the chain.
    let (element, reason) = urdf_error(SpatialArm::from_urdf_str(
        &text,
        "a.urdf",
        &ChainSpec::new("base", "left_finger"),
    ));
    assert_eq!(element, "joint 'left_finger_joint'");
    assert!(reason.contains("prismatic"), "{reason}");
    // A moving link without inertial data.
    let no_mass = text.replace(
        r#"<link name="link2">
    <inertial>
      <origin xyz="0.020 -0.015 0.030" rpy="0.10 -0.05 0.20"/>
      <mass value="3.5"/>"#,
        r#"<link name="link2">
    <inertial>
      <origin xyz="0.020 -0.015 0.030" rpy="0.10 -0.05 0.20"/>
      <mass value="0"/>"#,
    );
    assert_ne!(no_mass, text);
    let (element, reason) = urdf_error(SpatialArm::from_urdf_str(&no_mass, "a.urdf", &spec));
    assert_eq!(element, "link 'link2'");
    assert!(reason.contains("j2") && reason.contains("inertial"), "{reason}");
    // Negative mass.
    let negative = no_mass.replace(r#"<mass value="0"/>"#, r#"<mass value="-1"/>"#);
    let (element, reason) = urdf_error(SpatialArm::from_urdf_str(&negative, "a.urdf", &spec));
    assert_eq!(element, "link 'link2'");
    assert!(reason.contains("negative"), "{reason}");
    // A joint on the chain without an effort limit.
    let no_effort = text.replace(
        r#"effort="80" velocity="2.2"/></joint>"#,
        r#"velocity="2.2"/></joint>"#,
    );
    assert_ne!(no_effort, text);
    let (element, reason) = urdf_error(SpatialArm::from_urdf_str(&no_effort, "a.urdf", &spec));
    assert_eq!(element, "joint 'j3'");
    assert!(reason.contains("effort"), "{reason}");
    // A zero axis.
    let zero_axis = text.replace(r#"<axis xyz="0 1 0"/>"#, r#"<axis xyz="0 0 0"/>"#);
    let (element, _) = urdf_error(SpatialArm::from_urdf_str(&zero_axis, "a.urdf", &spec));
    assert_eq!(element, "joint 'j4'");
    // Locks that name no joint or a chain joint.
    let mut lock = spec.clone();
    lock.locked = BTreeMap::from([("j3".to_string(), 0.1)]);
    assert!(matches!(
        SpatialArm::from_urdf_str(&text, "a.urdf", &lock),
        Err(Error::InvalidParameter { ref field, .. }) if field == "chain.locked.j3"
    ));
    lock.locked = BTreeMap::from([("nope".to_string(), 0.1)]);
    assert!(matches!(
        SpatialArm::from_urdf_str(&text, "a.urdf", &lock),
        Err(Error::InvalidParameter { ref field, .. }) if field == "chain.locked.nope"
    ));
    // Wrong lengths of q.
    let arm = arm();
    assert!(matches!(
        arm.tool_pose(&[0.0; 6]),
        Err(Error::InvalidParameter { ref field, .. }) if field == "q"
    ));
    assert!(matches!(
        arm.rnea(&[0.0; 7], &[0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0], &[0.0; 7], &gravity()),
        Err(Error::InvalidParameter { ref field, .. }) if field == "qd[2]"
    ));
    // A moving link with no <inertial> element at all.
    let start = text.find("<link name=\"link4\">").unwrap();
    let end = start + text[start..].find("</link>").unwrap() + "</link>".len();
    let bare = format!("{}<link name=\"link4\"/>{}", &text[..start], &text[end..]);
    let (element, reason) = urdf_error(SpatialArm::from_urdf_str(&bare, "a.urdf", &spec));
    assert_eq!(element, "link 'link4'");
    assert!(
        reason.contains("j4") && reason.contains("no inertial data"),
        "{reason}"
    );
    // Malformed text is refused, never a panic.
    for junk in [
        "",
        "<robot/>",
        "not xml at all",
        "<robot name='r'><link name='a'/><joint name='j' type='revolute'></joint></robot>",
        "<robot name='r'><link name='a'><inertial><mass value='x'/></inertial></link></robot>",
        "\u{0}\u{1}<<<>>>",
    ] {
        let result = SpatialArm::from_urdf_str(junk, "junk.urdf", &spec);
        assert!(result.is_err(), "{junk:?} was accepted");
        assert!(result.unwrap_err().is_bad_input());
    }
    // Every refusal is bad input.
    assert!(missing.unwrap_err().is_bad_input());
}

/// The fixture with `<mimic .../>` (the attributes `mimic`) added to the joint `joint`.
fn with_mimic(text: &str, joint: &str, mimic: &str) -> String {
    let start = text.find(&format!("<joint name=\"{joint}\"")).unwrap();
    let end = start + text[start..].find("</joint>").unwrap();
    format!("{}<mimic {mimic}/>{}", &text[..end], &text[end..])
}

fn invalid(result: Result<SpatialArm, Error>) -> (String, String) {
    match result {
        Err(Error::InvalidParameter { field, reason, .. }) => (field, reason),
        other => panic!("expected an invalid parameter, got {other:?}"),
    }
}

/// The same dynamics at random states (the lumped bodies are where the locks put them).
fn assert_same_dynamics(a: &SpatialArm, b: &SpatialArm) {
    let mut rng = Rng::new(37);
    for _ in 0..3 {
        let q = rng.vector(7, -2.0, 2.0);
        let qd = rng.vector(7, -2.0, 2.0);
        let qdd = rng.vector(7, -2.0, 2.0);
        let ta = a.rnea(&q, &qd, &qdd, &gravity()).unwrap();
        let tb = b.rnea(&q, &qd, &qdd, &gravity()).unwrap();
        assert!((&ta - &tb).amax() < 1e-12, "{ta} vs {tb}");
    }
}

/// A joint that mimics a locked joint sits at multiplier * q + offset, through mimics of
/// mimics too: the same arm as one whose URDF has no mimic and locks each joint there by hand.
#[test]
fn mimic_joints_follow_the_joint_they_mimic() {
    let text = fixture_text();
    // The right finger follows the left one (locked at 0.02) to 0.5 * 0.02 + 0.005 = 0.015.
    let mimic = with_mimic(
        &text,
        "right_finger_joint",
        r#"joint="left_finger_joint" multiplier="0.5" offset="0.005""#,
    );
    let follows = SpatialArm::from_urdf_str(&mimic, "a.urdf", &fixture_chain()).unwrap();
    let mut by_hand = fixture_chain();
    by_hand.locked.insert("right_finger_joint".into(), 0.015);
    let locked = SpatialArm::from_urdf_str(&text, "a.urdf", &by_hand).unwrap();
    assert_same_dynamics(&follows, &locked);
    assert!((follows.locked_positions()["right_finger_joint"] - 0.015).abs() < 1e-15);
    // Not the arm with the right finger at 0: the mimic moved it.
    let unmoved = SpatialArm::from_urdf_str(&text, "a.urdf", &fixture_chain()).unwrap();
    let q = vec![0.3; 7];
    let a = follows.rnea(&q, &[0.0; 7], &[0.0; 7], &gravity()).unwrap();
    let b = unmoved.rnea(&q, &[0.0; 7], &[0.0; 7], &gravity()).unwrap();
    let moved = (a - b).amax();
    assert!(moved > 1e-5, "{moved}");
    // Multiplier and offset default to 1 and 0: the right finger at 0.02 like the left.
    let plain = with_mimic(&text, "right_finger_joint", r#"joint="left_finger_joint""#);
    let follows = SpatialArm::from_urdf_str(&plain, "a.urdf", &fixture_chain()).unwrap();
    by_hand.locked.insert("right_finger_joint".into(), 0.02);
    assert_same_dynamics(
        &follows,
        &SpatialArm::from_urdf_str(&text, "a.urdf", &by_hand).unwrap(),
    );
    // Locking the mimic joint too is accepted when it agrees with the rule (within rounding).
    let mut agreeing = fixture_chain();
    agreeing.locked.insert("right_finger_joint".into(), 0.02 + 5e-13);
    assert!(SpatialArm::from_urdf_str(&plain, "a.urdf", &agreeing).is_ok());
    // A mimic of an unlocked joint follows it at 0: only the offset moves it.
    let mut free = fixture_chain();
    free.locked.remove("left_finger_joint");
    let offset = with_mimic(
        &text,
        "right_finger_joint",
        r#"joint="left_finger_joint" multiplier="3" offset="0.01""#,
    );
    let arm = SpatialArm::from_urdf_str(&offset, "a.urdf", &free).unwrap();
    assert_eq!(arm.locked_positions().get("right_finger_joint"), Some(&0.01));
}

#[test]
fn a_chain_of_mimics_is_followed_to_the_joint_that_moves_on_its_own() {
    let text = fixture_text();
    // camera (revolute) <- right finger <- left finger (0.02): right = 2 * 0.02 - 0.01 = 0.03,
    // camera = -10 * 0.03 + 0.4 = 0.1.
    let chained = with_mimic(
        &with_mimic(
            &text,
            "right_finger_joint",
            r#"joint="left_finger_joint" multiplier="2" offset="-0.01""#,
        ),
        "camera_joint",
        r#"joint="right_finger_joint" multiplier="-10" offset="0.4""#,
    );
    let mut spec = fixture_chain();
    spec.locked.remove("camera_joint");
    let follows = SpatialArm::from_urdf_str(&chained, "a.urdf", &spec).unwrap();
    let positions = follows.locked_positions();
    assert!((positions["right_finger_joint"] - 0.03).abs() < 1e-15);
    assert!((positions["camera_joint"] - 0.1).abs() < 1e-15);
    let mut by_hand = spec.clone();
    by_hand.locked.insert("right_finger_joint".into(), 0.03);
    by_hand
        .locked
        .insert("camera_joint".into(), positions["camera_joint"]);
    assert_same_dynamics(
        &follows,
        &SpatialArm::from_urdf_str(&text, "a.urdf", &by_hand).unwrap(),
    );
    // A long chain of mimics (each a finger following the one before) resolves in one pass.
    let mut extra = String::new();
    for k in 0..3000 {
        let parent = if k == 0 {
            "hand".to_string()
        } else {
            format!("f{}", k - 1)
        };
        let follow = if k == 0 {
            "left_finger_joint".to_string()
        } else {
            format!("m{}", k - 1)
        };
        extra += &format!(
            r#"<link name="f{k}"/><joint name="m{k}" type="prismatic"><parent link="{parent}"/><child link="f{k}"/><axis xyz="0 1 0"/><limit lower="0" upper="1" effort="1" velocity="1"/><mimic joint="{follow}" multiplier="1" offset="0.0001"/></joint>"#
        );
    }
    let long = text.replace("</robot>", &format!("{extra}</robot>"));
    let arm = SpatialArm::from_urdf_str(&long, "long.urdf", &fixture_chain()).unwrap();
    assert!((arm.locked_positions()["m2999"] - (0.02 + 3000.0 * 0.0001)).abs() < 1e-9);
}

#[test]
fn bad_mimics_are_refused_naming_the_joints() {
    let text = fixture_text();
    let spec = fixture_chain();
    // A cycle: the fingers mimic each other.
    let cycle = with_mimic(
        &with_mimic(&text, "left_finger_joint", r#"joint="right_finger_joint""#),
        "right_finger_joint",
        r#"joint="left_finger_joint""#,
    );
    let (element, reason) = urdf_error(SpatialArm::from_urdf_str(&cycle, "a.urdf", &spec));
    assert_eq!(element, "joint 'left_finger_joint'");
    assert!(
        reason.contains("'left_finger_joint', 'right_finger_joint' form a cycle"),
        "{reason}"
    );
    // A joint that mimics itself is a cycle of one.
    let own = with_mimic(&text, "camera_joint", r#"joint="camera_joint""#);
    let (element, reason) = urdf_error(SpatialArm::from_urdf_str(&own, "a.urdf", &spec));
    assert_eq!(element, "joint 'camera_joint'");
    assert!(reason.contains("'camera_joint' form a cycle"), "{reason}");
    // A mimic naming no joint.
    let nowhere = with_mimic(&text, "right_finger_joint", r#"joint="nope""#);
    let (element, reason) = urdf_error(SpatialArm::from_urdf_str(&nowhere, "a.urdf", &spec));
    assert_eq!(element, "joint 'right_finger_joint'");
    assert!(
        reason.contains(r#"<mimic joint="nope"> names a joint the URDF does not have"#),
        "{reason}"
    );
    // A side joint following a joint of the chain would move with the arm, not stay locked.
    let moving = with_mimic(&text, "camera_joint", r#"joint="j5""#);
    let (element, reason) = urdf_error(SpatialArm::from_urdf_str(&moving, "a.urdf", &spec));
    assert_eq!(element, "joint 'camera_joint'");
    assert!(reason.contains("mimics the joint 'j5' of the chain"), "{reason}");
    // A joint of the chain that mimics another is not an independent joint.
    let coupled = with_mimic(&text, "j3", r#"joint="j2""#);
    let (element, reason) = urdf_error(SpatialArm::from_urdf_str(&coupled, "a.urdf", &spec));
    assert_eq!(element, "joint 'j3'");
    assert!(
        reason.contains("mimics the joint 'j2', so it is not an independent joint"),
        "{reason}"
    );
    // Non-finite numbers in the rule.
    let nan = with_mimic(
        &text,
        "right_finger_joint",
        r#"joint="left_finger_joint" multiplier="nan""#,
    );
    let (element, reason) = urdf_error(SpatialArm::from_urdf_str(&nan, "a.urdf", &spec));
    assert_eq!(element, "joint 'right_finger_joint'");
    assert!(
        reason.contains("<mimic multiplier offset> must be finite"),
        "{reason}"
    );
}

#[test]
fn locks_that_disagree_with_a_mimic_or_leave_the_limits_are_refused_naming_the_field() {
    let text = fixture_text();
    let plain = with_mimic(&text, "right_finger_joint", r#"joint="left_finger_joint""#);
    // The right finger follows the left one to 0.02: locking it at 0.01 contradicts the URDF.
    let mut spec = fixture_chain();
    spec.locked.insert("right_finger_joint".into(), 0.01);
    let (field, reason) = invalid(SpatialArm::from_urdf_str(&plain, "a.urdf", &spec));
    assert_eq!(field, "chain.locked.right_finger_joint");
    assert!(
        reason.contains("disagrees with the URDF")
            && reason.contains("follows the joint 'left_finger_joint' by <mimic> (multiplier 1, offset 0)")
            && reason.contains("puts it at 0.02 with 'left_finger_joint' at 0.02"),
        "{reason}"
    );
    // Nor is 1e-9 away rounding.
    spec.locked.insert("right_finger_joint".into(), 0.02 + 1e-9);
    let (field, _) = invalid(SpatialArm::from_urdf_str(&plain, "a.urdf", &spec));
    assert_eq!(field, "chain.locked.right_finger_joint");
    // A lock that moves its mimic outside the mimic's limits names the lock.
    let triple = with_mimic(
        &text,
        "right_finger_joint",
        r#"joint="left_finger_joint" multiplier="3""#,
    );
    let (field, reason) = invalid(SpatialArm::from_urdf_str(&triple, "a.urdf", &fixture_chain()));
    assert_eq!(field, "chain.locked.left_finger_joint");
    assert!(
        reason.contains("puts the joint 'right_finger_joint' at 0.06")
            && reason.contains("is outside the joint's limits [0, 0.04]"),
        "{reason}"
    );
    // An offset alone that puts the mimic outside its limits is the URDF's fault.
    let mut free = fixture_chain();
    free.locked.remove("left_finger_joint");
    let off = with_mimic(
        &text,
        "right_finger_joint",
        r#"joint="left_finger_joint" offset="-0.01""#,
    );
    let (element, reason) = urdf_error(SpatialArm::from_urdf_str(&off, "a.urdf", &free));
    assert_eq!(element, "joint 'right_finger_joint'");
    assert!(
        reason.contains("puts it at -0.01 with 'left_finger_joint' at 0")
            && reason.contains("is outside the joint's limits [0, 0.04]"),
        "{reason}"
    );
}

#[test]
fn ur5_fixture_has_the_published_limits_and_masses() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/ur5.urdf");
    let arm = SpatialArm::from_urdf_file(&path, &ChainSpec::new("world", "tool0")).unwrap();
    assert_eq!(arm.effort_limits(), [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]);
    let masses: Vec<f64> = arm.joints().iter().map(|j| j.body.mass).collect();
    assert_eq!(masses, [3.7, 8.393, 2.275, 1.219, 1.219, 0.1879]);
    // Stretched up (q2 = -pi/2, q4 = -pi/2) the tool is at the published heights and offsets.
    let q = [
        0.0,
        -std::f64::consts::FRAC_PI_2,
        0.0,
        -std::f64::consts::FRAC_PI_2,
        0.0,
        0.0,
    ];
    let p = arm.tool_pose(&q).unwrap().translation.vector;
    let height = 0.089159 + 0.425 + 0.39225 + 0.09465;
    assert!((p.z - height).abs() < 1e-9, "{p}");
    assert!((p.y - (0.13585 - 0.1197 + 0.093 + 0.0823)).abs() < 1e-9, "{p}");
}

/// A point payload of mass m at c in the tool frame adds, at rest, the torques that hold its
/// weight: J_c(q)^T (-m g), with J_c the linear Jacobian of c (the tool frame moved to c); and
/// a payload with inertia adds, at any motion, what the Euler-Lagrange equations of the energies
/// with that body say.
#[test]
fn a_payload_adds_the_torques_of_its_weight_and_of_its_motion() {
    let base = arm();
    let spec = fixture_chain();
    let com = [0.02, -0.03, 0.07];
    let mut point = spec.clone();
    point.payload = Some(redplan_core::spatial::Payload {
        mass: 2.0,
        com,
        inertia: Default::default(),
    });
    let loaded = SpatialArm::from_urdf_file(&fixture(), &point).unwrap();
    // The same tool frame moved to the payload's centre of mass.
    let mut at_com = spec.clone();
    let offset = urdf_transform([0.01, -0.02, 0.03], [0.1, 0.2, -0.3]) * urdf_transform(com, [0.0; 3]);
    at_com.tool_offset = Some(ToolOffset {
        xyz: offset.translation.vector.into(),
        rpy: offset.rotation.euler_angles().into(),
    });
    let lever = SpatialArm::from_urdf_file(&fixture(), &at_com).unwrap();
    let mut rng = Rng::new(7);
    let n = base.dof();
    for _ in 0..5 {
        let q = rng.vector(n, -1.5, 1.5);
        let zero = vec![0.0; n];
        let added = loaded.rnea(&q, &zero, &zero, &gravity()).unwrap()
            - base.rnea(&q, &zero, &zero, &gravity()).unwrap();
        let jac = lever.jacobian(&q).unwrap();
        let expected = jac.fixed_rows::<3>(0).transpose() * (-2.0 * gravity());
        assert!((&added - &expected).amax() < 1e-12, "{added} vs {expected}");
    }
    // With inertia, the whole dynamics against Euler-Lagrange.
    let mut full = spec;
    full.payload = Some(redplan_core::spatial::Payload {
        mass: 2.0,
        com,
        inertia: redplan_core::spatial::PayloadInertia {
            ixx: 0.02,
            iyy: 0.015,
            izz: 0.01,
            ixy: 0.002,
            ixz: -0.001,
            iyz: 0.0015,
        },
    });
    let loaded = SpatialArm::from_urdf_file(&fixture(), &full).unwrap();
    for _ in 0..3 {
        let (q, qd, qdd) = (
            rng.vector(n, -1.5, 1.5),
            rng.vector(n, -1.0, 1.0),
            rng.vector(n, -2.0, 2.0),
        );
        let tau = loaded.rnea(&q, &qd, &qdd, &gravity()).unwrap();
        let el = euler_lagrange(&loaded, &q, &qd, &qdd);
        let diff = tau
            .iter()
            .zip(&el)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(diff < 1e-5, "{tau} vs {el:?}");
        assert!((&tau - base.rnea(&q, &qd, &qdd, &gravity()).unwrap()).amax() > 0.1);
    }
}

#[test]
fn a_payload_no_rigid_body_has_is_refused_naming_the_field() {
    let cases = [
        (0.0, [0.01, 0.01, 0.01], "chain.payload.mass"),
        (f64::NAN, [0.01, 0.01, 0.01], "chain.payload.mass"),
        (1.0, [-0.01, 0.01, 0.01], "chain.payload.inertia"),
        // One moment above the sum of the other two.
        (1.0, [0.05, 0.01, 0.01], "chain.payload.inertia"),
        (1.0, [f64::INFINITY, 0.01, 0.01], "chain.payload.inertia"),
    ];
    for (mass, [ixx, iyy, izz], field) in cases {
        let mut spec = ChainSpec::new("base", "tcp");
        spec.payload = Some(redplan_core::spatial::Payload {
            mass,
            com: [0.0; 3],
            inertia: redplan_core::spatial::PayloadInertia {
                ixx,
                iyy,
                izz,
                ..Default::default()
            },
        });
        match SpatialArm::from_urdf_file(&fixture(), &spec) {
            Err(Error::InvalidParameter { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{mass} {ixx}: expected {field}, got {other:?}"),
        }
    }
}
