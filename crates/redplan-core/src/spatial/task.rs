//! A 6-axis arm holding its tool point on a 3D seam with the tool axis (the tool frame's z axis)
//! along a fixed direction d, the rotation about the tool axis free: the welding and dispensing
//! case (docs/design.md sect. 8, task (b)).
//!
//! The redundancy eta is that roll. With R0 a fixed frame whose z column is d, the pose family is
//! T(s, eta) = (f(s), R0 Rz(eta)); the 6 equations tool_pose(q) = T(s, eta) and the square 6 x 6
//! geometric Jacobian J give, exactly (no finite differences):
//!
//! - qd  = J^-1 [f'(s) v; d eta_dot]
//! - qdd = J^-1 ([f''(s) v^2; d eta_ddot] - Jdot qd)   (v constant, d fixed so w_dot = d eta_ddot)
//!
//! and the geometric forms with v = 1 and eta' = d eta / ds. The unit null vector of the 5-row
//! task Jacobian (tool point and tool axis) is U = J^-1 [0; d], normalised.
//!
//! [`ToolAxisTask`] solves and tracks; [`ToolAxisSeamTask`] puts it on the planners' seam
//! ([`crate::task::ArmTask`]) with an atlas of solutions over (s, eta) built once by continuation
//! from a seed configuration, so that every query starts Newton next to the seed's branch.

use nalgebra::{
    DVector, Isometry3, Matrix3, Matrix6, Rotation3, Translation3, Unit, UnitQuaternion, Vector3, Vector6,
};

use std::f64::consts::{PI, TAU};

use super::model::SpatialArm;
use super::seam::Seam3;
use crate::error::{Error, Result};
use crate::kinematics::Elbow;
use crate::path::PathPoint;
use crate::task::{ArmTask, JointLimits, Joints, Pose};

/// Newton stops when the position error (m) plus the rotation error (rad) is below this.
pub const IK_TOLERANCE: f64 = 1e-12;

/// The task: arm, seam and tool-axis direction.
#[derive(Debug, Clone)]
pub struct ToolAxisTask {
    arm: SpatialArm,
    seam: Seam3,
    axis: Unit<Vector3<f64>>,
    /// R0: columns e1, e2, d.
    reference: Rotation3<f64>,
}

fn to6(m: &nalgebra::Matrix6xX<f64>) -> Matrix6<f64> {
    Matrix6::from_fn(|i, j| m[(i, j)])
}

