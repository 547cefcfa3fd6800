//! The seed's Figs. 7-8 (joint torques of the plan and of the pseudo-inverse controller against
//! the limits) and Fig. 11 (torques replayed by a physics engine against the planned ones).

use plotters::prelude::*;
use redplan_core::task::JointLimits;
use redplan_core::{Plan, Sample};

use super::{
    Chart, FONT, LABEL_SIZE, LIMIT_COLOUR, MAX_DRAWN_POINTS, Mark, OTHER_COLOUR, PLAN_COLOUR, dashed_level,
    draw_mesh, header, padded_range, thin, time_chart,
};

/// Joint torques against time, one row per instant: the input of the torque figures.
#[derive(Debug, Clone, PartialEq)]
pub struct TorqueSeries {
    /// Legend text.
    pub label: String,
    /// Time of each row (s).
    pub t: Vec<f64>,
    /// Torques at each time (N m), one value per joint.
    pub tau: Vec<Vec<f64>>,
}

impl TorqueSeries {
    /// The torques of written samples.
    pub fn from_samples(label: impl Into<String>, samples: &[Sample]) -> Self {
        Self {
            label: label.into(),
            t: samples.iter().map(|s| s.t).collect(),
            tau: samples.iter().map(|s| s.tau.clone()).collect(),
        }
    }

    /// Torques of joint `joint` (0-based) against time in milliseconds.
    fn joint_ms(&self, joint: usize) -> Vec<(f64, f64)> {
        self.t
            .iter()
            .zip(&self.tau)
            .filter_map(|(t, row)| row.get(joint).map(|tau| (t * 1e3, *tau)))
            .collect()
    }

    /// Worst |tau| / limit of joint `joint` over the series.
    fn peak_ratio(&self, limits: &[JointLimits], joint: usize) -> f64 {
        self.tau
            .iter()
            .filter_map(|row| row.get(joint))
            .map(|tau| limits[joint].torque_ratio(*tau))
            .fold(0.0, f64::max)
    }

    /// Checks that every row has one torque per joint.
    fn check(&self, joints: usize) -> anyhow::Result<()> {
        if self.t.len() != self.tau.len() {
            anyhow::bail!(redplan_core::Error::invalid(
                format!("{}.tau", self.label),
                self.tau.len(),
                format!("needs one row per time ({} times)", self.t.len())
            ));
        }
        if let Some((k, row)) = self.tau.iter().enumerate().find(|(_, r)| r.len() != joints) {
            anyhow::bail!(redplan_core::Error::invalid(
                format!("{}.tau[{k}]", self.label),
                row.len(),
                format!("must have one value per joint ({joints})")
            ));
        }
        Ok(())
    }
}

/// Figs. 7-8: each joint's torque of the plan, and of `baseline` (the pseudo-inverse controller
/// at the plan's speed) when given, against the joint's limits.
pub fn torques(plan: &Plan, baseline: Option<&TorqueSeries>) -> anyhow::Result<String> {
    super::check_samples(plan)?;
    let planned = TorqueSeries::from_samples(format!("{} planner", plan.planner), &plan.samples);
    let title = match baseline {
        Some(_) => format!(
            "Joint torques at v = {:.3} m/s: {} planner vs pseudo-inverse",
            plan.speed, plan.planner
        ),
        None => format!(
            "Joint torques at v = {:.3} m/s ({} planner)",
            plan.speed, plan.planner
        ),
    };
    let mut series = vec![(&planned, PLAN_COLOUR)];
    if let Some(b) = baseline {
        series.push((b, OTHER_COLOUR));
    }
    torque_panels(&super::joint_limits(plan)?, &title, &series)
}

/// Fig. 11, the hook for the engine replay (`redplan_core::replay`, on its own branch): the
/// torques a physics engine needed to replay the plan (`replayed`, e.g. rapier2d's joint
/// torques), against the planned torques and the limits.
pub fn engine_torques(plan: &Plan, replayed: &TorqueSeries) -> anyhow::Result<String> {
    super::check_samples(plan)?;
    let planned = TorqueSeries::from_samples(format!("{} planner", plan.planner), &plan.samples);
    let title = format!(
        "Joint torques replayed by the engine at v = {:.3} m/s",
        plan.speed
    );
    // The engine's series on top: it is what the figure is about.
    torque_panels(
        &super::joint_limits(plan)?,
        &title,
        &[(&planned, PLAN_COLOUR), (replayed, OTHER_COLOUR)],
    )
}

