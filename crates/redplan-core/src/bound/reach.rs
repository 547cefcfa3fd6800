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

use std::f64::consts::{PI, TAU};
use std::time::Instant;

use rayon::prelude::*;

use super::interval::{self, Interval};
use super::model::{self, PathBox};
use super::{Problem, Resolution, SpeedRange, admissible, knots, path_box};
use crate::kinematics::Elbow;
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
const MAX_LIVE: usize = 1 << 24;
/// Roots of the quadtree: at least this many cells along each side of the grid are kept whole.
const MIN_ROOTS: usize = 8;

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
        let (nx, ny) = (resolution.eta_cells, resolution.deta_cells);
        let mut depth = 0;
        while nx % (2 << depth) == 0
            && ny % (2 << depth) == 0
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
            knots: knots(problem.path, resolution.stages),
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

    /// The box of the block of side 2^level cells whose first cell is (i, j).
    fn block(&self, i: usize, j: usize, level: u32) -> (Interval, Interval) {
        let n = 1usize << level;
        (
            Interval::new(-PI + i as f64 * self.dx, -PI + (i + n) as f64 * self.dx).inflate(MARGIN),
            Interval::new(
                -self.ymax + j as f64 * self.dy,
                -self.ymax + (j + n) as f64 * self.dy,
            )
            .inflate(MARGIN)
            .intersect(self.y_domain())
            .unwrap_or(self.y_domain()),
        )
    }

    fn y_domain(&self) -> Interval {
        Interval::new(-self.ymax, self.ymax)
    }

    fn row(&self, y: f64) -> usize {
        (((y + self.ymax) / self.dy).floor().max(0.0) as usize).min(self.ny - 1)
    }

    /// Marks the eta cells of row j that meet [x.lo, x.hi] (on the circle).
    fn mark(&self, j: usize, x: Interval, out: &mut Vec<u64>) {
        let x = x.inflate(MARGIN);
        if !x.is_bounded() || x.width() >= TAU - 2.0 * self.dx {
            out.extend((0..self.nx).map(|i| self.code(i, j)));
            return;
        }
        let a = ((x.lo + PI) / self.dx).floor() as i64;
        let b = ((x.hi + PI) / self.dx).floor() as i64;
        for k in a..=b {
            let i = k.rem_euclid(self.nx as i64) as usize;
            out.push(self.code(i, j));
        }
    }
}

/// The context of one stage.
struct Stage<'a> {
    problem: &'a Problem<'a>,
    grid: &'a Grid,
    sign: f64,
    speed: &'a SpeedRange,
}

