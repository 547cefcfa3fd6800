//! Torque margin, robust plans against model error, and their replays in rapier2d with perturbed
//! arms: a plan made for the error box keeps the arm at each of its corners within its limits.
#![allow(clippy::panic)] // a broken setup aborts loudly here

use std::sync::OnceLock;

use redplan_core::planar::robust::ModelError;
use redplan_core::replay::closed_loop::{ClosedLoopSettings, Controller, closed_loop_replay};
use redplan_core::replay::{ReplaySettings, engine_torques};
use redplan_core::{Arm, NoProgress, Plan, PlannerKind, Scenario, plan};

fn planned(scenario: &Scenario) -> Plan {
    match plan(scenario, PlannerKind::Paper, &NoProgress) {
        Ok(p) => p,
        Err(e) => panic!("the scenario must plan: {e}"),
    }
}

fn nominal_plan() -> &'static Plan {
    static PLAN: OnceLock<Plan> = OnceLock::new();
    PLAN.get_or_init(|| planned(&Scenario::paper()))
}

/// The default scenario planned against +-5 % errors of every mass, centre of mass and inertia.
fn robust_plan() -> &'static Plan {
    static PLAN: OnceLock<Plan> = OnceLock::new();
    PLAN.get_or_init(|| {
        let mut s = Scenario::paper();
        s.planner.model_error = Some(ModelError::uniform(0.05));
        planned(&s)
    })
}

/// The robust plan with 1 % of each limit kept for the feedback of a controller: the robust plan
/// alone needs exactly the full limit at the box's upper corner (its binding corner), where any
/// transient of the feedback touches the limit.
fn robust_plan_with_headroom() -> &'static Plan {
    static PLAN: OnceLock<Plan> = OnceLock::new();
    PLAN.get_or_init(|| {
        let mut s = Scenario::paper();
        s.planner.model_error = Some(ModelError::uniform(0.05));
        s.planner.torque_margin = 0.01;
        planned(&s)
    })
}

#[test]
fn a_five_percent_margin_keeps_every_torque_within_95_percent_of_its_limit() {
    let mut s = Scenario::paper();
    s.planner.torque_margin = 0.05;
    let p = planned(&s);
    let cert = &p.certificate;
    assert!(cert.ok, "{:?}", cert.failures);
    let worst = cert
        .max_torque_ratio_full_limits
        .iter()
        .copied()
        .fold(0.0, f64::max);
    assert!(
        worst <= 0.95 * (1.0 + cert.tolerance),
        "worst ratio to the full limits {worst}"
    );
    // The ratio to the reduced limits is the same torques over 0.95 of each limit.
    for (reduced, full) in cert
        .max_torque_ratio
        .iter()
        .zip(&cert.max_torque_ratio_full_limits)
    {
        assert!((reduced * 0.95 - full).abs() < 1e-12, "{reduced} {full}");
    }
    let nominal = nominal_plan();
    assert!(p.speed < nominal.speed, "{} vs {}", p.speed, nominal.speed);
    // Torques scale with v^2 on the horizontal arm: 95 % of the torque buys sqrt(0.95) of the speed,
    // up to the paper planner's speed resolution.
    let expected = nominal.speed * 0.95_f64.sqrt();
    assert!((p.speed - expected).abs() < 0.01, "{} vs {expected}", p.speed);
}

/// The arms at the corners of the +-5 % box that rapier is asked about: every combination of the
/// link masses at +-5 % (2^n), and every parameter at its lowest and at its highest.
fn corner_arms(arm: &Arm) -> Vec<(String, Arm)> {
    let n = arm.dof();
    let mut out = Vec::new();
    for corner in 0..1u32 << n {
        let mut a = arm.clone();
        for (j, link) in a.links.iter_mut().enumerate() {
            link.mass *= if corner >> j & 1 == 1 { 1.05 } else { 0.95 };
        }
        out.push((format!("masses {corner:0n$b}"), a));
    }
    for (name, f) in [("all -5 %", 0.95), ("all +5 %", 1.05)] {
        let mut a = arm.clone();
        for link in &mut a.links {
            link.mass *= f;
            link.com *= f;
            link.inertia *= f;
        }
        out.push((name.to_string(), a));
    }
    out
}

/// The worst ratio, over the samples, of the torques rapier's arm `arm` needs for the plan's
/// motion to the arm's full limits.
fn engine_ratio(plan: &Plan, arm: &Arm) -> f64 {
    let torques = match engine_torques(&plan.samples, arm, &ReplaySettings::default()) {
        Ok(t) => t,
        Err(e) => panic!("{e}"),
    };
    torques
        .iter()
        .flat_map(|tau| arm.links.iter().zip(tau).map(|(l, t)| l.torque_ratio(*t)))
        .fold(0.0, f64::max)
}

#[test]
fn the_robust_plan_stays_within_the_limits_at_every_corner_and_the_nominal_plan_does_not() {
    let robust = robust_plan();
    assert!(robust.certificate.ok, "{:?}", robust.certificate.failures);
    let tolerance = robust.certificate.tolerance;
    let arm = Arm::paper();
    let mut nominal_worst: f64 = 0.0;
    for (name, corner) in corner_arms(&arm) {
        let r = engine_ratio(robust, &corner);
        assert!(
            r <= 1.0 + tolerance,
            "robust plan, corner {name}: rapier needs {r} of a limit"
        );
        let nominal = engine_ratio(nominal_plan(), &corner);
        eprintln!("corner {name}: rapier needs {r:.7} (robust plan), {nominal:.7} (nominal plan) of a limit");
        nominal_worst = nominal_worst.max(nominal);
    }
    assert!(
        nominal_worst > 1.01,
        "the nominal plan should exceed a limit at some corner (worst {nominal_worst})"
    );
    // The robust plan is slower: the price of the guarantee.
    assert!(robust.speed < nominal_plan().speed);
    let nominal_ratios = robust.certificate.max_nominal_torque_ratio.as_ref();
    assert!(
        nominal_ratios.is_some_and(|r| r.iter().all(|x| *x < 1.0)),
        "{nominal_ratios:?}"
    );
}

#[test]
fn closed_loop_with_five_percent_error_tracks_the_robust_plan_and_saturates_on_the_nominal() {
    for controller in [Controller::Pd, Controller::ComputedTorque] {
        let settings = ClosedLoopSettings {
            controller,
            ..ClosedLoopSettings::default()
        };
        let report = match closed_loop_replay(robust_plan_with_headroom(), &settings) {
            Ok(r) => r,
            Err(e) => panic!("{e}"),
        };
        assert!(
            report.max_hand_error < 1e-4,
            "{}: hand error {} m at t = {}",
            controller.name(),
            report.max_hand_error,
            report.worst_t
        );
        assert_eq!(report.saturated_steps, 0, "{}: {report:?}", controller.name());
        let nominal = match closed_loop_replay(nominal_plan(), &settings) {
            Ok(r) => r,
            Err(e) => panic!("{e}"),
        };
        assert!(
            nominal.saturated_steps > 0,
            "{}: the nominal plan at 100 % never saturated: {:?}",
            controller.name(),
            nominal.max_torque_ratio
        );
    }
}
