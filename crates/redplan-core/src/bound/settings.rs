//! The bound's settings: the budget, the first level's grid, the levels and the bisection's
//! tolerance.

use serde::{Deserialize, Serialize};

use std::time::Duration;

use crate::error::{Error, Result, seconds};

/// Settings of the bound (docs/bound.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BoundSettings {
    /// Wall-clock budget (s); the bound reached when it runs out is reported.
    pub time_budget_s: f64,
    /// Orientation cells over [-pi, pi) at the first level.
    pub eta_cells: usize,
    /// Cells of eta' over the proven range at the first level.
    pub deta_cells: usize,
    /// Path stages at the first level.
    pub stages: usize,
    /// Refinement levels at most; each doubles the cells in eta and eta' and quadruples the
    /// stages (docs/bound.md says why both).
    pub levels: usize,
    /// The bisection on the speed stops at this relative width at the last level (each coarser
    /// level at twice the next's, at most the descent's 2 % step).
    pub tolerance: f64,
    /// Forward and backward passes per level (1: the forward pass alone).
    pub passes: usize,
}

impl Default for BoundSettings {
    fn default() -> Self {
        BoundSettings {
            time_budget_s: 10.0,
            eta_cells: 512,
            deta_cells: 256,
            stages: 64,
            levels: 4,
            tolerance: 2e-3,
            passes: 3,
        }
    }
}

impl BoundSettings {
    /// The wall-clock budget, checked (at most [`crate::error::MAX_SECONDS`]).
    pub fn time_budget(&self) -> Result<Duration> {
        seconds("bound.time_budget_s", self.time_budget_s)
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        if self.time_budget()?.is_zero() {
            return Err(Error::invalid(
                "bound.time_budget_s",
                self.time_budget_s,
                "must be a number of seconds above 0",
            ));
        }
        for (name, value, min) in [
            ("bound.eta_cells", self.eta_cells, 4),
            ("bound.deta_cells", self.deta_cells, 2),
            ("bound.stages", self.stages, 1),
            ("bound.levels", self.levels, 1),
            ("bound.passes", self.passes, 1),
        ] {
            if value < min || value > 1 << 16 {
                return Err(Error::invalid(
                    name,
                    value,
                    format!("must be between {min} and 65536"),
                ));
            }
        }
        if !(self.tolerance.is_finite() && self.tolerance > 1e-6 && self.tolerance < 0.5) {
            return Err(Error::invalid(
                "bound.tolerance",
                self.tolerance,
                "must be a relative width between 1e-6 and 0.5",
            ));
        }
        Ok(())
    }
}
