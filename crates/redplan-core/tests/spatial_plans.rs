//! Spatial scenarios planned end to end: a chain of a line and an arc certified by every planner
//! (the global planner's contenders are the other planners' certified plans), a rounded
//! rectangle planned by the global planner, the hand's acceleration at a chain's joint taken
//! from each side's curvature, a seed found when the scenario gives none, and the planner
//! defaults a URDF scenario written from scratch gets.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use redplan_core::planner::{NoProgress, PlannerKind};
use redplan_core::spatial::{Seam3, SeamSpec3};
use redplan_core::{Error, Scenario};

/// `ur5-weld-line` with its seam replaced by `seam` (a TOML `[path.seam]` table's body).
fn ur5_with_seam(seam: &str) -> String {
    let text = Scenario::example_file("ur5-weld-line").unwrap();
    let (head, rest) = text.split_once("[path.seam]\n").unwrap();
    let (_, tail) = rest.split_once("\n\n").unwrap();
    format!("{head}[path.seam]\n{seam}\n\n{tail}")
}

/// A 150 mm line along +y, then a quarter turn of 100 mm radius to the left, torch down.
const LINE_ARC: &str = r#"kind = "chain"
pieces = [
  { kind = "line", start = [0.45, -0.15, 0.2], end = [0.45, 0.0, 0.2] },
  { kind = "arc", center = [0.35, 0.0, 0.2], normal = [0.0, 0.0, 1.0], radius = 0.1, start_direction = [1.0, 0.0, 0.0], sweep = 1.5707963267948966 },
]"#;

/// A 200 x 120 mm rounded rectangle with 25 mm corners, in the horizontal plane, torch down.
const RECTANGLE: &str = r#"kind = "rounded_rectangle"
center = [0.45, 0.0, 0.2]
normal = [0.0, 0.0, 1.0]
width_direction = [0.0, 1.0, 0.0]
width = 0.2
height = 0.12
corner_radius = 0.025"#;

fn scenario(text: &str) -> Scenario {
    Scenario::from_toml_str(text, "test.toml").unwrap()
}

/// The hand acceleration J qdd + Jdot qd at a sample.
fn hand_acceleration(scenario: &Scenario, sample: &redplan_core::Sample) -> nalgebra::Vector3<f64> {
    let arm = scenario.arm.urdf().unwrap().load().unwrap();
    let j = arm.jacobian(&sample.q).unwrap();
    let a =
        &j * nalgebra::DVector::from_column_slice(&sample.qdd) + arm.jdot_qd(&sample.q, &sample.qd).unwrap();
    nalgebra::Vector3::new(a[0], a[1], a[2])
}

#[test]
fn a_chain_of_a_line_and_an_arc_is_certified_by_every_planner() {
    let s = scenario(&ur5_with_seam(LINE_ARC));
    let plan = redplan_core::plan(&s, PlannerKind::Global, &NoProgress).expect("a global plan");
    assert!(plan.certificate.ok, "{:?}", plan.certificate.failures);
    for planner in ["global", "paper", "pinv", "fixed"] {
        let c = plan
            .stats
            .contenders
            .iter()
            .find(|c| c.planner == planner)
            .unwrap_or_else(|| panic!("no certified {planner} plan: {:?}", plan.stats.contenders));
        assert!(
            c.speed > 0.5 && c.speed <= plan.speed * (1.0 + 1e-9),
            "{planner}: {}",
            c.speed
        );
    }
    // At the joint (s = 0.15 m) the two rows at one instant carry the two sides' curvatures: the
    // hand's acceleration is 0 on the line's side and v^2 / r towards the centre on the arc's.
    let v = plan.speed;
    let k = plan
        .samples
        .windows(2)
        .position(|w| w[0].t == w[1].t && (w[0].s - 0.15).abs() < 1e-9)
        .expect("two rows at the joint");
    let (left, right) = (&plan.samples[k], &plan.samples[k + 1]);
    let a_left = hand_acceleration(&s, left);
    let a_right = hand_acceleration(&s, right);
    assert!(a_left.norm() < 1e-6 * v * v / 0.1, "{a_left}");
    let expected = nalgebra::Vector3::new(-v * v / 0.1, 0.0, 0.0);
    assert!(
        (a_right - expected).norm() < 1e-6 * v * v / 0.1,
        "{a_right} vs {expected}"
    );
}

