//! The map of `redplan map`: the certified speed of each placement of the path over the
//! workspace as coloured cells, with the arm's base and reach drawn and the best placement marked.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{Chart, FONT, LABEL_SIZE, Mark, draw_mesh, header};

/// One grid point of the map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeatMapCell {
    /// Reference point x (m).
    pub x: f64,
    /// Reference point y (m).
    pub y: f64,
    /// Best certified speed here (m/s), if any.
    pub speed: Option<f64>,
    /// The arm reaches the whole path here (for at least one rotation).
    pub reachable: bool,
    /// The placement has been planned.
    pub planned: bool,
}

/// What the heat map shows.
#[derive(Debug, Clone, PartialEq)]
pub struct HeatMap {
    /// Title.
    pub title: String,
    /// The grid points.
    pub cells: Vec<HeatMapCell>,
    /// Grid spacing along x and y (m).
    pub step: (f64, f64),
    /// Inner and outer radius of the arm's reach (m).
    pub reach: (f64, f64),
    /// The best placement: x, y (m) and its speed (m/s).
    pub best: Option<(f64, f64, f64)>,
}

const SIZE: (u32, u32) = (820, 720);
const BAR_WIDTH: u32 = 130;
const MARGIN: u32 = 14;
const X_LABELS: u32 = 42;
const Y_LABELS: u32 = 62;
const NO_MOTION_COLOUR: RGBColor = RGBColor(150, 150, 150);
const UNREACHABLE_COLOUR: RGBColor = RGBColor(235, 235, 235);
const REACH_COLOUR: RGBColor = RGBColor(40, 40, 40);
const BEST_COLOUR: RGBColor = RGBColor(220, 20, 60);

/// A perceptually ordered ramp (dark blue, teal, green, yellow), at `t` in [0, 1].
fn ramp(t: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let x = t * (STOPS.len() - 1) as f64;
    let k = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - k as f64;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    let mix = |p: f64, q: f64| (p + (q - p) * f).round().clamp(0.0, 255.0) as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The range of the colour scale: the certified speeds' (widened when they are all equal).
fn speed_range(cells: &[HeatMapCell]) -> (f64, f64) {
    let (lo, hi) = cells
        .iter()
        .filter_map(|c| c.speed)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        (0.0, 1.0)
    } else if hi - lo < 1e-9 * hi.abs().max(1e-12) {
        (lo * 0.95, hi * 1.05 + 1e-12)
    } else {
        (lo, hi)
    }
}

/// Draws the heat map; returns the SVG text. A map without a certified speed says so in its
/// title and has no colour scale; a grid too far out for the plot's numbers is left out of the
/// plot, which says so.
pub fn heat_map(map: &HeatMap) -> anyhow::Result<String> {
    let any_speed = map.cells.iter().any(|c| c.speed.is_some());
    let (lo, hi) = speed_range(&map.cells);
    let title = if any_speed {
        map.title.clone()
    } else {
        format!("{}: no placement certified", map.title)
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        let body = header(
            &root,
            &title,
            &[
                ("no certified motion", Mark::Box(NO_MOTION_COLOUR.to_rgba())),
                ("out of reach", Mark::Box(UNREACHABLE_COLOUR.to_rgba())),
                ("reach", Mark::Line(REACH_COLOUR, 2)),
                ("base", Mark::Dot(BLACK)),
                ("best", Mark::Dot(BEST_COLOUR)),
            ],
        )?;
        let (w, _) = body.dim_in_pixel();
        let (plot, bar) = body.split_horizontally(w.saturating_sub(BAR_WIDTH));
        draw_map(&plot, map, (lo, hi))?;
        if any_speed {
            draw_colour_bar(&bar, (lo, hi))?;
        }
        root.present()?;
    }
    Ok(svg)
}

