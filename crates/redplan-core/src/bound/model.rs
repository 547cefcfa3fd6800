//! Interval enclosures of the torque model over a box of (path stretch, eta, eta').
//!
//! The chain of the planners' torque model (docs/design.md: eta = q1 + q2 + q3, closed-form
//! IK, q' from A = [J; 1 1 1], q'' from the hand acceleration, torques by RNEA) written in
//! absolute link angles theta_i and rates w_i = theta_i', which makes every step an explicit
//! formula that interval arithmetic can follow:
//!
//! - IK: the wrist w = f - l3 e3 with e3 = (cos eta, sin eta); cos q2 = (|w|^2 - l1^2 - l2^2) /
//!   (2 l1 l2); sin q2 = +-sqrt(1 - cos^2 q2) by the elbow branch; e1 = R(-beta) w / |w| written
//!   without trigonometry, e2 = R(q2) e1.
//! - Rates: the hand velocity is sum_i l_i n_i w_i with n_i = perp(e_i) and w3 = eta', so the first
//!   two solve the 2 x 2 system [l1 n1, l2 n2] (w1, w2) = f' - l3 n3 eta', whose solution is
//!   w1 = (r . e2) / (l1 sin q2), w2 = -(r . e1) / (l2 sin q2) (the same system as A q' =
//!   [f'; eta'], written in absolute rates).
//! - Accelerations: differentiating once more, [l1 n1, l2 n2] (w1', w2') = f'' + sum_i l_i e_i
//!   w_i^2 - l3 n3 eta'', affine in eta'' = u: w' = alpha0 + beta u with beta3 = 1.
//! - Torques by RNEA, linear in the accelerations: b = a + c u with a = RNEA(w, alpha0) and
//!   c = RNEA(0, beta) (the inertia along the one free direction), and gravity g = RNEA(0, 0; g).
//!
//! The same evaluation also serves the proof of the eta' range: with a scale (sigma, rho) the
//! rates are those of hand speed sigma and eta' = rho, so (sigma, rho) = (1, eta') gives the torque
//! at unit hand speed and (sigma, rho) = (1 / eta', 1) gives it divided by eta'^2.

use super::dual::Scalar;
use super::interval::Interval;
use crate::planar::arm::Arm;

/// The arm's parameters as the interval evaluation needs them (3 links).
#[derive(Debug, Clone, Copy)]
pub struct ArmModel {
    /// Link lengths.
    pub l: [f64; 3],
    /// Masses.
    pub m: [f64; 3],
    /// Centre-of-mass distances.
    pub c: [f64; 3],
    /// Inertias about the centres of mass.
    pub inertia: [f64; 3],
    /// Gravity along -y.
    pub gravity: f64,
}

impl ArmModel {
    /// The model of a 3-link arm; `None` for any other.
    pub fn new(arm: &Arm) -> Option<Self> {
        if arm.dof() != 3 {
            return None;
        }
        let f =
            |g: fn(&crate::planar::arm::Link) -> f64| [g(&arm.links[0]), g(&arm.links[1]), g(&arm.links[2])];
        Some(ArmModel {
            l: f(|k| k.length),
            m: f(|k| k.mass),
            c: f(|k| k.com),
            inertia: f(|k| k.inertia),
            gravity: arm.gravity,
        })
    }
}

/// A 2-vector of numbers.
type V2<S> = [S; 2];

/// Where the hand is over a stretch of path: enclosures of f, f' and f'' (with their
/// derivatives along the path when `S` is [`super::dual::Dual`]).
#[derive(Debug, Clone, Copy)]
pub struct PathBox<S = Interval> {
    /// f(s).
    pub position: V2<S>,
    /// f'(s).
    pub tangent: V2<S>,
    /// f''(s).
    pub curvature: V2<S>,
}