#[test]
fn a_rounded_rectangle_is_a_closed_chain_planned_by_the_global_planner() {
    let s = scenario(&ur5_with_seam(RECTANGLE));
    let seam = s.build_seam().unwrap();
    // Half a side, four arcs, three sides, half a side.
    assert_eq!(seam.pieces().len(), 9);
    assert!(seam.is_closed());
    let length = 2.0 * (0.2 - 0.05) + 2.0 * (0.12 - 0.05) + 2.0 * std::f64::consts::PI * 0.025;
    assert!((seam.length() - length).abs() < 1e-12, "{}", seam.length());
    let start = seam.at(0.0);
    assert!((start.position - nalgebra::Vector3::new(0.51, 0.0, 0.2)).norm() < 1e-12);
    assert!((start.tangent - nalgebra::Vector3::y()).norm() < 1e-12);
    let plan = redplan_core::plan(&s, PlannerKind::Global, &NoProgress).expect("a global plan");
    assert!(plan.certificate.ok, "{:?}", plan.certificate.failures);
    assert!(plan.speed > 0.1, "{}", plan.speed);
    let last = plan.samples.last().unwrap();
    assert!((last.s - length).abs() < 1e-9);
}

fn invalid(spec: &str) -> (String, String) {
    let spec: SeamSpec3 = toml::from_str(spec).unwrap();
    match Seam3::from_spec(&spec, "path.seam") {
        Err(Error::InvalidParameter { field, reason, .. }) => (field, reason),
        other => panic!("expected a refusal, got {other:?}"),
    }
}

#[test]
fn a_rounded_rectangle_with_bad_sizes_is_refused_naming_the_field() {
    let with = |field: &str, value: &str| {
        let mut out = String::new();
        for line in RECTANGLE.lines() {
            if line.starts_with(&format!("{field} =")) {
                out.push_str(&format!("{field} = {value}\n"));
            } else {
                out.push_str(line);
                out.push('\n');
            }
        }
        out
    };
    let (field, reason) = invalid(&with("corner_radius", "0.07"));
    assert_eq!(field, "path.seam.corner_radius");
    assert!(reason.contains("half the shorter side (0.0600 m)"), "{reason}");
    let (field, reason) = invalid(&with("corner_radius", "0.0"));
    assert_eq!(field, "path.seam.corner_radius");
    assert!(reason.contains("greater than 0"), "{reason}");
    let (field, _) = invalid(&with("width", "-0.2"));
    assert_eq!(field, "path.seam.width");
    let (field, _) = invalid(&with("height", "nan"));
    assert_eq!(field, "path.seam.height");
    let (field, reason) = invalid(&with("width_direction", "[0.0, 0.0, 1.0]"));
    assert_eq!(field, "path.seam.width_direction");
    assert!(reason.contains("perpendicular"), "{reason}");
    let (field, _) = invalid(&with("normal", "[0.0, 0.0, 2.0]"));
    assert_eq!(field, "path.seam.normal");
    // A corner radius of half the height leaves no line on the short sides.
    let spec: SeamSpec3 = toml::from_str(&with("corner_radius", "0.06")).unwrap();
    let seam = Seam3::from_spec(&spec, "path.seam").unwrap();
    assert_eq!(seam.pieces().len(), 7);
    // Clockwise: the same start, travelling the other way round.
    let spec: SeamSpec3 = toml::from_str(&format!("{RECTANGLE}\ndirection = \"cw\"")).unwrap();
    let cw = Seam3::from_spec(&spec, "path.seam").unwrap();
    let spec: SeamSpec3 = toml::from_str(RECTANGLE).unwrap();
    let ccw = Seam3::from_spec(&spec, "path.seam").unwrap();
    assert!(cw.is_closed());
    assert!((cw.length() - ccw.length()).abs() < 1e-12);
    assert!((cw.at(0.0).position - ccw.at(0.0).position).norm() < 1e-12);
    assert!((cw.at(0.0).tangent + ccw.at(0.0).tangent).norm() < 1e-12);
    for k in 0..=100 {
        let s = ccw.length() * f64::from(k) / 100.0;
        let mirrored = cw.at(cw.length() - s).position;
        assert!((mirrored - ccw.at(s).position).norm() < 1e-9, "s = {s}");
    }
}

#[test]
fn a_chain_with_a_corner_is_refused_at_the_door() {
    let corner = ur5_with_seam(
        r#"kind = "chain"
pieces = [
  { kind = "line", start = [0.45, -0.15, 0.2], end = [0.45, 0.0, 0.2] },
  { kind = "line", start = [0.45, 0.0, 0.2], end = [0.35, 0.0, 0.2] },
]"#,
    );
    match Scenario::from_toml_str(&corner, "corner.toml") {
        Err(Error::InvalidParameter { field, reason, .. }) => {
            assert_eq!(field, "path.seam.pieces[1]");
            assert!(reason.contains("tangent-continuous"), "{reason}");
        }
        other => panic!("expected a refusal, got {other:?}"),
    }
}

