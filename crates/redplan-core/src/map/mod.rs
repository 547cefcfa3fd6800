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
//! JSON), the planner and the grid; a CSV of another map is refused. When the map is complete the
//! CSV is rewritten in placement order, so it is the same file for any number of threads and any
//! number of interruptions.

mod csv;
mod grid;

use std::collections::BTreeMap;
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

/// A map ready to run: the scenario, the planner, the grid and, with a CSV, the rows it holds
/// already.
#[derive(Debug)]
pub struct MapRun {
    scenario: Scenario,
    kind: PlannerKind,
    grid: Grid,
    csv: Option<(PathBuf, String)>,
    done: BTreeMap<usize, Row>,
}

impl MapRun {
    /// A map without a CSV: every placement is planned.
    pub fn new(scenario: Scenario, kind: PlannerKind, grid: Grid) -> MapRun {
        MapRun {
            scenario,
            kind,
            grid,
            csv: None,
            done: BTreeMap::new(),
        }
    }

    /// A map written to the CSV `file` as it runs. The rows an earlier run of this map left there
    /// are kept and not planned again, and the file is rewritten at once with just its header and
    /// complete rows; a file of another map is refused and left as it is.
    pub fn with_csv(
        scenario: Scenario,
        kind: PlannerKind,
        grid: Grid,
        file: &Path,
    ) -> Result<MapRun, MapError> {
        let done = csv::read_existing(file, &scenario, kind, &grid)?;
        let header = csv::header(&scenario, kind, &grid);
        csv::write_sorted(file, &header, &done)?;
        Ok(MapRun {
            scenario,
            kind,
            grid,
            csv: Some((file.to_path_buf(), header)),
            done,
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
        } = self;
        let todo: Vec<usize> = (0..grid.count()).filter(|i| !done.contains_key(i)).collect();
        progress.phase("placements", todo.len() as u64);
        let appender = match &csv {
            Some((file, _)) => Some((file, Mutex::new(open_append(file)?))),
            None => None,
        };
        let planned: Vec<(usize, Row)> = todo
            .par_iter()
            .map(|&index| -> Result<(usize, Row), MapError> {
                let placement = grid.placement(index);
                let row =
                    plan_placement(&scenario, kind, placement).map_err(|source| MapError::Placement {
                        placement: Box::new(placement),
                        source,
                    })?;
                if let Some((file, out)) = &appender {
                    // A poisoned lock only means another row's thread panicked; the writer is
                    // still whole.
                    let mut out = out.lock().unwrap_or_else(|e| e.into_inner());
                    csv::write_row(&mut out, &row)
                        .and_then(|()| out.flush().map_err(Into::into))
                        .map_err(|e| Error::Io {
                            path: file.display().to_string(),
                            message: e.to_string(),
                        })?;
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

/// The CSV opened for appending rows.
fn open_append(file: &Path) -> Result<::csv::Writer<std::fs::File>, Error> {
    let out = std::fs::OpenOptions::new()
        .append(true)
        .open(file)
        .map_err(|e| Error::Io {
            path: file.display().to_string(),
            message: e.to_string(),
        })?;
    Ok(csv::writer(out))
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

        // Complete: nothing left to plan, the same file.
        let run = MapRun::with_csv(scenario.clone(), kind, grid, &file).unwrap();
        assert_eq!(run.remaining(), 0);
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
}
