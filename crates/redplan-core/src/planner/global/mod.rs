//! The resolution-complete planner (docs/design.md, "The global planner"): a bottleneck dynamic programme over
//! geometric redundancy profiles, then a continuous local refinement of its winners.
//!
//! A profile eta(s) has constant eta'' on each path stage (the geometric form of the seed's
//! constant Ra per step), so the motion is continuous and its torques are checked inside every
//! stage, not only at knots. At one hand speed v (v = 1 without gravity and velocity limits, where
//! torques scale with v^2) the cost of a profile is its worst torque (or joint speed) ratio; its
//! fastest speed follows exactly from the bounds each limit puts on v^2.
//!
//! The pieces: [`dp`] (the dynamic programme), [`slp`] (the LP refinement) and, here, the speed
//! rounds that tie them together.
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
//!    reached until it stops moving; the first round, at a constant orientation's speed far
//!    below the answer, only screens. A wider rate range goes with the next speed round. Winners
//!    of a later pass (or of a round repeated at the same speed) go to a finer level only while
//!    they lead the incumbent there: otherwise they climb the same basin.
//!
//! Periodic motions close the loop: eta(L) = eta(0) + 2 pi n and eta'(L) = eta'(0), imposed by a
//! least-norm correction of the winner and then as equality constraints of every LP.

mod dp;
mod slp;

use std::f64::consts::PI;
use std::time::Instant;

use rayon::prelude::*;

use self::dp::{Edges, Grid, Pass, Ranges, dynamic_programme};
use self::slp::refine;
use crate::error::{Error, Result, seconds};
use crate::motion::Motion;
use crate::planar::kinematics::Elbow;
use crate::planner::profile::{
    Checks, Profile, STAGE_TURN, TorqueModel, close_loop, path_knots, subdivide, subdivide_knots, tracing,
};
use crate::planner::{Found, Progress};
use crate::scenario::{GlobalSettings, Scenario};
use crate::task::ArmTask;
use crate::task::path::ArcLengthPath;

const OUTPUT_POINTS: usize = GlobalSettings::OUTPUT_POINTS;
/// Further candidates of a branch start at least this far (rad) in orientation from the others...
const DISTINCT_START: f64 = 0.5;
/// ... or turn eta over the path by at least this much (rad) more or less than each of them.
const DISTINCT_TURN: f64 = PI;
const SPEED_ROUNDS: usize = GlobalSettings::SPEED_ROUNDS;
/// Most stages the refinement works on (its LP has three variables per stage).
const REFINED_STAGES: usize = 1024;
const WIDENINGS: usize = GlobalSettings::WIDENINGS;

/// Prints one phase's work: its name, the time since `since`, the model evaluations since
/// `evaluations` and what else it says.
fn trace(phase: &str, since: Instant, evaluations: u64, what: std::fmt::Arguments) {
    if tracing() {
        eprintln!(
            "trace {phase}: {:.3} s, {} evaluations, {what}",
            since.elapsed().as_secs_f64(),
            crate::planner::profile::evaluations() - evaluations
        );
    }
}

/// What every part of one global search shares: the torque model, the settings, whether the
/// motion must loop, where progress goes, and when the time budget runs out.
pub(crate) struct Search<'a, const N: usize, T: ArmTask<N>> {
    /// Torques of geometric states along the path.
    pub model: TorqueModel<'a, N, T>,
    /// The planner's settings.
    pub settings: &'a GlobalSettings,
    /// The end state must equal the start state.
    pub periodic: bool,
    /// Progress reporting.
    pub progress: &'a dyn Progress,
    /// Past this instant (`planner.global.time_budget_s` after the start) the search stops
    /// refining and answers with the best profile so far.
    pub deadline: Instant,
}

