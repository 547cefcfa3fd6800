//! Criterion benchmarks of the paper planner's pieces on the embedded default scenario: one
//! prohibited-area bound evaluation, one greedy rollout, and the whole speed search.
#![allow(clippy::panic)] // a broken setup aborts loudly here

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use redplan_core::planar::kinematics::Elbow;
use redplan_core::planner::paper::Roller;
use redplan_core::prohibited::ra_bounds;
use redplan_core::task::{ArmTask, PlanarTask, PreparedTask, prepare};
use redplan_core::{NoProgress, PlannerKind, Scenario, plan};

/// The default scenario's 3-link task and path.
fn paper_task() -> (Scenario, PlanarTask<3>, redplan_core::Path) {
    let scenario = Scenario::paper();
    let (task, path) = prepare(&scenario).unwrap_or_else(|e| panic!("{e}"));
    let PreparedTask::Planar3(task) = task else {
        panic!("the paper's arm has 3 links")
    };
    let redplan_core::ScenarioPath::Planar(path) = path else {
        panic!("the paper's path is planar")
    };
    (scenario, task, path)
}

fn bound_evaluation(c: &mut Criterion) {
    let (_, task, path) = paper_task();
    let s = 0.01;
    let point = path.at(s);
    let v = 1.1;
    c.bench_function("bounds: F and G at one state (IK, A^-1, U, two RNEA)", |b| {
        b.iter(|| {
            let pose = task
                .pose(s, &point, black_box(0.3), Elbow::Positive)
                .unwrap_or_else(|| panic!("reach"));
            let js = task.joint_state(&pose, &point, v, black_box(2.0), 0.0);
            let qdd_free = js.qdd - js.null * js.ra();
            black_box(ra_bounds(&task, &pose, &js.qd, &qdd_free))
        })
    });
}

fn one_rollout(c: &mut Criterion) {
    let (scenario, task, path) = paper_task();
    let roller = Roller::new(&task, &path, &scenario.planner.paper, 1.1, Elbow::Positive);
    // An initial state that reaches the end of the circle at 1.1 m/s.
    let seeds = (0..48).flat_map(|i| (0..41).map(move |j| (i, j)));
    let start = seeds
        .filter_map(|(i, j)| {
            let eta0 = -std::f64::consts::PI + std::f64::consts::TAU * i as f64 / 48.0;
            let rv0 = -100.0 + 5.0 * j as f64;
            roller.initial_state(eta0, rv0)
        })
        .find(|st| {
            matches!(
                roller.rollout(*st),
                redplan_core::planner::paper::RolloutEnd::Reached { .. }
            )
        })
        .unwrap_or_else(|| panic!("some seed reaches the end at 1.1 m/s"));
    c.bench_function("paper: one full rollout at 1.1 m/s", |b| {
        b.iter(|| black_box(roller.rollout(black_box(start))))
    });
}

fn whole_search(c: &mut Criterion) {
    let scenario = Scenario::paper();
    let mut group = c.benchmark_group("paper");
    group.sample_size(10);
    group.bench_function("whole default search (all threads)", |b| {
        b.iter(|| black_box(plan(&scenario, PlannerKind::Paper, &NoProgress).map(|p| p.speed)))
    });
    group.finish();
}

criterion_group!(benches, bound_evaluation, one_rollout, whole_search);
criterion_main!(benches);
