//! The bottleneck dynamic programme over binned (eta, eta') per stage, with eta'' from a
//! symmetric control set: complete at the resolution of its grid.

use std::f64::consts::{PI, TAU};

use rayon::prelude::*;

use super::{DISTINCT_START, DISTINCT_TURN, Search};
use crate::planar::kinematics::Elbow;
use crate::planner::profile::{Checks, Profile, TorqueModel, advance, point_ratio};
use crate::scenario::GlobalSettings;
use crate::task::ArmTask;

/// The two passes of the dynamic programme.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Pass {
    /// Half the cells in eta and eta'.
    Screen,
    /// The grid of the settings.
    Full,
}

/// One bin of the dynamic programme: the best continuous state that reached it.
#[derive(Debug, Clone, Copy)]
struct Node {
    /// Worst ratio from the start to here.
    cost: f64,
    eta: f64,
    deta: f64,
    /// Bin at the previous knot (at the first knot: the bin itself).
    parent: u32,
    /// Index of eta'' on the stage that ends here.
    control: u32,
    /// Bin at the first knot the path started from (for closing a periodic loop).
    origin: u32,
}

const EMPTY: Node = Node {
    cost: f64::INFINITY,
    eta: 0.0,
    deta: 0.0,
    parent: 0,
    control: 0,
    origin: 0,
};

/// The ranges of the rates the grid covers: eta' (rad/m) and |eta''| (rad/m^2). They start at the
/// settings' and widen when a winner runs into their edge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Ranges {
    pub(super) deta: [f64; 2],
    pub(super) ddeta_max: f64,
}

impl Ranges {
    pub(super) fn new(settings: &GlobalSettings) -> Self {
        Ranges {
            deta: settings.deta_range,
            ddeta_max: settings.ddeta_max,
        }
    }

    /// The eta' range twice as wide about its centre.
    pub(super) fn wider_deta(self) -> Self {
        let [lo, hi] = self.deta;
        let (centre, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
        Ranges {
            deta: [centre - 2.0 * half, centre + 2.0 * half],
            ..self
        }
    }

    /// The eta'' range twice as wide.
    pub(super) fn wider_ddeta(self) -> Self {
        Ranges {
            ddeta_max: 2.0 * self.ddeta_max,
            ..self
        }
    }
}

/// Which edges of the rate ranges a profile runs into.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(super) struct Edges {
    /// eta' reaches the outermost cell at some knot.
    pub(super) deta: bool,
    /// eta'' sits at +- its largest value on at least a quarter of the stages (saturated).
    pub(super) ddeta: bool,
}

/// The state grid and the control set.
#[derive(Debug, Clone)]
pub(super) struct Grid {
    /// Orientation cells over [-pi, pi).
    pub(super) eta_cells: usize,
    /// Width of an orientation cell (rad).
    pub(super) eta_cell: f64,
    deta_cells: usize,
    deta_lo: f64,
    deta_cell: f64,
    controls: Vec<f64>,
}

impl Grid {
    pub(super) fn new(settings: &GlobalSettings, ranges: Ranges, pass: Pass) -> Self {
        let [lo, hi] = ranges.deta;
        let (eta_cells, deta_cells) = match pass {
            Pass::Screen => (
                settings.eta_cells.div_ceil(2).max(2),
                settings.deta_cells.div_ceil(2),
            ),
            Pass::Full => (settings.eta_cells, settings.deta_cells),
        };
        let controls = if settings.controls == 1 {
            vec![0.0]
        } else {
            (0..settings.controls)
                .map(|c| ranges.ddeta_max * (2.0 * c as f64 / (settings.controls - 1) as f64 - 1.0))
                .collect()
        };
        Grid {
            eta_cells,
            eta_cell: TAU / eta_cells as f64,
            deta_cells,
            deta_lo: lo,
            deta_cell: (hi - lo) / deta_cells as f64,
            controls,
        }
    }

    /// The edges of the grid's rate ranges a profile of this grid's controls runs into.
    pub(super) fn edges(&self, profile: &Profile) -> Edges {
        let hi = self.deta_lo + self.deta_cells as f64 * self.deta_cell;
        let deta = profile
            .knot_states()
            .iter()
            .any(|&(_, d)| d < self.deta_lo + self.deta_cell || d >= hi - self.deta_cell);
        let largest = self.controls.iter().fold(0.0_f64, |m, a| m.max(a.abs()));
        let saturated = profile
            .ddeta
            .iter()
            .filter(|a| largest > 0.0 && a.abs() >= largest)
            .count();
        Edges {
            deta,
            ddeta: 4 * saturated >= profile.ddeta.len(),
        }
    }

