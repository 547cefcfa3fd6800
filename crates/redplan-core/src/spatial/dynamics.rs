//! Rigid-body dynamics of a [`SpatialArm`]: RNEA, the mass matrix, the tool pose, the geometric
//! Jacobian and Jdot*qd. Everything is in the base link's frame (the world frame); the Jacobian's
//! rows are the tool point's linear velocity, then the angular velocity (Pinocchio's
//! LOCAL_WORLD_ALIGNED convention for the tool frame).

use nalgebra::{DMatrix, DVector, Isometry3, Matrix6xX, Vector3, Vector6};

use super::model::SpatialArm;
use crate::error::{Error, Result};

impl SpatialArm {
    fn check(&self, field: &str, values: &[f64]) -> Result<()> {
        if values.len() != self.joints.len() {
            return Err(Error::invalid(
                field,
                values.len(),
                format!("must have one value per joint ({})", self.joints.len()),
            ));
        }
        match values.iter().position(|v| !v.is_finite()) {
            Some(i) => Err(Error::invalid(
                format!("{field}[{i}]"),
                values[i],
                "must be a finite number",
            )),
            None => Ok(()),
        }
    }

    /// T_{i-1,i}(q_i) for every joint.
    fn local_transforms(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        self.joints
            .iter()
            .zip(q)
            .map(|(j, &qi)| j.transform(qi))
            .collect()
    }

    /// The frames of the joints (= their child links) in the base frame, base to tool.
    pub fn joint_frames(&self, q: &[f64]) -> Result<Vec<Isometry3<f64>>> {
        self.check("q", q)?;
        Ok(self.world_frames(q))
    }

    fn world_frames(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        let mut frame = Isometry3::identity();
        self.local_transforms(q)
            .into_iter()
            .map(|t| {
                frame *= t;
                frame
            })
            .collect()
    }

    /// The tool frame in the base frame.
    pub fn tool_pose(&self, q: &[f64]) -> Result<Isometry3<f64>> {
        self.check("q", q)?;
        Ok(self.tool_pose_unchecked(q))
    }

    /// The tool frame's orientation as a unit quaternion [x, y, z, w] (ROS's order), the sign
    /// nearest `previous` (continuity along a motion), else with w >= 0.
    pub fn tool_quaternion(&self, q: &[f64], previous: Option<&[f64; 4]>) -> Result<[f64; 4]> {
        let c = self.tool_pose(q)?.rotation.coords;
        let mut xyzw = [c.x, c.y, c.z, c.w];
        let flip = match previous {
            Some(p) => p.iter().zip(&xyzw).map(|(a, b)| a * b).sum::<f64>() < 0.0,
            None => xyzw[3] < 0.0,
        };
        if flip {
            xyzw.iter_mut().for_each(|v| *v = -*v);
        }
        Ok(xyzw)
    }

    fn tool_pose_unchecked(&self, q: &[f64]) -> Isometry3<f64> {
        let last = self
            .world_frames(q)
            .last()
            .copied()
            .unwrap_or_else(Isometry3::identity);
        last * self.tool
    }

    /// Joint torques tau = M(q) qdd + h(q, qd) + g(q) by the recursive Newton-Euler algorithm;
    /// `gravity` is the gravitational acceleration in the base frame (m/s^2, e.g. (0, 0, -9.81)).
    pub fn rnea(&self, q: &[f64], qd: &[f64], qdd: &[f64], gravity: &Vector3<f64>) -> Result<DVector<f64>> {
        self.check("q", q)?;
        self.check("qd", qd)?;
        self.check("qdd", qdd)?;
        if let Some(v) = gravity.iter().find(|v| !v.is_finite()) {
            return Err(Error::invalid("gravity", v, "must be finite numbers"));
        }
        Ok(self.rnea_unchecked(q, qd, qdd, gravity))
    }

