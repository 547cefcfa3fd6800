//! A fuzz harness on stable Rust (proptest): scenario parsing and validation (planar and spatial),
//! URDF text, the plan reader, the bound's settings, and the map's grid and resumed CSV must never
//! panic, must refuse rather than accept what they cannot use, and must answer fast (validation
//! never starts a search; its budget check refuses settings that would need too much).
//!
//! The test command runs a bounded number of cases per property (`PROPTEST_CASES`, default 64).
//! `REDPLAN_FUZZ_SECONDS=600` runs every property again and again with fresh random inputs until
//! that many seconds have passed (with a test thread per property, `--test-threads 11`, they run
//! side by side, so the whole run takes about that long):
//!
//! ```sh
//! REDPLAN_FUZZ_SECONDS=600 cargo test --release -p redplan-core --test fuzz -- --nocapture --test-threads 11
//! ```

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::sync::OnceLock;
use std::time::{Duration, Instant};

use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRunner};
use redplan_core::planner::{NoProgress, PlannerKind};
use redplan_core::{Plan, Scenario, certify};

/// Longest a single parse-and-validate may take: validation is arithmetic on the settings and a
/// walk over the path's pieces, never a search.
const VALIDATION_LIMIT: Duration = Duration::from_secs(2);

/// Runs `test` on `strategy`: the bounded case count, or for REDPLAN_FUZZ_SECONDS seconds.
fn fuzz<S: Strategy>(name: &str, strategy: S, test: impl Fn(S::Value) -> Result<(), TestCaseError>)
where
    S::Value: std::fmt::Debug,
{
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(64);
    let seconds: Option<u64> = std::env::var("REDPLAN_FUZZ_SECONDS")
        .ok()
        .and_then(|v| v.parse().ok());
    let deadline = seconds.map(|s| Instant::now() + Duration::from_secs(s));
    let mut rounds = 0u64;
    loop {
        let mut runner = TestRunner::new(Config {
            cases,
            failure_persistence: None,
            ..Config::default()
        });
        if let Err(e) = runner.run(&strategy, &test) {
            panic!("{name}: {e}");
        }
        rounds += 1;
        match deadline {
            Some(d) if Instant::now() < d => continue,
            _ => break,
        }
    }
    if seconds.is_some() {
        println!("{name}: {} cases, no failure", rounds * u64::from(cases));
    }
}

/// Parses and validates, timing it.
fn parse_timed(text: &str, json: bool) -> Result<redplan_core::Result<Scenario>, TestCaseError> {
    let started = Instant::now();
    let result = if json {
        Scenario::from_json_str(text, "fuzz.json")
    } else {
        Scenario::from_toml_str(text, "fuzz.toml")
    };
    let took = started.elapsed();
    prop_assert!(took < VALIDATION_LIMIT, "validation took {took:?}");
    Ok(result)
}

/// Every error names something: a field, a file, a reason.
fn check_error(e: &redplan_core::Error) -> Result<(), TestCaseError> {
    prop_assert!(e.is_bad_input(), "not bad input: {e}");
    prop_assert!(!e.to_string().trim().is_empty());
    Ok(())
}

/// Values that break careless arithmetic.
fn extreme_number() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("0".to_string()),
        Just("-1".to_string()),
        Just("1e-300".to_string()),
        Just("1e300".to_string()),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("9223372036854775807".to_string()),
        Just("4294967296".to_string()),
        Just("64".to_string()),
        Just("1e-12".to_string()),
        any::<i64>().prop_map(|x| x.to_string()),
        any::<f64>().prop_map(|x| format!("{x:e}")),
        (0u32..40).prop_map(|k| format!("{}", 1u64 << k)),
    ]
}

fn default_toml() -> &'static str {
    static TEXT: OnceLock<String> = OnceLock::new();
    TEXT.get_or_init(|| Scenario::paper().to_toml_string())
}

