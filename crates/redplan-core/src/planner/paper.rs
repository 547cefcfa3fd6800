//! The seed paper's planner: greedy path finding in the configuration space (sect. III-D) inside
//! a search over hand speeds (sect. III-E), with exact propagation of the redundancy.
//!
//! A rollout starts from (s = 0, eta0, Rv0) and holds Ra for dt at a time, choosing among the
//! five candidates of eq. (23) the one whose state after dt has the widest admissible interval
//! E = G - F; torques are checked at every integration substep of the step, not only at its end.

use std::collections::BTreeSet;

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::motion::{Motion, RedundancyState};
use crate::planar::kinematics::Elbow;
use crate::planar::path::PathPoint;
use crate::planner::{Found, Progress};
use crate::prohibited::{RaBounds, ra_bounds};
use crate::scenario::{PaperSettings, Propagation, Scenario};
use crate::task::path::ArcLengthPath;
use crate::task::{ArmTask, Joints};

/// The redundancy state a rollout carries: eta and, by propagation model, eta_dot (exact) or Rv
/// (the paper's simplification).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RolloutState {
    /// Time since the start (s).
    pub t: f64,
    /// Hand orientation (rad).
    pub eta: f64,
    /// eta_dot (rad/s) with exact propagation, Rv (rad/s) with the paper's.
    pub rate: f64,
}

/// What the bounds and the equations of motion say at one state.
#[derive(Debug, Clone, Copy)]
struct Evaluation<const N: usize> {
    bounds: RaBounds,
    /// d eta / dt.
    eta_rate: f64,
    /// d rate / dt = rate_base + rate_gain * Ra.
    rate_base: f64,
    rate_gain: f64,
    /// Joint rates and null vector (for Rv and the certificate's view).
    qd: Joints<N>,
    null: Joints<N>,
    /// With torque-rate limits: tau = c1 Ra + c2 as (c1, c2) (docs/design.md, "Smooth motion").
    torque: Option<(Joints<N>, Joints<N>)>,
}

/// Ra over one step: held constant (the paper's), or a ramp from the previous step's end value
/// when torque rates are limited.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Ramp {
    t0: f64,
    start: f64,
    slope: f64,
}

impl Ramp {
    fn hold(ra: f64) -> Self {
        Ramp {
            t0: 0.0,
            start: ra,
            slope: 0.0,
        }
    }

    /// Ra at time t; exactly the held value without a slope.
    fn at(&self, t: f64) -> f64 {
        if self.slope == 0.0 {
            self.start
        } else {
            self.start + self.slope * (t - self.t0)
        }
    }
}

/// The share of a joint's torque-rate limit a ramp of Ra may take by itself; the motion's own
/// change of torque at constant Ra takes the rest, and every substep checks the sum.
const RAMP_SHARE: f64 = 0.5;
/// The greedy keeps the torque rate between substep ends this far below the limit: inside a
/// substep the rate may rise a little above its chord.
const RATE_MARGIN: f64 = 0.02;

impl<const N: usize> Evaluation<N> {
    fn derivative(&self, ra: f64) -> (f64, f64) {
        (self.eta_rate, self.rate_base + self.rate_gain * ra)
    }
}

/// Where a point reached by [`Roller::advance`] lies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Side {
    /// Inside a smooth stretch (or at the end of a step).
    Inside,
    /// At a path joint, coming from before it.
    JointLeft,
    /// At a path joint, continuing past it.
    JointRight,
}

/// An arc length and its path point.
#[derive(Debug, Clone)]
struct PointAt {
    s: f64,
    point: PathPoint,
}

/// One integration substep of a step: where it ends and the path points it visits.
#[derive(Debug, Clone)]
struct Substep {
    t_end: f64,
    /// True when it ends at a path joint.
    at_joint: bool,
    /// Runge-Kutta's stages 2 and 3.
    middle: PointAt,
    /// Stage 4 (the left limit at a joint).
    stage4: PointAt,
    /// The end, from before a joint there.
    end_left: PointAt,
    /// The end past the joint, when it ends at one.
    end_right: Option<PointAt>,
}

/// One rollout's fixed data: task, path, speed and step.
#[derive(Debug, Clone)]
pub struct Roller<'a, const N: usize, T: ArmTask<N>> {
    task: &'a T,
    path: &'a dyn ArcLengthPath,
    speed: f64,
    dt: f64,
    substeps: usize,
    propagation: Propagation,
    elbow: Elbow,
    /// Torque-rate limits per joint (N m/s, infinite where none); `None`: the paper's held Ra.
    rate_limits: Option<Joints<N>>,
}

