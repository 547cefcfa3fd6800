//! `redplan verify`: replay a plan in rapier (rapier2d for a planar arm, rapier3d from the same
//! URDF for a spatial one), an engine independent of our dynamics.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use redplan_core::Plan;
use redplan_core::replay::closed_loop::{
    ClosedLoopReport, ClosedLoopSettings, Controller, closed_loop_replay,
};
use redplan_core::replay::{HAND_DRIFT_LIMIT, ReplayKind, ReplayReport, ReplaySettings, replay};

use super::{check_output_file, print_stdout, write_file};
use crate::Outcome;

/// Arguments of `redplan verify`.
#[derive(Debug, Args)]
pub struct VerifyArgs {
    /// Plan file written by `redplan plan --out`.
    pub plan: PathBuf,
    /// Write the replay per sample as CSV (t,tau_engine..,q_replay..,hand_x,hand_y; for a spatial
    /// plan tool_x,tool_y,tool_z).
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    #[command(flatten)]
    pub engine: EngineArgs,
    /// Also replay closed loop on an arm whose every mass, centre of mass and inertia is this
    /// much larger than the plan's (e.g. `5%` or `0.05`): the controller tracks the plan with its
    /// torques as feed-forward, clipped at the true limits.
    #[arg(long, value_name = "ERROR", value_parser = parse_fraction)]
    pub model_error: Option<f64>,
    /// The closed-loop controller (with --model-error).
    #[arg(long, value_enum, default_value_t = ControllerArg::Pd)]
    pub controller: ControllerArg,
    /// Natural frequency of the closed loop's error dynamics (rad/s; damping ratio 1).
    #[arg(long, value_name = "W", default_value_t = ClosedLoopSettings::default().natural_frequency, value_parser = parse_loop_frequency, allow_negative_numbers = true)]
    pub loop_frequency: f64,
}

/// The closed-loop controllers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ControllerArg {
    /// The plan's torques plus joint PD feedback scaled by each joint's nominal inertia.
    Pd,
    /// Computed torque with the nominal model.
    ComputedTorque,
}

/// A natural frequency the closed loop tracks at its step (`closed_loop.natural_frequency`,
/// checked here so the message names the flag).
fn parse_loop_frequency(text: &str) -> Result<f64, String> {
    let settings = ClosedLoopSettings::default();
    let value: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("`{text}` is not a number (rad/s)"))?;
    if value > 0.0 && value <= settings.max_natural_frequency() {
        Ok(value)
    } else {
        Err(settings.natural_frequency_range())
    }
}

/// `5%` or `0.05` as 0.05.
fn parse_fraction(text: &str) -> Result<f64, String> {
    let (number, scale) = match text.trim().strip_suffix('%') {
        Some(p) => (p, 0.01),
        None => (text.trim(), 1.0),
    };
    let value: f64 = number
        .trim()
        .parse()
        .map_err(|_| format!("`{text}` is not a number or a percentage (5% or 0.05)"))?;
    let value = value * scale;
    if value.is_finite() && (0.0..1.0).contains(&value) {
        Ok(value)
    } else {
        Err(format!("must be in [0, 1) (0 % to 100 %), got {text}"))
    }
}

/// How finely rapier integrates (shared with `redplan plan --verify`).
#[derive(Debug, Args, Clone, Copy)]
pub struct EngineArgs {
    /// Longest rapier pipeline step of the open-loop replay (s).
    #[arg(long, value_name = "DT", default_value_t = ReplaySettings::default().step)]
    pub replay_step: f64,
    /// rapier substeps per pipeline step.
    #[arg(long, value_name = "N", default_value_t = ReplaySettings::default().substeps)]
    pub replay_substeps: usize,
}

impl Default for EngineArgs {
    fn default() -> Self {
        let d = ReplaySettings::default();
        EngineArgs {
            replay_step: d.step,
            replay_substeps: d.substeps,
        }
    }
}

impl EngineArgs {
    /// The replay settings these arguments ask for.
    pub fn settings(&self) -> ReplaySettings {
        ReplaySettings {
            step: self.replay_step,
            substeps: self.replay_substeps,
            ..ReplaySettings::default()
        }
    }
}

