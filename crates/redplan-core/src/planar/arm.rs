//! The planar serial arm: links, limits and validation.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, finite, positive};
use crate::limits::JointLimits;

/// One rigid link and the revolute joint that drives it (joint i sits at the base of link i).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Link {
    /// Length l_i (m), joint axis to the next joint axis.
    pub length: f64,
    /// Mass m_i (kg).
    pub mass: f64,
    /// Distance c_i of the centre of mass from the joint, along the link (m).
    pub com: f64,
    /// Moment of inertia about the centre of mass, normal to the plane (kg m^2).
    pub inertia: f64,
    /// Lowest joint torque the motor can produce (N m), below zero.
    pub torque_min: f64,
    /// Highest joint torque the motor can produce (N m), above zero.
    pub torque_max: f64,
    /// Optional joint speed limit |qd_i| <= velocity_max (rad/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity_max: Option<f64>,
    /// Optional torque-rate limit |d tau_i / dt| <= torque_rate_max (N m/s): the drive's
    /// amplifier cannot change the torque faster (docs/design.md, "Smooth motion").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torque_rate_max: Option<f64>,
    /// Optional lowest joint angle q_i (rad): the angle of link i relative to link i - 1 (to the
    /// x axis for the first link), counter-clockwise positive (docs/scenario.md, "Joint position
    /// limits").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position_min: Option<f64>,
    /// Optional highest joint angle q_i (rad); see `position_min`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position_max: Option<f64>,
}

impl Link {
    /// A link with symmetric torque limits `|tau| <= torque_limit` and no velocity limit.
    pub fn new(length: f64, mass: f64, com: f64, inertia: f64, torque_limit: f64) -> Self {
        Link {
            length,
            mass,
            com,
            inertia,
            torque_min: -torque_limit,
            torque_max: torque_limit,
            velocity_max: None,
            torque_rate_max: None,
            position_min: None,
            position_max: None,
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
}

/// A planar serial chain of revolute joints. The base joint is at the origin; the plane is
/// horizontal when `gravity` is zero, otherwise gravity acts along -y.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Arm {
    /// Gravitational acceleration along -y (m/s^2); 0 for a horizontal plane.
    #[serde(default)]
    pub gravity: f64,
    /// Links from the base to the hand.
    #[serde(default)]
    pub links: Vec<Link>,
}

impl Arm {
    /// The limits of every joint, as the planners and the certificate read them.
    pub fn joint_limits(&self) -> Vec<JointLimits> {
        self.links
            .iter()
            .map(|l| JointLimits {
                velocity_max: l.velocity_max,
                torque_rate_max: l.torque_rate_max,
                position_min: l.position_min.unwrap_or(f64::NEG_INFINITY),
                position_max: l.position_max.unwrap_or(f64::INFINITY),
                ..JointLimits::torques(l.torque_min, l.torque_max)
            })
            .collect()
    }

    /// The arm of the seed paper's Table I (horizontal plane).
    pub fn paper() -> Self {
        Arm {
            gravity: 0.0,
            links: vec![
                Link::new(0.2, 0.2, 0.1, 66.6e-5, 6.4),
                Link::new(0.15, 0.15, 0.075, 28.1e-5, 2.7),
                Link::new(0.05, 0.05, 0.025, 1.0e-5, 0.1),
            ],
        }
    }

    /// Start building an arm link by link.
    pub fn builder() -> ArmBuilder {
        ArmBuilder::default()
    }

    /// Number of joints n.
    pub fn dof(&self) -> usize {
        self.links.len()
    }

    /// Inner and outer radius of the annulus the hand reaches with a free orientation.
    pub fn reach(&self) -> (f64, f64) {
        let total: f64 = self.links.iter().map(|l| l.length).sum();
        let longest = self.links.iter().map(|l| l.length).fold(0.0, f64::max);
        ((2.0 * longest - total).max(0.0), total)
    }

    /// True when some joint has a velocity limit.
    pub fn has_velocity_limits(&self) -> bool {
        self.links.iter().any(|l| l.velocity_max.is_some())
    }

    /// True when some joint has a position limit.
    pub fn has_position_limits(&self) -> bool {
        self.links
            .iter()
            .any(|l| l.position_min.is_some() || l.position_max.is_some())
    }

    /// True when some joint has a torque-rate limit.
    pub fn has_torque_rate_limits(&self) -> bool {
        self.links.iter().any(|l| l.torque_rate_max.is_some())
    }

    /// Checks every parameter; `prefix` names the arm in messages (e.g. `arm`).
    pub fn validate(&self, prefix: &str) -> Result<()> {
        finite(&format!("{prefix}.gravity"), self.gravity)?;
        if self.gravity < 0.0 {
            return Err(Error::invalid(
                format!("{prefix}.gravity"),
                self.gravity,
                "must be >= 0 (it acts along -y; flip the scenario instead)",
            ));
        }
        if self.links.len() < 2 {
            return Err(Error::invalid(
                format!("{prefix}.links"),
                self.links.len(),
                "an arm needs at least 2 links",
            ));
        }
        for (i, link) in self.links.iter().enumerate() {
            let f = |name: &str| format!("{prefix}.links[{i}].{name}");
            positive(&f("length"), link.length)?;
            positive(&f("mass"), link.mass)?;
            positive(&f("inertia"), link.inertia)?;
            finite(&f("com"), link.com)?;
            if link.com < 0.0 || link.com > link.length {
                return Err(Error::invalid(
                    f("com"),
                    link.com,
                    format!("must lie on the link, between 0 and its length {}", link.length),
                ));
            }
            finite(&f("torque_min"), link.torque_min)?;
            finite(&f("torque_max"), link.torque_max)?;
            // Each sign on its own field, so the message names the one that is wrong (below 0
            // and above 0 also order them).
            if link.torque_min >= 0.0 {
                return Err(Error::invalid(
                    f("torque_min"),
                    link.torque_min,
                    "must be below 0 (a joint must be able to brake as well as drive)",
                ));
            }
            if link.torque_max <= 0.0 {
                return Err(Error::invalid(
                    f("torque_max"),
                    link.torque_max,
                    "must be above 0 (a joint must be able to drive as well as brake)",
                ));
            }
            if let Some(vmax) = link.velocity_max {
                positive(&f("velocity_max"), vmax)?;
            }
            if let Some(rate) = link.torque_rate_max {
                positive(&f("torque_rate_max"), rate)?;
            }
            for (name, bound) in [
                ("position_min", link.position_min),
                ("position_max", link.position_max),
            ] {
                if let Some(q) = bound {
                    finite(&f(name), q)?;
                }
            }
            if let (Some(lo), Some(hi)) = (link.position_min, link.position_max)
                && lo >= hi
            {
                return Err(Error::invalid(
                    f("position_max"),
                    hi,
                    format!("must be above position_min {lo}"),
                ));
            }
        }
        Ok(())
    }
}

/// Builds an [`Arm`] link by link and validates it.
#[derive(Debug, Default, Clone)]
pub struct ArmBuilder {
    gravity: f64,
    links: Vec<Link>,
}

impl ArmBuilder {
    /// Gravity along -y (m/s^2).
    pub fn gravity(mut self, g: f64) -> Self {
        self.gravity = g;
        self
    }

    /// Appends a link.
    pub fn link(mut self, link: Link) -> Self {
        self.links.push(link);
        self
    }

    /// Validates and returns the arm.
    pub fn build(self) -> Result<Arm> {
        let arm = Arm {
            gravity: self.gravity,
            links: self.links,
        };
        arm.validate("arm")?;
        Ok(arm)
    }
}