/// Enclosures over one box of the torque-model pieces.
#[derive(Debug, Clone, Copy)]
pub struct Enclosure<S = Interval> {
    /// Torque at unit hand speed with eta'' = 0 and no gravity (scaled by 1/rho^2... see module).
    pub a: [S; 3],
    /// Torque per unit eta'' (the inertia along the free direction).
    pub c: [S; 3],
    /// Gravity torque.
    pub g: [S; 3],
    /// Joint rates q' at unit hand speed (scaled like `a`'s rates).
    pub qd: [S; 3],
}

impl<S: Scalar> Enclosure<S> {
    /// The enclosures of the values alone.
    pub fn values(&self) -> Enclosure {
        let v = |x: &[S; 3]| x.map(S::value);
        Enclosure {
            a: v(&self.a),
            c: v(&self.c),
            g: v(&self.g),
            qd: v(&self.qd),
        }
    }
}

fn perp<S: Scalar>(e: V2<S>) -> V2<S> {
    [-e[1], e[0]]
}

fn dot2<S: Scalar>(a: V2<S>, b: V2<S>) -> S {
    a[0] * b[0] + a[1] * b[1]
}

fn cross2<S: Scalar>(a: V2<S>, b: V2<S>) -> S {
    a[0] * b[1] - a[1] * b[0]
}

fn unit_box() -> Interval {
    Interval::new(-1.0, 1.0)
}

/// x, known to lie in [-1, 1] wherever the model is defined, cut to it.
fn on_unit<S: Scalar>(x: S) -> S {
    x.within(unit_box()).unwrap_or(x.with_value(unit_box()))
}

/// The arm's configuration over a box: the link directions, perp(e3), and the 2 x 2 solve of
/// the first two links' rates (module text).
struct Geometry<S> {
    dirs: [V2<S>; 3],
    n3: V2<S>,
    inv_l1s: S,
    inv_l2s: S,
}

impl<S: Scalar> Geometry<S> {
    /// `None` only when no configuration of the box exists.
    fn of(arm: &ArmModel, elbow_sign: f64, path: &PathBox<S>, eta: S) -> Option<Self> {
        let [l1, l2, l3] = arm.l;
        let (se, ce) = eta.sin_cos();
        let e3 = [ce, se];
        let wx = path.position[0] - ce * l3;
        let wy = path.position[1] - se * l3;
        let w2 = wx.sqr() + wy.sqr();
        let cos_q2 = (w2 - S::constant(l1 * l1 + l2 * l2)) / S::constant(2.0 * l1 * l2);
        // (l1^2 + l2^2 and 2 l1 l2 are rounded once; the exact values are within an ulp, covered
        // by widening the quotient by a relative 4 ulps.)
        let c = cos_q2.value();
        let cos_q2 = cos_q2.inflate(4.0 * f64::EPSILON * (1.0 + c.lo.abs().max(c.hi.abs())));
        let cos_q2 = cos_q2.within(unit_box())?;
        let sin_abs = (S::constant(1.0) - cos_q2.sqr()).sqrt()?;
        let sin_q2 = if elbow_sign > 0.0 { sin_abs } else { -sin_abs };
        let a = S::constant(l1) + cos_q2 * l2;
        let b = sin_q2 * l2;
        let e1 = [on_unit((a * wx + b * wy) / w2), on_unit((a * wy - b * wx) / w2)];
        let e2 = [
            on_unit(cos_q2 * e1[0] - sin_q2 * e1[1]),
            on_unit(sin_q2 * e1[0] + cos_q2 * e1[1]),
        ];
        // 1 / sin q2 appears in every solve.
        Some(Geometry {
            dirs: [e1, e2, e3],
            n3: perp(e3),
            inv_l1s: (sin_q2 * l1).recip(),
            inv_l2s: (sin_q2 * l2).recip(),
        })
    }

    /// (w1, w2) with [l1 n1, l2 n2] (w1, w2) = r.
    fn solve(&self, r: V2<S>) -> (S, S) {
        let [e1, e2, _] = self.dirs;
        (dot2(r, e2) * self.inv_l1s, -(dot2(r, e1) * self.inv_l2s))
    }

