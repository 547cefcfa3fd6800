//! Paths built from their specs: geometry, derivatives, joints, placement and refusals.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use nalgebra::Vector2;

use super::*;
use std::f64::consts::TAU;

fn path(spec: &PathSpec) -> Path {
    match spec.build("path") {
        Ok(p) => p,
        Err(e) => panic!("{spec:?} refused: {e}"),
    }
}

/// Derivative at s of `f` by the fourth-order central difference with step `h`.
fn derivative(h: f64, s: f64, f: impl Fn(f64) -> Vector2<f64>) -> Vector2<f64> {
    (-f(s + 2.0 * h) + f(s + h) * 8.0 - f(s - h) * 8.0 + f(s - 2.0 * h)) / (12.0 * h)
}

fn second_derivative(h: f64, s: f64, f: impl Fn(f64) -> Vector2<f64>) -> Vector2<f64> {
    (-f(s + 2.0 * h) + f(s + h) * 16.0 - f(s) * 30.0 + f(s - h) * 16.0 - f(s - 2.0 * h)) / (12.0 * h * h)
}

/// |f'| = 1, f' = FD of f, f'' = FD of f' and second FD of f, at points `3 h` away from the
/// ends and the joints (where f'' jumps).
fn check_derivatives(name: &str, p: &Path, h: f64) {
    let length = p.length();
    let samples = 400;
    let mut checked = 0;
    for k in 0..=samples {
        let s = length * k as f64 / samples as f64;
        let near_joint = p.joints().iter().any(|&j| (s - j).abs() < 3.0 * h);
        if s < 3.0 * h || s > length - 3.0 * h || near_joint {
            continue;
        }
        checked += 1;
        let point = p.at(s);
        let scale = point.curvature.norm().max(1.0 / length);
        assert!(
            (point.tangent.norm() - 1.0).abs() < 1e-14,
            "{name}: |f'({s})| = {}",
            point.tangent.norm()
        );
        let df = derivative(h, s, |s| p.at(s).position);
        assert!(
            (df - point.tangent).norm() < 1e-8,
            "{name}: f'({s}) = {} but FD of f gives {df}",
            point.tangent
        );
        let ddf = derivative(h, s, |s| p.at(s).tangent);
        assert!(
            (ddf - point.curvature).norm() < 1e-7 * scale,
            "{name}: f''({s}) = {} but FD of f' gives {ddf}",
            point.curvature
        );
        let ddf2 = second_derivative(h, s, |s| p.at(s).position);
        assert!(
            (ddf2 - point.curvature).norm() < 1e-5 * scale,
            "{name}: f''({s}) = {} but the second FD of f gives {ddf2}",
            point.curvature
        );
        assert!(point.curvature.dot(&point.tangent).abs() < 1e-12 * scale);
    }
    assert!(checked > samples / 2, "{name}: only {checked} points checked");
}

/// Position and tangent are continuous at every joint.
fn check_joints(name: &str, p: &Path) {
    for &s in p.joints() {
        let (left, right) = (p.at_left(s), p.at(s));
        let jumps = [left.position - right.position, left.tangent - right.tangent].map(|d| d.norm());
        assert!(
            jumps[0] < 1e-12 && jumps[1] < 1e-9,
            "{name}: f and f' jump by {jumps:?} at s = {s}"
        );
    }
}

fn line(start: [f64; 2], end: [f64; 2]) -> PathSpec {
    PathSpec::Line { start, end }
}

/// An arc from the polar angle `start` about `center` through `sweep` (rad).
fn arc(center: [f64; 2], radius: f64, start: f64, sweep: f64) -> PathSpec {
    PathSpec::Arc {
        center,
        radius,
        start_angle: start,
        sweep,
    }
}

/// `turns` turns of a circle from the polar angle `start` about `center`.
fn circle(center: [f64; 2], radius: f64, start: f64, direction: Direction, turns: f64) -> PathSpec {
    PathSpec::Circle {
        center,
        radius,
        start_angle: start,
        direction,
        turns,
    }
}

/// The one segment of a line or an arc spec, to build chains with the same constructors.
fn piece(spec: PathSpec) -> Segment {
    let mut segments = spec.segments("path").unwrap();
    assert_eq!(segments.len(), 1, "{spec:?}");
    segments.remove(0)
}

