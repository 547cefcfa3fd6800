//! Controller output (docs/outputs.md, "Export"): a certified plan sampled at a fixed period from
//! t = 0, as a ROS 2 `trajectory_msgs/msg/JointTrajectory` (YAML or JSON) or a fixed-rate CSV.
//!
//! Each exported instant takes (q, qd, qdd) from the plan's exact interpolant, the certificate's
//! quintic Hermite of (q, qd, qdd) per joint between samples ([`quintic_hermite`]); an instant on
//! a knot (two rows at one t) takes the later row, the side of the interval it begins. The
//! torques are the model's inverse dynamics there, and the instants are certified again
//! ([`certify_instants`]): torques against the limits (and margin), joint speeds and positions.
//! The export also says how far a controller that interpolates linearly in joint space between
//! the instants takes the hand from the path ([`linear_deviation`]).

use std::str::FromStr;

use crate::error::{Error, Result, compact};
use crate::motion::certificate::{
    Certificate, CheckedModel, certify_instants, linear_deviation, quintic_hermite,
};
use crate::motion::plan_file::first_failures;
use crate::motion::sample::JointInstant;
use crate::motion::{Plan, Sample};

/// Most instants an export writes.
pub const MAX_POINTS: usize = 1_000_000;
/// Shortest period (s): a controller's cycle is counted in nanoseconds.
pub const MIN_PERIOD: f64 = 1e-6;
/// A joint is at rest below this speed (rad/s).
pub const REST_TOLERANCE: f64 = 1e-6;
/// Points inside each interval at which the joint-space linear interpolation is measured.
const DEVIATION_POINTS: usize = 3;

/// What `redplan export --format` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExportFormat {
    /// A ROS 2 `trajectory_msgs/msg/JointTrajectory` in YAML, as `ros2 topic pub` reads it.
    Ros2Yaml,
    /// The same message in JSON.
    Ros2Json,
    /// A fixed-rate CSV: t, then q, qd, qdd and tau of each joint by name.
    Csv,
}

impl ExportFormat {
    /// The format's name, as `--format` takes it.
    pub fn name(self) -> &'static str {
        match self {
            ExportFormat::Ros2Yaml => "ros2-yaml",
            ExportFormat::Ros2Json => "ros2-json",
            ExportFormat::Csv => "csv",
        }
    }
}

impl FromStr for ExportFormat {
    type Err = Error;

    fn from_str(text: &str) -> Result<Self> {
        match text {
            "ros2-yaml" => Ok(ExportFormat::Ros2Yaml),
            "ros2-json" => Ok(ExportFormat::Ros2Json),
            "csv" => Ok(ExportFormat::Csv),
            _ => Err(Error::invalid(
                "format",
                text,
                "must be ros2-yaml, ros2-json or csv",
            )),
        }
    }
}

/// A plan sampled at a fixed period and certified again at the instants.
#[derive(Debug, Clone)]
pub struct Export {
    /// The joints' names, base to tool.
    pub joint_names: Vec<String>,
    /// The frame the positions are in: a URDF arm's base link, `base` for a planar arm.
    pub frame_id: String,
    /// The period (s).
    pub period: f64,
    /// The instants k * period, k = 0, 1, ...
    pub points: Vec<JointInstant>,
    /// The plan's duration (s).
    pub plan_duration: f64,
    /// True when the last instant lies past the plan's end and holds its final configuration at
    /// rest (the plan's end is not on the grid).
    pub holds_end: bool,
    /// The certificate of the instants ([`certify_instants`]).
    pub certificate: Certificate,
    /// Largest distance (m) of the hand from the path when a controller interpolates linearly in
    /// joint space between consecutive instants.
    pub linear_deviation: f64,
    /// For a spatial arm: the largest angle (rad) of the tool frame from what the task holds
    /// there.
    pub linear_tool_angle: Option<f64>,
    /// The largest joint speed (rad/s) at the plan's first and at its last sample.
    pub end_speeds: [f64; 2],
    /// Why the export is refused: the certificate's failures, and ends not at rest without
    /// `allow_moving_ends`. Empty when it may be used.
    pub failures: Vec<String>,
}

