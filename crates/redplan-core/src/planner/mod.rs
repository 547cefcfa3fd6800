//! The planners and what they share: the planner kinds, progress reporting, and the last step of
//! every plan (write the samples, certify them, report only a certified speed).

pub mod baseline;
mod contenders;
pub mod global;
pub mod paper;
pub mod profile;
pub mod run;
pub mod smooth;

use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::motion::certificate::{certify, certify_seam};
use crate::motion::{Contender, Motion, Plan, PlanStats};
use crate::scenario::Scenario;
use crate::task::path::{ArcLengthPath, ScenarioPath};
use crate::task::{ArmTask, PreparedTask};
use crate::with_task;

pub use crate::progress::{NoProgress, Progress};
pub use crate::scenario::PlannerKind;

/// What a search hands to the certification: its best motion and how much work it took.
#[derive(Debug, Clone)]
pub struct Found {
    /// Candidate motions, fastest first; the first that certifies is reported.
    pub candidates: Vec<Motion>,
    /// Rollouts run.
    pub rollouts: u64,
    /// The resolution the search ended at, in words (empty where it has no choice of one).
    pub resolution: String,
}

/// Plans the scenario with the chosen planner and certifies the result.
pub fn plan(scenario: &Scenario, kind: PlannerKind, progress: &dyn Progress) -> Result<Plan> {
    let start = Instant::now();
    let (task, path) = prepare(scenario, kind)?;
    // A seed the task found goes into the plan's scenario, so that re-planning it is the same.
    let filled = found_seed(scenario, &task);
    let scenario = filled.as_ref().unwrap_or(scenario);
    let competing = kind == PlannerKind::Global
        && task.redundancy() == 1
        && scenario.planner.global.include_other_planners;
    // The task on the path travelled the other way, for the reversed contenders; none when the
    // reversed path cannot be planned or is the path's mirror image.
    let limits = with_task!(&task, t => t.limits().to_vec());
    let reversed = path
        .planar()
        .filter(|&p| {
            competing
                && !scenario.planner.global.forward_only
                && !contenders::reversal_is_a_mirror(scenario, p, &limits)
        })
        .and_then(|p| crate::task::prepare_reversed(scenario, p).ok().flatten());
    with_task!(&task, t => {
        let own = || {
            run(t, scenario, &path, kind, progress)
                .and_then(|found| certified_plan(t, scenario, &path, kind, found, start))
        };
        if competing {
            let back = reversed
                .as_ref()
                .and_then(|(r, p)| r.as_task().map(|r| contenders::Reversed { task: r, path: p }));
            // The global search's refinement is serial: the other planners (parallel rollouts)
            // and the own search along the reversed path run beside it on the cores it leaves
            // idle. Each result depends only on the scenario, so the winner is the same whatever
            // the scheduling.
            let own_reversed = || {
                back.as_ref()
                    .map(|b| b.planned(t, PlannerKind::Global, scenario, &path, start, progress))
            };
            let (own, (own_reversed, mut others)) = rayon::join(own, || {
                rayon::join(own_reversed, || {
                    let mut others = other_planners(t, scenario, &path, start, progress);
                    if let Some(back) = back.as_ref().filter(|_| paper_competes(scenario)) {
                        others.push(back.planned(t, PlannerKind::Paper, scenario, &path, start, progress));
                    }
                    others
                })
            });
            // The reversed contenders come after the forward ones: a tie keeps a forward motion.
            others.extend(own_reversed);
            best_of_all(t, back.as_ref(), scenario, &path, own, others, start, progress)
        } else {
            own()
        }
    })
}

/// The scenario with the seed its spatial task found, when it gave none.
pub fn found_seed(scenario: &Scenario, task: &PreparedTask) -> Option<Scenario> {
    let seed = task.seed()?;
    let urdf = scenario.arm.urdf()?;
    if !urdf.seed.is_empty() {
        return None;
    }
    let mut filled = scenario.clone();
    filled.arm.urdf_mut()?.seed = seed.to_vec();
    Some(filled)
}

/// A competing planner's certified plan and the motion it came from (along the path it was
/// planned on: the reversed path for a reversed contender).
type Certified = Result<(Plan, Option<Motion>)>;

