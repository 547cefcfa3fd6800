//! The eta'' admitted in a box of (path stretch, eta, eta'), in three forms: the plain enclosure
//! ([`admissible`]), cut by centred forms ([`admissible_centred`]), and second-order Taylor forms
//! with affine bounds in the point ([`admitted_taylor`]).

use super::column;
use super::dual::{self, Dual, Dual2, Scalar, VARS};
use super::interval::{self, Interval};
use super::jets::Stretch;
use super::model::{self, Enclosure, PathBox};
use super::problem::{Limits, Problem, SpeedRange};

/// The eta'' (or, scaled, eta'' / eta'^2) that some point of an enclosed box could use while
/// every torque stays within its limit at some speed of `speed`; `None` when none can. `sigma` is
/// the hand-speed scale of the evaluation (1, or 1 / eta' for the eta' range proof).
pub fn admissible(enc: &Enclosure, limits: &Limits, speed: &SpeedRange, sigma: Interval) -> Option<Interval> {
    let sig_abs = sigma.lo.abs().max(sigma.hi.abs());
    for i in 0..3 {
        if let Some(vmax) = limits.vmax[i] {
            let b = interval::next_up(vmax * speed.inv_speed * sig_abs);
            enc.qd[i].intersect(Interval::new(-b, b))?;
        }
    }
    let s2 = sigma.sqr();
    let mut u = Interval::ENTIRE;
    for i in 0..3 {
        let target = (Interval::new(limits.lo[i], limits.hi[i]) - enc.g[i]) * speed.kappa * s2;
        let d = target - enc.a[i];
        let c = enc.c[i];
        let ui = if c.lo > 0.0 || c.hi < 0.0 {
            d / c
        } else if d.contains(0.0) || !d.is_bounded() {
            Interval::ENTIRE
        } else {
            // c u must reach d with c of either sign (or 0): two rays at most, whose hull is the
            // whole line.
            Interval::ENTIRE
        };
        u = u.intersect(ui)?;
    }
    // Joints whose coefficient straddles 0 give no interval of their own, but with eta'' now
    // bounded by the others each must still reach its target.
    if u.is_bounded() {
        for i in 0..3 {
            let target = (Interval::new(limits.lo[i], limits.hi[i]) - enc.g[i]) * speed.kappa * s2;
            (enc.a[i] + enc.c[i] * u).intersect(target)?;
        }
    }
    Some(u)
}

/// An enclosure of one joint's limit F on eta'' over a box that is affine in the point: for z in
/// the box, F(z) lies in `value` + sum_k `slope[k]` (z_k - centre_k) (the second-order Taylor
/// form, [`dual::taylor`]; the box's centre is [`Admitted::centre`]).
#[derive(Debug, Clone, Copy)]
pub struct Slope {
    /// F at the centre, widened by the Taylor remainder over the box.
    pub value: Interval,
    /// dF/ds, dF/d eta, dF/d eta' at the centre.
    pub slope: [Interval; VARS],
}

/// The eta'' admitted in a box (stretch x eta x eta'), as an interval over the whole box and as
/// affine bounds in the point, joint by joint ([`admitted_taylor`]).
#[derive(Debug, Clone, Copy)]
pub struct Admitted {
    /// The eta'' admitted somewhere in the box.
    pub u: Interval,
    /// The box's centre (s, eta, eta').
    pub centre: [f64; VARS],
    /// The box: s, eta, eta'.
    pub range: [Interval; VARS],
    /// For each joint whose limits give one smooth upper bound on eta'' over the box: at every
    /// point z of it, every admitted eta'' <= that bound.
    pub upper: [Option<Slope>; 3],
    /// Likewise, lower bounds.
    pub lower: [Option<Slope>; 3],
}

/// The enclosure over a box at unit hand speed (the path's jets over the stretch, and those of
/// eta and eta') and the eta'' it admits ([`admissible`]); `None` when it admits none.
fn enclosed<S: Scalar>(
    problem: &Problem,
    elbow_sign: f64,
    speed: &SpeedRange,
    path: &PathBox<S>,
    (eta, rate): (S, S),
) -> Option<(Enclosure<S>, Interval)> {
    let over = model::enclose(&problem.arm, elbow_sign, path, eta, S::constant(1.0), rate)?;
    let plain = admissible(&over.values(), &problem.limits, speed, Interval::point(1.0))?;
    Some((over, plain))
}

