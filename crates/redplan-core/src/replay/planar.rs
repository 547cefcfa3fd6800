//! An independent check of a plan in another engine (docs/design.md, sect. 6): the arm is rebuilt in
//! rapier2d as a reduced-coordinates multibody, and rapier's dynamics, which share no code with
//! ours, judge the plan twice.
//!
//! 1. **Engine inverse dynamics.** At every sample the multibody is put in the planned (q, qd) and
//!    stepped once with zero torque and once with a unit torque on each joint. rapier's
//!    generalized accelerations are linear in the joint torques, `qdd = a0 + B tau`, so the
//!    torques it needs for the planned qdd solve `B tau = qdd - a0`. They are compared with the
//!    plan's torques and with the limits (the paper's Fig. 11 check, done there in ODE).
//! 2. **Open-loop forward replay.** From the first planned state the plan's torques alone drive
//!    the multibody (linear in time between samples, jumping where two samples share a time);
//!    the joints and the hand are compared with the plan over the whole path.
//!
//! rapier's multibody joints get a default damping of 0.1 per angular degree of freedom: it is
//! zeroed here, or the engine would brake the arm. Joint torques are applied as equal and opposite
//! torques on the two links a joint connects (rapier reports no motor torques for multibodies).

use nalgebra::{DVector, Vector2};
use rapier2d_f64::prelude::{
    MassProperties, MultibodyJointHandle, PhysicsWorld, RevoluteJointBuilder, RigidBodyBuilder,
    RigidBodyHandle, Vector,
};
use serde::{Deserialize, Serialize};

use super::engine::{
    DRIFT_REFINEMENT, Engine, PlannedRow, drive_open_loop, engine_inverse_dynamics, lost_multibody,
    planned_row, refine_open_loop, replay_csv, within, worse,
};
use crate::error::{Error, Result};
use crate::motion::{Plan, Sample};
use crate::planar::arm::Arm;
use crate::planar::path::Path;

/// Largest torque disagreement accepted, as a fraction of the joint's limit (1 %).
pub const TORQUE_AGREEMENT: f64 = 0.01;
/// Largest hand drift accepted in the open-loop replay (m): 0.1 mm.
pub const HAND_DRIFT_LIMIT: f64 = 1e-4;

/// Shortest replay step (s).
pub const MIN_STEP: f64 = 1e-7;
/// Most rapier substeps per pipeline step.
pub const MAX_SUBSTEPS: usize = 1_000;
/// Most engine substeps one replay may take (about half a minute of rapier on one core, at some
/// 3 us a substep for a 3-link arm).
pub const MAX_REPLAY_STEPS: f64 = 1e7;
/// Largest open-loop joint drift accepted (rad): 1 mrad.
pub const JOINT_DRIFT_LIMIT: f64 = 1e-3;

/// How finely rapier integrates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReplaySettings {
    /// Longest pipeline step of the forward replay (s); every interval between samples is cut
    /// into equal steps no longer than this.
    pub step: f64,
    /// rapier substeps per pipeline step (`IntegrationParameters::num_solver_iterations`).
    pub substeps: usize,
    /// Step of the inverse-dynamics probes (s). rapier treats the Coriolis terms semi-implicitly,
    /// which adds O(dt) to its accelerations; a tiny probe step makes them the exact ones.
    pub probe_step: f64,
}

impl Default for ReplaySettings {
    fn default() -> Self {
        ReplaySettings {
            step: 1e-5,
            substeps: 10,
            probe_step: 1e-9,
        }
    }
}