impl<'a, const N: usize, T: ArmTask<N>> Search<'a, N, T> {
    /// The search context of a scenario's global settings, its time budget starting now.
    pub fn new(
        task: &'a T,
        scenario: &'a Scenario,
        path: &'a dyn ArcLengthPath,
        progress: &'a dyn Progress,
    ) -> Result<Self> {
        let settings = &scenario.planner.global;
        let budget = seconds("planner.global.time_budget_s", settings.time_budget_s)?;
        Ok(Search {
            model: TorqueModel::new(task, path),
            settings,
            periodic: scenario.planner.periodic,
            progress,
            deadline: Instant::now() + budget,
        })
    }

    /// The time budget has run out.
    pub fn out_of_time(&self) -> bool {
        Instant::now() >= self.deadline
    }
}

/// What the global search found: its best profile and what it took.
#[derive(Debug, Clone)]
pub struct GlobalOutcome {
    /// The refined profile.
    pub profile: Profile,
    /// Its fastest speed over the refinement's check points (m/s).
    pub speed: f64,
    /// The speed of the dynamic programme's winner alone, on the finest check points (m/s).
    pub dp_speed: f64,
    /// Stage expansions of the dynamic programme plus linear programmes solved.
    pub work: u64,
    /// The resolution the search and its refinement reached and why it stopped, in words.
    pub resolution: String,
}

/// Why the refinement of a winner stopped going to finer stages.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Stop {
    /// The last level raised the speed by this fraction, less than `refine_tolerance`.
    Converged(f64),
    /// The finest level the settings allow (`refine_subdivisions`, REFINED_STAGES) is done.
    Finest,
    /// `time_budget_s` ran out.
    TimeBudget,
    /// It was no faster than an earlier winner refined to the same level.
    Behind,
}

/// The global planner: the dynamic programme and its refinement, as a candidate for the
/// certificate.
pub fn search<const N: usize, T: ArmTask<N>>(
    task: &T,
    scenario: &Scenario,
    path: &dyn ArcLengthPath,
    progress: &dyn Progress,
) -> Result<Found> {
    let outcome = optimise(task, scenario, path, progress)?;
    Ok(Found {
        candidates: vec![outcome.profile.to_motion(outcome.speed, OUTPUT_POINTS)],
        rollouts: outcome.work,
        resolution: outcome.resolution,
    })
}

/// Another planner's motion converted into a profile and refined like the search's own winners
/// (the top of that planner's basin), as a candidate motion; `None` when nothing faster than
/// standing still comes out.
pub fn refine_motion<const N: usize, T: ArmTask<N>>(
    task: &T,
    scenario: &Scenario,
    path: &dyn ArcLengthPath,
    motion: &Motion,
    progress: &dyn Progress,
) -> Option<Motion> {
    let settings = &scenario.planner.global;
    // The settings are validated before any planner runs: a budget refused here is one no
    // planner was given.
    let search = Search::new(task, scenario, path, progress).ok()?;
    let (_, levels) = refinement_levels(path, settings);
    // Level by level like the search's own winners: the first level's few stages move far
    // cheaply, the finer ones polish.
    let profile = Profile::from_motion(motion, levels.first()?.knots.clone())?;
    let v = if search.model.homogeneous {
        1.0
    } else {
        motion.speed
    };
    let (t0, e0) = (Instant::now(), crate::planner::profile::evaluations());
    let polished = polish(&search, &levels, vec![profile], v, &[])?;
    trace(
        "refine other motion",
        t0,
        e0,
        format_args!(
            "{} LPs, {:.6} m/s -> {:.6} m/s",
            polished.lps, motion.speed, polished.speed
        ),
    );
    (polished.speed > 0.0).then(|| polished.profile.to_motion(polished.speed, OUTPUT_POINTS))
}

