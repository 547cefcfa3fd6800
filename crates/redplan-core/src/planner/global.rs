//! The resolution-complete planner (DESIGN.md sect. 3): a bottleneck dynamic programme over
//! geometric redundancy profiles, then a continuous local refinement of its winners.
//!
//! A profile eta(s) has constant eta'' on each path stage (the geometric form of the seed's
//! constant Ra per step), so the motion is continuous and its torques are checked inside every
//! stage, not only at knots. At one hand speed v (v = 1 without gravity and velocity limits, where
//! torques scale with v^2) the cost of a profile is its worst torque (or joint speed) ratio; its
//! fastest speed follows exactly from the bounds each limit puts on v^2.
//!
//! 1. **Dynamic programme**, per elbow branch: the states (eta, eta') at every knot are binned on a
//!    grid; eta'' takes values from a symmetric set on each stage; every bin keeps the continuous
//!    state with the smallest worst ratio so far that reached it. The search is complete at the
//!    resolution of the grid and the control set. Each stage is expanded in parallel and merged in
//!    a fixed order, so the result does not depend on the thread count. A screening pass on a grid
//!    half as fine gives candidates (the best path, and the best from other start orientations);
//!    once refined, the best of them prunes the full-resolution pass, which then only looks for
//!    a better path.
//! 2. **Sequential linear programming** on (eta_0, eta'_0, eta''_1..N) over finer stages (split
//!    in two level by level, up to `refine_subdivisions` per stage): the torques are linearised at
//!    every check point, an LP (clarabel) minimises the worst ratio inside a trust region, and a
//!    step is kept only when the true worst ratio falls, so refining never makes a profile slower.
//!    All candidates are refined on the first level; the fastest goes on to the finer ones.
//! 3. Without v^2 scaling (gravity, joint speed limits) the search runs at a fixed speed, the
//!    refinement follows the profile's fastest speed, and the search is repeated near the speed
//!    reached until it stops moving.
//!
//! Periodic motions close the loop: eta(L) = eta(0) + 2 pi n and eta'(L) = eta'(0), imposed by a
//! least-norm correction of the winner and then as equality constraints of every LP.

use std::f64::consts::{PI, TAU};

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT,
    ZeroConeT,
};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::kinematics::Elbow;
use crate::path::{Path, PathPoint};
use crate::planner::profile::{Orientation, Profile, TorqueModel, stage_knots};
use crate::planner::{Found, Progress};
use crate::scenario::{GlobalSettings, Scenario};

/// Output states per stage of the written motion (ends included).
const OUTPUT_POINTS: usize = 8;
/// Rows whose ratio is below this fraction of the worst stay out of the LP.
const ACTIVE_FRACTION: f64 = 0.5;
/// Trust-region radius (in units of the variable scales) at the start, its bounds and factors.
const TRUST_START: f64 = 0.05;
const TRUST_MAX: f64 = 1.0;
const TRUST_MIN: f64 = 1e-7;
/// The refinement stops when the LP promises less than this relative decrease of the worst ratio.
const CONVERGED: f64 = 1e-7;
/// Further candidates of a branch start at least this far (rad) in orientation from the others.
const DISTINCT_START: f64 = 0.5;
/// Speed rounds (DP at one speed, refinement, new speed) when the torques do not scale with v^2.
const SPEED_ROUNDS: usize = 6;

/// What the global search found: its best profile and what it took.
#[derive(Debug, Clone)]
pub struct GlobalOutcome {
    /// The refined profile.
    pub profile: Profile,
    /// Its fastest speed over the refinement's check points (m/s).
    pub speed: f64,
    /// The speed of the dynamic programme's winner alone, on the same check points (m/s).
    pub dp_speed: f64,
    /// Stage expansions of the dynamic programme plus linear programmes solved.
    pub work: u64,
}

/// The global planner: the dynamic programme and its refinement, as a candidate for the
/// certificate.
pub fn search(scenario: &Scenario, path: &Path, progress: &dyn Progress) -> Result<Found> {
    let outcome = optimise(scenario, path, progress)?;
    Ok(Found {
        candidates: vec![outcome.profile.to_motion(outcome.speed, OUTPUT_POINTS)],
        rollouts: outcome.work,
    })
}

