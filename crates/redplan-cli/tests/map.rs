//! `redplan map`: a tiny grid (CSV rows, heat map, the symmetries of an arm in a horizontal
//! plane), the same CSV for any thread count, resumption from an interrupted CSV, a CSV of another
//! map refused, and bad grid specs refused with exit 2 naming the option.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::collections::HashMap;
use std::path::Path;

use common::{Run, TempDir, redplan};

/// The default scenario with a light fixed-orientation baseline: 72 orientations, a grid that
/// maps onto itself under eta -> -eta and eta -> eta + pi/2.
fn light_scenario(dir: &TempDir) -> String {
    let run = redplan(&["scenario"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let mut text = run.stdout;
    // The global planner on a coarse grid with a short refinement, for the same reason.
    for (from, to) in [
        ("eta_count = 360", "eta_count = 72"),
        ("samples = 400", "samples = 200"),
        ("stages = 24", "stages = 12"),
        ("eta_cells = 64", "eta_cells = 24"),
        ("deta_cells = 41", "deta_cells = 15"),
        ("controls = 7", "controls = 5"),
        ("refine_iterations = 80", "refine_iterations = 5"),
        ("refine_subdivisions = 32", "refine_subdivisions = 4"),
        ("include_other_planners = true", "include_other_planners = false"),
        ("candidates = 2", "candidates = 1"),
    ] {
        assert!(text.contains(from), "{from}");
        text = text.replace(from, to);
    }
    let file = dir.join("light.toml");
    std::fs::write(&file, text).unwrap();
    file
}

fn map(scenario: &str, out: &str, grid: &[&str], extra: &[&str]) -> Run {
    map_with("fixed", scenario, out, grid, extra)
}

fn map_with(planner: &str, scenario: &str, out: &str, grid: &[&str], extra: &[&str]) -> Run {
    let mut args = vec!["map", scenario, "--planner", planner, "--out-dir", out, "-q"];
    args.extend_from_slice(grid);
    args.extend_from_slice(extra);
    redplan(&args)
}

/// The data rows of a map CSV, keyed by (ix, iy, k): (x, y, status, speed, reason).
type Rows = HashMap<(usize, usize, usize), (f64, f64, String, Option<f64>, String)>;

fn rows(csv: &str) -> Rows {
    let mut lines = csv.lines().skip_while(|l| l.starts_with('#'));
    assert_eq!(
        lines.next(),
        Some("ix,iy,k,x_m,y_m,angle_rad,status,speed_m_s,elbow,reason")
    );
    lines
        .map(|line| {
            let f: Vec<&str> = line.splitn(10, ',').collect();
            assert_eq!(f.len(), 10, "{line}");
            (
                (
                    f[0].parse().unwrap(),
                    f[1].parse().unwrap(),
                    f[2].parse().unwrap(),
                ),
                (
                    f[3].parse().unwrap(),
                    f[4].parse().unwrap(),
                    f[6].to_string(),
                    (!f[7].is_empty()).then(|| f[7].parse().unwrap()),
                    f[9].to_string(),
                ),
            )
        })
        .collect()
}

fn read(path: &str) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs())
}

const TINY: [&str; 3] = ["--x", "0.2:0.6:2", "--y=-0.2:0.2:3"];