/// Line width of the first series, under the others.
const FIRST_WIDTH: u32 = 5;

/// One panel per joint, the series in their colours, the limits dashed.
fn torque_panels(
    limits: &[JointLimits],
    title: &str,
    series: &[(&TorqueSeries, RGBColor)],
) -> anyhow::Result<String> {
    let joints = limits.len();
    for (s, _) in series {
        s.check(joints)?;
    }
    let size = (800, 120 + 190 * joints as u32);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        let mut entries: Vec<(&str, Mark)> = series
            .iter()
            .enumerate()
            .map(|(k, (s, colour))| {
                (
                    s.label.as_str(),
                    Mark::Line(*colour, if k == 0 { FIRST_WIDTH } else { 2 }),
                )
            })
            .collect();
        entries.push(("limits tau_min, tau_max", Mark::Dashed(LIMIT_COLOUR)));
        let body = header(&root, title, &entries)?;
        let t_end = series
            .iter()
            .filter_map(|(s, _)| s.t.last())
            .fold(0.0_f64, |a, b| a.max(*b))
            * 1e3;
        let x_range = (0.0, if t_end > 0.0 { t_end } else { 1.0 });
        for (joint, panel) in body.split_evenly((joints, 1)).iter().enumerate() {
            let link = &limits[joint];
            let curves: Vec<Vec<(f64, f64)>> = series.iter().map(|(s, _)| s.joint_ms(joint)).collect();
            let y_range = padded_range(
                curves
                    .iter()
                    .flatten()
                    .map(|p| p.1)
                    .chain([link.torque_min, link.torque_max]),
                0.08,
            );
            let peaks: Vec<String> = series
                .iter()
                .map(|(s, _)| format!("{} {:.2}", short(&s.label), s.peak_ratio(limits, joint)))
                .collect();
            let caption = format!(
                "joint {}: limits {} to {} N m; peak |tau|/limit: {}",
                joint + 1,
                link.torque_min,
                link.torque_max,
                peaks.join(", ")
            );
            let mut chart: Chart = ChartBuilder::on(panel)
                .caption(caption, (FONT, LABEL_SIZE + 1))
                .margin_left(10)
                .margin_right(20)
                .margin_top(4)
                .x_label_area_size(if joint + 1 == joints { 42 } else { 24 })
                .y_label_area_size(72)
                .build_cartesian_2d(x_range.0..x_range.1, y_range.0..y_range.1)?;
            let x_desc = if joint + 1 == joints { "t (ms)" } else { "" };
            draw_mesh(
                &mut chart,
                x_desc,
                &format!("tau{} (N m)", joint + 1),
                x_range,
                y_range,
            )?;
            for level in [link.torque_min, link.torque_max] {
                chart.draw_series(dashed_level(x_range.0, x_range.1, level, LIMIT_COLOUR))?;
            }
            // The first series (the plan) is drawn first and wider, so a series that coincides
            // with it (the engine's replay) stays visible on top.
            for (k, (curve, (_, colour))) in curves.iter().zip(series).enumerate() {
                let width = if k == 0 { FIRST_WIDTH } else { 2 };
                chart.draw_series(LineSeries::new(
                    thin(curve, MAX_DRAWN_POINTS),
                    colour.stroke_width(width),
                ))?;
            }
        }
        root.present()?;
    }
    Ok(svg)
}

/// Colours of the joints in [`torque_ratios`] (a qualitative palette, one per joint of a 7-axis
/// arm and more, repeating after eight).
const JOINT_COLOURS: [RGBColor; 8] = [
    RGBColor(31, 90, 180),
    RGBColor(230, 120, 20),
    RGBColor(20, 140, 60),
    RGBColor(200, 30, 30),
    RGBColor(130, 70, 180),
    RGBColor(140, 86, 75),
    RGBColor(220, 90, 170),
    RGBColor(100, 100, 100),
];

