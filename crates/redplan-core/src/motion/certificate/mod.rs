//! The certificate (docs/design.md, "The certificate"): an independent check of the motion actually written.
//!
//! It shares no code with the bounds or the planners: it takes the written samples, joins them by
//! quintic Hermite interpolation of (q, qd, qdd) per joint, checks the motion at every sample and
//! at points inside every interval, and computes the torques by RNEA of that motion.

mod arm;
mod ends;
mod instants;
mod rates;
mod transfer;

use serde::{Deserialize, Serialize};

pub use arm::CheckedModel;
use arm::{CheckedArm, CheckedBox};
use ends::RestTiming;
pub(crate) use ends::planar_point;
pub use instants::{certify_instants, linear_deviation};
use rates::{TorqueRates, torque_jumps};
pub(crate) use rates::{integration_residual, rate_scales};
pub(crate) use transfer::on_path;

use crate::limits::JointLimits;
use crate::motion::sample::Sample;
use crate::planar::path::PathPoint;
use crate::scenario::{AngleReference, Scenario, TaskSpec};

/// The verdict on a written plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Certificate {
    /// True when every check passed and no torque exceeds its limit by more than the tolerance.
    pub ok: bool,
    /// Worst |tau_i| / limit_i per joint over the samples and the interpolated points, against
    /// the limits the plan was made for: each limit less the torque margin, and the torques the
    /// worst over the model-error box when the scenario has one.
    pub max_torque_ratio: Vec<f64>,
    /// The same torques against the full limits (equal to `max_torque_ratio` without a margin).
    #[serde(default)]
    pub max_torque_ratio_full_limits: Vec<f64>,
    /// With a model-error box: the nominal model's torques against the reduced limits.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_nominal_torque_ratio: Option<Vec<f64>>,
    /// The fraction of each torque limit held in reserve.
    #[serde(default)]
    pub torque_margin: f64,
    /// Worst |qd_i| / velocity_max_i per joint; `None` (JSON null) for a joint without a speed
    /// limit.
    pub max_velocity_ratio: Vec<Option<f64>>,
    /// Worst |d tau_i / dt| / torque_rate_max_i per joint of the written motion (docs/design.md,
    /// "Smooth motion"); `None` for a joint without a torque-rate limit, and empty (absent from
    /// the JSON) when no joint has one. A torque that jumps has an unbounded rate (JSON null
    /// beside a failure naming the jump).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub max_torque_rate_ratio: Vec<Option<f64>>,
    /// The lowest and highest angle (rad) each joint takes over the samples and the interpolated
    /// points; present (non-empty) for an arm with position limits.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub joint_range: Vec<[f64; 2]>,
    /// Allowed excess over 1.
    pub tolerance: f64,
    /// Time of the worst torque ratio (s).
    pub worst_t: f64,
    /// Joint (1-based) of the worst torque ratio.
    pub worst_joint: usize,
    /// Points at which torques were computed.
    pub points_checked: usize,
    /// Largest distance between the hand and the path point at s = v t (m), and for a task that
    /// holds the hand angle, the largest angle error times the last link's length.
    pub max_path_error: f64,
    /// Largest |hand velocity - f' v| / v and |hand acceleration - f'' v^2| / (v^2 / L).
    pub max_rate_error: f64,
    /// Largest difference between the written torques and RNEA of the written motion (N m).
    pub max_torque_residual: f64,
    /// Largest relative error of integrating qd to q and qdd to qd between samples.
    pub max_integration_residual: f64,
    /// For a periodic scenario: the largest mismatch of (q, qd) between the end and the start.
    pub periodic_gap: Option<f64>,
    /// For a motion from rest to rest: the interval [t0, t1] (s) in which the hand runs over the
    /// seam at the constant speed, as the check found it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seam_interval: Option<[f64; 2]>,
    /// With a `[collision]` section: the smallest distance (m) measured between the arm and an
    /// obstacle or between two non-adjacent links, at the samples and the points between them
    /// the clearance check looked at.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_clearance: Option<f64>,
    /// With a `[collision]` section: the smallest distance (m) proven over the whole motion,
    /// between the samples too; at least `collision.clearance` when `ok`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub proven_clearance: Option<f64>,
    /// The pair of `min_clearance`: a link's name and an obstacle's or another link's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub closest_pair: Option<[String; 2]>,
    /// Why `ok` is false; empty when it is true.
    pub failures: Vec<String>,
}

