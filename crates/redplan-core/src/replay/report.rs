//! The verdict of a replay, the same type for a planar and a spatial arm.

use serde::{Deserialize, Serialize};

use super::drift::{plan_drift, within, worse};
use super::settings::ReplaySettings;

/// Which arm a replay rebuilt, and in which engine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ReplayKind {
    /// A planar arm in rapier2d.
    Planar,
    /// A URDF arm in rapier3d-f64, rebuilt from the same URDF.
    Spatial,
}

impl ReplayKind {
    /// The engine: `rapier2d` or `rapier3d`.
    pub fn engine(self) -> &'static str {
        match self {
            ReplayKind::Planar => "rapier2d",
            ReplayKind::Spatial => "rapier3d",
        }
    }

    /// What the replay follows at the end of the chain: a planar arm's `hand`, a spatial arm's
    /// `tool` point.
    pub fn end_point(self) -> &'static str {
        match self {
            ReplayKind::Planar => "hand",
            ReplayKind::Spatial => "tool",
        }
    }

    /// The CSV columns of the replayed hand or tool point (its coordinates, m).
    pub fn point_columns(self) -> &'static [&'static str] {
        match self {
            ReplayKind::Planar => &["hand_x", "hand_y"],
            ReplayKind::Spatial => &["tool_x", "tool_y", "tool_z"],
        }
    }
}

/// What a replay's verdict holds the engine to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReplayLimits {
    /// Largest |tau_engine - tau_plan| accepted, as a fraction of each joint's limit.
    pub torque_agreement: f64,
    /// Allowed excess of the engine's torque ratios over 1 (the certificate's tolerance); `None`
    /// when the ratios are reported, not judged (a spatial replay).
    pub torque_tolerance: Option<f64>,
    /// Largest open-loop drift of the hand (the tool point) accepted (m).
    pub hand_drift: f64,
    /// Largest open-loop drift of a joint accepted (rad); `None` when reported, not judged (a
    /// spatial replay).
    pub joint_drift: Option<f64>,
    /// True when a drift that shrinks at the engine's first-order rate over the refined runs is
    /// judged by its extrapolation to step 0 ([`ReplayReport::hand_drift_at_step_zero`]); false
    /// when the finest run's drift is judged as it is (a spatial replay).
    pub first_order_extrapolation: bool,
}

impl ReplayLimits {
    /// Torque differences print in per cent when the agreement asked is 0.1 % or more, as plain
    /// fractions when it is far finer.
    fn in_per_cent(&self) -> bool {
        self.torque_agreement >= 1e-3
    }

    /// [`ReplayLimits::torque_agreement`] as the verdicts print it: `1.0 %`, or `1e-6`.
    pub fn torque_agreement_text(&self) -> String {
        if self.in_per_cent() {
            format!("{:.1} %", 100.0 * self.torque_agreement)
        } else {
            format!("{:.0e}", self.torque_agreement)
        }
    }

    /// A torque difference (a fraction of the limit) as the failures print it.
    fn torque_difference_text(&self, difference: f64) -> String {
        if self.in_per_cent() {
            format!("{:.3} %", 100.0 * difference)
        } else {
            format!("{difference:.3e}")
        }
    }
}

/// One plan sample as rapier sees it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplaySample {
    /// Time (s).
    pub t: f64,
    /// Joint torques rapier needs for the planned (q, qd, qdd) (N m).
    pub tau_engine: Vec<f64>,
    /// Joint angles of the open-loop replay (rad).
    pub q_replay: Vec<f64>,
    /// The hand of the open-loop replay from rapier's link poses (m): (x, y) of a planar arm,
    /// the tool point (x, y, z) of a spatial arm in its base frame.
    pub hand_replay: Vec<f64>,
}

/// The verdict of a rapier replay on a plan, planar or spatial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplayReport {
    /// Which arm was rebuilt, in which engine.
    pub kind: ReplayKind,
    /// The chain's joints, base to tool (a URDF's joint names); empty for a planar arm, whose
    /// joints are numbered from 1 at the base.
    pub joint_names: Vec<String>,
    /// What the verdict holds the replay to.
    pub limits: ReplayLimits,
    /// Worst |tau_engine - tau_plan| per joint, as a fraction of the joint's smaller limit
    /// magnitude.
    pub torque_difference: Vec<f64>,
    /// Worst |tau_engine| / limit per joint (on the side of the limit the torque is on).
    pub engine_torque_ratio: Vec<f64>,
    /// True when every engine torque ratio is at most 1 + `limits.torque_tolerance`; `None` when
    /// the ratios are not judged.
    pub within_limits: Option<bool>,
    /// Worst |q_replay - q_plan| per joint over the open-loop replay (rad).
    pub joint_drift: Vec<f64>,
    /// Worst distance of the replayed hand (tool point) from the planned one at the same time
    /// (m).
    pub hand_drift: f64,
    /// Worst distance of the replayed hand from the path (m); planar replays only.
    pub path_drift: Option<f64>,
    /// Worst angle between the replayed and the planned tool frames (rad); spatial replays only.
    pub rotation_drift: Option<f64>,
    /// Time of the worst hand drift (s).
    pub worst_drift_t: f64,
    /// Pipeline steps taken by the forward replay reported.
    pub steps: usize,
    /// The integration settings of the replay reported (the step may be shorter than asked: see
    /// `drift_by_step`).
    pub settings: ReplaySettings,
    /// (step, hand drift) of every open-loop replay run, the asked step first: when the drift
    /// exceeds its limit the replay is repeated with shorter steps, and a drift that shrinks with
    /// the step is the engine's integration error, not the plan's.
    #[serde(default)]
    pub drift_by_step: Vec<[f64; 2]>,
    /// The worst drift of each joint (rad) in each run of `drift_by_step`.
    #[serde(default)]
    pub joint_drift_by_step: Vec<Vec<f64>>,
    /// One row per plan sample.
    pub series: Vec<ReplaySample>,
}

