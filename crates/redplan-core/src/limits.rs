//! The limits of a joint, in the one shape the planners, the certificate and the bound read.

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
