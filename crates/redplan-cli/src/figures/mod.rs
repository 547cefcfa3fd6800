//! The paper's figures drawn from a plan, as SVG (plotters' SVG backend writes text as `<text>`
//! elements, so no font files are needed). One function per figure, each returning the SVG text:
//!
//! - [`configuration_space`]: the seed's Fig. 4, the prohibited area at the plan's speed with the
//!   planned path over it;
//! - [`ra_bounds`]: Fig. 5, Ra with its bounds F and G;
//! - [`motion`]: Fig. 6, the arm as a stroboscope with the hand path (a spatial arm: three
//!   projections);
//! - [`torques`]: Figs. 7-8, the joint torques of the plan and of the pseudo-inverse baseline
//!   against the limits;
//! - [`engine_torques`]: Fig. 11, torques replayed by a physics engine against the planned ones
//!   (the hook for `redplan_core::replay`; rapier3d's for a spatial plan);
//! - [`torque_ratios`]: every joint's torque over its limit in one panel (spatial plans, whose
//!   six or seven joints replace the per-joint comparison with the pseudo-inverse controller).
//!
//! Long series are thinned for drawing only (keeping each bucket's extremes, so peaks survive);
//! nothing is computed from the thinned points.

mod configuration;
mod heat_map;
mod motion;
mod ra_bounds;
mod torques;

use std::path::{Path, PathBuf};

use anyhow::Context;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use redplan_core::Plan;
use redplan_core::planner::{NoProgress, PlannerKind, evaluate_speed};
use redplan_core::replay::ReplaySettings;
use redplan_core::scenario::ArmSpec;

pub use configuration::configuration_space;
pub use heat_map::{HeatMap, HeatMapCell, heat_map};
pub(crate) use motion::chain_points;
pub use motion::motion;
pub use ra_bounds::ra_bounds;
pub use torques::{TorqueSeries, engine_torques, torque_ratios, torques};

/// One figure: its file name and its SVG text.
#[derive(Debug, Clone)]
pub struct Figure {
    /// File name, e.g. `torques.svg`.
    pub file_name: &'static str,
    /// The SVG document.
    pub svg: String,
}

/// The figures of `plan` (Figs. 4-8 and 11 of the seed). The configuration space is drawn only for a
/// three-link arm, where the seed's (s, eta, Rv) space is defined; it is skipped otherwise, with
/// a note in `skipped`.
pub fn render_all(plan: &Plan) -> anyhow::Result<(Vec<Figure>, Vec<String>)> {
    check_samples(plan)?;
    let mut figures = Vec::new();
    let mut skipped = Vec::new();
    if redplan_core::task::prepare(&plan.scenario)?.0.redundancy() == 1 {
        figures.push(named("configuration_space.svg", configuration_space(plan))?);
    } else {
        skipped.push(
            "configuration_space.svg: the task leaves no redundancy, so there is no (s, eta, Rv) space"
                .to_string(),
        );
    }
    figures.push(named("ra_bounds.svg", ra_bounds(plan))?);
    figures.push(named("motion.svg", motion(plan))?);
    if plan.scenario.is_spatial() {
        // Six or seven joints: their torques over their limits in one panel, and the engine's
        // torques joint by joint.
        figures.push(named("torques.svg", torque_ratios(plan))?);
        push_engine_torques(plan, &mut figures, &mut skipped)?;
        return Ok((figures, skipped));
    }
    let baseline = pinv_baseline(plan);
    if let Err(reason) = &baseline {
        skipped.push(format!("torques.svg: no pseudo-inverse baseline ({reason})"));
    }
    figures.push(named("torques.svg", torques(plan, baseline.ok().as_ref()))?);
    push_engine_torques(plan, &mut figures, &mut skipped)?;
    Ok((figures, skipped))
}

/// Adds `engine_torques.svg`: the torques rapier needs for the planned motion (rapier2d, or
/// rapier3d from the same URDF; the seed's Fig. 11, where ODE played the part), or the reason it
/// is skipped. A spatial plan's open-loop replay runs at [`ReplaySettings::quick`]: the figure
/// shows only the engine's torques, which are the same at any step.
fn push_engine_torques(
    plan: &Plan,
    figures: &mut Vec<Figure>,
    skipped: &mut Vec<String>,
) -> anyhow::Result<()> {
    let (engine, settings) = if plan.scenario.is_spatial() {
        ("rapier3d", ReplaySettings::quick())
    } else {
        ("rapier2d", ReplaySettings::default())
    };
    match redplan_core::replay::replay(plan, &settings) {
        Ok(report) => {
            let series = TorqueSeries {
                label: format!("{engine} (engine inverse dynamics)"),
                t: report.series.iter().map(|r| r.t).collect(),
                tau: report.series.iter().map(|r| r.tau_engine.clone()).collect(),
            };
            figures.push(named("engine_torques.svg", engine_torques(plan, &series))?);
        }
        Err(reason) => skipped.push(format!("engine_torques.svg: no {engine} replay ({reason})")),
    }
    Ok(())
}

