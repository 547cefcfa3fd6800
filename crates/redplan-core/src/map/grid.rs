//! The grid of placements, one placement's plan, and the best row.

use std::fmt;

use crate::error::{Error, Result};
use crate::planar::Elbow;
use crate::planner::{PlannerKind, plan};
use crate::progress::NoProgress;
use crate::scenario::Scenario;

/// Most grid points along one axis.
pub const MAX_AXIS_POINTS: usize = 1000;
/// Most rotations.
pub const MAX_ROTATIONS: usize = 360;
/// Most placements in one map (x points times y points times rotations).
pub const MAX_PLACEMENTS: usize = 1_000_000;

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
    /// `n` points from `min` to `max`: finite ends, `min < max`, `1 <= n <=`
    /// [`MAX_AXIS_POINTS`]. The error's field is `MIN:MAX:N` and its reason says which part is
    /// wrong; callers that know the axis by name put that name in front.
    pub fn new(min: f64, max: f64, n: usize) -> Result<Axis> {
        let refuse = |reason: String| Error::invalid("MIN:MAX:N", format!("{min}:{max}:{n}"), reason);
        for (name, v) in [("MIN", min), ("MAX", max)] {
            if !v.is_finite() {
                return Err(refuse(format!("{name} = {v} must be a finite number")));
            }
        }
        if n == 0 {
            return Err(refuse("N must be at least 1".to_string()));
        }
        if n > MAX_AXIS_POINTS {
            return Err(refuse(format!(
                "N = {n} is above the cap of {MAX_AXIS_POINTS} points per axis"
            )));
        }
        if min >= max {
            return Err(refuse(format!("MIN = {min} must be below MAX = {max}")));
        }
        let axis = Axis { min, max, n };
        // Near the largest floats the points' arithmetic overflows; refused here rather than as
        // an infinite placement.
        if !axis.step().is_finite() || (0..n).any(|i| !axis.value(i).is_finite()) {
            return Err(refuse(
                "MIN:MAX is too wide for floating-point numbers (a point or the step overflows)".to_string(),
            ));
        }
        Ok(axis)
    }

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
    /// `MIN:MAX:N`, the form the map's CSV header and `redplan map --x` use.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.min, self.max, self.n)
    }
}

