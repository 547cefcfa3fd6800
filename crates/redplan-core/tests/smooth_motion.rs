//! Smooth motion (docs/design.md, "Smooth motion"): torque-rate limits, the certificate's torque
//! rate of the written motion, and the global planner's C2 profile under those limits.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use redplan_core::planar::path::Direction;
use redplan_core::{NoProgress, Plan, PlannerKind, Scenario, certify, plan};

/// A few times each torque limit per 10 ms (N m/s): joint 3 binds on the default.
const RATE_LIMITS: [f64; 3] = [1920.0, 810.0, 30.0];

fn rate_limited(mut scenario: Scenario) -> Scenario {
    for (link, rate) in scenario
        .arm
        .planar_mut()
        .expect("a planar arm")
        .links
        .iter_mut()
        .zip(RATE_LIMITS)
    {
        link.torque_rate_max = Some(rate);
    }
    scenario
}

/// The largest |tau_i(k+1) - tau_i(k)| / (t(k+1) - t(k)) / limit_i over the written samples: by
/// the mean value theorem a lower bound on the motion's largest torque-rate ratio.
fn written_rate_ratio(plan: &Plan) -> f64 {
    let limits: Vec<f64> = plan
        .scenario
        .arm
        .planar()
        .expect("a planar arm")
        .links
        .iter()
        .map(|l| l.torque_rate_max.unwrap_or(f64::INFINITY))
        .collect();
    plan.samples
        .windows(2)
        .filter(|w| w[1].t > w[0].t)
        .flat_map(|w| {
            let dt = w[1].t - w[0].t;
            (0..limits.len()).map(move |i| (w[1].tau[i] - w[0].tau[i]).abs() / dt)
        })
        .enumerate()
        .map(|(k, rate)| rate / limits[k % limits.len()])
        .fold(0.0, f64::max)
}

/// The default scenario, and the same on a 10 mm circle elsewhere in the workspace, travelled
/// clockwise.
fn seams() -> [Scenario; 2] {
    let mut another = Scenario::paper();
    another.path = common::paths::turn([0.2, 0.1], 0.01, 1.0, Direction::Cw);
    [Scenario::paper(), another]
}

fn certified_rate_ratio(plan: &Plan) -> f64 {
    plan.certificate
        .max_torque_rate_ratio
        .iter()
        .map(|r| r.expect("every joint has a torque-rate limit"))
        .fold(0.0, f64::max)
}

#[test]
fn a_torque_rate_limit_is_validated_by_name() {
    for bad in [-5.0, 0.0, f64::NAN, f64::INFINITY] {
        let mut scenario = Scenario::paper();
        scenario.arm.planar_mut().expect("a planar arm").links[1].torque_rate_max = Some(bad);
        let err = scenario
            .validate()
            .expect_err("a bad torque-rate limit is refused");
        assert!(
            err.to_string().contains("arm.links[1].torque_rate_max"),
            "{bad}: the error names the field: {err}"
        );
    }
}

#[test]
fn the_bang_bang_paper_plan_fails_a_torque_rate_limit() {
    let unlimited = plan(&Scenario::paper(), PlannerKind::Paper, &NoProgress).expect("paper plan");
    assert!(unlimited.certificate.ok);
    assert!(
        unlimited.certificate.max_torque_rate_ratio.is_empty(),
        "without a limit the certificate reports no torque rate"
    );
    // The same written motion judged against torque-rate limits: Ra jumps every step.
    let cert = certify(
        &rate_limited(Scenario::paper()),
        unlimited.speed,
        &unlimited.samples,
    );
    assert!(!cert.ok, "a motion whose torque jumps passes a torque-rate limit");
    assert!(
        cert.failures.iter().any(|f| f.contains("torque jumps")),
        "{:?}",
        cert.failures
    );
    assert!(
        cert.max_torque_rate_ratio
            .iter()
            .any(|r| r == &Some(f64::INFINITY))
    );
}