/// The coarse stage knots that follow the path, and the refinement levels on them: stages split
/// in two at each level, up to `refine_subdivisions` per stage and REFINED_STAGES in all (the LP
/// grows with them); the last level is the finest.
fn refinement_levels(path: &dyn ArcLengthPath, settings: &GlobalSettings) -> (Vec<f64>, Vec<Checks>) {
    let coarse_knots = path_knots(path, settings.stages);
    let stages = coarse_knots.len() - 1;
    let finest = settings.refine_subdivisions.min((REFINED_STAGES / stages).max(1));
    let mut factors = Vec::new();
    let mut factor = 1;
    while factor * 2 < finest {
        factor *= 2;
        factors.push(factor);
    }
    factors.push(finest);
    let levels = factors
        .iter()
        .map(|&f| Checks::new(path, subdivide_knots(&coarse_knots, f), settings.checks_per_stage))
        .collect();
    (coarse_knots, levels)
}

/// The best profile of the search so far.
#[derive(Debug, Clone)]
struct Best {
    speed: f64,
    dp_speed: f64,
    profile: Profile,
    /// Stages of the level it was refined on, and why its refinement stopped there.
    stages: usize,
    stop: Stop,
    /// The hand speed its round ran at and its speeds after each refinement level.
    v: f64,
    level_speeds: Vec<f64>,
}

impl Best {
    /// Takes a round's incumbent as the best when it is faster (the best unrefined speed of the
    /// rounds so far going with it).
    fn keep_better(best: &mut Option<Best>, incumbent: Option<Polished>, dp_speed: f64, v: f64) {
        if let Some(polished) = incumbent
            && best.as_ref().is_none_or(|b| polished.speed > b.speed)
        {
            let dp = best.as_ref().map_or(dp_speed, |b| b.dp_speed.max(dp_speed));
            *best = Some(Best {
                speed: polished.speed,
                dp_speed: dp,
                profile: polished.profile,
                stages: polished.stages,
                stop: polished.stop,
                v,
                level_speeds: polished.level_speeds,
            });
        }
    }
}

/// Runs the search and the refinement: the dynamic programme per speed round (and again with
/// wider rate ranges when its winner runs into their edge), its winners refined level by level
/// until the speed converges, the finest level or the time budget.
pub fn optimise<const N: usize, T: ArmTask<N>>(
    task: &T,
    scenario: &Scenario,
    path: &dyn ArcLengthPath,
    progress: &dyn Progress,
) -> Result<GlobalOutcome> {
    let settings = &scenario.planner.global;
    let search = Search::new(task, scenario, path, progress)?;
    let (t_all, e_all) = (Instant::now(), crate::planner::profile::evaluations());
    // Stages that follow the path (its turns and lengths), at least `stages` of them, and the
    // refinement levels on them; each level starts from the previous one's optimum.
    let (coarse_knots, levels) = refinement_levels(path, settings);
    let rounds = Rounds {
        search: &search,
        coarse: Checks::new(path, coarse_knots, settings.checks_per_stage),
        levels,
        branches: task.branches(),
    };
    let mut work = 0;
    let mut ranges = Ranges::new(settings);
    // The hand speed at which ratios are compared: any speed when torques scale with v^2.
    let (t0, e0) = (Instant::now(), crate::planner::profile::evaluations());
    let mut v = if search.model.homogeneous {
        1.0
    } else {
        rounds.constant_speed(ranges)
    };
    trace("constant speed", t0, e0, format_args!("v = {v:.6} m/s"));
    let mut best: Option<Best> = None;
    let mut widened: Vec<&str> = Vec::new();
    let (mut round, mut widenings) = (0, 0);
    while round < SPEED_ROUNDS {
        let (t0, e0) = (Instant::now(), crate::planner::profile::evaluations());
        // The first speed of a search without v^2 scaling is a constant orientation's, far below
        // what the search reaches: the screening pass alone finds where the next round runs.
        let passes: &[Pass] = if search.model.homogeneous || round > 0 {
            &[Pass::Screen, Pass::Full]
        } else {
            &[Pass::Screen]
        };
        // A round again at the speed of the best so far (wider ranges) races against it.
        let rival = best
            .as_ref()
            .filter(|b| b.v == v)
            .map_or(&[][..], |b| &b.level_speeds[..]);
        let outcome = rounds.round(ranges, v, passes, rival);
        trace(
            "round",
            t0,
            e0,
            format_args!(
                "round {round}, widenings {widenings}, v = {v:.6} m/s, work {}, reached {:.6} m/s",
                outcome.work,
                outcome.incumbent.as_ref().map_or(0.0, |p| p.speed)
            ),
        );
        work += outcome.work;
        Best::keep_better(&mut best, outcome.incumbent, outcome.dp_speed, v);
        if search.out_of_time() {
            break;
        }
        // A winner against the edge of the rates the grid allows may be held back by it: search
        // again with that range twice as wide, the same number of cells.
        let edges = outcome.edges;
        let widen = (edges.deta || edges.ddeta) && widenings < WIDENINGS;
        if widen {
            widenings += 1;
            if edges.deta {
                ranges = ranges.wider_deta();
                widened.push("eta'");
            }
            if edges.ddeta {
                ranges = ranges.wider_ddeta();
                widened.push("eta''");
            }
        }
        // Torques that scale with v^2 need one round; otherwise search again near the new speed.
        let reached = best.as_ref().map_or(0.0, |b| b.speed);
        let settled =
            search.model.homogeneous || reached <= 0.0 || round > 0 && (reached - v).abs() < 0.02 * reached;
        if settled {
            if widen {
                // Again at the same speed, with the wider ranges.
                continue;
            }
            break;
        }
        // The wider ranges go with the new speed: a search at the speed just left behind would
        // mostly find again what that round found.
        v = reached;
        round += 1;
    }
    let Some(best) = best.filter(|b| b.speed > 0.0) else {
        return Err(rounds.no_motion());
    };
    let resolution = rounds.resolution(&best, &widened, ranges);
    trace(
        "own search",
        t_all,
        e_all,
        format_args!("work {work}, {:.6} m/s, {resolution}", best.speed),
    );
    Ok(GlobalOutcome {
        profile: best.profile,
        speed: best.speed,
        dp_speed: best.dp_speed,
        work,
        resolution,
    })
}

