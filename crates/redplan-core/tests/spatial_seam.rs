//! 3D seams: unit tangents that are the derivative of the position, curvature vectors that are the
//! derivative of the tangent (finite differences), continuity where pieces meet, and refusals that
//! name the field.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::f64::consts::{FRAC_1_SQRT_2, PI};

use nalgebra::Vector3;
use redplan_core::Error;
use redplan_core::spatial::{Seam3, SeamPiece3, SeamSpec3};

/// A tilted circle, an arc with negative sweep and a chain line - arc - line - arc in a tilted
/// plane, each tangent-continuous.
fn seams() -> Vec<(&'static str, Seam3)> {
    let n = Vector3::new(1.0, 2.0, 2.0) / 3.0;
    let u = Vector3::new(2.0, -1.0, 0.0) / 5f64.sqrt();
    let w = n.cross(&u);
    let c = Vector3::new(0.4, -0.1, 0.3);
    let r = 0.05;
    // Line along w ending at c + r u, then a half turn about n, then a line back along -w, then a
    // quarter turn of another radius about -n (turning the other way).
    let p0 = c + u * r - w * 0.2;
    let p1 = c + u * r;
    let p2 = c - u * r;
    let p3 = p2 - w * 0.1;
    let r2 = 0.03;
    let c2 = p3 - u * r2;
    let arr = |v: Vector3<f64>| [v.x, v.y, v.z];
    let chain = SeamSpec3::Chain {
        pieces: vec![
            SeamPiece3::Line {
                start: arr(p0),
                end: arr(p1),
            },
            SeamPiece3::Arc {
                center: arr(c),
                normal: arr(n),
                radius: r,
                start_direction: arr(u),
                sweep: PI,
            },
            SeamPiece3::Line {
                start: arr(p2),
                end: arr(p3),
            },
            SeamPiece3::Arc {
                center: arr(c2),
                normal: arr(n),
                radius: r2,
                start_direction: arr(u),
                sweep: -PI / 2.0,
            },
        ],
    };
    let circle = SeamSpec3::Circle {
        center: [0.5, 0.0, 0.4],
        normal: [0.0, FRAC_1_SQRT_2, FRAC_1_SQRT_2],
        radius: 0.1,
        start_direction: [1.0, 0.0, 0.0],
    };
    let arc = SeamSpec3::Arc {
        center: [0.5, 0.1, 0.2],
        normal: [0.0, 0.0, -1.0],
        radius: 0.2,
        start_direction: [0.0, 1.0, 0.0],
        sweep: -2.0,
    };
    let line = SeamSpec3::Line {
        start: [0.4, -0.15, 0.2],
        end: [0.4, 0.15, 0.25],
    };
    vec![
        ("chain", Seam3::from_spec(&chain, "seam").unwrap()),
        ("circle", Seam3::from_spec(&circle, "seam").unwrap()),
        ("arc", Seam3::from_spec(&arc, "seam").unwrap()),
        ("line", Seam3::from_spec(&line, "seam").unwrap()),
    ]
}

#[test]
fn lengths_are_the_arc_lengths() {
    let seams = seams();
    let expect = [
        0.2 + PI * 0.05 + 0.1 + PI / 2.0 * 0.03,
        2.0 * PI * 0.1,
        0.4,
        (0.3f64.powi(2) + 0.05f64.powi(2)).sqrt(),
    ];
    for ((name, seam), l) in seams.iter().zip(expect) {
        assert!(
            (seam.length() - l).abs() < 1e-14,
            "{name}: {} vs {l}",
            seam.length()
        );
        // The polyline through many points has the same length.
        let k = 20000;
        let poly: f64 = (0..k)
            .map(|i| {
                let a = seam.at(seam.length() * i as f64 / k as f64).position;
                let b = seam.at(seam.length() * (i + 1) as f64 / k as f64).position;
                (b - a).norm()
            })
            .sum();
        assert!((poly - l).abs() < 1e-8, "{name}: polyline {poly} vs {l}");
    }
    assert!(seams[1].1.is_closed());
    assert!(!seams[0].1.is_closed());
    assert_eq!(seams[0].1.joints().len(), 3);
}

#[test]
fn tangent_and_curvature_are_the_derivatives() {
    let h = 1e-6;
    for (name, seam) in seams() {
        let l = seam.length();
        let mut worst_t = 0.0f64;
        let mut worst_k = 0.0f64;
        for i in 0..400 {
            let s = h + (l - 2.0 * h) * (i as f64 + 0.5) / 400.0;
            if seam.joints().iter().any(|&j| (s - j).abs() < 2.0 * h) {
                continue;
            }
            let p = seam.at(s);
            assert!(
                (p.tangent.norm() - 1.0).abs() < 1e-14,
                "{name}: |f'| = {}",
                p.tangent.norm()
            );
            assert!(
                p.tangent.dot(&p.curvature).abs() < 1e-12,
                "{name}: f'' not normal"
            );
            let fd_t = (seam.at(s + h).position - seam.at(s - h).position) / (2.0 * h);
            let fd_k = (seam.at(s + h).tangent - seam.at(s - h).tangent) / (2.0 * h);
            worst_t = worst_t.max((fd_t - p.tangent).norm());
            worst_k = worst_k.max((fd_k - p.curvature).norm());
        }
        common::assert_errors_below(name, &[("f' vs FD", worst_t, 1e-8), ("f'' vs FD", worst_k, 1e-6)]);
    }
}

