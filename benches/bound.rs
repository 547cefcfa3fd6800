//! The proven upper bound (redplan_core::bound): time to a bound on a scenario with joint speed
//! limits at a fixed resolution, what the default scenario reaches in its 10 s budget, and when
//! the default's bound aimed at the global plan comes within 2 % of it (both printed, one run
//! each; docs/bound.md, "Interval ends without branches").
//!
//! `cargo bench --bench bound`; `RAYON_NUM_THREADS=2` for the 2-core figure.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use redplan_core::bound::{BoundSettings, upper_bound, upper_bound_above};
use redplan_core::{NoProgress, PlannerKind, Scenario, plan};

fn bound(c: &mut Criterion) {
    let mut limited = Scenario::paper();
    for link in limited
        .arm
        .planar_mut()
        .into_iter()
        .flat_map(|arm| &mut arm.links)
    {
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
    // The default aimed at the global plan (what `redplan plan` does): the time of the first
    // bound within 2 % of the plan's certified speed, one run of 150 s (7.8, 8.0 and 7.7 s to the
    // 2 % on 2 idle cores, docs/bound.md "Interval ends without branches").
    let paper = Scenario::paper();
    let certified = match plan(&paper, PlannerKind::Global, &NoProgress) {
        Ok(p) => p.speed,
        Err(e) => return eprintln!("bound/default aimed: the global planner failed: {e}"),
    };
    let long = BoundSettings {
        time_budget_s: 150.0,
        ..BoundSettings::default()
    };
    match upper_bound_above(&paper, &long, certified, &NoProgress) {
        Ok(r) => {
            let within = r.history.iter().find(|p| 1.0 - certified / p.bound <= 0.02);
            eprintln!(
                "bound/default aimed at the global plan ({certified:.4} m/s): 2 % {}; bound {:?} m/s after {:.1} s",
                within.map_or("not reached".to_string(), |p| format!(
                    "at {:.1} s ({:.4} m/s)",
                    p.time_s, p.bound
                )),
                r.upper_bound,
                r.time_s
            )
        }
        Err(e) => eprintln!("bound/default aimed: {e}"),
    }
}

criterion_group!(benches, bound);
criterion_main!(benches);