/// One competing planner's result in the global planner's competition.
struct Entry {
    /// Its name in the plan's stats (`paper`, `paper, reversed`, `paper (exact)`, ...).
    name: String,
    /// True when it was planned along the reversed path (its motion is along that path).
    reversed: bool,
    certified: Certified,
}

/// True when the greedy competes in the global planner's competition: it cannot promise a loop,
/// and without a torque-rate limit its Ra jumps where a smooth profile is asked for.
fn paper_competes(scenario: &Scenario) -> bool {
    !scenario.planner.periodic && (!scenario.planner.global.smooth || scenario.arm.has_torque_rate_limits())
}

/// The planners whose certified motions compete with the global search's own, and their
/// results in a fixed order.
const OTHER_PLANNERS: [PlannerKind; 3] = [PlannerKind::Paper, PlannerKind::Pinv, PlannerKind::Fixed];

fn other_planners<const N: usize, T: ArmTask<N>>(
    task: &T,
    scenario: &Scenario,
    path: &dyn ArcLengthPath,
    start: Instant,
    progress: &dyn Progress,
) -> Vec<Entry> {
    OTHER_PLANNERS
        .into_iter()
        // The greedy and the pseudo-inverse controller cannot promise a loop.
        .filter(|&other| !scenario.planner.periodic || other == PlannerKind::Fixed)
        .filter(|&other| other != PlannerKind::Paper || paper_competes(scenario))
        .map(|other| {
            let certified = run(task, scenario, path, other, progress)
                .and_then(|found| certified_with_motion(task, scenario, path, other, found, None, start));
            Entry {
                name: other.name().to_string(),
                reversed: false,
                certified,
            }
        })
        .collect()
}

/// Certifies a search's candidates along the scenario's path, keeping its first (fastest)
/// motion along the path it was planned on. `reversed_length`: the candidates are along the
/// reversed path of that length and are reversed in time first.
fn certified_with_motion<const N: usize, T: ArmTask<N>>(
    task: &T,
    scenario: &Scenario,
    path: &dyn ArcLengthPath,
    kind: PlannerKind,
    mut found: Found,
    reversed_length: Option<f64>,
    start: Instant,
) -> Certified {
    let motion = found.candidates.first().cloned();
    if let Some(length) = reversed_length {
        found.candidates = found.candidates.iter().map(|m| m.reversed(length)).collect();
    }
    certified_plan(task, scenario, path, kind, found, start).map(|p| (p, motion))
}

