//! Closed-loop replay under model error (docs/design.md, "Closed-loop replay"): the rapier2d
//! multibody of the arm is built with perturbed inertial parameters (the "true" arm), and a
//! controller tracks the plan with the plan's torques as feed-forward; the torques it applies are
//! clipped at the true limits. The report gives the hand's tracking error and how often a torque
//! saturated.
//!
//! Controllers (both with error dynamics `e'' + 2 zeta w e' + w^2 e = 0` on the nominal model):
//! - `pd`: `tau = tau_plan(t) + M_ii (w^2 e_i + 2 zeta w e_i')`, M_ii the nominal joint-space
//!   inertia's diagonal at the first sample (independent joint PD scaled to each joint's inertia);
//! - `computed-torque`: `tau = RNEA_nominal(q, qd, qdd_plan + w^2 e + 2 zeta w e')`, which
//!   equals the plan's torque when the arm is on the plan.
//!
//! The reference (q, qd, qdd) between samples is the quintic Hermite interpolant of the written
//! samples, the feed-forward torque is linear between them, and the controller holds its torque
//! over each engine step (zero-order hold at the step rate).

use serde::{Deserialize, Serialize};

use super::planar::EngineArm;
use crate::angle::wrap_angle;
use crate::error::{Error, Result};
use crate::motion::Plan;
use crate::motion::certificate::quintic_hermite;
use crate::planar::arm::Arm;
use crate::planar::dynamics::{inverse_dynamics, mass_matrix};
use crate::planar::kinematics::forward_kinematics;

/// How the joint torques are computed from the plan and the measured state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Controller {
    /// The plan's torques plus joint PD feedback.
    Pd,
    /// Computed torque with the nominal model.
    ComputedTorque,
}

impl Controller {
    /// The name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Controller::Pd => "pd",
            Controller::ComputedTorque => "computed-torque",
        }
    }
}

/// Settings of a closed-loop replay.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClosedLoopSettings {
    /// The controller.
    pub controller: Controller,
    /// The true arm's parameters: every mass, centre-of-mass distance and inertia times
    /// (1 + model_error) (the upper corner of the model-error box of that size).
    pub model_error: f64,
    /// Natural frequency w of the error dynamics (rad/s).
    pub natural_frequency: f64,
    /// Damping ratio zeta of the error dynamics.
    pub damping: f64,
    /// Engine step, which is also the control period (s).
    pub step: f64,
    /// rapier substeps per step.
    pub substeps: usize,
}

impl Default for ClosedLoopSettings {
    fn default() -> Self {
        ClosedLoopSettings {
            controller: Controller::Pd,
            model_error: 0.05,
            natural_frequency: 1000.0,
            damping: 1.0,
            step: 1e-5,
            substeps: 1,
        }
    }
}

impl ClosedLoopSettings {
    /// The fastest error dynamics the discrete loop tracks at its step (rad/s): 0.1 / step.
    pub fn max_natural_frequency(&self) -> f64 {
        0.1 / self.step
    }

    /// What a natural frequency must be, for messages.
    pub fn natural_frequency_range(&self) -> String {
        format!(
            "must be above 0 and at most {:e} rad/s (0.1 / the loop's step of {:e} s) for the discrete loop to track",
            self.max_natural_frequency(),
            self.step
        )
    }

    /// Refuses settings out of range, naming the field.
    pub fn validate(&self) -> Result<()> {
        let finite = |field: &str, v: f64| crate::error::finite(field, v);
        finite("closed_loop.model_error", self.model_error)?;
        if !(0.0..1.0).contains(&self.model_error) {
            return Err(Error::invalid(
                "closed_loop.model_error",
                self.model_error,
                "must be in [0, 1) (0.05 for 5 %)",
            ));
        }
        crate::error::positive("closed_loop.natural_frequency", self.natural_frequency)?;
        crate::error::positive("closed_loop.damping", self.damping)?;
        crate::error::positive("closed_loop.step", self.step)?;
        if self.step > 1e-3 {
            return Err(Error::invalid(
                "closed_loop.step",
                self.step,
                "must be at most 1e-3 s for the discrete loop to track",
            ));
        }
        if self.natural_frequency > self.max_natural_frequency() {
            return Err(Error::invalid(
                "closed_loop.natural_frequency",
                self.natural_frequency,
                self.natural_frequency_range(),
            ));
        }
        if !(1..=100).contains(&self.substeps) {
            return Err(Error::invalid(
                "closed_loop.substeps",
                self.substeps,
                "must be in 1 to 100",
            ));
        }
        Ok(())
    }
}