    /// `start` + sum_i l_i e_i k_i.
    fn along(&self, arm: &ArmModel, start: V2<S>, k: [S; 3]) -> V2<S> {
        let mut out = start;
        for ((e, &k), l) in self.dirs.iter().zip(&k).zip(arm.l) {
            let x = k * l;
            out[0] = out[0] + e[0] * x;
            out[1] = out[1] + e[1] * x;
        }
        out
    }

    /// The torque per unit eta'' (c, with beta3 = 1) and the gravity torque (g).
    fn inertia_and_gravity(&self, arm: &ArmModel) -> ([S; 3], [S; 3]) {
        let l3 = arm.l[2];
        let zero = S::constant(0.0);
        let zeros = [zero; 3];
        let (b1, b2) = self.solve([-(self.n3[0] * l3), -(self.n3[1] * l3)]);
        let beta = [b1, b2, S::constant(1.0)];
        let c = rnea(arm, &self.dirs, &zeros, &beta, 0.0);
        let g = if arm.gravity != 0.0 {
            rnea(arm, &self.dirs, &zeros, &zeros, arm.gravity)
        } else {
            zeros
        };
        (c, g)
    }
}

/// The enclosures over the box. `eta` is the orientation interval, `sigma` scales the hand's
/// velocity and `rho` is eta' (see the module text). `None` only when no configuration of the box
/// exists (the wrist is out of reach of the first two links for every point of it).
pub fn enclose<S: Scalar>(
    arm: &ArmModel,
    elbow_sign: f64,
    path: &PathBox<S>,
    eta: S,
    sigma: S,
    rho: S,
) -> Option<Enclosure<S>> {
    let l3 = arm.l[2];
    let geo = Geometry::of(arm, elbow_sign, path, eta)?;
    let n3 = geo.n3;
    // Rates.
    let r = [
        path.tangent[0] * sigma - n3[0] * rho * l3,
        path.tangent[1] * sigma - n3[1] * rho * l3,
    ];
    let (w1, w2r) = geo.solve(r);
    let omega = [w1, w2r, rho];
    let w2 = omega.map(|w| w.sqr());
    // Accelerations at u = 0.
    let sigma2 = sigma.sqr();
    let rhs = geo.along(arm, [path.curvature[0] * sigma2, path.curvature[1] * sigma2], w2);
    let (a1, a2) = geo.solve(rhs);
    let alpha0 = [a1, a2, S::constant(0.0)];
    let (c, g) = geo.inertia_and_gravity(arm);
    Some(Enclosure {
        a: rnea(arm, &geo.dirs, &w2, &alpha0, 0.0),
        c,
        g,
        qd: [omega[0], omega[1] - omega[0], omega[2] - omega[1]],
    })
}

/// The model at unit hand speed as exact polynomials in eta' (module text: the rates are affine
/// in it, the accelerations and torques quadratic): a = A0 + A1 eta' + A2 eta'^2, q' = Q0 + Q1
/// eta', with c and g, each coefficient enclosed over the box of (s, eta).
#[derive(Debug, Clone, Copy)]
pub struct InRate<S> {
    /// A0, A1, A2, joint by joint.
    pub a: [[S; 3]; 3],
    /// Torque per unit eta''.
    pub c: [S; 3],
    /// Gravity torque.
    pub g: [S; 3],
    /// Q0, Q1 of the joint rates.
    pub qd: [[S; 2]; 3],
}

