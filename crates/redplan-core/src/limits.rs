//! The limits of a joint, in the one shape the planners, the certificate and the bound read.

use std::f64::consts::TAU;

use crate::error::{Error, Result};

/// How far inside its position limits (rad) every planned pose keeps each joint: the motion
/// between two samples, which the certificate checks against the limits themselves, may bulge a
/// few micro-radians past the samples.
pub const POSITION_MARGIN: f64 = 1e-4;

/// The limits of one joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lowest torque (N m), below zero.
    pub torque_min: f64,
    /// Highest torque (N m), above zero.
    pub torque_max: f64,
    /// |qd| <= velocity_max (rad/s), when set.
    pub velocity_max: Option<f64>,
    /// |d tau / dt| <= torque_rate_max (N m/s), when set.
    pub torque_rate_max: Option<f64>,
    /// position_min <= q <= position_max (rad); -inf and +inf for a joint without position
    /// limits.
    pub position_min: f64,
    /// See `position_min`.
    pub position_max: f64,
}

impl JointLimits {
    /// Limits on torque alone: no speed, torque-rate or position limit.
    pub fn torques(torque_min: f64, torque_max: f64) -> JointLimits {
        JointLimits {
            torque_min,
            torque_max,
            velocity_max: None,
            torque_rate_max: None,
            position_min: f64::NEG_INFINITY,
            position_max: f64::INFINITY,
        }
    }

    /// True when the joint has a finite position limit.
    pub fn has_position_limits(&self) -> bool {
        self.position_min.is_finite() || self.position_max.is_finite()
    }

    /// True when angle `q` is within the position limits.
    pub fn admits_position(&self, q: f64) -> bool {
        self.admits_position_inside(q, 0.0)
    }

    /// True when angle `q` is at least `margin` (rad) inside both position limits.
    pub fn admits_position_inside(&self, q: f64, margin: f64) -> bool {
        self.position_min + margin <= q && q <= self.position_max - margin
    }

    /// For a joint whose angle is known only up to whole turns (a planar arm's inverse
    /// kinematics): the angle q + 2 pi k (k whole) at least `margin` inside both position limits,
    /// the one nearest the middle of the limits when several are; `None` when none is. `q`
    /// itself for a joint without position limits.
    pub fn turn_inside(&self, q: f64, margin: f64) -> Option<f64> {
        let (lo, hi) = (self.position_min + margin, self.position_max - margin);
        let r = match (lo.is_finite(), hi.is_finite()) {
            (false, false) => return Some(q),
            (true, true) => q + TAU * ((0.5 * (lo + hi) - q) / TAU).round(),
            (true, false) => q + TAU * ((lo - q) / TAU).ceil(),
            (false, true) => q + TAU * ((hi - q) / TAU).floor(),
        };
        (lo <= r && r <= hi).then_some(r)
    }

    /// True when angle `q` (up to whole turns when `up_to_turns`) is [`POSITION_MARGIN`] inside
    /// the position limits: where a planned pose may put the joint.
    pub fn admits_planned(&self, q: f64, up_to_turns: bool) -> bool {
        if up_to_turns {
            self.turn_inside(q, POSITION_MARGIN).is_some()
        } else {
            self.admits_position_inside(q, POSITION_MARGIN)
        }
    }

    /// `|tau| / limit` on the side of the limit that `tau` is on (1 means at the limit).
    pub fn torque_ratio(&self, tau: f64) -> f64 {
        if tau >= 0.0 {
            tau / self.torque_max
        } else {
            tau / self.torque_min
        }
    }

    /// Holds the fraction `margin` of both torque limits in reserve: the planners then plan
    /// against `(1 - margin)` of each.
    pub fn reserve(limits: &mut [JointLimits], margin: f64) {
        for l in limits {
            l.torque_min *= 1.0 - margin;
            l.torque_max *= 1.0 - margin;
        }
    }

    /// The worst ratio of joint torques anywhere in [lo, hi] to these limits.
    pub fn range_ratio(&self, lo: f64, hi: f64) -> f64 {
        worst_ratio(lo, hi, self.torque_min, self.torque_max)
    }
}

/// The worst ratio of a torque range [lo, hi] to the limits [torque_min, torque_max].
pub fn worst_ratio(lo: f64, hi: f64, torque_min: f64, torque_max: f64) -> f64 {
    let side = |t: f64| if t >= 0.0 { t / torque_max } else { t / torque_min };
    side(lo).max(side(hi))
}

/// Refuses, before any search, a seam on which the position limits leave no way: a station (an
/// arc length and the configurations reached there, one per redundancy value sampled) where no
/// configuration keeps every joint [`POSITION_MARGIN`] inside its limits ([`JointLimits::admits_planned`]).
/// The message names the station, `reached` (where the configurations come from, e.g. "on the
/// seed's branch") and the joint that is out of its limits at most of them, by `joint_label`
/// (from 0).
pub fn check_limits_leave_a_way<Q: AsRef<[f64]>>(
    limits: &[JointLimits],
    up_to_turns: bool,
    reached: &str,
    joint_label: impl Fn(usize) -> String,
    stations: impl IntoIterator<Item = (f64, Vec<Q>)>,
) -> Result<()> {
    if !limits.iter().any(JointLimits::has_position_limits) {
        return Ok(());
    }
    for (s, configurations) in stations {
        let mut outside = vec![0_usize; limits.len()];
        let mut admitted = false;
        for q in &configurations {
            let mut within = true;
            for ((l, &qi), count) in limits.iter().zip(q.as_ref()).zip(outside.iter_mut()) {
                if !l.admits_planned(qi, up_to_turns) {
                    *count += 1;
                    within = false;
                }
            }
            if within {
                admitted = true;
                break;
            }
        }
        if admitted || configurations.is_empty() {
            continue;
        }
        let (joint, count) = outside
            .iter()
            .enumerate()
            .max_by_key(|&(k, c)| (*c, std::cmp::Reverse(k)))
            .map(|(k, &c)| (k, c))
            .unwrap_or((0, 0));
        let l = &limits[joint];
        let (lo, hi) = (l.position_min, l.position_max);
        let why = match configurations.len() {
            1 => format!(
                "the one configuration the task leaves {reached} puts {} outside [{lo}, {hi}] rad",
                joint_label(joint)
            ),
            n => format!(
                "none of the {n} redundancy values reached {reached} keeps every joint within its limits \
                 ({} is outside [{lo}, {hi}] rad at {count} of them)",
                joint_label(joint)
            ),
        };
        return Err(Error::NoMotionFound {
            reason: format!("the joints' position limits leave no way along the seam: at s = {s:.4} m {why}"),
        });
    }
    Ok(())
}
