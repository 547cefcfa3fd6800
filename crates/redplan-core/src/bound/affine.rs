//! The end set of a substep with eta'' bounded point by point (docs/bound.md, "Affine bounds in
//! the flow").
//!
//! [`super::polygon::flow`] moves a piece with the eta'' admitted *somewhere* in the tube, so the
//! boundary of the reachable set advances with the best eta'' over a box of a cell plus a
//! stage's motion. Here each joint's limit on eta'' is taken as its value at the tube's centre
//! plus its derivatives over the tube times the offset ([`super::Slope`]), so a trajectory is
//! bounded by the eta'' admitted along its own path, to first order, and only the spread of the
//! derivatives over the tube is lost (second order in the tube's size).
//!
//! For a direction n = (n1, n2) and a trajectory from (e0, p0) that stays in the tube B over the
//! substep [a, a + h], with eta'' = u(t) in the tube's U = [uL, uH] and, at every t, between a
//! lower bound L(z(t)) and an upper bound H(z(t)) of the state z = (s, eta, eta'),
//!
//!   n . (eta(h), eta'(h)) = n1 e0 + (n1 h + n2) p0 + int_0^h phi(t) u(t) dt,
//!   phi(t) = n1 (h - t) + n2,
//!
//! and int phi u <= int max(phi, 0) H + int min(phi, 0) L. With H(z) <= value + sum_k
//! slope_k (z_k - centre_k) on B, slope_k = m_k + (slope_k - m_k) (m_k its midpoint) and the
//! trajectory's own eta(t) = e0 + p0 t + int (t - tau) u, eta'(t) = p0 + int u (u in U), H along
//! the trajectory is at most a quadratic in t whose coefficients are affine in (e0, p0); so is
//! L from below. The bound on n . z(h) is then affine in the start (e0, p0), and its largest
//! value over the start polygon is at a vertex. Every step is in interval arithmetic, and the
//! result is a half-plane that holds every end state of every trajectory from the polygon.

use super::interval::{Interval, upper_sum, upper_times};
use super::polygon::{self, Polygon};
use super::{Admitted, Slope};

/// int_0^h max(phi, 0) t^k and int_0^h min(phi, 0) t^k (k = 0, 1, 2) for phi(t) = n1 (h - t) + n2;
/// `None` when rounding leaves the sign of phi at t = 0 undecided.
fn moments(n: [f64; 2], h: f64) -> Option<([Interval; 3], [Interval; 3])> {
    let hi = Interval::point(h);
    let n1 = Interval::point(n[0]);
    let phi0 = n1 * hi + Interval::point(n[1]);
    // int_0^tau (phi0 - n1 t) t^k dt.
    let part = |tau: Interval| -> [Interval; 3] {
        let mut out = [Interval::point(0.0); 3];
        let mut power = tau;
        for (k, o) in out.iter_mut().enumerate() {
            let next = power * tau;
            *o = phi0 * power / Interval::point(k as f64 + 1.0) - n1 * next / Interval::point(k as f64 + 2.0);
            power = next;
        }
        out
    };
    let zero = [Interval::point(0.0); 3];
    let full = part(hi);
    let n2 = n[1];
    if phi0.lo >= 0.0 && n2 >= 0.0 {
        Some((full, zero))
    } else if phi0.hi <= 0.0 && n2 <= 0.0 {
        Some((zero, full))
    } else if (phi0.lo > 0.0 && n2 < 0.0) || (phi0.hi < 0.0 && n2 > 0.0) {
        // phi crosses 0 once, at tau = phi0 / n1 inside (0, h).
        let first = part(phi0 / n1);
        let second: [Interval; 3] = std::array::from_fn(|k| full[k] - first[k]);
        Some(if phi0.lo > 0.0 {
            (first, second)
        } else {
            (second, first)
        })
    } else {
        None
    }
}

/// One bound's share of a direction's support, affine in the start: k0 + ke e0 + kp p0.
#[derive(Debug, Clone, Copy)]
struct Share {
    k: [Interval; 3],
}

impl Share {
    /// The upper end of k0 + ke e0 + kp p0 at z = (e0, p0) in interval arithmetic (the support
    /// takes maxima only, so the lower ends are never formed).
    fn upper_at(&self, z: [f64; 2]) -> f64 {
        let [k0, ke, kp] = self.k;
        upper_sum(upper_sum(k0.hi, upper_times(ke, z[0])), upper_times(kp, z[1]))
    }
}

/// A bound B (upper or lower) along a trajectory from (e0, p0) in the tube: at most (least)
/// k0 + me e0 + mp p0 + t (t1 + me p0) + t^2 t2 (module docs). It does not depend on the
/// direction, so it is found once per substep and weighed by each direction's moments.
#[derive(Debug, Clone, Copy)]
struct Along {
    k0: Interval,
    t1: Interval,
    t2: Interval,
    /// The slopes' midpoints in eta and eta'.
    me: f64,
    mp: f64,
}

