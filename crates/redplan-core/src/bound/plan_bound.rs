//! The `bound` block of a plan ([`PlanBound`], a plan's data in `crate::motion`) computed: the
//! proven bound aimed at the plan's speed, and the plan's gap to it.

use super::driver::{MAX_SPEED, upper_bound, upper_bound_above};
use super::settings::BoundSettings;
use crate::motion::plan_bound::{BoundStatus, PlanBound};
use crate::planner::Progress;
use crate::scenario::Scenario;

impl PlanBound {
    /// The block of a plan certified at `speed` (m/s) on `scenario`, computed with `settings`
    /// (its `time_budget_s` is the bound's budget; 0 skips the computation).
    pub fn compute(
        scenario: &Scenario,
        speed: f64,
        settings: &BoundSettings,
        progress: &dyn Progress,
    ) -> Self {
        if settings.time_budget_s == 0.0 {
            return PlanBound {
                why: "not computed (bound time budget 0)".to_string(),
                ..PlanBound::default()
            };
        }
        let mut block = PlanBound {
            time_budget_s: settings.time_budget_s,
            ..PlanBound::default()
        };
        // Aimed at the plan: the gap it is asked for is tested first (any bound is still proven).
        let report = if speed.is_finite() && speed > 0.0 && speed < MAX_SPEED {
            upper_bound_above(scenario, settings, speed, progress)
        } else {
            upper_bound(scenario, settings, progress)
        };
        match report {
            Ok(report) => {
                block.time_s = report.time_s;
                block.resolution = report.resolution;
                match report.upper_bound {
                    Some(b) => {
                        block.status = BoundStatus::Proven;
                        block.upper_bound = Some(b);
                        block.gap = Some(1.0 - speed / b);
                    }
                    None => {
                        block.status = BoundStatus::NotProven;
                        block.why = format!(
                            "no speed proven infeasible within {} s ({} refinement level(s) completed; docs/bound.md says why the over-approximation can survive)",
                            settings.time_budget_s, report.levels_completed
                        );
                    }
                }
            }
            Err(e) => {
                block.status = BoundStatus::Unsupported;
                block.why = e.to_string();
            }
        }
        block
    }
}
