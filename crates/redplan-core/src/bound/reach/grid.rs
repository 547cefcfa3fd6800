//! The grid of one refinement level: cells over (eta, eta'), their codes along the quadtree, the
//! stage boundaries, and the units in which live cells are carried.

use std::f64::consts::{PI, TAU};

use super::Live;
use crate::bound::interval::Interval;
use crate::bound::jets::knots;
use crate::bound::polygon::{self, Piece, Polygon};
use crate::bound::problem::Problem;
use crate::motion::plan_bound::Resolution;

/// A grid of one refinement level.
#[derive(Debug, Clone)]
pub struct Grid {
    pub(super) nx: usize,
    pub(super) ny: usize,
    pub(super) ymax: f64,
    pub(super) dx: f64,
    pub(super) dy: f64,
    pub(super) knots: Vec<f64>,
    /// Depth of the quadtree over the cells: blocks of 2^depth x 2^depth cells are its roots.
    pub(super) depth: u32,
    /// Roots along eta.
    pub(super) rx: usize,
}

/// Margin (rad, rad/m) by which cell boxes are widened, against rounding in the grid arithmetic.
pub(super) const MARGIN: f64 = 1e-12;
/// Roots of the quadtree: at least this many cells along each side of the grid are kept whole.
const MIN_ROOTS: usize = 8;

/// Grids of at least this many cells around the circle carry their live cells in fours
/// ([`Grid::units`]); on coarser ones a block of four is too wide a start for the tubes.
const FOURS_MIN_CELLS: usize = 256;

/// Spreads the low 32 bits of x to the even bits.
fn spread(x: u64) -> u64 {
    let mut x = x & 0xffff_ffff;
    x = (x | (x << 16)) & 0x0000_ffff_0000_ffff;
    x = (x | (x << 8)) & 0x00ff_00ff_00ff_00ff;
    x = (x | (x << 4)) & 0x0f0f_0f0f_0f0f_0f0f;
    x = (x | (x << 2)) & 0x3333_3333_3333_3333;
    (x | (x << 1)) & 0x5555_5555_5555_5555
}

/// The inverse of [`spread`].
fn unspread(x: u64) -> u64 {
    let mut x = x & 0x5555_5555_5555_5555;
    x = (x | (x >> 1)) & 0x3333_3333_3333_3333;
    x = (x | (x >> 2)) & 0x0f0f_0f0f_0f0f_0f0f;
    x = (x | (x >> 4)) & 0x00ff_00ff_00ff_00ff;
    x = (x | (x >> 8)) & 0x0000_ffff_0000_ffff;
    (x | (x >> 16)) & 0xffff_ffff
}

/// A block of the quadtree: 2^level x 2^level cells from cell (i, j).
#[derive(Debug, Clone, Copy)]
pub(super) struct Block {
    pub(super) i: usize,
    pub(super) j: usize,
    pub(super) level: u32,
}

impl Grid {
    /// The grid of a resolution over |eta'| <= ymax.
    pub fn new(problem: &Problem, resolution: Resolution, ymax: f64) -> Self {
        Self::of(
            resolution.eta_cells,
            resolution.deta_cells,
            ymax,
            knots(problem.path, resolution.stages),
        )
    }

    /// The grid of nx x ny cells over |eta'| <= ymax with these stage boundaries.
    pub(super) fn of(nx: usize, ny: usize, ymax: f64, knots: Vec<f64>) -> Self {
        let mut depth = 0;
        while nx.is_multiple_of(2 << depth)
            && ny.is_multiple_of(2 << depth)
            && (ny >> (depth + 1)) >= MIN_ROOTS
            && (nx >> (depth + 1)) >= MIN_ROOTS
        {
            depth += 1;
        }
        Grid {
            nx,
            ny,
            ymax,
            dx: TAU / nx as f64,
            dy: 2.0 * ymax / ny as f64,
            knots,
            depth,
            rx: nx >> depth,
        }
    }

    /// The code of cell (i, j): its root's index, then the cell's Morton code inside the root,
    /// so that every block of the quadtree is a contiguous range of codes.
    pub(super) fn code(&self, i: usize, j: usize) -> u64 {
        let mask = (1usize << self.depth) - 1;
        let root = ((j >> self.depth) * self.rx + (i >> self.depth)) as u64;
        (root << (2 * self.depth)) | spread((i & mask) as u64) | (spread((j & mask) as u64) << 1)
    }

    /// The cell (i, j) of a code.
    pub(super) fn cell_of(&self, code: u64) -> (usize, usize) {
        let root = (code >> (2 * self.depth)) as usize;
        let local = code & ((1u64 << (2 * self.depth)) - 1);
        (
            (root % self.rx) << self.depth | unspread(local) as usize,
            (root / self.rx) << self.depth | unspread(local >> 1) as usize,
        )
    }

