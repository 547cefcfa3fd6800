//! The `redplan` command line: argument parsing and one module per subcommand.
//!
//! Exit codes: 0 success, 1 no motion found or a failed check, 2 bad input.

mod commands;
pub mod figures;
mod progress;

use std::ffi::OsString;
use std::io::Write;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

pub use commands::bound::BoundArgs;
pub use commands::compare::CompareArgs;
pub use commands::plan::PlanArgs;
pub use commands::plot::PlotArgs;
pub use commands::scenario::ScenarioArgs;
pub use commands::verify::VerifyArgs;

/// Plan the fastest constant-speed motion of a redundant planar arm along a path, within its
/// joint torque limits.
#[derive(Debug, Parser)]
#[command(name = "redplan", version)]
pub struct Cli {
    /// Worker threads for the searches (default: one per core). The plan does not depend on it.
    #[arg(long, global = true, value_name = "N")]
    pub threads: Option<usize>,
    /// What to do; with none, `plan` on the embedded default scenario.
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Plan a motion and write it out (the main job).
    Plan(PlanArgs),
    /// Draw the paper's figures of a plan file as SVG.
    Plot(PlotArgs),
    /// Print the embedded default scenario as TOML, or check a scenario file.
    Scenario(ScenarioArgs),
    /// Replay a plan file in rapier2d (an independent engine) and check its torques and drift.
    Verify(VerifyArgs),
    /// Run every planner (pinv, fixed, paper, global) on one scenario and tabulate certified
    /// speed, worst torque ratios, wall time and the global planner's gain over the paper's.
    Compare(CompareArgs),
    /// Prove an upper bound on the constant hand speed of any motion (and the gap to a plan).
    Bound(BoundArgs),
}

/// How a command ended.
#[derive(Debug)]
pub enum Outcome {
    /// Done.
    Success,
    /// No motion found, or a check failed: exit 1.
    Failed(String),
}

/// The exit code for bad input.
pub const EXIT_BAD_INPUT: u8 = 2;

/// Parses the arguments and runs the command, printing errors to stderr.
pub fn run<I, T>(args: I) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    ExitCode::from(run_with_code(args))
}

/// [`run`], returning the exit code as a number (for tests that drive the CLI in-process).
pub fn run_with_code<I, T>(args: I) -> u8
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { EXIT_BAD_INPUT } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    match execute(cli) {
        Ok(Outcome::Success) => 0,
        Ok(Outcome::Failed(message)) => {
            let _ = writeln!(std::io::stderr(), "redplan: {message}");
            1
        }
        Err(e) => {
            let code = match e.downcast_ref::<redplan_core::Error>() {
                Some(core) if !core.is_bad_input() => 1,
                _ => EXIT_BAD_INPUT,
            };
            let _ = writeln!(std::io::stderr(), "redplan: error: {e:#}");
            code
        }
    }
}

fn execute(cli: Cli) -> anyhow::Result<Outcome> {
    if let Some(n) = cli.threads {
        if n == 0 {
            anyhow::bail!(redplan_core::Error::invalid("--threads", n, "must be at least 1"));
        }
        // A second initialisation in the same process (tests) keeps the first pool.
        let _ = rayon::ThreadPoolBuilder::new().num_threads(n).build_global();
    }
    match cli.command {
        Some(Command::Plan(args)) => commands::plan::run(&args),
        Some(Command::Plot(args)) => commands::plot::run(&args),
        Some(Command::Scenario(args)) => commands::scenario::run(&args),
        Some(Command::Verify(args)) => commands::verify::run(&args),
        Some(Command::Compare(args)) => commands::compare::run(&args),
        Some(Command::Bound(args)) => commands::bound::run(&args),
        None => commands::plan::run(&PlanArgs::default()),
    }
}
