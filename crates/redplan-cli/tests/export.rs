//! `redplan export`: the default plan and a UR5 plan in every format read back to the same
//! numbers, at k * period from t = 0, with the joints' names; the exported effort is the model's
//! inverse dynamics of the exported state, which lies on the plan's motion; plans that do not
//! start at rest are refused without `--allow-moving-ends`; bad input exits 2 naming the flag.
//!
//! The seam-only plans start and end at the seam speed, so their exports use
//! `--allow-moving-ends`; a plan from rest to rest (`--ends rest`) is exported without it.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::sync::OnceLock;

use common::{TempDir, redplan};
use redplan_core::Plan;

/// The default plan and the fixed planner's UR5 weld-line plan, written once.
struct Fixture {
    dir: TempDir,
}

impl Fixture {
    fn default_plan(&self) -> String {
        self.dir.join("default.json")
    }
    fn ur5_plan(&self) -> String {
        self.dir.join("ur5.json")
    }
    fn rest_plan(&self) -> String {
        self.dir.join("rest.json")
    }
}

fn fixture() -> &'static Fixture {
    static FIXTURE: OnceLock<Fixture> = OnceLock::new();
    FIXTURE.get_or_init(|| {
        let f = Fixture {
            dir: TempDir::new("export"),
        };
        let run = redplan(&["plan", "-q", "--out", &f.default_plan()]);
        assert_eq!(run.code, 0, "{}{}", run.stdout, run.stderr);
        let run = redplan(&["plan", "-q", "--ends", "rest", "--out", &f.rest_plan()]);
        assert_eq!(run.code, 0, "{}{}", run.stdout, run.stderr);
        let run = redplan(&["scenario", "--example", "ur5-weld-line"]);
        assert_eq!(run.code, 0, "{}", run.stderr);
        let scenario = f.dir.join("ur5.toml");
        std::fs::write(&scenario, run.stdout).unwrap();
        let ur5 = f.ur5_plan();
        let run = redplan(&["plan", &scenario, "--planner=fixed", "-q", "--out", &ur5]);
        assert_eq!(run.code, 0, "{}{}", run.stdout, run.stderr);
        f
    })
}

/// One point of a JointTrajectory as read back.
#[derive(Debug, PartialEq)]
struct Point {
    positions: Vec<f64>,
    velocities: Vec<f64>,
    accelerations: Vec<f64>,
    effort: Vec<f64>,
    /// time_from_start in nanoseconds.
    ns: u64,
}

/// A JointTrajectory as read back.
#[derive(Debug, PartialEq)]
struct Message {
    frame_id: String,
    joint_names: Vec<String>,
    points: Vec<Point>,
}

fn from_json(text: &str) -> Message {
    let v: serde_json::Value = serde_json::from_str(text).unwrap();
    let floats = |x: &serde_json::Value| -> Vec<f64> {
        x.as_array()
            .unwrap()
            .iter()
            .map(|f| f.as_f64().unwrap())
            .collect()
    };
    assert_eq!(v["header"]["stamp"]["sec"], 0);
    assert_eq!(v["header"]["stamp"]["nanosec"], 0);
    Message {
        frame_id: v["header"]["frame_id"].as_str().unwrap().to_string(),
        joint_names: v["joint_names"]
            .as_array()
            .unwrap()
            .iter()
            .map(|n| n.as_str().unwrap().to_string())
            .collect(),
        points: v["points"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| {
                let time = &p["time_from_start"];
                Point {
                    positions: floats(&p["positions"]),
                    velocities: floats(&p["velocities"]),
                    accelerations: floats(&p["accelerations"]),
                    effort: floats(&p["effort"]),
                    ns: time["sec"].as_u64().unwrap() * 1_000_000_000 + time["nanosec"].as_u64().unwrap(),
                }
            })
            .collect(),
    }
}