/// Hand within this distance of the path (m).
const PATH_TOLERANCE: f64 = 1e-7;
/// A joint angle may pass its position limit by this much (rad): far below an encoder's
/// resolution, enough for the interpolant between samples that ride a limit.
const POSITION_TOLERANCE: f64 = 1e-6;
/// Relative tolerance on hand velocity and acceleration.
const RATE_TOLERANCE: f64 = 1e-6;
/// Written torque equals RNEA to this fraction of the limit.
const TORQUE_RESIDUAL_TOLERANCE: f64 = 1e-9;
/// Integrating qd and qdd between samples reproduces q and qd to this relative error.
pub(crate) const INTEGRATION_TOLERANCE: f64 = 1e-3;
/// End and start of a periodic motion agree to this (rad, rad/s relative).
const PERIODIC_TOLERANCE: f64 = 1e-6;
/// A written tool orientation is the forward kinematics' to this angle (rad).
const ORIENTATION_TOLERANCE: f64 = 1e-9;

/// Checks the samples of a plan at hand speed `speed`: the whole motion the scenario asks for,
/// from rest to rest when its `run.ends` is `"rest"`.
pub fn certify(scenario: &Scenario, speed: f64, samples: &[Sample]) -> Certificate {
    certify_motion(scenario, speed, samples, scenario.run.at_rest())
}

/// Checks the samples of the seam alone at the constant speed `speed`, whatever the scenario's
/// `run.ends` (the seam's part of a motion from rest to rest, before its run-in and run-out are
/// added).
pub fn certify_seam(scenario: &Scenario, speed: f64, samples: &[Sample]) -> Certificate {
    certify_motion(scenario, speed, samples, false)
}

fn certify_motion(scenario: &Scenario, speed: f64, samples: &[Sample], at_rest: bool) -> Certificate {
    let mut check = match Check::start(scenario, speed, samples.len()) {
        Ok(check) => check,
        Err(cert) => return *cert,
    };
    if at_rest {
        let length = check.model.length();
        check.rest = RestTiming::of(scenario, speed, length, samples, &mut check.cert.failures);
        if check.rest.is_none() {
            return check.cert;
        }
        check.on_path = transfer::on_path(scenario, samples);
        transfer::check_ends(scenario, samples, &mut check.cert.failures);
    }
    check.cert.seam_interval = check.rest.as_ref().map(|r| r.seam_interval());
    if check.samples(samples) {
        check.intervals(samples);
        check.verdicts(samples);
        if let Some(report) = crate::motion::clearance::check_clearance(scenario, samples) {
            check.cert.min_clearance = Some(report.min_clearance);
            check.cert.proven_clearance = Some(report.proven_clearance);
            check.cert.closest_pair = Some(report.closest_pair);
            check.cert.failures.extend(report.failures);
        }
    }
    check.cert.ok = check.cert.failures.is_empty();
    check.cert
}

impl<'a> Check<'a> {
    /// The model and limits of `scenario`, and a certificate with nothing checked yet; the
    /// certificate with its failure when the scenario gives no model or there is nothing to check.
    fn start(
        scenario: &'a Scenario,
        speed: f64,
        count: usize,
    ) -> std::result::Result<Check<'a>, Box<Certificate>> {
        let model = CheckedArm::of(scenario);
        let limits = match &model {
            Ok(m) => m.limits(scenario),
            Err(_) => Vec::new(),
        };
        let checked_box = match (&model, &scenario.planner.model_error) {
            (Ok(CheckedArm::Planar { arm, .. }), Some(error)) => Some(CheckedBox::of(arm, error)),
            _ => None,
        };
        let mut cert = Certificate::empty(scenario, &limits, checked_box.is_some());
        let model = match model {
            Ok(m) => m,
            Err(e) => {
                cert.failures.push(format!("scenario: {e}"));
                return Err(Box::new(cert));
            }
        };
        let checked_box = match checked_box.transpose() {
            Ok(b) => b,
            Err(e) => {
                cert.failures.push(format!("planner.model_error: {e}"));
                return Err(Box::new(cert));
            }
        };
        if count < 2 || !(speed.is_finite() && speed > 0.0) {
            cert.failures.push(format!(
                "a plan needs a positive speed and 2 or more samples (speed {speed}, {count} samples)"
            ));
            return Err(Box::new(cert));
        }
        let tau = vec![0.0; limits.len()];
        Ok(Check {
            scenario,
            speed,
            model,
            limits,
            checked_box,
            cert,
            worst: 0.0,
            tau,
            rest: None,
            on_path: 0..count,
        })
    }
}

