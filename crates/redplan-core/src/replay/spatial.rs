//! An independent check of a spatial arm's plan in rapier3d-f64 (docs/design.md sect. 6 and 8,
//! docs/spatial.md "Replay"): the arm is rebuilt from the same URDF as a reduced-coordinates
//! multibody and rapier's dynamics, which share no code with ours, judge the plan twice, as the
//! rapier2d replay does for planar arms ([`super::planar`]).
//!
//! 1. **Engine inverse dynamics.** At every sample the multibody is put in the planned (q, qd) and
//!    stepped once with zero torque and once with a unit torque on each joint. rapier's
//!    generalized accelerations are linear in the joint torques, `qdd = a0 + B tau` (B = M^-1,
//!    a0 = -M^-1 bias), so the torques it needs for the planned qdd solve `B tau = qdd - a0`.
//! 2. **Open-loop forward replay.** From the first planned state the plan's torques alone drive
//!    the multibody; the tool frame (from rapier's link poses) is compared with the tool frame at
//!    the planned q (rapier's own forward kinematics) at every sample.
//!
//! **The multibody.** rapier3d-urdf builds multibodies only in single precision (it depends on
//! rapier3d, not rapier3d-f64), too coarse for an agreement to 1e-6 of the limits, so the model is
//! built here in rapier3d-f64 the way rapier3d-urdf builds it: one rigid body per URDF link below
//! the base link (placed at the parent's pose times the joint origin), the link's `<inertial>` as
//! its mass properties, every joint a multibody joint whose frame is the joint origin times the
//! rotation taking x to the joint axis ([`GenericJoint::complete_ang_frame`]). Unlike our loader,
//! fixed joints stay joints between separate bodies (nothing is lumped), so both models must give
//! the same dynamics. Where this builder departs from rapier3d-urdf (as read in its repository):
//! the inertial's rotation (rpy) is applied to the inertia tensor (rapier3d-urdf uses only the
//! inertial origin's translation), origins are composed with nalgebra as URDF defines rpy
//! (R = Rz(yaw) Ry(pitch) Rx(roll)) rather than through glam's Euler angles, the principal axes
//! come from nalgebra's eigensolver (see `mass_properties` below), joints off the chain are
//! locked (fixed joints at the chain spec's `locked` positions, as our loader locks them), and the
//! chain's revolute joints get no position limits (a plan within the limits never touches them;
//! a limit constraint would only add solver noise). The multibody's damping and friction are
//! zeroed (rapier damps every angular DOF by default); gravity is the plan's. Joint torques are
//! applied as equal and opposite torques about the joint axis on the two bodies a joint connects.

use std::collections::HashMap;

use nalgebra::{DVector, Isometry3, Translation3, UnitQuaternion, Vector3};
use rapier3d_f64::prelude::{
    GenericJoint, GenericJointBuilder, JointAxesMask, MassProperties, MultibodyJointHandle, PhysicsWorld,
    Pose, RigidBodyBuilder, RigidBodyHandle, Rotation, Vector,
};
use serde::{Deserialize, Serialize};

use super::engine::{
    Engine, PlannedRow, drive_open_loop, engine_inverse_dynamics, lost_multibody, planned_row,
    refine_open_loop, replay_csv, within, worse,
};
use crate::error::{Error, Result};
use crate::spatial::urdf::urdf_transform;
use crate::spatial::{ChainSpec, SpatialArm, UrdfSource};

/// Largest torque disagreement accepted, as a fraction of the joint's limit.
pub const TORQUE_AGREEMENT: f64 = 1e-6;
/// Largest tool drift accepted in the open-loop replay (m): 0.1 mm.
pub const TOOL_DRIFT_LIMIT: f64 = 1e-4;
/// Most engine substeps one replay may take.
pub const MAX_REPLAY_STEPS: f64 = 1e7;

