//! `[run] start` and `end`: a plan from a given joint configuration and back, what its export
//! starts from, and the inputs it refuses.
#![allow(clippy::panic, clippy::expect_used, clippy::unwrap_used)]

mod common;

use common::{TempFile, redplan};

fn example(name: &str) -> String {
    std::fs::read_to_string(format!(
        "{}/../../examples/scenarios/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .expect("the example exists")
}

/// An example with `lines` added to its `[run]` table (which it has, with `ends = "rest"`).
fn with_run(name: &str, lines: &str) -> String {
    let text = example(name);
    assert!(text.contains("\n[run]\nends = \"rest\"\n"));
    text.replace(
        "\n[run]\nends = \"rest\"\n",
        &format!("\n[run]\nends = \"rest\"\n{lines}\n"),
    )
}

#[test]
fn a_bad_start_or_end_exits_2_naming_the_field() {
    let home = "[0.0, -1.57, 1.57, -1.57, -1.57, 0.0]";
    for (name, lines, field, words) in [
        ("paper-cell", "start = [0.0, 1.0]", "run.start", "3 values, not 2"),
        ("paper-cell", "end = [0.0, nan, 1.0]", "run.end[1]", "finite"),
        (
            "ur5-weld-cell",
            "start = [7.0, -1.57, 1.57, -1.57, -1.57, 0.0]",
            "run.start",
            "joint 1 at 7.0000 is outside its position limits",
        ),
        // The arm stretched towards the post runs its second link through it.
        (
            "paper-cell",
            "start = [0.1012, 0.0, 0.0]",
            "run.start",
            "obstacle 'post'",
        ),
    ] {
        let file = TempFile::new("transfer.toml", &with_run(name, lines));
        redplan(&["scenario", "--check", file.arg()]).assert_exit(2, &[field, words]);
        redplan(&["plan", file.arg(), "-q"]).assert_exit(2, &[field, words]);
    }
    // A transfer is timed against the nominal model.
    let boxed = with_run("paper-cell", "start = [0.0, -1.2, 2.0]")
        + "\n[planner.model_error]\nmass = 0.05\ncom = 0.0\ninertia = 0.0\n";
    let file = TempFile::new("boxed.toml", &boxed);
    redplan(&["plan", file.arg(), "-q"]).assert_exit(2, &["run.start", "nominal model"]);
    // The flags name themselves.
    let cell = TempFile::new("cell.toml", &example("paper-cell"));
    redplan(&["plan", cell.arg(), "-q", "--start", "0,1"]).assert_exit(2, &["--start", "3 values"]);
    redplan(&["plan", cell.arg(), "-q", "--end=-0.3,nan,1"]).assert_exit(2, &["--end", "finite"]);
    // Only from rest to rest.
    let seam = example("ur5-weld-cell").replace("ends = \"rest\"", &format!("ends = \"seam\"\nend = {home}"));
    let file = TempFile::new("transfer.toml", &seam);
    redplan(&["scenario", "--check", file.arg()]).assert_exit(2, &["run.end", "rest"]);
}

#[test]
fn a_transfer_through_an_obstacle_exits_1_naming_it() {
    // The run-in starts near q = [0.44, -1.66, 2.33]; from joint 1 at -0.8 the hand sweeps
    // through a pillar placed between.
    let text = with_run("paper-cell", "start = [-0.8, -1.655, 2.334]")
        + "\n[[collision.obstacles]]\nname = \"pillar\"\nshape = \"circle\"\nposition = [0.219, -0.12]\nradius = 0.01\n";
    let file = TempFile::new("pillar.toml", &text);
    redplan(&["scenario", "--check", file.arg()]).assert_exit(0, &[]);
    redplan(&["plan", file.arg(), "-q", "--bound-budget", "0"])
        .assert_exit(1, &["transfer from run.start", "obstacle 'pillar'", "of the way"]);
}

#[test]
fn a_plan_from_home_exports_from_home_at_rest() {
    let file = TempFile::new("home.toml", &with_run("paper-cell", "start = [0.0, -1.2, 2.0]"));
    let out = TempFile::new("home.json", "");
    // The scenario's start, the flag's end.
    let run = redplan(&[
        "plan",
        file.arg(),
        "-q",
        "--bound-budget",
        "0",
        "--end=-0.3,-1.4,2.2",
        "--out",
        out.arg(),
    ]);
    run.assert_exit(0, &[]);
    assert!(
        run.stdout.contains("transfer from run.start t = 0.000000 to")
            && run.stdout.contains("transfer to run.end"),
        "{}",
        run.stdout
    );
    let plan: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out.0).unwrap()).unwrap();
    let transfer = &plan["run"]["transfer_in"];
    let seam = &plan["run"]["seam_interval"];
    assert!(transfer[1].as_f64().unwrap() > 0.0 && seam[0].as_f64() > transfer[1].as_f64());
    assert!(plan["run"]["transfer_out"][0].as_f64().unwrap() > seam[1].as_f64().unwrap());
    // The export starts at t = 0 at run.start and ends at run.end, at rest.
    let csv = TempFile::new("home.csv", "");
    redplan(&["export", out.arg(), "--format", "csv", "--out", csv.arg()]).assert_exit(0, &[]);
    let text = std::fs::read_to_string(&csv.0).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with('t'))
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let (first, last) = (&rows[0], rows.last().unwrap());
    assert_eq!(first[..7], [0.0, 0.0, -1.2, 2.0, 0.0, 0.0, 0.0]);
    for (x, want) in last[1..7].iter().zip([-0.3, -1.4, 2.2, 0.0, 0.0, 0.0]) {
        assert!((x - want).abs() < 1e-12, "{last:?}");
    }
}
