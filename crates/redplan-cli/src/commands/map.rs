//! `redplan map`: where to put the seam. The scenario's path is placed over a grid of the
//! workspace (and turned through a number of rotations), every placement is planned, and the
//! certified speed of each (or why there is none) goes to a CSV, with a heat map as SVG.
//!
//! A placement puts the path's reference point, the centre of its bounding box as written (for a
//! circle, its centre), at (x, y) and turns the path by `angle` about it
//! ([`redplan_core::PathSpec::placed`]). Placements out of the arm's reach are rows with the
//! reason, not errors.
//!
//! The CSV is written as placements finish, so an interrupted map continues from it: rows
//! already there are not planned again. Its `#` header names the scenario (a fingerprint of its
//! JSON), the planner and the grid; a CSV of another map is refused. When the map is complete the
//! CSV is rewritten in placement order, so it is the same file for any number of threads and any
//! number of interruptions.

use std::collections::BTreeMap;
use std::fmt;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use redplan_core::planner::PlannerKind;
use redplan_core::{Elbow, Error, NoProgress, Scenario, plan};

use super::{load_scenario, write_file};
use crate::Outcome;
use crate::figures::{HeatMap, HeatMapCell, heat_map};

/// Most grid points along one axis.
pub const MAX_AXIS_POINTS: usize = 1000;
/// Most rotations.
pub const MAX_ROTATIONS: usize = 360;
/// Most placements in one map (x points times y points times rotations).
pub const MAX_PLACEMENTS: usize = 1_000_000;

/// Arguments of `redplan map`.
#[derive(Debug, Args)]
pub struct MapArgs {
    /// Scenario file (TOML, or JSON by its .json extension); the embedded default (the paper's
    /// arm and 5 mm circle) when omitted. Its path is the one placed.
    pub scenario: Option<PathBuf>,
    /// Grid of the reference point's x (m): N points from MIN to MAX (both included; N = 1 is the
    /// midpoint). MIN < MAX, 1 <= N <= 1000. Write negative values as `--x=-0.4:0.4:21` or
    /// `--x -0.4:0.4:21`.
    #[arg(long, value_name = "MIN:MAX:N", value_parser = parse_axis, allow_hyphen_values = true)]
    pub x: Axis,
    /// Grid of the reference point's y (m), as for --x.
    #[arg(long, value_name = "MIN:MAX:N", value_parser = parse_axis, allow_hyphen_values = true)]
    pub y: Axis,
    /// Rotations of the path about its reference point at each grid point: K angles 2 pi k / K,
    /// k = 0..K-1 (1 = the path as written). 1 <= K <= 360; at most 1 000 000 placements in all.
    #[arg(long, value_name = "K", default_value_t = 1, value_parser = parse_rotations)]
    pub rotations: usize,
    /// Planner of every placement: `global` (the default: resolution-complete and fast, about half
    /// a second a placement on the default scenario), `paper`, `pinv` or `fixed`.
    #[arg(long, value_name = "P", default_value = "global", value_parser = str::parse::<PlannerKind>)]
    pub planner: PlannerKind,
    /// Directory of map.csv and map.svg (created when missing). An unfinished map.csv there is
    /// continued.
    #[arg(long, value_name = "DIR", default_value = "map")]
    pub out_dir: PathBuf,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
    #[command(flatten)]
    pub threads: crate::ThreadArgs,
}

/// One axis of the grid: `n` points from `min` to `max`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axis {
    /// First value (m).
    pub min: f64,
    /// Last value (m).
    pub max: f64,
    /// Number of points.
    pub n: usize,
}

impl Axis {
    /// The i-th value: `min` at 0 and `max` at n - 1 exactly; the midpoint when n = 1.
    pub fn value(&self, i: usize) -> f64 {
        if self.n == 1 {
            return (self.min + self.max) / 2.0;
        }
        let last = (self.n - 1) as f64;
        (self.min * (last - i as f64) + self.max * i as f64) / last
    }

