//! `redplan bound`: a proven upper bound on the constant hand speed of any motion.

use std::path::PathBuf;

use clap::Args;
use redplan_core::bound::{
    BoundReport, BoundSettings, BoundStatus, PlanBound, upper_bound, upper_bound_above,
};
use redplan_core::{Plan, Scenario};

use super::{load_scenario, print_stdout, write_file};
use crate::Outcome;
use crate::progress::Bar;

/// Arguments of `redplan bound`.
#[derive(Debug, Args)]
pub struct BoundArgs {
    /// Scenario file (TOML, or JSON by extension); the embedded default when omitted.
    pub scenario: Option<PathBuf>,
    /// A plan file (`redplan plan --out`) of the scenario the bound runs on (a plan of another
    /// is refused): print the gap 1 - speed / bound (a certified plan also aims the bound at that
    /// gap: no speed at or below the plan's is tested).
    #[arg(long, value_name = "FILE")]
    pub plan: Option<PathBuf>,
    /// Wall-clock budget (s), above 0 and at most 1e6.
    #[arg(long, value_name = "S", default_value_t = BoundSettings::default().time_budget_s, allow_negative_numbers = true)]
    pub time_budget: f64,
    /// Orientation cells of the first level.
    #[arg(long, value_name = "N", default_value_t = BoundSettings::default().eta_cells)]
    pub eta_cells: usize,
    /// eta' cells of the first level.
    #[arg(long, value_name = "N", default_value_t = BoundSettings::default().deta_cells)]
    pub deta_cells: usize,
    /// Path stages of the first level.
    #[arg(long, value_name = "N", default_value_t = BoundSettings::default().stages)]
    pub stages: usize,
    /// Refinement levels at most (each doubles the cells and quadruples the stages).
    #[arg(long, value_name = "N", default_value_t = BoundSettings::default().levels)]
    pub levels: usize,
    /// Forward and backward passes per level (1: the forward pass alone).
    #[arg(long, value_name = "N", default_value_t = BoundSettings::default().passes)]
    pub passes: usize,
    /// Write the report as JSON.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Runs the subcommand.
pub fn run(args: &BoundArgs) -> anyhow::Result<Outcome> {
    let scenario = load_scenario(args.scenario.as_deref())?;
    let plan = match &args.plan {
        Some(p) => Some(Plan::from_file(p)?),
        None => None,
    };
    if let (Some(path), Some(plan)) = (&args.plan, &plan) {
        same_scenario(path, plan, &scenario)?;
    }
    // Named by its flag; the settings' own check names the same value as `bound.time_budget_s`.
    redplan_core::error::seconds("--time-budget", args.time_budget)?;
    let settings = BoundSettings {
        time_budget_s: args.time_budget,
        eta_cells: args.eta_cells,
        deta_cells: args.deta_cells,
        stages: args.stages,
        levels: args.levels,
        passes: args.passes,
        ..BoundSettings::default()
    };
    let bar = Bar::new(!args.quiet && std::io::IsTerminal::is_terminal(&std::io::stderr()));
    // A certified plan of this scenario is a known motion: the bound is aimed at its gap.
    let report = match &plan {
        Some(p) if p.certificate.ok && p.scenario == scenario => {
            upper_bound_above(&scenario, &settings, p.speed, &bar)
        }
        _ => upper_bound(&scenario, &settings, &bar),
    };
    bar.finish();
    let report = report?;
    print_stdout(&summary(&scenario.name, &report, plan.as_ref()))?;
    if let Some(path) = &args.json {
        write_file(path, &serde_json::to_string_pretty(&report)?)?;
    }
    if let (Some(plan), Some(bound)) = (&plan, report.upper_bound)
        && plan.speed >= bound
    {
        return Ok(Outcome::Failed(faster_than_bound(plan, bound)));
    }
    Ok(Outcome::Success)
}

/// A gap is only meaningful between a plan and a bound of one scenario: a plan of another is
/// refused (exit 2), naming both scenarios.
fn same_scenario(path: &std::path::Path, plan: &Plan, scenario: &Scenario) -> anyhow::Result<()> {
    if plan.scenario == *scenario {
        return Ok(());
    }
    let which = if plan.scenario.name == scenario.name {
        format!(
            "a plan of another scenario of the same name \"{}\" (its arm, path, task or settings differ)",
            plan.scenario.name
        )
    } else {
        format!(
            "a plan of the scenario \"{}\", not of \"{}\" that the bound runs on",
            plan.scenario.name, scenario.name
        )
    };
    Err(redplan_core::Error::invalid(
        "--plan",
        path.display(),
        format!("{which}; give the plan's scenario file as SCENARIO"),
    )
    .into())
}

/// A plan at or above a proven bound contradicts it: no constant speed there keeps the limits.
/// Either the bound or the plan is wrong, and there is no gap to print.
fn faster_than_bound(plan: &Plan, bound: f64) -> String {
    let which = if plan.certificate.ok {
        "its certificate holds: please report it"
    } else {
        "the plan's file says its certificate fails, so the plan is"
    };
    format!(
        "the plan's speed {:.4} m/s is at or above the proven bound {bound:.4} m/s, a speed no motion reaches, so the bound or the plan is wrong ({which})",
        plan.speed
    )
}

fn summary(name: &str, report: &BoundReport, plan: Option<&Plan>) -> String {
    let mut out = format!("scenario   {name}\n");
    match report.upper_bound {
        Some(b) => {
            out +=
                &format!("bound      {b:.4} m/s (no constant hand speed at or above it keeps the limits)\n")
        }
        None => out += "bound      none proven within the budget\n",
    }
    if let Some(lo) = report.unresolved_below {
        out += &format!("unresolved {lo:.4} m/s (not ruled out at the finest level completed)\n");
    }
    if let Some(r) = report.resolution {
        out += &format!(
            "resolution {} x {} cells, {} stages; {} level(s) completed\n",
            r.eta_cells, r.deta_cells, r.stages, report.levels_completed
        );
    }
    match report.eta_rate_range {
        Some(y) => {
            out += &format!(
                "eta' range |eta'| < {y} rad/m (proven for speeds >= {:.4} m/s)\n",
                report.eta_rate_range_speed
            )
        }
        None => out += "eta' range not proven within the budget (no bound without it)\n",
    }
    if let Some(c) = report.known_feasible {
        out += &format!("aimed      at {c:.4} m/s, a known motion: no speed at or below it was tested\n");
    }
    for what in &report.relaxed {
        out += &format!("relaxed    {what}: the bound covers motions without it too\n");
    }
    if let Some(plan) = plan {
        match report.upper_bound {
            Some(b) if plan.speed >= b => {
                out += &format!(
                    "plan       {:.4} m/s ({} planner): at or above the bound, no gap\n",
                    plan.speed, plan.planner
                )
            }
            Some(b) => {
                out += &format!(
                    "plan       {:.4} m/s ({} planner): gap 1 - speed/bound = {:.2} %\n",
                    plan.speed,
                    plan.planner,
                    100.0 * (1.0 - plan.speed / b)
                )
            }
            None => {
                out += &format!(
                    "plan       {:.4} m/s ({} planner): no gap without a bound\n",
                    plan.speed, plan.planner
                )
            }
        }
    }
    out += &format!("time       {:.2} s\n", report.time_s);
    out
}

/// The bound a plan carries (`plan` and `compare`): its own budget, separate from the planner's
/// time so that planner timings stay comparable.
#[derive(Debug, Args, Clone)]
pub struct PlanBoundArgs {
    /// Seconds for the proven upper bound on any motion's speed that the plan's `bound` block
    /// and its gap come from (0 = skip; at most 3600). Not counted in the plan's own time.
    #[arg(long, value_name = "S", default_value_t = PLAN_BOUND_BUDGET_S, allow_negative_numbers = true)]
    pub bound_budget: f64,
}

/// The default `--bound-budget` (s): cheap next to a plan, enough for the scenarios with joint
/// speed limits (docs/bound.md).
pub const PLAN_BOUND_BUDGET_S: f64 = 1.0;

impl Default for PlanBoundArgs {
    fn default() -> Self {
        PlanBoundArgs {
            bound_budget: PLAN_BOUND_BUDGET_S,
        }
    }
}

impl PlanBoundArgs {
    /// The budget, checked (exit 2 naming the flag when it is not a number of seconds in
    /// [0, 3600]).
    pub fn settings(&self) -> Result<BoundSettings, redplan_core::Error> {
        if !(self.bound_budget.is_finite() && (0.0..=3600.0).contains(&self.bound_budget)) {
            return Err(redplan_core::Error::invalid(
                "--bound-budget",
                self.bound_budget,
                "must be a number of seconds from 0 (skip the bound) to 3600",
            ));
        }
        Ok(BoundSettings {
            time_budget_s: self.bound_budget,
            ..BoundSettings::default()
        })
    }
}

/// The bound block for a plan at `speed` (with a progress bar unless `quiet`).
pub fn plan_bound(
    scenario: &redplan_core::Scenario,
    speed: f64,
    settings: &BoundSettings,
    quiet: bool,
) -> PlanBound {
    let bar = Bar::new(
        !quiet && settings.time_budget_s > 0.0 && std::io::IsTerminal::is_terminal(&std::io::stderr()),
    );
    let block = PlanBound::compute(scenario, speed, settings, &bar);
    bar.finish();
    block
}

/// The summary line of a plan's bound block.
pub fn bound_line(block: &PlanBound) -> String {
    match (block.status, block.upper_bound, block.gap) {
        (BoundStatus::Proven, Some(b), Some(g)) => format!(
            "bound      {b:.4} m/s proven (no motion is faster): gap 1 - speed/bound = {:.2} % ({:.2} s)\n",
            100.0 * g,
            block.time_s
        ),
        (BoundStatus::Skipped, ..) => "bound      not computed (--bound-budget 0)\n".to_string(),
        _ => format!("bound      none: {} ({:.2} s)\n", block.why, block.time_s),
    }
}
