//! The seam (`task`): the generic planar task against the closed form and against independent
//! kinematics, the 4-link nozzle task, equivalent problems that must plan the same speed, and the
//! zero-redundancy task against the time-scaling formula.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use redplan_core::ScenarioPath;
use std::f64::consts::TAU;

use common::paths::{circle, rounded_rectangle, turn};
use common::{Rng, random_state};
use nalgebra::Vector3;
use redplan_core::planar::arm::Link;
use redplan_core::planar::dynamics::inverse_dynamics;
use redplan_core::planar::kinematics::{Arm3, augmented_jacobian, forward_kinematics, jacobian, jdot_qd};
use redplan_core::planar::path::Direction;
use redplan_core::scenario::GlobalSettings;
use redplan_core::task::{ArmTask, PlanarTask, PreparedTask, prepare};
use redplan_core::{
    AngleReference, Arm, Elbow, NoProgress, Path, PathSpec, PlannerKind, Scenario, TaskSpec, plan,
};

fn paths() -> Vec<PathSpec> {
    vec![
        PathSpec::paper_circle(),
        PathSpec::Line {
            start: [0.2, -0.05],
            end: [0.3, 0.05],
        },
        turn([0.1, 0.2], 0.02, 1.0, Direction::Cw),
    ]
}

#[test]
fn newton_ik_agrees_with_the_closed_form_in_q_and_its_path_derivatives() {
    let arm = Arm::paper();
    let mut rng = Rng::new(31);
    for spec in paths() {
        let path = spec.build("path").expect("path");
        let closed = PlanarTask::<3>::new(&arm, &TaskSpec::Position, &path, &Elbow::BOTH).expect("task");
        let newton =
            PlanarTask::<3>::with_newton_ik(&arm, &TaskSpec::Position, &path, &Elbow::BOTH).expect("task");
        assert!(closed.closed_form() && !newton.closed_form());
        let mut compared = 0;
        for _ in 0..400 {
            let (s, point, eta, elbow) = random_state(&mut rng, &path);
            let (deta, ddeta) = (rng.uniform(-50.0, 50.0), rng.uniform(-1e4, 1e4));
            let a = closed.pose(s, &point, eta, elbow);
            let b = newton.pose(s, &point, eta, elbow);
            let (Some(a), Some(b)) = (a, b) else {
                // Both must agree on reachability away from the boundary of reach.
                assert_eq!(a.is_some(), b.is_some(), "s = {s}, eta = {eta}, {elbow:?}");
                continue;
            };
            let ga = closed.joint_state(&a, &point, 1.0, deta, ddeta);
            let gb = newton.joint_state(&b, &point, 1.0, deta, ddeta);
            let gap = |x: &Vector3<f64>, y: &Vector3<f64>| {
                x.iter()
                    .zip(y.iter())
                    .map(|(p, q)| (p - q - TAU * ((p - q) / TAU).round()).abs())
                    .fold(0.0, f64::max)
            };
            assert!(gap(&ga.q, &gb.q) < 1e-9, "q: {} vs {}", ga.q, gb.q);
            // Rates relative to their size.
            let close = |what: &str, x: &Vector3<f64>, y: &Vector3<f64>| {
                assert!((x - y).amax() < 1e-9 * (1.0 + x.amax()), "{what}: {x} vs {y}");
            };
            close("q'", &ga.qd, &gb.qd);
            close("q''", &ga.qdd, &gb.qdd);
            assert!((a.null - b.null).amax() < 1e-9, "U: {} vs {}", a.null, b.null);
            compared += 1;
        }
        assert!(compared > 100, "only {compared} reachable states compared");
    }
}

fn planar4(s: &Scenario) -> (PlanarTask<4>, Path) {
    match prepare(s).expect("prepare") {
        (PreparedTask::Planar4(t), ScenarioPath::Planar(path)) => (t, path),
        _ => panic!("a 4-link arm with its hand angle held is a 4-joint task"),
    }
}

