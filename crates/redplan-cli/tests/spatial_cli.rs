//! The CLI on a spatial (URDF) plan: the plan's CSV columns, `plot` (three projections of the
//! motion, the torques of all six joints over their limits), `verify --csv` (the rapier3d replay
//! per sample), `compare` (every planner certified, global the fastest, the bound said to be
//! planar-only) and bad input (exit 2 naming what is wrong). The plans are of `ur5-weld-line`
//! with the fixed planner (well under a second); `compare` runs every planner on it (about 18 s
//! of CPU).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::sync::OnceLock;

use common::{TempDir, redplan};

/// The scenario file, the fixed planner's plan (JSON) and its CSV, written once.
struct Fixture {
    dir: TempDir,
}

impl Fixture {
    fn scenario(&self) -> String {
        self.dir.join("ur5.toml")
    }
    fn plan(&self) -> String {
        self.dir.join("plan.json")
    }
    fn csv(&self) -> String {
        self.dir.join("plan.csv")
    }
}

fn fixture() -> &'static Fixture {
    static FIXTURE: OnceLock<Fixture> = OnceLock::new();
    FIXTURE.get_or_init(|| {
        let f = Fixture {
            dir: TempDir::new("spatial-cli"),
        };
        let run = redplan(&["scenario", "--example", "ur5-weld-line"]);
        assert_eq!(run.code, 0, "{}", run.stderr);
        std::fs::write(f.scenario(), run.stdout).unwrap();
        let run = redplan(&[
            "plan",
            &f.scenario(),
            "--planner",
            "fixed",
            "-q",
            "--out",
            &f.plan(),
            "--csv",
            &f.csv(),
        ]);
        assert_eq!(run.code, 0, "{}{}", run.stdout, run.stderr);
        f
    })
}

fn columns(prefix: &str, n: usize) -> Vec<String> {
    (1..=n).map(|i| format!("{prefix}{i}")).collect()
}

fn numbers(line: &str) -> Vec<f64> {
    line.split(',').map(|x| x.parse::<f64>().unwrap()).collect()
}

#[test]
fn the_csv_of_a_spatial_plan_has_the_tool_point_then_the_joints() {
    let f = fixture();
    let text = std::fs::read_to_string(f.csv()).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let mut expected: Vec<String> = [
        "t", "s", "x", "y", "z", "qx", "qy", "qz", "qw", "eta", "rv", "ra", "ra_min", "ra_max",
    ]
    .map(String::from)
    .to_vec();
    for prefix in ["q", "qd", "qdd", "tau"] {
        expected.extend(columns(prefix, 6));
    }
    assert_eq!(header, expected);
    // The tool point runs along the seam: x = 0.45, z = 0.2, y = -0.15 + s.
    let rows: Vec<Vec<f64>> = lines.map(numbers).collect();
    assert!(rows.len() > 100, "{} rows", rows.len());
    for row in &rows {
        assert_eq!(row.len(), expected.len());
        let (s, x, y, z) = (row[1], row[2], row[3], row[4]);
        assert!((x - 0.45).abs() < 1e-9 && (z - 0.2).abs() < 1e-9, "{row:?}");
        assert!((y - (-0.15 + s)).abs() < 1e-9, "{row:?}");
        // The torch points down: the tool frame's z axis is -z, so the rotation is a half turn
        // about a horizontal axis (w = 0, qz = 0), a unit quaternion.
        let quaternion = &row[5..9];
        let norm = quaternion.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!((norm - 1.0).abs() < 1e-12, "{row:?}");
        assert!(
            quaternion[2].abs() < 1e-9 && quaternion[3].abs() < 1e-9,
            "{row:?}"
        );
    }
}

#[test]
fn plot_draws_a_spatial_plan_in_three_projections() {
    let f = fixture();
    let out = TempDir::new("spatial-plot");
    let run = redplan(&["plot", &f.plan(), "--out-dir", &out.join("")]);
    assert_eq!(run.code, 0, "{}{}", run.stdout, run.stderr);
    for name in [
        "configuration_space.svg",
        "ra_bounds.svg",
        "motion.svg",
        "torques.svg",
        "engine_torques.svg",
    ] {
        assert!(run.stdout.contains(name), "{name} not listed: {}", run.stdout);
    }
    let read = |name: &str| std::fs::read_to_string(out.join(name)).unwrap();
    let motion = read("motion.svg");
    for needle in [
        "xy (top view)",
        "xz (front view)",
        "yz (side view)",
        "x (m)",
        "y (m)",
        "z (m)",
        "tool point path",
    ] {
        assert!(motion.contains(needle), "motion.svg has no {needle:?}");
    }
    // In each of the three panels the arm at 30 instants: 7 links (base, six joint origins, tool
    // point) and 8 dots each, and the tool path.
    assert!(motion.matches("<polyline").count() >= 3 * (30 * 7 + 1));
    assert!(motion.matches("<circle").count() >= 3 * 30 * 8);
    let torques = read("torques.svg");
    for j in 1..=6 {
        assert!(
            torques.contains(&format!("joint {j} (")),
            "no joint {j} in torques.svg"
        );
    }
    assert!(torques.contains("tau / limit"));
    assert!(read("engine_torques.svg").contains("rapier3d"));
    assert!(read("ra_bounds.svg").contains("G = ra_max"));
    assert!(read("configuration_space.svg").contains("eta (rad)"));
}