/// What every speed round of one search works on: the search context, the coarse stages the
/// dynamic programme runs on, the refinement levels (the last the finest) and the elbow branches.
struct Rounds<'r, 'a, const N: usize, T: ArmTask<N>> {
    search: &'r Search<'a, N, T>,
    coarse: Checks,
    levels: Vec<Checks>,
    branches: &'r [Elbow],
}

/// What one speed round found: its best polished winner, the fastest unrefined winner, the
/// rate-range edges its cheapest winners ran into, and the stage expansions and LPs it took.
struct RoundOutcome {
    incumbent: Option<Polished>,
    dp_speed: f64,
    edges: Edges,
    work: u64,
}

impl<const N: usize, T: ArmTask<N>> Rounds<'_, '_, N, T> {
    /// The fastest speed of a constant orientation at the full grid's cell centres, on any
    /// branch (at least 1 mm/s): where a search without v^2 scaling starts.
    fn constant_speed(&self, ranges: Ranges) -> f64 {
        let grid = Grid::new(self.search.settings, ranges, Pass::Full);
        let mut fastest: f64 = 1e-3;
        for &elbow in self.branches {
            for i in 0..grid.eta_cells {
                let eta = -PI + (i as f64 + 0.5) * grid.eta_cell;
                let constant = Profile::constant(elbow, self.coarse.knots.clone(), eta);
                fastest = fastest.max(self.coarse.speed(&self.search.model, &constant));
            }
        }
        fastest
    }