/// [`InRate`] over the box (the path stretch and `eta`); `None` as for [`enclose`].
pub fn enclose_in_rate<S: Scalar>(
    arm: &ArmModel,
    elbow_sign: f64,
    path: &PathBox<S>,
    eta: S,
) -> Option<InRate<S>> {
    let l3 = arm.l[2];
    let geo = Geometry::of(arm, elbow_sign, path, eta)?;
    let n3 = geo.n3;
    let (zero, one) = (S::constant(0.0), S::constant(1.0));
    // omega = w0 + w1 eta'.
    let (w01, w02) = geo.solve(path.tangent);
    let (w11, w12) = geo.solve([-(n3[0] * l3), -(n3[1] * l3)]);
    let (w0, w1) = ([w01, w02, zero], [w11, w12, one]);
    // omega^2 = w0^2 + 2 w0 w1 eta' + w1^2 eta'^2.
    let squares = [
        w0.map(|w| w.sqr()),
        std::array::from_fn(|i| w0[i] * w1[i] * 2.0),
        w1.map(|w| w.sqr()),
    ];
    // RNEA without gravity is linear in (omega^2, alpha) jointly, so each coefficient of the
    // torque is RNEA of the coefficients.
    let by_power: [[S; 3]; 3] = std::array::from_fn(|k| {
        let start = if k == 0 { path.curvature } else { [zero; 2] };
        let (a1, a2) = geo.solve(geo.along(arm, start, squares[k]));
        rnea(arm, &geo.dirs, &squares[k], &[a1, a2, zero], 0.0)
    });
    let a = std::array::from_fn(|i| by_power.map(|t| t[i]));
    let (c, g) = geo.inertia_and_gravity(arm);
    let qd = std::array::from_fn(|i| {
        if i == 0 {
            [w0[0], w1[0]]
        } else {
            [w0[i] - w0[i - 1], w1[i] - w1[i - 1]]
        }
    });
    Some(InRate { a, c, g, qd })
}

