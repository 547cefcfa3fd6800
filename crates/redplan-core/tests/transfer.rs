//! Plans from a given joint configuration (`[run] start`) and back to one (`[run] end`): the
//! transfers in joint space before the run-in and after the run-out, judged from the written
//! samples (the first at `start` at rest, the last at `end` at rest), by the certificate, and
//! by rapier's inverse dynamics of the same motion.
#![allow(clippy::panic, clippy::expect_used, clippy::unwrap_used)]

use redplan_core::planar::kinematics::forward_kinematics;
use redplan_core::planner::PlannerKind;
use redplan_core::replay::{HAND_DRIFT_LIMIT, ReplaySettings, replay};
use redplan_core::{NoProgress, Plan, Scenario, certify, plan};

fn example(name: &str) -> Scenario {
    Scenario::from_file(format!(
        "{}/../../examples/scenarios/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

fn with_home(mut scenario: Scenario, home: &[f64]) -> Scenario {
    scenario.run.start = Some(home.to_vec());
    scenario.run.end = Some(home.to_vec());
    scenario
}

/// The first sample at `start` and the last at `end`, both at rest; the transfers named in the
/// plan where the samples hold still on the path (sd = sdd = 0) while the joints move; the path
/// motion that of the plan without them, later by the first transfer's time.
fn assert_transfers(with: &Plan, without: &Plan, home: &[f64]) {
    assert!(with.certificate.ok, "{:?}", with.certificate.failures);
    assert!(certify(&with.scenario, with.speed, &with.samples).ok);
    assert_eq!(with.speed, without.speed);
    let (first, last) = (&with.samples[0], with.samples.last().unwrap());
    assert_eq!(first.t, 0.0);
    for sample in [first, last] {
        assert_eq!(sample.q, home);
        assert!(sample.qd.iter().all(|x| *x == 0.0), "qd = {:?}", sample.qd);
    }
    let run = with.run.as_ref().unwrap();
    let [t0, t1] = run.transfer_in.expect("a transfer from run.start");
    let [t2, t3] = run.transfer_out.expect("a transfer to run.end");
    assert_eq!(t0, 0.0);
    assert!(t1 > 0.0 && t3 > t2);
    assert!((t3 - last.t).abs() < 1e-12 && (run.duration - last.t).abs() < 1e-12);
    let before = without.run.as_ref().unwrap();
    for i in 0..2 {
        assert!((run.seam_interval[i] - before.seam_interval[i] - t1).abs() < 1e-9);
        assert!((with.certificate.seam_interval.unwrap()[i] - run.seam_interval[i]).abs() < 1e-9);
    }
    let transfer = |x: &&redplan_core::Sample| x.t < t1 || x.t > t2;
    let moving = with.samples.iter().filter(transfer).collect::<Vec<_>>();
    assert!(moving.len() > 100);
    for x in &moving {
        assert_eq!((x.sd, x.sdd), (Some(0.0), Some(0.0)));
    }
    // Between the transfers, the motion of the plan without them, up to whole turns.
    let path: Vec<_> = with.samples.iter().filter(|x| !transfer(x)).collect();
    let on_path: Vec<_> = path
        .iter()
        .skip_while(|x| x.sd == Some(0.0) && x.sdd == Some(0.0))
        .collect();
    let mut matched = 0;
    for (a, b) in on_path.iter().zip(&without.samples) {
        if a.sd == Some(0.0) && a.sdd == Some(0.0) {
            break;
        }
        assert!((a.t - t1 - b.t).abs() < 1e-9 && a.s == b.s);
        for (qa, qb) in a.q.iter().zip(&b.q) {
            let turns = (qa - qb) / std::f64::consts::TAU;
            assert!((turns - turns.round()).abs() < 1e-9, "{qa} vs {qb}");
        }
        assert_eq!(a.tau, b.tau);
        matched += 1;
    }
    assert_eq!(matched, without.samples.len());
}

/// The example planned from `home` and back, checked against its plan without.
fn planned_from_home(name: &str, planner: PlannerKind, home: &[f64]) -> Plan {
    let without = plan(&example(name), planner, &NoProgress).unwrap();
    let with = plan(&with_home(example(name), home), planner, &NoProgress).unwrap();
    assert_transfers(&with, &without, home);
    with
}

/// rapier's inverse dynamics of the written motion: its torques agree with the plan's and stay
/// within the limits, the transfers included.
fn assert_engine_torques(plan: &Plan, settings: &ReplaySettings) {
    let report = replay(plan, settings).expect("the replay runs");
    let agreement = report.limits.torque_agreement;
    for (i, d) in report.torque_difference.iter().enumerate() {
        assert!(*d <= agreement, "joint {}: {d} > {agreement}", i + 1);
    }
    for r in &report.engine_torque_ratio {
        assert!(*r <= 1.0 + 1e-3, "{:?}", report.engine_torque_ratio);
    }
}

#[test]
fn the_paper_cell_from_a_home_configuration_and_back_certifies() {
    let home = [0.0, -1.2, 2.0];
    let with = planned_from_home("paper-cell", PlannerKind::Paper, &home);
    // The hand written where q puts it in the transfers too.
    let arm = with.scenario.planar_arm("test").unwrap();
    for x in &with.samples {
        let hand = forward_kinematics(arm, &x.q);
        assert!((hand[0] - x.x).abs() < 1e-12 && (hand[1] - x.y).abs() < 1e-12);
    }
    assert_engine_torques(&with, &ReplaySettings::default());
    assert!(replay(&with, &ReplaySettings::default()).unwrap().ok());
}

#[test]
fn the_ur5_weld_cell_from_its_home_configuration_and_back_certifies() {
    let home = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0];
    let with = planned_from_home("ur5-weld-cell", PlannerKind::Fixed, &home);
    let clearance = with.scenario.collision.as_ref().unwrap().clearance;
    assert!(with.certificate.proven_clearance.unwrap() >= clearance);
    assert_engine_torques(&with, &ReplaySettings::quick());
    assert_replay_passes_and_a_perturbed_plan_fails(&with, 1.01);
}

/// The open-loop replay of `plan` (its torques, and between samples the torque of the quintic
/// through them) keeps the hand on the plan; with every torque `factor` times the plan's (within
/// what the engine's inverse dynamics allows of a planar arm, 1 %) the hand drifts off.
fn assert_replay_passes_and_a_perturbed_plan_fails(plan: &Plan, factor: f64) {
    let settings = ReplaySettings::default();
    let report = replay(plan, &settings).unwrap();
    assert!(report.ok(), "{:?}", report.failures());
    assert!(
        report.hand_drift < 0.5 * HAND_DRIFT_LIMIT,
        "{:e}",
        report.hand_drift
    );
    let mut perturbed = plan.clone();
    for x in &mut perturbed.samples {
        x.tau.iter_mut().for_each(|t| *t *= factor);
    }
    let report = replay(&perturbed, &settings).unwrap();
    assert!(!report.ok());
    assert!(
        report.hand_drift > HAND_DRIFT_LIMIT,
        "torques x {factor}: the hand drifts {:e} m",
        report.hand_drift
    );
}

/// A long transfer from one configuration to another (the motion of the plan's quintics, whose
/// torque is not linear between samples) passes the open-loop replay.
#[test]
fn the_paper_cell_from_one_configuration_to_another_passes_the_replay() {
    let mut scenario = example("paper-cell");
    scenario.run.start = Some(vec![0.0, -1.2, 2.0]);
    scenario.run.end = Some(vec![-0.3, -1.4, 2.2]);
    let with = plan(&scenario, PlannerKind::Paper, &NoProgress).unwrap();
    assert!(with.certificate.ok, "{:?}", with.certificate.failures);
    assert!(with.run.as_ref().unwrap().transfer_out.is_some());
    assert_replay_passes_and_a_perturbed_plan_fails(&with, 1.005);
}

#[test]
fn a_transfer_that_leaves_run_start_fails_the_certificate() {
    let home = [0.0, -1.2, 2.0];
    let scenario = with_home(example("paper-cell"), &home);
    let good = plan(&scenario, PlannerKind::Paper, &NoProgress).unwrap();
    let mut other = scenario.clone();
    other.run.start = Some(vec![0.1, -1.2, 2.0]);
    let cert = certify(&other, good.speed, &good.samples);
    assert!(!cert.ok);
    assert!(
        cert.failures.iter().any(|f| f.contains("run.start")),
        "{:?}",
        cert.failures
    );
    // A transfer's samples are integrated like any: accelerations that do not match its rates
    // fail.
    let mut bent = good.samples.clone();
    for x in bent.iter_mut().take(20).skip(1) {
        x.qdd.iter_mut().for_each(|a| *a *= 1.5);
    }
    let cert = certify(&scenario, good.speed, &bent);
    assert!(!cert.ok);
    assert!(
        cert.failures.iter().any(|f| f.contains("integrating")),
        "{:?}",
        cert.failures
    );
}
