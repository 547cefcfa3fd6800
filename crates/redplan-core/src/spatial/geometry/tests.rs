#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use super::*;
use crate::spatial::ChainSpec;
use crate::spatial::arm_spec::BUILTIN_MODELS;

const INERTIAL: &str = r#"<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>"#;

/// A base with a box, a link `a` turning about z with a capsule along its x axis from 0 to
/// 0.5 m, a fixed child `a_tip` with a smaller ball at x = 0.5, and a link `b` after `a` (about z at
/// x = 0.5) carrying the geometry `b_geometry`.
fn two_link(b_geometry: &str) -> String {
    format!(
        r#"<robot name="r">
<link name="base">{INERTIAL}<collision><origin xyz="0 0 -0.1"/><geometry><box size="0.2 0.2 0.1"/></geometry></collision></link>
<link name="a">{INERTIAL}<collision><origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/><geometry><capsule radius="0.05" length="0.5"/></geometry></collision></link>
<link name="a_tip"><collision><geometry><sphere radius="0.04"/></geometry></collision></link>
<link name="b">{INERTIAL}{b_geometry}</link>
<joint name="ja" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
<joint name="tip" type="fixed"><origin xyz="0.5 0 0"/><parent link="a"/><child link="a_tip"/></joint>
<joint name="jb" type="revolute"><origin xyz="0.5 0 0"/><parent link="a"/><child link="b"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
</robot>"#
    )
}

/// A shipped model's chain as the examples take it (the Panda's fingers locked at 0.02 m).
fn shipped(model: &str) -> SpatialArm {
    let text = BUILTIN_MODELS.iter().find(|(n, _)| *n == model).unwrap().1;
    let mut spec = if model == "ur5" {
        ChainSpec::new("base_link", "tool0")
    } else {
        ChainSpec::new("panda_link0", "panda_hand_tcp")
    };
    if model == "panda" {
        spec.locked.insert("panda_finger_joint1".into(), 0.02);
    }
    SpatialArm::from_urdf_str(text, model, &spec).unwrap()
}

/// Uniform numbers in [0, 1) from a fixed seed.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn arm_of(text: &str) -> SpatialArm {
    SpatialArm::from_urdf_str(text, "arm.urdf", &ChainSpec::new("base", "b")).unwrap()
}

fn sphere_at(name: &str, radius: f64, at: [f64; 3]) -> WorldShape {
    WorldShape {
        name: name.to_string(),
        shape: Shape::Sphere { radius },
        pose: Isometry3::translation(at[0], at[1], at[2]),
    }
}

const B_CYLINDER: &str = r#"<collision><origin xyz="0.1 0 0"/><geometry><cylinder radius="0.04" length="0.3"/></geometry></collision>"#;

#[test]
fn the_distance_from_a_link_capsule_to_a_sphere_is_the_hand_computed_one() {
    let arm = arm_of(&two_link(B_CYLINDER));
    let geometry = ArmGeometry::new(&arm, &[], &[], "collision.exclude").unwrap();
    // At q1 = pi/2 the capsule's segment runs from the origin to (0, 0.5, 0). The ball of
    // radius 0.1 at (0.3, 0.6, 0.2) is nearest to its end (0, 0.5, 0): sqrt(0.14) - 0.05 - 0.1.
    // Body 1 (a) also carries a_tip's ball (radius 0.04 at (0, 0.5, 0)), farther; body 2 (b)
    // turns about (0, 0.5) with q2 = pi/2 and puts its cylinder along -x from there (its
    // centre at (-0.1, 0.5, 0)), farther still.
    let obstacles =
        Obstacles::new(&[sphere_at("ball", 0.1, [0.3, 0.6, 0.2])], "collision.obstacles").unwrap();
    let q = [std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2];
    let frames = ArmGeometry::frames(&arm, &q).unwrap();
    let closest = geometry
        .closest_obstacle(&frames, &obstacles, f64::INFINITY)
        .unwrap();
    let want = 0.14f64.sqrt() - 0.05 - 0.1;
    assert!((closest.distance - want).abs() < 1e-12, "{closest:?} vs {want}");
    assert_eq!(geometry.pair_names(&closest, &obstacles), ["a", "ball"]);
    // The a_tip ball lumped onto body 1 (sqrt(0.14) - 0.04 - 0.1) is farther than the capsule.
    let all = geometry.all_distances(&frames, &obstacles);
    // The base, a and b to the ball, then the one self pair (base, b).
    assert_eq!(all.len(), 4);
    assert!((all[1].distance - want).abs() < 1e-12);
    // The shapes where they are: the capsule's centre at (0, 0.25, 0), its axis along y.
    let placed = geometry.placed_shapes(&frames);
    assert_eq!(placed.len(), 4);
    let capsule = &placed[1];
    assert_eq!(
        (capsule.body, capsule.label.as_str()),
        (1, "link 'a' <collision> 1")
    );
    assert!((capsule.pose.translation.vector - Vector3::new(0.0, 0.25, 0.0)).norm() < 1e-12);
    assert!((capsule.pose.rotation * Vector3::z() - Vector3::y()).norm() < 1e-12);
    // A cutoff below the distance: a lower bound at least the cutoff, never above the truth.
    let bounded = geometry.closest_obstacle(&frames, &obstacles, 0.05).unwrap();
    assert!(
        bounded.distance >= 0.05 - 1e-12 && bounded.distance <= want + 1e-12,
        "{bounded:?}"
    );
}