    pub(crate) fn rnea_unchecked(
        &self,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        gravity: &Vector3<f64>,
    ) -> DVector<f64> {
        let n = self.joints.len();
        let local = self.local_transforms(q);
        // Forward: angular velocity and acceleration, linear acceleration of the origin, all in
        // the joint's own frame; gravity enters as an upward acceleration of the base.
        let mut w = Vector3::zeros();
        let mut wd = Vector3::zeros();
        let mut a = -gravity;
        let mut force = Vec::with_capacity(n);
        let mut moment = Vec::with_capacity(n);
        for (i, joint) in self.joints.iter().enumerate() {
            let r = &local[i].rotation;
            let p = local[i].translation.vector;
            let z = joint.axis.into_inner();
            a = r.inverse_transform_vector(&(a + wd.cross(&p) + w.cross(&w.cross(&p))));
            let w_parent = r.inverse_transform_vector(&w);
            w = w_parent + z * qd[i];
            wd = r.inverse_transform_vector(&wd) + z * qdd[i] + w_parent.cross(&(z * qd[i]));
            let body = &joint.body;
            let c = body.com;
            let a_com = a + wd.cross(&c) + w.cross(&w.cross(&c));
            force.push(a_com * body.mass);
            moment.push(body.inertia * wd + w.cross(&(body.inertia * w)));
        }
        // Backward: force and moment (about the joint origin) that joint i transmits to body i.
        let mut tau = DVector::zeros(n);
        let mut f = Vector3::zeros();
        let mut m = Vector3::zeros();
        for i in (0..n).rev() {
            let (f_child, m_child) = if i + 1 < n {
                let r = &local[i + 1].rotation;
                let p = local[i + 1].translation.vector;
                let fc = r.transform_vector(&f);
                (fc, r.transform_vector(&m) + p.cross(&fc))
            } else {
                (Vector3::zeros(), Vector3::zeros())
            };
            let c = self.joints[i].body.com;
            f = force[i] + f_child;
            m = moment[i] + c.cross(&force[i]) + m_child;
            tau[i] = m.dot(&self.joints[i].axis);
        }
        tau
    }

    /// The joint-space mass matrix M(q) (n x n, symmetric positive definite), column j being the
    /// torques of unit acceleration of joint j at rest without gravity.
    pub fn mass_matrix(&self, q: &[f64]) -> Result<DMatrix<f64>> {
        self.check("q", q)?;
        let n = self.joints.len();
        let zero = vec![0.0; n];
        let mut out = DMatrix::zeros(n, n);
        for j in 0..n {
            let mut e = vec![0.0; n];
            e[j] = 1.0;
            out.set_column(j, &self.rnea_unchecked(q, &zero, &e, &Vector3::zeros()));
        }
        // Exactly symmetric (the two halves agree to rounding).
        let sym = (&out + out.transpose()) * 0.5;
        Ok(sym)
    }

    /// The geometric Jacobian of the tool frame (6 x n): rows 0..3 the tool point's velocity,
    /// rows 3..6 the angular velocity, both in the base frame.
    pub fn jacobian(&self, q: &[f64]) -> Result<Matrix6xX<f64>> {
        self.check("q", q)?;
        let frames = self.world_frames(q);
        let tool = frames.last().copied().unwrap_or_else(Isometry3::identity) * self.tool;
        let p_tool = tool.translation.vector;
        let mut jac = Matrix6xX::zeros(self.joints.len());
        for (i, (frame, joint)) in frames.iter().zip(&self.joints).enumerate() {
            let z = frame.rotation * joint.axis.into_inner();
            let lin = z.cross(&(p_tool - frame.translation.vector));
            jac.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
            jac.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
        }
        Ok(jac)
    }

    /// Jdot(q, qd) qd: the tool point's acceleration and the angular acceleration (base frame)
    /// when qdd = 0.
    pub fn jdot_qd(&self, q: &[f64], qd: &[f64]) -> Result<Vector6<f64>> {
        self.check("q", q)?;
        self.check("qd", qd)?;
        let frames = self.world_frames(q);
        let mut w = Vector3::zeros();
        let mut wd = Vector3::zeros();
        let mut a = Vector3::zeros();
        let mut origin = Vector3::zeros();
        for ((frame, joint), &v) in frames.iter().zip(&self.joints).zip(qd) {
            let p = frame.translation.vector;
            let r = p - origin;
            a += wd.cross(&r) + w.cross(&w.cross(&r));
            let z = frame.rotation * joint.axis.into_inner();
            wd += w.cross(&(z * v));
            w += z * v;
            origin = p;
        }
        let tool = frames.last().copied().unwrap_or_else(Isometry3::identity) * self.tool;
        let r = tool.translation.vector - origin;
        a += wd.cross(&r) + w.cross(&w.cross(&r));
        Ok(Vector6::new(a.x, a.y, a.z, wd.x, wd.y, wd.z))
    }
}

/// The angle (rad) of the rotation between two unit quaternions [x, y, z, w], whatever their
/// signs: 4 atan2(|a - b|, |a + b|) with b on a's side, accurate near zero (unlike acos). NaN for
/// non-finite input.
pub fn quaternion_angle(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    let side = if a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>() < 0.0 {
        -1.0
    } else {
        1.0
    };
    let norm = |f: &dyn Fn(f64, f64) -> f64| {
        a.iter()
            .zip(b)
            .map(|(x, y)| f(*x, side * y).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    4.0 * norm(&|x, y| x - y).atan2(norm(&|x, y| x + y))
}