#[test]
fn the_nozzle_task_keeps_hand_point_and_angle_and_eta_is_the_third_links_angle() {
    let scenario = Scenario::example("planar4-nozzle").expect("example");
    let (task, path) = planar4(&scenario);
    let TaskSpec::PositionAndAngle { angle, .. } = scenario.task else {
        panic!("the nozzle holds its angle")
    };
    let arm = scenario.arm.planar().expect("a planar arm");
    let mut rng = Rng::new(7);
    let mut checked = 0;
    for _ in 0..300 {
        let (s, point, eta, elbow) = random_state(&mut rng, &path);
        let Some(pose) = task.pose(s, &point, eta, elbow) else {
            continue;
        };
        let (v, eta_dot, eta_ddot) = (
            rng.uniform(0.05, 1.5),
            rng.uniform(-30.0, 30.0),
            rng.uniform(-3e3, 3e3),
        );
        let js = task.joint_state(&pose, &point, v, eta_dot, eta_ddot);
        let q = js.q.as_slice();
        // Position and angle, from the independent forward kinematics.
        let hand = forward_kinematics(arm, q);
        assert!((hand[0] - point.position.x).hypot(hand[1] - point.position.y) < 1e-12);
        let tangent_angle = point.tangent.y.atan2(point.tangent.x);
        let turn = |a: f64| a - TAU * (a / TAU).round();
        assert!(turn(js.q.sum() - tangent_angle - angle).abs() < 1e-12);
        assert!(turn(q[0] + q[1] + q[2] - eta).abs() < 1e-12);
        assert_eq!(q[1].sin() > 0.0, elbow == Elbow::Positive);
        // Rates: the hand moves along the tangent at v, the nozzle turns with the tangent
        // (curvature v / r), and eta at its own rate.
        let (jx, jy) = jacobian(arm, q);
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let qd = js.qd.as_slice();
        assert!((dot(&jx, qd) - point.tangent.x * v).abs() < 1e-10);
        assert!((dot(&jy, qd) - point.tangent.y * v).abs() < 1e-10);
        let kappa = point.tangent.perp(&point.curvature);
        assert!((js.qd.sum() - kappa * v).abs() < 1e-9 * (1.0 + kappa * v));
        assert!((qd[0] + qd[1] + qd[2] - eta_dot).abs() < 1e-9 * (1.0 + eta_dot.abs()));
        // Accelerations: the hand's is the path's f'' v^2, the nozzle's angle has none.
        let qdd = js.qdd.as_slice();
        let jd = jdot_qd(arm, q, qd);
        let want = point.curvature * v * v;
        let scale = 1.0 + want.norm() + eta_ddot.abs() * 0.4;
        assert!((dot(&jx, qdd) + jd[0] - want.x).abs() < 1e-9 * scale);
        assert!((dot(&jy, qdd) + jd[1] - want.y).abs() < 1e-9 * scale);
        assert!(js.qdd.sum().abs() < 1e-9 * scale);
        assert!((qdd[0] + qdd[1] + qdd[2] - eta_ddot).abs() < 1e-9 * scale);
        // U: unit, in the null space of the task Jacobian (hand rows and the angle row).
        let u = pose.null.as_slice();
        assert!((pose.null.norm() - 1.0).abs() < 1e-12);
        assert!(dot(&jx, u).abs() < 1e-12 && dot(&jy, u).abs() < 1e-12 && pose.null.sum().abs() < 1e-12);
        checked += 1;
    }
    assert!(checked > 100, "only {checked} reachable states");
}

