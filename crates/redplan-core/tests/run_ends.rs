//! Plans from rest to rest (`[run] ends = "rest"`): the run-in and run-out around the seam,
//! judged from the written samples themselves (forward kinematics of q, not the plan's own
//! fields), by the certificate and by the rapier replay.
#![allow(clippy::panic, clippy::expect_used, clippy::unwrap_used)]

use std::sync::OnceLock;

use redplan_core::planar::kinematics::forward_kinematics;
use redplan_core::planner::PlannerKind;
use redplan_core::replay::{ReplaySettings, replay};
use redplan_core::scenario::Ends;
use redplan_core::{NoProgress, Plan, Scenario, certify, plan};

/// The paper's default, from rest to rest.
fn paper_at_rest() -> Scenario {
    let mut s = Scenario::paper();
    s.run.ends = Ends::Rest;
    s
}

fn paper_plans() -> &'static (Plan, Plan) {
    static PLANS: OnceLock<(Plan, Plan)> = OnceLock::new();
    PLANS.get_or_init(|| {
        let seam = plan(&Scenario::paper(), PlannerKind::Paper, &NoProgress).expect("the seam plans");
        let rest = plan(&paper_at_rest(), PlannerKind::Paper, &NoProgress).expect("rest to rest plans");
        (seam, rest)
    })
}

/// The paper's arm with joint speed limits on a 4 cm line, with a lead-in and a given run-out.
const LINE: &str = r#"
name = "paper arm on a line, rest to rest"
[arm]
gravity = 0.0
[[arm.links]]
length = 0.2
mass = 0.2
com = 0.1
inertia = 0.000666
torque_min = -6.4
torque_max = 6.4
velocity_max = 4.0
[[arm.links]]
length = 0.15
mass = 0.15
com = 0.075
inertia = 0.000281
torque_min = -2.7
torque_max = 2.7
velocity_max = 4.0
[[arm.links]]
length = 0.05
mass = 0.05
com = 0.025
inertia = 1.0e-05
torque_min = -0.1
torque_max = 0.1
velocity_max = 4.0
[path]
kind = "line"
start = [0.25, -0.02]
end = [0.25, 0.02]
[run]
ends = "rest"
lead_in = 0.002
run_out_length = 0.03
"#;

/// The hand's speed between consecutive samples of different times, from the forward
/// kinematics of the written q: (mid time, speed).
fn hand_speeds(plan: &Plan) -> Vec<(f64, f64)> {
    let Some(arm) = plan.scenario.arm.planar() else {
        return written_hand_speeds(plan);
    };
    plan.samples
        .windows(2)
        .filter(|w| w[1].t > w[0].t)
        .map(|w| {
            let (a, b) = (forward_kinematics(arm, &w[0].q), forward_kinematics(arm, &w[1].q));
            let d = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            (0.5 * (w[0].t + w[1].t), d / (w[1].t - w[0].t))
        })
        .collect()
}

/// The hand's speed between consecutive samples of different times, from the written x, y, z
/// (a spatial arm's; the certificate holds the forward kinematics of q to them).
fn written_hand_speeds(plan: &Plan) -> Vec<(f64, f64)> {
    plan.samples
        .windows(2)
        .filter(|w| w[1].t > w[0].t)
        .map(|w| {
            let p = |x: &redplan_core::Sample| [x.x, x.y, x.z.expect("a spatial sample writes z")];
            let (a, b) = (p(&w[0]), p(&w[1]));
            let d = a.iter().zip(&b).map(|(u, v)| (v - u).powi(2)).sum::<f64>().sqrt();
            (0.5 * (w[0].t + w[1].t), d / (w[1].t - w[0].t))
        })
        .collect()
}

/// Rest at both ends, t from 0, s never decreasing, the hand at v over the seam interval (and
/// the leads), the certificate's seam interval the plan's.
fn assert_rest_to_rest(plan: &Plan) {
    assert!(plan.certificate.ok, "{:?}", plan.certificate.failures);
    let run = plan.run.as_ref().expect("the plan names its run-in and run-out");
    let (first, last) = (&plan.samples[0], plan.samples.last().unwrap());
    assert_eq!(first.t, 0.0);
    for sample in [first, last] {
        assert!(sample.qd.iter().all(|x| x.abs() < 1e-12), "qd = {:?}", sample.qd);
    }
    let length = plan.scenario.path_length().unwrap();
    assert!(first.s <= -(run.run_in_length + run.lead_in) * (1.0 - 1e-9));
    assert!(last.s >= length + (run.run_out_length + run.lead_out) * (1.0 - 1e-9));
    assert!(
        plan.samples
            .windows(2)
            .all(|w| w[1].s >= w[0].s - 1e-12 && w[1].t >= w[0].t)
    );
    let interval = plan
        .certificate
        .seam_interval
        .expect("the certificate finds the seam");
    for (found, named) in interval.iter().zip(&run.seam_interval) {
        assert!((found - named).abs() < 1e-12);
    }
    let v = plan.speed;
    let (lead_in, lead_out) = (run.lead_in / v, run.lead_out / v);
    let mut on_seam = 0;
    for (t, speed) in hand_speeds(plan) {
        if t > interval[0] - lead_in && t < interval[1] + lead_out {
            on_seam += 1;
            assert!(
                (speed - v).abs() < 1e-4 * v,
                "hand at {speed} m/s at t = {t} s, not {v}"
            );
        }
    }
    assert!(on_seam > 100);
    // The run-in and run-out take time: the whole motion is longer than the seam.
    assert!(run.duration > interval[1] - interval[0]);
    assert!((run.duration - last.t).abs() < 1e-12);
}

