//! The written samples of a motion: the only thing the certificate sees of a plan
//! (docs/design.md, "The certificate"), so that the independent check shares nothing with the writer
//! but these rows.

use serde::{Deserialize, Serialize};

/// One row of the written trajectory (docs/design.md, "Output contract").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// Arc length (m): below 0 on a run-in, above the path's length on a run-out.
    pub s: f64,
    /// Path speed ds/dt (m/s) of a plan from rest to rest; absent where it is the constant seam
    /// speed throughout.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sd: Option<f64>,
    /// Path acceleration d2s/dt2 (m/s^2) of a plan from rest to rest; where it jumps, the first
    /// of two rows at one time holds the left limit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sdd: Option<f64>,
    /// Hand x (m).
    pub x: f64,
    /// Hand y (m).
    pub y: f64,
    /// Tool point z (m), for a spatial arm; absent for a planar one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub z: Option<f64>,
    /// The tool frame's orientation from the forward kinematics of q, a unit quaternion
    /// [x, y, z, w] (ROS's order), for a spatial arm; absent for a planar one. Its sign is the
    /// first sample's with w >= 0 and then continuous along the motion.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orientation: Option<[f64; 4]>,
    /// Hand orientation (rad).
    pub eta: f64,
    /// Redundant velocity U^T qd (rad/s).
    pub rv: f64,
    /// Redundant acceleration U^T qdd (rad/s^2).
    pub ra: f64,
    /// F: the largest lower bound on Ra from the torque limits (rad/s^2).
    pub ra_min: f64,
    /// G: the smallest upper bound on Ra from the torque limits (rad/s^2).
    pub ra_max: f64,
    /// Joint angles (rad).
    pub q: Vec<f64>,
    /// Joint rates (rad/s).
    pub qd: Vec<f64>,
    /// Joint accelerations (rad/s^2).
    pub qdd: Vec<f64>,
    /// Joint torques RNEA(q, qd, qdd) (N m).
    pub tau: Vec<f64>,
}

/// One instant of a motion as a controller is given it (`redplan export`): time, arc length,
/// the joint state, the torques written for it and, for a spatial arm, the tool orientation.
#[derive(Debug, Clone, PartialEq)]
pub struct JointInstant {
    /// Time (s).
    pub t: f64,
    /// Arc length (m).
    pub s: f64,
    /// Joint angles (rad).
    pub q: Vec<f64>,
    /// Joint rates (rad/s).
    pub qd: Vec<f64>,
    /// Joint accelerations (rad/s^2).
    pub qdd: Vec<f64>,
    /// Joint torques (N m).
    pub tau: Vec<f64>,
    /// The tool frame's orientation [x, y, z, w], for a spatial arm.
    pub orientation: Option<[f64; 4]>,
    /// False in a transfer (from `run.start`, to `run.end`), where the hand follows no path.
    pub on_path: bool,
}
