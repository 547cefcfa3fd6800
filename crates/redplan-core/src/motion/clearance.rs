//! The certificate's clearance check (docs/design.md, "Collision"): the written motion keeps
//! `collision.clearance` from every obstacle and between non-adjacent links at every instant,
//! not only at the samples.
//!
//! Between two samples the motion is the quintic Hermite interpolant of (q, qd, qdd); its Bernstein
//! control points bound how far each joint turns from either end (|q_i(t) - q_i(t_k)|) and how
//! fast (|qd_i|). No point of a link then moves more than D = sum reach_i |dq_i| (reach_i: the
//! farthest point of that link from joint i's axis; with the URDF's geometry per body, else
//! one for the whole arm), and a distance to an obstacle changes no more than the farthest
//! moving link moves (a distance between two links no more than the sum of both). So on an interval of h seconds with
//! distances d_a, d_b at its ends the distance is at least
//! max(d_a - D_a, d_b - D_b, (d_a + d_b - L h) / 2), L the bound on the points' speed. Where that
//! does not reach the clearance the interval is halved (its halves are the same quintic's) and
//! the distance measured at the middle, up to [`MAX_DEPTH`] times.
//!
//! The model is built here from the scenario, independently of the planners' task; only the
//! geometry ([`crate::collision`]) is shared.

use crate::collision::{Closest, Model};
use crate::motion::certificate::quintic_hermite;
use crate::motion::sample::Sample;
use crate::scenario::Scenario;

/// Halvings of one interval before the clearance is declared unproven there.
const MAX_DEPTH: usize = 12;

/// What the clearance check found.
#[derive(Debug, Clone, PartialEq)]
pub struct ClearanceReport {
    /// The smallest distance measured (at the samples and the points the proof looked at), m.
    pub min_clearance: f64,
    /// The smallest distance proven for the whole motion, m.
    pub proven_clearance: f64,
    /// The pair of `min_clearance`: a link's name and an obstacle's or another link's.
    pub closest_pair: [String; 2],
    /// When `min_clearance` is reached (s).
    pub t: f64,
    /// Why the clearance is not proven; empty when it is.
    pub failures: Vec<String>,
}

/// One end of an interval: the time, the joint states and the distances there.
#[derive(Clone)]
struct End {
    t: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    /// Smallest distance to an obstacle and between links (infinite when none).
    obstacle: f64,
    links: f64,
}

/// The clearance of the written samples of a scenario with a `[collision]` section; `None`
/// without one (or for an arm it does not model).
pub fn check_clearance(scenario: &Scenario, samples: &[Sample]) -> Option<ClearanceReport> {
    scenario.collision.as_ref()?;
    let model = match Model::of(scenario) {
        Ok(Some(m)) => m,
        Ok(None) => return None,
        Err(e) => {
            return Some(ClearanceReport {
                min_clearance: f64::NAN,
                proven_clearance: f64::NAN,
                closest_pair: [String::new(), String::new()],
                t: 0.0,
                failures: vec![format!("collision: {e}")],
            });
        }
    };
    if model.is_empty() {
        return None;
    }
    let mut check = Check {
        model: &model,
        min: None,
        min_t: 0.0,
        proven: f64::INFINITY,
        failures: Vec::new(),
    };
    let ends: Vec<End> = samples
        .iter()
        .map(|s| check.end(s.t, s.q.clone(), s.qd.clone(), s.qdd.clone()))
        .collect();
    for pair in ends.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        if b.t > a.t {
            check.interval(a, b, 0);
        } else {
            check.proven = check
                .proven
                .min(a.obstacle.min(a.links))
                .min(b.obstacle.min(b.links));
        }
    }
    let closest = check.min?;
    let clearance = model.clearance();
    if check.proven < clearance && check.failures.is_empty() {
        check.failures.push(format!(
            "collision: the clearance {} m is not kept",
            crate::error::compact(clearance)
        ));
    }
    if closest.distance < clearance {
        check.failures.insert(
            0,
            format!(
                "collision: at t = {:.6} s {} is {} m away, below the clearance {} m",
                check.min_t,
                pair_text(&model, &closest),
                crate::error::compact(closest.distance),
                crate::error::compact(clearance)
            ),
        );
    }
    Some(ClearanceReport {
        min_clearance: closest.distance,
        proven_clearance: check.proven,
        closest_pair: model.names(&closest.pair),
        t: check.min_t,
        failures: check.failures,
    })
}

/// "link 'link 3' to obstacle 'post'".
fn pair_text(model: &Model, closest: &Closest) -> String {
    let [a, b] = model.names(&closest.pair);
    let what = match closest.pair.other {
        crate::collision::Other::Obstacle(_) => "obstacle",
        crate::collision::Other::Link(_) => "link",
    };
    format!("link '{a}' to {what} '{b}'")
}

struct Check<'a> {
    model: &'a Model,
    min: Option<Closest>,
    min_t: f64,
    /// The smallest distance proven so far.
    proven: f64,
    failures: Vec<String>,
}

