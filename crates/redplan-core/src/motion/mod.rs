//! Plans as written out: dense samples of the motion, built from a planner's redundancy profile,
//! their certificate and the plan files.

pub mod certificate;
pub mod clearance;
pub mod plan_bound;
pub mod plan_file;
pub mod sample;

use crate::angle::wrap_angle;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::planar::arm::Arm;
use crate::planar::kinematics::Elbow;
use crate::prohibited::ra_bounds;
use crate::scenario::Scenario;
use crate::task::path::ArcLengthPath;
use crate::task::{ArmTask, Joints};
use certificate::Certificate;
pub use sample::Sample;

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
    /// How the speed was found when it is not the planner's own search (a task without
    /// redundancy is planned by time scaling alone); empty otherwise.
    #[serde(skip_serializing_if = "String::is_empty")]
    pub method: String,
    /// The resolution the search ended at (the global planner's stages), in words.
    #[serde(skip_serializing_if = "String::is_empty")]
    pub resolution: String,
    /// The global planner: the certified speed of its own search (dynamic programme and
    /// refinement), before the other planners' motions compete with it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub own_speed: Option<f64>,
    /// The global planner: the planner whose motion won, when not its own search (`paper,
    /// refined`: that planner's motion refined by the global planner).
    #[serde(skip_serializing_if = "String::is_empty")]
    pub source: String,
    /// The global planner: every candidate's certified speed.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub contenders: Vec<Contender>,
}

/// One planner's certified speed in the global planner's competition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Contender {
    /// Planner name.
    pub planner: String,
    /// Its certified speed (m/s).
    pub speed: f64,
}

/// A certified plan: the output contract of docs/outputs.md.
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
    /// The proven upper bound on any motion's speed and the plan's gap to it (docs/bound.md);
    /// skipped unless the caller computes it (its time is not in `stats`).
    #[serde(default)]
    pub bound: plan_bound::PlanBound,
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

    /// Writes the motion out as samples: joint states from the task, torques by its inverse
    /// dynamics, and the prohibited-area bounds F and G at each sample (both 0 for a task without
    /// redundancy, where Ra is identically 0).
    pub fn samples<const N: usize, T: ArmTask<N>>(
        &self,
        task: &T,
        path: &dyn ArcLengthPath,
    ) -> Result<Vec<Sample>> {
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
                task.pose(state.s, &point, state.eta, self.elbow)
                    .ok_or_else(|| Error::NoMotionFound {
                        reason: format!(
                            "the planned orientation {:.6} rad at s = {:.6} m is out of reach",
                            state.eta, state.s
                        ),
                    })?;
            let js = task.joint_state(&pose, &point, v, state.eta_dot, state.eta_ddot);
            let tau = task.torques(&pose, &js.qd, &js.qdd, true);
            let mut q = js.q;
            // The written motion must be continuous (a closed-form IK wraps its angles, a
            // periodic redundancy turns a joint by a whole turn at its cut).
            match out.last() {
                Some(prev) => unwrap_towards(&mut q, &prev.q),
                None if task.angles_up_to_turns() => q[0] = wrap_angle(q[0]),
                None => {}
            }
            let ra = js.ra();
            let (ra_min, ra_max) = if task.redundancy() == 0 {
                (0.0, 0.0)
            } else {
                // F and G from the same state with Ra removed from qdd.
                let qdd_free = js.qdd - js.null * ra;
                let bounds = ra_bounds(task, &pose, &js.qd, &qdd_free);
                (bounds.lower, bounds.upper)
            };
            let (x, y, z) = match path.position3(state.s) {
                Some([x, y, z]) => (x, y, Some(z)),
                None => (point.position.x, point.position.y, None),
            };
            out.push(Sample {
                t: state.t,
                s: state.s,
                x,
                y,
                z,
                eta: state.eta,
                rv: js.rv(),
                ra,
                ra_min,
                ra_max,
                q: q.iter().copied().collect(),
                qd: js.qd.iter().copied().collect(),
                qdd: js.qdd.iter().copied().collect(),
                tau: tau.iter().copied().collect(),
            });
        }
        Ok(out)
    }
}

/// Shifts each angle by a multiple of 2 pi to lie within pi of `reference`.
fn unwrap_towards<const N: usize>(q: &mut Joints<N>, reference: &[f64]) {
    for (qi, ri) in q.iter_mut().zip(reference) {
        *qi = ri + wrap_angle(*qi - ri);
    }
}

/// The CSV header for an n-link plan; `spatial` adds the tool point's z after x and y.
pub fn csv_header(n: usize, spatial: bool) -> Vec<String> {
    let position: &[&str] = if spatial { &["x", "y", "z"] } else { &["x", "y"] };
    let mut h: Vec<String> = ["t", "s"]
        .iter()
        .chain(position)
        .chain(&["eta", "rv", "ra", "ra_min", "ra_max"])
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
    /// The samples as CSV text with the header of docs/outputs.md, "Samples (CSV)".
    pub fn to_csv_string(&self) -> String {
        let n = self
            .samples
            .first()
            .map_or(self.scenario.arm.planar().map_or(0, Arm::dof), |s| s.q.len());
        let spatial = self.scenario.is_spatial();
        let mut text = csv_header(n, spatial).join(",");
        text.push('\n');
        for s in &self.samples {
            let position: &[f64] = if spatial {
                &[s.x, s.y, s.z.unwrap_or(f64::NAN)]
            } else {
                &[s.x, s.y]
            };
            let mut row: Vec<String> = [s.t, s.s]
                .iter()
                .chain(position)
                .chain(&[s.eta, s.rv, s.ra, s.ra_min, s.ra_max])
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
