//! How a plan starts and ends (docs/scenario.md, "[run]"): with the hand already at the seam
//! speed (the seam alone), or at rest, with a straight run-in before the seam and a run-out after
//! it along the seam's tangent lines.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, compact, finite};
use crate::limits::JointLimits;

/// Where the motion starts and ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Ends {
    /// The motion is the seam alone: the hand at the seam speed from the first sample to the last.
    #[default]
    Seam,
    /// The motion starts and ends at rest: a run-in accelerates the hand to the seam speed on the
    /// seam's tangent line before it, a run-out brings it to rest on the tangent line after it.
    Rest,
}

/// The `[run]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct RunSpec {
    /// `"seam"` (the default) or `"rest"`.
    pub ends: Ends,
    /// Length (m) of the stretch on which the hand accelerates from rest; none: the shortest
    /// that reaches the seam speed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub run_in_length: Option<f64>,
    /// Length (m) of the stretch on which the hand comes to rest; none: the shortest.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub run_out_length: Option<f64>,
    /// Length (m) travelled at the seam speed on the tangent line just before the seam (arc
    /// strike, purge).
    #[serde(skip_serializing_if = "is_zero")]
    pub lead_in: f64,
    /// Length (m) travelled at the seam speed on the tangent line just after the seam.
    #[serde(skip_serializing_if = "is_zero")]
    pub lead_out: f64,
    /// The joint configuration (rad, m for a prismatic joint) the arm starts from at rest: a
    /// transfer in joint space takes it to the run-in's start; none: the motion starts there.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start: Option<Vec<f64>>,
    /// The joint configuration the arm comes to rest at after the run-out, by a transfer from
    /// the run-out's end; none: the motion ends there.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub end: Option<Vec<f64>>,
}

/// A configuration as written in a message: `[0, -1.57, 1.57]`.
pub fn list_text(q: &[f64]) -> String {
    let values: Vec<String> = q.iter().map(|x| crate::error::compact_exact(*x)).collect();
    format!("[{}]", values.join(", "))
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// The longest run-in, run-out or lead (m) a scenario may ask for: far beyond any arm's reach.
pub const MAX_RUN_LENGTH: f64 = 100.0;

impl RunSpec {
    /// True for the default (the seam alone): the table is then left out of written scenarios.
    pub fn is_default(&self) -> bool {
        *self == RunSpec::default()
    }

    /// True when the motion starts and ends at rest.
    pub fn at_rest(&self) -> bool {
        self.ends == Ends::Rest
    }

    /// The given configurations, each with its field name: `run.start`, `run.end`.
    pub fn configurations(&self) -> impl Iterator<Item = (&'static str, &[f64])> {
        [("run.start", &self.start), ("run.end", &self.end)]
            .into_iter()
            .filter_map(|(field, q)| q.as_deref().map(|q| (field, q)))
    }

    /// Checks `run.start` and `run.end` against the arm's joints: one finite value per joint,
    /// within its position limits, and only for a motion from rest to rest. (Whether they keep
    /// the collision clearance is asked where the collision model is built.)
    pub fn validate_configurations(&self, limits: &[JointLimits]) -> Result<()> {
        for (field, q) in self.configurations() {
            let text = || list_text(q);
            if !self.at_rest() {
                return Err(Error::invalid(
                    field,
                    text(),
                    "means something only for a motion from rest to rest: set run.ends = \"rest\"",
                ));
            }
            if q.len() != limits.len() {
                return Err(Error::invalid(
                    field,
                    text(),
                    format!(
                        "needs one value per joint of the arm: {} values, not {}",
                        limits.len(),
                        q.len()
                    ),
                ));
            }
            for (i, (&qi, limit)) in q.iter().zip(limits).enumerate() {
                finite(&format!("{field}[{i}]"), qi)?;
                if !limit.admits_position(qi) {
                    return Err(Error::invalid(
                        field,
                        text(),
                        format!(
                            "joint {} at {} is outside its position limits [{}, {}]",
                            i + 1,
                            compact(qi),
                            compact(limit.position_min),
                            compact(limit.position_max)
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Checks every length; lengths and leads only mean something with `ends = "rest"`.
    pub fn validate(&self, periodic: bool) -> Result<()> {
        let lengths = [
            ("run.run_in_length", self.run_in_length, false),
            ("run.run_out_length", self.run_out_length, false),
            ("run.lead_in", Some(self.lead_in), true),
            ("run.lead_out", Some(self.lead_out), true),
        ];
        for (field, value, zero_allowed) in lengths {
            let Some(value) = value else { continue };
            finite(field, value)?;
            if value < 0.0 || (value == 0.0 && !zero_allowed) {
                let bound = if zero_allowed {
                    "at least 0"
                } else {
                    "greater than 0"
                };
                return Err(Error::invalid(field, value, format!("must be {bound} (m)")));
            }
            if value > MAX_RUN_LENGTH {
                return Err(Error::invalid(
                    field,
                    value,
                    format!("must be at most {MAX_RUN_LENGTH} m"),
                ));
            }
            if value > 0.0 && !self.at_rest() {
                return Err(Error::invalid(
                    field,
                    value,
                    "means something only for a motion from rest to rest: set run.ends = \"rest\"",
                ));
            }
        }
        if periodic && self.at_rest() {
            return Err(Error::invalid(
                "run.ends",
                "rest",
                "a periodic motion loops at the seam speed and has no rest: set planner.periodic = false or run.ends = \"seam\"",
            ));
        }
        Ok(())
    }
}
