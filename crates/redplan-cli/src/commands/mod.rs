//! One module per subcommand.

pub mod animate;
pub mod bound;
pub mod compare;
pub mod export;
pub mod map;
pub mod plan;
pub mod plot;
pub mod scenario;
pub mod verify;

use std::path::Path;

use redplan_core::Scenario;

use crate::OutputError;

/// The scenario in `file`, or the embedded default.
pub fn load_scenario(file: Option<&Path>) -> anyhow::Result<Scenario> {
    match file {
        Some(f) => Ok(Scenario::from_file(f)?),
        None => Ok(Scenario::paper()),
    }
}

/// Writes `text` to stdout and flushes it. A reader that stops early (`redplan ... | head`) is not
/// an error (`print!` would panic there); any other failure (a full disk) is an [`OutputError`].
pub fn print_stdout(text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(output_error(Path::new("<stdout>"), e.to_string()))
        }
        _ => Ok(()),
    }
}

/// Writes `text` to `path`; a failure is an [`OutputError`] naming the file.
pub fn write_file(path: &Path, text: &str) -> anyhow::Result<()> {
    std::fs::write(path, text).map_err(|e| output_error(path, e.to_string()))
}

/// A file or directory that cannot be written (exit 3).
fn output_error(path: &Path, message: String) -> anyhow::Error {
    OutputError {
        path: path.display().to_string(),
        message,
    }
    .into()
}

/// Checks, before any planning, that `path` can be written: it is not a directory, its directory
/// exists, and a file can be created or opened for writing there. A file this creates is removed
/// again; an existing file is left as it is.
pub fn check_output_file(path: &Path) -> anyhow::Result<()> {
    let fail = |message: String| output_error(path, message);
    if path.is_dir() {
        return Err(fail("is a directory".to_string()));
    }
    let existed = path.exists();
    std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)
        .map_err(|e| fail(e.to_string()))?;
    if !existed {
        let _ = std::fs::remove_file(path);
    }
    Ok(())
}

/// Checks, before any planning, that figures can be written into `dir`: creates it when missing
/// and writes and removes a probe file in it.
pub fn check_output_dir(dir: &Path) -> anyhow::Result<()> {
    let fail = |message: String| output_error(dir, message);
    std::fs::create_dir_all(dir).map_err(|e| fail(e.to_string()))?;
    let probe = dir.join(format!(".redplan-write-check-{}", std::process::id()));
    std::fs::write(&probe, b"").map_err(|e| fail(format!("cannot write into it: {e}")))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}
