//! What a proof is about: the arm's model and limits, the path, and the speeds one proof covers.

use super::column;
use super::interval::{self, Interval};
use super::model::ArmModel;
use crate::planar::path::Path;

/// Torque and joint-speed limits.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// Lowest torques (N m).
    pub lo: [f64; 3],
    /// Highest torques (N m).
    pub hi: [f64; 3],
    /// Joint speed limits (rad/s).
    pub vmax: [Option<f64>; 3],
}

impl Limits {
    /// The limits of a 3-link arm's links.
    pub fn of(arm: &crate::planar::arm::Arm) -> Self {
        let l = &arm.links;
        Limits {
            lo: [l[0].torque_min, l[1].torque_min, l[2].torque_min],
            hi: [l[0].torque_max, l[1].torque_max, l[2].torque_max],
            vmax: [l[0].velocity_max, l[1].velocity_max, l[2].velocity_max],
        }
    }
}

/// Everything a proof needs about the scenario.
#[derive(Debug, Clone)]
pub struct Problem<'a> {
    /// The arm.
    pub arm: ArmModel,
    /// Its limits.
    pub limits: Limits,
    /// The path.
    pub path: &'a Path,
    /// The column forms of the grids used so far ([`column`]), shared by the passes and speeds.
    pub columns: column::Cache,
}

impl<'a> Problem<'a> {
    /// The problem of `arm` within `limits` along `path`, with no column forms found yet.
    pub fn new(arm: ArmModel, limits: Limits, path: &'a Path) -> Self {
        Problem {
            arm,
            limits,
            path,
            columns: Default::default(),
        }
    }
}

/// The speeds one proof covers: every v >= `speed`.
#[derive(Debug, Clone, Copy)]
pub struct SpeedRange {
    /// 1 / v^2 over the range: [0, 1 / V^2] rounded outwards.
    pub kappa: Interval,
    /// 1 / V rounded up (for joint speed limits).
    pub inv_speed: f64,
}

impl SpeedRange {
    /// Every speed from `speed` (m/s) up.
    pub fn from(speed: f64) -> Self {
        let inv = interval::next_up(1.0 / speed);
        SpeedRange {
            kappa: Interval::new(0.0, interval::next_up(inv * inv)),
            inv_speed: inv,
        }
    }
}