/// The global planner's answer: the fastest certified motion among its own and the other
/// planners', so that it is never below any of them; its own speed and every contender's stay in
/// the plan's stats. Where the best speed so far leaves the paper's exact procedure room, it
/// competes too; and the fastest other motion, converted into a profile, is refined by the global
/// planner and competes (docs/design.md, "The global planner").
#[allow(clippy::too_many_arguments)]
fn best_of_all<const N: usize, T: ArmTask<N>>(
    task: &T,
    back: Option<&contenders::Reversed<T>>,
    scenario: &Scenario,
    path: &dyn ArcLengthPath,
    own: Result<Plan>,
    others: Vec<Entry>,
    start: Instant,
    progress: &dyn Progress,
) -> Result<Plan> {
    let (best, own_failure) = match own {
        Ok(p) => (Some(p), None),
        Err(e) if e.is_bad_input() => return Err(e),
        Err(e) => (None, Some(e)),
    };
    let own_speed = best.as_ref().map(|p| p.speed);
    // The resolution the own search reached stays in the stats whoever wins.
    let own_resolution = best
        .as_ref()
        .map(|p| p.stats.resolution.clone())
        .unwrap_or_default();
    let mut tally = Tally {
        rollouts: best.as_ref().map_or(0, |p| p.stats.rollouts),
        contenders: own_speed
            .map(|speed| Contender {
                planner: PlannerKind::Global.name().to_string(),
                speed,
            })
            .into_iter()
            .collect(),
        best,
        best_name: String::new(),
    };
    let mut rivals = Vec::new();
    for entry in others {
        rivals.extend(tally.take(entry)?);
    }
    // The fastest forward motion of the cheap planners is refined where it is competitive.
    let fastest_forward = rivals
        .iter()
        .filter(|r| !r.reversed)
        .fold(None::<&Rival>, |best, r| match best {
            Some(b) if b.speed >= r.speed => Some(b),
            _ => Some(r),
        })
        .cloned();
    let (exact, unclaimed) = contenders::exact(task, back, scenario, path, tally.speed(), progress, start);
    tally.rollouts += unclaimed;
    if let Some(entry) = exact {
        rivals.extend(tally.take(entry)?);
    }
    // Refining a motion well below the own search's climbs a worse basin and costs as much CPU
    // as the search itself: only competitive ones are refined, the fastest forward one (against
    // the own search along the path) and the fastest of all when it is faster still (against the
    // own searches along both directions, so that a seam and its reversal refine alike).
    let within = |own: Option<f64>, r: &Rival| own.is_none_or(|own| r.speed >= own * (1.0 - REFINE_WITHIN));
    let own_best = tally
        .contenders
        .iter()
        .filter(|c| c.planner == PlannerKind::Global.name() || c.planner == contenders::GLOBAL_REVERSED)
        .map(|c| c.speed)
        .reduce(f64::max);
    let fastest = rivals.iter().fold(None::<&Rival>, |best, r| match best {
        Some(b) if b.speed * (1.0 + SPEED_TIE) >= r.speed => Some(b),
        _ => Some(r),
    });
    let mut refine: Vec<Rival> = fastest_forward
        .into_iter()
        .filter(|r| within(own_speed, r))
        .collect();
    if let Some(f) = fastest
        && within(own_best, f)
        && refine
            .first()
            .is_none_or(|r| f.speed > r.speed * (1.0 + SPEED_TIE))
    {
        refine.push(f.clone());
    }
    let refine_one = |r: &Rival| contenders::refined(task, back, scenario, path, r, start, progress);
    // The refinements are serial: two run side by side.
    let refined = match refine.as_slice() {
        [a, b] => {
            let (a, b) = rayon::join(|| refine_one(a), || refine_one(b));
            vec![a, b]
        }
        rest => rest.iter().map(refine_one).collect(),
    };
    for entry in refined.into_iter().flatten() {
        tally.take(entry)?;
    }
    let Tally {
        best,
        best_name,
        contenders,
        rollouts,
    } = tally;
    let Some(mut plan) = best else {
        return Err(own_failure.unwrap_or_else(|| Error::NoMotionFound {
            reason: "no planner found a certified motion".to_string(),
        }));
    };
    plan.stats.source = best_name;
    plan.planner = PlannerKind::Global.name().to_string();
    plan.stats.own_speed = own_speed;
    plan.stats.resolution = own_resolution;
    plan.stats.contenders = contenders;
    plan.stats.rollouts = rollouts;
    plan.stats.wall_time_s = start.elapsed().as_secs_f64();
    Ok(plan)
}

/// A competing motion that may be refined: its certified speed, its name and the motion along
/// the path it was planned on.
#[derive(Debug, Clone)]
struct Rival {
    speed: f64,
    name: String,
    reversed: bool,
    motion: Motion,
}

/// The competition so far: the best plan and its contender's name (empty for the own search),
/// every contender's speed and the rollouts of all.
struct Tally {
    best: Option<Plan>,
    best_name: String,
    contenders: Vec<Contender>,
    rollouts: u64,
}

impl Tally {
    /// The best certified speed so far.
    fn speed(&self) -> Option<f64> {
        self.best.as_ref().map(|p| p.speed)
    }

    /// Enters a contender's result; its motion when it certified. A bad input is the answer.
    fn take(&mut self, entry: Entry) -> Result<Option<Rival>> {
        let (plan, motion) = match entry.certified {
            Ok(certified) => certified,
            Err(e) if e.is_bad_input() => return Err(e),
            Err(_) => return Ok(None),
        };
        self.contenders.push(Contender {
            planner: entry.name.clone(),
            speed: plan.speed,
        });
        self.rollouts += plan.stats.rollouts;
        let rival = motion.map(|motion| Rival {
            speed: plan.speed,
            name: entry.name.clone(),
            reversed: entry.reversed,
            motion,
        });
        if beats(&plan, self.best.as_ref(), entry.reversed) {
            self.best = Some(plan);
            self.best_name = entry.name;
        }
        Ok(rival)
    }
}

