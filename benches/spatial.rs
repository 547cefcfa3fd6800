//! Cost of the spatial arm's dynamics on the UR5 and 7-axis fixtures (RNEA, mass matrix,
//! Jacobian, Jdot*qd) and of building the tool-axis task's IK atlas on a 4 cm circle.

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use redplan_core::spatial::{
    ChainSpec, Seam3, SeamSpec3, SpatialArm, ToolAxisSeamTask, ToolAxisTask, ToolOffset,
};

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

criterion_group!(benches, dynamics, atlas);
criterion_main!(benches);