#[test]
fn the_paper_circle_from_rest_to_rest_keeps_the_seam_speed_and_certifies() {
    let (seam, rest) = paper_plans();
    assert_rest_to_rest(rest);
    // The run-in reaches the seam's speed: the same speed as the seam alone.
    assert_eq!(rest.speed, seam.speed);
    assert!(seam.run.is_none());
    // Run-in and run-out are straight: the first and last samples lie on the tangent lines.
    let arm = rest.scenario.arm.planar().unwrap();
    let hand = forward_kinematics(arm, &rest.samples[0].q);
    // The circle starts at (0.255, 0) going +y: the run-in lies below it on x = 0.255.
    assert!((hand[0] - 0.255).abs() < 1e-9 && hand[1] < 0.0, "{hand:?}");
}

#[test]
fn the_rapier_replay_follows_a_motion_from_rest_to_rest() {
    let (_, rest) = paper_plans();
    let report = replay(rest, &ReplaySettings::default()).expect("the replay runs");
    assert!(report.ok(), "{report:?}");
}

#[test]
fn the_seam_alone_fails_a_certificate_that_asks_for_rest() {
    let (seam, _) = paper_plans();
    let cert = certify(&paper_at_rest(), seam.speed, &seam.samples);
    assert!(!cert.ok);
    assert!(
        cert.failures.iter().any(|f| f.contains("sd and sdd")),
        "{:?}",
        cert.failures
    );
    // The samples of a plan from rest to rest, read as the seam alone, are not at constant speed.
    let (_, rest) = paper_plans();
    let cert = certify(&Scenario::paper(), rest.speed, &rest.samples);
    assert!(!cert.ok);
}

#[test]
fn a_moving_first_sample_fails_the_certificate() {
    let (_, rest) = paper_plans();
    let mut samples = rest.samples.clone();
    // Start the motion at the speed the first step reaches: no longer at rest.
    samples[0].qd = samples[1].qd.clone();
    samples[0].sd = samples[1].sd;
    let cert = certify(&rest.scenario, rest.speed, &samples);
    assert!(!cert.ok);
    assert!(
        cert.failures.iter().any(|f| f.contains("not at rest")),
        "{:?}",
        cert.failures
    );
}

#[test]
fn a_line_with_a_lead_in_and_a_given_run_out_certifies() {
    let scenario = Scenario::from_toml_str(LINE, "line").unwrap();
    let p = plan(&scenario, PlannerKind::Paper, &NoProgress).expect("the line plans from rest to rest");
    assert_rest_to_rest(&p);
    let run = p.run.as_ref().unwrap();
    assert_eq!(run.run_out_length, 0.03);
    assert_eq!(run.lead_in, 0.002);
    let seam = {
        let mut s = scenario.clone();
        s.run = Default::default();
        plan(&s, PlannerKind::Paper, &NoProgress).unwrap()
    };
    assert_eq!(p.speed, seam.speed);
    let report = replay(&p, &ReplaySettings::default()).expect("the replay runs");
    assert!(report.ok(), "{report:?}");
}

#[test]
fn a_run_in_that_cannot_reach_the_speed_is_refused() {
    // 1 mm is far too short to reach the circle's speed from rest.
    let mut scenario = paper_at_rest();
    scenario.run.run_in_length = Some(1e-3);
    let err = plan(&scenario, PlannerKind::Paper, &NoProgress).unwrap_err();
    assert!(!err.is_bad_input());
    let text = err.to_string();
    assert!(text.contains("run-in") && text.contains("reaches only"), "{text}");
}

fn ur5_weld_line() -> Scenario {
    Scenario::from_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/scenarios/ur5-weld-line.toml"
    ))
    .unwrap()
}

#[test]
fn the_ur5_weld_line_from_rest_to_rest_keeps_the_seam_speed_and_certifies() {
    let mut at_rest = ur5_weld_line();
    at_rest.run.ends = Ends::Rest;
    for planner in [PlannerKind::Fixed, PlannerKind::Global] {
        let seam = plan(&ur5_weld_line(), planner, &NoProgress).expect("the seam plans");
        let rest = plan(&at_rest, planner, &NoProgress).expect("rest to rest plans");
        assert_rest_to_rest(&rest);
        // The run-in reaches the seam's speed: the same speed as the seam alone.
        assert_eq!(rest.speed, seam.speed);
        // The run-in and run-out are straight on the line's tangent: x = 0.45 m, z = 0.2 m,
        // before y = -0.15 m and after y = 0.15 m, the torch still pointing down.
        let (first, last) = (&rest.samples[0], rest.samples.last().unwrap());
        for (sample, beyond) in [(first, first.y < -0.15), (last, last.y > 0.15)] {
            assert!(beyond, "{sample:?}");
            assert!((sample.x - 0.45).abs() < 1e-12 && (sample.z.unwrap() - 0.2).abs() < 1e-12);
        }
        // The held axis is checked on the whole motion: a recertification of the samples holds.
        assert!(certify(&at_rest, rest.speed, &rest.samples).ok);
    }
}

