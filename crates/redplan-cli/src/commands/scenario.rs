//! `redplan scenario`: print the default scenario, or check a file.

use std::path::PathBuf;

use clap::Args;
use redplan_core::Scenario;

use super::print_stdout;
use crate::Outcome;

/// Arguments of `redplan scenario`.
#[derive(Debug, Args, Default)]
pub struct ScenarioArgs {
    /// Validate this scenario file (TOML, or JSON by its .json extension) instead of printing the
    /// default; exit code 2 and a message naming the field when it is wrong.
    #[arg(long, value_name = "FILE")]
    pub check: Option<PathBuf>,
    /// Print JSON instead of TOML.
    #[arg(long)]
    pub json: bool,
}

/// Runs the subcommand.
pub fn run(args: &ScenarioArgs) -> anyhow::Result<Outcome> {
    let scenario = match &args.check {
        Some(file) => {
            // The validation every planner runs first (reading validates), budget included.
            let s = Scenario::from_file(file)?;
            let path = s.build_path()?;
            crate::to_stderr(&format!(
                "{}: valid ({} links, path of {:.6} m)\n",
                file.display(),
                s.arm.dof(),
                path.length()
            ));
            return Ok(Outcome::Success);
        }
        None => Scenario::paper(),
    };
    let text = if args.json {
        scenario.to_json_string() + "\n"
    } else {
        scenario.to_toml_string()
    };
    print_stdout(&text)?;
    Ok(Outcome::Success)
}
