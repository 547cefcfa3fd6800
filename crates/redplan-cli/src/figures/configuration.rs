//! The seed's Fig. 4: the configuration space at the plan's speed. The prohibited area lives in
//! (s, eta, Rv); the figure shows two slices through the plan: (s, eta) at the plan's Rv(s), and
//! (s, Rv) at the plan's eta(s), each with the planned path drawn over it.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use redplan_core::ArcLengthPath;
use redplan_core::prohibited::configuration_slice;
use redplan_core::{Plan, Sample};

use super::{
    Chart, FONT, LABEL_SIZE, MAX_DRAWN_POINTS, Mark, PLAN_COLOUR, draw_mesh, header, padded_range, thin,
};

/// Grid of the shading: columns along s and rows along eta or Rv. About 50 000 bound
/// evaluations, a few tens of milliseconds.
const S_CELLS: usize = 160;
const ROW_CELLS: usize = 150;
const SIZE: (u32, u32) = (800, 720);
const PROHIBITED_COLOUR: RGBColor = RGBColor(185, 185, 185);

/// One shaded slice: `prohibited[column][row]`.
struct Slice {
    s_mm: Vec<f64>,
    rows: Vec<f64>,
    prohibited: Vec<Vec<bool>>,
}

/// Fig. 4: the prohibited area of the plan's speed around the planned path.
pub fn configuration_space(plan: &Plan) -> anyhow::Result<String> {
    super::check_samples(plan)?;
    let scenario = &plan.scenario;
    let (task, path) = redplan_core::task::prepare(scenario)?;
    let length = path.length();
    let s_grid: Vec<f64> = (0..S_CELLS)
        .map(|k| (k as f64 + 0.5) * length / S_CELLS as f64)
        .collect();

    let eta_path: Vec<(f64, f64)> = plan.samples.iter().map(|s| (s.s * 1e3, s.eta)).collect();
    let rv_path: Vec<(f64, f64)> = plan.samples.iter().map(|s| (s.s * 1e3, s.rv)).collect();

    // Orientations: a full turn centred on the plan's.
    let (eta_lo, eta_hi) = padded_range(eta_path.iter().map(|p| p.1), 0.0);
    let half = std::f64::consts::PI.max((eta_hi - eta_lo) / 2.0 + 0.3);
    let eta_mid = (eta_lo + eta_hi) / 2.0;
    let eta_rows = linspace(eta_mid - half, eta_mid + half, ROW_CELLS);
    // Redundant velocities: the plan's range and half as much again on either side, and at
    // least twice the speed's own scale (the hand speed over the last link's length), so that a
    // slow plan still shows where the prohibited area begins.
    let (rv_lo, rv_hi) = padded_range(rv_path.iter().map(|p| p.1), 0.0);
    let last_link = scenario
        .arm
        .planar()
        .and_then(|arm| arm.links.last())
        .map_or(1.0, |l| l.length);
    let rv_margin = (0.5 * (rv_hi - rv_lo)).max(2.0 * plan.speed / last_link);
    let rv_rows = linspace(rv_lo - rv_margin, rv_hi + rv_margin, ROW_CELLS);

    let mut eta_slice = Slice {
        s_mm: s_grid.iter().map(|s| s * 1e3).collect(),
        rows: eta_rows.clone(),
        prohibited: Vec::with_capacity(S_CELLS),
    };
    let mut rv_slice = Slice {
        s_mm: eta_slice.s_mm.clone(),
        rows: rv_rows.clone(),
        prohibited: Vec::with_capacity(S_CELLS),
    };
    for &s in &s_grid {
        let (eta, rv) = state_at(&plan.samples, s);
        let at_rv = configuration_slice(&task, &path, plan.elbow, s, plan.speed, &eta_rows, &[rv])?;
        eta_slice.prohibited.push(at_rv.prohibited);
        let at_eta = configuration_slice(&task, &path, plan.elbow, s, plan.speed, &[eta], &rv_rows)?;
        rv_slice.prohibited.push(at_eta.prohibited);
    }

    let title = format!(
        "Configuration space at v = {:.3} m/s ({} planner, {} elbow)",
        plan.speed,
        plan.planner,
        plan.elbow.name()
    );
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        let body = header(
            &root,
            &title,
            &[
                ("prohibited area (F > G)", Mark::Box(PROHIBITED_COLOUR.to_rgba())),
                ("planned path", Mark::Line(PLAN_COLOUR, 3)),
            ],
        )?;
        let panels = body.split_evenly((2, 1));
        draw_slice(
            &panels[0],
            "(s, eta) at the planned Rv(s)",
            "eta (rad)",
            &eta_slice,
            &eta_path,
        )?;
        draw_slice(
            &panels[1],
            "(s, Rv) at the planned eta(s)",
            "Rv (rad/s)",
            &rv_slice,
            &rv_path,
        )?;
        root.present()?;
    }
    Ok(svg)
}