impl ReplayReport {
    /// True when the engine's torques agree with the plan's within `limits.torque_agreement` of
    /// each limit, stay within the limits where they are judged, and the open-loop hand (and
    /// joints, where judged) stays within its limit of the plan.
    pub fn ok(&self) -> bool {
        self.failures().is_empty()
    }

    /// The largest engine torque ratio.
    pub fn worst_engine_torque_ratio(&self) -> f64 {
        self.engine_torque_ratio.iter().copied().fold(0.0, worse)
    }

    /// The open-loop hand drift with the engine's first-order integration error taken out
    /// (when `limits.first_order_extrapolation`): the finest run's drift unless the runs converge
    /// at that rate.
    pub fn hand_drift_at_step_zero(&self) -> f64 {
        if !self.limits.first_order_extrapolation {
            return self.hand_drift;
        }
        let runs: Vec<f64> = self.drift_by_step.iter().map(|r| r[1]).collect();
        plan_drift(&runs).min(self.hand_drift)
    }

    /// [`ReplayReport::hand_drift_at_step_zero`] for joint `i`.
    pub fn joint_drift_at_step_zero(&self, i: usize) -> f64 {
        let Some(drift) = self.joint_drift.get(i) else {
            return f64::NAN;
        };
        if !self.limits.first_order_extrapolation {
            return *drift;
        }
        let runs: Vec<f64> = self
            .joint_drift_by_step
            .iter()
            .filter_map(|r| r.get(i).copied())
            .collect();
        plan_drift(&runs).min(*drift)
    }

    /// True when the open-loop hand drift is within `limits.hand_drift`, at the finest step run
    /// or once the engine's first-order integration error is taken out.
    pub fn hand_drift_ok(&self) -> bool {
        within(self.hand_drift_at_step_zero(), self.limits.hand_drift)
    }

    /// [`ReplayReport::hand_drift_ok`] for joint `i`'s drift and `limits.joint_drift` (true when
    /// joint drifts are not judged).
    pub fn joint_drift_ok(&self, i: usize) -> bool {
        self.limits
            .joint_drift
            .is_none_or(|limit| within(self.joint_drift_at_step_zero(i), limit))
    }

    /// How the failures name joint `i`: its number from 1 at the base, or its URDF name.
    fn joint_label(&self, i: usize) -> String {
        match self.joint_names.get(i) {
            Some(name) => format!("'{name}'"),
            None => (i + 1).to_string(),
        }
    }

    /// Why [`ReplayReport::ok`] is false; empty when it is true.
    pub fn failures(&self) -> Vec<String> {
        let limits = &self.limits;
        let mut out = Vec::new();
        for (i, d) in self.torque_difference.iter().enumerate() {
            if !within(*d, limits.torque_agreement) {
                out.push(format!(
                    "joint {}: the engine's torque differs from the plan's by {} of its limit (allowed {})",
                    self.joint_label(i),
                    limits.torque_difference_text(*d),
                    limits.torque_agreement_text()
                ));
            }
        }
        if let (Some(false), Some(tolerance)) = (self.within_limits, limits.torque_tolerance) {
            for (i, r) in self.engine_torque_ratio.iter().enumerate() {
                if !within(*r, 1.0 + tolerance) {
                    out.push(format!(
                        "joint {}: the engine needs {:.4} of the torque limit (allowed {:.4})",
                        self.joint_label(i),
                        r,
                        1.0 + tolerance
                    ));
                }
            }
        }
        if let Some(limit) = limits.joint_drift {
            for (i, d) in self.joint_drift.iter().enumerate() {
                if !self.joint_drift_ok(i) {
                    out.push(format!(
                        "joint {}: the open-loop angle drifts {:.3e} rad from the plan (allowed {:.1e} rad)",
                        self.joint_label(i),
                        d,
                        limit
                    ));
                }
            }
        }
        if !self.hand_drift_ok() {
            out.push(format!(
                "the open-loop {} drifts {:.3e} m from the plan at t = {:.6} s (allowed {:.1e} m)",
                self.kind.end_point(),
                self.hand_drift,
                self.worst_drift_t,
                limits.hand_drift
            ));
        }
        out
    }