/// One planned sample, joints in chain order (base to tool).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpatialSample {
    /// Time (s).
    pub t: f64,
    /// Joint angles (rad).
    pub q: Vec<f64>,
    /// Joint rates (rad/s).
    pub qd: Vec<f64>,
    /// Joint accelerations (rad/s^2).
    pub qdd: Vec<f64>,
    /// The plan's joint torques (N m).
    pub tau: Vec<f64>,
}

impl From<&crate::Sample> for SpatialSample {
    /// A written plan sample's time, joint values and torques.
    fn from(s: &crate::Sample) -> Self {
        SpatialSample {
            t: s.t,
            q: s.q.clone(),
            qd: s.qd.clone(),
            qdd: s.qdd.clone(),
            tau: s.tau.clone(),
        }
    }
}

/// How finely rapier integrates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SpatialReplaySettings {
    /// Longest pipeline step of the forward replay (s).
    pub step: f64,
    /// rapier solver iterations per pipeline step.
    pub substeps: usize,
    /// Step of the inverse-dynamics probes (s): rapier treats the Coriolis terms
    /// semi-implicitly, which adds O(dt) to its accelerations; a tiny probe step makes them the
    /// exact ones.
    pub probe_step: f64,
}

impl Default for SpatialReplaySettings {
    fn default() -> Self {
        SpatialReplaySettings {
            step: 1e-4,
            substeps: 4,
            probe_step: 1e-9,
        }
    }
}

impl SpatialReplaySettings {
    /// Refuses steps and substeps outside their ranges.
    pub fn validate(&self) -> Result<()> {
        for (field, value, min, max) in [
            ("replay.step", self.step, 1e-7, 1e-2),
            ("replay.probe_step", self.probe_step, 1e-12, 1e-3),
        ] {
            if !(value.is_finite() && min <= value && value <= max) {
                return Err(Error::invalid(
                    field,
                    format!("{value:e}"),
                    format!("must be in {min:e} to {max:e} s"),
                ));
            }
        }
        if !(1..=1000).contains(&self.substeps) {
            return Err(Error::invalid(
                "replay.substeps",
                self.substeps,
                "must be in 1 to 1000",
            ));
        }
        Ok(())
    }
}

/// The verdict of the rapier3d replay on a spatial plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpatialReplayReport {
    /// The chain's joints, base to tool.
    pub joint_names: Vec<String>,
    /// Worst |tau_engine - tau_plan| per joint, as a fraction of the joint's effort limit.
    pub torque_difference: Vec<f64>,
    /// Worst |tau_engine| / effort per joint.
    pub engine_torque_ratio: Vec<f64>,
    /// The largest of `engine_torque_ratio`.
    pub worst_engine_ratio: f64,
    /// Worst |q_replay - q_plan| per joint over the open-loop replay (rad).
    pub joint_drift: Vec<f64>,
    /// Worst distance of the replayed tool point from the planned one (m).
    pub tool_drift: f64,
    /// Worst angle between the replayed and the planned tool frames (rad).
    pub tool_rotation_drift: f64,
    /// Time of the worst tool drift (s).
    pub worst_drift_t: f64,
    /// Pipeline steps of the forward replay.
    pub steps: usize,
    /// The integration settings of the replay reported (the step may be shorter than asked: see
    /// `drift_by_step`).
    pub settings: SpatialReplaySettings,
    /// (step, tool drift) of every open-loop replay run, the asked step first: when the drift
    /// exceeds its limit the replay is repeated with shorter steps, and a drift that shrinks
    /// with the step is the engine's integration error, not the plan's.
    pub drift_by_step: Vec<[f64; 2]>,
    /// The torques rapier needs at every sample (N m).
    pub tau_engine: Vec<Vec<f64>>,
    /// The joint angles of the open-loop replay reported at every sample (rad).
    #[serde(default)]
    pub q_replay: Vec<Vec<f64>>,
    /// The tool point of the open-loop replay reported at every sample, from rapier's link poses
    /// (m, base frame).
    #[serde(default)]
    pub tool_replay: Vec<[f64; 3]>,
    /// Time of every sample (s).
    #[serde(default)]
    pub t: Vec<f64>,
}

