//! The one error type of the library. Every variant names what was wrong and why, so the CLI and
//! the Python package can pass the message on unchanged.

use thiserror::Error;

/// Everything that can go wrong in redplan.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum Error {
    /// A parameter has a value the model cannot use (negative mass, NaN, min >= max, ...).
    #[error("{field}: {reason} (got {value})")]
    InvalidParameter {
        /// Dotted path of the field, e.g. `arm.links[1].mass`.
        field: String,
        /// The offending value as written.
        value: String,
        /// Why it is refused.
        reason: String,
    },
    /// A scenario or plan file that does not parse (syntax, unknown field, wrong type).
    #[error("{source_name}: {message}")]
    Parse {
        /// File name or `<string>`.
        source_name: String,
        /// The parser's message, which names the field and the line.
        message: String,
    },
    /// A point of the path that no configuration of the arm reaches.
    #[error(
        "path: the point ({x:.6}, {y:.6}) m at s = {s:.6} m is out of the arm's reach \
         (distance {distance:.6} m from the base, reachable {min_reach:.6} to {max_reach:.6} m)"
    )]
    Unreachable {
        /// Arc length of the unreachable point nearest to or farthest from the base.
        s: f64,
        /// Its x coordinate.
        x: f64,
        /// Its y coordinate.
        y: f64,
        /// Its distance from the base.
        distance: f64,
        /// Inner radius of the reachable annulus.
        min_reach: f64,
        /// Outer radius of the reachable annulus.
        max_reach: f64,
    },
    /// A URDF description redplan cannot turn into an arm: the element (link or joint) and why.
    #[error("{source_name}: {element}: {reason}")]
    Urdf {
        /// File name or `<string>`.
        source_name: String,
        /// The element, e.g. `joint 'panda_finger_joint1'`.
        element: String,
        /// Why it is refused.
        reason: String,
    },
    /// Reading or writing a file failed.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// What the operating system said.
        message: String,
    },
    /// A request the chosen planner or model does not support (e.g. a planner for n != 3).
    #[error("unsupported: {what}")]
    Unsupported {
        /// What was asked.
        what: String,
    },
    /// The search ended without any motion that keeps the torques within their limits.
    #[error("no motion found: {reason}")]
    NoMotionFound {
        /// Where and why the search gave up.
        reason: String,
    },
}

impl Error {
    /// True when the error is the caller's input (exit code 2 in the CLI, `ScenarioError` in Python).
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, Error::NoMotionFound { .. })
    }

    /// Shorthand for [`Error::InvalidParameter`].
    pub fn invalid(field: impl Into<String>, value: impl ToString, reason: impl Into<String>) -> Self {
        Error::InvalidParameter {
            field: field.into(),
            value: compact_text(value.to_string()),
            reason: reason.into(),
        }
    }
}

/// A number as a message shows it: four decimals in the everyday range, else in exponent form
/// (1e308 is `1e308`, not 309 digits).
pub fn compact(x: f64) -> String {
    if x == 0.0 || !x.is_finite() || (1e-3..1e6).contains(&x.abs()) {
        format!("{x:.4}")
    } else {
        format!("{x:e}")
    }
}

/// `text` unchanged unless it is a float written out in more digits than any integer type has
/// (f64's `Display` never uses an exponent): then in exponent form.
fn compact_text(text: String) -> String {
    const LONGEST_INTEGER: usize = 20;
    match text.parse::<f64>() {
        Ok(x) if text.len() > LONGEST_INTEGER => format!("{x:e}"),
        _ => text,
    }
}

impl Error {
    /// The same error with a field named `from...` renamed `to...`: a layer that reads its input
    /// under other names (a scenario's `arm.urdf.` for the URDF loader's `chain.`) names the
    /// field the user wrote.
    pub fn with_field_prefix(self, from: &str, to: &str) -> Self {
        match self {
            Error::InvalidParameter { field, value, reason } => Error::InvalidParameter {
                field: match field.strip_prefix(from) {
                    Some(rest) => format!("{to}{rest}"),
                    None => field,
                },
                value,
                reason,
            },
            other => other,
        }
    }
}