/// Runs the subcommand. Reading the plan re-checks it and recomputes its certificate
/// ([`Plan::from_file`]): an edited file is refused (exit 2) before any replay.
pub fn run(args: &VerifyArgs) -> anyhow::Result<Outcome> {
    let settings = args.engine.settings();
    settings.validate()?;
    if let Some(csv) = &args.csv {
        check_output_file(csv)?;
    }
    let plan = Plan::from_file(&args.plan)?;
    if plan.scenario.is_spatial() && args.model_error.is_some() {
        return Err(redplan_core::Error::Unsupported {
            what: "--model-error for a spatial (URDF) plan: the closed-loop replay handles planar arms only"
                .to_string(),
        }
        .into());
    }
    print_stdout(&format!(
        "plan       {} ({} planner, {:.4} m/s, {} samples)\n",
        args.plan.display(),
        plan.planner,
        plan.speed,
        plan.samples.len()
    ))?;
    let mut outcome = verify_plan(&plan, &args.engine, args.csv.as_ref())?;
    if let Some(error) = args.model_error {
        let settings = ClosedLoopSettings {
            controller: match args.controller {
                ControllerArg::Pd => Controller::Pd,
                ControllerArg::ComputedTorque => Controller::ComputedTorque,
            },
            model_error: error,
            natural_frequency: args.loop_frequency,
            ..ClosedLoopSettings::default()
        };
        let started = Instant::now();
        let report = closed_loop_replay(&plan, &settings)?;
        print_stdout(&closed_loop_text(&report, started.elapsed().as_secs_f64()))?;
        if matches!(outcome, Outcome::Success) {
            let mut failures = Vec::new();
            if report.max_hand_error > HAND_DRIFT_LIMIT {
                failures.push(format!(
                    "the closed-loop hand strays {:.3e} m from the plan (allowed {HAND_DRIFT_LIMIT:.1e} m)",
                    report.max_hand_error
                ));
            }
            if report.saturated_steps > 0 {
                failures.push(format!(
                    "a torque saturated in {} of {} closed-loop steps",
                    report.saturated_steps, report.steps
                ));
            }
            if !failures.is_empty() {
                outcome = Outcome::Failed(format!(
                    "the closed-loop replay rejects the plan: {}",
                    failures.join("; ")
                ));
            }
        }
    }
    if !plan.certificate.ok {
        return Ok(Outcome::Failed(format!(
            "the plan is not certified (recomputed from its samples): {}",
            redplan_core::motion::plan_file::first_failures(&plan.certificate.failures)
        )));
    }
    Ok(outcome)
}

/// The closed-loop replay's lines of `redplan verify`.
fn closed_loop_text(report: &ClosedLoopReport, wall: f64) -> String {
    let s = &report.settings;
    format!(
        "closed loop ({} controller, w = {} rad/s, damping {}, step {:e} s; true arm: every mass, centre of mass and inertia +{:.1} %)\n  \
         hand error         {:.3e} m (worst at t = {:.6} s; allowed {HAND_DRIFT_LIMIT:.1e} m)\n  \
         joint error        {} rad\n  \
         torque asked       {} of the true limit (before clipping)\n  \
         saturation         {} of {} steps ({:.2} %)\n  \
         time               {wall:.3} s\n",
        s.controller.name(),
        s.natural_frequency,
        s.damping,
        s.step,
        100.0 * s.model_error,
        report.max_hand_error,
        report.worst_t,
        per_joint(&report.max_joint_error, |x| format!("{x:.2e}")),
        per_joint(&report.max_torque_ratio, |x| format!("{x:.4}")),
        report.saturated_steps,
        report.steps,
        100.0 * report.saturation_fraction(),
    )
}