    /// Distance between neighbouring values (the whole range when n = 1).
    pub fn step(&self) -> f64 {
        (self.max - self.min) / (self.n.max(2) - 1) as f64
    }
}

impl fmt::Display for Axis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.min, self.max, self.n)
    }
}

/// Parses `MIN:MAX:N`; the message says which part is wrong (clap adds the option's name).
pub fn parse_axis(text: &str) -> Result<Axis, String> {
    let parts: Vec<&str> = text.split(':').collect();
    let [min, max, n] = parts[..] else {
        return Err("expected MIN:MAX:N, e.g. -0.4:0.4:21".to_string());
    };
    let number = |name: &str, s: &str| -> Result<f64, String> {
        let v: f64 = s
            .trim()
            .parse()
            .map_err(|_| format!("{name} = {s:?} is not a number"))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(format!("{name} = {s} must be a finite number"))
        }
    };
    let (min, max) = (number("MIN", min)?, number("MAX", max)?);
    let n: usize = n
        .trim()
        .parse()
        .map_err(|_| format!("N = {n:?} is not a whole number of points"))?;
    if n == 0 {
        return Err("N must be at least 1".to_string());
    }
    if n > MAX_AXIS_POINTS {
        return Err(format!(
            "N = {n} is above the cap of {MAX_AXIS_POINTS} points per axis"
        ));
    }
    if min >= max {
        return Err(format!("MIN = {min} must be below MAX = {max}"));
    }
    Ok(Axis { min, max, n })
}

fn parse_rotations(text: &str) -> Result<usize, String> {
    let k: usize = text
        .trim()
        .parse()
        .map_err(|_| format!("{text:?} is not a whole number of rotations"))?;
    if k == 0 {
        return Err("K must be at least 1 (1 = the path as written)".to_string());
    }
    if k > MAX_ROTATIONS {
        return Err(format!("K = {k} is above the cap of {MAX_ROTATIONS} rotations"));
    }
    Ok(k)
}

/// The whole grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// Reference point x values.
    pub x: Axis,
    /// Reference point y values.
    pub y: Axis,
    /// Rotations per grid point.
    pub rotations: usize,
}

/// One placement of the path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    /// Index along x.
    pub ix: usize,
    /// Index along y.
    pub iy: usize,
    /// Rotation index.
    pub k: usize,
    /// Reference point x (m).
    pub x: f64,
    /// Reference point y (m).
    pub y: f64,
    /// Rotation about the reference point (rad).
    pub angle: f64,
}

impl Grid {
    /// Number of placements.
    pub fn count(&self) -> usize {
        self.x.n * self.y.n * self.rotations
    }

    /// Placement number `index`: x fastest, then y, then the rotation.
    pub fn placement(&self, index: usize) -> Placement {
        let ix = index % self.x.n;
        let iy = (index / self.x.n) % self.y.n;
        let k = index / (self.x.n * self.y.n);
        Placement {
            ix,
            iy,
            k,
            x: self.x.value(ix),
            y: self.y.value(iy),
            angle: 2.0 * std::f64::consts::PI * k as f64 / self.rotations as f64,
        }
    }

    fn index(&self, ix: usize, iy: usize, k: usize) -> usize {
        (k * self.y.n + iy) * self.x.n + ix
    }
}

/// What planning one placement gave.
#[derive(Debug, Clone, PartialEq)]
pub enum Status {
    /// A certified motion at this speed (m/s) on this elbow branch.
    Certified {
        /// Certified speed (m/s).
        speed: f64,
        /// Elbow branch.
        elbow: Elbow,
    },
    /// Part of the placed path is out of the arm's reach.
    Unreachable(String),
    /// The planner found no motion within the torque limits.
    NoMotion(String),
}

/// One row of the map.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Where.
    pub placement: Placement,
    /// What.
    pub status: Status,
}

