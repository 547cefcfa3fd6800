//! The arm as the certificate models it, from the scenario alone: the planar chain or the
//! spatial one from URDF, what a spatial task holds of the tool, the planar model-error box, and
//! the model the export's writers use.

use super::{dot, ends, held_angle};
use crate::limits::JointLimits;
use crate::motion::sample::Sample;
use crate::planar::dynamics::inverse_dynamics;
use crate::planar::kinematics::{forward_kinematics, jacobian, jdot_qd};
use crate::scenario::{ArmSpec, Scenario, TaskSpec};

/// The arm as the certificate models it, written from the scenario alone: the planar chain and
/// its path, or the spatial chain from URDF and its 3D seam with the held tool axis.
// Built once per certification: the size of its variants does not matter.
#[allow(clippy::large_enum_variant)]
pub(super) enum CheckedArm {
    Planar {
        arm: crate::planar::arm::Arm,
        path: crate::planar::path::Path,
    },
    Spatial {
        arm: crate::spatial::SpatialArm,
        seam: crate::spatial::Seam3,
        hold: HeldTool,
        gravity: nalgebra::Vector3<f64>,
    },
}

/// What a spatial task holds of the tool frame besides its point, along the seam
/// ([`crate::spatial::AxisField`]: d(s), R(s) and their rates).
pub(super) enum HeldTool {
    /// The tool axis (z) along d(s); the roll about it free.
    Axis(crate::spatial::AxisField),
    /// The whole orientation R(s) Rz(roll).
    Orientation(crate::spatial::AxisField, nalgebra::Rotation3<f64>),
}

impl HeldTool {
    /// The angle (rad) between the tool frame `r` and what is held at s.
    pub(super) fn error(&self, r: &nalgebra::UnitQuaternion<f64>, s: f64) -> f64 {
        match self {
            HeldTool::Axis(axis) => (r * nalgebra::Vector3::z()).cross(&axis.at(s).axis).norm(),
            HeldTool::Orientation(axis, roll) => crate::spatial::arm_spec::rotation_angle_between(
                &r.to_rotation_matrix(),
                &(axis.frame(s) * roll),
            ),
        }
    }

    /// How far the tool's angular velocity `w` and acceleration `wd` at path speed `v` and
    /// acceleration `a` are from what the task allows at s: the axis must turn as d(s) does
    /// (d/dt d = w x d = d' v, and d'' v^2 + d' a = wd x d + w x d' v), and a held orientation as
    /// R(s) (w = omega v, wd = omega' v^2 + omega a).
    pub(super) fn forbidden(
        &self,
        at: &crate::spatial::AxisAt,
        w: &nalgebra::Vector3<f64>,
        wd: &nalgebra::Vector3<f64>,
        (v, a): (f64, f64),
    ) -> (f64, f64) {
        match self {
            HeldTool::Axis(_) => (
                (w.cross(&at.axis) - at.axis_rate * v).norm(),
                (wd.cross(&at.axis) + w.cross(&at.axis_rate) * v
                    - at.axis_accel * (v * v)
                    - at.axis_rate * a)
                    .norm(),
            ),
            HeldTool::Orientation(..) => (
                (w - at.omega * v).norm(),
                (wd - at.omega_rate * (v * v) - at.omega * a).norm(),
            ),
        }
    }

    pub(super) fn field(&self) -> &crate::spatial::AxisField {
        match self {
            HeldTool::Axis(axis) | HeldTool::Orientation(axis, _) => axis,
        }
    }
}