/// Renders every figure of `plan` into `dir` (created when missing); returns the files written.
pub fn write_all(plan: &Plan, dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    crate::commands::check_output_dir(dir)?;
    let (figures, skipped) = render_all(plan)?;
    for note in skipped {
        crate::to_stderr(&format!("redplan: note: skipped {note}\n"));
    }
    let mut written = Vec::with_capacity(figures.len());
    for figure in figures {
        let path = dir.join(figure.file_name);
        crate::commands::write_file(&path, &figure.svg)?;
        written.push(path);
    }
    Ok(written)
}

/// Every figure needs a motion to draw: at least two samples of the arm's size (what
/// [`Plan::from_file`] checks; repeated for plans built in code).
pub(crate) fn check_samples(plan: &Plan) -> anyhow::Result<()> {
    let n = joint_limits(plan)?.len();
    if plan.samples.len() < 2 {
        anyhow::bail!(redplan_core::Error::invalid(
            "samples",
            plan.samples.len(),
            "a plan needs at least 2 samples to be drawn"
        ));
    }
    if let Some(k) = plan
        .samples
        .iter()
        .position(|s| s.q.len() != n || s.tau.len() != n)
    {
        anyhow::bail!(redplan_core::Error::invalid(
            format!("samples[{k}]"),
            plan.samples[k].q.len(),
            format!("q and tau must have one value per joint ({n})")
        ));
    }
    Ok(())
}

/// The limits of the plan's joints: the planar arm's links, or the URDF chain's efforts.
fn joint_limits(plan: &Plan) -> anyhow::Result<Vec<redplan_core::task::JointLimits>> {
    Ok(match &plan.scenario.arm {
        ArmSpec::Urdf(urdf) => urdf.joint_limits()?,
        ArmSpec::Planar(arm) => arm.joint_limits(),
    })
}

fn named(file_name: &'static str, svg: anyhow::Result<String>) -> anyhow::Result<Figure> {
    let svg = svg.with_context(|| format!("drawing {file_name}"))?;
    Ok(Figure { file_name, svg })
}

/// The pseudo-inverse controller's motion at the plan's speed (the seed's Fig. 8), whether or not
/// it keeps the limits; `Err` says why there is none.
fn pinv_baseline(plan: &Plan) -> Result<TorqueSeries, String> {
    if plan.planner == PlannerKind::Pinv.name() {
        return Err("the plan is the pseudo-inverse motion itself".to_string());
    }
    let verdict = evaluate_speed(&plan.scenario, PlannerKind::Pinv, plan.speed, &NoProgress)
        .map_err(|e| e.to_string())?;
    let samples = verdict
        .motion
        .map(|m| m.samples)
        .ok_or_else(|| "the controller found no motion".to_string())?;
    let label = match verdict.plan {
        Some(_) => "pseudo-inverse (within limits)",
        None => "pseudo-inverse (exceeds limits)",
    };
    Ok(TorqueSeries::from_samples(label, &samples))
}

// ---- Shared drawing helpers ------------------------------------------------------------------

/// Every chart here: SVG, f64 on both axes.
type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Size of a one-panel figure (pixels).
const SIZE: (u32, u32) = (800, 500);
/// At most this many points per drawn series.
const MAX_DRAWN_POINTS: usize = 400;
const FONT: &str = "sans-serif";
const TITLE_SIZE: u32 = 20;
const LABEL_SIZE: u32 = 14;
const DESC_SIZE: u32 = 15;

/// Blue of the planned motion.
const PLAN_COLOUR: RGBColor = RGBColor(31, 90, 180);
/// Orange of a comparison (baseline, engine).
const OTHER_COLOUR: RGBColor = RGBColor(230, 120, 20);
/// Red of the limits.
const LIMIT_COLOUR: RGBColor = RGBColor(200, 30, 30);

