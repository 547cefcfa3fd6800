//! The certificate of a motion from rest to rest (docs/design.md, "Run-in and run-out"): the
//! hand on the seam's tangent lines beyond its ends, the path speed the samples write (`sd`,
//! `sdd`) consistent with their motion, the constant seam speed over the seam and its leads, and
//! rest at both ends. Written from the scenario and the samples alone, like the rest of the check.

use crate::motion::sample::Sample;
use crate::planar::path::{Path, PathPoint};

use super::quintic_hermite;

/// Path speeds within this fraction of the seam speed are equal; s within this fraction of
/// (1 + L) m of the constant-speed timing.
const TIMING_TOLERANCE: f64 = 1e-9;

/// The point of a planar path at arc length s, on its tangent line at the nearer end when s lies
/// beyond [0, L] (a run-in or run-out) by more than rounding.
pub(crate) fn planar_point(path: &Path, s: f64) -> PathPoint {
    let length = path.length();
    let tol = TIMING_TOLERANCE * (1.0 + length);
    if s < -tol {
        let start = path.at(0.0);
        PathPoint::on_line(start.position, start.tangent, s)
    } else if s > length + tol {
        let end = path.at_left(length);
        PathPoint::on_line(end.position, end.tangent, s - length)
    } else {
        path.at(s)
    }
}

/// The point of a planar path at a sample at arc length s for its hand rates: at a path joint
/// the piece the sample's side of the knot lies on (`left_limit`: the piece that ends there).
/// In a motion from rest to rest (`rest`) the seam's ends are knots too: the row before the
/// seam's first is on the run-in's line, the row after its last on the run-out's.
pub(super) fn planar_rate_point(path: &Path, s: f64, left_limit: bool, rest: bool) -> PathPoint {
    let length = path.length();
    let tol = TIMING_TOLERANCE * (1.0 + length);
    if rest && ((left_limit && s <= tol) || (!left_limit && s >= length - tol)) {
        let (end, u) = if s <= tol {
            (path.at(0.0), s)
        } else {
            (path.at_left(length), s - length)
        };
        return PathPoint::on_line(end.position, end.tangent, u);
    }
    if left_limit && (0.0..=length).contains(&s) {
        path.at_left(s)
    } else {
        planar_point(path, s)
    }
}

/// How s runs in time over a motion from rest to rest, as the samples say and the check
/// confirms: s = v (t - t0) on the stretch at constant speed (the seam and its leads), the
/// written (s, sd, sdd) elsewhere.
#[derive(Debug, Clone, Copy)]
pub(super) struct RestTiming {
    speed: f64,
    length: f64,
    /// The stretch of s at constant speed: from -lead_in to L + lead_out.
    steady: (f64, f64),
    /// The time the hand passes s = 0.
    t0: f64,
}

impl RestTiming {
    /// The timing of `samples`, or the failures that keep it from being read.
    pub(super) fn of(
        scenario: &crate::scenario::Scenario,
        speed: f64,
        length: f64,
        samples: &[Sample],
        failures: &mut Vec<String>,
    ) -> Option<RestTiming> {
        let run = &scenario.run;
        let steady = (-run.lead_in, length + run.lead_out);
        let tol = TIMING_TOLERANCE * (1.0 + length);
        if let Some(k) = samples
            .iter()
            .position(|x| !x.sd.is_some_and(f64::is_finite) || !x.sdd.is_some_and(f64::is_finite))
        {
            failures.push(format!(
                "samples[{k}]: a motion from rest to rest (run.ends = \"rest\") needs finite sd and sdd"
            ));
            return None;
        }
        let Some(first_steady) = samples
            .iter()
            .find(|x| x.s >= steady.0 - tol && x.s <= steady.1 + tol)
        else {
            failures.push("no sample lies on the seam".to_string());
            return None;
        };
        Some(RestTiming {
            speed,
            length,
            steady,
            t0: first_steady.t - first_steady.s / speed,
        })
    }

    /// The seam's interval [t0, t1] (s).
    pub(super) fn seam_interval(&self) -> [f64; 2] {
        [self.t0, self.t0 + self.length / self.speed]
    }

    fn tolerance(&self) -> f64 {
        TIMING_TOLERANCE * (1.0 + self.length)
    }

    fn steady(&self, s: f64) -> bool {
        s >= self.steady.0 - self.tolerance() && s <= self.steady.1 + self.tolerance()
    }

    /// The path speed and acceleration a sample writes.
    pub(super) fn rates(sample: &Sample) -> (f64, f64) {
        (sample.sd.unwrap_or(f64::NAN), sample.sdd.unwrap_or(f64::NAN))
    }

