//! Inverse kinematics by Newton's method for tasks without a closed form (docs/design.md, "The
//! seam"): a damped Newton iteration on a square system, continuation along (s, eta), and an
//! **atlas** of solutions on a grid of (s, eta), built once by continuation so that every query
//! starts Newton from a node next to the branch it asks for.
//!
//! A task provides one thing, [`Solve`]: Newton from a guess to a solution at (s, eta), `None`
//! when it does not converge or lands off the task's branch. Everything else here is the same for
//! every arm.

use std::f64::consts::PI;

use nalgebra::SMatrix;

use super::Joints;

/// Newton's method on one task at one (s, eta).
pub trait Solve<const N: usize> {
    /// The solution at (s, eta) that Newton reaches from `guess`; `None` when it does not
    /// converge (out of reach, at a singularity) or converges off the task's branch.
    fn solve(&self, s: f64, eta: f64, guess: &Joints<N>) -> Option<Joints<N>>;
}

/// When a damped Newton iteration stops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonSettings {
    /// Converged when the residual's norm is below this.
    pub tolerance: f64,
    /// A solution is still accepted when the iteration stalls (rounding) below this residual.
    pub accept: f64,
    /// Iterations before giving up.
    pub iterations: usize,
    /// No joint moves more than this (rad) per iteration, so Newton cannot leap to another
    /// branch in one step.
    pub max_step: f64,
}

/// Levenberg-Marquardt damping relative to the residual: large far away (robust), vanishing at
/// the solution (quadratic convergence).
const DAMPING: f64 = 1e-3;
/// Halvings of a step that does not reduce the residual before the iteration gives up.
const BACKTRACKS: usize = 30;

/// Damped Newton on the square system `error(q) = 0`, where `error` is "target minus current"
/// and `jacobian` is d(current)/dq (so a step dq solves jacobian dq = error). Each step is
/// Levenberg-Marquardt, capped at `max_step` per joint and halved until the residual falls.
pub fn damped_newton<const N: usize>(
    guess: &Joints<N>,
    settings: &NewtonSettings,
    error: impl Fn(&Joints<N>) -> Option<Joints<N>>,
    jacobian: impl Fn(&Joints<N>) -> Option<SMatrix<f64, N, N>>,
) -> Option<Joints<N>> {
    let mut q = *guess;
    let mut e = error(&q)?;
    for _ in 0..settings.iterations {
        let err = e.norm();
        if !err.is_finite() {
            return None;
        }
        if err < settings.tolerance {
            return Some(q);
        }
        let j = jacobian(&q)?;
        let lambda2 = (DAMPING * err).powi(2);
        let jt = j.transpose();
        let step: Joints<N> = jt * ((j * jt + SMatrix::<f64, N, N>::identity() * lambda2).try_inverse()? * e);
        let mut scale = 1.0f64.min(settings.max_step / step.amax().max(f64::MIN_POSITIVE));
        let mut improved = false;
        for _ in 0..BACKTRACKS {
            let trial = q + step * scale;
            if let Some(e_trial) = error(&trial)
                && e_trial.norm() < err
            {
                q = trial;
                e = e_trial;
                improved = true;
                break;
            }
            scale *= 0.5;
        }
        if !improved {
            break;
        }
    }
    (e.norm() < settings.accept).then_some(q)
}

/// Continuation from a solution `q` at `from` to `to` along the straight line between them in
/// (s, eta): each solution starts from the previous one, and a step that fails or jumps (a joint
/// moves more than `max_jump` rad) is halved, so the branch of `q` is kept. `None` when the step
/// would have to shrink below a millionth of the way.
pub fn continue_to<const N: usize>(
    solver: &impl Solve<N>,
    from: (f64, f64),
    q: &Joints<N>,
    to: (f64, f64),
    max_jump: f64,
) -> Option<Joints<N>> {
    let mut q = *q;
    let mut at = from;
    let mut step = 1.0f64;
    while at != to {
        let next = (at.0 + (to.0 - at.0) * step, at.1 + (to.1 - at.1) * step);
        match solver.solve(next.0, next.1, &q) {
            Some(qn) if (qn - q).amax() <= max_jump => {
                q = qn;
                at = if step >= 1.0 { to } else { next };
                step = (step * 2.0).min(1.0);
            }
            _ => {
                step *= 0.5;
                if step < 1e-6 {
                    return None;
                }
            }
        }
    }
    Some(q)
}