fn rounded_rectangle(width: f64, height: f64, corner_radius: f64, direction: Direction) -> PathSpec {
    PathSpec::RoundedRectangle {
        center: [0.25, 0.0],
        width,
        height,
        corner_radius,
        direction,
    }
}

fn chain(segments: Vec<Segment>) -> PathSpec {
    PathSpec::Chain { segments }
}

fn rectangle(direction: Direction) -> PathSpec {
    PathSpec::RoundedRectangle {
        center: [0.25, 0.05],
        width: 0.08,
        height: 0.05,
        corner_radius: 0.01,
        direction,
    }
}

fn tangent_chain() -> PathSpec {
    chain(vec![
        piece(line([0.2, 0.0], [0.3, 0.0])),
        piece(arc([0.3, 0.05], 0.05, -PI / 2.0, PI)),
        piece(line([0.3, 0.1], [0.2, 0.1])),
        piece(arc([0.2, 0.13], 0.03, -PI / 2.0, -PI / 2.0)),
    ])
}

#[test]
fn circles_have_unit_tangents_and_curvature_matching_finite_differences() {
    let paper = path(&PathSpec::paper_circle());
    check_derivatives("paper circle", &paper, 5e-5);
    assert!((paper.length() - TAU * 0.005).abs() < 1e-15);
    let start = paper.at(0.0);
    assert!((start.position - Vector2::new(0.255, 0.0)).norm() < 1e-15);
    assert!(
        (start.tangent - Vector2::new(0.0, 1.0)).norm() < 1e-15,
        "ccw starts upwards"
    );
    assert!(paper.is_closed());

    let cw = path(&circle([0.1, -0.2], 0.04, 1.0, Direction::Cw, 2.5));
    check_derivatives("clockwise circle, 2.5 turns", &cw, 4e-4);
    assert!((cw.length() - 2.5 * TAU * 0.04).abs() < 1e-14);
    let start = cw.at(0.0);
    assert!((start.tangent - Vector2::new(1.0_f64.sin(), -(1.0_f64.cos()))).norm() < 1e-15);
    // Half a turn more than two: the end is opposite the start.
    let end = cw.at(cw.length());
    let opposite = Vector2::new(0.1, -0.2) * 2.0 - start.position;
    assert!((end.position - opposite).norm() < 1e-12);
    assert!(!cw.is_closed());
    let three = path(&circle([0.1, -0.2], 0.04, 1.0, Direction::Ccw, 3.0));
    check_derivatives("three turns", &three, 4e-4);
    assert!(three.is_closed());
}

#[test]
fn arcs_and_lines_have_unit_tangents_and_curvature_matching_finite_differences() {
    for sweep in [2.0, -4.0] {
        let arc = path(&arc([0.2, 0.1], 0.03, -0.5, sweep));
        check_derivatives(&format!("arc sweep {sweep}"), &arc, 3e-4);
        assert!((arc.length() - 0.03 * sweep.abs()).abs() < 1e-15);
        let end = arc.at(arc.length()).position;
        let want = Vector2::new(0.2, 0.1) + Vector2::new((sweep - 0.5).cos(), (sweep - 0.5).sin()) * 0.03;
        assert!((end - want).norm() < 1e-15);
    }
    let line = path(&line([0.1, 0.2], [0.3, -0.1]));
    check_derivatives("line", &line, 1e-3);
    assert!((line.length() - 0.2_f64.hypot(0.3)).abs() < 1e-15);
    assert!((line.at(line.length()).position - Vector2::new(0.3, -0.1)).norm() < 1e-15);
    assert_eq!(line.at(0.1).curvature, Vector2::zeros());
    // Outside [0, L] the ends are held.
    assert_eq!(line.at(-1.0), line.at(0.0));
    assert_eq!(line.at(10.0), line.at(line.length()));
}

#[test]
fn chains_have_unit_tangents_and_curvature_matching_finite_differences() {
    let chain = path(&tangent_chain());
    check_derivatives("chain", &chain, 1e-4);
    check_joints("chain", &chain);
    assert_eq!(chain.joints().len(), 3);
    let want = 0.1 + PI * 0.05 + 0.1 + PI / 2.0 * 0.03;
    assert!((chain.length() - want).abs() < 1e-14);
    // The end of the last arc: a quarter turn clockwise from the bottom of its circle.
    let end = chain.at(chain.length());
    assert!((end.position - Vector2::new(0.17, 0.13)).norm() < 1e-14);
    assert!((end.tangent - Vector2::new(0.0, 1.0)).norm() < 1e-14);
}

