//! The proven upper bound against certified motions on the seeded sweep's scenarios: no planner
//! may certify a speed above a proven bound. Without joint speed limits the bound proves little
//! at light settings (docs/bound.md), so every scenario here also limits each joint to 12 rad/s,
//! which makes the bound finite at a coarse resolution and the comparison a real one.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod support;

use redplan_core::bound::{BoundSettings, upper_bound};
use redplan_core::{Error, NoProgress, PlannerKind, plan};
use support::sweep::{light, scenarios};

/// Scenarios of the sweep taken (its first ones, in its order and with its seed).
const COUNT: usize = 6;

#[test]
#[cfg_attr(debug_assertions, ignore = "minutes unoptimised: run with --release")]
fn the_bound_is_above_every_certified_speed_on_the_sweep() {
    let settings = BoundSettings {
        time_budget_s: 120.0,
        eta_cells: 64,
        deta_cells: 32,
        stages: 8,
        levels: 1,
        tolerance: 0.01,
        ..BoundSettings::default()
    };
    let mut proven = 0;
    for mut s in scenarios(0.012).take(COUNT).map(light) {
        for link in &mut s.arm.planar_mut().expect("a planar arm").links {
            link.velocity_max = Some(link.velocity_max.map_or(12.0, |v| v.min(12.0)));
        }
        let certified = plan(&s, PlannerKind::Global, &NoProgress)
            .unwrap_or_else(|e| panic!("{}: {:?}: the global planner fails: {e}", s.name, s.path));
        assert!(certified.certificate.ok);
        let report = match upper_bound(&s, &settings, &NoProgress) {
            Ok(r) => r,
            // Refusing (no eta' range proven) is allowed; a wrong bound is not.
            Err(e @ Error::Unsupported { .. }) => {
                eprintln!("{}: certified {:.4}, bound refused: {e}", s.name, certified.speed);
                continue;
            }
            Err(e) => panic!("{}: {e}", s.name),
        };
        eprintln!(
            "{}: {:?}: certified {:.4} m/s, bound {:?} m/s ({:.1} s)",
            s.name, s.path, certified.speed, report.upper_bound, report.time_s
        );
        if let Some(bound) = report.upper_bound {
            assert!(
                bound >= certified.speed,
                "{}: {:?}: bound {bound} below the certified {}",
                s.name,
                s.path,
                certified.speed
            );
            proven += 1;
        }
    }
    // At least half of the scenarios get a bound, so the comparison above is not vacuous (the
    // paths farthest from the base are refused: no eta' range is proven there).
    assert!(
        proven * 2 >= COUNT,
        "only {proven} of {COUNT} scenarios got a bound"
    );
}
