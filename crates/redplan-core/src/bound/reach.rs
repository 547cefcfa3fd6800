//! The reachable set of (eta, eta') along the path, over-approximated on a grid of cells.
//!
//! At each stage boundary s_k the set is a union of grid cells over eta in [-pi, pi) (the torque
//! model is 2 pi periodic in eta, so the set lives on the circle) and eta' in [-Y, Y] (Y proven
//! in [`super::prove_rate_range`]). A live cell is carried through stage k as follows.
//!
//! 1. **Tube.** A box B of (eta, eta') that holds every trajectory from the cell over the whole
//!    stage: with U(B) the eta'' admitted somewhere in B (from the torque enclosure over the
//!    stage's stretch of path times B), every trajectory that stays in B has eta' in
//!    Y0 + U [0, h] and eta in X0 + Y0 [0, h] + U [0, h^2/2]. If that set lies inside B's
//!    interior (relative to |eta'| <= Y), no trajectory can leave B (at the first exit it would
//!    be inside). A failed guess falls back to the box that |eta'| <= Y alone gives. Then B is
//!    shrunk to that set, and shrunk again, each time still a valid tube. If U(B) is empty the
//!    cell dies: a trajectory from it spends a positive stretch of path in B where no eta''
//!    keeps the torques within their limits. Long stages at large |eta'| are cut in substeps so
//!    that the tube stays narrow.
//! 2. **End set.** With eta'' anywhere in U = [u-, u+] (any measurable choice, so eta'' may vary
//!    inside the stage) the states reachable at the end from (x0, y0) with mean eta'' m lie in
//!    x0 + y1 h + h^2 [psi-(m), psi+(m)] with y1 = y0 + m h: the extremes are bang-bang
//!    (u+ then u-, or u- then u+), psi+(m) = -u-/2 - (m - u-)^2 / (2 (u+ - u-)) and psi-(m) =
//!    -u+/2 + (u+ - m)^2 / (2 (u+ - u-)), both decreasing in m. Each eta' row of the next grid
//!    gets the eta range this gives, and the cells it meets become live.
//!
//! The set at s = 0 is every cell (the start state is free). If no cell is live at some s_k, no
//! motion exists at any speed the proof covers.
//!
//! **Passes** ([`run_passes`]). A motion that keeps the limits over the whole path is, at every
//! s_k, both reachable from some start and able to go on to the end; the second set is the first
//! one of the reversed path (the time reversal of a motion has the same torques). So the forward
//! pass's sets cut a backward pass (the reversed path, eta' mirrored), whose sets cut the next
//! forward pass, and so on, each cut removing only states that lie on no such motion. A finer
//! grid's passes are cut the same way to the coarser grid's last sets ([`Within::refined`]).

use std::f64::consts::{PI, TAU};
use std::sync::Arc;
use std::time::Instant;

use rayon::prelude::*;

use super::column::Columns;
use super::interval::{self, Interval};
use super::model;
use super::polygon::{self, Piece, Polygon};
use super::{
    Admitted, Problem, Resolution, SpeedRange, Stretch, admissible, admissible_centred, admitted_taylor,
    affine, knots, path_box,
};
use crate::planar::kinematics::Elbow;
use crate::planner::Progress;

/// A grid of one refinement level.
#[derive(Debug, Clone)]
pub struct Grid {
    nx: usize,
    ny: usize,
    ymax: f64,
    dx: f64,
    dy: f64,
    knots: Vec<f64>,
    /// Depth of the quadtree over the cells: blocks of 2^depth x 2^depth cells are its roots.
    depth: u32,
    /// Roots along eta.
    rx: usize,
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    /// No cell is live at this stage boundary: the speeds are infeasible.
    Dies {
        /// The stage boundary index.
        stage: usize,
    },
    /// Some cell reaches the end of the path: nothing proven.
    Survives,
    /// The deadline passed.
    OutOfTime,
}

/// Margin (rad, rad/m) by which cell boxes are widened, against rounding in the grid arithmetic.
const MARGIN: f64 = 1e-12;
/// Substeps at most per stage and cell.
const MAX_SUBSTEPS: usize = 64;
/// Live cells at most at a stage boundary (before the run gives up, proving nothing).
const MAX_LIVE: usize = 1 << 22;
/// Roots of the quadtree: at least this many cells along each side of the grid are kept whole.
const MIN_ROOTS: usize = 8;

/// A free start carries this share of the stages (numerator, denominator) on the grid of half
/// the cells: about as long as its sets stay fat (docs/bound.md, "A coarse start").
const COARSE_START_SHARE: (usize, usize) = (5, 8);
/// The coarse start's grid has at least these cells along eta and eta' (coarser ones were
/// measured to cost more than they save: docs/bound.md, "A coarse start").
const COARSE_START_MIN: (usize, usize) = (256, 128);

/// Grids of at least this many cells around the circle carry their live cells in fours
/// ([`Grid::units`]); on coarser ones a block of four is too wide a start (on 64 x 32 cells
/// the speed-limited circle got no bound at all).
const FOURS_MIN_CELLS: usize = 256;