impl CheckedArm {
    pub(super) fn of(scenario: &Scenario) -> crate::error::Result<CheckedArm> {
        let urdf = match &scenario.arm {
            ArmSpec::Urdf(urdf) => urdf,
            ArmSpec::Planar(arm) => {
                return Ok(CheckedArm::Planar {
                    arm: arm.clone(),
                    path: scenario.build_path()?,
                });
            }
        };
        let seam = scenario.build_seam()?;
        let hold = match scenario.task {
            TaskSpec::ToolAxis { .. } => HeldTool::Axis(scenario.task.axis_field(&seam)?),
            TaskSpec::FullPose { roll, .. } => HeldTool::Orientation(
                scenario.task.axis_field(&seam)?,
                nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::z_axis(), roll),
            ),
            _ => {
                return Err(crate::error::Error::invalid(
                    "task.kind",
                    scenario.task.name(),
                    "a spatial arm holds kind = \"tool_axis\" or \"full_pose\"",
                ));
            }
        };
        Ok(CheckedArm::Spatial {
            arm: urdf.load()?,
            seam,
            hold,
            gravity: nalgebra::Vector3::from(urdf.gravity),
        })
    }

    /// The limits of every joint as the scenario sets them (a spatial arm's speed limits when
    /// `velocity_limits`; it has no torque-rate limits).
    pub(super) fn limits(&self, scenario: &Scenario) -> Vec<JointLimits> {
        match self {
            CheckedArm::Planar { arm, .. } => arm.joint_limits(),
            CheckedArm::Spatial { arm, .. } => {
                arm.joint_limits(scenario.arm.urdf().is_some_and(|u| u.velocity_limits))
            }
        }
    }

    pub(super) fn length(&self) -> f64 {
        match self {
            CheckedArm::Planar { path, .. } => path.length(),
            CheckedArm::Spatial { seam, .. } => seam.length(),
        }
    }

    pub(super) fn torques(&self, q: &[f64], qd: &[f64], qdd: &[f64], tau: &mut [f64]) {
        match self {
            CheckedArm::Planar { arm, .. } => inverse_dynamics(arm, q, qd, qdd, tau),
            CheckedArm::Spatial { arm, gravity, .. } => match arm.rnea(q, qd, qdd, gravity) {
                Ok(t) => tau.copy_from_slice(t.as_slice()),
                Err(_) => tau.fill(f64::NAN),
            },
        }
    }

    /// How far the hand is from where the task puts it at arc length s: the distance to the
    /// path point (m), and for a held angle or tool axis the angle error (rad) times a length
    /// (the last link; 1 m for a tool axis).
    pub(super) fn pose_error(&self, task: &TaskSpec, s: f64, q: &[f64]) -> f64 {
        match self {
            CheckedArm::Planar { arm, path } => {
                let point = ends::planar_point(path, s);
                let hand = forward_kinematics(arm, q);
                let mut err =
                    ((hand[0] - point.position.x).powi(2) + (hand[1] - point.position.y).powi(2)).sqrt();
                if let Some((angle, _)) = held_angle(task, &point) {
                    let gap = q.iter().sum::<f64>() - angle;
                    let gap = gap - std::f64::consts::TAU * (gap / std::f64::consts::TAU).round();
                    err = err.max(gap.abs() * arm.links.last().map_or(0.0, |l| l.length));
                }
                err
            }
            CheckedArm::Spatial { arm, seam, hold, .. } => match arm.tool_pose(q) {
                Ok(pose) => {
                    let point = seam.at(s).position;
                    (pose.translation.vector - point)
                        .norm()
                        .max(hold.error(&pose.rotation, s))
                }
                Err(_) => f64::INFINITY,
            },
        }
    }

    /// The hand point of q (a planar arm's in its plane, z = 0); `None` where q has no tool frame.
    pub(super) fn hand(&self, q: &[f64]) -> Option<nalgebra::Vector3<f64>> {
        match self {
            CheckedArm::Planar { arm, .. } => {
                let hand = forward_kinematics(arm, q);
                Some(nalgebra::Vector3::new(hand[0], hand[1], 0.0))
            }
            CheckedArm::Spatial { arm, .. } => arm.tool_pose(q).ok().map(|p| p.translation.vector),
        }
    }

    /// The path point at arc length s (a planar path's in its plane, z = 0; beyond the ends on
    /// the tangent lines).
    pub(super) fn path_point(&self, s: f64) -> nalgebra::Vector3<f64> {
        match self {
            CheckedArm::Planar { path, .. } => {
                let p = ends::planar_point(path, s).position;
                nalgebra::Vector3::new(p.x, p.y, 0.0)
            }
            CheckedArm::Spatial { seam, .. } => seam.at(s).position,
        }
    }

    /// The angle (rad) between a written tool orientation and the tool frame of q: 0 when none
    /// is written, infinite when a planar arm writes one or q has no tool frame.
    pub(super) fn orientation_error(&self, q: &[f64], written: Option<&[f64; 4]>) -> f64 {
        let Some(written) = written else {
            return 0.0;
        };
        match self {
            CheckedArm::Planar { .. } => f64::INFINITY,
            CheckedArm::Spatial { arm, .. } => match arm.tool_quaternion(q, None) {
                Ok(fk) => crate::spatial::dynamics::quaternion_angle(&fk, written),
                Err(_) => f64::INFINITY,
            },
        }
    }

    /// The relative errors of the hand's velocity and acceleration against the path's at a
    /// sample (the left limit at a path joint when `left_limit`), at path speed `sd` and
    /// acceleration `sdd`, relative to the seam speed `speed`.
    pub(super) fn rate_error(
        &self,
        task: &TaskSpec,
        sample: &Sample,
        left_limit: bool,
        (sd, sdd): (f64, f64),
        speed: f64,
        rest: bool,
    ) -> f64 {
        let length = self.length();
        match self {
            CheckedArm::Planar { arm, path } => {
                let point = ends::planar_rate_point(path, sample.s, left_limit, rest);
                let last_link = arm.links.last().map_or(0.0, |l| l.length);
                let (jx, jy) = jacobian(arm, &sample.q);
                let vel = [dot(&jx, &sample.qd), dot(&jy, &sample.qd)];
                let jdqd = jdot_qd(arm, &sample.q, &sample.qd);
                let acc = [dot(&jx, &sample.qdd) + jdqd[0], dot(&jy, &sample.qdd) + jdqd[1]];
                let mut vel_err = ((vel[0] - point.tangent.x * sd).powi(2)
                    + (vel[1] - point.tangent.y * sd).powi(2))
                .sqrt()
                    / speed;
                let acc_scale = (speed * speed * (1.0 / length).max(point.curvature.norm())).max(sdd.abs());
                if let Some((_, rate)) = held_angle(task, &point) {
                    // The hand angle turns at its target's rate; the rate is constant on every
                    // piece, so the angle accelerates only with the path speed.
                    let turn = sample.qd.iter().sum::<f64>();
                    vel_err = vel_err.max((turn - rate * sd).abs() * last_link / speed);
                    let spin = sample.qdd.iter().sum::<f64>();
                    vel_err = vel_err.max((spin - rate * sdd).abs() * last_link / acc_scale);
                }
                let (ax, ay) = (
                    point.curvature.x * sd * sd + point.tangent.x * sdd,
                    point.curvature.y * sd * sd + point.tangent.y * sdd,
                );
                let acc_err = ((acc[0] - ax).powi(2) + (acc[1] - ay).powi(2)).sqrt() / acc_scale;
                vel_err.max(acc_err)
            }
            CheckedArm::Spatial { arm, seam, hold, .. } => {
                // A 3D seam is tangent-continuous and its tool axis turns at one rate along it,
                // so only the curvature can differ at a joint: the left limit is the previous
                // piece's end.
                // In a motion from rest to rest the seam's ends are joints too: the row before
                // the seam's first is on the run-in's line, the row after its last on the
                // run-out's (a continued seam is on them beyond its ends already).
                let tol = 1e-9 * (1.0 + length);
                let point = if rest
                    && ((left_limit && sample.s <= tol) || (!left_limit && sample.s >= length - tol))
                {
                    seam.tangent_line(sample.s)
                } else if left_limit {
                    seam.at_left(sample.s)
                } else {
                    seam.at(sample.s)
                };
                let held = hold.field().at(sample.s);
                let (Ok(j), Ok(jdqd)) = (arm.jacobian(&sample.q), arm.jdot_qd(&sample.q, &sample.qd)) else {
                    return f64::INFINITY;
                };
                let qd = nalgebra::DVector::from_column_slice(&sample.qd);
                let qdd = nalgebra::DVector::from_column_slice(&sample.qdd);
                let twist = &j * qd;
                let accel = &j * qdd + jdqd;
                let v = twist.fixed_rows::<3>(0).into_owned();
                let w = twist.fixed_rows::<3>(3).into_owned();
                let a = accel.fixed_rows::<3>(0).into_owned();
                let wd = accel.fixed_rows::<3>(3).into_owned();
                // A held tool axis turns as d(s) does (a fixed one only about itself), a held
                // orientation as R(s) (a fixed one not at all); a 1 m lever turns an angular
                // error into a hand error.
                let (turn_err, spin_err) = hold.forbidden(&held, &w, &wd, (sd, sdd));
                let vel_err = (v - point.tangent * sd).norm().max(turn_err) / speed;
                let acc_scale = (speed * speed * (1.0 / length).max(point.curvature.norm())).max(sdd.abs());
                let acc_err = (a - point.curvature * (sd * sd) - point.tangent * sdd)
                    .norm()
                    .max(spin_err)
                    / acc_scale;
                vel_err.max(acc_err)
            }
        }
    }
}

