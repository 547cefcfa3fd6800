//! Cost of the rapier2d replay (`redplan verify`) of a plan: engine inverse dynamics at every
//! sample plus the open-loop forward replay.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use redplan_core::replay::{ReplaySettings, replay};
use redplan_core::{NoProgress, PlannerKind, Scenario, plan};

fn replay_cost(c: &mut Criterion) {
    let Ok(fixed) = plan(&Scenario::paper(), PlannerKind::Fixed, &NoProgress) else {
        eprintln!("the fixed-orientation planner found no plan; nothing to replay");
        return;
    };
    let mut group = c.benchmark_group("replay");
    group.sample_size(10).measurement_time(Duration::from_secs(10));
    let default = ReplaySettings::default();
    let one_substep = ReplaySettings {
        substeps: 1,
        ..default
    };
    for (name, settings) in [("default", default), ("one_substep", one_substep)] {
        group.bench_function(
            format!("fixed_plan_{}_samples/{name}", fixed.samples.len()),
            |b| b.iter(|| replay(black_box(&fixed), black_box(&settings))),
        );
    }
    group.finish();
}

criterion_group!(benches, replay_cost);
criterion_main!(benches);
