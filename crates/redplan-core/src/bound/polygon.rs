//! Convex polygons of (eta, eta') for the reachable set (docs/bound.md, "Cells and stages").
//!
//! A live grid cell carries the part of it that is reached, as an octagon: the cell's unit square
//! cut by the half-planes `d_k . z <= b_k` of eight fixed directions in cell units ([`Piece`]).
//! Through a stage the piece moves as a convex polygon: sheared by the flow (eta gains eta' h),
//! summed with the set of displacements that eta'' in [u-, u+] can add ([`lens`]), cut by the
//! tube, and split over the cells it meets, where it is stored as an octagon again. Pieces that
//! land in one cell are merged by the largest `b_k`, which holds the convex hull of them all.
//!
//! Floating point: the polygon arithmetic here rounds to nearest, so every piece is widened by
//! [`PIECE_MARGIN`] (in cell units) when it is stored, many orders above the rounding of these
//! few operations on numbers of the size used (|eta| < 10, |eta'| < 3e4, cells of 1e-4 or more).

/// A convex polygon: its vertices in counter-clockwise order (a point or a segment when
/// degenerate, never empty).
pub type Polygon = Vec<[f64; 2]>;

/// The eight directions of a stored piece, in cell units: the axes and the diagonals.
pub const DIRECTIONS: [[f64; 2]; 8] = [
    [1.0, 0.0],
    [1.0, 1.0],
    [0.0, 1.0],
    [-1.0, 1.0],
    [-1.0, 0.0],
    [-1.0, -1.0],
    [0.0, -1.0],
    [1.0, -1.0],
];

/// Widening (cell units) of every stored piece, against rounding.
pub const PIECE_MARGIN: f64 = 1e-9;

/// The reached part of one cell: `b_k` of each direction of [`DIRECTIONS`], in cell units (the
/// cell is the unit square [0, 1]^2 there).
pub type Piece = [f64; 8];

