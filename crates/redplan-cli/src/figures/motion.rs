//! The seed's Fig. 6: the arm as a stroboscope (its links at evenly spaced instants) with the
//! hand path, in millimetres with equal axis scaling; the whole arm on the left, the region
//! around the hand on the right. A spatial arm: its joint origins and the tool point path in
//! three projections (xy, xz, yz), in metres, one scale for every panel.

use plotters::coord::Shift;
use plotters::prelude::*;
use redplan_core::planar::kinematics::joint_positions;
use redplan_core::scenario::ArmSpec;
use redplan_core::{Arm, Plan};

use super::{Chart, FONT, LABEL_SIZE, MAX_DRAWN_POINTS, Mark, PLAN_COLOUR, draw_mesh, header, padded_range};

/// The arm is drawn at this many instants.
const STROBE_COUNT: usize = 30;
const SIZE: (u32, u32) = (900, 500);
const START_COLOUR: RGBColor = RGBColor(20, 140, 60);

/// A rectangle of the plane (mm): (x_min, x_max, y_min, y_max).
type Window = (f64, f64, f64, f64);

/// Fig. 6: stroboscope of the links and the hand path. A spatial plan is drawn as three
/// projections (xy, xz, yz) of the joint origins and the tool point path, in metres with the
/// same scale in every panel.
pub fn motion(plan: &Plan) -> anyhow::Result<String> {
    super::check_samples(plan)?;
    match &plan.scenario.arm {
        ArmSpec::Planar(arm) => planar_motion(plan, arm),
        ArmSpec::Urdf(urdf) => spatial_motion(plan, &urdf.load()?),
    }
}

/// The indices of the samples at which the arm is drawn.
fn strobe_indices(samples: usize) -> Vec<usize> {
    let count = STROBE_COUNT.min(samples);
    (0..count)
        .map(|k| k * (samples - 1) / (count - 1).max(1))
        .collect()
}

fn title(plan: &Plan, frames: usize) -> String {
    format!(
        "Motion of the arm at v = {:.3} m/s ({} planner, {} instants over {:.1} ms)",
        plan.speed,
        plan.planner,
        frames,
        plan.samples[plan.samples.len() - 1].t * 1e3
    )
}

fn legend(path: &'static str) -> [(&'static str, Mark); 3] {
    [
        (
            "arm (light: start, dark: end)",
            Mark::Line(RGBColor(110, 110, 110), 2),
        ),
        (path, Mark::Line(PLAN_COLOUR, 3)),
        ("start of the path", Mark::Dot(START_COLOUR)),
    ]
}