impl Certificate {
    /// A certificate with nothing checked yet, its per-joint entries sized for `limits`.
    fn empty(scenario: &Scenario, limits: &[JointLimits], robust: bool) -> Certificate {
        let n = limits.len();
        let rate_limited = limits.iter().any(|l| l.torque_rate_max.is_some());
        Certificate {
            ok: false,
            max_torque_ratio: vec![0.0; n],
            max_torque_ratio_full_limits: vec![0.0; n],
            max_nominal_torque_ratio: robust.then(|| vec![0.0; n]),
            torque_margin: scenario.planner.torque_margin,
            max_velocity_ratio: limits.iter().map(|l| l.velocity_max.map(|_| 0.0)).collect(),
            max_torque_rate_ratio: if rate_limited {
                limits.iter().map(|l| l.torque_rate_max.map(|_| 0.0)).collect()
            } else {
                Vec::new()
            },
            joint_range: if limits.iter().any(JointLimits::has_position_limits) {
                vec![[f64::INFINITY, f64::NEG_INFINITY]; n]
            } else {
                Vec::new()
            },
            tolerance: scenario.planner.certificate.tolerance,
            worst_t: 0.0,
            worst_joint: 1,
            points_checked: 0,
            max_path_error: 0.0,
            max_rate_error: 0.0,
            max_torque_residual: 0.0,
            max_integration_residual: 0.0,
            periodic_gap: None,
            seam_interval: None,
            min_clearance: None,
            proven_clearance: None,
            closest_pair: None,
            failures: Vec::new(),
        }
    }
}

/// One certification under way: the model it checks against and what it has found so far.
struct Check<'a> {
    scenario: &'a Scenario,
    speed: f64,
    /// How s runs in time for a motion from rest to rest; `None`: s = v t throughout.
    rest: Option<RestTiming>,
    /// The samples on the path: all but a transfer's.
    on_path: std::ops::Range<usize>,
    model: CheckedArm,
    limits: Vec<JointLimits>,
    checked_box: Option<CheckedBox>,
    cert: Certificate,
    /// The worst torque ratio so far.
    worst: f64,
    /// The torques of the last point checked.
    tau: Vec<f64>,
}

