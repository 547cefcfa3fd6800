//! Kinematics of the planar chain: forward kinematics and Jacobians for any n, and the
//! three-link specifics the planners use (closed-form IK, the null-space vector U, the
//! pseudo-inverse and the geometric derivatives along a path).

use nalgebra::{Matrix2x3, Matrix3, Matrix3x2, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::planar::arm::Arm;

/// Position of the hand (tip of the last link).
pub fn forward_kinematics(arm: &Arm, q: &[f64]) -> [f64; 2] {
    let mut theta = 0.0;
    let mut p = [0.0, 0.0];
    for (link, qi) in arm.links.iter().zip(q) {
        theta += qi;
        p[0] += link.length * theta.cos();
        p[1] += link.length * theta.sin();
    }
    p
}

/// Joint positions from the base (0, 0) to the hand: n + 1 points.
pub fn joint_positions(arm: &Arm, q: &[f64]) -> Vec<[f64; 2]> {
    let mut theta = 0.0;
    let mut p = [0.0, 0.0];
    let mut out = vec![p];
    for (link, qi) in arm.links.iter().zip(q) {
        theta += qi;
        p[0] += link.length * theta.cos();
        p[1] += link.length * theta.sin();
        out.push(p);
    }
    out
}

/// The 2 x n hand Jacobian, returned as (row x, row y).
pub fn jacobian(arm: &Arm, q: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let n = arm.dof();
    let mut jx = vec![0.0; n];
    let mut jy = vec![0.0; n];
    let mut theta = 0.0;
    for (i, (link, qi)) in arm.links.iter().zip(q).enumerate() {
        theta += qi;
        let (s, c) = theta.sin_cos();
        // Link i moves with every joint j <= i.
        for j in 0..=i {
            jx[j] -= link.length * s;
            jy[j] += link.length * c;
        }
    }
    (jx, jy)
}

/// `Jdot(q, qd) * qd = -sum_i l_i w_i^2 (cos th_i, sin th_i)`, w_i the absolute link rate.
pub fn jdot_qd(arm: &Arm, q: &[f64], qd: &[f64]) -> [f64; 2] {
    let (mut theta, mut omega) = (0.0, 0.0);
    let mut a = [0.0, 0.0];
    for ((link, qi), qdi) in arm.links.iter().zip(q).zip(qd) {
        theta += qi;
        omega += qdi;
        a[0] -= link.length * omega * omega * theta.cos();
        a[1] -= link.length * omega * omega * theta.sin();
    }
    a
}

/// Which of the two closed-form IK solutions of the first two links is used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "lowercase")]
pub enum Elbow {
    /// q2 >= 0.
    Positive,
    /// q2 <= 0.
    Negative,
}

impl Elbow {
    /// +1 or -1.
    pub fn sign(self) -> f64 {
        match self {
            Elbow::Positive => 1.0,
            Elbow::Negative => -1.0,
        }
    }

    /// Both branches, positive first.
    pub const BOTH: [Elbow; 2] = [Elbow::Positive, Elbow::Negative];

    /// The name used in files and outputs: `positive` or `negative`.
    pub fn name(self) -> &'static str {
        match self {
            Elbow::Positive => "positive",
            Elbow::Negative => "negative",
        }
    }
}

impl std::fmt::Display for Elbow {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Elbow {
    type Err = crate::error::Error;
    fn from_str(s: &str) -> crate::error::Result<Self> {
        Elbow::BOTH
            .into_iter()
            .find(|e| e.name() == s)
            .ok_or_else(|| crate::error::Error::invalid("elbow", s, "must be positive or negative"))
    }
}

/// Unit directions (cos theta_i, sin theta_i) of three links.
pub type LinkDirections = [[f64; 2]; 3];

/// A three-link arm seen as fixed-size geometry, for the planners' hot loops.
#[derive(Debug, Clone, Copy)]
pub struct Arm3 {
    /// Link lengths.
    pub l: [f64; 3],
}

impl Arm3 {
    /// The geometry of a three-link arm; `None` for any other n.
    pub fn new(arm: &Arm) -> Option<Self> {
        (arm.dof() == 3).then(|| Arm3 {
            l: [arm.links[0].length, arm.links[1].length, arm.links[2].length],
        })
    }

    /// Closed-form IK from the hand position, the hand orientation eta = q1 + q2 + q3 and the
    /// elbow branch. `None` when the wrist is out of the first two links' reach.
    pub fn inverse_kinematics(&self, hand: Vector2<f64>, eta: f64, elbow: Elbow) -> Option<Vector3<f64>> {
        let (dirs, (sin_q2, cos_q2)) = self.inverse_kinematics_directions(hand, eta, elbow)?;
        let q1 = dirs[0][1].atan2(dirs[0][0]);
        let q2 = sin_q2.atan2(cos_q2);
        Some(Vector3::new(q1, q2, eta - q1 - q2))
    }

