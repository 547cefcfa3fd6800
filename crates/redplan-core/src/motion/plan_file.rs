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
use crate::scenario::PlannerKind;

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
        if let Some(urdf) = self.scenario.arm.urdf() {
            let n = urdf.load()?.dof();
            check_samples(&self.samples, n)?;
            self.check_spatial_motion()?;
        } else {
            check_samples(&self.samples, self.scenario.arm.planar().map_or(0, Arm::dof))?;
            self.check_motion()?;
        }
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
        self.certificate = recomputed;
        Ok(self)
    }

    /// For a spatial arm: s = v t, the whole seam covered, the written tool point (x, y, z) on
    /// the seam and where the written q puts the tool, with the tool axis held and the written
    /// eta the tool's roll about it (up to whole turns).
    fn check_spatial_motion(&self) -> Result<()> {
        let seam = self.scenario.build_seam()?;
        let Some(urdf) = self.scenario.arm.urdf() else {
            return Ok(());
        };
        let arm = urdf.load()?;
        // What the task holds of the tool frame (R(s) times the roll of a full pose), and how
        // eta is read off q.
        let axis = self.scenario.task.axis_field(&seam)?;
        let (roll, roll_task, eta_joint) = match self.scenario.task {
            crate::scenario::TaskSpec::ToolAxis { .. } => (
                nalgebra::Rotation3::identity(),
                Some(crate::task::ToolAxisTask::with_axis(
                    arm.clone(),
                    seam.clone(),
                    axis.clone(),
                )?),
                None,
            ),
            crate::scenario::TaskSpec::FullPose { roll, eta_joint, .. } => (
                nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::z_axis(), roll),
                None,
                Some(eta_joint.saturating_sub(1)),
            ),
            _ => {
                return Err(Error::invalid(
                    "task.kind",
                    self.scenario.task.name(),
                    "a spatial arm holds tool_axis or full_pose",
                ));
            }
        };
        let length = seam.length();
        let v = self.speed;
        let slack = ARC_TOLERANCE * (1.0 + length);
        for (k, sample) in self.samples.iter().enumerate() {
            if !at_most((sample.s - v * sample.t).abs(), slack) {
                return Err(Error::invalid(
                    format!("samples[{k}].s"),
                    sample.s,
                    format!(
                        "must be v t = {} m at the plan's speed (the hand speed is constant)",
                        v * sample.t
                    ),
                ));
            }
            let Some(z) = sample.z else {
                return Err(Error::invalid(
                    format!("samples[{k}].z"),
                    "(missing)",
                    "a spatial plan writes the tool point's z",
                ));
            };
            let written = nalgebra::Vector3::new(sample.x, sample.y, z);
            let point = seam.at(sample.s).position;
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
            let pose = arm.tool_pose(&sample.q)?;
            let held = axis.frame(sample.s) * roll;
            let reached = (pose.translation.vector - written).norm();
            let tilt = if roll_task.is_some() {
                (pose.rotation * nalgebra::Vector3::z())
                    .cross(&(held * nalgebra::Vector3::z()))
                    .norm()
            } else {
                crate::spatial::arm_spec::rotation_angle_between(&pose.rotation.to_rotation_matrix(), &held)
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
            let roll = match (&roll_task, eta_joint) {
                (Some(task), _) => task.roll_at(&sample.q, sample.s)?,
                (None, Some(k)) => sample.q.get(k).copied().unwrap_or(f64::NAN),
                (None, None) => f64::NAN,
            };
            let turn = std::f64::consts::TAU;
            let gap = sample.eta - roll;
            let off = gap - turn * (gap / turn).round();
            if !at_most(off.abs(), ANGLE_TOLERANCE.max(1e-7)) || !at_most(gap.abs(), MAX_TURNS * turn) {
                return Err(Error::invalid(
                    format!("samples[{k}].eta"),
                    sample.eta,
                    format!(
                        "must be the redundancy of q (the tool's roll, or the eta joint's angle), {roll} rad (up to whole turns)"
                    ),
                ));
            }
        }
        let (first, last) = (&self.samples[0], &self.samples[self.samples.len() - 1]);
        if !(first.s.abs() <= slack && (last.s - length).abs() <= slack) {
            return Err(Error::invalid(
                "samples",
                format!("s = {} to {} m", first.s, last.s),
                format!("the samples must cover the whole seam, s = 0 to {length} m"),
            ));
        }
        Ok(())
    }

    /// s = v t, the whole path covered, and the hand on the path.
    fn check_motion(&self) -> Result<()> {
        let path = self.scenario.build_path()?;
        let length = path.length();
        let v = self.speed;
        let slack = ARC_TOLERANCE * (1.0 + length);
        let Some(arm) = self.scenario.arm.planar() else {
            return Ok(());
        };
        let redundant = arm.dof() > self.scenario.task.dimension();
        for (k, sample) in self.samples.iter().enumerate() {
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
            let point = path.at(sample.s).position;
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
            // the paper's arm), up to whole turns; a task without redundancy has none.
            let orientation: f64 = sample.q.iter().take(3).sum();
            let turn = std::f64::consts::TAU;
            let gap = sample.eta - orientation;
            let off = gap - turn * (gap / turn).round();
            // Beyond MAX_TURNS the whole turns cannot be told apart at ANGLE_TOLERANCE in f64.
            if redundant && (!at_most(off.abs(), ANGLE_TOLERANCE) || !at_most(gap.abs(), MAX_TURNS * turn)) {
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