/// The byte offsets of the numbers in a text.
fn number_spans(text: &str) -> Vec<(usize, usize)> {
    let bytes = text.as_bytes();
    let mut spans = Vec::new();
    let mut k = 0;
    while k < bytes.len() {
        let starts = bytes[k].is_ascii_digit()
            || (bytes[k] == b'-' && bytes.get(k + 1).is_some_and(u8::is_ascii_digit));
        if starts && (k == 0 || !(bytes[k - 1].is_ascii_alphanumeric() || bytes[k - 1] == b'_')) {
            let mut end = k + 1;
            while end < bytes.len() && (bytes[end].is_ascii_alphanumeric() || b".-+_".contains(&bytes[end])) {
                end += 1;
            }
            spans.push((k, end));
            k = end;
        } else {
            k += 1;
        }
    }
    spans
}

#[test]
fn arbitrary_text_never_panics() {
    fuzz(
        "arbitrary text",
        (any::<String>(), any::<bool>()),
        |(text, json)| {
            if let Err(e) = parse_timed(&text, json)? {
                check_error(&e)?;
            }
            Ok(())
        },
    );
}

#[test]
fn the_default_with_numbers_replaced_is_refused_or_valid_never_a_panic() {
    let spans = number_spans(default_toml());
    assert!(spans.len() > 30, "{}", spans.len());
    let strategy = proptest::collection::vec((0..spans.len(), extreme_number()), 1..4);
    fuzz("toml numbers", strategy, |edits| {
        let mut edits = edits;
        edits.sort_by_key(|(i, _)| std::cmp::Reverse(*i));
        edits.dedup_by_key(|(i, _)| *i);
        let mut text = default_toml().to_string();
        for (i, value) in &edits {
            let (a, b) = spans[*i];
            text.replace_range(a..b, value);
        }
        match parse_timed(&text, false)? {
            Err(e) => check_error(&e)?,
            // What is accepted is usable: it validates again and round-trips.
            Ok(s) => {
                prop_assert!(s.validate().is_ok());
                let back = Scenario::from_toml_str(&s.to_toml_string(), "again")
                    .map_err(|e| TestCaseError::fail(e.to_string()))?;
                prop_assert_eq!(back, s);
            }
        }
        Ok(())
    });
}

/// JSON pointers of every number in the default scenario.
fn json_number_pointers() -> &'static Vec<String> {
    static POINTERS: OnceLock<Vec<String>> = OnceLock::new();
    POINTERS.get_or_init(|| {
        fn walk(v: &serde_json::Value, at: String, out: &mut Vec<String>) {
            match v {
                serde_json::Value::Number(_) => out.push(at),
                serde_json::Value::Array(a) => a
                    .iter()
                    .enumerate()
                    .for_each(|(i, x)| walk(x, format!("{at}/{i}"), out)),
                serde_json::Value::Object(o) => o.iter().for_each(|(k, x)| walk(x, format!("{at}/{k}"), out)),
                _ => {}
            }
        }
        let json: serde_json::Value = serde_json::from_str(&Scenario::paper().to_json_string()).unwrap();
        let mut out = Vec::new();
        walk(&json, String::new(), &mut out);
        out
    })
}

fn json_value() -> impl Strategy<Value = serde_json::Value> {
    prop_oneof![
        any::<u64>().prop_map(serde_json::Value::from),
        any::<i64>().prop_map(serde_json::Value::from),
        any::<f64>()
            .prop_filter("finite", |x| x.is_finite())
            .prop_map(serde_json::Value::from),
        (0u32..64).prop_map(|k| serde_json::Value::from(1u64 << k)),
        (-320i32..320).prop_map(|e| serde_json::Value::from(10f64.powi(e))),
        Just(serde_json::Value::from("text")),
        Just(serde_json::Value::Null),
        Just(serde_json::json!([1, 2])),
    ]
}