/// A fresh directory `name` with the light scenario, and the tiny map of it run to `dir/out`:
/// the directory, the scenario file, the output directory and the run, which must succeed.
fn tiny_map(name: &str) -> (TempDir, String, String, Run) {
    let dir = TempDir::new(name);
    let scenario = light_scenario(&dir);
    let out = dir.join("out");
    let run = map(&scenario, &out, &TINY, &[]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    (dir, scenario, out, run)
}

#[test]
fn a_tiny_map_plans_the_reachable_placements_and_records_the_others() {
    let (dir, scenario, out, run) = tiny_map("tiny");
    assert!(
        run.stdout.contains("2 x 3 x 1 placements, fixed planner"),
        "{}",
        run.stdout
    );
    assert!(run.stdout.contains("time "), "{}", run.stdout);
    let csv = read(&format!("{out}/map.csv"));
    let rows = rows(&csv);
    assert_eq!(rows.len(), 6);
    for ((ix, iy, _), (x, y, status, speed, reason)) in &rows {
        assert_eq!(*x, [0.2, 0.6][*ix]);
        assert_eq!(*y, [-0.2, 0.0, 0.2][*iy]);
        if *ix == 1 {
            // 0.6 m from the base: beyond the 0.4 m arm. A row with the reason, not an error.
            assert_eq!(status, "unreachable");
            assert!(speed.is_none());
            assert!(reason.contains("out of the arm's reach"), "{reason}");
        } else {
            assert_eq!(status, "certified", "{reason}");
            assert!(speed.unwrap() > 0.1, "{speed:?}");
        }
    }
    // At a constant orientation the last link only translates with the hand, so its joint's
    // torque is m3 c3 times the hand's acceleration across the link, which on a circle turns
    // through every direction at v^2 / r: wherever the circle is, v = sqrt(limit3 r / (m3 c3))
    // (0.1 N m, 5 mm, 0.05 kg, 0.025 m), to the certificate's tolerance.
    let want = (0.1_f64 * 0.005 / (0.05 * 0.025)).sqrt();
    for iy in 0..3 {
        let v = rows[&(0, iy, 0)].3.unwrap();
        assert!(
            v > want * (1.0 - 1e-3) && v < want * (1.0 + 1e-3),
            "{v} vs {want}"
        );
    }
    let speed = |iy| rows[&(0, iy, 0)].3.unwrap();
    // Each placement's speed is the plan of the moved scenario.
    let moved = dir.join("moved.toml");
    std::fs::write(
        &moved,
        read(&scenario).replace(
            "center = [\n    0.25,\n    0.0,\n]",
            "center = [\n    0.2,\n    0.2,\n]",
        ),
    )
    .unwrap();
    assert!(read(&moved).contains("    0.2,\n    0.2,"), "{}", read(&moved));
    let json = dir.join("plan.json");
    let run = redplan(&["plan", &moved, "--planner", "fixed", "-q", "--out", &json]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let plan: serde_json::Value = serde_json::from_str(&read(&json)).unwrap();
    let want = plan["speed"].as_f64().unwrap();
    assert!(close(speed(2), want), "map {} vs plan {want}", speed(2));
    // The heat map marks the best placement.
    let svg = read(&format!("{out}/map.svg"));
    assert!(svg.starts_with("<svg"), "{}", &svg[..100.min(svg.len())]);
    let best = (0..3).map(speed).fold(0.0, f64::max);
    assert!(svg.contains(&format!("best {best:.3} m/s")), "no best mark");
}

#[test]
fn rotations_turn_the_path_and_a_turn_about_the_base_keeps_the_speed() {
    let dir = TempDir::new("rotations");
    // A 6 cm line: unlike a circle's, its speed at a constant orientation depends on its
    // direction.
    let text = read(&light_scenario(&dir));
    let (head, rest) = text.split_once("[path]").unwrap();
    let tail = &rest[rest.find("[planner]").unwrap()..];
    let scenario = dir.join("line.toml");
    std::fs::write(
        &scenario,
        format!("{head}[path]\nkind = \"line\"\nstart = [0.22, 0.0]\nend = [0.28, 0.0]\n\n{tail}"),
    )
    .unwrap();
    let out = dir.join("out");
    let run = map(
        &scenario,
        &out,
        &["--x", "0:0.2:2", "--y=-0.2:0:2"],
        &["--rotations", "4"],
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let rows = rows(&read(&format!("{out}/map.csv")));
    assert_eq!(rows.len(), 16);
    let at = |ix, iy, k| {
        rows[&(ix, iy, k)]
            .3
            .unwrap_or_else(|| panic!("{:?}", rows[&(ix, iy, k)]))
    };
    // At (0.2, 0) the line turned by pi/2 k about its midpoint is the line at (0, -0.2) turned by
    // pi/2 (k - 1), turned by pi/2 about the base. In a horizontal plane that turn changes no
    // torque, nor the speed.
    for k in 0..4 {
        let (here, there) = (at(1, 1, k), at(0, 0, (k + 3) % 4));
        assert!(close(here, there), "k = {k}: {here} vs {there}");
    }
    // Turned by pi, the line is run backwards: the same torques (no gravity; the velocity terms
    // are quadratic in the rates), the same speed. Turned by pi/2, along the radius instead of
    // across it: another speed, so the rotation did turn the path.
    assert!(
        close(at(1, 1, 0), at(1, 1, 2)),
        "{} vs {}",
        at(1, 1, 0),
        at(1, 1, 2)
    );
    assert!(
        close(at(1, 1, 1), at(1, 1, 3)),
        "{} vs {}",
        at(1, 1, 1),
        at(1, 1, 3)
    );
    assert!(
        !close(at(1, 1, 0), at(1, 1, 1)),
        "{} vs {}",
        at(1, 1, 0),
        at(1, 1, 1)
    );
}

#[test]
fn the_csv_is_the_same_for_one_thread_and_two() {
    let dir = TempDir::new("threads");
    let scenario = light_scenario(&dir);
    let (one, two) = (dir.join("one"), dir.join("two"));
    // The global planner, itself parallel inside each placement.
    let grid = ["--x=-0.2:0.2:3", "--y", "0.1:0.2:2"];
    let run = map_with("global", &scenario, &one, &grid, &["--threads", "1"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stdout.contains("on 1 threads"), "{}", run.stdout);
    assert!(run.stdout.contains("certified  6;"), "{}", run.stdout);
    let run = map_with("global", &scenario, &two, &grid, &["--threads", "2"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_eq!(read(&format!("{one}/map.csv")), read(&format!("{two}/map.csv")));
    assert_eq!(read(&format!("{one}/map.svg")), read(&format!("{two}/map.svg")));
}

#[test]
fn an_interrupted_map_continues_from_its_csv_without_planning_again() {
    let (_dir, scenario, out, _) = tiny_map("resume");
    let csv = format!("{out}/map.csv");
    let full = read(&csv);
    // An interruption: the header, the first three rows (one with a speed changed to a marker
    // no planner gives) and half of the fourth row.
    let lines: Vec<&str> = full.lines().collect();
    let header = lines.iter().take_while(|l| l.starts_with('#')).count() + 1;
    let kept = &lines[header..header + 3];
    let certified = kept
        .iter()
        .position(|l| l.contains(",certified,"))
        .expect("a certified row among the first three");
    let fields: Vec<&str> = kept[certified].split(',').collect();
    let marked = kept[certified].replace(&format!(",{},", fields[7]), ",0.123,");
    let mut cut: Vec<String> = lines[..header].iter().map(|l| l.to_string()).collect();
    for (k, line) in kept.iter().enumerate() {
        cut.push(if k == certified {
            marked.clone()
        } else {
            line.to_string()
        });
    }
    let mut text = cut.join("\n") + "\n";
    text.push_str(&lines[header + 3][..10]);
    std::fs::write(&csv, text).unwrap();

    let run = map(&scenario, &out, &TINY, &[]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stdout.contains("for 3 placements"), "{}", run.stdout);
    assert!(run.stdout.contains("(3 from the CSV)"), "{}", run.stdout);
    // The rows kept were not planned again (the marker survives); the others are as before.
    let resumed = read(&csv);
    assert_eq!(resumed, full.replace(kept[certified], &marked));
    // A complete map run again plans nothing.
    let run = map(&scenario, &out, &TINY, &[]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stdout.contains("for 0 placements"), "{}", run.stdout);
    assert_eq!(read(&csv), resumed);
}

#[test]
fn a_csv_of_another_map_is_refused() {
    let (dir, scenario, out, _) = tiny_map("other");
    let before = read(&format!("{out}/map.csv"));
    let run = map(&scenario, &out, &["--x", "0.2:0.6:2", "--y=-0.2:0.2:4"], &[]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(
        run.stderr.contains("--y -0.2:0.2:3, not -0.2:0.2:4"),
        "{}",
        run.stderr
    );
    assert!(run.stderr.contains("another --out-dir"), "{}", run.stderr);
    let run = map(&scenario, &out, &TINY, &["--rotations", "2"]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(run.stderr.contains("--rotations 1, not 2"), "{}", run.stderr);
    let args = ["map", &scenario, "--planner", "pinv", "--out-dir", &out, "-q"];
    let run = redplan(&[&args[..], &TINY[..]].concat());
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(
        run.stderr.contains("the fixed planner, not pinv"),
        "{}",
        run.stderr
    );
    // Another scenario: the embedded default (other baseline settings).
    let args = ["map", "--planner", "fixed", "--out-dir", &out, "-q"];
    let run = redplan(&[&args[..], &TINY[..]].concat());
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(run.stderr.contains("another scenario"), "{}", run.stderr);
    // Nothing was overwritten.
    assert_eq!(read(&format!("{out}/map.csv")), before);
    // A file that is not a map at all.
    let stray = dir.join("stray");
    std::fs::create_dir_all(&stray).unwrap();
    std::fs::write(Path::new(&stray).join("map.csv"), "a,b\n1,2\n").unwrap();
    let run = map(&scenario, &stray, &TINY, &[]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(run.stderr.contains("redplan map v1"), "{}", run.stderr);
}

#[test]
fn bad_grid_specs_exit_2_naming_the_option() {
    let dir = TempDir::new("bad");
    let out = dir.join("out");
    let cases: [(&[&str], &str, &str); 10] = [
        (&["--x", "0:0.2:0", "--y", "0:0.2:2"], "--x", "at least 1"),
        (&["--x=-1e308:1e308:3", "--y", "0:0.2:2"], "--x", "too wide"),
        (&["--x", "0.2:0.1:3", "--y", "0:0.2:2"], "--x", "below MAX"),
        (&["--x", "0.1:0.1:3", "--y", "0:0.2:2"], "--x", "below MAX"),
        (&["--x", "NaN:0.2:3", "--y", "0:0.2:2"], "--x", "finite"),
        (&["--x", "0:0.2:2", "--y", "0:inf:2"], "--y", "finite"),
        (&["--x", "0:0.2:2", "--y", "0:0.2:5000"], "--y", "cap of 1000"),
        (&["--x", "0:0.2", "--y", "0:0.2:2"], "--x", "MIN:MAX:N"),
        (
            &["--x", "0:0.2:2", "--y", "0:0.2:2", "--rotations", "0"],
            "--rotations",
            "at least 1",
        ),
        (
            &["--x", "0:0.2:2", "--y", "0:0.2:2", "--rotations", "1000"],
            "--rotations",
            "cap of 360",
        ),
    ];
    for (grid, option, words) in cases {
        let run = redplan(&[&["map", "--out-dir", &out, "-q"][..], grid].concat());
        assert_eq!(run.code, 2, "{grid:?}: {}", run.stderr);
        assert!(run.stderr.contains(option), "{grid:?}: {}", run.stderr);
        assert!(run.stderr.contains(words), "{grid:?}: {}", run.stderr);
    }
    // Too many placements in all, though each option is within its cap.
    let run = redplan(&[
        "map",
        "--out-dir",
        &out,
        "--x",
        "0:1:1000",
        "--y",
        "0:1:1000",
        "--rotations",
        "2",
    ]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(
        run.stderr.contains("--rotations") && run.stderr.contains("1000000"),
        "{}",
        run.stderr
    );
    // Nothing was written for refused grids.
    assert!(!Path::new(&out).exists());
    let help = redplan(&["map", "--help"]);
    assert_eq!(help.code, 0);
    assert!(help.stdout.contains("`global` (the default"), "{}", help.stdout);
}

#[test]
fn a_map_without_a_certified_placement_is_written_and_exits_1() {
    let dir = TempDir::new("nowhere");
    // Out of reach everywhere: a few metres away, and near the largest floats, where the
    // figure's window overflows (the plot then shows the reach alone and says why).
    for (name, grid, note) in [
        ("far", ["--x", "100:101:2", "--y", "0:1:2"], None),
        (
            "huge",
            ["--x", "1e308:1.7e308:2", "--y", "0:1:2"],
            Some("too far from the base to draw"),
        ),
    ] {
        let out = dir.join(name);
        let run = redplan(&[&["map", "--planner", "pinv", "--out-dir", &out, "-q"][..], &grid].concat());
        assert_eq!(run.code, 1, "{grid:?}: {}", run.stderr);
        assert!(
            run.stderr.contains("no placement has a certified motion"),
            "{}",
            run.stderr
        );
        assert!(
            run.stdout.contains("certified  0; no motion 0; out of reach 4"),
            "{}",
            run.stdout
        );
        let csv = rows(&read(&format!("{out}/map.csv")));
        assert_eq!(csv.len(), 4);
        assert!(csv.values().all(|r| r.2 == "unreachable"), "{csv:?}");
        let svg = read(&format!("{out}/map.svg"));
        assert!(svg.contains("no placement certified"), "{name}: no title");
        // No colour scale without a speed.
        assert!(!svg.contains("speed (m/s)"), "{name}: a colour scale");
        if let Some(note) = note {
            assert!(svg.contains(note), "{name}: {note}");
        }
    }
}
