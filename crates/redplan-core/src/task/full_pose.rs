//! A 7-axis arm holding its tool's full pose on a 3D seam: the tool point on the seam and the
//! tool frame at a fixed orientation (docs/spatial.md, "The full-pose task (7 axes)"); the one joint left over
//! is the self-motion, parametrised by eta.
//!
//! **eta is the angle of a chosen joint** (`eta_joint`, e.g. the Panda's joint 3, the upper-arm
//! rotation that swings the elbow round the shoulder-wrist line). A joint angle is linear in q, so
//! its row of the augmented Jacobian is a constant unit row e_k^T and has no second-order term:
//! q'' stays exact with nothing but the tool's Jdot*qd. The arm angle (the angle of the
//! shoulder-elbow-wrist plane) is the other common choice; it is a nonlinear function of q whose
//! gradient and second derivative would have to be derived for every arm, and it is only defined
//! for arms with a spherical shoulder and wrist, which a URDF from a user need not have. The price
//! of a joint angle: where the self-motion does not move that joint (the null vector's k-th
//! component is 0), eta stops parametrising it and A below is singular; such poses are refused.
//!
//! With the constraint C(q, s, eta) = [p(q) - f(s); log(R* R(q)^T); q_k - eta] = 0 (R* the fixed
//! tool orientation) and A = [J; e_k^T] (J the 6 x 7 geometric Jacobian), exactly:
//!
//! - qd  = A^-1 [f'(s) v; 0; eta_dot]
//! - qdd = A^-1 ([f''(s) v^2; 0; eta_ddot] - [Jdot qd; 0])   (v constant, orientation fixed)
//!
//! When the tool axis follows the seam ([`AxisField`]), R*(s) = R(s) Rz(roll) turns at
//! omega(s) per unit arc length and the angular rows become omega v and omega' v^2 (less the
//! tool's Jdot qd).
//!
//! U = sign(det A) A^-1 e_7 / |A^-1 e_7|: the generalised cross product of J's rows,
//! normalised (docs/design.md, "The seam"), so it never flips while J keeps full rank.
//!
//! The pose is found by damped Newton on C = 0 from the nearest node of an atlas built once
//! by continuation along s and eta from a seed configuration: one branch, the seed's.

use nalgebra::{Isometry3, Matrix3, Rotation3, SMatrix, Translation3, UnitQuaternion, Vector3, Vector6};

use crate::angle::wrap_angle;
use crate::error::{Error, Result};
use crate::spatial::axis::AxisField;
use crate::spatial::model::{JointKind, SpatialArm};
use crate::spatial::seam::Seam3;
use crate::task::atlas::{AtlasGrid, Solve, damped_newton};
use crate::task::spatial_seam::{IK_NEWTON, SeamSolver, SpatialSeamTask};
use crate::task::{Joints, Pose};

/// The 7 x 7 augmented Jacobian and its inverse.
type Matrix7 = SMatrix<f64, 7, 7>;

/// The full-pose task: arm, seam, tool orientation and the joint whose angle is eta.
#[derive(Debug, Clone)]
pub struct FullPoseTask {
    arm: SpatialArm,
    seam: Seam3,
    /// The tool orientation at s = 0 (and everywhere when `axis` is constant).
    orientation: UnitQuaternion<f64>,
    /// The tool axis along the seam and its frame R(s); the tool frame is R(s) `roll`.
    axis: AxisField,
    roll: Rotation3<f64>,
    eta_joint: usize,
}

impl FullPoseTask {
    /// The arm (7 joints), the seam, the tool frame's fixed orientation in the base frame, and
    /// the index (0-based) of the joint whose angle is eta.
    pub fn new(arm: SpatialArm, seam: Seam3, orientation: Rotation3<f64>, eta_joint: usize) -> Result<Self> {
        let m = orientation.matrix();
        if m.iter().any(|v| !v.is_finite()) || (m.transpose() * m - Matrix3::identity()).amax() > 1e-9 {
            return Err(Error::invalid(
                "task.orientation",
                format!("{m:?}"),
                "must be a rotation matrix",
            ));
        }
        FullPoseTask::build(
            arm,
            seam,
            AxisField::constant(orientation),
            Rotation3::identity(),
            eta_joint,
        )
    }

