//! The `bound` block of a plan: the proven upper bound on the speed that the bound module
//! computes (`crate::bound`), as a plan carries it.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The grid of one refinement level.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Resolution {
    /// Orientation cells over [-pi, pi).
    pub eta_cells: usize,
    /// eta' cells over [-eta_rate_range, eta_rate_range].
    pub deta_cells: usize,
    /// Path stages (the path's own joints are added).
    pub stages: usize,
}

/// Whether a plan's bound block holds a proven bound, and if not why.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundStatus {
    /// `upper_bound` is proven: no constant hand speed at or above it keeps the limits.
    Proven,
    /// The budget ran out (or the levels were exhausted) before any speed was proven infeasible.
    NotProven,
    /// The scenario is outside what the bound handles (`why` says what).
    Unsupported,
    /// Not computed (a budget of 0, or a plan made without the bound).
    #[default]
    Skipped,
}

/// The `bound` block of a plan: how far the plan's certified speed can be from the best possible
/// motion. Its time is the bound's own and is not part of the plan's `stats.wall_time_s`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanBound {
    /// The proven upper bound (m/s), `None` unless `status` is `proven`.
    pub upper_bound: Option<f64>,
    /// `1 - speed / upper_bound`: the plan is within this fraction of the best possible speed.
    pub gap: Option<f64>,
    /// The resolution of the proof that gave the bound.
    pub resolution: Option<Resolution>,
    /// Seconds the bound computation took.
    pub time_s: f64,
    /// The budget it was given (s); 0 when skipped.
    pub time_budget_s: f64,
    /// What the block holds.
    pub status: BoundStatus,
    /// Why there is no bound (empty when proven).
    #[serde(default)]
    pub why: String,
}

impl PlanBound {
    /// Re-checks a block read from a plan file at `speed`: a proven bound must be a finite
    /// positive speed, and the gap is recomputed from it (nothing else in it can be checked
    /// without redoing the proof, which the reader does not do).
    pub fn recheck(&mut self, speed: f64) -> Result<()> {
        match (self.status, self.upper_bound) {
            (BoundStatus::Proven, Some(b)) if b.is_finite() && b > 0.0 => {
                self.gap = Some(1.0 - speed / b);
            }
            (BoundStatus::Proven, b) => {
                return Err(Error::invalid(
                    "bound.upper_bound",
                    format!("{b:?}"),
                    "a proven bound must be a finite speed above 0",
                ));
            }
            (_, None) => self.gap = None,
            (status, Some(_)) => {
                return Err(Error::invalid(
                    "bound.upper_bound",
                    format!("{status:?}"),
                    "only a block whose status is proven holds a bound",
                ));
            }
        }
        if !(self.time_s.is_finite() && self.time_s >= 0.0) {
            return Err(Error::invalid(
                "bound.time_s",
                self.time_s,
                "must be a finite number of seconds, at least 0",
            ));
        }
        if !(self.time_budget_s.is_finite() && self.time_budget_s >= 0.0) {
            return Err(Error::invalid(
                "bound.time_budget_s",
                self.time_budget_s,
                "must be a finite number of seconds, at least 0",
            ));
        }
        Ok(())
    }
}