impl Stage<'_> {
    /// U(B): the eta'' admitted somewhere in B over the stretch; `None` when none is.
    fn u_of(&self, pb: &PathBox, bx: Interval, by: Interval) -> Option<Interval> {
        let enc = model::enclose(&self.problem.arm, self.sign, pb, bx, Interval::point(1.0), by)?;
        admissible(&enc, &self.problem.limits, self.speed, Interval::point(1.0))
    }

    /// The set reached over [0, h] from (x0, y0) with eta'' in u.
    fn inner(&self, x0: Interval, y0: Interval, u: Interval, h: f64) -> (Interval, Interval) {
        let hs = Interval::new(0.0, h);
        let hh = Interval::new(0.0, interval::next_up(0.5 * h * h));
        let x = x0 + y0 * hs + u * hh;
        let y = (y0 + u * hs).intersect(self.grid.y_domain());
        (x, y.unwrap_or(self.grid.y_domain()))
    }

    /// A valid tube (B, U(B)) over the stretch from the box (x0, y0): `Ok(None)` when the box
    /// dies, `Err(())` when no tube was found from a guess (the caller splits the stretch or
    /// falls back to [`Stage::fallback`]).
    #[allow(clippy::type_complexity)]
    fn tube(
        &self,
        pb: &PathBox,
        h: f64,
        x0: Interval,
        y0: Interval,
    ) -> Result<Option<(Interval, Interval, Interval)>, ()> {
        let ymax = self.grid.ymax;
        let inside_y =
            |b: Interval, i: Interval| (b.lo < i.lo || b.lo <= -ymax) && (i.hi < b.hi || b.hi >= ymax);
        // Guesses grown from the start box. The first holds the start box strictly inside (in
        // eta' relative to |eta'| <= Y), so an empty U there kills the box: a trajectory from it
        // stays inside for a positive stretch.
        let (mut bx, mut by) = (
            (x0 + y0 * Interval::new(0.0, h)).inflate(0.01 * x0.width() + 1e-9),
            y0.inflate(0.01 * y0.width() + 1e-9)
                .intersect(self.grid.y_domain())
                .unwrap_or(self.grid.y_domain()),
        );
        for _ in 0..4 {
            let Some(u) = self.u_of(pb, bx, by) else {
                return Ok(None);
            };
            if !u.is_bounded() {
                return Err(());
            }
            let (ix, iy) = self.inner(x0, y0, u, h);
            let gx = bx.hull(ix);
            let gy = by.hull(iy);
            let cx = gx.inflate(0.1 * gx.width() + 1e-9);
            let cy = gy
                .inflate(0.1 * gy.width() + 1e-9)
                .intersect(self.grid.y_domain())
                .unwrap_or(self.grid.y_domain());
            // The candidate holds the start box strictly inside, so an empty U kills the box.
            let Some(uc) = self.u_of(pb, cx, cy) else {
                return Ok(None);
            };
            if !uc.is_bounded() {
                return Err(());
            }
            let (ix, iy) = self.inner(x0, y0, uc, h);
            if cx.contains_strictly(ix) && inside_y(cy, iy) {
                return Ok(self.tighten(pb, h, x0, y0, ix, iy));
            }
            bx = cx;
            by = cy;
        }
        Err(())
    }

    /// The tube that |eta'| <= Y alone gives (always valid), tightened.
    fn fallback(
        &self,
        pb: &PathBox,
        h: f64,
        x0: Interval,
        y0: Interval,
    ) -> Option<(Interval, Interval, Interval)> {
        let ymax = self.grid.ymax;
        let bx = x0 + Interval::new(-ymax, ymax) * Interval::new(0.0, h);
        self.tighten(pb, h, x0, y0, bx, self.grid.y_domain())
    }

    /// Shrinks a valid tube: B -> B meet (the set reached with U(B)), still valid each time.
    #[allow(clippy::too_many_arguments)]
    fn tighten(
        &self,
        pb: &PathBox,
        h: f64,
        x0: Interval,
        y0: Interval,
        mut bx: Interval,
        mut by: Interval,
    ) -> Option<(Interval, Interval, Interval)> {
        let mut u = Interval::ENTIRE;
        for _ in 0..3 {
            u = self.u_of(pb, bx, by)?;
            let (ix, iy) = self.inner(x0, y0, u, h);
            bx = bx.intersect(ix)?;
            by = by.intersect(iy)?;
        }
        Some((bx, by, u))
    }

    /// Carries the cell (i, j) through stage k and lists the cells it reaches. The stage is cut
    /// into substeps short enough for the cell's eta' to move eta by about a cell, and a substep
    /// whose tube is not found is halved (up to 4 times) before the fallback tube is used.
    /// With `probe`, only whether anything reaches the end is found (one code is pushed then).
    fn advance(&self, k: usize, cell: (Interval, Interval), probe: bool, out: &mut Vec<u64>) {
        let (s0, s1) = (self.grid.knots[k], self.grid.knots[k + 1]);
        let (mut x0, mut y0) = cell;
        let ymag = y0.lo.abs().max(y0.hi.abs());
        let substeps =
            ((ymag * (s1 - s0) / x0.width().max(self.grid.dx)).ceil() as usize).clamp(1, MAX_SUBSTEPS);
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
        while let Some((a, b, depth)) = pending.pop() {
            let pb = path_box(self.problem.path, a, b);
            let h = b - a;
            let tube = match self.tube(&pb, h, x0, y0) {
                Ok(t) => t,
                Err(()) if depth < 4 => {
                    let m = 0.5 * (a + b);
                    pending.push((m, b, depth + 1));
                    pending.push((a, m, depth + 1));
                    continue;
                }
                Err(()) => self.fallback(&pb, h, x0, y0),
            };
            let Some((bx, by, u)) = tube else {
                return;
            };
            if !pending.is_empty() {
                // The end box of the substep.
                let x1 = x0 + y0 * h + u * (0.5 * h * h);
                let y1 = y0 + u * h;
                match (x1.intersect(bx), y1.intersect(by)) {
                    (Some(x), Some(y)) => {
                        x0 = x;
                        y0 = y;
                    }
                    _ => return,
                }
                continue;
            }
            self.end_set(x0, y0, bx, by, u, h, probe, out);
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn end_set(
        &self,
        x0: Interval,
        y0: Interval,
        bx: Interval,
        by: Interval,
        u: Interval,
        h: f64,
        probe: bool,
        out: &mut Vec<u64>,
    ) {
        let Some(ey) = (y0 + u * h).intersect(by) else {
            return;
        };
        let g = self.grid;
        for j in g.row(ey.lo)..=g.row(ey.hi) {
            let row =
                Interval::new(-g.ymax + j as f64 * g.dy, -g.ymax + (j + 1) as f64 * g.dy).inflate(MARGIN);
            let Some(r) = row.intersect(ey) else { continue };
            let Some(m) = ((r - y0) * (1.0 / h)).inflate(MARGIN).intersect(u) else {
                continue;
            };
            let x = if u.is_bounded() {
                let du = Interval::point(u.hi) - Interval::point(u.lo);
                let psi = if du.lo > 0.0 {
                    let two_du = du * 2.0;
                    let hi =
                        (-(Interval::point(u.lo) * 0.5) - (Interval::point(m.lo) - u.lo).sqr() / two_du).hi;
                    let lo =
                        (-(Interval::point(u.hi) * 0.5) + (Interval::point(u.hi) - m.hi).sqr() / two_du).lo;
                    Interval::new(lo.min(hi), hi)
                } else {
                    -(u * 0.5)
                };
                x0 + r * h + psi * Interval::point(h).sqr()
            } else {
                Interval::ENTIRE
            };
            if let Some(x) = x.intersect(bx) {
                if probe {
                    out.push(0);
                    return;
                }
                g.mark(j, x, out);
            }
        }
    }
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
    run_traced(problem, grid, elbow, speed, deadline, progress, &mut Vec::new())
}

/// [`run`], recording the number of live cells at every stage boundary in `trace`.
///
/// The live set is sparse: a sorted list of cell codes (see [`Grid::code`]), in which every block
/// of the quadtree over the cells is a contiguous range. A stage is carried block by block: a
/// block holding live cells is first carried whole (its box holds all of them, so if nothing of
/// it reaches the stage's end, none of its cells does), and only when something of it survives
/// is it split into its four children, down to the single cells whose end sets are marked. At
/// s = 0 every cell is live, so whole regions of the (eta, eta') plane that admit no eta'' die at
/// once and only the cells near the states that the torques allow are ever carried one by one.
pub fn run_traced(
    problem: &Problem,
    grid: &Grid,
    elbow: Elbow,
    speed: &SpeedRange,
    deadline: Instant,
    progress: &dyn Progress,
    trace: &mut Vec<usize>,
) -> Outcome {
    let stage = Stage {
        problem,
        grid,
        sign: elbow.sign(),
        speed,
    };
    let roots = grid.rx * (grid.ny >> grid.depth);
    let per_root = 1u64 << (2 * grid.depth);
    // None: every cell is live (s = 0).
    let mut live: Option<Vec<u64>> = None;
    let stages = grid.knots.len() - 1;
    for k in 0..stages {
        if Instant::now() > deadline {
            return Outcome::OutOfTime;
        }
        // The roots holding live cells, each with its slice of the live list.
        let work: Vec<(usize, &[u64])> = match &live {
            None => (0..roots).map(|r| (r, &[][..])).collect(),
            Some(cells) => {
                let mut w = Vec::new();
                let mut rest = &cells[..];
                while let Some(&c) = rest.first() {
                    let r = (c / per_root) as usize;
                    let end = rest.partition_point(|&x| x < (r as u64 + 1) * per_root);
                    w.push((r, &rest[..end]));
                    rest = &rest[end..];
                }
                w
            }
        };
        let all = live.is_none();
        let reached: Vec<Option<Vec<u64>>> = work
            .par_iter()
            .map(|&(r, cells)| {
                let mut out = Vec::new();
                let mut scratch = Vec::new();
                let i0 = (r % grid.rx) << grid.depth;
                let j0 = (r / grid.rx) << grid.depth;
                let block = Block {
                    i: i0,
                    j: j0,
                    level: grid.depth,
                    base: r as u64 * per_root,
                };
                stage
                    .carry(k, block, all, cells, deadline, &mut scratch, &mut out)
                    .then(|| {
                        out.sort_unstable();
                        out.dedup();
                        out
                    })
            })
            .collect();
        let Some(reached) = reached.into_iter().collect::<Option<Vec<Vec<u64>>>>() else {
            return if Instant::now() > deadline {
                Outcome::OutOfTime
            } else {
                Outcome::Survives
            };
        };
        let mut next: Vec<u64> = reached.concat();
        next.sort_unstable();
        next.dedup();
        progress.advance(1);
        trace.push(next.len());
        if next.is_empty() {
            return Outcome::Dies { stage: k + 1 };
        }
        if next.len() > MAX_LIVE {
            // Too many to carry: nothing is proven (which is always sound).
            return Outcome::Survives;
        }
        live = Some(next);
    }
    Outcome::Survives
}

/// A block of the quadtree: 2^level x 2^level cells from cell (i, j), codes from `base`.
#[derive(Debug, Clone, Copy)]
struct Block {
    i: usize,
    j: usize,
    level: u32,
    base: u64,
}

impl Stage<'_> {
    /// Carries the live cells of a block through stage k (every cell of it when `all`, else
    /// those of `cells`, the sorted live codes inside the block), marking the cells they reach
    /// in `out`. False when the deadline passed or `out` grew beyond [`MAX_LIVE`] (nothing is
    /// proven then).
    #[allow(clippy::too_many_arguments)]
    fn carry(
        &self,
        k: usize,
        block: Block,
        all: bool,
        cells: &[u64],
        deadline: Instant,
        scratch: &mut Vec<u64>,
        out: &mut Vec<u64>,
    ) -> bool {
        if !all && cells.is_empty() {
            return true;
        }
        let cell = self.grid.block(block.i, block.j, block.level);
        if block.level == 0 {
            self.advance(k, cell, false, out);
            return out.len() <= 4 * MAX_LIVE;
        }
        if Instant::now() > deadline {
            return false;
        }
        // The whole block first: if nothing of it survives the stage, none of its cells does.
        scratch.clear();
        self.advance(k, cell, true, scratch);
        if scratch.is_empty() {
            return true;
        }
        let half = 1usize << (block.level - 1);
        let quarter = 1u64 << (2 * (block.level - 1));
        let mut rest = cells;
        for q in 0..4u64 {
            let child = Block {
                i: block.i + (q & 1) as usize * half,
                j: block.j + (q >> 1) as usize * half,
                level: block.level - 1,
                base: block.base + q * quarter,
            };
            let end = rest.partition_point(|&x| x < child.base + quarter);
            if !self.carry(k, child, all, &rest[..end], deadline, scratch, out) {
                return false;
            }
            rest = &rest[end..];
        }
        true
    }
}