/// A number in a message with all its digits, unless it is very large or small (then `{:e}`), so
/// that no message prints hundreds of digits: for numbers the user wrote or must compare exactly.
pub fn compact_exact(v: f64) -> String {
    if v == 0.0 || (1e-4..1e6).contains(&v.abs()) {
        v.to_string()
    } else {
        format!("{v:e}")
    }
}

/// Largest file read (bytes): 256 MiB, far above any scenario, URDF, plan or map the product
/// writes or reads within its default budgets.
pub const MAX_FILE_BYTES: u64 = 256 << 20;

/// Reads a text file, naming it in the error. Only regular files (or links to them) are read, and
/// at most [`MAX_FILE_BYTES`] of them: `/dev/zero`, a directory or a FIFO is refused without
/// reading it. Every file the product reads (scenario, plan, URDF, a map's CSV) comes through
/// here.
pub(crate) fn read_text_file(path: &std::path::Path) -> Result<String> {
    // Never None: a missing file is an error here.
    read_checked(path, false)?.ok_or_else(|| Error::Io {
        path: path.display().to_string(),
        message: "not found".to_string(),
    })
}

/// [`read_text_file`], with `None` for a file that does not exist.
pub(crate) fn read_text_file_if_any(path: &std::path::Path) -> Result<Option<String>> {
    read_checked(path, true)
}

fn read_checked(path: &std::path::Path, missing_ok: bool) -> Result<Option<String>> {
    use std::io::Read;
    let io = |message: String| Error::Io {
        path: path.display().to_string(),
        message,
    };
    // Looked at before opening: opening a FIFO would wait for a writer.
    let meta = match std::fs::metadata(path) {
        Ok(meta) => meta,
        Err(e) if missing_ok && e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(io(e.to_string())),
    };
    if !meta.is_file() {
        let kind = if meta.is_dir() {
            "a directory"
        } else {
            "not a regular file (a device, FIFO or socket)"
        };
        return Err(io(format!("{kind}: only regular files are read")));
    }
    let too_large = format!("larger than the {MAX_FILE_BYTES} bytes (256 MiB) a file read may have");
    if meta.len() > MAX_FILE_BYTES {
        return Err(io(format!("{} bytes, {too_large}", meta.len())));
    }
    let file = std::fs::File::open(path).map_err(|e| io(e.to_string()))?;
    let mut text = String::new();
    // The length may change while reading: never read more than the cap.
    file.take(MAX_FILE_BYTES + 1)
        .read_to_string(&mut text)
        .map_err(|e| io(e.to_string()))?;
    if text.len() as u64 > MAX_FILE_BYTES {
        return Err(io(too_large));
    }
    Ok(Some(text))
}

/// Longest duration a user may give (s): 1e6 s, about 11.6 days. Far above any budget the
/// planners or the bound need, and small enough that a deadline that far ahead is an instant
/// the clock can hold.
pub const MAX_SECONDS: f64 = 1e6;

/// User seconds as a [`std::time::Duration`], the one conversion every user-given duration goes
/// through: NaN, negatives and more than [`MAX_SECONDS`] are refused naming `field`.
pub fn seconds(field: &str, value: f64) -> Result<std::time::Duration> {
    if !(0.0..=MAX_SECONDS).contains(&value) {
        return Err(Error::invalid(
            field,
            value,
            format!("must be a number of seconds from 0 to {MAX_SECONDS}"),
        ));
    }
    Ok(std::time::Duration::from_secs_f64(value))
}

/// Most characters of a user's text that a message repeats.
pub const EXCERPT_CHARS: usize = 40;

/// The user's `text` as a message repeats it: its first [`EXCERPT_CHARS`] characters, `...`
/// marking a cut (a field of a damaged file, or an argument, may be megabytes long).
pub fn excerpt(text: &str) -> String {
    match text.char_indices().nth(EXCERPT_CHARS) {
        Some((end, _)) => format!("{}...", &text[..end]),
        None => text.to_string(),
    }
}