/// Runs the search and the refinement (as many refinement iterations as the settings ask).
pub fn optimise(scenario: &Scenario, path: &Path, progress: &dyn Progress) -> Result<GlobalOutcome> {
    let model = TorqueModel::new(&scenario.arm, path).ok_or_else(|| Error::Unsupported {
        what: "the global planner needs a 3-link arm".to_string(),
    })?;
    let settings = &scenario.planner.global;
    let periodic = scenario.planner.periodic;
    let coarse = Checks::new(
        path,
        stage_knots(path, settings.stages),
        settings.checks_per_stage,
    );
    // Refinement levels: stages split in two at each level, up to `refine_subdivisions` per stage;
    // each level starts from the previous one's optimum.
    let mut factors = Vec::new();
    let mut factor = 1;
    while factor * 2 < settings.refine_subdivisions {
        factor *= 2;
        factors.push(factor);
    }
    factors.push(settings.refine_subdivisions);
    let levels: Vec<Checks> = factors
        .iter()
        .map(|f| {
            Checks::new(
                path,
                stage_knots(path, settings.stages * f),
                settings.checks_per_stage,
            )
        })
        .collect();
    let fine = &levels[levels.len() - 1];
    let branches = scenario.planner.elbow.branches();
    let mut work = 0;
    // The hand speed at which ratios are compared: any speed when torques scale with v^2.
    let mut v = if model.homogeneous {
        1.0
    } else {
        // Start near the best constant orientation's speed.
        let grid = Grid::new(settings, Pass::Full);
        let mut fastest: f64 = 1e-3;
        for &elbow in branches {
            for i in 0..grid.eta_cells {
                let eta = -PI + (i as f64 + 0.5) * grid.eta_cell;
                let constant = Profile::constant(elbow, coarse.knots.clone(), eta);
                fastest = fastest.max(coarse.speed(&model, &constant));
            }
        }
        fastest
    };
    let mut best: Option<(f64, f64, Profile)> = None;
    for round in 0..SPEED_ROUNDS {
        // A screening pass on a grid half as fine finds a basin and, refined, an incumbent; the
        // full grid then searches for anything better, pruned by the incumbent's worst ratio.
        let mut incumbent: Option<(f64, Profile)> = None;
        let mut dp_speed: f64 = 0.0;
        for pass in [Pass::Screen, Pass::Full] {
            let grid = Grid::new(settings, pass);
            // Paths no better than the incumbent at this speed are not worth finishing.
            let cutoff = incumbent
                .as_ref()
                .map_or(f64::INFINITY, |(_, p)| fine.ratio(&model, p, v));
            progress.phase(
                "global: dynamic programme",
                (settings.stages * branches.len()) as u64,
            );
            let mut winners = Vec::new();
            for &elbow in branches {
                let count = match pass {
                    Pass::Screen => settings.candidates,
                    Pass::Full => 1,
                };
                let (found, expansions) = dynamic_programme(
                    &model, &grid, &coarse, elbow, v, cutoff, periodic, count, progress,
                );
                work += expansions;
                winners.extend(found.into_iter().map(|(_, profile)| profile));
            }
            // The winners race through the first refinement level; the fastest goes on.
            if let Some(polished) = polish(&model, &levels, winners, v, periodic, settings, progress) {
                work += polished.lps;
                dp_speed = dp_speed.max(polished.unrefined_speed);
                if incumbent.as_ref().is_none_or(|(s, _)| polished.speed > *s) {
                    incumbent = Some((polished.speed, polished.profile));
                }
            }
        }
        if let Some((speed, profile)) = incumbent
            && best.as_ref().is_none_or(|(s, _, _)| speed > *s)
        {
            let dp = best.as_ref().map_or(dp_speed, |(_, d, _)| d.max(dp_speed));
            best = Some((speed, dp, profile));
        }
        // Torques that scale with v^2 need one round; otherwise search again near the new speed.
        let reached = best.as_ref().map_or(0.0, |(s, _, _)| *s);
        if model.homogeneous || reached <= 0.0 || round > 0 && (reached - v).abs() < 0.02 * reached {
            break;
        }
        v = reached;
    }
    match best {
        Some((speed, dp_speed, profile)) if speed > 0.0 => Ok(GlobalOutcome {
            profile,
            speed,
            dp_speed,
            work,
        }),
        _ => Err(Error::NoMotionFound {
            reason: format!(
                "the global search over {} stages finds no redundancy profile that keeps every joint torque within its limits at any speed on the {} elbow branch(es)",
                settings.stages,
                branches.len()
            ),
        }),
    }
}

/// A dynamic programme's winner after refinement.
#[derive(Debug, Clone)]
struct Polished {
    profile: Profile,
    speed: f64,
    /// The winner's own speed on the finest check points.
    unrefined_speed: f64,
    lps: u64,
}

