//! The seed's Fig. 5: the redundant acceleration Ra along the plan with its bounds F (the
//! largest lower bound the torque limits put on it) and G (the smallest upper bound).

use plotters::prelude::*;
use redplan_core::Plan;

use super::{
    MAX_DRAWN_POINTS, Mark, PLAN_COLOUR, SIZE, against_time_ms, header, padded_range, thin, time_chart,
};

/// Red of F.
const LOWER_COLOUR: RGBColor = RGBColor(200, 30, 30);
/// Green of G.
const UPPER_COLOUR: RGBColor = RGBColor(20, 140, 60);

/// Fig. 5: Ra, F and G against time, the admissible band F <= Ra <= G shaded.
pub fn ra_bounds(plan: &Plan) -> anyhow::Result<String> {
    super::check_samples(plan)?;
    let ra = against_time_ms(plan, |s| s.ra);
    let lower = against_time_ms(plan, |s| s.ra_min);
    let upper = against_time_ms(plan, |s| s.ra_max);
    let x_range = padded_range(ra.iter().map(|p| p.0), 0.0);
    let y_range = padded_range([&ra, &lower, &upper].into_iter().flatten().map(|p| p.1), 0.06);
    let title = format!(
        "Redundant acceleration Ra and its bounds F, G (v = {:.3} m/s, {} planner)",
        plan.speed, plan.planner
    );
    let band_colour = UPPER_COLOUR.mix(0.12);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        let body = header(
            &root,
            &title,
            &[
                ("Ra (planned)", Mark::Line(PLAN_COLOUR, 2)),
                ("F = ra_min (lower bound)", Mark::Line(LOWER_COLOUR, 2)),
                ("G = ra_max (upper bound)", Mark::Line(UPPER_COLOUR, 2)),
                ("F <= Ra <= G", Mark::Box(band_colour)),
            ],
        )?;
        let mut chart = time_chart(&body, "Ra (rad/s^2)", x_range, y_range)?;
        // The band between F and G, where there is one (F > G only inside the prohibited area,
        // which a certified plan never enters).
        let band: Vec<(f64, f64)> = thin(&upper, MAX_DRAWN_POINTS)
            .into_iter()
            .chain(thin(&lower, MAX_DRAWN_POINTS).into_iter().rev())
            .filter(|p| p.1.is_finite())
            .collect();
        chart.draw_series(std::iter::once(Polygon::new(band, band_colour.filled())))?;
        for (curve, colour) in [(&lower, LOWER_COLOUR), (&upper, UPPER_COLOUR)] {
            let finite: Vec<(f64, f64)> = curve.iter().copied().filter(|p| p.1.is_finite()).collect();
            chart.draw_series(LineSeries::new(
                thin(&finite, MAX_DRAWN_POINTS),
                colour.stroke_width(2),
            ))?;
        }
        chart.draw_series(LineSeries::new(
            thin(&ra, MAX_DRAWN_POINTS),
            PLAN_COLOUR.stroke_width(2),
        ))?;
        root.present()?;
    }
    Ok(svg)
}