#[test]
fn the_panda_circle_holding_the_whole_tool_frame_plans_from_rest_to_rest() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/scenarios/panda-circle.toml"
    );
    let mut at_rest = Scenario::from_file(path).unwrap();
    at_rest.run.ends = Ends::Rest;
    let seam = plan(
        &Scenario::from_file(path).unwrap(),
        PlannerKind::Fixed,
        &NoProgress,
    )
    .expect("the seam plans");
    let rest = plan(&at_rest, PlannerKind::Fixed, &NoProgress).expect("rest to rest plans");
    assert_rest_to_rest(&rest);
    assert_eq!(rest.speed, seam.speed);
}

#[test]
fn the_pseudo_inverse_motion_from_rest_to_rest_certifies_at_its_seam_speed() {
    // Its redundancy still turns fast at the seam's ends, so the joint path bends sharply on the
    // short run-in and run-out: their rows must be dense enough near rest for the integration
    // check, whatever the seam's own sample spacing.
    let seam = plan(&Scenario::paper(), PlannerKind::Pinv, &NoProgress).expect("the seam plans");
    let rest = plan(&paper_at_rest(), PlannerKind::Pinv, &NoProgress).expect("rest to rest plans");
    assert_rest_to_rest(&rest);
    assert_eq!(rest.speed, seam.speed);
    assert!(certify(&rest.scenario, rest.speed, &rest.samples).ok);
}

#[test]
fn a_run_out_that_would_pass_a_position_limit_is_searched_within_it_and_named() {
    // paper-cell with joint 3 kept in [2.0, 3.3] rad: the fastest seam ends with joint 3 about
    // 0.14 rad above its lower limit and turning towards it at ~39 rad/s, faster than its torque
    // can stop it there; the search tries the lengths below the one that passes the limit and
    // the next slower seam gets its run-out, every sample inside the limits.
    let mut scenario = Scenario::from_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/scenarios/paper-cell.toml"
    ))
    .unwrap();
    let arm = scenario.arm.planar_mut().expect("paper-cell is planar");
    arm.links[2].position_min = Some(2.0);
    arm.links[2].position_max = Some(3.3);
    let rest = plan(&scenario, PlannerKind::Paper, &NoProgress).expect("rest to rest plans");
    assert_rest_to_rest(&rest);
    assert!(
        rest.samples.iter().all(|s| (2.0..=3.3).contains(&s.q[2])),
        "joint 3 leaves [2.0, 3.3]"
    );
    let method = &rest.stats.method;
    assert!(
        method.contains("run-out") && method.contains("joint 3 past its position limit"),
        "{method}"
    );
}

/// [`LINE`] with torque-rate limits on every joint (paper-rate-limited's).
fn rate_limited_line() -> Scenario {
    let mut scenario = Scenario::from_toml_str(LINE, "line").unwrap();
    let arm = scenario.arm.planar_mut().unwrap();
    for (link, rate) in arm.links.iter_mut().zip([1920.0, 810.0, 30.0]) {
        link.torque_rate_max = Some(rate);
    }
    scenario
}

#[test]
fn with_torque_rate_limits_the_run_in_and_run_out_accelerate_smoothly_and_certify() {
    let scenario = rate_limited_line();
    let rest = plan(&scenario, PlannerKind::Fixed, &NoProgress).expect("rest to rest plans");
    assert_rest_to_rest(&rest);
    // The certificate proves the torque rates over the whole motion, the run-in's too.
    let rates = &rest.certificate.max_torque_rate_ratio;
    assert!(rates.iter().all(|r| r.is_some_and(|r| r <= 1.0)), "{rates:?}");
    // No instant on the run-in or run-out where the path acceleration, and with it a torque,
    // jumps: one row per time there.
    let run = rest.run.as_ref().unwrap();
    let [t0, t1] = run.seam_interval;
    assert!(
        rest.samples
            .windows(2)
            .filter(|w| w[1].t < t0 || w[0].t > t1)
            .all(|w| w[1].t > w[0].t)
    );
    assert!(
        rest.samples
            .iter()
            .any(|s| s.t < run.seam_interval[0] && s.sdd.unwrap() > 0.0)
    );
}

#[test]
fn with_torque_rate_limits_a_seam_curved_at_its_ends_is_refused_naming_the_field() {
    let mut scenario = Scenario::from_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/scenarios/paper-rate-limited.toml"
    ))
    .unwrap();
    scenario.run.ends = Ends::Rest;
    let err = plan(&scenario, PlannerKind::Fixed, &NoProgress)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("run.ends") && err.contains("curved at its ends"),
        "{err}"
    );
}