/// How a rollout ended.
#[derive(Debug, Clone, PartialEq)]
pub enum RolloutEnd {
    /// Reached the end of the path with these Ra, one per step.
    Reached {
        /// Ra held on each step.
        controls: Vec<f64>,
        /// Smallest E = G - F met at a step end.
        min_margin: f64,
    },
    /// Entered the prohibited area at arc length `s`.
    Failed {
        /// Where.
        s: f64,
        /// The two joints whose limits left no admissible Ra (0-based; equal when one joint's
        /// torque is out of reach of Ra).
        joints: (usize, usize),
    },
}

/// Ra candidates of eq. (23), in the paper's order.
fn candidates(b: &RaBounds) -> [f64; 5] {
    let mid = 0.5 * (b.upper + b.lower);
    let quarter = 0.25 * (b.upper - b.lower);
    [mid, mid + quarter, mid - quarter, b.upper, b.lower]
}

impl<'a, const N: usize, T: ArmTask<N>> Roller<'a, N, T> {
    /// A rollout at hand speed `speed` on branch `elbow`.
    pub fn new(
        task: &'a T,
        path: &'a dyn ArcLengthPath,
        settings: &PaperSettings,
        speed: f64,
        elbow: Elbow,
    ) -> Self {
        Roller {
            task,
            path,
            speed,
            dt: settings.dt,
            substeps: settings.substeps,
            propagation: settings.propagation,
            elbow,
            rate_limits: None,
        }
    }

    /// The same rollout with Ra ramped so that the torques change no faster than the task's
    /// torque-rate limits (unchanged without any).
    pub fn with_rate_limits(mut self) -> Self {
        let limits = self.task.limits();
        if limits.len() == N && limits.iter().any(|l| l.torque_rate_max.is_some()) {
            self.rate_limits = Some(Joints::<N>::from_fn(|i, _| {
                limits[i].torque_rate_max.unwrap_or(f64::INFINITY)
            }));
        }
        self
    }

    /// The equations of motion at a state, and (with `with_bounds`) F and G there; the bounds
    /// cost two RNEA passes, which the inner Runge-Kutta stages do not need.
    fn evaluate_with(&self, st: &RolloutState, left_limit: bool, with_bounds: bool) -> Option<Evaluation<N>> {
        let at = self.point_at(st.t, left_limit);
        self.evaluate_at(st, &at, with_bounds)
    }

    /// The arc length at time `t` and its path point (the left limit at a joint when asked).
    fn point_at(&self, t: f64, left_limit: bool) -> PointAt {
        let s = (self.speed * t).min(self.path.length());
        let point = if left_limit {
            self.path.at_left(s)
        } else {
            self.path.at(s)
        };
        PointAt { s, point }
    }

    /// [`Roller::evaluate_with`] at a path point already computed (the five candidates of a step
    /// visit the same points).
    #[inline]
    fn evaluate_at(&self, st: &RolloutState, at: &PointAt, with_bounds: bool) -> Option<Evaluation<N>> {
        let v = self.speed;
        let (s, point) = (at.s, &at.point);
        let task = self.task;
        let pose = task.pose_for_rates(s, point, st.eta, self.elbow)?;
        let null = pose.null;
        // qd = qd_eta0 + g eta_dot with g = pose.eta_column; U^T g converts between Rv and eta_dot.
        let u_g = null.dot(&pose.eta_column);
        let qd = match self.propagation {
            Propagation::Exact => task.joint_rates(&pose, point, v, st.rate),
            Propagation::Paper => {
                let any = task.joint_rates(&pose, point, v, 0.0);
                any - null * null.dot(&any) + null * st.rate
            }
        };
        // qdd at eta_ddot = 0, and at Ra = 0 (its part along U removed).
        let qdd_eta0 = task.joint_accelerations(&pose, point, v, &qd, 0.0);
        let along = null.dot(&qdd_eta0);
        let qdd_free = qdd_eta0 - null * along;
        let bounds = if with_bounds {
            ra_bounds(task, &pose, &qd, &qdd_free)
        } else {
            RaBounds::unbounded()
        };
        let (eta_rate, rate_base, rate_gain) = match self.propagation {
            // Ra = U^T qdd = along + u_g eta_ddot.
            Propagation::Exact => (st.rate, -along / u_g, 1.0 / u_g),
            Propagation::Paper => {
                let any = task.joint_rates(&pose, point, v, 0.0);
                ((null.dot(&qd) - null.dot(&any)) / u_g, 0.0, 1.0)
            }
        };
        let torque = (with_bounds && self.rate_limits.is_some()).then(|| {
            (
                task.torques(&pose, &Joints::<N>::zeros(), &null, false),
                task.torques(&pose, &qd, &qdd_free, true),
            )
        });
        Some(Evaluation {
            bounds,
            eta_rate,
            rate_base,
            rate_gain,
            qd,
            null,
            torque,
        })
    }