/// True when `plan` is faster than the best so far by more than rounding: a tie (the refined
/// greedy climbing to the own search's optimum, say) keeps the earlier contender. Time reversal
/// keeps the speed, so a `reversed` motion's rounding does not displace a forward one.
fn beats(plan: &Plan, best: Option<&Plan>, reversed: bool) -> bool {
    let tie = if reversed { REVERSED_TIE } else { SPEED_TIE };
    best.is_none_or(|b| plan.speed > b.speed * (1.0 + tie))
}

/// The fastest other planner's motion is refined when it is at most this fraction slower than the
/// own search's (faster ones always are: on straight seams the greedy beats the own search).
const REFINE_WITHIN: f64 = 0.01;

/// Relative speed difference below which two contenders tie.
const SPEED_TIE: f64 = 1e-9;

/// Relative speed difference below which a reversed contender ties with a forward one: the same
/// motion reversed in time certifies within about 1e-6 (its samples fall elsewhere).
const REVERSED_TIE: f64 = 1e-5;

/// How a task without redundancy is planned, whatever planner was asked.
const TIME_SCALING: &str = "time scaling of the joint path the task fixes (it leaves no redundancy)";

/// Runs the chosen planner's search on a task. A task without redundancy has one joint path per
/// branch: every planner reduces to its time scaling.
fn run<const N: usize, T: ArmTask<N>>(
    task: &T,
    scenario: &Scenario,
    path: &dyn ArcLengthPath,
    kind: PlannerKind,
    progress: &dyn Progress,
) -> Result<Found> {
    if task.redundancy() == 0 {
        return baseline::fixed_orientation(task, scenario, path, progress);
    }
    match kind {
        PlannerKind::Paper => paper::search(task, scenario, path, progress),
        PlannerKind::Pinv => baseline::pseudo_inverse(task, scenario, path, progress),
        PlannerKind::Fixed => baseline::fixed_orientation(task, scenario, path, progress),
        PlannerKind::Global => global::search(task, scenario, path, progress),
    }
}

/// Validates the scenario, builds its task and checks that the planner supports it: the one
/// question "can this be planned?", asked by `plan` and `scenario --check` alike.
pub fn prepare(scenario: &Scenario, kind: PlannerKind) -> Result<(PreparedTask, ScenarioPath)> {
    let (task, path) = crate::task::prepare(scenario)?;
    run::check_supported(scenario)?;
    run::transfer::check_supported(scenario)?;
    // The greedy path finding and the pseudo-inverse controller run forward from a start state
    // with no say over where they end, so they cannot promise a loop; a constant orientation on a
    // closed path always loops, and the global planner imposes the loop.
    if scenario.planner.periodic
        && task.redundancy() == 1
        && matches!(kind, PlannerKind::Paper | PlannerKind::Pinv)
    {
        return Err(Error::Unsupported {
            what: format!(
                "planner.periodic with the {kind} planner: it cannot make the end state equal the start state; use the global (or fixed) planner for a looping motion"
            ),
        });
    }
    Ok((task, path))
}

/// Where a plan came from: the planner, the task's redundancy, the search's work and start.
#[derive(Debug, Clone, Copy)]
struct Provenance<'a> {
    kind: PlannerKind,
    redundancy: usize,
    rollouts: u64,
    resolution: &'a str,
    start: Instant,
}

