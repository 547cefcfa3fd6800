//! Smooth motion (docs/design.md, "Smooth motion"): a C^2 redundancy profile made from a planner's
//! C^1 one, and the time scaling of a geometric motion under torque and torque-rate limits.
//!
//! At constant hand speed v the torque rate is d tau / dt = v d tau / ds. A profile with
//! piecewise-constant eta'' (the global planner's) makes q'' and so tau jump at every knot: an
//! unbounded rate. Averaging eta over a sliding window of width w (a box filter, which commutes
//! with d/ds) gives eta_w(s) = (P(s + w/2) - P(s - w/2)) / w with P the integral of eta, so
//! eta_w'' = (eta'(s + w/2) - eta'(s - w/2)) / w is continuous and piecewise linear: eta_w is
//! C^2, eta_w''' is bounded, and so is the torque rate. The speed of the smoothed motion is then
//! found again under both limits.

use rayon::prelude::*;

use crate::motion::Motion;
use crate::motion::certificate::{Certificate, certify_seam};
use crate::planner::PlannerKind;
use crate::planner::profile::{Orientation, Profile};
use crate::scenario::Scenario;
use crate::task::ArmTask;
use crate::task::path::ArcLengthPath;

/// Window widths tried, as fractions of the path length: the narrowest stays closest to the
/// planner's profile (torques), the widest has the gentlest torque rate.
const WIDTHS: [f64; 6] = [
    1.0 / 512.0,
    1.0 / 256.0,
    1.0 / 128.0,
    1.0 / 64.0,
    1.0 / 32.0,
    1.0 / 16.0,
];
/// Written states per window width at least: the certificate's interpolant must follow eta'',
/// which turns within a width.
const STATES_PER_WIDTH: f64 = 16.0;
/// Rounds of the speed estimate from the certificate's ratios (exact in one without gravity).
const SPEED_ROUNDS: usize = 3;
/// The estimate aims this far below the limits, so that rounding does not fail the certificate.
const SPEED_MARGIN: f64 = 1e-6;

/// A C1 profile averaged over a window: C2 (docs/design.md, "Smooth motion").
#[derive(Debug, Clone)]
pub struct SmoothProfile {
    base: Profile,
    /// (eta, eta') at every knot of the base.
    starts: Vec<(f64, f64)>,
    /// The integral of eta from 0 to every knot of the base.
    integrals: Vec<f64>,
    /// Window width (m).
    width: f64,
    /// For a periodic motion: eta(L) - eta(0), the net turn the base repeats with; otherwise the
    /// base's first and last stages extend past the ends.
    period_turn: Option<f64>,
}

impl SmoothProfile {
    /// The base averaged over windows of `width` metres (below the path length).
    pub fn new(base: Profile, width: f64, periodic: bool) -> Self {
        let starts = base.knot_states();
        let mut integrals = vec![0.0];
        for (k, a) in base.ddeta.iter().enumerate() {
            let h = base.knots[k + 1] - base.knots[k];
            let (e, d) = starts[k];
            integrals.push(integrals[k] + e * h + d * h * h / 2.0 + a * h * h * h / 6.0);
        }
        let period_turn = periodic.then(|| starts[starts.len() - 1].0 - starts[0].0);
        SmoothProfile {
            base,
            starts,
            integrals,
            width,
            period_turn,
        }
    }

    fn length(&self) -> f64 {
        self.base.knots[self.base.knots.len() - 1]
    }

    /// (eta, eta', integral of eta from 0) of the base at any s, extended past the ends.
    fn base_at(&self, s: f64) -> (f64, f64, f64) {
        let l = self.length();
        if let Some(turn) = self.period_turn {
            if s < 0.0 {
                let (e, d, p) = self.base_at(s + l);
                return (
                    e - turn,
                    d,
                    p - self.integrals[self.integrals.len() - 1] - turn * s,
                );
            }
            if s > l {
                let (e, d, p) = self.base_at(s - l);
                return (
                    e + turn,
                    d,
                    self.integrals[self.integrals.len() - 1] + p + turn * (s - l),
                );
            }
        }
        // The stage holding s; past an end, the end stage's quadratic continues.
        let k = self
            .base
            .knots
            .partition_point(|&x| x <= s)
            .saturating_sub(1)
            .min(self.base.ddeta.len() - 1);
        let ds = s - self.base.knots[k];
        let (e, d) = self.starts[k];
        let a = self.base.ddeta[k];
        (
            e + d * ds + a * ds * ds / 2.0,
            d + a * ds,
            self.integrals[k] + e * ds + d * ds * ds / 2.0 + a * ds * ds * ds / 6.0,
        )
    }

    /// The smoothed orientation and its first two s-derivatives at s.
    pub fn orientation(&self, s: f64) -> Orientation {
        let w = self.width;
        let (e_lo, d_lo, p_lo) = self.base_at(s - w / 2.0);
        let (e_hi, d_hi, p_hi) = self.base_at(s + w / 2.0);
        Orientation {
            eta: (p_hi - p_lo) / w,
            deta: (e_hi - e_lo) / w,
            ddeta: (d_hi - d_lo) / w,
        }
    }

    /// The motion at hand speed `v` with about `states` states, evenly spaced in s; one smooth
    /// piece between the path's joints (where the curvature, and so the torque, may jump anyway).
    pub fn to_motion(&self, v: f64, path: &dyn ArcLengthPath, states: usize) -> Motion {
        let l = self.length();
        let mut ends = vec![0.0];
        ends.extend(path.joints().iter().copied().filter(|&j| j > 0.0 && j < l));
        ends.push(l);
        let pieces = ends
            .windows(2)
            .map(|e| {
                let count = (((e[1] - e[0]) / l * states as f64).ceil() as usize).max(2);
                (0..count)
                    .map(|m| {
                        let s = e[0] + (e[1] - e[0]) * m as f64 / (count - 1) as f64;
                        self.orientation(s).at_speed(s, v)
                    })
                    .collect()
            })
            .collect();
        Motion {
            speed: v,
            elbow: self.base.elbow,
            pieces,
        }
    }
}

