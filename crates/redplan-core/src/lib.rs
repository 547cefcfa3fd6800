//! redplan-core: plan the motion of a redundant arm so that its hand follows a path at the
//! fastest constant speed that keeps every joint torque within its limits.
//!
//! The modules form layers; each uses only its own top-level module and the layers below it
//! (docs/design.md, "Layers"; the test `tests/layers.rs` checks it), from the bottom up:
//!
//! 0. [`error`]
//! 1. basics: [`angle`], [`limits`], [`piecewise`], [`progress`]
//! 2. models: [`planar`] (arm, kinematics, dynamics, paths) and [`spatial`] (URDF arms, seams)
//! 3. [`scenario`]: what a user writes (arm, path, task, settings, examples), checked
//! 4. [`collision`] (the arm's distances to the obstacles and between its links), then
//!    [`task`]: the arm seam the planners search (planar and spatial tasks), built from a scenario
//! 5. [`prohibited`]: the prohibited area F <= Ra <= G of the redundant acceleration
//! 6. [`motion`]: samples, the certificate, motions, plans, their bound block and plan files
//! 7. [`planner`]: the paper's planner, the global planner and the baselines
//! 8. [`bound`]: the proven upper bound on the speed
//! 9. [`replay`]: independent physics engines (rapier2d, rapier3d, closed loop)
//! 10. [`map`]: placements of the path over the workspace, and their resumable CSV

pub mod angle;
pub mod error;
pub mod limits;
pub mod piecewise;
pub mod progress;

pub mod planar;
pub mod spatial;

pub mod scenario;

pub mod collision;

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