/// A motion, its samples and their certificate as the plan written out.
fn assemble_plan(
    scenario: &Scenario,
    from: Provenance,
    motion: &Motion,
    samples: Vec<crate::motion::Sample>,
    certificate: crate::motion::certificate::Certificate,
) -> Plan {
    let Provenance {
        kind,
        redundancy,
        rollouts,
        resolution,
        start,
    } = from;
    Plan {
        speed: motion.speed,
        planner: kind.name().to_string(),
        elbow: motion.elbow,
        joint_names: crate::motion::joint_names(scenario).unwrap_or_default(),
        scenario: scenario.clone(),
        certificate,
        stats: PlanStats {
            rollouts,
            wall_time_s: start.elapsed().as_secs_f64(),
            threads: rayon::current_num_threads(),
            method: if redundancy == 0 {
                TIME_SCALING.to_string()
            } else {
                String::new()
            },
            resolution: resolution.to_string(),
            ..PlanStats::default()
        },
        bound: crate::motion::plan_bound::PlanBound::default(),
        run: None,
        samples,
    }
}

/// Speeds tried below a candidate's, as fractions of it, when its certificate fails at full speed.
const BACKOFF: [f64; 7] = [1.0, 0.9995, 0.999, 0.995, 0.99, 0.98, 0.95];

/// Writes and certifies the candidates in order, slowing each a little when needed; the first
/// motion that certifies becomes the plan.
pub(crate) fn certified_plan<const N: usize, T: ArmTask<N>>(
    task: &T,
    scenario: &Scenario,
    path: &dyn ArcLengthPath,
    kind: PlannerKind,
    found: Found,
    start: Instant,
) -> Result<Plan> {
    certified_motion(task, scenario, path, kind, found, start).map(|(plan, _)| plan)
}

/// [`certified_plan`] with the motion the plan was written from.
fn certified_motion<const N: usize, T: ArmTask<N>>(
    task: &T,
    scenario: &Scenario,
    path: &dyn ArcLengthPath,
    kind: PlannerKind,
    found: Found,
    start: Instant,
) -> Result<(Plan, Motion)> {
    let mut last_failure = String::from("the search produced no candidate motion");
    let mut ends_failure: Option<String> = None;
    for candidate in &found.candidates {
        // A smooth profile or a torque-rate limit reshapes or retimes the motion first.
        let Some(motion) = smooth::candidate_motion(task, scenario, path, kind, candidate) else {
            last_failure =
                format!("no smoothing or time scaling of the {kind} motion keeps the torque-rate limits");
            continue;
        };
        for factor in BACKOFF {
            let retimed = motion.at_speed(motion.speed * factor);
            let samples = retimed.samples(task, path)?;
            let certificate = certify_seam(scenario, retimed.speed, &samples);
            if certificate.ok {
                let from = Provenance {
                    kind,
                    redundancy: task.redundancy(),
                    rollouts: found.rollouts,
                    resolution: &found.resolution,
                    start,
                };
                let plan = assemble_plan(scenario, from, &retimed, samples, certificate);
                // A seam speed no run-in or run-out reaches gives way to the next slower one,
                // certified as a whole like any.
                match with_ends(task, scenario, path, &retimed, plan, false) {
                    Ok(mut plan) => {
                        if let Some(first) = &ends_failure {
                            plan.stats.method = format!(
                                "the run-in and run-out set the seam speed: {first}; {} m/s is the fastest that has them",
                                crate::error::compact(retimed.speed)
                            );
                        }
                        return Ok((plan, retimed));
                    }
                    Err(e) if run::transfer::is_failure(&e) => return Err(e),
                    Err(e) => {
                        last_failure = match e {
                            Error::NoMotionFound { reason } => reason,
                            other => other.to_string(),
                        };
                        ends_failure.get_or_insert_with(|| last_failure.clone());
                        continue;
                    }
                }
            }
            last_failure = format!(
                "the motion at {} m/s fails its certificate: {}",
                crate::error::compact(retimed.speed),
                certificate.failures.join("; ")
            );
        }
    }
    Err(Error::NoMotionFound { reason: last_failure })
}