/// Samples `plan` at k * `period` from t = 0 and certifies the instants again. A plan whose
/// first or last sample is not at rest is refused (in [`Export::failures`]) unless
/// `allow_moving_ends`. Bad input: a period that is not finite and positive, shorter than
/// [`MIN_PERIOD`], longer than the plan, or so short that more than [`MAX_POINTS`] instants
/// would be written (an error naming `period`).
pub fn export(plan: &Plan, period: f64, allow_moving_ends: bool) -> Result<Export> {
    let samples = &plan.samples;
    let (Some(first), Some(last)) = (samples.first(), samples.last()) else {
        return Err(Error::invalid("samples", 0, "a plan needs at least 2 samples"));
    };
    let duration = last.t - first.t;
    check_period(period, duration)?;
    let model = CheckedModel::of(&plan.scenario)?;
    let speed_at = |s: &Sample| s.qd.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let end_speeds = [speed_at(first), speed_at(last)];
    let ends_at_rest = end_speeds[1] <= REST_TOLERANCE;

    // The grid k * period up to the plan's end; an end off the grid is held at rest one period
    // later when the plan ends at rest, and left out when it ends moving.
    let ratio = duration / period;
    let mut steps = ratio.floor();
    if ratio - steps > 1.0 - 1e-9 {
        steps += 1.0;
    }
    let short = duration - steps * period > 1e-9 * period;
    let holds_end = short && ends_at_rest;
    let count = steps as usize + 1 + usize::from(holds_end);
    // The instants of a transfer follow no path: before the first sample on it or after the last.
    let path = crate::motion::certificate::on_path(&plan.scenario, samples);
    let (on_from, on_to) = match (
        samples.get(path.start),
        path.end.checked_sub(1).and_then(|k| samples.get(k)),
    ) {
        (Some(a), Some(b)) => (a.t, b.t),
        _ => (f64::INFINITY, f64::NEG_INFINITY),
    };
    let mut points: Vec<JointInstant> = Vec::with_capacity(count);
    for k in 0..count {
        let t = k as f64 * period;
        let (s, q, qd, qdd) = if holds_end && k + 1 == count {
            let zero = vec![0.0; last.q.len()];
            (last.s, last.q.clone(), zero.clone(), zero)
        } else {
            state_at(samples, first.t + t.min(duration))
        };
        let tau = model.torques(&q, &qd, &qdd);
        let orientation = model.tool_orientation(&q, points.last().and_then(|p| p.orientation.as_ref()));
        points.push(JointInstant {
            t,
            s,
            q,
            qd,
            qdd,
            tau,
            orientation,
            on_path: (on_from..=on_to).contains(&(first.t + t.min(duration))),
        });
    }
    let certificate = certify_instants(&plan.scenario, plan.speed, &points);
    let (linear_deviation, linear_tool_angle) =
        linear_deviation(&plan.scenario, &points, DEVIATION_POINTS).unwrap_or((f64::INFINITY, None));
    let mut failures = certificate.failures.clone();
    if !allow_moving_ends && end_speeds.iter().any(|v| *v > REST_TOLERANCE) {
        failures.push(format!(
            "the plan does not start and end at rest (its joints move at up to {} and {} rad/s at its first and last samples): a controller starts and ends at rest",
            compact(end_speeds[0]),
            compact(end_speeds[1])
        ));
    }
    Ok(Export {
        joint_names: if plan.joint_names.is_empty() {
            crate::motion::joint_names(&plan.scenario)?
        } else {
            plan.joint_names.clone()
        },
        frame_id: plan
            .scenario
            .arm
            .urdf()
            .map_or_else(|| "base".to_string(), |u| u.base_link.clone()),
        period,
        points,
        plan_duration: duration,
        holds_end,
        certificate,
        linear_deviation,
        linear_tool_angle,
        end_speeds,
        failures,
    })
}

