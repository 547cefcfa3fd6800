//! A 6-axis arm holding its tool point on a 3D seam with the tool axis (the tool frame's z axis)
//! along a fixed direction d, the rotation about the tool axis free: the welding and dispensing
//! case (docs/spatial.md, "The tool-axis task (6 axes)").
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
//! When the axis follows the seam ([`AxisField`]: the seam plane's normal with a travel and a
//! work angle), d = d(s) and the roll is measured from a frame R(s) turning at omega(s) per unit
//! arc length, so T(s, eta) = (f(s), R(s) Rz(eta)) and
//!
//! - qd  = J^-1 [f' v; omega v + d eta_dot]
//! - qdd = J^-1 ([f'' v^2; omega' v^2 + d' v eta_dot + d eta_ddot] - Jdot qd)
//!
//! with eta_dot = d . (w - omega v), w the tool's angular velocity J_w qd (omega is across d
//! up to a twist that only shifts eta; docs/spatial.md).
//!
//! [`ToolAxisTask`] solves and tracks; [`ToolAxisSeamTask`] puts it on the planners' seam
//! ([`crate::task::ArmTask`]) with an atlas of solutions over (s, eta) built once by continuation
//! from a seed configuration, so that every query starts Newton next to the seed's branch.

use nalgebra::{DVector, Isometry3, Matrix6, Rotation3, Translation3, UnitQuaternion, Vector3, Vector6};

use crate::error::{Error, Result};
use crate::spatial::axis::AxisField;
use crate::spatial::model::SpatialArm;
use crate::spatial::seam::Seam3;
use crate::task::atlas::{AtlasGrid, Solve, continue_to, damped_newton};
use crate::task::spatial_seam::{IK_NEWTON, SeamSolver, SpatialSeamTask};
use crate::task::{Joints, Pose};

pub use crate::task::spatial_seam::IK_TOLERANCE;

/// The task: arm, seam and the tool axis along it.
#[derive(Debug, Clone)]
pub struct ToolAxisTask {
    arm: SpatialArm,
    seam: Seam3,
    /// d(s) and the frame R(s) (columns e1, e2, d) the roll is measured from.
    axis: AxisField,
}

fn to6(m: &nalgebra::Matrix6xX<f64>) -> Matrix6<f64> {
    Matrix6::from_fn(|i, j| m[(i, j)])
}

impl ToolAxisTask {
    /// The arm (6 joints), the seam and the unit tool-axis direction `axis` (base frame);
    /// `field` names the axis in errors.
    pub fn new(arm: SpatialArm, seam: Seam3, axis: [f64; 3], field: &str) -> Result<Self> {
        let axis = AxisField::fixed(axis, field)?;
        ToolAxisTask::with_axis(arm, seam, axis)
    }

    /// The arm (6 joints), the seam and the tool axis along it (fixed or from the seam's plane,
    /// [`AxisField::new`]).
    pub fn with_axis(arm: SpatialArm, seam: Seam3, axis: AxisField) -> Result<Self> {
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
        Ok(ToolAxisTask { arm, seam, axis })
    }

    /// The tool axis along the seam.
    pub fn axis(&self) -> &AxisField {
        &self.axis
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
        let r = self.axis.frame(s) * Rotation3::from_axis_angle(&Vector3::z_axis(), eta);
        Isometry3::from_parts(Translation3::from(p), UnitQuaternion::from_rotation_matrix(&r))
    }

    /// The roll psi(q) of the tool frame about the tool axis, measured from R(0) (rad, in
    /// (-pi, pi]); meaningful where the tool axis is along d(0).
    pub fn roll(&self, q: &[f64]) -> Result<f64> {
        self.roll_at(q, 0.0)
    }

    /// The roll of the tool frame about the tool axis measured from R(s) (rad, in (-pi, pi]);
    /// meaningful where the tool axis is along d(s).
    pub fn roll_at(&self, q: &[f64], s: f64) -> Result<f64> {
        let pose = self.arm.tool_pose(q)?;
        let x = pose.rotation * Vector3::x();
        let local = self.axis.frame(s).inverse() * x;
        Ok(local.y.atan2(local.x))
    }

