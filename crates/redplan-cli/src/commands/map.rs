//! `redplan map`: where to put the seam. The scenario's path is placed over a grid of the
//! workspace (and turned through a number of rotations), every placement is planned
//! ([`redplan_core::map`]), and the certified speed of each (or why there is none) goes to a
//! resumable CSV, with a heat map as SVG. This module parses the arguments, draws the progress
//! bar, the heat map and the summary.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use redplan_core::error::excerpt;
use redplan_core::map::{Axis, Grid, MapError, MapRun, Row, Status, best, check_rotations, check_scenario};
use redplan_core::{Error, PlannerKind, Progress, Scenario};

use super::{check_output_dir, load_scenario, write_file};
use crate::figures::{HeatMap, HeatMapCell, heat_map};
use crate::{Outcome, OutputError};

const CSV_NAME: &str = "map.csv";
const SVG_NAME: &str = "map.svg";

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
            .map_err(|_| format!("{name} = {:?} is not a number", excerpt(s)))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(format!("{name} = {} must be a finite number", excerpt(s)))
        }
    };
    let (min, max) = (number("MIN", min)?, number("MAX", max)?);
    let n: usize = n
        .trim()
        .parse()
        .map_err(|_| format!("N = {:?} is not a whole number of points", excerpt(n)))?;
    Axis::new(min, max, n).map_err(reason)
}

/// The reason of a core error about one argument (clap names the argument itself).
fn reason(e: Error) -> String {
    match e {
        Error::InvalidParameter { reason, .. } => reason,
        e => e.to_string(),
    }
}

fn parse_rotations(text: &str) -> Result<usize, String> {
    let k: usize = text
        .trim()
        .parse()
        .map_err(|_| format!("{:?} is not a whole number of rotations", excerpt(text)))?;
    check_rotations(k).map_err(reason)
}

/// The CLI's error of a map error: the same exit codes as the other commands (a CSV that cannot
/// be written is an output failure, exit 3), the grid's keys spelled as options.
fn cli_error(e: MapError) -> anyhow::Error {
    match e {
        MapError::Core(e) => e.into(),
        MapError::Placement { placement, source } => anyhow::Error::from(source).context(format!(
            "planning the placement at ({}, {}) m, {} rad",
            placement.x, placement.y, placement.angle
        )),
        MapError::Foreign { file, why } => anyhow::anyhow!(
            "{file}: {}; it is not a part of this map (use another --out-dir, or delete the file to start over)",
            why.describe(|key| format!("--{key}"))
        ),
        MapError::Write { path, message } => OutputError { path, message }.into(),
        MapError::Replace { path, message } => anyhow::Error::from(Error::Io {
            path: path.clone(),
            message,
        })
        .context(format!("replacing {path}")),
    }
}

/// The grid of the arguments; too many placements in all is refused naming the options.
fn grid_of(args: &MapArgs) -> anyhow::Result<Grid> {
    Grid::new(args.x, args.y, args.rotations).map_err(|e| match e {
        Error::InvalidParameter { field, value, reason } => {
            let options: Vec<String> = field.split(", ").map(|f| format!("--{f}")).collect();
            Error::InvalidParameter {
                field: options.join(", "),
                value,
                reason,
            }
            .into()
        }
        e => e.into(),
    })
}

/// Runs the subcommand.
pub fn run(args: &MapArgs) -> anyhow::Result<Outcome> {
    args.threads.apply();
    let scenario = load_scenario(args.scenario.as_deref())?;
    // Inputs first: a refused scenario or grid leaves no directory behind.
    check_scenario(&scenario)?;
    let grid = grid_of(args)?;
    let kind = args.planner;
    check_output_dir(&args.out_dir).with_context(|| format!("--out-dir {}", args.out_dir.display()))?;
    let csv = args.out_dir.join(CSV_NAME);
    // The time includes the check of a resumed CSV's fastest row.
    let started = Instant::now();
    let map = MapRun::with_csv(scenario.clone(), kind, grid, &csv).map_err(cli_error)?;
    let resumed = map.resumed();
    let recertified = map.recertified().is_some();

    let bar = placement_bar(
        map.remaining() as u64,
        !args.quiet && std::io::stderr().is_terminal(),
    );
    if resumed > 0 {
        bar.println(format!(
            "continuing {}: {} of {} placements already done",
            csv.display(),
            resumed,
            grid.count()
        ));
    }
    let rows = map.run(&Placements(bar.clone())).map_err(cli_error)?;
    bar.finish_and_clear();
    let wall = started.elapsed().as_secs_f64();

    let figure = heat_map(&heat_map_of(&scenario, kind, &grid, &rows))?;
    let svg = args.out_dir.join(SVG_NAME);
    write_file(&svg, &figure)?;
    print_summary(&rows, &grid, kind, (resumed, recertified), wall, &csv, &svg)?;
    if rows.iter().all(|r| r.status.speed().is_none()) {
        return Ok(Outcome::Failed(
            "no placement has a certified motion within the torque limits".to_string(),
        ));
    }
    Ok(Outcome::Success)
}

/// The bar counts placements.
struct Placements(ProgressBar);

impl Progress for Placements {
    fn advance(&self, units: u64) {
        self.0.inc(units);
    }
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
    (resumed, recertified): (usize, bool),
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
    let checked = if recertified {
        ", the fastest of them planned again to check it"
    } else {
        ""
    };
    text.push_str(&format!(
        "time       {wall:.3} s for {planned} placements on {} threads ({resumed} from the CSV{checked})\n\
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
    fn axis_specs_parse_and_bad_ones_say_which_part_is_wrong() {
        let a = parse_axis("-0.4:0.4:21").unwrap();
        assert_eq!(a, Axis::new(-0.4, 0.4, 21).unwrap());
        assert_eq!(parse_axis(&a.to_string()).unwrap(), a);
        for (bad, why) in [
            ("0:1", "expected MIN:MAX:N"),
            ("0:1:0", "N must be at least 1"),
            ("1:0:3", "MIN = 1 must be below MAX = 0"),
            ("1:1:3", "below MAX"),
            ("nan:1:3", "MIN = nan must be a finite number"),
            ("0:inf:3", "MAX = inf must be a finite number"),
            ("0:1:1001", "N = 1001 is above the cap of 1000 points per axis"),
            ("0:1:x", "not a whole number"),
            ("a:1:3", "MIN = \"a\" is not a number"),
        ] {
            let e = parse_axis(bad).unwrap_err();
            assert!(e.contains(why), "{bad}: {e}");
        }
        assert!(
            parse_rotations("0")
                .unwrap_err()
                .starts_with("K must be at least 1")
        );
        assert!(parse_rotations("361").unwrap_err().contains("cap of 360"));
    }
}