/// Result with the library's error.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Refuses NaN and infinities.
pub(crate) fn finite(field: &str, value: f64) -> Result<()> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(Error::invalid(field, value, "must be a finite number"))
    }
}

/// Refuses anything but a finite number above zero.
pub(crate) fn positive(field: &str, value: f64) -> Result<()> {
    finite(field, value)?;
    if value > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(field, value, "must be greater than 0"))
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

    use super::*;

    #[test]
    fn only_regular_files_within_the_cap_are_read() {
        let dir = std::env::temp_dir().join(format!("redplan-read-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let io_message = |result: Result<Option<String>>| match result {
            Err(Error::Io { path, message }) => format!("{path}: {message}"),
            other => panic!("expected an I/O error, got {other:?}"),
        };
        // A link to a device, a directory, a sparse file over the cap.
        let zero = dir.join("zero.csv");
        let _ = std::fs::remove_file(&zero);
        std::os::unix::fs::symlink("/dev/zero", &zero).unwrap();
        let message = io_message(read_text_file_if_any(&zero));
        assert!(message.contains("zero.csv: not a regular file"), "{message}");
        assert!(io_message(read_text_file_if_any(&dir)).contains("a directory"));
        let big = dir.join("big.urdf");
        std::fs::File::create(&big)
            .unwrap()
            .set_len(MAX_FILE_BYTES + 1)
            .unwrap();
        let message = io_message(read_text_file(&big).map(Some));
        assert!(
            message.contains("big.urdf: 268435457 bytes, larger than"),
            "{message}"
        );
        // A missing file is an error for one reader and nothing for the other.
        let missing = dir.join("missing.toml");
        assert_eq!(read_text_file_if_any(&missing).unwrap(), None);
        let message = io_message(read_text_file(&missing).map(Some));
        assert!(message.contains("missing.toml: No such file"), "{message}");
        let small = dir.join("small.toml");
        std::fs::write(&small, "a = 1\n").unwrap();
        assert_eq!(read_text_file(&small).unwrap(), "a = 1\n");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn numbers_in_messages_are_compact() {
        let message = Error::invalid("--speed", 1e308, "x").to_string();
        assert_eq!(message, "--speed: x (got 1e308)");
        let message = Error::invalid("f", 1e-300, "x").to_string();
        assert!(message.ends_with("(got 1e-300)"), "{message}");
        // Integers keep every digit.
        let message = Error::invalid("n", u64::MAX, "x").to_string();
        assert!(message.ends_with("(got 18446744073709551615)"), "{message}");
        assert_eq!(compact(0.5), "0.5000");
        assert_eq!(compact(1e308), "1e308");
        assert_eq!(compact(2.5e-9), "2.5e-9");
    }

    #[test]
    fn user_seconds_convert_up_to_the_maximum_and_are_refused_above_naming_the_field() {
        assert_eq!(seconds("t", 0.0).unwrap(), std::time::Duration::ZERO);
        assert_eq!(seconds("t", 1.5).unwrap().as_secs_f64(), 1.5);
        assert_eq!(seconds("t", MAX_SECONDS).unwrap().as_secs_f64(), MAX_SECONDS);
        // 1e19 s overflows an Instant, 1e308 s a Duration: refused, never a panic.
        for bad in [
            f64::NAN,
            -1.0,
            -0.0 - 1e-300,
            1.000001e6,
            1e18,
            1e19,
            1e308,
            f64::INFINITY,
        ] {
            match seconds("bound.time_budget_s", bad) {
                Err(Error::InvalidParameter { field, reason, .. }) => {
                    assert_eq!(field, "bound.time_budget_s");
                    assert!(reason.contains("from 0 to 1000000"), "{reason}");
                }
                other => panic!("{bad}: {other:?}"),
            }
        }
        // The budget a user can give is a deadline the clock can hold.
        assert!(
            std::time::Instant::now()
                .checked_add(seconds("t", MAX_SECONDS).unwrap())
                .is_some()
        );
    }
}
