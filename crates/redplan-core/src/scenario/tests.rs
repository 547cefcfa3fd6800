//! The scenario's parsing and validation, as a user meets them.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::f64::consts::PI;

use super::*;
use crate::planar::arm::Link;
use crate::planar::path::{Direction, Segment};

/// The default scenario's TOML with `from` replaced by `to` (which must occur exactly once).
fn edited(from: &str, to: &str) -> String {
    let text = Scenario::paper().to_toml_string();
    assert_eq!(text.matches(from).count(), 1, "`{from}` is not unique in\n{text}");
    text.replacen(from, to, 1)
}

/// The message of the error `text` gives, which must be bad input.
fn refusal(text: &str) -> String {
    match Scenario::from_toml_str(text, "test.toml") {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => {
            assert!(e.is_bad_input(), "{e} is not bad input");
            e.to_string()
        }
    }
}

fn assert_names(message: &str, words: &[&str]) {
    for w in words {
        assert!(message.contains(w), "`{w}` missing from: {message}");
    }
}

/// A scenario that uses the optional fields and the nested enums.
fn elaborate() -> Scenario {
    let mut s = Scenario::paper();
    s.name = "elaborate".into();
    s.arm.planar_mut().expect("a planar arm").gravity = 9.81;
    s.arm.planar_mut().expect("a planar arm").links[1].velocity_max = Some(12.5);
    s.arm
        .planar_mut()
        .expect("a planar arm")
        .links
        .push(Link::new(0.04, 0.02, 0.02, 2e-6, 0.05));
    s.path = PathSpec::Chain {
        segments: vec![
            Segment::Line {
                start: [0.2, 0.0],
                end: [0.25, 0.0],
            },
            Segment::Arc {
                center: [0.25, 0.01],
                radius: 0.01,
                start_angle: -PI / 2.0,
                sweep: PI,
            },
        ],
    };
    s.planner.elbow = ElbowChoice::Negative;
    s.planner.paper.propagation = Propagation::Paper;
    s.planner.paper.rv_range = [-12.25, 7.0 / 3.0];
    s
}

#[test]
fn a_cap_on_carried_successes_below_min_successes_is_refused_by_name() {
    let message = refusal(&edited("carried = 384\n", "carried = 4\n"));
    assert_names(&message, &["planner.paper.carried", "min_successes = 8"]);
    for fine in ["carried = 0\n", "carried = 8\n"] {
        let text = edited("carried = 384\n", fine);
        assert!(Scenario::from_toml_str(&text, "test.toml").is_ok(), "{fine}");
    }
}

fn rectangle() -> Scenario {
    let mut s = Scenario::paper();
    s.path = PathSpec::RoundedRectangle {
        center: [0.25, 0.02],
        width: 0.06,
        height: 0.03,
        corner_radius: 0.004,
        direction: Direction::Cw,
    };
    s.planner.periodic = true;
    s
}

/// Each test scenario written by `write` reads back equal through `read` and writes the same
/// text again; returns what was read back.
fn round_trips(write: fn(&Scenario) -> String, read: fn(&str, &str) -> Result<Scenario>) -> Vec<Scenario> {
    let mut read_back = Vec::new();
    for scenario in [Scenario::paper(), elaborate(), rectangle()] {
        let text = write(&scenario);
        let back = read(&text, "round trip").unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(back, scenario);
        assert_eq!(write(&back), text);
        read_back.push(back);
    }
    read_back
}

#[test]
fn scenarios_round_trip_through_toml() {
    round_trips(Scenario::to_toml_string, Scenario::from_toml_str);
}

#[test]
fn scenarios_round_trip_through_json() {
    for back in round_trips(Scenario::to_json_string, Scenario::from_json_str) {
        // And across the formats.
        let toml = Scenario::from_toml_str(&back.to_toml_string(), "toml").expect("toml");
        assert_eq!(toml, back);
    }
}

#[test]
fn the_default_is_the_papers_circle_and_table_one_arm() {
    let s = Scenario::paper();
    assert_eq!(s.arm, ArmSpec::Planar(Arm::paper()));
    assert_eq!(s.arm.planar().expect("a planar arm").gravity, 0.0);
    let path = s.build_path().expect("default path");
    let start = path.at(0.0).position;
    assert!((start.x - 0.255).abs() < 1e-15 && start.y.abs() < 1e-15);
    assert!(path.at(0.0).tangent.y > 0.0, "counter-clockwise");
    assert!((path.length() - 2.0 * PI * 0.005).abs() < 1e-15);
    s.validate().expect("valid");
}