#[test]
fn verify_writes_the_spatial_replay_per_sample() {
    let f = fixture();
    let out = TempDir::new("spatial-verify");
    let csv = out.join("replay.csv");
    let run = redplan(&["verify", &f.plan(), "--csv", &csv]);
    assert_eq!(run.code, 0, "{}{}", run.stdout, run.stderr);
    assert!(run.stdout.contains("rapier3d replay"), "{}", run.stdout);
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let mut expected = vec!["t".to_string()];
    expected.extend(columns("tau_engine", 6));
    expected.extend(columns("q_replay", 6));
    expected.extend(["tool_x", "tool_y", "tool_z"].map(String::from));
    assert_eq!(header, expected);

    // Row by row against the plan's own CSV: the same times, the engine's torques within 1e-6
    // of the UR5's limits (150/150/150/28/28/28 N m) of the plan's, and the open-loop joints
    // and tool point within the drift limits of the plan's.
    let plan_csv = std::fs::read_to_string(f.csv()).unwrap();
    let planned: Vec<Vec<f64>> = plan_csv.lines().skip(1).map(numbers).collect();
    let replayed: Vec<Vec<f64>> = lines.map(numbers).collect();
    assert_eq!(replayed.len(), planned.len());
    let limits = [150.0, 150.0, 150.0, 28.0, 28.0, 28.0];
    // The plan's q1 column: after t, s, the tool point, its orientation and the redundancy's five.
    let q1 = 14;
    for (r, p) in replayed.iter().zip(&planned) {
        assert_eq!(r[0], p[0]);
        for j in 0..6 {
            let tau_plan = p[q1 + 18 + j];
            assert!((r[1 + j] - tau_plan).abs() <= 1e-6 * limits[j], "{r:?}\n{p:?}");
            assert!((r[7 + j] - p[q1 + j]).abs() <= 1e-3, "{r:?}\n{p:?}");
        }
        let d = ((r[13] - p[2]).powi(2) + (r[14] - p[3]).powi(2) + (r[15] - p[4]).powi(2)).sqrt();
        assert!(d <= 1e-4, "tool {d} m from the plan at t = {}", r[0]);
    }
    // The first row is the planned state itself.
    assert!((replayed[0][13] - 0.45).abs() < 1e-9 && (replayed[0][15] - 0.2).abs() < 1e-9);
}

#[test]
fn spatial_bad_input_exits_2_naming_it() {
    let f = fixture();
    let missing = f.dir.join("no-such-plan.json");
    for command in ["plot", "verify"] {
        let run = redplan(&[command, &missing]);
        assert_eq!(run.code, 2, "{command}: {}", run.stderr);
        assert!(
            run.stderr.contains("no-such-plan.json"),
            "{command}: {}",
            run.stderr
        );
    }
    // The closed-loop replay with a model error is planar only.
    let run = redplan(&["verify", &f.plan(), "--model-error", "5%"]);
    assert_eq!(run.code, 2, "{}{}", run.stdout, run.stderr);
    assert!(
        run.stderr.contains("--model-error") && run.stderr.contains("planar"),
        "{}",
        run.stderr
    );
}

