//! Time-optimal path parameterisation on a grid (docs/design.md, "Run-in and run-out"): along a
//! geometric joint path q(s) the torques are linear in the path acceleration u = s_ddot and in
//! x = s_dot^2, tau = a(s) u + b(s) x + c(s), so at each grid point the limits bound u by an
//! interval that depends on x (over a model-error box too: the worst case is convex in (u, x)).
//! A backward pass finds the largest x from which the target speed at the end can still be met,
//! a forward pass accelerates from rest as hard as the limits and that bound allow (the discrete
//! scheme of TOPP-RA: u is constant between grid points, so x is linear in s there).

use crate::planar::robust::sublevel_interval;

/// One joint's torque at a grid point as a function of (u, x): the centre a u + b x + c and,
/// over a model-error box, the weighted regressor terms p u + q x + r whose absolute values add
/// to the worst case.
#[derive(Debug, Clone, Default)]
pub struct TorqueRow {
    /// d tau / du.
    pub a: f64,
    /// d tau / dx.
    pub b: f64,
    /// tau at u = x = 0 (gravity).
    pub c: f64,
    /// The box's terms (p, q, r).
    pub terms: Vec<[f64; 3]>,
    /// Lowest and highest torque allowed (N m).
    pub limits: (f64, f64),
}

/// What bounds the motion at one grid point.
#[derive(Debug, Clone, Default)]
pub struct Stage {
    /// One row per joint.
    pub rows: Vec<TorqueRow>,
    /// The largest x the joint speed limits allow (infinite without them).
    pub x_max: f64,
}

impl Stage {
    /// The interval of path accelerations the limits allow at x; `None` when none does.
    pub fn accelerations(&self, x: f64) -> Option<(f64, f64)> {
        if !(x >= 0.0 && x <= self.x_max) {
            return None;
        }
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        let mut terms = Vec::new();
        for row in &self.rows {
            let constant = row.b * x + row.c;
            terms.clear();
            terms.extend(row.terms.iter().map(|[p, q, r]| (*p, q * x + r)));
            // Upper side: centre + sum |term| <= max; lower side: -centre + sum |term| <= -min.
            let (l1, h1) = sublevel_interval(row.a, constant, &terms, row.limits.1)?;
            let (l2, h2) = sublevel_interval(-row.a, -constant, &terms, -row.limits.0)?;
            lo = lo.max(l1).max(l2);
            hi = hi.min(h1).min(h2);
        }
        (lo <= hi && lo.is_finite() && hi.is_finite()).then_some((lo, hi))
    }
}

/// The limits on one step of the grid, from point k to k + 1 at a constant u: those of point k
/// at x, and those of point k + 1 at x + 2 step u, both linear in (u, x) (the torques at both
/// ends of the step, not only at its start, so the written motion keeps the limits at the left
/// limit of every knot too).
#[derive(Debug, Clone)]
struct Step {
    both: Stage,
    /// The next point's speed bound and the step (m).
    x_max_next: f64,
    step: f64,
}

impl Step {
    fn of(now: &Stage, next: &Stage, step: f64) -> Step {
        let mut both = now.clone();
        both.rows.extend(next.rows.iter().map(|row| {
            TorqueRow {
                a: row.a + 2.0 * step * row.b,
                terms: row
                    .terms
                    .iter()
                    .map(|[p, q, r]| [p + 2.0 * step * q, *q, *r])
                    .collect(),
                ..row.clone()
            }
        }));
        Step {
            both,
            x_max_next: next.x_max,
            step,
        }
    }

    fn accelerations(&self, x: f64) -> Option<(f64, f64)> {
        let (lo, hi) = self.both.accelerations(x)?;
        let hi = hi.min((self.x_max_next - x) / (2.0 * self.step));
        (lo <= hi).then_some((lo, hi))
    }
}

/// A timed profile on the grid: x at every grid point and the constant u of every step.
#[derive(Debug, Clone)]
pub struct Profile {
    /// s_dot^2 at each grid point.
    pub x: Vec<f64>,
    /// The path acceleration over each step (one fewer than grid points).
    pub u: Vec<f64>,
}

/// Why no profile reaches the target.
#[derive(Debug, Clone, PartialEq)]
pub enum Shortfall {
    /// The fastest motion from rest reaches only this x at the end.
    TooShort(f64),
    /// At grid point `k` no motion satisfies the limits (even at rest, or at the x reached).
    Blocked(usize),
}