/// What a closed-loop replay measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClosedLoopReport {
    /// The settings replayed.
    pub settings: ClosedLoopSettings,
    /// Largest distance between the engine's hand and the planned hand at the same time (m).
    pub max_hand_error: f64,
    /// Time of the largest hand error (s).
    pub worst_t: f64,
    /// Largest |q - q_plan| per joint (rad).
    pub max_joint_error: Vec<f64>,
    /// Largest |tau asked| / true limit per joint, before clipping.
    pub max_torque_ratio: Vec<f64>,
    /// Engine steps in which some joint's torque was clipped at its limit.
    pub saturated_steps: usize,
    /// Engine steps taken.
    pub steps: usize,
}

impl ClosedLoopReport {
    /// Fraction of the steps with a clipped torque.
    pub fn saturation_fraction(&self) -> f64 {
        self.saturated_steps as f64 / self.steps.max(1) as f64
    }
}

/// Most engine steps a closed-loop replay takes.
const MAX_STEPS: f64 = 2e7;

/// The arm with every mass, centre-of-mass distance and inertia times (1 + `relative`).
pub fn perturbed_arm(arm: &Arm, relative: f64) -> Arm {
    let mut out = arm.clone();
    for link in &mut out.links {
        link.mass *= 1.0 + relative;
        link.com = (link.com * (1.0 + relative)).min(link.length);
        link.inertia *= 1.0 + relative;
    }
    out
}

/// Replays `plan` closed loop in rapier2d on the arm perturbed by `settings.model_error`.
pub fn closed_loop_replay(plan: &Plan, settings: &ClosedLoopSettings) -> Result<ClosedLoopReport> {
    settings.validate()?;
    let Some(nominal) = plan.scenario.arm.planar() else {
        return Err(Error::Unsupported {
            what: "a closed-loop replay of a spatial plan (it is implemented for planar arms in rapier2d)"
                .to_string(),
        });
    };
    let truth = perturbed_arm(nominal, settings.model_error);
    closed_loop_on(plan, &truth, settings)
}

