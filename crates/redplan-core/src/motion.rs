//! Plans as written out: dense samples of the motion, built from a planner's redundancy profile.

use std::f64::consts::{PI, TAU};

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::bounds::ra_bounds;
use crate::certificate::Certificate;
use crate::dynamics::inverse_dynamics;
use crate::error::{Error, Result};
use crate::kinematics::{Arm3, Elbow};
use crate::path::Path;
use crate::redundancy::Pose;
use crate::scenario::Scenario;

/// The redundancy at one instant: where the hand is on the path and the orientation's rates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RedundancyState {
    /// Time (s).
    pub t: f64,
    /// Arc length (m).
    pub s: f64,
    /// Hand orientation eta (rad).
    pub eta: f64,
    /// d eta / dt (rad/s).
    pub eta_dot: f64,
    /// d2 eta / dt2 (rad/s^2).
    pub eta_ddot: f64,
}

/// A planned motion before it is written out: smooth pieces whose ends meet in (q, qd); the
/// acceleration may jump from one piece to the next.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// Constant hand speed (m/s).
    pub speed: f64,
    /// Elbow branch used throughout.
    pub elbow: Elbow,
    /// Dense states of each smooth piece, first and last included.
    pub pieces: Vec<Vec<RedundancyState>>,
}

/// One row of the written trajectory (DESIGN.md sect. 5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// Arc length (m).
    pub s: f64,
    /// Hand x (m).
    pub x: f64,
    /// Hand y (m).
    pub y: f64,
    /// Hand orientation (rad).
    pub eta: f64,
    /// Redundant velocity U^T qd (rad/s).
    pub rv: f64,
    /// Redundant acceleration U^T qdd (rad/s^2).
    pub ra: f64,
    /// F: the largest lower bound on Ra from the torque limits (rad/s^2).
    pub ra_min: f64,
    /// G: the smallest upper bound on Ra from the torque limits (rad/s^2).
    pub ra_max: f64,
    /// Joint angles (rad).
    pub q: Vec<f64>,
    /// Joint rates (rad/s).
    pub qd: Vec<f64>,
    /// Joint accelerations (rad/s^2).
    pub qdd: Vec<f64>,
    /// Joint torques RNEA(q, qd, qdd) (N m).
    pub tau: Vec<f64>,
}

/// How a plan was found.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlanStats {
    /// Rollouts (path findings or profile evaluations) run.
    pub rollouts: u64,
    /// Wall time of the search (s).
    pub wall_time_s: f64,
    /// Worker threads used.
    pub threads: usize,
}

/// A certified plan: the output contract of DESIGN.md sect. 5.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plan {
    /// The constant hand speed (m/s) the certificate proves.
    pub speed: f64,
    /// Planner name: `paper`, `global`, `pinv` or `fixed`.
    pub planner: String,
    /// Elbow branch.
    pub elbow: Elbow,
    /// The full scenario used.
    pub scenario: Scenario,
    /// The independent check of the written samples.
    pub certificate: Certificate,
    /// Search statistics.
    #[serde(default)]
    pub stats: PlanStats,
    /// The motion, one row per time sample; a knot where the acceleration jumps appears as two
    /// rows with the same t (left and right limits).
    pub samples: Vec<Sample>,
}

impl Motion {
    /// The same geometric motion at another hand speed: the orientation as a function of s is
    /// kept, the time scale changes.
    pub fn at_speed(&self, speed: f64) -> Motion {
        let r = speed / self.speed;
        let pieces = self
            .pieces
            .iter()
            .map(|piece| {
                piece
                    .iter()
                    .map(|st| RedundancyState {
                        t: st.t / r,
                        s: st.s,
                        eta: st.eta,
                        eta_dot: st.eta_dot * r,
                        eta_ddot: st.eta_ddot * r * r,
                    })
                    .collect()
            })
            .collect();
        Motion {
            speed,
            elbow: self.elbow,
            pieces,
        }
    }