#[test]
fn json_settings_set_to_anything_are_refused_or_valid_never_a_panic() {
    let pointers = json_number_pointers();
    let strategy = proptest::collection::vec((0..pointers.len(), json_value()), 1..4);
    fuzz("json fields", strategy, |edits| {
        let mut json: serde_json::Value = serde_json::from_str(&Scenario::paper().to_json_string()).unwrap();
        for (i, value) in &edits {
            *json.pointer_mut(&pointers[*i]).unwrap() = value.clone();
        }
        match parse_timed(&json.to_string(), true)? {
            Err(e) => check_error(&e)?,
            Ok(s) => prop_assert!(s.validate().is_ok()),
        }
        Ok(())
    });
}

/// A certified plan of the default scenario by the fixed-orientation baseline (fast), as JSON.
fn plan_json() -> &'static serde_json::Value {
    static PLAN: OnceLock<serde_json::Value> = OnceLock::new();
    PLAN.get_or_init(|| {
        let mut s = Scenario::paper();
        s.planner.baseline.eta_count = 36;
        s.planner.baseline.samples = 60;
        let plan = redplan_core::plan(&s, PlannerKind::Fixed, &NoProgress).expect("a fixed plan");
        serde_json::from_str(&plan.to_json_string()).unwrap()
    })
}

#[test]
fn the_plan_reader_accepts_its_own_plans() {
    let text = plan_json().to_string();
    let plan = Plan::from_json_str(&text, "plan.json").expect("a plan it wrote");
    assert!(plan.certificate.ok);
    assert_eq!(
        plan.certificate,
        certify(&plan.scenario, plan.speed, &plan.samples)
    );
}

/// One edit of a plan file.
#[derive(Debug, Clone)]
enum PlanEdit {
    /// A number of one sample set to a value.
    Field {
        sample: usize,
        field: usize,
        value: serde_json::Value,
    },
    /// A joint value of one sample moved by a relative amount.
    Joint {
        sample: usize,
        column: usize,
        joint: usize,
        delta: f64,
    },
    /// The speed scaled.
    Speed(f64),
    /// Samples kept from `from` to `to` (fractions).
    Cut(f64, f64),
    /// Two samples swapped.
    Swap(usize, usize),
    /// A scenario number set to a value.
    Scenario {
        pointer: usize,
        value: serde_json::Value,
    },
}

const SAMPLE_FIELDS: [&str; 9] = ["t", "s", "x", "y", "eta", "rv", "ra", "ra_min", "ra_max"];
const JOINT_COLUMNS: [&str; 4] = ["q", "qd", "qdd", "tau"];

fn plan_edit(samples: usize) -> impl Strategy<Value = PlanEdit> {
    let pointers = json_number_pointers().len();
    prop_oneof![
        (0..samples, 0..SAMPLE_FIELDS.len(), json_value())
            .prop_map(|(sample, field, value)| PlanEdit::Field { sample, field, value }),
        (
            0..samples,
            0..JOINT_COLUMNS.len(),
            0..3usize,
            prop_oneof![-1.0..-1e-3, 1e-3..1.0]
        )
            .prop_map(|(sample, column, joint, delta)| PlanEdit::Joint {
                sample,
                column,
                joint,
                delta
            }),
        prop_oneof![0.0..0.99, 1.01..10.0].prop_map(PlanEdit::Speed),
        (0.0..1.0f64, 0.0..1.0f64).prop_map(|(a, b)| PlanEdit::Cut(a.min(b), a.max(b))),
        (0..samples, 0..samples).prop_map(|(a, b)| PlanEdit::Swap(a, b)),
        (0..pointers, json_value()).prop_map(|(pointer, value)| PlanEdit::Scenario { pointer, value }),
    ]
}

