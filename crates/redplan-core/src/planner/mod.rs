//! The planners and what they share: the planner kinds, progress reporting, and the last step of
//! every plan (write the samples, certify them, report only a certified speed).

pub mod baseline;
pub mod global;
pub mod paper;
pub mod profile;

use std::fmt;
use std::str::FromStr;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::certificate::certify;
use crate::error::{Error, Result};
use crate::motion::{Motion, Plan, PlanStats};
use crate::path::Path;
use crate::scenario::Scenario;

/// Which planner to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PlannerKind {
    /// The seed paper's greedy path finding and speed search.
    Paper,
    /// The resolution-complete bottleneck search with local refinement.
    Global,
    /// The pseudo-inverse controller (k1 = 0) from the best initial orientation.
    Pinv,
    /// A constant hand orientation, the best one.
    Fixed,
}

impl PlannerKind {
    /// All planners, baselines first.
    pub const ALL: [PlannerKind; 4] = [
        PlannerKind::Pinv,
        PlannerKind::Fixed,
        PlannerKind::Paper,
        PlannerKind::Global,
    ];

    /// The name used on the command line and in outputs.
    pub fn name(self) -> &'static str {
        match self {
            PlannerKind::Paper => "paper",
            PlannerKind::Global => "global",
            PlannerKind::Pinv => "pinv",
            PlannerKind::Fixed => "fixed",
        }
    }
}

impl fmt::Display for PlannerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for PlannerKind {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        PlannerKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| Error::invalid("planner", s, "must be one of paper, global, pinv, fixed"))
    }
}

/// Receives progress from a running search (the CLI draws a bar with it). Calls come from
/// worker threads.
pub trait Progress: Sync {
    /// A new phase with `total` units of work (0 when unknown).
    fn phase(&self, _name: &str, _total: u64) {}
    /// `units` more units are done.
    fn advance(&self, _units: u64) {}
}

/// Progress that goes nowhere.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoProgress;

impl Progress for NoProgress {}

/// What a search hands to the certification: its best motion and how much work it took.
#[derive(Debug, Clone)]
pub struct Found {
    /// Candidate motions, fastest first; the first that certifies is reported.
    pub candidates: Vec<Motion>,
    /// Rollouts run.
    pub rollouts: u64,
}

/// Plans the scenario with the chosen planner and certifies the result.
pub fn plan(scenario: &Scenario, kind: PlannerKind, progress: &dyn Progress) -> Result<Plan> {
    let start = Instant::now();
    let path = prepare(scenario, kind)?;
    let found = match kind {
        PlannerKind::Paper => paper::search(scenario, &path, progress)?,
        PlannerKind::Pinv => baseline::pseudo_inverse(scenario, &path, progress)?,
        PlannerKind::Fixed => baseline::fixed_orientation(scenario, &path, progress)?,
        PlannerKind::Global => global::search(scenario, &path, progress)?,
    };
    certified_plan(scenario, &path, kind, found, start)
}

/// Validates the scenario and checks that the planners support it.
pub(crate) fn prepare(scenario: &Scenario, kind: PlannerKind) -> Result<Path> {
    scenario.validate()?;
    // The greedy path finding and the pseudo-inverse controller run forward from a start state
    // with no say over where they end, so they cannot promise a loop; a constant orientation on a
    // closed path always loops, and the global planner imposes the loop.
    if scenario.planner.periodic && matches!(kind, PlannerKind::Paper | PlannerKind::Pinv) {
        return Err(Error::Unsupported {
            what: format!(
                "planner.periodic with the {kind} planner: it cannot make the end state equal the start state; use the global (or fixed) planner for a looping motion"
            ),
        });
    }
    if scenario.arm.dof() != 3 {
        return Err(Error::Unsupported {
            what: format!(
                "planning for an arm with {} links: the planners handle the 3-link redundant arm (one degree of redundancy on a planar path)",
                scenario.arm.dof()
            ),
        });
    }
    scenario.build_path()
}

/// A certified motion as the plan written out.
fn assemble_plan(
    scenario: &Scenario,
    kind: PlannerKind,
    motion: &Motion,
    samples: Vec<crate::motion::Sample>,
    certificate: crate::certificate::Certificate,
    rollouts: u64,
    start: Instant,
) -> Plan {
    Plan {
        speed: motion.speed,
        planner: kind.name().to_string(),
        elbow: motion.elbow,
        scenario: scenario.clone(),
        certificate,
        stats: PlanStats {
            rollouts,
            wall_time_s: start.elapsed().as_secs_f64(),
            threads: rayon::current_num_threads(),
        },
        samples,
    }
}