impl ReplaySettings {
    /// Refuses steps and substeps outside their ranges.
    pub fn validate(&self) -> Result<()> {
        for (field, value, min, max) in [
            ("replay.step", self.step, MIN_STEP, 1e-2),
            ("replay.probe_step", self.probe_step, 1e-12, 1e-3),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(Error::invalid(field, value, "must be a positive number"));
            }
            if !(min..=max).contains(&value) {
                return Err(Error::invalid(
                    field,
                    format!("{value:e}"),
                    format!("must be in {min:e} to {max:e} s"),
                ));
            }
        }
        if !(1..=MAX_SUBSTEPS).contains(&self.substeps) {
            return Err(Error::invalid(
                "replay.substeps",
                self.substeps,
                format!("must be in 1 to {MAX_SUBSTEPS}"),
            ));
        }
        Ok(())
    }

    /// Refuses a replay of `duration` seconds that would take more than [`MAX_REPLAY_STEPS`]
    /// engine substeps.
    fn check_work(&self, duration: f64, intervals: usize) -> Result<()> {
        let steps = (duration / self.step).ceil() + intervals as f64;
        let work = steps * self.substeps as f64;
        if !within(work, MAX_REPLAY_STEPS) {
            return Err(Error::invalid(
                "replay.step",
                self.step,
                format!(
                    "a replay of {duration:.6} s in steps of {:e} s with {} substeps would take about {work:.3e} engine substeps, over the cap of {MAX_REPLAY_STEPS:e}; use a longer step or fewer substeps",
                    self.step, self.substeps
                ),
            ));
        }
        Ok(())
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
    /// Hand position of the open-loop replay, from rapier's link poses (m).
    pub hand_replay: [f64; 2],
}

/// The verdict of the rapier replay on a plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplayReport {
    /// Worst |tau_engine - tau_plan| per joint, as a fraction of the joint's smaller limit
    /// magnitude.
    pub torque_difference: Vec<f64>,
    /// Worst |tau_engine| / limit per joint (on the side of the limit the torque is on).
    pub engine_torque_ratio: Vec<f64>,
    /// Allowed excess of the engine's torque ratios over 1 (the certificate's tolerance).
    pub tolerance: f64,
    /// True when every engine torque ratio is at most 1 + tolerance.
    pub within_limits: bool,
    /// Worst |q_replay - q_plan| per joint over the open-loop replay (rad).
    pub joint_drift: Vec<f64>,
    /// Worst distance of the replayed hand from the planned hand at the same time (m).
    pub hand_drift: f64,
    /// Worst distance of the replayed hand from the path (m).
    pub path_drift: f64,
    /// Time of the worst hand drift (s).
    pub worst_drift_t: f64,
    /// Pipeline steps taken by the forward replay.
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
    /// True when the engine's torques agree with the plan's within [`TORQUE_AGREEMENT`] of each
    /// limit, stay within the limits, and the open-loop hand stays within [`HAND_DRIFT_LIMIT`] of
    /// the planned hand.
    pub fn ok(&self) -> bool {
        self.failures().is_empty()
    }

    /// The open-loop hand drift with the engine's first-order integration error taken out
    /// ([`plan_drift`]): the finest run's drift unless the runs converge at that rate.
    pub fn hand_drift_at_step_zero(&self) -> f64 {
        let runs: Vec<f64> = self.drift_by_step.iter().map(|r| r[1]).collect();
        plan_drift(&runs).min(self.hand_drift)
    }

    /// [`ReplayReport::hand_drift_at_step_zero`] for joint `i`.
    pub fn joint_drift_at_step_zero(&self, i: usize) -> f64 {
        let runs: Vec<f64> = self
            .joint_drift_by_step
            .iter()
            .filter_map(|r| r.get(i).copied())
            .collect();
        self.joint_drift
            .get(i)
            .map_or(f64::NAN, |d| plan_drift(&runs).min(*d))
    }

    /// True when the open-loop hand drift is within [`HAND_DRIFT_LIMIT`], at the finest step
    /// run or once the engine's first-order integration error is taken out.
    pub fn hand_drift_ok(&self) -> bool {
        within(self.hand_drift_at_step_zero(), HAND_DRIFT_LIMIT)
    }

    /// [`ReplayReport::hand_drift_ok`] for joint `i`'s drift and [`JOINT_DRIFT_LIMIT`].
    pub fn joint_drift_ok(&self, i: usize) -> bool {
        within(self.joint_drift_at_step_zero(i), JOINT_DRIFT_LIMIT)
    }

    /// Why [`ReplayReport::ok`] is false; empty when it is true.
    pub fn failures(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (i, d) in self.torque_difference.iter().enumerate() {
            if !within(*d, TORQUE_AGREEMENT) {
                out.push(format!(
                    "joint {}: the engine's torque differs from the plan's by {:.3} % of its limit (allowed {:.1} %)",
                    i + 1,
                    100.0 * d,
                    100.0 * TORQUE_AGREEMENT
                ));
            }
        }
        if !self.within_limits {
            for (i, r) in self.engine_torque_ratio.iter().enumerate() {
                if !within(*r, 1.0 + self.tolerance) {
                    out.push(format!(
                        "joint {}: the engine needs {:.4} of the torque limit (allowed {:.4})",
                        i + 1,
                        r,
                        1.0 + self.tolerance
                    ));
                }
            }
        }
        for (i, d) in self.joint_drift.iter().enumerate() {
            if !self.joint_drift_ok(i) {
                out.push(format!(
                    "joint {}: the open-loop angle drifts {:.3e} rad from the plan (allowed {:.1e} rad)",
                    i + 1,
                    d,
                    JOINT_DRIFT_LIMIT
                ));
            }
        }
        if !self.hand_drift_ok() {
            out.push(format!(
                "the open-loop hand drifts {:.3e} m from the plan at t = {:.6} s (allowed {:.1e} m)",
                self.hand_drift, self.worst_drift_t, HAND_DRIFT_LIMIT
            ));
        }
        out
    }

    /// The per-sample series as CSV: `t,tau_engine1..n,q_replay1..n,hand_x,hand_y`.
    pub fn to_csv_string(&self) -> String {
        let rows = self
            .series
            .iter()
            .map(|r| (r.t, &r.tau_engine[..], &r.q_replay[..], &r.hand_replay[..]));
        replay_csv(self.torque_difference.len(), &["hand_x", "hand_y"], rows)
    }
}

