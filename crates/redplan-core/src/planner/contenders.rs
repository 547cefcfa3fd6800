//! The global planner's contenders beyond the other planners' own runs (docs/design.md, "The
//! global planner"): the greedy along the path travelled the other way, its motion reversed in
//! time; the paper's exact procedure where its initial grid still reaches the end at the best
//! speed so far; and the refinement of the fastest of these motions.

use std::time::Instant;

use super::{Entry, PlannerKind, Progress, Rival, certified_plan, certified_with_motion, global, paper, run};
use nalgebra::Vector2;

use crate::limits::JointLimits;
use crate::motion::Motion;
use crate::planar::path::Path;
use crate::scenario::{ElbowChoice, Scenario, TaskSpec};
use crate::task::ArmTask;
use crate::task::path::ArcLengthPath;

/// The scenario's task along its path travelled the other way ([`crate::task::prepare_reversed`]):
/// the time reversal of a motion along it is a motion along the scenario's path, judged by the
/// scenario's certificate like any contender. The torques of a planar arm are even in the joint
/// rates, so a reversed motion keeps its speed; where that fails, it simply loses.
pub(super) struct Reversed<'a, T> {
    /// The task along the reversed path.
    pub task: &'a T,
    /// The reversed path.
    pub path: &'a Path,
}

impl<T> Reversed<'_, T> {
    /// A motion along the reversed path as one along the scenario's path.
    fn forward(&self, motion: &Motion) -> Motion {
        motion.reversed(self.path.length())
    }

    /// The planner of `kind` along the reversed path, its motions reversed in time and certified
    /// along the scenario's path: the global planner's own search or the greedy.
    pub fn planned<const N: usize>(
        &self,
        task: &T,
        kind: PlannerKind,
        scenario: &Scenario,
        path: &dyn ArcLengthPath,
        start: Instant,
        progress: &dyn Progress,
    ) -> Entry
    where
        T: ArmTask<N>,
    {
        let certified = run(self.task, scenario, self.path, kind, progress).and_then(|found| {
            certified_with_motion(task, scenario, path, kind, found, Some(self.path.length()), start)
        });
        Entry {
            name: format!("{kind}, reversed"),
            // The own search's motion is refined already.
            reversed: true,
            certified: certified.map(|(p, motion)| (p, motion.filter(|_| kind != PlannerKind::Global))),
        }
    }
}
/// The own search's name along the reversed path in the plan's stats.
pub(super) const GLOBAL_REVERSED: &str = "global, reversed";
/// The exact procedure's names in the plan's stats, along the path and along the reversed one.
const EXACT: &str = "paper (exact)";
const EXACT_REVERSED: &str = "paper (exact), reversed";

/// The paper's exact procedure (`planner.paper.carried = 0`) as a contender where it may beat
/// `best`, the best speed so far: its whole initial grid is first tried at that speed along the
/// path and along the reversed one, and the procedure runs only when some initial state reaches
/// the end there, along the direction where more do (the path's on a tie). Its work grows with
/// its successes (about 2.4 times the scaled search's rollouts on the default), so it runs at
/// most once and is skipped where it cannot matter; none when the scenario's greedy already is
/// the exact procedure. The entry, if any, and the rollouts of the tries that ran no procedure.
pub(super) fn exact<const N: usize, T: ArmTask<N>>(
    task: &T,
    back: Option<&Reversed<T>>,
    scenario: &Scenario,
    path: &dyn ArcLengthPath,
    best: Option<f64>,
    progress: &dyn Progress,
    start: Instant,
) -> (Option<Entry>, u64) {
    let Some(best) = best else {
        return (None, 0);
    };
    if scenario.planner.paper.carried == 0 || !super::paper_competes(scenario) {
        return (None, 0);
    }
    let mut exact = scenario.clone();
    exact.planner.paper.carried = 0;
    let mut directions: Vec<(&T, &dyn ArcLengthPath, Option<f64>, &str)> = vec![(task, path, None, EXACT)];
    if let Some(b) = back {
        directions.push((b.task, b.path, Some(b.path.length()), EXACT_REVERSED));
    }
    let mut probed = 0;
    let mut chosen: Option<(usize, _)> = None;
    for direction in directions {
        let (trial, _) = paper::trial_at_speed(direction.0, &exact, direction.1, best, progress);
        probed += trial.rollouts;
        let successes = trial.success_count();
        if successes > 0 && chosen.as_ref().is_none_or(|(most, _)| successes > *most) {
            chosen = Some((successes, direction));
        }
    }
    let Some((_, (along, along_path, reversed_length, name))) = chosen else {
        return (None, probed);
    };
    let certified = paper::search(along, &exact, along_path, progress).and_then(|mut found| {
        found.rollouts += probed;
        certified_with_motion(
            task,
            scenario,
            path,
            PlannerKind::Paper,
            found,
            reversed_length,
            start,
        )
    });
    let entry = Entry {
        name: name.to_string(),
        reversed: reversed_length.is_some(),
        certified,
    };
    // The tries' rollouts are the entry's when it certifies.
    let unclaimed = if entry.certified.is_ok() { 0 } else { probed };
    (Some(entry), unclaimed)
}