/// Thins `points` to about `max_points` for drawing, keeping each bucket's lowest and highest
/// point in their order so that peaks and limit crossings stay visible.
fn thin(points: &[(f64, f64)], max_points: usize) -> Vec<(f64, f64)> {
    if points.len() <= max_points.max(4) {
        return points.to_vec();
    }
    let buckets = (max_points / 2).max(2);
    let per_bucket = points.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets + 2);
    for chunk in points.chunks(per_bucket) {
        let (mut lo, mut hi) = (0, 0);
        for (k, p) in chunk.iter().enumerate() {
            if p.1 < chunk[lo].1 {
                lo = k;
            }
            if p.1 > chunk[hi].1 {
                hi = k;
            }
        }
        let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push(chunk[a]);
        if b != a {
            out.push(chunk[b]);
        }
    }
    // The ends of the series are drawn exactly.
    if let (Some(first), Some(last)) = (points.first(), points.last()) {
        if out.first() != Some(first) {
            out.insert(0, *first);
        }
        if out.last() != Some(last) {
            out.push(*last);
        }
    }
    out
}

/// The range `[lo, hi]` of the finite values, widened by `pad` of its span on each side (and to
/// a non-zero span for a constant series).
fn padded_range(values: impl IntoIterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (lo, hi) = values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    let span = if span > 1e-12 * (lo.abs() + hi.abs()).max(1e-300) {
        span
    } else {
        lo.abs().max(1.0) * 0.1
    };
    (lo - pad * span, hi + pad * span)
}

/// Tick labels with as few decimals as the tick spacing needs.
fn tick_label(v: f64, span: f64) -> String {
    let decimals = if span >= 20.0 {
        0
    } else if span >= 2.0 {
        1
    } else if span >= 0.2 {
        2
    } else {
        3
    };
    let text = format!("{v:.decimals$}");
    // "-0" reads as a bug.
    if text.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') {
        text.trim_start_matches('-').to_string()
    } else {
        text
    }
}

/// How a legend entry is marked.
#[derive(Debug, Clone, Copy)]
enum Mark {
    /// A solid line of this colour and width.
    Line(RGBColor, u32),
    /// A dashed line (limits).
    Dashed(RGBColor),
    /// A filled box (shaded areas).
    Box(RGBAColor),
    /// A filled dot (a marked point).
    Dot(RGBColor),
}

/// Approximate width of `text` at `LABEL_SIZE` in a sans-serif font (pixels), for laying out the
/// legend; SVG leaves the real metrics to the viewer.
fn text_width(text: &str) -> i32 {
    (text.chars().count() as f64 * 0.52 * f64::from(LABEL_SIZE)).ceil() as i32
}

const MARK_WIDTH: i32 = 26;
const LEGEND_HEIGHT: u32 = 26;

/// Draws the figure's title and, under it, a one-line legend; returns the area left for the
/// panels. A legend outside the panels never hides a curve.
fn header<'a>(
    root: &DrawingArea<SVGBackend<'a>, Shift>,
    title: &str,
    entries: &[(&str, Mark)],
) -> anyhow::Result<DrawingArea<SVGBackend<'a>, Shift>> {
    root.fill(&WHITE)?;
    let below_title = root.titled(title, (FONT, TITLE_SIZE).into_font().style(FontStyle::Bold))?;
    let (strip, rest) = below_title.split_vertically(LEGEND_HEIGHT);
    let gap = 22;
    let widths: Vec<i32> = entries
        .iter()
        .map(|(label, _)| MARK_WIDTH + 6 + text_width(label))
        .collect();
    let total: i32 = widths.iter().sum::<i32>() + gap * (entries.len() as i32 - 1).max(0);
    let (w, h) = strip.dim_in_pixel();
    let mut x = ((w as i32 - total) / 2).max(4);
    let y = h as i32 / 2;
    let text_style = TextStyle::from((FONT, LABEL_SIZE).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    for ((label, mark), width) in entries.iter().zip(&widths) {
        match *mark {
            Mark::Line(colour, stroke) => strip.draw(&PathElement::new(
                vec![(x, y), (x + MARK_WIDTH, y)],
                colour.stroke_width(stroke),
            ))?,
            Mark::Dashed(colour) => {
                for k in 0..3 {
                    let x0 = x + k * 10;
                    strip.draw(&PathElement::new(
                        vec![(x0, y), (x0 + 6, y)],
                        colour.stroke_width(2),
                    ))?;
                }
            }
            Mark::Box(colour) => strip.draw(&Rectangle::new(
                [(x, y - 7), (x + MARK_WIDTH, y + 7)],
                colour.filled(),
            ))?,
            Mark::Dot(colour) => strip.draw(&Circle::new((x + MARK_WIDTH / 2, y), 5, colour.filled()))?,
        }
        strip.draw(&Text::new(
            (*label).to_string(),
            (x + MARK_WIDTH + 6, y),
            text_style.clone(),
        ))?;
        x += width + gap;
    }
    Ok(rest)
}