/// Shades the prohibited cells (one rectangle per run of cells in a column, to keep the file
/// small) and draws the planned path over them.
fn draw_slice(
    panel: &DrawingArea<SVGBackend<'_>, Shift>,
    caption: &str,
    y_desc: &str,
    slice: &Slice,
    planned: &[(f64, f64)],
) -> anyhow::Result<()> {
    let ds = slice.s_mm.get(1).map_or(1.0, |s1| s1 - slice.s_mm[0]);
    let dr = slice.rows.get(1).map_or(1.0, |r1| r1 - slice.rows[0]);
    let x_range = (0.0, slice.s_mm.last().map_or(1.0, |s| s + ds / 2.0));
    let y_range = (
        slice.rows[0] - dr / 2.0,
        slice.rows[slice.rows.len() - 1] + dr / 2.0,
    );
    let mut chart: Chart = ChartBuilder::on(panel)
        .caption(caption, (FONT, LABEL_SIZE + 1))
        .margin_left(10)
        .margin_right(20)
        .margin_top(4)
        .x_label_area_size(44)
        .y_label_area_size(72)
        .build_cartesian_2d(x_range.0..x_range.1, y_range.0..y_range.1)?;
    let mut cells = Vec::new();
    for (column, s) in slice.prohibited.iter().zip(&slice.s_mm) {
        let mut row = 0;
        while row < column.len() {
            if !column[row] {
                row += 1;
                continue;
            }
            let start = row;
            while row < column.len() && column[row] {
                row += 1;
            }
            cells.push(Rectangle::new(
                [
                    (s - ds / 2.0, slice.rows[start] - dr / 2.0),
                    (s + ds / 2.0, slice.rows[row - 1] + dr / 2.0),
                ],
                PROHIBITED_COLOUR.filled(),
            ));
        }
    }
    let nothing_prohibited = cells.is_empty();
    chart.draw_series(cells)?;
    if nothing_prohibited {
        // Say so, rather than leave the reader looking for a shading that is not there.
        let style = TextStyle::from((FONT, LABEL_SIZE).into_font()).pos(Pos::new(HPos::Center, VPos::Top));
        chart.draw_series(std::iter::once(Text::new(
            "no prohibited state in this range at this speed",
            (
                (x_range.0 + x_range.1) / 2.0,
                y_range.1 - 0.04 * (y_range.1 - y_range.0),
            ),
            style,
        )))?;
    }
    draw_mesh(&mut chart, "s (mm)", y_desc, x_range, y_range)?;
    chart.draw_series(LineSeries::new(
        thin(planned, MAX_DRAWN_POINTS),
        PLAN_COLOUR.stroke_width(3),
    ))?;
    Ok(())
}

/// The plan's (eta, Rv) at arc length `s`, linear between samples (the samples are in order of s
/// at constant speed).
fn state_at(samples: &[Sample], s: f64) -> (f64, f64) {
    let k = samples.partition_point(|x| x.s < s).clamp(1, samples.len() - 1);
    let (a, b) = (&samples[k - 1], &samples[k]);
    let w = if b.s > a.s {
        ((s - a.s) / (b.s - a.s)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a.eta + w * (b.eta - a.eta), a.rv + w * (b.rv - a.rv))
}

fn linspace(lo: f64, hi: f64, count: usize) -> Vec<f64> {
    (0..count)
        .map(|k| lo + (hi - lo) * k as f64 / (count - 1).max(1) as f64)
        .collect()
}