#[test]
fn rounded_rectangles_have_unit_tangents_and_curvature_matching_finite_differences() {
    for direction in [Direction::Ccw, Direction::Cw] {
        let name = format!("rounded rectangle {direction:?}");
        let p = path(&rectangle(direction));
        check_derivatives(&name, &p, 1e-4);
        check_joints(&name, &p);
        assert!(p.is_closed(), "{name} is not closed");
        let want = 2.0 * (0.08 + 0.05) - 8.0 * 0.01 + TAU * 0.01;
        assert!((p.length() - want).abs() < 1e-14, "{name}: length {}", p.length());
        let start = p.at(0.0);
        assert!((start.position - Vector2::new(0.25, 0.025)).norm() < 1e-15);
        let sense = direction.sign();
        assert!((start.tangent - Vector2::new(sense, 0.0)).norm() < 1e-15);
        // The enclosed area by the shoelace formula has the sign of the sense of travel.
        let n = 4000;
        let area: f64 = (0..n)
            .map(|k| {
                let a = p.at(p.length() * k as f64 / n as f64).position;
                let b = p.at(p.length() * (k + 1) as f64 / n as f64).position;
                a.perp(&b) / 2.0
            })
            .sum();
        let want_area = 0.08 * 0.05 - (4.0 - PI) * 0.01 * 0.01;
        assert!(
            (area - sense * want_area).abs() < 1e-3 * want_area,
            "{name}: area {area}, want {}",
            sense * want_area
        );
    }
}

#[test]
fn a_reversed_path_is_the_same_curve_travelled_backwards() {
    let specs = [
        PathSpec::paper_circle(),
        tangent_chain(),
        rectangle(Direction::Cw),
        arc([0.2, 0.05], 0.01, 0.3, -2.5),
    ];
    for spec in specs {
        let p = path(&spec);
        let r = p.reversed();
        let l = p.length();
        assert_eq!(r.length(), l);
        let joints: Vec<f64> = p.joints().iter().rev().map(|j| l - j).collect();
        assert_eq!(r.joints().len(), joints.len());
        for (a, b) in r.joints().iter().zip(&joints) {
            assert!((a - b).abs() < 1e-15, "{spec:?}: joint {a} against {b}");
        }
        for k in 0..=200 {
            let s = l * k as f64 / 200.0;
            // Away from the joints, where the sides differ in curvature.
            if p.joints().iter().any(|&j| (s - j).abs() < 1e-9) {
                continue;
            }
            let (f, g) = (p.at(s), r.at(l - s));
            assert!((f.position - g.position).norm() < 1e-12, "{spec:?} at {s}");
            assert!((f.tangent + g.tangent).norm() < 1e-9, "{spec:?} at {s}");
            assert!(
                (f.curvature - g.curvature).norm() < 1e-9 * (1.0 + f.curvature.norm()),
                "{spec:?} at {s}"
            );
        }
        // Reversing twice gives the path back.
        let rr = r.reversed();
        for k in 0..=20 {
            let s = l * k as f64 / 20.0;
            assert!((rr.at(s).position - p.at(s).position).norm() < 1e-12);
        }
    }
}

#[test]
fn a_chain_with_a_corner_is_refused() {
    let spec = chain(vec![
        piece(line([0.2, 0.0], [0.3, 0.0])),
        piece(line([0.3, 0.0], [0.3, 0.1])),
    ]);
    let err = spec.build("path").expect_err("a corner");
    let message = err.to_string();
    assert!(message.contains("path.segments[1]"), "{message}");
    assert!(message.contains("tangent"), "{message}");
    // An arc that meets the line but turns the wrong way is a corner too.
    let spec = chain(vec![
        piece(line([0.2, 0.0], [0.3, 0.0])),
        piece(arc([0.3, 0.05], 0.05, -PI / 2.0, -PI)),
    ]);
    let message = spec.build("path").expect_err("reversed").to_string();
    assert!(message.contains("path.segments[1]"), "{message}");
}

#[test]
fn a_chain_with_a_gap_is_refused() {
    let spec = chain(vec![
        piece(line([0.2, 0.0], [0.3, 0.0])),
        piece(line([0.3001, 0.0], [0.4, 0.0])),
    ]);
    let message = spec.build("path").expect_err("a gap").to_string();
    assert!(message.contains("path.segments[1].start"), "{message}");
    assert!(message.contains("gap"), "{message}");
    let empty = PathSpec::Chain { segments: vec![] };
    let message = empty.build("path").expect_err("empty").to_string();
    assert!(message.contains("path.segments"), "{message}");
}

