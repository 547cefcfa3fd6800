//! A motion checked at given instants alone (a controller's fixed-period samples), and how far
//! joint-linear interpolation between them strays from the path.

use super::arm::CheckedArm;
use super::{Certificate, Check};
use crate::motion::sample::JointInstant;
use crate::scenario::Scenario;

/// Checks a motion at the given instants alone (a controller's fixed-period samples of a
/// certified plan): at each, the torques by RNEA against the limits as [`certify`] takes them
/// (less the margin, over the model-error box), the joint speeds and positions against theirs,
/// the hand on the path at the instant's arc length, and the written torques and tool
/// orientation against RNEA and the forward kinematics. Nothing is said of the motion between
/// the instants (a controller's own interpolation), nor of torque rates.
pub fn certify_instants(scenario: &Scenario, speed: f64, instants: &[JointInstant]) -> Certificate {
    let mut check = match Check::start(scenario, speed, instants.len()) {
        Ok(check) => check,
        Err(cert) => return *cert,
    };
    let n = check.limits.len();
    for (k, p) in instants.iter().enumerate() {
        let values = [&p.q, &p.qd, &p.qdd, &p.tau];
        if values
            .iter()
            .any(|c| c.len() != n || c.iter().any(|x| !x.is_finite()))
        {
            check.cert.failures.push(format!(
                "samples[{k}]: needs {n} finite values in q, qd, qdd and tau"
            ));
            return check.cert;
        }
        check.point(p.t, p.on_path.then_some(p.s), &p.q, &p.qd, &p.qdd);
        check.torque_residuals(k, &p.tau);
        check.orientation(k, &p.q, p.orientation.as_ref());
    }
    check.motion_verdicts();
    check.limit_verdicts();
    check.cert.ok = check.cert.failures.is_empty();
    check.cert
}

/// How far a controller that interpolates linearly in joint space between consecutive instants
/// takes the hand from the path: the largest distance (m) of the hand from the nearest path point
/// at `fractions` evenly spaced points inside every interval, and for a spatial arm the largest
/// angle (rad) between the tool frame there and what the task holds (the axis, or the whole
/// frame). `None` when the scenario gives no model.
pub fn linear_deviation(
    scenario: &Scenario,
    instants: &[JointInstant],
    fractions: usize,
) -> Option<(f64, Option<f64>)> {
    let model = CheckedArm::of(scenario).ok()?;
    let length = model.length();
    let mut distance = 0.0_f64;
    let mut angle: Option<f64> = None;
    for pair in instants.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        // A transfer has no path to deviate from.
        if !(a.on_path && b.on_path) {
            continue;
        }
        for m in 1..=fractions {
            let u = m as f64 / (fractions + 1) as f64;
            let q: Vec<f64> = a.q.iter().zip(&b.q).map(|(x, y)| x + u * (y - x)).collect();
            let hand = model.hand(&q)?;
            // The nearest point lies near the stretch the interval covers; the distance to the
            // path is unimodal over so short a stretch.
            let reach = (b.s - a.s).abs().max(1e-9 * (1.0 + length));
            // A motion from rest to rest runs on beyond the seam's ends, on its tangent lines.
            let (first, last) = if scenario.run.at_rest() {
                (f64::NEG_INFINITY, f64::INFINITY)
            } else {
                (0.0, length)
            };
            let (mut lo, mut hi) = (
                (a.s.min(b.s) - reach).max(first),
                (a.s.max(b.s) + reach).min(last),
            );
            let gap = |s: f64| (model.path_point(s) - hand).norm();
            for _ in 0..60 {
                let (l, r) = (lo + (hi - lo) / 3.0, hi - (hi - lo) / 3.0);
                if gap(l) <= gap(r) {
                    hi = r;
                } else {
                    lo = l;
                }
            }
            let nearest = 0.5 * (lo + hi);
            distance = distance.max(gap(nearest));
            if let CheckedArm::Spatial { arm, hold, .. } = &model {
                let off = arm
                    .tool_pose(&q)
                    .map_or(f64::INFINITY, |p| hold.error(&p.rotation, nearest));
                angle = Some(angle.unwrap_or(0.0).max(off));
            }
        }
    }
    Some((distance, angle))
}