    /// Writes the motion out as samples: joint states by IK and A^-1, torques by RNEA, and the
    /// prohibited-area bounds F and G at each sample.
    pub fn samples(&self, scenario: &Scenario, path: &Path) -> Result<Vec<Sample>> {
        let arm = &scenario.arm;
        let arm3 = Arm3::new(arm).ok_or_else(|| Error::Unsupported {
            what: format!(
                "writing a plan for an arm with {} links (the planners need 3)",
                arm.dof()
            ),
        })?;
        let v = self.speed;
        let mut out: Vec<Sample> = Vec::with_capacity(self.pieces.iter().map(Vec::len).sum());
        let last_piece = self.pieces.len().saturating_sub(1);
        let states = self.pieces.iter().enumerate().flat_map(|(k, piece)| {
            let last = piece.len().saturating_sub(1);
            // A piece that ends at a path joint takes the curvature from its own side.
            piece
                .iter()
                .enumerate()
                .map(move |(m, st)| (st, m == last && k < last_piece))
        });
        for (state, left_limit) in states {
            let point = if left_limit {
                path.at_left(state.s)
            } else {
                path.at(state.s)
            };
            let pose =
                Pose::new(&arm3, &point, state.eta, self.elbow).ok_or_else(|| Error::NoMotionFound {
                    reason: format!(
                        "the planned orientation {:.6} rad at s = {:.6} m is out of reach",
                        state.eta, state.s
                    ),
                })?;
            let mut js = pose.joint_state(&arm3, &point, v, state.eta_dot, state.eta_ddot);
            // IK returns wrapped angles; the written motion must be continuous.
            match out.last() {
                Some(prev) => unwrap_towards(&mut js.q, &prev.q),
                None => js.q[0] = wrap_angle(js.q[0]),
            }
            let mut tau = [0.0; 3];
            inverse_dynamics(
                arm,
                js.q.as_slice(),
                js.qd.as_slice(),
                js.qdd.as_slice(),
                &mut tau,
            );
            let ra = js.ra();
            // F and G from the same state with Ra removed from qdd.
            let qdd_free = js.qdd - js.null * ra;
            let bounds = ra_bounds(arm, &js.q, &js.qd, &qdd_free, &js.null);
            out.push(Sample {
                t: state.t,
                s: state.s,
                x: point.position.x,
                y: point.position.y,
                eta: state.eta,
                rv: js.rv(),
                ra,
                ra_min: bounds.lower,
                ra_max: bounds.upper,
                q: to_vec(&js.q),
                qd: to_vec(&js.qd),
                qdd: to_vec(&js.qdd),
                tau: tau.to_vec(),
            });
        }
        Ok(out)
    }
}

/// The angle plus a multiple of 2 pi that lies in (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    let w = a - TAU * (a / TAU).round();
    if w <= -PI { w + TAU } else { w }
}

/// Shifts each angle by a multiple of 2 pi to lie within pi of `reference`.
fn unwrap_towards(q: &mut Vector3<f64>, reference: &[f64]) {
    for (qi, ri) in q.iter_mut().zip(reference) {
        *qi = ri + wrap_angle(*qi - ri);
    }
}

fn to_vec(v: &Vector3<f64>) -> Vec<f64> {
    v.iter().copied().collect()
}

/// The CSV header for an n-link plan.
pub fn csv_header(n: usize) -> Vec<String> {
    let mut h: Vec<String> = ["t", "s", "x", "y", "eta", "rv", "ra", "ra_min", "ra_max"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for name in ["q", "qd", "qdd", "tau"] {
        for i in 1..=n {
            h.push(format!("{name}{i}"));
        }
    }
    h
}

impl Plan {
    /// The samples as CSV text with the header of DESIGN.md sect. 5.
    pub fn to_csv_string(&self) -> String {
        let n = self.scenario.arm.dof();
        let mut text = csv_header(n).join(",");
        text.push('\n');
        for s in &self.samples {
            let mut row: Vec<String> = [s.t, s.s, s.x, s.y, s.eta, s.rv, s.ra, s.ra_min, s.ra_max]
                .iter()
                .map(|x| format!("{x:e}"))
                .collect();
            for col in [&s.q, &s.qd, &s.qdd, &s.tau] {
                row.extend(col.iter().map(|x| format!("{x:e}")));
            }
            text.push_str(&row.join(","));
            text.push('\n');
        }
        text
    }

    /// Pretty JSON of the whole plan.
    pub fn to_json_string(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }
}