impl Check<'_> {
    fn rate_limited(&self) -> bool {
        self.limits.iter().any(|l| l.torque_rate_max.is_some())
    }

    /// Torques, speeds and the pose at one instant of the motion, with the hand at arc length s
    /// (`None` in a transfer, which has no path).
    fn point(&mut self, t: f64, s: Option<f64>, q: &[f64], qd: &[f64], qdd: &[f64]) {
        let margin = self.scenario.planner.torque_margin;
        let cert = &mut self.cert;
        let tau = &mut self.tau;
        self.model.torques(q, qd, qdd, tau);
        let ranges = self.checked_box.as_ref().map(|b| b.ranges(q, qd, qdd));
        for (
            i,
            &JointLimits {
                torque_min,
                torque_max,
                velocity_max,
                ..
            },
        ) in self.limits.iter().enumerate()
        {
            let side = |t: f64, scale: f64| {
                if t >= 0.0 {
                    t / (scale * torque_max)
                } else {
                    t / (scale * torque_min)
                }
            };
            let reduced = 1.0 - margin;
            let (lo, hi) = ranges.as_ref().map_or((tau[i], tau[i]), |r| r[i]);
            let r = side(lo, reduced).max(side(hi, reduced));
            let full = side(lo, 1.0).max(side(hi, 1.0));
            let full = if full.is_finite() { full } else { f64::INFINITY };
            cert.max_torque_ratio_full_limits[i] = cert.max_torque_ratio_full_limits[i].max(full);
            if let Some(nominal) = cert.max_nominal_torque_ratio.as_mut() {
                let rn = side(tau[i], reduced);
                nominal[i] = nominal[i].max(if rn.is_finite() { rn } else { f64::INFINITY });
            }
            if !r.is_finite() || r > cert.max_torque_ratio[i] {
                cert.max_torque_ratio[i] = if r.is_finite() { r } else { f64::INFINITY };
            }
            if r > self.worst || !r.is_finite() {
                self.worst = if r.is_finite() { r } else { f64::INFINITY };
                cert.worst_t = t;
                cert.worst_joint = i + 1;
            }
            if let (Some(vmax), Some(ratio)) = (velocity_max, cert.max_velocity_ratio[i].as_mut()) {
                *ratio = ratio.max(qd[i].abs() / vmax);
            }
        }
        for (range, &qi) in cert.joint_range.iter_mut().zip(q) {
            *range = [range[0].min(qi), range[1].max(qi)];
        }
        if let Some(s) = s {
            let err = self.model.pose_error(&self.scenario.task, s, q);
            cert.max_path_error = cert
                .max_path_error
                .max(if err.is_finite() { err } else { f64::INFINITY });
        }
        cert.points_checked += 1;
    }

    /// Every written sample: its shape, its s = v t, its torques against RNEA and its hand rates
    /// against the path's. False when a sample cannot be read at all.
    fn samples(&mut self, samples: &[Sample]) -> bool {
        let n = self.limits.len();
        let length = self.model.length();
        let speed = self.speed;
        for (k, sample) in samples.iter().enumerate() {
            let values = [&sample.q, &sample.qd, &sample.qdd, &sample.tau];
            if values.iter().any(|c| c.len() != n) || values.iter().any(|c| c.iter().any(|x| !x.is_finite()))
            {
                self.cert.failures.push(format!(
                    "samples[{k}]: needs {n} finite values in q, qd, qdd and tau"
                ));
                return false;
            }
            let s = match &self.rest {
                Some(rest) => rest.sample_s(k, sample, &mut self.cert.failures),
                None => {
                    if (sample.s - speed * sample.t).abs() > 1e-9 * (1.0 + length) {
                        self.cert.failures.push(format!(
                            "samples[{k}]: s = {} m is not v t = {} m: the hand speed is not constant",
                            sample.s,
                            speed * sample.t
                        ));
                    }
                    speed * sample.t
                }
            };
            let on_path = self.on_path.contains(&k);
            self.point(sample.t, on_path.then_some(s), &sample.q, &sample.qd, &sample.qdd);
            self.torque_residuals(k, &sample.tau);
            self.orientation(k, &sample.q, sample.orientation.as_ref());
            if !on_path {
                continue;
            }
            let cert = &mut self.cert;
            // Hand velocity and acceleration of the written rates against the path's; the first
            // of two rows at one time is the left limit.
            let left_limit = samples.get(k + 1).is_some_and(|next| next.t == sample.t);
            let rates = match self.rest {
                Some(_) => RestTiming::rates(sample),
                None => (speed, 0.0),
            };
            let rate_err = self.model.rate_error(
                &self.scenario.task,
                sample,
                left_limit,
                rates,
                speed,
                self.rest.is_some(),
            );
            cert.max_rate_error = cert.max_rate_error.max(if rate_err.is_nan() {
                f64::INFINITY
            } else {
                rate_err
            });
        }
        let first = &samples[0];
        let last = &samples[samples.len() - 1];
        if let Some(rest) = &self.rest {
            rest.check_ends(samples, rate_scales(samples).0, &mut self.cert.failures);
        } else if first.s.abs() > 1e-9 * (1.0 + length) || (last.s - length).abs() > 1e-9 * (1.0 + length) {
            self.cert.failures.push(format!(
                "the samples cover s = {} to {} m, not the whole path 0 to {length} m",
                first.s, last.s
            ));
        }
        true
    }

    /// Inside every interval: the quintic Hermite interpolant of the written samples, its
    /// integration residual, its torques and, with rate limits, its torque rates.
    fn intervals(&mut self, samples: &[Sample]) {
        let n = self.limits.len();
        let subsamples = self.scenario.planner.certificate.subsamples;
        let rate_limited = self.rate_limited();
        let (qd_scale, qdd_scale) = rate_scales(samples);
        let sdd_scale = ends::sdd_scale(samples);
        let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for (k, pair) in samples.windows(2).enumerate() {
            let (a, b) = (&pair[0], &pair[1]);
            let h = b.t - a.t;
            if h < 0.0 {
                self.cert
                    .failures
                    .push(format!("samples[{}]: time goes backwards", k + 1));
                continue;
            }
            if h == 0.0 {
                // A knot: the acceleration may jump, the configuration and rates may not.
                let gap = (0..n)
                    .map(|i| (a.q[i] - b.q[i]).abs().max((a.qd[i] - b.qd[i]).abs() / qd_scale))
                    .fold(0.0, f64::max);
                if gap > 1e-9 {
                    self.cert.failures.push(format!(
                        "samples[{k}..{}]: two rows at t = {} with different q or qd",
                        k + 2,
                        a.t
                    ));
                }
                if rate_limited {
                    torque_jumps(&mut self.cert, &self.model, &self.limits, a, b);
                }
                continue;
            }
            let residual = integration_residual(a, b, (qd_scale, qdd_scale));
            self.cert.max_integration_residual = self.cert.max_integration_residual.max(residual);
            if let Some(rest) = &self.rest {
                let residual = rest.interval_residual(k, (a, b), h, sdd_scale, &mut self.cert.failures);
                self.cert.max_integration_residual = self.cert.max_integration_residual.max(residual);
            }
            for m in 1..=subsamples {
                let u = m as f64 / (subsamples + 1) as f64;
                for i in 0..n {
                    let (p, v, acc) =
                        quintic_hermite(h, u, [a.q[i], a.qd[i], a.qdd[i]], [b.q[i], b.qd[i], b.qdd[i]]);
                    q[i] = p;
                    qd[i] = v;
                    qdd[i] = acc;
                }
                let s = match &self.rest {
                    Some(rest) => rest.s_within(a, b, h, u),
                    None => self.speed * (a.t + u * h),
                };
                let on_path = self.on_path.contains(&k) || self.on_path.contains(&(k + 1));
                self.point(a.t + u * h, on_path.then_some(s), &q, &qd, &qdd);
            }
            if rate_limited {
                self.torque_rates(h, a, b);
            }
        }
    }

    /// The torque rates along one interval against the rate limits.
    fn torque_rates(&mut self, h: f64, a: &Sample, b: &Sample) {
        let subsamples = self.scenario.planner.certificate.subsamples;
        let rates = TorqueRates {
            model: &self.model,
            h,
            a,
            b,
        };
        for m in 0..=subsamples + 1 {
            let u = m as f64 / (subsamples + 1) as f64;
            let rate = rates.at(u);
            for (i, limit) in self.limits.iter().map(|l| l.torque_rate_max).enumerate() {
                if let (Some(limit), Some(ratio)) = (limit, self.cert.max_torque_rate_ratio[i].as_mut()) {
                    let r = rate[i].abs() / limit;
                    *ratio = if r.is_finite() {
                        ratio.max(r)
                    } else {
                        f64::INFINITY
                    };
                }
            }
            self.cert.points_checked += 1;
        }
    }

    /// The written torques of sample `k` against RNEA of the last point checked.
    fn torque_residuals(&mut self, k: usize, written: &[f64]) {
        let cert = &mut self.cert;
        for (i, (limits, (computed, written))) in
            self.limits.iter().zip(self.tau.iter().zip(written)).enumerate()
        {
            let limit = limits.torque_max - limits.torque_min;
            cert.max_torque_residual = cert.max_torque_residual.max((computed - written).abs());
            if (computed - written).abs() > TORQUE_RESIDUAL_TOLERANCE * limit {
                cert.failures.push(format!(
                    "samples[{k}].tau[{i}]: written {written} N m but RNEA of the written motion gives {computed} N m"
                ));
            }
        }
    }

    /// A written tool orientation against the forward kinematics of q.
    fn orientation(&mut self, k: usize, q: &[f64], written: Option<&[f64; 4]>) {
        let off = self.model.orientation_error(q, written);
        if off.is_nan() || off > ORIENTATION_TOLERANCE {
            self.cert.failures.push(format!(
                "samples[{k}].orientation: {off:.3e} rad from the tool frame of the forward kinematics of q"
            ));
        }
    }

    /// The failures the maxima found add up to.
    fn verdicts(&mut self, samples: &[Sample]) {
        self.motion_verdicts();
        let n = self.limits.len();
        let cert = &mut self.cert;
        if self.scenario.planner.periodic {
            let (first, last) = (&samples[0], &samples[samples.len() - 1]);
            let (qd_scale, _) = rate_scales(samples);
            let gap = (0..n)
                .map(|i| {
                    let turns = ((last.q[i] - first.q[i]) / std::f64::consts::TAU).round();
                    let dq = (last.q[i] - first.q[i] - turns * std::f64::consts::TAU).abs();
                    dq.max((last.qd[i] - first.qd[i]).abs() / qd_scale)
                })
                .fold(0.0, f64::max);
            cert.periodic_gap = Some(gap);
            if gap > PERIODIC_TOLERANCE {
                cert.failures.push(format!(
                    "periodic: the end state misses the start state by {gap:.3e}"
                ));
            }
        }
        self.limit_verdicts();
    }

    /// The first failures of [`Check::verdicts`]: integration residual, path and rate errors.
    fn motion_verdicts(&mut self) {
        let cert = &mut self.cert;
        if cert.max_integration_residual > INTEGRATION_TOLERANCE {
            cert.failures.push(format!(
                "integrating qd and qdd between samples misses q and qd by {:.3e} (relative): the samples are too coarse or inconsistent",
                cert.max_integration_residual
            ));
        }
        if cert.max_path_error > PATH_TOLERANCE {
            cert.failures.push(format!(
                "the hand leaves the path by {:.3e} m",
                cert.max_path_error
            ));
        }
        if cert.max_rate_error > RATE_TOLERANCE {
            cert.failures.push(format!(
                "the hand velocity or acceleration departs from the path's by {:.3e} (relative)",
                cert.max_rate_error
            ));
        }
    }

    /// The failures of the joint ranges, speeds, torque rates and torques found.
    fn limit_verdicts(&mut self) {
        let settings = &self.scenario.planner.certificate;
        let margin = self.scenario.planner.torque_margin;
        let cert = &mut self.cert;
        for (i, (&[lowest, highest], limits)) in cert.joint_range.iter().zip(&self.limits).enumerate() {
            if lowest < limits.position_min - POSITION_TOLERANCE
                || highest > limits.position_max + POSITION_TOLERANCE
            {
                cert.failures.push(format!(
                    "joint {}: moves over [{lowest:.6}, {highest:.6}] rad, outside its position limits [{:.6}, {:.6}] rad",
                    i + 1,
                    limits.position_min,
                    limits.position_max
                ));
            }
        }
        for (i, r) in cert
            .max_velocity_ratio
            .iter()
            .enumerate()
            .filter_map(|(i, r)| r.map(|r| (i, r)))
        {
            if r > 1.0 + settings.tolerance {
                cert.failures
                    .push(format!("joint {}: speed reaches {:.4} of its limit", i + 1, r));
            }
        }
        for (i, r) in cert
            .max_torque_rate_ratio
            .iter()
            .enumerate()
            .filter_map(|(i, r)| r.map(|r| (i, r)))
        {
            // An unbounded rate was named where the torque jumps.
            if r.is_nan() || (r.is_finite() && r > 1.0 + settings.tolerance) {
                cert.failures.push(format!(
                    "joint {}: torque rate reaches {:.4} of its limit",
                    i + 1,
                    r
                ));
            }
        }
        for (i, r) in cert.max_torque_ratio.iter().enumerate() {
            if r.is_nan() || *r > 1.0 + settings.tolerance {
                let what = match (margin > 0.0, self.checked_box.is_some()) {
                    (false, false) => "its limit".to_string(),
                    (true, false) => format!("its limit less the {:.1} % margin", 100.0 * margin),
                    (false, true) => "its limit over the model-error box".to_string(),
                    (true, true) => format!(
                        "its limit less the {:.1} % margin over the model-error box",
                        100.0 * margin
                    ),
                };
                cert.failures
                    .push(format!("joint {}: torque reaches {:.4} of {what}", i + 1, r));
            }
        }
    }
}

