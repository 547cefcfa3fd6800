//! The seed's Fig. 6: the arm as a stroboscope (its links at evenly spaced instants) with the
//! hand path, in millimetres with equal axis scaling; the whole arm on the left, the region
//! around the hand on the right.

use plotters::coord::Shift;
use plotters::prelude::*;
use redplan_core::Plan;
use redplan_core::kinematics::joint_positions;

use super::{Chart, FONT, LABEL_SIZE, MAX_DRAWN_POINTS, Mark, PLAN_COLOUR, draw_mesh, header, padded_range};

/// The arm is drawn at this many instants.
const STROBE_COUNT: usize = 30;
const SIZE: (u32, u32) = (900, 500);
const START_COLOUR: RGBColor = RGBColor(20, 140, 60);

/// A rectangle of the plane (mm): (x_min, x_max, y_min, y_max).
type Window = (f64, f64, f64, f64);

/// Fig. 6: stroboscope of the links and the hand path.
pub fn motion(plan: &Plan) -> anyhow::Result<String> {
    super::check_samples(plan)?;
    let arm = &plan.scenario.arm;
    let n = plan.samples.len();
    let frames: Vec<Vec<(f64, f64)>> = (0..STROBE_COUNT.min(n))
        .map(|k| {
            let index = k * (n - 1) / (STROBE_COUNT.min(n) - 1).max(1);
            joint_positions(arm, &plan.samples[index].q)
                .into_iter()
                .map(|p| (p[0] * 1e3, p[1] * 1e3))
                .collect()
        })
        .collect();
    let hand: Vec<(f64, f64)> = plan.samples.iter().map(|s| (s.x * 1e3, s.y * 1e3)).collect();
    let whole = bounding_window(frames.iter().flatten().chain(&hand), 0.06);
    // Around the hand: the hand path and the joint before the hand (the last link sweeping).
    let wrist = arm.dof().saturating_sub(1);
    let near = bounding_window(
        hand.iter().chain(frames.iter().filter_map(|f| f.get(wrist))),
        0.08,
    );
    let title = format!(
        "Motion of the arm at v = {:.3} m/s ({} planner, {} instants over {:.1} ms)",
        plan.speed,
        plan.planner,
        frames.len(),
        plan.samples[n - 1].t * 1e3
    );
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        let body = header(
            &root,
            &title,
            &[
                (
                    "arm (light: start, dark: end)",
                    Mark::Line(RGBColor(110, 110, 110), 2),
                ),
                ("hand path", Mark::Line(PLAN_COLOUR, 3)),
                ("start of the hand path", Mark::Dot(START_COLOUR)),
            ],
        )?;
        let panels = body.split_evenly((1, 2));
        draw_panel(&panels[0], "whole arm", whole, &frames, &hand)?;
        draw_panel(&panels[1], "near the hand", near, &frames, &hand)?;
        root.present()?;
    }
    Ok(svg)
}

const MARGIN: u32 = 12;
const X_LABELS: u32 = 40;
const Y_LABELS: u32 = 62;

fn draw_panel(
    panel: &DrawingArea<SVGBackend<'_>, Shift>,
    caption: &str,
    window: Window,
    frames: &[Vec<(f64, f64)>],
    hand: &[(f64, f64)],
) -> anyhow::Result<()> {
    let area = panel.titled(caption, (FONT, LABEL_SIZE + 1))?;
    let (w, h) = area.dim_in_pixel();
    let plot_w = f64::from(w.saturating_sub(2 * MARGIN + Y_LABELS).max(10));
    let plot_h = f64::from(h.saturating_sub(2 * MARGIN + X_LABELS).max(10));
    let (x0, x1, y0, y1) = equal_scale(window, plot_w, plot_h);
    let mut chart: Chart = ChartBuilder::on(&area)
        .margin(MARGIN)
        .x_label_area_size(X_LABELS)
        .y_label_area_size(Y_LABELS)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    draw_mesh(&mut chart, "x (mm)", "y (mm)", (x0, x1), (y0, y1))?;
    let clip = (x0, x1, y0, y1);
    let last = frames.len().saturating_sub(1).max(1) as f64;
    for (k, joints) in frames.iter().enumerate() {
        let grey = (200.0 - 150.0 * k as f64 / last).round() as u8;
        let colour = RGBColor(grey, grey, grey);
        let links = joints
            .windows(2)
            .filter_map(|pair| clip_segment(pair[0], pair[1], clip))
            .map(|(a, b)| PathElement::new(vec![a, b], colour.stroke_width(2)));
        chart.draw_series(links)?;
        let dots = joints
            .iter()
            .filter(|p| inside(**p, clip))
            .map(|p| Circle::new(*p, 2, colour.filled()));
        chart.draw_series(dots)?;
    }
    let path: Vec<(f64, f64)> = thin_points(hand, MAX_DRAWN_POINTS);
    chart.draw_series(LineSeries::new(path, PLAN_COLOUR.stroke_width(3)))?;
    if let Some(start) = hand.first() {
        chart.draw_series(std::iter::once(Circle::new(*start, 5, START_COLOUR.filled())))?;
    }
    Ok(())
}