    /// The per-sample series as CSV: `t,tau_engine1..n,q_replay1..n`, then the replayed hand
    /// (`hand_x,hand_y`) or tool point (`tool_x,tool_y,tool_z`).
    pub fn to_csv_string(&self) -> String {
        let n = self.torque_difference.len();
        let mut header = vec!["t".to_string()];
        header.extend((1..=n).map(|i| format!("tau_engine{i}")));
        header.extend((1..=n).map(|i| format!("q_replay{i}")));
        header.extend(self.kind.point_columns().iter().map(|c| (*c).to_string()));
        let mut text = header.join(",");
        text.push('\n');
        for row in &self.series {
            let mut fields = vec![format!("{:e}", row.t)];
            fields.extend(
                row.tau_engine
                    .iter()
                    .chain(&row.q_replay)
                    .chain(&row.hand_replay)
                    .map(|x| format!("{x:e}")),
            );
            text.push_str(&fields.join(","));
            text.push('\n');
        }
        text
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A report of three joints that fails every check it judges.
    fn failing(kind: ReplayKind) -> ReplayReport {
        let spatial = kind == ReplayKind::Spatial;
        ReplayReport {
            kind,
            joint_names: if spatial {
                ["shoulder", "elbow", "wrist"].map(String::from).to_vec()
            } else {
                Vec::new()
            },
            limits: ReplayLimits {
                torque_agreement: if spatial { 1e-6 } else { 0.01 },
                torque_tolerance: (!spatial).then_some(1e-3),
                hand_drift: 1e-4,
                joint_drift: (!spatial).then_some(1e-3),
                first_order_extrapolation: !spatial,
            },
            torque_difference: vec![0.05, 0.0, 0.0],
            engine_torque_ratio: vec![1.0, 1.05, 0.5],
            within_limits: (!spatial).then_some(false),
            joint_drift: vec![0.0, 0.0, 2e-3],
            hand_drift: 2.5e-3,
            path_drift: (!spatial).then_some(1e-3),
            rotation_drift: spatial.then_some(1e-3),
            worst_drift_t: 0.25,
            steps: 10,
            settings: ReplaySettings::default(),
            drift_by_step: vec![[1e-5, 2.5e-3]],
            joint_drift_by_step: vec![vec![0.0, 0.0, 2e-3]],
            series: Vec::new(),
        }
    }

    #[test]
    fn a_planar_failure_names_the_joint_number_and_the_share_in_per_cent() {
        assert_eq!(
            failing(ReplayKind::Planar).failures(),
            [
                "joint 1: the engine's torque differs from the plan's by 5.000 % of its limit (allowed 1.0 %)",
                "joint 2: the engine needs 1.0500 of the torque limit (allowed 1.0010)",
                "joint 3: the open-loop angle drifts 2.000e-3 rad from the plan (allowed 1.0e-3 rad)",
                "the open-loop hand drifts 2.500e-3 m from the plan at t = 0.250000 s (allowed 1.0e-4 m)",
            ]
        );
    }

    #[test]
    fn a_spatial_failure_names_the_urdf_joint_and_judges_only_torques_and_the_tool() {
        assert_eq!(
            failing(ReplayKind::Spatial).failures(),
            [
                "joint 'shoulder': the engine's torque differs from the plan's by 5.000e-2 of its limit (allowed 1e-6)",
                "the open-loop tool drifts 2.500e-3 m from the plan at t = 0.250000 s (allowed 1.0e-4 m)",
            ]
        );
    }

    #[test]
    fn the_csv_names_the_hand_or_the_tool_point() {
        let mut report = failing(ReplayKind::Spatial);
        report.series.push(ReplaySample {
            t: 0.5,
            tau_engine: vec![1.0, 2.0, 3.0],
            q_replay: vec![0.1, 0.2, 0.3],
            hand_replay: vec![0.4, 0.5, 0.6],
        });
        assert_eq!(
            report.to_csv_string(),
            "t,tau_engine1,tau_engine2,tau_engine3,q_replay1,q_replay2,q_replay3,tool_x,tool_y,tool_z\n\
             5e-1,1e0,2e0,3e0,1e-1,2e-1,3e-1,4e-1,5e-1,6e-1\n"
        );
        report.kind = ReplayKind::Planar;
        assert!(report.to_csv_string().starts_with(
            "t,tau_engine1,tau_engine2,tau_engine3,q_replay1,q_replay2,q_replay3,hand_x,hand_y\n"
        ));
    }
}