/// Replays `plan` (in rapier2d, or for a URDF arm in rapier3d), prints the result, optionally
/// writes the CSV; `Failed` when the check fails.
pub fn verify_plan(plan: &Plan, engine: &EngineArgs, csv: Option<&PathBuf>) -> anyhow::Result<Outcome> {
    let started = Instant::now();
    let report = replay(plan, &engine.settings())?;
    print_stdout(&report_text(&report, started.elapsed().as_secs_f64()))?;
    if let Some(csv) = csv {
        write_file(csv, &report.to_csv_string())?;
    }
    let failures = report.failures();
    if failures.is_empty() {
        Ok(Outcome::Success)
    } else {
        Ok(Outcome::Failed(format!(
            "the {} replay rejects the plan: {}",
            report.kind.engine(),
            failures.join("; ")
        )))
    }
}

fn per_joint(values: &[f64], fmt: impl Fn(f64) -> String) -> String {
    values
        .iter()
        .enumerate()
        .map(|(i, v)| format!("joint {} {}", i + 1, fmt(*v)))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The replay's result as printed on stdout.
pub fn report_text(report: &ReplayReport, wall: f64) -> String {
    let verdict = |ok: bool| if ok { "ok" } else { "FAILED" };
    let limits = &report.limits;
    let agree = report
        .torque_difference
        .iter()
        .all(|d| *d <= limits.torque_agreement);
    let joints_ok = (0..report.joint_drift.len()).all(|i| report.joint_drift_ok(i));
    let source = match report.kind {
        ReplayKind::Planar => "",
        ReplayKind::Spatial => ", same URDF",
    };
    let mut t = format!(
        "{} replay (independent multibody engine{source})\n",
        report.kind.engine()
    );
    t.push_str(&format!(
        "  torque difference  {} of limit [{}, allowed {}]\n",
        per_joint(&report.torque_difference, |d| format!("{d:.2e}")),
        verdict(agree),
        limits.torque_agreement_text()
    ));
    let judged = match (report.within_limits, limits.torque_tolerance) {
        (Some(within), Some(tolerance)) => format!("[{}, allowed {:.4}]", verdict(within), 1.0 + tolerance),
        _ => format!("(worst {:.6})", report.worst_engine_torque_ratio()),
    };
    t.push_str(&format!(
        "  engine torque      {} of limit {judged}\n",
        per_joint(&report.engine_torque_ratio, |r| format!("{r:.6}"))
    ));
    let rotation = report
        .rotation_drift
        .map(|r| format!(", {r:.3e} rad"))
        .unwrap_or_default();
    let path = report
        .path_drift
        .map(|p| format!(", {p:.3e} m from path"))
        .unwrap_or_default();
    let at_zero: Vec<f64> = (0..report.joint_drift.len())
        .map(|i| report.joint_drift_at_step_zero(i))
        .collect();
    let hand_verdict = drift_verdict(
        report.hand_drift_ok(),
        report.hand_drift > limits.hand_drift,
        report.hand_drift_at_step_zero(),
        limits.hand_drift,
        "m",
    );
    t.push_str(&format!(
        "  open-loop drift    {} {:.3e} m{rotation} from plan (worst at t = {:.6} s){path} {hand_verdict}\n",
        report.kind.end_point(),
        report.hand_drift,
        report.worst_drift_t,
    ));
    let joint_limit = limits
        .joint_drift
        .map(|limit| {
            let over = report.joint_drift.iter().any(|d| *d > limit);
            let judged = at_zero.iter().copied().fold(0.0, f64::max);
            format!(" {}", drift_verdict(joints_ok, over, judged, limit, "rad"))
        })
        .unwrap_or_default();
    t.push_str(&format!(
        "  joint drift        {} rad{joint_limit}\n",
        per_joint(&report.joint_drift, |d| format!("{d:.3e}"))
    ));
    let extrapolated = report.hand_drift_at_step_zero() < report.hand_drift
        || at_zero.iter().zip(&report.joint_drift).any(|(z, d)| z < d);
    if extrapolated {
        t.push_str(&format!(
            "  drift at step 0    {} {:.1e} m, {} rad (first-order extrapolation of the runs below: the plan's own share, which the verdicts above judge)\n",
            report.kind.end_point(),
            report.hand_drift_at_step_zero(),
            per_joint(&at_zero, |d| format!("{d:.1e}"))
        ));
    }
    t.push_str(&format!(
        "  integration        {} steps of <= {:.1e} s, {} substeps each; {wall:.3} s\n",
        report.steps, report.settings.step, report.settings.substeps
    ));
    if report.drift_by_step.len() > 1 {
        t.push_str(&drift_by_step_text(report));
    }
    t.push_str(&format!("  verdict            {}\n", verdict(report.ok())));
    t
}

/// The verdict beside a drift: `ok` only when the drift printed is within `limit`; a drift above
/// it that passes does so on its extrapolation to step 0 (`judged`, the worst of the `drift at
/// step 0` line), and says so.
fn drift_verdict(ok: bool, over: bool, judged: f64, limit: f64, unit: &str) -> String {
    match (ok, over) {
        (true, false) => format!("[ok, allowed {limit:.1e} {unit}]"),
        (true, true) => format!(
            "[above the allowed {limit:.1e} {unit}; passes on its extrapolation to step 0, {judged:.1e} {unit}]"
        ),
        (false, _) => format!("[FAILED, allowed {limit:.1e} {unit}]"),
    }
}

/// The lines of a replay repeated at shorter steps: the drift of every run.
fn drift_by_step_text(report: &ReplayReport) -> String {
    let runs: Vec<String> = report
        .drift_by_step
        .iter()
        .map(|[step, drift]| format!("{drift:.2e} m at {step:.1e} s"))
        .collect();
    let joints: Vec<String> = report
        .joint_drift_by_step
        .iter()
        .map(|d| {
            let per_joint: Vec<String> = d.iter().map(|x| format!("{x:.2e}")).collect();
            per_joint.join(" / ")
        })
        .collect();
    let judged = if report.limits.first_order_extrapolation {
        " (a drift that shrinks at the first-order rate is judged by its extrapolation to step 0)"
    } else {
        ""
    };
    format!(
        "  drift vs step      {} (engine integration error shrinks with the step)\n  \
         joints vs step     {} rad{judged}\n",
        runs.join(", "),
        joints.join(", ")
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use redplan_core::replay::{ReplayLimits, ReplaySettings};

    /// A planar replay whose third joint drifts 1.8e-3 rad at the finest step, converging at the
    /// first-order rate (the held-angle example's torque-free hand link).
    fn converging() -> ReplayReport {
        ReplayReport {
            kind: ReplayKind::Planar,
            joint_names: Vec::new(),
            limits: ReplayLimits {
                torque_agreement: 0.01,
                torque_tolerance: Some(1e-3),
                hand_drift: 1e-4,
                joint_drift: Some(1e-3),
                first_order_extrapolation: true,
            },
            torque_difference: vec![0.0; 3],
            engine_torque_ratio: vec![0.5; 3],
            within_limits: Some(true),
            joint_drift: vec![2.6e-5, 8.6e-5, 1.81e-3],
            hand_drift: 7.8e-5,
            path_drift: Some(6.6e-6),
            rotation_drift: None,
            worst_drift_t: 0.14,
            steps: 10,
            settings: ReplaySettings::default(),
            drift_by_step: vec![[1e-5, 2.85e-3], [2e-6, 4.16e-4], [4e-7, 7.79e-5]],
            joint_drift_by_step: vec![
                vec![8.55e-4, 2.17e-3, 6.44e-2],
                vec![1.16e-4, 3.25e-4, 9.37e-3],
                vec![2.61e-5, 8.59e-5, 1.81e-3],
            ],
            series: Vec::new(),
        }
    }

    #[test]
    fn a_drift_above_its_allowance_is_never_printed_as_ok() {
        let report = converging();
        assert!(report.ok(), "the extrapolation passes it");
        let text = report_text(&report, 1.0);
        let line = text
            .lines()
            .find(|l| l.trim_start().starts_with("joint drift"))
            .unwrap_or_default();
        assert!(!line.contains("ok"), "{line}");
        assert!(
            line.contains("above the allowed 1.0e-3 rad") && line.contains("extrapolation to step 0"),
            "{line}"
        );
        // The hand's drift is within its allowance: plain ok.
        let hand = text
            .lines()
            .find(|l| l.trim_start().starts_with("open-loop drift"))
            .unwrap_or_default();
        assert!(hand.ends_with("[ok, allowed 1.0e-4 m]"), "{hand}");
    }
}
