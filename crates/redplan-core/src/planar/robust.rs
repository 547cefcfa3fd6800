//! Torques under model error (docs/design.md, "Torque margin and model error").
//!
//! A planar link's torques are linear in its base parameters pi = (m, m c, I + m c^2): mass,
//! first moment about the joint and inertia about the joint, so `tau = Y(q, qd, qdd) pi`
//! ([`planar_regressor`]). A box of parameter errors (relative errors of every mass, centre of
//! mass and inertia, and an optional payload at the hand) is a box in pi, and over it each joint's
//! torque lies exactly in `Y_i pi_c +- |Y_i| d` (pi_c the box's centre, d its half widths). The
//! planners see this through [`TorqueSpread`]; the bounds solve for the admissible Ra or v^2 with
//! [`sublevel_interval`], exactly, since the worst case is convex and piecewise linear in either.

use serde::{Deserialize, Serialize};

use crate::error::finite;
use crate::error::{Error, Result};
use crate::limits::worst_ratio;
use crate::planar::arm::Arm;

/// Most base parameters a planar arm has: 3 per link for up to 4 links, and the payload.
pub const MAX_PARAMS: usize = 3 * 4 + 1;

/// The model error a robust plan is planned against: relative errors (0.05 for +-5 %) of every
/// link's mass, centre-of-mass distance and inertia, and an optional payload mass range held at
/// the hand (a point mass at the tip of the last link).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ModelError {
    /// Relative error of every link mass.
    pub mass: f64,
    /// Relative error of every centre-of-mass distance from the joint.
    pub com: f64,
    /// Relative error of every moment of inertia about the centre of mass.
    pub inertia: f64,
    /// [lightest, heaviest] payload at the hand (kg); none when unset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub payload: Option<[f64; 2]>,
}

impl ModelError {
    /// The same relative error on every mass, centre of mass and inertia, no payload.
    pub fn uniform(relative: f64) -> Self {
        ModelError {
            mass: relative,
            com: relative,
            inertia: relative,
            payload: None,
        }
    }

    /// Every relative error finite and in [0, 1); a payload range 0 <= min <= max, finite.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        for (name, value) in [("mass", self.mass), ("com", self.com), ("inertia", self.inertia)] {
            let field = format!("{prefix}.{name}");
            finite(&field, value)?;
            if !(0.0..1.0).contains(&value) {
                return Err(Error::invalid(
                    field,
                    value,
                    "a relative error must be in [0, 1) (0.05 for +-5 %)",
                ));
            }
        }
        if let Some([lo, hi]) = self.payload {
            finite(&format!("{prefix}.payload[0]"), lo)?;
            finite(&format!("{prefix}.payload[1]"), hi)?;
            if lo < 0.0 || hi < lo {
                return Err(Error::invalid(
                    format!("{prefix}.payload"),
                    format!("[{lo}, {hi}]"),
                    "must be [lightest, heaviest] with 0 <= lightest <= heaviest (kg)",
                ));
            }
        }
        Ok(())
    }
}

/// The box of base parameters a [`ModelError`] allows for an arm: per parameter its centre and
/// half width. Parameters 3k..3k+3 are link k's (m, m c, I + m c^2); the last, when there is a
/// payload, is the payload mass (its column is the last link's columns weighted 1, l, l^2).
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterBox {
    /// Centre of the box.
    pub center: Vec<f64>,
    /// Half widths (>= 0).
    pub half_width: Vec<f64>,
    /// The nominal parameters of the arm (the payload's is 0: the plan's torques carry none).
    pub nominal: Vec<f64>,
}