    /// The arc length the check puts the hand at for a sample, and what is wrong with the
    /// sample's timing: on the steady stretch s = v (t - t0) at speed v; everywhere a path
    /// speed of at least 0.
    pub(super) fn sample_s(&self, k: usize, sample: &Sample, failures: &mut Vec<String>) -> f64 {
        let (sd, _) = Self::rates(sample);
        if sd < -TIMING_TOLERANCE * self.speed {
            failures.push(format!(
                "samples[{k}]: sd = {sd} m/s: the hand moves backwards along the path"
            ));
        }
        if !self.steady(sample.s) {
            return sample.s;
        }
        let timed = self.speed * (sample.t - self.t0);
        if (sample.s - timed).abs() > self.tolerance()
            || (sd - self.speed).abs() > TIMING_TOLERANCE * self.speed
        {
            failures.push(format!(
                "samples[{k}]: s = {} m at sd = {sd} m/s is not v (t - t0) = {timed} m at v = {} m/s: the hand speed is not constant over the seam",
                sample.s, self.speed
            ));
        }
        timed
    }

    /// The arc length at fraction `u` of the interval from sample `a` to `b` (of `h` s): v (t - t0)
    /// on the steady stretch, else the quintic of the written (s, sd, sdd).
    pub(super) fn s_within(&self, a: &Sample, b: &Sample, h: f64, u: f64) -> f64 {
        if self.steady(a.s) && self.steady(b.s) {
            return self.speed * (a.t + u * h - self.t0);
        }
        let ((sda, sdda), (sdb, sddb)) = (Self::rates(a), Self::rates(b));
        quintic_hermite(h, u, [a.s, sda, sdda], [b.s, sdb, sddb]).0
    }

    /// How far the written s and sd of sample `a` integrate from those of the next sample `b`
    /// (relative to v h and the largest |sdd| h, as for the joints); on the steady stretch the
    /// path must not accelerate.
    pub(super) fn interval_residual(
        &self,
        k: usize,
        (a, b): (&Sample, &Sample),
        h: f64,
        sdd_scale: f64,
        failures: &mut Vec<String>,
    ) -> f64 {
        let ((sda, sdda), (sdb, sddb)) = (Self::rates(a), Self::rates(b));
        if self.steady(a.s) && self.steady(b.s) {
            if sdda.abs().max(sddb.abs()) > TIMING_TOLERANCE * sdd_scale.max(self.speed * self.speed) {
                failures.push(format!(
                    "samples[{k}..{}]: sdd is not 0 at the constant seam speed",
                    k + 2
                ));
            }
            return 0.0;
        }
        let ds = a.s + h / 2.0 * (sda + sdb) + h * h / 12.0 * (sdda - sddb) - b.s;
        let dsd = sda + h / 2.0 * (sdda + sddb) - sdb;
        (ds.abs() / (h * self.speed)).max(dsd.abs() / (h * sdd_scale))
    }

    /// The ends: the motion starts at t = 0 and s at most -lead_in, ends at s at least
    /// L + lead_out, at rest (sd = 0, qd = 0) at both.
    pub(super) fn check_ends(&self, samples: &[Sample], qd_scale: f64, failures: &mut Vec<String>) {
        let (Some(first), Some(last)) = (samples.first(), samples.last()) else {
            return;
        };
        if first.t != 0.0 {
            failures.push(format!("the motion starts at t = {} s, not at 0", first.t));
        }
        let tol = self.tolerance();
        if first.s > self.steady.0 + tol || last.s < self.steady.1 - tol {
            failures.push(format!(
                "the samples cover s = {} to {} m, not the seam with its leads, {} to {} m",
                first.s, last.s, self.steady.0, self.steady.1
            ));
        }
        for (which, sample) in [("first", first), ("last", last)] {
            let moving = sample.qd.iter().fold(0.0_f64, |m, x| m.max(x.abs())) / qd_scale;
            let (sd, _) = Self::rates(sample);
            if moving > TIMING_TOLERANCE || sd.abs() > TIMING_TOLERANCE * self.speed {
                failures.push(format!(
                    "the {which} sample is not at rest (sd = {sd} m/s, largest |qd| {:.3e} rad/s)",
                    moving * qd_scale
                ));
            }
        }
    }
}

/// The largest |sdd| of the samples (at least 1e-9): the scale of the path acceleration's
/// residuals.
pub(super) fn sdd_scale(samples: &[Sample]) -> f64 {
    samples
        .iter()
        .filter_map(|s| s.sdd)
        .fold(0.0_f64, |m, x| m.max(x.abs()))
        .max(1e-9)
}
