//! End to end: the paper planner on the embedded default scenario, its outputs and its baselines.
#![allow(clippy::panic, clippy::expect_used)] // a broken setup aborts loudly here

use std::sync::OnceLock;

use redplan_core::planar::dynamics::inverse_dynamics;
use redplan_core::planar::kinematics::forward_kinematics;
use redplan_core::planner::{PlannerKind, evaluate_speed};
use redplan_core::{NoProgress, Plan, Scenario, plan};

/// The default plan, made once for all tests here.
fn default_plan() -> &'static Plan {
    static PLAN: OnceLock<Plan> = OnceLock::new();
    PLAN.get_or_init(
        || match plan(&Scenario::paper(), PlannerKind::Paper, &NoProgress) {
            Ok(p) => p,
            Err(e) => panic!("the default scenario must plan: {e}"),
        },
    )
}

#[test]
fn paper_planner_certifies_at_least_1_05_m_per_s_on_the_default() {
    let plan = default_plan();
    assert!(plan.certificate.ok, "{:?}", plan.certificate.failures);
    assert!(plan.speed >= 1.05, "certified speed {} m/s", plan.speed);
    for r in &plan.certificate.max_torque_ratio {
        assert!(*r <= 1.0 + plan.certificate.tolerance, "torque ratio {r}");
    }
}

#[test]
fn pseudo_inverse_exceeds_a_limit_at_the_paper_speed_and_is_far_slower() {
    let scenario = Scenario::paper();
    let plan = default_plan();
    let verdict = match evaluate_speed(&scenario, PlannerKind::Pinv, plan.speed, &NoProgress) {
        Ok(v) => v,
        Err(e) => panic!("{e}"),
    };
    assert!(
        verdict.plan.is_none(),
        "the pseudo-inverse should not keep the limits at {} m/s",
        plan.speed
    );
    let samples = verdict.motion.map(|m| m.samples).unwrap_or_default();
    let worst = samples
        .iter()
        .flat_map(|s| {
            s.tau
                .iter()
                .zip(&scenario.arm.planar().expect("a planar arm").links)
                .map(|(t, l)| l.torque_ratio(*t))
        })
        .fold(0.0, f64::max);
    assert!(worst > 1.05, "pseudo-inverse worst ratio {worst}");
    let pinv = match plan_kind(PlannerKind::Pinv) {
        Ok(p) => p,
        Err(e) => panic!("{e}"),
    };
    assert!(pinv.certificate.ok);
    assert!(
        pinv.speed < 0.8 * plan.speed,
        "pinv {} vs paper {}",
        pinv.speed,
        plan.speed
    );
}

fn plan_kind(kind: PlannerKind) -> redplan_core::Result<Plan> {
    plan(&Scenario::paper(), kind, &NoProgress)
}

/// Reads the plan's CSV back and checks it as a user would: hand on the circle at constant speed,
/// qd integrating to q, qdd to qd, tau equal to RNEA, every torque within its limit.
#[test]
fn csv_of_the_default_plan_is_a_consistent_motion_within_limits() {
    let plan = default_plan();
    let text = plan.to_csv_string();
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let header: Vec<String> = match reader.headers() {
        Ok(h) => h.iter().map(str::to_string).collect(),
        Err(e) => panic!("{e}"),
    };
    assert_eq!(
        header.join(","),
        "t,s,x,y,eta,rv,ra,ra_min,ra_max,q1,q2,q3,qd1,qd2,qd3,qdd1,qdd2,qdd3,tau1,tau2,tau3"
    );
    let rows: Vec<Vec<f64>> = reader
        .records()
        .map(|r| match r {
            Ok(rec) => rec.iter().map(|x| x.parse::<f64>().unwrap_or(f64::NAN)).collect(),
            Err(e) => panic!("{e}"),
        })
        .collect();
    assert_eq!(rows.len(), plan.samples.len());
    let scenario = &plan.scenario;
    let (center, radius) = ([0.25, 0.0], 0.005);
    let v = plan.speed;
    let mut tau = [0.0; 3];
    for row in &rows {
        assert!(row.iter().all(|x| x.is_finite()));
        let (t, s, x, y) = (row[0], row[1], row[2], row[3]);
        let q = &row[9..12];
        let qd = &row[12..15];
        let qdd = &row[15..18];
        // On the circle, at s = v t, and the joints put the hand there.
        assert!(((x - center[0]).hypot(y - center[1]) - radius).abs() < 1e-12);
        assert!((s - v * t).abs() < 1e-12);
        let hand = forward_kinematics(scenario.arm.planar().expect("a planar arm"), q);
        assert!((hand[0] - x).hypot(hand[1] - y) < 1e-9, "hand off the path");
        // Torques are RNEA of the written motion and within their limits.
        inverse_dynamics(scenario.arm.planar().expect("a planar arm"), q, qd, qdd, &mut tau);
        for i in 0..3 {
            assert!((tau[i] - row[18 + i]).abs() < 1e-9);
            let link = &scenario.arm.planar().expect("a planar arm").links[i];
            assert!(
                link.torque_ratio(row[18 + i]) <= 1.0 + 1e-3,
                "joint {} ratio",
                i + 1
            );
        }
    }
    // The hand speed along the path is v: consecutive points are v dt apart on the circle.
    let mut total_angle_error: f64 = 0.0;
    for pair in rows.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        let dt = b[0] - a[0];
        if dt == 0.0 {
            continue;
        }
        let chord = (b[2] - a[2]).hypot(b[3] - a[3]);
        let arc = 2.0 * radius * (chord / (2.0 * radius)).asin();
        total_angle_error = total_angle_error.max((arc - v * dt).abs() / (v * dt));
        // Integrating qd gives q and integrating qdd gives qd (trapezoid, with the end correction).
        for i in 0..3 {
            let (q0, q1) = (a[9 + i], b[9 + i]);
            let (w0, w1) = (a[12 + i], b[12 + i]);
            let (a0, a1) = (a[15 + i], b[15 + i]);
            let q_pred = q0 + dt / 2.0 * (w0 + w1) + dt * dt / 12.0 * (a0 - a1);
            let w_pred = w0 + dt / 2.0 * (a0 + a1);
            assert!(
                (q_pred - q1).abs() < 1e-6,
                "q{} does not integrate: {} vs {}",
                i + 1,
                q_pred,
                q1
            );
            assert!(
                (w_pred - w1).abs() < 1e-3 * (1.0 + w1.abs()),
                "qd{} does not integrate",
                i + 1
            );
        }
    }
    assert!(
        total_angle_error < 1e-9,
        "hand speed not constant: {total_angle_error}"
    );
}

