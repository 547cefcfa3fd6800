//! Quick look at the global planner on the default scenario: DP speed, refined speed, time.
use std::time::Instant;
use redplan_core::planner::global::optimise;
use redplan_core::{NoProgress, Scenario};
fn main() {
    let mut s = Scenario::paper();
    let args: Vec<String> = std::env::args().collect();
    for a in &args[1..] {
        let (k, v) = a.split_once('=').unwrap();
        let g = &mut s.planner.global;
        match k {
            "stages" => g.stages = v.parse().unwrap(),
            "eta" => g.eta_cells = v.parse().unwrap(),
            "deta" => g.deta_cells = v.parse().unwrap(),
            "range" => { let r: f64 = v.parse().unwrap(); g.deta_range = [-r, r] }
            "controls" => g.controls = v.parse().unwrap(),
            "amax" => g.ddeta_max = v.parse().unwrap(),
            "checks" => g.checks_per_stage = v.parse().unwrap(),
            "iters" => g.refine_iterations = v.parse().unwrap(),
            "sub" => g.refine_subdivisions = v.parse().unwrap(),
            "periodic" => s.planner.periodic = v == "1",
            "gravity" => s.arm.gravity = v.parse().unwrap(),
            "cx" | "cy" => {
                if let redplan_core::PathSpec::Circle { center, .. } = &mut s.path {
                    center[if k == "cx" { 0 } else { 1 }] = v.parse().unwrap();
                }
            }
            _ => panic!("{k}"),
        }
    }
    let path = s.build_path().unwrap();
    let t = Instant::now();
    let o = optimise(&s, &path, &NoProgress).unwrap();
    println!("dp {:.4} refined {:.4} work {} time {:.3}s elbow {:?}", o.dp_speed, o.speed, o.work, t.elapsed().as_secs_f64(), o.profile.elbow);
}
