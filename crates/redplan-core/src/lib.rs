//! redplan-core: plan the motion of a redundant planar arm so that its hand follows a path at the
//! fastest constant speed that keeps every joint torque within its limits.
//!
//! The pieces, from the bottom up: [`arm`] (the model), [`kinematics`] and [`dynamics`] (RNEA),
//! [`path`] (arc-length parametrised seams), [`scenario`] (what a user writes).

pub mod arm;
pub mod dynamics;
pub mod error;
pub mod kinematics;
pub mod path;
pub mod scenario;
pub mod spatial;

pub use arm::{Arm, ArmBuilder, Link};
pub use error::{Error, Result};
pub use kinematics::Elbow;
pub use path::{ArcLengthPath, Direction, Path, PathPoint, PathSpec, ScenarioPath, Segment};
pub use scenario::{PlannerSettings, Scenario};
pub mod bounds;
pub mod budget;
pub mod certificate;
pub mod closed_loop;
pub mod motion;
pub mod plan_file;
pub mod replay;
pub mod replay3d;
pub mod robust;
pub mod sample;
pub mod task;

pub use certificate::{Certificate, certify};
pub use motion::{Motion, Plan, PlanStats, RedundancyState};
pub use sample::Sample;
pub use scenario::{AngleReference, TaskSpec};
pub use task::{ArmTask, PreparedTask};
pub mod bound;
pub mod planner;

pub use planner::{NoProgress, PlannerKind, Progress, plan};