#[test]
fn self_distance_skips_parent_and_child_and_the_excluded_pairs() {
    // b's ball hangs below the base's box at q = 0; the base (body 0) and b (body 2) are the
    // one non-adjacent pair.
    let ball =
        r#"<collision><origin xyz="-0.5 0 -0.25"/><geometry><sphere radius="0.05"/></geometry></collision>"#;
    let arm = arm_of(&two_link(ball));
    let geometry = ArmGeometry::new(&arm, &[], &[], "collision.exclude").unwrap();
    assert_eq!(geometry.self_pairs(), &[(0, 2)]);
    let frames = ArmGeometry::frames(&arm, &[0.0, 0.0]).unwrap();
    let closest = geometry.closest_self(&frames, f64::INFINITY).unwrap();
    // The ball's centre at (0, 0, -0.25), the box spans z in [-0.15, -0.05]: 0.1 - 0.05.
    assert!((closest.distance - 0.05).abs() < 1e-9, "{closest:?}");
    assert_eq!((closest.body, closest.other), (0, Other::Body(2)));
    // Excluded by a lumped link's name or a chain link's.
    for pair in [["a_tip", "b"], ["b", "base"]] {
        let pair = [pair[0].to_string(), pair[1].to_string()];
        let g = ArmGeometry::new(&arm, std::slice::from_ref(&pair), &[], "collision.exclude").unwrap();
        assert_eq!(g.self_pairs().len(), usize::from(pair[0] == "a_tip"), "{pair:?}");
    }
    let err =
        ArmGeometry::new(&arm, &[["base".into(), "nope".into()]], &[], "collision.exclude").unwrap_err();
    assert!(
        err.to_string().starts_with("collision.exclude[0]: names no link"),
        "{err}"
    );
}