/// The eta'' admitted somewhere in the box (stretch [s0, s1]) x `eta` x `rate` (eta'), as
/// [`admissible`] gives it from the plain enclosure, cut by centred forms ([`dual::centred`]) of
/// each joint's limits on eta'': for a joint whose c keeps its sign over the box, the eta''
/// admitted at a point lies between -a / c (kappa = 0) and ((T -+ g) K - a) / c (kappa = K, the
/// largest 1 / v^2), since each end moves linearly in kappa, and the centred form encloses each
/// of these three functions over the box with an excess that shrinks with the square of the
/// box. `None` when no eta'' is admitted anywhere in the box.
pub fn admissible_centred(
    problem: &Problem,
    elbow_sign: f64,
    speed: &SpeedRange,
    stretch: &Stretch,
    eta: Interval,
    rate: Interval,
) -> Option<Interval> {
    let arm = &problem.arm;
    let s = stretch.s;
    let eta_rate = (Dual::variable(eta, 1), Dual::variable(rate, 2));
    let (over, plain) = enclosed(problem, elbow_sign, speed, &stretch.jet, eta_rate)?;
    if !plain.is_bounded() {
        return Some(plain);
    }
    let centre = (0.5 * (s.0 + s.1), eta.mid(), rate.mid());
    let Some(at) = model::enclose(
        arm,
        elbow_sign,
        &stretch.centre,
        Interval::point(centre.1),
        Interval::point(1.0),
        Interval::point(centre.2),
    ) else {
        return Some(plain);
    };
    let offsets = [
        Interval::new(s.0, s.1) - centre.0,
        eta - centre.1,
        rate - centre.2,
    ];
    let k = speed.kappa.hi;
    let limits = &problem.limits;
    let mut u = plain;
    for i in 0..3 {
        let c = over.c[i].v;
        if !(c.lo > 0.0 || c.hi < 0.0) {
            continue;
        }
        // ((T - g) kappa - a) / c at the centre and over the box, for kappa = 0 and for kappa = K
        // at each limit T.
        let end = |t: f64, kappa: f64| {
            let over_box = ((Dual::constant(t) - over.g[i]) * kappa - over.a[i]) / over.c[i];
            let centre = ((Interval::point(t) - at.g[i]) * kappa - at.a[i]) / at.c[i];
            dual::centred(centre, over_box, offsets)
        };
        let joint = end(0.0, 0.0)
            .hull(end(limits.lo[i], k))
            .hull(end(limits.hi[i], k));
        u = u.intersect(joint)?;
    }
    Some(u)
}

