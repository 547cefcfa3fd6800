//! The map's CSV: a `#` header that names the map, then one row per placement. Numbers are
//! written so that they read back exactly, so a resumed map writes the same file as an
//! uninterrupted one.

use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

use super::MapError;
use super::grid::{Grid, Row, Status};
use crate::error::{excerpt, read_text_file_if_any};
use crate::planar::Elbow;
use crate::planner::PlannerKind;
use crate::scenario::Scenario;

/// The first line of every map CSV.
pub const MAGIC: &str = "# redplan map v2";
/// What the first line of every version of the format starts with.
const MAGIC_PREFIX: &str = "# redplan map v";
/// The column line.
pub const COLUMNS: &str = "ix,iy,k,x_m,y_m,angle_rad,status,speed_m_s,elbow,reason,row_fnv1a64";

/// Why an existing CSV is not a part of this map.
#[derive(Debug, Clone, PartialEq)]
pub enum Foreign {
    /// It does not start with [`MAGIC`].
    NotAMap,
    /// It is a map CSV of another version of the format: its first line.
    Version(String),
    /// Its header names another map: the header key (`scenario_fnv1a64`, `planner`, `x`, `y` or
    /// `rotations`), the file's value and this map's.
    Other {
        /// Header key.
        key: &'static str,
        /// The value in the file (its first characters when it is long).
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
            Foreign::Version(first) => {
                format!(
                    "it is a map of another version of the format ({first}; this redplan reads {MAGIC:?})"
                )
            }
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

/// The file's `text` in a message: quoted, cut as [`excerpt`] does.
fn quoted(text: &str) -> String {
    format!("{:?}", excerpt(text))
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

/// The header: [`MAGIC`], the scenario's name, the identity lines, what a placement and a row's
/// fingerprint are, and the column line.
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
    text.push_str(
        "# row_fnv1a64: FNV-1a of this header and the row's other fields, which ties the row to this map\n",
    );
    text.push_str(COLUMNS);
    text.push('\n');
    text
}

/// A row's fingerprint: FNV-1a of the map's `header` followed by the row's other fields as
/// written (`body`). A row edited, or copied from a map of another scenario, planner or grid,
/// does not match it. It is a check, not a signature: anyone can compute it, which is why the
/// row a resumed map reports as its best is planned again.
fn fingerprint(header: &str, body: &str) -> String {
    format!("{:016x}", fnv1a64(format!("{header}{body}").as_bytes()))
}

/// The row's fields but the fingerprint, as one CSV line without its newline: fields quoted only
/// when they need it, the reason on one line.
fn body(row: &Row) -> Result<String, String> {
    let p = &row.placement;
    let (speed, elbow, reason) = match &row.status {
        Status::Certified { speed, elbow } => (speed.to_string(), elbow.name(), String::new()),
        Status::Unreachable(r) | Status::NoMotion(r) => (String::new(), "", r.replace(['\n', '\r'], " ")),
    };
    let mut out = ::csv::WriterBuilder::new()
        .terminator(::csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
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
    .map_err(|e| e.to_string())?;
    let bytes = out.into_inner().map_err(|e| e.to_string())?;
    let mut text = String::from_utf8(bytes).map_err(|e| e.to_string())?;
    text.pop();
    Ok(text)
}

/// One row of the map of `header` as a line of its CSV, fingerprint and newline included.
pub(super) fn row_line(header: &str, row: &Row) -> Result<String, String> {
    let body = body(row)?;
    // The fingerprint is hexadecimal: never a field that needs quotes.
    Ok(format!("{body},{}\n", fingerprint(header, &body)))
}

/// Rows as CSV text, in the order given.
fn rows_text<'a>(header: &str, rows: impl IntoIterator<Item = &'a Row>) -> Result<String, String> {
    rows.into_iter().map(|row| row_line(header, row)).collect()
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

/// Reads one data line as a row of the map of `header` on `grid`: its indices on the grid, its
/// coordinates the grid's, its status one the writer writes, and its fingerprint that of these
/// fields in this map.
fn parse_row(grid: &Grid, header: &str, line: &str) -> Result<Row, String> {
    let fields = fields(line)?;
    let [ix, iy, k, x, y, angle, status, speed, elbow, reason, seal] = &fields[..] else {
        return Err(format!("{} fields, expected 11 ({COLUMNS})", fields.len()));
    };
    let index = |name: &str, s: &str, n: usize| -> Result<usize, String> {
        match s.parse::<usize>() {
            Ok(v) if v < n => Ok(v),
            _ => Err(format!("{name} = {} is not an index below {n}", quoted(s))),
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
            return Err(format!(
                "{name} = {} is not the grid's value {want}",
                quoted(text)
            ));
        }
    }
    let status = match status.as_str() {
        "certified" => {
            let text = speed;
            let speed: f64 = text
                .parse()
                .map_err(|_| format!("speed_m_s = {} is not a number", quoted(text)))?;
            if !(speed.is_finite() && speed > 0.0) {
                return Err(format!("speed_m_s = {} is not a positive speed", quoted(text)));
            }
            let elbow = match elbow.as_str() {
                "positive" => Elbow::Positive,
                "negative" => Elbow::Negative,
                other => return Err(format!("elbow = {} is not positive or negative", quoted(other))),
            };
            Status::Certified { speed, elbow }
        }
        "unreachable" => Status::Unreachable(reason.clone()),
        "no_motion" => Status::NoMotion(reason.clone()),
        other => {
            return Err(format!(
                "status = {} is not certified, unreachable or no_motion",
                quoted(other)
            ));
        }
    };
    let row = Row { placement, status };
    if *seal != fingerprint(header, &body(&row)?) {
        return Err(format!(
            "the row of placement ({ix}, {iy}, {k}) does not match its row_fnv1a64 {}: it was \
             edited, or written for another map",
            quoted(seal)
        ));
    }
    Ok(row)
}

/// A row read back from an existing CSV, and its line there (from 1).
#[derive(Debug)]
pub(super) struct Resumed {
    /// Line number in the file, from 1.
    pub line: usize,
    /// The row.
    pub row: Row,
}

/// The rows an earlier run of the map of `header` left in `file`, by placement index (none when
/// there is no file). A last line without its newline (cut by an interruption) is dropped and
/// planned again. A file of another map, or none at all, or a row that is not one this map wrote,
/// is [`MapError::Foreign`].
pub(super) fn read_existing(
    file: &Path,
    header: &str,
    scenario: &Scenario,
    kind: PlannerKind,
    grid: &Grid,
) -> Result<BTreeMap<usize, Resumed>, MapError> {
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
    // Numbered from 1, as editors count.
    let mut lines = complete.lines().zip(1..);
    match lines.next() {
        Some((MAGIC, _)) => {}
        Some((first, _)) if first.starts_with(MAGIC_PREFIX) => {
            return Err(refuse(Foreign::Version(quoted(first))));
        }
        _ => return Err(refuse(Foreign::NotAMap)),
    }
    let mut found: BTreeMap<String, String> = BTreeMap::new();
    let mut columns = None;
    for (line, _) in lines.by_ref() {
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
                    have: excerpt(have),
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
    for (text, line) in lines {
        if text.trim().is_empty() {
            continue;
        }
        let row = parse_row(grid, header, text).map_err(|why| refuse(Foreign::Line { line, why }))?;
        let p = row.placement;
        if rows
            .insert(grid.index(p.ix, p.iy, p.k), Resumed { line, row })
            .is_some()
        {
            return Err(refuse(Foreign::Line {
                line,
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
    let text = header.to_string() + &rows_text(header, rows.values()).map_err(write_error)?;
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

    /// A header to fingerprint rows with: any text does.
    const HEADER: &str = "# redplan map v2\n# a test\n";

    #[test]
    fn rows_read_back_exactly_and_an_edited_row_is_refused() {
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
            let line = row_line(HEADER, &row).unwrap();
            assert_eq!(parse_row(&grid, HEADER, line.trim_end()).unwrap(), row, "{line}");
            // The same line under another map's header.
            let e = parse_row(&grid, "# another map\n", line.trim_end()).unwrap_err();
            assert!(e.contains("does not match its row_fnv1a64"), "{e}");
        }
        // A row off the grid is refused; so is an edited speed (the row is well formed, its
        // fingerprint is not the one of its fields). What the file holds is cut in messages.
        let refused = |line: &str| parse_row(&grid, HEADER, line).unwrap_err();
        let seal = ",0000000000000000";
        let long = "9".repeat(1000);
        let edited = row_line(HEADER, &rows_of(&grid)[0])
            .unwrap()
            .trim_end()
            .replace(",0.5,", ",99,");
        for (line, starts) in [
            (
                format!("0,0,0,0.1,-0.1,0,certified,1,positive,{seal}"),
                "x_m = \"0.1\" is not the grid's value -0.3",
            ),
            (
                format!("7,0,0,-0.3,-0.1,0,certified,1,positive,{seal}"),
                "ix = \"7\" is not an index below 7",
            ),
            (
                edited,
                "the row of placement (0, 0, 0) does not match its row_fnv1a64",
            ),
            (
                format!("{long},0,0,-0.3,-0.1,0,certified,1,positive,{seal}"),
                "ix = \"9999999999999999999999999999999999999999...\" is not an index",
            ),
            (
                format!("0,0,0,-0.3,-0.1,0,certified,-1e300,positive,{seal}"),
                "speed_m_s = \"-1e300\" is not a positive speed",
            ),
        ] {
            let e = refused(&line);
            assert!(e.starts_with(starts) && e.len() < 160, "{e}");
        }
    }

    fn rows_of(grid: &Grid) -> [Row; 1] {
        [Row {
            placement: grid.placement(0),
            status: Status::Certified {
                speed: 0.5,
                elbow: Elbow::Positive,
            },
        }]
    }

    #[test]
    fn fields_are_quoted_only_when_needed_and_an_open_quote_is_refused() {
        let grid = grid();
        let row = Row {
            placement: grid.placement(1),
            status: Status::NoMotion("a, \"b\"\nc".to_string()),
        };
        assert_eq!(
            body(&row).unwrap(),
            "1,0,0,-0.19999999999999998,-0.1,0,no_motion,,,\"a, \"\"b\"\" c\""
        );
        assert_eq!(
            body(&rows_of(&grid)[0]).unwrap(),
            "0,0,0,-0.3,-0.1,0,certified,0.5,positive,"
        );
        let line = row_line(HEADER, &rows_of(&grid)[0]).unwrap();
        let (body_part, seal) = line.trim_end().rsplit_once(',').unwrap();
        assert_eq!(body_part, "0,0,0,-0.3,-0.1,0,certified,0.5,positive,");
        assert_eq!(seal.len(), 16, "{seal}");
        assert_eq!(
            parse_row(&grid, HEADER, "0,0,0,-0.3,-0.1,0,no_motion,,,\"a, b").unwrap_err(),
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