/// A certified seam's plan with its run-in and run-out when the scenario asks for a motion from
/// rest to rest, certified as a whole; the plan unchanged otherwise. `keep_headroom`: see
/// [`run::add_ends`].
fn with_ends<const N: usize, T: ArmTask<N>>(
    task: &T,
    scenario: &Scenario,
    path: &dyn ArcLengthPath,
    motion: &Motion,
    mut plan: Plan,
    keep_headroom: bool,
) -> Result<Plan> {
    if !scenario.run.at_rest() {
        return Ok(plan);
    }
    let seam = std::mem::take(&mut plan.samples);
    let (samples, times) = run::add_ends(task, scenario, path, motion, seam, keep_headroom)?;
    let (samples, times) = run::transfer::add_transfers(task, scenario, samples, times)?;
    let certificate = certify(scenario, plan.speed, &samples);
    if !certificate.ok {
        return Err(Error::NoMotionFound {
            reason: format!(
                "the motion from rest to rest at {} m/s fails its certificate: {}",
                crate::error::compact(plan.speed),
                certificate.failures.join("; ")
            ),
        });
    }
    plan.certificate = certificate;
    plan.samples = samples;
    plan.run = Some(times);
    Ok(plan)
}

/// Joints counted from 1 as messages name them, sorted and each once: `joint 2`, `joints 1 and
/// 2`, `joints 1, 2 and 3`.
pub fn joints_text(joints: &[usize]) -> String {
    let mut joints = joints.to_vec();
    joints.sort_unstable();
    joints.dedup();
    let names: Vec<String> = joints.iter().map(ToString::to_string).collect();
    match names.as_slice() {
        [] => "no joint".to_string(),
        [one] => format!("joint {one}"),
        [rest @ .., last] => format!("joints {} and {last}", rest.join(", ")),
    }
}

/// Where a motion at a given speed breaks its limits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpeedFailure {
    /// Arc length (m).
    pub s: f64,
    /// Joints involved (1-based).
    pub joints: Vec<usize>,
    /// Worst torque ratio there, where known.
    pub ratio: Option<f64>,
    /// In words.
    pub reason: String,
}

/// The answer to "can the arm run this path at speed v?".
#[derive(Debug, Clone)]
pub struct SpeedVerdict {
    /// The speed asked (m/s).
    pub speed: f64,
    /// The certified plan at exactly that speed, when there is one.
    pub plan: Option<Plan>,
    /// Where it fails otherwise.
    pub failure: Option<SpeedFailure>,
    /// The planner's motion at that speed, written out and judged by the certificate whether or
    /// not it keeps the limits (for comparisons such as the seed's Fig. 8; equal to `plan` when
    /// it does); `None` when the planner found no motion at all.
    pub motion: Option<Plan>,
}

/// The task of a plan at one given `speed`, checked (a finite speed above 0, within the work
/// budget), and the scenario with the seed the task found when the scenario gives none.
fn prepare_at_speed(
    scenario: &Scenario,
    kind: PlannerKind,
    speed: f64,
) -> Result<(PreparedTask, ScenarioPath, Option<Scenario>)> {
    if !(speed.is_finite() && speed > 0.0) {
        return Err(Error::invalid("speed", speed, "must be a finite number above 0"));
    }
    let (task, path) = prepare(scenario, kind)?;
    let filled = found_seed(scenario, &task);
    crate::scenario::budget::check_speed(filled.as_ref().unwrap_or(scenario), kind, speed)?;
    Ok((task, path, filled))
}

/// Plans at one given hand speed: the paper planner runs its path finding at that speed; the
/// others find their best profile and run it at that speed.
pub fn evaluate_speed(
    scenario: &Scenario,
    kind: PlannerKind,
    speed: f64,
    progress: &dyn Progress,
) -> Result<SpeedVerdict> {
    let start = Instant::now();
    let (task, path, filled) = prepare_at_speed(scenario, kind, speed)?;
    let scenario = filled.as_ref().unwrap_or(scenario);
    with_task!(&task, t => verdict_at_speed(t, scenario, &path, kind, speed, start, progress))
}

