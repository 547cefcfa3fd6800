//! A seeded randomised sweep: on every scenario the global planner's certified speed is at least
//! each other planner's (each run on its own), and every plan is certified. Light settings keep
//! the default run short; `--ignored` runs a larger sweep at the default settings.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod support;

use redplan_core::{NoProgress, PlannerKind, Scenario, plan};
use support::sweep::{light, scenarios};

fn sweep(count: usize, max_radius: f64, settings: impl Fn(Scenario) -> Scenario) {
    let mut table = Vec::new();
    for s in scenarios(max_radius).take(count).map(settings) {
        let global = match plan(&s, PlannerKind::Global, &NoProgress) {
            Ok(p) => p,
            Err(e) => panic!("{}: {:?}: the global planner fails: {e}", s.name, s.path),
        };
        assert!(
            global.certificate.ok,
            "{}: {:?}",
            s.name, global.certificate.failures
        );
        let mut row = vec![global.speed];
        for other in [PlannerKind::Paper, PlannerKind::Pinv, PlannerKind::Fixed] {
            match plan(&s, other, &NoProgress) {
                Ok(p) => {
                    assert!(p.certificate.ok);
                    assert!(
                        global.speed >= p.speed,
                        "{}: {:?}: global {} below {other} {}",
                        s.name,
                        s.path,
                        global.speed,
                        p.speed
                    );
                    row.push(p.speed);
                }
                Err(e) => {
                    assert!(!e.is_bad_input(), "{}: {e}", s.name);
                    row.push(0.0);
                }
            }
        }
        table.push((s.name.clone(), row, global.stats.own_speed));
    }
    for (name, row, own) in &table {
        eprintln!(
            "{name}: global {:.4} (own {:?}) paper {:.4} pinv {:.4} fixed {:.4}",
            row[0], own, row[1], row[2], row[3]
        );
    }
}

#[test]
#[cfg_attr(debug_assertions, ignore = "minutes unoptimised: run with --release")]
fn global_is_never_below_another_planner_on_a_randomised_sweep() {
    sweep(30, 0.05, light);
}

#[test]
#[ignore = "a larger sweep at the default settings, for benchmarking (minutes)"]
fn global_is_never_below_another_planner_on_a_larger_sweep() {
    sweep(60, 0.05, |s| s);
}