impl SpatialReplayReport {
    /// True when the engine's torques agree with the plan's within [`TORQUE_AGREEMENT`] of each
    /// limit and the open-loop tool stays within [`TOOL_DRIFT_LIMIT`] of the plan.
    pub fn ok(&self) -> bool {
        self.failures().is_empty()
    }

    /// Why [`SpatialReplayReport::ok`] is false; empty when it is true.
    pub fn failures(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (name, d) in self.joint_names.iter().zip(&self.torque_difference) {
            if !within(*d, TORQUE_AGREEMENT) {
                out.push(format!(
                    "joint '{name}': the engine's torque differs from the plan's by {d:.3e} of its limit (allowed {TORQUE_AGREEMENT:.0e})"
                ));
            }
        }
        if !within(self.tool_drift, TOOL_DRIFT_LIMIT) {
            out.push(format!(
                "the open-loop tool drifts {:.3e} m from the plan at t = {:.6} s (allowed {TOOL_DRIFT_LIMIT:.0e} m)",
                self.tool_drift, self.worst_drift_t
            ));
        }
        out
    }

    /// The per-sample series as CSV, as the planar replay's:
    /// `t,tau_engine1..n,q_replay1..n,tool_x,tool_y,tool_z`.
    pub fn to_csv_string(&self) -> String {
        let rows = self
            .t
            .iter()
            .zip(&self.tau_engine)
            .zip(self.q_replay.iter().zip(&self.tool_replay))
            .map(|((t, tau), (q, tool))| (*t, &tau[..], &q[..], &tool[..]));
        replay_csv(self.joint_names.len(), &["tool_x", "tool_y", "tool_z"], rows)
    }
}

/// Replays `samples` of the chain `spec` of the URDF in rapier3d-f64 with gravity `gravity`
/// (base frame, m/s^2).
pub fn replay_spatial(
    urdf: &UrdfSource,
    spec: &ChainSpec,
    gravity: [f64; 3],
    samples: &[SpatialSample],
    settings: &SpatialReplaySettings,
) -> Result<SpatialReplayReport> {
    settings.validate()?;
    if let Some(g) = gravity.iter().find(|g| !g.is_finite()) {
        return Err(Error::invalid("gravity", g, "must be finite numbers"));
    }
    let (text, name) = urdf.load()?;
    // Our loader validates the chain (and names what is wrong); only the joint names and limits
    // are taken from it, the dynamics come from the URDF through rapier.
    let arm = SpatialArm::from_urdf_str(&text, &name, spec)?;
    let n = arm.dof();
    check_samples(samples, n)?;
    let duration = samples[samples.len() - 1].t - samples[0].t;
    let needed = work(settings, duration, samples.len());
    if !within(needed, MAX_REPLAY_STEPS) {
        return Err(Error::invalid(
            "replay.step",
            settings.step,
            format!(
                "a replay of {duration:.6} s would take about {needed:.3e} engine substeps, over the cap of {MAX_REPLAY_STEPS:e}; use a longer step"
            ),
        ));
    }
    let robot = urdf_rs::read_from_string(&text).map_err(|e| Error::Parse {
        source_name: name.clone(),
        message: format!("not a URDF robot description: {e}"),
    })?;
    let mut engine = EngineArm::new(&robot, &name, &arm, spec, gravity)?;

    let efforts = arm.effort_limits();
    let mut torque_difference = vec![0.0; n];
    let mut engine_torque_ratio = vec![0.0; n];
    let mut tau_engine = Vec::with_capacity(samples.len());
    for sample in samples {
        let tau = engine.inverse_dynamics(&sample.q, &sample.qd, &sample.qdd, settings.probe_step)?;
        for i in 0..n {
            torque_difference[i] = worse(torque_difference[i], (tau[i] - sample.tau[i]).abs() / efforts[i]);
            engine_torque_ratio[i] = worse(engine_torque_ratio[i], tau[i].abs() / efforts[i]);
        }
        tau_engine.push(tau);
    }
    let worst_engine_ratio = engine_torque_ratio.iter().copied().fold(0.0, worse);

    let planned: Vec<Isometry3<f64>> = samples
        .iter()
        .map(|s| engine.tool_pose_at(&s.q))
        .collect::<Result<_>>()?;
    // The open-loop drift, refined with shorter steps while it exceeds its limit
    // ([`refine_open_loop`]); `drift_by_step` shows whether it shrinks.
    let affordable = |step| {
        within(
            work(
                &SpatialReplaySettings { step, ..*settings },
                duration,
                samples.len(),
            ),
            MAX_REPLAY_STEPS,
        )
    };
    let ((drift, replayed), step, drift_by_step) = refine_open_loop(settings.step, affordable, |step| {
        let used = SpatialReplaySettings { step, ..*settings };
        let (replayed, steps) = engine.forward_replay(samples, &used)?;
        let drift = open_loop_drift(samples, &planned, &replayed, steps);
        let tool = drift.tool;
        Ok(((drift, replayed), tool, within(tool, TOOL_DRIFT_LIMIT)))
    })?;
    let used = SpatialReplaySettings { step, ..*settings };
    let (q_replay, tool_replay) = replayed
        .into_iter()
        .map(|(q, tool)| {
            let p = tool.translation.vector;
            (q, [p.x, p.y, p.z])
        })
        .unzip();
    Ok(SpatialReplayReport {
        joint_names: arm.joint_names(),
        torque_difference,
        engine_torque_ratio,
        worst_engine_ratio,
        joint_drift: drift.joints,
        tool_drift: drift.tool,
        tool_rotation_drift: drift.rotation,
        worst_drift_t: drift.worst_t,
        steps: drift.steps,
        settings: used,
        drift_by_step,
        tau_engine,
        q_replay,
        tool_replay,
        t: samples.iter().map(|s| s.t).collect(),
    })
}

