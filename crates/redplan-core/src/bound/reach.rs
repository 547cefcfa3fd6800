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
}

/// Live cells at one stage boundary (row-major, eta' rows of eta cells).
pub type Survivors = Vec<bool>;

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

impl Grid {
    /// The grid of a resolution over |eta'| <= ymax.
    pub fn new(problem: &Problem, resolution: Resolution, ymax: f64) -> Self {
        Grid {
            nx: resolution.eta_cells,
            ny: resolution.deta_cells,
            ymax,
            dx: TAU / resolution.eta_cells as f64,
            dy: 2.0 * ymax / resolution.deta_cells as f64,
            knots: knots(problem.path, resolution.stages),
        }
    }

    fn cell(&self, i: usize, j: usize) -> (Interval, Interval) {
        (
            Interval::new(-PI + i as f64 * self.dx, -PI + (i + 1) as f64 * self.dx).inflate(MARGIN),
            Interval::new(
                -self.ymax + j as f64 * self.dy,
                -self.ymax + (j + 1) as f64 * self.dy,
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
    fn mark(&self, j: usize, x: Interval, out: &mut Vec<u32>) {
        let x = x.inflate(MARGIN);
        if !x.is_bounded() || x.width() >= TAU - 2.0 * self.dx {
            out.extend((0..self.nx).map(|i| (j * self.nx + i) as u32));
            return;
        }
        let a = ((x.lo + PI) / self.dx).floor() as i64;
        let b = ((x.hi + PI) / self.dx).floor() as i64;
        for k in a..=b {
            let i = k.rem_euclid(self.nx as i64) as usize;
            out.push((j * self.nx + i) as u32);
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
    fn advance(&self, k: usize, i: usize, j: usize, out: &mut Vec<u32>) {
        let (s0, s1) = (self.grid.knots[k], self.grid.knots[k + 1]);
        let (mut x0, mut y0) = self.grid.cell(i, j);
        let ymag = y0.lo.abs().max(y0.hi.abs());
        let substeps = ((ymag * (s1 - s0) / self.grid.dx).ceil() as usize).clamp(1, MAX_SUBSTEPS);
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
            self.end_set(x0, y0, bx, by, u, h, out);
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
        out: &mut Vec<u32>,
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
    let n = grid.nx * grid.ny;
    let mut live: Vec<u32> = (0..n as u32).collect();
    let stages = grid.knots.len() - 1;
    for k in 0..stages {
        if Instant::now() > deadline {
            return Outcome::OutOfTime;
        }
        let reached: Vec<Option<Vec<u32>>> = live
            .par_chunks(64)
            .map(|chunk| {
                let mut out = Vec::new();
                if Instant::now() > deadline {
                    return None;
                }
                for &c in chunk {
                    let (i, j) = (c as usize % grid.nx, c as usize / grid.nx);
                    stage.advance(k, i, j, &mut out);
                }
                Some(out)
            })
            .collect();
        let Some(reached) = reached.into_iter().collect::<Option<Vec<Vec<u32>>>>() else {
            return Outcome::OutOfTime;
        };
        let mut next = vec![false; n];
        for list in &reached {
            for &c in list {
                next[c as usize] = true;
            }
        }
        live = (0..n as u32).filter(|&c| next[c as usize]).collect();
        progress.advance(1);
        trace.push(live.len());
        if live.is_empty() {
            return Outcome::Dies { stage: k + 1 };
        }
    }
    Outcome::Survives
}

/// The cells that cell (i, j) reaches through stage k, and its first substep's tube (for
/// diagnostics).
pub fn advance_cell(
    problem: &Problem,
    grid: &Grid,
    elbow: Elbow,
    speed: &SpeedRange,
    k: usize,
    cell: (usize, usize),
) -> (Vec<u32>, Option<(Interval, Interval, Interval)>) {
    let stage = Stage {
        problem,
        grid,
        sign: elbow.sign(),
        speed,
    };
    let mut out = Vec::new();
    stage.advance(k, cell.0, cell.1, &mut out);
    let (s0, s1) = (grid.knots[k], grid.knots[k + 1]);
    let (x0, y0) = grid.cell(cell.0, cell.1);
    let pb = path_box(problem.path, s0, s1);
    let tube = stage
        .tube(&pb, s1 - s0, x0, y0)
        .unwrap_or_else(|()| stage.fallback(&pb, s1 - s0, x0, y0));
    (out, tube)
}