/// [`closed_loop_replay`] on a given true arm (same links as the plan's).
pub fn closed_loop_on(plan: &Plan, truth: &Arm, settings: &ClosedLoopSettings) -> Result<ClosedLoopReport> {
    settings.validate()?;
    truth.validate("arm")?;
    let nominal = plan.scenario.planar_arm("a closed-loop replay")?;
    let samples = &plan.samples;
    let n = nominal.dof();
    if truth.dof() != n {
        return Err(Error::invalid(
            "arm.links",
            truth.dof(),
            format!("the true arm must have {n} links"),
        ));
    }
    crate::motion::plan_file::check_samples(samples, n)?;
    if samples.len() < 2 {
        return Err(Error::invalid(
            "samples",
            samples.len(),
            "a replay needs at least 2 samples",
        ));
    }
    let duration = samples[samples.len() - 1].t - samples[0].t;
    if duration / settings.step + samples.len() as f64 > MAX_STEPS {
        return Err(Error::invalid(
            "closed_loop.step",
            settings.step,
            format!("the replay of {duration:.6} s would take over {MAX_STEPS:e} engine steps"),
        ));
    }
    let (w, zeta) = (settings.natural_frequency, settings.damping);
    let (kp, kd) = (w * w, 2.0 * zeta * w);
    let m0 = mass_matrix(nominal, &samples[0].q);
    let inertia: Vec<f64> = (0..n).map(|i| m0[i * n + i]).collect();

    let mut engine = EngineArm::new(truth)?;
    engine.set_state(&samples[0].q, &samples[0].qd)?;
    let mut report = ClosedLoopReport {
        settings: *settings,
        max_hand_error: 0.0,
        worst_t: samples[0].t,
        max_joint_error: vec![0.0; n],
        max_torque_ratio: vec![0.0; n],
        saturated_steps: 0,
        steps: 0,
    };
    let (mut q_ref, mut qd_ref, mut qdd_ref) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let (mut tau, mut command) = (vec![0.0; n], vec![0.0; n]);
    let reference = |a: &crate::motion::sample::Sample,
                     b: &crate::motion::sample::Sample,
                     u: f64,
                     q: &mut [f64],
                     qd: &mut [f64],
                     qdd: &mut [f64]| {
        let h = b.t - a.t;
        for i in 0..n {
            (q[i], qd[i], qdd[i]) =
                quintic_hermite(h, u, [a.q[i], a.qd[i], a.qdd[i]], [b.q[i], b.qd[i], b.qdd[i]]);
        }
    };
    for pair in samples.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        let span = b.t - a.t;
        if span <= 0.0 {
            continue;
        }
        let count = (span / settings.step).ceil().max(1.0) as usize;
        let dt = span / count as f64;
        for k in 0..count {
            let u = k as f64 / count as f64;
            reference(a, b, u, &mut q_ref, &mut qd_ref, &mut qdd_ref);
            let q = engine.joint_angles()?;
            let qd = engine.joint_rates()?;
            match settings.controller {
                Controller::Pd => {
                    for i in 0..n {
                        let ff = a.tau[i] + u * (b.tau[i] - a.tau[i]);
                        command[i] =
                            ff + inertia[i] * (kp * wrap_angle(q_ref[i] - q[i]) + kd * (qd_ref[i] - qd[i]));
                    }
                }
                Controller::ComputedTorque => {
                    let accel: Vec<f64> = (0..n)
                        .map(|i| qdd_ref[i] + kp * wrap_angle(q_ref[i] - q[i]) + kd * (qd_ref[i] - qd[i]))
                        .collect();
                    inverse_dynamics(nominal, &q, &qd, &accel, &mut command);
                }
            }
            let mut clipped = false;
            // The true limits are the arm's, whatever margin the plan kept.
            for (i, limit) in nominal.links.iter().enumerate() {
                let ratio = limit.torque_ratio(command[i]);
                report.max_torque_ratio[i] =
                    report.max_torque_ratio[i].max(if ratio.is_nan() { f64::INFINITY } else { ratio });
                tau[i] = command[i].clamp(limit.torque_min, limit.torque_max);
                clipped |= tau[i] != command[i];
            }
            report.saturated_steps += usize::from(clipped);
            engine.set_torques(&tau);
            engine.step(dt, settings.substeps);
            report.steps += 1;
            // The state at the end of the step against the reference there.
            reference(
                a,
                b,
                (k + 1) as f64 / count as f64,
                &mut q_ref,
                &mut qd_ref,
                &mut qdd_ref,
            );
            let q = engine.joint_angles()?;
            let hand = engine.hand()?;
            let planned = forward_kinematics(nominal, &q_ref);
            let error = ((hand[0] - planned[0]).powi(2) + (hand[1] - planned[1]).powi(2)).sqrt();
            let error = if error.is_nan() { f64::INFINITY } else { error };
            if error > report.max_hand_error {
                report.max_hand_error = error;
                report.worst_t = a.t + (k + 1) as f64 * dt;
            }
            for i in 0..n {
                let e = wrap_angle(q[i] - q_ref[i]).abs();
                report.max_joint_error[i] =
                    report.max_joint_error[i].max(if e.is_nan() { f64::INFINITY } else { e });
            }
        }
    }
    Ok(report)
}
