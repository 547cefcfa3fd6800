//! A quick guess of a feasible speed, where the search for a bound starts.

use super::interval::Interval;
use super::jets::path_box;
use super::model;
use super::problem::Problem;
use crate::planar::kinematics::Elbow;

/// A quick guess of a feasible speed (not a claim): the best constant orientation, sampled.
pub fn speed_guess(problem: &Problem, elbows: &[Elbow]) -> f64 {
    let l = problem.path.length();
    let limits = &problem.limits;
    let mut best: f64 = 0.0;
    for &elbow in elbows {
        for i in 0..64 {
            let eta =
                Interval::point(-std::f64::consts::PI + (i as f64 + 0.5) * std::f64::consts::TAU / 64.0);
            // The torque at unit speed, gravity and the joint rates at each sample (none where
            // the arm cannot reach), evaluated once: the bisection on v below only scales them.
            let samples: Option<Vec<[[f64; 3]; 3]>> = (0..=64)
                .map(|k| {
                    let s = l * k as f64 / 64.0;
                    let pb = path_box(problem.path, s, s);
                    let enc = model::enclose(
                        &problem.arm,
                        elbow.sign(),
                        &pb,
                        eta,
                        Interval::point(1.0),
                        Interval::point(0.0),
                    )?;
                    Some([
                        enc.a.map(|x| x.mid()),
                        enc.g.map(|x| x.mid()),
                        enc.qd.map(|x| x.mid().abs()),
                    ])
                })
                .collect();
            let Some(samples) = samples else { continue };
            // Whether every sampled torque and joint speed is within its limits at speed v.
            let ok = |v: f64| {
                samples.iter().all(|[a, g, qd]| {
                    (0..3).all(|j| {
                        let t = a[j] * v * v + g[j];
                        t >= limits.lo[j]
                            && t <= limits.hi[j]
                            && limits.vmax[j].is_none_or(|m| qd[j] * v <= m)
                    })
                })
            };
            if !ok(1e-4) {
                continue;
            }
            let (mut lo, mut hi) = (1e-4, 1e-4);
            while ok(hi) && hi < 1e3 {
                lo = hi;
                hi *= 2.0;
            }
            for _ in 0..30 {
                let m = 0.5 * (lo + hi);
                if ok(m) { lo = m } else { hi = m }
            }
            best = best.max(lo);
        }
    }
    best
}