#[test]
fn chains_are_continuous_with_continuous_tangents_at_the_joints() {
    let (_, chain) = &seams()[0];
    let eps = 1e-12;
    for &j in chain.joints() {
        let before = chain.at(j - eps);
        let after = chain.at(j + eps);
        assert!(
            (before.position - after.position).norm() < 1e-11,
            "gap at s = {j}"
        );
        assert!(
            (before.tangent - after.tangent).norm() < 1e-9,
            "tangent jump at s = {j}"
        );
    }
    // The curvature of the circle points to the centre with length 1/r.
    let (_, circle) = &seams()[1];
    let p = circle.at(0.123);
    let centre = Vector3::new(0.5, 0.0, 0.4);
    let to_centre = centre - p.position;
    assert!((p.curvature - to_centre / 0.1f64.powi(2)).norm() < 1e-12);
    // It turns counter-clockwise about its normal.
    let n = Vector3::new(0.0, FRAC_1_SQRT_2, FRAC_1_SQRT_2);
    assert!((p.position - centre).cross(&p.tangent).dot(&n) > 0.0);
}

fn field_of(spec: &SeamSpec3) -> (String, String) {
    match Seam3::from_spec(spec, "seam") {
        Err(Error::InvalidParameter { field, reason, .. }) => (field, reason),
        other => panic!("expected a refusal, got {other:?}"),
    }
}

#[test]
fn refusals_name_the_field() {
    let circle = |normal: [f64; 3], radius: f64, start: [f64; 3]| SeamSpec3::Circle {
        center: [0.0; 3],
        normal,
        radius,
        start_direction: start,
    };
    assert_eq!(
        field_of(&circle([0.0, 0.0, 1.0], 0.0, [1.0, 0.0, 0.0])).0,
        "seam.radius"
    );
    assert_eq!(
        field_of(&circle([0.0, 0.0, 1.0], -1.0, [1.0, 0.0, 0.0])).0,
        "seam.radius"
    );
    let (f, r) = field_of(&circle([0.0, 0.0, 0.0], 0.1, [1.0, 0.0, 0.0]));
    assert_eq!(f, "seam.normal");
    assert!(r.contains("zero"), "{r}");
    let (f, r) = field_of(&circle([0.0, 0.0, 2.0], 0.1, [1.0, 0.0, 0.0]));
    assert_eq!(f, "seam.normal");
    assert!(r.contains("unit"), "{r}");
    let (f, r) = field_of(&circle([0.0, 0.0, 1.0], 0.1, [0.6, 0.0, 0.8]));
    assert_eq!(f, "seam.start_direction");
    assert!(r.contains("perpendicular"), "{r}");
    assert_eq!(
        field_of(&circle([0.0, f64::NAN, 1.0], 0.1, [1.0, 0.0, 0.0])).0,
        "seam.normal[1]"
    );
    let line = SeamSpec3::Line {
        start: [1.0, 2.0, 3.0],
        end: [1.0, 2.0, 3.0],
    };
    assert_eq!(field_of(&line).0, "seam.end");
    let arc = SeamSpec3::Arc {
        center: [0.0; 3],
        normal: [0.0, 0.0, 1.0],
        radius: 0.1,
        start_direction: [1.0, 0.0, 0.0],
        sweep: 0.0,
    };
    assert_eq!(field_of(&arc).0, "seam.sweep");
    // Pieces that do not meet, and pieces that meet with a corner.
    let line = |start: [f64; 3], end: [f64; 3]| SeamPiece3::Line { start, end };
    let chain = |pieces: Vec<SeamPiece3>| SeamSpec3::Chain { pieces };
    let gap = [[1.0, 0.001, 0.0], [2.0, 0.0, 0.0]];
    let corner = [[1.0, 0.0, 0.0], [1.0, 1.0, 0.0]];
    for ([start, end], reason) in [
        (gap, "does not start where piece 0 ends"),
        (corner, "tangent jumps"),
    ] {
        let (f, r) = field_of(&chain(vec![line([0.0; 3], [1.0, 0.0, 0.0]), line(start, end)]));
        assert_eq!(f, "seam.pieces[1]");
        assert!(r.contains(reason), "{r}");
    }
    // An arc entered against its direction of travel is a corner too.
    let reverse = chain(vec![
        line([0.0, -1.0, 0.0], [1.0, 0.0, 0.0]),
        SeamPiece3::Arc {
            center: [0.0; 3],
            normal: [0.0, 0.0, 1.0],
            radius: 1.0,
            start_direction: [1.0, 0.0, 0.0],
            sweep: -1.0,
        },
    ]);
    assert_eq!(field_of(&reverse).0, "seam.pieces[1]");
    assert_eq!(field_of(&SeamSpec3::Chain { pieces: vec![] }).0, "seam.pieces");
}

/// A seam written in TOML (the scenario format) parses into the same spec.
#[test]
fn specs_deserialize_from_toml() {
    let text = r#"
kind = "chain"
[[pieces]]
kind = "line"
start = [0.0, 0.0, 0.0]
end = [0.1, 0.0, 0.0]
[[pieces]]
kind = "arc"
center = [0.1, 0.05, 0.0]
normal = [0.0, 0.0, 1.0]
radius = 0.05
start_direction = [0.0, -1.0, 0.0]
sweep = 3.141592653589793
"#;
    let spec: SeamSpec3 = toml::from_str(text).unwrap();
    let seam = Seam3::from_spec(&spec, "seam").unwrap();
    assert!((seam.length() - (0.1 + 0.05 * PI)).abs() < 1e-14);
    let bad: Result<SeamSpec3, _> =
        toml::from_str("kind = \"line\"\nstart = [0,0,0]\nend = [1,0,0]\ncolour = 1\n");
    assert!(bad.is_err());
}