/// The nodes of an atlas: `s_nodes` arc lengths evenly over [0, length], `eta_nodes` values of
/// eta evenly over [eta_min, eta_max] (periodic: over [eta_min, eta_max) with eta_max - eta_min
/// one period, the last node next to the first).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AtlasGrid {
    /// Path length (m).
    pub length: f64,
    /// Nodes along s (at least 2).
    pub s_nodes: usize,
    /// Lowest eta.
    pub eta_min: f64,
    /// Highest eta (one period above `eta_min` when periodic).
    pub eta_max: f64,
    /// Nodes along eta (at least 1).
    pub eta_nodes: usize,
    /// eta is an angle whose values eta_min and eta_max are the same configuration.
    pub periodic: bool,
}

impl AtlasGrid {
    /// Nodes along s no farther apart than `spacing` (m), and between `min_nodes` and
    /// `max_nodes`; eta periodic over [-pi, pi).
    pub fn along(length: f64, spacing: f64, min_nodes: usize, max_nodes: usize, eta_nodes: usize) -> Self {
        AtlasGrid {
            length,
            s_nodes: ((length / spacing).ceil() as usize + 1).clamp(min_nodes.max(2), max_nodes.max(2)),
            eta_min: -PI,
            eta_max: PI,
            eta_nodes: eta_nodes.max(1),
            periodic: true,
        }
    }

    /// The same nodes along s with eta over [eta_min, eta_max], not periodic.
    pub fn with_eta_range(self, eta_min: f64, eta_max: f64) -> Self {
        AtlasGrid {
            eta_min,
            eta_max,
            periodic: false,
            ..self
        }
    }

    /// Arc length of node i.
    pub fn s_of(&self, i: usize) -> f64 {
        self.length * i as f64 / (self.s_nodes - 1) as f64
    }

    /// eta of node j.
    pub fn eta_of(&self, j: usize) -> f64 {
        let intervals = if self.periodic {
            self.eta_nodes
        } else {
            self.eta_nodes.saturating_sub(1).max(1)
        };
        self.eta_min + (self.eta_max - self.eta_min) * j as f64 / intervals as f64
    }

    /// eta moved into [eta_min, eta_max) by whole periods (unchanged when not periodic).
    pub fn wrap(&self, eta: f64) -> f64 {
        if !self.periodic {
            return eta;
        }
        let period = self.eta_max - self.eta_min;
        eta - period * ((eta - self.eta_min) / period).floor()
    }

    /// The node nearest to (s, eta), eta already wrapped.
    fn nearest(&self, s: f64, eta: f64) -> (i64, i64) {
        let i = ((s / self.length.max(f64::MIN_POSITIVE)) * (self.s_nodes - 1) as f64)
            .round()
            .clamp(0.0, (self.s_nodes - 1) as f64) as i64;
        let width = self.eta_max - self.eta_min;
        let intervals = if self.periodic {
            self.eta_nodes
        } else {
            self.eta_nodes.saturating_sub(1).max(1)
        };
        let j = if width > 0.0 {
            ((eta - self.eta_min) / width * intervals as f64).round()
        } else {
            0.0
        };
        let j = if self.periodic {
            (j as i64).rem_euclid(self.eta_nodes as i64)
        } else {
            j.clamp(0.0, (self.eta_nodes - 1) as f64) as i64
        };
        (i, j)
    }
}