impl ToolAxisTask {
    /// The arm (6 joints), the seam and the unit tool-axis direction `axis` (base frame);
    /// `field` names the axis in errors.
    pub fn new(arm: SpatialArm, seam: Seam3, axis: [f64; 3], field: &str) -> Result<Self> {
        if arm.dof() != 6 {
            return Err(Error::Unsupported {
                what: format!(
                    "the tool-axis task needs an arm with 6 joints; '{}' from '{}' to '{}' has {}",
                    arm.name(),
                    arm.base_link(),
                    arm.tool_link(),
                    arm.dof()
                ),
            });
        }
        if let Some(v) = axis.iter().find(|v| !v.is_finite()) {
            return Err(Error::invalid(field, v, "must be finite numbers"));
        }
        let d = Vector3::from(axis);
        let norm = d.norm();
        if (norm - 1.0).abs() > 1e-9 {
            return Err(Error::invalid(
                field,
                format!("{axis:?}"),
                format!("must be a unit vector (its length is {norm:.12})"),
            ));
        }
        let d = Unit::new_normalize(d);
        // e1: the base x axis (or y when d is nearly along x) made perpendicular to d.
        let pick = if d.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let e1 = (pick - d.into_inner() * pick.dot(&d)).normalize();
        let e2 = d.cross(&e1);
        let reference = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[e1, e2, d.into_inner()]));
        Ok(ToolAxisTask {
            arm,
            seam,
            axis: d,
            reference,
        })
    }

    /// The arm.
    pub fn arm(&self) -> &SpatialArm {
        &self.arm
    }

    /// The seam.
    pub fn seam(&self) -> &Seam3 {
        &self.seam
    }

    /// The target tool frame T(s, eta).
    pub fn target(&self, s: f64, eta: f64) -> Isometry3<f64> {
        let p = self.seam.at(s).position;
        let r = self.reference * Rotation3::from_axis_angle(&Vector3::z_axis(), eta);
        Isometry3::from_parts(Translation3::from(p), UnitQuaternion::from_rotation_matrix(&r))
    }

    /// The roll psi(q) of the tool frame about the tool axis, measured from R0 (rad, in
    /// (-pi, pi]); meaningful where the tool axis is along d.
    pub fn roll(&self, q: &[f64]) -> Result<f64> {
        let pose = self.arm.tool_pose(q)?;
        let x = pose.rotation * Vector3::x();
        let local = self.reference.inverse() * x;
        Ok(local.y.atan2(local.x))
    }

    /// The error (position; rotation vector, base frame) from the tool pose at q to T(s, eta).
    fn residual(&self, q: &[f64], target: &Isometry3<f64>) -> Result<Vector6<f64>> {
        let pose = self.arm.tool_pose(q)?;
        let dp = target.translation.vector - pose.translation.vector;
        let dr = (target.rotation * pose.rotation.inverse()).scaled_axis();
        Ok(Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z))
    }

    /// Damped Newton from `guess` to a q with tool_pose(q) = T(s, eta); `None` when it does not
    /// converge (out of reach, singular, or too far from the guess).
    pub fn solve(&self, s: f64, eta: f64, guess: &[f64]) -> Result<Option<DVector<f64>>> {
        let target = self.target(s, eta);
        let mut q = DVector::from_column_slice(guess);
        let mut e = self.residual(q.as_slice(), &target)?;
        for _ in 0..100 {
            let err = e.fixed_rows::<3>(0).norm() + e.fixed_rows::<3>(3).norm();
            if err < IK_TOLERANCE {
                return Ok(Some(q));
            }
            let j = to6(&self.arm.jacobian(q.as_slice())?);
            // Levenberg-Marquardt damping that vanishes near the solution.
            let lambda2 = (1e-3 * err).powi(2);
            let jt = j.transpose();
            let Some(step) = (j * jt + Matrix6::identity() * lambda2)
                .lu()
                .solve(&e)
                .map(|y| jt * y)
            else {
                return Ok(None);
            };
            let mut scale = 1.0f64.min(0.5 / step.amax().max(1e-300));
            let mut improved = false;
            for _ in 0..30 {
                let trial = &q + DVector::from_iterator(6, step.iter().map(|x| x * scale));
                let e_trial = self.residual(trial.as_slice(), &target)?;
                let err_trial = e_trial.fixed_rows::<3>(0).norm() + e_trial.fixed_rows::<3>(3).norm();
                if err_trial < err {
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
        let err = e.fixed_rows::<3>(0).norm() + e.fixed_rows::<3>(3).norm();
        Ok((err < IK_TOLERANCE * 1e3).then_some(q))
    }

    /// Continuation along the points (s_k, eta_k) from a configuration `seed` near the first:
    /// each solution starts from the previous one, and a step that fails or jumps (a joint moves
    /// more than `max_jump` rad) is halved until it succeeds, so the branch of the seed is kept.
    pub fn track(&self, points: &[(f64, f64)], seed: &[f64], max_jump: f64) -> Result<Vec<DVector<f64>>> {
        let mut out: Vec<DVector<f64>> = Vec::with_capacity(points.len());
        let Some(&(s0, eta0)) = points.first() else {
            return Ok(out);
        };
        let first = self.solve(s0, eta0, seed)?.ok_or_else(|| {
            Error::invalid(
                "seed",
                format!("{seed:?}"),
                format!("Newton does not reach the seam at s = {s0} m, eta = {eta0} rad from it"),
            )
        })?;
        out.push(first);
        let mut prev = (s0, eta0);
        for &(s, eta) in &points[1..] {
            let mut q = out[out.len() - 1].clone();
            let mut at = prev;
            let mut step = 1.0f64;
            while at != (s, eta) {
                let t = step.min(1.0);
                let next = (at.0 + (s - at.0) * t, at.1 + (eta - at.1) * t);
                let solved = self.solve(next.0, next.1, q.as_slice())?;
                match solved {
                    Some(qn) if (&qn - &q).amax() <= max_jump => {
                        q = qn;
                        at = if t >= 1.0 { (s, eta) } else { next };
                        step = (step * 2.0).min(1.0);
                    }
                    _ => {
                        step *= 0.5;
                        if step < 1e-6 {
                            return Err(Error::invalid(
                                "seam",
                                format!("s = {}, eta = {}", next.0, next.1),
                                "the arm cannot follow the seam here on the branch it started on \
                                 (out of reach or at a singularity)",
                            ));
                        }
                    }
                }
            }
            out.push(q);
            prev = (s, eta);
        }
        Ok(out)
    }

    fn square_jacobian(&self, q: &[f64]) -> Result<nalgebra::LU<f64, nalgebra::U6, nalgebra::U6>> {
        let lu = to6(&self.arm.jacobian(q)?).lu();
        if lu.is_invertible() {
            Ok(lu)
        } else {
            Err(Error::invalid(
                "q",
                format!("{q:?}"),
                "is a singular configuration of the arm",
            ))
        }
    }

    fn solve6(
        &self,
        lu: &nalgebra::LU<f64, nalgebra::U6, nalgebra::U6>,
        rhs: &Vector6<f64>,
        q: &[f64],
    ) -> Result<DVector<f64>> {
        lu.solve(rhs)
            .map(|x| DVector::from_column_slice(x.as_slice()))
            .ok_or_else(|| Error::invalid("q", format!("{q:?}"), "is a singular configuration of the arm"))
    }

    /// qd = J^-1 [f'(s) v; d eta_dot] at a solution q of the pose at s.
    pub fn joint_rates(&self, q: &[f64], s: f64, v: f64, eta_dot: f64) -> Result<DVector<f64>> {
        let lu = self.square_jacobian(q)?;
        let t = self.seam.at(s).tangent * v;
        let w = self.axis.into_inner() * eta_dot;
        self.solve6(&lu, &Vector6::new(t.x, t.y, t.z, w.x, w.y, w.z), q)
    }

    /// qdd = J^-1 ([f''(s) v^2; d eta_ddot] - Jdot qd) at constant hand speed v.
    pub fn joint_accelerations(
        &self,
        q: &[f64],
        qd: &[f64],
        s: f64,
        v: f64,
        eta_ddot: f64,
    ) -> Result<DVector<f64>> {
        let lu = self.square_jacobian(q)?;
        let k = self.seam.at(s).curvature * (v * v);
        let w = self.axis.into_inner() * eta_ddot;
        let rhs = Vector6::new(k.x, k.y, k.z, w.x, w.y, w.z) - self.arm.jdot_qd(q, qd)?;
        self.solve6(&lu, &rhs, q)
    }

    /// The unit null vector U of the 5-row task Jacobian (tool point and tool axis): the joint
    /// motion that only rolls the tool about its axis, positive with eta.
    pub fn null_vector(&self, q: &[f64]) -> Result<DVector<f64>> {
        let lu = self.square_jacobian(q)?;
        let d = self.axis.into_inner();
        let u = self.solve6(&lu, &Vector6::new(0.0, 0.0, 0.0, d.x, d.y, d.z), q)?;
        let n = u.norm();
        Ok(u / n)
    }
}

/// What a [`ToolAxisSeamTask`] pose keeps: J^-1 at q.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpatialCache {
    /// Inverse of the square geometric Jacobian of the tool frame.
    pub j_inv: Matrix6<f64>,
    /// The arc length the pose was solved at (the seam's tangent and curvature are taken there).
    pub s: f64,
}

/// Arc-length spacing (m) and bounds of the atlas's path nodes, and its redundancy nodes over
/// [-pi, pi).
const ATLAS_SPACING: f64 = 2e-3;
const ATLAS_MIN_NODES: usize = 17;
const ATLAS_MAX_NODES: usize = 513;
const ATLAS_ETA_NODES: usize = 96;
/// Largest joint motion (rad) between neighbouring atlas nodes or from a node to a query: more
/// means Newton left the branch.
const MAX_JUMP: f64 = 0.5;

/// The tool-axis task on the planners' seam ([`ArmTask`]): one branch, the one of the seed
/// configuration, found for every (s, eta) by Newton from the nearest node of an atlas built once
/// by continuation along s and eta from the seed.
///
/// The task ignores the planar `PathPoint` the seam passes: its own 3D seam gives the point,
/// tangent and curvature at s (on a tangent-continuous seam only the curvature differs between
/// the two sides of a joint; `at(s)` takes the later piece).
#[derive(Debug, Clone)]
pub struct ToolAxisSeamTask {
    task: ToolAxisTask,
    gravity: Vector3<f64>,
    limits: Vec<JointLimits>,
    s_nodes: usize,
    /// Row-major s x eta.
    atlas: Vec<Option<Joints<6>>>,
}

fn joints6(q: &DVector<f64>) -> Joints<6> {
    Joints::<6>::from_iterator(q.iter().copied())
}

impl ToolAxisSeamTask {
    /// The task with gravity `gravity` (base frame, m/s^2), the arm's torque limits (+-effort)
    /// and, when `velocity_limits`, its speed limits; the branch is that of `seed`, a
    /// configuration near the seam's start.
    pub fn new(
        task: ToolAxisTask,
        seed: &[f64],
        gravity: Vector3<f64>,
        velocity_limits: bool,
    ) -> Result<Self> {
        if let Some(v) = gravity.iter().find(|v| !v.is_finite()) {
            return Err(Error::invalid("gravity", v, "must be finite numbers"));
        }
        let limits = task
            .arm
            .joints()
            .iter()
            .map(|j| JointLimits {
                torque_min: -j.effort,
                torque_max: j.effort,
                velocity_max: (velocity_limits && j.velocity.is_finite()).then_some(j.velocity),
            })
            .collect();
        let length = task.seam.length();
        let s_nodes = ((length / ATLAS_SPACING).ceil() as usize + 1).clamp(ATLAS_MIN_NODES, ATLAS_MAX_NODES);
        let mut out = ToolAxisSeamTask {
            task,
            gravity,
            limits,
            s_nodes,
            atlas: vec![None; s_nodes * ATLAS_ETA_NODES],
        };
        out.build_atlas(seed)?;
        Ok(out)
    }

    /// The underlying task.
    pub fn task(&self) -> &ToolAxisTask {
        &self.task
    }

    fn s_of(&self, i: usize) -> f64 {
        self.task.seam.length() * i as f64 / (self.s_nodes - 1) as f64
    }

    fn eta_of(j: usize) -> f64 {
        -PI + TAU * j as f64 / ATLAS_ETA_NODES as f64
    }

    /// Newton from `from` to (s, eta), through intermediate targets when a direct step fails or
    /// jumps (continuation); `None` when no path of small steps gets there.
    fn continue_to(
        &self,
        from: (f64, f64),
        q: &DVector<f64>,
        to: (f64, f64),
    ) -> Result<Option<DVector<f64>>> {
        Ok(self
            .task
            .track(&[from, to], q.as_slice(), MAX_JUMP)
            .ok()
            .and_then(|mut qs| qs.pop()))
    }

    fn build_atlas(&mut self, seed: &[f64]) -> Result<()> {
        let eta_seed = self.task.roll(seed)?;
        let first = self.task.solve(0.0, eta_seed, seed)?.ok_or_else(|| {
            Error::invalid(
                "seed",
                format!("{seed:?}"),
                "Newton does not reach the seam's start with the tool axis along the commanded direction from this configuration",
            )
        })?;
        let ne = ATLAS_ETA_NODES;
        // Row s = 0: from the seed's roll up to pi and down to -pi. The cut, where one joint has
        // turned a whole turn more on one side than on the other, is at eta = +-pi.
        let j0 = ((((eta_seed + PI) / TAU) * ne as f64).round() as usize).min(ne - 1);
        self.atlas[j0] = self
            .continue_to((0.0, eta_seed), &first, (0.0, Self::eta_of(j0)))?
            .map(|q| joints6(&q));
        let upward: Vec<(usize, usize)> = (j0 + 1..ne).map(|j| (j - 1, j)).collect();
        let downward: Vec<(usize, usize)> = (0..j0).rev().map(|j| (j + 1, j)).collect();
        for sweep in [upward, downward] {
            for (prev, j) in sweep {
                let Some(q) = self.atlas[prev] else { break };
                let from = DVector::from_column_slice(q.as_slice());
                let found = self.continue_to((0.0, Self::eta_of(prev)), &from, (0.0, Self::eta_of(j)))?;
                self.atlas[j] = found.map(|q| joints6(&q));
            }
        }
        // Along s for every eta.
        for i in 1..self.s_nodes {
            let (s_prev, s) = (self.s_of(i - 1), self.s_of(i));
            for j in 0..ne {
                let eta = Self::eta_of(j);
                let mut found = None;
                if let Some(q) = self.atlas[(i - 1) * ne + j] {
                    let from = DVector::from_column_slice(q.as_slice());
                    found = self.continue_to((s_prev, eta), &from, (s, eta))?;
                }
                if found.is_none()
                    && j > 0
                    && let Some(q) = self.atlas[i * ne + j - 1]
                {
                    let from = DVector::from_column_slice(q.as_slice());
                    found = self.continue_to((s, Self::eta_of(j - 1)), &from, (s, eta))?;
                }
                self.atlas[i * ne + j] = found.map(|q| joints6(&q));
            }
        }
        Ok(())
    }

    fn pose_from(&self, s: f64, q: Joints<6>) -> Option<Pose<6, SpatialCache>> {
        let j = to6(&self.task.arm.jacobian(q.as_slice()).ok()?);
        let j_inv = j.try_inverse()?;
        let d = self.task.axis.into_inner();
        let column = j_inv * Vector6::new(0.0, 0.0, 0.0, d.x, d.y, d.z);
        let norm = column.norm();
        if !(norm.is_finite() && norm > 0.0) {
            return None;
        }
        Some(Pose {
            q,
            null: column / norm,
            eta_column: column,
            cache: SpatialCache { j_inv, s },
        })
    }

    /// The atlas nodes near (s, eta), nearest first.
    fn seeds(&self, s: f64, eta: f64) -> impl Iterator<Item = Joints<6>> + '_ {
        let ne = ATLAS_ETA_NODES as i64;
        let length = self.task.seam.length().max(f64::MIN_POSITIVE);
        let i = ((s / length) * (self.s_nodes - 1) as f64)
            .round()
            .clamp(0.0, (self.s_nodes - 1) as f64) as i64;
        let j = (((eta + PI) / TAU) * ne as f64).round() as i64;
        let s_nodes = self.s_nodes as i64;
        [
            (0, 0),
            (0, 1),
            (0, -1),
            (1, 0),
            (-1, 0),
            (1, 1),
            (-1, -1),
            (1, -1),
            (-1, 1),
        ]
        .into_iter()
        .filter_map(move |(di, dj)| {
            let ii = i + di;
            if !(0..s_nodes).contains(&ii) {
                return None;
            }
            let jj = (j + dj).rem_euclid(ne);
            self.atlas[(ii * ne + jj) as usize]
        })
    }
}

