//! `plan --speed V`: the motion with the most torque headroom at V, said in the summary and in
//! the plan's `stats`.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{TempDir, redplan};
use serde_json::Value;

#[test]
fn the_summary_and_the_plan_give_the_headroom_at_the_speed_asked() {
    let dir = TempDir::new("headroom");
    let out = dir.join("plan.json");
    let run = redplan(&[
        "plan",
        "-q",
        "--bound-budget",
        "0",
        "--speed",
        "0.8",
        "--out",
        &out,
    ]);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
    let plan: Value = serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap();
    assert_eq!(plan["certificate"]["ok"], true);
    let worst = plan["certificate"]["max_torque_ratio"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_f64().unwrap())
        .fold(0.0, f64::max);
    let headroom = plan["stats"]["headroom"].as_f64().unwrap();
    assert!((headroom - (1.0 - worst)).abs() < 1e-12, "{headroom} vs {worst}");
    // The paper's arm has no gravity and its fastest motion is above 1 m/s: slowed to 0.8 m/s
    // its torques are below (0.8 / 1)^2 of the limits.
    assert!(headroom > 1.0 - (0.8_f64 / 1.0).powi(2), "{headroom}");
    let line = run.stdout.lines().find(|l| l.starts_with("headroom")).unwrap();
    assert!(line.contains(&format!("{headroom:.4}")), "{line}");
    assert!(
        plan["stats"]["method"]
            .as_str()
            .unwrap()
            .contains("most torque headroom")
    );
}

#[test]
fn a_speed_above_the_fastest_still_exits_1() {
    let run = redplan(&["plan", "-q", "--bound-budget", "0", "--speed", "1.3"]);
    assert_eq!(run.code, 1, "{}\n{}", run.stdout, run.stderr);
    assert!(run.stdout.contains("NOT feasible"), "{}", run.stdout);
    assert!(!run.stdout.contains("headroom"), "{}", run.stdout);
}