/// A period the export can use for a plan of `duration` seconds.
fn check_period(period: f64, duration: f64) -> Result<()> {
    let bad = |reason: String| Err(Error::invalid("period", period, reason));
    if !(period.is_finite() && period > 0.0) {
        return bad("must be a finite number of seconds above 0".to_string());
    }
    if period < MIN_PERIOD {
        return bad(format!("must be at least {MIN_PERIOD} s"));
    }
    if period > duration {
        return bad(format!(
            "must not exceed the plan's duration, {} s",
            compact(duration)
        ));
    }
    if duration / period > MAX_POINTS as f64 {
        return bad(format!(
            "would write more than {MAX_POINTS} points over the plan's {} s",
            compact(duration)
        ));
    }
    Ok(())
}

/// (s, q, qd, qdd) of the plan's interpolant at time t: the quintic Hermite of the interval
/// [a.t, b.t) holding t, the last sample at or after the end.
fn state_at(samples: &[Sample], t: f64) -> (f64, Vec<f64>, Vec<f64>, Vec<f64>) {
    // Rows with a.t <= t: at a knot, both of its rows, so `a` is the later (right) one.
    let k = samples.partition_point(|r| r.t <= t);
    let (Some(a), Some(b)) = (samples.get(k.wrapping_sub(1)), samples.get(k)) else {
        let row = if k == 0 {
            &samples[0]
        } else {
            &samples[samples.len() - 1]
        };
        return (row.s, row.q.clone(), row.qd.clone(), row.qdd.clone());
    };
    let h = b.t - a.t;
    let u = (t - a.t) / h;
    let n = a.q.len();
    let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    for i in 0..n {
        (q[i], qd[i], qdd[i]) =
            quintic_hermite(h, u, [a.q[i], a.qd[i], a.qdd[i]], [b.q[i], b.qd[i], b.qdd[i]]);
    }
    // s as the certificate takes it between samples: the quintic of the written (s, sd, sdd)
    // where the path speed changes (a run-in or run-out), linear at a constant speed.
    let s = match (a.sd, a.sdd, b.sd, b.sdd) {
        (Some(sda), Some(sdda), Some(sdb), Some(sddb)) => {
            quintic_hermite(h, u, [a.s, sda, sdda], [b.s, sdb, sddb]).0
        }
        _ => a.s + u * (b.s - a.s),
    };
    (s, q, qd, qdd)
}

impl Export {
    /// True when the export may be used: certified at its instants, and at rest at both ends
    /// unless allowed otherwise.
    pub fn ok(&self) -> bool {
        self.failures.is_empty()
    }

    /// The first failures, for a message.
    pub fn failure_text(&self) -> String {
        first_failures(&self.failures)
    }

    /// The largest torque ratio over the joints at the instants.
    pub fn max_torque_ratio(&self) -> f64 {
        self.certificate
            .max_torque_ratio
            .iter()
            .fold(0.0, |m: f64, r| m.max(*r))
    }

    /// The export in `format`.
    pub fn to_format(&self, format: ExportFormat) -> String {
        match format {
            ExportFormat::Ros2Yaml => self.to_ros2_yaml(),
            ExportFormat::Ros2Json => self.to_ros2_json(),
            ExportFormat::Csv => self.to_csv(),
        }
    }

