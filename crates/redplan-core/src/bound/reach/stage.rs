//! One stage of a pass: a live cell (or a unit of cells, or a block at the free start) carried
//! through it by tubes and the flow of its polygon, and the end set split over the next cells.

use std::f64::consts::{PI, TAU};
use std::sync::Arc;
use std::time::Instant;

use super::grid::{Block, Grid, MARGIN};
use super::{Live, MAX_LIVE};
use crate::bound::admissible::{Admitted, admissible, admissible_centred, admitted_taylor};
use crate::bound::affine;
use crate::bound::column::Columns;
use crate::bound::interval::{self, Interval};
use crate::bound::jets::{Stretch, path_box};
use crate::bound::model;
use crate::bound::polygon::{self, Piece, Polygon};
use crate::bound::problem::{Problem, SpeedRange};

/// Substeps at most per stage and cell.
const MAX_SUBSTEPS: usize = 64;

/// A tube: the box (eta, eta') every trajectory from a start set stays in over a stretch, and
/// the eta'' admitted in it (somewhere, `adm.u`, and as affine bounds in the state).
struct Tube {
    bx: Interval,
    by: Interval,
    adm: Admitted,
}

/// One substep of stage `k`: its stretch of path, its length and the box of the states it
/// starts from.
struct Substep {
    k: usize,
    stretch: Stretch,
    h: f64,
    x0: Interval,
    y0: Interval,
}

/// The context of one stage.
pub(super) struct Stage<'a> {
    problem: &'a Problem<'a>,
    grid: &'a Grid,
    sign: f64,
    speed: &'a SpeedRange,
    /// The grid's column forms on this elbow ([`crate::bound::column`]).
    columns: Arc<Columns>,
}

impl<'a> Stage<'a> {
    pub(super) fn new(problem: &'a Problem<'a>, grid: &'a Grid, sign: f64, speed: &'a SpeedRange) -> Self {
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

    /// The set reached over a substep from its start box with eta'' in u.
    fn inner(&self, step: &Substep, u: Interval) -> (Interval, Interval) {
        let (x0, y0, h) = (step.x0, step.y0, step.h);
        let hs = Interval::new(0.0, h);
        let hh = Interval::new(0.0, interval::next_up(0.5 * h * h));
        let x = x0 + y0 * hs + u * hh;
        (x, self.grid.clip_y(y0 + u * hs))
    }

    /// A valid tube (B, U(B)) over a substep from its start box: `Ok(None)` when the box dies,
    /// `Err(())` when no tube was found from a guess (the caller splits the stretch or falls
    /// back to [`Stage::fallback`]).
    fn tube(&self, step: &Substep) -> Result<Option<Tube>, ()> {
        let (k, s, h, x0, y0) = (step.k, step.stretch.s, step.h, step.x0, step.y0);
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
            let Some(u) = self.u_of(k, s, bx, by) else {
                return Ok(None);
            };
            if !u.is_bounded() {
                return Err(());
            }
            let (ix, iy) = self.inner(step, u);
            let gx = bx.hull(ix);
            let gy = by.hull(iy);
            let cx = gx.inflate(0.1 * gx.width() + 1e-9);
            let cy = self.grid.clip_y(gy.inflate(0.1 * gy.width() + 1e-9));
            // The candidate holds the start box strictly inside, so an empty U kills the box.
            let Some(uc) = self.u_of(k, s, cx, cy) else {
                return Ok(None);
            };
            if !uc.is_bounded() {
                return Err(());
            }
            let (ix, iy) = self.inner(step, uc);
            if cx.contains_strictly(ix) && inside_y(cy, iy) {
                return Ok(self.tighten(step, ix, iy));
            }
            bx = cx;
            by = cy;
        }
        Err(())
    }

    /// The tube that |eta'| <= Y alone gives (always valid), tightened.
    fn fallback(&self, step: &Substep) -> Option<Tube> {
        let ymax = self.grid.ymax;
        let bx = step.x0 + Interval::new(-ymax, ymax) * Interval::new(0.0, step.h);
        self.tighten(step, bx, self.grid.y_domain())
    }

