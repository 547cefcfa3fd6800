//! Reading plan files: nothing a file claims is trusted.
//!
//! A plan file says which speed it runs at, which samples it has and what its certificate found.
//! The reader re-checks all of it against the file's own scenario: the scenario is validated, the
//! samples must be finite, of the arm's size and in time order, run at s = v t at the stated speed,
//! cover the whole path from s = 0 to its length, and put the hand on the path (both the written
//! x, y and the forward kinematics of the written q, whose orientation must be the written eta).
//! The columns rv, ra, ra_min and ra_max are derived for plotting and are not re-checked. The
//! certificate is then recomputed with [`certify`] and replaces the one in the file; a file that claims a certified plan whose samples
//! fail the recomputed certificate is refused, naming the first failure.
//!
//! A file whose certificate says `ok = false` (a motion written at a speed it cannot keep, as
//! `evaluate_speed` returns for comparisons) is read with its recomputed, failing certificate; the
//! structural checks above still apply to it.

use crate::error::{Error, Result};
use crate::motion::certificate::certify;
use crate::motion::{Plan, Sample};
use crate::planar::arm::Arm;
use crate::planar::kinematics::forward_kinematics;
use crate::planar::path::Path;
use crate::scenario::{PlannerKind, Scenario, TaskSpec};
use crate::spatial::arm_spec::rotation_angle_between;
use crate::spatial::{AxisField, Seam3, SpatialArm};
use crate::task::ToolAxisTask;
use nalgebra::{Rotation3, Vector3};

/// Relative tolerance of s = v t and of the path's ends (as the certificate's).
const ARC_TOLERANCE: f64 = 1e-9;
/// Largest distance of the written hand from the path, and of the forward kinematics of q from the
/// written hand (m); the certificate's path tolerance.
const HAND_TOLERANCE: f64 = 1e-7;
/// Largest difference between the written hand orientation and the sum of the joint angles (rad).
const ANGLE_TOLERANCE: f64 = 1e-9;
/// Most whole turns between the written eta and the sum of the joint angles.
const MAX_TURNS: f64 = 1e4;

impl Plan {
    /// Reads a plan written by [`Plan::to_json_string`], re-checks it (see the module
    /// documentation) and recomputes its certificate.
    pub fn from_json_str(text: &str, source_name: &str) -> Result<Plan> {
        let plan: Plan = crate::scenario::parse_json(text, source_name)?;
        plan.recheck()
    }

    /// Reads a plan file.
    pub fn from_file(path: impl AsRef<std::path::Path>) -> Result<Plan> {
        let path = path.as_ref();
        let text = crate::error::read_text_file(path)?;
        Self::from_json_str(&text, &path.display().to_string())
    }

    /// The plan with its claims re-checked and its certificate recomputed.
    fn recheck(mut self) -> Result<Plan> {
        self.scenario.validate()?;
        if !(self.speed.is_finite() && self.speed > 0.0) {
            return Err(Error::invalid(
                "speed",
                self.speed,
                "must be a finite number above 0",
            ));
        }
        if self.samples.len() < 2 {
            return Err(Error::invalid(
                "samples",
                self.samples.len(),
                "a plan needs at least 2 samples",
            ));
        }
        self.planner.parse::<PlannerKind>()?;
        self.bound.recheck(self.speed)?;
        // The arm is loaded once, for the samples' size and the motion's check.
        let hand = WrittenHand::of(&self.scenario)?;
        check_samples(&self.samples, hand.dof())?;
        let names = hand.joint_names();
        if self.joint_names.is_empty() {
            self.joint_names = names;
        } else if self.joint_names != names {
            return Err(Error::invalid(
                "joint_names",
                format!("{:?}", self.joint_names),
                format!("must be the arm's joints, base to tool: {names:?}"),
            ));
        }
        self.check_motion(&hand)?;
        let claimed_ok = self.certificate.ok;
        let recomputed = certify(&self.scenario, self.speed, &self.samples);
        if claimed_ok && !recomputed.ok {
            return Err(Error::invalid(
                "certificate",
                "ok = true",
                format!(
                    "the file claims a certified plan, but its samples fail the certificate recomputed from them: {}",
                    first_failures(&recomputed.failures)
                ),
            ));
        }
        self.check_run(&recomputed)?;
        self.certificate = recomputed;
        Ok(self)
    }