/// The joint torques rapier's multibody of `arm` needs for every sample's planned (q, qd, qdd):
/// the torques the plan asks of an arm whose parameters are `arm`'s (e.g. a corner of a
/// model-error box).
pub fn engine_torques(samples: &[Sample], arm: &Arm, settings: &ReplaySettings) -> Result<Vec<Vec<f64>>> {
    settings.validate()?;
    arm.validate("arm")?;
    crate::motion::plan_file::check_samples(samples, arm.dof())?;
    let mut engine = EngineArm::new(arm)?;
    samples
        .iter()
        .map(|s| engine.inverse_dynamics(&s.q, &s.qd, &s.qdd, settings.probe_step))
        .collect()
}

/// Replays `plan` in rapier2d with the arm of its scenario.
pub fn replay(plan: &Plan, settings: &ReplaySettings) -> Result<ReplayReport> {
    replay_with_arm(plan, plan.scenario.planar_arm("a rapier2d replay")?, settings)
}

/// Replays `plan` in rapier2d with another arm model (same number of links), e.g. to show that a
/// wrong model is caught.
pub fn replay_with_arm(plan: &Plan, arm: &Arm, settings: &ReplaySettings) -> Result<ReplayReport> {
    settings.validate()?;
    arm.validate("arm")?;
    let samples = &plan.samples;
    let n = arm.dof();
    if samples.len() < 2 {
        return Err(Error::invalid(
            "samples",
            samples.len(),
            "a replay needs at least 2 samples",
        ));
    }
    if plan.scenario.arm.planar().map_or(0, Arm::dof) != n {
        return Err(Error::invalid(
            "arm.links",
            n,
            format!(
                "the replayed arm must have as many links as the plan's ({})",
                plan.scenario.arm.planar().map_or(0, Arm::dof)
            ),
        ));
    }
    crate::motion::plan_file::check_samples(samples, n)?;
    settings.check_work(samples[samples.len() - 1].t - samples[0].t, samples.len())?;
    let path = plan.scenario.build_path()?;

    let mut engine = EngineArm::new(arm)?;
    let mut torque_difference = vec![0.0; n];
    let mut engine_torque_ratio = vec![0.0; n];
    let mut tau_engine = Vec::with_capacity(samples.len());
    for sample in samples {
        let tau = engine.inverse_dynamics(&sample.q, &sample.qd, &sample.qdd, settings.probe_step)?;
        for (i, link) in arm.links.iter().enumerate() {
            let scale = link.torque_max.min(-link.torque_min);
            let d = (tau[i] - sample.tau[i]).abs() / scale;
            torque_difference[i] = worse(torque_difference[i], d);
            engine_torque_ratio[i] = worse(engine_torque_ratio[i], link.torque_ratio(tau[i]));
        }
        tau_engine.push(tau);
    }
    let tolerance = plan.scenario.planner.certificate.tolerance;
    let within_limits = engine_torque_ratio.iter().all(|r| *r <= 1.0 + tolerance);

    // The open-loop drift is the engine's integration error (first order in its step) plus
    // anything wrong in the plan, which no step removes. When it exceeds its limit the replay is
    // repeated with steps DRIFT_REFINEMENT times shorter, up to DRIFT_REFINEMENTS times: a light
    // link (a nozzle) needs finer steps than the engine's default, a wrong plan fails at all.
    // A light link (a nozzle) needs finer steps than the engine's default, a wrong plan fails
    // at all ([`refine_open_loop`]).
    let duration = samples[samples.len() - 1].t - samples[0].t;
    let mut joint_drift_by_step = Vec::new();
    let refined = refine_open_loop(
        settings.step,
        |step| {
            ReplaySettings { step, ..*settings }
                .check_work(duration, samples.len())
                .is_ok()
        },
        |step| {
            let forward = engine.forward_replay(samples, &ReplaySettings { step, ..*settings })?;
            let drift = open_loop_drift(samples, &forward.states, &path, n);
            joint_drift_by_step.push(drift.joints.clone());
            let settled = within(drift.hand, HAND_DRIFT_LIMIT)
                && drift.joints.iter().all(|d| within(*d, JOINT_DRIFT_LIMIT));
            let hand = drift.hand;
            Ok(((forward, drift), hand, settled))
        },
    )?;
    let ((forward, drift), step, drift_by_step) = refined;
    let used = ReplaySettings { step, ..*settings };
    let series = samples
        .iter()
        .zip(forward.states)
        .zip(tau_engine)
        .map(|((sample, (q, hand)), tau)| ReplaySample {
            t: sample.t,
            tau_engine: tau,
            q_replay: q,
            hand_replay: hand,
        })
        .collect();
    Ok(ReplayReport {
        torque_difference,
        engine_torque_ratio,
        tolerance,
        within_limits,
        joint_drift: drift.joints,
        hand_drift: drift.hand,
        path_drift: drift.path,
        worst_drift_t: drift.worst_t,
        steps: forward.steps,
        settings: used,
        drift_by_step,
        joint_drift_by_step,
        series,
    })
}