impl ParameterBox {
    /// The box of `error` around `arm`'s links. Each base parameter grows with m, c and I (all
    /// non-negative), so its range over the box of (m, c, I) runs from all three at their lowest
    /// to all three at their highest; the box of pi is the product of these ranges, which holds
    /// the image of the (m, c, I) box (conservative: it also holds corners no arm has).
    pub fn of_arm(arm: &Arm, error: &ModelError) -> Result<ParameterBox> {
        let n = arm.dof();
        let count = 3 * n + usize::from(error.payload.is_some());
        if count > MAX_PARAMS {
            return Err(Error::invalid(
                "planner.model_error",
                format!("{n} links"),
                "robust planning supports planar arms of up to 4 links",
            ));
        }
        let mut lo = Vec::with_capacity(count);
        let mut hi = Vec::with_capacity(count);
        let mut nominal = Vec::with_capacity(count);
        let base = |m: f64, c: f64, i: f64| [m, m * c, i + m * c * c];
        for link in &arm.links {
            let (m, c, i) = (link.mass, link.com, link.inertia);
            let low = base(
                m * (1.0 - error.mass),
                c * (1.0 - error.com),
                i * (1.0 - error.inertia),
            );
            let high = base(
                m * (1.0 + error.mass),
                c * (1.0 + error.com),
                i * (1.0 + error.inertia),
            );
            lo.extend(low);
            hi.extend(high);
            nominal.extend(base(m, c, i));
        }
        if let Some([p_lo, p_hi]) = error.payload {
            lo.push(p_lo);
            hi.push(p_hi);
            nominal.push(0.0);
        }
        Ok(ParameterBox {
            center: lo.iter().zip(&hi).map(|(a, b)| 0.5 * (a + b)).collect(),
            half_width: lo.iter().zip(&hi).map(|(a, b)| 0.5 * (b - a)).collect(),
            nominal,
        })
    }

    /// Number of parameters.
    pub fn len(&self) -> usize {
        self.center.len()
    }

    /// True without parameters.
    pub fn is_empty(&self) -> bool {
        self.center.is_empty()
    }

    /// True when the box has a payload parameter.
    pub fn has_payload(&self, arm: &Arm) -> bool {
        self.len() == 3 * arm.dof() + 1
    }
}

/// The regressor `Y(q, qd, qdd)` of a planar arm (gravity along -y), row-major n x P with
/// P = 3n (+1 with `payload`): `tau_i = sum_k Y[i][k] pi_k`.
///
/// Link j's moment about joint i <= j is `m_j p_ij x a_j + h_j (p_ij x r_j + e_j x a_j) + J_j
/// alpha_j`, with a_j the acceleration of joint j, e_j the link's direction, r_j = alpha_j e_j^perp
/// - omega_j^2 e_j, p_ij the vector from joint i to joint j (docs/design.md).
pub fn planar_regressor(
    arm: &Arm,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    payload: bool,
    rows: &mut [[f64; MAX_PARAMS]],
) {
    let n = arm.dof();
    let mut dirs = [[0.0; 2]; 4];
    crate::planar::dynamics::link_directions(q, &mut dirs[..n]);
    regressor_from_directions(arm, arm.gravity, &dirs[..n], qd, qdd, payload, rows);
}

/// [`planar_regressor`] from the link directions (cos theta_i, sin theta_i), with gravity
/// `gravity` along -y (0 to leave it out).
pub fn regressor_from_directions(
    arm: &Arm,
    gravity: f64,
    dirs: &[[f64; 2]],
    qd: &[f64],
    qdd: &[f64],
    payload: bool,
    rows: &mut [[f64; MAX_PARAMS]],
) {
    let n = arm.dof();
    let cross = |a: [f64; 2], b: [f64; 2]| a[0] * b[1] - a[1] * b[0];
    // Forward pass: joint accelerations a_j, r_j and alpha_j.
    let mut acc = [[0.0; 2]; 4];
    let mut rel = [[0.0; 2]; 4];
    let mut alpha = [0.0; 4];
    let (mut w, mut al) = (0.0, 0.0);
    let mut joint_acc = [0.0, gravity];
    for j in 0..n {
        w += qd[j];
        al += qdd[j];
        let e = dirs[j];
        rel[j] = [-al * e[1] - w * w * e[0], al * e[0] - w * w * e[1]];
        acc[j] = joint_acc;
        alpha[j] = al;
        let l = arm.links[j].length;
        joint_acc = [joint_acc[0] + l * rel[j][0], joint_acc[1] + l * rel[j][1]];
    }
    for (i, row) in rows.iter_mut().enumerate().take(n) {
        row.fill(0.0);
        let mut p = [0.0, 0.0];
        for j in i..n {
            let e = dirs[j];
            row[3 * j] = cross(p, acc[j]);
            row[3 * j + 1] = cross(p, rel[j]) + cross(e, acc[j]);
            row[3 * j + 2] = alpha[j];
            let l = arm.links[j].length;
            p = [p[0] + l * e[0], p[1] + l * e[1]];
        }
        if payload {
            let last = 3 * (n - 1);
            let l = arm.links[n - 1].length;
            row[3 * n] = row[last] + l * row[last + 1] + l * l * row[last + 2];
        }
    }
}

