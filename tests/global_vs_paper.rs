//! The global planner against the paper's greedy on paths other than the default: it is never
//! slower, and both certify. (The full sweep with timings is `examples/sweep.rs` in redplan-core.)

#![allow(clippy::panic, clippy::expect_used)] // a broken setup aborts loudly here

use redplan_core::planar::path::Direction;
use redplan_core::scenario::PathSpec;
use redplan_core::{NoProgress, PlannerKind, Scenario, plan};

fn speeds(scenario: &Scenario) -> (f64, f64) {
    let run = |kind| match plan(scenario, kind, &NoProgress) {
        Ok(p) => {
            assert!(p.certificate.ok, "{kind}: {:?}", p.certificate.failures);
            p
        }
        Err(e) => panic!("{kind} on {}: {e}", scenario.name),
    };
    let (paper, global) = (run(PlannerKind::Paper).speed, run(PlannerKind::Global));
    // The greedy's motion is refined exactly when it is competitive (within 1 % of the own
    // search, or faster): on straight seams it is, and that is what keeps the answer above it.
    let refined = global
        .stats
        .contenders
        .iter()
        .any(|c| c.planner == "paper, refined");
    if let Some(own) = global.stats.own_speed {
        assert_eq!(
            refined,
            paper >= 0.99 * own,
            "{}: paper {paper}, own search {own}, contenders {:?}",
            scenario.name,
            global.stats.contenders
        );
    }
    (paper, global.speed)
}

fn circle_at(x: f64, y: f64) -> Scenario {
    let mut s = Scenario::paper();
    s.name = format!("5 mm circle at ({x}, {y})");
    s.path = PathSpec::Circle {
        center: [x, y],
        radius: 0.005,
        start_angle: 0.0,
        direction: Direction::Ccw,
        turns: 1.0,
    };
    s
}

#[test]
fn global_is_never_slower_than_the_paper_planner_off_the_default() {
    let mut vertical = Scenario::paper();
    vertical.name = "default circle in a vertical plane".to_string();
    vertical.arm.planar_mut().expect("a planar arm").gravity = 9.81;
    // (0.35, 0) is where the greedy comes closest; (0.2, 0.1) where it falls well short.
    for scenario in [circle_at(0.35, 0.0), circle_at(0.2, 0.1), vertical] {
        let (paper, global) = speeds(&scenario);
        assert!(
            global >= paper,
            "{}: global {global} < paper {paper}",
            scenario.name
        );
    }
}

/// Paths larger than the default, a 10 mm circle at (0.25, 0) and a 100 mm line from
/// (0.2, -0.05) to (0.3, 0.05), where the global planner must still match the greedy.
#[test]
fn global_is_never_slower_than_the_paper_planner_on_a_larger_circle_and_a_line() {
    let mut circle = circle_at(0.25, 0.0);
    circle.name = "10 mm circle at (0.25, 0)".to_string();
    if let PathSpec::Circle { radius, .. } = &mut circle.path {
        *radius = 0.01;
    }
    let mut line = Scenario::paper();
    line.name = "100 mm line from (0.2, -0.05) to (0.3, 0.05)".to_string();
    line.path = PathSpec::Line {
        start: [0.2, -0.05],
        end: [0.3, 0.05],
    };
    for scenario in [circle, line] {
        let (paper, global) = speeds(&scenario);
        assert!(
            global >= paper,
            "{}: global {global} < paper {paper}",
            scenario.name
        );
    }
}