#[test]
fn degenerate_pieces_are_refused_naming_the_field() {
    let cases = [
        (circle([0.25, 0.0], 0.0, 0.0, Direction::Ccw, 1.0), "path.radius"),
        (circle([0.25, 0.0], 0.01, 0.0, Direction::Ccw, 0.0), "path.turns"),
        (arc([0.25, 0.0], 0.01, f64::NAN, 1.0), "path.start_angle"),
        (arc([0.25, 0.0], 0.01, 0.0, 0.0), "path.sweep"),
        (line([0.2, 0.0], [0.2, 0.0]), "path.end"),
        (line([0.2, f64::INFINITY], [0.2, 0.0]), "path.start[1]"),
        (
            rounded_rectangle(0.04, 0.02, 0.011, Direction::Ccw),
            "path.corner_radius",
        ),
    ];
    for (spec, field) in cases {
        let message = spec.build("path").expect_err(field).to_string();
        assert!(message.starts_with(field), "{field}: {message}");
    }
}

#[test]
fn nearest_and_farthest_points_bound_every_point_of_the_path() {
    let specs = [
        PathSpec::paper_circle(),
        circle([-0.1, 0.2], 0.05, 2.0, Direction::Cw, 0.3),
        arc([0.2, 0.1], 0.03, -0.5, 2.0),
        line([-0.3, 0.05], [0.3, 0.07]),
        line([0.1, 0.05], [0.3, 0.07]),
        tangent_chain(),
        rectangle(Direction::Ccw),
        rectangle(Direction::Cw),
    ];
    for spec in specs {
        let p = path(&spec);
        let [(s_near, near), (s_far, far)] = p.nearest_and_farthest_from_origin();
        assert!((p.at(s_near).position - near).norm() < 1e-15);
        assert!((p.at(s_far).position - far).norm() < 1e-15);
        let n = 20_000;
        let (mut lo, mut hi) = (f64::INFINITY, 0.0_f64);
        for k in 0..=n {
            let d = p.at(p.length() * k as f64 / n as f64).position.norm();
            assert!(d >= near.norm() - 1e-15 && d <= far.norm() + 1e-15, "{spec:?}");
            lo = lo.min(d);
            hi = hi.max(d);
        }
        // The sampled extremes are close to the exact ones.
        assert!(lo - near.norm() < 1e-6 && far.norm() - hi < 1e-6, "{spec:?}");
    }
}

#[test]
fn a_placed_path_has_its_reference_point_at_the_placement_and_its_length() {
    // A moved circle is centred at the placement, whatever the rotation.
    let circle = PathSpec::paper_circle();
    for angle in [0.0, 0.7, -2.0] {
        let placed = circle.placed([-0.1, 0.3], angle).unwrap();
        let PathSpec::Circle { center, radius, .. } = placed else {
            panic!("a circle stays a circle: {placed:?}");
        };
        assert!((center[0] + 0.1).abs() < 1e-15 && (center[1] - 0.3).abs() < 1e-15);
        assert_eq!(radius, 0.005);
        let p = path(&placed);
        assert!((p.length() - path(&circle).length()).abs() < 1e-15);
        // The start point turned with the path: at `angle` from the centre.
        let start = p.at(0.0).position;
        let want = Vector2::new(-0.1 + 0.005 * angle.cos(), 0.3 + 0.005 * angle.sin());
        assert!((start - want).norm() < 1e-15, "{start} vs {want}");
    }
    // Every kind: the bounding box of the unrotated placement is centred at the placement,
    // the length is kept, every point is the rotated and moved point of the original.
    let specs = [
        arc([0.2, 0.1], 0.03, -0.5, 2.0),
        line([0.1, 0.05], [0.3, 0.07]),
        tangent_chain(),
        rectangle(Direction::Cw),
    ];
    for spec in specs {
        let original = path(&spec);
        let reference = Vector2::from(spec.reference_point("path").unwrap());
        let moved = spec.placed([0.05, -0.12], 0.0).unwrap();
        let centre = Vector2::from(moved.reference_point("path").unwrap());
        assert!(
            (centre - Vector2::new(0.05, -0.12)).norm() < 1e-15,
            "{spec:?}: {centre}"
        );
        for angle in [0.0, 0.4, 3.0] {
            let placed = path(&spec.placed([0.05, -0.12], angle).unwrap());
            assert!((placed.length() - original.length()).abs() < 1e-14, "{spec:?}");
            let rotation = nalgebra::Rotation2::new(angle);
            for k in 0..=50 {
                let s = original.length() * k as f64 / 50.0;
                let want = Vector2::new(0.05, -0.12) + rotation * (original.at(s).position - reference);
                let got = placed.at(s);
                assert!((got.position - want).norm() < 1e-14, "{spec:?} at s = {s}");
                assert!((got.tangent - rotation * original.at(s).tangent).norm() < 1e-12);
            }
        }
    }
}

