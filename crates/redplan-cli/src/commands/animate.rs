//! `redplan animate`: the arm moving along its seam, as a self-contained HTML page.

use std::path::PathBuf;

use clap::Args;
use redplan_core::Plan;

use crate::Outcome;
use crate::animate;

/// Arguments of `redplan animate`.
#[derive(Debug, Args)]
pub struct AnimateArgs {
    /// A plan written by `redplan plan --out FILE`.
    pub plan: PathBuf,
    /// The HTML page to write (inline SVG and script; opens in any browser, no network).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Open the page paused at this instant (s from the plan's start) instead of playing.
    #[arg(long, value_name = "T", allow_negative_numbers = true)]
    pub at: Option<f64>,
}

/// Runs the subcommand.
pub fn run(args: &AnimateArgs) -> anyhow::Result<Outcome> {
    super::check_output_file(&args.out)?;
    let plan = Plan::from_file(&args.plan)?;
    let obstacles = animate::obstacles_of(&plan.scenario);
    let page = animate::page(&plan, &obstacles, args.at)?;
    super::write_file(&args.out, &page)?;
    super::print_stdout(&format!("animation  {}\n", args.out.display()))?;
    Ok(Outcome::Success)
}