impl ArmTask<6> for ToolAxisSeamTask {
    type Cache = SpatialCache;

    fn limits(&self) -> &[JointLimits] {
        &self.limits
    }

    fn branches(&self) -> &[Elbow] {
        &[Elbow::Positive]
    }

    fn has_gravity(&self) -> bool {
        self.gravity != Vector3::zeros()
    }

    fn redundancy(&self) -> usize {
        1
    }

    fn pose(&self, s: f64, _point: &PathPoint, eta: f64, branch: Elbow) -> Option<Pose<6, SpatialCache>> {
        if branch != Elbow::Positive {
            return None;
        }
        // The atlas's eta is periodic; a node's roll may differ from eta by whole turns, so the
        // query is wrapped to the node's.
        let wrapped = eta - TAU * ((eta + PI) / TAU).floor();
        self.seeds(s, wrapped).find_map(|seed| {
            let q = self.task.solve(s, wrapped, seed.as_slice()).ok().flatten()?;
            let q = joints6(&q);
            if (q - seed).amax() > MAX_JUMP {
                return None;
            }
            self.pose_from(s, q)
        })
    }

    fn joint_rates(
        &self,
        pose: &Pose<6, SpatialCache>,
        point: &PathPoint,
        v: f64,
        eta_dot: f64,
    ) -> Joints<6> {
        let _ = point;
        let s = pose.cache.s;
        let t = self.task.seam.at(s).tangent * v;
        let w = self.task.axis.into_inner() * eta_dot;
        pose.cache.j_inv * Vector6::new(t.x, t.y, t.z, w.x, w.y, w.z)
    }