    fn bins(&self) -> usize {
        self.eta_cells * self.deta_cells
    }

    /// The bin of a state; `None` when eta' is out of range. eta wraps around.
    fn bin(&self, eta: f64, deta: f64) -> Option<usize> {
        let j = ((deta - self.deta_lo) / self.deta_cell).floor();
        if !(j >= 0.0 && j < self.deta_cells as f64) {
            return None;
        }
        let i = (((eta + PI) / self.eta_cell).floor() as i64).rem_euclid(self.eta_cells as i64);
        Some(i as usize * self.deta_cells + j as usize)
    }

    /// The centre of a bin.
    fn centre(&self, bin: usize) -> (f64, f64) {
        let (i, j) = (bin / self.deta_cells, bin % self.deta_cells);
        (
            -PI + (i as f64 + 0.5) * self.eta_cell,
            self.deta_lo + (j as f64 + 0.5) * self.deta_cell,
        )
    }
}

/// The bottleneck dynamic programme on one elbow branch at hand speed `v`: paths whose worst ratio
/// reaches `cutoff` are dropped. Returns up to `count` profiles with their worst ratios, the best
/// first (for a periodic motion, the best whose end lies near its start), then the best of other
/// basins: each starts at least DISTINCT_START from every one chosen or turns eta by at least
/// DISTINCT_TURN more or less over the path (another homotopy class: bins wrap eta, so the
/// programme itself merges such paths only where they meet in a bin); and the edges expanded.
pub(super) fn dynamic_programme<const N: usize, T: ArmTask<N>>(
    search: &Search<N, T>,
    grid: &Grid,
    checks: &Checks,
    elbow: Elbow,
    v: f64,
    cutoff: f64,
    count: usize,
) -> (Vec<(f64, Profile)>, u64) {
    let expansion = Expansion {
        model: &search.model,
        grid,
        checks,
        elbow,
        v,
        cutoff,
    };
    let stages = checks.stages();
    let mut layers: Vec<Vec<Node>> = Vec::with_capacity(stages + 1);
    layers.push(first_layer(grid));
    let mut expansions = 0;
    for k in 0..stages {
        let (next, expanded) = expansion.stage(k, &layers[k]);
        expansions += expanded;
        layers.push(next);
        search.progress.advance(1);
    }
    let profiles = chosen_ends(&layers, grid, search.periodic, count)
        .into_iter()
        .map(|end| traced_back(&layers, grid, checks, elbow, end))
        .collect();
    (profiles, expansions)
}

/// The layer at the first knot: every bin at its centre, free of cost, its own origin.
fn first_layer(grid: &Grid) -> Vec<Node> {
    (0..grid.bins())
        .map(|b| {
            let (eta, deta) = grid.centre(b);
            Node {
                cost: 0.0,
                eta,
                deta,
                parent: b as u32,
                control: 0,
                origin: b as u32,
            }
        })
        .collect()
}

/// What one stage's expansion depends on besides its layer.
struct Expansion<'s, 'm, const N: usize, T: ArmTask<N>> {
    model: &'s TorqueModel<'m, N, T>,
    grid: &'s Grid,
    checks: &'s Checks,
    elbow: Elbow,
    v: f64,
    cutoff: f64,
}

impl<const N: usize, T: ArmTask<N>> Expansion<'_, '_, N, T> {
    /// The layer at knot `k + 1` from the layer `current` at knot `k`, and the expansions counted.
    fn stage(&self, k: usize, current: &[Node]) -> (Vec<Node>, u64) {
        let h = self.checks.step(k);
        let live: Vec<u32> = (0..current.len() as u32)
            .filter(|&b| current[b as usize].cost.is_finite())
            .collect();
        let expansions = (live.len() * self.grid.controls.len()) as u64;
        // Candidates per source bin in parallel; merged below in source order.
        let candidates: Vec<Vec<(u32, Node)>> = live
            .par_iter()
            .map(|&src| self.successors(k, h, src, current[src as usize]))
            .collect();
        let mut next = vec![EMPTY; self.grid.bins()];
        for list in candidates {
            for (target, node) in list {
                // Strictly better only: ties keep the earlier source, whatever the thread count.
                if node.cost < next[target as usize].cost {
                    next[target as usize] = node;
                }
            }
        }
        (next, expansions)
    }