/// The torques of a state over a parameter box: the centre's torque and, per joint, every
/// parameter's column weighted by its half width (so the joint's torque lies in
/// `center_i +- sum_k |weighted[i][k]|`). Linear in (qd qd^T, qdd, gravity) like the torques, so
/// spreads of parts of a motion add ([`TorqueSpread::combine`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorqueSpread<const N: usize> {
    /// Torque with the box's centre parameters.
    pub center: [f64; N],
    /// `Y[i][k] d_k`.
    pub weighted: [[f64; MAX_PARAMS]; N],
    /// Parameters in use.
    pub count: usize,
}

impl<const N: usize> TorqueSpread<N> {
    /// The spread of the regressor rows `rows` over `bx`.
    pub fn from_rows(rows: &[[f64; MAX_PARAMS]; N], bx: &ParameterBox) -> Self {
        let mut spread = TorqueSpread {
            center: [0.0; N],
            weighted: [[0.0; MAX_PARAMS]; N],
            count: bx.len(),
        };
        for (i, row) in rows.iter().enumerate() {
            for (k, (y, (c, d))) in row.iter().zip(bx.center.iter().zip(&bx.half_width)).enumerate() {
                spread.center[i] += y * c;
                spread.weighted[i][k] = y * d;
            }
        }
        spread
    }

    /// `a self + b other`, term by term (the spread of a linear combination of two states'
    /// regressors, e.g. v^2 times the unit-speed part plus the gravity part).
    pub fn combine(&self, a: f64, other: &Self, b: f64) -> Self {
        let mut out = *self;
        for i in 0..N {
            out.center[i] = a * self.center[i] + b * other.center[i];
            for k in 0..self.count {
                out.weighted[i][k] = a * self.weighted[i][k] + b * other.weighted[i][k];
            }
        }
        out
    }

    /// The largest torque change of joint i over the box: `sum_k |Y_ik| d_k`.
    pub fn deviation(&self, i: usize) -> f64 {
        self.weighted[i][..self.count].iter().map(|x| x.abs()).sum()
    }

    /// The lowest and highest torque of joint i over the box.
    pub fn range(&self, i: usize) -> (f64, f64) {
        let d = self.deviation(i);
        (self.center[i] - d, self.center[i] + d)
    }

    /// The worst ratio of joint i to its limits over the box (on the side each extreme is on).
    pub fn ratio(&self, i: usize, torque_min: f64, torque_max: f64) -> f64 {
        let (lo, hi) = self.range(i);
        worst_ratio(lo, hi, torque_min, torque_max)
    }
}

/// Below this |p| a term of [`sublevel_interval`] is taken as constant.
const SLOPE_NEGLIGIBLE: f64 = 1e-300;