/// Plans one placement. Unreachable and infeasible placements are rows; any other error (bad
/// settings, an unsupported planner) is the scenario's and stops the map.
pub fn plan_placement(base: &Scenario, kind: PlannerKind, placement: Placement) -> redplan_core::Result<Row> {
    let mut scenario = base.clone();
    scenario.path = base.path.placed([placement.x, placement.y], placement.angle)?;
    let status = match plan(&scenario, kind, &NoProgress) {
        Ok(p) => Status::Certified {
            speed: p.speed,
            elbow: p.elbow,
        },
        Err(e @ Error::Unreachable { .. }) => Status::Unreachable(e.to_string()),
        Err(e @ Error::NoMotionFound { .. }) => Status::NoMotion(e.to_string()),
        Err(e) => return Err(e),
    };
    Ok(Row { placement, status })
}

// ---- The CSV --------------------------------------------------------------------------------

const CSV_NAME: &str = "map.csv";
const SVG_NAME: &str = "map.svg";
const MAGIC: &str = "# redplan map v1";
const COLUMNS: &str = "ix,iy,k,x_m,y_m,angle_rad,status,speed_m_s,elbow,reason";

/// The `#` lines that identify a map: what a resumed CSV must match.
fn identity(scenario: &Scenario, kind: PlannerKind, grid: &Grid) -> Vec<(&'static str, String)> {
    vec![
        (
            "scenario_fnv1a64",
            format!("{:016x}", fnv1a64(scenario.to_json_string().as_bytes())),
        ),
        ("planner", kind.name().to_string()),
        ("x", grid.x.to_string()),
        ("y", grid.y.to_string()),
        ("rotations", grid.rotations.to_string()),
    ]
}

/// 64-bit FNV-1a: a fingerprint that stays the same across builds and platforms (std's hasher
/// does not promise that).
fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

fn header_text(scenario: &Scenario, kind: PlannerKind, grid: &Grid) -> String {
    let mut text = format!("{MAGIC}\n");
    // The name is informative only; keep it on one line.
    let name: String = scenario
        .name
        .chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect();
    text.push_str(&format!("# scenario: {name}\n"));
    for (key, value) in identity(scenario, kind, grid) {
        text.push_str(&format!("# {key}: {value}\n"));
    }
    text.push_str(
        "# placement: the path's bounding-box centre at (x_m, y_m), turned by angle_rad about it\n",
    );
    text.push_str(COLUMNS);
    text.push('\n');
    text
}

/// Quotes a CSV field when it needs it.
fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// One CSV line (with its newline). Numbers are written so that they read back exactly.
fn row_line(row: &Row) -> String {
    let p = &row.placement;
    let (status, speed, elbow, reason) = match &row.status {
        Status::Certified { speed, elbow } => ("certified", speed.to_string(), elbow.name(), ""),
        Status::Unreachable(r) => ("unreachable", String::new(), "", r.as_str()),
        Status::NoMotion(r) => ("no_motion", String::new(), "", r.as_str()),
    };
    format!(
        "{},{},{},{},{},{},{status},{speed},{elbow},{}\n",
        p.ix,
        p.iy,
        p.k,
        p.x,
        p.y,
        p.angle,
        csv_field(&reason.replace(['\n', '\r'], " "))
    )
}

/// Splits one CSV line into fields (quotes as [`csv_field`] writes them).
fn split_csv(line: &str) -> Result<Vec<String>, String> {
    let mut fields = Vec::new();
    let mut field = String::new();
    let mut chars = line.chars().peekable();
    let mut quoted = false;
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                chars.next();
                field.push('"');
            }
            (true, '"') => quoted = false,
            (false, '"') if field.is_empty() => quoted = true,
            (false, ',') => fields.push(std::mem::take(&mut field)),
            (_, c) => field.push(c),
        }
    }
    if quoted {
        return Err("an unclosed quote".to_string());
    }
    fields.push(field);
    Ok(fields)
}

