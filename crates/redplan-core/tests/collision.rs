//! Collision as a prohibited set: every planner goes around an obstacle through the redundancy,
//! the certificate proves the clearance between the samples, and an obstacle on the path
//! leaves no way (docs/scenario.md, "Collision").
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use redplan_core::Error;
use redplan_core::motion::clearance::check_clearance;
use redplan_core::progress::NoProgress;
use redplan_core::scenario::{CollisionSpec, ObstacleSpec, PlannerKind, Scenario, ShapeKind};
use redplan_core::{certify, planner};

/// The paper's arm with a post where its wrist sweeps in the default plan.
fn with_post() -> Scenario {
    let mut s = Scenario::paper();
    s.collision = Some(CollisionSpec {
        clearance: 0.002,
        self_collision: true,
        link_radius: 0.004,
        exclude: Vec::new(),
        obstacles: vec![circle("post", [0.295, 0.03], 0.008)],
    });
    s
}

fn circle(name: &str, position: [f64; 2], radius: f64) -> ObstacleSpec {
    ObstacleSpec {
        name: name.into(),
        shape: ShapeKind::Circle,
        position: position.to_vec(),
        angle: None,
        rpy: None,
        radius: Some(radius),
        size: None,
        length: None,
        normal: None,
        file: None,
        scale: None,
    }
}

/// The wrist (the joint before the last link) of the paper's arm at joint angles `q`.
fn wrist(q: &[f64]) -> [f64; 2] {
    let lengths = [0.2, 0.15];
    let (mut th, mut x, mut y) = (0.0, 0.0, 0.0);
    for (l, qi) in lengths.iter().zip(q) {
        th += qi;
        x += l * th.cos();
        y += l * th.sin();
    }
    [x, y]
}

#[test]
fn every_planner_goes_around_a_post_in_the_way_of_its_default_motion() {
    for kind in [PlannerKind::Paper, PlannerKind::Fixed, PlannerKind::Pinv] {
        let free = planner::plan(&Scenario::paper(), kind, &NoProgress).expect("a plan without the post");
        // A post where this planner's wrist is a third of the way round.
        let mut obstructed = with_post();
        let at = wrist(&free.samples[free.samples.len() / 3].q);
        obstructed.collision.as_mut().unwrap().obstacles = vec![circle("post", at, 0.006)];
        // The motion planned without the post cuts through its clearance...
        let against_post = certify(&obstructed, free.speed, &free.samples);
        assert!(
            !against_post.ok,
            "{kind:?}: the free motion keeps clear of the post"
        );
        assert!(
            against_post.failures.iter().any(|f| f.contains("'post'")),
            "{kind:?}: {:?}",
            against_post.failures
        );
        assert!(against_post.min_clearance.unwrap() < 0.002);
        // ... and the plan with it goes around, certified between the samples too.
        let plan = planner::plan(&obstructed, kind, &NoProgress).expect("a plan around the post");
        let c = &plan.certificate;
        assert!(c.ok, "{kind:?}: {:?}", c.failures);
        assert!(
            c.min_clearance.unwrap() >= 0.002,
            "{kind:?}: {:?}",
            c.min_clearance
        );
        assert!(
            c.proven_clearance.unwrap() >= 0.002,
            "{kind:?}: {:?}",
            c.proven_clearance
        );
        assert!(c.proven_clearance.unwrap() <= c.min_clearance.unwrap());
        assert_eq!(c.closest_pair.as_ref().unwrap()[1], "post");
        // Going around is never faster than the free plan, whose motion the post forbids.
        assert!(plan.speed <= free.speed * (1.0 + 1e-9), "{kind:?}");
        eprintln!(
            "{kind:?}: {:.4} m/s free, {:.4} m/s around the post",
            free.speed, plan.speed
        );
    }
}

#[test]
fn a_plan_without_a_collision_section_has_no_clearance_entries() {
    let plan = planner::plan(&Scenario::paper(), PlannerKind::Fixed, &NoProgress).unwrap();
    assert!(plan.certificate.min_clearance.is_none());
    assert!(check_clearance(&plan.scenario, &plan.samples).is_none());
    let json = serde_json::to_value(&plan.certificate).unwrap();
    assert!(json.get("min_clearance").is_none());
}

