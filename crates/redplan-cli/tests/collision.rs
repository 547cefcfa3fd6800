//! `[collision]` end to end: a certified plan around an obstacle, exit 1 naming an obstacle on
//! the path, exit 2 naming a bad field.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{TempDir, TempFile, redplan};

/// The paper's scenario with `collision` appended.
fn scenario(collision: &str) -> String {
    let base = redplan(&["scenario"]);
    assert_eq!(base.code, 0, "{}", base.stderr);
    format!("{}\n{collision}", base.stdout)
}

const POST: &str = r#"
[collision]
clearance = 0.002
link_radius = 0.004

[[collision.obstacles]]
name = "post"
shape = "circle"
position = [0.295, 0.03]
radius = 0.008
"#;

#[test]
fn a_plan_around_a_post_reports_its_clearance() {
    let file = TempFile::new("post.toml", &scenario(POST));
    let dir = TempDir::new("post");
    let out = dir.join("plan.json");
    let run = redplan(&[
        "plan",
        "-q",
        "--planner",
        "fixed",
        "--bound-budget",
        "0",
        "--out",
        &out,
        file.arg(),
    ]);
    run.assert_exit(0, &[]);
    assert!(run.stdout.contains("clearance"), "{}", run.stdout);
    let plan: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let c = &plan["certificate"];
    assert_eq!(c["ok"], true);
    assert!(c["min_clearance"].as_f64().unwrap() >= 0.002, "{c}");
    assert!(c["proven_clearance"].as_f64().unwrap() >= 0.002, "{c}");
    assert_eq!(c["closest_pair"][1], "post");
    // The plan file reads back, collision section and all.
    redplan(&["verify", "--replay-step", "1e-4", "--replay-substeps", "1", &out]).assert_exit(0, &[]);
}

#[test]
fn an_obstacle_on_the_path_exits_1_naming_it_and_where() {
    let text = scenario(
        r#"
[collision]
clearance = 0.001

[[collision.obstacles]]
name = "clamp"
shape = "box"
position = [0.25, -0.005]
size = [0.002, 0.002]
angle = 0.3
"#,
    );
    let file = TempFile::new("clamp.toml", &text);
    redplan(&["plan", "-q", "--bound-budget", "0", file.arg()]).assert_exit(
        1,
        &[
            "obstacle 'clamp'",
            "at s = ",
            "every orientation",
            "link 'link 3'",
        ],
    );
}

#[test]
fn bad_collision_input_exits_2_naming_the_field() {
    let cases = [
        (
            POST.replace("[0.295, 0.03]", "[nan, 0.03]"),
            "collision.obstacles[0].position[0]",
        ),
        (
            POST.replace("clearance = 0.002", "clearance = -0.002"),
            "collision.clearance",
        ),
        (
            POST.replace("radius = 0.008", "radius = 0.0"),
            "collision.obstacles[0].radius",
        ),
        (
            POST.replace("link_radius = 0.004", "link_radius = inf"),
            "collision.link_radius",
        ),
        (
            POST.replace(
                "shape = \"circle\"",
                "shape = \"mesh\"\nfile = \"no-such-part.stl\"",
            ),
            "collision.obstacles[0].file",
        ),
        (
            POST.replace("shape = \"circle\"", "shape = \"sphere\""),
            "collision.obstacles[0].shape",
        ),
        (
            format!(
                "{POST}\n[[collision.obstacles]]\nname = \"post\"\nshape = \"circle\"\nposition = [0.1, 0.1]\nradius = 0.01\n"
            ),
            "collision.obstacles[1].name",
        ),
        (
            "[collision]\nexclude = [[\"link 1\", \"link 9\"]]\n".to_string(),
            "collision.exclude[0]",
        ),
        (
            format!(
                "{POST}\n[[collision.obstacles]]\nname = \"wall\"\nshape = \"half_plane\"\nposition = [0.0, -0.3]\nnormal = [0.0, 1.0]\n"
            )
            .replace("link_radius = 0.004", "link_radius = 0.004\nexclude = [[\"post\", \"wall\"]]"),
            "collision.exclude[0]",
        ),
    ];
    for (collision, field) in cases {
        let file = TempFile::new("bad.toml", &scenario(&collision));
        redplan(&["scenario", "--check", file.arg()]).assert_exit(2, &[field]);
        redplan(&["plan", "-q", "--bound-budget", "0", file.arg()]).assert_exit(2, &[field]);
    }
}