#[test]
fn a_minimal_file_takes_the_defaults() {
    // Two links with symmetric torque limits, and a circle.
    let link = |length: f64, mass: f64, com: f64, inertia: f64, torque: f64| {
        format!(
            "[[arm.links]]\nlength = {length}\nmass = {mass}\ncom = {com}\ninertia = {inertia:e}\n\
             torque_min = -{torque}\ntorque_max = {torque}\n\n"
        )
    };
    let text = [
        link(0.2, 0.2, 0.1, 6.66e-4, 6.4),
        link(0.15, 0.15, 0.075, 2.81e-4, 2.7),
        "[path]\nkind = \"circle\"\ncenter = [0.25, 0.0]\nradius = 0.005\n".to_string(),
    ]
    .concat();
    let s = Scenario::from_toml_str(&text, "minimal").expect("valid");
    assert_eq!(s.planner, PlannerSettings::default());
    assert_eq!(s.name, "unnamed");
    assert_eq!(s.path, {
        let mut p = PathSpec::paper_circle();
        if let PathSpec::Circle { turns, .. } = &mut p {
            *turns = 1.0;
        }
        p
    });
}

#[test]
fn unknown_fields_are_refused_by_name() {
    for (from, to) in [
        ("[arm]\n", "[arm]\ncolour = \"red\"\n"),
        ("mass = 0.15\n", "mass = 0.15\nmasss = 0.15\n"),
        ("radius = 0.005\n", "radius = 0.005\nradiuss = 0.005\n"),
        ("dt = 0.00025\n", "dt = 0.00025\ntime_step = 0.1\n"),
        ("[planner.certificate]\n", "[planner.certificat]\n"),
    ] {
        let message = refusal(&edited(from, to));
        let unknown = to
            .trim_start_matches(from)
            .split([' ', '[', ']', '='])
            .find(|w| !w.is_empty())
            .unwrap_or_default()
            .trim()
            .to_string();
        let unknown = unknown.rsplit('.').next().unwrap_or_default().to_string();
        assert_names(&message, &["unknown field", &unknown]);
    }
}

#[test]
fn bad_values_are_refused_naming_the_field() {
    #[rustfmt::skip]
    let cases: &[(&str, &str, &[&str])] = &[
        ("mass = 0.15\n", "mass = -0.15\n", &["arm.links[1].mass", "greater than 0"]),
        ("mass = 0.2\n", "mass = 0.0\n", &["arm.links[0].mass"]),
        ("length = 0.05\n", "length = -0.05\n", &["arm.links[2].length"]),
        ("inertia = 0.00001\n", "inertia = nan\n", &["arm.links[2].inertia", "finite"]),
        ("com = 0.075\n", "com = 0.2\n", &["arm.links[1].com", "on the link"]),
        ("torque_min = -6.4\n", "torque_min = 6.4\n", &["arm.links[0].torque_min", "below 0"]),
        ("torque_min = -2.7\n", "torque_min = 3.0\n", &["arm.links[1].torque_min", "below 0"]),
        ("torque_max = 0.1\n", "torque_max = -0.2\n", &["arm.links[2].torque_max", "above 0"]),
        ("torque_max = 2.7\n", "torque_max = inf\n", &["arm.links[1].torque_max", "finite"]),
        ("gravity = 0.0\n", "gravity = nan\n", &["arm.gravity"]),
        ("gravity = 0.0\n", "gravity = -9.81\n", &["arm.gravity"]),
        ("radius = 0.005\n", "radius = 0.0\n", &["path.radius", "greater than 0"]),
        ("radius = 0.005\n", "radius = nan\n", &["path.radius"]),
        ("turns = 1.0\n", "turns = -1.0\n", &["path.turns"]),
        ("    0.25,\n", "    nan,\n", &["path.center[0]", "finite"]),
        ("start_angle = 0.0\n", "start_angle = inf\n", &["path.start_angle"]),
        ("dt = 0.00025\n", "dt = 0.0\n", &["planner.paper.dt"]),
        ("dt = 0.00025\n", "dt = nan\n", &["planner.paper.dt"]),
        ("substeps = 2\n", "substeps = 0\n", &["planner.paper.substeps"]),
        ("speed_resolution = 0.002\n", "speed_resolution = 0.5\n", &["planner.paper.speed_resolution"]),
        ("rv_range = [\n    -100.0,\n", "rv_range = [\n    200.0,\n", &["planner.paper.rv_range"]),
        ("tolerance = 0.001\n", "tolerance = -0.001\n", &["planner.certificate.tolerance"]),
        ("periodic = false\n", "periodic = true\nturns_extra = 1\n", &["turns_extra"]),
        ("torque_margin = 0.0\n", "torque_margin = 1.0\n", &["planner.torque_margin", "[0, 1)"]),
        ("torque_margin = 0.0\n", "torque_margin = -0.05\n", &["planner.torque_margin"]),
        ("torque_margin = 0.0\n", "torque_margin = nan\n", &["planner.torque_margin", "finite"]),
    ];
    for (from, to, words) in cases {
        assert_names(&refusal(&edited(from, to)), words);
    }
    #[rustfmt::skip]
    let model_errors: &[(&str, &[&str])] = &[
        ("mass = 1.5\n", &["planner.model_error.mass", "[0, 1)"]),
        ("inertia = -0.1\n", &["planner.model_error.inertia"]),
        ("payload = [0.2, 0.1]\n", &["planner.model_error.payload"]),
    ];
    for (line, words) in model_errors {
        let to = format!("torque_margin = 0.0\n\n[planner.model_error]\n{line}");
        assert_names(&refusal(&edited("torque_margin = 0.0\n", &to)), words);
    }
}

