//! How finely rapier integrates a replay, and what it may cost.

use serde::{Deserialize, Serialize};

use super::drift::within;
use crate::error::{Error, Result};

/// Shortest replay step (s).
pub const MIN_STEP: f64 = 1e-7;
/// Most rapier substeps per pipeline step.
pub const MAX_SUBSTEPS: usize = 1_000;
/// Most engine substeps one replay may take (about half a minute of rapier on one core, at some
/// 3 us a substep for a 3-link arm).
pub const MAX_REPLAY_STEPS: f64 = 1e7;

/// How finely rapier integrates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReplaySettings {
    /// Longest pipeline step of the forward replay (s); every interval between samples is cut
    /// into equal steps no longer than this.
    pub step: f64,
    /// rapier substeps per pipeline step (`IntegrationParameters::num_solver_iterations`).
    pub substeps: usize,
    /// Step of the inverse-dynamics probes (s). rapier treats the Coriolis terms semi-implicitly,
    /// which adds O(dt) to its accelerations; a tiny probe step makes them the exact ones.
    pub probe_step: f64,
}

impl Default for ReplaySettings {
    /// 10 us steps with 10 substeps (`redplan verify`'s and `redplan.verify`'s, planar or
    /// spatial).
    fn default() -> Self {
        ReplaySettings {
            step: 1e-5,
            substeps: 10,
            probe_step: 1e-9,
        }
    }
}

impl ReplaySettings {
    /// 0.1 ms steps with 4 substeps: an open-loop replay far cheaper than the default's (the
    /// figures' replay of a spatial plan). The engine's torques are the same at any step: they
    /// depend on the probe step alone.
    pub fn quick() -> Self {
        ReplaySettings {
            step: 1e-4,
            substeps: 4,
            ..ReplaySettings::default()
        }
    }

    /// Refuses steps and substeps outside their ranges.
    pub fn validate(&self) -> Result<()> {
        for (field, value, min, max) in [
            ("replay.step", self.step, MIN_STEP, 1e-2),
            ("replay.probe_step", self.probe_step, 1e-12, 1e-3),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(Error::invalid(field, value, "must be a positive number"));
            }
            if !(min..=max).contains(&value) {
                return Err(Error::invalid(
                    field,
                    format!("{value:e}"),
                    format!("must be in {min:e} to {max:e} s"),
                ));
            }
        }
        if !(1..=MAX_SUBSTEPS).contains(&self.substeps) {
            return Err(Error::invalid(
                "replay.substeps",
                self.substeps,
                format!("must be in 1 to {MAX_SUBSTEPS}"),
            ));
        }
        Ok(())
    }

    /// Engine substeps of a replay of `duration` seconds over `samples` samples (every interval
    /// between two of them is cut into whole steps, one more at the most).
    fn work(&self, duration: f64, samples: usize) -> f64 {
        ((duration / self.step).ceil() + samples as f64) * self.substeps as f64
    }

    /// Refuses a replay of `duration` seconds that would take more than [`MAX_REPLAY_STEPS`]
    /// engine substeps.
    pub(crate) fn check_work(&self, duration: f64, samples: usize) -> Result<()> {
        let work = self.work(duration, samples);
        if !within(work, MAX_REPLAY_STEPS) {
            return Err(Error::invalid(
                "replay.step",
                self.step,
                format!(
                    "a replay of {duration:.6} s in steps of {:e} s with {} substeps would take about {work:.3e} engine substeps, over the cap of {MAX_REPLAY_STEPS:e}; use a longer step or fewer substeps",
                    self.step, self.substeps
                ),
            ));
        }
        Ok(())
    }

    /// These settings with the step `step`.
    pub(crate) fn with_step(&self, step: f64) -> Self {
        ReplaySettings { step, ..*self }
    }
}