/// Reads the YAML of this fixed schema strictly (indentation, keys, flow lists of floats that
/// YAML 1.1 reads as floats: with a decimal point).
fn from_yaml(text: &str) -> Message {
    let mut lines = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .peekable();
    let mut next = |prefix: &str| -> String {
        let line = lines.next().unwrap_or_else(|| panic!("missing `{prefix}`"));
        line.strip_prefix(prefix)
            .unwrap_or_else(|| panic!("`{line}` is not `{prefix}...`"))
            .to_string()
    };
    for key in ["header:", "  stamp:"] {
        assert_eq!(next(key), "");
    }
    assert_eq!(next("    sec: "), "0");
    assert_eq!(next("    nanosec: "), "0");
    let frame_id: String = serde_json::from_str(&next("  frame_id: ")).unwrap();
    assert_eq!(next("joint_names:"), "");
    let mut joint_names = Vec::new();
    let mut rest: Vec<String> = Vec::new();
    for line in lines.by_ref() {
        match line.strip_prefix("  - ") {
            Some(name) if rest.is_empty() => joint_names.push(serde_json::from_str(name).unwrap()),
            _ => rest.push(line.to_string()),
        }
    }
    assert_eq!(rest.first().map(String::as_str), Some("points:"));
    let list = |line: &str, key: &str| -> Vec<f64> {
        let body = line
            .strip_prefix(key)
            .and_then(|b| b.strip_prefix('['))
            .and_then(|b| b.strip_suffix(']'))
            .unwrap_or_else(|| panic!("`{line}` is not `{key}[...]`"));
        body.split(", ")
            .map(|x| {
                assert!(x.contains('.'), "`{x}` would be read as an integer");
                x.parse().unwrap()
            })
            .collect()
    };
    let number = |line: &str, key: &str| -> u64 {
        line.strip_prefix(key)
            .unwrap_or_else(|| panic!("`{line}` is not `{key}N`"))
            .parse()
            .unwrap()
    };
    let points = rest[1..]
        .chunks(7)
        .map(|p| {
            assert_eq!(p.len(), 7, "a point has 7 lines: {p:?}");
            assert_eq!(p[4], "    time_from_start:");
            Point {
                positions: list(&p[0], "  - positions: "),
                velocities: list(&p[1], "    velocities: "),
                accelerations: list(&p[2], "    accelerations: "),
                effort: list(&p[3], "    effort: "),
                ns: number(&p[5], "      sec: ") * 1_000_000_000 + number(&p[6], "      nanosec: "),
            }
        })
        .collect();
    Message {
        frame_id,
        joint_names,
        points,
    }
}

/// The CSV as a message (no header block: the frame is not in it), checking its header.
fn from_csv(text: &str, names: &[String], period_ns: u64) -> Vec<Point> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let mut expected = vec!["t".to_string()];
    for prefix in ["q", "qd", "qdd", "tau"] {
        expected.extend(names.iter().map(|n| format!("{prefix}_{n}")));
    }
    assert_eq!(header, expected);
    let n = names.len();
    lines
        .enumerate()
        .map(|(k, line)| {
            let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
            assert_eq!(v.len(), 1 + 4 * n);
            let ns = (v[0] * 1e9).round() as u64;
            assert_eq!(ns, k as u64 * period_ns, "row {k}: t = {}", v[0]);
            Point {
                positions: v[1..=n].to_vec(),
                velocities: v[1 + n..=2 * n].to_vec(),
                accelerations: v[1 + 2 * n..=3 * n].to_vec(),
                effort: v[1 + 3 * n..].to_vec(),
                ns,
            }
        })
        .collect()
}

/// `redplan export PLAN --format F --period P --allow-moving-ends` to stdout.
fn export(plan: &str, format: &str, period: &str) -> String {
    let run = redplan(&[
        "export",
        plan,
        "--format",
        format,
        "--period",
        period,
        "--allow-moving-ends",
    ]);
    run.assert_exit(0, &["re-certified at the exported instants (ok)", "within"]);
    run.stdout
}

