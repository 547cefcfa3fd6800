//! Independent checks of a plan in a physics engine whose dynamics share no code with ours: the
//! arm is rebuilt in rapier as a reduced-coordinates multibody, and rapier judges the plan twice.
//!
//! 1. **Engine inverse dynamics.** At every sample the multibody is put in the planned (q, qd)
//!    and stepped once with zero torque and once with a unit torque on each joint. rapier's
//!    generalized accelerations are linear in the joint torques, `qdd = a0 + B tau`, so the
//!    torques it needs for the planned qdd solve `B tau = qdd - a0`. They are compared with the
//!    plan's torques and with the limits (the paper's Fig. 11 check, done there in ODE).
//! 2. **Open-loop forward replay.** From the first planned state the plan's torques alone drive
//!    the multibody (between samples, their chord plus the bow of the torque that the quintic
//!    through the samples' (q, qd, qdd) needs, by rapier's inverse dynamics at its midpoint;
//!    jumping where two samples share a time);
//!    the joints and the hand (a spatial arm's tool point) are compared with the plan over the
//!    whole path. The drift is rapier's integration error (first order in its step) plus
//!    anything wrong in the plan: while it exceeds its limit the replay is repeated with shorter
//!    steps.
//!
//! [`replay`] picks the engine from the plan's arm and returns a [`ReplayReport`] either way:
//! - [`planar`]: a planar arm in rapier2d (and [`planar::engine_torques`], the torques any arm
//!   model needs for a motion);
//! - [`spatial`]: a URDF arm in rapier3d-f64, rebuilt from the same URDF;
//! - [`closed_loop`]: a planar arm with perturbed parameters, a controller tracking the plan.
//!
//! rapier's multibody joints get a default damping of 0.1 per angular degree of freedom: it is
//! zeroed, or the engine would brake the arm.

mod drift;
mod engine;
mod report;
mod settings;

pub mod closed_loop;
pub mod planar;
pub mod spatial;

pub use drift::HAND_DRIFT_LIMIT;
pub use planar::{engine_torques, replay_with_arm};
pub use report::{ReplayKind, ReplayLimits, ReplayReport, ReplaySample};
pub use settings::{MAX_REPLAY_STEPS, MAX_SUBSTEPS, MIN_STEP, ReplaySettings};
pub use spatial::{SpatialSample, replay_spatial};

use crate::error::Result;
use crate::motion::Plan;
use crate::scenario::ArmSpec;

/// Replays `plan` in the engine of its arm: a planar arm in rapier2d with the scenario's arm
/// ([`replay_with_arm`]), a URDF arm in rapier3d-f64 from the same URDF ([`replay_spatial`]).
/// A plan the engine rejects is not an error: the report's `ok()` is false and `failures()`
/// says why.
pub fn replay(plan: &Plan, settings: &ReplaySettings) -> Result<ReplayReport> {
    match &plan.scenario.arm {
        ArmSpec::Planar(arm) => replay_with_arm(plan, arm, settings),
        ArmSpec::Urdf(urdf) => spatial::replay_rows(
            &urdf.source()?,
            &urdf.chain(),
            urdf.gravity,
            &plan.samples,
            settings,
        ),
    }
}