    fn build(
        arm: SpatialArm,
        seam: Seam3,
        axis: AxisField,
        roll: Rotation3<f64>,
        eta_joint: usize,
    ) -> Result<Self> {
        if arm.dof() != 7 {
            return Err(Error::Unsupported {
                what: format!(
                    "the full-pose task needs an arm with 7 joints; '{}' from '{}' to '{}' has {}",
                    arm.name(),
                    arm.base_link(),
                    arm.tool_link(),
                    arm.dof()
                ),
            });
        }
        if eta_joint >= 7 {
            // The field counts from 1, this index from 0.
            return Err(crate::scenario::task::eta_joint_out_of_range(eta_joint + 1, &arm));
        }
        Ok(FullPoseTask {
            arm,
            seam,
            orientation: UnitQuaternion::from_rotation_matrix(&(axis.reference() * roll)),
            axis,
            roll,
            eta_joint,
        })
    }

    /// The tool axis (the tool frame's z axis) along the unit vector `axis`, turned by `roll`
    /// (rad) about it from the reference frame the tool-axis task uses ([`crate::spatial::axis::axis_frame`]); `field`
    /// names the axis in errors.
    pub fn with_tool_axis(
        arm: SpatialArm,
        seam: Seam3,
        axis: [f64; 3],
        roll: f64,
        eta_joint: usize,
        field: &str,
    ) -> Result<Self> {
        let axis = AxisField::fixed(axis, field)?;
        FullPoseTask::with_axis(arm, seam, axis, roll, eta_joint)
    }

    /// The tool axis along `axis` (fixed or from the seam's plane, [`AxisField::new`]), the tool
    /// frame R(s) Rz(`roll`) with R(s) the axis's frame.
    pub fn with_axis(
        arm: SpatialArm,
        seam: Seam3,
        axis: AxisField,
        roll: f64,
        eta_joint: usize,
    ) -> Result<Self> {
        if !roll.is_finite() {
            return Err(Error::invalid("task.roll", roll, "must be a finite number"));
        }
        let roll = Rotation3::from_axis_angle(&Vector3::z_axis(), roll);
        FullPoseTask::build(arm, seam, axis, roll, eta_joint)
    }

    /// The tool axis along the seam.
    pub fn axis(&self) -> &AxisField {
        &self.axis
    }

    /// The target tool orientation at arc length s.
    pub fn orientation(&self, s: f64) -> UnitQuaternion<f64> {
        if self.axis.is_constant() {
            self.orientation
        } else {
            UnitQuaternion::from_rotation_matrix(&(self.axis.frame(s) * self.roll))
        }
    }

    /// The arm.
    pub fn arm(&self) -> &SpatialArm {
        &self.arm
    }

    /// The seam.
    pub fn seam(&self) -> &Seam3 {
        &self.seam
    }

    /// The joint whose angle is eta (0-based).
    pub fn eta_joint(&self) -> usize {
        self.eta_joint
    }

    /// The target tool frame at arc length s.
    pub fn target(&self, s: f64) -> Isometry3<f64> {
        Isometry3::from_parts(Translation3::from(self.seam.at(s).position), self.orientation(s))
    }

    /// psi(q) - eta, as an angle difference when the joint turns without limits (its angle is
    /// then only defined up to whole turns).
    fn eta_error(&self, q: &Joints<7>, eta: f64) -> f64 {
        let d = eta - q[self.eta_joint];
        match self.arm.joints()[self.eta_joint].kind {
            JointKind::Continuous => wrap_angle(d),
            JointKind::Revolute => d,
        }
    }

    /// C with the sign "target minus current": position error, rotation vector (base frame),
    /// eta error.
    fn error(&self, s: f64, eta: f64, q: &Joints<7>) -> Option<Joints<7>> {
        let pose = self.arm.tool_pose(q.as_slice()).ok()?;
        let dp = self.seam.at(s).position - pose.translation.vector;
        let dr = (self.orientation(s) * pose.rotation.inverse()).scaled_axis();
        Some(Joints::<7>::from_column_slice(&[
            dp.x,
            dp.y,
            dp.z,
            dr.x,
            dr.y,
            dr.z,
            self.eta_error(q, eta),
        ]))
    }

    /// A = [J; e_k^T] at q.
    pub fn augmented_jacobian(&self, q: &Joints<7>) -> Result<Matrix7> {
        let j = self.arm.jacobian(q.as_slice())?;
        let mut a = Matrix7::zeros();
        a.fixed_view_mut::<6, 7>(0, 0).copy_from(&j);
        a[(6, self.eta_joint)] = 1.0;
        Ok(a)
    }