/// The worst case of a planar arm's torques over the scenario's model-error box, from RNEA
/// alone: the torques are linear in the base parameters, so RNEA of an arm whose only link with
/// inertia is link j with (m, c, I) = (1, 0, 0), (1, 1, -1) - (1, 0, 0) or (0, 0, 1) gives the
/// regressor columns of (m_j, m_j c_j, I_j + m_j c_j^2), and one with a unit point mass at the
/// hand the payload's. Shares nothing with the planners' regressor ([`crate::planar::robust`]).
pub(super) struct CheckedBox {
    /// One arm per parameter and, for a first moment, the mass arm it is taken from.
    columns: Vec<(crate::planar::arm::Arm, Option<usize>)>,
    bx: crate::planar::robust::ParameterBox,
}

impl CheckedBox {
    pub(super) fn of(
        arm: &crate::planar::arm::Arm,
        error: &crate::planar::robust::ModelError,
    ) -> crate::error::Result<CheckedBox> {
        let bx = crate::planar::robust::ParameterBox::of_arm(arm, error)?;
        let mut empty = arm.clone();
        for link in &mut empty.links {
            (link.mass, link.com, link.inertia) = (0.0, 0.0, 0.0);
        }
        let with = |j: usize, m: f64, c: f64, i: f64| {
            let mut a = empty.clone();
            (a.links[j].mass, a.links[j].com, a.links[j].inertia) = (m, c, i);
            a
        };
        let mut columns = Vec::new();
        for j in 0..arm.dof() {
            columns.push((with(j, 1.0, 0.0, 0.0), None));
            columns.push((with(j, 1.0, 1.0, -1.0), Some(3 * j)));
            columns.push((with(j, 0.0, 0.0, 1.0), None));
        }
        if bx.has_payload(arm) {
            let last = arm.dof() - 1;
            columns.push((with(last, 1.0, arm.links[last].length, 0.0), None));
        }
        Ok(CheckedBox { columns, bx })
    }

