//! `[run]` and `plan --ends`: a plan from rest to rest, and the inputs it refuses.
#![allow(clippy::panic, clippy::expect_used, clippy::unwrap_used)]

mod common;

use common::{TempFile, redplan};

fn paper_with(run: &str) -> String {
    let paper = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/scenarios/paper.toml"
    ))
    .expect("the example exists");
    format!("{paper}\n[run]\n{run}\n")
}

#[test]
fn a_bad_run_length_exits_2_naming_the_field() {
    for (run, field, words) in [
        (
            "ends = \"rest\"\nrun_in_length = -0.01",
            "run.run_in_length",
            "greater than 0",
        ),
        ("ends = \"rest\"\nlead_out = nan", "run.lead_out", "finite"),
        (
            "ends = \"rest\"\nrun_out_length = 1e6",
            "run.run_out_length",
            "at most",
        ),
        ("lead_in = 0.01", "run.lead_in", "rest"),
    ] {
        let file = TempFile::new("run.toml", &paper_with(run));
        redplan(&["plan", file.arg(), "-q"]).assert_exit(2, &[field, words]);
        redplan(&["scenario", "--check", file.arg()]).assert_exit(2, &[field]);
    }
}

fn example(name: &str) -> String {
    format!(
        "{}/../../examples/scenarios/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    )
}

#[test]
fn ends_rest_is_refused_where_it_is_not_implemented() {
    // A torch leaned on a circle turns with the seam at its ends; on the straight run-in it
    // would have to stop turning at once.
    redplan(&["plan", &example("ur5-tilted-circle"), "--ends", "rest", "-q"])
        .assert_exit(2, &["run.ends", "tool axis turns"]);
    redplan(&["plan", "--ends", "stop", "-q"]).assert_exit(2, &["--ends", "rest"]);
}

#[test]
fn a_spatial_plan_from_rest_to_rest_exports_and_re_certifies() {
    let out = TempFile::new("ur5-rest.json", "");
    let run = redplan(&[
        "plan",
        &example("ur5-weld-line"),
        "--planner",
        "fixed",
        "--ends",
        "rest",
        "--bound-budget",
        "0",
        "-q",
        "--out",
        out.arg(),
    ]);
    run.assert_exit(0, &[]);
    assert!(run.stdout.contains("rest to rest"), "{}", run.stdout);
    let plan: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out.0).unwrap()).unwrap();
    let samples = plan["samples"].as_array().unwrap();
    assert_eq!(samples[0]["sd"], 0.0);
    assert!(samples[0]["z"].is_f64(), "{}", samples[0]);
    redplan(&["verify", out.arg()]).assert_exit(0, &[]);
    // At rest at both ends: the export takes it without --allow-moving-ends and certifies it
    // again at the 500 Hz instants.
    let csv = TempFile::new("ur5-rest.csv", "");
    let export = redplan(&[
        "export",
        out.arg(),
        "--period",
        "0.002",
        "--format",
        "csv",
        "--out",
        csv.arg(),
    ]);
    export.assert_exit(0, &[]);
    let text = std::fs::read_to_string(&csv.0).unwrap();
    assert!(text.lines().count() > 100, "{text}");
}

#[test]
fn plan_ends_rest_names_the_run_in_and_the_seam_interval() {
    let out = TempFile::new("rest.json", "");
    let run = redplan(&["plan", "--ends", "rest", "-q", "--out", out.arg()]);
    run.assert_exit(0, &[]);
    assert!(run.stdout.contains("rest to rest"), "{}", run.stdout);
    let plan: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out.0).unwrap()).unwrap();
    let interval = &plan["run"]["seam_interval"];
    assert!(interval[0].as_f64().unwrap() > 0.0, "{interval}");
    assert_eq!(plan["scenario"]["run"]["ends"], "rest");
    assert_eq!(plan["samples"][0]["sd"], 0.0);
    // The file reads back and re-certifies.
    redplan(&["verify", out.arg()]).assert_exit(0, &[]);
}