/// Checks a number of rotations: `1 <=` `k` `<=` [`MAX_ROTATIONS`].
pub fn check_rotations(k: usize) -> Result<usize> {
    if k == 0 {
        return Err(Error::invalid(
            "rotations",
            k,
            "K must be at least 1 (1 = the path as written)",
        ));
    }
    if k > MAX_ROTATIONS {
        return Err(Error::invalid(
            "rotations",
            k,
            format!("K = {k} is above the cap of {MAX_ROTATIONS} rotations"),
        ));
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
    /// The grid of `x` times `y` points, each turned through `rotations` angles; refuses a number
    /// of rotations off [`check_rotations`] and more than [`MAX_PLACEMENTS`] placements in all
    /// (the field `x, y, rotations`).
    pub fn new(x: Axis, y: Axis, rotations: usize) -> Result<Grid> {
        check_rotations(rotations)?;
        let total = x.n.saturating_mul(y.n).saturating_mul(rotations);
        if total > MAX_PLACEMENTS {
            return Err(Error::invalid(
                "x, y, rotations",
                total,
                format!("at most {MAX_PLACEMENTS} placements in one map"),
            ));
        }
        Ok(Grid { x, y, rotations })
    }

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

    /// The number of the placement with these indices (the inverse of [`Grid::placement`]).
    pub fn index(&self, ix: usize, iy: usize, k: usize) -> usize {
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

impl Status {
    /// The name in the CSV's `status` column: `certified`, `unreachable` or `no_motion`.
    pub fn name(&self) -> &'static str {
        match self {
            Status::Certified { .. } => "certified",
            Status::Unreachable(_) => "unreachable",
            Status::NoMotion(_) => "no_motion",
        }
    }

    /// The certified speed (m/s), if any.
    pub fn speed(&self) -> Option<f64> {
        match *self {
            Status::Certified { speed, .. } => Some(speed),
            _ => None,
        }
    }
}

impl fmt::Display for Status {
    /// What the row says, in words.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Status::Certified { speed, elbow } => write!(f, "certified at {speed} m/s, {elbow} elbow"),
            Status::Unreachable(_) => f.write_str("out of the arm's reach"),
            Status::NoMotion(_) => f.write_str("no motion within the torque limits"),
        }
    }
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
pub fn plan_placement(base: &Scenario, kind: PlannerKind, placement: Placement) -> Result<Row> {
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

/// The best placement: the highest certified speed, the first in `rows`' order on a tie.
pub fn best<'a>(rows: impl IntoIterator<Item = &'a Row>) -> Option<(&'a Row, f64)> {
    rows.into_iter()
        .filter_map(|r| r.status.speed().map(|v| (r, v)))
        .fold(None, |acc: Option<(&Row, f64)>, (r, v)| match acc {
            Some((_, w)) if w >= v => acc,
            _ => Some((r, v)),
        })
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    /// `nx` times `ny` points over the unit square, `k` rotations.
    fn unit_grid(nx: usize, ny: usize, k: usize) -> Grid {
        let axis = |n| Axis::new(0.0, 1.0, n).unwrap();
        Grid::new(axis(nx), axis(ny), k).unwrap()
    }

    #[test]
    fn axes_hit_their_ends_exactly_and_refuse_bad_specs() {
        let a = Axis::new(-0.4, 0.4, 21).unwrap();
        assert_eq!((a.value(0), a.value(20)), (-0.4, 0.4));
        assert!((a.value(10)).abs() < 1e-16);
        assert!((a.step() - 0.04).abs() < 1e-15);
        assert_eq!(Axis::new(0.0, 1.0, 1).unwrap().value(0), 0.5);
        for (min, max, n, why) in [
            (0.0, 1.0, 0, "N must be at least 1"),
            (1.0, 0.0, 3, "must be below MAX"),
            (1.0, 1.0, 3, "must be below MAX"),
            (f64::NAN, 1.0, 3, "MIN = NaN must be a finite number"),
            (0.0, f64::INFINITY, 3, "MAX = inf must be a finite number"),
            (0.0, 1.0, 1001, "cap of 1000 points"),
            (-1e308, 1e308, 3, "too wide"),
            (1e308, 1.7e308, 3, "too wide"),
        ] {
            let e = Axis::new(min, max, n).unwrap_err().to_string();
            assert!(e.contains(why), "{min}:{max}:{n}: {e}");
        }
        assert_eq!(a.to_string(), "-0.4:0.4:21");
    }

    #[test]
    fn grids_refuse_bad_rotations_and_too_many_placements() {
        let a = Axis::new(0.0, 1.0, 1000).unwrap();
        assert!(Grid::new(a, a, 1).is_ok());
        let e = Grid::new(a, a, 2).unwrap_err().to_string();
        assert!(e.starts_with("x, y, rotations: at most 1000000"), "{e}");
        for k in [0, 361] {
            let e = Grid::new(a, a, k).unwrap_err().to_string();
            assert!(e.starts_with("rotations: K"), "{e}");
        }
    }

    #[test]
    fn placement_indices_cover_the_grid_once() {
        let grid = unit_grid(3, 2, 4);
        let mut seen = std::collections::HashSet::new();
        for i in 0..grid.count() {
            let p = grid.placement(i);
            assert_eq!(grid.index(p.ix, p.iy, p.k), i);
            assert!(seen.insert((p.ix, p.iy, p.k)));
        }
        assert_eq!(seen.len(), 24);
    }

    #[test]
    fn the_best_row_is_the_fastest_and_the_first_on_a_tie() {
        let grid = unit_grid(4, 1, 1);
        let certified = |i, speed| Row {
            placement: grid.placement(i),
            status: Status::Certified {
                speed,
                elbow: Elbow::Positive,
            },
        };
        let rows = [
            certified(0, 1.0),
            certified(1, 2.0),
            Row {
                placement: grid.placement(2),
                status: Status::NoMotion("no motion found: x".to_string()),
            },
            certified(3, 2.0),
        ];
        let (row, v) = best(&rows).unwrap();
        assert_eq!((row.placement.ix, v), (1, 2.0));
        assert!(best(&rows[2..3]).is_none());
    }
}
