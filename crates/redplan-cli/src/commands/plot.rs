//! `redplan plot`: the paper's figures of a plan file, as SVG.

use std::path::PathBuf;

use clap::Args;
use redplan_core::Plan;

use crate::Outcome;
use crate::figures;

/// Arguments of `redplan plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// A plan written by `redplan plan --out FILE`.
    pub plan: PathBuf,
    /// Directory for the figures (created when missing): configuration_space.svg, ra_bounds.svg,
    /// motion.svg, torques.svg, engine_torques.svg.
    #[arg(long, value_name = "DIR", default_value = ".")]
    pub out_dir: PathBuf,
}

/// Runs the subcommand.
pub fn run(args: &PlotArgs) -> anyhow::Result<Outcome> {
    let plan = Plan::from_file(&args.plan)?;
    print_written(&figures::write_all(&plan, &args.out_dir)?)?;
    Ok(Outcome::Success)
}

/// Lists the figures written, one a line.
pub fn print_written(files: &[PathBuf]) -> anyhow::Result<()> {
    let text: String = files
        .iter()
        .map(|f| format!("figure     {}\n", f.display()))
        .collect();
    super::print_stdout(&text)
}