/// A rival's motion converted into a profile and refined by the global planner along the path
/// it was planned on (the top of its basin), certified along the scenario's path; `None` when the
/// refinement gives no motion.
pub(super) fn refined<const N: usize, T: ArmTask<N>>(
    task: &T,
    back: Option<&Reversed<T>>,
    scenario: &Scenario,
    path: &dyn ArcLengthPath,
    rival: &Rival,
    start: Instant,
    progress: &dyn Progress,
) -> Option<Entry> {
    let motion = match (rival.reversed, back) {
        (false, _) => global::refine_motion(task, scenario, path, &rival.motion, progress)?,
        (true, Some(b)) => b.forward(&global::refine_motion(
            b.task,
            scenario,
            b.path,
            &rival.motion,
            progress,
        )?),
        (true, None) => return None,
    };
    let found = super::Found {
        candidates: vec![motion],
        rollouts: 0,
        resolution: String::new(),
    };
    let plan = certified_plan(task, scenario, path, PlannerKind::Global, found, start).ok()?;
    Some(Entry {
        name: format!("{}, refined", rival.name),
        reversed: rival.reversed,
        certified: Ok((plan, None)),
    })
}

/// True when the scenario's path travelled the other way is its mirror image across a line
/// through the base, and the arm, its limits and the task are unchanged by that mirror (the hand
/// point alone held, no gravity, symmetric torque and position limits, the first joint free,
/// both elbow branches, no obstacles or configurations to reach): the mirror of a motion along
/// the path is then one along the reversed path with the same torques, so the reversed
/// contenders would only repeat the forward ones mirrored (the default circle is such a seam).
pub(super) fn reversal_is_a_mirror(scenario: &Scenario, path: &Path, limits: &[JointLimits]) -> bool {
    let symmetric = |lo: f64, hi: f64| (lo + hi).abs() <= 1e-12 * (hi - lo).abs();
    let invariant = scenario.task == TaskSpec::Position
        && scenario.planner.elbow == ElbowChoice::Both
        && scenario.collision.is_none()
        && scenario.run.configurations().next().is_none()
        && scenario.arm.planar().is_some_and(|arm| arm.gravity == 0.0)
        && limits.iter().enumerate().all(|(i, l)| {
            symmetric(l.torque_min, l.torque_max)
                && if i == 0 {
                    !l.has_position_limits()
                } else {
                    !l.has_position_limits() || symmetric(l.position_min, l.position_max)
                }
        });
    if !invariant {
        return false;
    }
    // The mirror line swaps the path's ends: it bisects their directions from the base.
    let length = path.length();
    let (first, last) = (path.at(0.0).position, path.at(length).position);
    let across = first + last;
    let u = if across.norm() > MIRROR_TOLERANCE {
        across.normalize()
    } else if first.norm() > MIRROR_TOLERANCE {
        Vector2::new(-first.y, first.x).normalize()
    } else {
        return false;
    };
    let mirror = |p: Vector2<f64>| 2.0 * p.dot(&u) * u - p;
    // Lines and arcs: three points of each piece fix it.
    path.pieces().iter().all(|&(a, b, _)| {
        [0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0].iter().all(|f| {
            let s = a + f * (b - a);
            (mirror(path.at(s).position) - path.at(length - s).position).norm() <= MIRROR_TOLERANCE
        })
    })
}

/// How near (m) a mirrored point must come to the reversed path's.
const MIRROR_TOLERANCE: f64 = 1e-10;