/// [`evaluate_speed`] on a prepared task.
fn verdict_at_speed<const N: usize, T: ArmTask<N>>(
    task: &T,
    scenario: &Scenario,
    path: &dyn ArcLengthPath,
    kind: PlannerKind,
    speed: f64,
    start: Instant,
    progress: &dyn Progress,
) -> Result<SpeedVerdict> {
    let (motion, rollouts, resolution, failure) = match kind {
        PlannerKind::Paper if task.redundancy() == 1 => {
            let (trial, motion) = paper::trial_at_speed(task, scenario, path, speed, progress);
            let failure = trial.farthest_failure.filter(|_| motion.is_none()).map(|(s, (a, b))| {
                let joints = vec![a + 1, b + 1];
                SpeedFailure {
                    s,
                    reason: format!(
                        "no initial state finds a path; the farthest rollout enters the prohibited area at s = {s:.6} m (limits of {})",
                        joints_text(&joints)
                    ),
                    joints,
                    ratio: None,
                }
            });
            (motion, trial.rollouts, String::new(), failure)
        }
        _ => {
            // The best geometric profile, run at the speed asked.
            let found = run(task, scenario, path, kind, progress)?;
            (
                found.candidates.first().map(|m| m.at_speed(speed)),
                found.rollouts,
                found.resolution,
                None,
            )
        }
    };
    let Some(motion) = motion else {
        return Ok(SpeedVerdict {
            speed,
            plan: None,
            failure,
            motion: None,
        });
    };
    let samples = motion.samples(task, path)?;
    let certificate = certify_seam(scenario, speed, &samples);
    let from = Provenance {
        kind,
        redundancy: task.redundancy(),
        rollouts,
        resolution: &resolution,
        start,
    };
    let mut written = assemble_plan(scenario, from, &motion, samples, certificate);
    if written.certificate.ok && scenario.run.at_rest() {
        // At a given speed the run-in and run-out keep the seam's torque headroom.
        written = with_ends(task, scenario, path, &motion, written, true)?;
    }
    if written.certificate.ok {
        return Ok(SpeedVerdict {
            speed,
            plan: Some(written.clone()),
            failure: None,
            motion: Some(written),
        });
    }
    let certificate = &written.certificate;
    let joint = certificate.worst_joint;
    let ratio = certificate.max_torque_ratio[joint - 1];
    let s = speed * certificate.worst_t;
    let failure = SpeedFailure {
        s,
        joints: vec![joint],
        ratio: Some(ratio),
        reason: format!(
            "the best {} motion at this speed needs {:.1} % of joint {joint}'s torque limit at s = {s:.6} m ({})",
            kind.name(),
            100.0 * ratio,
            certificate.failures.join("; ")
        ),
    };
    Ok(SpeedVerdict {
        speed,
        plan: None,
        failure: Some(failure),
        motion: Some(written),
    })
}

/// The largest torque ratio of a plan's certificate (against the limits it plans against).
fn max_torque_ratio(plan: &Plan) -> f64 {
    plan.certificate
        .max_torque_ratio
        .iter()
        .copied()
        .fold(0.0, f64::max)
}

/// Bisection steps on the torque scale of [`most_headroom_at_speed`] and the scale's resolution
/// (a fraction of the limits) at which it stops.
const HEADROOM_STEPS: usize = 8;
const HEADROOM_RESOLUTION: f64 = 5e-3;