    /// The IK as link directions (cos theta_i, sin theta_i) and (sin q2, cos q2), without
    /// inverse trigonometric functions: the planners' inner loops need only these.
    ///
    /// With w the wrist, w = (l1 I + l2 R(q2)) e1, a scaled rotation of e1 by the angle whose
    /// cosine and sine are proportional to (l1 + l2 cos q2, l2 sin q2), so e1 follows by rotating
    /// w back.
    pub fn inverse_kinematics_directions(
        &self,
        hand: Vector2<f64>,
        eta: f64,
        elbow: Elbow,
    ) -> Option<(LinkDirections, (f64, f64))> {
        let [l1, l2, l3] = self.l;
        let (sin_eta, cos_eta) = eta.sin_cos();
        let wx = hand.x - l3 * cos_eta;
        let wy = hand.y - l3 * sin_eta;
        let w2 = wx * wx + wy * wy;
        let cos_q2 = (w2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
        if !(-1.0..=1.0).contains(&cos_q2) || w2 == 0.0 {
            return None;
        }
        let sin_q2 = elbow.sign() * (1.0 - cos_q2 * cos_q2).sqrt();
        let (a, b) = (l1 + l2 * cos_q2, l2 * sin_q2);
        let e1 = [(a * wx + b * wy) / w2, (a * wy - b * wx) / w2];
        let e2 = [cos_q2 * e1[0] - sin_q2 * e1[1], sin_q2 * e1[0] + cos_q2 * e1[1]];
        Some(([e1, e2, [cos_eta, sin_eta]], (sin_q2, cos_q2)))
    }

    /// Unit directions (cos theta_i, sin theta_i) of the three links.
    pub fn directions(&self, q: &Vector3<f64>) -> [[f64; 2]; 3] {
        let mut dirs = [[0.0; 2]; 3];
        crate::planar::dynamics::link_directions(q.as_slice(), &mut dirs);
        dirs
    }

    /// The 2 x 3 hand Jacobian.
    pub fn jacobian(&self, q: &Vector3<f64>) -> Matrix2x3<f64> {
        self.jacobian_from_directions(&self.directions(q))
    }

    /// The Jacobian from the link directions.
    pub fn jacobian_from_directions(&self, d: &[[f64; 2]; 3]) -> Matrix2x3<f64> {
        let [l1, l2, l3] = self.l;
        let (x3, y3) = (l3 * d[2][0], l3 * d[2][1]);
        let (x2, y2) = (l2 * d[1][0] + x3, l2 * d[1][1] + y3);
        let (x1, y1) = (l1 * d[0][0] + x2, l1 * d[0][1] + y2);
        Matrix2x3::new(-y1, -y2, -y3, x1, x2, x3)
    }

    /// Jdot(qd) * qd.
    pub fn jdot_qd(&self, q: &Vector3<f64>, qd: &Vector3<f64>) -> Vector2<f64> {
        self.jdot_qd_from_directions(&self.directions(q), qd)
    }

    /// Jdot(qd) * qd from the link directions.
    pub fn jdot_qd_from_directions(&self, d: &[[f64; 2]; 3], qd: &Vector3<f64>) -> Vector2<f64> {
        let w1 = qd[0];
        let w2 = w1 + qd[1];
        let w3 = w2 + qd[2];
        let [l1, l2, l3] = self.l;
        let (a1, a2, a3) = (l1 * w1 * w1, l2 * w2 * w2, l3 * w3 * w3);
        -Vector2::new(
            a1 * d[0][0] + a2 * d[1][0] + a3 * d[2][0],
            a1 * d[0][1] + a2 * d[1][1] + a3 * d[2][1],
        )
    }

    /// The hand position.
    pub fn forward(&self, q: &Vector3<f64>) -> Vector2<f64> {
        let d = self.directions(q);
        let [l1, l2, l3] = self.l;
        Vector2::new(
            l1 * d[0][0] + l2 * d[1][0] + l3 * d[2][0],
            l1 * d[0][1] + l2 * d[1][1] + l3 * d[2][1],
        )
    }
}

/// The unit vector spanning ker J, as the cross product of J's rows: a smooth function of q, so
/// its sign never flips along a motion (an SVD's would).
pub fn null_vector(j: &Matrix2x3<f64>) -> Vector3<f64> {
    let r0 = Vector3::new(j[(0, 0)], j[(0, 1)], j[(0, 2)]);
    let r1 = Vector3::new(j[(1, 0)], j[(1, 1)], j[(1, 2)]);
    r0.cross(&r1).normalize()
}

/// The Moore-Penrose pseudo-inverse J^T (J J^T)^-1 of a full-rank 2 x 3 Jacobian.
pub fn pseudo_inverse(j: &Matrix2x3<f64>) -> Option<Matrix3x2<f64>> {
    let jjt = j * j.transpose();
    jjt.try_inverse().map(|inv| j.transpose() * inv)
}

/// The augmented Jacobian A = [J; 1 1 1] that maps qd to (hand velocity, eta rate).
pub fn augmented_jacobian(j: &Matrix2x3<f64>) -> Matrix3<f64> {
    Matrix3::new(
        j[(0, 0)],
        j[(0, 1)],
        j[(0, 2)],
        j[(1, 0)],
        j[(1, 1)],
        j[(1, 2)],
        1.0,
        1.0,
        1.0,
    )
}
