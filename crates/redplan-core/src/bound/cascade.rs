//! One speed tested on one elbow branch: passes on every level's grid in turn, each cut to what
//! the coarser one and the tests at lower speeds left.

use std::time::Instant;

use super::problem::{Problem, SpeedRange};
use super::reach;
use crate::planar::kinematics::Elbow;
use crate::planner::Progress;

/// What the tests of one elbow branch at earlier speeds proved, kept for the later ones
/// (docs/bound.md, "Forward and backward passes"). A test at w covers every speed >= w (the limits
/// enter through 1 / v^2 in [0, 1 / w^2]): a proof at w holds at every higher speed, and the
/// sets a test at w left hold every state of every motion at any speed >= w, so they may cut
/// the passes of a test at any v >= w.
#[derive(Debug, Default)]
pub(super) struct Memory {
    /// The lowest speed proven infeasible.
    pub(super) dead: Option<f64>,
    /// Per level: speeds whose passes at that level survived, ascending, each with the sets they
    /// left (the lowest, the latest and the highest: a test above the aim may survive too, and
    /// the aim's own sets still serve the aim's test on the next level). A test at v is cut to
    /// those of the highest speed up to v.
    survived: Vec<Vec<(f64, reach::Within)>>,
}

/// What the tests of one speed share: the problems of both directions, the grids of the levels
/// so far, the passes per level, and when to stop.
pub(super) struct Cascade<'a> {
    pub(super) forward: &'a Problem<'a>,
    pub(super) backward: &'a Problem<'a>,
    pub(super) grids: &'a [reach::Grid],
    pub(super) passes: usize,
    pub(super) deadline: Instant,
    pub(super) progress: &'a dyn Progress,
}

impl Cascade<'_> {
    /// Tests every speed from `speed` up on one elbow branch by passes on every grid in turn,
    /// coarse to fine, each cut to the sets the last one left (refined to its cells) and to the
    /// sets a test at a lower speed left on it (`memory`): `Dies` as soon as one grid's passes
    /// empty, `Survives` when the finest grid's do not. `memory` learns what the test proved.
    pub(super) fn test(&self, elbow: Elbow, speed: f64, memory: &mut Memory) -> reach::Outcome {
        let grids = self.grids;
        let range = SpeedRange::from(speed);
        let run = reach::Run {
            elbow,
            speed: &range,
            deadline: self.deadline,
            progress: self.progress,
        };
        let mut within = reach::Within::default();
        for (r, grid) in grids.iter().enumerate() {
            if r > 0 {
                within = within.refined(&grids[r - 1], grid);
            }
            if let Some((w, sets)) = memory
                .survived
                .get(r)
                .and_then(|s| s.iter().rev().find(|(w, _)| *w <= speed))
            {
                within = within.meet(sets);
                // A test at this very speed survived on this grid before: its sets are what
                // passes here would start from, and a finer grid follows, so they go down as
                // they are (more passes would tighten them a little, at a cost the finer level
                // does not repay).
                if *w == speed && r + 1 < grids.len() {
                    continue;
                }
            }
            match run.passes(self.forward, self.backward, grid, self.passes, within) {
                (reach::Outcome::Survives, Some(sets)) => {
                    memory.keep(r, speed, &sets);
                    within = sets;
                }
                (outcome @ reach::Outcome::Dies { .. }, _) => {
                    memory.dead = Some(memory.dead.map_or(speed, |d| d.min(speed)));
                    return outcome;
                }
                (outcome, _) => return outcome,
            }
        }
        reach::Outcome::Survives
    }
}

impl Memory {
    /// Keeps the sets a test at `speed` left on grid `r`.
    fn keep(&mut self, r: usize, speed: f64, sets: &reach::Within) {
        if self.survived.len() <= r {
            self.survived.resize_with(r + 1, Vec::new);
        }
        let kept = &mut self.survived[r];
        // A test at a speed already kept was cut to its sets: the new ones replace them.
        match kept.binary_search_by(|(w, _)| w.total_cmp(&speed)) {
            Ok(i) => kept[i].1 = sets.clone(),
            Err(i) => kept.insert(i, (speed, sets.clone())),
        }
        // The lowest (the aim's, when aimed), this one (the later tests of a bisection lie near
        // it) and the highest: a fine level's sets are large, so the others go.
        let (low, high) = (kept[0].0, kept[kept.len() - 1].0);
        kept.retain(|(w, _)| *w == low || *w == speed || *w == high);
    }
}