/// Applies an edit; one that refers to a sample a previous edit cut away does nothing.
fn apply(plan: &mut serde_json::Value, edit: &PlanEdit) {
    let count = plan["samples"].as_array().map_or(0, Vec::len);
    match edit {
        PlanEdit::Field { sample, field, value } if *sample < count => {
            plan["samples"][*sample][SAMPLE_FIELDS[*field]] = value.clone();
        }
        PlanEdit::Joint {
            sample,
            column,
            joint,
            delta,
        } if *sample < count => {
            let cell = &mut plan["samples"][*sample][JOINT_COLUMNS[*column]][*joint];
            if let Some(x) = cell.as_f64() {
                // Relative to the value, and at least `delta` of the column's unit.
                *cell = serde_json::Value::from(x + delta * x.abs().max(1.0));
            }
        }
        PlanEdit::Speed(f) => {
            if let Some(v) = plan["speed"].as_f64() {
                plan["speed"] = serde_json::Value::from(v * f);
            }
        }
        PlanEdit::Cut(a, b) if count > 0 => {
            let samples = plan["samples"].as_array_mut().unwrap();
            let n = count as f64;
            let (from, to) = ((a * n) as usize, ((b * n) as usize).clamp(1, count));
            *samples = samples[from.min(to - 1)..to].to_vec();
        }
        PlanEdit::Swap(a, b) if *a < count && *b < count => {
            plan["samples"].as_array_mut().unwrap().swap(*a, *b);
        }
        PlanEdit::Scenario { pointer, value } => {
            let pointer = &json_number_pointers()[*pointer];
            if let Some(cell) = plan["scenario"].pointer_mut(pointer) {
                *cell = value.clone();
            }
        }
        _ => {}
    }
}

/// Whether an edit changed what the certificate judges (the speed and every sample's t, s, x, y,
/// eta and joint columns) by more than 1e-4 (1 + |value|), and torques also by more than 1e-6 of
/// the joint's limit span: far beyond the reader's tolerances, so such an edit must not pass as
/// certified. (Smaller edits may legitimately pass: a t of -5e-187 s instead of 0 is within every
/// tolerance, and so is a torque moved by 1e-3 N m in a file whose scenario's limit is 2.6e6 N m.)
fn motion_changed(edited: &serde_json::Value, original: &serde_json::Value) -> bool {
    fn differ(a: &serde_json::Value, b: &serde_json::Value) -> bool {
        match (a, b) {
            (serde_json::Value::Array(x), serde_json::Value::Array(y)) => {
                x.len() != y.len() || x.iter().zip(y).any(|(p, q)| differ(p, q))
            }
            _ => match (a.as_f64(), b.as_f64()) {
                (Some(x), Some(y)) => (x - y).abs() > 1e-4 * (1.0 + y.abs()),
                _ => a != b,
            },
        }
    }
    let (es, os) = (&edited["samples"], &original["samples"]);
    if differ(&edited["speed"], &original["speed"]) {
        return true;
    }
    // The certificate compares written torques with RNEA to 1e-9 of each joint's limit span, in
    // the file's own (possibly edited) scenario: a torque edit counts when it exceeds that too.
    let spans: Vec<f64> = edited["scenario"]["arm"]["links"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|l| l["torque_max"].as_f64().unwrap_or(0.0) - l["torque_min"].as_f64().unwrap_or(0.0))
        .collect();
    let tau_differs = |a: &serde_json::Value, b: &serde_json::Value| match (a.as_array(), b.as_array()) {
        (Some(x), Some(y)) if x.len() == y.len() => {
            x.iter()
                .zip(y)
                .enumerate()
                .any(|(i, (p, q))| match (p.as_f64(), q.as_f64()) {
                    (Some(p), Some(q)) => {
                        let span = spans.get(i).copied().unwrap_or(f64::INFINITY);
                        (p - q).abs() > (1e-4 * (1.0 + q.abs())).max(1e-6 * span.abs())
                    }
                    _ => p != q,
                })
        }
        _ => a != b,
    };
    match (es.as_array(), os.as_array()) {
        (Some(e), Some(o)) if e.len() == o.len() => e.iter().zip(o).any(|(x, y)| {
            ["t", "s", "x", "y", "eta", "q", "qd", "qdd"]
                .iter()
                .any(|k| differ(&x[*k], &y[*k]))
                || tau_differs(&x["tau"], &y["tau"])
        }),
        _ => true,
    }
}