#[test]
fn the_certificate_finds_a_dip_between_samples() {
    // A post that the samples of the free plan keep clear of but the motion between two of them
    // does not: placed at a point the wrist passes between samples 0 and 1 of a thinned plan.
    let free = planner::plan(&Scenario::paper(), PlannerKind::Fixed, &NoProgress).unwrap();
    let samples = &free.samples;
    // The interval whose wrist moves farthest.
    let (k, _) = samples
        .windows(2)
        .enumerate()
        .map(|(k, w)| {
            let (a, b) = (wrist(&w[0].q), wrist(&w[1].q));
            (k, (a[0] - b[0]).hypot(a[1] - b[1]))
        })
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    let (a, b) = (wrist(&samples[k].q), wrist(&samples[k + 1].q));
    let gap = (a[0] - b[0]).hypot(a[1] - b[1]);
    let mid = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
    // A post of radius gap/4 at the middle: both samples are at least gap/4 from it.
    let mut s = Scenario::paper();
    s.collision = Some(CollisionSpec {
        clearance: 0.0,
        self_collision: false,
        link_radius: 0.0,
        exclude: Vec::new(),
        obstacles: vec![circle("pin", mid, gap / 4.0)],
    });
    let report = check_clearance(&s, samples).unwrap();
    assert!(!report.failures.is_empty(), "{report:?}");
    assert!(report.min_clearance <= 0.0, "{report:?}");
    assert_eq!(report.closest_pair[1], "pin");
}

#[test]
fn an_obstacle_on_the_path_leaves_no_way_and_is_named() {
    let mut s = with_post();
    s.collision.as_mut().unwrap().obstacles = vec![circle("clamp", [0.25, 0.005], 0.001)];
    for kind in [PlannerKind::Paper, PlannerKind::Global] {
        match planner::plan(&s, kind, &NoProgress) {
            Err(Error::NoMotionFound { reason }) => {
                for w in ["'clamp'", "s = ", "every orientation", "link '"] {
                    assert!(reason.contains(w), "`{w}` missing from {reason}");
                }
            }
            other => panic!("{kind:?}: {:?}", other.map(|p| p.speed)),
        }
    }
}

/// The UR5 weld-line example with a `[collision]` section.
fn ur5(obstacles: Vec<ObstacleSpec>) -> Scenario {
    let mut s = Scenario::from_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/scenarios/ur5-weld-line.toml"
    ))
    .unwrap();
    s.collision = Some(CollisionSpec {
        clearance: 0.01,
        self_collision: true,
        link_radius: 0.01,
        exclude: Vec::new(),
        obstacles,
    });
    s
}

fn sphere(name: &str, position: [f64; 3], radius: f64) -> ObstacleSpec {
    ObstacleSpec {
        shape: ShapeKind::Sphere,
        position: position.to_vec(),
        ..circle(name, [0.0, 0.0], radius)
    }
}

#[test]
fn a_ur5_goes_around_a_ball_on_its_forearm_or_names_it() {
    let free = planner::plan(&ur5(Vec::new()), PlannerKind::Fixed, &NoProgress).unwrap();
    let model = match redplan_core::collision::Model::of(&ur5(Vec::new()))
        .unwrap()
        .unwrap()
    {
        redplan_core::collision::Model::Spatial(m) => m,
        _ => panic!("a spatial model"),
    };
    // A ball on the forearm a third of the way along the seam.
    let k = model
        .link_names()
        .iter()
        .position(|l| l == "forearm_link")
        .unwrap();
    let p = model.points(&free.samples[free.samples.len() / 3].q);
    let at = (p[k] + p[k + 1]) / 2.0;
    let obstructed = ur5(vec![sphere("ball", [at.x, at.y, at.z], 0.005)]);
    let against = certify(&obstructed, free.speed, &free.samples);
    assert!(
        !against.ok && against.failures.iter().any(|f| f.contains("'ball'")),
        "{:?}",
        against.failures
    );
    match planner::plan(&obstructed, PlannerKind::Fixed, &NoProgress) {
        Ok(plan) => {
            let c = &plan.certificate;
            assert!(c.ok, "{:?}", c.failures);
            assert!(c.proven_clearance.unwrap() >= 0.01, "{c:?}");
            eprintln!(
                "UR5: {:.4} m/s free, {:.4} m/s around the ball",
                free.speed, plan.speed
            );
        }
        Err(Error::NoMotionFound { reason }) => {
            eprintln!("UR5: {reason}");
            assert!(reason.contains("'ball'"), "{reason}")
        }
        Err(e) => panic!("{e}"),
    }
}

