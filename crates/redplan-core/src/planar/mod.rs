//! The planar arm: a serial chain of revolute joints in a plane, its kinematics and dynamics, the
//! paths its hand follows, and the box of model errors a robust plan holds against.
//!
//! - [`arm`]: links, masses, inertias and limits, gravity along -y.
//! - [`kinematics`]: forward kinematics, the Jacobian and Jdot*qd, the 3-link closed-form IK.
//! - [`dynamics`]: the recursive Newton-Euler inverse dynamics.
//! - [`path`]: arc-length parametrised lines, arcs, circles, chains and rounded rectangles.
//! - [`robust`]: the inertial parameters' error box and the torque spread it gives.

pub mod arm;
pub mod dynamics;
pub mod kinematics;
pub mod path;
pub mod robust;

pub use arm::{Arm, ArmBuilder, Link};
pub use kinematics::Elbow;
pub use path::{Direction, Path, PathPoint, Segment};