/// The part of an open-loop drift that no shorter step removes, from the drifts of the runs
/// with steps DRIFT_REFINEMENT times shorter each: rapier's integration error is first order in
/// its step, d(h) = d0 + c h, so the last two runs give d0 = (r d(h / r) - d(h)) / (r - 1). Only
/// when the last refinement shrank the drift by at least half of the first-order factor r
/// (otherwise the drift is not the engine's error and the finest run's drift stands). A joint
/// that carries no torque, such as a hand held at an angle on a circle, drifts slowly and
/// converges at the expected rate.
fn plan_drift(runs: &[f64]) -> f64 {
    match runs {
        [.., coarse, fine] if *fine <= coarse / (0.5 * DRIFT_REFINEMENT) => {
            ((DRIFT_REFINEMENT * fine - coarse) / (DRIFT_REFINEMENT - 1.0)).max(0.0)
        }
        [.., fine] => *fine,
        [] => f64::INFINITY,
    }
}

/// How far an open-loop replay strays from the plan.
struct Drift {
    joints: Vec<f64>,
    hand: f64,
    path: f64,
    worst_t: f64,
}

fn open_loop_drift(samples: &[Sample], states: &[(Vec<f64>, [f64; 2])], path: &Path, n: usize) -> Drift {
    let mut drift = Drift {
        joints: vec![0.0; n],
        hand: 0.0,
        path: 0.0,
        worst_t: samples[0].t,
    };
    for (sample, (q, hand)) in samples.iter().zip(states) {
        for ((worst, qi), planned) in drift.joints.iter_mut().zip(q).zip(&sample.q) {
            *worst = worse(*worst, (qi - planned).abs());
        }
        let d = ((hand[0] - sample.x).powi(2) + (hand[1] - sample.y).powi(2)).sqrt();
        if !within(d, drift.hand) {
            drift.hand = if d.is_finite() { d } else { f64::INFINITY };
            drift.worst_t = sample.t;
        }
        drift.path = worse(drift.path, distance_to_path(path, sample.s, *hand));
    }
    drift
}