    fn evaluate(&self, st: &RolloutState, left_limit: bool) -> Option<Evaluation<N>> {
        self.evaluate_with(st, left_limit, true)
    }

    /// The rollout state for initial orientation eta0 and redundant velocity Rv0.
    pub fn initial_state(&self, eta0: f64, rv0: f64) -> Option<RolloutState> {
        let rate = match self.propagation {
            Propagation::Paper => rv0,
            Propagation::Exact => {
                // The eta rate of qd = J+ f' v + U Rv0.
                let point = self.path.at(0.0);
                let pose = self.task.pose_for_rates(0.0, &point, eta0, self.elbow)?;
                let any = self.task.joint_rates(&pose, &point, self.speed, 0.0);
                (rv0 - pose.null.dot(&any)) / pose.null.dot(&pose.eta_column)
            }
        };
        Some(RolloutState {
            t: 0.0,
            eta: eta0,
            rate,
        })
    }

    /// The substeps of a step of `h` seconds from `t0`: `substeps` classical Runge-Kutta
    /// substeps, cut also at the path's joints inside the step (where the curvature jumps), so
    /// that no substep straddles one; with the path points each visits.
    fn substeps_of(&self, t0: f64, h: f64, substeps: usize) -> Vec<Substep> {
        let t1 = t0 + h;
        let tol = 1e-9 * h;
        let mut marks: Vec<(f64, bool)> = (1..=substeps)
            .map(|k| (t0 + h * k as f64 / substeps as f64, false))
            .collect();
        for &j in self.path.joints() {
            let tj = j / self.speed;
            if tj > t0 + tol && tj < t1 - tol {
                // A joint replaces a substep end that falls on it.
                marks.retain(|(t, _)| (t - tj).abs() > tol);
                marks.push((tj, true));
            }
        }
        marks.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut t = t0;
        marks
            .into_iter()
            .map(|(t_end, at_joint)| {
                let dh = t_end - t;
                let stage4 = t + dh;
                let end_left = self.point_at(t_end, true);
                let substep = Substep {
                    t_end,
                    at_joint,
                    middle: self.point_at(t + 0.5 * dh, false),
                    stage4: if stage4 == t_end {
                        end_left.clone()
                    } else {
                        self.point_at(stage4, true)
                    },
                    end_right: at_joint.then(|| self.point_at(t_end, false)),
                    end_left,
                };
                t = t_end;
                substep
            })
            .collect()
    }

