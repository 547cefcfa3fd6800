//! Where to put the seam: the scenario's path placed over a grid of the workspace (and turned
//! through a number of rotations), every placement planned, and the certified speed of each (or
//! why there is none) as rows, optionally in a resumable CSV.
//!
//! A placement puts the path's reference point, the centre of its bounding box as written (for a
//! circle, its centre), at (x, y) and turns the path by `angle` about it
//! ([`crate::PathSpec::placed`]). Placements out of the arm's reach are rows with the reason, not
//! errors.
//!
//! The CSV is written as placements finish, so an interrupted map continues from it: rows
//! already there are not planned again. Its `#` header names the scenario (a fingerprint of its
//! JSON), the planner and the grid; a CSV of another map is refused. Each row carries a
//! fingerprint of the header and its fields, so a row edited, or copied from another map, is
//! refused too, naming its line. A fingerprint anyone can compute is no proof, so the fastest row
//! read back is planned again before the map reports it, and refused unless planning gives the
//! same row: a resumed map reports as best only what this build certifies. When the map is
//! complete the CSV is rewritten in placement order, so it is the same file for any number of
//! threads and any number of interruptions.
//!
//! Maps are of planar arms: the path is placed over a grid of the plane of the arm's base. A
//! spatial (URDF) scenario is refused.

mod csv;
mod grid;

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use rayon::prelude::*;

pub use self::csv::{COLUMNS, Foreign, MAGIC, header};
pub use self::grid::{
    Axis, Grid, MAX_AXIS_POINTS, MAX_PLACEMENTS, MAX_ROTATIONS, Placement, Row, Status, best,
    check_rotations, plan_placement,
};
use crate::error::Error;
use crate::planner::PlannerKind;
use crate::progress::Progress;
use crate::scenario::Scenario;

/// Why a map stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MapError {
    /// Bad input (the scenario, the grid) or a file that could not be read or appended to.
    #[error(transparent)]
    Core(#[from] Error),
    /// Planning a placement failed for a reason of the scenario's (bad settings, an unsupported
    /// planner), not of the placement's.
    #[error("planning the placement at ({}, {}) m, {} rad: {source}", .placement.x, .placement.y, .placement.angle)]
    Placement {
        /// The placement (boxed, to keep the error small).
        placement: Box<Placement>,
        /// The planner's error.
        source: Error,
    },
    /// The CSV holds another map, or is no map at all; it is left as it is.
    #[error("{file}: {why}; it is not a part of this map")]
    Foreign {
        /// The CSV.
        file: String,
        /// Why it is refused.
        why: Foreign,
    },
    /// The CSV (its temporary copy) could not be written.
    #[error("cannot write {path}: {message}")]
    Write {
        /// The file.
        path: String,
        /// What the operating system said.
        message: String,
    },
    /// The finished temporary copy could not replace the CSV.
    #[error("replacing {path}: {path}: {message}")]
    Replace {
        /// The CSV.
        path: String,
        /// What the operating system said.
        message: String,
    },
}

/// Refuses a scenario a map cannot place: a map moves a planar path over a grid of the plane of
/// a planar arm's base, which a spatial (URDF) arm and its 3D seam do not have. The error names
/// `arm.urdf`.
pub fn check_scenario(scenario: &Scenario) -> Result<(), Error> {
    let Some(urdf) = scenario.arm.urdf() else {
        return Ok(());
    };
    let value = match (&urdf.model, &urdf.file) {
        (Some(model), _) => format!("model {model:?}"),
        (None, Some(file)) => format!("file {file:?}"),
        (None, None) => "a URDF arm".to_string(),
    };
    Err(Error::invalid(
        "arm.urdf",
        value,
        "a map places a planar path over a grid of the plane of a planar arm's base; maps of \
         spatial (URDF) arms are not supported (plan each placement of a 3D seam with `plan`)",
    ))
}

/// A map ready to run: the scenario, the planner, the grid and, with a CSV, the rows it holds
/// already.
#[derive(Debug)]
pub struct MapRun {
    scenario: Scenario,
    kind: PlannerKind,
    grid: Grid,
    csv: Option<(PathBuf, String)>,
    done: BTreeMap<usize, Row>,
    recertified: Option<Placement>,
}