    /// The error (position; rotation vector, base frame) from the tool pose at q to T(s, eta).
    fn residual(&self, q: &[f64], target: &Isometry3<f64>) -> Result<Vector6<f64>> {
        let pose = self.arm.tool_pose(q)?;
        let dp = target.translation.vector - pose.translation.vector;
        let dr = (target.rotation * pose.rotation.inverse()).scaled_axis();
        Ok(Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z))
    }

    /// Damped Newton ([`damped_newton`]) from `guess` to a q with tool_pose(q) = T(s, eta);
    /// `None` when it does not converge (out of reach, singular, or too far from the guess).
    pub fn solve(&self, s: f64, eta: f64, guess: &[f64]) -> Result<Option<DVector<f64>>> {
        self.arm.tool_pose(guess)?;
        let q = Solve::solve(self, s, eta, &joints6(guess));
        Ok(q.map(|q| DVector::from_column_slice(q.as_slice())))
    }

    fn error_to(&self, s: f64, eta: f64, q: &Joints<6>) -> Option<Vector6<f64>> {
        self.residual(q.as_slice(), &self.target(s, eta)).ok()
    }

    /// Continuation along the points (s_k, eta_k) from a configuration `seed` near the first
    /// ([`continue_to`] between consecutive points): the branch of the seed is kept.
    pub fn track(&self, points: &[(f64, f64)], seed: &[f64], max_jump: f64) -> Result<Vec<DVector<f64>>> {
        let mut out: Vec<DVector<f64>> = Vec::with_capacity(points.len());
        let Some(&(s0, eta0)) = points.first() else {
            return Ok(out);
        };
        let mut q = self
            .solve(s0, eta0, seed)?
            .map(|q| joints6(q.as_slice()))
            .ok_or_else(|| {
                Error::invalid(
                    "seed",
                    format!("{seed:?}"),
                    format!("Newton does not reach the seam at s = {s0} m, eta = {eta0} rad from it"),
                )
            })?;
        out.push(DVector::from_column_slice(q.as_slice()));
        for pair in points.windows(2) {
            q = continue_to(self, pair[0], &q, pair[1], max_jump).ok_or_else(|| {
                Error::invalid(
                    "seam",
                    format!("s = {}, eta = {}", pair[1].0, pair[1].1),
                    "the arm cannot follow the seam here on the branch it started on \
                     (out of reach or at a singularity)",
                )
            })?;
            out.push(DVector::from_column_slice(q.as_slice()));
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

    /// qd = J^-1 [f'(s) v; omega(s) v + d(s) eta_dot] at a solution q of the pose at s.
    pub fn joint_rates(&self, q: &[f64], s: f64, v: f64, eta_dot: f64) -> Result<DVector<f64>> {
        let lu = self.square_jacobian(q)?;
        self.solve6(&lu, &self.rates_rhs(s, v, eta_dot), q)
    }

    /// [f'(s) v; omega(s) v + d(s) eta_dot].
    fn rates_rhs(&self, s: f64, v: f64, eta_dot: f64) -> Vector6<f64> {
        let t = self.seam.at(s).tangent * v;
        let at = self.axis.at(s);
        let w = if self.axis.is_constant() {
            at.axis * eta_dot
        } else {
            at.omega * v + at.axis * eta_dot
        };
        Vector6::new(t.x, t.y, t.z, w.x, w.y, w.z)
    }

    /// [f''(s) v^2; omega' v^2 + d' v eta_dot + d eta_ddot] - Jdot qd, with eta_dot read off the
    /// tool's angular velocity `w` = J_w qd.
    fn accelerations_rhs(
        &self,
        s: f64,
        curvature: &Vector3<f64>,
        v: f64,
        w: &Vector3<f64>,
        eta_ddot: f64,
        jdot_qd: &Vector6<f64>,
    ) -> Vector6<f64> {
        let k = curvature * (v * v);
        let at = self.axis.at(s);
        let wd = if self.axis.is_constant() {
            at.axis * eta_ddot
        } else {
            let eta_dot = at.axis.dot(&(w - at.omega * v));
            at.omega_rate * (v * v) + at.axis_rate * (v * eta_dot) + at.axis * eta_ddot
        };
        Vector6::new(k.x, k.y, k.z, wd.x, wd.y, wd.z) - jdot_qd
    }

    /// qdd = J^-1 ([f''(s) v^2; omega' v^2 + d' v eta_dot + d eta_ddot] - Jdot qd) at constant
    /// hand speed v.
    pub fn joint_accelerations(
        &self,
        q: &[f64],
        qd: &[f64],
        s: f64,
        v: f64,
        eta_ddot: f64,
    ) -> Result<DVector<f64>> {
        let lu = self.square_jacobian(q)?;
        let j = to6(&self.arm.jacobian(q)?);
        let twist = j * Vector6::from_column_slice(qd);
        let w = twist.fixed_rows::<3>(3).into_owned();
        let curvature = self.seam.at(s).curvature;
        let rhs = self.accelerations_rhs(s, &curvature, v, &w, eta_ddot, &self.arm.jdot_qd(q, qd)?);
        self.solve6(&lu, &rhs, q)
    }

    /// The unit null vector U of the 5-row task Jacobian (tool point and tool axis) at the pose
    /// at s: the joint motion that only rolls the tool about its axis, positive with eta.
    pub fn null_vector(&self, q: &[f64], s: f64) -> Result<DVector<f64>> {
        let lu = self.square_jacobian(q)?;
        let d = self.axis.at(s).axis;
        let u = self.solve6(&lu, &Vector6::new(0.0, 0.0, 0.0, d.x, d.y, d.z), q)?;
        let n = u.norm();
        Ok(u / n)
    }
}

/// What a [`ToolAxisSeamTask`] pose keeps: J and J^-1 at q.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpatialCache {
    /// The square geometric Jacobian of the tool frame.
    pub j: Matrix6<f64>,
    /// Its inverse.
    pub j_inv: Matrix6<f64>,
    /// The arc length the pose was solved at (the seam's tangent and curvature are taken there).
    pub s: f64,
}