fn draw_map(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    map: &HeatMap,
    range: (f64, f64),
) -> anyhow::Result<()> {
    let (sx, sy) = (map.step.0 / 2.0, map.step.1 / 2.0);
    let (w, h) = area.dim_in_pixel();
    let plot_w = f64::from(w.saturating_sub(2 * MARGIN + Y_LABELS).max(10));
    let plot_h = f64::from(h.saturating_sub(2 * MARGIN + X_LABELS).max(10));
    // The window: the grid's cells and the reach circle; the reach alone when the grid is so far
    // out that the window's size overflows (no arm reaches there: the CSV has every placement).
    let r = map.reach.1;
    let reach_window = (-r, r, -r, r);
    let mut grid_window = reach_window;
    for c in &map.cells {
        grid_window.0 = grid_window.0.min(c.x - sx);
        grid_window.1 = grid_window.1.max(c.x + sx);
        grid_window.2 = grid_window.2.min(c.y - sy);
        grid_window.3 = grid_window.3.max(c.y + sy);
    }
    let (window, grid_drawn) = match drawable(grid_window, plot_w, plot_h) {
        Some(window) => (window, true),
        None => {
            let r = if r > 0.0 { r } else { 1.0 };
            let fallback = drawable((-r, r, -r, r), plot_w, plot_h)
                .ok_or_else(|| anyhow::anyhow!("the arm's reach {r} m cannot be drawn"))?;
            (fallback, false)
        }
    };
    let (x0, x1, y0, y1) = window;
    let mut chart: Chart = ChartBuilder::on(area)
        .margin(MARGIN)
        .x_label_area_size(X_LABELS)
        .y_label_area_size(Y_LABELS)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    draw_mesh(
        &mut chart,
        "x of the path's centre (m)",
        "y of the path's centre (m)",
        (x0, x1),
        (y0, y1),
    )?;
    let (lo, hi) = range;
    if !grid_drawn {
        let style = TextStyle::from((FONT, LABEL_SIZE).into_font()).pos(Pos::new(HPos::Center, VPos::Top));
        area.draw(&Text::new(
            "the grid lies too far from the base to draw (map.csv has every placement)",
            ((w / 2) as i32, MARGIN as i32),
            style,
        ))?;
    }
    chart.draw_series(map.cells.iter().filter(|c| grid_drawn && c.planned).map(|c| {
        let colour = match c.speed {
            Some(v) => ramp((v - lo) / (hi - lo)),
            None if c.reachable => NO_MOTION_COLOUR,
            None => UNREACHABLE_COLOUR,
        };
        Rectangle::new([(c.x - sx, c.y - sy), (c.x + sx, c.y + sy)], colour.filled())
    }))?;
    for radius in [map.reach.0, map.reach.1] {
        if radius > 0.0 {
            let circle: Vec<(f64, f64)> = (0..=360)
                .map(|k| {
                    let a = f64::from(k).to_radians();
                    (radius * a.cos(), radius * a.sin())
                })
                .collect();
            chart.draw_series(LineSeries::new(circle, REACH_COLOUR.stroke_width(2)))?;
        }
    }
    chart.draw_series(std::iter::once(Circle::new((0.0, 0.0), 6, BLACK.filled())))?;
    if let Some((bx, by, v)) = map.best.filter(|_| grid_drawn) {
        chart.draw_series(std::iter::once(Circle::new(
            (bx, by),
            9,
            BEST_COLOUR.stroke_width(3),
        )))?;
        let (px, py) = chart.backend_coord(&(bx, by));
        let right = px < (w as i32) * 2 / 3;
        let style = TextStyle::from((FONT, LABEL_SIZE).into_font().style(FontStyle::Bold))
            .color(&BEST_COLOUR)
            .pos(Pos::new(
                if right { HPos::Left } else { HPos::Right },
                VPos::Bottom,
            ));
        let dx = if right { 12 } else { -12 };
        area.draw(&Text::new(
            format!("best {v:.3} m/s at ({bx:.3}, {by:.3}) m"),
            (
                px + dx - area.get_base_pixel().0,
                py - 10 - area.get_base_pixel().1,
            ),
            style,
        ))?;
    }
    Ok(())
}