/// Plans `scenario` with `kind` without and with the torque-rate limits and checks what every
/// rate-limited plan must show: certified, its torque rate within the limits (the certificate's,
/// and no written difference above it), no torque jump between two rows at one time, the limit
/// binding and costing speed. Returns the limited plan and its certified rate ratio.
fn check_rate_limited(scenario: Scenario, kind: PlannerKind) -> (Plan, f64) {
    let free = plan(&scenario, kind, &NoProgress).expect("plan without limits");
    let limited = plan(&rate_limited(scenario), kind, &NoProgress).expect("rate-limited plan");
    let cert = &limited.certificate;
    assert!(cert.ok, "{:?}", cert.failures);
    let certified = certified_rate_ratio(&limited);
    assert!(
        certified <= 1.0 + cert.tolerance,
        "certified torque-rate ratio {certified}"
    );
    let written = written_rate_ratio(&limited);
    assert!(
        written <= certified * (1.0 + 1e-6),
        "written differences {written} above certified {certified}"
    );
    for w in limited.samples.windows(2).filter(|w| w[1].t == w[0].t) {
        for (a, b) in w[0].tau.iter().zip(&w[1].tau) {
            assert!(
                (a - b).abs() < 1e-9,
                "the torque jumps at t = {}: {a} to {b}",
                w[0].t
            );
        }
    }
    assert!(
        certified > 0.9,
        "the torque-rate limit does not bind ({certified})"
    );
    assert!(limited.speed < free.speed, "{} vs {}", limited.speed, free.speed);
    (limited, certified)
}

/// The global planner's own search under the limits: its C2 profile has no knot at all, and the
/// certificate's rate agrees with the written torques' differences.
fn check_rate_limited_global(mut scenario: Scenario) {
    // Its own C2 profile, not the competing planners' motions.
    scenario.planner.global.include_other_planners = false;
    let (limited, certified) = check_rate_limited(scenario, PlannerKind::Global);
    assert!(
        limited.samples.windows(2).all(|w| w[1].t > w[0].t),
        "a C2 profile writes no knot where the acceleration could jump"
    );
    // The interpolant's jerk may overshoot where the profile's eta''' jumps, never by much.
    let written = written_rate_ratio(&limited);
    assert!(
        written >= 0.9 * certified,
        "written differences {written} far below certified {certified}"
    );
    assert!(
        certified > 0.99,
        "the speed is not at the rate limit ({certified})"
    );
}

#[test]
fn a_rate_limited_global_plan_keeps_its_torque_rates_on_both_seams() {
    seams().into_iter().for_each(check_rate_limited_global);
}

#[test]
fn a_smooth_global_profile_without_limits_is_certified_and_close_to_the_c1_one() {
    let mut scenario = Scenario::paper();
    scenario.planner.global.include_other_planners = false;
    let c1 = plan(&scenario, PlannerKind::Global, &NoProgress).expect("C1 plan");
    scenario.planner.global.smooth = true;
    let c2 = plan(&scenario, PlannerKind::Global, &NoProgress).expect("C2 plan");
    assert!(c2.certificate.ok, "{:?}", c2.certificate.failures);
    assert!(
        c2.samples.windows(2).all(|w| w[1].t > w[0].t),
        "a C2 profile writes no knot where the acceleration jumps"
    );
    // Smoothness costs little speed; the C1 profile is its own search's optimum.
    assert!(
        c2.speed <= c1.speed * (1.0 + 1e-9) && c2.speed > 0.98 * c1.speed,
        "{} vs {}",
        c2.speed,
        c1.speed
    );
}

/// The paper planner under the limits: Ra ramps (no torque jump at step ends) and the greedy's
/// chord check keeps the certified rate within the limits.
fn check_rate_limited_paper(scenario: Scenario) {
    check_rate_limited(scenario, PlannerKind::Paper);
}

#[test]
fn a_rate_limited_paper_plan_ramps_ra_within_the_limits_on_both_seams() {
    seams().into_iter().for_each(check_rate_limited_paper);
}