/// The tool-axis task on the planners' seam ([`crate::task::ArmTask`]): one branch, the one of
/// the seed configuration, found for every (s, eta) by Newton from the nearest node of an atlas
/// ([`crate::task::atlas::Atlas::from_seed`]) built once by continuation along s and eta from
/// the seed.
pub type ToolAxisSeamTask = SpatialSeamTask<ToolAxisTask, 6>;

fn joints6(q: &[f64]) -> Joints<6> {
    Joints::<6>::from_iterator(q.iter().copied())
}

impl Solve<6> for ToolAxisTask {
    fn solve(&self, s: f64, eta: f64, guess: &Joints<6>) -> Option<Joints<6>> {
        damped_newton(
            guess,
            &IK_NEWTON,
            |q| self.error_to(s, eta, q),
            |q| Some(to6(&self.arm.jacobian(q.as_slice()).ok()?)),
        )
    }
}

impl SeamSolver<6> for ToolAxisTask {
    type Cache = SpatialCache;

    const NO_START: &'static str = "Newton does not reach the seam's start with the tool axis along the commanded direction from this configuration";

    fn arm(&self) -> &SpatialArm {
        &self.arm
    }

    fn seam(&self) -> &Seam3 {
        &self.seam
    }

    fn seed_eta(&self, seed: &[f64]) -> Result<f64> {
        self.roll(seed)
    }

    /// eta is periodic over [-pi, pi); at the cut one joint has turned a whole turn more on one
    /// side than on the other (the same physical configuration).
    fn eta_range(&self, grid: AtlasGrid) -> AtlasGrid {
        grid
    }

    fn pose_from(&self, s: f64, q: Joints<6>) -> Option<Pose<6, SpatialCache>> {
        let j = to6(&self.arm.jacobian(q.as_slice()).ok()?);
        let j_inv = j.try_inverse()?;
        let d = self.axis.at(s).axis;
        let column = j_inv * Vector6::new(0.0, 0.0, 0.0, d.x, d.y, d.z);
        let norm = column.norm();
        if !(norm.is_finite() && norm > 0.0) {
            return None;
        }
        Some(Pose {
            q,
            null: column / norm,
            eta_column: column,
            cache: SpatialCache { j, j_inv, s },
        })
    }

    fn arc_length(&self, pose: &Pose<6, SpatialCache>) -> f64 {
        pose.cache.s
    }

    fn rates(&self, pose: &Pose<6, SpatialCache>, v: f64, eta_dot: f64) -> Joints<6> {
        pose.cache.j_inv * self.rates_rhs(pose.cache.s, v, eta_dot)
    }

    fn accelerations(
        &self,
        pose: &Pose<6, SpatialCache>,
        curvature: &Vector3<f64>,
        v: f64,
        qd: &Joints<6>,
        jdot_qd: &Vector6<f64>,
        eta_ddot: f64,
    ) -> Joints<6> {
        let w = (pose.cache.j * qd).fixed_rows::<3>(3).into_owned();
        pose.cache.j_inv * self.accelerations_rhs(pose.cache.s, curvature, v, &w, eta_ddot, jdot_qd)
    }
}