    fn joint_accelerations(
        &self,
        pose: &Pose<6, SpatialCache>,
        point: &PathPoint,
        v: f64,
        qd: &Joints<6>,
        eta_ddot: f64,
    ) -> Joints<6> {
        let _ = point;
        let s = pose.cache.s;
        let k = self.task.seam.at(s).curvature * (v * v);
        let w = self.task.axis.into_inner() * eta_ddot;
        let jdot_qd = self
            .task
            .arm
            .jdot_qd(pose.q.as_slice(), qd.as_slice())
            .unwrap_or_else(|_| Vector6::repeat(f64::NAN));
        pose.cache.j_inv * (Vector6::new(k.x, k.y, k.z, w.x, w.y, w.z) - jdot_qd)
    }

    fn torques(
        &self,
        pose: &Pose<6, SpatialCache>,
        qd: &Joints<6>,
        qdd: &Joints<6>,
        with_gravity: bool,
    ) -> Joints<6> {
        let g = if with_gravity {
            self.gravity
        } else {
            Vector3::zeros()
        };
        let tau = self
            .task
            .arm
            .rnea_unchecked(pose.q.as_slice(), qd.as_slice(), qdd.as_slice(), &g);
        Joints::<6>::from_iterator(tau.iter().copied())
    }
}