impl Along {
    /// B along the trajectories of the tube of `adm` over the substep from `a`, eta'' in
    /// `tube_u`; `None` when a slope or the value is not finite.
    fn of(f: &Slope, adm: &Admitted, a: f64, tube_u: Interval, upper: bool) -> Option<Along> {
        let end = |x: Interval| if upper { x.hi } else { x.lo };
        let m: [f64; 3] = std::array::from_fn(|k| f.slope[k].mid());
        if !m.iter().all(|x| x.is_finite()) {
            return None;
        }
        // The slopes' own widths (rounding, with the Taylor forms) times the box's offsets.
        let c = (0..3).fold(f.value, |c, k| {
            c + (f.slope[k] - Interval::point(m[k])) * (adm.range[k] - Interval::point(adm.centre[k]))
        });
        let c = Interval::point(end(c));
        if !c.lo.is_finite() {
            return None;
        }
        let pt = Interval::point;
        // The start of the substep against the tube's centre, in s.
        let ds = pt(a) - pt(adm.centre[0]);
        let k0 = c + pt(m[0]) * ds - pt(m[1]) * pt(adm.centre[1]) - pt(m[2]) * pt(adm.centre[2]);
        // m_p int u and m_e int (t - tau) u over u in U: the largest (least) of the ends.
        let by_u = |mk: f64| {
            let x = pt(mk) * tube_u;
            pt(end(x))
        };
        Some(Along {
            k0,
            t1: pt(m[0]) + by_u(m[2]),
            t2: by_u(m[1]) * pt(0.5),
            me: m[1],
            mp: m[2],
        })
    }

    /// The share int w(t) B(z(t)) dt with the weights w(t) t^k integrated in `moments`.
    fn share(&self, moments: &[Interval; 3]) -> Share {
        let pt = Interval::point;
        let [j0, j1, j2] = *moments;
        Share {
            k: [
                self.k0 * j0 + self.t1 * j1 + self.t2 * j2,
                pt(self.me) * j0,
                pt(self.mp) * j0 + pt(self.me) * j1,
            ],
        }
    }
}

/// The affine bounds of a tube along its trajectories: the upper ones and the lower ones.
struct Bounds {
    upper: Vec<Along>,
    lower: Vec<Along>,
}

impl Bounds {
    fn of(adm: &Admitted, a: f64, tube_u: Interval) -> Bounds {
        let along = |fs: &[Option<Slope>; 3], upper: bool| -> Vec<Along> {
            fs.iter()
                .flatten()
                .filter_map(|f| Along::of(f, adm, a, tube_u, upper))
                .collect()
        };
        Bounds {
            upper: along(&adm.upper, true),
            lower: along(&adm.lower, false),
        }
    }
}

/// The half-plane bound: the largest n . z(h) over every trajectory from the polygon `start`
/// through the substep [a, a + h] inside the tube with eta'' in `tube_u` and the affine bounds
/// `bounds`; `None` when not decided (then the caller does not cut).
fn support(start: &[[f64; 2]], n: [f64; 2], h: f64, bounds: &Bounds, tube_u: Interval) -> Option<f64> {
    let (plus, minus) = moments(n, h)?;
    let pt = Interval::point;
    let constant = |u: f64, j: &[Interval; 3]| Share {
        k: [pt(u) * j[0], pt(0.0), pt(0.0)],
    };
    let phi0 = pt(n[0]) * pt(h) + pt(n[1]);
    // The flow's own part at each vertex (upper ends only), the same for every share below.
    let flows: Vec<f64> = start
        .iter()
        .map(|z| upper_sum(upper_times(pt(n[0]), z[0]), upper_times(phi0, z[1])))
        .collect();
    // The largest value over the start of the flow's own part plus the shares.
    let worst = |shares: &[&Share]| {
        start
            .iter()
            .zip(&flows)
            .map(|(&z, &flow)| shares.iter().fold(flow, |x, s| upper_sum(x, s.upper_at(z))))
            .fold(f64::NEG_INFINITY, f64::max)
    };
    // The upper bound's share and the lower's are chosen apart (each the best with the flow's
    // own part), then taken together: any pair is a valid bound, this one is nearly the best.
    let any = |j: &[Interval; 3]| j.iter().any(|x| x.lo != 0.0 || x.hi != 0.0);
    let pick = |first: Share, alongs: &[Along], j: &[Interval; 3]| -> Share {
        let mut best = (worst(&[&first]), first);
        if any(j) {
            for sh in alongs.iter().map(|b| b.share(j)) {
                let w = worst(&[&sh]);
                if w < best.0 {
                    best = (w, sh);
                }
            }
        }
        best.1
    };
    let up = pick(constant(tube_u.hi, &plus), &bounds.upper, &plus);
    let down = pick(constant(tube_u.lo, &minus), &bounds.lower, &minus);
    let best = worst(&[&up, &down]);
    best.is_finite().then_some(best)
}

/// `moved` (the end set of `start` with the tube's eta'' anywhere, [`polygon::flow`]) cut by the
/// half-planes that the affine bounds of `adm` give along the pieces' eight directions
/// ([`polygon::DIRECTIONS`], the axes and the diagonals) in the units `cell` (the sides of a
/// grid cell); `None` when nothing is left. (More directions cost more cuts for about the same
/// sets; fewer, with no eta' axis among them, leave them much looser.) A start of more vertices
/// than directions is replaced
/// by its outer polygon along the same directions (it only enters through maxima of affine
/// functions over it).
#[allow(clippy::too_many_arguments)]
pub fn cut(
    moved: Polygon,
    start: &[[f64; 2]],
    a: f64,
    h: f64,
    adm: &Admitted,
    tube_u: Interval,
    cell: [f64; 2],
) -> Option<Polygon> {
    if adm.upper.iter().chain(&adm.lower).all(Option::is_none) || !tube_u.is_bounded() {
        return Some(moved);
    }
    let normals = polygon::DIRECTIONS.map(|[a, b]| [a / cell[0], b / cell[1]]);
    let outer;
    let start = if start.len() > normals.len() {
        outer = polygon::outer(start, &normals);
        &outer[..]
    } else {
        start
    };
    let bounds = Bounds::of(adm, a, tube_u);
    let mut poly = moved;
    for n in normals {
        if let Some(b) = support(start, n, h, &bounds, tube_u) {
            poly = polygon::clip(&poly, n, b)?;
        }
    }
    Some(poly)
}