/// The cells that cell (i, j) reaches through stage k (as (i, j) pairs), and its first
/// substep's tube (for diagnostics).
#[allow(clippy::type_complexity)]
pub fn advance_cell(
    problem: &Problem,
    grid: &Grid,
    elbow: Elbow,
    speed: &SpeedRange,
    k: usize,
    cell: (usize, usize),
) -> (Vec<(usize, usize)>, Option<(Interval, Interval, Interval)>) {
    let stage = Stage {
        problem,
        grid,
        sign: elbow.sign(),
        speed,
    };
    let mut out = Vec::new();
    let (x0, y0) = grid.block(cell.0, cell.1, 0);
    stage.advance(k, (x0, y0), false, &mut out);
    let (s0, s1) = (grid.knots[k], grid.knots[k + 1]);
    let pb = path_box(problem.path, s0, s1);
    let tube = stage
        .tube(&pb, s1 - s0, x0, y0)
        .unwrap_or_else(|()| stage.fallback(&pb, s1 - s0, x0, y0));
    (out.into_iter().map(|c| grid.cell_of(c)).collect(), tube)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use crate::bound::Limits;
    use crate::bound::model::ArmModel;
    use crate::planner::NoProgress;
    use crate::scenario::Scenario;

    /// The default scenario (no gravity, no joint speed limits) on 1024 x 512 cells over
    /// |eta'| < 400 rad/m (the range proven on the default) and 64 stages: every speed from
    /// 3 m/s up is refuted on both elbow branches (the sparse live set empties before the end of
    /// the path), while at the global planner's certified 1.1368 m/s some motion exists, so
    /// the over-approximation must keep a cell alive to the end on some branch.
    #[test]
    #[ignore = "slow: about a minute on an idle machine, 7 minutes on the shared one"]
    fn the_default_dies_at_three_metres_per_second_and_not_at_a_certified_speed() {
        let scenario = Scenario::paper();
        let path = scenario.build_path().unwrap();
        let links = &scenario.arm.links;
        let problem = Problem {
            arm: ArmModel::new(&scenario.arm).unwrap(),
            limits: Limits {
                lo: [links[0].torque_min, links[1].torque_min, links[2].torque_min],
                hi: [links[0].torque_max, links[1].torque_max, links[2].torque_max],
                vmax: [None; 3],
            },
            path: &path,
        };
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
                &mut trace,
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