    /// Holds `ra` from `start` through `substeps` (of one step, from [`Roller::substeps_of`]).
    /// With `check`, fails (None) as soon as a substep end, or either side of a joint, lies
    /// outside F <= ra <= G. Calls `visit` at every point reached and returns the end state and
    /// its evaluation (past the joint when the step ends at one).
    fn advance(
        &self,
        start: &RolloutState,
        first: &Evaluation<N>,
        ramp: Ramp,
        substeps: &[Substep],
        check: bool,
        mut visit: impl FnMut(&RolloutState, &Evaluation<N>, Side),
    ) -> Option<(RolloutState, Evaluation<N>)> {
        let mut st = *start;
        let mut ev = *first;
        // The torque at the last substep end, for the rate to the next.
        let torque_at = |ev: &Evaluation<N>, t: f64| ev.torque.map(|(c1, c2)| c1 * ramp.at(t) + c2);
        let mut last_torque = torque_at(first, start.t).map(|tau| (start.t, tau));
        for sub in substeps {
            let dh = sub.t_end - st.t;
            let stage = |s: &RolloutState, d: (f64, f64), f: f64| RolloutState {
                t: s.t + f * dh,
                eta: s.eta + f * dh * d.0,
                rate: s.rate + f * dh * d.1,
            };
            let (ra0, ra_mid, ra1) = (ramp.at(st.t), ramp.at(st.t + 0.5 * dh), ramp.at(sub.t_end));
            let k1 = ev.derivative(ra0);
            let k2 = self
                .evaluate_at(&stage(&st, k1, 0.5), &sub.middle, false)?
                .derivative(ra_mid);
            let k3 = self
                .evaluate_at(&stage(&st, k2, 0.5), &sub.middle, false)?
                .derivative(ra_mid);
            let k4 = self
                .evaluate_at(&stage(&st, k3, 1.0), &sub.stage4, false)?
                .derivative(ra1);
            st = RolloutState {
                t: sub.t_end,
                eta: st.eta + dh / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0),
                rate: st.rate + dh / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1),
            };
            // The substep ends on the side it came from; past a joint the next one starts on the
            // other side, and both must admit ra.
            ev = self.evaluate_at(&st, &sub.end_left, true)?;
            if check && !ev.bounds.admits(ra1) {
                return None;
            }
            if let (Some(limits), Some((t_last, tau_last)), Some(tau)) =
                (&self.rate_limits, last_torque, torque_at(&ev, st.t))
            {
                let too_fast = (0..N).any(|i| {
                    (tau[i] - tau_last[i]).abs() > (1.0 - RATE_MARGIN) * limits[i] * (st.t - t_last)
                });
                if check && too_fast {
                    return None;
                }
                last_torque = Some((st.t, tau));
            }
            let side = if sub.at_joint {
                Side::JointLeft
            } else {
                Side::Inside
            };
            visit(&st, &ev, side);
            if let Some(right) = &sub.end_right {
                ev = self.evaluate_at(&st, right, true)?;
                if check && !ev.bounds.admits(ra1) {
                    return None;
                }
                // The curvature's jump moves the torque whatever Ra does: the certificate names it.
                last_torque = torque_at(&ev, st.t).map(|tau| (st.t, tau));
                visit(&st, &ev, Side::JointRight);
            }
        }
        Some((st, ev))
    }

    /// Step lengths covering the path: dt each, the last one shortened to end at L.
    fn steps(&self) -> Vec<f64> {
        let total = self.path.length() / self.speed;
        let full = (total / self.dt * (1.0 - 1e-12)).floor() as usize;
        let mut steps = vec![self.dt; full];
        let rest = total - full as f64 * self.dt;
        if rest > 1e-12 * total {
            steps.push(rest);
        }
        steps
    }

    /// Greedy path finding from one initial state.
    pub fn rollout(&self, start: RolloutState) -> RolloutEnd {
        let failed = |s: f64, b: &RaBounds| RolloutEnd::Failed {
            s,
            joints: (b.lower_joint, b.upper_joint),
        };
        let Some(mut ev) = self.evaluate(&start, false) else {
            return RolloutEnd::Failed {
                s: 0.0,
                joints: (0, 0),
            };
        };
        if ev.bounds.is_prohibited() {
            return failed(0.0, &ev.bounds);
        }
        let mut st = start;
        let steps = self.steps();
        let mut controls = Vec::with_capacity(steps.len() + 1);
        // A ramp starts from the middle of the admissible interval; its controls are Ra at the
        // start and at every step's end.
        let mut ra_last = candidates(&ev.bounds)[0];
        if self.rate_limits.is_some() {
            controls.push(ra_last);
        }
        let mut min_margin = f64::INFINITY;
        for h in steps {
            let substeps = self.substeps_of(st.t, h, self.substeps);
            let mut best: Option<(f64, RolloutState, Evaluation<N>)> = None;
            for (ra, ramp) in self.step_controls(&ev, ra_last, st.t, h) {
                if let Some((next, next_ev)) = self.advance(&st, &ev, ramp, &substeps, true, |_, _, _| {})
                    && best
                        .as_ref()
                        .is_none_or(|(_, _, b)| next_ev.bounds.margin() > b.bounds.margin())
                {
                    best = Some((ra, next, next_ev));
                }
            }
            let Some((ra, next, next_ev)) = best else {
                return failed(self.speed * st.t, &ev.bounds);
            };
            controls.push(ra);
            ra_last = ra;
            min_margin = min_margin.min(next_ev.bounds.margin());
            st = next;
            // A new step starts on the right side of a path joint: the evaluation at the step's
            // end is that side's unless the end lies at a joint without being cut there.
            ev = if self.path.at_joint(self.speed * st.t) {
                match self.evaluate(&st, false) {
                    Some(e) => e,
                    None => return failed(self.speed * st.t, &next_ev.bounds),
                }
            } else {
                next_ev
            };
        }
        RolloutEnd::Reached { controls, min_margin }
    }

    /// The Ra of a step's candidates and how each is held from `t0` over `h`: the five of eq. (23)
    /// held; with torque-rate limits, ramps from `ra_last` towards each of them and towards
    /// holding `ra_last`, their slope capped by [`RAMP_SHARE`] of the limits through c1 = M U.
    fn step_controls(&self, ev: &Evaluation<N>, ra_last: f64, t0: f64, h: f64) -> Vec<(f64, Ramp)> {
        let targets = candidates(&ev.bounds);
        let (Some(limits), Some((c1, _))) = (&self.rate_limits, ev.torque) else {
            return targets.iter().map(|&ra| (ra, Ramp::hold(ra))).collect();
        };
        let slope_max = (0..N)
            .map(|i| RAMP_SHARE * limits[i] / c1[i].abs())
            .fold(f64::INFINITY, f64::min);
        let mut out: Vec<(f64, Ramp)> = Vec::with_capacity(targets.len() + 1);
        for target in targets.into_iter().chain([ra_last]) {
            let slope = ((target - ra_last) / h).clamp(-slope_max, slope_max);
            let end = ra_last + slope * h;
            if out.iter().all(|(ra, _)| *ra != end) {
                out.push((
                    end,
                    Ramp {
                        t0,
                        start: ra_last,
                        slope,
                    },
                ));
            }
        }
        out
    }

    /// The motion a successful rollout describes, integrated again with `points` substeps per
    /// step; each step, and each part of a step between path joints, is one smooth piece.
    pub fn motion(&self, start: RolloutState, controls: &[f64], points: usize) -> Option<Motion> {
        let mut pieces = Vec::with_capacity(controls.len());
        let mut st = start;
        let mut ev = self.evaluate(&st, false)?;
        let ramped = self.rate_limits.is_some();
        for (k, h) in self.steps().into_iter().enumerate() {
            let ramp = if ramped {
                let (&start, &end) = (controls.get(k)?, controls.get(k + 1)?);
                Ramp {
                    t0: st.t,
                    start,
                    slope: (end - start) / h,
                }
            } else {
                Ramp::hold(*controls.get(k)?)
            };
            let mut piece = vec![self.record(&st, &ev, ramp.at(st.t), Side::Inside)];
            let substeps = self.substeps_of(st.t, h, points);
            let (end, _) = self.advance(&st, &ev, ramp, &substeps, false, |s, e, side| {
                if side == Side::JointRight {
                    pieces.push(std::mem::take(&mut piece));
                }
                piece.push(self.record(s, e, ramp.at(s.t), side));
            })?;
            pieces.push(piece);
            st = end;
            ev = self.evaluate(&st, false)?;
        }
        Some(Motion {
            speed: self.speed,
            elbow: self.elbow,
            pieces,
        })
    }

    /// The redundancy state with the orientation acceleration of the motion actually produced.
    fn record(&self, st: &RolloutState, ev: &Evaluation<N>, ra: f64, side: Side) -> RedundancyState {
        let eta_ddot = match self.propagation {
            Propagation::Exact => ev.rate_base + ev.rate_gain * ra,
            // With d(Rv)/dt = Ra imposed, eta_dot = sum(qd(t, eta, Rv)) and its true derivative
            // follows by differences along the motion.
            Propagation::Paper => self.paper_eta_ddot(st, ev, ra, side),
        };
        RedundancyState {
            t: st.t,
            s: self.speed * st.t,
            eta: st.eta,
            eta_dot: ev.eta_rate,
            eta_ddot,
        }
    }

    fn paper_eta_ddot(&self, st: &RolloutState, ev: &Evaluation<N>, ra: f64, side: Side) -> f64 {
        let eps = 1e-7 * self.dt;
        let (d_eta, d_rate) = ev.derivative(ra);
        let shifted = |f: f64| RolloutState {
            t: st.t + f * eps,
            eta: st.eta + f * eps * d_eta,
            rate: st.rate + f * eps * d_rate,
        };
        // One-sided at the ends of the path, where s would leave [0, L].
        let end = self.path.length() / self.speed;
        let forward = (st.t + eps <= end && side != Side::JointLeft)
            .then(|| self.evaluate(&shifted(1.0), false).map(|e| e.eta_rate))
            .flatten();
        let backward = (st.t - eps >= 0.0 && side != Side::JointRight)
            .then(|| self.evaluate(&shifted(-1.0), true).map(|e| e.eta_rate))
            .flatten();
        match (backward, forward) {
            (Some(b), Some(f)) => (f - b) / (2.0 * eps),
            (None, Some(f)) => (f - ev.eta_rate) / eps,
            (Some(b), None) => (ev.eta_rate - b) / eps,
            (None, None) => f64::NAN,
        }
    }

    /// Rv = U^T qd at a state (for reporting initial states).
    pub fn rv(&self, st: &RolloutState) -> Option<f64> {
        let ev = self.evaluate(st, false)?;
        Some(ev.null.dot(&ev.qd))
    }
}