fn parse_row(grid: &Grid, line: &str) -> Result<Row, String> {
    let fields = split_csv(line)?;
    let [ix, iy, k, x, y, angle, status, speed, elbow, reason] = &fields[..] else {
        return Err(format!("{} fields, expected 10 ({COLUMNS})", fields.len()));
    };
    let index = |name: &str, s: &str, n: usize| -> Result<usize, String> {
        match s.parse::<usize>() {
            Ok(v) if v < n => Ok(v),
            _ => Err(format!("{name} = {s:?} is not an index below {n}")),
        }
    };
    let (ix, iy, k) = (
        index("ix", ix, grid.x.n)?,
        index("iy", iy, grid.y.n)?,
        index("k", k, grid.rotations)?,
    );
    let placement = grid.placement(grid.index(ix, iy, k));
    for (name, text, want) in [
        ("x_m", x, placement.x),
        ("y_m", y, placement.y),
        ("angle_rad", angle, placement.angle),
    ] {
        if text.parse::<f64>().ok() != Some(want) {
            return Err(format!("{name} = {text} is not the grid's value {want}"));
        }
    }
    let status = match status.as_str() {
        "certified" => {
            let speed: f64 = speed
                .parse()
                .map_err(|_| format!("speed_m_s = {speed:?} is not a number"))?;
            if !(speed.is_finite() && speed > 0.0) {
                return Err(format!("speed_m_s = {speed} is not a positive speed"));
            }
            let elbow = match elbow.as_str() {
                "positive" => Elbow::Positive,
                "negative" => Elbow::Negative,
                other => return Err(format!("elbow = {other:?} is not positive or negative")),
            };
            Status::Certified { speed, elbow }
        }
        "unreachable" => Status::Unreachable(reason.clone()),
        "no_motion" => Status::NoMotion(reason.clone()),
        other => {
            return Err(format!(
                "status = {other:?} is not certified, unreachable or no_motion"
            ));
        }
    };
    Ok(Row { placement, status })
}

/// The rows of an earlier run of the same map, by placement index. A last line without its
/// newline (cut by an interruption) is dropped and planned again.
fn read_existing(
    file: &Path,
    scenario: &Scenario,
    kind: PlannerKind,
    grid: &Grid,
) -> anyhow::Result<BTreeMap<usize, Row>> {
    let text = match std::fs::read_to_string(file) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(BTreeMap::new()),
        Err(e) => bail!(Error::Io {
            path: file.display().to_string(),
            message: e.to_string(),
        }),
    };
    let name = file.display();
    let refuse = |why: String| {
        anyhow::anyhow!(
            "{name}: {why}; it is not a part of this map (use another --out-dir, or delete the file to start over)"
        )
    };
    let complete = match text.rfind('\n') {
        Some(end) => &text[..=end],
        None => "",
    };
    let mut lines = complete.lines();
    if lines.next() != Some(MAGIC) {
        return Err(refuse(format!("does not start with {MAGIC:?}")));
    }
    let mut found: BTreeMap<String, String> = BTreeMap::new();
    let mut columns = None;
    for line in lines.by_ref() {
        if let Some(rest) = line.strip_prefix("# ") {
            if let Some((key, value)) = rest.split_once(": ") {
                found.insert(key.to_string(), value.to_string());
            }
        } else {
            columns = Some(line);
            break;
        }
    }
    for (key, want) in identity(scenario, kind, grid) {
        match found.get(key) {
            Some(have) if *have == want => {}
            Some(have) => {
                let what = match key {
                    "scenario_fnv1a64" => "another scenario".to_string(),
                    "planner" => format!("the {have} planner, not {want}"),
                    "rotations" => format!("--rotations {have}, not {want}"),
                    _ => format!("--{key} {have}, not {want}"),
                };
                return Err(refuse(format!("it holds a map of {what}")));
            }
            None => return Err(refuse(format!("its header has no {key:?} line"))),
        }
    }
    if columns != Some(COLUMNS) {
        return Err(refuse(format!("its columns are not {COLUMNS}")));
    }
    let mut rows = BTreeMap::new();
    let header_lines = found.len() + 3;
    for (k, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let row = parse_row(grid, line).map_err(|why| refuse(format!("line {}: {why}", header_lines + k)))?;
        let p = row.placement;
        let index = grid.index(p.ix, p.iy, p.k);
        if rows.insert(index, row).is_some() {
            return Err(refuse(format!(
                "line {}: placement ({}, {}, {}) is there twice",
                header_lines + k,
                p.ix,
                p.iy,
                p.k
            )));
        }
    }
    Ok(rows)
}

