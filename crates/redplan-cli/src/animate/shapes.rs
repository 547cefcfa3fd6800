//! Obstacles as the animation draws them: each shape projected orthographically into a view and
//! written as one SVG element. Obstacles do not move, so they are drawn once, under the arm.

use std::fmt::Write;

use super::{View, escape, fmt_px};

/// Something in the arm's workspace, drawn in every view where it shows.
#[derive(Debug, Clone, PartialEq)]
pub struct Obstacle {
    /// Shown when the pointer rests on the shape.
    pub name: String,
    pub shape: Shape,
}

/// The shapes the animation draws, in the world frame (m). A planar arm's obstacles lie in
/// z = 0 and show in its x-y views.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A sphere (a disc for a planar arm): a circle in every view.
    Ball { center: [f64; 3], radius: f64 },
    /// The segment `a`-`b` swept by a ball of `radius`: a stroke with round caps in every view.
    Capsule { a: [f64; 3], b: [f64; 3], radius: f64 },
    /// A convex solid given by its vertices (a box's corners, a cylinder's rims, a mesh's
    /// vertices): each view draws the convex hull of their projection.
    Hull(Vec<[f64; 3]>),
    /// The points `p` with `(p - point) . normal <= 0` (a table below its top, a wall). Drawn
    /// only in the views that contain its normal, where it is a half-plane; seen along any other
    /// direction it covers the whole view, which would hide the arm.
    HalfSpace { point: [f64; 3], normal: [f64; 3] },
}

impl Shape {
    /// A box centred at `center` with the given half extents along the columns of `rotation`
    /// (the box's axes in the world frame).
    pub fn cuboid(center: [f64; 3], half_extents: [f64; 3], rotation: [[f64; 3]; 3]) -> Shape {
        let mut corners = Vec::with_capacity(8);
        for k in 0..8 {
            let sign = |bit: usize| if k & (1 << bit) == 0 { -1.0 } else { 1.0 };
            let mut p = center;
            for (i, coordinate) in p.iter_mut().enumerate() {
                for (j, half) in half_extents.iter().enumerate() {
                    *coordinate += rotation[i][j] * sign(j) * half;
                }
            }
            corners.push(p);
        }
        Shape::Hull(corners)
    }

    /// A solid cylinder of `radius` whose axis runs from `a` to `b`: its two rims, as a hull.
    pub fn cylinder(a: [f64; 3], b: [f64; 3], radius: f64) -> Shape {
        const RIM_POINTS: usize = 32;
        let axis = sub(b, a);
        let (u, v) = perpendiculars(axis);
        let mut points = Vec::with_capacity(2 * RIM_POINTS);
        for end in [a, b] {
            for k in 0..RIM_POINTS {
                let phi = std::f64::consts::TAU * k as f64 / RIM_POINTS as f64;
                let (s, c) = phi.sin_cos();
                points.push(std::array::from_fn(|i| end[i] + radius * (c * u[i] + s * v[i])));
            }
        }
        Shape::Hull(points)
    }
}

/// The scenario's `[collision]` obstacles as the animation draws them (none without the
/// section). Poses follow the collision model's conventions (docs/scenario.md, "Collision"): a
/// planar shape turned by `angle` about z, a spatial one by `rpy` as in URDF, cylinders and
/// capsules along their local z axis, a half-plane's or plane's normal out of the solid.
pub fn obstacles_of(scenario: &redplan_core::Scenario) -> Vec<Obstacle> {
    use redplan_core::scenario::ShapeKind;
    let Some(collision) = &scenario.collision else {
        return Vec::new();
    };
    collision
        .obstacles
        .iter()
        .filter_map(|o| {
            let at = |i: usize| o.position.get(i).copied().unwrap_or(0.0);
            let center = [at(0), at(1), at(2)];
            let rotation = match o.rpy {
                Some([roll, pitch, yaw]) => nalgebra::Rotation3::from_euler_angles(roll, pitch, yaw),
                None => nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::z_axis(), o.planar_angle()),
            };
            let columns: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| rotation[(i, j)]));
            let r = o.radius.unwrap_or(0.0);
            let half_length = o.length.unwrap_or(0.0) / 2.0;
            let along_z = |d: f64| {
                let axis = rotation * nalgebra::Vector3::new(0.0, 0.0, d);
                [center[0] + axis.x, center[1] + axis.y, center[2] + axis.z]
            };
            let shape = match o.shape {
                ShapeKind::Circle | ShapeKind::Sphere => Shape::Ball { center, radius: r },
                ShapeKind::Box => {
                    let size = o.size.as_deref().unwrap_or(&[]);
                    let half = |i: usize| size.get(i).copied().unwrap_or(0.0) / 2.0;
                    Shape::cuboid(center, [half(0), half(1), half(2)], columns)
                }
                ShapeKind::Capsule => Shape::Capsule {
                    a: along_z(-half_length),
                    b: along_z(half_length),
                    radius: r,
                },
                ShapeKind::Cylinder => Shape::cylinder(along_z(-half_length), along_z(half_length), r),
                ShapeKind::HalfPlane | ShapeKind::Plane => {
                    let n = o.normal.as_deref().unwrap_or(&[]);
                    let component = |i: usize| n.get(i).copied().unwrap_or(0.0);
                    Shape::HalfSpace {
                        point: center,
                        normal: [component(0), component(1), component(2)],
                    }
                }
                // A mesh is not planned with; nothing to draw for it.
                ShapeKind::Mesh => return None,
            };
            Some(Obstacle {
                name: o.name.clone(),
                shape,
            })
        })
        .collect()
}