/// Every joint's planned torque against time normalised by its limit (tau / tau_max where
/// positive, -tau / tau_min where negative: the limits are +-1), one panel, one colour a joint:
/// the torque figure of an arm with many joints (a spatial plan).
pub fn torque_ratios(plan: &Plan) -> anyhow::Result<String> {
    super::check_samples(plan)?;
    let limits = super::joint_limits(plan)?;
    let planned = TorqueSeries::from_samples(format!("{} planner", plan.planner), &plan.samples);
    let curves: Vec<Vec<(f64, f64)>> = (0..limits.len())
        .map(|j| {
            planned
                .joint_ms(j)
                .into_iter()
                .map(|(t, tau)| (t, normalised(&limits[j], tau)))
                .collect()
        })
        .collect();
    let labels: Vec<String> = (0..limits.len())
        .map(|j| format!("joint {} ({:.2})", j + 1, planned.peak_ratio(&limits, j)))
        .collect();
    let mut entries: Vec<(&str, Mark)> = labels
        .iter()
        .enumerate()
        .map(|(j, l)| (l.as_str(), Mark::Line(JOINT_COLOURS[j % JOINT_COLOURS.len()], 2)))
        .collect();
    entries.push(("limits", Mark::Dashed(LIMIT_COLOUR)));
    let title = format!(
        "Joint torques / limits at v = {:.3} m/s ({} planner; peak |tau|/limit in brackets)",
        plan.speed, plan.planner
    );
    let t_end = plan.samples.last().map_or(0.0, |s| s.t) * 1e3;
    let x_range = (0.0, if t_end > 0.0 { t_end } else { 1.0 });
    let y_range = padded_range(curves.iter().flatten().map(|p| p.1).chain([-1.0, 1.0]), 0.05);
    let mut svg = String::new();
    {
        // Wide enough for a one-line legend of seven joints.
        let root = SVGBackend::with_string(&mut svg, (1100, 560)).into_drawing_area();
        let body = header(&root, &title, &entries)?;
        let mut chart = time_chart(&body, "tau / limit", x_range, y_range)?;
        for level in [-1.0, 1.0] {
            chart.draw_series(dashed_level(x_range.0, x_range.1, level, LIMIT_COLOUR))?;
        }
        for (j, curve) in curves.iter().enumerate() {
            chart.draw_series(LineSeries::new(
                thin(curve, MAX_DRAWN_POINTS),
                JOINT_COLOURS[j % JOINT_COLOURS.len()].stroke_width(2),
            ))?;
        }
        root.present()?;
    }
    Ok(svg)
}

/// `tau` over the limit on its side, keeping its sign.
fn normalised(limits: &JointLimits, tau: f64) -> f64 {
    if tau >= 0.0 {
        tau / limits.torque_max
    } else {
        -tau / limits.torque_min
    }
}

/// The first word of a legend label, for the panel captions.
fn short(label: &str) -> &str {
    label.split_whitespace().next().unwrap_or(label)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn a_series_with_a_missing_joint_is_refused() {
        let series = TorqueSeries {
            label: "engine".into(),
            t: vec![0.0, 1.0],
            tau: vec![vec![0.0; 3], vec![0.0; 2]],
        };
        let err = series.check(3).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(err.contains("engine.tau[1]"), "{err}");
    }

    /// The Fig. 11 hook draws any replayed series next to the planned torques.
    #[test]
    fn engine_torques_draws_the_replayed_series() {
        let scenario = redplan_core::Scenario::paper();
        let plan = redplan_core::plan(
            &scenario,
            redplan_core::PlannerKind::Fixed,
            &redplan_core::NoProgress,
        )
        .unwrap();
        // A stand-in for the engine: the planned torques, 3 % larger.
        let mut replayed = TorqueSeries::from_samples("rapier2d replay", &plan.samples);
        replayed.tau.iter_mut().flatten().for_each(|tau| *tau *= 1.03);
        let svg = engine_torques(&plan, &replayed).unwrap();
        assert!(svg.contains("rapier2d replay"));
        assert!(svg.contains("fixed planner"));
        assert!(svg.contains("tau_max"));
        assert!(svg.matches("<polyline").count() >= 6);
        // 1.03 times the plan's peak ratio, shown in the captions.
        let peak = replayed.peak_ratio(&super::super::joint_limits(&plan).unwrap(), 2);
        assert!(svg.contains(&format!("rapier2d {peak:.2}")), "{peak}");

        replayed.tau.pop();
        assert!(engine_torques(&plan, &replayed).is_err());
    }
}