#[test]
fn bad_collision_geometry_is_refused_naming_the_link_and_the_attribute() {
    for (geometry, words) in [
        (
            r#"<sphere radius="-1"/>"#,
            "<sphere> radius must be a finite length greater than 0",
        ),
        (
            r#"<cylinder radius="NaN" length="1"/>"#,
            "<cylinder> radius must be a finite length",
        ),
        (r#"<box size="1 0 1"/>"#, "<box> size must be"),
        (r#"<sphere radius="1e300"/>"#, "at most 1e6 m"),
        (
            r#"<mesh filename="missing.stl"/>"#,
            "a relative mesh file is read from the URDF file's directory",
        ),
        (
            r#"<mesh filename="package://nowhere/m.stl"/>"#,
            "is looked for beside the URDF file",
        ),
        (
            r#"<mesh filename="http://example.invalid/m.stl"/>"#,
            "only paths, file:// and package://",
        ),
    ] {
        let text = two_link(&format!("<collision><geometry>{geometry}</geometry></collision>"));
        // The dynamics ignore the collision geometry.
        let arm = arm_of(&text);
        match ArmGeometry::new(&arm, &[], &[], "collision.exclude") {
            Err(Error::Urdf {
                source_name,
                element,
                reason,
            }) => {
                assert_eq!(source_name, "arm.urdf");
                assert_eq!(element, "link 'b' <collision> 1");
                assert!(reason.contains(words), "{reason}");
            }
            other => panic!("{geometry}: expected a URDF error, got {other:?}"),
        }
    }
}

fn scratch_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("redplan-geometry-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn a_mesh_is_read_from_beside_the_urdf_as_its_convex_hull() {
    let dir = scratch_dir("mesh");
    let package = dir.join("my_robot");
    std::fs::create_dir_all(package.join("urdf")).unwrap();
    std::fs::create_dir_all(package.join("meshes")).unwrap();
    // A cube of edge 2 (in mm when scaled by 0.05: 0.1 m), plus a vertex inside it.
    let mut obj = String::from("# cube\n");
    for x in [-1, 1] {
        for y in [-1, 1] {
            for z in [-1, 1] {
                obj.push_str(&format!("v {x} {y} {z}\n"));
            }
        }
    }
    obj.push_str("v 0.2 0.1 0\nf 1 2 3\n");
    std::fs::write(package.join("meshes/cube.obj"), obj).unwrap();
    let distances: Vec<f64> = ["../meshes/cube.obj", "package://my_robot/meshes/cube.obj"]
        .iter()
        .map(|file| {
            let mesh = format!(
                r#"<collision><origin xyz="0.2 0 0"/><geometry><mesh filename="{file}" scale="0.05 0.05 0.05"/></geometry></collision>"#
            );
            let path = package.join("urdf/r.urdf");
            std::fs::write(&path, two_link(&mesh)).unwrap();
            let arm = SpatialArm::from_urdf_file(&path, &ChainSpec::new("base", "b")).unwrap();
            let geometry = ArmGeometry::new(&arm, &[], &[], "x").unwrap();
            // b's frame at (0.5, 0, 0) (q = 0): the cube's centre at x = 0.7, its face at 0.75.
            let obstacles = Obstacles::new(&[sphere_at("ball", 0.1, [1.0, 0.0, 0.0])], "o").unwrap();
            let frames = ArmGeometry::frames(&arm, &[0.0, 0.0]).unwrap();
            geometry.all_distances(&frames, &obstacles)[2].distance
        })
        .collect();
    for d in distances {
        assert!((d - 0.15).abs() < 1e-9, "{d}");
    }
    // A missing file names it.
    let path = package.join("urdf/r.urdf");
    let missing = r#"<collision><geometry><mesh filename="../meshes/gone.stl"/></geometry></collision>"#;
    std::fs::write(&path, two_link(missing)).unwrap();
    let arm = SpatialArm::from_urdf_file(&path, &ChainSpec::new("base", "b")).unwrap();
    let err = ArmGeometry::new(&arm, &[], &[], "x").unwrap_err().to_string();
    assert!(
        err.contains("link 'b' <collision> 1") && err.contains("gone.stl") && err.contains("cannot be read"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The shipped models' geometry: points of every shape's bounding sphere move by no more than
/// the motion bound between two configurations.
#[test]
fn no_point_moves_farther_than_the_motion_bound() {
    for name in ["ur5", "panda"] {
        let arm = shipped(name);
        let geometry = ArmGeometry::new(&arm, &[], &[], "x").unwrap();
        assert!(!geometry.is_empty(), "{name}");
        let n = arm.dof();
        let mut rng = Lcg(7);
        let mut random = move || rng.next();
        for _ in 0..200 {
            let q: Vec<f64> = (0..n).map(|_| 6.0 * random() - 3.0).collect();
            let dq: Vec<f64> = (0..n).map(|_| 0.4 * random() - 0.2).collect();
            let q2: Vec<f64> = q.iter().zip(&dq).map(|(a, d)| a + d).collect();
            let (fa, fb) = (
                ArmGeometry::frames(&arm, &q).unwrap(),
                ArmGeometry::frames(&arm, &q2).unwrap(),
            );
            for (b, body) in geometry.bodies.iter().enumerate() {
                let bound = geometry.motion_bound(b, &dq);
                for part in &body.parts {
                    let u = Vector3::new(random() - 0.5, random() - 0.5, random() - 0.5).normalize();
                    let p = Point3::from(part.centre + u * part.radius);
                    let moved = (fa[b] * p - fb[b] * p).norm();
                    assert!(moved <= bound + 1e-12, "{name} body {b}: {moved} > {bound}");
                }
            }
        }
    }
}

/// The example scenarios' seeds (examples/scenarios/*.toml) with the shipped geometry: no two
/// checked bodies within 5 mm, else every cell scenario on them would start in collision.
#[test]
fn the_shipped_models_keep_their_links_apart_at_the_example_seeds() {
    let ur5_seed = [
        -0.5539,
        -1.6101,
        1.8195,
        -1.7802,
        -std::f64::consts::FRAC_PI_2,
        -2.1247,
    ];
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};
    // As the examples write them (-3 pi / 4 for joint 4).
    let panda_seed = [0.0, -FRAC_PI_4, 0.0, -3.0 * FRAC_PI_4, 0.0, FRAC_PI_2, FRAC_PI_4];
    for (model, seed) in [("ur5", &ur5_seed[..]), ("panda", &panda_seed[..])] {
        let arm = shipped(model);
        let geometry = ArmGeometry::new(&arm, &[], &[], "x").unwrap();
        let frames = ArmGeometry::frames(&arm, seed).unwrap();
        let closest = geometry.closest_self(&frames, f64::INFINITY).unwrap();
        let names = geometry.pair_names(&closest, &Obstacles::new(&[], "o").unwrap());
        eprintln!(
            "{model}: smallest self distance at the seed {:.4} m, {names:?}",
            closest.distance
        );
        assert!(closest.distance > 0.005, "{model}: {closest:?} {names:?}");
    }
}

#[test]
#[ignore = "a survey of the shipped geometry, printed"]
fn survey_of_self_distances_at_random_configurations() {
    for name in ["ur5", "panda"] {
        let arm = shipped(name);
        let geometry = ArmGeometry::new(&arm, &[], &[], "x").unwrap();
        let none = Obstacles::new(&[], "o").unwrap();
        let mut rng = Lcg(11);
        let mut random = move || rng.next();
        let mut hits: std::collections::BTreeMap<String, (usize, usize, f64)> = Default::default();
        let trials = 20000;
        for _ in 0..trials {
            let q: Vec<f64> = arm
                .joints()
                .iter()
                .map(|j| {
                    let (lo, hi) = (j.lower.max(-3.2), j.upper.min(3.2));
                    lo + (hi - lo) * random()
                })
                .collect();
            let frames = ArmGeometry::frames(&arm, &q).unwrap();
            for c in geometry.all_distances(&frames, &none) {
                let e = hits
                    .entry(format!("{:?}", geometry.pair_names(&c, &none)))
                    .or_insert((0, 0, f64::INFINITY));
                e.0 += usize::from(c.distance <= 0.0);
                e.1 += usize::from(c.distance <= 0.02);
                e.2 = e.2.min(c.distance);
            }
        }
        // What a planner's query costs: the closest self pair and the closest of two obstacles.
        let obstacles = Obstacles::new(
            &[
                sphere_at("ball", 0.1, [0.5, 0.2, 0.3]),
                WorldShape {
                    name: "table".into(),
                    shape: Shape::HalfSpace {
                        normal: [0.0, 0.0, 1.0],
                    },
                    pose: Isometry3::translation(0.0, 0.0, -0.05),
                },
            ],
            "o",
        )
        .unwrap();
        let started = std::time::Instant::now();
        let mut checksum = 0.0;
        for k in 0..trials {
            let q: Vec<f64> = (0..arm.dof())
                .map(|i| ((k * (i + 3)) as f64 * 0.37).sin() * 2.0)
                .collect();
            let frames = ArmGeometry::frames(&arm, &q).unwrap();
            checksum += geometry.closest_self(&frames, 0.05).map_or(0.0, |c| c.distance);
            checksum += geometry
                .closest_obstacle(&frames, &obstacles, 0.05)
                .map_or(0.0, |c| c.distance);
        }
        eprintln!(
            "{name}: {:.1} us per pose for both queries (cutoff 5 cm; checksum {checksum:.3})",
            started.elapsed().as_secs_f64() * 1e6 / trials as f64
        );
        eprintln!("{name} pairs {:?}", geometry.self_pairs().len());
        for (pair, (n, near, min)) in hits {
            let pct = |n: usize| 100.0 * n as f64 / trials as f64;
            eprintln!(
                "{name} {pair}: in contact {:.1} %, within 2 cm {:.1} %, smallest {min:.4}",
                pct(n),
                pct(near)
            );
        }
    }
}
