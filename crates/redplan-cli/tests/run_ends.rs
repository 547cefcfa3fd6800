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

#[test]
fn ends_rest_is_refused_where_it_is_not_implemented() {
    let spatial = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/scenarios/ur5-weld-line.toml"
    );
    redplan(&["plan", spatial, "--ends", "rest", "-q"]).assert_exit(2, &["run.ends", "planar"]);
    redplan(&["plan", "--ends", "stop", "-q"]).assert_exit(2, &["--ends", "rest"]);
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
