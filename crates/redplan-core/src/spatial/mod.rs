//! Spatial serial arms (6 or 7 revolute axes) described in URDF, their rigid-body dynamics and
//! 3D seams for the tool point (docs/design.md, "General arms with one redundant degree of
//! freedom").
//!
//! - [`urdf`]: the serial chain from a base link to a tool link, fixed joints merged, bodies that
//!   hang off the chain lumped onto the link they hang from.
//! - [`dynamics`]: RNEA with any gravity vector, the mass matrix, the tool pose, the geometric
//!   Jacobian and Jdot*qd.
//! - [`seam`]: arc-length parametrised lines, arcs and circles in any plane, and tangent-continuous
//!   chains of them.
//! - [`geometry`]: the bodies' collision shapes from the URDF, their distances to obstacles and
//!   to each other, and how far they move per joint.
//! - [`axis`]: the tool axis along a seam, fixed or the seam plane's normal with a travel and a
//!   work angle, and the frame its roll is measured from.

pub mod arm_spec;
pub mod axis;
pub mod dynamics;
pub mod geometry;
pub mod model;
pub mod seam;
pub mod urdf;

pub use arm_spec::{BUILTIN_MODELS, UrdfArmSpec, UrdfSource};
pub use axis::{AxisAt, AxisField, AxisSpec, ToolAxisSpec};
pub use geometry::{ArmGeometry, Closest, Obstacles, Other, PlacedShape, Shape, WorldShape};
pub use model::{BodyInertia, JointKind, SpatialArm, SpatialJoint};
pub use seam::{PiecePlane, Seam3, SeamPiece3, SeamPoint3, SeamSpec3};
pub use urdf::{
    ChainSpec, CollisionElement, CollisionGeometry, CollisionSource, Payload, PayloadInertia, ToolOffset,
};