    /// One round at hand speed `v` of `passes`: a screening pass on a grid half as fine finds
    /// basins and, refined, an incumbent; the full grid then searches for anything better, pruned
    /// by the incumbent's worst ratio. The winners go to finer refinement levels only while they
    /// lead the incumbent, or else `rival` (an earlier round's best at this speed), on each.
    fn round(&self, ranges: Ranges, v: f64, passes: &[Pass], rival: &[f64]) -> RoundOutcome {
        let (search, levels) = (self.search, &self.levels);
        let mut outcome = RoundOutcome {
            incumbent: None,
            dp_speed: 0.0,
            edges: Edges::default(),
            work: 0,
        };
        for &pass in passes {
            let grid = Grid::new(search.settings, ranges, pass);
            // Paths no better than the incumbent at this speed are not worth finishing.
            let cutoff = outcome.incumbent.as_ref().map_or(f64::INFINITY, |p| {
                levels[p.level].ratio(&search.model, &p.profile, v)
            });
            let (t0, e0) = (Instant::now(), crate::planner::profile::evaluations());
            let (winners, expansions) = self.winners(&grid, v, cutoff);
            trace(
                "dp",
                t0,
                e0,
                format_args!(
                    "{pass:?} pass, cutoff {cutoff:.6}, {expansions} expansions, {} winners",
                    winners.len()
                ),
            );
            outcome.work += expansions;
            // The cheapest winner tells whether the grid's rate ranges held it in.
            if let Some((_, cheapest)) = winners.iter().fold(None::<&(f64, Profile)>, |m, w| match m {
                Some(b) if b.0 <= w.0 => m,
                _ => Some(w),
            }) {
                let e = grid.edges(cheapest);
                outcome.edges.deta |= e.deta;
                outcome.edges.ddeta |= e.ddeta;
            }
            let winners: Vec<Profile> = winners.into_iter().map(|(_, p)| p).collect();
            // The winners race through the first refinement level; the fastest goes on.
            let (t0, e0) = (Instant::now(), crate::planner::profile::evaluations());
            let rival = outcome.incumbent.as_ref().map_or(rival, |p| &p.level_speeds[..]);
            let polished = polish(search, levels, winners, v, rival);
            if let Some(p) = &polished {
                trace(
                    "polish",
                    t0,
                    e0,
                    format_args!(
                        "{pass:?} pass, {} LPs, unrefined {:.6} m/s, refined {:.6} m/s on {} stages",
                        p.lps, p.unrefined_speed, p.speed, p.stages
                    ),
                );
            }
            if let Some(polished) = polished {
                outcome.work += polished.lps;
                outcome.dp_speed = outcome.dp_speed.max(polished.unrefined_speed);
                if outcome
                    .incumbent
                    .as_ref()
                    .is_none_or(|p| polished.speed > p.speed)
                {
                    outcome.incumbent = Some(polished);
                }
            }
            if search.out_of_time() {
                break;
            }
        }
        outcome
    }

    /// The dynamic programme's winners on every branch, branch by branch, with their worst
    /// ratios, and the stage expansions it took.
    fn winners(&self, grid: &Grid, v: f64, cutoff: f64) -> (Vec<(f64, Profile)>, u64) {
        let (search, stages) = (self.search, self.coarse.stages());
        search
            .progress
            .phase("global: dynamic programme", (stages * self.branches.len()) as u64);
        let mut winners: Vec<(f64, Profile)> = Vec::new();
        let mut work = 0;
        for &elbow in self.branches {
            let count = search.settings.candidates.max(1);
            let (found, expansions) = dynamic_programme(search, grid, &self.coarse, elbow, v, cutoff, count);
            work += expansions;
            winners.extend(found);
        }
        (winners, work)
    }

    /// The search found no profile that moves at all.
    fn no_motion(&self) -> Error {
        Error::NoMotionFound {
            reason: format!(
                "the global search over {} stages finds no redundancy profile that keeps every joint torque within its limits at any speed on the {} elbow branch(es)",
                self.coarse.stages(),
                self.branches.len()
            ),
        }
    }

