//! A spatial arm's replay in rapier3d-f64, rebuilt from the same URDF. The tool frame from
//! rapier's link poses is compared with the tool frame at the planned q (rapier's own forward
//! kinematics) at every sample.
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
//! locked (fixed joints at the positions our loader locks them at: the chain spec's `locked` and
//! the `<mimic>` rules' positions, [`SpatialArm::locked_positions`]), and the
//! chain's revolute joints get no position limits (a plan within the limits never touches them;
//! a limit constraint would only add solver noise). The multibody's damping and friction are
//! zeroed (rapier damps every angular DOF by default); gravity is the plan's. Joint torques are
//! applied as equal and opposite torques about the joint axis on the two bodies a joint connects.

use std::collections::{BTreeMap, HashMap};

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rapier3d_f64 as rapier;
use rapier3d_f64::prelude::{
    GenericJoint, GenericJointBuilder, JointAxesMask, MassProperties, MultibodyJointHandle, PhysicsWorld,
    Pose, RigidBodyBuilder, RigidBodyHandle, Rotation, Vector,
};
use serde::{Deserialize, Serialize};

use super::drift::HAND_DRIFT_LIMIT;
use super::engine::{Observed, PlannedRow, ReplayCase, judge, lost_multibody, planned_row};
use super::report::{ReplayKind, ReplayLimits, ReplayReport};
use super::settings::ReplaySettings;
use crate::error::{Error, Result};
use crate::limits::JointLimits;
use crate::spatial::urdf::urdf_transform;
use crate::spatial::{ChainSpec, SpatialArm, UrdfSource};

// One source for both engines, compiled here over rapier3d-f64.
#[allow(
    clippy::duplicate_mod,
    reason = "multibody.rs is compiled once per rapier crate"
)]
#[path = "multibody.rs"]
mod multibody;
use multibody::MultibodyWorld;

/// Largest torque disagreement accepted, as a fraction of the joint's effort limit.
pub const TORQUE_AGREEMENT: f64 = 1e-6;

/// A revolute joint's angle is its free angular coordinate, about the joint frame's x axis: the
/// fourth of rapier3d's joint coordinates (x, y, z, then the angles).
const ANGLE_COORDINATE: usize = 3;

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

planned_row!(SpatialSample);

impl From<&crate::motion::sample::Sample> for SpatialSample {
    /// A written plan sample's time, joint values and torques.
    fn from(s: &crate::motion::sample::Sample) -> Self {
        SpatialSample {
            t: s.t,
            q: s.q.clone(),
            qd: s.qd.clone(),
            qdd: s.qdd.clone(),
            tau: s.tau.clone(),
        }
    }
}

/// Replays `samples` of the chain `spec` of the URDF in rapier3d-f64 with gravity `gravity`
/// (base frame, m/s^2).
pub fn replay_spatial(
    urdf: &UrdfSource,
    spec: &ChainSpec,
    gravity: [f64; 3],
    samples: &[SpatialSample],
    settings: &ReplaySettings,
) -> Result<ReplayReport> {
    replay_rows(urdf, spec, gravity, samples, settings)
}