/// Distance from `point` to the path, by Newton's method on the foot of the perpendicular,
/// started from the planned arc length `s`.
fn distance_to_path(path: &Path, s: f64, point: [f64; 2]) -> f64 {
    let p = Vector2::new(point[0], point[1]);
    let mut s = s;
    for _ in 0..8 {
        let f = path.at(s);
        let r = f.position - p;
        let slope = 1.0 + r.dot(&f.curvature);
        if slope <= 0.0 {
            break;
        }
        let next = (s - r.dot(&f.tangent) / slope).clamp(0.0, path.length());
        let done = (next - s).abs() < 1e-15;
        s = next;
        if done {
            break;
        }
    }
    let d = (path.at(s).position - p).norm();
    if d.is_finite() { d } else { f64::INFINITY }
}

/// The open-loop trajectory: joint angles and hand at every plan sample.
struct ForwardReplay {
    states: Vec<(Vec<f64>, [f64; 2])>,
    steps: usize,
}

/// The arm as a rapier2d multibody: a fixed base body and one dynamic body per link, chained by
/// revolute multibody joints. Each body's frame has its origin on the link's joint and x along
/// the link.
pub(crate) struct EngineArm {
    world: PhysicsWorld,
    /// Base first, then the links.
    bodies: Vec<RigidBodyHandle>,
    /// The joint of the last link (it names the multibody).
    handle: MultibodyJointHandle,
    lengths: Vec<f64>,
}

