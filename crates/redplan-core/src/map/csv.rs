//! The map's CSV: a `#` header that names the map, then one row per placement. Numbers are
//! written so that they read back exactly, so a resumed map writes the same file as an
//! uninterrupted one.

use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

use super::MapError;
use super::grid::{Grid, Row, Status};
use crate::error::read_text_file_if_any;
use crate::planar::Elbow;
use crate::planner::PlannerKind;
use crate::scenario::Scenario;

/// The first line of every map CSV.
pub const MAGIC: &str = "# redplan map v1";
/// The column line.
pub const COLUMNS: &str = "ix,iy,k,x_m,y_m,angle_rad,status,speed_m_s,elbow,reason";

/// Why an existing CSV is not a part of this map.
#[derive(Debug, Clone, PartialEq)]
pub enum Foreign {
    /// It does not start with [`MAGIC`].
    NotAMap,
    /// Its header names another map: the header key (`scenario_fnv1a64`, `planner`, `x`, `y` or
    /// `rotations`), the file's value and this map's.
    Other {
        /// Header key.
        key: &'static str,
        /// The value in the file.
        have: String,
        /// The value of this map.
        want: String,
    },
    /// Its header has no line for this key.
    Missing(&'static str),
    /// Its column line is not [`COLUMNS`].
    Columns,
    /// A data line that is not a row of this map: its line number (from 1) and why.
    Line {
        /// Line number in the file, from 1.
        line: usize,
        /// Why it is refused.
        why: String,
    },
}

impl Foreign {
    /// The reason in words, with the grid's keys (`x`, `y`, `rotations`) spelled by `option`:
    /// the CLI names its options, Python its arguments.
    pub fn describe(&self, option: impl Fn(&str) -> String) -> String {
        match self {
            Foreign::NotAMap => format!("does not start with {MAGIC:?}"),
            Foreign::Other { key, have, want } => {
                let what = match *key {
                    "scenario_fnv1a64" => "another scenario".to_string(),
                    "planner" => format!("the {have} planner, not {want}"),
                    key => format!("{} {have}, not {want}", option(key)),
                };
                format!("it holds a map of {what}")
            }
            Foreign::Missing(key) => format!("its header has no {key:?} line"),
            Foreign::Columns => format!("its columns are not {COLUMNS}"),
            Foreign::Line { line, why } => format!("line {line}: {why}"),
        }
    }
}

impl fmt::Display for Foreign {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.describe(|key| format!("{key} =")))
    }
}

/// The `#` lines that identify a map: what a resumed CSV must match.
fn identity(scenario: &Scenario, kind: PlannerKind, grid: &Grid) -> Vec<(&'static str, String)> {
    vec![
        (
            "scenario_fnv1a64",
            format!("{:016x}", fnv1a64(scenario.to_json_string().as_bytes())),
        ),
        ("planner", kind.name().to_string()),
        ("x", grid.x.to_string()),
        ("y", grid.y.to_string()),
        ("rotations", grid.rotations.to_string()),
    ]
}

/// 64-bit FNV-1a: a fingerprint that stays the same across builds and platforms (std's hasher
/// does not promise that).
fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The header: [`MAGIC`], the scenario's name, the identity lines, what a placement is, and the
/// column line.
pub fn header(scenario: &Scenario, kind: PlannerKind, grid: &Grid) -> String {
    let mut text = format!("{MAGIC}\n");
    // The name is informative only; keep it on one line.
    let name: String = scenario
        .name
        .chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect();
    text.push_str(&format!("# scenario: {name}\n"));
    for (key, value) in identity(scenario, kind, grid) {
        text.push_str(&format!("# {key}: {value}\n"));
    }
    text.push_str(
        "# placement: the path's bounding-box centre at (x_m, y_m), turned by angle_rad about it\n",
    );
    text.push_str(COLUMNS);
    text.push('\n');
    text
}

/// A CSV writer of rows: fields quoted only when they need it, `\n` after each row.
pub(super) fn writer<W: std::io::Write>(out: W) -> ::csv::Writer<W> {
    ::csv::WriterBuilder::new()
        .terminator(::csv::Terminator::Any(b'\n'))
        .from_writer(out)
}

/// Writes one row. The reason goes on one line.
pub(super) fn write_row<W: std::io::Write>(out: &mut ::csv::Writer<W>, row: &Row) -> ::csv::Result<()> {
    let p = &row.placement;
    let (speed, elbow, reason) = match &row.status {
        Status::Certified { speed, elbow } => (speed.to_string(), elbow.name(), String::new()),
        Status::Unreachable(r) | Status::NoMotion(r) => (String::new(), "", r.replace(['\n', '\r'], " ")),
    };
    out.write_record([
        p.ix.to_string().as_str(),
        &p.iy.to_string(),
        &p.k.to_string(),
        &p.x.to_string(),
        &p.y.to_string(),
        &p.angle.to_string(),
        row.status.name(),
        &speed,
        elbow,
        &reason,
    ])
}

