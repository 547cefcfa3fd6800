//! Time-reversal symmetry of the global planner's answer, and its competition with the paper's
//! exact procedure. In a horizontal plane with symmetric torque limits, a seam mirrored across
//! the x axis and run the other way has the same fastest motion (mirror it, then reverse it in
//! time: the torques are the same), and so has a full circle run cw and ccw: the certified
//! global speeds must agree.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // a broken setup aborts loudly here

mod common;

use std::f64::consts::{PI, TAU};

use common::Rng;
use redplan_core::{Direction, NoProgress, PathSpec, Plan, PlannerKind, Scenario, plan};

/// How near the speeds of symmetric seams must come (a fraction).
const SYMMETRIC_WITHIN: f64 = 0.005;

fn global(scenario: &Scenario) -> Plan {
    let p = plan(scenario, PlannerKind::Global, &NoProgress)
        .unwrap_or_else(|e| panic!("global on {}: {e}", scenario.name));
    assert!(
        p.certificate.ok,
        "{}: {:?}",
        scenario.name, p.certificate.failures
    );
    p
}

fn on(path: PathSpec) -> Scenario {
    let mut s = Scenario::paper();
    s.name = format!("{path:?}");
    s.path = path;
    s
}

/// The seam mirrored across the x axis and run the other way.
fn mirrored_and_reversed(path: &PathSpec) -> PathSpec {
    match *path {
        PathSpec::Circle {
            center: [x, y],
            radius,
            start_angle,
            direction,
            turns,
        } => {
            // The mirror runs the other sense from -start; run back, it starts where the mirror
            // ends and keeps the original sense.
            let sense = if direction == Direction::Ccw { 1.0 } else { -1.0 };
            PathSpec::Circle {
                center: [x, -y],
                radius,
                start_angle: -start_angle - sense * turns * TAU,
                direction,
                turns,
            }
        }
        PathSpec::Arc {
            center: [x, y],
            radius,
            start_angle,
            sweep,
        } => PathSpec::Arc {
            center: [x, -y],
            radius,
            start_angle: -start_angle - sweep,
            sweep,
        },
        ref other => panic!("no mirror for {other:?}"),
    }
}

/// A circle or an arc of a few mm radius within the paper arm's comfortable reach.
fn random_seam(rng: &mut Rng, arc: bool) -> PathSpec {
    let center = [rng.uniform(0.2, 0.33), rng.uniform(-0.12, 0.12)];
    let radius = rng.uniform(0.004, 0.012);
    let start_angle = rng.uniform(-PI, PI);
    let ccw = rng.uniform(0.0, 1.0) < 0.5;
    if arc {
        let sweep = rng.uniform(0.5 * PI, 1.5 * PI);
        PathSpec::Arc {
            center,
            radius,
            start_angle,
            sweep: if ccw { sweep } else { -sweep },
        }
    } else {
        PathSpec::Circle {
            center,
            radius,
            start_angle,
            direction: if ccw { Direction::Ccw } else { Direction::Cw },
            turns: 1.0,
        }
    }
}

fn assert_same_speed(a: &Plan, b: &Plan) {
    let (va, vb) = (a.speed, b.speed);
    assert!(
        (va - vb).abs() <= SYMMETRIC_WITHIN * va.max(vb),
        "{} m/s on {} but {} m/s on {}; contenders {:?} and {:?}",
        va,
        a.scenario.name,
        vb,
        b.scenario.name,
        a.stats.contenders,
        b.stats.contenders
    );
}

#[test]
#[cfg_attr(debug_assertions, ignore = "seconds unoptimised: run with --release")]
fn a_seam_and_its_mirror_run_the_other_way_get_the_same_global_speed() {
    let mut rng = Rng::new(38);
    for arc in [false, true] {
        let seam = random_seam(&mut rng, arc);
        let (forward, back) = (
            global(&on(seam.clone())),
            global(&on(mirrored_and_reversed(&seam))),
        );
        assert_same_speed(&forward, &back);
    }
}

#[test]
#[cfg_attr(debug_assertions, ignore = "seconds unoptimised: run with --release")]
fn a_full_circle_gets_the_same_global_speed_run_either_way() {
    // Where the own search misses the faster basin ccw (the greedy's motion cw, refined, finds
    // it; ccw that is the reversed greedy's).
    for (center, radius, start_angle) in [([0.3, -0.1], 0.005, 0.0)] {
        let turn = |direction| {
            global(&on(PathSpec::Circle {
                center,
                radius,
                start_angle,
                direction,
                turns: 1.0,
            }))
        };
        let (ccw, cw) = (turn(Direction::Ccw), turn(Direction::Cw));
        assert_same_speed(&ccw, &cw);
        // Each names the contender that won, a reversed one where the reversal won.
        for p in [&ccw, &cw] {
            let winner = if p.stats.source.is_empty() {
                "global"
            } else {
                p.stats.source.as_str()
            };
            let listed = p.stats.contenders.iter().find(|c| c.planner == winner);
            assert!(
                listed.is_some_and(|c| c.speed == p.speed),
                "{winner} at {} m/s not among {:?}",
                p.speed,
                p.stats.contenders
            );
        }
    }
}

/// The 10 mm circle at (0.25, 0): the paper's exact procedure (`carried = 0`) certifies more
/// than the global planner's own search there, and the global answer is never below it.
#[test]
#[cfg_attr(debug_assertions, ignore = "seconds unoptimised: run with --release")]
fn the_global_answer_is_never_below_the_exact_greedy_on_the_10_mm_circle() {
    let circle = on(PathSpec::Circle {
        center: [0.25, 0.0],
        radius: 0.01,
        start_angle: 0.0,
        direction: Direction::Ccw,
        turns: 1.0,
    });
    let mut exact = circle.clone();
    exact.planner.paper.carried = 0;
    let greedy = plan(&exact, PlannerKind::Paper, &NoProgress).expect("the exact greedy's plan");
    let answer = global(&circle);
    let own = answer.stats.own_speed.expect("the own search certifies");
    assert!(
        greedy.speed > own,
        "exact greedy {} m/s, own search {own} m/s",
        greedy.speed
    );
    assert!(
        answer.speed >= greedy.speed,
        "global {} m/s < exact greedy {} m/s ({:?})",
        answer.speed,
        greedy.speed,
        answer.stats.contenders
    );
    let listed = answer
        .stats
        .contenders
        .iter()
        .find(|c| c.planner == "paper (exact)")
        .expect("the exact greedy competes");
    assert_eq!(listed.speed, greedy.speed);
}

/// The reversed contenders depend on the scenario alone: one thread and two give the same plan.
#[test]
#[cfg_attr(debug_assertions, ignore = "seconds unoptimised: run with --release")]
fn a_plan_a_reversed_contender_wins_is_the_same_on_one_and_two_threads() {
    // An arc where the own search along the reversed arc wins.
    let arc = on(PathSpec::Arc {
        center: [0.3243, 0.1075],
        radius: 0.0045,
        start_angle: -2.608,
        sweep: -3.883,
    });
    let on_threads = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a thread pool")
            .install(|| global(&arc))
    };
    let (one, two) = (on_threads(1), on_threads(2));
    assert!(
        one.stats.source.contains("reversed"),
        "{:?}",
        one.stats.contenders
    );
    assert_eq!(one.speed, two.speed);
    assert_eq!(one.samples, two.samples);
    assert_eq!(one.stats.contenders, two.stats.contenders);
}
