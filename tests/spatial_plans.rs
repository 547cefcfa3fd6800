//! Spatial arms from URDF through the whole pipeline: a scenario plans, its certificate proves
//! the speed, the written plan re-checks when read back, an edited plan is refused, and bad
//! spatial input names its field.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::sync::OnceLock;

use redplan_core::planner::PlannerKind;
use redplan_core::spatial::SeamSpec3;
use redplan_core::{NoProgress, PathSpec, Plan, Scenario, TaskSpec, plan};

/// The fixed-orientation plan of `ur5-weld-line` (the cheapest planner), planned once.
/// The certificate's worst torque ratio and worst joint speed ratio over all joints.
fn worst_ratios(p: &Plan) -> (f64, f64) {
    let c = &p.certificate;
    let torque = c.max_torque_ratio.iter().copied().fold(0.0, f64::max);
    let speed = c.max_velocity_ratio.iter().flatten().copied().fold(0.0, f64::max);
    (torque, speed)
}

fn ur5_fixed() -> &'static Plan {
    static PLAN: OnceLock<Plan> = OnceLock::new();
    PLAN.get_or_init(|| {
        let scenario = Scenario::example("ur5-weld-line").expect("example");
        plan(&scenario, PlannerKind::Fixed, &NoProgress).unwrap_or_else(|e| panic!("{e}"))
    })
}

#[test]
fn the_ur5_weld_line_plans_certified_with_the_tool_on_the_seam() {
    let p = ur5_fixed();
    assert!(p.certificate.ok, "{:?}", p.certificate.failures);
    assert!(p.speed > 0.0);
    assert_eq!(p.certificate.max_torque_ratio.len(), 6);
    // Something is at its limit (torque or joint speed): the speed is the fastest, not a guess.
    let (worst_torque, worst_speed) = worst_ratios(p);
    assert!(
        worst_torque.max(worst_speed) > 0.99,
        "torque {worst_torque}, speed {worst_speed}"
    );
    // The written tool point runs along the 300 mm line at 20 cm height, y from -0.15 to 0.15.
    for s in &p.samples {
        let z = s.z.expect("a spatial sample has z");
        assert!((s.x - 0.45).abs() < 1e-9 && (z - 0.2).abs() < 1e-9, "{s:?}");
        assert!((s.y - (-0.15 + s.s)).abs() < 1e-9, "{s:?}");
    }
    let csv = p.to_csv_string();
    assert!(
        csv.starts_with("t,s,x,y,z,qx,qy,qz,qw,eta,rv,ra,ra_min,ra_max,q1,"),
        "{}",
        &csv[..80]
    );
    assert!(csv.lines().next().unwrap().ends_with("tau6"));
}

#[test]
fn a_spatial_plan_file_round_trips_and_an_edited_one_is_refused() {
    let p = ur5_fixed();
    let text = p.to_json_string();
    let back = Plan::from_json_str(&text, "plan.json").unwrap_or_else(|e| panic!("{e}"));
    assert!(back.certificate.ok);
    assert_eq!(back.samples, p.samples);

    // The tool point moved off the seam by 1 mm.
    let mut moved = p.clone();
    let k = moved.samples.len() / 2;
    moved.samples[k].z = moved.samples[k].z.map(|z| z + 1e-3);
    let e = Plan::from_json_str(&moved.to_json_string(), "plan.json").expect_err("moved");
    assert!(e.to_string().contains(&format!("samples[{k}].x")), "{e}");

    // A joint torque the motion does not need: the recomputed certificate refuses it.
    let mut forged = p.clone();
    forged.samples[k].tau[1] += 1.0;
    let e = Plan::from_json_str(&forged.to_json_string(), "plan.json").expect_err("forged");
    assert!(e.to_string().contains("certificate"), "{e}");
}