/// [`replay_spatial`] of any planned rows (a plan's samples, or [`SpatialSample`]s).
pub(crate) fn replay_rows<R: PlannedRow>(
    urdf: &UrdfSource,
    spec: &ChainSpec,
    gravity: [f64; 3],
    samples: &[R],
    settings: &ReplaySettings,
) -> Result<ReplayReport> {
    settings.validate()?;
    if let Some(g) = gravity.iter().find(|g| !g.is_finite()) {
        return Err(Error::invalid("gravity", g, "must be finite numbers"));
    }
    let (text, name) = urdf.load()?;
    // Our loader validates the chain (and names what is wrong); only the joint names and limits
    // are taken from it, the dynamics come from the URDF through rapier.
    let arm = SpatialArm::from_urdf_str(&text, &name, spec)?;
    check_rows(samples, arm.dof())?;
    settings.check_work(
        samples[samples.len() - 1].time() - samples[0].time(),
        samples.len(),
    )?;
    let robot = crate::spatial::urdf::parse_urdf(&text, &name)?;
    let mut engine = EngineArm::new(&robot, &name, &arm, spec, gravity)?;

    let joints: Vec<JointLimits> = arm
        .effort_limits()
        .into_iter()
        .map(|effort| JointLimits::torques(-effort, effort))
        .collect();
    let case = ReplayCase {
        kind: ReplayKind::Spatial,
        joint_names: arm.joint_names(),
        joints: &joints,
        limits: ReplayLimits {
            torque_agreement: TORQUE_AGREEMENT,
            torque_tolerance: None,
            hand_drift: HAND_DRIFT_LIMIT,
            joint_drift: None,
            first_order_extrapolation: false,
        },
    };
    // The planned tool frames by rapier's own forward kinematics.
    let planned = |engine: &mut EngineArm| -> Result<Vec<Isometry3<f64>>> {
        samples.iter().map(|s| engine.tool_pose_at(s.angles())).collect()
    };
    judge(
        &mut engine,
        samples,
        case,
        settings,
        planned,
        |engine, planned, k| {
            let q = engine.world.joint_angles()?;
            let tool = engine.tool_pose()?;
            let plan = &planned[k];
            let p = tool.translation.vector;
            Ok(Observed {
                q,
                hand: vec![p.x, p.y, p.z],
                hand_error: (p - plan.translation.vector).norm(),
                path_error: None,
                rotation_error: Some(tool.rotation.angle_to(&plan.rotation)),
            })
        },
    )
}