#[test]
fn path_derivatives_of_the_nozzle_task_match_finite_differences_along_a_profile() {
    let scenario = Scenario::example("planar4-nozzle").expect("example");
    let (task, path) = planar4(&scenario);
    let length = path.length();
    // A smooth profile eta(s) and its derivatives.
    let eta = |s: f64| 0.4 + 0.8 * (TAU * s / length).sin();
    let deta = |s: f64| 0.8 * TAU / length * (TAU * s / length).cos();
    let ddeta = |s: f64| -0.8 * (TAU / length).powi(2) * (TAU * s / length).sin();
    let state = |s: f64| {
        let point = path.at(s);
        let pose = task.pose(s, &point, eta(s), Elbow::Positive).expect("reachable");
        task.joint_state(&pose, &point, 1.0, deta(s), ddeta(s))
    };
    let h = 1e-6 * length;
    let mut previous_u = None;
    for k in 1..50 {
        let s = length * k as f64 / 50.0;
        let (a, m, b) = (state(s - h), state(s), state(s + h));
        let wrap = |x: f64| x - TAU * (x / TAU).round();
        let dq = (b.q - a.q).map(wrap) / (2.0 * h);
        let ddq = (b.qd - a.qd) / (2.0 * h);
        assert!(
            (dq - m.qd).amax() < 1e-6 * (1.0 + m.qd.amax()),
            "q' at s = {s}: {dq} vs {}",
            m.qd
        );
        assert!(
            (ddq - m.qdd).amax() < 1e-5 * (1.0 + m.qdd.amax()),
            "q'' at s = {s}: {ddq} vs {}",
            m.qdd
        );
        if let Some(p) = previous_u {
            assert!(m.null.dot(&p) > 0.9, "U flips at s = {s}");
        }
        previous_u = Some(m.null);
    }
}

/// A lighter global search, for tests that compare two runs with each other.
fn light(mut s: Scenario) -> Scenario {
    s.planner.global = GlobalSettings {
        stages: 12,
        eta_cells: 32,
        deta_cells: 21,
        controls: 5,
        refine_subdivisions: 2,
        refine_iterations: 15,
        ..s.planner.global
    };
    s
}

#[test]
#[cfg_attr(debug_assertions, ignore = "over 10 s unoptimised: run with --release")]
fn a_negligible_held_last_link_plans_the_speed_of_the_three_link_arm() {
    let three = light(Scenario::paper());
    let mut four = three.clone();
    four.arm
        .planar_mut()
        .expect("a planar arm")
        .links
        .push(Link::new(1e-9, 1e-9, 5e-10, 1e-27, 0.1));
    four.task = TaskSpec::PositionAndAngle {
        angle: 0.3,
        relative_to: AngleReference::Tangent,
    };
    let p3 = plan(&three, PlannerKind::Global, &NoProgress).expect("3-link plan");
    let p4 = plan(&four, PlannerKind::Global, &NoProgress).expect("4-link plan");
    assert!(p4.certificate.ok && p3.certificate.ok);
    assert_eq!(p4.samples[0].q.len(), 4);
    let gap = (p4.speed - p3.speed).abs() / p3.speed;
    assert!(gap < 1e-3, "4-link {} vs 3-link {} m/s", p4.speed, p3.speed);
}

/// The fastest constant speed of the fixed joint path of the 3-link arm with its hand angle held
/// to the tangent, computed here from the closed-form IK and the augmented Jacobian of
/// `kinematics` alone: min over s and joints of sqrt(limit / |b|), b the torque at unit speed.
fn time_scaling_speed(arm: &Arm, path: &Path, angle: f64, elbow: Elbow, samples: usize) -> f64 {
    let arm3 = Arm3::new(arm).expect("3 links");
    let mut v2 = f64::INFINITY;
    for k in 0..=samples {
        let s = path.length() * k as f64 / samples as f64;
        let point = path.at(s);
        let theta = point.tangent.y.atan2(point.tangent.x) + angle;
        let Some(q) = arm3.inverse_kinematics(point.position, theta, elbow) else {
            return 0.0;
        };
        let j = arm3.jacobian(&q);
        let a_inv = augmented_jacobian(&j).try_inverse().expect("regular");
        let kappa = point.tangent.perp(&point.curvature);
        let dq = a_inv * Vector3::new(point.tangent.x, point.tangent.y, kappa);
        let jd = arm3.jdot_qd(&q, &dq);
        let ddq = a_inv * Vector3::new(point.curvature.x - jd.x, point.curvature.y - jd.y, 0.0);
        let mut b = [0.0; 3];
        inverse_dynamics(arm, q.as_slice(), dq.as_slice(), ddq.as_slice(), &mut b);
        for (link, bi) in arm.links.iter().zip(b) {
            let limit = if bi >= 0.0 {
                link.torque_max
            } else {
                -link.torque_min
            };
            v2 = v2.min(limit / bi.abs());
        }
    }
    v2.sqrt()
}