/// Refines the winners on the first level, then the fastest of them on the finer levels; never
/// slower than the fastest winner itself on the finest checks. `None` without winners.
fn polish(
    model: &TorqueModel,
    levels: &[Checks],
    winners: Vec<Profile>,
    v: f64,
    periodic: bool,
    settings: &GlobalSettings,
    progress: &dyn Progress,
) -> Option<Polished> {
    let fine = &levels[levels.len() - 1];
    progress.phase(
        "global: refinement",
        (settings.refine_iterations * (levels.len() + winners.len() - 1)) as u64,
    );
    let mut lps = 0;
    let mut unrefined_best: Option<(f64, Profile)> = None;
    let mut leader: Option<(f64, Profile)> = None;
    for (i, level) in levels.iter().enumerate() {
        let entrants = match leader.take() {
            Some((_, profile)) if i > 0 => vec![profile],
            _ => winners.clone(),
        };
        // Entrants are refined in parallel and compared in their order.
        let results: Vec<_> = entrants
            .into_par_iter()
            .map(|entrant| {
                let unrefined = (i == 0).then(|| {
                    let mut unrefined = subdivide(&entrant, &fine.knots);
                    if periodic {
                        close_loop(&mut unrefined);
                    }
                    (fine.speed(model, &unrefined), unrefined)
                });
                let mut profile = subdivide(&entrant, &level.knots);
                if periodic {
                    close_loop(&mut profile);
                }
                let start_speed = level.speed(model, &profile);
                let refined = refine_speed(
                    model,
                    level,
                    profile,
                    start_speed,
                    v,
                    periodic,
                    settings,
                    progress,
                );
                (unrefined, refined)
            })
            .collect();
        for (unrefined, (refined, speed, solved)) in results {
            if let Some((s, p)) = unrefined
                && unrefined_best.as_ref().is_none_or(|(b, _)| s > *b)
            {
                unrefined_best = Some((s, p));
            }
            lps += solved;
            if leader.as_ref().is_none_or(|(s, _)| speed > *s) {
                leader = Some((speed, refined));
            }
        }
    }
    let (mut speed, mut profile) = leader?;
    let (unrefined_speed, unrefined) = unrefined_best?;
    // Levels check ever more points: keep the unrefined profile should it come out ahead.
    if speed < unrefined_speed {
        profile = unrefined;
        speed = unrefined_speed;
    }
    Some(Polished {
        profile,
        speed,
        unrefined_speed,
        lps,
    })
}

/// Refines a profile of fastest speed `speed`; without v^2 scaling, moves the speed at which it
/// is refined to the new profile's fastest speed until that stops gaining. Never returns a slower
/// profile.
#[allow(clippy::too_many_arguments)]
fn refine_speed(
    model: &TorqueModel,
    fine: &Checks,
    mut profile: Profile,
    mut speed: f64,
    v: f64,
    periodic: bool,
    settings: &GlobalSettings,
    progress: &dyn Progress,
) -> (Profile, f64, u64) {
    let mut lps = 0;
    for _ in 0..SPEED_ROUNDS {
        let at = if model.homogeneous { 1.0 } else { speed.max(v) };
        let (refined, solved) = refine(model, fine, profile.clone(), at, periodic, settings, progress);
        lps += solved;
        let refined_speed = fine.speed(model, &refined);
        if refined_speed <= speed {
            break;
        }
        let gain = refined_speed / speed.max(1e-300) - 1.0;
        profile = refined;
        speed = refined_speed;
        if model.homogeneous || gain < 1e-4 {
            break;
        }
    }
    (profile, speed, lps)
}

/// The two passes of the dynamic programme.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pass {
    /// Half the cells in eta and eta'.
    Screen,
    /// The grid of the settings.
    Full,
}

/// Where the torques of every stage are checked: fractions u = m / checks of the stage, ends
/// included, with their path points (the end of a stage takes the left limit at a path joint).
#[derive(Debug, Clone)]
struct Checks {
    knots: Vec<f64>,
    fractions: Vec<f64>,
    points: Vec<Vec<PathPoint>>,
}

impl Checks {
    fn new(path: &Path, knots: Vec<f64>, per_stage: usize) -> Self {
        let fractions: Vec<f64> = (0..=per_stage).map(|m| m as f64 / per_stage as f64).collect();
        let points = knots
            .windows(2)
            .map(|w| {
                fractions
                    .iter()
                    .enumerate()
                    .map(|(m, u)| {
                        let s = w[0] + u * (w[1] - w[0]);
                        if m == per_stage {
                            path.at_left(s)
                        } else {
                            path.at(s)
                        }
                    })
                    .collect()
            })
            .collect();
        Checks {
            knots,
            fractions,
            points,
        }
    }

    fn stages(&self) -> usize {
        self.knots.len() - 1
    }

    fn step(&self, k: usize) -> f64 {
        self.knots[k + 1] - self.knots[k]
    }

    /// The fastest hand speed of a profile on these check points, exactly: a geometric state run
    /// at speed v needs torques v^2 b + gravity and joint rates v q', so each limit bounds v^2
    /// (assuming, as a speed search does, that slower is never harder). 0 when infeasible.
    fn speed(&self, model: &TorqueModel, profile: &Profile) -> f64 {
        let mut v2_max = f64::INFINITY;
        for (point, o) in self.orientations(profile) {
            let Some(g) = model.geometric_state_at(point, &o, profile.elbow) else {
                return 0.0;
            };
            let rest = model.torques(&g, 0.0);
            let unit = model.torques(&g, 1.0);
            for (i, link) in model.arm.links.iter().enumerate() {
                let b = unit[i] - rest[i];
                if rest[i] > link.torque_max || rest[i] < link.torque_min {
                    return 0.0;
                }
                if b > 0.0 {
                    v2_max = v2_max.min((link.torque_max - rest[i]) / b);
                } else if b < 0.0 {
                    v2_max = v2_max.min((link.torque_min - rest[i]) / b);
                }
                if let Some(vmax) = link.velocity_max {
                    v2_max = v2_max.min((vmax / g.dq[i].abs()).powi(2));
                }
            }
        }
        if v2_max.is_finite() { v2_max.sqrt() } else { 0.0 }
    }

