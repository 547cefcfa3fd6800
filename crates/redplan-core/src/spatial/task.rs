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

use nalgebra::{
    DVector, Isometry3, Matrix3, Matrix6, Rotation3, Translation3, Unit, UnitQuaternion, Vector3, Vector6,
};

use super::model::SpatialArm;
use super::seam::Seam3;
use crate::error::{Error, Result};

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