/// Rows as CSV text, in the order given.
fn rows_text<'a>(rows: impl IntoIterator<Item = &'a Row>) -> Result<String, String> {
    let mut out = writer(Vec::new());
    for row in rows {
        write_row(&mut out, row).map_err(|e| e.to_string())?;
    }
    let bytes = out.into_inner().map_err(|e| e.to_string())?;
    String::from_utf8(bytes).map_err(|e| e.to_string())
}

/// Splits one CSV line into its fields. A quote still open at the end of the line is refused: the
/// writer never splits a row over lines.
fn fields(line: &str) -> Result<Vec<String>, String> {
    let text = format!("{line}\n");
    let mut reader = ::csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(text.as_bytes());
    let record = match reader.records().next() {
        Some(record) => record.map_err(|e| e.to_string())?,
        None => ::csv::StringRecord::from(vec![""]),
    };
    // Within an open quote the line's newline is read as part of the field.
    if record.iter().any(|f| f.contains('\n')) {
        return Err("an unclosed quote".to_string());
    }
    Ok(record.iter().map(str::to_string).collect())
}

/// Reads one data line as a row of `grid`: its indices on the grid, its coordinates the grid's,
/// its status one the writer writes.
fn parse_row(grid: &Grid, line: &str) -> Result<Row, String> {
    let fields = fields(line)?;
    let [ix, iy, k, x, y, angle, status, speed, elbow, reason] = &fields[..] else {
        return Err(format!("{} fields, expected 10 ({COLUMNS})", fields.len()));
    };
    let index = |name: &str, s: &str, n: usize| -> Result<usize, String> {
        match s.parse::<usize>() {
            Ok(v) if v < n => Ok(v),
            _ => Err(format!("{name} = {s:?} is not an index below {n}")),
        }
    };
    let (ix, iy, k) = (
        index("ix", ix, grid.x.n)?,
        index("iy", iy, grid.y.n)?,
        index("k", k, grid.rotations)?,
    );
    let placement = grid.placement(grid.index(ix, iy, k));
    for (name, text, want) in [
        ("x_m", x, placement.x),
        ("y_m", y, placement.y),
        ("angle_rad", angle, placement.angle),
    ] {
        if text.parse::<f64>().ok() != Some(want) {
            return Err(format!("{name} = {text} is not the grid's value {want}"));
        }
    }
    let status = match status.as_str() {
        "certified" => {
            let speed: f64 = speed
                .parse()
                .map_err(|_| format!("speed_m_s = {speed:?} is not a number"))?;
            if !(speed.is_finite() && speed > 0.0) {
                return Err(format!("speed_m_s = {speed} is not a positive speed"));
            }
            let elbow = match elbow.as_str() {
                "positive" => Elbow::Positive,
                "negative" => Elbow::Negative,
                other => return Err(format!("elbow = {other:?} is not positive or negative")),
            };
            Status::Certified { speed, elbow }
        }
        "unreachable" => Status::Unreachable(reason.clone()),
        "no_motion" => Status::NoMotion(reason.clone()),
        other => {
            return Err(format!(
                "status = {other:?} is not certified, unreachable or no_motion"
            ));
        }
    };
    Ok(Row { placement, status })
}

