//! The bound a plan carries: `--bound-budget` is validated (exit 2 naming it), a proven bound is
//! in the plan's JSON with its gap, a skipped one says so, and a plan file whose bound block is
//! edited into nonsense is refused.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::path::{Path, PathBuf};

use common::{Run, redplan};

fn temp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("redplan-bound-test-{}-{name}", std::process::id()))
}

/// `redplan plan [SCENARIO] -q --planner fixed --bound-budget BUDGET --out OUT`: the run, which
/// must succeed, and the plan it wrote.
fn fixed_plan(scenario: Option<&str>, budget: &str, out: &Path) -> (Run, serde_json::Value) {
    let mut args = vec!["plan"];
    args.extend(scenario);
    args.extend(["-q", "--planner", "fixed", "--bound-budget", budget, "--out"]);
    args.push(out.to_str().unwrap());
    let run = redplan(&args);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let plan = serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap();
    (run, plan)
}

#[test]
fn a_bad_bound_budget_is_refused_naming_the_flag() {
    for bad in ["-1", "NaN", "4000", "inf"] {
        for command in ["plan", "compare"] {
            let run = redplan(&[command, "-q", "--bound-budget", bad]);
            assert_eq!(run.code, 2, "{command} --bound-budget {bad}: {}", run.stderr);
            assert!(run.stderr.contains("--bound-budget"), "{}", run.stderr);
        }
    }
}

#[test]
fn a_plan_carries_its_proven_bound_and_gap() {
    // The default arm and circle with every joint limited to 12 rad/s: a bound is proven within
    // seconds there (docs/bound.md; the run takes the whole 20 s budget, refining).
    let scenario = redplan(&["scenario"])
        .stdout
        .replace("torque_max = ", "velocity_max = 12.0\ntorque_max = ");
    let file = temp("limited.toml");
    std::fs::write(&file, scenario).unwrap();
    let out = temp("limited-plan.json");
    let (run, plan) = fixed_plan(file.to_str(), "20", &out);
    let speed = plan["speed"].as_f64().unwrap();
    let block = &plan["bound"];
    assert_eq!(block["status"], "proven", "{block}");
    let bound = block["upper_bound"].as_f64().unwrap();
    // Aimed at the plan, the bound never tests its speed or below (so this is plumbing: the
    // bound's soundness against certified speeds is checked unaimed in redplan-core's tests and
    // tests/bound_sweep.rs).
    assert!(bound > speed, "bound {bound} not above the plan's {speed}");
    let gap = block["gap"].as_f64().unwrap();
    assert!((gap - (1.0 - speed / bound)).abs() < 1e-12);
    assert!(run.stdout.contains("gap 1 - speed/bound"), "{}", run.stdout);
    // The plan's own time excludes the bound's.
    assert!(block["time_s"].as_f64().unwrap() > 0.0);

    // A file whose proven bound is edited into a negative speed is refused, naming the field.
    let mut edited = plan.clone();
    edited["bound"]["upper_bound"] = serde_json::json!(-1.0);
    let bad = temp("edited-plan.json");
    std::fs::write(&bad, serde_json::to_string(&edited).unwrap()).unwrap();
    let dir = temp("figures");
    let run = redplan(&["plot", bad.to_str().unwrap(), "--out-dir", dir.to_str().unwrap()]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(run.stderr.contains("bound.upper_bound"), "{}", run.stderr);
    for p in [&file, &out, &bad] {
        let _ = std::fs::remove_file(p);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_zero_budget_skips_the_bound() {
    let out = temp("skipped-plan.json");
    let (run, plan) = fixed_plan(None, "0", &out);
    assert!(run.stdout.contains("bound      not computed"), "{}", run.stdout);
    assert_eq!(plan["bound"]["status"], "skipped");
    assert!(plan["bound"]["upper_bound"].is_null());
    let _ = std::fs::remove_file(&out);
}

/// The default scenario with every joint limited to `velocity_max` rad/s (a bound is proven
/// within a second there), named `name`.
fn speed_limited(velocity_max: f64, name: &str) -> common::TempFile {
    let text = redplan(&["scenario"]).stdout.replace(
        "torque_max = ",
        &format!("velocity_max = {velocity_max}\ntorque_max = "),
    );
    let text = text.replacen("name = \"", &format!("name = \"{name}"), 1);
    assert!(text.contains(&format!("name = \"{name}")), "{text}");
    common::TempFile::new("limited.toml", &text)
}

#[test]
fn a_plan_of_another_scenario_is_refused_naming_both() {
    let out = temp("default-plan.json");
    fixed_plan(None, "0", &out);
    let plan = out.to_str().unwrap();
    // Another name, and the same name with other limits: both refused before any bound is run.
    for (scenario, why) in [
        (speed_limited(12.0, "limited: "), "not of \"limited: "),
        (speed_limited(12.0, ""), "another scenario of the same name"),
    ] {
        let run = redplan(&["bound", scenario.arg(), "--plan", plan, "--quiet"]);
        assert_eq!(run.code, 2, "{}", run.stderr);
        for part in ["--plan", why, "give the plan's scenario file as SCENARIO"] {
            assert!(run.stderr.contains(part), "{part}: {}", run.stderr);
        }
        assert!(run.stdout.is_empty(), "{}", run.stdout);
    }
    // Its own scenario (the embedded default) is accepted.
    let run = redplan(&[
        "bound",
        "--plan",
        plan,
        "--quiet",
        "--time-budget",
        "0.5",
        "--levels",
        "1",
    ]);
    assert_ne!(run.code, 2, "{}", run.stderr);
    let _ = std::fs::remove_file(&out);
}

#[test]
fn a_plan_faster_than_the_proven_bound_is_an_error_not_a_negative_gap() {
    // A certified plan of the speed-limited scenario, edited to ten times its speed (each time
    // divided by ten, so that s = v t still holds) and written as not certified: far above any
    // bound proven within a second or two (docs/bound.md).
    let scenario = speed_limited(12.0, "");
    let out = temp("limited-fixed-plan.json");
    let (_, mut plan) = fixed_plan(Some(scenario.arg()), "0", &out);
    let speed = plan["speed"].as_f64().unwrap();
    plan["speed"] = serde_json::json!(10.0 * speed);
    for sample in plan["samples"].as_array_mut().unwrap() {
        let t = sample["t"].as_f64().unwrap();
        sample["t"] = serde_json::json!(t / 10.0);
    }
    plan["certificate"]["ok"] = serde_json::json!(false);
    let fast = common::TempFile::new("fast-plan.json", &serde_json::to_string(&plan).unwrap());
    let run = redplan(&[
        "bound",
        scenario.arg(),
        "--plan",
        fast.arg(),
        "--quiet",
        "--time-budget",
        "2",
    ]);
    assert_eq!(run.code, 1, "{}\n{}", run.stdout, run.stderr);
    assert!(
        run.stdout.contains("at or above the bound, no gap"),
        "{}",
        run.stdout
    );
    assert!(!run.stdout.contains("gap 1 - speed/bound"), "{}", run.stdout);
    for part in [
        "at or above the proven bound",
        "the plan is wrong",
        "certificate fails",
    ] {
        assert!(run.stderr.contains(part), "{part}: {}", run.stderr);
    }
    let _ = std::fs::remove_file(&out);
}