/// Recursive Newton-Euler in absolute link angles (the same passes as `dynamics::rnea`).
/// The rates enter squared only: `w2` holds omega_i^2.
fn rnea<S: Scalar>(arm: &ArmModel, dirs: &[V2<S>; 3], w2: &[S; 3], alpha: &[S; 3], gravity: f64) -> [S; 3] {
    let zero = S::constant(0.0);
    let mut joint_acc = [zero, S::constant(gravity)];
    let mut com_acc = [[zero; 2]; 3];
    for i in 0..3 {
        let e = dirs[i];
        let p = perp(e);
        let rel = [alpha[i] * p[0] - w2[i] * e[0], alpha[i] * p[1] - w2[i] * e[1]];
        com_acc[i] = [joint_acc[0] + rel[0] * arm.c[i], joint_acc[1] + rel[1] * arm.c[i]];
        joint_acc = [joint_acc[0] + rel[0] * arm.l[i], joint_acc[1] + rel[1] * arm.l[i]];
    }
    let mut force = [zero, zero];
    let mut torque = zero;
    let mut tau = [zero; 3];
    for i in (0..3).rev() {
        let e = dirs[i];
        let inertial = [com_acc[i][0] * arm.m[i], com_acc[i][1] * arm.m[i]];
        torque =
            torque + alpha[i] * arm.inertia[i] + cross2(e, inertial) * arm.c[i] + cross2(e, force) * arm.l[i];
        force = [force[0] + inertial[0], force[1] + inertial[1]];
        tau[i] = torque;
    }
    tau
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use crate::bound::testing::{lcg, planar_task};
    use crate::planar::kinematics::Elbow;
    use crate::planar::path::Path;
    use crate::planner::profile::{Orientation, TorqueModel};
    use crate::scenario::Scenario;

    /// Runs `check` on the default scenario's path, the planners' torque model and the interval
    /// model, without gravity and with it.
    fn on_both_planes(
        mut check: impl FnMut(f64, &Path, &TorqueModel<3, crate::task::PlanarTask<3>>, &ArmModel),
    ) {
        for gravity in [0.0, 9.81] {
            let mut scenario = Scenario::paper();
            scenario.arm.planar_mut().expect("a planar arm").gravity = gravity;
            let path: Path = scenario.build_path().unwrap();
            let task = planar_task(&scenario, &path);
            let tm = TorqueModel::new(&task, &path);
            check(
                gravity,
                &path,
                &tm,
                &ArmModel::new(scenario.arm.planar().expect("a planar arm")).unwrap(),
            );
        }
    }

    /// Elbow branches in turn.
    /// a, c and g of the planners' point model at (s, eta, eta'), joint by joint.
    fn point_pieces(
        tm: &TorqueModel<3, crate::task::PlanarTask<3>>,
        elbow: Elbow,
        x: [f64; 3],
    ) -> Option<[[f64; 3]; 3]> {
        let at = |ddeta: f64, v: f64| {
            let o = Orientation {
                eta: x[1],
                deta: x[2],
                ddeta,
            };
            let g = tm.geometric_state(x[0], &o, elbow)?;
            Some(tm.torques(&g, v))
        };
        let (t0, t1, g0) = (at(0.0, 1.0)?, at(1.0, 1.0)?, at(0.0, 0.0)?);
        Some(std::array::from_fn(|i| [t0[i] - g0[i], t1[i] - t0[i], g0[i]]))
    }

    fn elbow_of(trial: usize) -> Elbow {
        if trial.is_multiple_of(2) {
            Elbow::Positive
        } else {
            Elbow::Negative
        }
    }

    /// The enclosure over a box contains the planners' own torque model (redundancy.rs, RNEA in
    /// dynamics.rs) at random points of the box, with and without gravity; so do the
    /// coefficients in eta' ([`enclose_in_rate`], over the box's (s, eta) alone, for the point's
    /// eta': the torque is exactly a quadratic in eta' and the joint rates affine).
    #[test]
    fn the_enclosure_holds_the_planners_torque_model() {
        on_both_planes(|_, path, tm, arm| {
            let mut st = 11;
            for trial in 0..400 {
                let elbow = elbow_of(trial);
                let s0 = lcg(&mut st) * path.length() * 0.9;
                let h = 1e-4 * (1.0 + lcg(&mut st));
                let pb = super::super::path_box(path, s0, s0 + h);
                let eta = Interval::new(-3.0 + 6.0 * lcg(&mut st), 0.0);
                let eta = Interval::new(eta.lo, eta.lo + 0.02 * lcg(&mut st));
                let y0 = -150.0 + 300.0 * lcg(&mut st);
                let y = Interval::new(y0, y0 + 5.0 * lcg(&mut st));
                let enc = enclose(arm, elbow.sign(), &pb, eta, Interval::point(1.0), y).unwrap();
                let in_rate = enclose_in_rate(arm, elbow.sign(), &pb, eta).unwrap();
                for _ in 0..10 {
                    let s = s0 + h * lcg(&mut st);
                    let o = Orientation {
                        eta: eta.lo + eta.width() * lcg(&mut st),
                        deta: y.lo + y.width() * lcg(&mut st),
                        ddeta: -1e5 + 2e5 * lcg(&mut st),
                    };
                    let g = tm.geometric_state(s, &o, elbow).unwrap();
                    let v = 0.3 + 2.0 * lcg(&mut st);
                    let tau = tm.torques(&g, v);
                    for i in 0..3 {
                        let b = (enc.a[i] + enc.c[i] * o.ddeta) * (v * v) + enc.g[i];
                        assert!(b.contains(tau[i]), "joint {i}: {tau:?} outside {b:?}");
                        assert!(enc.qd[i].contains(g.dq[i]));
                        let y = Interval::point(o.deta);
                        let [a0, a1, a2] = in_rate.a[i];
                        let b =
                            (a0 + a1 * y + a2 * y.sqr() + in_rate.c[i] * o.ddeta) * (v * v) + in_rate.g[i];
                        assert!(b.contains(tau[i]), "joint {i}: {tau:?} outside {b:?} (in eta')");
                        let [q0, q1] = in_rate.qd[i];
                        assert!((q0 + q1 * y).contains(g.dq[i]));
                    }
                }
            }
        });
    }

    /// The derivative enclosures of the dual evaluation (along the path, in eta and in eta') hold
    /// central differences of the planners' own torque model at random points of random boxes,
    /// with and without gravity; its values are the plain enclosure's.
    #[test]
    fn the_dual_evaluation_holds_the_planners_derivatives() {
        use super::super::dual::Dual;
        on_both_planes(|gravity, path, tm, arm| {
            let mut st = 23;
            let mut checked = 0;
            for trial in 0..200 {
                let elbow = elbow_of(trial);
                let s0 = 1e-3 + lcg(&mut st) * path.length() * 0.9;
                let h = 2e-4 * (0.2 + lcg(&mut st));
                let eta = Interval::new(-3.0 + 6.0 * lcg(&mut st), 0.0);
                let eta = Interval::new(eta.lo, eta.lo + 0.05 * lcg(&mut st));
                let y0 = -150.0 + 300.0 * lcg(&mut st);
                let y = Interval::new(y0, y0 + 10.0 * lcg(&mut st));
                let jet = super::super::path_jet(path, s0, s0 + h);
                let Some(over) = enclose(
                    arm,
                    elbow.sign(),
                    &jet,
                    Dual::variable(eta, 1),
                    Dual::constant(1.0),
                    Dual::variable(y, 2),
                ) else {
                    continue;
                };
                let plain = enclose(
                    arm,
                    elbow.sign(),
                    &super::super::path_box(path, s0, s0 + h),
                    eta,
                    Interval::point(1.0),
                    y,
                )
                .unwrap();
                for i in 0..3 {
                    assert_eq!(over.a[i].v, plain.a[i]);
                    assert_eq!(over.c[i].v, plain.c[i]);
                }
                let pieces = |x: [f64; 3]| point_pieces(tm, elbow, x);
                for _ in 0..5 {
                    let x = [
                        s0 + h * (0.1 + 0.8 * lcg(&mut st)),
                        eta.lo + eta.width() * (0.1 + 0.8 * lcg(&mut st)),
                        y.lo + y.width() * (0.1 + 0.8 * lcg(&mut st)),
                    ];
                    let steps = [0.05 * h, 0.05 * eta.width(), 0.05 * y.width()];
                    for k in 0..3 {
                        if steps[k] < 1e-7 {
                            continue;
                        }
                        let (mut lo, mut hi) = (x, x);
                        lo[k] -= steps[k];
                        hi[k] += steps[k];
                        let (Some(pl), Some(ph)) = (pieces(lo), pieces(hi)) else {
                            continue;
                        };
                        for i in 0..3 {
                            let d = |j: usize| (ph[i][j] - pl[i][j]) / (2.0 * steps[k]);
                            for (j, enc) in [(0, over.a[i]), (1, over.c[i]), (2, over.g[i])] {
                                let fd = d(j);
                                // The central difference is within O(step^2) of a derivative at a
                                // point of the box; allow for that and the point model's rounding.
                                let slack = 1e-4 * (1.0 + fd.abs()) + 1e-3 * enc.d[k].width();
                                assert!(
                                    enc.d[k].inflate(slack).contains(fd),
                                    "gravity {gravity}, joint {i}, piece {j}, d/dx{k} at {x:?}: {fd} outside {:?}",
                                    enc.d[k]
                                );
                                checked += 1;
                            }
                        }
                    }
                }
            }
            assert!(checked > 2000, "only {checked} derivatives checked");
        });
    }

    /// The second-derivative enclosures of the `Dual2` evaluation hold central second differences
    /// of the planners' own torque model at random points of random boxes, with and without
    /// gravity, and its values and first derivatives are the `Dual` evaluation's.
    #[test]
    fn the_second_order_evaluation_holds_the_planners_second_derivatives() {
        use super::super::dual::{Dual, Dual2, pair};
        on_both_planes(|gravity, path, tm, arm| {
            let mut st = 29;
            let mut checked = 0;
            for trial in 0..150 {
                let elbow = elbow_of(trial);
                let s0 = 1e-3 + lcg(&mut st) * path.length() * 0.9;
                let h = 4e-4 * (0.2 + lcg(&mut st));
                let eta = Interval::new(-3.0 + 6.0 * lcg(&mut st), 0.0);
                let eta = Interval::new(eta.lo, eta.lo + 0.1 * (0.2 + lcg(&mut st)));
                let y0 = -150.0 + 300.0 * lcg(&mut st);
                let y = Interval::new(y0, y0 + 20.0 * (0.2 + lcg(&mut st)));
                let jet2 = super::super::path_jet2(path, s0, s0 + h);
                let Some(over) = enclose(
                    arm,
                    elbow.sign(),
                    &jet2,
                    Dual2::variable(eta, 1),
                    Dual2::constant(1.0),
                    Dual2::variable(y, 2),
                ) else {
                    continue;
                };
                let first = enclose(
                    arm,
                    elbow.sign(),
                    &super::super::path_jet(path, s0, s0 + h),
                    Dual::variable(eta, 1),
                    Dual::constant(1.0),
                    Dual::variable(y, 2),
                )
                .unwrap();
                for i in 0..3 {
                    assert_eq!(over.a[i].v, first.a[i].v);
                    assert_eq!(over.c[i].d, first.c[i].d);
                }
                let pieces = |x: [f64; 3]| point_pieces(tm, elbow, x);
                for _ in 0..3 {
                    let x = [
                        s0 + h * (0.2 + 0.6 * lcg(&mut st)),
                        eta.lo + eta.width() * (0.2 + 0.6 * lcg(&mut st)),
                        y.lo + y.width() * (0.2 + 0.6 * lcg(&mut st)),
                    ];
                    let steps = [0.08 * h, 0.08 * eta.width(), 0.08 * y.width()];
                    for k in 0..3 {
                        for l in k..3 {
                            let at = |dk: f64, dl: f64| {
                                let mut z = x;
                                z[k] += dk * steps[k];
                                z[l] += dl * steps[l];
                                pieces(z)
                            };
                            let (Some(pp), Some(pm), Some(mp), Some(mm)) =
                                (at(1.0, 1.0), at(1.0, -1.0), at(-1.0, 1.0), at(-1.0, -1.0))
                            else {
                                continue;
                            };
                            let scale = if k == l {
                                4.0 * steps[k] * steps[k]
                            } else {
                                4.0 * steps[k] * steps[l]
                            };
                            for i in 0..3 {
                                for (j, enc) in [(0, over.a[i]), (1, over.c[i]), (2, over.g[i])] {
                                    let fd = (pp[i][j] - pm[i][j] - mp[i][j] + mm[i][j]) / scale;
                                    let enc = enc.h[pair(k, l)];
                                    // O(step^2) of a second derivative at a point of the box, and
                                    // the point model's rounding over the squared step.
                                    let slack = 1e-3 * (1.0 + fd.abs()) + 1e-2 * enc.width();
                                    assert!(
                                        enc.inflate(slack).contains(fd),
                                        "gravity {gravity}, joint {i}, piece {j}, d2/dx{k}dx{l} at {x:?}: {fd} outside {enc:?}"
                                    );
                                    checked += 1;
                                }
                            }
                        }
                    }
                }
            }
            assert!(checked > 2000, "only {checked} second derivatives checked");
        });
    }

    /// The scaled evaluation is the torque divided by eta'^2 (checked through the point model).
    #[test]
    fn the_scaled_evaluation_is_the_torque_over_eta_rate_squared() {
        let scenario = Scenario::paper();
        let path = scenario.build_path().unwrap();
        let task = planar_task(&scenario, &path);
        let tm = TorqueModel::new(&task, &path);
        let arm = ArmModel::new(scenario.arm.planar().expect("a planar arm")).unwrap();
        let s = 0.01;
        let pb = super::super::path_box(&path, s, s);
        for y in [300.0, -800.0, 5000.0] {
            let eta = 0.4;
            let enc = enclose(
                &arm,
                1.0,
                &pb,
                Interval::point(eta),
                Interval::point(1.0 / y),
                Interval::point(1.0),
            )
            .unwrap();
            let u = 3e4;
            let g = tm
                .geometric_state(
                    s,
                    &Orientation {
                        eta,
                        deta: y,
                        ddeta: u,
                    },
                    Elbow::Positive,
                )
                .unwrap();
            let tau = tm.torques(&g, 1.0);
            for (i, t) in tau.iter().enumerate() {
                let scaled = (enc.a[i] + enc.c[i] * (u / (y * y))) * (y * y);
                assert!(scaled.inflate(1e-9 * t.abs()).contains(*t), "{scaled:?} vs {t}");
            }
        }
    }
}