#[test]
fn a_model_error_round_trips_and_a_spatial_arm_refuses_it() {
    let mut s = Scenario::paper();
    s.planner.torque_margin = 0.05;
    s.planner.model_error = Some(crate::planar::robust::ModelError {
        payload: Some([0.0, 0.01]),
        ..crate::planar::robust::ModelError::uniform(0.05)
    });
    let back = Scenario::from_toml_str(&s.to_toml_string(), "toml").expect("valid");
    assert_eq!(back, s);
    let unknown = s.to_toml_string().replacen("com = 0.05\n", "comm = 0.05\n", 1);
    assert_names(&refusal(&unknown), &["unknown field", "comm"]);
    let mut spatial = Scenario::example("panda-circle").expect("example");
    spatial.planner.model_error = Some(crate::planar::robust::ModelError::uniform(0.05));
    let message = spatial.validate().expect_err("spatial").to_string();
    assert_names(&message, &["planner.model_error", "planar"]);
}

#[test]
fn a_path_out_of_reach_is_refused() {
    // Beyond the outer radius 0.4 m.
    let message = refusal(&edited("    0.25,\n", "    0.5,\n"));
    assert_names(&message, &["path", "out of the arm's reach"]);
    // Through the hole of an arm whose first link is longer than the others together.
    let mut s = Scenario::paper();
    s.arm.planar_mut().expect("a planar arm").links[0].length = 0.3;
    s.arm.planar_mut().expect("a planar arm").links[0].com = 0.15;
    s.path = PathSpec::Circle {
        center: [0.05, 0.0],
        radius: 0.02,
        start_angle: 0.0,
        direction: Direction::Ccw,
        turns: 1.0,
    };
    let message = s.validate().expect_err("in the hole").to_string();
    assert_names(&message, &["path", "out of the arm's reach"]);
    // A line whose ends are reachable but whose middle crosses the hole is caught too.
    let mut holed = Scenario::paper();
    holed.arm.planar_mut().expect("a planar arm").links[0].length = 0.3;
    holed.arm.planar_mut().expect("a planar arm").links[0].com = 0.15;
    holed.path = PathSpec::Line {
        start: [-0.3, 0.05],
        end: [0.3, 0.05],
    };
    let message = holed.validate().expect_err("crosses the hole").to_string();
    assert_names(&message, &["path", "out of the arm's reach"]);
    // A long path that dips into the hole (inner radius 0.1 m) for a few millimetres per turn,
    // between the points a fixed number of samples would look at.
    let circle = |center_x: f64| PathSpec::Circle {
        center: [center_x, 0.0],
        radius: 0.15,
        start_angle: PI + PI / 100.0,
        direction: Direction::Ccw,
        turns: 20.0,
    };
    // 20 turns of 0.94 m: the paper planner's default grid would keep 9 GB of controls and
    // need 5e10 torque evaluations, over the default caps; this test is about reach.
    holed.planner.budget.max_memory_mb = 1e5;
    holed.planner.budget.max_evaluations = 1e12;
    holed.path = circle(0.2501);
    holed.validate().expect("0.1001 m from the base at the closest");
    holed.path = circle(0.2499);
    let message = holed.validate().expect_err("dips into the hole").to_string();
    assert_names(&message, &["path", "out of the arm's reach"]);
}