#[test]
fn a_task_without_redundancy_plans_its_time_scaling_speed() {
    let scenario = Scenario::example("planar3-held-angle").expect("example");
    let TaskSpec::PositionAndAngle { angle, .. } = scenario.task else {
        panic!("the hand angle is held")
    };
    let (task, path) = prepare(&scenario).expect("prepare");
    let path = path.planar().expect("a planar path").clone();
    assert_eq!(task.redundancy(), 0);
    let expected = Elbow::BOTH
        .map(|e| {
            time_scaling_speed(
                scenario.arm.planar().expect("a planar arm"),
                &path,
                angle,
                e,
                20_000,
            )
        })
        .into_iter()
        .fold(0.0, f64::max);
    assert!(expected > 0.0);
    for kind in [PlannerKind::Global, PlannerKind::Paper, PlannerKind::Fixed] {
        let p = plan(&scenario, kind, &NoProgress).expect("plan");
        assert!(p.certificate.ok);
        assert!(p.stats.method.contains("time scaling"), "{}", p.stats.method);
        let gap = (p.speed - expected) / expected;
        assert!(
            gap.abs() < 2e-3,
            "{kind}: {} vs the formula's {expected} m/s",
            p.speed
        );
        // The joint path is the task's: the hand angle follows the tangent.
        for s in &p.samples {
            let point = path.at(s.s);
            let theta = point.tangent.y.atan2(point.tangent.x) + angle;
            let d = s.q.iter().sum::<f64>() - theta;
            assert!((d - TAU * (d / TAU).round()).abs() < 1e-9);
        }
    }
}

#[test]
fn tasks_the_planners_cannot_take_are_refused_naming_the_numbers() {
    // Two redundant degrees of freedom: a 4-link arm holding only its hand point.
    let mut s = Scenario::paper();
    s.arm
        .planar_mut()
        .expect("a planar arm")
        .links
        .push(Link::new(0.04, 0.03, 0.02, 4e-6, 0.1));
    let e = prepare(&s).expect_err("two redundant DOF");
    assert!(e.is_bad_input());
    let m = e.to_string();
    assert!(
        m.contains("task") && m.contains("4 joints") && m.contains('2'),
        "{m}"
    );
    // A held angle to the tangent of a path whose curvature jumps.
    let mut s = Scenario::example("planar4-nozzle").expect("example");
    s.path = rounded_rectangle(0.04, 0.02, 0.005);
    let m = prepare(&s).expect_err("curvature jumps").to_string();
    assert!(
        m.contains("task.relative_to") && m.contains("curvature jumps"),
        "{m}"
    );
    // A wrist out of reach with the angle held.
    let mut s = Scenario::example("planar4-nozzle").expect("example");
    s.path = circle([0.37, 0.0], 0.01);
    let m = prepare(&s).expect_err("wrist out of reach").to_string();
    assert!(m.contains("base of the last link"), "{m}");
    // The same refusals through `scenario --check`'s question.
    assert!(redplan_core::planner::prepare(&s, PlannerKind::Global).is_err());
}

#[test]
#[cfg_attr(debug_assertions, ignore = "over 10 s unoptimised: run with --release")]
fn the_nozzle_example_plans_with_every_planner_and_certifies() {
    let scenario = Scenario::example("planar4-nozzle").expect("example");
    let global = plan(&scenario, PlannerKind::Global, &NoProgress).expect("global");
    assert!(global.certificate.ok, "{:?}", global.certificate.failures);
    assert_eq!(global.certificate.max_torque_ratio.len(), 4);
    for kind in [PlannerKind::Pinv, PlannerKind::Fixed] {
        let p = plan(&scenario, kind, &NoProgress).expect("baseline");
        assert!(p.certificate.ok);
        assert!(
            global.speed >= p.speed,
            "global {} below {kind} {}",
            global.speed,
            p.speed
        );
    }
}