/// A point of the initial-state lattice: indices at the finest spacing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
struct Seed {
    elbow: Elbow,
    eta: i64,
    rv: i64,
}

/// The lattice of initial states: the sparse grid and its refinements down to the finest spacing.
#[derive(Debug, Clone)]
struct Lattice {
    eta_step: f64,
    rv_lo: f64,
    rv_step: f64,
    /// Points of the finest lattice per cell of the sparse grid.
    stride: i64,
    eta_period: i64,
    rv_max: i64,
}

impl Lattice {
    fn new(settings: &PaperSettings) -> Self {
        let stride = 1i64 << settings.densify_levels;
        let eta_cell = std::f64::consts::TAU / settings.eta_count as f64;
        let rv_cell = if settings.rv_count > 1 {
            (settings.rv_range[1] - settings.rv_range[0]) / (settings.rv_count - 1) as f64
        } else {
            0.0
        };
        Lattice {
            eta_step: eta_cell / stride as f64,
            rv_lo: if settings.rv_count > 1 {
                settings.rv_range[0]
            } else {
                0.5 * (settings.rv_range[0] + settings.rv_range[1])
            },
            rv_step: rv_cell / stride as f64,
            stride,
            eta_period: settings.eta_count as i64 * stride,
            rv_max: (settings.rv_count as i64 - 1) * stride,
        }
    }