/// Writes the header and `rows` in placement order, through a temporary file so that an
/// interruption never leaves half a CSV.
fn write_sorted(file: &Path, header: &str, rows: &BTreeMap<usize, Row>) -> anyhow::Result<()> {
    let mut text = header.to_string();
    for row in rows.values() {
        text.push_str(&row_line(row));
    }
    let tmp = file.with_extension("csv.tmp");
    write_file(&tmp, &text)?;
    std::fs::rename(&tmp, file)
        .map_err(|e| Error::Io {
            path: file.display().to_string(),
            message: e.to_string(),
        })
        .with_context(|| format!("replacing {}", file.display()))?;
    Ok(())
}

// ---- The command ----------------------------------------------------------------------------

/// Runs the subcommand.
pub fn run(args: &MapArgs) -> anyhow::Result<Outcome> {
    args.threads.apply();
    let scenario = load_scenario(args.scenario.as_deref())?;
    let grid = Grid {
        x: args.x,
        y: args.y,
        rotations: args.rotations,
    };
    let total = args.x.n.saturating_mul(args.y.n).saturating_mul(args.rotations);
    if total > MAX_PLACEMENTS {
        bail!(Error::invalid(
            "--x, --y, --rotations",
            total,
            format!("at most {MAX_PLACEMENTS} placements in one map")
        ));
    }
    let kind = args.planner;
    std::fs::create_dir_all(&args.out_dir)
        .map_err(|e| Error::Io {
            path: args.out_dir.display().to_string(),
            message: e.to_string(),
        })
        .with_context(|| format!("creating the map directory {}", args.out_dir.display()))?;
    let csv = args.out_dir.join(CSV_NAME);
    let header = header_text(&scenario, kind, &grid);
    let resumed = read_existing(&csv, &scenario, kind, &grid)?;
    // A clean file (the header and the complete rows) to append to.
    write_sorted(&csv, &header, &resumed)?;
    let todo: Vec<usize> = (0..grid.count()).filter(|i| !resumed.contains_key(i)).collect();

    let started = Instant::now();
    let bar = placement_bar(todo.len() as u64, !args.quiet && std::io::stderr().is_terminal());
    if !resumed.is_empty() {
        bar.println(format!(
            "continuing {}: {} of {} placements already done",
            csv.display(),
            resumed.len(),
            grid.count()
        ));
    }
    let appender =
        Mutex::new(
            std::fs::OpenOptions::new()
                .append(true)
                .open(&csv)
                .map_err(|e| Error::Io {
                    path: csv.display().to_string(),
                    message: e.to_string(),
                })?,
        );
    let planned: Vec<Row> = todo
        .par_iter()
        .map(|&index| -> anyhow::Result<Row> {
            let placement = grid.placement(index);
            let row = plan_placement(&scenario, kind, placement).with_context(|| {
                format!(
                    "planning the placement at ({}, {}) m, {} rad",
                    placement.x, placement.y, placement.angle
                )
            })?;
            let line = row_line(&row);
            let mut file = appender
                .lock()
                .map_err(|_| anyhow::anyhow!("the CSV writer failed in another thread"))?;
            file.write_all(line.as_bytes())
                .and_then(|()| file.flush())
                .map_err(|e| Error::Io {
                    path: csv.display().to_string(),
                    message: e.to_string(),
                })?;
            drop(file);
            bar.inc(1);
            Ok(row)
        })
        .collect::<anyhow::Result<Vec<Row>>>()?;
    bar.finish_and_clear();
    let wall = started.elapsed().as_secs_f64();
    drop(appender);

    let mut rows = resumed;
    let resumed_count = rows.len();
    for row in planned {
        let p = row.placement;
        rows.insert(grid.index(p.ix, p.iy, p.k), row);
    }
    write_sorted(&csv, &header, &rows)?;
    let all: Vec<Row> = rows.into_values().collect();
    let figure = heat_map(&heat_map_of(&scenario, kind, &grid, &all))?;
    let svg = args.out_dir.join(SVG_NAME);
    write_file(&svg, &figure)?;
    print_summary(&all, &grid, kind, resumed_count, wall, &csv, &svg)?;
    if all.iter().all(|r| !matches!(r.status, Status::Certified { .. })) {
        return Ok(Outcome::Failed(
            "no placement has a certified motion within the torque limits".to_string(),
        ));
    }
    Ok(Outcome::Success)
}

