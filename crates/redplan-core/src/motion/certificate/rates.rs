//! Torque rates along the interpolant and torque jumps at knots, the integration residual
//! between two samples, and the scales the residuals are measured against.

use super::arm::CheckedArm;
use super::{Certificate, TORQUE_RESIDUAL_TOLERANCE, quintic_hermite};
use crate::limits::JointLimits;
use crate::motion::sample::Sample;

/// How far integrating the written qd and qdd from sample `a` misses q and qd at the next sample
/// `b` (h > 0 s later), relative to h and the (qd, qdd) `scales` of the motion, over the joints.
pub(crate) fn integration_residual(a: &Sample, b: &Sample, (qd_scale, qdd_scale): (f64, f64)) -> f64 {
    let h = b.t - a.t;
    (0..a.q.len())
        .map(|i| {
            // Trapezoid rules with their end corrections; exact for quintics up to O(h^5).
            let dq = a.q[i] + h / 2.0 * (a.qd[i] + b.qd[i]) + h * h / 12.0 * (a.qdd[i] - b.qdd[i]) - b.q[i];
            let dqd = a.qd[i] + h / 2.0 * (a.qdd[i] + b.qdd[i]) - b.qd[i];
            (dq.abs() / (h * qd_scale)).max(dqd.abs() / (h * qdd_scale))
        })
        .fold(0.0, f64::max)
}

/// The largest |qd| and |qdd| of the samples (at least 1e-9): the scales of the residuals.
pub(crate) fn rate_scales(samples: &[Sample]) -> (f64, f64) {
    let largest = |rows: &dyn Fn(&Sample) -> &[f64]| {
        samples
            .iter()
            .flat_map(|s| rows(s).iter())
            .fold(0.0_f64, |m, x| m.max(x.abs()))
            .max(1e-9)
    };
    (largest(&|s| &s.qd), largest(&|s| &s.qdd))
}

/// Step (fraction of an interval) of the difference quotients of the torque along the
/// interpolant: small against the interval, large against rounding (1e-4 of a 30 us interval
/// leaves 3 ns, where RNEA's rounding is ~1e-16 of the torque).
const RATE_STEP: f64 = 1e-4;

/// The torque rate along one interval's quintic Hermite interpolant, by differences of RNEA at
/// points of the interpolant itself (second order: central inside, one-sided at the ends).
pub(super) struct TorqueRates<'a> {
    pub(super) model: &'a CheckedArm,
    pub(super) h: f64,
    pub(super) a: &'a Sample,
    pub(super) b: &'a Sample,
}

impl TorqueRates<'_> {
    /// RNEA of the interpolant at fraction `u` of the interval.
    fn torque(&self, u: f64) -> Vec<f64> {
        let n = self.a.q.len();
        let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for i in 0..n {
            let (a, b) = (self.a, self.b);
            (q[i], qd[i], qdd[i]) = quintic_hermite(
                self.h,
                u,
                [a.q[i], a.qd[i], a.qdd[i]],
                [b.q[i], b.qd[i], b.qdd[i]],
            );
        }
        let mut tau = vec![0.0; n];
        self.model.torques(&q, &qd, &qdd, &mut tau);
        tau
    }

    /// d tau / dt (N m/s) per joint at fraction `u` in [0, 1].
    pub(super) fn at(&self, u: f64) -> Vec<f64> {
        let d = RATE_STEP;
        let dt = d * self.h;
        let combine = |points: [(f64, f64); 3]| -> Vec<f64> {
            let taus: Vec<(f64, Vec<f64>)> = points.iter().map(|&(w, x)| (w, self.torque(x))).collect();
            (0..self.a.q.len())
                .map(|i| taus.iter().map(|(w, t)| w * t[i]).sum::<f64>() / dt)
                .collect()
        };
        if u - d < 0.0 {
            combine([(-1.5, u), (2.0, u + d), (-0.5, u + 2.0 * d)])
        } else if u + d > 1.0 {
            combine([(1.5, u), (-2.0, u - d), (0.5, u - 2.0 * d)])
        } else {
            combine([(-0.5, u - d), (0.0, u), (0.5, u + d)])
        }
    }
}

/// Two rows at one time (a knot): a torque that differs between them jumps, an unbounded rate
/// for a joint with a torque-rate limit.
pub(super) fn torque_jumps(
    cert: &mut Certificate,
    model: &CheckedArm,
    limits: &[JointLimits],
    a: &Sample,
    b: &Sample,
) {
    let n = a.q.len();
    let (mut before, mut after) = (vec![0.0; n], vec![0.0; n]);
    model.torques(&a.q, &a.qd, &a.qdd, &mut before);
    model.torques(&b.q, &b.qd, &b.qdd, &mut after);
    for (i, limit) in limits.iter().enumerate() {
        let jump = (after[i] - before[i]).abs();
        let already = cert.max_torque_rate_ratio[i] == Some(f64::INFINITY);
        if limit.torque_rate_max.is_some()
            && !already
            && jump > TORQUE_RESIDUAL_TOLERANCE * (limit.torque_max - limit.torque_min)
        {
            // The first jump is named; the rate is unbounded whatever the others.
            cert.max_torque_rate_ratio[i] = Some(f64::INFINITY);
            cert.failures.push(format!(
                "joint {}: the torque jumps by {jump:.4e} N m at t = {} s (an unbounded torque rate)",
                i + 1,
                a.t
            ));
        }
    }
}