#[test]
fn edited_plans_never_pass_as_certified() {
    let original = plan_json();
    let samples = original["samples"].as_array().unwrap().len();
    let strategy = proptest::collection::vec(plan_edit(samples), 1..3);
    fuzz("plan reader", strategy, |edits| {
        let mut plan = original.clone();
        for e in &edits {
            apply(&mut plan, e);
        }
        let changed = motion_changed(&plan, original);
        let started = Instant::now();
        let result = Plan::from_json_str(&plan.to_string(), "edited.json");
        prop_assert!(started.elapsed() < VALIDATION_LIMIT);
        match result {
            Err(e) => check_error(&e)?,
            Ok(read) => {
                // Whatever is read carries the certificate recomputed from what it holds.
                prop_assert_eq!(
                    &read.certificate,
                    &certify(&read.scenario, read.speed, &read.samples)
                );
                // An edit of the motion itself (speed, times, arc lengths, hand, joints,
                // torques) cannot pass as certified.
                if changed {
                    prop_assert!(!read.certificate.ok, "accepted as certified after {edits:?}");
                }
            }
        }
        Ok(())
    });
}

/// Found by the first 10-minute run: an eta of -2.4e16 rad passed the whole-turns check, since at
/// that size every f64 is a multiple of 2 pi to within rounding.
#[test]
fn a_huge_eta_is_refused() {
    let mut plan = plan_json().clone();
    plan["samples"][0]["eta"] = serde_json::json!(-24259476757253534i64);
    let e = Plan::from_json_str(&plan.to_string(), "huge-eta.json").expect_err("a huge eta");
    assert!(e.to_string().contains("samples[0].eta"), "{e}");
}

/// Floats that break careless grid arithmetic.
fn extreme_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        Just(-0.0),
        Just(f64::MAX),
        Just(f64::MIN),
        Just(1e308),
        Just(-1e308),
        Just(f64::MIN_POSITIVE),
        Just(5e-324),
        -1.0..1.0,
        any::<f64>(),
    ]
}

/// Point and rotation counts: none, few, at and past the caps, and the largest.
fn extreme_count() -> impl Strategy<Value = usize> {
    prop_oneof![
        0usize..4,
        Just(360),
        Just(361),
        Just(1000),
        Just(1001),
        Just(usize::MAX),
        any::<usize>(),
    ]
}

#[test]
fn map_grids_of_any_numbers_are_refused_or_valid_never_a_panic() {
    use redplan_core::map::{Axis, Grid};
    let axis = || (extreme_f64(), extreme_f64(), extreme_count());
    fuzz(
        "map grid",
        (axis(), axis(), extreme_count()),
        |((x0, x1, nx), (y0, y1, ny), k)| {
            let (x, y) = match (Axis::new(x0, x1, nx), Axis::new(y0, y1, ny)) {
                (Ok(x), Ok(y)) => (x, y),
                (Err(e), _) | (_, Err(e)) => return check_error(&e),
            };
            let grid = match Grid::new(x, y, k) {
                Ok(grid) => grid,
                Err(e) => return check_error(&e),
            };
            // Every placement of a grid accepted is a finite point with indices that map back.
            prop_assert!(grid.count() >= 1 && grid.count() <= redplan_core::map::MAX_PLACEMENTS);
            for index in [0, grid.count() / 2, grid.count() - 1] {
                let p = grid.placement(index);
                prop_assert!(p.x.is_finite() && p.y.is_finite() && p.angle.is_finite(), "{p:?}");
                prop_assert_eq!(grid.index(p.ix, p.iy, p.k), index);
            }
            Ok(())
        },
    );
}

/// A tiny map (the default scenario with a light fixed-orientation search, 2 x 2 placements of
/// which 2 are out of reach) and its CSV, made once.
struct TinyMap {
    scenario: Scenario,
    grid: redplan_core::map::Grid,
    rows: Vec<redplan_core::map::Row>,
    csv: String,
}

