//! Spatial serial arms (6 or 7 revolute axes) described in URDF, their rigid-body dynamics and
//! 3D seams for the tool point (docs/design.md, "General arms with one redundant degree of
//! freedom").
//!
//! - [`urdf`]: the serial chain from a base link to a tool link, fixed joints merged, bodies that
//!   hang off the chain lumped onto the link they hang from.
//! - [`dynamics`]: RNEA with any gravity vector, the mass matrix, the tool pose, the geometric
//!   Jacobian and Jdot*qd.

pub mod dynamics;
pub mod model;
pub mod urdf;

pub use model::{BodyInertia, JointKind, SpatialArm, SpatialJoint};
pub use urdf::{ChainSpec, ToolOffset};
