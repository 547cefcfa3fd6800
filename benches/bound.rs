//! The proven upper bound (redplan_core::bound): time to a bound on a scenario with joint speed
//! limits at a fixed resolution, and what the default scenario reaches in its 10 s budget (the
//! bound reached is printed; see docs/bound.md for why it is not within 2 % there).
//!
//! `cargo bench --bench bound`; `RAYON_NUM_THREADS=2` for the 2-core figure.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use redplan_core::bound::{BoundSettings, upper_bound};
use redplan_core::{NoProgress, Scenario};

fn bound(c: &mut Criterion) {
    let mut limited = Scenario::paper();
    for link in &mut limited.arm.links {
        link.velocity_max = Some(12.0);
    }
    let coarse = BoundSettings {
        time_budget_s: 600.0,
        eta_cells: 64,
        deta_cells: 32,
        stages: 8,
        levels: 1,
        tolerance: 0.01,
        // The forward pass alone: at this coarse grid most cells stay live to the end, where
        // backward passes cost several times the forward one for a little (docs/bound.md).
        passes: 1,
    };
    let mut group = c.benchmark_group("bound");
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(20));
    group.bench_function("speed-limited circle, 64x32 cells, 8 stages", |b| {
        b.iter(|| black_box(upper_bound(black_box(&limited), &coarse, &NoProgress).map(|r| r.upper_bound)))
    });
    group.finish();
    // The default scenario with its 10 s budget: one run, reported (a criterion loop over a
    // fixed budget would only measure the budget).
    let report = upper_bound(&Scenario::paper(), &BoundSettings::default(), &NoProgress);
    match report {
        Ok(r) => eprintln!(
            "bound/default scenario, 10 s budget: bound {:?} m/s, unresolved below {:?}, {} level(s), {:.2} s",
            r.upper_bound, r.unresolved_below, r.levels_completed, r.time_s
        ),
        Err(e) => eprintln!("bound/default scenario: {e}"),
    }
}

criterion_group!(benches, bound);
criterion_main!(benches);