/// The interval of x where the convex piecewise-linear `f(x) = a x + b + sum_k |p_k x + r_k|`
/// is at most `bound`, exactly (from its kinks x = -r_k / p_k); `None` when it is empty. The
/// ends may be infinite.
pub fn sublevel_interval(a: f64, b: f64, terms: &[(f64, f64)], bound: f64) -> Option<(f64, f64)> {
    // Kinks in ascending order, and the value and slopes there.
    let mut kinks = [0.0; MAX_PARAMS];
    let mut count = 0;
    let mut slope_sum = 0.0;
    let mut constant = 0.0;
    for &(p, r) in terms {
        if p.abs() > SLOPE_NEGLIGIBLE {
            kinks[count] = -r / p;
            count += 1;
            slope_sum += p.abs();
        } else {
            constant += r.abs();
        }
    }
    let kinks = &mut kinks[..count];
    kinks.sort_unstable_by(f64::total_cmp);
    let f = |x: f64| {
        a * x
            + b
            + constant
            + terms
                .iter()
                .filter(|(p, _)| p.abs() > SLOPE_NEGLIGIBLE)
                .map(|(p, r)| (p * x + r).abs())
                .sum::<f64>()
    };
    let (left_slope, right_slope) = (a - slope_sum, a + slope_sum);
    if count == 0 {
        let value = b + constant;
        return linear_sublevel(a, value, bound);
    }
    let values: Vec<f64> = kinks.iter().map(|&x| f(x)).collect();
    let (best, &lowest) = values
        .iter()
        .enumerate()
        .min_by(|x, y| x.1.total_cmp(y.1))
        .unwrap_or((0, &f64::INFINITY));
    let last = count - 1;
    // Beyond the outer kinks f is linear with the outer slopes.
    let left_end = |from: usize| -> f64 {
        if left_slope < 0.0 {
            kinks[from] + (bound - values[from]) / left_slope
        } else {
            f64::NEG_INFINITY
        }
    };
    let right_end = |from: usize| -> f64 {
        if right_slope > 0.0 {
            kinks[from] + (bound - values[from]) / right_slope
        } else {
            f64::INFINITY
        }
    };
    if lowest > bound {
        // Only an unbounded side can come below the bound.
        return if left_slope > 0.0 {
            Some((
                f64::NEG_INFINITY,
                left_end_increasing(kinks[0], values[0], left_slope, bound),
            ))
        } else if right_slope < 0.0 {
            Some((
                right_end_decreasing(kinks[last], values[last], right_slope, bound),
                f64::INFINITY,
            ))
        } else {
            None
        };
    }
    // Walk outwards from the lowest kink to the first kink above the bound.
    let mut hi = right_end(last);
    for j in best + 1..count {
        if values[j] > bound {
            let (x0, f0, x1, f1) = (kinks[j - 1], values[j - 1], kinks[j], values[j]);
            hi = x0 + (bound - f0) * (x1 - x0) / (f1 - f0);
            break;
        }
    }
    let mut lo = left_end(0);
    for j in (0..best).rev() {
        if values[j] > bound {
            let (x0, f0, x1, f1) = (kinks[j], values[j], kinks[j + 1], values[j + 1]);
            lo = x1 - (bound - f1) * (x1 - x0) / (f0 - f1);
            break;
        }
    }
    Some((lo, hi))
}

/// {x : a x + value <= bound}.
fn linear_sublevel(a: f64, value: f64, bound: f64) -> Option<(f64, f64)> {
    if a > 0.0 {
        Some((f64::NEG_INFINITY, (bound - value) / a))
    } else if a < 0.0 {
        Some(((bound - value) / a, f64::INFINITY))
    } else if value <= bound {
        Some((f64::NEG_INFINITY, f64::INFINITY))
    } else {
        None
    }
}

/// Where f, increasing with `slope` left of x0 (f(x0) = f0 > bound), comes down to the bound.
fn left_end_increasing(x0: f64, f0: f64, slope: f64, bound: f64) -> f64 {
    x0 - (f0 - bound) / slope
}

/// Where f, decreasing with `slope` right of x0 (f(x0) = f0 > bound), comes down to the bound.
fn right_end_decreasing(x0: f64, f0: f64, slope: f64, bound: f64) -> f64 {
    x0 + (f0 - bound) / -slope
}