/// A horizontal dashed line at `y` across `[x0, x1]` (a limit).
fn dashed_level(
    x0: f64,
    x1: f64,
    y: f64,
    colour: RGBColor,
) -> DashedLineSeries<std::vec::IntoIter<(f64, f64)>, i32> {
    DashedLineSeries::new(vec![(x0, y), (x1, y)], 10, 6, colour.stroke_width(2))
}

/// Axes with their descriptions (with units), readable ticks and a light grid.
fn draw_mesh(
    chart: &mut Chart<'_, '_>,
    x_desc: &str,
    y_desc: &str,
    x_range: (f64, f64),
    y_range: (f64, f64),
) -> anyhow::Result<()> {
    let x_format = move |v: &f64| tick_label(*v, x_range.1 - x_range.0);
    let y_format = move |v: &f64| tick_label(*v, y_range.1 - y_range.0);
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .x_labels(8)
        .y_labels(6)
        .x_label_formatter(&x_format)
        .y_label_formatter(&y_format)
        .label_style((FONT, LABEL_SIZE))
        .axis_desc_style((FONT, DESC_SIZE))
        // No minor grid: it costs more bytes than it helps reading.
        .max_light_lines(0)
        .bold_line_style(BLACK.mix(0.12))
        .draw()?;
    Ok(())
}

/// The one panel of a figure against time in milliseconds, its axes drawn.
fn time_chart<'a, 'b>(
    body: &'a DrawingArea<SVGBackend<'b>, Shift>,
    y_desc: &str,
    x_range: (f64, f64),
    y_range: (f64, f64),
) -> anyhow::Result<Chart<'a, 'b>> {
    let mut chart: Chart = ChartBuilder::on(body)
        .margin_left(10)
        .margin_right(20)
        .margin_top(6)
        .x_label_area_size(44)
        .y_label_area_size(80)
        .build_cartesian_2d(x_range.0..x_range.1, y_range.0..y_range.1)?;
    draw_mesh(&mut chart, "t (ms)", y_desc, x_range, y_range)?;
    Ok(chart)
}

/// Samples of one column against time in milliseconds.
fn against_time_ms(plan: &Plan, value: impl Fn(&redplan_core::Sample) -> f64) -> Vec<(f64, f64)> {
    plan.samples.iter().map(|s| (s.t * 1e3, value(s))).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thinning_keeps_the_peaks_and_the_ends() {
        let points: Vec<(f64, f64)> = (0..5000)
            .map(|k| {
                let x = k as f64;
                (x, if k == 3137 { 10.0 } else { (x * 0.01).sin() })
            })
            .collect();
        let thinned = thin(&points, 400);
        assert!(thinned.len() <= 410, "{} points", thinned.len());
        assert!(thinned.contains(&(3137.0, 10.0)));
        assert_eq!(thinned.first(), points.first());
        assert_eq!(thinned.last(), points.last());
        assert!(thinned.windows(2).all(|w| w[0].0 < w[1].0));
    }

    #[test]
    fn short_series_are_drawn_whole() {
        let points = vec![(0.0, 1.0), (1.0, 2.0), (2.0, 0.0)];
        assert_eq!(thin(&points, 400), points);
    }

    #[test]
    fn ranges_ignore_non_finite_values_and_never_collapse() {
        let (lo, hi) = padded_range([1.0, f64::NAN, 3.0, f64::INFINITY], 0.0);
        assert_eq!((lo, hi), (1.0, 3.0));
        let (lo, hi) = padded_range([2.0, 2.0], 0.05);
        assert!(lo < 2.0 && hi > 2.0);
        assert_eq!(padded_range([f64::NAN], 0.1), (-1.0, 1.0));
    }

    #[test]
    fn tick_labels_have_no_negative_zero() {
        assert_eq!(tick_label(-0.0001, 10.0), "0.0");
        assert_eq!(tick_label(-1.25, 1.0), "-1.25");
        assert_eq!(tick_label(1500.0, 3000.0), "1500");
    }
}