    /// The resolution reached, in words: the coarse stages, the level the best profile was
    /// refined on and why its refinement stopped, and the rate ranges if they were widened.
    fn resolution(&self, best: &Best, widened: &[&str], ranges: Ranges) -> String {
        let settings = self.search.settings;
        let stages = self.coarse.stages();
        let fine = &self.levels[self.levels.len() - 1];
        let finest = fine.stages() / stages;
        let stop = match best.stop {
            Stop::Converged(gain) => format!(
                "converged: {:+.3} % < {} %",
                100.0 * gain,
                100.0 * settings.refine_tolerance
            ),
            Stop::Finest if finest < settings.refine_subdivisions => {
                format!("finest level ({REFINED_STAGES} stages at most)")
            }
            Stop::Finest => format!("finest level ({finest} subdivisions per stage)"),
            Stop::TimeBudget => format!("time budget {} s", settings.time_budget_s),
            Stop::Behind => "no faster than an earlier winner on the same level".to_string(),
        };
        let longest = self
            .coarse
            .knots
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(0.0, f64::max);
        let mut resolution = format!(
            "{stages} stages (at most {:.1} mm, {:.0} deg of tangent turn each), refined to {} of {}: {stop}",
            1e3 * longest,
            STAGE_TURN.to_degrees(),
            best.stages,
            fine.stages(),
        );
        if !widened.is_empty() {
            resolution.push_str(&format!(
                "; ranges widened ({}) to eta' in [{}, {}] rad/m, |eta''| <= {} rad/m^2",
                widened.join(", "),
                ranges.deta[0],
                ranges.deta[1],
                ranges.ddeta_max
            ));
        }
        resolution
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
    /// The speed of the fastest refined profile after each level it went through.
    level_speeds: Vec<f64>,
    /// The level whose knots the profile is on (the last one for an unrefined winner).
    level: usize,
    /// Its stages.
    stages: usize,
    stop: Stop,
}

/// Refines the winners on the first level, then the fastest of them level by level while a level
/// gains more than `refine_tolerance` (and the time budget lasts) and it is faster than `rival`
/// (an earlier winner's speeds after each level; empty: none) was on the same level; never
/// slower than the fastest winner itself on the finest checks. `None` without winners.
fn polish<const N: usize, T: ArmTask<N>>(
    search: &Search<N, T>,
    levels: &[Checks],
    winners: Vec<Profile>,
    v: f64,
    rival: &[f64],
) -> Option<Polished> {
    let (model, periodic, settings, progress) =
        (&search.model, search.periodic, search.settings, search.progress);
    let last = levels.len() - 1;
    let fine = &levels[last];
    progress.phase(
        "global: refinement",
        (settings.refine_iterations * (levels.len() + winners.len() - 1)) as u64,
    );
    let mut lps = 0;
    let polish_start = Instant::now();
    let mut unrefined_best: Option<(f64, Profile)> = None;
    let mut leader: Option<(f64, Profile, usize)> = None;
    let mut level_speeds = Vec::with_capacity(levels.len());
    let mut stop = Stop::Finest;
    for (i, level) in levels.iter().enumerate() {
        if i > 0 && search.out_of_time() {
            stop = Stop::TimeBudget;
            break;
        }
        let before = leader.as_ref().map(|(s, _, _)| *s);
        let entrants = match leader.as_ref() {
            Some((_, profile, _)) if i > 0 => vec![profile.clone()],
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
                let refined = refine_speed(search, level, profile, start_speed, v);
                (unrefined, refined)
            })
            .collect();
        let mut level_leader: Option<(f64, Profile)> = None;
        for (unrefined, (refined, speed, solved)) in results {
            if let Some((s, p)) = unrefined
                && unrefined_best.as_ref().is_none_or(|(b, _)| s > *b)
            {
                unrefined_best = Some((s, p));
            }
            lps += solved;
            if level_leader.as_ref().is_none_or(|(s, _)| speed > *s) {
                level_leader = Some((speed, refined));
            }
        }
        let Some((speed, profile)) = level_leader else {
            break;
        };
        if tracing() {
            eprintln!(
                "trace   level {i} ({} stages): {lps} LPs so far, {speed:.6} m/s, {:.3} s so far",
                level.stages(),
                polish_start.elapsed().as_secs_f64()
            );
        }
        // A finer level checks more points, so it may come out slower: keep the faster.
        if leader.as_ref().is_none_or(|(s, _, _)| speed >= *s) {
            leader = Some((speed, profile, i));
        }
        let leading = leader.as_ref().map_or(0.0, |(s, _, _)| *s);
        level_speeds.push(leading);
        // Behind the rival at the same level: the finer levels would polish a slower basin.
        if i < last
            && rival
                .get(i)
                .is_some_and(|&r| leading <= r * (1.0 + settings.refine_tolerance))
        {
            stop = Stop::Behind;
            break;
        }
        if let Some(before) = before {
            let gain = speed / before.max(1e-300) - 1.0;
            if gain < settings.refine_tolerance && i < last {
                stop = Stop::Converged(gain);
                break;
            }
        }
    }
    let (mut speed, mut profile, mut level) = leader?;
    let (unrefined_speed, unrefined) = unrefined_best?;
    // Levels check ever more points: keep the unrefined profile should it come out ahead.
    if speed < unrefined_speed {
        profile = unrefined;
        speed = unrefined_speed;
        level = last;
    }
    Some(Polished {
        stages: levels[level].stages(),
        profile,
        speed,
        unrefined_speed,
        lps,
        level_speeds,
        level,
        stop,
    })
}