/// The whole cell (widened like every piece).
pub fn whole() -> Piece {
    piece_of(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
}

/// The piece holding a polygon given in cell units, widened by [`PIECE_MARGIN`].
pub fn piece_of(points: &[[f64; 2]]) -> Piece {
    let mut b = [f64::NEG_INFINITY; 8];
    for p in points {
        for (bk, d) in b.iter_mut().zip(DIRECTIONS) {
            *bk = bk.max(d[0] * p[0] + d[1] * p[1]);
        }
    }
    for (bk, d) in b.iter_mut().zip(DIRECTIONS) {
        *bk += PIECE_MARGIN * (d[0].abs() + d[1].abs());
    }
    b
}

/// The piece holding both (the hull of their union).
pub fn merge(a: &Piece, b: &Piece) -> Piece {
    let mut m = *a;
    for (mk, bk) in m.iter_mut().zip(b) {
        *mk = mk.max(*bk);
    }
    m
}

/// True when no point of the cell lies in the piece (within the widened cell).
pub fn is_empty(piece: &Piece) -> bool {
    polygon_of(piece, 0.0, 0.0, 1.0, 1.0).is_none()
}

/// The meet of two pieces of one cell: the octagon of the points in both (the smaller `b_k`
/// along each direction); possibly [`is_empty`].
pub fn meet(a: &Piece, b: &Piece) -> Piece {
    let mut m = *a;
    for (mk, bk) in m.iter_mut().zip(b) {
        *mk = mk.min(*bk);
    }
    m
}

/// The part of a piece in the child (a, b) (a, b in {0, 1}) of its cell halved along each
/// side, in the child's units: z_child = 2 z - (a, b), so d . z <= b_k becomes
/// d . z_child <= 2 b_k - d . (a, b).
pub fn child(piece: &Piece, a: usize, b: usize) -> Piece {
    let mut m = [0.0; 8];
    for ((mk, d), &bk) in m.iter_mut().zip(DIRECTIONS).zip(piece) {
        *mk = 2.0 * bk - (d[0] * a as f64 + d[1] * b as f64);
    }
    m
}

/// A piece mirrored in its cell, (x, y) -> (x, 1 - y): a half-plane d . z <= b becomes
/// (d0, -d1) . z <= b - d1, so each direction trades places with its mirror image.
pub fn mirrored(piece: &Piece) -> Piece {
    // DIRECTIONS[k] mirrored in y is DIRECTIONS[(8 - k) % 8].
    let mut m = [0.0; 8];
    for (k, (d, &b)) in DIRECTIONS.iter().zip(piece).enumerate() {
        m[(8 - k) % 8] = b - d[1];
    }
    m
}

/// The polygon of a piece in absolute coordinates, for the cell whose lower corner is
/// `(x0, y0)` and whose sides are `dx`, `dy`; `None` when the piece is empty.
pub fn polygon_of(piece: &Piece, x0: f64, y0: f64, dx: f64, dy: f64) -> Option<Polygon> {
    // The cell widened by the margin, so that points on a side shared with a neighbour stay in.
    let (a, b) = (-PIECE_MARGIN, 1.0 + PIECE_MARGIN);
    let mut p: Polygon = vec![[a, a], [b, a], [b, b], [a, b]];
    for (d, &b) in DIRECTIONS.iter().zip(piece) {
        p = clip(&p, *d, b)?;
    }
    Some(p.iter().map(|q| [x0 + q[0] * dx, y0 + q[1] * dy]).collect())
}

/// The part of a convex polygon with `n . z <= c`; `None` when it is empty.
pub fn clip(p: &[[f64; 2]], n: [f64; 2], c: f64) -> Option<Polygon> {
    let side = |q: &[f64; 2]| n[0] * q[0] + n[1] * q[1] - c;
    if p.iter().all(|q| side(q) <= 0.0) {
        return Some(p.to_vec());
    }
    let mut out = Vec::with_capacity(p.len() + 1);
    for (i, a) in p.iter().enumerate() {
        let b = &p[(i + 1) % p.len()];
        let (sa, sb) = (side(a), side(b));
        if sa <= 0.0 {
            out.push(*a);
        }
        if (sa < 0.0 && sb > 0.0) || (sa > 0.0 && sb < 0.0) {
            let t = sa / (sa - sb);
            out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
        }
        if p.len() == 1 {
            break;
        }
    }
    (!out.is_empty()).then_some(out)
}

/// The part of a convex polygon with coordinate `axis` (0: eta, 1: eta') in [lo, hi]; `None`
/// when it is empty.
pub fn clip_range(p: &[[f64; 2]], axis: usize, (lo, hi): (f64, f64)) -> Option<Polygon> {
    let mut n = [0.0; 2];
    n[axis] = 1.0;
    let p = clip(p, n, hi)?;
    n[axis] = -1.0;
    clip(&p, n, -lo)
}

/// The part of a convex polygon inside the box [x.0, x.1] x [y.0, y.1]; `None` when empty.
pub fn clip_box(p: &[[f64; 2]], x: (f64, f64), y: (f64, f64)) -> Option<Polygon> {
    clip_range(&clip_range(p, 0, x)?, 1, y)
}

/// The convex hull of points, counter-clockwise (Andrew's monotone chain).
pub fn hull(mut pts: Vec<[f64; 2]>) -> Polygon {
    pts.sort_unstable_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    if pts.len() <= 2 {
        return pts;
    }
    let cross = |o: &[f64; 2], a: &[f64; 2], b: &[f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    // The lower chain left to right, then the upper chain right to left; each chain's last point
    // is the next one's first, so it is dropped.
    let mut h: Vec<[f64; 2]> = Vec::with_capacity(2 * pts.len());
    let chain = |h: &mut Vec<[f64; 2]>, p: &[f64; 2], start: usize| {
        while h.len() >= start + 2 && cross(&h[h.len() - 2], &h[h.len() - 1], p) <= 0.0 {
            h.pop();
        }
        h.push(*p);
    };
    for p in &pts {
        chain(&mut h, p, 0);
    }
    h.pop();
    let start = h.len();
    for p in pts.iter().rev() {
        chain(&mut h, p, start);
    }
    h.pop();
    h
}

/// A polygon holding `p`: its bounding box cut by the supporting half-plane of `p` along each
/// of `normals`, pushed out by [`PIECE_MARGIN`] of a unit of that normal against rounding.
pub fn outer(p: &[[f64; 2]], normals: &[[f64; 2]]) -> Polygon {
    let ((xl, xh), (yl, yh)) = bounds(p);
    let mut out: Polygon = vec![[xl, yl], [xh, yl], [xh, yh], [xl, yh]];
    for n in normals {
        let b = p
            .iter()
            .map(|q| n[0] * q[0] + n[1] * q[1])
            .fold(f64::NEG_INFINITY, f64::max);
        let slack = PIECE_MARGIN * (1.0 + b.abs());
        match clip(&out, *n, b + slack) {
            Some(c) => out = c,
            None => return out,
        }
    }
    out
}

/// The bounding box of a polygon: ((x lo, x hi), (y lo, y hi)).
pub fn bounds(p: &[[f64; 2]]) -> ((f64, f64), (f64, f64)) {
    let mut b = (
        (f64::INFINITY, f64::NEG_INFINITY),
        (f64::INFINITY, f64::NEG_INFINITY),
    );
    for q in p {
        b.0.0 = b.0.0.min(q[0]);
        b.0.1 = b.0.1.max(q[0]);
        b.1.0 = b.1.0.min(q[1]);
        b.1.1 = b.1.1.max(q[1]);
    }
    b
}

/// Pieces per side of the lens's enclosing polygon.
const LENS_PIECES: usize = 4;

/// A polygon holding every displacement (delta eta - eta'_0 h, delta eta') that eta'' in
/// [u_lo, u_hi] (any measurable choice) makes over a stretch of length h: with mean eta'' m the
/// displacement is (h^2 (m + psi), m h) with psi between the bang-bang extremes (docs/bound.md),
/// a lens between a concave and a convex parabola in m that meet at m = u_lo and u_hi. Enclosed
/// by the tangents of each parabola at LENS_PIECES + 1 points (tangents of a parabola at m1 and
/// m2 meet above (m1 + m2) / 2).
pub fn lens(u_lo: f64, u_hi: f64, h: f64) -> Polygon {
    let h2 = h * h;
    let span = u_hi - u_lo;
    if span <= 0.0 {
        let m = 0.5 * (u_lo + u_hi);
        return vec![[0.5 * h2 * m, h * m]];
    }
    // Largest displacement at mean m: u_hi first, then u_lo (concave in m); smallest: the other
    // order (convex).
    let most = |m: f64| m - 0.5 * u_lo - (m - u_lo) * (m - u_lo) / (2.0 * span);
    let most_slope = |m: f64| 1.0 - (m - u_lo) / span;
    let least = |m: f64| m - 0.5 * u_hi + (u_hi - m) * (u_hi - m) / (2.0 * span);
    let least_slope = |m: f64| 1.0 - (u_hi - m) / span;
    let at = |i: usize| u_lo + span * i as f64 / LENS_PIECES as f64;
    let mut pts = vec![[0.5 * h2 * u_lo, h * u_lo], [0.5 * h2 * u_hi, h * u_hi]];
    for i in 0..LENS_PIECES {
        let (m1, m2) = (at(i), at(i + 1));
        let mid = 0.5 * (m1 + m2);
        pts.push([h2 * (most(m1) + most_slope(m1) * (mid - m1)), h * mid]);
        pts.push([h2 * (least(m1) + least_slope(m1) * (mid - m1)), h * mid]);
    }
    hull(pts)
}

/// The polygon reached over a stretch of length h from the polygon `p` with eta'' in
/// [u_lo, u_hi]: every point sheared by the flow (eta + eta' h, eta') plus the [`lens`].
pub fn flow(p: &[[f64; 2]], u_lo: f64, u_hi: f64, h: f64) -> Polygon {
    let lens = lens(u_lo, u_hi, h);
    let mut pts = Vec::with_capacity(p.len() * lens.len());
    for q in p {
        let sheared = [q[0] + q[1] * h, q[1]];
        for d in &lens {
            pts.push([sheared[0] + d[0], sheared[1] + d[1]]);
        }
    }
    hull(pts)
}

/// True when the point lies in the convex polygon (on its boundary included, up to `tol`).
pub fn contains(p: &[[f64; 2]], z: [f64; 2], tol: f64) -> bool {
    match p.len() {
        0 => false,
        1 => (p[0][0] - z[0]).abs() <= tol && (p[0][1] - z[1]).abs() <= tol,
        _ => {
            // Edges of rounding size (the near-duplicate vertices a clip can leave) have no
            // reliable direction; the edges next to them bound the polygon there.
            let scale = p.iter().fold(0.0f64, |m, q| m.max(q[0].abs()).max(q[1].abs()));
            let ((xl, xh), (yl, yh)) = bounds(p);
            if (xh - xl).max(yh - yl) <= 1e-12 * scale {
                return contains(&p[..1], z, tol);
            }
            (0..p.len()).all(|i| {
                let (a, b) = (p[i], p[(i + 1) % p.len()]);
                let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
                let len = (ex * ex + ey * ey).sqrt();
                // Signed distance to the left of edge a -> b.
                len <= 1e-12 * scale || (ex * (z[1] - a[1]) - ey * (z[0] - a[0])) / len >= -tol
            })
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    /// Mirroring a piece mirrors its polygon in the cell, twice gives it back; a child holds
    /// exactly the part of its parent in it; the meet holds the points in both pieces.
    #[test]
    fn mirrored_children_and_meets_hold_their_points() {
        let mut rng = Rng(7);
        for case in 0..200 {
            let pts: Vec<[f64; 2]> = (0..5).map(|_| [rng.uniform(), rng.uniform()]).collect();
            let piece = piece_of(&pts);
            let other = piece_of(&[[rng.uniform(), rng.uniform()], [rng.uniform(), rng.uniform()]]);
            let mirror = mirrored(&piece);
            let back = mirrored(&mirror);
            assert!(
                back.iter().zip(&piece).all(|(a, b)| (a - b).abs() < 1e-15),
                "case {case}"
            );
            for d in DIRECTIONS.iter() {
                assert!(DIRECTIONS.contains(&[d[0], -d[1]]));
            }
            for _ in 0..20 {
                let z = [rng.uniform(), rng.uniform()];
                let inside = |p: &Piece, z: [f64; 2]| {
                    DIRECTIONS
                        .iter()
                        .zip(p)
                        .all(|(d, b)| d[0] * z[0] + d[1] * z[1] <= *b)
                };
                assert_eq!(
                    inside(&piece, z),
                    inside(&mirror, [z[0], 1.0 - z[1]]),
                    "case {case}: {z:?}"
                );
                assert_eq!(
                    inside(&meet(&piece, &other), z),
                    inside(&piece, z) && inside(&other, z)
                );
                let (a, b) = (usize::from(z[0] >= 0.5), usize::from(z[1] >= 0.5));
                let zc = [2.0 * z[0] - a as f64, 2.0 * z[1] - b as f64];
                assert_eq!(
                    inside(&piece, z),
                    inside(&child(&piece, a, b), zc),
                    "case {case}: {z:?}"
                );
            }
        }
    }

    /// A small deterministic generator (the crate has no rand dependency).
    struct Rng(u64);
    impl Rng {
        fn uniform(&mut self) -> f64 {
            crate::bound::testing::lcg(&mut self.0)
        }
    }

    /// The exact end state of a piecewise-constant eta'' (random levels in [u_lo, u_hi] on
    /// random stretches) from (x0, y0) over h.
    fn simulate(rng: &mut Rng, x0: f64, y0: f64, u: (f64, f64), h: f64) -> [f64; 2] {
        let (mut x, mut y, mut t) = (x0, y0, 0.0);
        while t < h {
            let dt = (h * rng.uniform().max(0.05)).min(h - t);
            // Extremes more often: the lens's corners come from bang-bang controls.
            let r = rng.uniform();
            let a = if r < 0.35 {
                u.0
            } else if r < 0.7 {
                u.1
            } else {
                u.0 + (u.1 - u.0) * rng.uniform()
            };
            x += y * dt + 0.5 * a * dt * dt;
            y += a * dt;
            t += dt;
        }
        [x, y]
    }

    #[test]
    fn the_flow_holds_every_end_state_of_any_control() {
        let mut rng = Rng(7);
        for case in 0..300 {
            let h = 1e-4 + 1e-3 * rng.uniform();
            let u0 = -2e4 + 4e4 * rng.uniform();
            let u = (u0, u0 + if case % 7 == 0 { 0.0 } else { 2e4 * rng.uniform() });
            let (x0, y0) = (-1.0 + 2.0 * rng.uniform(), -300.0 + 600.0 * rng.uniform());
            let (dx, dy) = (6e-3 * rng.uniform() + 1e-4, 2.0 * rng.uniform() + 1e-2);
            let piece = [
                0.9, 1.6, 0.8, 0.5, -0.1, -0.2, -0.05, 0.7, // a cut octagon
            ];
            let p = polygon_of(&piece, x0, y0, dx, dy).unwrap();
            let end = flow(&p, u.0, u.1, h);
            for _ in 0..50 {
                // A random start inside the piece (a convex combination of its vertices).
                let w: Vec<f64> = p.iter().map(|_| rng.uniform()).collect();
                let sum: f64 = w.iter().sum();
                let s = p.iter().zip(&w).fold([0.0, 0.0], |acc, (q, wi)| {
                    [acc[0] + q[0] * wi / sum, acc[1] + q[1] * wi / sum]
                });
                let z = simulate(&mut rng, s[0], s[1], u, h);
                let tol = 1e-9 * (dx + dy);
                assert!(contains(&end, z, tol), "case {case}: {z:?} outside {end:?}");
            }
        }
    }

    #[test]
    fn pieces_hold_their_polygons_and_merges_hold_both() {
        let mut rng = Rng(11);
        for _ in 0..200 {
            let pts: Vec<[f64; 2]> = (0..6).map(|_| [rng.uniform(), rng.uniform()]).collect();
            let poly = hull(pts.clone());
            let piece = piece_of(&poly);
            let back = polygon_of(&piece, 0.0, 0.0, 1.0, 1.0).unwrap();
            for p in &pts {
                assert!(contains(&back, *p, 1e-12), "{p:?} outside {back:?}");
            }
            let other: Vec<[f64; 2]> = (0..3).map(|_| [rng.uniform(), rng.uniform()]).collect();
            let merged = polygon_of(&merge(&piece, &piece_of(&other)), 0.0, 0.0, 1.0, 1.0).unwrap();
            for p in pts.iter().chain(&other) {
                assert!(contains(&merged, *p, 1e-12));
            }
        }
        // The whole cell is the unit square.
        let ((x0, x1), (y0, y1)) = bounds(&polygon_of(&whole(), 0.0, 0.0, 1.0, 1.0).unwrap());
        for (v, want) in [(x0, 0.0), (x1, 1.0), (y0, 0.0), (y1, 1.0)] {
            assert!((v - want).abs() <= 2.0 * PIECE_MARGIN, "{v} vs {want}");
        }
    }

    #[test]
    fn clipping_keeps_exactly_the_half_plane() {
        let square = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let half = clip(&square, [1.0, 1.0], 1.0).unwrap();
        assert!(contains(&half, [0.2, 0.2], 0.0) && !contains(&half, [0.6, 0.6], 1e-12));
        assert!(clip(&square, [1.0, 0.0], -0.1).is_none());
        let b = clip_box(&square, (0.25, 0.5), (0.5, 2.0)).unwrap();
        assert_eq!(bounds(&b), ((0.25, 0.5), (0.5, 1.0)));
    }
}
