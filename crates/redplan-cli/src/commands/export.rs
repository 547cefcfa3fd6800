//! `redplan export`: a plan file as a controller takes it, sampled at a fixed period.

use std::path::PathBuf;

use clap::Args;
use redplan_core::Plan;
use redplan_core::motion::export::{ExportFormat, REST_TOLERANCE, export};

use super::{check_output_file, print_stdout, write_file};
use crate::{Outcome, to_stderr};

/// Arguments of `redplan export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// A plan written by `redplan plan --out FILE`.
    pub plan: PathBuf,
    /// `ros2-yaml` (a trajectory_msgs/msg/JointTrajectory as `ros2 topic pub` reads it),
    /// `ros2-json` (the same message in JSON) or `csv` (t, then q, qd, qdd, tau per joint).
    #[arg(long, default_value = "ros2-yaml", value_parser = str::parse::<ExportFormat>)]
    pub format: ExportFormat,
    /// The controller's period in seconds (0.002 is UR servoj's 500 Hz; drives take 0.001 to
    /// 0.008).
    #[arg(
        long,
        value_name = "SECONDS",
        default_value = "0.002",
        allow_negative_numbers = true
    )]
    pub period: f64,
    /// Write the export to this file (default: stdout, the summary then on stderr).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Export a plan whose first or last sample is not at rest (refused otherwise).
    #[arg(long)]
    pub allow_moving_ends: bool,
}

/// Runs the subcommand.
pub fn run(args: &ExportArgs) -> anyhow::Result<Outcome> {
    if let Some(out) = &args.out {
        check_output_file(out)?;
    }
    let plan = Plan::from_file(&args.plan)?;
    if !plan.certificate.ok {
        return Ok(Outcome::Failed(format!(
            "{}: the plan fails its certificate ({}); only a certified plan is exported",
            args.plan.display(),
            redplan_core::motion::plan_file::first_failures(&plan.certificate.failures)
        )));
    }
    let exported = export(&plan, args.period, args.allow_moving_ends)
        .map_err(|e| e.with_field_prefix("period", "--period"))?;
    let summary: String = exported
        .summary()
        .iter()
        .map(|line| format!("export     {line}\n"))
        .collect();
    if !exported.ok() {
        to_stderr(&summary);
        let moving = exported.end_speeds.iter().any(|v| *v > REST_TOLERANCE);
        let hint = if moving && !args.allow_moving_ends {
            " (--allow-moving-ends exports it anyway)"
        } else {
            ""
        };
        return Ok(Outcome::Failed(format!(
            "not exported: {}{hint}",
            exported.failure_text()
        )));
    }
    let text = exported.to_format(args.format);
    match &args.out {
        Some(out) => {
            write_file(out, &text)?;
            print_stdout(&format!("{summary}written    {}\n", out.display()))?;
        }
        None => {
            to_stderr(&summary);
            print_stdout(&text)?;
        }
    }
    Ok(Outcome::Success)
}