#[test]
fn a_placement_by_a_full_turn_about_the_reference_point_is_the_identity() {
    for spec in [
        PathSpec::paper_circle(),
        tangent_chain(),
        rectangle(Direction::Ccw),
    ] {
        let reference = spec.reference_point("path").unwrap();
        let original = path(&spec);
        let turned = path(&spec.placed(reference, TAU).unwrap());
        assert!((turned.length() - original.length()).abs() < 1e-14);
        for k in 0..=100 {
            let s = original.length() * k as f64 / 100.0;
            let (a, b) = (original.at(s), turned.at(s));
            assert!((a.position - b.position).norm() < 1e-14, "{spec:?} at s = {s}");
            assert!((a.tangent - b.tangent).norm() < 1e-12, "{spec:?} at s = {s}");
            assert!((a.curvature - b.curvature).norm() < 1e-9 * a.curvature.norm().max(1.0));
        }
    }
}

#[test]
fn the_bounding_box_holds_every_point_and_touches_the_extremes() {
    for spec in [
        PathSpec::paper_circle(),
        arc([0.2, 0.1], 0.03, -0.5, 2.0),
        tangent_chain(),
        rectangle(Direction::Cw),
    ] {
        let p = path(&spec);
        let (lo, hi) = p.bounding_box();
        let n = 20_000;
        let (mut slo, mut shi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for k in 0..=n {
            let q = p.at(p.length() * k as f64 / n as f64).position;
            for (axis, v) in [q.x, q.y].into_iter().enumerate() {
                assert!(v >= lo[axis] - 1e-15 && v <= hi[axis] + 1e-15, "{spec:?}");
                slo[axis] = slo[axis].min(v);
                shi[axis] = shi[axis].max(v);
            }
        }
        for axis in 0..2 {
            assert!(
                slo[axis] - lo[axis] < 1e-6 && hi[axis] - shi[axis] < 1e-6,
                "{spec:?}"
            );
        }
    }
    let (lo, hi) = path(&PathSpec::paper_circle()).bounding_box();
    assert!((lo[0] - 0.245).abs() < 1e-15 && (hi[1] - 0.005).abs() < 1e-15);
}

#[test]
fn a_placement_that_is_not_finite_is_refused_naming_the_field() {
    let circle = PathSpec::paper_circle();
    for (at, angle, field) in [
        ([f64::NAN, 0.0], 0.0, "placement.x"),
        ([0.0, f64::INFINITY], 0.0, "placement.y"),
        ([0.0, 0.0], f64::NAN, "placement.angle"),
    ] {
        let message = circle.placed(at, angle).expect_err(field).to_string();
        assert!(message.starts_with(field), "{field}: {message}");
    }
}

#[test]
fn a_corner_radius_of_half_the_shorter_side_is_accepted() {
    // A stadium (straight sides only along x) and a circle made of four quarter arcs.
    for (width, height, r) in [(0.08, 0.02, 0.01), (0.02, 0.06, 0.01), (0.04, 0.04, 0.02)] {
        for direction in [Direction::Ccw, Direction::Cw] {
            let spec = rounded_rectangle(width, height, r, direction);
            let name = format!("{width} x {height}, r = {r}, {direction:?}");
            let p = spec.build("path").unwrap_or_else(|e| panic!("{name}: {e}"));
            check_derivatives(&name, &p, 1e-4);
            check_joints(&name, &p);
            assert!(p.is_closed(), "{name}");
            let want = 2.0 * (width + height) - 8.0 * r + TAU * r;
            assert!((p.length() - want).abs() < 1e-14, "{name}: length {}", p.length());
        }
    }
}
