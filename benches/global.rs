//! The global planner on the default scenario (the paper's arm and 5 mm circle) and on the cases
//! without v^2 scaling (benches/scenarios: the arm in a vertical plane with a heavier tool, joint
//! speed limits) and a 4-link arm: search, refinement and certificate, as
//! `redplan plan --planner global` runs them.
//!
//! `cargo bench --bench global`; `RAYON_NUM_THREADS=2` for the 2-core figure;
//! `cargo bench --bench global -- global_off_default` for the other cases alone.
#![allow(clippy::panic)] // a broken scenario file aborts loudly here

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use redplan_core::planner::PlannerKind;
use redplan_core::{NoProgress, Scenario, plan};

fn global_default(c: &mut Criterion) {
    let scenario = Scenario::paper();
    let mut group = c.benchmark_group("global");
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(8));
    group.bench_function("default scenario", |b| {
        b.iter(|| {
            let plan = plan(black_box(&scenario), PlannerKind::Global, &NoProgress);
            black_box(plan.map(|p| p.speed).unwrap_or(0.0))
        })
    });
    let mut periodic = scenario.clone();
    periodic.planner.periodic = true;
    group.bench_function("default scenario, periodic", |b| {
        b.iter(|| {
            let plan = plan(black_box(&periodic), PlannerKind::Global, &NoProgress);
            black_box(plan.map(|p| p.speed).unwrap_or(0.0))
        })
    });
    let mut own = scenario.clone();
    own.planner.global.include_other_planners = false;
    group.bench_function("default scenario, its own search alone", |b| {
        b.iter(|| {
            let plan = plan(black_box(&own), PlannerKind::Global, &NoProgress);
            black_box(plan.map(|p| p.speed).unwrap_or(0.0))
        })
    });
    group.finish();
}

/// The scenario files of the cases off the default, by name.
const OFF_DEFAULT: [(&str, &str); 3] = [
    (
        "vertical-heavy-tool",
        include_str!("scenarios/vertical-heavy-tool.toml"),
    ),
    ("speed-limited", include_str!("scenarios/speed-limited.toml")),
    (
        "planar4-nozzle-6mm",
        include_str!("scenarios/planar4-nozzle-6mm.toml"),
    ),
];

fn global_off_default(c: &mut Criterion) {
    let mut group = c.benchmark_group("global_off_default");
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(20));
    for (name, text) in OFF_DEFAULT {
        let scenario = Scenario::from_toml_str(text, name).unwrap_or_else(|e| panic!("{name}: {e}"));
        group.bench_function(name, |b| {
            b.iter(|| {
                let plan = plan(black_box(&scenario), PlannerKind::Global, &NoProgress);
                black_box(plan.map(|p| p.speed).unwrap_or(0.0))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, global_default, global_off_default);
criterion_main!(benches);