/// The interval of x where a joint's torque `center(x) = c1 x + c0` stays within
/// [torque_min, torque_max] for every parameter of the box, the spread being
/// `sum_k |p_k x + r_k|` (`terms`, half widths folded in); `None` when empty.
pub fn robust_interval(
    c1: f64,
    c0: f64,
    terms: &[(f64, f64)],
    torque_min: f64,
    torque_max: f64,
) -> Option<(f64, f64)> {
    let upper = sublevel_interval(c1, c0, terms, torque_max)?;
    let lower = sublevel_interval(-c1, -c0, terms, -torque_min)?;
    let (lo, hi) = (upper.0.max(lower.0), upper.1.min(lower.1));
    (lo <= hi).then_some((lo, hi))
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use crate::planar::dynamics::inverse_dynamics;

    fn rng(state: &mut u64) -> f64 {
        *state ^= *state << 13;
        *state ^= *state >> 7;
        *state ^= *state << 17;
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    fn random_arm(state: &mut u64, n: usize, gravity: f64) -> Arm {
        let mut arm = Arm::paper();
        arm.gravity = gravity;
        arm.links.truncate(n.min(3));
        while arm.links.len() < n {
            arm.links.push(arm.links[0].clone());
        }
        for link in &mut arm.links {
            link.length = 0.05 + 0.3 * rng(state);
            link.mass = 0.01 + rng(state);
            link.com = link.length * rng(state);
            link.inertia = 1e-5 + 1e-3 * rng(state);
        }
        arm
    }

    fn parameters(arm: &Arm) -> Vec<f64> {
        arm.links
            .iter()
            .flat_map(|l| [l.mass, l.mass * l.com, l.inertia + l.mass * l.com * l.com])
            .collect()
    }

    #[test]
    fn the_regressor_times_the_base_parameters_is_the_rnea() {
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        for trial in 0..400 {
            let n = 2 + trial % 3;
            let arm = random_arm(&mut state, n, if trial % 2 == 0 { 0.0 } else { 9.81 });
            let mut draw = |scale: f64| {
                (0..n)
                    .map(|_| scale * (2.0 * rng(&mut state) - 1.0))
                    .collect::<Vec<_>>()
            };
            let (q, qd, qdd) = (draw(4.0), draw(30.0), draw(3000.0));
            let mut rows = [[0.0; MAX_PARAMS]; 4];
            planar_regressor(&arm, &q, &qd, &qdd, false, &mut rows[..n]);
            let mut tau = vec![0.0; n];
            inverse_dynamics(&arm, &q, &qd, &qdd, &mut tau);
            let pi = parameters(&arm);
            let scale = tau.iter().fold(1e-3_f64, |m, t| m.max(t.abs()));
            for i in 0..n {
                let y_pi: f64 = (0..3 * n).map(|k| rows[i][k] * pi[k]).sum();
                assert!(
                    (y_pi - tau[i]).abs() <= 1e-12 * scale,
                    "trial {trial} joint {i}: Y pi = {y_pi}, RNEA = {}",
                    tau[i]
                );
            }
            // A payload at the tip is a point mass there: the arm with it added to the last link.
            let payload = 0.3 * rng(&mut state);
            planar_regressor(&arm, &q, &qd, &qdd, true, &mut rows[..n]);
            let mut loaded = arm.clone();
            let last = loaded.links.last_mut().unwrap();
            let (m, c, l) = (last.mass, last.com, last.length);
            let c_new = (m * c + payload * l) / (m + payload);
            last.inertia += m * (c - c_new).powi(2) + payload * (l - c_new).powi(2);
            last.mass += payload;
            last.com = c_new;
            inverse_dynamics(&loaded, &q, &qd, &qdd, &mut tau);
            for i in 0..n {
                let y_pi: f64 =
                    (0..3 * n).map(|k| rows[i][k] * pi[k]).sum::<f64>() + rows[i][3 * n] * payload;
                assert!(
                    (y_pi - tau[i]).abs() <= 1e-11 * scale,
                    "payload: {y_pi} vs {}",
                    tau[i]
                );
            }
        }
    }

    #[test]
    fn the_worst_case_is_the_worst_corner_of_the_box() {
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let error = ModelError {
            mass: 0.05,
            com: 0.03,
            inertia: 0.08,
            payload: Some([0.0, 0.02]),
        };
        for trial in 0..30 {
            let arm = random_arm(&mut state, 3, 9.81 * (trial % 2) as f64);
            let bx = ParameterBox::of_arm(&arm, &error).unwrap();
            assert_eq!(bx.len(), 10);
            let mut draw = |scale: f64| {
                (0..3)
                    .map(|_| scale * (2.0 * rng(&mut state) - 1.0))
                    .collect::<Vec<_>>()
            };
            let (q, qd, qdd) = (draw(4.0), draw(30.0), draw(3000.0));
            let mut rows = [[0.0; MAX_PARAMS]; 3];
            planar_regressor(&arm, &q, &qd, &qdd, true, &mut rows);
            let spread = TorqueSpread::<3>::from_rows(&rows, &bx);
            for (i, row) in rows.iter().enumerate() {
                let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
                for corner in 0..1u32 << bx.len() {
                    let tau: f64 = (0..bx.len())
                        .map(|k| {
                            let sign = if corner >> k & 1 == 1 { 1.0 } else { -1.0 };
                            row[k] * (bx.center[k] + sign * bx.half_width[k])
                        })
                        .sum();
                    lo = lo.min(tau);
                    hi = hi.max(tau);
                }
                let (slo, shi) = spread.range(i);
                let scale = hi.abs().max(lo.abs()).max(1e-9);
                assert!((slo - lo).abs() < 1e-12 * scale && (shi - hi).abs() < 1e-12 * scale);
            }
        }
    }

    #[test]
    fn the_box_holds_every_arm_of_the_relative_errors() {
        let arm = Arm::paper();
        let error = ModelError::uniform(0.05);
        let bx = ParameterBox::of_arm(&arm, &error).unwrap();
        for corner in 0..1u32 << 9 {
            let mut a = arm.clone();
            for (j, link) in a.links.iter_mut().enumerate() {
                let s = |bit: u32| {
                    if corner >> (3 * j as u32 + bit) & 1 == 1 {
                        1.05
                    } else {
                        0.95
                    }
                };
                link.mass *= s(0);
                link.com *= s(1);
                link.inertia *= s(2);
            }
            for (k, p) in parameters(&a).iter().enumerate() {
                assert!(
                    (p - bx.center[k]).abs() <= bx.half_width[k] * (1.0 + 1e-12),
                    "corner {corner} k {k}"
                );
            }
        }
    }

    #[test]
    fn the_sublevel_interval_is_exact() {
        let mut state = 0x1234_5678_9abc_def1_u64;
        let mut nonempty = 0;
        for _ in 0..2000 {
            let k = (rng(&mut state) * 6.0) as usize;
            let terms: Vec<(f64, f64)> = (0..k)
                .map(|_| (2.0 * rng(&mut state) - 1.0, 2.0 * rng(&mut state) - 1.0))
                .collect();
            let a = 4.0 * rng(&mut state) - 2.0;
            let b = 2.0 * rng(&mut state) - 1.0;
            let bound = 3.0 * rng(&mut state) - 0.5;
            let f = |x: f64| a * x + b + terms.iter().map(|(p, r)| (p * x + r).abs()).sum::<f64>();
            let interval = sublevel_interval(a, b, &terms, bound);
            // Against a fine scan of [-20, 20].
            let inside: Vec<f64> = (0..=40_000)
                .map(|j| -20.0 + j as f64 * 1e-3)
                .filter(|&x| f(x) <= bound)
                .collect();
            match interval {
                None => assert!(inside.is_empty(), "empty but f <= bound at {:?}", inside.first()),
                Some((lo, hi)) => {
                    assert!(lo <= hi);
                    for x in [lo, hi] {
                        if x.is_finite() {
                            assert!(
                                (f(x) - bound).abs() < 1e-9 * (1.0 + x.abs()),
                                "f({x}) = {} vs {bound}",
                                f(x)
                            );
                        }
                    }
                    for &x in &inside {
                        assert!(lo - 1e-9 <= x && x <= hi + 1e-9, "{x} outside [{lo}, {hi}]");
                    }
                    if !inside.is_empty() {
                        nonempty += 1;
                    }
                    let probe = [lo - 1e-6, hi + 1e-6];
                    for x in probe {
                        if x.is_finite() {
                            assert!(f(x) > bound, "f({x}) <= bound just outside");
                        }
                    }
                }
            }
        }
        assert!(nonempty > 500);
    }

    #[test]
    fn bad_model_errors_are_refused_by_name() {
        for (error, field) in [
            (
                ModelError {
                    mass: -0.1,
                    ..ModelError::default()
                },
                "x.mass",
            ),
            (
                ModelError {
                    com: 1.0,
                    ..ModelError::default()
                },
                "x.com",
            ),
            (
                ModelError {
                    inertia: f64::NAN,
                    ..ModelError::default()
                },
                "x.inertia",
            ),
            (
                ModelError {
                    payload: Some([0.1, 0.0]),
                    ..ModelError::default()
                },
                "x.payload",
            ),
            (
                ModelError {
                    payload: Some([-0.1, 0.0]),
                    ..ModelError::default()
                },
                "x.payload",
            ),
        ] {
            let message = error.validate("x").expect_err("refused").to_string();
            assert!(message.contains(field), "{message}");
        }
        ModelError::uniform(0.05).validate("x").expect("valid");
    }
}
