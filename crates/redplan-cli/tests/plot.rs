//! `redplan plot` and `redplan plan --plot`: the figures are written, are well-formed XML and
//! hold the series they promise; a plan without samples, or a malformed one, is bad input.

// A test that cannot set up fails loudly.
#![allow(clippy::unwrap_used, clippy::panic)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const FIGURES: [&str; 5] = [
    "configuration_space.svg",
    "ra_bounds.svg",
    "motion.svg",
    "torques.svg",
    "engine_torques.svg",
];

fn redplan(args: &[&str]) -> Output {
    match Command::new(env!("CARGO_BIN_EXE_redplan")).args(args).output() {
        Ok(out) => out,
        Err(e) => panic!("running redplan {args:?}: {e}"),
    }
}

/// The path as an argument.
fn arg(path: &Path) -> &str {
    path.to_str().unwrap()
}

fn assert_success(out: &Output) {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

/// `redplan plan --planner fixed -q` (fixed hand orientation, well under a second) with `extra`.
fn fixed_plan(extra: &[&str]) -> Output {
    redplan(&[&["plan", "--planner", "fixed", "-q"], extra].concat())
}

/// `redplan plot PLAN --out-dir DIR`.
fn plot(plan: &Path, dir: &Path) -> Output {
    redplan(&["plot", arg(plan), "--out-dir", arg(dir)])
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("redplan-plot-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A quick plan of the fixed planner written to `dir/plan.json`.
fn quick_plan(dir: &Path) -> PathBuf {
    let file = dir.join("plan.json");
    assert_success(&fixed_plan(&["--out", arg(&file)]));
    file
}

/// A minimal XML well-formedness check: balanced, properly nested tags, quoted attributes.
/// Returns the element names in document order and the text between tags.
fn parse_xml(doc: &str) -> Result<(Vec<String>, Vec<String>), String> {
    let mut stack: Vec<String> = Vec::new();
    let mut elements = Vec::new();
    let mut texts = Vec::new();
    let mut rest = doc;
    while let Some(open) = rest.find('<') {
        let text = rest[..open].trim();
        if !text.is_empty() {
            if stack.is_empty() {
                return Err(format!("text outside the root: {text:?}"));
            }
            if text.contains('>') {
                return Err(format!("stray '>' in text {text:?}"));
            }
            texts.push(text.to_string());
        }
        rest = &rest[open..];
        if let Some(body) = rest.strip_prefix("<?") {
            let end = body.find("?>").ok_or("unterminated <?")?;
            rest = &body[end + 2..];
            continue;
        }
        if let Some(body) = rest.strip_prefix("<!--") {
            let end = body.find("-->").ok_or("unterminated comment")?;
            rest = &body[end + 3..];
            continue;
        }
        // Find the tag's end, skipping '>' inside quoted attribute values.
        let mut quote = None;
        let mut end = None;
        for (k, c) in rest.char_indices().skip(1) {
            match (quote, c) {
                (None, '"' | '\'') => quote = Some(c),
                (Some(q), c) if c == q => quote = None,
                (None, '>') => {
                    end = Some(k);
                    break;
                }
                (None, '<') => return Err("'<' inside a tag".into()),
                _ => {}
            }
        }
        let end = end.ok_or("unterminated tag")?;
        let tag = &rest[1..end];
        rest = &rest[end + 1..];
        if let Some(name) = tag.strip_prefix('/') {
            match stack.pop() {
                Some(open) if open == name.trim() => {}
                other => return Err(format!("</{name}> closes {other:?}")),
            }
            continue;
        }
        let self_closing = tag.ends_with('/');
        let tag = tag.trim_end_matches('/');
        let name = tag.split_whitespace().next().ok_or("empty tag")?.to_string();
        check_attributes(&tag[name.len()..])?;
        elements.push(name.clone());
        if !self_closing {
            stack.push(name);
        }
    }
    if !rest.trim().is_empty() {
        return Err(format!("trailing text {:?}", rest.trim()));
    }
    if let Some(open) = stack.pop() {
        return Err(format!("<{open}> never closed"));
    }
    Ok((elements, texts))
}

/// `name="value"` pairs separated by spaces.
fn check_attributes(mut attrs: &str) -> Result<(), String> {
    loop {
        attrs = attrs.trim_start();
        if attrs.is_empty() {
            return Ok(());
        }
        let eq = attrs
            .find('=')
            .ok_or(format!("attribute without value: {attrs:?}"))?;
        let value = attrs[eq + 1..].trim_start();
        let q = value.chars().next().ok_or("missing attribute value")?;
        if q != '"' && q != '\'' {
            return Err(format!("unquoted attribute value: {value:?}"));
        }
        let close = value[1..].find(q).ok_or("unterminated attribute value")?;
        attrs = &value[close + 2..];
    }
}

#[test]
fn the_xml_check_catches_broken_documents() {
    assert!(parse_xml("<svg a=\"1\"><text>x</text><rect/></svg>").is_ok());
    assert!(parse_xml("<svg><text>x</svg>").is_err());
    assert!(parse_xml("<svg a=1></svg>").is_err());
    assert!(parse_xml("<svg></svg><svg>").is_err());
}

struct Svg {
    elements: Vec<String>,
    texts: Vec<String>,
}

impl Svg {
    fn read(file: &Path) -> Self {
        let doc = std::fs::read_to_string(file).unwrap();
        let (elements, texts) = parse_xml(&doc).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        assert_eq!(elements.first().map(String::as_str), Some("svg"));
        assert!(doc.len() < 400_000, "{} is {} bytes", file.display(), doc.len());
        Self { elements, texts }
    }

    fn count(&self, element: &str) -> usize {
        self.elements.iter().filter(|e| *e == element).count()
    }

    fn has_text(&self, needle: &str) -> bool {
        self.texts.iter().any(|t| t.contains(needle))
    }

    fn assert_texts(&self, name: &str, needles: &[&str]) {
        for needle in needles {
            assert!(
                self.has_text(needle),
                "{name} lacks the text {needle:?}: {:?}",
                self.texts
            );
        }
    }
}

/// A quick plan of the paper planner at 1.0 m/s, close to the fastest, where the prohibited
/// area comes close to the path: the default scenario on a coarse grid of initial states, one
/// elbow branch.
fn quick_paper_plan(dir: &Path) -> PathBuf {
    let out = redplan(&["scenario", "--json"]);
    assert!(out.status.success());
    let mut scenario: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let paper = &mut scenario["planner"]["paper"];
    paper["eta_count"] = 16.into();
    paper["rv_count"] = 11.into();
    paper["densify_levels"] = 0.into();
    scenario["planner"]["elbow"] = "positive".into();
    let scenario_file = dir.join("coarse.json");
    std::fs::write(&scenario_file, scenario.to_string()).unwrap();
    let file = dir.join("paper.json");
    let out = redplan(&[
        "plan",
        arg(&scenario_file),
        "--planner",
        "paper",
        "--speed",
        "1.0",
        "-q",
        "--out",
        arg(&file),
    ]);
    assert_success(&out);
    file
}

#[test]
fn plot_writes_the_figures_with_their_series() {
    let dir = scratch("plot");
    let plan = quick_paper_plan(&dir);
    let figs = dir.join("figs");
    let out = plot(&plan, &figs);
    assert_success(&out);
    let stdout = String::from_utf8_lossy(&out.stdout);
    for name in FIGURES {
        assert!(stdout.contains(name), "{stdout}");
    }

    let config = Svg::read(&figs.join("configuration_space.svg"));
    config.assert_texts(
        "configuration_space",
        &[
            "Configuration space",
            "prohibited area",
            "planned path",
            "s (mm)",
            "eta (rad)",
            "Rv (rad/s)",
        ],
    );
    // The planned path in both panels, over shaded cells.
    assert!(config.count("polyline") >= 2);
    assert!(config.count("rect") > 10, "no prohibited area shaded");

    let ra = Svg::read(&figs.join("ra_bounds.svg"));
    ra.assert_texts(
        "ra_bounds",
        &[
            "Ra (planned)",
            "F = ra_min",
            "G = ra_max",
            "t (ms)",
            "Ra (rad/s^2)",
        ],
    );
    assert!(ra.count("polyline") >= 3, "Ra, F and G");
    assert!(ra.count("polygon") >= 1, "the band F..G");

    let motion = Svg::read(&figs.join("motion.svg"));
    motion.assert_texts(
        "motion",
        &["hand path", "x (mm)", "y (mm)", "whole arm", "near the hand"],
    );
    // The hand path in both panels, and many link segments (a stroboscope).
    assert!(motion.count("polyline") >= 2);
    assert!(motion.count("circle") >= 30);

    let torques = Svg::read(&figs.join("torques.svg"));
    torques.assert_texts(
        "torques",
        &[
            "paper planner",
            "pseudo-inverse (exceeds limits)",
            "tau_max",
            "tau1 (N m)",
            "tau2 (N m)",
            "tau3 (N m)",
            "t (ms)",
        ],
    );
    // Per joint: the plan and the baseline, plus the dashed limits.
    assert!(torques.count("polyline") >= 6);

    // Fig. 11: the torques rapier2d needs for the planned motion, over the plan's.
    let engine = Svg::read(&figs.join("engine_torques.svg"));
    engine.assert_texts(
        "engine_torques",
        &["rapier2d (engine inverse dynamics)", "paper planner", "tau_min"],
    );
    assert!(engine.count("polyline") >= 6);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn plan_with_plot_draws_right_after_planning() {
    let dir = scratch("plan-plot");
    let figs = dir.join("figs");
    assert_success(&fixed_plan(&["--plot", arg(&figs)]));
    for name in FIGURES {
        Svg::read(&figs.join(name));
    }
    // At the fixed orientation's (low) speed the prohibited area lies far from the plan, and
    // the figure says so instead of showing an empty slice.
    let config = Svg::read(&figs.join("configuration_space.svg"));
    config.assert_texts("configuration_space", &["fixed planner", "no prohibited state"]);
    let _ = std::fs::remove_dir_all(&dir);
}

fn assert_bad_input(out: &Output, needle: &str) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains(needle), "{stderr}");
}

#[test]
fn a_plan_without_samples_is_bad_input() {
    let dir = scratch("no-samples");
    let plan = quick_plan(&dir);
    let mut json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    json["samples"] = serde_json::json!([]);
    let empty = dir.join("empty.json");
    std::fs::write(&empty, json.to_string()).unwrap();
    let figs = dir.join("figs");
    assert_bad_input(&plot(&empty, &figs), "samples");
    assert!(!figs.join("torques.svg").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_malformed_or_missing_plan_is_bad_input() {
    let dir = scratch("malformed");
    let broken = dir.join("broken.json");
    std::fs::write(&broken, "{\"speed\": 1.0, \"samples\": [").unwrap();
    assert_bad_input(&plot(&broken, &dir), "broken.json");
    assert_bad_input(&plot(&dir.join("missing.json"), &dir), "missing.json");
    let _ = std::fs::remove_dir_all(&dir);
}
