//! Every class of bad or extreme input, end to end through the binary:
//! each is refused with a message naming the field (or handled), with the documented exit code,
//! no panic, and under a 500 MB address-space limit and a watchdog.
//!
//! Exit codes: 1 infeasible or a failed check, 2 bad input (including plan files edited so they no
//! longer describe a valid plan, and input files that cannot be read), 3 an output that cannot be
//! written.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// Address space the binary may use: 500 MB, so a runaway allocation fails here, not on a user's
/// machine.
const MEMORY_KB: u64 = 500 * 1024;
/// A run that has not ended by then is killed and fails its test (the refusals take milliseconds;
/// the limit is loose so a loaded machine does not fail them, and only catches a hang).
const WATCHDOG: Duration = Duration::from_secs(20);

struct Run {
    code: i32,
    stdout: String,
    stderr: String,
}

/// Runs the binary under the memory limit with stdout redirected to `stdout` (a file path, e.g.
/// /dev/full) or captured.
fn run_with(args: &[&str], stdout: Option<&str>) -> Run {
    let mut script = format!("ulimit -v {MEMORY_KB}; exec \"$0\" \"$@\"");
    if let Some(target) = stdout {
        script = format!("ulimit -v {MEMORY_KB}; exec \"$0\" \"$@\" > {target}");
    }
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(script)
        .arg(env!("CARGO_BIN_EXE_redplan"))
        .args(args)
        // The limit is on address space: keep glibc from reserving 64 MB of it per thread on
        // machines with many cores (it changes nothing else).
        .env("MALLOC_ARENA_MAX", "2")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("sh runs");
    // Drained while the child runs, so a long message cannot fill a pipe and stall it.
    let mut child_out = child.stdout.take().unwrap();
    let mut child_err = child.stderr.take().unwrap();
    let out_reader = std::thread::spawn(move || {
        let mut text = String::new();
        let _ = child_out.read_to_string(&mut text);
        text
    });
    let err_reader = std::thread::spawn(move || {
        let mut text = String::new();
        let _ = child_err.read_to_string(&mut text);
        text
    });
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait") {
            break status;
        }
        if started.elapsed() > WATCHDOG {
            let _ = child.kill();
            panic!("redplan {args:?} did not end within {WATCHDOG:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let out = out_reader.join().unwrap();
    let err = err_reader.join().unwrap();
    let code = status
        .code()
        .unwrap_or_else(|| panic!("redplan {args:?} was killed by a signal: {err}"));
    assert!(!err.contains("panicked"), "redplan {args:?} panicked: {err}");
    Run {
        code,
        stdout: out,
        stderr: err,
    }
}

fn run(args: &[&str]) -> Run {
    run_with(args, None)
}

/// Asserts the exit code and that stderr names every word.
fn assert_exit(r: &Run, code: i32, words: &[&str], what: &str) {
    assert_eq!(
        r.code, code,
        "{what}: exit {} with\n{}\n{}",
        r.code, r.stdout, r.stderr
    );
    for w in words {
        assert!(r.stderr.contains(w), "{what}: `{w}` missing from: {}", r.stderr);
    }
}

fn scratch() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("redplan-hardening-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    })
}

fn write(name: &str, text: &str) -> String {
    let path = scratch().join(name);
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_string()
}

/// Writes `scenario` to the scratch file `name` and asserts that `scenario --check` of it exits 2
/// naming every word.
fn assert_check_refuses(name: &str, scenario: &serde_json::Value, words: &[&str], what: &str) {
    let file = write(name, &scenario.to_string());
    assert_exit(&run(&["scenario", "--check", &file]), 2, words, what);
}

/// The default scenario as JSON.
fn default_json() -> serde_json::Value {
    let r = run(&["scenario", "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    serde_json::from_str(&r.stdout).unwrap()
}

/// The default scenario with one JSON field set (`pointer` as in RFC 6901).
fn with(pointer: &str, value: serde_json::Value) -> serde_json::Value {
    let mut json = default_json();
    *json.pointer_mut(pointer).unwrap_or_else(|| panic!("{pointer}")) = value;
    json
}

#[test]
fn huge_and_tiny_planner_settings_are_refused_naming_the_setting() {
    use serde_json::json;
    let cases: Vec<(&str, serde_json::Value, &str)> = vec![
        (
            "/planner/paper/eta_count",
            json!(u64::MAX),
            "planner.paper.eta_count",
        ),
        (
            "/planner/paper/rv_count",
            json!(1_000_000_000u64),
            "planner.paper.rv_count",
        ),
        (
            "/planner/paper/substeps",
            json!(1u64 << 63),
            "planner.paper.substeps",
        ),
        (
            "/planner/paper/densify_levels",
            json!(64),
            "planner.paper.densify_levels",
        ),
        (
            "/planner/paper/min_successes",
            json!(u64::MAX),
            "planner.paper.min_successes",
        ),
        ("/planner/paper/dt", json!(1e-300), "planner.paper.dt"),
        ("/planner/paper/dt", json!(1e-8), "planner.paper.dt"),
        (
            "/planner/paper/speed_resolution",
            json!(1e-300),
            "planner.paper.speed_resolution",
        ),
        (
            "/planner/paper/speed_resolution",
            json!(1e-8),
            "planner.paper.speed_resolution",
        ),
        (
            "/planner/paper/speed_step",
            json!(1e-10),
            "planner.paper.speed_step",
        ),
        ("/planner/global/stages", json!(u64::MAX), "planner.global.stages"),
        ("/planner/global/stages", json!(100_000), "planner.global.stages"),
        (
            "/planner/global/eta_cells",
            json!(1u64 << 32),
            "planner.global.eta_cells",
        ),
        (
            "/planner/global/eta_cells",
            json!(100_000),
            "planner.global.eta_cells",
        ),
        (
            "/planner/global/controls",
            json!(1_000_000_000u64),
            "planner.global.controls",
        ),
        (
            "/planner/global/refine_subdivisions",
            json!(1u64 << 62),
            "planner.global.refine_subdivisions",
        ),
        (
            "/planner/global/refine_iterations",
            json!(u64::MAX),
            "planner.global.refine_iterations",
        ),
        (
            "/planner/global/checks_per_stage",
            json!(1_000_000_000u64),
            "planner.global.checks_per_stage",
        ),
        (
            "/planner/global/candidates",
            json!(u64::MAX),
            "planner.global.candidates",
        ),
        (
            "/planner/baseline/eta_count",
            json!(1_000_000_000u64),
            "planner.baseline.eta_count",
        ),
        (
            "/planner/baseline/samples",
            json!(1_000_000_000u64),
            "planner.baseline.samples",
        ),
        (
            "/planner/certificate/subsamples",
            json!(1_000_000_000_000u64),
            "planner.certificate.subsamples",
        ),
        (
            "/planner/budget/max_evaluations",
            json!(-1.0),
            "planner.budget.max_evaluations",
        ),
    ];
    for (pointer, value, field) in cases {
        let file = write("settings.json", &with(pointer, value.clone()).to_string());
        let what = format!("{pointer} = {value}");
        // `scenario --check` refuses exactly what `plan` refuses.
        assert_exit(&run(&["scenario", "--check", &file]), 2, &[field], &what);
        assert_exit(
            &run(&["plan", "-q", "--planner", "pinv", &file]),
            2,
            &[field],
            &what,
        );
    }
}

#[test]
fn settings_over_the_budget_name_the_estimate_and_the_cap() {
    use serde_json::json;
    // A grid each of whose counts is in range but whose product is not.
    let mut s = default_json();
    s["planner"]["global"]["eta_cells"] = json!(20_000);
    s["planner"]["global"]["deta_cells"] = json!(20_000);
    let words = ["planner.global", "MB of memory", "planner.budget.max_memory_mb"];
    assert_check_refuses("budget.json", &s, &words, "grid");
    // Raising the cap is the way out the message gives; the work cap then speaks.
    s["planner"]["budget"]["max_memory_mb"] = json!(1e9);
    let words = ["torque evaluations", "planner.budget.max_evaluations"];
    assert_check_refuses("budget2.json", &s, &words, "work");
    // Increments so fine the speed search would take a billion levels.
    let mut s = default_json();
    s["planner"]["paper"]["speed_step"] = json!(1e-9);
    s["planner"]["paper"]["speed_resolution"] = json!(1e-9);
    let words = ["planner.paper.speed_step", "planner.budget.max_evaluations"];
    assert_check_refuses("levels.json", &s, &words, "levels");
    // A path a billion turns long.
    let turns = with("/path/turns", json!(1e9));
    assert_check_refuses("turns.json", &turns, &["planner.budget.max_"], "turns");
}

#[test]
fn a_tiny_speed_for_the_paper_planner_is_refused_by_the_budget() {
    let r = run(&["plan", "-q", "--speed", "1e-6"]);
    assert_exit(
        &r,
        2,
        &["speed", "planner.budget.max_memory_mb", "0.000001 m/s"],
        "--speed 1e-6",
    );
    for bad in ["0", "-1", "nan", "inf"] {
        assert_exit(
            &run(&["plan", "-q", "--speed", bad]),
            2,
            &["--speed", "above 0"],
            bad,
        );
    }
}

#[test]
fn threads_are_capped_and_only_offered_where_they_work() {
    assert_exit(
        &run(&["plan", "-q", "--threads", "100000"]),
        2,
        &["--threads"],
        "100000",
    );
    assert_exit(&run(&["plan", "-q", "--threads", "0"]), 2, &["--threads"], "0");
    // `scenario` and `verify` run no search.
    assert_exit(
        &run(&["scenario", "--threads", "2"]),
        2,
        &["--threads"],
        "scenario",
    );
    let help = run(&["verify", "--help"]);
    assert!(!help.stdout.contains("--threads"), "{}", help.stdout);
    assert!(run(&["plan", "--help"]).stdout.contains("--threads"));
}

#[test]
fn the_replay_step_and_substeps_are_bounded() {
    let plan = quick_plan();
    for args in [
        &["--replay-step", "1e-12"][..],
        &["--replay-step", "0"],
        &["--replay-step", "nan"],
        &["--replay-step", "1e-8"],
        &["--replay-substeps", "0"],
        &["--replay-substeps", "1000000000"],
        // Each in range, together over the engine's work cap.
        &["--replay-step", "1e-6", "--replay-substeps", "1000"],
    ] {
        let mut all = vec!["verify", &plan];
        all.extend_from_slice(args);
        assert_exit(&run(&all), 2, &["replay."], &format!("{args:?}"));
    }
}

#[test]
fn files_that_are_not_regular_or_too_large_are_not_read() {
    assert_exit(
        &run(&["scenario", "--check", "/dev/zero"]),
        2,
        &["/dev/zero", "not a regular file"],
        "/dev/zero",
    );
    let dir = scratch().to_str().unwrap().to_string();
    assert_exit(&run(&["scenario", "--check", &dir]), 2, &["a directory"], "dir");
    assert_exit(
        &run(&["verify", "/dev/zero"]),
        2,
        &["not a regular file"],
        "verify /dev/zero",
    );
    // A FIFO nobody writes to: opening it would wait for ever.
    let fifo = scratch().join("fifo.toml");
    let made = Command::new("mkfifo").arg(&fifo).status();
    if made.is_ok_and(|s| s.success()) {
        let r = run(&["scenario", "--check", fifo.to_str().unwrap()]);
        assert_exit(&r, 2, &["not a regular file"], "fifo");
    }
    // A sparse file of 300 MB.
    let big = scratch().join("big.toml");
    std::fs::File::create(&big).unwrap().set_len(300 << 20).unwrap();
    let r = run(&["scenario", "--check", big.to_str().unwrap()]);
    assert_exit(&r, 2, &["larger than"], "big");
    let _ = std::fs::remove_file(big);
}

#[test]
fn geometry_too_small_to_plan_is_refused_naming_the_field() {
    use serde_json::json;
    for (pointer, value, field) in [
        ("/path/radius", json!(1e-300), "path.radius"),
        ("/path/radius", json!(1e-7), "path.radius"),
        ("/path/turns", json!(1e-300), "path"),
    ] {
        let file = write("small.json", &with(pointer, value.clone()).to_string());
        let what = format!("{pointer} = {value}");
        assert_exit(
            &run(&["scenario", "--check", &file]),
            2,
            &[field, "too small to plan"],
            &what,
        );
        assert_exit(
            &run(&["plan", "-q", &file]),
            2,
            &[field, "too small to plan"],
            &what,
        );
    }
}

#[test]
fn json_type_errors_name_the_field_path() {
    let mut s = default_json();
    s["arm"]["links"][1]["mass"] = serde_json::json!("heavy");
    assert_check_refuses("type.json", &s, &["arm.links[1].mass", "invalid type"], "type");
    let mut s = default_json();
    s["planner"]["paper"]["eta_count"] = serde_json::json!(-3);
    assert_check_refuses("negative.json", &s, &["planner.paper.eta_count"], "negative");
}

/// A quick certified plan (fixed orientation, coarse baseline grid), written once.
fn quick_plan() -> String {
    static PLAN: OnceLock<String> = OnceLock::new();
    PLAN.get_or_init(|| {
        let mut s = default_json();
        s["planner"]["baseline"]["eta_count"] = serde_json::json!(36);
        let scenario = write("quick.json", &s.to_string());
        let out = scratch().join("quick-plan.json");
        let r = run(&[
            "plan",
            &scenario,
            "--planner",
            "fixed",
            "-q",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(r.code, 0, "{}", r.stderr);
        out.to_str().unwrap().to_string()
    })
    .clone()
}

fn edited_plan(name: &str, edit: impl Fn(&mut serde_json::Value)) -> String {
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(quick_plan()).unwrap()).unwrap();
    edit(&mut json);
    write(name, &json.to_string())
}

#[test]
fn edited_plan_files_are_refused_by_verify_and_plot() {
    let speed = edited_plan("speed.json", |p| {
        p["speed"] = serde_json::json!(p["speed"].as_f64().unwrap() * 1.05);
    });
    let cut = edited_plan("cut.json", |p| {
        let samples = p["samples"].as_array_mut().unwrap();
        let keep = samples.len() * 3 / 10;
        samples.truncate(keep);
    });
    let shifted = edited_plan("shifted.json", |p| {
        let samples = p["samples"].as_array_mut().unwrap();
        let k = samples.len() / 2;
        let q = samples[k]["q"][1].as_f64().unwrap();
        samples[k]["q"][1] = serde_json::json!(q + 0.01);
    });
    let same = edited_plan("same.json", |p| {
        let samples = p["samples"].as_array_mut().unwrap();
        let first = samples[0].clone();
        for s in samples.iter_mut() {
            *s = first.clone();
        }
    });
    let torques = edited_plan("torques.json", |p| {
        for s in p["samples"].as_array_mut().unwrap() {
            for tau in s["tau"].as_array_mut().unwrap() {
                *tau = serde_json::json!(tau.as_f64().unwrap() * 1.05);
            }
        }
    });
    let figs = scratch().join("edited-figs");
    let figs = figs.to_str().unwrap();
    for (file, words) in [
        (&speed, &["samples[1].s", "v t"][..]),
        (&cut, &["samples", "cover the whole path"][..]),
        (&shifted, &["samples[", "redundancy of q"][..]),
        (&same, &["cover the whole path"][..]),
        (&torques, &["certificate", "RNEA"][..]),
    ] {
        let r = run(&["verify", file]);
        assert_exit(&r, 2, words, file);
        // The first failures, not one per sample.
        assert!(r.stderr.len() < 2000, "{}", r.stderr);
        assert_exit(&run(&["plot", file, "--out-dir", figs]), 2, words, file);
    }
    assert!(!Path::new(figs).join("torques.svg").exists());
    // The untouched plan passes.
    let r = run(&["verify", &quick_plan(), "--replay-substeps", "1"]);
    assert_eq!(r.code, 0, "{}\n{}", r.stdout, r.stderr);
}

#[test]
fn stdout_to_a_full_disk_exits_3() {
    let r = run_with(&["scenario"], Some("/dev/full"));
    assert_exit(&r, 3, &["<stdout>"], "scenario > /dev/full");
    let r = run_with(
        &["verify", &quick_plan(), "--replay-substeps", "1"],
        Some("/dev/full"),
    );
    assert_exit(&r, 3, &["<stdout>"], "verify > /dev/full");
    let mut s = default_json();
    s["planner"]["baseline"]["eta_count"] = serde_json::json!(36);
    let scenario = write("full.json", &s.to_string());
    let r = run_with(
        &["plan", &scenario, "-q", "--planner", "fixed"],
        Some("/dev/full"),
    );
    assert_exit(&r, 3, &["<stdout>"], "plan > /dev/full");
    // A reader that stops early is not an error.
    let r = run_with(&["scenario"], Some("/dev/null"));
    assert_eq!(r.code, 0, "{}", r.stderr);
}

#[test]
fn unwritable_outputs_are_found_before_planning() {
    let missing_dir = scratch().join("no-such-dir").join("plan.json");
    let missing_dir = missing_dir.to_str().unwrap();
    let file = write("a-file", "");
    let under_file = format!("{file}/figs");
    let dir = scratch().to_str().unwrap().to_string();
    // The default paper search takes seconds; these end at once, before it.
    for args in [
        vec!["plan", "-q", "--out", missing_dir],
        vec!["plan", "-q", "--csv", missing_dir],
        vec!["plan", "-q", "--out", &dir],
        vec!["plan", "-q", "--plot", &under_file],
        vec!["compare", "-q", "--json", missing_dir],
    ] {
        let started = Instant::now();
        let r = run(&args);
        assert_exit(&r, 3, &["cannot write"], &format!("{args:?}"));
        assert!(r.stdout.is_empty(), "{args:?} planned first: {}", r.stdout);
        assert!(started.elapsed() < WATCHDOG);
    }
    let plan = quick_plan();
    let r = run(&["verify", &plan, "--csv", missing_dir]);
    assert_exit(&r, 3, &["cannot write"], "verify --csv");
    assert!(r.stdout.is_empty(), "{}", r.stdout);
}

#[test]
fn the_infeasible_speed_summary_lists_the_joints_in_order() {
    let r = run(&["plan", "-q", "--speed", "3.0"]);
    assert_eq!(r.code, 1, "{}\n{}", r.stdout, r.stderr);
    let line = r
        .stdout
        .lines()
        .find(|l| l.starts_with("fails at"))
        .unwrap_or_else(|| panic!("{}", r.stdout));
    let joints: Vec<usize> = line
        .split("joints ")
        .nth(1)
        .unwrap()
        .split(|c: char| !c.is_ascii_digit())
        .filter(|w| !w.is_empty())
        .map(|w| w.parse().unwrap())
        .collect();
    assert!(
        !joints.is_empty() && joints.windows(2).all(|w| w[0] < w[1]),
        "{line}"
    );
}

/// The `ur5-weld-line` example with its arm read from `urdf` (written to the scratch file
/// `name`); the scenario's path.
fn urdf_scenario(name: &str, urdf: &str) -> String {
    let urdf_file = write(name, urdf);
    let r = run(&["scenario", "--example", "ur5-weld-line"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let scenario = r
        .stdout
        .replace("model = \"ur5\"", &format!("file = \"{urdf_file}\""));
    assert_ne!(scenario, r.stdout);
    write(&format!("{name}.toml"), &scenario)
}

/// The built-in UR5's URDF.
fn ur5_urdf() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/ur5.urdf")).unwrap()
}

#[test]
fn urdf_cycles_and_deep_nesting_are_refused_naming_the_file() {
    // The world link hangs from the tool again: a cycle through the root.
    let cycle = ur5_urdf().replace(
        "</robot>",
        r#"<joint name="back" type="fixed"><parent link="tool0"/><child link="world"/></joint></robot>"#,
    );
    let file = urdf_scenario("cycle.urdf", &cycle);
    let r = run(&["plan", &file, "--planner", "fixed", "-q"]);
    assert_exit(&r, 2, &["cycle.urdf", "cycle", "'back'"], "cycle");
    let levels = 200_000;
    let deep = ur5_urdf().replace(
        "</robot>",
        &format!("{}{}</robot>", "<a>".repeat(levels), "</a>".repeat(levels)),
    );
    let file = urdf_scenario("deep.urdf", &deep);
    let r = run(&["plan", &file, "--planner", "fixed", "-q"]);
    assert_exit(&r, 2, &["deep.urdf", "nested more than 64 levels"], "deep");
}

#[test]
fn urdf_inertias_no_rigid_body_has_are_refused_naming_the_link() {
    // The forearm's moments with a product of inertia larger than they allow.
    let text = ur5_urdf();
    let start = text.find("<link name=\"forearm_link\">").unwrap();
    let end = start + text[start..].find("</link>").unwrap();
    let section = &text[start..end];
    let edited = section.replacen("ixy=\"0.0\"", "ixy=\"1.0\"", 1);
    assert_ne!(edited, section, "the forearm's ixy is in the file");
    let bad = format!("{}{edited}{}", &text[..start], &text[end..]);
    let file = urdf_scenario("inertia.urdf", &bad);
    let r = run(&["plan", &file, "--planner", "fixed", "-q"]);
    assert_exit(
        &r,
        2,
        &[
            "inertia.urdf",
            "link 'forearm_link'",
            "not a rigid body's inertia",
        ],
        "inertia",
    );
}

#[test]
fn time_budgets_past_the_maximum_are_refused_naming_the_flag() {
    // 1e19 s overflowed the deadline, 1e308 s the duration itself, 1e18 s never ended.
    for bad in ["1e18", "1e19", "1e308", "inf", "NaN", "-1", "1000001"] {
        let r = run(&["bound", "--time-budget", bad, "--quiet"]);
        assert_exit(&r, 2, &["--time-budget", "seconds from 0 to 1000000"], bad);
    }
    let r = run(&["bound", "--time-budget", "0", "--quiet"]);
    assert_exit(&r, 2, &["bound.time_budget_s", "above 0"], "0");
    // The global planner's budget in a scenario, the same maximum.
    let scenario = with("/planner/global/time_budget_s", serde_json::json!(1e19));
    assert_check_refuses(
        "budget-1e19.json",
        &scenario,
        &["planner.global.time_budget_s"],
        "1e19",
    );
}

#[test]
fn a_resumed_map_csv_is_read_through_the_same_file_check() {
    // A map's CSV that is a link to /dev/zero, or a sparse 1.5 GiB file: refused before any of
    // it is read (the run's address space is capped at 500 MB), naming the file.
    let dir = scratch().join("map-zero");
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("map.csv");
    let _ = std::fs::remove_file(&csv);
    std::os::unix::fs::symlink("/dev/zero", &csv).unwrap();
    let out = dir.to_str().unwrap();
    let args = [
        "map",
        "--planner",
        "fixed",
        "--out-dir",
        out,
        "-q",
        "--x",
        "0.2:0.6:2",
        "--y=-0.2:0.2:3",
    ];
    assert_exit(
        &run(&args),
        2,
        &["map.csv", "not a regular file"],
        "map.csv -> /dev/zero",
    );
    std::fs::remove_file(&csv).unwrap();
    std::fs::File::create(&csv).unwrap().set_len(3 << 29).unwrap();
    assert_exit(
        &run(&args),
        2,
        &["map.csv", "1610612736 bytes, larger than"],
        "1.5 GiB map.csv",
    );
    let _ = std::fs::remove_file(&csv);
}

/// The example file examples/scenarios/`name`.toml with every `from` replaced by `to` (each must
/// occur), written to the scratch file `file`.
fn edited_example(name: &str, file: &str, edits: &[(&str, &str)]) -> String {
    let example = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/scenarios")
        .join(format!("{name}.toml"));
    let mut text = std::fs::read_to_string(example).unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "`{from}` is in the example {name}");
        text = text.replace(from, to);
    }
    write(file, &text)
}

/// Asserts that `scenario --check` and `plan` both refuse the scenario `file` (exit 2) naming
/// every word: the check answers what the plan would.
fn assert_check_and_plan_refuse(file: &str, words: &[&str], what: &str) {
    assert_exit(&run(&["scenario", "--check", file]), 2, words, what);
    assert_exit(&run(&["plan", "-q", file]), 2, words, what);
}

#[test]
fn eta_joint_is_a_joint_counted_from_1_and_its_errors_name_the_field() {
    for bad in ["0", "8"] {
        let edit = format!("eta_joint = {bad}");
        let file = edited_example("panda-circle", "eta.toml", &[("eta_joint = 7", &edit)]);
        assert_exit(
            &run(&["scenario", "--check", &file]),
            2,
            &[
                "task.eta_joint",
                "counted from 1 at the base: 1 to 7",
                "'panda_joint7'",
                &format!("(got {bad})"),
            ],
            bad,
        );
    }
    // Refused while the TOML is read: the message names the field, not only its table.
    for bad in ["-1", "2.5"] {
        let edit = format!("eta_joint = {bad}");
        let file = edited_example("panda-circle", "eta.toml", &[("eta_joint = 7", &edit)]);
        assert_exit(
            &run(&["scenario", "--check", &file]),
            2,
            &["task.eta_joint", "whole joint number, counted from 1"],
            bad,
        );
    }
}

#[test]
fn the_loop_frequency_is_refused_naming_the_flag() {
    let plan = quick_plan();
    for bad in ["1e12", "20000", "0", "-5", "nan"] {
        let r = run(&["verify", &plan, "--model-error", "5%", "--loop-frequency", bad]);
        assert_exit(&r, 2, &["--loop-frequency", "at most 1e4 rad/s"], bad);
        assert!(!r.stderr.contains("closed_loop.step"), "{}", r.stderr);
    }
}

#[test]
fn a_huge_speed_is_printed_compactly_with_its_joints_named_once() {
    let r = run(&["plan", "-q", "--speed", "1e308"]);
    assert_eq!(r.code, 1, "{}\n{}", r.stdout, r.stderr);
    assert!(
        r.stdout.contains("speed      1e308 m/s: NOT feasible"),
        "{}",
        r.stdout
    );
    let all = format!("{}{}", r.stdout, r.stderr);
    assert!(all.lines().all(|l| l.len() < 300), "{all}");
    // One joint is `joint 1`, never `joints 1 and 1`.
    assert!(!all.contains("joints 1 and 1"), "{all}");
    assert!(all.contains("joint"), "{all}");
}

#[test]
fn a_spatial_seam_out_of_reach_or_too_small_is_refused_at_the_door() {
    // A radius in mm written as m: 30 m from the base, a UR5 reaches about 1.5 m at most.
    let file = edited_example(
        "ur5-torch-circle",
        "seam-30m.toml",
        &[("radius = 0.03", "radius = 30.0")],
    );
    let words = ["path.seam", "m from the base, out of the arm's reach of"];
    assert_check_and_plan_refuse(&file, &words, "radius 30");
    // The planar minimum sizes hold for seams too.
    for (radius, field) in [("1e-300", "path.seam.radius"), ("1e-7", "path.seam.radius")] {
        let edit = format!("radius = {radius}");
        let file = edited_example("ur5-torch-circle", "seam-tiny.toml", &[("radius = 0.03", &edit)]);
        assert_check_and_plan_refuse(&file, &[field, "too small to plan"], radius);
    }
    let file = edited_example(
        "ur5-weld-line",
        "seam-short.toml",
        &[("end = [0.45, 0.15, 0.2]", "end = [0.45, -0.15, 0.200000001]")],
    );
    assert_exit(
        &run(&["scenario", "--check", &file]),
        2,
        &["path.seam", "too small to plan"],
        "a 1 nm line",
    );
}

#[test]
fn a_seam_partly_out_of_reach_is_refused_by_check_as_by_plan() {
    // A 0.4 m circle starting near the UR5 (reachable from the seed) whose far side is not.
    let file = edited_example(
        "ur5-torch-circle",
        "seam-partly.toml",
        &[
            ("center = [0.45, -0.12, 0.2]", "center = [0.8, 0.0, 0.2]"),
            ("radius = 0.03", "radius = 0.4"),
            (
                "start_direction = [0.0, -1.0, 0.0]",
                "start_direction = [-1.0, 0.0, 0.0]",
            ),
        ],
    );
    let words = [
        "path.seam",
        "leaves its reach",
        "at any redundancy angle",
        "s = 0.",
    ];
    assert_check_and_plan_refuse(&file, &words, "partly out of reach");
    // A planar circle partly out of reach: both refuse it, naming where it leaves.
    let mut s = with("/path/center", serde_json::json!([0.35, 0.0]));
    s["path"]["radius"] = serde_json::json!(0.1);
    let file = write("circle-partly.json", &s.to_string());
    let words = ["path: the point (0.450000, 0.000000) m", "out of the arm's reach"];
    assert_check_and_plan_refuse(&file, &words, "planar circle");
}

#[test]
fn a_negative_torque_max_is_reported_against_torque_max() {
    let s = with("/arm/links/0/torque_max", serde_json::json!(-6.4));
    let file = write("torque-max.json", &s.to_string());
    let r = run(&["scenario", "--check", &file]);
    assert_exit(
        &r,
        2,
        &["arm.links[0].torque_max", "above 0", "(got -6.4)"],
        "torque_max",
    );
    assert!(!r.stderr.contains("torque_min"), "{}", r.stderr);
    let s = with("/arm/links/1/torque_min", serde_json::json!(2.7));
    let file = write("torque-min.json", &s.to_string());
    let r = run(&["scenario", "--check", &file]);
    assert_exit(&r, 2, &["arm.links[1].torque_min", "below 0"], "torque_min");
}

#[test]
fn a_missing_urdf_file_names_the_field_and_the_resolved_path() {
    let file = edited_example(
        "ur5-weld-line",
        "missing-urdf.toml",
        &[("model = \"ur5\"", "file = \"no-such-dir/arm.urdf\"")],
    );
    let resolved = scratch().join("no-such-dir/arm.urdf");
    let words = ["arm.urdf.file", "cannot be read", resolved.to_str().unwrap()];
    assert_check_and_plan_refuse(&file, &words, "missing URDF");
}

#[test]
fn check_summarises_a_urdf_arm() {
    let r = run(&["scenario", "--check", &urdf_scenario("summary.urdf", &ur5_urdf())]);
    assert_exit(
        &r,
        0,
        &["valid (URDF arm 'ur5': 6 joints from 'base_link' to 'tool0', tool_axis task"],
        "summary",
    );
    assert!(!r.stderr.contains("0 links"), "{}", r.stderr);
}

#[test]
fn plain_redplan_computes_the_bound_within_the_documented_default() {
    let r = run(&[]);
    assert_eq!(r.code, 0, "{}\n{}", r.stdout, r.stderr);
    let bound = r
        .stdout
        .lines()
        .find(|l| l.starts_with("bound"))
        .unwrap_or_else(|| panic!("{}", r.stdout));
    assert!(!bound.contains("not computed"), "{bound}");
    assert!(bound.contains("1 s") || bound.contains("m/s"), "{bound}");
}
