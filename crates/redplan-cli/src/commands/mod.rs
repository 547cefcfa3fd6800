//! One module per subcommand.

pub mod bound;
pub mod compare;
pub mod plan;
pub mod plot;
pub mod scenario;
pub mod verify;

use std::path::Path;

use anyhow::Context;
use redplan_core::Scenario;

/// The scenario in `file`, or the embedded default.
pub fn load_scenario(file: Option<&Path>) -> anyhow::Result<Scenario> {
    match file {
        Some(f) => Ok(Scenario::from_file(f)?),
        None => Ok(Scenario::paper()),
    }
}

/// Writes `text` to stdout. A reader that stops early (`redplan ... | head`) is not an error;
/// `print!` would panic there.
pub fn print_stdout(text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    match std::io::stdout().write_all(text.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(redplan_core::Error::Io {
            path: "<stdout>".to_string(),
            message: e.to_string(),
        }
        .into()),
        _ => Ok(()),
    }
}

/// Writes `text` to `path`, naming the file in the error.
pub fn write_file(path: &Path, text: &str) -> anyhow::Result<()> {
    std::fs::write(path, text)
        .map_err(|e| redplan_core::Error::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })
        .with_context(|| format!("writing {}", path.display()))
}
