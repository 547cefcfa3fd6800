//! A seeded randomised sweep: on every scenario the global planner's certified speed is at least
//! each other planner's (each run on its own), and every plan is certified. Light settings keep
//! the default run short; `--ignored` runs a larger sweep at the default settings.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::f64::consts::PI;

use redplan_core::planar::path::Direction;
use redplan_core::{NoProgress, PathSpec, PlannerKind, Scenario, plan};

/// SplitMix64, as in the crate's own tests.
struct Rng(u64);

impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        lo + (hi - lo) * ((z >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// A reachable centre for a feature of size `r` (the paper arm reaches 0 to 0.4 m).
fn centre(rng: &mut Rng, r: f64) -> [f64; 2] {
    let d = rng.uniform(0.12 + r, 0.36 - r);
    let a = rng.uniform(-PI, PI);
    [d * a.cos(), d * a.sin()]
}

/// Scenario `k` of the sweep: circles of 2 to `max_radius` m both ways, lines, arcs, rounded
/// rectangles, some in a vertical plane, one with joint speed limits.
fn scenario(rng: &mut Rng, k: usize, max_radius: f64) -> Scenario {
    let mut s = Scenario::paper();
    s.name = format!("sweep {k}");
    s.path = match k % 5 {
        0 | 1 => {
            // Log-uniform from 2 mm up, the first circle at the largest radius.
            let r = if k == 0 {
                max_radius
            } else {
                (rng.uniform(0.002_f64.ln(), max_radius.ln())).exp()
            };
            PathSpec::Circle {
                center: centre(rng, r),
                radius: r,
                start_angle: rng.uniform(-PI, PI),
                direction: if k.is_multiple_of(2) {
                    Direction::Ccw
                } else {
                    Direction::Cw
                },
                turns: 1.0,
            }
        }
        2 => {
            let c = centre(rng, 0.02);
            let (a, half) = (rng.uniform(-PI, PI), rng.uniform(0.005, 0.02));
            PathSpec::Line {
                start: [c[0] - half * a.cos(), c[1] - half * a.sin()],
                end: [c[0] + half * a.cos(), c[1] + half * a.sin()],
            }
        }
        3 => {
            let r = rng.uniform(0.003, max_radius);
            PathSpec::Arc {
                center: centre(rng, r),
                radius: r,
                start_angle: rng.uniform(-PI, PI),
                sweep: rng.uniform(1.0, 5.0) * if k.is_multiple_of(2) { 1.0 } else { -1.0 },
            }
        }
        _ => {
            let (w, h) = (rng.uniform(0.01, 0.03), rng.uniform(0.008, 0.02));
            PathSpec::RoundedRectangle {
                center: centre(rng, 0.02),
                width: w,
                height: h,
                corner_radius: rng.uniform(0.002, 0.5 * h.min(w)),
                direction: Direction::Ccw,
            }
        }
    };
    if k % 7 == 3 {
        s.arm.planar_mut().expect("a planar arm").gravity = 9.81;
    }
    if k == 11 {
        s.arm.planar_mut().expect("a planar arm").links[2].velocity_max = Some(40.0);
    }
    s
}

fn light(mut s: Scenario) -> Scenario {
    let p = &mut s.planner.paper;
    p.eta_count = 12;
    p.rv_count = 9;
    p.speed_resolution = 0.01;
    let g = &mut s.planner.global;
    g.stages = 12;
    g.eta_cells = 32;
    g.deta_cells = 21;
    g.controls = 5;
    g.refine_subdivisions = 4;
    g.refine_iterations = 20;
    s.planner.baseline.eta_count = 90;
    s.planner.baseline.samples = 200;
    s
}

fn sweep(count: usize, max_radius: f64, settings: impl Fn(Scenario) -> Scenario) {
    let mut rng = Rng(2026);
    let mut table = Vec::new();
    for k in 0..count {
        let s = settings(scenario(&mut rng, k, max_radius));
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
