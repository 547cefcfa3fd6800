//! The `redplan` binary: the default scenario, `scenario --check`, and exit code 2 with a message
//! naming the field for bad scenario files.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{TempFile, redplan};

fn default_toml() -> String {
    let run = redplan(&["scenario"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    run.stdout
}

/// The default scenario with `from` (which must occur once) replaced by `to`.
fn edited(from: &str, to: &str) -> String {
    let text = default_toml();
    assert_eq!(text.matches(from).count(), 1, "`{from}` is not unique in\n{text}");
    text.replacen(from, to, 1)
}

/// `redplan scenario --check` on `text` exits 2 and names every word of `words`.
fn assert_refused(name: &str, text: &str, words: &[&str]) {
    let file = TempFile::new(name, text);
    let run = redplan(&["scenario", "--check", file.arg()]);
    assert_eq!(
        run.code, 2,
        "{name}: exit code {}; stderr:\n{}",
        run.code, run.stderr
    );
    for w in words {
        assert!(
            run.stderr.contains(w),
            "{name}: `{w}` missing from:\n{}",
            run.stderr
        );
    }
    assert!(!run.stderr.contains("panicked"), "{name}: {}", run.stderr);
}

#[test]
fn scenario_prints_a_default_that_check_accepts() {
    let text = default_toml();
    assert!(text.contains("[arm]") && text.contains("[path]") && text.contains("kind = \"circle\""));
    let file = TempFile::new("default.toml", &text);
    let run = redplan(&["scenario", "--check", file.arg()]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stderr.contains("valid"), "{}", run.stderr);

    let json = redplan(&["scenario", "--json"]);
    assert_eq!(json.code, 0, "{}", json.stderr);
    let file = TempFile::new("default.json", &json.stdout);
    let run = redplan(&["scenario", "--check", file.arg()]);
    assert_eq!(run.code, 0, "{}", run.stderr);
}

#[test]
fn a_good_hand_written_scenario_passes_the_check() {
    let text = r#"
        name = "two links on a line"

        [arm]
        gravity = 9.81

        [[arm.links]]
        length = 0.3
        mass = 1.0
        com = 0.15
        inertia = 0.01
        torque_min = -20.0
        torque_max = 25.0

        [[arm.links]]
        length = 0.25
        mass = 0.5
        com = 0.1
        inertia = 0.004
        torque_min = -8.0
        torque_max = 8.0
        velocity_max = 6.0

        [path]
        kind = "line"
        start = [0.3, -0.1]
        end = [0.4, 0.1]
    "#;
    let file = TempFile::new("good.toml", text);
    let run = redplan(&["scenario", "--check", file.arg()]);
    assert_eq!(run.code, 0, "{}", run.stderr);
}

#[test]
fn an_unknown_field_exits_2_naming_it() {
    assert_refused(
        "unknown.toml",
        &edited("radius = 0.005\n", "radius = 0.005\nradiuss = 0.004\n"),
        &["unknown field", "radiuss"],
    );
    assert_refused(
        "unknown-top.toml",
        &format!("speed = 1.0\n{}", default_toml()),
        &["unknown field", "speed"],
    );
}

/// Edits `from` -> `to` of the default scenario that `scenario --check` refuses (exit 2), with
/// the words its message must hold, in a file `NAME.toml`.
#[rustfmt::skip]
const BAD_EDITS: [(&str, &str, &str, &[&str]); 7] = [
    ("mass", "mass = 0.15\n", "mass = -0.15\n", &["arm.links[1].mass", "-0.15"]),
    ("torque-equal", "torque_min = -2.7\n", "torque_min = 2.7\n", &["arm.links[1].torque_min", "below 0"]),
    ("torque-above", "torque_min = -6.4\n", "torque_min = 7.0\n", &["arm.links[0].torque_min", "below 0"]),
    ("radius", "radius = 0.005\n", "radius = 0.0\n", &["path.radius"]),
    ("nan-inertia", "inertia = 0.000281\n", "inertia = nan\n", &["arm.links[1].inertia", "NaN"]),
    ("nan-center", "    0.25,\n", "    nan,\n", &["path.center[0]"]),
    ("reach", "    0.25,\n", "    0.45,\n", &["path", "out of the arm's reach"]),
];

#[test]
fn bad_values_exit_2_naming_the_field() {
    for (name, from, to, words) in BAD_EDITS {
        assert_refused(&format!("{name}.toml"), &edited(from, to), words);
    }
}

#[test]
fn a_malformed_file_exits_2_naming_the_file() {
    let text = edited("[path]\n", "[path\n");
    let file = TempFile::new("broken.toml", &text);
    let run = redplan(&["scenario", "--check", file.arg()]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(run.stderr.contains(file.arg()), "{}", run.stderr);
    assert!(run.stderr.contains("line"), "{}", run.stderr);
    assert_refused(
        "wrong-type.toml",
        &edited("mass = 0.2\n", "mass = \"heavy\"\n"),
        &["mass"],
    );
    assert_refused("broken.json", "{\"arm\": ", &["broken.json"]);
}

#[test]
fn a_missing_file_exits_2_naming_it() {
    let missing = std::env::temp_dir().join(format!(
        "redplan-cli-test-{}-does-not-exist.toml",
        std::process::id()
    ));
    let missing = missing.to_str().expect("UTF-8");
    let run = redplan(&["scenario", "--check", missing]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(run.stderr.contains(missing), "{}", run.stderr);
}

#[test]
fn bad_arguments_exit_2_and_help_exits_0() {
    assert_eq!(redplan(&["scenario", "--no-such-option"]).code, 2);
    assert_eq!(redplan(&["no-such-command"]).code, 2);
    assert_eq!(redplan(&["plan", "--threads", "0"]).code, 2);
    let help = redplan(&["scenario", "--help"]);
    assert_eq!(help.code, 0);
    assert!(help.stdout.contains("--check"), "{}", help.stdout);
}

#[test]
fn plan_refuses_a_bad_scenario_with_exit_2_before_planning() {
    let file = TempFile::new("plan-bad.toml", &edited("mass = 0.15\n", "mass = -0.15\n"));
    let run = redplan(&["plan", "--quiet", "--planner", "pinv", file.arg()]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(run.stderr.contains("arm.links[1].mass"), "{}", run.stderr);
}
