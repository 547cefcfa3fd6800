//! Cost of the spatial arm's dynamics on the UR5 and 7-axis fixtures (RNEA, mass matrix,
//! Jacobian, Jdot*qd), of building the tool-axis task's IK atlas on a 4 cm circle and the Panda's
//! full-pose atlas on a 10 cm circle, of the rapier3d replay of a Panda motion, and of the
//! global planner on the `panda-circle` and `ur5-torch-circle` examples.

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use redplan_core::replay::{ReplaySettings, SpatialSample, replay_spatial};
use redplan_core::spatial::{ChainSpec, Seam3, SeamSpec3, SpatialArm, ToolOffset, UrdfSource};
use redplan_core::task::{FullPoseSeamTask, FullPoseTask, ToolAxisSeamTask, ToolAxisTask};

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("crates/redplan-core/tests/data")
        .join(name)
}

fn dynamics(c: &mut Criterion) {
    let mut group = c.benchmark_group("spatial_dynamics");
    let g = Vector3::new(0.0, 0.0, -9.81);
    for (name, file, base, tool) in [
        ("ur5", "ur5.urdf", "base_link", "tool0"),
        ("arm7", "arm7.urdf", "base", "tcp"),
    ] {
        let Ok(arm) = SpatialArm::from_urdf_file(&fixture(file), &ChainSpec::new(base, tool)) else {
            eprintln!("{file} does not load; skipped");
            continue;
        };
        let n = arm.dof();
        let q: Vec<f64> = (0..n).map(|i| 0.3 * i as f64 - 0.7).collect();
        let qd: Vec<f64> = (0..n).map(|i| 0.5 - 0.1 * i as f64).collect();
        group.bench_function(format!("{name}/rnea"), |b| {
            b.iter(|| arm.rnea(black_box(&q), black_box(&qd), black_box(&qd), &g))
        });
        group.bench_function(format!("{name}/mass_matrix"), |b| {
            b.iter(|| arm.mass_matrix(black_box(&q)))
        });
        group.bench_function(format!("{name}/jacobian"), |b| {
            b.iter(|| arm.jacobian(black_box(&q)))
        });
        group.bench_function(format!("{name}/jdot_qd"), |b| {
            b.iter(|| arm.jdot_qd(black_box(&q), black_box(&qd)))
        });
    }
    group.finish();
}

fn atlas(c: &mut Criterion) {
    let mut spec = ChainSpec::new("base_link", "tool0");
    spec.tool_offset = Some(ToolOffset {
        xyz: [0.0, 0.0, 0.15],
        rpy: [0.0; 3],
    });
    let Ok(arm) = SpatialArm::from_urdf_file(&fixture("ur5.urdf"), &spec) else {
        eprintln!("ur5.urdf does not load; skipped");
        return;
    };
    let seed = [0.3, -1.2, 1.5, -1.9, -1.57, 0.2];
    let Ok(pose) = arm.tool_pose(&seed) else { return };
    let d = pose.rotation * Vector3::z();
    let u = pose.rotation * Vector3::x();
    let c0 = pose.translation.vector - u * 0.04;
    let Ok(seam) = Seam3::from_spec(
        &SeamSpec3::Circle {
            center: [c0.x, c0.y, c0.z],
            normal: [d.x, d.y, d.z],
            radius: 0.04,
            start_direction: [u.x, u.y, u.z],
        },
        "seam",
    ) else {
        return;
    };
    let Ok(task) = ToolAxisTask::new(arm, seam, [d.x, d.y, d.z], "tool_axis") else {
        return;
    };
    let mut group = c.benchmark_group("spatial_task");
    group.sample_size(10).measurement_time(Duration::from_secs(10));
    group.bench_function("ur5_circle_40mm/atlas", |b| {
        b.iter(|| {
            ToolAxisSeamTask::new(
                black_box(task.clone()),
                &seed,
                Vector3::new(0.0, 0.0, -9.81),
                true,
            )
        })
    });
    group.finish();
}

fn panda_spec() -> ChainSpec {
    let mut spec = ChainSpec::new("panda_link0", "panda_hand_tcp");
    spec.locked.insert("panda_finger_joint1".into(), 0.03);
    spec.locked.insert("panda_finger_joint2".into(), 0.03);
    spec
}

fn panda_model() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("models/panda.urdf")
}

const PANDA_READY: [f64; 7] = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];