/// The hand angle a task holds at a path point and its rate d/ds, written out here from the
/// scenario so that the check shares nothing with the planners' task code.
fn held_angle(task: &TaskSpec, point: &PathPoint) -> Option<(f64, f64)> {
    match *task {
        TaskSpec::Position | TaskSpec::ToolAxis { .. } | TaskSpec::FullPose { .. } => None,
        TaskSpec::PositionAndAngle { angle, relative_to } => Some(match relative_to {
            AngleReference::World => (angle, 0.0),
            AngleReference::Tangent => {
                let (t, c) = (point.tangent, point.curvature);
                (t.y.atan2(t.x) + angle, t.x * c.y - t.y * c.x)
            }
        }),
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Value, rate and acceleration at fraction `u` of an interval of length `h` of the quintic that
/// matches (position, rate, acceleration) at both ends.
pub fn quintic_hermite(h: f64, u: f64, start: [f64; 3], end: [f64; 3]) -> (f64, f64, f64) {
    let [p0, v0, a0] = start;
    let [p1, v1, a1] = end;
    let (hv0, hv1, ha0, ha1) = (h * v0, h * v1, h * h * a0, h * h * a1);
    let d = p1 - p0;
    let c1 = hv0;
    let c2 = ha0 / 2.0;
    let c3 = 10.0 * d - 6.0 * hv0 - 4.0 * hv1 - 1.5 * ha0 + 0.5 * ha1;
    let c4 = -15.0 * d + 8.0 * hv0 + 7.0 * hv1 + 1.5 * ha0 - ha1;
    let c5 = 6.0 * d - 3.0 * hv0 - 3.0 * hv1 - 0.5 * ha0 + 0.5 * ha1;
    let p = p0 + u * (c1 + u * (c2 + u * (c3 + u * (c4 + u * c5))));
    let v = (c1 + u * (2.0 * c2 + u * (3.0 * c3 + u * (4.0 * c4 + u * 5.0 * c5)))) / h;
    let a = (2.0 * c2 + u * (6.0 * c3 + u * (12.0 * c4 + u * 20.0 * c5))) / (h * h);
    (p, v, a)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    #[test]
    fn quintic_hermite_reproduces_a_quintic_exactly() {
        // p(t) = sum c_k t^k on [t0, t0 + h].
        let cases: [([f64; 6], f64, f64); 3] = [
            ([0.3, -1.2, 4.0, 2.5, -7.0, 3.3], 0.0, 1.0),
            ([-2.0, 0.5, 30.0, -400.0, 1.0e3, 2.0e4], 0.37, 0.02),
            ([1.0, 0.0, 0.0, 0.0, 0.0, 0.0], -1.0, 0.5),
        ];
        for (c, t0, h) in cases {
            let p = |t: f64| c.iter().rev().fold(0.0, |acc, ck| acc * t + ck);
            let v = |t: f64| (1..6).rev().fold(0.0, |acc, k| acc * t + k as f64 * c[k]);
            let a = |t: f64| {
                (2..6)
                    .rev()
                    .fold(0.0, |acc, k| acc * t + (k * (k - 1)) as f64 * c[k])
            };
            let t1 = t0 + h;
            let start = [p(t0), v(t0), a(t0)];
            let end = [p(t1), v(t1), a(t1)];
            for m in 0..=20 {
                let u = m as f64 / 20.0;
                let t = t0 + u * h;
                let (pi, vi, ai) = quintic_hermite(h, u, start, end);
                let scale = |x: f64| 1e-11 * (1.0 + x.abs());
                assert!((pi - p(t)).abs() < scale(p(t)), "p({t}) = {} but {pi}", p(t));
                assert!((vi - v(t)).abs() < scale(v(t)) / h, "v({t}) = {} but {vi}", v(t));
                assert!(
                    (ai - a(t)).abs() < scale(a(t)) / (h * h),
                    "a({t}) = {} but {ai}",
                    a(t)
                );
            }
        }
    }
}