#[test]
fn every_format_reads_back_to_the_same_points_every_period_with_the_joint_names() {
    let f = fixture();
    for (file, period, period_ns) in [
        (f.default_plan(), "0.001", 1_000_000),
        (f.ur5_plan(), "0.004", 4_000_000),
    ] {
        let plan = Plan::from_file(&file).unwrap();
        let json = from_json(&export(&file, "ros2-json", period));
        let yaml = from_yaml(&export(&file, "ros2-yaml", period));
        assert_eq!(yaml, json, "{file}: YAML and JSON differ");
        assert_eq!(json.joint_names, plan.joint_names);
        let duration = plan.samples.last().unwrap().t;
        // Today's plans end moving: the points stop at the last instant of the grid.
        assert_eq!(json.points.len() as u64, (duration * 1e9) as u64 / period_ns + 1);
        for (k, p) in json.points.iter().enumerate() {
            assert_eq!(p.ns, k as u64 * period_ns, "{file}: point {k}");
            for col in [&p.positions, &p.velocities, &p.accelerations, &p.effort] {
                assert_eq!(col.len(), plan.joint_names.len());
            }
        }
        let csv = from_csv(&export(&file, "csv", period), &plan.joint_names, period_ns);
        assert_eq!(csv, json.points, "{file}: CSV and JSON differ");
        // The first point is the plan's first sample.
        assert_eq!(json.points[0].positions, plan.samples[0].q);
        assert_eq!(json.points[0].velocities, plan.samples[0].qd);
    }
    let ur5 = from_json(&export(&f.ur5_plan(), "ros2-json", "0.002"));
    assert_eq!(ur5.frame_id, "base_link");
    assert_eq!(
        ur5.joint_names,
        [
            "shoulder_pan_joint",
            "shoulder_lift_joint",
            "elbow_joint",
            "wrist_1_joint",
            "wrist_2_joint",
            "wrist_3_joint"
        ]
    );
    let planar = from_json(&export(&f.default_plan(), "ros2-json", "0.002"));
    assert_eq!(planar.joint_names, ["joint1", "joint2", "joint3"]);
}

/// The plan's state at t by linear interpolation of its samples: the dense samples put the exact
/// interpolant within a small fraction of the motion of it.
fn near_the_plan(plan: &Plan, t: f64, q: &[f64]) -> f64 {
    let k = plan
        .samples
        .partition_point(|s| s.t <= t)
        .clamp(1, plan.samples.len() - 1);
    let (a, b) = (&plan.samples[k - 1], &plan.samples[k]);
    let u = if b.t > a.t { (t - a.t) / (b.t - a.t) } else { 0.0 };
    q.iter()
        .enumerate()
        .map(|(i, qi)| (qi - (a.q[i] + u * (b.q[i] - a.q[i]))).abs())
        .fold(0.0, f64::max)
}

#[test]
fn the_exported_effort_is_rnea_of_the_exported_state_on_the_plans_motion() {
    let f = fixture();
    // The default plan: the planar arm's own inverse dynamics.
    let plan = Plan::from_file(f.default_plan()).unwrap();
    let arm = plan.scenario.arm.planar().unwrap().clone();
    let msg = from_json(&export(&f.default_plan(), "ros2-json", "0.001"));
    for p in &msg.points {
        let mut tau = vec![0.0; 3];
        redplan_core::planar::dynamics::inverse_dynamics(
            &arm,
            &p.positions,
            &p.velocities,
            &p.accelerations,
            &mut tau,
        );
        for (i, (a, b)) in tau.iter().zip(&p.effort).enumerate() {
            let limit = arm.links[i].torque_max;
            assert!((a - b).abs() <= 1e-9 * limit, "joint {}: {a} vs {b}", i + 1);
        }
        let off = near_the_plan(&plan, p.ns as f64 * 1e-9, &p.positions);
        assert!(off < 1e-4, "{off} rad from the plan at {} ns", p.ns);
    }
    // The UR5 plan at 500 Hz: RNEA of the URDF arm with the scenario's gravity.
    let plan = Plan::from_file(f.ur5_plan()).unwrap();
    let urdf = plan.scenario.arm.urdf().unwrap();
    let arm = urdf.load().unwrap();
    let gravity = nalgebra::Vector3::from(urdf.gravity);
    let msg = from_json(&export(&f.ur5_plan(), "ros2-json", "0.002"));
    assert_eq!(msg.points.len(), 108);
    let effort_max = arm.effort_limits();
    for p in &msg.points {
        let tau = arm
            .rnea(&p.positions, &p.velocities, &p.accelerations, &gravity)
            .unwrap();
        for i in 0..6 {
            assert!(
                (tau[i] - p.effort[i]).abs() <= 1e-9 * effort_max[i],
                "joint {}: {} vs {}",
                i + 1,
                tau[i],
                p.effort[i]
            );
            assert!(p.effort[i].abs() <= effort_max[i]);
        }
        let off = near_the_plan(&plan, p.ns as f64 * 1e-9, &p.positions);
        assert!(off < 1e-4, "{off} rad from the plan at {} ns", p.ns);
    }
}