    /// A motion from rest to rest names where its seam lies, as the certificate finds it; the
    /// seam alone names nothing.
    fn check_run(&self, recomputed: &crate::motion::certificate::Certificate) -> Result<()> {
        match (&self.run, recomputed.seam_interval) {
            (None, None) => Ok(()),
            (Some(run), Some(found)) => {
                let slack = ARC_TOLERANCE * (1.0 + run.duration.abs());
                if (0..2).all(|i| at_most((run.seam_interval[i] - found[i]).abs(), slack)) {
                    self.check_transfers(run, slack)
                } else {
                    Err(Error::invalid(
                        "run.seam_interval",
                        format!("[{}, {}]", run.seam_interval[0], run.seam_interval[1]),
                        format!(
                            "the samples run over the seam from t = {} to {} s",
                            found[0], found[1]
                        ),
                    ))
                }
            }
            (Some(_), None) => Err(Error::invalid(
                "run",
                "present",
                "a plan of the seam alone (scenario run.ends = \"seam\") has no run-in or run-out",
            )),
            (None, Some(_)) => Err(Error::invalid(
                "run",
                "absent",
                "a plan from rest to rest (scenario run.ends = \"rest\") names its seam interval",
            )),
        }
    }

    /// The transfers the plan names lie where its samples leave the path (docs/outputs.md).
    fn check_transfers(&self, run: &crate::motion::RunTimes, slack: f64) -> Result<()> {
        let on = crate::motion::certificate::on_path(&self.scenario, &self.samples);
        let (Some(first), Some(last)) = (self.samples.first(), self.samples.last()) else {
            return Ok(());
        };
        let t = |k: usize| self.samples.get(k).map_or(f64::NAN, |x| x.t);
        let found = [
            (
                "run.transfer_in",
                run.transfer_in,
                (on.start > 0).then(|| [first.t, t(on.start)]),
            ),
            (
                "run.transfer_out",
                run.transfer_out,
                (on.end < self.samples.len()).then(|| [t(on.end.wrapping_sub(1)), last.t]),
            ),
        ];
        for (field, named, found) in found {
            let agree = match (named, found) {
                (None, None) => true,
                (Some(a), Some(b)) => (0..2).all(|i| at_most((a[i] - b[i]).abs(), slack)),
                _ => false,
            };
            if !agree {
                let text = |x: Option<[f64; 2]>| x.map_or("none".to_string(), |[a, b]| format!("[{a}, {b}]"));
                return Err(Error::invalid(
                    field,
                    text(named),
                    format!("the samples hold the hand off the path over {}", text(found)),
                ));
            }
        }
        Ok(())
    }

    /// s = v t, the whole path covered, and the written hand where the path and the written q
    /// put it, with the written eta the redundancy of q: one check for a planar arm and a spatial
    /// one, which differ only in [`WrittenHand`].
    fn check_motion(&self, hand: &WrittenHand<'_>) -> Result<()> {
        let length = hand.length();
        let v = self.speed;
        let slack = ARC_TOLERANCE * (1.0 + length);
        // A motion from rest to rest runs at v only over the seam: the certificate checks its
        // timing and its ends.
        let at_rest = self.scenario.run.at_rest();
        // A transfer's samples follow no path: the certificate checks their motion.
        let on_path = crate::motion::certificate::on_path(&self.scenario, &self.samples);
        for (k, sample) in self.samples.iter().enumerate() {
            if at_rest {
                if on_path.contains(&k) {
                    hand.check(k, sample)?;
                }
                continue;
            }
            if !at_most((sample.s - v * sample.t).abs(), slack) {
                return Err(Error::invalid(
                    format!("samples[{k}].s"),
                    sample.s,
                    format!(
                        "must be v t = {} x {} = {} m at the plan's speed (the hand speed is constant)",
                        v,
                        sample.t,
                        v * sample.t
                    ),
                ));
            }
            hand.check(k, sample)?;
        }
        if at_rest {
            return Ok(());
        }
        let (first, last) = (&self.samples[0], &self.samples[self.samples.len() - 1]);
        if !(first.s.abs() <= slack && (last.s - length).abs() <= slack) {
            return Err(Error::invalid(
                "samples",
                format!("s = {} to {} m", first.s, last.s),
                format!("the samples must cover the whole path, s = 0 to {length} m"),
            ));
        }
        Ok(())
    }
}

/// What a sample's hand is checked against: a planar arm on its path, or a spatial arm on its
/// seam holding its tool axis or its whole tool frame.
enum WrittenHand<'a> {
    Planar {
        arm: &'a Arm,
        path: Path,
        /// A task without redundancy has no eta to check.
        redundant: bool,
    },
    Spatial(Box<SpatialHand>),
}

/// A spatial arm's seam and what its task holds of the tool frame.
struct SpatialHand {
    arm: SpatialArm,
    seam: Seam3,
    axis: AxisField,
    /// The roll of a full pose about the tool axis (the identity for a tool-axis task).
    roll: Rotation3<f64>,
    /// How eta is read off q: the tool's roll about its axis, or the eta joint's angle.
    eta: SpatialEta,
}

