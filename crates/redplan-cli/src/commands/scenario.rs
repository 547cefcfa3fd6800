//! `redplan scenario`: print the default scenario, or check a file.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use redplan_core::Scenario;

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
            let s = Scenario::from_file(file)?;
            let path = s.build_path()?;
            eprintln!(
                "{}: valid ({} links, path of {:.6} m)",
                file.display(),
                s.arm.dof(),
                path.length()
            );
            return Ok(Outcome::Success);
        }
        None => Scenario::paper(),
    };
    let text = if args.json {
        scenario.to_json_string() + "\n"
    } else {
        scenario.to_toml_string()
    };
    // A reader that stops early (`redplan scenario | head`) is not an error; print! would panic.
    match std::io::stdout().write_all(text.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(redplan_core::Error::Io {
            path: "<stdout>".to_string(),
            message: e.to_string(),
        }
        .into()),
        _ => Ok(Outcome::Success),
    }
}