#[test]
fn a_plan_from_rest_to_rest_exports_without_the_flag_and_ends_held_at_rest() {
    let f = fixture();
    let file = f.rest_plan();
    let plan = Plan::from_file(&file).unwrap();
    let run = redplan(&["export", &file, "--format", "ros2-json", "--period", "0.002"]);
    run.assert_exit(0, &["re-certified at the exported instants (ok)"]);
    let message = from_json(&run.stdout);
    let (first, last) = (&message.points[0], message.points.last().unwrap());
    assert_eq!(first.ns, 0);
    assert!(
        first.velocities.iter().all(|&v| v == 0.0),
        "{:?}",
        first.velocities
    );
    assert!(last.velocities.iter().all(|&v| v == 0.0), "{:?}", last.velocities);
    assert!(
        last.accelerations.iter().all(|&a| a == 0.0),
        "{:?}",
        last.accelerations
    );
    let end = plan.samples.last().unwrap();
    for (a, b) in last.positions.iter().zip(&end.q) {
        assert!(
            (a - b).abs() < 1e-12,
            "the last point holds the plan's last position: {a} vs {b}"
        );
    }
    // Every point on the grid, the held one at the first grid instant past the plan's end.
    for (k, p) in message.points.iter().enumerate() {
        assert_eq!(p.ns, k as u64 * 2_000_000, "point {k}");
    }
    let duration = end.t;
    assert!(last.ns as f64 * 1e-9 >= duration && (last.ns as f64 * 1e-9) < duration + 0.002);
}

#[test]
fn a_plan_that_does_not_start_at_rest_is_refused_without_the_flag() {
    let f = fixture();
    let run = redplan(&["export", &f.ur5_plan(), "--period", "0.002"]);
    run.assert_exit(1, &["does not start and end at rest", "--allow-moving-ends"]);
    assert!(run.stdout.is_empty(), "nothing is exported: {}", run.stdout);
}

#[test]
fn out_writes_the_file_and_the_summary_says_how_far_from_the_seam() {
    let f = fixture();
    let out = f.dir.join("ur5.yaml");
    let run = redplan(&["export", &f.ur5_plan(), "--out", &out, "--allow-moving-ends"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stdout.contains("keeps the hand within"), "{}", run.stdout);
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.starts_with("# redplan export: trajectory_msgs/msg/JointTrajectory\n"));
    assert_eq!(from_yaml(&text).points.len(), 108, "the default period is 2 ms");
}

#[test]
fn bad_input_exits_2_naming_the_flag() {
    let f = fixture();
    let plan = f.ur5_plan();
    for period in ["0", "nan", "-0.002", "inf", "1e-9", "10"] {
        redplan(&["export", &plan, "--period", period, "--allow-moving-ends"]).assert_exit(2, &["--period"]);
    }
    redplan(&["export", &plan, "--format", "xml"]).assert_exit(2, &["--format"]);
    let missing = f.dir.join("missing.json");
    redplan(&["export", &missing]).assert_exit(2, &["missing.json"]);
    let unwritable = f.dir.join("no-such-dir/out.yaml");
    redplan(&["export", &plan, "--allow-moving-ends", "--out", &unwritable]).assert_exit(3, &["no-such-dir"]);
}