    /// The states reached from `node` (bin `src`) over stage `k` of length `h`, one per control
    /// whose worst ratio on the way stays below the cutoff, with the bins they land in.
    fn successors(&self, k: usize, h: f64, src: u32, node: Node) -> Vec<(u32, Node)> {
        let checks = self.checks;
        let mut out = Vec::with_capacity(self.grid.controls.len());
        // Every control starts the stage at the node's orientation: one pose serves them all.
        let mut start_pose = None;
        for (c, &a) in self.grid.controls.iter().enumerate() {
            let end = advance((node.eta, node.deta), a, h);
            let Some(target) = self.grid.bin(end.eta, end.deta) else {
                continue;
            };
            let mut worst = node.cost;
            // The stage end first: where the state has moved most.
            for (m, (u, (s, point))) in checks.fractions.iter().zip(&checks.points[k]).enumerate().rev() {
                let o = advance((node.eta, node.deta), a, u * h);
                let ratio = if m == 0 {
                    start_pose
                        .get_or_insert_with(|| self.model.geometric_state_at(*s, point, &o, self.elbow))
                        .as_ref()
                        .map_or(f64::INFINITY, |g| {
                            self.model
                                .ratio(&self.model.with_rates(g, point, o.deta, o.ddeta), self.v)
                        })
                } else {
                    point_ratio(self.model, *s, point, &o, self.elbow, self.v)
                };
                worst = worst.max(ratio);
                if worst >= self.cutoff {
                    break;
                }
            }
            if worst < self.cutoff {
                out.push((
                    target as u32,
                    Node {
                        cost: worst,
                        eta: end.eta,
                        deta: end.deta,
                        parent: src,
                        control: c as u32,
                        origin: node.origin,
                    },
                ));
            }
        }
        out
    }
}

/// The bins at the last knot whose paths are returned, at most `count`: the best (for a periodic
/// motion, the best that closes), then the best of other basins; none when no path got through.
fn chosen_ends(layers: &[Vec<Node>], grid: &Grid, periodic: bool, count: usize) -> Vec<usize> {
    let last = &layers[layers.len() - 1];
    let closes = |n: &Node| {
        let start = &layers[0][n.origin as usize];
        let gap_eta = (n.eta - start.eta) - TAU * ((n.eta - start.eta) / TAU).round();
        gap_eta.abs() <= 2.0 * grid.eta_cell && (n.deta - start.deta).abs() <= 2.0 * grid.deta_cell
    };
    let pick = |filter: &dyn Fn(&Node) -> bool| {
        last.iter()
            .enumerate()
            .filter(|(_, n)| n.cost.is_finite() && filter(n))
            .fold(None::<(usize, f64)>, |best, (b, n)| match best {
                Some((_, c)) if c <= n.cost => best,
                _ => Some((b, n.cost)),
            })
    };
    let first = if periodic {
        pick(&closes).or_else(|| pick(&|_| true))
    } else {
        pick(&|_| true)
    };
    let Some((first, _)) = first else {
        return Vec::new();
    };
    // Then the best paths of other basins, cheapest first (ties: lower bin).
    let mut order: Vec<usize> = (0..last.len()).filter(|&b| last[b].cost.is_finite()).collect();
    order.sort_by(|&a, &b| last[a].cost.total_cmp(&last[b].cost).then(a.cmp(&b)));
    let start_eta = |b: usize| layers[0][last[b].origin as usize].eta;
    // Node orientations are never wrapped, so this is the net rotation over the path.
    let turn = |b: usize| last[b].eta - start_eta(b);
    let mut chosen = vec![first];
    for b in order {
        if chosen.len() >= count {
            break;
        }
        let distinct = chosen.iter().all(|&c| {
            let d = start_eta(b) - start_eta(c);
            (d - TAU * (d / TAU).round()).abs() >= DISTINCT_START
                || (turn(b) - turn(c)).abs() >= DISTINCT_TURN
        });
        if distinct {
            chosen.push(b);
        }
    }
    chosen
}

/// The profile whose path ends in bin `end` of the last knot, followed back through the
/// parents, with its worst ratio.
fn traced_back(
    layers: &[Vec<Node>],
    grid: &Grid,
    checks: &Checks,
    elbow: Elbow,
    end: usize,
) -> (f64, Profile) {
    let stages = layers.len() - 1;
    let mut bin = end;
    let mut ddeta = vec![0.0; stages];
    for k in (1..=stages).rev() {
        let node = layers[k][bin];
        ddeta[k - 1] = grid.controls[node.control as usize];
        bin = node.parent as usize;
    }
    let start = layers[0][bin];
    (
        layers[stages][end].cost,
        Profile {
            elbow,
            knots: checks.knots.clone(),
            eta0: start.eta,
            deta0: start.deta,
            ddeta,
        },
    )
}