    /// How far the tool at q is from the target at s (position in m plus rotation in rad), and
    /// q_k - eta.
    pub fn pose_error(&self, q: &Joints<7>, s: f64, eta: f64) -> Result<(f64, f64)> {
        let e = self
            .error(s, eta, q)
            .ok_or_else(|| Error::invalid("q", format!("{q:?}"), "must be finite numbers"))?;
        Ok((
            e.fixed_rows::<3>(0).norm() + e.fixed_rows::<3>(3).norm(),
            e[6].abs(),
        ))
    }
}

impl Solve<7> for FullPoseTask {
    fn solve(&self, s: f64, eta: f64, guess: &Joints<7>) -> Option<Joints<7>> {
        damped_newton(
            guess,
            &IK_NEWTON,
            |q| self.error(s, eta, q),
            |q| self.augmented_jacobian(q).ok(),
        )
    }
}

/// What a [`FullPoseSeamTask`] pose keeps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FullPoseCache {
    /// A^-1, A = [J; e_k^T].
    pub a_inv: Matrix7,
    /// The arc length the pose was solved at (the seam's tangent and curvature are taken there).
    pub s: f64,
}

/// The full-pose task on the planners' seam ([`crate::task::ArmTask`]): one branch, the seed's,
/// each pose by Newton from the nearest node of an atlas over (s, eta). A pose outside a joint's
/// position limits is refused (the atlas itself is built without them, so that continuation can
/// pass round a region beyond a limit).
pub type FullPoseSeamTask = SpatialSeamTask<FullPoseTask, 7>;

fn task_rhs(linear: Vector3<f64>, angular: Vector3<f64>, jdot_qd: &Vector6<f64>, eta_term: f64) -> Joints<7> {
    Joints::<7>::from_column_slice(&[
        linear.x - jdot_qd[0],
        linear.y - jdot_qd[1],
        linear.z - jdot_qd[2],
        angular.x - jdot_qd[3],
        angular.y - jdot_qd[4],
        angular.z - jdot_qd[5],
        eta_term,
    ])
}

impl SeamSolver<7> for FullPoseTask {
    type Cache = FullPoseCache;

    const NO_START: &'static str =
        "Newton does not reach the seam's start at the task's tool orientation from this configuration";

    fn arm(&self) -> &SpatialArm {
        &self.arm
    }

    fn seam(&self) -> &Seam3 {
        &self.seam
    }

    fn seed_eta(&self, seed: &[f64]) -> Result<f64> {
        self.arm.tool_pose(seed)?;
        Ok(seed[self.eta_joint])
    }

    /// A joint with limits: eta over its range (within one turn); a continuous joint: eta
    /// periodic over [-pi, pi).
    fn eta_range(&self, grid: AtlasGrid) -> AtlasGrid {
        let joint = &self.arm.joints()[self.eta_joint];
        match joint.kind {
            JointKind::Revolute => grid.with_eta_range(
                joint.lower.max(-std::f64::consts::PI),
                joint.upper.min(std::f64::consts::PI),
            ),
            JointKind::Continuous => grid,
        }
    }

    fn pose_from(&self, s: f64, q: Joints<7>) -> Option<Pose<7, FullPoseCache>> {
        let a = self.augmented_jacobian(&q).ok()?;
        let lu = a.lu();
        let det = lu.determinant();
        let a_inv = lu.try_inverse()?;
        let column = a_inv.column(6).into_owned();
        let norm = column.norm();
        if !(norm.is_finite() && norm > 0.0 && det != 0.0) {
            return None;
        }
        Some(Pose {
            q,
            null: column * (det.signum() / norm),
            eta_column: column,
            cache: FullPoseCache { a_inv, s },
        })
    }

    fn arc_length(&self, pose: &Pose<7, FullPoseCache>) -> f64 {
        pose.cache.s
    }

    fn rates(&self, pose: &Pose<7, FullPoseCache>, v: f64, eta_dot: f64) -> Joints<7> {
        let t = self.seam.at(pose.cache.s).tangent * v;
        let w = self.axis.at(pose.cache.s).omega * v;
        pose.cache.a_inv * task_rhs(t, w, &Vector6::zeros(), eta_dot)
    }

    fn accelerations(
        &self,
        pose: &Pose<7, FullPoseCache>,
        curvature: &Vector3<f64>,
        v: f64,
        _qd: &Joints<7>,
        jdot_qd: &Vector6<f64>,
        eta_ddot: f64,
    ) -> Joints<7> {
        let k = curvature * (v * v);
        let wd = self.axis.at(pose.cache.s).omega_rate * (v * v);
        pose.cache.a_inv * task_rhs(k, wd, jdot_qd, eta_ddot)
    }
}
