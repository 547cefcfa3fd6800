//! The three-link arm on a path: joint states from the hand's place on the path and the
//! redundancy (hand orientation eta and its rates).
//!
//! With the hand held on the path, one scalar is free: eta = q1 + q2 + q3. The augmented Jacobian
//! A = [J; 1 1 1] maps qd to (hand velocity, eta rate), so
//! `qd = A^-1 [f' v; eta_dot]` and `qdd = A^-1 [f'' v^2 - Jdot qd; eta_ddot]`.

use nalgebra::{Matrix2x3, Matrix3, Matrix3x2, Vector2, Vector3};

use crate::kinematics::{Arm3, Elbow, augmented_jacobian, null_vector, pseudo_inverse};
use crate::path::PathPoint;

/// Position, velocity and acceleration of the joints, with the Jacobian quantities they came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointState {
    /// Joint angles.
    pub q: Vector3<f64>,
    /// Joint rates.
    pub qd: Vector3<f64>,
    /// Joint accelerations.
    pub qdd: Vector3<f64>,
    /// Hand Jacobian at q.
    pub jacobian: Matrix2x3<f64>,
    /// Unit null-space vector U at q.
    pub null: Vector3<f64>,
}

impl JointState {
    /// The redundant velocity Rv = U^T qd.
    pub fn rv(&self) -> f64 {
        self.null.dot(&self.qd)
    }

    /// The redundant acceleration Ra = U^T qdd.
    pub fn ra(&self) -> f64 {
        self.null.dot(&self.qdd)
    }
}

/// The configuration and Jacobians at one point of the path, before any rates are chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Joint angles.
    pub q: Vector3<f64>,
    /// Hand Jacobian.
    pub jacobian: Matrix2x3<f64>,
    /// A^-1, A = [J; 1 1 1].
    pub a_inv: Matrix3<f64>,
    /// Unit null-space vector U.
    pub null: Vector3<f64>,
}

impl Pose {
    /// IK at the path point with orientation eta; `None` out of reach or at a singularity.
    pub fn new(arm: &Arm3, point: &PathPoint, eta: f64, elbow: Elbow) -> Option<Pose> {
        let q = arm.inverse_kinematics(point.position, eta, elbow)?;
        let jacobian = arm.jacobian(&q);
        let a_inv = augmented_jacobian(&jacobian).try_inverse()?;
        Some(Pose {
            q,
            jacobian,
            a_inv,
            null: null_vector(&jacobian),
        })
    }

    /// The pseudo-inverse J+ (for the paper's decomposition and the pseudo-inverse controller).
    pub fn pseudo_inverse(&self) -> Option<Matrix3x2<f64>> {
        pseudo_inverse(&self.jacobian)
    }

    /// Joint rates for hand velocity `hand_velocity` and orientation rate `eta_dot`.
    pub fn joint_rates(&self, hand_velocity: Vector2<f64>, eta_dot: f64) -> Vector3<f64> {
        self.a_inv * Vector3::new(hand_velocity.x, hand_velocity.y, eta_dot)
    }

    /// Joint accelerations for hand acceleration `hand_acceleration`, rates `qd` and orientation
    /// acceleration `eta_ddot`.
    pub fn joint_accelerations(
        &self,
        arm: &Arm3,
        hand_acceleration: Vector2<f64>,
        qd: &Vector3<f64>,
        eta_ddot: f64,
    ) -> Vector3<f64> {
        let rhs = hand_acceleration - arm.jdot_qd(&self.q, qd);
        self.a_inv * Vector3::new(rhs.x, rhs.y, eta_ddot)
    }

    /// The full joint state at hand speed `v` (constant along the path).
    pub fn joint_state(
        &self,
        arm: &Arm3,
        point: &PathPoint,
        v: f64,
        eta_dot: f64,
        eta_ddot: f64,
    ) -> JointState {
        let qd = self.joint_rates(point.tangent * v, eta_dot);
        let qdd = self.joint_accelerations(arm, point.curvature * (v * v), &qd, eta_ddot);
        JointState {
            q: self.q,
            qd,
            qdd,
            jacobian: self.jacobian,
            null: self.null,
        }
    }
}