#[cfg(test)]
#[allow(clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use crate::planner::NoProgress;
    use crate::scenario::PathSpec;
    use crate::task::PreparedTask;

    fn circle(center: [f64; 2], direction: crate::planar::path::Direction) -> Scenario {
        let mut s = Scenario::paper();
        s.path = PathSpec::Circle {
            center,
            radius: 0.005,
            start_angle: 0.0,
            direction,
            turns: 1.0,
        };
        s
    }

    /// The greedy's motion along the reversed path, reversed in time, is a motion along the path
    /// with the same joint path and torques at the same instants reversed: the torques of a
    /// planar arm are even in the joint rates.
    #[test]
    #[cfg_attr(debug_assertions, ignore = "seconds unoptimised: run with --release")]
    fn a_reversed_motion_has_the_same_torques_reversed_in_time() {
        let scenario = circle([0.3, -0.1], crate::planar::path::Direction::Ccw);
        let (task, path) = crate::task::prepare(&scenario).expect("task");
        let path = path.planar().expect("a planar path").clone();
        let (back, reversed) = crate::task::prepare_reversed(&scenario, &path)
            .expect("the reversed task")
            .expect("a planar task reverses");
        let (PreparedTask::Planar3(task), PreparedTask::Planar3(back)) = (task, back) else {
            panic!("the paper's arm is a 3-link task")
        };
        let found = paper::search(&back, &scenario, &reversed, &NoProgress).expect("a greedy motion");
        let motion = found.candidates.first().expect("a candidate");
        let along_back = motion.samples(&back, &reversed).expect("samples");
        let forward = motion.reversed(reversed.length());
        let twice = forward.reversed(path.length());
        let states = |m: &Motion| m.pieces.iter().flatten().copied().collect::<Vec<_>>();
        for (a, b) in states(&twice).iter().zip(&states(motion)) {
            // Reversing twice gives the motion back, up to the rounding of L - (L - s).
            let near = |x: f64, y: f64| (x - y).abs() <= 1e-12 * (1.0 + y.abs());
            assert!(
                near(a.t, b.t) && near(a.s, b.s) && a.eta == b.eta && a.eta_dot == b.eta_dot,
                "{a:?} vs {b:?}"
            );
        }
        let along = forward.samples(&task, &path).expect("samples");
        assert_eq!(along.len(), along_back.len());
        let end = along.last().expect("samples").t;
        let scale: f64 = 6.4;
        for (a, b) in along.iter().zip(along_back.iter().rev()) {
            assert!((a.t - (end - b.t)).abs() < 1e-12 && (a.s - (path.length() - b.s)).abs() < 1e-12);
            for j in 0..3 {
                let turn = (a.q[j] - b.q[j]) / std::f64::consts::TAU;
                assert!(
                    (turn - turn.round()).abs() < 1e-9,
                    "q{j}: {} vs {}",
                    a.q[j],
                    b.q[j]
                );
                assert!(
                    (a.qd[j] + b.qd[j]).abs() < 1e-7,
                    "qd{j}: {} vs {}",
                    a.qd[j],
                    b.qd[j]
                );
                assert!(
                    (a.tau[j] - b.tau[j]).abs() < 1e-9 * scale,
                    "tau{j}: {} vs {}",
                    a.tau[j],
                    b.tau[j]
                );
            }
        }
    }

    /// The default circle, centred on the x axis, run back is its mirror image; the same circle
    /// off the axis is not, nor is the default in a vertical plane (gravity has a direction).
    #[test]
    fn a_reversal_that_is_a_mirror_image_is_recognised() {
        let mirrored = |s: &Scenario| {
            let (task, path) = crate::task::prepare(s).expect("task");
            let limits = crate::with_task!(&task, t => t.limits().to_vec());
            reversal_is_a_mirror(s, path.planar().expect("planar"), &limits)
        };
        assert!(mirrored(&Scenario::paper()));
        assert!(mirrored(&circle([0.25, 0.0], crate::planar::path::Direction::Cw)));
        assert!(!mirrored(&circle(
            [0.3, -0.1],
            crate::planar::path::Direction::Ccw
        )));
        let mut vertical = Scenario::paper();
        vertical.arm.planar_mut().expect("a planar arm").gravity = 9.81;
        assert!(!mirrored(&vertical));
    }
}
