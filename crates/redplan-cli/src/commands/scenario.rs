//! `redplan scenario`: print the default scenario or a named example, or check a file.

use redplan_core::ArcLengthPath;
use std::path::PathBuf;

use clap::Args;
use redplan_core::Scenario;
use redplan_core::scenario::arm::ArmSpec;

use super::print_stdout;
use crate::Outcome;

/// Arguments of `redplan scenario`.
#[derive(Debug, Args, Default)]
pub struct ScenarioArgs {
    /// Validate this scenario file (TOML, or JSON by its .json extension) instead of printing the
    /// default; exit code 2 and a message naming the field when it is wrong.
    #[arg(long, value_name = "FILE")]
    pub check: Option<PathBuf>,
    /// Print the named example instead of the default (see --list-examples).
    #[arg(long, value_name = "NAME", conflicts_with = "check")]
    pub example: Option<String>,
    /// List the embedded examples.
    #[arg(long, conflicts_with_all = ["check", "example"])]
    pub list_examples: bool,
    /// Print JSON instead of TOML.
    #[arg(long)]
    pub json: bool,
}

/// Runs the subcommand.
pub fn run(args: &ScenarioArgs) -> anyhow::Result<Outcome> {
    if args.list_examples {
        let text: String = Scenario::examples()
            .map(|(name, what)| format!("{name:<20} {what}\n"))
            .collect();
        print_stdout(&text)?;
        return Ok(Outcome::Success);
    }
    let scenario = match (&args.check, &args.example) {
        (Some(file), _) => {
            let s = Scenario::from_file(file)?;
            // The same question `plan` asks: can this arm and task be planned at all?
            let (task, path) = redplan_core::task::prepare(&s)?;
            let arm = match &s.arm {
                ArmSpec::Planar(arm) => format!("{} links", arm.dof()),
                ArmSpec::Urdf(urdf) => {
                    let arm = urdf.load()?;
                    format!(
                        "URDF arm '{}': {} joints from '{}' to '{}'",
                        arm.name(),
                        arm.dof(),
                        arm.base_link(),
                        arm.tool_link()
                    )
                }
            };
            crate::to_stderr(&format!(
                "{}: valid ({arm}, {} task with {} redundant degree(s) of freedom, path of {:.6} m)\n",
                file.display(),
                s.task.name(),
                task.redundancy(),
                path.length()
            ));
            return Ok(Outcome::Success);
        }
        (None, Some(name)) => Scenario::example(name)?,
        (None, None) => Scenario::paper(),
    };
    let text = if args.json {
        scenario.to_json_string() + "\n"
    } else {
        scenario.to_toml_string()
    };
    print_stdout(&text)?;
    Ok(Outcome::Success)
}