impl MapRun {
    /// A map without a CSV: every placement is planned. A scenario [`check_scenario`] refuses is
    /// an error.
    pub fn new(scenario: Scenario, kind: PlannerKind, grid: Grid) -> Result<MapRun, MapError> {
        check_scenario(&scenario)?;
        Ok(MapRun {
            scenario,
            kind,
            grid,
            csv: None,
            done: BTreeMap::new(),
            recertified: None,
        })
    }

    /// A map written to the CSV `file` as it runs. The rows an earlier run of this map left there
    /// are kept and not planned again, but for the fastest of them, which is planned again and
    /// must come out the same; then the file is rewritten at once with just its header and
    /// complete rows. A file of another map, a row that is not this map's (edited, copied from
    /// another map) or a fastest row that does not plan again to the same is refused, and the
    /// file is left as it is.
    pub fn with_csv(
        scenario: Scenario,
        kind: PlannerKind,
        grid: Grid,
        file: &Path,
    ) -> Result<MapRun, MapError> {
        check_scenario(&scenario)?;
        let header = csv::header(&scenario, kind, &grid);
        let resumed = csv::read_existing(file, &header, &scenario, kind, &grid)?;
        let recertified = recertify_fastest(&scenario, kind, &grid, file, &resumed)?;
        let done = resumed.into_iter().map(|(i, r)| (i, r.row)).collect();
        csv::write_sorted(file, &header, &done)?;
        Ok(MapRun {
            scenario,
            kind,
            grid,
            csv: Some((file.to_path_buf(), header)),
            done,
            recertified,
        })
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Rows the CSV held already.
    pub fn resumed(&self) -> usize {
        self.done.len()
    }

    /// The placement of the fastest row the CSV held, planned again to check it (None when it
    /// held no certified row).
    pub fn recertified(&self) -> Option<Placement> {
        self.recertified
    }

    /// Placements still to plan.
    pub fn remaining(&self) -> usize {
        self.grid.count() - self.done.len()
    }

    /// Plans the remaining placements in parallel (on rayon's current pool), appending each row to
    /// the CSV as it is planned and advancing `progress` by one (phase `placements`). Then the CSV
    /// is rewritten in placement order. Returns every row of the map, in placement order.
    pub fn run(self, progress: &dyn Progress) -> Result<Vec<Row>, MapError> {
        let MapRun {
            scenario,
            kind,
            grid,
            csv,
            mut done,
            ..
        } = self;
        let todo: Vec<usize> = (0..grid.count()).filter(|i| !done.contains_key(i)).collect();
        progress.phase("placements", todo.len() as u64);
        let appender = match &csv {
            Some((file, header)) => Some((file, header, Mutex::new(open_append(file)?))),
            None => None,
        };
        let planned: Vec<(usize, Row)> = todo
            .par_iter()
            .map(|&index| -> Result<(usize, Row), MapError> {
                let placement = grid.placement(index);
                let row = plan_one(&scenario, kind, placement)?;
                if let Some((file, header, out)) = &appender {
                    let write_error = |message: String| MapError::Write {
                        path: file.display().to_string(),
                        message,
                    };
                    let line = csv::row_line(header, &row).map_err(write_error)?;
                    // A poisoned lock only means another row's thread panicked; the file is
                    // still whole.
                    let mut out = out.lock().unwrap_or_else(|e| e.into_inner());
                    out.write_all(line.as_bytes())
                        .map_err(|e| write_error(e.to_string()))?;
                }
                progress.advance(1);
                Ok((index, row))
            })
            .collect::<Result<_, MapError>>()?;
        drop(appender);
        done.extend(planned);
        if let Some((file, header)) = &csv {
            csv::write_sorted(file, header, &done)?;
        }
        Ok(done.into_values().collect())
    }
}

/// [`plan_placement`], its error the map's.
fn plan_one(scenario: &Scenario, kind: PlannerKind, placement: Placement) -> Result<Row, MapError> {
    plan_placement(scenario, kind, placement).map_err(|source| MapError::Placement {
        placement: Box::new(placement),
        source,
    })
}

/// Plans the fastest of the rows read back from `file` again: the row is kept only when planning
/// gives the same row, else the file is refused naming its line. Returns the placement checked.
fn recertify_fastest(
    scenario: &Scenario,
    kind: PlannerKind,
    grid: &Grid,
    file: &Path,
    resumed: &BTreeMap<usize, csv::Resumed>,
) -> Result<Option<Placement>, MapError> {
    let Some((row, speed)) = best(resumed.values().map(|r| &r.row)) else {
        return Ok(None);
    };
    let p = row.placement;
    let again = plan_one(scenario, kind, p)?;
    if again == *row {
        return Ok(Some(p));
    }
    let line = resumed.get(&grid.index(p.ix, p.iy, p.k)).map_or(0, |r| r.line);
    Err(MapError::Foreign {
        file: file.display().to_string(),
        why: Foreign::Line {
            line,
            why: format!(
                "its certified speed {} m/s at placement ({}, {}, {}), the fastest of the file, is \
                 not what planning the placement again gives ({}): the row was edited, or written \
                 by another build of redplan",
                crate::error::compact_exact(speed),
                p.ix,
                p.iy,
                p.k,
                again.status
            ),
        },
    })
}

/// The CSV opened for appending rows.
fn open_append(file: &Path) -> Result<std::fs::File, MapError> {
    std::fs::OpenOptions::new()
        .append(true)
        .open(file)
        .map_err(|e| MapError::Write {
            path: file.display().to_string(),
            message: e.to_string(),
        })
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use crate::progress::NoProgress;

    /// The default scenario with a light fixed-orientation search, on a grid whose far column
    /// (0.6 m from the base) is out of the 0.4 m arm's reach.
    fn tiny() -> (Scenario, Grid) {
        let mut scenario = Scenario::paper();
        scenario.planner.baseline.eta_count = 72;
        scenario.planner.baseline.samples = 200;
        let grid = Grid::new(
            Axis::new(0.2, 0.6, 2).unwrap(),
            Axis::new(-0.2, 0.2, 2).unwrap(),
            1,
        )
        .unwrap();
        (scenario, grid)
    }

    fn temp_file(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("redplan-map-test-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join("map.csv")
    }

    #[test]
    fn a_map_resumed_from_a_cut_csv_writes_the_same_file() {
        let (scenario, grid) = tiny();
        let kind = PlannerKind::Fixed;
        let rows = MapRun::new(scenario.clone(), kind, grid)
            .unwrap()
            .run(&NoProgress)
            .unwrap();
        assert_eq!(rows.len(), 4);
        let statuses: Vec<&str> = rows.iter().map(|r| r.status.name()).collect();
        assert_eq!(statuses, ["certified", "unreachable", "certified", "unreachable"]);

        let file = temp_file("resume");
        let _ = std::fs::remove_file(&file);
        let run = MapRun::with_csv(scenario.clone(), kind, grid, &file).unwrap();
        assert_eq!((run.resumed(), run.remaining()), (0, 4));
        assert_eq!(run.run(&NoProgress).unwrap(), rows);
        let full = std::fs::read_to_string(&file).unwrap();
        assert!(full.starts_with(&header(&scenario, kind, &grid)), "{full}");

        // Cut after the second row, in the middle of the third.
        let data = full.find(COLUMNS).unwrap() + COLUMNS.len() + 1;
        let mut ends = full[data..].match_indices('\n').map(|(i, _)| data + i + 1);
        let (_, second) = (ends.next(), ends.next().unwrap());
        std::fs::write(&file, &full[..second + 7]).unwrap();
        let run = MapRun::with_csv(scenario.clone(), kind, grid, &file).unwrap();
        assert_eq!((run.resumed(), run.remaining()), (2, 2));
        assert_eq!(std::fs::read_to_string(&file).unwrap(), full[..second]);
        assert_eq!(run.run(&NoProgress).unwrap(), rows);
        assert_eq!(std::fs::read_to_string(&file).unwrap(), full);

        // Complete: nothing left to plan, the same file; the fastest row was planned again.
        let run = MapRun::with_csv(scenario.clone(), kind, grid, &file).unwrap();
        assert_eq!(run.remaining(), 0);
        assert_eq!(run.recertified(), best(&rows).map(|(r, _)| r.placement));
        assert_eq!(run.run(&NoProgress).unwrap(), rows);
        assert_eq!(std::fs::read_to_string(&file).unwrap(), full);

        // Another map's CSV is refused and left as it is.
        let other = Grid::new(grid.x, grid.y, 2).unwrap();
        match MapRun::with_csv(scenario.clone(), kind, other, &file).unwrap_err() {
            MapError::Foreign { why, .. } => assert_eq!(
                why,
                Foreign::Other {
                    key: "rotations",
                    have: "1".to_string(),
                    want: "2".to_string()
                }
            ),
            e => panic!("{e}"),
        }
        let e = MapRun::with_csv(scenario, PlannerKind::Pinv, grid, &file).unwrap_err();
        assert!(
            e.to_string()
                .ends_with("it holds a map of the fixed planner, not pinv; it is not a part of this map"),
            "{e}"
        );
        assert_eq!(std::fs::read_to_string(&file).unwrap(), full);
        let _ = std::fs::remove_dir_all(file.parent().unwrap());
    }

    #[test]
    fn a_resumed_map_refuses_edited_rows_and_a_fastest_row_that_does_not_plan_again() {
        let (scenario, grid) = tiny();
        let kind = PlannerKind::Fixed;
        let file = temp_file("edited");
        let _ = std::fs::remove_file(&file);
        let rows = MapRun::with_csv(scenario.clone(), kind, grid, &file)
            .unwrap()
            .run(&NoProgress)
            .unwrap();
        let full = std::fs::read_to_string(&file).unwrap();
        let header = header(&scenario, kind, &grid);
        let (fastest, speed) = best(&rows).unwrap();
        let line_of = |row: &Row| csv::row_line(&header, row).unwrap();
        let with_speed = |row: &Row, speed: f64| {
            let Status::Certified { elbow, .. } = row.status else {
                panic!("{row:?}")
            };
            Row {
                placement: row.placement,
                status: Status::Certified { speed, elbow },
            }
        };
        let certified_lines = 1 + full.lines().position(|l| l.contains(",certified,")).unwrap();
        let fastest_line = 1 + full
            .lines()
            .position(|l| l == line_of(fastest).trim_end())
            .unwrap();

        // A speed edited by hand: its fingerprint no longer matches.
        let edited = full.replacen(&format!(",{speed},"), ",99,", 1);
        std::fs::write(&file, &edited).unwrap();
        let e = MapRun::with_csv(scenario.clone(), kind, grid, &file).unwrap_err();
        assert!(
            e.to_string().contains(&format!(
                "map.csv: line {certified_lines}: the row of placement (0, 0, 0) does not match its row_fnv1a64"
            )),
            "{e}"
        );
        assert_eq!(std::fs::read_to_string(&file).unwrap(), edited);

        // A forged row with a matching fingerprint, faster than any: planned again, refused.
        let forged = full.replace(&line_of(fastest), &line_of(&with_speed(fastest, 99.0)));
        std::fs::write(&file, &forged).unwrap();
        let e = MapRun::with_csv(scenario.clone(), kind, grid, &file).unwrap_err();
        let p = fastest.placement;
        assert!(
            e.to_string().contains(&format!(
                "line {fastest_line}: its certified speed 99 m/s at placement ({}, {}, {}), the fastest of \
                 the file, is not what planning the placement again gives (certified at {speed} m/s",
                p.ix, p.iy, p.k
            )),
            "{e}"
        );
        assert_eq!(std::fs::read_to_string(&file).unwrap(), forged);

        // A forged row slower than the fastest is kept as it is: rows read back are not planned
        // again, but for the fastest.
        let other = rows
            .iter()
            .find(|r| r.status.speed().is_some() && r.placement != fastest.placement)
            .unwrap();
        let slow = with_speed(other, speed / 2.0);
        let kept = full.replace(&line_of(other), &line_of(&slow));
        std::fs::write(&file, &kept).unwrap();
        let run = MapRun::with_csv(scenario.clone(), kind, grid, &file).unwrap();
        assert_eq!(run.recertified(), Some(fastest.placement));
        let resumed = run.run(&NoProgress).unwrap();
        assert!(resumed.contains(&slow), "{resumed:?}");
        assert_eq!(std::fs::read_to_string(&file).unwrap(), kept);
        let _ = std::fs::remove_dir_all(file.parent().unwrap());
    }

    #[test]
    fn a_spatial_scenario_is_refused_naming_its_arm() {
        let (_, grid) = tiny();
        let scenario = Scenario::example("ur5-weld-line").unwrap();
        let e = MapRun::new(scenario.clone(), PlannerKind::Global, grid).unwrap_err();
        let text = e.to_string();
        assert!(
            text.starts_with(
                "arm.urdf: a map places a planar path over a grid of the plane of a planar arm's base"
            ) && text.contains("(got model \"ur5\")"),
            "{text}"
        );
        let file = temp_file("spatial");
        let _ = std::fs::remove_file(&file);
        assert!(MapRun::with_csv(scenario, PlannerKind::Global, grid, &file).is_err());
        assert!(!file.exists());
    }
}