#[test]
fn a_box_on_the_ur5_seam_exits_naming_it() {
    let mut block = sphere("fixture", [0.45, 0.0, 0.2], 0.0);
    block.shape = ShapeKind::Box;
    block.radius = None;
    // Tall enough to reach the wrist 0.15 m above the seam: the torch beyond the URDF's links
    // has no collision shape of its own.
    block.size = Some(vec![0.05, 0.05, 0.35]);
    match planner::plan(&ur5(vec![block]), PlannerKind::Fixed, &NoProgress) {
        Err(Error::NoMotionFound { reason }) => {
            for w in ["'fixture'", "s = ", "every orientation"] {
                assert!(reason.contains(w), "`{w}` missing from {reason}");
            }
        }
        other => panic!("{:?}", other.map(|p| p.speed)),
    }
}

/// The UR5 checked with its URDF's `<collision>` shapes: a box where the free plan's forearm
/// passes gets a certified plan around it or a refusal naming it.
#[test]
fn a_ur5_with_its_urdf_geometry_goes_around_a_box_at_its_forearm_or_names_it() {
    let free = planner::plan(&ur5(Vec::new()), PlannerKind::Fixed, &NoProgress).unwrap();
    let model = match redplan_core::collision::Model::of(&ur5(Vec::new()))
        .unwrap()
        .unwrap()
    {
        redplan_core::collision::Model::Spatial(m) => m,
        _ => panic!("a spatial model"),
    };
    assert!(model.uses_urdf_geometry());
    let k = model
        .link_names()
        .iter()
        .position(|l| l == "forearm_link")
        .unwrap();
    let p = model.points(&free.samples[free.samples.len() / 3].q);
    let at = p[k] * 0.25 + p[k + 1] * 0.75;
    // Raised above the forearm until the free plan passes 5 mm from it (within the clearance).
    let boxed = |lift: f64| {
        let mut block = sphere("fixture", [at.x, at.y, at.z + lift], 0.0);
        block.shape = ShapeKind::Box;
        block.radius = None;
        block.size = Some(vec![0.06, 0.06, 0.06]);
        ur5(vec![block])
    };
    let gap = |lift: f64| {
        certify(&boxed(lift), free.speed, &free.samples)
            .min_clearance
            .unwrap()
    };
    let (mut low, mut high) = (0.0, 0.2);
    for _ in 0..20 {
        let mid = (low + high) / 2.0;
        if gap(mid) < 0.005 { low = mid } else { high = mid }
    }
    eprintln!("box at {:.4} {:.4} {:.4}", at.x, at.y, at.z + high);
    let obstructed = boxed(high);
    let against = certify(&obstructed, free.speed, &free.samples);
    eprintln!(
        "free plan against the box: {:?} {:?}",
        against.min_clearance, against.closest_pair
    );
    assert!(
        !against.ok && against.failures.iter().any(|f| f.contains("'fixture'")),
        "{:?}",
        against.failures
    );
    let started = std::time::Instant::now();
    let planned = planner::plan(&obstructed, PlannerKind::Fixed, &NoProgress);
    eprintln!("planned in {:.2} s", started.elapsed().as_secs_f64());
    match planned {
        Ok(plan) => {
            let c = &plan.certificate;
            assert!(c.ok, "{:?}", c.failures);
            assert!(c.min_clearance.unwrap() >= 0.01, "{c:?}");
            assert!(c.proven_clearance.unwrap() >= 0.01, "{c:?}");
            eprintln!(
                "UR5 URDF geometry: {:.4} m/s free, {:.4} m/s around the box, min clearance {:.5} m ({:?})",
                free.speed,
                plan.speed,
                c.min_clearance.unwrap(),
                c.closest_pair
            );
        }
        Err(Error::NoMotionFound { reason }) => {
            eprintln!("UR5: {reason}");
            assert!(reason.contains("'fixture'"), "{reason}")
        }
        Err(e) => panic!("{e}"),
    }
}

