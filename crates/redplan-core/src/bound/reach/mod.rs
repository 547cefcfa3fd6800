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
//! **Passes** ([`Run::passes`]). A motion that keeps the limits over the whole path is, at every
//! s_k, both reachable from some start and able to go on to the end; the second set is the first
//! one of the reversed path (the time reversal of a motion has the same torques). So the forward
//! pass's sets cut a backward pass (the reversed path, eta' mirrored), whose sets cut the next
//! forward pass, and so on, each cut removing only states that lie on no such motion. A finer
//! grid's passes are cut the same way to the coarser grid's last sets ([`Within::refined`]).
//!
//! Here the passes ([`Run`]); in `grid` the cells and their codes ([`Grid`]), in `stage` one
//! stage carried, in `within` the live sets and what a pass may keep of them ([`Within`]).

use std::time::Instant;

use rayon::prelude::*;

use crate::bound::polygon::Piece;
use crate::bound::problem::{Problem, SpeedRange};
use crate::planar::kinematics::Elbow;
use crate::planner::Progress;

mod grid;
mod stage;
#[cfg(test)]
mod tests;
mod within;

use grid::Block;
pub use grid::Grid;
use stage::Stage;
pub use within::{Live, Within};
use within::{intersect, merge_pieces, refine_set};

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

/// Live cells at most at a stage boundary (before the run gives up, proving nothing).
const MAX_LIVE: usize = 1 << 22;

/// A free start carries this share of the stages (numerator, denominator) on the grid of half
/// the cells: about as long as its sets stay fat (docs/bound.md, "Cells and stages").
const COARSE_START_SHARE: (usize, usize) = (5, 8);
/// The coarse start's grid has at least these cells along eta and eta' (on coarser ones its
/// long stages need large tubes and many fallbacks, which cost more than they save).
const COARSE_START_MIN: (usize, usize) = (256, 128);

/// Live cells carried by one parallel task (small enough to spread a few hundred cells over the
/// threads, large enough that a task outweighs its scheduling).
const CELLS_PER_TASK: usize = 16;

/// What every pass of one test shares: the elbow branch, the speeds it covers, when it stops and
/// whom it tells of each stage.
#[derive(Clone, Copy)]
pub struct Run<'a> {
    /// The elbow branch.
    pub elbow: Elbow,
    /// The speeds covered.
    pub speed: &'a SpeedRange,
    /// When the run gives up (`Outcome::OutOfTime`).
    pub deadline: Instant,
    /// Told of every stage carried.
    pub progress: &'a dyn Progress,
}

impl std::fmt::Debug for Run<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Run")
            .field("elbow", &self.elbow)
            .field("speed", self.speed)
            .field("deadline", &self.deadline)
            .finish_non_exhaustive()
    }
}

impl Run<'_> {
    /// One forward pass on `grid` from a free start, showing `inspect` the live set (sorted codes
    /// and their pieces) at every stage boundary after the start.
    ///
    /// The live set is sparse: a sorted list of cell codes (see [`Grid::code`]), in which every
    /// block of the quadtree over the cells is a contiguous range. At s = 0, where every cell is
    /// live, a stage is carried block by block: a block that admits no eta'' anywhere dies whole,
    /// any other is split into its four children, down to the single cells whose end sets are
    /// marked, so whole regions of the (eta, eta') plane that admit no eta'' die at once. Later
    /// stages carry the live cells one by one, in chunks spread over the threads.
    pub fn traced(&self, problem: &Problem, grid: &Grid, inspect: &mut dyn FnMut(&Live)) -> Outcome {
        self.pass(problem, grid, &Within::default(), inspect)
    }

    /// Runs forward and backward passes (docs/bound.md, "Forward and backward passes"), each cut
    /// to `within` (sets at this grid's stage boundaries, seen forward) and to the passes before
    /// it. The forward pass over-approximates the states reachable from any start; the backward
    /// pass, the forward pass of the reversed path ([`crate::planar::path::Path::reversed`], eta'
    /// mirrored), starts from the forward pass's end set and is cut at every boundary to the
    /// forward set there, so it over-approximates the states that some motion reaches *and* from
    /// which some motion reaches the end; the next pass goes forward again, and so on, `passes`
    /// in all. Every cut removes only states on no motion that keeps the limits over the whole
    /// path, so a pass that empties proves the speeds infeasible. When all pass, the last pass's
    /// sets (seen forward, the start included) are returned too: what a finer grid may be cut to.
    pub fn passes(
        &self,
        forward: &Problem,
        backward: &Problem,
        grid: &Grid,
        passes: usize,
        within: Within,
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
            let out = self.pass(problem, g, &within, &mut |live| sets.push(Some(live.to_vec())));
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

    /// One pass from the states `within` allows at s = 0 (every state when it allows all), each
    /// stage boundary's live set cut to what `within` allows there. A free start (`within`
    /// allows every state over the first [`COARSE_START_SHARE`] of the stages) carries those
    /// stages on the grid of half the cells ([`Grid::coarser`]) and then goes on from its sets
    /// split into the cells of `grid` (docs/bound.md, "Cells and stages"); `inspect` sees every
    /// boundary on `grid`.
    fn pass(
        &self,
        problem: &Problem,
        grid: &Grid,
        within: &Within,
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
            match self.stages(problem, &coarse, &free, 0..start, None, &mut |set| {
                inspect(&on_grid(set))
            }) {
                Ok(set) => {
                    live = Some(on_grid(&set));
                    first = start;
                }
                Err(outcome) => return outcome,
            }
        }
        match self.stages(problem, grid, within, first..stages, live, inspect) {
            Ok(_) => Outcome::Survives,
            Err(outcome) => outcome,
        }
    }

    /// Stages `range` of a pass from `live` (every cell, whole, when `None`), each boundary's set
    /// cut to what `within` allows there and shown to `inspect`: the live set at the end of the
    /// range, or how the pass ended before it (`Survives` also when too many cells are live to go
    /// on).
    fn stages(
        &self,
        problem: &Problem,
        grid: &Grid,
        within: &Within,
        range: std::ops::Range<usize>,
        mut live: Option<Vec<(u64, Piece)>>,
        inspect: &mut dyn FnMut(&Live),
    ) -> Result<Vec<(u64, Piece)>, Outcome> {
        let deadline = self.deadline;
        let stage = Stage::new(problem, grid, self.elbow.sign(), self.speed);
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
            self.progress.advance(1);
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
}