    /// Per joint, the lowest and highest torque over the box at (q, qd, qdd).
    pub(super) fn ranges(&self, q: &[f64], qd: &[f64], qdd: &[f64]) -> Vec<(f64, f64)> {
        let n = q.len();
        let mut raw: Vec<Vec<f64>> = Vec::with_capacity(self.columns.len());
        for (arm, _) in &self.columns {
            let mut tau = vec![0.0; n];
            inverse_dynamics(arm, q, qd, qdd, &mut tau);
            raw.push(tau);
        }
        let mut center = vec![0.0; n];
        let mut deviation = vec![0.0; n];
        for (k, (_, base)) in self.columns.iter().enumerate() {
            for i in 0..n {
                let y = raw[k][i] - base.map_or(0.0, |b| raw[b][i]);
                center[i] += y * self.bx.center[k];
                deviation[i] += y.abs() * self.bx.half_width[k];
            }
        }
        center
            .iter()
            .zip(&deviation)
            .map(|(c, d)| (c - d, c + d))
            .collect()
    }
}

/// The certificate's model of a scenario's arm, for writers that need the torques and tool frame
/// of a joint state it will check (`redplan export`).
pub struct CheckedModel(CheckedArm);

impl std::fmt::Debug for CheckedModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self.0 {
            CheckedArm::Planar { .. } => "CheckedModel(planar)",
            CheckedArm::Spatial { .. } => "CheckedModel(spatial)",
        })
    }
}

impl CheckedModel {
    /// The model of `scenario`'s arm.
    pub fn of(scenario: &Scenario) -> crate::error::Result<CheckedModel> {
        CheckedArm::of(scenario).map(CheckedModel)
    }

    /// Inverse dynamics (RNEA, with gravity) at (q, qd, qdd); NaN where q has no tool frame.
    pub fn torques(&self, q: &[f64], qd: &[f64], qdd: &[f64]) -> Vec<f64> {
        let mut tau = vec![0.0; q.len()];
        self.0.torques(q, qd, qdd, &mut tau);
        tau
    }

    /// The hand (tool) point at q, z = 0 for a planar arm; `None` where q has no tool frame.
    pub fn hand(&self, q: &[f64]) -> Option<[f64; 3]> {
        self.0.hand(q).map(|p| [p.x, p.y, p.z])
    }

    /// The tool frame's orientation at q, [x, y, z, w] with its sign nearest `previous`; `None`
    /// for a planar arm.
    pub fn tool_orientation(&self, q: &[f64], previous: Option<&[f64; 4]>) -> Option<[f64; 4]> {
        match &self.0 {
            CheckedArm::Planar { .. } => None,
            CheckedArm::Spatial { arm, .. } => arm.tool_quaternion(q, previous).ok(),
        }
    }
}
