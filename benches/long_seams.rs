//! Both planners on long seams: a 300 mm rounded rectangle and a 50 mm-radius circle, and the
//! global planner's own search on circles from 30 mm to 300 mm of path (its time per metre should
//! stay about flat). Minutes per run: skipped by the test command's smoke run of the benches.
//!
//! `cargo bench --bench long_seams`; `RAYON_NUM_THREADS=2` for the 2-core figure.
#![allow(clippy::panic)]

use std::f64::consts::PI;
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use redplan_core::planar::path::Direction;
use redplan_core::planner::PlannerKind;
use redplan_core::{NoProgress, PathSpec, Scenario, plan};

fn scenario(path: PathSpec) -> Scenario {
    let mut s = Scenario::paper();
    s.path = path;
    s
}

fn rectangle() -> Scenario {
    // 300 mm around: 2 (w + h) - (8 - 2 pi) r.
    let r = 0.01;
    let w = 0.09;
    let h = (0.3 + (8.0 - 2.0 * PI) * r) / 2.0 - w;
    scenario(PathSpec::RoundedRectangle {
        center: [0.22, 0.0],
        width: w,
        height: h,
        corner_radius: r,
        direction: Direction::Ccw,
    })
}

fn circle(radius: f64) -> Scenario {
    scenario(PathSpec::Circle {
        center: [0.22, 0.0],
        radius,
        start_angle: 0.0,
        direction: Direction::Ccw,
        turns: 1.0,
    })
}

fn long_seams(c: &mut Criterion) {
    // `cargo test --all-targets` runs every bench once as a smoke test; these take minutes, so
    // they run only under `cargo bench` (which passes --bench).
    if !std::env::args().any(|a| a == "--bench") {
        return;
    }
    let mut group = c.benchmark_group("long seams");
    group.sample_size(10);
    for (name, s) in [
        ("300 mm rounded rectangle", rectangle()),
        ("50 mm-radius circle", circle(0.05)),
    ] {
        for kind in [PlannerKind::Paper, PlannerKind::Global] {
            group.bench_function(format!("{kind}, {name}"), |b| {
                b.iter(|| {
                    black_box(
                        plan(black_box(&s), kind, &NoProgress)
                            .map(|p| p.speed)
                            .unwrap_or(0.0),
                    )
                })
            });
        }
    }
    // Time per metre: the global planner's own search on circles of 30 to 300 mm of path.
    for length_mm in [30.0_f64, 100.0, 300.0] {
        let mut s = circle(length_mm * 1e-3 / (2.0 * PI));
        s.planner.global.include_other_planners = false;
        group.bench_function(format!("global own search, circle of {length_mm:.0} mm"), |b| {
            b.iter(|| {
                black_box(
                    plan(black_box(&s), PlannerKind::Global, &NoProgress)
                        .map(|p| p.speed)
                        .unwrap_or(0.0),
                )
            })
        });
    }
    group.finish();
}

criterion_group!(benches, long_seams);
criterion_main!(benches);