enum SpatialEta {
    Roll(Box<ToolAxisTask>),
    Joint(usize),
}

impl<'a> WrittenHand<'a> {
    fn of(scenario: &'a Scenario) -> Result<Self> {
        let Some(urdf) = scenario.arm.urdf() else {
            let arm = scenario.planar_arm("a plan file's check")?;
            return Ok(WrittenHand::Planar {
                arm,
                path: scenario.build_path()?,
                redundant: arm.dof() > scenario.task.dimension(),
            });
        };
        let seam = scenario.build_seam()?;
        let arm = urdf.load()?;
        let axis = scenario.task.axis_field(&seam)?;
        let (roll, eta) = match scenario.task {
            TaskSpec::ToolAxis { .. } => (
                Rotation3::identity(),
                SpatialEta::Roll(Box::new(ToolAxisTask::with_axis(
                    arm.clone(),
                    seam.clone(),
                    axis.clone(),
                )?)),
            ),
            TaskSpec::FullPose { roll, eta_joint, .. } => (
                Rotation3::from_axis_angle(&Vector3::z_axis(), roll),
                SpatialEta::Joint(eta_joint.saturating_sub(1)),
            ),
            _ => {
                return Err(Error::invalid(
                    "task.kind",
                    scenario.task.name(),
                    "a spatial arm holds tool_axis or full_pose",
                ));
            }
        };
        Ok(WrittenHand::Spatial(Box::new(SpatialHand {
            arm,
            seam,
            axis,
            roll,
            eta,
        })))
    }

    fn dof(&self) -> usize {
        match self {
            WrittenHand::Planar { arm, .. } => arm.dof(),
            WrittenHand::Spatial(hand) => hand.arm.dof(),
        }
    }

    fn joint_names(&self) -> Vec<String> {
        match self {
            WrittenHand::Planar { arm, .. } => crate::motion::planar_joint_names(arm.dof()),
            WrittenHand::Spatial(hand) => hand.arm.joint_names(),
        }
    }

    fn length(&self) -> f64 {
        match self {
            WrittenHand::Planar { path, .. } => path.length(),
            WrittenHand::Spatial(hand) => hand.seam.length(),
        }
    }

    /// Sample `k`'s hand on the path, where its q puts the hand, and its eta.
    fn check(&self, k: usize, sample: &Sample) -> Result<()> {
        match self {
            WrittenHand::Planar { arm, path, redundant } => check_planar(arm, path, *redundant, k, sample),
            WrittenHand::Spatial(hand) => hand.check(k, sample),
        }
    }
}

fn check_planar(arm: &Arm, path: &Path, redundant: bool, k: usize, sample: &Sample) -> Result<()> {
    let point = crate::motion::certificate::planar_point(path, sample.s).position;
    let written = ((sample.x - point.x).powi(2) + (sample.y - point.y).powi(2)).sqrt();
    if !at_most(written, HAND_TOLERANCE) {
        return Err(Error::invalid(
            format!("samples[{k}].x"),
            format!("({}, {})", sample.x, sample.y),
            format!(
                "the hand must be on the path at s = {} m, at ({}, {}) (off by {written:.3e} m)",
                sample.s, point.x, point.y
            ),
        ));
    }
    // eta is the absolute angle of link 3 (docs/design.md, "The seam": the hand orientation of
    // the paper's arm), up to whole turns.
    let orientation: f64 = sample.q.iter().take(3).sum();
    if redundant && !same_angle_up_to_turns(sample.eta, orientation, ANGLE_TOLERANCE) {
        return Err(Error::invalid(
            format!("samples[{k}].eta"),
            sample.eta,
            format!(
                "must be the redundancy of q, the angle of link 3 q1 + q2 + q3 = {orientation} rad (up to whole turns)"
            ),
        ));
    }
    let hand = forward_kinematics(arm, &sample.q);
    let reached = ((hand[0] - sample.x).powi(2) + (hand[1] - sample.y).powi(2)).sqrt();
    if !at_most(reached, HAND_TOLERANCE) {
        return Err(Error::invalid(
            format!("samples[{k}].q"),
            format!("{:?}", sample.q),
            format!(
                "these joint angles put the hand at ({}, {}), {reached:.3e} m from the written hand",
                hand[0], hand[1]
            ),
        ));
    }
    Ok(())
}