impl Shape {
    /// Points whose bounding box holds the shape, or `None` for an unbounded one.
    pub(super) fn extent(&self) -> Option<Vec<[f64; 3]>> {
        let ball = |c: [f64; 3], r: f64| [c.map(|x| x - r), c.map(|x| x + r)];
        match self {
            Shape::Ball { center, radius } => Some(ball(*center, *radius).to_vec()),
            Shape::Capsule { a, b, radius } => Some([ball(*a, *radius), ball(*b, *radius)].concat()),
            Shape::Hull(points) => Some(points.clone()),
            Shape::HalfSpace { .. } => None,
        }
    }
}

/// Writes the SVG of every obstacle that shows in `view`; nothing when there are none.
pub(super) fn draw(obstacles: &[Obstacle], view: &View, out: &mut String) {
    if obstacles.is_empty() {
        return;
    }
    out.push_str("<g class=\"obstacles\">");
    for obstacle in obstacles {
        if let Some(element) = element(&obstacle.shape, view) {
            let _ = write!(
                out,
                "<g class=\"obstacle\" data-name=\"{name}\"><title>{name}</title>{element}</g>",
                name = escape(&obstacle.name)
            );
        }
    }
    out.push_str("</g>");
}

/// One shape in one view, or `None` when it does not show there.
fn element(shape: &Shape, view: &View) -> Option<String> {
    match shape {
        Shape::Ball { center, radius } => {
            let (x, y) = view.pixel(*center);
            Some(format!(
                "<circle cx=\"{}\" cy=\"{}\" r=\"{}\"/>",
                fmt_px(x),
                fmt_px(y),
                fmt_px(radius * view.scale)
            ))
        }
        Shape::Capsule { a, b, radius } => {
            let (a, b) = (view.pixel(*a), view.pixel(*b));
            Some(format!(
                "<line class=\"capsule\" x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke-width=\"{}\"/>",
                fmt_px(a.0),
                fmt_px(a.1),
                fmt_px(b.0),
                fmt_px(b.1),
                fmt_px(2.0 * radius * view.scale)
            ))
        }
        Shape::Hull(points) => {
            let projected: Vec<(f64, f64)> = points.iter().map(|p| view.pixel(*p)).collect();
            polygon(&convex_hull(projected))
        }
        Shape::HalfSpace { point, normal } => {
            let (a, b) = view.axes;
            let length = normal.iter().map(|n| n * n).sum::<f64>().sqrt();
            let in_view = normal[a].hypot(normal[b]);
            if length.is_nan() || length <= 0.0 || in_view < length * (1.0 - 1e-9) {
                return None;
            }
            // The view's box (pixels) cut by the boundary line, kept where the solid is.
            let (x0, y0, x1, y1) = view.bounds();
            let corners = vec![(x0, y0), (x1, y0), (x1, y1), (x0, y1)];
            let p = view.pixel(*point);
            // Pixel y points down: the normal's second component flips.
            let (nx, ny) = (normal[a], -normal[b]);
            polygon(&clip_half_plane(&corners, |q| {
                (q.0 - p.0) * nx + (q.1 - p.1) * ny
            }))
        }
    }
}

fn polygon(points: &[(f64, f64)]) -> Option<String> {
    if points.len() < 3 {
        return None;
    }
    let mut text = String::from("<polygon points=\"");
    for (k, (x, y)) in points.iter().enumerate() {
        let _ = write!(
            text,
            "{}{},{}",
            if k == 0 { "" } else { " " },
            fmt_px(*x),
            fmt_px(*y)
        );
    }
    text.push_str("\"/>");
    Some(text)
}

