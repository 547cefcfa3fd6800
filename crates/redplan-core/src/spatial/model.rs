//! The spatial arm: a serial chain of revolute joints, each moving one rigid body.
//!
//! Frames: joint i's frame is its child link's frame (URDF convention). At q_i = 0 it sits at
//! `origin` in the frame of the previous joint (the base link's frame for the first joint), and
//! it turns about `axis` (a unit vector in its own frame) by q_i:
//! T_{i-1,i}(q_i) = origin_i * Rot(axis_i, q_i). The tool frame is fixed in the last joint's frame.

use std::collections::BTreeMap;

use super::urdf::CollisionSource;
use crate::limits::JointLimits;
use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};

/// Mass, centre of mass and rotational inertia of a rigid body, in some frame F.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyInertia {
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in F (m).
    pub com: Vector3<f64>,
    /// Inertia tensor about the centre of mass, in F's axes (kg m^2).
    pub inertia: Matrix3<f64>,
}

impl BodyInertia {
    /// No mass at all.
    pub fn zero() -> Self {
        BodyInertia {
            mass: 0.0,
            com: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        }
    }

    /// The same body seen from frame G, where `g_from_f` maps F coordinates to G coordinates:
    /// com' = R com + p, I' = R I R^T.
    pub fn transformed(&self, g_from_f: &Isometry3<f64>) -> Self {
        let r = g_from_f.rotation.to_rotation_matrix();
        BodyInertia {
            mass: self.mass,
            com: (g_from_f * nalgebra::Point3::from(self.com)).coords,
            inertia: r.matrix() * self.inertia * r.matrix().transpose(),
        }
    }

    /// Two bodies rigidly joined (both in the same frame): masses add, the centre of mass is the
    /// weighted mean and each inertia moves to it by the parallel-axis theorem.
    pub fn combined(&self, other: &BodyInertia) -> Self {
        let mass = self.mass + other.mass;
        if mass <= 0.0 {
            return BodyInertia {
                mass,
                com: Vector3::zeros(),
                inertia: self.inertia + other.inertia,
            };
        }
        let com = (self.com * self.mass + other.com * other.mass) / mass;
        let shift = |b: &BodyInertia| {
            let d = b.com - com;
            (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * b.mass
        };
        BodyInertia {
            mass,
            com,
            inertia: self.inertia + shift(self) + other.inertia + shift(other),
        }
    }
}

/// The kind of a moving joint on the chain.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation within [lower, upper].
    Revolute,
    /// Rotation without position limits.
    Continuous,
}

/// One moving joint of the chain and the body it moves.
#[derive(Debug, Clone, PartialEq)]
pub struct SpatialJoint {
    /// The joint's name in the URDF.
    pub name: String,
    /// The URDF link whose frame is this joint's frame.
    pub child_link: String,
    /// Revolute or continuous.
    pub kind: JointKind,
    /// The joint frame at q = 0 in the previous joint's frame (fixed joints in between merged).
    pub origin: Isometry3<f64>,
    /// Rotation axis, a unit vector in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    /// Lower position limit (rad; -inf for a continuous joint).
    pub lower: f64,
    /// Upper position limit (rad; +inf for a continuous joint).
    pub upper: f64,
    /// Torque limit (N m), the URDF's `effort`.
    pub effort: f64,
    /// Speed limit (rad/s), the URDF's `velocity`.
    pub velocity: f64,
    /// Everything this joint moves and the next one does not, in the joint frame.
    pub body: BodyInertia,
}

impl SpatialJoint {
    /// T_{i-1,i}(q): the joint frame in the previous joint's frame at angle q.
    pub fn transform(&self, q: f64) -> Isometry3<f64> {
        self.origin
            * Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&self.axis, q),
            )
    }
}

/// A serial arm of revolute joints from a base link (fixed in the world) to a tool frame.
#[derive(Debug, Clone, PartialEq)]
pub struct SpatialArm {
    pub(crate) name: String,
    pub(crate) base_link: String,
    pub(crate) tool_link: String,
    pub(crate) joints: Vec<SpatialJoint>,
    pub(crate) tool: Isometry3<f64>,
    pub(crate) lumped: Vec<String>,
    pub(crate) locked: BTreeMap<String, f64>,
    /// The `<collision>` elements per body, unread until a collision model is built; no part of
    /// the dynamics.
    pub(crate) collision: CollisionSource,
}

impl SpatialArm {
    /// The joints' limits as the tasks, the planners and the certificate read them (+-effort,
    /// the position limits; the speed limits when `velocity_limits`).
    pub fn joint_limits(&self, velocity_limits: bool) -> Vec<JointLimits> {
        self.joints()
            .iter()
            .map(|j| JointLimits {
                velocity_max: (velocity_limits && j.velocity.is_finite()).then_some(j.velocity),
                position_min: j.lower,
                position_max: j.upper,
                ..JointLimits::torques(-j.effort, j.effort)
            })
            .collect()
    }

    /// The robot's name in the URDF.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The link fixed in the world; every pose and the gravity vector are in its frame.
    pub fn base_link(&self) -> &str {
        &self.base_link
    }

    /// The link the tool frame is fixed to (the tool offset applied on top).
    pub fn tool_link(&self) -> &str {
        &self.tool_link
    }

    /// Number of moving joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The moving joints, base to tool.
    pub fn joints(&self) -> &[SpatialJoint] {
        &self.joints
    }

    /// The tool frame in the last joint's frame.
    pub fn tool(&self) -> &Isometry3<f64> {
        &self.tool
    }

    /// The positions (rad or m) the joints off the chain are locked at, by name: those the chain
    /// spec locks and those a `<mimic>` moves (the others sit at 0).
    pub fn locked_positions(&self) -> &BTreeMap<String, f64> {
        &self.locked
    }

    /// Links not on the chain whose mass was lumped onto a link of the chain (fingers, grippers).
    pub fn lumped_links(&self) -> &[String] {
        &self.lumped
    }

    /// The URDF's `<collision>` elements per body (0 the base, k the body of joint k), as
    /// written; [`crate::spatial::ArmGeometry::new`] reads and checks them.
    pub fn collision_source(&self) -> &CollisionSource {
        &self.collision
    }

    /// Torque limits (N m), base to tool.
    pub fn effort_limits(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.effort).collect()
    }

    /// Speed limits (rad/s), base to tool.
    pub fn velocity_limits(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.velocity).collect()
    }

    /// An upper bound on the tool point's distance from the base (m) in every configuration: the
    /// sum of the joints' offsets and the tool's.
    pub fn reach(&self) -> f64 {
        let offsets: f64 = self
            .joints
            .iter()
            .map(|j| j.origin.translation.vector.norm())
            .sum();
        offsets + self.tool.translation.vector.norm()
    }

    /// Joint names, base to tool.
    pub fn joint_names(&self) -> Vec<String> {
        self.joints.iter().map(|j| j.name.clone()).collect()
    }
}