/// The eta'' admitted in the box (stretch x `eta` x `rate`) by second-order Taylor forms of each
/// joint's limits ([`dual::taylor`]: value and first derivatives at the box's centre, second
/// derivatives over the box), as an interval and as affine bounds in the point whose remainder
/// is of second order in the box ([`Admitted`]); the interval is cut by the plain enclosure.
pub fn admitted_taylor(
    problem: &Problem,
    elbow_sign: f64,
    speed: &SpeedRange,
    stretch: &Stretch,
    eta: Interval,
    rate: Interval,
) -> Option<Admitted> {
    let arm = &problem.arm;
    let s = stretch.s;
    let eta_rate = (Dual2::variable(eta, 1), Dual2::variable(rate, 2));
    let (over, plain) = enclosed(problem, elbow_sign, speed, &stretch.jet2, eta_rate)?;
    let centre = [0.5 * (s.0 + s.1), eta.mid(), rate.mid()];
    let range = [Interval::new(s.0, s.1), eta, rate];
    let mut admitted = Admitted {
        u: plain,
        centre,
        range,
        upper: [None; 3],
        lower: [None; 3],
    };
    if !plain.is_bounded() {
        return Some(admitted);
    }
    let Some(at) = model::enclose(
        arm,
        elbow_sign,
        &stretch.centre_jet,
        Dual::variable(Interval::point(centre[1]), 1),
        Dual::constant(1.0),
        Dual::variable(Interval::point(centre[2]), 2),
    ) else {
        return Some(admitted);
    };
    let offsets: [Interval; VARS] = std::array::from_fn(|k| range[k] - centre[k]);
    let k = speed.kappa.hi;
    let limits = &problem.limits;
    let mut u = plain;
    for i in 0..3 {
        let c = over.c[i].v;
        if !(c.lo > 0.0 || c.hi < 0.0) {
            continue;
        }
        // ((T - g) kappa - a) / c: value and slope at the centre, remainder over the box.
        let end = |t: f64, kappa: f64| {
            let at_centre = ((Dual::constant(t) - at.g[i]) * kappa - at.a[i]) / at.c[i];
            let over_box = ((Dual2::constant(t) - over.g[i]) * kappa - over.a[i]) / over.c[i];
            let (value, slope) = dual::taylor(at_centre, &over_box, offsets);
            let range = slope.iter().zip(offsets).fold(value, |f, (&d, o)| f + d * o);
            column::End {
                slope: Slope { value, slope },
                range: range.intersect(over_box.v).unwrap_or(over_box.v),
            }
        };
        // Each end once: the interval and the affine bounds below both use them.
        let ends = (end(0.0, 0.0), end(limits.lo[i], k), end(limits.hi[i], k));
        let (joint, upper, lower) = column::joint_bounds(limits, i, c, over.g[i].v, ends);
        u = u.intersect(joint)?;
        admitted.upper[i] = upper;
        admitted.lower[i] = lower;
    }
    admitted.u = u;
    Some(admitted)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use std::f64::consts::{PI, TAU};

    use super::*;
    use crate::bound::jets::path_box;
    use crate::bound::testing::{alternate_elbow, planar_task, point_admitted, problem_of, uniform};
    use crate::planner::profile::TorqueModel;
    use crate::scenario::Scenario;

    /// The centred enclosure of the admitted eta'' holds, at random points of random boxes along
    /// the default circle (with and without gravity, speeds from V up), every eta'' that the
    /// planners' own torque model admits there, and it is tighter than the plain enclosure on most
    /// boxes of a few cells where that is bounded.
    #[test]
    fn the_centred_eta_acceleration_range_holds_every_admitted_one() {
        let mut lcg = uniform(7);
        for gravity in [0.0, 9.81] {
            let mut scenario = Scenario::paper();
            scenario.arm.planar_mut().expect("a planar arm").gravity = gravity;
            let path = scenario.build_path().unwrap();
            let task = planar_task(&scenario, &path);
            let tm = TorqueModel::new(&task, &path);
            let problem = problem_of(&scenario, &path);
            let (mut boxes, mut tighter, mut admitted) = (0, 0, 0);
            for trial in 0..600 {
                let elbow = alternate_elbow(trial);
                let v_min = 0.8 + 0.6 * lcg();
                let speed = SpeedRange::from(v_min);
                let s0 = lcg() * path.length() * 0.99;
                let s = (s0, (s0 + 2e-4 * lcg()).min(path.length()));
                let e0 = -PI + TAU * lcg();
                let eta = Interval::new(e0, e0 + 0.03 * lcg());
                let y0 = -100.0 + 200.0 * lcg();
                let rate = Interval::new(y0, y0 + 4.0 * lcg());
                let centred = admissible_centred(
                    &problem,
                    elbow.sign(),
                    &speed,
                    &Stretch::new(&path, s.0, s.1),
                    eta,
                    rate,
                );
                let plain = model::enclose(
                    &problem.arm,
                    elbow.sign(),
                    &path_box(&path, s.0, s.1),
                    eta,
                    Interval::point(1.0),
                    rate,
                )
                .and_then(|enc| admissible(&enc, &problem.limits, &speed, Interval::point(1.0)));
                match (centred, plain) {
                    (Some(c), Some(p)) => {
                        boxes += usize::from(p.is_bounded());
                        assert!(p.intersect(c) == Some(c), "{c:?} not inside the plain {p:?}");
                        if c.width() < 0.9 * p.width() {
                            tighter += 1;
                        }
                    }
                    (Some(c), None) => panic!("centred {c:?} where the plain enclosure admits none"),
                    _ => {}
                }
                for _ in 0..20 {
                    let x = (
                        s.0 + (s.1 - s.0) * lcg(),
                        eta.lo + eta.width() * lcg(),
                        rate.lo + rate.width() * lcg(),
                    );
                    let v = v_min * (1.0 + 2.0 * lcg());
                    let Some(range) = point_admitted(&tm, &problem.limits, elbow, [x.0, x.1, x.2], v) else {
                        continue;
                    };
                    admitted += 1;
                    let c = centred.unwrap_or_else(|| panic!("no eta'' in the box, but {range:?} at {x:?}"));
                    let slack = 1e-9 * (1.0 + range.lo.abs().max(range.hi.abs()));
                    assert!(
                        c.inflate(slack).lo <= range.lo && range.hi <= c.inflate(slack).hi,
                        "{range:?} at {x:?} (v {v}) outside the centred {c:?}"
                    );
                }
            }
            println!(
                "gravity {gravity}: {tighter} of {boxes} bounded boxes tighter, {admitted} admitted points"
            );
            assert!(admitted > 500, "only {admitted} admitted points checked");
            assert!(
                tighter > boxes / 2,
                "centred tighter on only {tighter} of {boxes} boxes"
            );
        }
    }
}