/// Speeds tried below a candidate's, as fractions of it, when its certificate fails at full speed.
const BACKOFF: [f64; 7] = [1.0, 0.9995, 0.999, 0.995, 0.99, 0.98, 0.95];

/// Writes and certifies the candidates in order, slowing each a little when needed; the first
/// motion that certifies becomes the plan.
pub(crate) fn certified_plan(
    scenario: &Scenario,
    path: &Path,
    kind: PlannerKind,
    found: Found,
    start: Instant,
) -> Result<Plan> {
    let mut last_failure = String::from("the search produced no candidate motion");
    for motion in &found.candidates {
        for factor in BACKOFF {
            let retimed = motion.at_speed(motion.speed * factor);
            let samples = retimed.samples(scenario, path)?;
            let certificate = certify(scenario, retimed.speed, &samples);
            if certificate.ok {
                return Ok(assemble_plan(
                    scenario,
                    kind,
                    &retimed,
                    samples,
                    certificate,
                    found.rollouts,
                    start,
                ));
            }
            last_failure = format!(
                "the motion at {:.4} m/s fails its certificate: {}",
                retimed.speed,
                certificate.failures.join("; ")
            );
        }
    }
    Err(Error::NoMotionFound { reason: last_failure })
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
    /// The planner's motion at that speed, written out whether or not it keeps the limits (for
    /// comparisons such as the seed's Fig. 8); `None` when the planner found no motion at all.
    pub samples: Option<Vec<crate::motion::Sample>>,
}

/// Plans at one given hand speed: the paper planner runs its path finding at that speed; the
/// others find their best profile and run it at that speed.
pub fn evaluate_speed(
    scenario: &Scenario,
    kind: PlannerKind,
    speed: f64,
    progress: &dyn Progress,
) -> Result<SpeedVerdict> {
    if !(speed.is_finite() && speed > 0.0) {
        return Err(Error::invalid("speed", speed, "must be a finite number above 0"));
    }
    let start = Instant::now();
    let path = prepare(scenario, kind)?;
    crate::budget::check_speed(scenario, kind, speed)?;
    let (motion, rollouts, failure) = match kind {
        PlannerKind::Paper => {
            let (trial, motion) = paper::trial_at_speed(scenario, &path, speed, progress);
            let failure = trial.farthest_failure.filter(|_| motion.is_none()).map(|(s, (a, b))| SpeedFailure {
                s,
                joints: if a == b { vec![a + 1] } else { vec![a + 1, b + 1] },
                ratio: None,
                reason: format!(
                    "no initial state finds a path; the farthest rollout enters the prohibited area at s = {s:.6} m (limits of joints {} and {})",
                    a + 1,
                    b + 1
                ),
            });
            (motion, trial.rollouts, failure)
        }
        _ => {
            let found = match kind {
                PlannerKind::Pinv => baseline::pseudo_inverse(scenario, &path, progress),
                PlannerKind::Fixed => baseline::fixed_orientation(scenario, &path, progress),
                // The best geometric profile, run at the speed asked.
                _ => global::search(scenario, &path, progress),
            }?;
            (
                found.candidates.first().map(|m| m.at_speed(speed)),
                found.rollouts,
                None,
            )
        }
    };
    let Some(motion) = motion else {
        return Ok(SpeedVerdict {
            speed,
            plan: None,
            failure,
            samples: None,
        });
    };
    let samples = motion.samples(scenario, &path)?;
    let certificate = certify(scenario, speed, &samples);
    if certificate.ok {
        let plan = assemble_plan(
            scenario,
            kind,
            &motion,
            samples.clone(),
            certificate,
            rollouts,
            start,
        );
        return Ok(SpeedVerdict {
            speed,
            plan: Some(plan),
            failure: None,
            samples: Some(samples),
        });
    }
    let joint = certificate.worst_joint;
    let ratio = certificate.max_torque_ratio[joint - 1];
    let s = speed * certificate.worst_t;
    Ok(SpeedVerdict {
        speed,
        plan: None,
        failure: Some(SpeedFailure {
            s,
            joints: vec![joint],
            ratio: Some(ratio),
            reason: format!(
                "the best {} motion at this speed needs {:.1} % of joint {joint}'s torque limit at s = {s:.6} m ({})",
                kind.name(),
                100.0 * ratio,
                certificate.failures.join("; ")
            ),
        }),
        samples: Some(samples),
    })
}