/// Refines a profile of fastest speed `speed`; without v^2 scaling, moves the speed at which it
/// is refined to the new profile's fastest speed until that stops gaining. Never returns a slower
/// profile.
fn refine_speed<const N: usize, T: ArmTask<N>>(
    search: &Search<N, T>,
    fine: &Checks,
    mut profile: Profile,
    mut speed: f64,
    v: f64,
) -> (Profile, f64, u64) {
    let model = &search.model;
    let mut lps = 0;
    for _ in 0..SPEED_ROUNDS {
        let at = if model.homogeneous { 1.0 } else { speed.max(v) };
        let (refined, solved) = refine(search, fine, profile.clone(), at);
        lps += solved;
        let refined_speed = fine.speed(model, &refined);
        if tracing() {
            eprintln!(
                "trace     refine at {at:.6} m/s on {} stages: {solved} LPs, {speed:.6} -> {refined_speed:.6} m/s",
                fine.stages()
            );
        }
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

#[cfg(test)]
#[allow(clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use crate::planar::arm::Link;
    use std::f64::consts::TAU;

    use crate::planar::kinematics::Elbow;
    use crate::planner::profile::{closure_gap, stage_knots};
    use crate::planner::{NoProgress, PlannerKind, evaluate_speed, plan};
    use crate::task::PreparedTask;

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
        // The greedy ends 1.9 % below the own search: not competitive, so not refined.
        let names: Vec<&str> = p.stats.contenders.iter().map(|c| c.planner.as_str()).collect();
        assert_eq!(names, ["global", "paper", "pinv", "fixed"]);
        assert_eq!(p.stats.own_speed, Some(p.speed));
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
            s.path = crate::scenario::PathSpec::Circle {
                center: [0.2, 0.1],
                radius: 0.005,
                start_angle: 0.0,
                direction: crate::planar::path::Direction::Ccw,
                turns: 1.0,
            };
            s
        }] {
            let (task, path) = crate::task::prepare(&s).expect("task");
            let PreparedTask::Planar3(task) = task else {
                panic!("the paper's arm is a 3-link task")
            };
            let refined = optimise(&task, &s, &path, &NoProgress).expect("refined");
            let mut dp_only = s.clone();
            dp_only.planner.global.refine_iterations = 0;
            let unrefined = optimise(&task, &dp_only, &path, &NoProgress).expect("dp only");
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
        s.arm.planar_mut().expect("a planar arm").gravity = 9.81;
        s.arm.planar_mut().expect("a planar arm").links[0] = Link::new(0.2, 0.2, 0.1, 66.6e-5, 1e-3);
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
        s.arm.planar_mut().expect("a planar arm").links[2].velocity_max = Some(0.8 * fastest_q3);
        let limited = plan(&s, PlannerKind::Global, &NoProgress).expect("limited plan");
        assert!(limited.certificate.ok, "{:?}", limited.certificate.failures);
        assert!(limited.certificate.max_velocity_ratio[2].is_some_and(|r| r <= 1.0 + 1e-3));
        assert_eq!(
            limited.certificate.max_velocity_ratio[0], None,
            "joint 1 has no speed limit"
        );
        assert!(limited.speed > 0.0);
    }

    /// The refinement goes finer only while a level gains more than the tolerance, and says why it
    /// stopped; a spent time budget stops it at once, still with a motion.
    #[test]
    fn the_refinement_stops_by_its_tolerance_or_its_time_budget() {
        let s = light(Scenario::paper());
        let (task, path) = crate::task::prepare(&s).expect("task");
        let PreparedTask::Planar3(task) = task else {
            panic!("the paper's arm is a 3-link task")
        };
        let mut fine = s.clone();
        fine.planner.global.refine_subdivisions = 8;
        fine.planner.global.refine_tolerance = 1e-12;
        let full = optimise(&task, &fine, &path, &NoProgress).expect("to the finest level");
        assert!(
            full.resolution.contains("refined to 192 of 192: finest level"),
            "{}",
            full.resolution
        );
        let mut loose = fine.clone();
        // Any gain below 100 % ends the refinement after its second level.
        loose.planner.global.refine_tolerance = 1.0;
        let early = optimise(&task, &loose, &path, &NoProgress).expect("converged early");
        assert!(
            early.resolution.contains("of 192: converged: "),
            "{}",
            early.resolution
        );
        assert!(early.speed <= full.speed && early.speed > 0.9 * full.speed);
        let mut hurried = fine;
        hurried.planner.global.time_budget_s = 1e-3;
        let cut = optimise(&task, &hurried, &path, &NoProgress).expect("cut short");
        assert!(
            cut.resolution.contains("time budget 0.001 s"),
            "{}",
            cut.resolution
        );
        assert!(cut.speed > 0.0);
    }

    #[test]
    fn refinement_settings_out_of_range_are_refused_by_name() {
        for (field, bad) in [
            ("planner.global.refine_tolerance", 0.0),
            ("planner.global.refine_tolerance", f64::NAN),
            ("planner.global.time_budget_s", -1.0),
            ("planner.global.time_budget_s", 1e9),
        ] {
            let mut s = Scenario::paper();
            if field.ends_with("refine_tolerance") {
                s.planner.global.refine_tolerance = bad;
            } else {
                s.planner.global.time_budget_s = bad;
            }
            let err = s.validate().expect_err("refused");
            assert!(err.is_bad_input());
            assert!(err.to_string().starts_with(field), "{err}");
        }
    }

    /// Another planner's motion refined as a profile is at least as fast as that motion was on
    /// the same check points: here the constant orientation of the fixed planner.
    #[test]
    fn a_converted_motion_is_refined_upwards() {
        let s = light(Scenario::paper());
        let (task, path) = crate::task::prepare(&s).expect("task");
        let PreparedTask::Planar3(task) = task else {
            panic!("the paper's arm is a 3-link task")
        };
        let model = TorqueModel::new(&task, &path);
        let (_, levels) = refinement_levels(&path, &s.planner.global);
        let fine = &levels[levels.len() - 1];
        // The best constant orientation on a grid, as the fixed planner finds it.
        let (before, constant) = (0..64)
            .map(|i| {
                let eta = -PI + TAU * i as f64 / 64.0;
                let p = Profile::constant(Elbow::Positive, fine.knots.clone(), eta);
                (fine.speed(&model, &p), p)
            })
            .fold(None::<(f64, Profile)>, |best, (v, p)| match best {
                Some((b, _)) if b >= v => best,
                _ => Some((v, p)),
            })
            .expect("orientations");
        assert!(before > 0.0);
        let motion = constant.to_motion(before, OUTPUT_POINTS);
        let refined = refine_motion(&task, &s, &path, &motion, &NoProgress).expect("refined");
        assert!(
            refined.speed > 1.05 * before,
            "refined {} from {before}",
            refined.speed
        );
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