fn tiny_map() -> &'static TinyMap {
    use redplan_core::map::{Axis, Grid, MapRun};
    static MAP: OnceLock<TinyMap> = OnceLock::new();
    MAP.get_or_init(|| {
        let mut scenario = Scenario::paper();
        scenario.planner.baseline.eta_count = 72;
        scenario.planner.baseline.samples = 200;
        let grid = Grid::new(
            Axis::new(0.2, 0.6, 2).unwrap(),
            Axis::new(-0.2, 0.2, 2).unwrap(),
            1,
        )
        .unwrap();
        let file = scratch_csv();
        let rows = MapRun::with_csv(scenario.clone(), PlannerKind::Fixed, grid, &file)
            .unwrap()
            .run(&NoProgress)
            .unwrap();
        let csv = std::fs::read_to_string(&file).unwrap();
        let _ = std::fs::remove_file(&file);
        TinyMap {
            scenario,
            grid,
            rows,
            csv,
        }
    })
}

/// A fresh path for a map CSV (the properties run side by side).
fn scratch_csv() -> std::path::PathBuf {
    static COUNT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = COUNT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("redplan-fuzz-map-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(format!("map-{n}.csv"))
}

/// One way to damage a map CSV.
#[derive(Debug, Clone)]
enum CsvEdit {
    /// Cut at this fraction of its length.
    Truncate(f64),
    /// These bytes inserted at this fraction of its length.
    Garbage(f64, Vec<u8>),
    /// The number at this index of its numbers replaced.
    Number(usize, String),
    /// The line at this index replaced.
    Line(usize, String),
    /// The line at this index written twice.
    Twice(usize),
}

fn csv_edit() -> impl Strategy<Value = CsvEdit> {
    let huge = prop_oneof![
        extreme_number(),
        Just(format!("1{}", "0".repeat(400))),
        Just(format!("0.{}1", "0".repeat(400))),
        Just("-0".to_string()),
        Just("99".to_string()),
    ];
    prop_oneof![
        (0.0..1.0).prop_map(CsvEdit::Truncate),
        (0.0..1.0, proptest::collection::vec(any::<u8>(), 1..40)).prop_map(|(at, b)| CsvEdit::Garbage(at, b)),
        (0usize..200, huge).prop_map(|(k, v)| CsvEdit::Number(k, v)),
        (0usize..20, "[ -~]{0,60}").prop_map(|(k, v)| CsvEdit::Line(k, v)),
        (0usize..20).prop_map(CsvEdit::Twice),
    ]
}

fn edit_csv(text: &mut Vec<u8>, edit: &CsvEdit) {
    let at = |f: f64, len: usize| ((f * len as f64) as usize).min(len);
    match edit {
        CsvEdit::Truncate(f) => text.truncate(at(*f, text.len())),
        CsvEdit::Garbage(f, bytes) => {
            let k = at(*f, text.len());
            text.splice(k..k, bytes.iter().copied());
        }
        CsvEdit::Number(k, value) => {
            let Ok(s) = std::str::from_utf8(text) else { return };
            let spans = number_spans(s);
            if let Some(&(a, b)) = spans.get(k % spans.len().max(1)) {
                text.splice(a..b, value.bytes());
            }
        }
        CsvEdit::Line(k, _) | CsvEdit::Twice(k) => {
            let mut lines: Vec<Vec<u8>> = text.split(|&b| b == b'\n').map(<[u8]>::to_vec).collect();
            let k = k % lines.len();
            match edit {
                CsvEdit::Line(_, line) => lines[k] = line.as_bytes().to_vec(),
                _ => lines.insert(k, lines[k].clone()),
            }
            *text = lines.join(&b'\n');
        }
    }
}

#[test]
fn damaged_map_files_are_refused_or_read_back_true_never_a_panic() {
    use redplan_core::map::{MapError, MapRun};
    let map = tiny_map();
    fuzz("map file", proptest::collection::vec(csv_edit(), 1..3), |edits| {
        let mut text = map.csv.clone().into_bytes();
        for e in &edits {
            edit_csv(&mut text, e);
        }
        let file = scratch_csv();
        std::fs::write(&file, &text).unwrap();
        let result = MapRun::with_csv(map.scenario.clone(), PlannerKind::Fixed, map.grid, &file)
            .and_then(|run| run.run(&NoProgress));
        let _ = std::fs::remove_file(&file);
        match result {
            // Whatever a resumed map reports is what planning gives: a damaged row is refused or
            // dropped and planned again, never taken for the truth.
            Ok(rows) => prop_assert_eq!(&rows, &map.rows, "after {:?}", edits),
            Err(MapError::Foreign { file: name, why }) => {
                prop_assert!(name.ends_with(".csv"), "{name}");
                prop_assert!(!why.to_string().trim().is_empty());
                // A message repeats only a little of what the file holds.
                prop_assert!(why.to_string().len() < 400, "{why}");
            }
            Err(MapError::Core(e)) => check_error(&e)?,
            Err(e) => prop_assert!(false, "not a refusal of the file: {e}"),
        }
        Ok(())
    });
}

/// The built-in UR5's URDF, as a user would start from it.
const UR5_URDF: &str = include_str!("../../../models/ur5.urdf");

#[derive(Debug, Clone)]
enum UrdfEdit {
    /// Replace the k-th number.
    Number(usize, String),
    /// Cut the bytes [a, a + len) (at char boundaries).
    Cut(usize, usize),
    /// Repeat the bytes [a, a + len) in place: a duplicated element, link or joint.
    Repeat(usize, usize),
}

fn urdf_edit(numbers: usize, len: usize) -> impl Strategy<Value = UrdfEdit> {
    prop_oneof![
        4 => (0..numbers, extreme_number()).prop_map(|(k, v)| UrdfEdit::Number(k, v)),
        1 => (0..len, 1usize..400).prop_map(|(a, n)| UrdfEdit::Cut(a, n)),
        1 => (0..len, 1usize..400).prop_map(|(a, n)| UrdfEdit::Repeat(a, n)),
    ]
}

fn char_range(text: &str, a: usize, n: usize) -> std::ops::Range<usize> {
    let mut a = a.min(text.len());
    while !text.is_char_boundary(a) {
        a -= 1;
    }
    let mut b = (a + n).min(text.len());
    while !text.is_char_boundary(b) {
        b -= 1;
    }
    a..b
}

#[test]
fn urdf_text_edited_is_refused_or_a_usable_arm_never_a_panic() {
    use redplan_core::spatial::{ChainSpec, SpatialArm};
    let spans = number_spans(UR5_URDF);
    assert!(spans.len() > 50, "{}", spans.len());
    let strategy = proptest::collection::vec(urdf_edit(spans.len(), UR5_URDF.len()), 1..4);
    let chain = ChainSpec::new("base_link", "tool0");
    fuzz("urdf text", strategy, |edits| {
        let mut text = UR5_URDF.to_string();
        // Numbers from the back, so that the spans before stay where they were.
        let mut numbers: Vec<(usize, String)> = edits
            .iter()
            .filter_map(|e| match e {
                UrdfEdit::Number(k, v) => Some((*k, v.clone())),
                _ => None,
            })
            .collect();
        numbers.sort_by_key(|(k, _)| std::cmp::Reverse(*k));
        numbers.dedup_by_key(|(k, _)| *k);
        for (k, value) in &numbers {
            let (a, b) = spans[*k];
            text.replace_range(a..b, value);
        }
        for edit in &edits {
            match edit {
                UrdfEdit::Cut(a, n) => {
                    let range = char_range(&text, *a, *n);
                    text.replace_range(range, "");
                }
                UrdfEdit::Repeat(a, n) => {
                    let range = char_range(&text, *a, *n);
                    let piece = text[range.clone()].to_string();
                    text.insert_str(range.end, &piece);
                }
                UrdfEdit::Number(..) => {}
            }
        }
        let started = Instant::now();
        let arm = SpatialArm::from_urdf_str(&text, "fuzz.urdf", &chain);
        prop_assert!(
            started.elapsed() < VALIDATION_LIMIT,
            "loading took {:?}",
            started.elapsed()
        );
        match arm {
            Err(e) => check_error(&e)?,
            // What is accepted is an arm: finite torques at rest, limits the planners can read.
            Ok(arm) => {
                let n = arm.dof();
                let tau = arm
                    .rnea(
                        &vec![0.1; n],
                        &vec![0.2; n],
                        &vec![0.3; n],
                        &nalgebra::Vector3::new(0.0, 0.0, -9.81),
                    )
                    .map_err(|e| TestCaseError::fail(e.to_string()))?;
                prop_assert!(tau.iter().all(|t| t.is_finite()), "{tau:?}");
                for l in arm.joint_limits(true) {
                    prop_assert!(l.torque_max > 0.0 && l.torque_min < 0.0, "{l:?}");
                    prop_assert!(l.position_min <= l.position_max, "{l:?}");
                }
            }
        }
        Ok(())
    });
}

/// Cases of the properties that build a spatial task (an atlas of Newton solutions each).
fn fewer_cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(64u32)
        .div_ceil(4)
}