    /// What the export is and what its check found, one line each (the YAML's comment block,
    /// the command's summary).
    pub fn summary(&self) -> Vec<String> {
        let cert = &self.certificate;
        let last_t = self.points.last().map_or(0.0, |p| p.t);
        let mut lines = vec![format!(
            "{} points every {} s ({} Hz) from t = 0 to {} s; the plan lasts {} s{}",
            self.points.len(),
            self.period,
            (1e6 / self.period).round() / 1e6,
            compact(last_t),
            compact(self.plan_duration),
            if self.holds_end {
                "; the last point holds its end at rest"
            } else if self.plan_duration - last_t > 0.0 {
                "; it ends moving, off the grid, and the rest of it is left out"
            } else {
                ""
            }
        )];
        let ratios = joint_ratios(cert.max_torque_ratio.iter().copied().map(Some));
        let margin = if cert.torque_margin > 0.0 {
            format!(" less the {:.1} % margin", 100.0 * cert.torque_margin)
        } else {
            String::new()
        };
        lines.push(format!(
            "re-certified at the exported instants ({}): torque {} of limit{margin} (worst: joint {} at t = {:.6} s)",
            if cert.ok { "ok" } else { "FAILED" },
            ratios.join(", "),
            cert.worst_joint,
            cert.worst_t,
        ));
        let speeds = joint_ratios(cert.max_velocity_ratio.iter().copied());
        if !speeds.is_empty() {
            lines.push(format!("joint speed {} of limit", speeds.join(", ")));
        }
        let tool = self.linear_tool_angle.map_or(String::new(), |a| {
            format!(", the tool frame within {a:.2e} rad of the task's")
        });
        lines.push(format!(
            "a controller interpolating linearly in joint space between the points keeps the hand within {:.2e} m of the path{tool}",
            self.linear_deviation
        ));
        lines.push(format!(
            "joint speeds at the plan's ends: {} and {} rad/s (at rest below {REST_TOLERANCE:e})",
            compact(self.end_speeds[0]),
            compact(self.end_speeds[1])
        ));
        lines
    }

    /// The ROS 2 message as YAML (`ros2 topic pub /topic trajectory_msgs/msg/JointTrajectory
    /// "$(cat FILE)"`, a launch file's parameter), the summary as comments at its top.
    pub fn to_ros2_yaml(&self) -> String {
        let mut out = String::from("# redplan export: trajectory_msgs/msg/JointTrajectory\n");
        for line in self.summary() {
            out.push_str(&format!("# {line}\n"));
        }
        out.push_str("header:\n  stamp:\n    sec: 0\n    nanosec: 0\n");
        out.push_str(&format!("  frame_id: {}\n", quoted(&self.frame_id)));
        out.push_str("joint_names:\n");
        for name in &self.joint_names {
            out.push_str(&format!("  - {}\n", quoted(name)));
        }
        out.push_str("points:\n");
        let list = |values: &[f64]| {
            values
                .iter()
                .map(|v| yaml_float(*v))
                .collect::<Vec<_>>()
                .join(", ")
        };
        for (k, p) in self.points.iter().enumerate() {
            let (sec, nanosec) = self.time_from_start(k);
            out.push_str(&format!(
                "  - positions: [{}]\n    velocities: [{}]\n    accelerations: [{}]\n    effort: [{}]\n    time_from_start:\n      sec: {sec}\n      nanosec: {nanosec}\n",
                list(&p.q),
                list(&p.qd),
                list(&p.qdd),
                list(&p.tau)
            ));
        }
        out
    }

    /// The ROS 2 message as JSON (the YAML's fields; the summary is not part of the message).
    pub fn to_ros2_json(&self) -> String {
        let points: Vec<serde_json::Value> = self
            .points
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let (sec, nanosec) = self.time_from_start(k);
                serde_json::json!({
                    "positions": p.q,
                    "velocities": p.qd,
                    "accelerations": p.qdd,
                    "effort": p.tau,
                    "time_from_start": {"sec": sec, "nanosec": nanosec},
                })
            })
            .collect();
        let message = serde_json::json!({
            "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": self.frame_id},
            "joint_names": self.joint_names,
            "points": points,
        });
        let mut text =
            serde_json::to_string_pretty(&message).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
        text.push('\n');
        text
    }

    /// The fixed-rate CSV: `t`, then `q_NAME`, `qd_NAME`, `qdd_NAME`, `tau_NAME` for every joint.
    pub fn to_csv(&self) -> String {
        let mut header = vec!["t".to_string()];
        for prefix in ["q", "qd", "qdd", "tau"] {
            header.extend(self.joint_names.iter().map(|n| format!("{prefix}_{n}")));
        }
        let mut out = header.join(",");
        out.push('\n');
        for p in &self.points {
            let mut row = vec![format!("{:e}", p.t)];
            for col in [&p.q, &p.qd, &p.qdd, &p.tau] {
                row.extend(col.iter().map(|x| format!("{x:e}")));
            }
            out.push_str(&row.join(","));
            out.push('\n');
        }
        out
    }

    /// Point k's time from the start in whole seconds and nanoseconds, from k * period rounded
    /// to the nanosecond.
    pub fn time_from_start(&self, k: usize) -> (u64, u32) {
        let ns = (k as f64 * self.period * 1e9).round() as u64;
        (ns / 1_000_000_000, (ns % 1_000_000_000) as u32)
    }
}