fn planar_motion(plan: &Plan, arm: &Arm) -> anyhow::Result<String> {
    let frames: Vec<Vec<(f64, f64)>> = strobe_indices(plan.samples.len())
        .into_iter()
        .map(|index| {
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
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        let body = header(&root, &title(plan, frames.len()), &legend("hand path"))?;
        let panels = body.split_evenly((1, 2));
        for (panel, (caption, window)) in panels.iter().zip([("whole arm", whole), ("near the hand", near)]) {
            let area = panel.titled(caption, (FONT, LABEL_SIZE + 1))?;
            let scale = needed_scale(&area, window);
            let view = View {
                window,
                scale,
                axes: ("x (mm)", "y (mm)"),
            };
            draw_panel(&area, &view, &frames, &hand)?;
        }
        root.present()?;
    }
    Ok(svg)
}

/// One projection: panel caption, axis descriptions, the coordinates drawn (0 x, 1 y, 2 z).
type Projection = (&'static str, (&'static str, &'static str), (usize, usize));

/// The three projections of a spatial plan.
const PROJECTIONS: [Projection; 3] = [
    ("xy (top view)", ("x (m)", "y (m)"), (0, 1)),
    ("xz (front view)", ("x (m)", "z (m)"), (0, 2)),
    ("yz (side view)", ("y (m)", "z (m)"), (1, 2)),
];
const SPATIAL_SIZE: (u32, u32) = (1350, 520);

fn spatial_motion(plan: &Plan, arm: &redplan_core::spatial::SpatialArm) -> anyhow::Result<String> {
    // The joint origins from the base to the tool point (spatial forward kinematics), in m.
    let frames: Vec<Vec<[f64; 3]>> = strobe_indices(plan.samples.len())
        .into_iter()
        .map(|index| chain_points(arm, &plan.samples[index].q))
        .collect::<redplan_core::Result<_>>()?;
    let tool: Vec<[f64; 3]> = plan
        .samples
        .iter()
        .map(|s| [s.x, s.y, s.z.unwrap_or(0.0)])
        .collect();
    let project = |points: &[[f64; 3]], (a, b): (usize, usize)| -> Vec<(f64, f64)> {
        points.iter().map(|p| (p[a], p[b])).collect()
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SPATIAL_SIZE).into_drawing_area();
        let body = header(&root, &title(plan, frames.len()), &legend("tool point path"))?;
        let panels = body.split_evenly((1, 3));
        let mut views = Vec::new();
        for (panel, (caption, axes, coords)) in panels.iter().zip(PROJECTIONS) {
            let area = panel.titled(caption, (FONT, LABEL_SIZE + 1))?;
            let projected: Vec<Vec<(f64, f64)>> = frames.iter().map(|f| project(f, coords)).collect();
            let path = project(&tool, coords);
            let window = bounding_window(projected.iter().flatten().chain(&path), 0.06);
            let scale = needed_scale(&area, window);
            views.push((area, View { window, scale, axes }, projected, path));
        }
        // One scale for all three panels: a metre is as long in each.
        let common = views.iter().map(|v| v.1.scale).fold(0.0, f64::max);
        for (area, mut view, projected, path) in views {
            view.scale = common;
            draw_panel(&area, &view, &projected, &path)?;
        }
        root.present()?;
    }
    Ok(svg)
}

/// The base (the world origin), every joint's origin and the tool point of a spatial arm at `q`
/// (m): the chain as the figures draw it.
pub(crate) fn chain_points(
    arm: &redplan_core::spatial::SpatialArm,
    q: &[f64],
) -> redplan_core::Result<Vec<[f64; 3]>> {
    let mut points = vec![[0.0; 3]];
    for frame in arm.joint_frames(q)? {
        let p = frame.translation.vector;
        points.push([p.x, p.y, p.z]);
    }
    let tool = arm.tool_pose(q)?.translation.vector;
    points.push([tool.x, tool.y, tool.z]);
    Ok(points)
}

const MARGIN: u32 = 12;
const X_LABELS: u32 = 40;
const Y_LABELS: u32 = 62;

/// What one panel shows: the region to include, the units per pixel (at least what the region
/// needs) and the axis descriptions.
struct View {
    window: Window,
    scale: f64,
    axes: (&'static str, &'static str),
}

/// The plot area of a panel (pixels).
fn plot_size(area: &DrawingArea<SVGBackend<'_>, Shift>) -> (f64, f64) {
    let (w, h) = area.dim_in_pixel();
    (
        f64::from(w.saturating_sub(2 * MARGIN + Y_LABELS).max(10)),
        f64::from(h.saturating_sub(2 * MARGIN + X_LABELS).max(10)),
    )
}

/// Units per pixel that fit `window` into the panel's plot area on both axes.
fn needed_scale(area: &DrawingArea<SVGBackend<'_>, Shift>, window: Window) -> f64 {
    let (plot_w, plot_h) = plot_size(area);
    ((window.1 - window.0) / plot_w).max((window.3 - window.2) / plot_h)
}

fn draw_panel(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    view: &View,
    frames: &[Vec<(f64, f64)>],
    hand: &[(f64, f64)],
) -> anyhow::Result<()> {
    let (plot_w, plot_h) = plot_size(area);
    let (x0, x1, y0, y1) = equal_scale(view.window, plot_w, plot_h, view.scale);
    let mut chart: Chart = ChartBuilder::on(area)
        .margin(MARGIN)
        .x_label_area_size(X_LABELS)
        .y_label_area_size(Y_LABELS)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    draw_mesh(&mut chart, view.axes.0, view.axes.1, (x0, x1), (y0, y1))?;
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

/// Widens `window` about its centre so one unit is as long on both axes of a plot of
/// `plot_w` x `plot_h` pixels, at `scale` units per pixel or more if the window needs it.
fn equal_scale(window: Window, plot_w: f64, plot_h: f64, scale: f64) -> Window {
    let (x0, x1, y0, y1) = window;
    let scale = ((x1 - x0) / plot_w).max((y1 - y0) / plot_h).max(scale);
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
        let (x0, x1, y0, y1) = equal_scale((0.0, 100.0, 0.0, 10.0), 400.0, 300.0, 0.0);
        assert!((((x1 - x0) / 400.0) - ((y1 - y0) / 300.0)).abs() < 1e-12);
        assert!(x0 <= 0.0 && x1 >= 100.0 && y0 <= 0.0 && y1 >= 10.0);
        // A larger common scale is kept.
        let (x0, x1, ..) = equal_scale((0.0, 100.0, 0.0, 10.0), 400.0, 300.0, 1.0);
        assert!((x1 - x0 - 400.0).abs() < 1e-9);
    }
}