/// True when the global planner writes a C2 profile: asked for, or needed by a torque-rate limit.
pub fn smooth_profile_wanted(scenario: &Scenario) -> bool {
    scenario.planner.global.smooth || scenario.arm.has_torque_rate_limits()
}

/// What the planner of `kind` hands to the certification in place of its `motion`: the global
/// planner's smoothed (when wanted) at its fastest speed over the window widths; a baseline's, with
/// a torque-rate limit, time-scaled to keep it; otherwise the motion itself. `None` when no
/// smoothing or time scaling keeps the limits.
pub fn candidate_motion<const N: usize, T: ArmTask<N>>(
    task: &T,
    scenario: &Scenario,
    path: &dyn ArcLengthPath,
    kind: PlannerKind,
    motion: &Motion,
) -> Option<Motion> {
    let rate_limited = scenario.arm.has_torque_rate_limits();
    match kind {
        // A task without redundancy has one joint path: any planner time-scales it.
        _ if task.redundancy() == 0 => {
            if rate_limited {
                time_scaled(task, scenario, path, motion)
            } else {
                Some(motion.clone())
            }
        }
        PlannerKind::Global if smooth_profile_wanted(scenario) => smoothed(task, scenario, path, motion),
        PlannerKind::Pinv | PlannerKind::Fixed if rate_limited => time_scaled(task, scenario, path, motion),
        // The paper planner limits its own Ra ramps.
        _ => Some(motion.clone()),
    }
}

/// The fastest certified smoothing of `motion` over the window widths (the first on a tie).
fn smoothed<const N: usize, T: ArmTask<N>>(
    task: &T,
    scenario: &Scenario,
    path: &dyn ArcLengthPath,
    motion: &Motion,
) -> Option<Motion> {
    // The motion's pieces start at its profile's knots.
    let mut knots: Vec<f64> = motion
        .pieces
        .iter()
        .filter_map(|p| p.first().map(|s| s.s))
        .collect();
    let end = motion.pieces.last()?.last()?.s;
    knots.push(end);
    knots.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * end);
    let base = Profile::from_motion(motion, knots)?;
    let states: usize = motion.pieces.iter().map(Vec::len).sum();
    let length = path.length();
    let periodic = scenario.planner.periodic;
    let tried: Vec<Option<Motion>> = WIDTHS
        .par_iter()
        .map(|&fraction| {
            let profile = SmoothProfile::new(base.clone(), fraction * length, periodic);
            let states = states.max((STATES_PER_WIDTH / fraction).ceil() as usize);
            time_scaled(
                task,
                scenario,
                path,
                &profile.to_motion(motion.speed, path, states),
            )
        })
        .collect();
    tried
        .into_iter()
        .flatten()
        .fold(None, |best: Option<Motion>, m| match best {
            Some(b) if b.speed >= m.speed => Some(b),
            _ => Some(m),
        })
}

/// The geometric motion of `motion` at the fastest speed its certificate allows, estimated from
/// how each limit scales with the speed v (without gravity: torques as v^2, torque rates as v^3,
/// joint speeds as v), a few rounds for gravity; `None` if some limit cannot be met at any speed
/// (a torque that jumps, a point out of reach).
fn time_scaled<const N: usize, T: ArmTask<N>>(
    task: &T,
    scenario: &Scenario,
    path: &dyn ArcLengthPath,
    motion: &Motion,
) -> Option<Motion> {
    let mut speed = motion.speed;
    for _ in 0..SPEED_ROUNDS {
        let at = motion.at_speed(speed);
        let samples = at.samples(task, path).ok()?;
        let cert = certify_seam(scenario, speed, &samples);
        let factor = speed_factor(&cert);
        if std::env::var("REDPLAN_DEBUG_SMOOTH").is_ok() {
            eprintln!(
                "smooth: {speed} factor {factor} {:?} {:?}",
                cert.max_torque_ratio, cert.failures
            );
        }
        if !(factor.is_finite() && factor > 0.0) {
            return None;
        }
        speed *= factor * (1.0 - SPEED_MARGIN);
    }
    let scaled = motion.at_speed(speed);
    let samples = scaled.samples(task, path).ok()?;
    certify_seam(scenario, speed, &samples).ok.then_some(scaled)
}

/// The factor on the speed that brings the certificate's worst limit ratio to 1, by the scaling of
/// each ratio with the speed; 0 when a ratio is unbounded (a torque jump). Other failures are left
/// to the certification, which judges the result again.
fn speed_factor(cert: &Certificate) -> f64 {
    let torque = cert.max_torque_ratio.iter().fold(0.0_f64, |m, &r| m.max(r));
    let velocity = cert
        .max_velocity_ratio
        .iter()
        .flatten()
        .fold(0.0_f64, |m, &r| m.max(r));
    let rate = cert
        .max_torque_rate_ratio
        .iter()
        .flatten()
        .fold(0.0_f64, |m, &r| m.max(r));
    let mut factor = f64::INFINITY;
    if torque > 0.0 {
        factor = factor.min(torque.powf(-0.5));
    }
    if velocity > 0.0 {
        factor = factor.min(1.0 / velocity);
    }
    if rate > 0.0 {
        factor = factor.min(rate.powf(-1.0 / 3.0));
    }
    if factor.is_finite() { factor } else { 0.0 }
}
