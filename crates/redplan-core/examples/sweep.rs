//! Paper planner against the global planner on a sweep of paths: circle centres across the
//! workspace, a rounded-rectangle seam and the vertical plane with gravity. For the global planner
//! it shows its own search's certified speed, the final one (the fastest of its own and the other
//! planners' motions) and the resolution its own search reached.
//!
//! `cargo run --release -p redplan-core --example sweep [-- --global-only] [--subdivisions N]`

use std::time::Instant;

#[path = "../../../tests/support/paths.rs"]
mod paths;

use redplan_core::planner::PlannerKind;
use redplan_core::{NoProgress, Scenario, plan};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let global_only = args.iter().any(|a| a == "--global-only");
    let mut base = Scenario::paper();
    if let Some(n) = args
        .iter()
        .position(|a| a == "--subdivisions")
        .and_then(|i| args.get(i + 1))
        .and_then(|n| n.parse().ok())
    {
        base.planner.global.refine_subdivisions = n;
    }
    let mut cases: Vec<(String, Scenario)> = Vec::new();
    cases.push(("default".into(), base.clone()));
    let mut periodic = base.clone();
    periodic.planner.periodic = true;
    cases.push(("default, periodic".into(), periodic));
    for (x, y) in [
        (0.15, 0.0),
        (0.2, 0.1),
        (0.3, 0.05),
        (0.35, 0.0),
        (0.1, 0.2),
        (0.2, -0.15),
        (0.3, -0.1),
    ] {
        let mut s = base.clone();
        s.path = paths::circle([x, y], 0.005);
        cases.push((format!("circle at ({x}, {y})"), s));
    }
    let mut rect = base.clone();
    rect.path = paths::rounded_rectangle(0.04, 0.02, 0.005);
    cases.push(("rounded rectangle 40 x 20 mm".into(), rect));
    let mut gravity = base.clone();
    if let Some(arm) = gravity.arm.planar_mut() {
        arm.gravity = 9.81;
    }
    cases.push(("default, gravity 9.81".into(), gravity));
    println!(
        "{:<34} {:>10} {:>8} {:>10} {:>10} {:>8} {:>8}  resolution of the own search",
        "case", "paper m/s", "time s", "own m/s", "global m/s", "time s", "gain %"
    );
    for (name, scenario) in cases {
        let run = |kind| {
            let t = Instant::now();
            let r = plan(&scenario, kind, &NoProgress);
            (r, t.elapsed().as_secs_f64())
        };
        let (g, gt) = run(PlannerKind::Global);
        let (p, pt) = if global_only || scenario.planner.periodic {
            (
                Err(redplan_core::Error::Unsupported {
                    what: "skipped".into(),
                }),
                0.0,
            )
        } else {
            run(PlannerKind::Paper)
        };
        fn show(r: Result<f64, &redplan_core::Error>) -> String {
            match r {
                Ok(v) => format!("{v:.4}"),
                Err(redplan_core::Error::Unsupported { .. }) => "-".to_string(),
                Err(_) => "none".to_string(),
            }
        }
        fn speed(r: &redplan_core::Result<redplan_core::Plan>) -> Result<f64, &redplan_core::Error> {
            r.as_ref().map(|p| p.speed)
        }
        let gain = match (speed(&p), speed(&g)) {
            (Ok(p), Ok(g)) => format!("{:+.1}", 100.0 * (g / p - 1.0)),
            _ => "-".to_string(),
        };
        if let Err(e) = &g {
            eprintln!("{name}: global: {e}");
        }
        let own = g
            .as_ref()
            .ok()
            .and_then(|p| p.stats.own_speed)
            .map_or_else(|| "none".to_string(), |v| format!("{v:.4}"));
        let resolution = g.as_ref().map_or("", |p| p.stats.resolution.as_str());
        println!(
            "{name:<34} {:>10} {pt:>8.2} {own:>10} {:>10} {gt:>8.2} {gain:>8}  {resolution}",
            show(speed(&p)),
            show(speed(&g))
        );
    }
}