#[test]
fn spatial_scenarios_with_numbers_replaced_are_refused_or_prepared_never_a_panic() {
    let text = Scenario::example("ur5-weld-line").unwrap().to_toml_string();
    let spans = number_spans(&text);
    assert!(spans.len() > 20, "{}", spans.len());
    let strategy = proptest::collection::vec((0..spans.len(), extreme_number()), 1..3);
    let mut runner = TestRunner::new(Config {
        cases: fewer_cases(),
        failure_persistence: None,
        ..Config::default()
    });
    let result = runner.run(&strategy, |edits| {
        let mut edits = edits;
        edits.sort_by_key(|(i, _)| std::cmp::Reverse(*i));
        edits.dedup_by_key(|(i, _)| *i);
        let mut edited = text.clone();
        for (i, value) in &edits {
            let (a, b) = spans[*i];
            edited.replace_range(a..b, value);
        }
        let scenario = match parse_timed(&edited, false)? {
            Err(e) => return check_error(&e),
            Ok(s) => s,
        };
        // Accepted: the task is built (the arm, the seam, the atlas) or refused with a reason;
        // a seam no joint limits allow is no motion, every other refusal is bad input.
        match redplan_core::task::prepare(&scenario) {
            Ok(_) => {}
            Err(e @ redplan_core::Error::NoMotionFound { .. }) => prop_assert!(!e.to_string().is_empty()),
            Err(e) => check_error(&e)?,
        }
        Ok(())
    });
    if let Err(e) = result {
        panic!("spatial scenario numbers: {e}");
    }
}

#[test]
fn bound_settings_set_to_anything_are_refused_or_valid_never_a_panic() {
    use redplan_core::bound::BoundSettings;
    let keys = [
        "time_budget_s",
        "eta_cells",
        "deta_cells",
        "stages",
        "levels",
        "tolerance",
        "passes",
    ];
    let strategy = proptest::collection::vec((0..keys.len(), extreme_number()), 1..5);
    fuzz("bound settings", strategy, |edits| {
        let fields: Vec<String> = edits
            .iter()
            .map(|(k, v)| format!("\"{}\": {v}", keys[*k]))
            .collect();
        let json = format!("{{{}}}", fields.join(", "));
        // JSON has no nan or inf: those are refused by the reader, as any malformed file.
        let Ok(settings) = serde_json::from_str::<BoundSettings>(&json) else {
            return Ok(());
        };
        match settings.validate() {
            Err(e) => check_error(&e)?,
            Ok(()) => {
                let budget = settings
                    .time_budget()
                    .map_err(|e| TestCaseError::fail(e.to_string()))?;
                prop_assert!(
                    budget > Duration::ZERO && budget.as_secs_f64() <= redplan_core::error::MAX_SECONDS
                );
            }
        }
        Ok(())
    });
}
