//! The seeded scenarios of the randomised sweep (the same generator and seed as
//! tests/global_sweep.rs, whose copy can switch to this module), for tests that need the sweep's
//! scenarios without its planner comparison.
#![allow(dead_code)]

use std::f64::consts::PI;

use redplan_core::planar::path::Direction;
use redplan_core::{PathSpec, Scenario};

/// SplitMix64, as in the crate's own tests.
pub struct Rng(pub u64);

impl Rng {
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        lo + (hi - lo) * ((z >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// A reachable centre for a feature of size `r` (the paper arm reaches 0 to 0.4 m).
pub fn centre(rng: &mut Rng, r: f64) -> [f64; 2] {
    let d = rng.uniform(0.12 + r, 0.36 - r);
    let a = rng.uniform(-PI, PI);
    [d * a.cos(), d * a.sin()]
}

/// Scenario `k` of the sweep: circles of 2 to `max_radius` m both ways, lines, arcs, rounded
/// rectangles, some in a vertical plane, one with joint speed limits.
pub fn scenario(rng: &mut Rng, k: usize, max_radius: f64) -> Scenario {
    let mut s = Scenario::paper();
    s.name = format!("sweep {k}");
    s.path = match k % 5 {
        0 | 1 => {
            let r = rng.uniform(0.002, max_radius);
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