/// Solutions on an [`AtlasGrid`], each found by Newton from a neighbour's (continuation along s
/// and eta), for one branch.
#[derive(Debug, Clone, PartialEq)]
pub struct Atlas<const N: usize> {
    grid: AtlasGrid,
    /// Largest joint motion (rad) from a node to a query's solution: more means Newton left the
    /// branch (infinite when the solver checks the branch itself).
    max_jump: f64,
    /// Row-major s x eta; `None` where no solution was reached.
    nodes: Vec<Option<Joints<N>>>,
}

/// Largest joint motion (rad) of one continuation step beyond the atlas's ends.
const MAX_STEP_OUT: f64 = 0.5;
/// How far (m, per metre of 1 + L) a query must lie beyond the nodes to be continued out to:
/// nearer, the rounding of s = v t at the seam's ends, solved from the end nodes as always.
const BEYOND_ROUNDING: f64 = 1e-9;

/// The node offsets a query tries, nearest first.
const NEIGHBOURS: [(i64, i64); 9] = [
    (0, 0),
    (0, 1),
    (0, -1),
    (1, 0),
    (-1, 0),
    (1, 1),
    (-1, -1),
    (1, -1),
    (-1, 1),
];

impl<const N: usize> Atlas<N> {
    /// The atlas of the branch of one solution `seed` at s = 0 and `eta_seed`: along eta at s = 0
    /// both ways from the seed (stopping where continuation fails), then along s for every eta
    /// (from the same eta one node back, else from the previous eta at this s). Every step is a
    /// [`continue_to`] with `max_jump`, so no node leaves the seed's branch. `None` when not even
    /// the seed's own node is reached.
    pub fn from_seed(
        solver: &impl Solve<N>,
        grid: AtlasGrid,
        eta_seed: f64,
        seed: &Joints<N>,
        max_jump: f64,
    ) -> Option<Self> {
        let ne = grid.eta_nodes;
        let mut atlas = Atlas {
            grid,
            max_jump,
            nodes: vec![None; grid.s_nodes * ne],
        };
        let (_, j0) = grid.nearest(0.0, grid.wrap(eta_seed));
        let j0 = j0 as usize;
        atlas.nodes[j0] = Some(continue_to(
            solver,
            (0.0, eta_seed),
            seed,
            (0.0, grid.eta_of(j0)),
            max_jump,
        )?);
        let upward: Vec<(usize, usize)> = (j0 + 1..ne).map(|j| (j - 1, j)).collect();
        let downward: Vec<(usize, usize)> = (0..j0).rev().map(|j| (j + 1, j)).collect();
        for sweep in [upward, downward] {
            for (prev, j) in sweep {
                let Some(q) = atlas.nodes[prev] else { break };
                atlas.nodes[j] = continue_to(
                    solver,
                    (0.0, grid.eta_of(prev)),
                    &q,
                    (0.0, grid.eta_of(j)),
                    max_jump,
                );
            }
        }
        for i in 1..grid.s_nodes {
            let (s_prev, s) = (grid.s_of(i - 1), grid.s_of(i));
            for j in 0..ne {
                let eta = grid.eta_of(j);
                let mut found = atlas.nodes[(i - 1) * ne + j]
                    .and_then(|q| continue_to(solver, (s_prev, eta), &q, (s, eta), max_jump));
                if found.is_none()
                    && j > 0
                    && let Some(q) = atlas.nodes[i * ne + j - 1]
                {
                    found = continue_to(solver, (s, grid.eta_of(j - 1)), &q, (s, eta), max_jump);
                }
                atlas.nodes[i * ne + j] = found;
            }
        }
        Some(atlas)
    }