impl Check<'_> {
    /// The distances at one instant, kept when the smallest so far.
    fn end(&mut self, t: f64, q: Vec<f64>, qd: Vec<f64>, qdd: Vec<f64>) -> End {
        let (obstacle, links) = self.model.closest_of_angles(&q);
        for c in [obstacle, links].into_iter().flatten() {
            if self.min.is_none_or(|m| c.distance < m.distance) {
                self.min = Some(c);
                self.min_t = t;
            }
        }
        End {
            t,
            q,
            qd,
            qdd,
            obstacle: obstacle.map_or(f64::INFINITY, |c| c.distance),
            links: links.map_or(f64::INFINITY, |c| c.distance),
        }
    }

    /// Proves the clearance over [a.t, b.t], halving the interval where the bound falls short.
    fn interval(&mut self, a: &End, b: &End, depth: usize) {
        let clearance = self.model.clearance();
        let h = b.t - a.t;
        let n = a.q.len();
        let (mut da, mut db, mut w) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for i in 0..n {
            (da[i], db[i], w[i]) =
                bernstein_bounds(h, [a.q[i], a.qd[i], a.qdd[i]], [b.q[i], b.qd[i], b.qdd[i]]);
        }
        // How far a distance to an obstacle, and one between two links, can change from either
        // end, and how fast.
        let from_a = self.model.motion_bounds(&da);
        let from_b = self.model.motion_bounds(&db);
        let speed = self.model.motion_bounds(&w);
        let bound = |dist_a: f64, dist_b: f64, pick: fn((f64, f64)) -> f64| {
            (dist_a - pick(from_a))
                .max(dist_b - pick(from_b))
                .max((dist_a + dist_b - pick(speed) * h) / 2.0)
        };
        let lower = bound(a.obstacle, b.obstacle, |m| m.0).min(bound(a.links, b.links, |m| m.1));
        if lower >= clearance || a.obstacle.min(a.links) < clearance || b.obstacle.min(b.links) < clearance {
            // Proven, or already failed at an end (named there).
            self.proven = self
                .proven
                .min(lower.min(a.obstacle.min(a.links)).min(b.obstacle.min(b.links)));
            return;
        }
        if depth >= MAX_DEPTH {
            self.proven = self.proven.min(lower);
            if self.failures.len() < 3 {
                self.failures.push(format!(
                    "collision: between t = {:.6} and {:.6} s the clearance {} m is not proven (distances {} and {} m at the ends)",
                    a.t,
                    b.t,
                    crate::error::compact(clearance),
                    crate::error::compact(a.obstacle.min(a.links)),
                    crate::error::compact(b.obstacle.min(b.links))
                ));
            }
            return;
        }
        let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for i in 0..n {
            (q[i], qd[i], qdd[i]) =
                quintic_hermite(h, 0.5, [a.q[i], a.qd[i], a.qdd[i]], [b.q[i], b.qd[i], b.qdd[i]]);
        }
        let mid = self.end(a.t + h / 2.0, q, qd, qdd);
        self.interval(a, &mid, depth + 1);
        self.interval(&mid, b, depth + 1);
    }
}

/// For one joint on an interval of `h` seconds: the largest |q(t) - q(start)|, the largest
/// |q(t) - q(end)| and the largest |qd(t)| of the quintic Hermite interpolant, from its
/// Bernstein control points (the curve lies in their convex hull, its rate in that of their
/// differences).
fn bernstein_bounds(h: f64, start: [f64; 3], end: [f64; 3]) -> (f64, f64, f64) {
    let [q0, v0, a0] = start;
    let [q1, v1, a1] = end;
    let p = [
        q0,
        q0 + h * v0 / 5.0,
        q0 + 2.0 * h * v0 / 5.0 + h * h * a0 / 20.0,
        q1 - 2.0 * h * v1 / 5.0 + h * h * a1 / 20.0,
        q1 - h * v1 / 5.0,
        q1,
    ];
    let from_start = p.iter().map(|x| (x - q0).abs()).fold(0.0, f64::max);
    let from_end = p.iter().map(|x| (x - q1).abs()).fold(0.0, f64::max);
    let rate = p
        .windows(2)
        .map(|w| 5.0 * (w[1] - w[0]).abs() / h)
        .fold(0.0, f64::max);
    (from_start, from_end, rate)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    #[test]
    fn the_bernstein_bounds_hold_along_the_quintic() {
        let (h, start, end) = (0.3, [0.2, -1.5, 4.0], [0.1, 2.0, -7.0]);
        let (from_start, from_end, rate) = bernstein_bounds(h, start, end);
        for k in 0..=1000 {
            let (q, qd, _) = quintic_hermite(h, k as f64 / 1000.0, start, end);
            assert!((q - start[0]).abs() <= from_start + 1e-15);
            assert!((q - end[0]).abs() <= from_end + 1e-15);
            assert!(qd.abs() <= rate + 1e-12);
        }
        // The bounds are not loose by much: the rate at the ends is reached.
        assert!(rate < 3.0 * start[1].abs().max(end[1].abs()) + 1.0);
    }
}
