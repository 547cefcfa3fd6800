//! The `redplan` binary: a thin shell over [`redplan_cli::run`].

fn main() -> std::process::ExitCode {
    redplan_cli::run(std::env::args_os())
}