/// Engine substeps of a replay of `duration` seconds over `samples` samples.
fn work(settings: &SpatialReplaySettings, duration: f64, samples: usize) -> f64 {
    ((duration / settings.step).ceil() + samples as f64) * settings.substeps as f64
}

/// How far an open-loop replay strays from the plan.
struct Drift {
    joints: Vec<f64>,
    tool: f64,
    rotation: f64,
    worst_t: f64,
    steps: usize,
}

fn open_loop_drift(
    samples: &[SpatialSample],
    planned: &[Isometry3<f64>],
    replayed: &[ReplayedState],
    steps: usize,
) -> Drift {
    let mut drift = Drift {
        joints: vec![0.0; samples[0].q.len()],
        tool: 0.0,
        rotation: 0.0,
        worst_t: samples[0].t,
        steps,
    };
    for ((sample, plan), (q, tool)) in samples.iter().zip(planned).zip(replayed) {
        for ((worst, a), b) in drift.joints.iter_mut().zip(q).zip(&sample.q) {
            *worst = worse(*worst, (a - b).abs());
        }
        let d = (tool.translation.vector - plan.translation.vector).norm();
        if !within(d, drift.tool) {
            drift.tool = if d.is_finite() { d } else { f64::INFINITY };
            drift.worst_t = sample.t;
        }
        drift.rotation = worse(drift.rotation, tool.rotation.angle_to(&plan.rotation));
    }
    drift
}

fn check_samples(samples: &[SpatialSample], n: usize) -> Result<()> {
    if samples.len() < 2 {
        return Err(Error::invalid(
            "samples",
            samples.len(),
            "a replay needs at least 2 samples",
        ));
    }
    for (k, s) in samples.iter().enumerate() {
        for (field, values) in [("q", &s.q), ("qd", &s.qd), ("qdd", &s.qdd), ("tau", &s.tau)] {
            if values.len() != n {
                return Err(Error::invalid(
                    format!("samples[{k}].{field}"),
                    values.len(),
                    format!("must have one value per joint of the chain ({n})"),
                ));
            }
            if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                return Err(Error::invalid(
                    format!("samples[{k}].{field}[{i}]"),
                    values[i],
                    "must be a finite number",
                ));
            }
        }
        if !s.t.is_finite() || (k > 0 && s.t < samples[k - 1].t) {
            return Err(Error::invalid(
                format!("samples[{k}].t"),
                s.t,
                "times must be finite and never decrease",
            ));
        }
    }
    Ok(())
}