fn placement_bar(len: u64, visible: bool) -> ProgressBar {
    let target = if visible {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    };
    let bar = ProgressBar::with_draw_target(Some(len), target);
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:40} {pos}/{len} placements [{elapsed_precise}, ETA {eta_precise}]",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

/// The best placement: the highest certified speed, the first in placement order on a tie.
fn best(rows: &[Row]) -> Option<(&Row, f64)> {
    rows.iter()
        .filter_map(|r| match r.status {
            Status::Certified { speed, .. } => Some((r, speed)),
            _ => None,
        })
        .fold(None, |acc: Option<(&Row, f64)>, (r, v)| match acc {
            Some((_, w)) if w >= v => acc,
            _ => Some((r, v)),
        })
}

fn heat_map_of(scenario: &Scenario, kind: PlannerKind, grid: &Grid, rows: &[Row]) -> HeatMap {
    // Per grid point, the best over the rotations.
    let mut cells: Vec<HeatMapCell> = (0..grid.y.n)
        .flat_map(|iy| {
            (0..grid.x.n).map(move |ix| HeatMapCell {
                x: grid.x.value(ix),
                y: grid.y.value(iy),
                speed: None,
                reachable: false,
                planned: false,
            })
        })
        .collect();
    for row in rows {
        let p = row.placement;
        let cell = &mut cells[p.iy * grid.x.n + p.ix];
        cell.planned = true;
        match row.status {
            Status::Certified { speed, .. } => {
                cell.reachable = true;
                cell.speed = Some(cell.speed.map_or(speed, |v: f64| v.max(speed)));
            }
            Status::NoMotion(_) => cell.reachable = true,
            Status::Unreachable(_) => {}
        }
    }
    let (min_reach, max_reach) = scenario.arm.planar().map_or((0.0, 0.0), |arm| arm.reach());
    HeatMap {
        title: format!(
            "Certified speed over the workspace ({} planner, {} x {} placements{})",
            kind,
            grid.x.n,
            grid.y.n,
            if grid.rotations > 1 {
                format!(", best of {} rotations", grid.rotations)
            } else {
                String::new()
            }
        ),
        cells,
        step: (grid.x.step(), grid.y.step()),
        reach: (min_reach, max_reach),
        best: best(rows).map(|(r, v)| (r.placement.x, r.placement.y, v)),
    }
}