/// `plan --speed V`: among the planner's motions at `speed`, the one with the largest worst-case
/// torque headroom (1 - its largest torque ratio), the headroom in `stats.headroom` and how it
/// was found in `stats.method`. Without gravity and joint speed limits ([`ArmTask::homogeneous`])
/// torques scale with v^2, so the planner's fastest motion slowed to `speed` is its motion with
/// the smallest torque ratios there, (speed / fastest)^2 of the fastest's; otherwise the
/// smallest torque scale alpha in (0, 1] at which the planner still finds a motion at `speed`
/// with its torque limits scaled by alpha is found by bisection, each motion certified against
/// the true limits. The motion [`evaluate_speed`] finds competes too, so the headroom is never
/// below its; where that finds none, the verdict is its.
pub fn most_headroom_at_speed(
    scenario: &Scenario,
    kind: PlannerKind,
    speed: f64,
    progress: &dyn Progress,
) -> Result<SpeedVerdict> {
    let start = Instant::now();
    let (task, path, filled) = prepare_at_speed(scenario, kind, speed)?;
    let scenario = filled.as_ref().unwrap_or(scenario);
    let first = with_task!(&task, t => verdict_at_speed(t, scenario, &path, kind, speed, start, progress))?;
    let Some(first_plan) = first.plan.clone() else {
        return Ok(first);
    };
    let first_ratio = max_torque_ratio(&first_plan);
    let mut rollouts = first_plan.stats.rollouts;
    let mut best = first_plan;
    let homogeneous = with_task!(&task, t => t.homogeneous());
    let how = if task.redundancy() == 0 {
        "the task leaves no redundancy, so one joint path and one motion at this speed".to_string()
    } else if homogeneous {
        let mut how = "torques scale with the speed squared (no gravity, no joint speed limits)".to_string();
        // Only the paper planner's motion depends on the speed it searches at: every other
        // planner's motion at a speed already is its fastest profile slowed to it.
        if kind == PlannerKind::Paper {
            let fastest = with_task!(&task, t => run(t, scenario, &path, kind, progress)
                .and_then(|found| certified_motion(t, scenario, &path, kind, found, start)));
            if let Ok((fast, motion)) = fastest
                && speed <= fast.speed
            {
                rollouts += fast.stats.rollouts;
                let slowed = motion.at_speed(speed);
                let samples = with_task!(&task, t => slowed.samples(t, &path))?;
                let certificate = certify_seam(scenario, speed, &samples);
                if certificate.ok {
                    let from = Provenance {
                        kind,
                        redundancy: 1,
                        rollouts: 0,
                        resolution: "",
                        start,
                    };
                    let plan = assemble_plan(scenario, from, &slowed, samples, certificate);
                    let with_run = with_task!(&task, t => with_ends(t, scenario, &path, &slowed, plan, true));
                    how = format!(
                        "{how}, so it is the fastest motion ({} m/s, largest torque ratio {:.4}) slowed to this speed: (speed / fastest)^2 = {:.4} of its torques",
                        crate::error::compact(fast.speed),
                        max_torque_ratio(&fast),
                        (speed / fast.speed).powi(2)
                    );
                    if let Ok(plan) = with_run
                        && max_torque_ratio(&plan) < max_torque_ratio(&best)
                    {
                        best = plan;
                    }
                }
            }
        }
        how
    } else {
        let tolerance = scenario.planner.certificate.tolerance;
        let (mut lo, mut hi) = (0.0, max_torque_ratio(&best));
        let mut steps = 0;
        while steps < HEADROOM_STEPS && hi - lo > HEADROOM_RESOLUTION {
            steps += 1;
            let alpha = 0.5 * (lo + hi);
            let scaled = task.with_torques_scaled(alpha);
            let verdict =
                with_task!(&scaled, t => verdict_at_speed(t, scenario, &path, kind, speed, start, progress))?;
            match verdict.plan {
                Some(plan) if max_torque_ratio(&plan) <= alpha * (1.0 + tolerance) => {
                    rollouts += plan.stats.rollouts;
                    hi = max_torque_ratio(&plan).min(alpha);
                    if max_torque_ratio(&plan) < max_torque_ratio(&best) {
                        best = plan;
                    }
                }
                other => {
                    rollouts += other.map_or(0, |p| p.stats.rollouts);
                    lo = alpha;
                }
            }
        }
        format!(
            "bisection on the scale of the torque limits, {steps} searches at this speed, none finding a motion within {:.4} of the limits",
            lo
        )
    };
    let headroom = 1.0 - max_torque_ratio(&best);
    // A motion at its limits, within the certificate's rounding, leaves no headroom: "0.0000",
    // not "-0.0000".
    let first_headroom = format!("{:.4}", 1.0 - first_ratio).replace("-0.0000", "0.0000");
    best.stats.method = format!(
        "the most torque headroom the {kind} planner finds at {} m/s: {how}; the first motion found at this speed leaves {first_headroom}",
        crate::error::compact(speed),
    );
    best.stats.headroom = Some(headroom);
    best.stats.rollouts = rollouts;
    best.stats.wall_time_s = start.elapsed().as_secs_f64();
    Ok(SpeedVerdict {
        speed,
        plan: Some(best.clone()),
        failure: None,
        motion: Some(best),
    })
}