impl EngineArm {
    pub(crate) fn new(arm: &Arm) -> Result<EngineArm> {
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, -arm.gravity);
        let mut bodies = vec![world.insert_body(RigidBodyBuilder::fixed())];
        let mut handle = None;
        let mut anchor = 0.0;
        for link in &arm.links {
            let body = world.insert_body(
                RigidBodyBuilder::dynamic()
                    .additional_mass_properties(MassProperties::new(
                        Vector::new(link.com, 0.0),
                        link.mass,
                        link.inertia,
                    ))
                    .can_sleep(false),
            );
            let joint = RevoluteJointBuilder::new()
                .local_anchor1(Vector::new(anchor, 0.0))
                .local_anchor2(Vector::new(0.0, 0.0))
                .contacts_enabled(false);
            let parent = bodies[bodies.len() - 1];
            handle = world.insert_multibody_joint(parent, body, joint);
            if handle.is_none() {
                return Err(Error::Unsupported {
                    what: "rapier refused a joint of the arm's chain".to_string(),
                });
            }
            bodies.push(body);
            anchor = link.length;
        }
        let handle = handle.ok_or_else(|| Error::invalid("arm.links", 0, "the arm has no link"))?;
        let mut engine = EngineArm {
            world,
            bodies,
            handle,
            lengths: arm.links.iter().map(|l| l.length).collect(),
        };
        let world = &mut engine.world;
        let multibody = world
            .multibody_joints
            .get_mut(engine.handle)
            .map(|(mb, _)| mb)
            .ok_or_else(lost_multibody)?;
        // The root becomes a fixed (0-DOF) joint once rapier sees that its body is fixed.
        multibody.forward_kinematics(&world.bodies, true);
        if multibody.ndofs() != arm.dof() {
            return Err(Error::Unsupported {
                what: format!(
                    "rapier built a multibody with {} degrees of freedom for a {}-link arm",
                    multibody.ndofs(),
                    arm.dof()
                ),
            });
        }
        // rapier damps every angular multibody DOF by 0.1 N m s/rad by default.
        multibody.damping_mut().fill(0.0);
        Ok(engine)
    }

    fn multibody(&mut self) -> Result<&mut rapier2d_f64::prelude::Multibody> {
        self.world
            .multibody_joints
            .get_mut(self.handle)
            .map(|(mb, _)| mb)
            .ok_or_else(lost_multibody)
    }

    /// Puts the multibody in the state (q, qd) and updates the link bodies.
    pub(crate) fn set_state(&mut self, q: &[f64], qd: &[f64]) -> Result<()> {
        let current = self.joint_angles()?;
        let displacement: Vec<f64> = q.iter().zip(&current).map(|(a, b)| a - b).collect();
        let world = &mut self.world;
        let multibody = world
            .multibody_joints
            .get_mut(self.handle)
            .map(|(mb, _)| mb)
            .ok_or_else(lost_multibody)?;
        multibody.apply_displacements(&displacement);
        multibody.generalized_velocity_mut().copy_from_slice(qd);
        multibody.forward_kinematics(&world.bodies, false);
        multibody.update_rigid_bodies(&mut world.bodies, true);
        Ok(())
    }

    /// Joint torques as equal and opposite torques on the two bodies each joint connects.
    pub(crate) fn set_torques(&mut self, tau: &[f64]) {
        for (k, &body) in self.bodies.iter().enumerate() {
            // Body k is driven by joint k (1-based) and reacts to joint k + 1.
            let own = if k >= 1 { tau[k - 1] } else { 0.0 };
            let reaction = tau.get(k).copied().unwrap_or(0.0);
            if let Some(rb) = self.world.bodies.get_mut(body) {
                rb.reset_torques(false);
                rb.add_torque(own - reaction, false);
            }
        }
    }

    pub(crate) fn step(&mut self, dt: f64, substeps: usize) {
        self.world.integration_parameters.dt = dt;
        self.world.integration_parameters.num_solver_iterations = substeps;
        self.world.step();
    }

    pub(crate) fn joint_angles(&mut self) -> Result<Vec<f64>> {
        let multibody = self.multibody()?;
        // Link 0 is the fixed base; a revolute joint's angle is its third spatial coordinate.
        Ok(multibody
            .links()
            .skip(1)
            .map(|link| link.joint().coords()[2])
            .collect())
    }

    /// The joint rates.
    pub(crate) fn joint_rates(&mut self) -> Result<Vec<f64>> {
        Ok(self.multibody()?.generalized_velocity().iter().copied().collect())
    }

    /// The hand: the tip of the last link, from rapier's own link pose.
    pub(crate) fn hand(&mut self) -> Result<[f64; 2]> {
        let tip = self.lengths[self.lengths.len() - 1];
        let multibody = self.multibody()?;
        let last = multibody.num_links() - 1;
        let link = multibody.link(last).ok_or_else(|| Error::Unsupported {
            what: "rapier lost the arm's last link".to_string(),
        })?;
        let p = link.local_to_world().transform_point(Vector::new(tip, 0.0));
        Ok([p.x, p.y])
    }

    /// The joint torques rapier needs for accelerations `qdd` at (q, qd).
    pub(crate) fn inverse_dynamics(
        &mut self,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        dt: f64,
    ) -> Result<Vec<f64>> {
        engine_inverse_dynamics(self, q, qd, qdd, dt)
    }

    /// Drives the multibody open loop with the plan's torques from its first state.
    fn forward_replay(&mut self, samples: &[Sample], settings: &ReplaySettings) -> Result<ForwardReplay> {
        let (states, steps) = drive_open_loop(self, samples, settings.step, settings.substeps, |e| {
            Ok((e.joint_angles()?, e.hand()?))
        })?;
        Ok(ForwardReplay { states, steps })
    }
}

impl Engine for EngineArm {
    fn put_state(&mut self, q: &[f64], qd: &[f64]) -> Result<()> {
        self.set_state(q, qd)
    }
    fn put_torques(&mut self, tau: &[f64]) {
        self.set_torques(tau);
    }
    fn advance(&mut self, dt: f64, substeps: usize) {
        self.step(dt, substeps);
    }
    fn chain_accelerations(&mut self) -> Result<DVector<f64>> {
        Ok(self.multibody()?.generalized_acceleration().into_owned())
    }
}