fn print_summary(
    rows: &[Row],
    grid: &Grid,
    kind: PlannerKind,
    resumed: usize,
    wall: f64,
    csv: &Path,
    svg: &Path,
) -> anyhow::Result<()> {
    let count = |f: fn(&Status) -> bool| rows.iter().filter(|r| f(&r.status)).count();
    let certified = count(|s| matches!(s, Status::Certified { .. }));
    let no_motion = count(|s| matches!(s, Status::NoMotion(_)));
    let unreachable = count(|s| matches!(s, Status::Unreachable(_)));
    let mut text = format!(
        "map        {} x {} x {} placements, {kind} planner\n\
         certified  {certified}; no motion {no_motion}; out of reach {unreachable}\n",
        grid.x.n, grid.y.n, grid.rotations
    );
    match best(rows) {
        Some((r, v)) => text.push_str(&format!(
            "best       {v:.4} m/s at ({:.4}, {:.4}) m, {:.4} rad\n",
            r.placement.x, r.placement.y, r.placement.angle
        )),
        None => text.push_str("best       none\n"),
    }
    let planned = rows.len() - resumed;
    text.push_str(&format!(
        "time       {wall:.3} s for {planned} placements on {} threads ({resumed} from the CSV)\n\
         wrote      {}, {}\n",
        rayon::current_num_threads(),
        csv.display(),
        svg.display()
    ));
    super::print_stdout(&text)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    #[test]
    fn axes_hit_their_ends_exactly_and_refuse_bad_specs() {
        let a = parse_axis("-0.4:0.4:21").unwrap();
        assert_eq!((a.value(0), a.value(20)), (-0.4, 0.4));
        assert!((a.value(10)).abs() < 1e-16);
        assert!((a.step() - 0.04).abs() < 1e-15);
        assert_eq!(parse_axis("0:1:1").unwrap().value(0), 0.5);
        for bad in [
            "0:1", "0:1:0", "1:0:3", "1:1:3", "nan:1:3", "0:inf:3", "0:1:1001", "0:1:x",
        ] {
            assert!(parse_axis(bad).is_err(), "{bad}");
        }
        assert_eq!(parse_axis(&a.to_string()).unwrap(), a);
    }

    #[test]
    fn placement_indices_cover_the_grid_once() {
        let grid = Grid {
            x: parse_axis("0:1:3").unwrap(),
            y: parse_axis("0:1:2").unwrap(),
            rotations: 4,
        };
        let mut seen = std::collections::HashSet::new();
        for i in 0..grid.count() {
            let p = grid.placement(i);
            assert_eq!(grid.index(p.ix, p.iy, p.k), i);
            assert!(seen.insert((p.ix, p.iy, p.k)));
        }
        assert_eq!(seen.len(), 24);
    }

    #[test]
    fn rows_read_back_exactly() {
        let grid = Grid {
            x: parse_axis("-0.3:0.3:7").unwrap(),
            y: parse_axis("-0.1:0.2:3").unwrap(),
            rotations: 3,
        };
        let rows = [
            Row {
                placement: grid.placement(5),
                status: Status::Certified {
                    speed: 1.132_417_654_321,
                    elbow: Elbow::Negative,
                },
            },
            Row {
                placement: grid.placement(40),
                status: Status::Unreachable("path: the point (0.4, 0) m, \"far\"".to_string()),
            },
            Row {
                placement: grid.placement(62),
                status: Status::NoMotion("no motion found: a, b".to_string()),
            },
        ];
        for row in rows {
            let line = row_line(&row);
            assert_eq!(parse_row(&grid, line.trim_end()).unwrap(), row, "{line}");
        }
        // A row off the grid is refused.
        assert!(parse_row(&grid, "0,0,0,0.1,-0.1,0,certified,1,positive,").is_err());
        assert!(parse_row(&grid, "7,0,0,-0.3,-0.1,0,certified,1,positive,").is_err());
    }

    #[test]
    fn the_fingerprint_is_fnv1a() {
        // Reference values of 64-bit FNV-1a.
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
    }
}
