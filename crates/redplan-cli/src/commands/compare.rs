//! `redplan compare`: every planner on one scenario, the seed's comparison extended.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use redplan_core::plan;
use redplan_core::planner::PlannerKind;
use serde::Serialize;

use super::{check_output_file, load_scenario, print_stdout, write_file};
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
    #[command(flatten)]
    pub threads: crate::ThreadArgs,
    #[command(flatten)]
    pub bound: super::bound::PlanBoundArgs,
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
    /// The global planner: the certified speed of its own search before the others compete.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub own_speed: Option<f64>,
    /// The global planner: the resolution its own search reached and why it stopped.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub resolution: Option<String>,
    /// 1 - speed / bound, when a bound is proven.
    pub gap: Option<f64>,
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
    /// The proven upper bound on any motion's speed (computed once, after every planner, with
    /// its own budget; its gap is the fastest row's).
    pub bound: redplan_core::bound::PlanBound,
}

/// Runs the subcommand.
pub fn run(args: &CompareArgs) -> anyhow::Result<Outcome> {
    args.threads.apply();
    let scenario = load_scenario(args.scenario.as_deref())?;
    if let Some(file) = &args.json {
        check_output_file(file)?;
    }
    let bound_settings = args.bound.settings()?;
    let mut rows = Vec::new();
    // The baselines' rows first.
    let mut kinds = PlannerKind::ALL;
    kinds.sort_by_key(|k| !k.is_baseline());
    for kind in kinds {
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
                own_speed: p.stats.own_speed,
                resolution: (!p.stats.resolution.is_empty()).then(|| p.stats.resolution.clone()),
                gap: None,
            },
            // Bad input stops the whole comparison; an infeasible planner is one row.
            Err(e) if e.is_bad_input() => return Err(e.into()),
            Err(e) => CompareRow {
                planner: kind.name().to_string(),
                speed: None,
                max_torque_ratio: None,
                wall_time_s,
                error: Some(e.to_string()),
                own_speed: None,
                resolution: None,
                gap: None,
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
    let fastest = rows.iter().filter_map(|r| r.speed).fold(0.0, f64::max);
    let bound = super::bound::plan_bound(&scenario, fastest, &bound_settings, args.quiet);
    for row in &mut rows {
        row.gap = bound.upper_bound.zip(row.speed).map(|(b, v)| 1.0 - v / b);
    }
    let comparison = Comparison {
        scenario: scenario.name.clone(),
        threads: rayon::current_num_threads(),
        rows,
        global_gain_over_paper_percent: gain,
        bound,
    };
    print_stdout(&table(&comparison))?;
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

/// The comparison as the README's Markdown table (certified speeds, the certificate's worst torque
/// ratios, wall times), then the gain and why any planner found no motion.
fn table(c: &Comparison) -> String {
    let n = c
        .rows
        .iter()
        .find_map(|r| r.max_torque_ratio.as_ref().map(Vec::len))
        .unwrap_or(3);
    let joints: Vec<String> = (1..=n).map(|i| format!("j{i}")).collect();
    let mut t = format!("scenario: {}\n\n", c.scenario);
    t.push_str(&format!(
        "| planner | certified speed | worst torque ratio {} | wall time |\n| --- | --- | --- | --- |\n",
        joints.join(" / ")
    ));
    for r in &c.rows {
        let speed = r
            .speed
            .map_or_else(|| "none".to_string(), |v| format!("{v:.4} m/s"));
        let ratios = r.max_torque_ratio.as_ref().map_or_else(
            || "-".to_string(),
            |rs| {
                rs.iter()
                    .map(|x| format!("{x:.3}"))
                    .collect::<Vec<_>>()
                    .join(" / ")
            },
        );
        t.push_str(&format!(
            "| `{}` | {speed} | {ratios} | {:.2} s |\n",
            r.planner, r.wall_time_s
        ));
    }
    t.push('\n');
    match c.global_gain_over_paper_percent {
        Some(g) => t.push_str(&format!("global over paper: {g:+.1} %\n")),
        None => t.push_str("global over paper: - (one of them found no motion)\n"),
    }
    t.push_str(&bound_summary(c));
    for r in &c.rows {
        if let Some(own) = r.own_speed {
            let source = if r.speed == Some(own) {
                "its own motion wins".to_string()
            } else {
                format!(
                    "another planner's motion wins at {:.4} m/s",
                    r.speed.unwrap_or(0.0)
                )
            };
            t.push_str(&format!("{}: own search {own:.4} m/s ({source})\n", r.planner));
        }
        if let Some(resolution) = &r.resolution {
            t.push_str(&format!("{} resolution: {resolution}\n", r.planner));
        }
    }
    for r in &c.rows {
        if let Some(e) = &r.error {
            t.push_str(&format!("{}: {e}\n", r.planner));
        }
    }
    t.push_str(&format!("threads: {}\n", c.threads));
    t
}

/// The bound and every planner's gap to it, one line.
fn bound_summary(c: &Comparison) -> String {
    match c.bound.upper_bound {
        Some(b) => {
            let gaps: Vec<String> = c
                .rows
                .iter()
                .filter_map(|r| r.gap.map(|g| format!("{} {:.2} %", r.planner, 100.0 * g)))
                .collect();
            format!(
                "proven bound: {b:.4} m/s ({:.2} s); gap 1 - speed/bound: {}\n",
                c.bound.time_s,
                gaps.join(", ")
            )
        }
        None => format!("proven bound: none ({})\n", c.bound.why),
    }
}