/// A mesh obstacle (a 100 mm cube written in mm, an OBJ beside the scenario) is planned with as
/// its convex hull; a missing mesh file is refused naming the field.
#[test]
fn a_mesh_obstacle_is_planned_with_and_a_missing_one_is_named() {
    let dir = std::env::temp_dir().join(format!("redplan-mesh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut obj = String::new();
    for x in [-50, 50] {
        for y in [-50, 50] {
            for z in [-50, 50] {
                obj.push_str(&format!("v {x} {y} {z}\n"));
            }
        }
    }
    obj.push_str("f 1 2 4 3\nf 5 6 8 7\nf 1 2 6 5\nf 3 4 8 7\nf 1 3 7 5\nf 2 4 8 6\n");
    std::fs::write(dir.join("cube.obj"), obj).unwrap();
    let base = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/scenarios/ur5-weld-line.toml"
    ))
    .unwrap();
    let with = |file: &str, z: f64| {
        format!(
            "{base}\n[collision]\nclearance = 0.01\n\n[[collision.obstacles]]\nname = \"crate\"\nshape = \"mesh\"\nfile = \"{file}\"\nscale = 0.001\nposition = [0.45, 0.0, {z}]\n"
        )
    };
    let path = dir.join("mesh.toml");
    // Up to the torch's tip: the wrist, 0.15 m above the seam, is within the clearance.
    std::fs::write(&path, with("cube.obj", 0.3)).unwrap();
    match planner::plan(
        &Scenario::from_file(&path).unwrap(),
        PlannerKind::Fixed,
        &NoProgress,
    ) {
        Err(Error::NoMotionFound { reason }) => assert!(reason.contains("'crate'"), "{reason}"),
        other => panic!("{:?}", other.map(|p| p.speed)),
    }
    std::fs::write(&path, with("cube.obj", 0.0)).unwrap();
    let scenario = Scenario::from_file(&path).unwrap();
    let plan = planner::plan(&scenario, PlannerKind::Fixed, &NoProgress).unwrap();
    let c = &plan.certificate;
    assert!(c.ok, "{:?}", c.failures);
    assert!(c.proven_clearance.unwrap() >= 0.01, "{c:?}");
    assert!(c.min_clearance.unwrap() >= 0.01, "{c:?}");
    std::fs::write(&path, with("nowhere.stl", 0.0)).unwrap();
    let e = Scenario::from_file(&path).unwrap_err().to_string();
    assert!(
        e.contains("collision.obstacles[0].file") && e.contains("nowhere.stl"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// A found seed keeps clear of the obstacles: in the weld cell the best-ranked configuration at
/// the seam's start has its upper arm in the part, and the search goes on to one that is clear.
#[test]
fn a_seed_the_planner_finds_keeps_clear_of_the_obstacles() {
    let mut cell = Scenario::example("ur5-weld-cell").unwrap();
    let mut blind = cell.clone();
    cell.arm.urdf_mut().unwrap().seed.clear();
    let plan = planner::plan(&cell, PlannerKind::Fixed, &NoProgress).expect("a plan from a found seed");
    let certificate = certify(&plan.scenario, plan.speed, &plan.samples);
    assert!(certificate.ok, "{:?}", certificate.failures);
    assert!(certificate.proven_clearance.unwrap() >= 0.01);
    // The same seed search without the obstacles starts where they are.
    blind.collision = None;
    blind.arm.urdf_mut().unwrap().seed.clear();
    let free = planner::plan(&blind, PlannerKind::Fixed, &NoProgress).unwrap();
    let model = redplan_core::collision::Model::of(&cell).unwrap().unwrap();
    let start = redplan_core::collision::smallest(model.closest_of_angles(&free.samples[0].q)).unwrap();
    assert!(start.distance < 0.01, "{start:?}");
}