impl SpatialHand {
    /// The written tool point (x, y, z) on the seam, where the written q puts the tool with the
    /// task's axis or frame held, and the written eta the redundancy of q.
    fn check(&self, k: usize, sample: &Sample) -> Result<()> {
        let Some(z) = sample.z else {
            return Err(Error::invalid(
                format!("samples[{k}].z"),
                "(missing)",
                "a spatial plan writes the tool point's z",
            ));
        };
        let written = Vector3::new(sample.x, sample.y, z);
        let point = self.seam.at(sample.s).position;
        let off = (written - point).norm();
        if !at_most(off, HAND_TOLERANCE) {
            return Err(Error::invalid(
                format!("samples[{k}].x"),
                format!("({}, {}, {z})", sample.x, sample.y),
                format!(
                    "the tool point must be on the seam at s = {} m, at ({}, {}, {}) (off by {off:.3e} m)",
                    sample.s, point.x, point.y, point.z
                ),
            ));
        }
        let pose = self.arm.tool_pose(&sample.q)?;
        let held = self.axis.frame(sample.s) * self.roll;
        let reached = (pose.translation.vector - written).norm();
        let tilt = match self.eta {
            // A tool-axis task holds the axis only; a full pose the whole frame.
            SpatialEta::Roll(_) => (pose.rotation * Vector3::z())
                .cross(&(held * Vector3::z()))
                .norm(),
            SpatialEta::Joint(_) => rotation_angle_between(&pose.rotation.to_rotation_matrix(), &held),
        };
        if !at_most(reached, HAND_TOLERANCE) || !at_most(tilt, ANGLE_TOLERANCE.max(HAND_TOLERANCE)) {
            return Err(Error::invalid(
                format!("samples[{k}].q"),
                format!("{:?}", sample.q),
                format!(
                    "these joint angles put the tool {reached:.3e} m from the written tool point with its axis {tilt:.3e} rad off the task's"
                ),
            ));
        }
        let redundancy = match &self.eta {
            SpatialEta::Roll(task) => task.roll_at(&sample.q, sample.s)?,
            SpatialEta::Joint(j) => sample.q.get(*j).copied().unwrap_or(f64::NAN),
        };
        if !same_angle_up_to_turns(sample.eta, redundancy, ANGLE_TOLERANCE.max(1e-7)) {
            return Err(Error::invalid(
                format!("samples[{k}].eta"),
                sample.eta,
                format!(
                    "must be the redundancy of q (the tool's roll, or the eta joint's angle), {redundancy} rad (up to whole turns)"
                ),
            ));
        }
        Ok(())
    }
}

/// `eta` and `target` are the same angle to `tolerance` up to whole turns, of which there are at
/// most MAX_TURNS: beyond them the turns cannot be told apart at ANGLE_TOLERANCE in f64.
fn same_angle_up_to_turns(eta: f64, target: f64, tolerance: f64) -> bool {
    let turn = std::f64::consts::TAU;
    let gap = eta - target;
    let off = gap - turn * (gap / turn).round();
    at_most(off.abs(), tolerance) && at_most(gap.abs(), MAX_TURNS * turn)
}

/// The first few failures, and how many more there are.
pub fn first_failures(failures: &[String]) -> String {
    const SHOWN: usize = 3;
    let mut text = failures
        .iter()
        .take(SHOWN)
        .cloned()
        .collect::<Vec<_>>()
        .join("; ");
    if failures.len() > SHOWN {
        text.push_str(&format!("; and {} more", failures.len() - SHOWN));
    }
    text
}

/// Checks written samples: finite scalars, one finite value per joint in q, qd, qdd and tau, and
/// times that never decrease.
pub(crate) fn check_samples(samples: &[Sample], n: usize) -> Result<()> {
    let mut previous_t = f64::NEG_INFINITY;
    for (k, s) in samples.iter().enumerate() {
        for (name, value) in [
            ("t", s.t),
            ("s", s.s),
            ("x", s.x),
            ("y", s.y),
            ("eta", s.eta),
            ("rv", s.rv),
            ("ra", s.ra),
        ] {
            if !value.is_finite() {
                return Err(Error::invalid(
                    format!("samples[{k}].{name}"),
                    value,
                    "must be finite",
                ));
            }
        }
        for (name, col) in [("q", &s.q), ("qd", &s.qd), ("qdd", &s.qdd), ("tau", &s.tau)] {
            if col.len() != n {
                return Err(Error::invalid(
                    format!("samples[{k}].{name}"),
                    col.len(),
                    format!("must have one value per joint ({n})"),
                ));
            }
            if let Some(bad) = col.iter().find(|x| !x.is_finite()) {
                return Err(Error::invalid(
                    format!("samples[{k}].{name}"),
                    bad,
                    "must be finite",
                ));
            }
        }
        if !at_most(previous_t, s.t) {
            return Err(Error::invalid(
                format!("samples[{k}].t"),
                s.t,
                format!("times must never decrease (previous {previous_t})"),
            ));
        }
        previous_t = s.t;
    }
    Ok(())
}

/// `value <= limit`, false for NaN.
fn at_most(value: f64, limit: f64) -> bool {
    value <= limit
}