    fn sparse(&self, elbow: Elbow, settings: &PaperSettings) -> Vec<Seed> {
        let mut out = Vec::new();
        for i in 0..settings.eta_count as i64 {
            for j in 0..settings.rv_count as i64 {
                out.push(Seed {
                    elbow,
                    eta: i * self.stride,
                    rv: j * self.stride,
                });
            }
        }
        out
    }

    /// The sparse grid over every branch of the task.
    fn sparse_all<const N: usize, T: ArmTask<N>>(&self, task: &T, settings: &PaperSettings) -> Vec<Seed> {
        task.branches()
            .iter()
            .flat_map(|&e| self.sparse(e, settings))
            .collect()
    }

    fn values(&self, seed: &Seed) -> (f64, f64) {
        (
            -std::f64::consts::PI + seed.eta as f64 * self.eta_step,
            self.rv_lo + seed.rv as f64 * self.rv_step,
        )
    }

    /// The 8 neighbours at `spacing` lattice units, eta wrapping around, Rv kept in range.
    fn neighbours(&self, seed: &Seed, spacing: i64) -> impl Iterator<Item = Seed> + '_ {
        let seed = *seed;
        (-1..=1)
            .flat_map(move |di| (-1..=1).map(move |dj| (di, dj)))
            .filter_map(move |(di, dj)| {
                if di == 0 && dj == 0 {
                    return None;
                }
                let rv = seed.rv + dj * spacing;
                (0..=self.rv_max).contains(&rv).then(|| Seed {
                    elbow: seed.elbow,
                    eta: (seed.eta + di * spacing).rem_euclid(self.eta_period),
                    rv,
                })
            })
    }
}

/// Result of trying one set of initial states at one speed.
#[derive(Debug, Clone)]
pub struct SpeedTrial {
    /// Hand speed (m/s).
    pub speed: f64,
    /// Initial states that reached the end, with their controls and smallest margin.
    successes: Vec<(Seed, Vec<f64>, f64)>,
    /// The failure that got farthest along the path: (s, joints).
    pub farthest_failure: Option<(f64, (usize, usize))>,
    /// Rollouts run.
    pub rollouts: u64,
}

impl SpeedTrial {
    /// Number of initial states that reached the end.
    pub fn success_count(&self) -> usize {
        self.successes.len()
    }
}

