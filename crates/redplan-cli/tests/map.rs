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
        Some("ix,iy,k,x_m,y_m,angle_rad,status,speed_m_s,elbow,reason,row_fnv1a64")
    );
    lines
        .map(|line| {
            let (body, seal) = line.rsplit_once(',').unwrap();
            assert_eq!(seal.len(), 16, "{line}");
            let f: Vec<&str> = body.splitn(10, ',').collect();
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

/// 64-bit FNV-1a, the map CSV's fingerprint, to forge rows the way a careful editor could.
fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// A map CSV cut into its header (the `#` lines and the column line, each with its newline) and
/// its data lines.
fn split_csv(csv: &str) -> (String, Vec<String>) {
    let lines: Vec<&str> = csv.lines().collect();
    let header = lines.iter().take_while(|l| l.starts_with('#')).count() + 1;
    (
        lines[..header].iter().map(|l| format!("{l}\n")).collect(),
        lines[header..].iter().map(|l| l.to_string()).collect(),
    )
}

/// `line` with its speed set to `speed` and a fingerprint that matches, as `redplan` writes it.
fn forged(header: &str, line: &str, speed: &str) -> String {
    let (body, _) = line.rsplit_once(',').unwrap();
    let mut fields: Vec<&str> = body.split(',').collect();
    fields[7] = speed;
    let body = fields.join(",");
    format!("{body},{:016x}", fnv1a64(format!("{header}{body}").as_bytes()))
}

/// The speed of a data line.
fn speed_of(line: &str) -> Option<f64> {
    line.split(',').nth(7).and_then(|v| v.parse().ok())
}

#[test]
fn an_interrupted_map_continues_from_its_csv_without_planning_again() {
    let (_dir, scenario, out, _) = tiny_map("resume");
    let csv = format!("{out}/map.csv");
    let full = read(&csv);
    let (header, lines) = split_csv(&full);
    // An interruption: the header, the first three rows (one with a speed lowered to a marker no
    // planner gives, with a fingerprint that matches) and half of the fourth row.
    let certified = (0..3)
        .find(|&k| lines[k].contains(",certified,"))
        .expect("a certified row among the first three");
    let marked = forged(&header, &lines[certified], "0.123");
    let mut kept: Vec<String> = lines[..3].to_vec();
    kept[certified] = marked.clone();
    let text = format!("{header}{}\n{}", kept.join("\n"), &lines[3][..10]);
    std::fs::write(&csv, text).unwrap();

    let run = map(&scenario, &out, &TINY, &[]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stdout.contains("for 3 placements"), "{}", run.stdout);
    assert!(
        run.stdout
            .contains("(3 from the CSV, the fastest of them planned again to check it)"),
        "{}",
        run.stdout
    );
    // The rows kept were not planned again (the marker, slower than the fastest, survives); the
    // others are as before.
    let resumed = read(&csv);
    assert_eq!(resumed, full.replace(&lines[certified], &marked));
    // A complete map run again plans nothing but its fastest row, to check it.
    let run = map(&scenario, &out, &TINY, &[]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stdout.contains("for 0 placements"), "{}", run.stdout);
    assert!(run.stdout.contains("planned again to check it"), "{}", run.stdout);
    assert_eq!(read(&csv), resumed);
}

#[test]
fn a_resumed_map_refuses_an_edited_speed_and_a_forged_fastest_row() {
    let (_dir, scenario, out, _) = tiny_map("edited");
    let csv = format!("{out}/map.csv");
    let full = read(&csv);
    let (header, lines) = split_csv(&full);
    let header_lines = header.lines().count();
    let fastest = (0..lines.len())
        .filter(|&k| speed_of(&lines[k]).is_some())
        .fold(None, |best: Option<usize>, k| match best {
            Some(b) if speed_of(&lines[b]) >= speed_of(&lines[k]) => best,
            _ => Some(k),
        })
        .unwrap();
    let line = header_lines + fastest + 1;
    let speed = speed_of(&lines[fastest]).unwrap();

    // Edited by hand: 99 m/s would be the best, but the row's fingerprint no longer matches.
    let edited = full.replace(
        &lines[fastest],
        &lines[fastest].replace(&format!(",{speed},"), ",99,"),
    );
    assert_ne!(edited, full);
    std::fs::write(&csv, &edited).unwrap();
    let run = map(&scenario, &out, &TINY, &[]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(
        run.stderr
            .contains(&format!("{csv}: line {line}: the row of placement (0, ")),
        "{}",
        run.stderr
    );
    assert!(
        run.stderr.contains("does not match its row_fnv1a64 ")
            && run.stderr.contains("it was edited, or written for another map"),
        "{}",
        run.stderr
    );
    assert!(
        run.stderr.contains("delete the file to start over"),
        "{}",
        run.stderr
    );
    assert!(!run.stdout.contains("best"), "{}", run.stdout);
    assert_eq!(read(&csv), edited);

    // Forged with a fingerprint that matches: the fastest row is planned again before the map
    // reports it, and it is not what the file says.
    let faked = full.replace(&lines[fastest], &forged(&header, &lines[fastest], "99"));
    std::fs::write(&csv, &faked).unwrap();
    let run = map(&scenario, &out, &TINY, &[]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(
        run.stderr.contains(&format!(
            "{csv}: line {line}: its certified speed 99 m/s at placement (0, "
        )) && run.stderr.contains(&format!(
            "the fastest of the file, is not what planning the placement again gives (certified at {speed} m/s"
        )),
        "{}",
        run.stderr
    );
    assert!(
        run.stderr.contains("written by another build of redplan"),
        "{}",
        run.stderr
    );
    assert!(!run.stdout.contains("99"), "{}", run.stdout);
    assert_eq!(read(&csv), faked);

    // Untouched, it resumes to the same bytes.
    std::fs::write(&csv, &full).unwrap();
    let run = map(&scenario, &out, &TINY, &[]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_eq!(read(&csv), full);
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
    assert!(run.stderr.contains("redplan map v2"), "{}", run.stderr);
    // A map of another version of the format.
    std::fs::write(Path::new(&stray).join("map.csv"), before.replacen("v2", "v1", 1)).unwrap();
    let run = map(&scenario, &stray, &TINY, &[]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(
        run.stderr
            .contains("it is a map of another version of the format (\"# redplan map v1\""),
        "{}",
        run.stderr
    );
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

#[test]
fn an_out_dir_that_cannot_be_created_exits_3_naming_it() {
    let dir = TempDir::new("out-dir");
    let file = dir.join("plain");
    std::fs::write(&file, "").unwrap();
    let grid = ["--x", "0.2:0.3:2", "--y", "0:0.1:2"];
    // Under a regular file, and the regular file itself.
    for out in [format!("{file}/map"), file.clone()] {
        let run = redplan(&[&["map", "--planner", "fixed", "--out-dir", &out, "-q"][..], &grid].concat());
        assert_eq!(run.code, 3, "{out}: {}", run.stderr);
        assert!(
            run.stderr
                .contains(&format!("--out-dir {out}: cannot write {out}")),
            "{}",
            run.stderr
        );
    }
    // Under a read-only directory: unless the tests run with the rights to write there anyway.
    use std::os::unix::fs::PermissionsExt;
    let locked = dir.join("locked");
    std::fs::create_dir(&locked).unwrap();
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o555)).unwrap();
    if std::fs::create_dir(Path::new(&locked).join("probe")).is_err() {
        let out = format!("{locked}/map");
        let run = redplan(&[&["map", "--planner", "fixed", "--out-dir", &out, "-q"][..], &grid].concat());
        assert_eq!(run.code, 3, "{}", run.stderr);
        assert!(run.stderr.contains(&format!("--out-dir {out}")), "{}", run.stderr);
    }
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o755)).unwrap();
}

#[test]
fn a_spatial_scenario_is_refused_saying_maps_are_of_planar_arms() {
    let dir = TempDir::new("spatial");
    let example = redplan(&["scenario", "--example", "ur5-weld-line"]);
    assert_eq!(example.code, 0, "{}", example.stderr);
    let scenario = dir.join("ur5.toml");
    std::fs::write(&scenario, example.stdout).unwrap();
    let out = dir.join("out");
    let run = map(&scenario, &out, &TINY, &[]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(
        run.stderr.contains(
            "arm.urdf: a map places a planar path over a grid of the plane of a planar arm's base; \
             maps of spatial (URDF) arms are not supported"
        ),
        "{}",
        run.stderr
    );
    assert!(!run.stderr.contains("needs a spatial arm"), "{}", run.stderr);
    assert!(!Path::new(&out).exists());
}

/// Damaged or foreign `map.csv` files of the tiny map: each is refused with exit 2, the file and
/// the reason named, before anything is planned, and is left as it is.
#[test]
fn damaged_map_files_exit_2_naming_the_file() {
    let (dir, scenario, out, _) = tiny_map("damaged");
    let full = read(&format!("{out}/map.csv"));
    let (header, lines) = split_csv(&full);
    let n = header.lines().count();
    let huge = "9".repeat(400);
    let first = &lines[0];
    let edit = |from: &str, to: &str| full.replacen(from, to, 1);
    let cases: Vec<(String, String)> = vec![
        (String::new(), "does not start with".into()),
        (full[..5].to_string(), "does not start with".into()),
        (
            header[..header.find("# planner").unwrap()].to_string(),
            "its header has no \"planner\" line".into(),
        ),
        (header.replace(",row_fnv1a64", ""), "its columns are not".into()),
        (
            "\u{0}\u{1}garbage\n\u{ff}\n".repeat(50),
            "does not start with".into(),
        ),
        (
            edit("# redplan map v2", "# redplan map v9"),
            "another version of the format".into(),
        ),
        (
            edit("# x: 0.2:0.6:2", "# x: 0.2:0.6:3"),
            "--x 0.2:0.6:3, not 0.2:0.6:2".into(),
        ),
        (
            edit("# x: 0.2:0.6:2", &format!("# x: {huge}")),
            "not 0.2:0.6:2".into(),
        ),
        (edit("# planner: fixed", "# planner: "), "planner".into()),
        (
            full.clone() + "garbage\n",
            format!("line {}: 1 fields, expected 11", n + lines.len() + 1),
        ),
        (
            full.clone() + first + "\n",
            format!("line {}: placement (0, 0, 0) is there twice", n + lines.len() + 1),
        ),
        (
            edit(&format!("{first}\n"), &format!("{huge}{first}\n")),
            format!("line {}: ix = \"9999", n + 1),
        ),
        (
            edit(&format!("{first}\n"), &format!("1{first}\n")),
            "ix = \"10\" is not an index below 2".into(),
        ),
        (
            edit(",0.2,-0.2,", ",0.2,-1e308,"),
            "y_m = \"-1e308\" is not the grid's value -0.2".into(),
        ),
        (
            edit(",certified,", ",certified?,"),
            "status = \"certified?\"".into(),
        ),
        (
            edit(",positive,", ",sideways,").replace(",negative,", ",sideways,"),
            "elbow = \"sideways\"".into(),
        ),
        (
            full.replace(&format!(",{},", lines[0].split(',').nth(7).unwrap()), ",NaN,"),
            "speed_m_s = \"NaN\" is not a positive speed".into(),
        ),
        (
            full.replace(
                &format!(",{},", lines[0].split(',').nth(7).unwrap()),
                &format!(",1{huge},"),
            ),
            "speed_m_s = \"19999".into(),
        ),
        (
            full.replace(&format!(",{},", lines[0].split(',').nth(7).unwrap()), ",1e300,"),
            "does not match its row_fnv1a64".into(),
        ),
        (
            edit(",unreachable,", ",no_motion,"),
            "does not match its row_fnv1a64".into(),
        ),
        (
            edit("is out of the arm's reach", "is within reach"),
            "does not match its row_fnv1a64".into(),
        ),
    ];
    for (k, (text, words)) in cases.iter().enumerate() {
        let case = dir.join(&format!("case{k}"));
        std::fs::create_dir_all(&case).unwrap();
        let csv = format!("{case}/map.csv");
        std::fs::write(&csv, text).unwrap();
        let run = map(&scenario, &case, &TINY, &[]);
        assert_eq!(run.code, 2, "case {k} ({words}): {}", run.stderr);
        assert!(
            run.stderr.contains(&format!("{csv}: ")),
            "case {k}: {}",
            run.stderr
        );
        assert!(
            run.stderr.contains(words.as_str()),
            "case {k} ({words}): {}",
            run.stderr
        );
        // Messages stay short, whatever the file holds.
        assert!(run.stderr.len() < 600, "case {k}: {} bytes", run.stderr.len());
        assert_eq!(&read(&csv), text, "case {k}");
    }
    // A directory where the CSV would be: bad input too.
    let case = dir.join("a-directory");
    std::fs::create_dir_all(format!("{case}/map.csv")).unwrap();
    let run = map(&scenario, &case, &TINY, &[]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(run.stderr.contains("map.csv: a directory"), "{}", run.stderr);
}

#[test]
fn extreme_grid_options_exit_2_naming_the_option() {
    let dir = TempDir::new("extreme");
    let out = dir.join("out");
    let huge = format!("1{}", "0".repeat(400));
    for (grid, option, words) in [
        (
            ["--x", "0:1:-3", "--y", "0:1:2"],
            "--x",
            "N = \"-3\" is not a whole number",
        ),
        (
            ["--x", "0:1:1e3", "--y", "0:1:2"],
            "--x",
            "N = \"1e3\" is not a whole number",
        ),
        (
            ["--x", "0:1:99999999999999999999999", "--y", "0:1:2"],
            "--x",
            "not a whole number",
        ),
        (
            ["--x", "0:1:2", "--y", "-nan:1:2"],
            "--y",
            "must be a finite number",
        ),
        (
            ["--x", &format!("0:{huge}:2"), "--y", "0:1:2"],
            "--x",
            "MAX = 1000000000000000000000000000000000000000... must be a finite number",
        ),
        (["--x", "0:1:2", "--y", "-1e308:-1e307:2"], "--y", "is not"),
        (
            ["--x", "0:1:2", "--y", "1::2"],
            "--y",
            "MAX = \"\" is not a number",
        ),
        (["--x", "0:1:2:3", "--y", "0:1:2"], "--x", "expected MIN:MAX:N"),
    ] {
        let run = redplan(&[&["map", "--out-dir", &out, "-q"][..], &grid].concat());
        if grid[3] == "-1e308:-1e307:2" {
            // A valid, far grid: every placement out of reach, exit 1.
            assert_eq!(run.code, 1, "{grid:?}: {}", run.stderr);
            continue;
        }
        assert_eq!(run.code, 2, "{grid:?}: {}", run.stderr);
        assert!(run.stderr.contains(option), "{grid:?}: {}", run.stderr);
        assert!(run.stderr.contains(words), "{grid:?}: {}", run.stderr);
    }
    for (k, words) in [
        ("-1", "\"-1\" is not a whole number of rotations"),
        ("1e400", "not a whole number"),
        ("nan", "not a whole number"),
    ] {
        let rotations = format!("--rotations={k}");
        let run = redplan(&[
            "map",
            "--out-dir",
            &out,
            "-q",
            "--x",
            "0:1:2",
            "--y",
            "0:1:2",
            &rotations,
        ]);
        assert_eq!(run.code, 2, "{k}: {}", run.stderr);
        assert!(
            run.stderr.contains("--rotations") && run.stderr.contains(words),
            "{k}: {}",
            run.stderr
        );
    }
}