#[test]
fn a_periodic_plan_needs_a_closed_path() {
    let mut s = Scenario::paper();
    s.planner.periodic = true;
    s.validate().expect("a circle is closed");
    s.path = PathSpec::Arc {
        center: [0.25, 0.0],
        radius: 0.005,
        start_angle: 0.0,
        sweep: 3.0,
    };
    let message = s.validate().expect_err("open").to_string();
    assert_names(&message, &["planner.periodic"]);
}

#[test]
fn malformed_text_is_a_parse_error() {
    for text in [
        edited("mass = 0.15\n", "mass = = 0.15\n"),
        edited("[path]\n", "[path\n"),
        edited("mass = 0.15\n", "mass = \"heavy\"\n"),
        edited("kind = \"circle\"\n", "kind = \"spiral\"\n"),
        String::new(),
    ] {
        match Scenario::from_toml_str(&text, "broken.toml") {
            Err(e @ Error::Parse { .. }) => {
                assert!(e.is_bad_input());
                assert!(e.to_string().starts_with("broken.toml: "), "{e}");
            }
            other => panic!("not a parse error: {other:?}\n{text}"),
        }
    }
    let e = Scenario::from_json_str("{\"arm\": ", "broken.json").expect_err("cut short");
    assert!(matches!(e, Error::Parse { .. }), "{e}");
}

#[test]
fn json_is_validated_like_toml() {
    let text = Scenario::paper()
        .to_json_string()
        .replacen("\"mass\": 0.15", "\"mass\": -0.15", 1);
    let message = Scenario::from_json_str(&text, "bad.json")
        .expect_err("negative mass")
        .to_string();
    assert_names(&message, &["arm.links[1].mass"]);
    let text = Scenario::paper().to_json_string().replacen(
        "\"radius\": 0.005",
        "\"radius\": 0.005, \"radiuss\": 1",
        1,
    );
    let message = Scenario::from_json_str(&text, "bad.json")
        .expect_err("unknown")
        .to_string();
    assert_names(&message, &["unknown field", "radiuss"]);
}

#[test]
fn files_are_read_by_extension() {
    let dir = std::env::temp_dir().join(format!("redplan-scenario-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let toml = dir.join("s.toml");
    let json = dir.join("s.json");
    std::fs::write(&toml, Scenario::paper().to_toml_string()).expect("write");
    std::fs::write(&json, Scenario::paper().to_json_string()).expect("write");
    assert_eq!(Scenario::from_file(&toml).expect("toml"), Scenario::paper());
    assert_eq!(Scenario::from_file(&json).expect("json"), Scenario::paper());
    let missing = dir.join("missing.toml");
    match Scenario::from_file(&missing) {
        Err(e @ Error::Io { .. }) => {
            assert!(e.is_bad_input());
            assert!(e.to_string().contains("missing.toml"), "{e}");
        }
        other => panic!("{other:?}"),
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn every_number_survives_the_round_trips_bit_for_bit() {
    // Awkward doubles (long mantissas, tiny and huge exponents) in a field that takes any value.
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut s = Scenario::paper();
    for _ in 0..300 {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let x = f64::from_bits(state & !(1 << 63));
        if !x.is_finite() || x <= 0.0 {
            continue;
        }
        s.planner.paper.rv_range = [-x, x];
        let json = Scenario::from_json_str(&s.to_json_string(), "json").expect("json");
        assert_eq!(
            json.planner.paper.rv_range[1].to_bits(),
            x.to_bits(),
            "json: {x:e}"
        );
        let toml = Scenario::from_toml_str(&s.to_toml_string(), "toml").expect("toml");
        assert_eq!(
            toml.planner.paper.rv_range[1].to_bits(),
            x.to_bits(),
            "toml: {x:e}"
        );
    }
}

#[test]
fn chain_segments_are_checked_field_by_field() {
    let text = elaborate().to_toml_string();
    assert_eq!(text.matches("sweep = ").count(), 1, "{text}");
    let unknown = text.replacen("sweep = ", "bulge = 1.0\nsweep = ", 1);
    assert_names(&refusal(&unknown), &["unknown field", "bulge"]);
    let flat = text.replacen("radius = 0.01\n", "radius = 0.0\n", 1);
    assert_names(&refusal(&flat), &["path.segments[1].radius"]);
    let moved = text.replacen("    0.25,\n    0.01,\n", "    0.25,\n    0.02,\n", 1);
    assert_ne!(moved, text);
    assert_names(&refusal(&moved), &["path.segments[1].start", "does not meet"]);
}
