//! Joint position limits of planar links (`position_min` / `position_max`): kept by every
//! planner and proven by the certificate, no way left exits 1 naming the joint, bad limits exit 2
//! naming the field.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::f64::consts::TAU;

use common::{TempDir, TempFile, redplan};
use serde_json::Value;

fn default_toml() -> String {
    let run = redplan(&["scenario"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    run.stdout
}

/// The default scenario with `extra` added to link `link`'s table (0-based).
fn with_link_fields(link: usize, extra: &str) -> String {
    let text = default_toml();
    let mut tables = text
        .split("[[arm.links]]")
        .map(str::to_string)
        .collect::<Vec<_>>();
    let table = &mut tables[link + 1];
    let end = table.find("\n\n").expect("a blank line after the link's table");
    table.insert_str(end, &format!("\n{extra}"));
    tables.join("[[arm.links]]")
}

/// Plans `scenario` with `planner` and returns the plan's JSON.
fn plan_json(scenario: &str, planner: &str, dir: &TempDir) -> Value {
    let file = TempFile::new("scenario.toml", scenario);
    let out = dir.join(&format!("{planner}.json"));
    let run = redplan(&[
        "plan",
        "-q",
        "--bound-budget",
        "0",
        "--planner",
        planner,
        file.arg(),
        "--out",
        &out,
    ]);
    assert_eq!(run.code, 0, "{planner}: {}\n{}", run.stdout, run.stderr);
    serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap()
}

/// Joint `k`'s (0-based) angles over the plan's samples.
fn joint_angles(plan: &Value, k: usize) -> Vec<f64> {
    plan["samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["q"][k].as_f64().unwrap())
        .collect()
}

/// True when some whole turn puts every angle inside [lo, hi].
fn fits_up_to_turns(angles: &[f64], lo: f64, hi: f64) -> bool {
    let min = angles.iter().copied().fold(f64::INFINITY, f64::min);
    let max = angles.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    ((lo - min) / TAU).ceil() <= ((hi - max) / TAU).floor()
}

#[test]
fn every_planner_keeps_a_joint_inside_limits_the_free_plan_leaves() {
    let (lo, hi) = (-3.3, -2.0);
    let dir = TempDir::new("limits");
    let free = plan_json(&default_toml(), "paper", &dir);
    assert!(
        !fits_up_to_turns(&joint_angles(&free, 2), lo, hi),
        "the free plan's joint 3 must leave [{lo}, {hi}] at any turn"
    );
    let limited = with_link_fields(2, &format!("position_min = {lo}\nposition_max = {hi}"));
    for planner in ["paper", "fixed", "pinv", "global"] {
        let plan = plan_json(&limited, planner, &dir);
        let cert = &plan["certificate"];
        assert_eq!(cert["ok"], true, "{planner}: {cert}");
        let range = &cert["joint_range"][2];
        let (low, high) = (range[0].as_f64().unwrap(), range[1].as_f64().unwrap());
        assert!(lo <= low && high <= hi, "{planner}: joint 3 over [{low}, {high}]");
        // The written angles are the joint's own, continuous: no jump of a turn between samples.
        let q = joint_angles(&plan, 2);
        assert!(q.iter().all(|&x| lo <= x && x <= hi), "{planner}");
        let jump = q.windows(2).map(|w| (w[1] - w[0]).abs()).fold(0.0, f64::max);
        assert!(
            jump < 0.1,
            "{planner}: joint 3 jumps by {jump} rad between samples"
        );
    }
    // The same limits a turn higher are the same joint directions, written a turn higher.
    let turned = with_link_fields(
        2,
        &format!("position_min = {}\nposition_max = {}", lo + TAU, hi + TAU),
    );
    let (plan, shifted) = (
        plan_json(&limited, "paper", &dir),
        plan_json(&turned, "paper", &dir),
    );
    assert_eq!(plan["speed"], shifted["speed"]);
    for (a, b) in joint_angles(&plan, 2).iter().zip(joint_angles(&shifted, 2)) {
        assert!((b - a - TAU).abs() < 1e-9, "{a} vs {b}");
    }
}

#[test]
fn limits_that_leave_no_way_exit_1_naming_the_joint() {
    // An elbow held straight cannot bring the hand in to 0.25 m from the base.
    let file = TempFile::new(
        "no-way.toml",
        &with_link_fields(1, "position_min = -0.1\nposition_max = 0.1"),
    );
    let words = ["position limits leave no way", "joint 2", "[-0.1, 0.1]"];
    redplan(&["plan", "-q", "--bound-budget", "0", file.arg()]).assert_exit(1, &words);
    redplan(&["scenario", "--check", file.arg()]).assert_exit(1, &words);
}

#[test]
fn bad_position_limits_exit_2_naming_the_field() {
    for (extra, words) in [
        (
            "position_min = 1.0\nposition_max = 0.5",
            &["arm.links[2].position_max", "position_min"][..],
        ),
        (
            "position_max = 1.0\nposition_min = 1.0",
            &["arm.links[2].position_max"][..],
        ),
        ("position_min = nan", &["arm.links[2].position_min", "finite"][..]),
        ("position_max = inf", &["arm.links[2].position_max", "finite"][..]),
    ] {
        let file = TempFile::new("bad.toml", &with_link_fields(2, extra));
        redplan(&["scenario", "--check", file.arg()]).assert_exit(2, words);
        redplan(&["plan", "-q", file.arg()]).assert_exit(2, words);
    }
}