/// rapier's mass properties of a body: mass, centre of mass and inertia tensor about it (body
/// frame). The principal axes come from nalgebra's symmetric eigensolver: with rapier's own
/// (`MassProperties::with_inertia_matrix`, glam's solver) the Panda's engine torques differed
/// from our RNEA's by up to 2.9e-6 of the limits, with nalgebra's by 5.5e-11 (the UR5's diagonal
/// tensors agree either way; the Panda's link 3 has two nearly equal principal moments, 0.041479
/// and 0.041501 kg m^2, the likely culprit).
/// `None` for a tensor with a negative principal moment (beyond rounding).
fn mass_properties(mass: f64, com: &Vector3<f64>, tensor: &nalgebra::Matrix3<f64>) -> Option<MassProperties> {
    let eigen = nalgebra::SymmetricEigen::new(*tensor);
    if eigen.eigenvalues.min() < -1e-12 * eigen.eigenvalues.amax() {
        return None;
    }
    let mut axes = eigen.eigenvectors;
    if axes.determinant() < 0.0 {
        axes.column_mut(2).neg_mut();
    }
    let frame = UnitQuaternion::from_matrix(&axes);
    let q = frame.coords;
    let moments = eigen.eigenvalues.map(|m| m.max(0.0));
    Some(MassProperties::with_principal_inertia_frame(
        Vector::new(com.x, com.y, com.z),
        mass,
        Vector::new(moments.x, moments.y, moments.z),
        Rotation::from_xyzw(q.x, q.y, q.z, q.w),
    ))
}

fn to_pose(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    let q = iso.rotation.coords;
    Pose::from_parts(
        Vector::new(t.x, t.y, t.z),
        Rotation::from_xyzw(q.x, q.y, q.z, q.w),
    )
}

fn from_pose(pose: &Pose) -> Isometry3<f64> {
    let (t, r) = (pose.translation, pose.rotation);
    Isometry3::from_parts(
        Translation3::new(t.x, t.y, t.z),
        UnitQuaternion::new_normalize(nalgebra::Quaternion::new(r.w, r.x, r.y, r.z)),
    )
}

/// Joint angles and tool frame of the open-loop replay at one sample.
type ReplayedState = (Vec<f64>, Isometry3<f64>);

/// One chain joint in the engine.
struct EngineJoint {
    /// Index of its degree of freedom in rapier's generalized coordinates.
    dof: usize,
    parent: RigidBodyHandle,
    child: RigidBodyHandle,
    /// Axis in the child body's frame.
    axis: Vector3<f64>,
}

/// The URDF below the base link as a rapier3d-f64 multibody.
struct EngineArm {
    world: PhysicsWorld,
    handle: MultibodyJointHandle,
    joints: Vec<EngineJoint>,
    /// Every body, for resetting torques.
    bodies: Vec<RigidBodyHandle>,
    /// The tool link's body and the tool frame in it.
    tool_body: RigidBodyHandle,
    tool_offset: Isometry3<f64>,
}

