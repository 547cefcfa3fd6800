//! redplan-core: plan the motion of a redundant arm so that its hand follows a path at the
//! fastest constant speed that keeps every joint torque within its limits.
//!
//! The modules form layers; each uses only its own layer and those below it (docs/design.md,
//! "Layers"; the test `tests/layers.rs` checks it), from the bottom up:
//!
//! 0. basics: [`error`], [`angle`], [`progress`]
//! 1. models: [`planar`] (arm, kinematics, dynamics, paths) and [`spatial`] (URDF arms, seams)
//! 2. [`scenario`]: what a user writes, checked
//! 3. [`task`]: the arm seam the planners search (planar and spatial tasks), built from a scenario
//! 4. [`prohibited`]: the prohibited area F <= Ra <= G of the redundant acceleration
//! 5. [`motion`]: samples, the certificate, motions, plans and plan files
//! 6. [`planner`]: the paper's planner, the global planner and the baselines
//! 7. [`bound`]: the proven upper bound on the speed
//! 8. replay: [`replay`], [`replay3d`], [`closed_loop`] (independent physics engines)

pub mod angle;
pub mod error;
pub mod limits;
pub mod piecewise;
pub mod progress;

pub mod planar;
pub mod spatial;

pub mod scenario;

pub mod task;

pub mod prohibited;

pub mod motion;

pub mod planner;

pub mod bound;

pub mod replay;

pub mod map;

pub use error::{Error, Result};
pub use motion::certificate::{Certificate, certify};
pub use motion::sample::Sample;
pub use motion::{Motion, Plan, PlanStats, RedundancyState};
pub use planar::path::{Direction, Path, PathPoint, Segment};
pub use planar::{Arm, ArmBuilder, Elbow, Link};
pub use planner::{PlannerKind, plan};
pub use progress::{NoProgress, Progress};
pub use scenario::{AngleReference, PathSpec, PlannerSettings, Scenario, TaskSpec};
pub use task::path::{ArcLengthPath, ScenarioPath};
pub use task::{ArmTask, PreparedTask};