/// The search over one speed: roll out `seeds` (stopping once `carried` succeed), densify around
/// the successes while they are few, keep the `carried` with the widest margins.
fn try_speed<const N: usize, T: ArmTask<N>>(
    task: &T,
    scenario: &Scenario,
    path: &dyn ArcLengthPath,
    lattice: &Lattice,
    seeds: Vec<Seed>,
    speed: f64,
    progress: &dyn Progress,
) -> SpeedTrial {
    let settings = &scenario.planner.paper;
    let roll = |seed: &Seed| -> RolloutEnd {
        let (eta0, rv0) = lattice.values(seed);
        let roller = Roller::new(task, path, settings, speed, seed.elbow).with_rate_limits();
        let end = roller
            .initial_state(eta0, rv0)
            .map(|st| roller.rollout(st))
            .unwrap_or(RolloutEnd::Failed {
                s: 0.0,
                joints: (0, 0),
            });
        progress.advance(1);
        end
    };
    let mut tried: BTreeSet<Seed> = seeds.iter().copied().collect();
    let mut trial = SpeedTrial {
        speed,
        successes: Vec::new(),
        farthest_failure: None,
        rollouts: 0,
    };
    let mut batch = seeds;
    let mut level = 0;
    loop {
        // Chunk by chunk, each a uniform subsample of the batch, until enough have succeeded: the
        // chunks are fixed by the batch alone, so the result does not depend on the threads.
        let chunks = if settings.carried == 0 {
            1
        } else {
            batch.len().div_ceil(ROLLOUT_CHUNK).max(1)
        };
        for chunk in 0..chunks {
            let members: Vec<Seed> = batch.iter().skip(chunk).step_by(chunks).copied().collect();
            let ends: Vec<RolloutEnd> = members.par_iter().map(roll).collect();
            trial.rollouts += members.len() as u64;
            for (seed, end) in members.iter().zip(ends) {
                match end {
                    RolloutEnd::Reached { controls, min_margin } => {
                        trial.successes.push((*seed, controls, min_margin))
                    }
                    RolloutEnd::Failed { s, joints } => {
                        if trial.farthest_failure.is_none_or(|(fs, _)| s > fs) {
                            trial.farthest_failure = Some((s, joints));
                        }
                    }
                }
            }
            if settings.carried > 0 && trial.successes.len() >= settings.carried {
                break;
            }
        }
        if trial.successes.is_empty()
            || trial.successes.len() >= settings.min_successes
            || level >= settings.densify_levels
        {
            break;
        }
        // Few successes: add their 8-neighbours on a grid twice as fine.
        level += 1;
        let spacing = lattice.stride >> level;
        let mut next = BTreeSet::new();
        for (seed, _, _) in &trial.successes {
            for nb in lattice.neighbours(seed, spacing) {
                if !tried.contains(&nb) {
                    next.insert(nb);
                }
            }
        }
        tried.extend(next.iter().copied());
        batch = next.into_iter().collect();
        if batch.is_empty() {
            break;
        }
    }
    if settings.carried > 0 && trial.successes.len() > settings.carried {
        // Keep the widest margins (ties: the first seed), the ones the motion is chosen from.
        trial
            .successes
            .sort_by(|a, b| b.2.total_cmp(&a.2).then(a.0.cmp(&b.0)));
        trial.successes.truncate(settings.carried);
    }
    trial.successes.sort_by_key(|(seed, _, _)| *seed);
    if std::env::var("REDPLAN_DEBUG_LEVELS").is_ok() {
        eprintln!(
            "level {speed:.5}: {} rollouts, {} successes",
            trial.rollouts,
            trial.successes.len()
        );
    }
    trial
}

/// Initial states rolled out together before a speed checks whether it has enough successes
/// (`carried`): enough parallel work for many cores, a small part of the default's sparse grid.
const ROLLOUT_CHUNK: usize = 64;
const KEPT_LEVELS: usize = PaperSettings::KEPT_LEVELS;
const OUTPUT_POINTS: usize = PaperSettings::OUTPUT_POINTS;
/// Successful speed levels in a row after which the speed increment doubles.
const GROWTH_STREAK: usize = 4;
/// Times the start speed is halved when nothing succeeds there.
const START_HALVINGS: usize = 8;

/// The paper's speed search (sect. III-E, Fig. 3).
pub fn search<const N: usize, T: ArmTask<N>>(
    task: &T,
    scenario: &Scenario,
    path: &dyn ArcLengthPath,
    progress: &dyn Progress,
) -> Result<Found> {
    let settings = &scenario.planner.paper;
    let lattice = Lattice::new(settings);
    let sparse = lattice.sparse_all(task, settings);
    progress.phase("paper: speed search", 0);
    let mut rollouts = 0;
    // The start speed: halved until some initial state finds a path.
    let mut speed = settings.speed_start;
    let mut trial = try_speed(task, scenario, path, &lattice, sparse.clone(), speed, progress);
    rollouts += trial.rollouts;
    for _ in 0..START_HALVINGS {
        if trial.success_count() > 0 {
            break;
        }
        speed /= 2.0;
        trial = try_speed(task, scenario, path, &lattice, sparse.clone(), speed, progress);
        rollouts += trial.rollouts;
    }
    if trial.success_count() == 0 {
        let (s, (a, b)) = trial.farthest_failure.unwrap_or((0.0, (0, 0)));
        return Err(Error::NoMotionFound {
            reason: format!(
                "the paper planner found no path even at {} m/s; the farthest rollout entered the prohibited area at s = {s:.6} m, where the limits of {} admit no Ra",
                crate::error::compact(speed),
                super::joints_text(&[a + 1, b + 1])
            ),
        });
    }
    let mut kept: Vec<SpeedTrial> = vec![trial];
    let mut step = settings.speed_step;
    // Successes in a row at the current increment: a long run of them means the answer is far
    // above (a straight seam runs tens of m/s), so the increment doubles, keeping the number of
    // levels logarithmic in the speed rather than linear.
    let mut streak = 0;
    loop {
        let last = &kept[kept.len() - 1];
        let seeds: Vec<Seed> = last.successes.iter().map(|(s, _, _)| *s).collect();
        let next = try_speed(task, scenario, path, &lattice, seeds, last.speed + step, progress);
        rollouts += next.rollouts;
        if next.success_count() > 0 {
            kept.push(next);
            if kept.len() > KEPT_LEVELS {
                kept.remove(0);
            }
            streak += 1;
            if streak == GROWTH_STREAK {
                step *= 2.0;
                streak = 0;
            }
        } else if step / 2.0 >= settings.speed_resolution * (1.0 - 1e-9) {
            step /= 2.0;
            streak = 0;
        } else {
            break;
        }
    }
    let candidates = kept
        .iter()
        .rev()
        .filter_map(|trial| best_motion(task, scenario, path, &lattice, trial))
        .collect();
    Ok(Found {
        candidates,
        rollouts,
        resolution: String::new(),
    })
}