fn draw_colour_bar(area: &DrawingArea<SVGBackend<'_>, Shift>, (lo, hi): (f64, f64)) -> anyhow::Result<()> {
    let (_, h) = area.dim_in_pixel();
    let (top, bottom) = (MARGIN as i32 + 30, h as i32 - MARGIN as i32 - X_LABELS as i32);
    let (left, right) = (10, 34);
    let steps = 64;
    for k in 0..steps {
        let t0 = f64::from(k) / f64::from(steps);
        let y_hi = bottom - ((bottom - top) as f64 * (f64::from(k + 1) / f64::from(steps))).round() as i32;
        let y_lo = bottom - ((bottom - top) as f64 * t0).round() as i32;
        area.draw(&Rectangle::new(
            [(left, y_hi), (right, y_lo)],
            ramp(t0 + 0.5 / f64::from(steps)).filled(),
        ))?;
    }
    area.draw(&Rectangle::new(
        [(left, top), (right, bottom)],
        BLACK.stroke_width(1),
    ))?;
    let style = TextStyle::from((FONT, LABEL_SIZE).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    for k in 0..=4 {
        let t = f64::from(k) / 4.0;
        let y = bottom - ((bottom - top) as f64 * t).round() as i32;
        area.draw(&PathElement::new(
            vec![(right, y), (right + 5, y)],
            BLACK.stroke_width(1),
        ))?;
        area.draw(&Text::new(
            format!("{:.3}", lo + (hi - lo) * t),
            (right + 8, y),
            style.clone(),
        ))?;
    }
    let caption = TextStyle::from((FONT, LABEL_SIZE).into_font()).pos(Pos::new(HPos::Left, VPos::Bottom));
    area.draw(&Text::new("speed (m/s)", (left, top - 10), caption))?;
    Ok(())
}

/// The padded window of `window` at equal scale (see [`equal_scale`]), or `None` when its
/// numbers are not finite or it has no size (a grid near the largest floats).
fn drawable(window: (f64, f64, f64, f64), plot_w: f64, plot_h: f64) -> Option<(f64, f64, f64, f64)> {
    let (x0, x1, y0, y1) = window;
    let pad = 0.03 * (x1 - x0).max(y1 - y0);
    let out = equal_scale((x0 - pad, x1 + pad, y0 - pad, y1 + pad), plot_w, plot_h);
    let (a, b, c, d) = out;
    let finite = [a, b, c, d, b - a, d - c].iter().all(|v| v.is_finite());
    (finite && b > a && d > c).then_some(out)
}

/// Widens the shorter side of `window` so a metre is as long on both axes of a plot of
/// `plot_w` x `plot_h` pixels.
fn equal_scale(window: (f64, f64, f64, f64), plot_w: f64, plot_h: f64) -> (f64, f64, f64, f64) {
    let (x0, x1, y0, y1) = window;
    let scale = ((x1 - x0) / plot_w).max((y1 - y0) / plot_h);
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let (hw, hh) = (scale * plot_w / 2.0, scale * plot_h / 2.0);
    (cx - hw, cx + hw, cy - hh, cy + hh)
}

#[cfg(test)]
#[allow(clippy::panic)]
mod tests {
    use super::*;

    #[test]
    fn the_ramp_runs_from_dark_to_light() {
        let luminance =
            |c: RGBColor| 0.2126 * f64::from(c.0) + 0.7152 * f64::from(c.1) + 0.0722 * f64::from(c.2);
        let mut last = -1.0;
        for k in 0..=20 {
            let l = luminance(ramp(f64::from(k) / 20.0));
            assert!(l > last, "not increasing at {k}");
            last = l;
        }
        assert_eq!(ramp(f64::NAN), ramp(0.0));
    }

    #[test]
    fn the_best_cell_is_marked_and_every_planned_cell_is_drawn() {
        let cells: Vec<HeatMapCell> = (0..4)
            .map(|k| HeatMapCell {
                x: 0.1 * f64::from(k),
                y: 0.0,
                speed: (k < 2).then_some(1.0 + f64::from(k)),
                reachable: k < 3,
                planned: true,
            })
            .collect();
        let svg = heat_map(&HeatMap {
            title: "test".to_string(),
            cells,
            step: (0.1, 0.1),
            reach: (0.0, 0.4),
            best: Some((0.1, 0.0, 2.0)),
        })
        .unwrap_or_else(|e| panic!("{e}"));
        assert!(svg.contains("best 2.000 m/s at (0.100, 0.000) m"));
        // The two speeds' colours are the ends of the ramp.
        for c in [ramp(0.0), ramp(1.0), NO_MOTION_COLOUR, UNREACHABLE_COLOUR] {
            let hex = format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2);
            assert!(svg.to_uppercase().contains(&hex), "{hex} missing");
        }
    }
}