/// The rows an earlier run of the same map left in `file`, by placement index (none when there
/// is no file). A last line without its newline (cut by an interruption) is dropped and planned
/// again. A file of another map, or none at all, is [`MapError::Foreign`].
pub(super) fn read_existing(
    file: &Path,
    scenario: &Scenario,
    kind: PlannerKind,
    grid: &Grid,
) -> Result<BTreeMap<usize, Row>, MapError> {
    let Some(text) = read_text_file_if_any(file).map_err(MapError::Core)? else {
        return Ok(BTreeMap::new());
    };
    let refuse = |why: Foreign| MapError::Foreign {
        file: file.display().to_string(),
        why,
    };
    let complete = match text.rfind('\n') {
        Some(end) => &text[..=end],
        None => "",
    };
    let mut lines = complete.lines();
    if lines.next() != Some(MAGIC) {
        return Err(refuse(Foreign::NotAMap));
    }
    let mut found: BTreeMap<String, String> = BTreeMap::new();
    let mut columns = None;
    for line in lines.by_ref() {
        if let Some(rest) = line.strip_prefix("# ") {
            if let Some((key, value)) = rest.split_once(": ") {
                found.insert(key.to_string(), value.to_string());
            }
        } else {
            columns = Some(line);
            break;
        }
    }
    for (key, want) in identity(scenario, kind, grid) {
        match found.get(key) {
            Some(have) if *have == want => {}
            Some(have) => {
                return Err(refuse(Foreign::Other {
                    key,
                    have: have.clone(),
                    want,
                }));
            }
            None => return Err(refuse(Foreign::Missing(key))),
        }
    }
    if columns != Some(COLUMNS) {
        return Err(refuse(Foreign::Columns));
    }
    let mut rows = BTreeMap::new();
    let header_lines = found.len() + 3;
    for (k, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let line_number = header_lines + k;
        let row = parse_row(grid, line).map_err(|why| {
            refuse(Foreign::Line {
                line: line_number,
                why,
            })
        })?;
        let p = row.placement;
        if rows.insert(grid.index(p.ix, p.iy, p.k), row).is_some() {
            return Err(refuse(Foreign::Line {
                line: line_number,
                why: format!("placement ({}, {}, {}) is there twice", p.ix, p.iy, p.k),
            }));
        }
    }
    Ok(rows)
}

/// Writes the header and `rows` in placement order, through a temporary file so that an
/// interruption never leaves half a CSV.
pub(super) fn write_sorted(file: &Path, header: &str, rows: &BTreeMap<usize, Row>) -> Result<(), MapError> {
    let tmp = file.with_extension("csv.tmp");
    let write_error = |message: String| MapError::Write {
        path: tmp.display().to_string(),
        message,
    };
    let text = header.to_string() + &rows_text(rows.values()).map_err(write_error)?;
    std::fs::write(&tmp, text).map_err(|e| write_error(e.to_string()))?;
    std::fs::rename(&tmp, file).map_err(|e| MapError::Replace {
        path: file.display().to_string(),
        message: e.to_string(),
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::super::grid::Axis;
    use super::*;

    fn grid() -> Grid {
        Grid::new(
            Axis::new(-0.3, 0.3, 7).unwrap(),
            Axis::new(-0.1, 0.2, 3).unwrap(),
            3,
        )
        .unwrap()
    }

    #[test]
    fn rows_read_back_exactly() {
        let grid = grid();
        let rows = [
            Row {
                placement: grid.placement(5),
                status: Status::Certified {
                    speed: 1.132_417_654_321,
                    elbow: Elbow::Negative,
                },
            },
            Row {
                placement: grid.placement(40),
                status: Status::Unreachable("path: the point (0.4, 0) m, \"far\"".to_string()),
            },
            Row {
                placement: grid.placement(62),
                status: Status::NoMotion("no motion found: a, b".to_string()),
            },
        ];
        for row in rows {
            let line = rows_text([&row]).unwrap();
            assert_eq!(parse_row(&grid, line.trim_end()).unwrap(), row, "{line}");
        }
        // A row off the grid is refused.
        assert!(parse_row(&grid, "0,0,0,0.1,-0.1,0,certified,1,positive,").is_err());
        assert!(parse_row(&grid, "7,0,0,-0.3,-0.1,0,certified,1,positive,").is_err());
    }

    #[test]
    fn fields_are_quoted_only_when_needed_and_an_open_quote_is_refused() {
        let grid = grid();
        let row = Row {
            placement: grid.placement(1),
            status: Status::NoMotion("a, \"b\"\nc".to_string()),
        };
        assert_eq!(
            rows_text([&row]).unwrap(),
            "1,0,0,-0.19999999999999998,-0.1,0,no_motion,,,\"a, \"\"b\"\" c\"\n"
        );
        let row = Row {
            placement: grid.placement(0),
            status: Status::Certified {
                speed: 0.5,
                elbow: Elbow::Positive,
            },
        };
        assert_eq!(
            rows_text([&row]).unwrap(),
            "0,0,0,-0.3,-0.1,0,certified,0.5,positive,\n"
        );
        assert_eq!(
            parse_row(&grid, "0,0,0,-0.3,-0.1,0,no_motion,,,\"a, b").unwrap_err(),
            "an unclosed quote"
        );
        assert_eq!(fields("a,b\"c,\"d\"\"e\"f").unwrap(), ["a", "b\"c", "d\"ef"]);
    }

    #[test]
    fn the_fingerprint_is_fnv1a() {
        // Reference values of 64-bit FNV-1a.
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
    }
}