impl EngineArm {
    fn new(
        robot: &urdf_rs::Robot,
        source: &str,
        arm: &SpatialArm,
        spec: &ChainSpec,
        gravity: [f64; 3],
    ) -> Result<EngineArm> {
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(gravity[0], gravity[1], gravity[2]);
        let links: HashMap<&str, &urdf_rs::Link> = robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
        let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
        for joint in &robot.joints {
            children
                .entry(joint.parent.link.as_str())
                .or_default()
                .push(joint);
        }
        let chain: Vec<String> = arm.joint_names();
        let base = world.insert_body(RigidBodyBuilder::fixed());
        let mut bodies = vec![base];
        let mut body_of: HashMap<String, (RigidBodyHandle, Isometry3<f64>)> = HashMap::new();
        body_of.insert(spec.base_link.clone(), (base, Isometry3::identity()));
        let mut handle = None;
        let mut chain_joints: Vec<Option<(RigidBodyHandle, RigidBodyHandle, Vector3<f64>)>> =
            vec![None; chain.len()];
        // Breadth-first from the base link, in the file's order of joints.
        let mut queue = vec![spec.base_link.clone()];
        let mut at = 0;
        while at < queue.len() {
            let parent_name = queue[at].clone();
            at += 1;
            let (parent, parent_pose) = body_of[&parent_name];
            for joint in children.get(parent_name.as_str()).into_iter().flatten() {
                let link = links.get(joint.child.link.as_str()).ok_or_else(|| Error::Urdf {
                    source_name: source.to_string(),
                    element: format!("joint '{}'", joint.name),
                    reason: format!("its child link '{}' does not exist", joint.child.link),
                })?;
                let origin = urdf_transform(joint.origin.xyz.0, joint.origin.rpy.0);
                let [ax, ay, az] = joint.axis.xyz.0;
                let axis = Vector3::new(ax, ay, az);
                let axis = if axis.norm() > 0.0 {
                    axis.normalize()
                } else {
                    Vector3::x()
                };
                let on_chain = chain.iter().position(|c| *c == joint.name);
                // A joint off the chain is locked where our loader locks it.
                let lock = spec.locked.get(&joint.name).copied().unwrap_or(0.0);
                let locked_motion = match joint.joint_type {
                    urdf_rs::JointType::Prismatic => {
                        Isometry3::from_parts(Translation3::from(axis * lock), UnitQuaternion::identity())
                    }
                    urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => Isometry3::from_parts(
                        Translation3::identity(),
                        UnitQuaternion::from_scaled_axis(axis * lock),
                    ),
                    _ => Isometry3::identity(),
                };
                let pose = if on_chain.is_some() {
                    parent_pose * origin
                } else {
                    parent_pose * origin * locked_motion
                };
                let inertial = &link.inertial;
                let frame = urdf_transform(inertial.origin.xyz.0, inertial.origin.rpy.0);
                let i = &inertial.inertia;
                let tensor =
                    nalgebra::Matrix3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz);
                let r = frame.rotation.to_rotation_matrix().into_inner();
                let tensor = r * tensor * r.transpose();
                let c = frame.translation.vector;
                let mut builder = RigidBodyBuilder::dynamic().pose(to_pose(&pose)).can_sleep(false);
                let not_rigid = |element: String| {
                    Error::Urdf {
                    source_name: source.to_string(),
                    element,
                    reason: "its inertia tensor is not positive semi-definite (no rigid body has it, and rapier cannot represent it)".to_string(),
                }
                };
                let mut properties = None;
                if inertial.mass.value > 0.0 {
                    properties = Some(
                        mass_properties(inertial.mass.value, &c, &tensor)
                            .ok_or_else(|| not_rigid(format!("link '{}'", link.name)))?,
                    );
                }
                // The payload rides on the tool link, given in the tool frame: rapier adds its
                // mass properties to the link's (our loader lumps it with its own algebra).
                if let Some(payload) = spec.payload.as_ref().filter(|_| link.name == spec.tool_link) {
                    let offset = spec
                        .tool_offset
                        .map(|o| urdf_transform(o.xyz, o.rpy))
                        .unwrap_or_else(Isometry3::identity);
                    let r = offset.rotation.to_rotation_matrix().into_inner();
                    let com = (offset * nalgebra::Point3::from(Vector3::from(payload.com))).coords;
                    let carried = mass_properties(
                        payload.mass,
                        &com,
                        &(r * payload.inertia_matrix() * r.transpose()),
                    )
                    .ok_or_else(|| not_rigid("payload".to_string()))?;
                    properties = Some(properties.map_or(carried, |p| p + carried));
                }
                if let Some(properties) = properties {
                    builder = builder.additional_mass_properties(properties);
                }
                let child = world.insert_body(builder);
                let generic: GenericJoint = match on_chain {
                    Some(_) => {
                        let basis = GenericJoint::complete_ang_frame(Vector::new(axis.x, axis.y, axis.z));
                        let frame2 = Pose::from_rotation(basis);
                        GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
                            .local_frame1(to_pose(&origin) * frame2)
                            .local_frame2(frame2)
                            .contacts_enabled(false)
                            .build()
                    }
                    None => GenericJointBuilder::new(JointAxesMask::LOCKED_FIXED_AXES)
                        .local_frame1(to_pose(&(origin * locked_motion)))
                        .contacts_enabled(false)
                        .build(),
                };
                let inserted = world.insert_multibody_joint(parent, child, generic);
                if inserted.is_none() {
                    return Err(Error::Unsupported {
                        what: format!("rapier refused the joint '{}'", joint.name),
                    });
                }
                handle = inserted.or(handle);
                if let Some(k) = on_chain {
                    chain_joints[k] = Some((parent, child, axis));
                }
                bodies.push(child);
                body_of.insert(link.name.clone(), (child, pose));
                queue.push(link.name.clone());
            }
        }
        let handle = handle
            .ok_or_else(|| Error::invalid("chain.base_link", &spec.base_link, "no joint hangs from it"))?;
        let (tool_body, _) = *body_of.get(&spec.tool_link).ok_or_else(|| {
            Error::invalid("chain.tool_link", &spec.tool_link, "is not below the base link")
        })?;
        let tool_offset = spec
            .tool_offset
            .map(|o| urdf_transform(o.xyz, o.rpy))
            .unwrap_or_else(Isometry3::identity);
        let multibody = world
            .multibody_joints
            .get_mut(handle)
            .map(|(mb, _)| mb)
            .ok_or_else(lost_multibody)?;
        multibody.forward_kinematics(&world.bodies, true);
        if multibody.ndofs() != chain.len() {
            return Err(Error::Unsupported {
                what: format!(
                    "rapier built a multibody with {} degrees of freedom for a chain of {} joints",
                    multibody.ndofs(),
                    chain.len()
                ),
            });
        }
        // rapier damps every angular multibody DOF by default; the URDF's arm has no damping
        // here, and no joint friction.
        multibody.damping_mut().fill(0.0);
        multibody.frictions_mut().fill(0.0);
        let mut joints = Vec::with_capacity(chain.len());
        for (k, found) in chain_joints.into_iter().enumerate() {
            let (parent, child, axis) = found.ok_or_else(|| Error::Unsupported {
                what: format!("the chain joint '{}' is not below the base link", chain[k]),
            })?;
            let link_id = world
                .multibody_joints
                .rigid_body_link(child)
                .map(|l| l.id)
                .ok_or_else(lost_multibody)?;
            let multibody = world
                .multibody_joints
                .get(handle)
                .map(|(mb, _)| mb)
                .ok_or_else(lost_multibody)?;
            let dof = multibody
                .link(link_id)
                .map(|l| l.assembly_id())
                .ok_or_else(lost_multibody)?;
            joints.push(EngineJoint {
                dof,
                parent,
                child,
                axis,
            });
        }
        Ok(EngineArm {
            world,
            handle,
            joints,
            bodies,
            tool_body,
            tool_offset,
        })
    }

    fn multibody(&mut self) -> Result<&mut rapier3d_f64::prelude::Multibody> {
        self.world
            .multibody_joints
            .get_mut(self.handle)
            .map(|(mb, _)| mb)
            .ok_or_else(lost_multibody)
    }

    /// The chain's joint angles, in chain order.
    fn joint_angles(&mut self) -> Result<Vec<f64>> {
        let ids: Vec<RigidBodyHandle> = self.joints.iter().map(|j| j.child).collect();
        let link_ids: Vec<usize> = ids
            .iter()
            .map(|b| self.world.multibody_joints.rigid_body_link(*b).map(|l| l.id))
            .collect::<Option<_>>()
            .ok_or_else(lost_multibody)?;
        let multibody = self.multibody()?;
        // A revolute joint's angle is its free angular coordinate, about the frame's x axis.
        link_ids
            .iter()
            .map(|&id| {
                multibody
                    .link(id)
                    .map(|l| l.joint().coords()[3])
                    .ok_or_else(lost_multibody)
            })
            .collect()
    }

    /// Puts the multibody in the state (q, qd) and updates the bodies.
    fn set_state(&mut self, q: &[f64], qd: &[f64]) -> Result<()> {
        let current = self.joint_angles()?;
        let n = self.joints.len();
        let mut displacement = vec![0.0; n];
        let mut velocity = vec![0.0; n];
        for (k, joint) in self.joints.iter().enumerate() {
            displacement[joint.dof] = q[k] - current[k];
            velocity[joint.dof] = qd[k];
        }
        let world = &mut self.world;
        let multibody = world
            .multibody_joints
            .get_mut(self.handle)
            .map(|(mb, _)| mb)
            .ok_or_else(lost_multibody)?;
        multibody.apply_displacements(&displacement);
        multibody.generalized_velocity_mut().copy_from_slice(&velocity);
        multibody.forward_kinematics(&world.bodies, false);
        multibody.update_rigid_bodies(&mut world.bodies, true);
        Ok(())
    }

    /// Joint torques as equal and opposite torques about each joint's axis on the two bodies it
    /// connects.
    fn set_torques(&mut self, tau: &[f64]) {
        for body in &self.bodies {
            if let Some(rb) = self.world.bodies.get_mut(*body) {
                rb.reset_torques(false);
            }
        }
        for (joint, &t) in self.joints.iter().zip(tau) {
            let Some(child) = self.world.bodies.get(joint.child) else {
                continue;
            };
            let axis = from_pose(child.position()).rotation * joint.axis * t;
            let torque = Vector::new(axis.x, axis.y, axis.z);
            if let Some(rb) = self.world.bodies.get_mut(joint.child) {
                rb.add_torque(torque, false);
            }
            if let Some(rb) = self.world.bodies.get_mut(joint.parent) {
                rb.add_torque(-torque, false);
            }
        }
    }

    fn step(&mut self, dt: f64, substeps: usize) {
        self.world.integration_parameters.dt = dt;
        self.world.integration_parameters.num_solver_iterations = substeps;
        self.world.step();
    }

    /// The joint torques rapier needs for accelerations `qdd` at (q, qd).
    fn inverse_dynamics(&mut self, q: &[f64], qd: &[f64], qdd: &[f64], dt: f64) -> Result<Vec<f64>> {
        engine_inverse_dynamics(self, q, qd, qdd, dt)
    }

    /// The tool frame from rapier's link poses as they are.
    fn tool_pose(&self) -> Result<Isometry3<f64>> {
        let body = self.world.bodies.get(self.tool_body).ok_or_else(lost_multibody)?;
        Ok(from_pose(body.position()) * self.tool_offset)
    }

    /// The tool frame at q by rapier's forward kinematics.
    fn tool_pose_at(&mut self, q: &[f64]) -> Result<Isometry3<f64>> {
        let zeros = vec![0.0; q.len()];
        self.set_state(q, &zeros)?;
        self.tool_pose()
    }

    /// Drives the multibody open loop with the plan's torques (linear between samples) from
    /// its first state: the joint angles and the tool frame at every sample.
    fn forward_replay(
        &mut self,
        samples: &[SpatialSample],
        settings: &SpatialReplaySettings,
    ) -> Result<(Vec<ReplayedState>, usize)> {
        drive_open_loop(self, samples, settings.step, settings.substeps, |e| {
            Ok((e.joint_angles()?, e.tool_pose()?))
        })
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
        let dofs: Vec<usize> = self.joints.iter().map(|j| j.dof).collect();
        let a = self.multibody()?.generalized_acceleration().into_owned();
        Ok(DVector::from_iterator(dofs.len(), dofs.iter().map(|&d| a[d])))
    }
}

planned_row!(SpatialSample);