/// The bounding box of `points`, widened by `pad` of its larger side.
fn bounding_window<'a>(points: impl Iterator<Item = &'a (f64, f64)> + Clone, pad: f64) -> Window {
    let (x0, x1) = padded_range(points.clone().map(|p| p.0), 0.0);
    let (y0, y1) = padded_range(points.map(|p| p.1), 0.0);
    let margin = pad * (x1 - x0).max(y1 - y0);
    (x0 - margin, x1 + margin, y0 - margin, y1 + margin)
}

/// Widens the shorter side of `window` so one millimetre is as long on both axes of a plot of
/// `plot_w` x `plot_h` pixels.
fn equal_scale(window: Window, plot_w: f64, plot_h: f64) -> Window {
    let (x0, x1, y0, y1) = window;
    let scale = ((x1 - x0) / plot_w).max((y1 - y0) / plot_h);
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let (hw, hh) = (scale * plot_w / 2.0, scale * plot_h / 2.0);
    (cx - hw, cx + hw, cy - hh, cy + hh)
}

fn inside(p: (f64, f64), w: Window) -> bool {
    p.0 >= w.0 && p.0 <= w.1 && p.1 >= w.2 && p.1 <= w.3
}

/// The part of segment a-b inside `w` (Liang-Barsky): plotters does not clip to the plot area.
fn clip_segment(a: (f64, f64), b: (f64, f64), w: Window) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for (p, q) in [
        (-dx, a.0 - w.0),
        (dx, w.1 - a.0),
        (-dy, a.1 - w.2),
        (dy, w.3 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    (t0 <= t1).then_some(((a.0 + t0 * dx, a.1 + t0 * dy), (a.0 + t1 * dx, a.1 + t1 * dy)))
}

/// Every k-th point of a 2-D curve (its shape, not its extremes, is what is drawn).
fn thin_points(points: &[(f64, f64)], max_points: usize) -> Vec<(f64, f64)> {
    let step = points.len().div_ceil(max_points.max(2)).max(1);
    let mut out: Vec<(f64, f64)> = points.iter().step_by(step).copied().collect();
    if let Some(last) = points.last()
        && out.last() != Some(last)
    {
        out.push(*last);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_are_clipped_to_the_window() {
        let w = (0.0, 10.0, 0.0, 10.0);
        assert_eq!(
            clip_segment((-5.0, 5.0), (15.0, 5.0), w),
            Some(((0.0, 5.0), (10.0, 5.0)))
        );
        assert_eq!(clip_segment((-5.0, -5.0), (-1.0, 20.0), w), None);
        assert_eq!(
            clip_segment((2.0, 2.0), (3.0, 3.0), w),
            Some(((2.0, 2.0), (3.0, 3.0)))
        );
    }

    #[test]
    fn equal_scale_gives_both_axes_the_same_mm_per_pixel() {
        let (x0, x1, y0, y1) = equal_scale((0.0, 100.0, 0.0, 10.0), 400.0, 300.0);
        assert!((((x1 - x0) / 400.0) - ((y1 - y0) / 300.0)).abs() < 1e-12);
        assert!(x0 <= 0.0 && x1 >= 100.0 && y0 <= 0.0 && y1 >= 10.0);
    }
}