/// The convex hull of `points` (Andrew's monotone chain), counter-clockwise, without repeats.
fn convex_hull(mut points: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    points.retain(|p| p.0.is_finite() && p.1.is_finite());
    points.sort_by(|p, q| p.0.total_cmp(&q.0).then(p.1.total_cmp(&q.1)));
    points.dedup();
    if points.len() < 3 {
        return points;
    }
    let cross =
        |o: (f64, f64), a: (f64, f64), b: (f64, f64)| (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
    let mut hull: Vec<(f64, f64)> = Vec::with_capacity(2 * points.len());
    let reversed: Vec<(f64, f64)> = points.iter().rev().copied().collect();
    for chain in [&points, &reversed] {
        let start = hull.len();
        for &p in chain {
            while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
                hull.pop();
            }
            hull.push(p);
        }
        // Each chain's last point starts the other one.
        hull.pop();
    }
    hull
}

/// The part of the convex polygon `corners` where `side(p) <= 0` (Sutherland-Hodgman, one edge).
fn clip_half_plane(corners: &[(f64, f64)], side: impl Fn((f64, f64)) -> f64) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(corners.len() + 1);
    for (k, &p) in corners.iter().enumerate() {
        let q = corners[(k + 1) % corners.len()];
        let (sp, sq) = (side(p), side(q));
        if sp <= 0.0 {
            out.push(p);
        }
        if (sp < 0.0 && sq > 0.0) || (sp > 0.0 && sq < 0.0) {
            let w = sp / (sp - sq);
            out.push((p.0 + w * (q.0 - p.0), p.1 + w * (q.1 - p.1)));
        }
    }
    out
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// Two unit vectors perpendicular to `axis` and to each other.
fn perpendiculars(axis: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let norm = |v: [f64; 3]| {
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if l > 0.0 { v.map(|c| c / l) } else { v }
    };
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let w = norm(axis);
    // The world axis least aligned with the cylinder's.
    let helper = if w[0].abs() < 0.6 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let u = norm(cross(w, helper));
    (u, cross(w, u))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hull_of_a_square_and_its_centre_is_the_square() {
        let hull = convex_hull(vec![
            (0.0, 0.0),
            (1.0, 0.0),
            (0.5, 0.5),
            (1.0, 1.0),
            (0.0, 1.0),
            (1.0, 1.0),
        ]);
        assert_eq!(hull, vec![(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]);
    }

    #[test]
    fn a_half_plane_cuts_the_box_along_its_line() {
        let square = [(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)];
        let left = clip_half_plane(&square, |p| p.0 - 1.0);
        assert_eq!(left, vec![(0.0, 0.0), (1.0, 0.0), (1.0, 2.0), (0.0, 2.0)]);
        assert!(clip_half_plane(&square, |p| p.0 + 5.0).is_empty());
    }

    fn view(axes: (usize, usize)) -> View {
        View {
            caption: String::new(),
            axes,
            scale: 100.0,
            origin: (50.0, 50.0),
            rect: (0.0, 0.0, 100.0, 100.0),
        }
    }

    #[test]
    fn obstacles_show_in_the_views_that_see_them() {
        let obstacles = [
            Obstacle {
                name: "ball <1>".to_string(),
                shape: Shape::Ball {
                    center: [0.1, 0.2, 0.3],
                    radius: 0.05,
                },
            },
            Obstacle {
                name: "table".to_string(),
                shape: Shape::HalfSpace {
                    point: [0.0, 0.0, -0.1],
                    normal: [0.0, 0.0, 1.0],
                },
            },
        ];
        let mut top = String::new();
        draw(&obstacles, &view((0, 1)), &mut top);
        // The ball at x = 60, y = 30 px; the table, seen from above, would cover the view.
        assert!(top.contains("<circle cx=\"60\" cy=\"30\" r=\"5\"/>"), "{top}");
        assert!(top.contains("ball &lt;1&gt;") && !top.contains("table"), "{top}");
        let mut front = String::new();
        draw(&obstacles, &view((0, 2)), &mut front);
        // Below z = -0.1 m: pixel rows from 60 down to the view's bottom.
        assert!(
            front.contains("<polygon points=\"100,60 100,100 0,100 0,60\"/>"),
            "{front}"
        );
        let mut none = String::new();
        draw(&[], &view((0, 1)), &mut none);
        assert!(none.is_empty());
    }

    #[test]
    fn a_cuboid_has_its_corners_at_the_half_extents() {
        let identity = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let Shape::Hull(corners) = Shape::cuboid([1.0, 2.0, 3.0], [0.1, 0.2, 0.3], identity) else {
            unreachable!("a cuboid is a hull");
        };
        assert_eq!(corners.len(), 8);
        assert!(corners.contains(&[0.9, 1.8, 2.7]));
        assert!(corners.contains(&[1.1, 2.2, 3.3]));
    }

    #[test]
    fn a_cylinder_rim_keeps_its_radius() {
        let Shape::Hull(points) = Shape::cylinder([0.0; 3], [0.0, 0.0, 1.0], 0.5) else {
            unreachable!("a cylinder is a hull");
        };
        for p in points {
            assert!((p[0].hypot(p[1]) - 0.5).abs() < 1e-12);
        }
    }
}