/// Bisection steps on x (relative resolution 2^-BISECTIONS of the bracket).
const BISECTIONS: usize = 60;
/// Doublings of the bracket when searching for the largest x.
const DOUBLINGS: usize = 80;

/// From rest at the first grid point to x = `target` at the last (0: rest again), on a grid of
/// step `step`: the time-optimal profile, or why none exists.
pub fn from_rest(stages: &[Stage], step: f64, target: f64) -> Result<Profile, Shortfall> {
    let n = stages.len();
    if n < 2 {
        return Err(Shortfall::Blocked(0));
    }
    if stages[n - 1].accelerations(target).is_none() {
        return Err(Shortfall::Blocked(n - 1));
    }
    let steps: Vec<Step> = stages.windows(2).map(|w| Step::of(&w[0], &w[1], step)).collect();
    // Backward: the largest x at each point from which the next point's bound can be kept.
    let mut bound = vec![0.0; n];
    bound[n - 1] = target;
    for k in (0..n - 1).rev() {
        let next = bound[k + 1];
        let keeps = |x: f64| {
            steps[k]
                .accelerations(x)
                .is_some_and(|(lo, _)| x + 2.0 * step * lo <= next)
        };
        if !keeps(0.0) {
            return Err(Shortfall::Blocked(k));
        }
        bound[k] = largest(keeps, next.max(target));
    }
    // Forward: as fast as the limits and the bound allow.
    let mut x = vec![0.0; n];
    let mut u = vec![0.0; n - 1];
    for k in 0..n - 1 {
        let Some((lo, hi)) = steps[k].accelerations(x[k]) else {
            return Err(Shortfall::Blocked(k));
        };
        let mut next = x[k] + 2.0 * step * hi;
        if next > bound[k + 1] {
            next = bound[k + 1];
        }
        let uk = (next - x[k]) / (2.0 * step);
        if uk < lo - 1e-9 * lo.abs().max(1.0) || next < 0.0 {
            return Err(Shortfall::Blocked(k));
        }
        if next <= 0.0 && !(target == 0.0 && k + 2 == n) {
            // Stuck at rest: the limits let the hand not move off (a target of rest is
            // reached on the last step only).
            return Err(Shortfall::Blocked(k));
        }
        x[k + 1] = next;
        u[k] = uk;
    }
    let reached = x[n - 1];
    if reached < target * (1.0 - 1e-12) {
        return Err(Shortfall::TooShort(reached));
    }
    x[n - 1] = target;
    u[n - 2] = (target - x[n - 2]) / (2.0 * step);
    Ok(Profile { x, u })
}

/// The largest x >= 0 with `holds(x)`, for a predicate true on an interval that contains 0.
fn largest(holds: impl Fn(f64) -> bool, start: f64) -> f64 {
    let mut hi = start.max(1e-12) * 2.0;
    let mut lo = 0.0;
    let mut doublings = 0;
    while holds(hi) && doublings < DOUBLINGS {
        lo = hi;
        hi *= 2.0;
        doublings += 1;
    }
    if doublings == DOUBLINGS {
        return lo;
    }
    for _ in 0..BISECTIONS {
        let mid = 0.5 * (lo + hi);
        if holds(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    /// A point mass pushed along a line by a force within +-f: tau = m u, so the fastest run-up
    /// from rest to speed v takes the length v^2 / (2 f / m) exactly.
    #[test]
    fn a_point_mass_accelerates_at_its_force_limit() {
        let (m, f, v) = (2.0, 3.0, 1.5);
        let stage = Stage {
            rows: vec![TorqueRow {
                a: m,
                limits: (-f, f),
                ..TorqueRow::default()
            }],
            x_max: f64::INFINITY,
        };
        let needed = v * v / (2.0 * f / m);
        let grid = |length: f64| {
            let n = 101;
            (vec![stage.clone(); n], length / (n - 1) as f64)
        };
        let (stages, step) = grid(needed * 1.01);
        let profile = from_rest(&stages, step, v * v).unwrap();
        assert!((profile.u[0] - f / m).abs() < 1e-12);
        assert!(profile.x.windows(2).all(|w| w[1] >= w[0]));
        let (stages, step) = grid(needed * 0.99);
        match from_rest(&stages, step, v * v) {
            Err(Shortfall::TooShort(x)) => assert!((x - 0.99 * v * v).abs() < 1e-9),
            other => panic!("{other:?}"),
        }
    }
}