planned_row!(Sample);

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use crate::planar::dynamics::{gravity_torques, inverse_dynamics};
    use crate::planar::kinematics::Elbow;
    use crate::planner::{NoProgress, PlannerKind, plan};
    use crate::scenario::{ElbowChoice, Scenario};
    use std::sync::OnceLock;

    /// Coarser than the default so the tests stay fast in debug builds; the drift this leaves is
    /// rapier's first-order integration error, still well inside the 0.1 mm budget.
    fn test_settings() -> ReplaySettings {
        ReplaySettings {
            step: 1e-5,
            substeps: 1,
            ..ReplaySettings::default()
        }
    }

    /// The fixed-orientation baseline on a coarser orientation grid (fast in debug builds).
    fn fixed_plan() -> Plan {
        let mut scenario = Scenario::paper();
        scenario.planner.baseline.eta_count = 36;
        plan(&scenario, PlannerKind::Fixed, &NoProgress).unwrap()
    }

    /// One fixed-orientation plan in the horizontal plane, shared by the tests.
    fn horizontal_plan() -> &'static Plan {
        static PLAN: OnceLock<Plan> = OnceLock::new();
        PLAN.get_or_init(fixed_plan)
    }

    /// The paper planner on a coarse search grid: its plans have the same structure (pieces of
    /// constant Ra, torques on the limits) as the default's, and it runs in a few seconds.
    fn paper_plan() -> Plan {
        let mut scenario = Scenario::paper();
        scenario.planner.elbow = ElbowChoice::Positive;
        let paper = &mut scenario.planner.paper;
        paper.speed_start = 0.9;
        paper.speed_step = 0.2;
        paper.speed_resolution = 0.1;
        paper.eta_count = 12;
        paper.rv_count = 7;
        paper.densify_levels = 1;
        plan(&scenario, PlannerKind::Paper, &NoProgress).unwrap()
    }

    fn summary(report: &ReplayReport) -> String {
        format!(
            "torque difference {:?}, engine ratio {:?}, joint drift {:?}, hand drift {:.3e} m, path drift {:.3e} m",
            report.torque_difference,
            report.engine_torque_ratio,
            report.joint_drift,
            report.hand_drift,
            report.path_drift
        )
    }

    /// What an engine that agrees with our dynamics must show.
    fn assert_agrees(plan: &Plan, report: &ReplayReport) {
        assert!(report.ok(), "{:?}; {}", report.failures(), summary(report));
        // The probes are exact up to the probe step's O(dt) Coriolis term: far below 1 %.
        for d in &report.torque_difference {
            assert!(*d < 1e-6, "{}", summary(report));
        }
        // The engine's torques are within limits where the certificate says the plan's are.
        for (r, c) in report
            .engine_torque_ratio
            .iter()
            .zip(&plan.certificate.max_torque_ratio)
        {
            assert!((r - c).abs() < 1e-3, "{}", summary(report));
        }
        assert_eq!(report.series.len(), plan.samples.len());
    }

    #[test]
    fn engine_holds_the_arm_at_rest_with_our_gravity_torques() {
        let mut arm = Arm::paper();
        arm.gravity = 9.81;
        let mut engine = EngineArm::new(&arm).unwrap();
        for q in [[0.3, -0.7, 1.1], [-1.2, 2.0, -0.4], [0.0, 0.0, 0.0]] {
            let tau = engine.inverse_dynamics(&q, &[0.0; 3], &[0.0; 3], 1e-9).unwrap();
            let ours = gravity_torques(&arm, &q);
            for i in 0..3 {
                assert!(
                    (tau[i] - ours[i]).abs() < 1e-9 * (1.0 + ours[i].abs()),
                    "q = {q:?}, joint {}: rapier {} vs ours {}",
                    i + 1,
                    tau[i],
                    ours[i]
                );
            }
        }
    }

    #[test]
    fn engine_agrees_with_a_fixed_orientation_plan() {
        let plan = horizontal_plan();
        let report = replay(plan, &test_settings()).unwrap();
        assert_agrees(plan, &report);
    }

    #[test]
    fn engine_agrees_with_a_motion_in_a_vertical_plane() {
        // The horizontal plan's motion with the torques it needs under gravity (planning in a
        // vertical plane bisects on the speed, too slow for a debug test).
        let mut plan = horizontal_plan().clone();
        plan.scenario.arm.planar_mut().expect("a planar arm").gravity = 9.81;
        for s in &mut plan.samples {
            inverse_dynamics(
                plan.scenario.arm.planar().expect("a planar arm"),
                &s.q,
                &s.qd,
                &s.qdd,
                &mut s.tau,
            );
        }
        let report = replay(&plan, &test_settings()).unwrap();
        for d in &report.torque_difference {
            assert!(*d < 1e-6, "{}", summary(&report));
        }
        assert!(report.hand_drift < HAND_DRIFT_LIMIT, "{}", summary(&report));
    }

    #[test]
    fn engine_agrees_with_a_paper_planner_plan() {
        let plan = paper_plan();
        assert_eq!(plan.elbow, Elbow::Positive);
        let report = replay(&plan, &test_settings()).unwrap();
        assert_agrees(&plan, &report);
    }

    #[test]
    fn replay_rejects_torques_five_percent_too_high() {
        let mut plan = horizontal_plan().clone();
        for s in &mut plan.samples {
            for t in &mut s.tau {
                *t *= 1.05;
            }
        }
        let report = replay(&plan, &test_settings()).unwrap();
        eprintln!("torques x 1.05: {}", summary(&report));
        assert!(!report.ok());
        // The worst joint runs at its limit, so its disagreement is about 5 % of the limit.
        let worst = report.torque_difference.iter().fold(0.0, |a: f64, b| a.max(*b));
        assert!(worst > 0.04, "{}", summary(&report));
        assert!(report.hand_drift > HAND_DRIFT_LIMIT, "{}", summary(&report));
    }

    #[test]
    fn replay_rejects_a_wrong_link_mass() {
        let plan = horizontal_plan();
        let mut arm = plan.scenario.arm.planar().expect("a planar arm").clone();
        arm.links[2].mass *= 1.05;
        let report = replay_with_arm(plan, &arm, &test_settings()).unwrap();
        eprintln!("link 3 mass x 1.05: {}", summary(&report));
        assert!(!report.ok());
        assert!(
            report.torque_difference[2] > TORQUE_AGREEMENT,
            "{}",
            summary(&report)
        );
    }

    #[test]
    fn only_a_drift_that_shrinks_at_the_first_order_rate_is_put_down_to_the_engine() {
        // The held-angle example's torque-free hand link: 5x shorter steps, 6.9x and 5.2x less.
        let converging = [6.44e-2, 9.37e-3, 1.81e-3];
        assert!(plan_drift(&converging) < 1e-4, "{}", plan_drift(&converging));
        // A wrong plan drifts whatever the step: its finest drift stands.
        assert_eq!(plan_drift(&[2.0e-3, 1.9e-3]), 1.9e-3);
        assert_eq!(plan_drift(&[5.0e-3, 2.1e-3]), 2.1e-3);
        // One run (or none) cannot show convergence.
        assert_eq!(plan_drift(&[3.0e-3]), 3.0e-3);
        assert!(plan_drift(&[]).is_infinite());
    }

    #[test]
    fn replay_refuses_malformed_plans() {
        let plan = horizontal_plan();
        let mut short = plan.clone();
        short.samples.truncate(1);
        assert!(matches!(
            replay(&short, &test_settings()),
            Err(Error::InvalidParameter { field, .. }) if field == "samples"
        ));
        let mut ragged = plan.clone();
        ragged.samples[3].qd.pop();
        assert!(matches!(
            replay(&ragged, &test_settings()),
            Err(Error::InvalidParameter { field, .. }) if field == "samples[3].qd"
        ));
        let mut two_links = plan.scenario.arm.planar().expect("a planar arm").clone();
        two_links.links.pop();
        assert!(matches!(
            replay_with_arm(plan, &two_links, &test_settings()),
            Err(Error::InvalidParameter { field, .. }) if field == "arm.links"
        ));
        let bad = ReplaySettings {
            substeps: 0,
            ..ReplaySettings::default()
        };
        assert!(replay(plan, &bad).is_err());
    }
}