    /// The atlas built node by node in order (s outer, eta inner), each node by Newton from the
    /// same eta one node back along s, else from the previous eta at this s, else from
    /// `cold_start` (for solvers that check their branch themselves, so no jump limit applies).
    pub fn by_sweep(
        solver: &impl Solve<N>,
        grid: AtlasGrid,
        cold_start: impl Fn(f64, f64) -> Option<Joints<N>>,
    ) -> Self {
        let ne = grid.eta_nodes;
        let mut atlas = Atlas {
            grid,
            max_jump: f64::INFINITY,
            nodes: vec![None; grid.s_nodes * ne],
        };
        for i in 0..grid.s_nodes {
            let s = grid.s_of(i);
            for j in 0..ne {
                let eta = grid.eta_of(j);
                let along_s = if i > 0 {
                    atlas.nodes[(i - 1) * ne + j]
                } else {
                    None
                };
                let along_eta = if j > 0 { atlas.nodes[i * ne + j - 1] } else { None };
                atlas.nodes[i * ne + j] = along_s
                    .into_iter()
                    .chain(along_eta)
                    .find_map(|seed| solver.solve(s, eta, &seed))
                    .or_else(|| cold_start(s, eta));
            }
        }
        atlas
    }

    /// The arc length of the first node along s, short of the last, where no node is reached:
    /// continuation along s starts from the node before, so every later node is unreached too
    /// and no query past it finds a solution. `None` when every such node has one.
    pub fn first_unreached_s(&self) -> Option<f64> {
        let ne = self.grid.eta_nodes;
        (0..self.grid.s_nodes.saturating_sub(1))
            .find(|&i| self.nodes[i * ne..(i + 1) * ne].iter().all(Option::is_none))
            .map(|i| self.grid.s_of(i))
    }

    /// The grid.
    pub fn grid(&self) -> &AtlasGrid {
        &self.grid
    }

    /// The solution at node (i, j), if one was reached.
    pub fn node(&self, i: usize, j: usize) -> Option<Joints<N>> {
        self.nodes.get(i * self.grid.eta_nodes + j).copied().flatten()
    }

    /// The nodes around (s, eta), nearest first (eta wrapped when periodic).
    pub fn seeds(&self, s: f64, eta: f64) -> impl Iterator<Item = Joints<N>> + '_ {
        let (i, j) = self.grid.nearest(s, self.grid.wrap(eta));
        let (s_nodes, eta_nodes) = (self.grid.s_nodes as i64, self.grid.eta_nodes as i64);
        let periodic = self.grid.periodic;
        NEIGHBOURS.into_iter().filter_map(move |(di, dj)| {
            let ii = i + di;
            let jj = if periodic {
                (j + dj).rem_euclid(eta_nodes)
            } else {
                j + dj
            };
            if !(0..s_nodes).contains(&ii) || !(0..eta_nodes).contains(&jj) {
                return None;
            }
            self.nodes[(ii * eta_nodes + jj) as usize]
        })
    }

    /// The solution at (s, eta) on the atlas's branch: Newton from the nearest nodes in turn, the
    /// first that converges within `max_jump` of its node. With a periodic eta the query is
    /// wrapped to the nodes' period (a node's values may differ from another period's by whole
    /// turns of a joint).
    pub fn solve(&self, solver: &impl Solve<N>, s: f64, eta: f64) -> Option<Joints<N>> {
        let eta = self.grid.wrap(eta);
        // Beyond the nodes (a run-in or run-out on a continued seam): the solution at the
        // nearer end, continued out to s, so the branch is kept however far s lies.
        let end = s.clamp(0.0, self.grid.length);
        if (s - end).abs() > BEYOND_ROUNDING * (1.0 + self.grid.length) {
            let q = self.solve(solver, end, eta)?;
            return continue_to(solver, (end, eta), &q, (s, eta), self.max_jump.min(MAX_STEP_OUT));
        }
        self.seeds(s, eta).find_map(|seed| {
            let q = solver.solve(s, eta, &seed)?;
            ((q - seed).amax() <= self.max_jump).then_some(q)
        })
    }
}