/// `joint i ratio` (joints from 1) for every joint that has a ratio.
fn joint_ratios(ratios: impl IntoIterator<Item = Option<f64>>) -> Vec<String> {
    ratios
        .into_iter()
        .enumerate()
        .filter_map(|(i, r)| r.map(|r| format!("joint {} {r:.4}", i + 1)))
        .collect()
}

/// A YAML double-quoted string (JSON's escapes are YAML's).
fn quoted(text: &str) -> String {
    serde_json::to_string(text).unwrap_or_else(|_| "\"\"".to_string())
}

/// A float as YAML 1.1 (ROS 2's PyYAML) reads a float: Rust writes no exponent, and a number
/// without a point would be read as an integer.
fn yaml_float(x: f64) -> String {
    let text = format!("{x}");
    if text.contains('.') || !x.is_finite() {
        text
    } else {
        format!("{text}.0")
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    fn row(t: f64, q: f64, qd: f64, qdd: f64) -> Sample {
        Sample {
            t,
            s: t,
            sd: None,
            sdd: None,
            x: 0.0,
            y: 0.0,
            z: None,
            orientation: None,
            eta: 0.0,
            rv: 0.0,
            ra: 0.0,
            ra_min: 0.0,
            ra_max: 0.0,
            q: vec![q],
            qd: vec![qd],
            qdd: vec![qdd],
            tau: vec![0.0],
        }
    }

    #[test]
    fn an_instant_on_a_knot_takes_the_interval_it_begins_and_the_end_the_last_row() {
        // q = t^2 / 2 with qdd = 1 up to t = 1, then qdd = -1: a knot at t = 1.
        let samples = [
            row(0.0, 0.0, 0.0, 1.0),
            row(1.0, 0.5, 1.0, 1.0),
            row(1.0, 0.5, 1.0, -1.0),
            row(2.0, 1.0, 0.0, -1.0),
        ];
        let (_, _, _, qdd) = state_at(&samples, 1.0);
        assert_eq!(qdd, [-1.0]);
        let (s, q, qd, qdd) = state_at(&samples, 0.5);
        assert!((q[0] - 0.125).abs() < 1e-15 && (qd[0] - 0.5).abs() < 1e-15 && (qdd[0] - 1.0).abs() < 1e-14);
        assert_eq!(s, 0.5);
        let (s, q, qd, qdd) = state_at(&samples, 2.0);
        assert_eq!((s, q, qd, qdd), (2.0, vec![1.0], vec![0.0], vec![-1.0]));
    }

    #[test]
    fn a_period_out_of_range_names_period() {
        for bad in [0.0, -1e-3, f64::NAN, f64::INFINITY, 1e-7, 2.0, 1e-6] {
            let e = check_period(bad, 1.5).unwrap_err();
            assert!(e.to_string().starts_with("period: "), "{e}");
        }
        assert!(check_period(0.002, 1.5).is_ok() && check_period(1.5, 1.5).is_ok());
    }

    #[test]
    fn yaml_floats_keep_a_point() {
        assert_eq!(yaml_float(0.0), "0.0");
        assert_eq!(yaml_float(-3.0), "-3.0");
        assert_eq!(yaml_float(1e-7), "0.0000001");
        assert_eq!(yaml_float(2.5), "2.5");
    }
}
