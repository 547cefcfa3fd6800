//! The `redplan` command line: argument parsing and one module per subcommand.
//!
//! Exit codes ([`ExitStatus`]): 0 success; 1 no motion found, or a check failed (a speed that is
//! not feasible, a replay that rejects the plan, a plan file whose certificate fails); 2 bad input
//! (arguments, scenario or plan files that are wrong, missing or unreadable, settings over their
//! ranges or over the work budget); 3 an output could not be written (stdout, `--out`, `--csv`,
//! figure directories: a full disk, a missing or read-only directory).
pub mod animate;
mod commands;
pub mod figures;
mod progress;

use std::ffi::OsString;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

pub use commands::animate::AnimateArgs;
pub use commands::bound::BoundArgs;
pub use commands::compare::CompareArgs;
pub use commands::export::ExportArgs;
pub use commands::map::MapArgs;
pub use commands::plan::PlanArgs;
pub use commands::plot::PlotArgs;
pub use commands::scenario::ScenarioArgs;
pub use commands::verify::VerifyArgs;

/// Plan the fastest constant-speed motion of a redundant planar arm along a path, within its
/// joint torque limits.
#[derive(Debug, Parser)]
#[command(name = "redplan", version)]
pub struct Cli {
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
    /// Write a plan file's motion as a self-contained animated HTML page (the arm along the
    /// seam; a spatial arm in three views).
    Animate(AnimateArgs),
    /// Print the embedded default scenario as TOML, or check a scenario file.
    Scenario(ScenarioArgs),
    /// Replay a plan file in rapier2d (a URDF arm in rapier3d), an independent engine, and check
    /// its torques and drift.
    Verify(VerifyArgs),
    /// Run every planner (pinv, fixed, paper, global) on one scenario and tabulate certified
    /// speed, worst torque ratios, wall time and the global planner's gain over the paper's.
    Compare(CompareArgs),
    /// Where to put the seam: the path placed over a grid of the workspace, each placement
    /// planned (global planner by default), a CSV of the certified speeds and an SVG heat map.
    Map(MapArgs),
    /// Prove an upper bound on the constant hand speed of any motion (and the gap to a plan).
    Bound(BoundArgs),
    /// Write a plan file as a controller takes it: a ROS 2 JointTrajectory (YAML or JSON) or a
    /// fixed-rate CSV at a given period, certified again at the exported instants.
    Export(ExportArgs),
}

/// How a command ended.
#[derive(Debug)]
pub enum Outcome {
    /// Done.
    Success,
    /// No motion found, or a check failed: exit 1.
    Failed(String),
}

/// The exit status of `redplan`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum ExitStatus {
    /// Done.
    Ok = 0,
    /// No motion found, or a check failed.
    Failed = 1,
    /// Bad input: arguments, files or settings.
    BadInput = 2,
    /// An output could not be written.
    Io = 3,
}

impl ExitStatus {
    /// The number the process exits with.
    pub fn code(self) -> u8 {
        self as u8
    }

    /// The status of an error: writes that failed, infeasible searches, and bad input.
    pub fn of_error(e: &anyhow::Error) -> ExitStatus {
        if e.downcast_ref::<OutputError>().is_some() {
            return ExitStatus::Io;
        }
        match e.downcast_ref::<redplan_core::Error>() {
            Some(core) if !core.is_bad_input() => ExitStatus::Failed,
            _ => ExitStatus::BadInput,
        }
    }
}

/// The exit code for bad input.
pub const EXIT_BAD_INPUT: u8 = ExitStatus::BadInput as u8;

/// Writing an output failed (exit 3): the file (or `<stdout>`) and what the system said.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {path}: {message}")]
pub struct OutputError {
    /// The file, directory or `<stdout>`.
    pub path: String,
    /// What the operating system said.
    pub message: String,
}

/// Most worker threads `--threads` accepts.
pub const MAX_THREADS: usize = 256;

/// `--threads`, shared by the subcommands that search (the others do not use threads).
#[derive(Debug, Clone, Copy, Default, clap::Args)]
pub struct ThreadArgs {
    /// Worker threads for the search (default: one per core; at most 256). The plan does not
    /// depend on it.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..=MAX_THREADS as i64))]
    pub threads: Option<u16>,
}

impl ThreadArgs {
    /// Sets up the global thread pool. A second initialisation in the same process (tests) keeps
    /// the first pool.
    pub fn apply(&self) {
        if let Some(n) = self.threads {
            let _ = rayon::ThreadPoolBuilder::new()
                .num_threads(usize::from(n))
                .build_global();
        }
    }
}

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
            // Errors to stderr (captured by tests that run in-process), help and version text to
            // stdout, where a failed write is an output failure.
            if e.use_stderr() {
                to_stderr(&e.render().to_string());
                return ExitStatus::BadInput.code();
            }
            return match commands::print_stdout(&e.render().to_string()) {
                Ok(()) => ExitStatus::Ok.code(),
                Err(_) => ExitStatus::Io.code(),
            };
        }
    };
    match execute(cli) {
        Ok(Outcome::Success) => ExitStatus::Ok.code(),
        Ok(Outcome::Failed(message)) => {
            to_stderr(&format!("redplan: {message}\n"));
            ExitStatus::Failed.code()
        }
        Err(e) => {
            to_stderr(&format!("redplan: error: {e:#}\n"));
            ExitStatus::of_error(&e).code()
        }
    }
}

/// Writes a message to stderr. Through `eprint!`, so that tests running the CLI in-process capture
/// it (a direct write to `std::io::stderr()` would bypass the test harness); a stderr that cannot
/// take it (a full disk) is ignored rather than a panic.
pub fn to_stderr(text: &str) {
    let _ = std::panic::catch_unwind(|| eprint!("{text}"));
}

fn execute(cli: Cli) -> anyhow::Result<Outcome> {
    match cli.command {
        Some(Command::Plan(args)) => commands::plan::run(&args),
        Some(Command::Plot(args)) => commands::plot::run(&args),
        Some(Command::Animate(args)) => commands::animate::run(&args),
        Some(Command::Scenario(args)) => commands::scenario::run(&args),
        Some(Command::Verify(args)) => commands::verify::run(&args),
        Some(Command::Compare(args)) => commands::compare::run(&args),
        Some(Command::Map(args)) => commands::map::run(&args),
        Some(Command::Bound(args)) => commands::bound::run(&args),
        Some(Command::Export(args)) => commands::export::run(&args),
        None => commands::plan::run(&default_plan_args()?),
    }
}

/// `redplan plan`'s arguments with every flag at its documented default: plain `redplan` is
/// `redplan plan` on the embedded default, defaults read from the same place as the flags'.
fn default_plan_args() -> anyhow::Result<PlanArgs> {
    use clap::{Args, FromArgMatches};
    let matches = PlanArgs::augment_args(clap::Command::new("plan")).try_get_matches_from(["plan"])?;
    Ok(PlanArgs::from_arg_matches(&matches)?)
}