    /// Worst ratio of a profile on these knots at hand speed `v`; infinite out of reach.
    fn ratio(&self, model: &TorqueModel, profile: &Profile, v: f64) -> f64 {
        self.orientations(profile)
            .map(|(point, o)| point_ratio(model, point, &o, profile.elbow, v))
            .fold(0.0, f64::max)
    }

    /// Every check point of a profile on these knots with its orientation.
    fn orientations<'c>(
        &'c self,
        profile: &'c Profile,
    ) -> impl Iterator<Item = (&'c PathPoint, Orientation)> + 'c {
        let starts = profile.knot_states();
        self.points.iter().enumerate().flat_map(move |(k, points)| {
            let (start, a, h) = (starts[k], profile.ddeta[k], self.step(k));
            self.fractions
                .iter()
                .zip(points)
                .map(move |(u, point)| (point, advance(start, a, u * h)))
        })
    }
}

/// The orientation `ds` past a state (eta, eta') under constant eta'' = `a`.
fn advance(start: (f64, f64), a: f64, ds: f64) -> Orientation {
    Orientation {
        eta: start.0 + start.1 * ds + 0.5 * a * ds * ds,
        deta: start.1 + a * ds,
        ddeta: a,
    }
}

fn point_ratio(model: &TorqueModel, point: &PathPoint, o: &Orientation, elbow: Elbow, v: f64) -> f64 {
    model
        .geometric_state_at(point, o, elbow)
        .map_or(f64::INFINITY, |g| model.ratio(&g, v))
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

/// The state grid and the control set.
#[derive(Debug, Clone)]
struct Grid {
    eta_cells: usize,
    eta_cell: f64,
    deta_cells: usize,
    deta_lo: f64,
    deta_cell: f64,
    controls: Vec<f64>,
}

impl Grid {
    fn new(settings: &GlobalSettings, pass: Pass) -> Self {
        let [lo, hi] = settings.deta_range;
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
                .map(|c| settings.ddeta_max * (2.0 * c as f64 / (settings.controls - 1) as f64 - 1.0))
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
/// first (for a periodic motion, the best whose end lies near its start), then the best from
/// starts in other orientations; and the edges expanded.
#[allow(clippy::too_many_arguments)]
fn dynamic_programme(
    model: &TorqueModel,
    grid: &Grid,
    checks: &Checks,
    elbow: Elbow,
    v: f64,
    cutoff: f64,
    periodic: bool,
    count: usize,
    progress: &dyn Progress,
) -> (Vec<(f64, Profile)>, u64) {
    let stages = checks.stages();
    let mut layers: Vec<Vec<Node>> = Vec::with_capacity(stages + 1);
    layers.push(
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
            .collect(),
    );
    let mut expansions = 0;
    for k in 0..stages {
        let h = checks.step(k);
        let current = &layers[k];
        let live: Vec<u32> = (0..current.len() as u32)
            .filter(|&b| current[b as usize].cost.is_finite())
            .collect();
        expansions += (live.len() * grid.controls.len()) as u64;
        // Candidates per source bin in parallel; merged below in source order.
        let candidates: Vec<Vec<(u32, Node)>> = live
            .par_iter()
            .map(|&src| {
                let node = current[src as usize];
                let mut out = Vec::with_capacity(grid.controls.len());
                for (c, &a) in grid.controls.iter().enumerate() {
                    let end = advance((node.eta, node.deta), a, h);
                    let Some(target) = grid.bin(end.eta, end.deta) else {
                        continue;
                    };
                    let mut worst = node.cost;
                    // The stage end first: where the state has moved most.
                    for (u, point) in checks.fractions.iter().zip(&checks.points[k]).rev() {
                        let o = advance((node.eta, node.deta), a, u * h);
                        worst = worst.max(point_ratio(model, point, &o, elbow, v));
                        if worst >= cutoff {
                            break;
                        }
                    }
                    if worst < cutoff {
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
            })
            .collect();
        let mut next = vec![EMPTY; grid.bins()];
        for list in candidates {
            for (target, node) in list {
                // Strictly better only: ties keep the earlier source, whatever the thread count.
                if node.cost < next[target as usize].cost {
                    next[target as usize] = node;
                }
            }
        }
        layers.push(next);
        progress.advance(1);
    }
    let last = &layers[stages];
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
        return (Vec::new(), expansions);
    };
    // Then the best paths from starts in other orientations, cheapest first (ties: lower bin).
    let mut order: Vec<usize> = (0..last.len()).filter(|&b| last[b].cost.is_finite()).collect();
    order.sort_by(|&a, &b| last[a].cost.total_cmp(&last[b].cost).then(a.cmp(&b)));
    let start_eta = |b: usize| layers[0][last[b].origin as usize].eta;
    let mut chosen = vec![first];
    for b in order {
        if chosen.len() >= count {
            break;
        }
        let distinct = chosen.iter().all(|&c| {
            let d = start_eta(b) - start_eta(c);
            (d - TAU * (d / TAU).round()).abs() >= DISTINCT_START
        });
        if distinct {
            chosen.push(b);
        }
    }
    let profiles = chosen
        .into_iter()
        .map(|end| {
            let mut bin = end;
            let mut ddeta = vec![0.0; stages];
            for k in (1..=stages).rev() {
                let node = layers[k][bin];
                ddeta[k - 1] = grid.controls[node.control as usize];
                bin = node.parent as usize;
            }
            let start = layers[0][bin];
            (
                last[end].cost,
                Profile {
                    elbow,
                    knots: checks.knots.clone(),
                    eta0: start.eta,
                    deta0: start.deta,
                    ddeta,
                },
            )
        })
        .collect();
    (profiles, expansions)
}

/// The same profile on finer knots (which include the profile's own).
fn subdivide(profile: &Profile, knots: &[f64]) -> Profile {
    let ddeta = knots
        .windows(2)
        .map(|w| {
            let mid = 0.5 * (w[0] + w[1]);
            let k = profile.knots[1..]
                .iter()
                .position(|&b| mid < b)
                .unwrap_or(profile.ddeta.len() - 1);
            profile.ddeta[k]
        })
        .collect();
    Profile {
        elbow: profile.elbow,
        knots: knots.to_vec(),
        eta0: profile.eta0,
        deta0: profile.deta0,
        ddeta,
    }
}

/// Effect of each stage's eta'' on eta(L) and eta'(L), the start state held.
fn closure_weights(profile: &Profile) -> (Vec<f64>, Vec<f64>) {
    let l = profile.knots[profile.knots.len() - 1];
    let on_eta = profile
        .knots
        .windows(2)
        .map(|w| (w[1] - w[0]) * (l - 0.5 * (w[0] + w[1])))
        .collect();
    let on_deta = profile.knots.windows(2).map(|w| w[1] - w[0]).collect();
    (on_eta, on_deta)
}

/// The loop's gaps: eta(L) - eta(0) - 2 pi n (n the nearest number of turns) and
/// eta'(L) - eta'(0).
fn closure_gap(profile: &Profile) -> (f64, f64) {
    let states = profile.knot_states();
    let (start, end) = (states[0], states[states.len() - 1]);
    let turn = end.0 - start.0;
    (turn - TAU * (turn / TAU).round(), end.1 - start.1)
}

/// Closes the loop with the least-norm change of the stages' eta''.
fn close_loop(profile: &mut Profile) {
    let (we, wd) = closure_weights(profile);
    let (ge, gd) = closure_gap(profile);
    // (W W^T) lambda = -gap with W = [we; wd]; delta = W^T lambda.
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let (m11, m12, m22) = (dot(&we, &we), dot(&we, &wd), dot(&wd, &wd));
    let det = m11 * m22 - m12 * m12;
    if det.abs() < 1e-300 {
        return;
    }
    let l1 = (-ge * m22 + gd * m12) / det;
    let l2 = (-gd * m11 + ge * m12) / det;
    for (k, a) in profile.ddeta.iter_mut().enumerate() {
        *a += l1 * we[k] + l2 * wd[k];
    }
}

/// Torques and joint rates at one check point, with their derivatives with respect to the
/// orientation state (eta, eta', eta'').
#[derive(Debug, Clone, Copy)]
struct Linearisation {
    ratio: f64,
    tau: [f64; 3],
    /// d tau_i / d (eta, eta', eta'').
    dtau: [[f64; 3]; 3],
    rate: [f64; 3],
    /// d qd_i / d (eta, eta').
    drate: [[f64; 2]; 3],
}

fn loads(
    model: &TorqueModel,
    point: &PathPoint,
    o: &Orientation,
    elbow: Elbow,
    v: f64,
) -> Option<([f64; 3], [f64; 3])> {
    let g = model.geometric_state_at(point, o, elbow)?;
    let tau = model.torques(&g, v);
    Some((tau, [0, 1, 2].map(|i| v * g.dq[i])))
}

fn linearise(
    model: &TorqueModel,
    point: &PathPoint,
    o: &Orientation,
    elbow: Elbow,
    v: f64,
) -> Option<Linearisation> {
    let (tau, rate) = loads(model, point, o, elbow, v)?;
    let g = model.geometric_state_at(point, o, elbow)?;
    let ratio = model.ratio(&g, v);
    let de = 1e-6;
    let dd = 1e-3 * (1.0 + o.deta.abs());
    let da = 1.0 + 1e-3 * o.ddeta.abs();
    let shifted = |e: f64, d: f64, a: f64| {
        loads(
            model,
            point,
            &Orientation {
                eta: o.eta + e,
                deta: o.deta + d,
                ddeta: o.ddeta + a,
            },
            elbow,
            v,
        )
    };
    let (tep, rep) = shifted(de, 0.0, 0.0)?;
    let (tem, rem) = shifted(-de, 0.0, 0.0)?;
    // Torques are quadratic in eta' and linear in eta'': these differences are exact.
    let (tdp, rdp) = shifted(0.0, dd, 0.0)?;
    let (tdm, rdm) = shifted(0.0, -dd, 0.0)?;
    let (tap, _) = shifted(0.0, 0.0, da)?;
    let mut dtau = [[0.0; 3]; 3];
    let mut drate = [[0.0; 2]; 3];
    for i in 0..3 {
        dtau[i] = [
            (tep[i] - tem[i]) / (2.0 * de),
            (tdp[i] - tdm[i]) / (2.0 * dd),
            (tap[i] - tau[i]) / da,
        ];
        drate[i] = [(rep[i] - rem[i]) / (2.0 * de), (rdp[i] - rdm[i]) / (2.0 * dd)];
    }
    Some(Linearisation {
        ratio,
        tau,
        dtau,
        rate,
        drate,
    })
}

/// Sequential linear programming on the profile at hand speed `v`: minimise the worst ratio over
/// the check points. Returns the best profile met (never worse than the start) and the LPs solved.
fn refine(
    model: &TorqueModel,
    checks: &Checks,
    start: Profile,
    v: f64,
    periodic: bool,
    settings: &GlobalSettings,
    progress: &dyn Progress,
) -> (Profile, u64) {
    let n = checks.stages();
    let mut profile = start;
    let mut current = checks.ratio(model, &profile, v);
    if !current.is_finite() || settings.refine_iterations == 0 {
        return (profile, 0);
    }
    // Variable scales: eta'' (rad/m^2), knot eta (rad), knot eta' (rad/m).
    let length = checks.knots[n];
    let scale_a = settings.ddeta_max;
    let scale_e = 1.0;
    let scale_d = 1.0 / length;
    let (ia, ie, id, ir) = (0, n, 2 * n + 1, 3 * n + 2);
    let vars = 3 * n + 3;
    let mut trust = TRUST_START;
    let mut solved = 0;
    for _ in 0..settings.refine_iterations {
        if trust < TRUST_MIN {
            break;
        }
        let states = profile.knot_states();
        let sites: Vec<(usize, usize)> = (0..n)
            .flat_map(|k| (0..checks.fractions.len()).map(move |m| (k, m)))
            .collect();
        let lin: Option<Vec<Linearisation>> = sites
            .par_iter()
            .map(|&(k, m)| {
                let o = advance(states[k], profile.ddeta[k], checks.fractions[m] * checks.step(k));
                linearise(model, &checks.points[k][m], &o, profile.elbow, v)
            })
            .collect();
        let Some(lin) = lin else {
            break;
        };
        let worst = lin.iter().fold(0.0_f64, |w, l| w.max(l.ratio));
        let threshold = ACTIVE_FRACTION * worst;
        // Triplets of A, right-hand side b: A x + s = b, s in the cones.
        let (mut rows, mut cols, mut vals, mut b) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut row = 0;
        let mut push = |entries: &[(usize, f64)], rhs: f64, row: &mut usize| {
            for &(c, x) in entries {
                if x != 0.0 {
                    rows.push(*row);
                    cols.push(c);
                    vals.push(x);
                }
            }
            b.push(rhs);
            *row += 1;
        };
        // Continuity of (eta, eta') at every knot.
        for k in 0..n {
            let h = checks.step(k);
            push(
                &[
                    (ie + k + 1, scale_e),
                    (ie + k, -scale_e),
                    (id + k, -h * scale_d),
                    (ia + k, -0.5 * h * h * scale_a),
                ],
                0.0,
                &mut row,
            );
            push(
                &[(id + k + 1, scale_d), (id + k, -scale_d), (ia + k, -h * scale_a)],
                0.0,
                &mut row,
            );
        }
        let mut zero_rows = 2 * n;
        if periodic {
            let (ge, gd) = closure_gap(&profile);
            push(&[(ie + n, scale_e), (ie, -scale_e)], -ge, &mut row);
            push(&[(id + n, scale_d), (id, -scale_d)], -gd, &mut row);
            zero_rows += 2;
        }
        // Torque and joint-speed rows near the worst, on the side of the limit each is on.
        for (&(k, m), l) in sites.iter().zip(&lin) {
            let ds = checks.fractions[m] * checks.step(k);
            let chain = |g: [f64; 3]| -> [(usize, f64); 3] {
                [
                    (ia + k, (g[0] * 0.5 * ds * ds + g[1] * ds + g[2]) * scale_a),
                    (ie + k, g[0] * scale_e),
                    (id + k, (g[0] * ds + g[1]) * scale_d),
                ]
            };
            for (i, link) in model.arm.links.iter().enumerate() {
                if link.torque_ratio(l.tau[i]) >= threshold {
                    let limit = if l.tau[i] >= 0.0 {
                        link.torque_max
                    } else {
                        -link.torque_min
                    };
                    let sign = if l.tau[i] >= 0.0 { 1.0 } else { -1.0 };
                    let e = chain(l.dtau[i]).map(|(c, x)| (c, sign * x / limit));
                    push(
                        &[e[0], e[1], e[2], (ir, -1.0)],
                        -sign * l.tau[i] / limit,
                        &mut row,
                    );
                }
                if let Some(vmax) = link.velocity_max
                    && l.rate[i].abs() / vmax >= threshold
                {
                    let sign = if l.rate[i] >= 0.0 { 1.0 } else { -1.0 };
                    let g = [l.drate[i][0], l.drate[i][1], 0.0];
                    let e = chain(g).map(|(c, x)| (c, sign * x / vmax));
                    push(
                        &[e[0], e[1], e[2], (ir, -1.0)],
                        -sign * l.rate[i] / vmax,
                        &mut row,
                    );
                }
            }
        }
        // The trust region on the free variables.
        let mut free: Vec<usize> = (0..n).map(|k| ia + k).collect();
        free.extend([ie, id]);
        for &c in &free {
            push(&[(c, 1.0)], trust, &mut row);
            push(&[(c, -1.0)], trust, &mut row);
        }
        let nonneg_rows = row - zero_rows;
        let a = CscMatrix::new_from_triplets(row, vars, rows, cols, vals);
        let p = CscMatrix::<f64>::zeros((vars, vars));
        let mut q = vec![0.0; vars];
        q[ir] = 1.0;
        let cones: Vec<SupportedConeT<f64>> = vec![ZeroConeT(zero_rows), NonnegativeConeT(nonneg_rows)];
        let Ok(lp_settings) = DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(100)
            .build()
        else {
            break;
        };
        let Ok(mut solver) = DefaultSolver::new(&p, &q, &a, &b, &cones, lp_settings) else {
            break;
        };
        solver.solve();
        solved += 1;
        progress.advance(1);
        if !matches!(
            solver.solution.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        ) {
            trust *= 0.25;
            continue;
        }
        let x = &solver.solution.x;
        let predicted = x[ir];
        // A linear model that promises nothing more: a local optimum at this resolution.
        if current - predicted <= CONVERGED * current {
            break;
        }
        let mut trial = profile.clone();
        trial.eta0 += x[ie] * scale_e;
        trial.deta0 += x[id] * scale_d;
        for k in 0..n {
            trial.ddeta[k] += x[ia + k] * scale_a;
        }
        if periodic {
            // Remove the linearisation's rounding from the loop's closure.
            close_loop(&mut trial);
        }
        let ratio = checks.ratio(model, &trial, v);
        if ratio < current {
            let achieved = current - ratio;
            let expected = (current - predicted).max(1e-300);
            profile = trial;
            current = ratio;
            if achieved > 0.5 * expected {
                trust = (trust * 2.0).min(TRUST_MAX);
            }
        } else {
            trust *= 0.25;
        }
    }
    (profile, solved)
}

#[cfg(test)]
#[allow(clippy::expect_used)]
mod tests {
    use super::*;
    use crate::arm::Link;
    use crate::planner::{NoProgress, PlannerKind, evaluate_speed, plan};

    /// A lighter grid than the default, for the tests that only compare runs with each other.
    fn light(mut s: Scenario) -> Scenario {
        let g = &mut s.planner.global;
        g.stages = 12;
        g.eta_cells = 32;
        g.deta_cells = 21;
        g.controls = 5;
        g.refine_subdivisions = 2;
        g.refine_iterations = 15;
        s
    }

    #[test]
    #[cfg_attr(debug_assertions, ignore = "over 10 s unoptimised: run with --release")]
    fn default_scenario_beats_the_paper_figure_and_certifies() {
        let p = plan(&Scenario::paper(), PlannerKind::Global, &NoProgress).expect("global plan");
        assert!(p.certificate.ok);
        assert!(p.speed >= 1.12, "global speed {}", p.speed);
    }

    #[test]
    #[cfg_attr(debug_assertions, ignore = "over 10 s unoptimised: run with --release")]
    fn periodic_motion_certifies_and_loops() {
        let mut s = Scenario::paper();
        s.planner.periodic = true;
        let p = plan(&s, PlannerKind::Global, &NoProgress).expect("periodic plan");
        assert!(p.certificate.ok, "{:?}", p.certificate.failures);
        let gap = p.certificate.periodic_gap.expect("periodic gap reported");
        assert!(gap <= 1e-6, "gap {gap}");
        assert!(p.speed > 0.8, "periodic speed {}", p.speed);
    }

    #[test]
    fn same_result_with_one_and_two_threads() {
        let s = light(Scenario::paper());
        let run = |threads| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool");
            pool.install(|| plan(&s, PlannerKind::Global, &NoProgress).expect("plan"))
        };
        let (one, two) = (run(1), run(2));
        assert_eq!(one.speed.to_bits(), two.speed.to_bits());
        assert_eq!(one.samples, two.samples);
    }

    #[test]
    fn refining_never_lowers_the_speed() {
        for s in [light(Scenario::paper()), {
            let mut s = light(Scenario::paper());
            s.path = crate::path::PathSpec::Circle {
                center: [0.2, 0.1],
                radius: 0.005,
                start_angle: 0.0,
                direction: crate::path::Direction::Ccw,
                turns: 1.0,
            };
            s
        }] {
            let path = s.build_path().expect("path");
            let refined = optimise(&s, &path, &NoProgress).expect("refined");
            let mut dp_only = s.clone();
            dp_only.planner.global.refine_iterations = 0;
            let unrefined = optimise(&dp_only, &path, &NoProgress).expect("dp only");
            assert!(refined.speed >= refined.dp_speed);
            assert!(
                refined.speed >= unrefined.speed,
                "refined {} < DP only {}",
                refined.speed,
                unrefined.speed
            );
            // The refinement matters: the grid alone does not reach the top of its basin.
            assert!(refined.speed > 1.05 * unrefined.speed);
        }
    }

    #[test]
    #[cfg_attr(debug_assertions, ignore = "over 10 s unoptimised: run with --release")]
    fn finds_a_motion_where_the_greedy_fails() {
        let mut s = Scenario::paper();
        // A small initial grid keeps the greedy search quick.
        s.planner.paper.eta_count = 12;
        s.planner.paper.rv_count = 9;
        let v = 1.12;
        let greedy = evaluate_speed(&s, PlannerKind::Paper, v, &NoProgress).expect("verdict");
        assert!(greedy.plan.is_none(), "the greedy search succeeds at {v} m/s");
        let global = plan(&s, PlannerKind::Global, &NoProgress).expect("global plan");
        assert!(
            global.certificate.ok && global.speed > v,
            "global {}",
            global.speed
        );
        let at_v = evaluate_speed(&s, PlannerKind::Global, v, &NoProgress).expect("verdict");
        assert!(at_v.plan.is_some_and(|p| p.certificate.ok && p.speed == v));
        let beyond =
            evaluate_speed(&s, PlannerKind::Global, 1.01 * global.speed, &NoProgress).expect("verdict");
        assert!(beyond.plan.is_none() && beyond.failure.is_some());
    }

    #[test]
    fn infeasible_scenario_ends_with_a_clear_message() {
        let mut s = light(Scenario::paper());
        // Gravity the first joint cannot hold even at rest.
        s.arm.gravity = 9.81;
        s.arm.links[0] = Link::new(0.2, 0.2, 0.1, 66.6e-5, 1e-3);
        let err = plan(&s, PlannerKind::Global, &NoProgress).expect_err("infeasible");
        assert!(matches!(err, Error::NoMotionFound { .. }), "{err}");
        assert!(!err.is_bad_input());
        assert!(err.to_string().contains("no redundancy profile"), "{err}");
    }

    #[test]
    fn joint_speed_limits_hold() {
        let free = plan(&light(Scenario::paper()), PlannerKind::Global, &NoProgress).expect("plan");
        let fastest_q3 = free.samples.iter().map(|s| s.qd[2].abs()).fold(0.0, f64::max);
        let mut s = light(Scenario::paper());
        s.arm.links[2].velocity_max = Some(0.8 * fastest_q3);
        let limited = plan(&s, PlannerKind::Global, &NoProgress).expect("limited plan");
        assert!(limited.certificate.ok, "{:?}", limited.certificate.failures);
        assert!(limited.certificate.max_velocity_ratio[2] <= 1.0 + 1e-3);
        assert!(limited.speed > 0.0);
    }

    #[test]
    fn closing_the_loop_zeroes_the_gap() {
        let path = Scenario::paper().build_path().expect("path");
        let knots = stage_knots(&path, 10);
        let mut p = Profile {
            elbow: Elbow::Positive,
            knots,
            eta0: 0.3,
            deta0: 5.0,
            ddeta: (0..10).map(|k| 100.0 * k as f64).collect(),
        };
        close_loop(&mut p);
        let (ge, gd) = closure_gap(&p);
        assert!(ge.abs() < 1e-9 && gd.abs() < 1e-9, "{ge} {gd}");
    }
}