    /// Shrinks a valid tube: B -> B meet (the set reached with U(B)), still valid each time
    /// (every box is a valid tube, and a U over a box holds over its parts). Where the column
    /// forms cover B, one evaluation of them gives the Taylor U and the affine bounds that move
    /// the pieces, and that U shrinks it (a centred U shrinking it first leaves the same sets at
    /// more evaluations). Elsewhere the box's own centred U
    /// ([`admissible_centred`], cheaper than its Taylor form) shrinks it first, and the Taylor
    /// forms over the shrunk box give the bounds and a U tighter still.
    fn tighten(&self, step: &Substep, mut bx: Interval, mut by: Interval) -> Option<Tube> {
        let (k, stretch) = (step.k, &step.stretch);
        let adm = match self.by_columns(k, stretch.s, bx, by) {
            Ok(adm) => adm?,
            Err(()) => {
                let u = admissible_centred(self.problem, self.sign, self.speed, stretch, bx, by)?;
                let (ix, iy) = self.inner(step, u);
                bx = bx.intersect(ix)?;
                by = by.intersect(iy)?;
                let mut adm = self.admitted(k, stretch, bx, by)?;
                adm.u = adm.u.intersect(u)?;
                adm
            }
        };
        let (ix, iy) = self.inner(step, adm.u);
        bx = bx.intersect(ix)?;
        by = by.intersect(iy)?;
        Some(Tube { bx, by, adm })
    }

    /// Carries a convex polygon of states through stage k: the stage is cut into substeps short
    /// enough for its eta' to move eta by about a cell, and a substep whose tube is not found is
    /// halved (up to 4 times) before the fallback tube is used. Each substep's end set is the
    /// polygon moved by the flow with the tube's eta'' ([`polygon::flow`]), cut by the tube.
    /// `None` when nothing reaches the end of the stage.
    pub(super) fn advance(&self, k: usize, start: Polygon) -> Option<Polygon> {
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
            let step = Substep {
                k,
                stretch,
                h,
                x0: Interval::new(xl, xh).inflate(MARGIN),
                y0: Interval::new(yl, yh).inflate(MARGIN),
            };
            let tube = match self.tube(&step) {
                Ok(t) => t,
                Err(()) if depth < 4 => {
                    let m = 0.5 * (a + b);
                    pending.push((m, b, depth + 1));
                    pending.push((a, m, depth + 1));
                    continue;
                }
                Err(()) => self.fallback(&step),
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
    /// Carries a unit of live cells ([`Grid::units`]) through stage k as one polygon, the hull
    /// of their pieces, collecting the pieces it reaches in `out`.
    pub(super) fn carry_unit(&self, k: usize, unit: &Live, out: &mut Vec<(u64, Piece)>) {
        if let Some(start) = self.grid.unit_polygon(unit)
            && let Some(end) = self.advance(k, start)
        {
            self.distribute(&end, out);
        }
    }

    /// Carries every cell of a block, whole, through stage k (the free start), collecting the
    /// pieces they reach in `out`. False when the deadline passed or `out` grew beyond
    /// [`MAX_LIVE`] (nothing is proven then).
    pub(super) fn carry(
        &self,
        k: usize,
        block: Block,
        deadline: Instant,
        out: &mut Vec<(u64, Piece)>,
    ) -> bool {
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
        // stretches and the fallback for a box this large) kills hardly more at a far higher
        // cost. Later the live cells lie near the states the torques allow, where blocks seldom
        // die whole, so they are carried cell by cell there.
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

/// The box (x, y) as a polygon.
fn box_polygon(x: Interval, y: Interval) -> Polygon {
    vec![[x.lo, y.lo], [x.hi, y.lo], [x.hi, y.hi], [x.lo, y.hi]]
}