/// The Panda's `panda_finger_joint2` mimics `panda_finger_joint1` (locked at 0.02 in the
/// example): a lock that contradicts the URDF, or one that moves the mimic outside its limits,
/// exits 2 naming the scenario's field.
#[test]
fn locks_that_contradict_a_mimic_exit_2_naming_the_field() {
    let f = fixture();
    let run = redplan(&["scenario", "--example", "panda-circle"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let example = run.stdout;
    assert!(example.contains("panda_finger_joint1 = 0.02"), "{example}");
    // `scenario --check` of the example with its lock line replaced by `locks`.
    let check = |name: &str, locks: &str| {
        let file = f.dir.join(name);
        std::fs::write(&file, example.replace("panda_finger_joint1 = 0.02", locks)).unwrap();
        redplan(&["scenario", "--check", &file])
    };
    let run = check(
        "panda-agreeing.toml",
        "panda_finger_joint1 = 0.02\npanda_finger_joint2 = 0.02",
    );
    assert_eq!(run.code, 0, "{}{}", run.stdout, run.stderr);
    let run = check(
        "panda-disagreeing.toml",
        "panda_finger_joint1 = 0.02\npanda_finger_joint2 = 0.01",
    );
    run.assert_exit(
        2,
        &[
            "arm.urdf.locked.panda_finger_joint2: disagrees with the URDF: the joint follows the \
           joint 'panda_finger_joint1' by <mimic> (multiplier 1, offset 0), which puts it at 0.02",
        ],
    );
    let run = check("panda-outside.toml", "panda_finger_joint1 = 0.05");
    run.assert_exit(
        2,
        &[
            "arm.urdf.locked.panda_finger_joint1",
            "is outside the joint's limits [0, 0.04]",
        ],
    );
}

#[test]
fn compare_certifies_every_planner_on_a_spatial_scenario() {
    let f = fixture();
    let json = f.dir.join("compare.json");
    let run = redplan(&["compare", &f.scenario(), "-q", "--json", &json]);
    assert_eq!(run.code, 0, "{}{}", run.stdout, run.stderr);
    let table: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let rows = table["rows"].as_array().unwrap();
    let speed = |name: &str| {
        let row = rows
            .iter()
            .find(|r| r["planner"] == name)
            .unwrap_or_else(|| panic!("no {name} row"));
        let ratios = row["max_torque_ratio"].as_array().expect("a certified plan");
        assert_eq!(ratios.len(), 6);
        assert!(ratios.iter().all(|r| r.as_f64().unwrap() <= 1.0 + 1e-9), "{row}");
        row["speed"]
            .as_f64()
            .unwrap_or_else(|| panic!("{name}: no speed: {row}"))
    };
    let global = speed("global");
    for other in ["pinv", "fixed", "paper"] {
        let v = speed(other);
        assert!(v > 0.0);
        assert!(global >= v, "global {global} < {other} {v}");
    }
    assert!(run.stdout.contains("| `global` |"), "{}", run.stdout);
    // No bound for a URDF arm, said plainly.
    assert!(
        run.stdout
            .contains("proven bound: none (unsupported: a bound for a spatial (URDF) arm: the proven bound covers planar 3-link arms only)"),
        "{}",
        run.stdout
    );
    assert!(!run.stdout.contains("0 links"));
}

/// The built-in UR5 with the position limits of `joint` set to [lower, upper], written into
/// `dir`, and the ur5-weld-line scenario on it; returns the scenario and the URDF file.
fn limited_ur5(dir: &TempDir, joint: &str, lower: f64, upper: f64) -> (String, String) {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/ur5.urdf")).unwrap();
    let at = text.find(&format!("<joint name=\"{joint}\"")).unwrap();
    let start = at + text[at..].find("<limit").unwrap();
    let end = start + text[start..].find("/>").unwrap() + 2;
    let effort_and_velocity: String = text[start..end]
        .split_whitespace()
        .filter(|word| word.starts_with("effort=") || word.starts_with("velocity="))
        .map(|word| word.trim_end_matches("/>"))
        .collect::<Vec<_>>()
        .join(" ");
    let limit = format!("<limit lower=\"{lower}\" upper=\"{upper}\" {effort_and_velocity}/>");
    let urdf = dir.join(&format!("ur5-{joint}.urdf"));
    std::fs::write(&urdf, format!("{}{limit}{}", &text[..start], &text[end..])).unwrap();
    let run = redplan(&["scenario", "--example", "ur5-weld-line"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let scenario = run
        .stdout
        .replace("model = \"ur5\"", &format!("file = \"{urdf}\""));
    let file = dir.join(&format!("ur5-{joint}.toml"));
    std::fs::write(&file, scenario).unwrap();
    (file, urdf)
}

#[test]
fn plans_keep_the_urdf_joint_limits_and_the_certificate_checks_them() {
    let dir = TempDir::new("joint-limits");
    let pi = std::f64::consts::PI;
    // The fastest motion on the free UR5 turns the last joint below -pi; limited to [-pi, pi]
    // the plan keeps it within.
    let (scenario, urdf) = limited_ur5(&dir, "wrist_3_joint", -pi, pi);
    let plan = dir.join("plan.json");
    let run = redplan(&["plan", &scenario, "-q", "--out", &plan]);
    assert_eq!(run.code, 0, "{}{}", run.stdout, run.stderr);
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    assert_eq!(json["certificate"]["ok"], true);
    let wrist: Vec<f64> = json["samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["q"][5].as_f64().unwrap())
        .collect();
    let (lowest, highest) = wrist
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &q| {
            (lo.min(q), hi.max(q))
        });
    assert!(-pi <= lowest && highest <= pi, "{lowest} .. {highest}");
    // The certificate's range covers the samples and the motion between them, within the limits.
    let range = &json["certificate"]["joint_range"][5];
    let (from, to) = (range[0].as_f64().unwrap(), range[1].as_f64().unwrap());
    assert!(
        -pi <= from && from <= lowest && highest <= to && to <= pi,
        "{range}"
    );
    // The same plan against a tighter limit than it moves over: the certificate refuses it.
    let other = TempDir::new("joint-limits-tighter");
    let (_, tighter) = limited_ur5(&other, "wrist_3_joint", 0.5 * (lowest + highest), pi);
    std::fs::copy(&tighter, &urdf).unwrap();
    redplan(&["verify", &plan]).assert_exit(2, &["joint 6: moves over", "outside its position limits"]);
}

#[test]
fn joint_limits_no_motion_can_keep_exit_1_and_a_seed_outside_them_exits_2() {
    let dir = TempDir::new("joint-limits-refused");
    // The elbow's angle is set by the seam's point, whatever the roll: no motion keeps it within
    // [1.70, 1.85] rad along the whole seam.
    let (scenario, _) = limited_ur5(&dir, "elbow_joint", 1.70, 1.85);
    redplan(&["plan", &scenario, "-q"]).assert_exit(
        1,
        &[
            "position limits leave no way",
            "joint 3 'elbow_joint' is outside [1.7, 1.85] rad",
        ],
    );
    let (scenario, _) = limited_ur5(&dir, "elbow_joint", -0.1, 0.1);
    redplan(&["plan", &scenario, "-q"]).assert_exit(
        2,
        &[
            "seed",
            "joint 3 ('elbow_joint') is at 1.8195 rad, outside its position limits [-0.1, 0.1]",
        ],
    );
}

/// The `ur5-weld-line` example without its seed and planner tables, and with `seam` (the body
/// of a `[path.seam]` table) for its seam: a scenario written from scratch.
fn from_scratch(seam: &str) -> String {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/scenarios/ur5-weld-line.toml"
    ))
    .unwrap();
    let head = text.split("[planner.paper]").next().unwrap();
    let (before, rest) = head.split_once("[path.seam]\n").unwrap();
    let (_, after) = rest.split_once("\n\n").unwrap();
    let body: String = format!("{before}[path.seam]\n{seam}\n\n{after}")
        .lines()
        .filter(|l| !l.starts_with("seed"))
        .map(|l| format!("{l}\n"))
        .collect();
    body
}

#[test]
fn a_scenario_without_a_seed_plans_and_prints_the_seed_it_found() {
    let f = fixture();
    let scenario = f.dir.join("no-seed.toml");
    std::fs::write(
        &scenario,
        from_scratch("kind = \"line\"\nstart = [0.45, -0.15, 0.2]\nend = [0.45, 0.15, 0.2]"),
    )
    .unwrap();
    let plan = f.dir.join("no-seed.json");
    let run = redplan(&["plan", &scenario, "--planner", "fixed", "-q", "--out", &plan]);
    assert_eq!(run.code, 0, "{}{}", run.stdout, run.stderr);
    assert!(run.stdout.contains("seed       ["), "{}", run.stdout);
    let written: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    assert_eq!(
        written["scenario"]["arm"]["urdf"]["seed"]
            .as_array()
            .unwrap()
            .len(),
        6
    );
}

#[test]
fn a_rounded_rectangle_with_a_corner_radius_over_half_a_side_exits_2_naming_it() {
    let f = fixture();
    let scenario = f.dir.join("bad-rectangle.toml");
    std::fs::write(
        &scenario,
        from_scratch(
            "kind = \"rounded_rectangle\"\ncenter = [0.45, 0.0, 0.2]\nnormal = [0.0, 0.0, 1.0]\nwidth_direction = [0.0, 1.0, 0.0]\nwidth = 0.2\nheight = 0.1\ncorner_radius = 0.06",
        ),
    )
    .unwrap();
    redplan(&["scenario", "--check", &scenario])
        .assert_exit(2, &["path.seam.corner_radius", "half the shorter side"]);
}
