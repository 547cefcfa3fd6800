//! `redplan compare`: every planner on one scenario, the seed's comparison extended.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use redplan_core::plan;
use redplan_core::planner::PlannerKind;
use serde::Serialize;

use super::{load_scenario, write_file};
use crate::Outcome;
use crate::progress::Bar;

/// Arguments of `redplan compare`.
#[derive(Debug, Args, Default)]
pub struct CompareArgs {
    /// Scenario file (TOML, or JSON by its .json extension); the embedded default when omitted.
    pub scenario: Option<PathBuf>,
    /// Also write the table as JSON.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

/// One planner's row.
#[derive(Debug, Clone, Serialize)]
pub struct CompareRow {
    /// Planner name.
    pub planner: String,
    /// Certified speed (m/s), when the planner found a motion.
    pub speed: Option<f64>,
    /// Worst |tau_i| / limit_i per joint of the certified plan.
    pub max_torque_ratio: Option<Vec<f64>>,
    /// Wall time of planning and certification (s).
    pub wall_time_s: f64,
    /// Why there is no plan.
    pub error: Option<String>,
}

/// The whole comparison.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    /// Scenario name.
    pub scenario: String,
    /// Worker threads.
    pub threads: usize,
    /// Planner by planner, baselines first.
    pub rows: Vec<CompareRow>,
    /// The global planner's speed over the paper planner's, in percent.
    pub global_gain_over_paper_percent: Option<f64>,
}

/// Runs the subcommand.
pub fn run(args: &CompareArgs) -> anyhow::Result<Outcome> {
    let scenario = load_scenario(args.scenario.as_deref())?;
    let mut rows = Vec::new();
    for kind in PlannerKind::ALL {
        let bar = Bar::new(!args.quiet && std::io::stderr().is_terminal());
        let started = Instant::now();
        let result = plan(&scenario, kind, &bar);
        bar.finish();
        let wall_time_s = started.elapsed().as_secs_f64();
        rows.push(match result {
            Ok(p) => CompareRow {
                planner: kind.name().to_string(),
                speed: Some(p.speed),
                max_torque_ratio: Some(p.certificate.max_torque_ratio.clone()),
                wall_time_s,
                error: None,
            },
            // Bad input stops the whole comparison; an infeasible planner is one row.
            Err(e) if e.is_bad_input() => return Err(e.into()),
            Err(e) => CompareRow {
                planner: kind.name().to_string(),
                speed: None,
                max_torque_ratio: None,
                wall_time_s,
                error: Some(e.to_string()),
            },
        });
    }
    let speed_of = |kind: PlannerKind| {
        rows.iter()
            .find(|r| r.planner == kind.name())
            .and_then(|r| r.speed)
    };
    let gain = match (speed_of(PlannerKind::Paper), speed_of(PlannerKind::Global)) {
        (Some(p), Some(g)) => Some(100.0 * (g / p - 1.0)),
        _ => None,
    };
    let comparison = Comparison {
        scenario: scenario.name.clone(),
        threads: rayon::current_num_threads(),
        rows,
        global_gain_over_paper_percent: gain,
    };
    print_table(&comparison);
    if let Some(file) = &args.json {
        write_file(file, &serde_json::to_string_pretty(&comparison)?)?;
    }
    if comparison.rows.iter().all(|r| r.speed.is_none()) {
        return Ok(Outcome::Failed(
            "no planner found a motion within the torque limits".to_string(),
        ));
    }
    Ok(Outcome::Success)
}

fn print_table(c: &Comparison) {
    println!("scenario   {}", c.scenario);
    println!(
        "{:<8} {:>12} {:>26} {:>10}",
        "planner", "speed m/s", "torque ratio j1/j2/j3", "time s"
    );
    for r in &c.rows {
        let speed = r.speed.map_or_else(|| "none".to_string(), |v| format!("{v:.4}"));
        let ratios = r.max_torque_ratio.as_ref().map_or_else(
            || "-".to_string(),
            |rs| rs.iter().map(|x| format!("{x:.3}")).collect::<Vec<_>>().join("/"),
        );
        println!(
            "{:<8} {speed:>12} {ratios:>26} {:>10.3}",
            r.planner, r.wall_time_s
        );
    }
    match c.global_gain_over_paper_percent {
        Some(g) => println!("global over paper: {g:+.2} %"),
        None => println!("global over paper: - (one of them found no motion)"),
    }
    for r in &c.rows {
        if let Some(e) = &r.error {
            println!("{}: {e}", r.planner);
        }
    }
    println!("threads    {}", c.threads);
}
