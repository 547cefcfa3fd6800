//! Plans as written out: dense samples of the motion, built from a planner's redundancy profile,
//! their certificate and the plan files.

pub mod certificate;
pub mod clearance;
pub mod export;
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
    /// A plan at a speed asked (`plan --speed`): its worst-case torque headroom, 1 - the largest
    /// torque ratio of its certificate, the most the planner found at that speed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub headroom: Option<f64>,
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
    /// The joints' names, base to tool: a URDF arm's own, `joint1..n` for a planar arm. A file
    /// without them gets them from its scenario when read.
    #[serde(default)]
    pub joint_names: Vec<String>,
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
    /// A motion from rest to rest: where its run-in, seam and run-out lie; absent for the seam
    /// alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run: Option<RunTimes>,
    /// The motion, one row per time sample; a knot where the acceleration jumps appears as two
    /// rows with the same t (left and right limits).
    pub samples: Vec<Sample>,
}

/// Where the parts of a motion from rest to rest lie (docs/outputs.md, "Run-in and run-out").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunTimes {
    /// The interval [t0, t1] (s) in which the hand runs over the seam at the constant speed.
    pub seam_interval: [f64; 2],
    /// The length (m) on which the hand accelerates from rest, before the lead-in.
    pub run_in_length: f64,
    /// The length (m) on which the hand comes to rest, after the lead-out.
    pub run_out_length: f64,
    /// The stretch (m) at the seam speed just before the seam.
    pub lead_in: f64,
    /// The stretch (m) at the seam speed just after the seam.
    pub lead_out: f64,
    /// The whole motion's time (s), from rest to rest.
    pub duration: f64,
    /// The interval [0, t] (s) of the transfer from `run.start` to the run-in's start; absent
    /// without `run.start` (or when the run-in starts there).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transfer_in: Option<[f64; 2]>,
    /// The interval (s) of the transfer from the run-out's end to `run.end`; absent without
    /// `run.end`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transfer_out: Option<[f64; 2]>,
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

    /// The time reversal of a motion along the reversed path of arc length `length`
    /// ([`crate::planar::path::Path::reversed`]) as a motion along the path itself: s -> L - s,
    /// t -> T - t, eta kept, eta_dot negated, eta_ddot kept, the pieces in reverse order. Where the
    /// torques are even in the joint rates (planar arms, with or without gravity) it has the
    /// same torques at the same speed, so the certificate of the forward path can judge it.
    pub fn reversed(&self, length: f64) -> Motion {
        let end = self.pieces.last().and_then(|p| p.last()).map_or(0.0, |st| st.t);
        let pieces = self
            .pieces
            .iter()
            .rev()
            .map(|piece| {
                piece
                    .iter()
                    .rev()
                    .map(|st| RedundancyState {
                        t: (end - st.t).max(0.0),
                        s: (length - st.s).clamp(0.0, length),
                        eta: st.eta,
                        eta_dot: -st.eta_dot,
                        eta_ddot: st.eta_ddot,
                    })
                    .collect()
            })
            .collect();
        Motion {
            speed: self.speed,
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
            // periodic redundancy turns a joint by a whole turn at its cut); a joint with position
            // limits starts at the turn the task chose inside them.
            match out.last() {
                Some(prev) => unwrap_towards(&mut q, &prev.q),
                None if task.angles_up_to_turns() && !task.limits()[0].has_position_limits() => {
                    q[0] = wrap_angle(q[0])
                }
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
            let orientation =
                task.tool_orientation(q.as_slice(), out.last().and_then(|p| p.orientation.as_ref()));
            out.push(Sample {
                t: state.t,
                s: state.s,
                sd: None,
                sdd: None,
                x,
                y,
                z,
                orientation,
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
        if task.angles_up_to_turns() {
            turn_into_limits(&mut out, task.limits())?;
        }
        Ok(out)
    }
}

/// Shifts each joint with position limits, over the whole written motion, by the whole turns
/// that put all its samples inside the limits (none when they are already): every pose is
/// inside them up to turns, but a joint whose limits span a turn or more could have been
/// unwrapped past them. An error naming the joint when no turn fits: it winds farther than its
/// limits allow.
fn turn_into_limits(samples: &mut [Sample], limits: &[crate::limits::JointLimits]) -> Result<()> {
    use std::f64::consts::TAU;
    for (i, l) in limits.iter().enumerate().filter(|(_, l)| l.has_position_limits()) {
        let (lo, hi) = samples
            .iter()
            .map(|s| s.q[i])
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), q| {
                (lo.min(q), hi.max(q))
            });
        let fewest = ((l.position_min - lo) / TAU).ceil();
        let most = ((l.position_max - hi) / TAU).floor();
        if fewest > most {
            let compact = crate::error::compact;
            return Err(Error::NoMotionFound {
                reason: format!(
                    "joint {} moves over {} rad along the motion, more than its position limits [{}, {}] rad leave",
                    i + 1,
                    compact(hi - lo),
                    compact(l.position_min),
                    compact(l.position_max)
                ),
            });
        }
        let turns = 0.0_f64.clamp(fewest, most);
        if turns != 0.0 {
            for s in samples.iter_mut() {
                s.q[i] += TAU * turns;
            }
        }
    }
    Ok(())
}

/// The names of a scenario's joints, base to tool: a URDF arm's own (the chain between its base
/// and tool links), `joint1..n` for a planar arm.
pub fn joint_names(scenario: &Scenario) -> Result<Vec<String>> {
    match scenario.arm.urdf() {
        Some(urdf) => Ok(urdf.load()?.joint_names()),
        None => Ok(planar_joint_names(scenario.planar_arm("joint names")?.dof())),
    }
}

/// A planar arm's joint names, `joint1..n` from the base.
pub fn planar_joint_names(n: usize) -> Vec<String> {
    (1..=n).map(|i| format!("joint{i}")).collect()
}

/// Shifts each angle by a multiple of 2 pi to lie within pi of `reference`.
fn unwrap_towards<const N: usize>(q: &mut Joints<N>, reference: &[f64]) {
    for (qi, ri) in q.iter_mut().zip(reference) {
        *qi = ri + wrap_angle(*qi - ri);
    }
}

/// The CSV header for an n-link plan; `spatial` adds the tool point's z after x and y and the
/// tool orientation's quaternion qx, qy, qz, qw after it.
pub fn csv_header(n: usize, spatial: bool) -> Vec<String> {
    let position: &[&str] = if spatial {
        &["x", "y", "z", "qx", "qy", "qz", "qw"]
    } else {
        &["x", "y"]
    };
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
            let [qx, qy, qz, qw] = s.orientation.unwrap_or([f64::NAN; 4]);
            let position: &[f64] = if spatial {
                &[s.x, s.y, s.z.unwrap_or(f64::NAN), qx, qy, qz, qw]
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
