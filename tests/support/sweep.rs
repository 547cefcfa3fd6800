//! The seeded randomised sweep of planar scenarios: the paper's arm on circles, lines, arcs and
//! rounded rectangles drawn across its workspace. tests/global_sweep.rs compares the planners on
//! it, tests/bound_sweep.rs the proven bound, and scripts/compare-plans.sh plans its first
//! scenarios with two builds (written out by crates/redplan-core/examples/write_sweep.rs).

use std::f64::consts::PI;

use redplan_core::{Direction, PathSpec, Scenario};

use super::rng::Rng;

/// The seed of every sweep.
pub const SEED: u64 = 2026;

/// The sweep's scenarios in order (named `sweep K`), drawn from [`SEED`], with circle and arc
/// radii up to `max_radius` (m).
pub fn scenarios(max_radius: f64) -> impl Iterator<Item = Scenario> {
    let mut rng = Rng::new(SEED);
    (0..).map(move |k| scenario(&mut rng, k, max_radius))
}

/// A reachable centre for a feature of size `r` (the paper arm reaches 0 to 0.4 m).
fn centre(rng: &mut Rng, r: f64) -> [f64; 2] {
    let d = rng.uniform(0.12 + r, 0.36 - r);
    let a = rng.uniform(-PI, PI);
    [d * a.cos(), d * a.sin()]
}

/// Scenario `k` of the sweep: circles of 2 mm to `max_radius` both ways, lines, arcs, rounded
/// rectangles, some in a vertical plane (gravity), the twelfth with a joint speed limit.
fn scenario(rng: &mut Rng, k: usize, max_radius: f64) -> Scenario {
    let mut s = Scenario::paper();
    s.name = format!("sweep {k}");
    s.path = match k % 5 {
        0 | 1 => {
            // Log-uniform from 2 mm up, so small circles are as common as large ones; the first
            // circle at the largest radius, so every sweep includes its hardest-to-reach circle.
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
    if let Some(arm) = s.arm.planar_mut() {
        if k % 7 == 3 {
            arm.gravity = 9.81;
        }
        if k == 11 {
            arm.links[2].velocity_max = Some(40.0);
        }
    }
    s
}

/// Coarse planner settings that keep a sweep's run to seconds per scenario.
pub fn light(mut s: Scenario) -> Scenario {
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