    /// The stage boundaries.
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }

    /// The cell (i, j) holding the state (eta, eta'), `None` outside |eta'| <= Y.
    pub fn cell_at(&self, eta: f64, deta: f64) -> Option<(usize, usize)> {
        if deta.is_nan() || deta.abs() > self.ymax {
            return None;
        }
        let i = (((eta + PI) / self.dx).floor() as i64).rem_euclid(self.nx as i64) as usize;
        Some((i, self.row(deta)))
    }

    /// The code of cell (i, j) in a live set.
    pub fn code_of(&self, cell: (usize, usize)) -> u64 {
        self.code(cell.0, cell.1)
    }

    /// The polygon (eta, eta') of a live piece, eta in the cell's own turn of [-pi, pi).
    pub fn piece_polygon(&self, code: u64, piece: &Piece) -> Option<Polygon> {
        let (i, j) = self.cell_of(code);
        self.cell_polygon(i, j, piece)
    }

    /// The polygon of a piece of cell (i, j).
    pub(super) fn cell_polygon(&self, i: usize, j: usize, piece: &Piece) -> Option<Polygon> {
        let (x0, y0) = self.corner(i as i64, j);
        polygon::polygon_of(piece, x0, y0, self.dx, self.dy)
    }

    /// The lower corner (eta, eta') of cell (k, j), k counted on from the turn [-pi, pi).
    pub(super) fn corner(&self, k: i64, j: usize) -> (f64, f64) {
        (-PI + k as f64 * self.dx, -self.ymax + j as f64 * self.dy)
    }

    /// The box of the block of side 2^level cells whose first cell is (i, j).
    pub(super) fn block(&self, i: usize, j: usize, level: u32) -> (Interval, Interval) {
        let n = 1usize << level;
        (
            Interval::new(-PI + i as f64 * self.dx, -PI + (i + n) as f64 * self.dx).inflate(MARGIN),
            self.clip_y(
                Interval::new(
                    -self.ymax + j as f64 * self.dy,
                    -self.ymax + (j + n) as f64 * self.dy,
                )
                .inflate(MARGIN),
            ),
        )
    }

    pub(super) fn y_domain(&self) -> Interval {
        Interval::new(-self.ymax, self.ymax)
    }

    /// `y` cut to |eta'| <= Y (the whole range when they do not meet).
    pub(super) fn clip_y(&self, y: Interval) -> Interval {
        y.intersect(self.y_domain()).unwrap_or(self.y_domain())
    }

    pub(super) fn row(&self, y: f64) -> usize {
        (((y + self.ymax) / self.dy).floor().max(0.0) as usize).min(self.ny - 1)
    }

    /// The grid of the same cells over the reversed path ([`crate::planar::path::Path::reversed`]): its
    /// stage boundaries are L - s_k in reverse order, so that its boundary m is this grid's
    /// boundary K - m.
    pub fn reversed(&self) -> Grid {
        let l = self.knots[self.knots.len() - 1];
        let mut knots: Vec<f64> = self.knots.iter().rev().map(|&k| l - k).collect();
        let last = knots.len() - 1;
        knots[0] = 0.0;
        knots[last] = l;
        Grid {
            knots,
            ..self.clone()
        }
    }

    /// A live set seen from the reversed path: the same states with eta' negated (along the
    /// reversed path, eta changes at the opposite rate), each cell (i, j) moved to row
    /// ny - 1 - j, sorted by code again.
    pub(super) fn mirrored(&self, live: &Live) -> Vec<(u64, Piece)> {
        let mut out: Vec<(u64, Piece)> = live
            .iter()
            .map(|(code, piece)| {
                let (i, j) = self.cell_of(*code);
                (self.code(i, self.ny - 1 - j), polygon::mirrored(piece))
            })
            .collect();
        out.sort_unstable_by_key(|p| p.0);
        out
    }

    /// The grid of half the cells along each side over the same stages and eta' range; `None`
    /// when a side is odd.
    pub(super) fn coarser(&self) -> Option<Grid> {
        if !self.nx.is_multiple_of(2) || !self.ny.is_multiple_of(2) {
            return None;
        }
        Some(Grid::of(self.nx / 2, self.ny / 2, self.ymax, self.knots.clone()))
    }

    /// The live cells in the units a stage carries them: on a grid of [`FOURS_MIN_CELLS`] or more
    /// around, the four cells of a 2 x 2 block of the quadtree together when all four are live
    /// (docs/bound.md, "Cells and stages"), any other cell alone.
    pub(super) fn units<'l>(&self, cells: &'l Live) -> Vec<&'l Live> {
        let mut units = Vec::with_capacity(cells.len());
        let mut rest = cells;
        while let Some(first) = rest.first() {
            // The codes of a block of four are 4m .. 4m + 3 when the roots are larger than a cell.
            let n = if self.depth >= 1 && self.nx >= FOURS_MIN_CELLS {
                rest.partition_point(|c| c.0 >> 2 == first.0 >> 2)
            } else {
                1
            };
            if n == 4 {
                units.push(&rest[..4]);
            } else {
                units.extend((0..n).map(|m| &rest[m..m + 1]));
            }
            rest = &rest[n..];
        }
        units
    }

    /// The convex hull of a unit's pieces ([`Grid::units`]).
    pub(super) fn unit_polygon(&self, unit: &Live) -> Option<Polygon> {
        if let [(code, piece)] = unit {
            return self.piece_polygon(*code, piece);
        }
        let points: Vec<[f64; 2]> = unit
            .iter()
            .filter_map(|(code, piece)| self.piece_polygon(*code, piece))
            .flatten()
            .collect();
        let hull = polygon::hull(points);
        (hull.len() >= 3).then_some(hull)
    }
}