#[test]
fn bad_spatial_input_names_the_field() {
    let base = Scenario::example("ur5-weld-line").unwrap();
    let refusal = |edit: &dyn Fn(&mut Scenario)| {
        let mut s = base.clone();
        edit(&mut s);
        let e = redplan_core::task::prepare(&s).expect_err("refused");
        assert!(e.is_bad_input(), "{e}");
        e.to_string()
    };
    let m = refusal(&|s| s.arm.urdf_mut().unwrap().model = Some("kuka".into()));
    assert!(m.contains("arm.urdf.model"), "{m}");
    let m = refusal(&|s| s.arm.urdf_mut().unwrap().seed.pop().map(|_| ()).unwrap());
    assert!(m.contains("arm.urdf.seed"), "{m}");
    let m = refusal(&|s| s.arm.urdf_mut().unwrap().tool_link = "no_such_link".into());
    assert!(m.contains("no_such_link"), "{m}");
    let m = refusal(&|s| s.path = PathSpec::paper_circle());
    assert!(m.contains("path.kind"), "{m}");
    let m = refusal(&|s| s.task = TaskSpec::Position);
    assert!(m.contains("task.kind"), "{m}");
    let m = refusal(&|s| s.task = TaskSpec::tool_axis([0.0, 0.0, -2.0]));
    assert!(m.contains("task.axis"), "{m}");
    // A seam 3 m away: the continuation from the seed cannot reach it.
    let m = refusal(&|s| {
        s.path = PathSpec::Spatial {
            seam: SeamSpec3::Line {
                start: [3.0, 0.0, 0.2],
                end: [3.0, 0.3, 0.2],
            },
        }
    });
    assert!(m.contains("seed") || m.contains("seam"), "{m}");
    // A spatial task on the planar arm.
    let mut planar = Scenario::paper();
    planar.task = TaskSpec::tool_axis([0.0, 0.0, 1.0]);
    let m = redplan_core::task::prepare(&planar)
        .expect_err("planar")
        .to_string();
    assert!(m.contains("task.kind"), "{m}");
}

#[test]
fn spatial_examples_survive_toml() {
    for name in [
        "ur5-weld-line",
        "panda-circle",
        "ur5-torch-circle",
        "panda-dispense",
    ] {
        let s = Scenario::example(name).unwrap();
        let back = Scenario::from_toml_str(&s.to_toml_string(), name).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(back, s);
    }
}

/// The 5 kg torch of `ur5-torch-circle` makes a torque the binding limit, and the certificate
/// carries it: the same samples under the scenario without the torch (torques the motion would
/// not need) or with a heavier one are refused.
#[test]
fn the_torch_payload_binds_a_torque_and_the_certificate_carries_it() {
    let scenario = Scenario::example("ur5-torch-circle").unwrap();
    let p = plan(&scenario, PlannerKind::Fixed, &NoProgress).unwrap_or_else(|e| panic!("{e}"));
    assert!(p.certificate.ok, "{:?}", p.certificate.failures);
    let (worst_torque, worst_speed) = worst_ratios(&p);
    assert!(
        worst_torque > 0.99 && worst_speed < 0.99,
        "torque {worst_torque}, speed {worst_speed}"
    );
    let edited = |mass: Option<f64>| {
        let mut q = p.clone();
        let urdf = q.scenario.arm.urdf_mut().unwrap();
        match mass {
            None => urdf.payload = None,
            Some(m) => urdf.payload.as_mut().unwrap().mass = m,
        }
        Plan::from_json_str(&q.to_json_string(), "plan.json")
    };
    for mass in [None, Some(5.5)] {
        let e = edited(mass).expect_err("payload edited");
        assert!(e.to_string().contains("certificate"), "{mass:?}: {e}");
    }
    assert!(edited(Some(5.0)).is_ok());
    // A payload no rigid body has, named in the scenario.
    let mut bad = scenario.clone();
    bad.arm.urdf_mut().unwrap().payload.as_mut().unwrap().mass = -1.0;
    let e = redplan_core::task::prepare(&bad).expect_err("negative mass");
    assert!(
        e.is_bad_input() && e.to_string().contains("arm.urdf.payload.mass"),
        "{e}"
    );
}