/// `text` without its `seed = ...` line and without its `[planner.*]` tables.
fn from_scratch(text: &str) -> String {
    let head = text.split("[planner.paper]").next().unwrap();
    head.lines()
        .filter(|l| !l.starts_with("seed"))
        .map(|l| format!("{l}\n"))
        .collect()
}

#[test]
fn a_scenario_without_a_seed_gets_one_and_its_plan_records_it() {
    let s = scenario(&from_scratch(Scenario::example_file("ur5-weld-line").unwrap()));
    assert!(s.arm.urdf().unwrap().seed.is_empty());
    let plan = redplan_core::plan(&s, PlannerKind::Fixed, &NoProgress).expect("a fixed plan");
    assert!(plan.certificate.ok, "{:?}", plan.certificate.failures);
    let seed = &plan.scenario.arm.urdf().unwrap().seed;
    assert_eq!(seed.len(), 6);
    // The seed holds the torch down at the seam's start.
    let arm = plan.scenario.arm.urdf().unwrap().load().unwrap();
    let pose = arm.tool_pose(seed).unwrap();
    assert!((pose.translation.vector - nalgebra::Vector3::new(0.45, -0.15, 0.2)).norm() < 1e-9);
    assert!((pose.rotation * nalgebra::Vector3::z() + nalgebra::Vector3::z()).norm() < 1e-9);
    // Re-planning the plan's scenario, seed and all, gives the same plan.
    let again = redplan_core::plan(&plan.scenario, PlannerKind::Fixed, &NoProgress).unwrap();
    assert_eq!(again.speed, plan.speed);
    assert_eq!(again.samples, plan.samples);
    assert_eq!(again.scenario, plan.scenario);
}

#[test]
fn a_seam_out_of_reach_without_a_seed_is_refused_naming_the_seam() {
    let text = from_scratch(Scenario::example_file("ur5-weld-line").unwrap())
        .replace("start = [0.45, -0.15, 0.2]", "start = [0.95, -0.15, 0.2]")
        .replace("end = [0.45, 0.15, 0.2]", "end = [0.95, 0.15, 0.2]");
    let err = Scenario::from_toml_str(&text, "far.toml")
        .and_then(|s| redplan_core::plan(&s, PlannerKind::Fixed, &NoProgress))
        .unwrap_err();
    assert!(err.is_bad_input(), "{err}");
    assert!(err.to_string().contains("path.seam"), "{err}");
}

#[test]
fn a_urdf_scenario_from_scratch_gets_the_spatial_defaults_and_given_settings_are_kept() {
    let example = Scenario::example("ur5-weld-line").unwrap();
    let s = scenario(&from_scratch(Scenario::example_file("ur5-weld-line").unwrap()));
    // The examples write the URDF defaults out in full.
    assert_eq!(s.planner, example.planner);
    // A setting written is kept, the others default.
    let text = format!(
        "{}\n[planner.paper]\ndt = 0.001\n",
        from_scratch(Scenario::example_file("ur5-weld-line").unwrap())
    );
    let s = scenario(&text);
    assert_eq!(s.planner.paper.dt, 0.001);
    assert_eq!(s.planner.paper.eta_count, example.planner.paper.eta_count);
    assert_eq!(s.planner.global, example.planner.global);
    // A short seam: the paper planner's step crosses it in 100 steps at its first speed.
    let short = from_scratch(Scenario::example_file("ur5-weld-line").unwrap())
        .replace("end = [0.45, 0.15, 0.2]", "end = [0.45, -0.13, 0.2]");
    let s = scenario(&short);
    assert!(
        (s.planner.paper.dt - 0.02 / (100.0 * 0.5)).abs() < 1e-15,
        "{}",
        s.planner.paper.dt
    );
    // The same from JSON.
    let json = scenario(&from_scratch(Scenario::example_file("ur5-weld-line").unwrap())).to_json_string();
    let mut doc: serde_json::Value = serde_json::from_str(&json).unwrap();
    doc["planner"] = serde_json::json!({ "elbow": "positive" });
    let s = Scenario::from_json_str(&doc.to_string(), "test.json").unwrap();
    assert_eq!(s.planner, example.planner);
    // A planar scenario (the paper example writes no [planner]) keeps the planar defaults.
    let planar = Scenario::example("paper").unwrap();
    assert_eq!(planar.planner, redplan_core::scenario::PlannerSettings::default());
}
