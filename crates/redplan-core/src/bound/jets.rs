//! The path over a stretch as the enclosures need it: boxes of f, f', f'' and their jets along
//! the path, and the stage boundaries.

use super::dual::{self, Dual, Dual2, PAIRS, VARS};
use super::interval::Interval;
use super::model::PathBox;
use crate::planar::path::Path;

/// Enclosure of f, f', f'' over [s0, s1], a stretch inside one piece of the path (a line or an
/// arc): |f'| = 1, |f''| = kappa and |f'''| = kappa^2 there, so each lies within its value at the
/// midpoint plus the half-length times that rate. A margin of 1e-12 (relative to 1 + |value|)
/// covers the rounding of the path's own evaluation.
pub fn path_box(path: &Path, s0: f64, s1: f64) -> PathBox {
    path_stretch(path, s0, s1).0
}

/// The same stretch with the derivatives along the path: d/ds of f, f', f'' are f', f'' and
/// f''' = -kappa^2 f' (on a line and on an arc alike), enclosed over the stretch.
pub fn path_jet(path: &Path, s0: f64, s1: f64) -> PathBox<Dual> {
    let (pb, jerk) = path_stretch(path, s0, s1);
    let along = |v: Interval, d: Interval| {
        let mut ds = [Interval::point(0.0); VARS];
        ds[0] = d;
        Dual::new(v, ds)
    };
    PathBox {
        position: std::array::from_fn(|k| along(pb.position[k], pb.tangent[k])),
        tangent: std::array::from_fn(|k| along(pb.tangent[k], pb.curvature[k])),
        curvature: std::array::from_fn(|k| along(pb.curvature[k], jerk[k])),
    }
}

/// The same stretch with first and second derivatives along the path: f''' = -kappa^2 f' and
/// f'''' = -kappa^2 f'' (lines and arcs), enclosed over the stretch.
pub fn path_jet2(path: &Path, s0: f64, s1: f64) -> PathBox<Dual2> {
    let (pb, jerk) = path_stretch(path, s0, s1);
    let k2 = {
        let p = path.at(0.5 * (s0 + s1));
        let k = p.curvature.norm();
        Interval::point(k * k).inflate(1e-12 * k * k)
    };
    let along = |v: Interval, d: Interval, dd: Interval| {
        let mut ds = [Interval::point(0.0); VARS];
        ds[0] = d;
        let mut h = [Interval::point(0.0); PAIRS];
        h[dual::pair(0, 0)] = dd;
        Dual2::new(v, ds, h)
    };
    PathBox {
        position: std::array::from_fn(|k| along(pb.position[k], pb.tangent[k], pb.curvature[k])),
        tangent: std::array::from_fn(|k| along(pb.tangent[k], pb.curvature[k], jerk[k])),
        curvature: std::array::from_fn(|k| along(pb.curvature[k], jerk[k], -(k2 * pb.curvature[k]))),
    }
}

/// The path box of a stretch and an enclosure of f''' over it.
fn path_stretch(path: &Path, s0: f64, s1: f64) -> (PathBox, [Interval; 2]) {
    let mid = 0.5 * (s0 + s1);
    let half = 0.5 * (s1 - s0).abs();
    let p = path.at(mid);
    let kappa = p.curvature.norm();
    let around = |x: f64, r: f64| Interval::around(x, r + 1e-12 * (1.0 + x.abs()));
    let k2 = kappa * kappa;
    let pb = PathBox {
        position: [around(p.position.x, half), around(p.position.y, half)],
        tangent: [
            around(p.tangent.x, kappa * half),
            around(p.tangent.y, kappa * half),
        ],
        curvature: [around(p.curvature.x, k2 * half), around(p.curvature.y, k2 * half)],
    };
    // f''' = -kappa^2 f' moves at |f''''| = kappa^3; kappa^2 is rounded, covered by 1e-12 of it.
    let jerk = [
        around(-k2 * p.tangent.x, k2 * kappa * half + 1e-12 * k2),
        around(-k2 * p.tangent.y, k2 * kappa * half + 1e-12 * k2),
    ];
    (pb, jerk)
}

/// Stage boundaries: `stages` equal ones plus the path's joints (a stage never straddles a
/// joint, so [`path_box`] applies).
pub fn knots(path: &Path, stages: usize) -> Vec<f64> {
    let l = path.length();
    let mut k: Vec<f64> = (0..=stages).map(|i| l * i as f64 / stages as f64).collect();
    for &j in path.joints() {
        k.retain(|&x| (x - j).abs() > 1e-9 * l);
        k.push(j);
    }
    k.sort_by(f64::total_cmp);
    k
}

/// A stretch of path as [`admissible_centred`] needs it: the path with its derivatives over the
/// stretch and the path at its midpoint (each tube asks several times of one stretch).
#[derive(Debug, Clone)]
pub struct Stretch {
    /// [s0, s1].
    pub s: (f64, f64),
    /// [`path_jet`] over it.
    pub jet: PathBox<Dual>,
    /// [`path_box`] at its midpoint.
    pub centre: PathBox,
    /// [`path_jet2`] over it.
    pub jet2: PathBox<Dual2>,
    /// [`path_jet`] at its midpoint.
    pub centre_jet: PathBox<Dual>,
}

impl Stretch {
    /// The stretch [s0, s1] of `path`.
    pub fn new(path: &Path, s0: f64, s1: f64) -> Self {
        let mid = 0.5 * (s0 + s1);
        Stretch {
            s: (s0, s1),
            jet: path_jet(path, s0, s1),
            centre: path_box(path, mid, mid),
            jet2: path_jet2(path, s0, s1),
            centre_jet: path_jet(path, mid, mid),
        }
    }
}