/// The success with the widest smallest margin (ties: the first seed), written as a motion.
fn best_motion<const N: usize, T: ArmTask<N>>(
    task: &T,
    scenario: &Scenario,
    path: &dyn ArcLengthPath,
    lattice: &Lattice,
    trial: &SpeedTrial,
) -> Option<Motion> {
    let (seed, controls, _) = trial
        .successes
        .iter()
        .fold(None::<&(Seed, Vec<f64>, f64)>, |best, x| match best {
            Some(b) if b.2 >= x.2 => Some(b),
            _ => Some(x),
        })?;
    let roller = Roller::new(task, path, &scenario.planner.paper, trial.speed, seed.elbow).with_rate_limits();
    let (eta0, rv0) = lattice.values(seed);
    roller.motion(roller.initial_state(eta0, rv0)?, controls, OUTPUT_POINTS)
}

/// Tries one hand speed with the paper's initial grid and densification.
pub fn trial_at_speed<const N: usize, T: ArmTask<N>>(
    task: &T,
    scenario: &Scenario,
    path: &dyn ArcLengthPath,
    speed: f64,
    progress: &dyn Progress,
) -> (SpeedTrial, Option<Motion>) {
    let settings = &scenario.planner.paper;
    let lattice = Lattice::new(settings);
    let sparse = lattice.sparse_all(task, settings);
    let trial = try_speed(task, scenario, path, &lattice, sparse, speed, progress);
    let motion = best_motion(task, scenario, path, &lattice, &trial);
    (trial, motion)
}

#[cfg(test)]
#[allow(clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use crate::planner::{NoProgress, PlannerKind, plan};
    use crate::task::PreparedTask;

    /// One speed of the scaled search stops once `carried` initial states succeed and keeps that
    /// many; the paper's exact procedure (`carried = 0`) tries them all and keeps every success.
    #[test]
    #[cfg_attr(debug_assertions, ignore = "seconds unoptimised: run with --release")]
    fn a_speed_stops_after_enough_successes_and_keeps_that_many() {
        let exact = {
            let mut s = Scenario::paper();
            s.planner.paper.carried = 0;
            s
        };
        let scaled = Scenario::paper();
        let (task, path) = crate::task::prepare(&scaled).expect("task");
        let PreparedTask::Planar3(task) = task else {
            panic!("the paper's arm is a 3-link task")
        };
        let at = |s: &Scenario| trial_at_speed(&task, s, &path, s.planner.paper.speed_start, &NoProgress).0;
        let (all, capped) = (at(&exact), at(&scaled));
        let sparse = (2 * scaled.planner.paper.eta_count * scaled.planner.paper.rv_count) as u64;
        let carried = scaled.planner.paper.carried;
        assert_eq!(
            all.rollouts, sparse,
            "the exact procedure tries the whole sparse grid"
        );
        assert!(all.success_count() > carried, "{} successes", all.success_count());
        assert_eq!(capped.success_count(), carried);
        assert!(
            capped.rollouts < sparse / 2,
            "{} of {sparse} initial states tried",
            capped.rollouts
        );
    }

    /// On the default the scaled search reaches the speed of the paper's exact procedure.
    #[test]
    #[cfg_attr(debug_assertions, ignore = "seconds unoptimised: run with --release")]
    fn the_scaled_search_keeps_the_exact_procedures_speed_on_the_default() {
        let mut exact = Scenario::paper();
        exact.planner.paper.carried = 0;
        let run = |s: &Scenario| plan(s, PlannerKind::Paper, &NoProgress).expect("paper plan");
        let (scaled, exact) = (run(&Scenario::paper()), run(&exact));
        assert!(scaled.certificate.ok && exact.certificate.ok);
        // The same speed on the ladder, reached by other increments (so its last bit may differ).
        for speed in [scaled.speed, exact.speed] {
            assert!((speed - 1.115625).abs() < 1e-12, "{speed}");
        }
        assert!(scaled.stats.rollouts < exact.stats.rollouts / 2);
    }
}