/// Refuses fewer than two samples, a sample without one finite value per joint in q, qd, qdd
/// and tau, and times that are not finite or decrease.
fn check_rows<R: PlannedRow>(samples: &[R], n: usize) -> Result<()> {
    if samples.len() < 2 {
        return Err(Error::invalid(
            "samples",
            samples.len(),
            "a replay needs at least 2 samples",
        ));
    }
    for (k, s) in samples.iter().enumerate() {
        for (field, values) in [
            ("q", s.angles()),
            ("qd", s.rates()),
            ("qdd", s.accelerations()),
            ("tau", s.torques()),
        ] {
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
        if !s.time().is_finite() || (k > 0 && s.time() < samples[k - 1].time()) {
            return Err(Error::invalid(
                format!("samples[{k}].t"),
                s.time(),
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

/// One chain joint in the engine: the bodies it connects and its axis.
struct EngineJoint {
    parent: RigidBodyHandle,
    child: RigidBodyHandle,
    /// Axis in the child body's frame.
    axis: Vector3<f64>,
}

/// The URDF below the base link as a rapier3d-f64 multibody.
pub(crate) struct EngineArm {
    world: MultibodyWorld,
    joints: Vec<EngineJoint>,
    /// Every body, for resetting torques.
    bodies: Vec<RigidBodyHandle>,
    /// The tool link's body and the tool frame in it.
    tool_body: RigidBodyHandle,
    tool_offset: Isometry3<f64>,
}

/// The tool frame (TCP) in the tool link's frame.
fn tool_offset(spec: &ChainSpec) -> Isometry3<f64> {
    spec.tool_offset
        .map(|o| urdf_transform(o.xyz, o.rpy))
        .unwrap_or_else(Isometry3::identity)
}

/// The motion of a joint off the chain, locked where our loader locks it.
fn locked_motion(
    joint: &urdf_rs::Joint,
    axis: Vector3<f64>,
    locked: &BTreeMap<String, f64>,
) -> Isometry3<f64> {
    let lock = locked.get(&joint.name).copied().unwrap_or(0.0);
    match joint.joint_type {
        urdf_rs::JointType::Prismatic => {
            Isometry3::from_parts(Translation3::from(axis * lock), UnitQuaternion::identity())
        }
        urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_scaled_axis(axis * lock),
        ),
        _ => Isometry3::identity(),
    }
}

/// The URDF tree below the base link as rapier bodies and multibody joints, added breadth-first
/// from the base link in the file's order of joints.
struct Builder<'a> {
    source: &'a str,
    spec: &'a ChainSpec,
    /// The positions of the joints off the chain.
    locked: &'a BTreeMap<String, f64>,
    /// The chain's joints, base to tool.
    chain: Vec<String>,
    physics: PhysicsWorld,
    bodies: Vec<RigidBodyHandle>,
    /// Each link's body and its pose with the chain at zero.
    body_of: HashMap<String, (RigidBodyHandle, Isometry3<f64>)>,
    /// The last multibody joint added.
    handle: Option<MultibodyJointHandle>,
    chain_joints: Vec<Option<EngineJoint>>,
}

impl Builder<'_> {
    /// Adds the body of `link` below the body of `parent` (already added) through `joint`.
    fn add(&mut self, joint: &urdf_rs::Joint, link: &urdf_rs::Link, parent: &str) -> Result<()> {
        let (parent, parent_pose) = self.body_of[parent];
        let origin = urdf_transform(joint.origin.xyz.0, joint.origin.rpy.0);
        let [ax, ay, az] = joint.axis.xyz.0;
        let axis = Vector3::new(ax, ay, az);
        let axis = if axis.norm() > 0.0 {
            axis.normalize()
        } else {
            Vector3::x()
        };
        let on_chain = self.chain.iter().position(|c| *c == joint.name);
        let locked = locked_motion(joint, axis, self.locked);
        let pose = if on_chain.is_some() {
            parent_pose * origin
        } else {
            parent_pose * origin * locked
        };
        let mut body = RigidBodyBuilder::dynamic().pose(to_pose(&pose)).can_sleep(false);
        if let Some(properties) = self.mass_of(link)? {
            body = body.additional_mass_properties(properties);
        }
        let child = self.physics.insert_body(body);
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
                .local_frame1(to_pose(&(origin * locked)))
                .contacts_enabled(false)
                .build(),
        };
        let inserted = self.physics.insert_multibody_joint(parent, child, generic);
        if inserted.is_none() {
            return Err(Error::Unsupported {
                what: format!("rapier refused the joint '{}'", joint.name),
            });
        }
        self.handle = inserted.or(self.handle);
        if let Some(k) = on_chain {
            self.chain_joints[k] = Some(EngineJoint { parent, child, axis });
        }
        self.bodies.push(child);
        self.body_of.insert(link.name.clone(), (child, pose));
        Ok(())
    }

    /// The mass properties of `link`'s body: its `<inertial>`, and the payload on the tool link.
    fn mass_of(&self, link: &urdf_rs::Link) -> Result<Option<MassProperties>> {
        let not_rigid = |element: String| {
            Error::Urdf {
            source_name: self.source.to_string(),
            element,
            reason: "its inertia tensor is not positive semi-definite (no rigid body has it, and rapier cannot represent it)".to_string(),
        }
        };
        let inertial = &link.inertial;
        let frame = urdf_transform(inertial.origin.xyz.0, inertial.origin.rpy.0);
        let i = &inertial.inertia;
        let tensor = nalgebra::Matrix3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz);
        let r = frame.rotation.to_rotation_matrix().into_inner();
        let tensor = r * tensor * r.transpose();
        let c = frame.translation.vector;
        let mut properties = None;
        if inertial.mass.value > 0.0 {
            properties = Some(
                mass_properties(inertial.mass.value, &c, &tensor)
                    .ok_or_else(|| not_rigid(format!("link '{}'", link.name)))?,
            );
        }
        // The payload rides on the tool link, given in the tool frame: rapier adds its mass
        // properties to the link's (our loader lumps it with its own algebra).
        if let Some(payload) = self
            .spec
            .payload
            .as_ref()
            .filter(|_| link.name == self.spec.tool_link)
        {
            let offset = tool_offset(self.spec);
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
        Ok(properties)
    }

    /// The engine of the bodies and joints added.
    fn finish(self) -> Result<EngineArm> {
        let spec = self.spec;
        let handle = self
            .handle
            .ok_or_else(|| Error::invalid("chain.base_link", &spec.base_link, "no joint hangs from it"))?;
        let (tool_body, _) = *self.body_of.get(&spec.tool_link).ok_or_else(|| {
            Error::invalid("chain.tool_link", &spec.tool_link, "is not below the base link")
        })?;
        let joints = self
            .chain_joints
            .into_iter()
            .zip(&self.chain)
            .map(|(found, name)| {
                found.ok_or_else(|| Error::Unsupported {
                    what: format!("the chain joint '{name}' is not below the base link"),
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let moved: Vec<RigidBodyHandle> = joints.iter().map(|j| j.child).collect();
        let arm = format!("a chain of {} joints", self.chain.len());
        Ok(EngineArm {
            world: MultibodyWorld::new(self.physics, handle, &moved, &arm)?,
            joints,
            bodies: self.bodies,
            tool_body,
            tool_offset: tool_offset(spec),
        })
    }
}

impl EngineArm {
    fn new(
        robot: &urdf_rs::Robot,
        source: &str,
        arm: &SpatialArm,
        spec: &ChainSpec,
        gravity: [f64; 3],
    ) -> Result<EngineArm> {
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::new(gravity[0], gravity[1], gravity[2]);
        let links: HashMap<&str, &urdf_rs::Link> = robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
        let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
        for joint in &robot.joints {
            children
                .entry(joint.parent.link.as_str())
                .or_default()
                .push(joint);
        }
        let chain = arm.joint_names();
        let base = physics.insert_body(RigidBodyBuilder::fixed());
        let mut builder = Builder {
            source,
            spec,
            locked: arm.locked_positions(),
            chain_joints: chain.iter().map(|_| None).collect(),
            chain,
            physics,
            bodies: vec![base],
            body_of: HashMap::from([(spec.base_link.clone(), (base, Isometry3::identity()))]),
            handle: None,
        };
        let mut queue = vec![spec.base_link.clone()];
        let mut at = 0;
        while at < queue.len() {
            let parent = queue[at].clone();
            at += 1;
            for joint in children.get(parent.as_str()).into_iter().flatten() {
                let link = links.get(joint.child.link.as_str()).ok_or_else(|| Error::Urdf {
                    source_name: source.to_string(),
                    element: format!("joint '{}'", joint.name),
                    reason: format!("its child link '{}' does not exist", joint.child.link),
                })?;
                builder.add(joint, link, &parent)?;
                queue.push(link.name.clone());
            }
        }
        builder.finish()
    }

    /// Joint torques as equal and opposite torques about each joint's axis on the two bodies it
    /// connects.
    fn set_torques(&mut self, tau: &[f64]) {
        let bodies = &mut self.world.physics.bodies;
        for body in &self.bodies {
            if let Some(rb) = bodies.get_mut(*body) {
                rb.reset_torques(false);
            }
        }
        for (joint, &t) in self.joints.iter().zip(tau) {
            let Some(child) = bodies.get(joint.child) else {
                continue;
            };
            let axis = from_pose(child.position()).rotation * joint.axis * t;
            let torque = Vector::new(axis.x, axis.y, axis.z);
            if let Some(rb) = bodies.get_mut(joint.child) {
                rb.add_torque(torque, false);
            }
            if let Some(rb) = bodies.get_mut(joint.parent) {
                rb.add_torque(-torque, false);
            }
        }
    }

    /// The tool frame from rapier's link poses as they are.
    fn tool_pose(&self) -> Result<Isometry3<f64>> {
        let body = self
            .world
            .physics
            .bodies
            .get(self.tool_body)
            .ok_or_else(lost_multibody)?;
        Ok(from_pose(body.position()) * self.tool_offset)
    }

    /// The tool frame at q by rapier's forward kinematics.
    fn tool_pose_at(&mut self, q: &[f64]) -> Result<Isometry3<f64>> {
        let zeros = vec![0.0; q.len()];
        self.world.set_state(q, &zeros)?;
        self.tool_pose()
    }
}