/// Live cells carried by one parallel task (small enough to spread a few hundred cells over the
/// threads, large enough that a task outweighs its scheduling).
const CELLS_PER_TASK: usize = 16;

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
    fn of(nx: usize, ny: usize, ymax: f64, knots: Vec<f64>) -> Self {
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
    fn code(&self, i: usize, j: usize) -> u64 {
        let mask = (1usize << self.depth) - 1;
        let root = ((j >> self.depth) * self.rx + (i >> self.depth)) as u64;
        (root << (2 * self.depth)) | spread((i & mask) as u64) | (spread((j & mask) as u64) << 1)
    }

    /// The cell (i, j) of a code.
    fn cell_of(&self, code: u64) -> (usize, usize) {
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
    fn cell_polygon(&self, i: usize, j: usize, piece: &Piece) -> Option<Polygon> {
        let (x0, y0) = self.corner(i as i64, j);
        polygon::polygon_of(piece, x0, y0, self.dx, self.dy)
    }

    /// The lower corner (eta, eta') of cell (k, j), k counted on from the turn [-pi, pi).
    fn corner(&self, k: i64, j: usize) -> (f64, f64) {
        (-PI + k as f64 * self.dx, -self.ymax + j as f64 * self.dy)
    }

    /// The box of the block of side 2^level cells whose first cell is (i, j).
    fn block(&self, i: usize, j: usize, level: u32) -> (Interval, Interval) {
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

    fn y_domain(&self) -> Interval {
        Interval::new(-self.ymax, self.ymax)
    }

    /// `y` cut to |eta'| <= Y (the whole range when they do not meet).
    fn clip_y(&self, y: Interval) -> Interval {
        y.intersect(self.y_domain()).unwrap_or(self.y_domain())
    }

    fn row(&self, y: f64) -> usize {
        (((y + self.ymax) / self.dy).floor().max(0.0) as usize).min(self.ny - 1)
    }
}

/// A tube: the box (eta, eta') every trajectory from a start set stays in over a stretch, and
/// the eta'' admitted in it (somewhere, `adm.u`, and as affine bounds in the state).
struct Tube {
    bx: Interval,
    by: Interval,
    adm: Admitted,
}

/// The context of one stage.
struct Stage<'a> {
    problem: &'a Problem<'a>,
    grid: &'a Grid,
    sign: f64,
    speed: &'a SpeedRange,
    /// The grid's column forms on this elbow ([`column`]).
    columns: Arc<Columns>,
}

impl<'a> Stage<'a> {
    fn new(problem: &'a Problem<'a>, grid: &'a Grid, sign: f64, speed: &'a SpeedRange) -> Self {
        let columns = problem.columns.columns(grid.nx, grid.ymax, &grid.knots, sign);
        Stage {
            problem,
            grid,
            sign,
            speed,
            columns,
        }
    }

    /// The eta'' admitted in the box (stretch `s` of stage k) x bx x by, from the column forms:
    /// `Err(())` when they do not cover the box.
    fn by_columns(
        &self,
        k: usize,
        s: (f64, f64),
        bx: Interval,
        by: Interval,
    ) -> Result<Option<Admitted>, ()> {
        self.columns.admitted(self.problem, self.speed, k, s, bx, by)
    }

    /// U(B): the eta'' admitted somewhere in B over the stretch `s` of stage k; `None` when
    /// none is.
    fn u_of(&self, k: usize, s: (f64, f64), bx: Interval, by: Interval) -> Option<Interval> {
        if let Ok(adm) = self.by_columns(k, s, bx, by) {
            return adm.map(|a| a.u);
        }
        let pb = path_box(self.problem.path, s.0, s.1);
        let enc = model::enclose(&self.problem.arm, self.sign, &pb, bx, Interval::point(1.0), by)?;
        admissible(&enc, &self.problem.limits, self.speed, Interval::point(1.0))
    }

    /// The eta'' admitted in the box with the affine bounds of its joints ([`Admitted`]).
    fn admitted(&self, k: usize, stretch: &Stretch, bx: Interval, by: Interval) -> Option<Admitted> {
        match self.by_columns(k, stretch.s, bx, by) {
            Ok(adm) => adm,
            Err(()) => admitted_taylor(self.problem, self.sign, self.speed, stretch, bx, by),
        }
    }

    /// The set reached over [0, h] from (x0, y0) with eta'' in u.
    fn inner(&self, x0: Interval, y0: Interval, u: Interval, h: f64) -> (Interval, Interval) {
        let hs = Interval::new(0.0, h);
        let hh = Interval::new(0.0, interval::next_up(0.5 * h * h));
        let x = x0 + y0 * hs + u * hh;
        (x, self.grid.clip_y(y0 + u * hs))
    }

    /// A valid tube (B, U(B)) over the stretch from the box (x0, y0): `Ok(None)` when the box
    /// dies, `Err(())` when no tube was found from a guess (the caller splits the stretch or
    /// falls back to [`Stage::fallback`]).
    #[allow(clippy::type_complexity)]
    fn tube(
        &self,
        k: usize,
        stretch: &Stretch,
        h: f64,
        x0: Interval,
        y0: Interval,
    ) -> Result<Option<Tube>, ()> {
        let ymax = self.grid.ymax;
        let inside_y =
            |b: Interval, i: Interval| (b.lo < i.lo || b.lo <= -ymax) && (i.hi < b.hi || b.hi >= ymax);
        // Guesses grown from the start box. The first holds the start box strictly inside (in
        // eta' relative to |eta'| <= Y), so an empty U there kills the box: a trajectory from it
        // stays inside for a positive stretch.
        let (mut bx, mut by) = (
            (x0 + y0 * Interval::new(0.0, h)).inflate(0.01 * x0.width() + 1e-9),
            self.grid.clip_y(y0.inflate(0.01 * y0.width() + 1e-9)),
        );
        for _ in 0..4 {
            let Some(u) = self.u_of(k, stretch.s, bx, by) else {
                return Ok(None);
            };
            if !u.is_bounded() {
                return Err(());
            }
            let (ix, iy) = self.inner(x0, y0, u, h);
            let gx = bx.hull(ix);
            let gy = by.hull(iy);
            let cx = gx.inflate(0.1 * gx.width() + 1e-9);
            let cy = self.grid.clip_y(gy.inflate(0.1 * gy.width() + 1e-9));
            // The candidate holds the start box strictly inside, so an empty U kills the box.
            let Some(uc) = self.u_of(k, stretch.s, cx, cy) else {
                return Ok(None);
            };
            if !uc.is_bounded() {
                return Err(());
            }
            let (ix, iy) = self.inner(x0, y0, uc, h);
            if cx.contains_strictly(ix) && inside_y(cy, iy) {
                return Ok(self.tighten(k, stretch, h, x0, y0, ix, iy));
            }
            bx = cx;
            by = cy;
        }
        Err(())
    }

    /// The tube that |eta'| <= Y alone gives (always valid), tightened.
    fn fallback(&self, k: usize, stretch: &Stretch, h: f64, x0: Interval, y0: Interval) -> Option<Tube> {
        let ymax = self.grid.ymax;
        let bx = x0 + Interval::new(-ymax, ymax) * Interval::new(0.0, h);
        self.tighten(k, stretch, h, x0, y0, bx, self.grid.y_domain())
    }

    /// Shrinks a valid tube: B -> B meet (the set reached with U(B)), still valid each time
    /// (every box is a valid tube, and a U over a box holds over its parts). Where the column
    /// forms cover B, one evaluation of them gives the Taylor U and the affine bounds that move
    /// the pieces, and that U shrinks it (a centred U shrinking it first left the same sets on
    /// the default at a quarter more evaluations). Elsewhere the box's own centred U
    /// ([`admissible_centred`], cheaper than its Taylor form) shrinks it first, and the Taylor
    /// forms over the shrunk box give the bounds and a U tighter still.
    #[allow(clippy::too_many_arguments)]
    fn tighten(
        &self,
        k: usize,
        stretch: &Stretch,
        h: f64,
        x0: Interval,
        y0: Interval,
        mut bx: Interval,
        mut by: Interval,
    ) -> Option<Tube> {
        let adm = match self.by_columns(k, stretch.s, bx, by) {
            Ok(adm) => adm?,
            Err(()) => {
                let u = admissible_centred(self.problem, self.sign, self.speed, stretch, bx, by)?;
                let (ix, iy) = self.inner(x0, y0, u, h);
                bx = bx.intersect(ix)?;
                by = by.intersect(iy)?;
                let mut adm = self.admitted(k, stretch, bx, by)?;
                adm.u = adm.u.intersect(u)?;
                adm
            }
        };
        let (ix, iy) = self.inner(x0, y0, adm.u, h);
        bx = bx.intersect(ix)?;
        by = by.intersect(iy)?;
        Some(Tube { bx, by, adm })
    }

    /// Carries a convex polygon of states through stage k: the stage is cut into substeps short
    /// enough for its eta' to move eta by about a cell, and a substep whose tube is not found is
    /// halved (up to 4 times) before the fallback tube is used. Each substep's end set is the
    /// polygon moved by the flow with the tube's eta'' ([`polygon::flow`]), cut by the tube.
    /// `None` when nothing reaches the end of the stage.
    fn advance(&self, k: usize, start: Polygon) -> Option<Polygon> {
        let (s0, s1) = (self.grid.knots[k], self.grid.knots[k + 1]);
        let ((xl, xh), (yl, yh)) = polygon::bounds(&start);
        let ymag = yl.abs().max(yh.abs());
        let substeps =
            ((ymag * (s1 - s0) / (xh - xl).max(self.grid.dx)).ceil() as usize).clamp(1, MAX_SUBSTEPS);
        // Pending stretches, last first; each with its halving depth.
        let mut pending: Vec<(f64, f64, usize)> = (0..substeps)
            .rev()
            .map(|m| {
                let a = s0 + (s1 - s0) * m as f64 / substeps as f64;
                let b = if m + 1 == substeps {
                    s1
                } else {
                    s0 + (s1 - s0) * (m + 1) as f64 / substeps as f64
                };
                (a, b, 0)
            })
            .collect();
        let mut poly = start;
        while let Some((a, b, depth)) = pending.pop() {
            let stretch = Stretch::new(self.problem.path, a, b);
            let h = b - a;
            let ((xl, xh), (yl, yh)) = polygon::bounds(&poly);
            let (x0, y0) = (
                Interval::new(xl, xh).inflate(MARGIN),
                Interval::new(yl, yh).inflate(MARGIN),
            );
            let tube = match self.tube(k, &stretch, h, x0, y0) {
                Ok(t) => t,
                Err(()) if depth < 4 => {
                    let m = 0.5 * (a + b);
                    pending.push((m, b, depth + 1));
                    pending.push((a, m, depth + 1));
                    continue;
                }
                Err(()) => self.fallback(k, &stretch, h, x0, y0),
            };
            let Tube { bx, by, adm } = tube?;
            let u = adm.u;
            if !(bx.is_bounded() && by.is_bounded()) {
                return None;
            }
            // Every trajectory stays in the tube, so the end set is cut by it (and is the tube
            // itself when U is unbounded).
            let moved = if u.is_bounded() {
                let flowed = polygon::flow(&poly, u.lo, u.hi, h);
                affine::cut(flowed, &poly, a, h, &adm, u, [self.grid.dx, self.grid.dy])?
            } else {
                box_polygon(bx, by)
            };
            poly = polygon::clip_box(&moved, (bx.lo, bx.hi), (by.lo, by.hi))?;
        }
        Some(poly)
    }

    /// Whether no eta'' is admitted anywhere over stage k in a box grown around (bx, by), so no
    /// trajectory from (bx, by) lives through the stage (the test of [`Stage::tube`]'s first
    /// guess, without a tube).
    fn dead_block(&self, k: usize, bx: Interval, by: Interval) -> bool {
        let gx = bx.inflate(0.01 * bx.width() + 1e-9);
        let gy = self.grid.clip_y(by.inflate(0.01 * by.width() + 1e-9));
        self.u_of(k, (self.grid.knots[k], self.grid.knots[k + 1]), gx, gy)
            .is_none()
    }

    /// Splits a polygon of states over the cells it meets: each cell gets the octagon holding
    /// its part ([`polygon::piece_of`], in the cell's units).
    fn distribute(&self, poly: &[[f64; 2]], out: &mut Vec<(u64, Piece)>) {
        let g = self.grid;
        let ((xl, xh), (yl, yh)) = polygon::bounds(poly);
        let (yl, yh) = (yl.max(-g.ymax), yh.min(g.ymax));
        if yl > yh {
            return;
        }
        let rows = g.row(yl)..=g.row(yh);
        if !(xl.is_finite() && xh.is_finite()) || xh - xl >= TAU - 2.0 * g.dx {
            // Round the whole circle: every cell of the rows, whole.
            for j in rows {
                out.extend((0..g.nx).map(|i| (g.code(i, j), polygon::whole())));
            }
            return;
        }
        let (a, b) = (
            ((xl + PI) / g.dx).floor() as i64,
            ((xh + PI) / g.dx).floor() as i64,
        );
        for j in rows {
            let cy = g.corner(0, j).1;
            let Some(row) = polygon::clip_range(poly, 1, (cy, cy + g.dy)) else {
                continue;
            };
            for k in a..=b {
                let cx = g.corner(k, j).0;
                let Some(part) = polygon::clip_range(&row, 0, (cx, cx + g.dx)) else {
                    continue;
                };
                let local: Vec<[f64; 2]> = part
                    .iter()
                    .map(|p| [(p[0] - cx) / g.dx, (p[1] - cy) / g.dy])
                    .collect();
                let i = k.rem_euclid(g.nx as i64) as usize;
                out.push((g.code(i, j), polygon::piece_of(&local)));
            }
        }
    }
}

/// A live set: sorted cell codes and their pieces.
pub type Live = [(u64, Piece)];

/// The box (x, y) as a polygon.
fn box_polygon(x: Interval, y: Interval) -> Polygon {
    vec![[x.lo, y.lo], [x.hi, y.lo], [x.hi, y.hi], [x.lo, y.hi]]
}

/// Sorts pieces by cell and merges those of one cell (the octagon holding them all); the result
/// does not depend on the order they came in, so not on the thread count.
fn merge_pieces(pieces: &mut Vec<(u64, Piece)>) {
    pieces.sort_unstable_by_key(|p| p.0);
    pieces.dedup_by(|later, kept| {
        if later.0 == kept.0 {
            kept.1 = polygon::merge(&kept.1, &later.1);
            true
        } else {
            false
        }
    });
}

/// Runs the over-approximation for every speed of `speed` on one elbow branch.
pub fn run(
    problem: &Problem,
    grid: &Grid,
    elbow: Elbow,
    speed: &SpeedRange,
    deadline: Instant,
    progress: &dyn Progress,
) -> Outcome {
    run_traced(problem, grid, elbow, speed, deadline, progress, &mut |_| {})
}

/// [`run`], showing `inspect` the live set (sorted codes and their pieces) at every stage
/// boundary after the start.
///
/// The live set is sparse: a sorted list of cell codes (see [`Grid::code`]), in which every block
/// of the quadtree over the cells is a contiguous range. At s = 0, where every cell is live, a
/// stage is carried block by block: a block that admits no eta'' anywhere dies whole, any other
/// is split into its four children, down to the single cells whose end sets are marked, so whole
/// regions of the (eta, eta') plane that admit no eta'' die at once. Later stages carry the live
/// cells one by one, in chunks spread over the threads.
pub fn run_traced(
    problem: &Problem,
    grid: &Grid,
    elbow: Elbow,
    speed: &SpeedRange,
    deadline: Instant,
    progress: &dyn Progress,
    inspect: &mut dyn FnMut(&Live),
) -> Outcome {
    run_pass(
        problem,
        grid,
        elbow,
        speed,
        &Within::default(),
        deadline,
        progress,
        inspect,
    )
}

/// What a pass may keep: at stage boundary k, only the states of `sets[k]` (every state when
/// `None`, or when `sets` is shorter). Each set holds every state at s_k of every motion that
/// keeps the limits over the whole path, so the live set may be cut to it soundly.
#[derive(Debug, Clone, Default)]
pub struct Within {
    sets: Vec<Option<Vec<(u64, Piece)>>>,
}

impl Within {
    fn at(&self, k: usize) -> Option<&[(u64, Piece)]> {
        self.sets.get(k).and_then(|s| s.as_deref())
    }

    /// The states both allow, boundary by boundary (sets of one grid): each holds every state of
    /// every motion that keeps the limits, so their meet does too.
    pub fn meet(self, other: &Within) -> Within {
        let n = self.sets.len().max(other.sets.len());
        let mut mine = self.sets;
        mine.resize(n, None);
        let sets = mine
            .into_iter()
            .enumerate()
            .map(|(k, set)| match (set, other.at(k)) {
                (Some(a), Some(b)) => Some(intersect(a, b)),
                (Some(a), None) => Some(a),
                (None, b) => b.map(<[_]>::to_vec),
            })
            .collect();
        Within { sets }
    }
}

/// The states of `live` that are also in `keep`: cell by cell, the meet of the two octagons
/// (both sorted by code; a cell whose meet is empty is dropped).
fn intersect(live: Vec<(u64, Piece)>, keep: &[(u64, Piece)]) -> Vec<(u64, Piece)> {
    let mut out = Vec::with_capacity(live.len().min(keep.len()));
    let mut rest = keep;
    for (code, piece) in live {
        let at = rest.partition_point(|x| x.0 < code);
        rest = &rest[at..];
        if let Some(&(c, ref other)) = rest.first()
            && c == code
        {
            let met = polygon::meet(&piece, other);
            if !polygon::is_empty(&met) {
                out.push((code, met));
            }
        }
    }
    out
}

impl Grid {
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
    fn mirrored(&self, live: &Live) -> Vec<(u64, Piece)> {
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
}

/// Runs forward and backward passes (docs/bound.md, "Forward and backward passes"), each cut to
/// `within` (sets at this grid's stage boundaries, seen forward) and to the passes before it.
/// The forward pass over-approximates the states reachable from any start; the backward pass,
/// the forward pass of the reversed path ([`crate::planar::path::Path::reversed`], eta' mirrored),
/// starts from the forward pass's end set and is cut at every boundary to the forward set
/// there, so it over-approximates the states that some motion reaches *and* from which some
/// motion reaches the end; the next pass goes forward again, and so on, `passes` in all. Every
/// cut removes only states on no motion that keeps the limits over the whole path, so a pass
/// that empties proves the speeds infeasible. When all pass, the last pass's sets (seen
/// forward, the start included) are returned too: what a finer grid may be cut to.
#[allow(clippy::too_many_arguments)]
pub fn run_passes(
    forward: &Problem,
    backward: &Problem,
    grid: &Grid,
    elbow: Elbow,
    speed: &SpeedRange,
    passes: usize,
    within: Within,
    deadline: Instant,
    progress: &dyn Progress,
) -> (Outcome, Option<Within>) {
    let reversed = grid.reversed();
    let stages = grid.knots.len() - 1;
    let mut within = within;
    for pass in 0..passes.max(1) {
        let (problem, g) = if pass % 2 == 0 {
            (forward, grid)
        } else {
            (backward, &reversed)
        };
        // This pass's sets at every boundary, the start included.
        let mut sets: Vec<Option<Vec<(u64, Piece)>>> = vec![within.at(0).map(<[_]>::to_vec)];
        let out = run_pass(
            problem,
            g,
            elbow,
            speed,
            &within,
            deadline,
            progress,
            &mut |live| sets.push(Some(live.to_vec())),
        );
        if out != Outcome::Survives || sets.len() != stages + 1 {
            return (out, None);
        }
        if pass + 1 == passes.max(1) && pass % 2 == 0 {
            return (out, Some(Within { sets }));
        }
        // The next pass runs the other way: its boundary m is this pass's boundary K - m.
        within = Within {
            sets: sets
                .iter()
                .rev()
                .map(|set| set.as_ref().map(|l| g.mirrored(l)))
                .collect(),
        };
    }
    // The last pass ran backward: `within` holds its sets seen forward.
    (Outcome::Survives, Some(within))
}

impl Within {
    /// The sets of a coarser grid's passes seen on `fine`, a grid of twice the cells along each
    /// side over the same eta' range: each cell of a set becomes its four children, each with
    /// the part of the parent's octagon inside it (in the child's units), at every boundary of
    /// `fine` that is a boundary of `coarse` (the others are left free).
    pub fn refined(&self, coarse: &Grid, fine: &Grid) -> Within {
        debug_assert!(fine.nx == 2 * coarse.nx && fine.ny == 2 * coarse.ny && fine.ymax == coarse.ymax);
        let sets = fine
            .knots
            .iter()
            .map(|s| {
                let k = coarse.knots.binary_search_by(|x| x.total_cmp(s)).ok()?;
                Some(refine_set(coarse, fine, self.at(k)?))
            })
            .collect();
        Within { sets }
    }
}

/// A set of `coarse` seen on `fine` (twice the cells along each side): each cell becomes its
/// four children, each with the part of the parent's piece inside it.
fn refine_set(coarse: &Grid, fine: &Grid, set: &Live) -> Vec<(u64, Piece)> {
    let mut out = Vec::with_capacity(4 * set.len());
    for (code, piece) in set {
        let (i, j) = coarse.cell_of(*code);
        for (a, b) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            let child = polygon::child(piece, a, b);
            if !polygon::is_empty(&child) {
                out.push((fine.code(2 * i + a, 2 * j + b), child));
            }
        }
    }
    out.sort_unstable_by_key(|p| p.0);
    out
}

impl Grid {
    /// The grid of half the cells along each side over the same stages and eta' range; `None`
    /// when a side is odd.
    fn coarser(&self) -> Option<Grid> {
        if !self.nx.is_multiple_of(2) || !self.ny.is_multiple_of(2) {
            return None;
        }
        Some(Grid::of(self.nx / 2, self.ny / 2, self.ymax, self.knots.clone()))
    }
}

/// [`run_traced`] from the states `within` allows at s = 0 (every state when it allows all),
/// each stage boundary's live set cut to what `within` allows there. A free start (`within`
/// allows every state over the first [`COARSE_START_SHARE`] of the stages) carries those stages
/// on the grid of half the cells ([`Grid::coarser`]) and then goes on from its sets split into
/// the cells of `grid` (docs/bound.md, "A coarse start"); `inspect` sees every boundary on
/// `grid`.
#[allow(clippy::too_many_arguments)]
fn run_pass(
    problem: &Problem,
    grid: &Grid,
    elbow: Elbow,
    speed: &SpeedRange,
    within: &Within,
    deadline: Instant,
    progress: &dyn Progress,
    inspect: &mut dyn FnMut(&Live),
) -> Outcome {
    let stages = grid.knots.len() - 1;
    let start = stages * COARSE_START_SHARE.0 / COARSE_START_SHARE.1;
    let mut live = within.at(0).map(<[_]>::to_vec);
    let mut first = 0;
    if start > 0
        && (0..=start).all(|k| within.at(k).is_none())
        && let Some(coarse) = grid
            .coarser()
            .filter(|c| c.nx >= COARSE_START_MIN.0 && c.ny >= COARSE_START_MIN.1)
    {
        let on_grid = |set: &Live| refine_set(&coarse, grid, set);
        let free = Within::default();
        match run_stages(
            problem,
            &coarse,
            elbow,
            speed,
            &free,
            0..start,
            None,
            deadline,
            progress,
            &mut |set| inspect(&on_grid(set)),
        ) {
            Ok(set) => {
                live = Some(on_grid(&set));
                first = start;
            }
            Err(outcome) => return outcome,
        }
    }
    match run_stages(
        problem,
        grid,
        elbow,
        speed,
        within,
        first..stages,
        live,
        deadline,
        progress,
        inspect,
    ) {
        Ok(_) => Outcome::Survives,
        Err(outcome) => outcome,
    }
}

/// Stages `range` of a pass from `live` (every cell, whole, when `None`), each boundary's set cut
/// to what `within` allows there and shown to `inspect`: the live set at the end of the range, or
/// how the pass ended before it (`Survives` also when too many cells are live to go on).
#[allow(clippy::too_many_arguments)]
fn run_stages(
    problem: &Problem,
    grid: &Grid,
    elbow: Elbow,
    speed: &SpeedRange,
    within: &Within,
    range: std::ops::Range<usize>,
    mut live: Option<Vec<(u64, Piece)>>,
    deadline: Instant,
    progress: &dyn Progress,
    inspect: &mut dyn FnMut(&Live),
) -> Result<Vec<(u64, Piece)>, Outcome> {
    let stage = Stage::new(problem, grid, elbow.sign(), speed);
    let roots = grid.rx * (grid.ny >> grid.depth);
    for k in range {
        if Instant::now() > deadline {
            return Err(Outcome::OutOfTime);
        }
        // At the free start the quadtree's roots are the work (whole blocks may die at once);
        // later the live cells in chunks, which spreads them evenly over the threads where the
        // roots holding them would not (they gather in a few roots).
        let reached: Vec<Option<Vec<(u64, Piece)>>> = match &live {
            None => (0..roots)
                .into_par_iter()
                .map(|r| {
                    let mut out = Vec::new();
                    let block = Block {
                        i: (r % grid.rx) << grid.depth,
                        j: (r / grid.rx) << grid.depth,
                        level: grid.depth,
                    };
                    stage.carry(k, block, deadline, &mut out).then(|| {
                        merge_pieces(&mut out);
                        out
                    })
                })
                .collect(),
            Some(cells) => grid
                .units(cells)
                .par_chunks(CELLS_PER_TASK)
                .map(|chunk| {
                    if Instant::now() > deadline {
                        return None;
                    }
                    let mut out = Vec::new();
                    for unit in chunk {
                        stage.carry_unit(k, unit, &mut out);
                        if out.len() > 4 * MAX_LIVE {
                            return None;
                        }
                    }
                    merge_pieces(&mut out);
                    Some(out)
                })
                .collect(),
        };
        let Some(reached) = reached.into_iter().collect::<Option<Vec<Vec<(u64, Piece)>>>>() else {
            return Err(if Instant::now() > deadline {
                Outcome::OutOfTime
            } else {
                Outcome::Survives
            });
        };
        let mut next = reached.concat();
        merge_pieces(&mut next);
        if let Some(keep) = within.at(k + 1) {
            next = intersect(next, keep);
        }
        progress.advance(1);
        inspect(&next);
        if next.is_empty() {
            return Err(Outcome::Dies { stage: k + 1 });
        }
        if next.len() > MAX_LIVE {
            // Too many to carry: nothing is proven (which is always sound).
            return Err(Outcome::Survives);
        }
        live = Some(next);
    }
    Ok(live.unwrap_or_default())
}

/// A block of the quadtree: 2^level x 2^level cells from cell (i, j).
#[derive(Debug, Clone, Copy)]
struct Block {
    i: usize,
    j: usize,
    level: u32,
}

impl Grid {
    /// The live cells in the units a stage carries them: on a grid of [`FOURS_MIN_CELLS`] or more
    /// around, the four cells of a 2 x 2 block of the quadtree together when all four are live
    /// (docs/bound.md, "Cells carried in fours"), any other cell alone.
    fn units<'l>(&self, cells: &'l Live) -> Vec<&'l Live> {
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
    fn unit_polygon(&self, unit: &Live) -> Option<Polygon> {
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

impl Stage<'_> {
    /// Carries a unit of live cells ([`Grid::units`]) through stage k as one polygon, the hull
    /// of their pieces, collecting the pieces it reaches in `out`.
    fn carry_unit(&self, k: usize, unit: &Live, out: &mut Vec<(u64, Piece)>) {
        if let Some(start) = self.grid.unit_polygon(unit)
            && let Some(end) = self.advance(k, start)
        {
            self.distribute(&end, out);
        }
    }

    /// Carries every cell of a block, whole, through stage k (the free start), collecting the
    /// pieces they reach in `out`. False when the deadline passed or `out` grew beyond
    /// [`MAX_LIVE`] (nothing is proven then).
    fn carry(&self, k: usize, block: Block, deadline: Instant, out: &mut Vec<(u64, Piece)>) -> bool {
        if block.level == 0 {
            let cell = [(self.grid.code(block.i, block.j), polygon::whole())];
            self.carry_unit(k, &cell, out);
            return out.len() <= 4 * MAX_LIVE;
        }
        let (bx, by) = self.grid.block(block.i, block.j, block.level);
        if Instant::now() > deadline {
            return false;
        }
        // At s = 0, the whole block first: if no eta'' is admitted anywhere in a box holding it
        // strictly inside (in eta' relative to |eta'| <= Y), over the whole stage, then every
        // trajectory from it spends a positive stretch where none is, and none of its cells
        // lives. One enclosure per block: carrying the block through the stage (tubes, halved
        // stretches and the fallback for a box this large) killed hardly more and cost twice the
        // stage. Later the live cells lie near the states the torques allow, where blocks seldom
        // die whole: carrying them there cost a quarter of the run and saved nothing.
        if self.dead_block(k, bx, by) {
            return true;
        }
        let half = 1usize << (block.level - 1);
        for q in 0..4u64 {
            let child = Block {
                i: block.i + (q & 1) as usize * half,
                j: block.j + (q >> 1) as usize * half,
                level: block.level - 1,
            };
            if !self.carry(k, child, deadline, out) {
                return false;
            }
        }
        true
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use crate::bound::Limits;
    use crate::bound::model::ArmModel;
    use crate::planner::NoProgress;
    use crate::scenario::Scenario;

    /// The proof's problem of a scenario.
    fn problem_of<'a>(scenario: &Scenario, path: &'a crate::planar::path::Path) -> Problem<'a> {
        Problem {
            arm: ArmModel::new(scenario.arm.planar().expect("a planar arm")).unwrap(),
            limits: Limits::of(scenario.arm.planar().expect("a planar arm")),
            path,
            columns: Default::default(),
        }
    }

    /// The global planner's certified default motion: its speed, elbow branch and its state
    /// (eta, eta') at any s, by cubic Hermite interpolation of the samples (eta' is the hand's
    /// rate q1' + q2' + q3' over the hand speed).
    fn certified_motion() -> (f64, Elbow, impl Fn(f64) -> (f64, f64)) {
        let scenario = Scenario::paper();
        let plan = crate::plan(&scenario, crate::planner::PlannerKind::Global, &NoProgress).unwrap();
        assert!(plan.certificate.ok);
        let v = plan.speed;
        let elbow = if plan.samples[0].q[1] >= 0.0 {
            Elbow::Positive
        } else {
            Elbow::Negative
        };
        let samples = plan.samples;
        let state = move |s: f64| {
            let i = samples.partition_point(|p| p.s <= s).clamp(1, samples.len() - 1) - 1;
            let (a, b) = (&samples[i], &samples[i + 1]);
            let h = b.s - a.s;
            let t = ((s - a.s) / h).clamp(0.0, 1.0);
            let (da, db) = (a.qd.iter().sum::<f64>() / v, b.qd.iter().sum::<f64>() / v);
            let (h00, h10, h01, h11) = (
                2.0 * t.powi(3) - 3.0 * t * t + 1.0,
                t.powi(3) - 2.0 * t * t + t,
                -2.0 * t.powi(3) + 3.0 * t * t,
                t.powi(3) - t * t,
            );
            let eta = h00 * a.eta + h10 * h * da + h01 * b.eta + h11 * h * db;
            let deta = ((6.0 * t * t - 6.0 * t) * a.eta
                + (3.0 * t * t - 4.0 * t + 1.0) * h * da
                + (-6.0 * t * t + 6.0 * t) * b.eta
                + (3.0 * t * t - 2.0 * t) * h * db)
                / h;
            (eta, deta)
        };
        // eta' is the rate of the hand orientation q1 + q2 + q3 along the path.
        let (e0, _) = state(1e-3);
        let (e1, d) = state(1e-3 + 1e-6);
        assert!(
            ((e1 - e0) / 1e-6 - d).abs() < 1e-2 * (1.0 + d.abs()),
            "eta' is not d eta / ds"
        );
        (v, elbow, state)
    }

    /// Whether a live set holds the state (eta, eta'): in the polygon of its cell or of a
    /// neighbour (the interpolated motion may cross a cell side), margins included.
    fn holds(grid: &Grid, live: &Live, (eta, deta): (f64, f64)) -> bool {
        let eta = (eta + PI).rem_euclid(TAU) - PI;
        let (i, j) = grid.cell_at(eta, deta).unwrap();
        (-1i64..=1).any(|di| {
            (-1i64..=1).any(|dj| {
                let ci = (i as i64 + di).rem_euclid(grid.nx as i64) as usize;
                let cj = j as i64 + dj;
                if cj < 0 || cj >= grid.ny as i64 {
                    return false;
                }
                let code = grid.code_of((ci, cj as usize));
                let Ok(at) = live.binary_search_by_key(&code, |p| p.0) else {
                    return false;
                };
                let poly = grid.piece_polygon(code, &live[at].1).unwrap();
                [-TAU, 0.0, TAU]
                    .iter()
                    .any(|turn| polygon::contains(&poly, [eta + turn, deta], 1e-9))
            })
        })
    }

    /// The default scenario, its path and the path reversed (the problems borrow the paths).
    fn default_paths() -> (Scenario, crate::planar::path::Path, crate::planar::path::Path) {
        let scenario = Scenario::paper();
        let path = scenario.build_path().unwrap();
        let reversed = path.reversed();
        (scenario, path, reversed)
    }

    /// The stage boundaries of `grid` whose set in `sets` does not hold the motion `state`.
    fn misses(grid: &Grid, sets: &Within, state: &dyn Fn(f64) -> (f64, f64)) -> Vec<usize> {
        (0..grid.knots().len())
            .filter(|&k| !holds(grid, sets.at(k).unwrap(), state(grid.knots()[k])))
            .collect()
    }

    /// A motion that keeps the limits must stay inside the over-approximation: the global
    /// planner's certified default motion, at every stage boundary, lies in a live piece, with
    /// the proof run for every speed from 0.99 times the certified one (the certificate allows
    /// 0.1 % of torque).
    #[test]
    #[cfg_attr(debug_assertions, ignore = "a minute unoptimised: run with --release")]
    fn the_live_sets_hold_a_certified_motion() {
        let (v, elbow, state) = certified_motion();
        let scenario = Scenario::paper();
        let path = scenario.build_path().unwrap();
        let problem = problem_of(&scenario, &path);
        let resolution = Resolution {
            eta_cells: 512,
            deta_cells: 256,
            stages: 64,
        };
        let grid = Grid::new(&problem, resolution, 400.0);
        let far = Instant::now() + std::time::Duration::from_secs(3600);
        let mut boundary = 0;
        let mut misses = Vec::new();
        let outcome = run_traced(
            &problem,
            &grid,
            elbow,
            &SpeedRange::from(0.99 * v),
            far,
            &NoProgress,
            &mut |live| {
                boundary += 1;
                let at = state(grid.knots()[boundary]);
                if !holds(&grid, live, at) {
                    misses.push((boundary, at));
                }
            },
        );
        assert_eq!(outcome, Outcome::Survives);
        assert!(
            misses.is_empty(),
            "the certified motion leaves the live set at {misses:?}"
        );
        assert_eq!(boundary, grid.knots().len() - 1);
    }

    /// The same for the forward and backward passes and the levels cut to the coarser level's
    /// sets: at every stage boundary of two levels (512 x 256 x 64, then 1024 x 512 x 256), the
    /// sets the last of three passes leaves (each cut to every pass before it, so the smallest)
    /// hold the certified motion, the start included. Seen failing with the backward pass run
    /// on the forward path (its eta' mirrored but the path not reversed).
    #[test]
    #[cfg_attr(debug_assertions, ignore = "minutes unoptimised: run with --release")]
    fn the_passes_and_levels_hold_a_certified_motion() {
        let (v, elbow, state) = certified_motion();
        let (scenario, path, reversed) = default_paths();
        let problem = problem_of(&scenario, &path);
        let backward = problem_of(&scenario, &reversed);
        let far = Instant::now() + std::time::Duration::from_secs(3600);
        let mut within = Within::default();
        let mut coarser: Option<Grid> = None;
        for level in 0..2 {
            let resolution = Resolution {
                eta_cells: 512 << level,
                deta_cells: 256 << level,
                stages: 64 << (2 * level),
            };
            let grid = Grid::new(&problem, resolution, 400.0);
            if let Some(c) = &coarser {
                within = within.refined(c, &grid);
            }
            let (outcome, sets) = run_passes(
                &problem,
                &backward,
                &grid,
                elbow,
                &SpeedRange::from(0.99 * v),
                3,
                within,
                far,
                &NoProgress,
            );
            assert_eq!(outcome, Outcome::Survives, "level {level}");
            let sets = sets.unwrap();
            assert_eq!(sets.sets.len(), grid.knots().len());
            let misses = misses(&grid, &sets, &state);
            assert!(
                misses.is_empty(),
                "level {level}: the certified motion leaves the sets at boundaries {misses:?}"
            );
            within = sets;
            coarser = Some(grid);
        }
    }

    /// A test at a higher speed may be cut to the sets a test at a lower one left
    /// (`bound::Memory`): the passes at 0.99 times the certified speed survive, the passes at
    /// 0.995 times it cut to their sets survive too, and the certified motion lies in what the
    /// second leaves at every boundary, the start included, and they are no larger than the sets
    /// they were cut to. (Level 0 cannot tell 1.01 times the certified speed from 0.99 times it:
    /// the same check passes with the first test at 1.01; the meet itself is checked exactly in
    /// `the_meet_of_two_sets_holds_what_both_hold`.)
    #[test]
    #[cfg_attr(debug_assertions, ignore = "minutes unoptimised: run with --release")]
    fn the_sets_of_a_lower_speed_cut_a_higher_one_and_hold_a_certified_motion() {
        let (v, elbow, state) = certified_motion();
        let (scenario, path, reversed) = default_paths();
        let problem = problem_of(&scenario, &path);
        let backward = problem_of(&scenario, &reversed);
        let far = Instant::now() + std::time::Duration::from_secs(3600);
        let resolution = Resolution {
            eta_cells: 512,
            deta_cells: 256,
            stages: 64,
        };
        let grid = Grid::new(&problem, resolution, 400.0);
        let run = |speed: f64, within: Within| {
            let range = SpeedRange::from(speed);
            run_passes(
                &problem,
                &backward,
                &grid,
                elbow,
                &range,
                3,
                within,
                far,
                &NoProgress,
            )
        };
        let (outcome, lower) = run(0.99 * v, Within::default());
        assert_eq!(outcome, Outcome::Survives);
        let lower = lower.unwrap();
        let (outcome, higher) = run(0.995 * v, Within::default().meet(&lower));
        assert_eq!(outcome, Outcome::Survives);
        let higher = higher.unwrap();
        let misses = misses(&grid, &higher, &state);
        assert!(
            misses.is_empty(),
            "the certified motion leaves the cut sets at {misses:?}"
        );
        let (cut, alone): (usize, usize) = (
            higher.sets.iter().flatten().map(Vec::len).sum(),
            lower.sets.iter().flatten().map(Vec::len).sum(),
        );
        assert!(
            cut <= alone,
            "the cut sets ({cut} cells) are larger than the ones cut to ({alone})"
        );
    }

    /// `Within::meet` keeps a state exactly when both sets hold it (random pieces on one grid).
    #[test]
    fn the_meet_of_two_sets_holds_what_both_hold() {
        let scenario = Scenario::paper();
        let path = scenario.build_path().unwrap();
        let problem = problem_of(&scenario, &path);
        let resolution = Resolution {
            eta_cells: 16,
            deta_cells: 8,
            stages: 2,
        };
        let grid = Grid::new(&problem, resolution, 400.0);
        let mut seed = 7u64;
        let mut next = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        // A set: some cells, each with the octagon of a random triangle in it (cell units).
        let set = |next: &mut dyn FnMut() -> f64| {
            let mut cells: Vec<(u64, Piece)> = (0..40)
                .map(|_| {
                    let cell = ((next() * 16.0) as usize, (next() * 8.0) as usize);
                    let tri: Vec<[f64; 2]> = (0..3).map(|_| [next(), next()]).collect();
                    (grid.code_of(cell), polygon::piece_of(&tri))
                })
                .collect();
            merge_pieces(&mut cells);
            cells
        };
        let a = set(&mut next);
        let b = set(&mut next);
        let within = |s: &Vec<(u64, Piece)>| Within {
            sets: vec![Some(s.clone()), None, None],
        };
        let met = within(&a).meet(&Within {
            sets: vec![Some(b.clone()), Some(b.clone())],
        });
        assert_eq!(met.sets.len(), 3);
        assert_eq!(met.at(1), Some(&b[..]), "a free boundary takes the other set");
        assert!(met.at(2).is_none(), "free in both stays free");
        let (met0, mut inside, mut outside) = (met.at(0).unwrap(), 0, 0);
        for _ in 0..20_000 {
            let p = (next() * TAU - PI, (next() * 2.0 - 1.0) * 400.0);
            let (i, j) = grid.cell_at(p.0, p.1).unwrap();
            let code = grid.code_of((i, j));
            let held = |s: &[(u64, Piece)]| {
                s.binary_search_by_key(&code, |c| c.0).is_ok_and(|at| {
                    let poly = grid.piece_polygon(code, &s[at].1).unwrap();
                    polygon::contains(&poly, [p.0, p.1], 1e-9)
                })
            };
            let both = held(&a) && held(&b);
            if both {
                inside += 1;
            } else {
                outside += 1;
            }
            assert!(!both || held(met0), "the meet loses {p:?}, held by both");
            assert!(
                !held(met0) || both,
                "the meet holds {p:?}, which one set does not"
            );
        }
        assert!(inside > 0 && outside > 0, "{inside} inside, {outside} outside");
    }

    /// One stage carried by [`Stage::advance`] (tubes, the flow with the tube's eta'' and its cut
    /// by the affine bounds) holds the end of every admitted trajectory from the piece: cells
    /// along the certified default motion, random starts in them and random bang-bang eta''
    /// between the ends the planners' own torque model admits at each point (any speed from
    /// 0.99 of the certified one up), integrated in small steps; the extreme ones start on the
    /// cell's boundary and switch once at most. The same from the block of four cells holding
    /// it, carried as one unit ([`Grid::units`]). Seen failing with the Taylor forms' remainder
    /// dropped, with their slopes set to 0, and with a unit of four carried as its first cell.
    #[test]
    #[cfg_attr(debug_assertions, ignore = "slow unoptimised: run with --release")]
    fn a_stage_holds_every_admitted_trajectory_from_its_piece() {
        let scenario = Scenario::paper();
        let plan = crate::plan(&scenario, crate::planner::PlannerKind::Global, &NoProgress).unwrap();
        let v = plan.speed;
        let path = scenario.build_path().unwrap();
        let problem = problem_of(&scenario, &path);
        let sign = if plan.samples[0].q[1] >= 0.0 { 1.0 } else { -1.0 };
        let resolution = Resolution {
            eta_cells: 512,
            deta_cells: 256,
            stages: 64,
        };
        let grid = Grid::new(&problem, resolution, 400.0);
        let speed = SpeedRange::from(0.99 * v);
        let stage = Stage::new(&problem, &grid, sign, &speed);
        let point_u = |s: f64, e: f64, p: f64| {
            let pb = path_box(&path, s, s);
            let pt = Interval::point;
            let enc = model::enclose(&problem.arm, sign, &pb, pt(e), pt(1.0), pt(p))?;
            admissible(&enc, &problem.limits, &speed, pt(1.0))
        };
        let mut st = 17u64;
        let mut rnd = || {
            st = st
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((st >> 11) as f64) / ((1u64 << 53) as f64)
        };
        let mut checked = 0;
        for sample in plan.samples.iter().step_by(plan.samples.len() / 12).skip(1) {
            let k = grid.knots().partition_point(|&x| x <= sample.s) - 1;
            if k + 1 >= grid.knots().len() {
                continue;
            }
            let (s0, s1) = (grid.knots()[k], grid.knots()[k + 1]);
            let (eta, deta) = (sample.eta, sample.qd.iter().sum::<f64>() / v);
            let eta = (eta + PI).rem_euclid(TAU) - PI;
            let (i, j) = grid.cell_at(eta, deta).unwrap();
            // The cell alone, and the block of four holding it carried as one unit.
            let mut four: Vec<(u64, Piece)> = [(0, 0), (1, 0), (0, 1), (1, 1)]
                .map(|(a, b)| (grid.code(i & !1 | a, j & !1 | b), polygon::whole()))
                .to_vec();
            four.sort_unstable_by_key(|c| c.0);
            let units = grid.units(&four);
            assert_eq!(units.len(), 1, "a whole block of four is one unit");
            let single = [(grid.code(i, j), polygon::whole())];
            for unit in [&single[..], units[0]] {
                let start = grid.unit_polygon(unit).unwrap();
                let end = stage.advance(k, start);
                // Trajectories start anywhere in the unit's cells (their bounding box: each cell
                // is whole).
                let cells: Vec<[f64; 2]> = unit
                    .iter()
                    .flat_map(|(code, _)| grid.piece_polygon(*code, &polygon::whole()).unwrap())
                    .collect();
                let ((xl, xh), (yl, yh)) = polygon::bounds(&cells);
                for trial in 0..200 {
                    // Extreme trajectories start on the cell's boundary (a corner half the time) and
                    // switch once at most; the others anywhere, switching three times.
                    let (mut e, mut p) = (xl + (xh - xl) * rnd(), yl + (yh - yl) * rnd());
                    if trial % 2 == 0 {
                        if rnd() < 0.5 {
                            e = if rnd() < 0.5 { xl } else { xh };
                        } else {
                            p = if rnd() < 0.5 { yl } else { yh };
                        }
                        if trial % 4 == 0 {
                            e = if rnd() < 0.5 { xl } else { xh };
                            p = if rnd() < 0.5 { yl } else { yh };
                        }
                    }
                    let switches: Vec<f64> = (0..if trial % 2 == 0 { 1 } else { 3 })
                        .map(|_| if rnd() < 0.3 { s1 } else { s0 + (s1 - s0) * rnd() })
                        .collect();
                    let mut high = rnd() < 0.5;
                    let steps = 400;
                    let ds = (s1 - s0) / steps as f64;
                    let mut alive = true;
                    for n in 0..steps {
                        let s = s0 + ds * n as f64;
                        if switches.iter().any(|&w| w >= s && w < s + ds) {
                            high = !high;
                        }
                        let Some(u) = point_u(s, e, p) else {
                            alive = false;
                            break;
                        };
                        let u = if high { u.hi } else { u.lo };
                        e += p * ds + 0.5 * u * ds * ds;
                        p += u * ds;
                    }
                    if !alive {
                        continue;
                    }
                    checked += 1;
                    let cells = unit.len();
                    let end = end.as_ref().unwrap_or_else(|| panic!("stage {k}: a trajectory from cell ({i}, {j}) (unit of {cells}) reaches ({e}, {p}) but the stage kills it"));
                    assert!(
                        polygon::contains(end, [e, p], 1e-6),
                        "stage {k}: a trajectory from cell ({i}, {j}) (unit of {cells}) ends at ({e}, {p}) outside {end:?}"
                    );
                }
            }
        }
        println!("{checked} admitted trajectories held");
        assert!(checked > 1000, "only {checked} trajectories were admitted");
    }

    /// The default scenario (no gravity, no joint speed limits) on 1024 x 512 cells over
    /// |eta'| < 400 rad/m (the range proven on the default) and 64 stages: every speed from
    /// 3 m/s up is refuted on both elbow branches (the sparse live set empties before the end of
    /// the path), while at the global planner's certified 1.1368 m/s some motion exists, so
    /// the over-approximation must keep a cell alive to the end on some branch.
    #[test]
    #[ignore = "slow: about 3 minutes on 2 idle cores"]
    fn the_default_dies_at_three_metres_per_second_and_not_at_a_certified_speed() {
        let scenario = Scenario::paper();
        let path = scenario.build_path().unwrap();
        // The default has no joint speed limits.
        let problem = problem_of(&scenario, &path);
        let resolution = Resolution {
            eta_cells: 1024,
            deta_cells: 512,
            stages: 64,
        };
        let grid = Grid::new(&problem, resolution, 400.0);
        let far = Instant::now() + std::time::Duration::from_secs(3600);
        let outcome = |v: f64, elbow: Elbow| {
            let mut trace = Vec::new();
            let out = run_traced(
                &problem,
                &grid,
                elbow,
                &SpeedRange::from(v),
                far,
                &NoProgress,
                &mut |live| trace.push(live.len()),
            );
            println!("v {v} {elbow:?}: {out:?}, live cells per stage {trace:?}");
            out
        };
        for elbow in [Elbow::Positive, Elbow::Negative] {
            assert!(matches!(outcome(3.0, elbow), Outcome::Dies { .. }));
        }
        assert!(
            [Elbow::Positive, Elbow::Negative]
                .iter()
                .any(|&e| outcome(1.1368, e) == Outcome::Survives),
            "a certified speed is refuted on both branches"
        );
    }
}
