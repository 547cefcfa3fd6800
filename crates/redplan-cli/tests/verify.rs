//! `redplan verify` and `redplan plan --verify` end to end: exit codes and output.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::PathBuf;
use std::process::{Command, Output};
use std::sync::OnceLock;

fn redplan(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_redplan"))
        .args(args)
        .output()
        .expect("the redplan binary runs")
}

/// A file name in the temp dir unique to this test process.
fn temp_file(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("redplan-verify-{}-{name}", std::process::id()))
}

/// Coarse integration so the tests stay fast in debug builds.
const FAST: [&str; 4] = ["--replay-step", "1e-5", "--replay-substeps", "1"];

/// The default scenario with a coarser baseline grid, so planning is fast in debug builds.
fn quick_scenario() -> &'static PathBuf {
    static FILE: OnceLock<PathBuf> = OnceLock::new();
    FILE.get_or_init(|| {
        let o = redplan(&["scenario", "--json"]);
        assert!(o.status.success(), "{o:?}");
        let mut json: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
        json["planner"]["baseline"]["eta_count"] = serde_json::json!(36);
        let file = temp_file("scenario.json");
        std::fs::write(&file, json.to_string()).expect("write scenario");
        file
    })
}

/// A baseline plan written to a file.
fn plan_file(name: &str) -> PathBuf {
    let out = temp_file(name);
    let status = redplan(&[
        "plan",
        quick_scenario().to_str().expect("utf-8 temp path"),
        "--planner",
        "fixed",
        "-q",
        "--out",
        out.to_str().expect("utf-8 temp path"),
    ]);
    assert!(status.status.success(), "{status:?}");
    out
}

/// `redplan ARGS` with the fast replay settings, which must exit with `code`.
fn fast(args: &[&str], code: i32) -> Output {
    let o = redplan(&[args, &FAST[..]].concat());
    assert_eq!(o.status.code(), Some(code), "{}", stdout(&o));
    o
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn verify_accepts_a_plan_and_writes_the_replay_csv() {
    let plan = plan_file("good.json");
    let csv = temp_file("good.csv");
    let args = [
        "verify",
        plan.to_str().expect("utf-8"),
        "--csv",
        csv.to_str().expect("utf-8"),
    ];
    let o = fast(&args, 0);
    let text = stdout(&o);
    assert!(text.contains("torque difference"), "{text}");
    assert!(text.contains("verdict            ok"), "{text}");
    let table = std::fs::read_to_string(&csv).expect("csv written");
    let mut lines = table.lines();
    assert_eq!(
        lines.next(),
        Some("t,tau_engine1,tau_engine2,tau_engine3,q_replay1,q_replay2,q_replay3,hand_x,hand_y")
    );
    let plan_json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&plan).expect("plan")).expect("json");
    let samples = plan_json["samples"].as_array().expect("samples").len();
    assert_eq!(lines.count(), samples);
    let _ = std::fs::remove_file(plan);
    let _ = std::fs::remove_file(csv);
}

/// Torques that RNEA of the written motion does not give: the reader's recomputed certificate
/// refuses the file (bad input, exit 2) before any replay.
#[test]
fn verify_refuses_a_plan_with_wrong_torques() {
    let plan = plan_file("scaled.json");
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&plan).expect("plan")).expect("json");
    for sample in json["samples"].as_array_mut().expect("samples") {
        for tau in sample["tau"].as_array_mut().expect("tau") {
            *tau = serde_json::json!(tau.as_f64().expect("number") * 1.05);
        }
    }
    std::fs::write(&plan, json.to_string()).expect("write");
    let o = fast(&["verify", plan.to_str().expect("utf-8")], 2);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("certificate") && stderr.contains("RNEA"),
        "{stderr}"
    );
    let _ = std::fs::remove_file(plan);
}

#[test]
fn verify_refuses_missing_and_malformed_files() {
    let missing = temp_file("missing.json");
    let o = redplan(&["verify", missing.to_str().expect("utf-8")]);
    assert_eq!(o.status.code(), Some(2));
    let garbage = temp_file("garbage.json");
    std::fs::write(&garbage, "{\"speed\": 1.0}").expect("write");
    let o = redplan(&["verify", garbage.to_str().expect("utf-8")]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("garbage.json"));
    let _ = std::fs::remove_file(garbage);
}

#[test]
fn plan_with_verify_prints_the_replay() {
    let scenario = quick_scenario().to_str().expect("utf-8");
    let o = fast(&["plan", scenario, "--planner", "pinv", "-q", "--verify"], 0);
    let text = stdout(&o);
    assert!(text.contains("speed"), "{text}");
    assert!(text.contains("rapier2d replay"), "{text}");
}