/// The full-pose atlas of the Panda on a 100 mm circle in a horizontal plane through the tool
/// point at its ready pose, the tool pointing down, eta = joint 7.
fn full_pose_atlas(c: &mut Criterion) {
    let Ok(arm) = SpatialArm::from_urdf_file(&panda_model(), &panda_spec()) else {
        eprintln!("models/panda.urdf does not load; skipped");
        return;
    };
    let Ok(pose) = arm.tool_pose(&PANDA_READY) else {
        return;
    };
    let c0 = pose.translation.vector - Vector3::x() * 0.05;
    let Ok(seam) = Seam3::from_spec(
        &SeamSpec3::Circle {
            center: [c0.x, c0.y, c0.z],
            normal: [0.0, 0.0, 1.0],
            radius: 0.05,
            start_direction: [1.0, 0.0, 0.0],
        },
        "seam",
    ) else {
        return;
    };
    let Ok(task) = FullPoseTask::new(arm, seam, pose.rotation.to_rotation_matrix(), 6) else {
        return;
    };
    let mut group = c.benchmark_group("spatial_task");
    group.sample_size(10).measurement_time(Duration::from_secs(20));
    group.bench_function("panda_circle_100mm/full_pose_atlas", |b| {
        b.iter(|| {
            FullPoseSeamTask::new(
                black_box(task.clone()),
                &PANDA_READY,
                Vector3::new(0.0, 0.0, -9.81),
                true,
            )
        })
    });
    group.finish();
}

/// The rapier3d replay (engine torques at every sample, then the open-loop replay at
/// `ReplaySettings::quick`'s 0.1 ms step) of a 1 s smooth Panda motion sampled every 5 ms (201 samples).
fn replay(c: &mut Criterion) {
    let spec = panda_spec();
    let Ok(arm) = SpatialArm::from_urdf_file(&panda_model(), &spec) else {
        eprintln!("models/panda.urdf does not load; skipped");
        return;
    };
    let g = Vector3::new(0.0, 0.0, -9.81);
    let samples: Vec<SpatialSample> = (0..=200)
        .filter_map(|k| {
            let t = k as f64 * 0.005;
            let q: Vec<f64> = (0..7)
                .map(|i| PANDA_READY[i] + 0.3 * (2.0 * t + 0.4 * i as f64).sin())
                .collect();
            let qd: Vec<f64> = (0..7).map(|i| 0.6 * (2.0 * t + 0.4 * i as f64).cos()).collect();
            let qdd: Vec<f64> = (0..7).map(|i| -1.2 * (2.0 * t + 0.4 * i as f64).sin()).collect();
            let tau = arm.rnea(&q, &qd, &qdd, &g).ok()?;
            Some(SpatialSample {
                t,
                q,
                qd,
                qdd,
                tau: tau.iter().copied().collect(),
            })
        })
        .collect();
    let source = UrdfSource::Path(panda_model());
    let mut group = c.benchmark_group("spatial_replay");
    group.sample_size(10).measurement_time(Duration::from_secs(20));
    group.bench_function("panda_1s_201_samples", |b| {
        b.iter(|| {
            replay_spatial(
                &source,
                &spec,
                [0.0, 0.0, -9.81],
                black_box(&samples),
                &ReplaySettings::quick(),
            )
        })
    });
    group.finish();
}

/// The global planner on the spatial examples, end to end as `redplan plan --planner global`
/// runs it (IK atlas, the other planners' contenders, the own search, the certificate).
fn global_plans(c: &mut Criterion) {
    let mut group = c.benchmark_group("spatial_global");
    group.sample_size(10).measurement_time(Duration::from_secs(60));
    for name in ["panda-circle", "ur5-torch-circle"] {
        let Ok(scenario) = redplan_core::Scenario::example(name) else {
            eprintln!("example {name} is missing; skipped");
            continue;
        };
        group.bench_function(name, |b| {
            b.iter(|| {
                let planned = redplan_core::plan(
                    black_box(&scenario),
                    redplan_core::planner::PlannerKind::Global,
                    &redplan_core::NoProgress,
                );
                assert!(planned.is_ok(), "{name}: {planned:?}");
                planned
            })
        });
    }
    group.finish();
}

criterion_group!(benches, dynamics, atlas, full_pose_atlas, replay, global_plans);
criterion_main!(benches);
