//! The motion with the most torque headroom at a given speed (`plan --speed V`): never less than
//! the first motion the planner finds at V, certified, and where torques scale with v^2 the
//! fastest motion slowed to V.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use redplan_core::planner::{evaluate_speed, most_headroom_at_speed};
use redplan_core::{NoProgress, Plan, PlannerKind, Scenario, plan};

fn worst(plan: &Plan) -> f64 {
    plan.certificate
        .max_torque_ratio
        .iter()
        .copied()
        .fold(0.0, f64::max)
}

/// The most-headroom plan at `speed`, checked against the first motion found there.
fn most_headroom(scenario: &Scenario, speed: f64) -> Plan {
    let first = evaluate_speed(scenario, PlannerKind::Paper, speed, &NoProgress)
        .unwrap()
        .plan
        .expect("a motion at this speed");
    let best = most_headroom_at_speed(scenario, PlannerKind::Paper, speed, &NoProgress)
        .unwrap()
        .plan
        .expect("a motion at this speed");
    assert!(best.certificate.ok, "{:?}", best.certificate.failures);
    assert_eq!(best.speed, speed);
    assert!(
        worst(&best) <= worst(&first),
        "{} above the first motion's {}",
        worst(&best),
        worst(&first)
    );
    assert!(worst(&best) < 1.0, "{}", worst(&best));
    assert_eq!(best.stats.headroom, Some(1.0 - worst(&best)));
    best
}

#[test]
#[cfg_attr(debug_assertions, ignore = "seconds unoptimised: run with --release")]
fn without_gravity_the_fastest_motion_slowed_down_has_the_most_headroom() {
    let scenario = Scenario::paper();
    let fastest = plan(&scenario, PlannerKind::Paper, &NoProgress).unwrap();
    let v = 0.8;
    let best = most_headroom(&scenario, v);
    // Torques scale with v^2 on a geometric path: (v / v_max)^2 of the fastest's ratios.
    let expected = (v / fastest.speed).powi(2) * worst(&fastest);
    assert!(
        (worst(&best) - expected).abs() < 1e-6 * expected,
        "{} vs {expected}",
        worst(&best)
    );
    // Above the fastest speed the verdict is as before: no motion.
    let above = most_headroom_at_speed(&scenario, PlannerKind::Paper, 1.2, &NoProgress).unwrap();
    assert!(above.plan.is_none() && above.failure.is_some());
}

#[test]
#[cfg_attr(debug_assertions, ignore = "seconds unoptimised: run with --release")]
fn with_gravity_the_bisection_finds_more_headroom_than_the_first_motion() {
    let mut scenario = Scenario::paper();
    scenario.arm.planar_mut().unwrap().gravity = 9.81;
    let best = most_headroom(&scenario, 0.5);
    // The greedy search rides the limits at the speed asked; the bisection leaves most of them.
    assert!(worst(&best) < 0.5, "{}", worst(&best));
    assert!(best.stats.method.contains("bisection"), "{}", best.stats.method);
}

#[test]
fn from_rest_to_rest_the_run_in_and_run_out_keep_the_seams_headroom() {
    // Timed optimally against the whole torque limits, the run-in would saturate a torque and
    // leave the whole motion no headroom, whatever the seam's; at a process speed it uses no
    // more of the limits than the seam does, so the motions compare by the seam's headroom.
    let v = 0.8;
    let seam = most_headroom(&Scenario::paper(), v);
    let mut scenario = Scenario::paper();
    scenario.run.ends = redplan_core::scenario::Ends::Rest;
    let rest = most_headroom(&scenario, v);
    let run = rest.run.as_ref().expect("from rest to rest");
    let headroom = rest.stats.headroom.unwrap();
    assert!(headroom > 0.4, "{headroom}");
    assert!((worst(&rest) - worst(&seam)).abs() < 1e-6 * worst(&seam) + 1e-9);
    let limits: Vec<_> = rest
        .scenario
        .arm
        .planar()
        .unwrap()
        .links
        .iter()
        .map(|l| (l.torque_min, l.torque_max))
        .collect();
    let ratio = |tau: &[f64]| {
        tau.iter()
            .zip(&limits)
            .map(|(t, (lo, hi))| if *t >= 0.0 { t / hi } else { t / lo })
            .fold(0.0, f64::max)
    };
    let outside: Vec<_> = rest
        .samples
        .iter()
        .filter(|s| s.t < run.seam_interval[0] || s.t > run.seam_interval[1])
        .collect();
    assert!(outside.len() > 10);
    assert!(outside.iter().all(|s| ratio(&s.tau) <= 1.0 - headroom + 1e-9));
}