#[test]
fn exact_propagation_keeps_the_hand_on_the_circle() {
    let plan = default_plan();
    assert!(
        plan.certificate.max_path_error < 1e-9,
        "{}",
        plan.certificate.max_path_error
    );
    let first = &plan.samples[0];
    let last = &plan.samples[plan.samples.len() - 1];
    assert!(first.s.abs() < 1e-15);
    assert!((last.s - 2.0 * std::f64::consts::PI * 0.005).abs() < 1e-12);
}

#[test]
fn plan_is_identical_with_one_and_two_threads() {
    let run = |threads: usize| {
        let pool = match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
            Ok(p) => p,
            Err(e) => panic!("{e}"),
        };
        pool.install(|| plan(&Scenario::paper(), PlannerKind::Paper, &NoProgress))
    };
    let (one, two) = match (run(1), run(2)) {
        (Ok(a), Ok(b)) => (a, b),
        (a, b) => panic!("{:?} {:?}", a.err(), b.err()),
    };
    assert_eq!(one.speed.to_bits(), two.speed.to_bits());
    assert_eq!(one.samples, two.samples);
    assert_eq!(one.stats.rollouts, two.stats.rollouts);
}

/// Limits so small that even 1/256 of the start speed exceeds them.
fn tiny_limits() -> Scenario {
    let mut scenario = Scenario::paper();
    for link in &mut scenario.arm.planar_mut().expect("a planar arm").links {
        link.torque_min = -1e-7;
        link.torque_max = 1e-7;
    }
    scenario.planner.paper.eta_count = 8;
    scenario.planner.paper.rv_count = 5;
    scenario
}

#[test]
fn a_tiny_torque_limit_gives_no_motion_found() {
    let scenario = tiny_limits();
    match plan(&scenario, PlannerKind::Paper, &NoProgress) {
        Err(redplan_core::Error::NoMotionFound { reason }) => {
            assert!(reason.contains("no path"), "{reason}");
        }
        other => panic!("expected NoMotionFound, got {:?}", other.map(|p| p.speed)),
    }
}

#[test]
fn the_cli_exits_1_when_no_motion_is_found_and_2_on_a_bad_file() {
    let dir = std::env::temp_dir().join(format!("redplan-e2e-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let scenario = tiny_limits();
    let tiny = dir.join("tiny.toml");
    let bad = dir.join("bad.toml");
    let _ = std::fs::write(&tiny, scenario.to_toml_string());
    let _ = std::fs::write(&bad, "[arm\nthis is not toml");
    let path = |p: &std::path::Path| p.display().to_string();
    assert_eq!(
        redplan_cli::run_with_code(["redplan", "plan", "-q", &path(&tiny)]),
        1
    );
    assert_eq!(
        redplan_cli::run_with_code(["redplan", "plan", "-q", &path(&bad)]),
        2
    );
    assert_eq!(
        redplan_cli::run_with_code(["redplan", "plan", "--planner", "nope"]),
        2
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A seam with straight sides and rounded corners: the curvature jumps at eight joints, which the
/// path finding must check on both sides and the written motion must show as repeated instants.
#[test]
fn paper_planner_certifies_on_a_rounded_rectangle_with_curvature_jumps() {
    let mut scenario = Scenario::paper();
    scenario.path = redplan_core::PathSpec::RoundedRectangle {
        center: [0.25, 0.0],
        width: 0.04,
        height: 0.02,
        corner_radius: 0.005,
        direction: redplan_core::Direction::Ccw,
    };
    scenario.planner.paper.eta_count = 16;
    scenario.planner.paper.rv_count = 11;
    let verdict = match evaluate_speed(&scenario, PlannerKind::Paper, 0.6, &NoProgress) {
        Ok(v) => v,
        Err(e) => panic!("{e}"),
    };
    let Some(plan) = verdict.plan else {
        panic!("no certified plan at 0.6 m/s: {:?}", verdict.failure);
    };
    assert!(plan.certificate.ok, "{:?}", plan.certificate.failures);
    let path = match scenario.build_path() {
        Ok(p) => p,
        Err(e) => panic!("{e}"),
    };
    for joint in path.joints() {
        let rows = plan
            .samples
            .iter()
            .filter(|s| (s.s - joint).abs() < 1e-12)
            .count();
        assert!(rows >= 2, "the joint at s = {joint} m appears {rows} times");
    }
}
