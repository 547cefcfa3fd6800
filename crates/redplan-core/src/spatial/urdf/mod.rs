//! Loading a [`SpatialArm`] from URDF (urdf-rs).
//!
//! The chain runs from `base_link` down the URDF tree to `tool_link`. Its revolute and continuous
//! joints become the arm's joints; its fixed joints are merged (the transforms compose and the
//! links' inertias join the body before them). Every link that is not on the chain but hangs from
//! one of its links (a gripper, the Panda's fingers) is lumped rigidly onto that link, its joints
//! locked at the positions given in [`ChainSpec::locked`] (0 when not given); a joint with a
//! `<mimic joint="J" multiplier="m" offset="o"/>` sits at `m * q_J + o` of the joint it follows
//! (the Panda's second finger follows the first). Whatever hangs from the base link, or sits
//! above it, is fixed in the world and plays no part.
//!
//! Refused, naming the element: a missing or unreadable file ([`Error::Io`]), a file that does not
//! parse or nests its elements more than [`MAX_URDF_DEPTH`] levels deep ([`Error::Parse`]), and
//! ([`Error::Urdf`]) joints that form a cycle, a link with two parent joints, links that do not
//! exist, no chain from the base
//! to the tool, a joint on the chain of another type than revolute, continuous or fixed (or a
//! mimic joint), a `<mimic>` naming no joint or a joint of the chain, mimics that form a cycle,
//! a lock on a mimic joint that disagrees with its rule, a mimic position outside the joint's
//! limits, a body moved by a joint whose links carry no mass (no `<inertial>` or mass <= 0),
//! a negative mass or an inertia tensor no rigid body has (a negative principal moment, or one
//! above the sum of the other two) on any link the arm uses, a zero axis, non-finite numbers, and
//! a joint without positive effort and velocity limits.
//!
//! The links' `<collision>` elements are gathered onto the same bodies (with the same fixed and
//! locked transforms) but not read further: a URDF whose collision geometry is unusable still
//! gives the arm's dynamics, and only a collision check ([`crate::spatial::geometry`]) refuses it.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::Path;

use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::model::{BodyInertia, JointKind, SpatialArm, SpatialJoint};
use crate::error::{Error, Result, read_text_file};

mod collision;
mod locks;
mod text;

use collision::collect_collision;
pub use collision::{CollisionElement, CollisionGeometry, CollisionSource};

pub use text::MAX_URDF_DEPTH;
pub(crate) use text::parse_urdf;

/// Which part of a URDF is the arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChainSpec {
    /// The link fixed in the world (its frame is the world frame).
    pub base_link: String,
    /// The link that carries the tool.
    pub tool_link: String,
    /// The tool frame (TCP) in the tool link's frame; identity when absent.
    #[serde(default)]
    pub tool_offset: Option<ToolOffset>,
    /// Positions (rad or m) of joints off the chain, by name; 0 for the others, and a joint with a
    /// `<mimic>` where its rule puts it (locking one too must agree with the rule).
    #[serde(default)]
    pub locked: BTreeMap<String, f64>,
    /// A rigid payload at the tool (a torch, a dispensing head), lumped onto the tool's body.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub payload: Option<Payload>,
}

/// A rigid payload carried by the tool, given in the tool frame (the TCP, after `tool_offset`):
/// its mass, its centre of mass and its inertia tensor about that centre, in the tool frame's
/// axes (URDF's `<inertia>` entries). It moves with the last joint, so the loader lumps it onto
/// that joint's body and the rapier3d replay onto the tool link's body.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Payload {
    /// Mass (kg), greater than 0.
    pub mass: f64,
    /// Centre of mass in the tool frame (m).
    #[serde(default)]
    pub com: [f64; 3],
    /// Inertia about the centre of mass (kg m^2); zero for a point mass.
    #[serde(default)]
    pub inertia: PayloadInertia,
}

/// The six entries of a symmetric inertia tensor, as URDF writes them.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadInertia {
    /// Entries of the tensor (kg m^2).
    #[serde(default)]
    pub ixx: f64,
    /// See `ixx`.
    #[serde(default)]
    pub iyy: f64,
    /// See `ixx`.
    #[serde(default)]
    pub izz: f64,
    /// See `ixx`.
    #[serde(default)]
    pub ixy: f64,
    /// See `ixx`.
    #[serde(default)]
    pub ixz: f64,
    /// See `ixx`.
    #[serde(default)]
    pub iyz: f64,
}

impl Payload {
    /// The tensor as a matrix.
    pub fn inertia_matrix(&self) -> Matrix3<f64> {
        let i = &self.inertia;
        Matrix3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz)
    }

    /// The payload as a body in the tool frame.
    pub fn body(&self) -> BodyInertia {
        BodyInertia {
            mass: self.mass,
            com: Vector3::from(self.com),
            inertia: self.inertia_matrix(),
        }
    }

    /// Refuses what no rigid body has, naming the field under `prefix` (`arm.urdf.payload` in a
    /// scenario): a mass not above 0 (or above 1000 kg, surely a unit error), non-finite numbers,
    /// and a tensor with a negative principal moment or one moment above the sum of the other
    /// two (the triangle inequality every rigid body's moments satisfy).
    pub fn validate(&self, prefix: &str) -> Result<()> {
        if !(self.mass > 0.0 && self.mass <= 1000.0) {
            return Err(Error::invalid(
                format!("{prefix}.mass"),
                self.mass,
                "must be a mass in kg greater than 0 and at most 1000",
            ));
        }
        if let Some(v) = self.com.iter().find(|v| !v.is_finite()) {
            return Err(Error::invalid(
                format!("{prefix}.com"),
                v,
                "must be finite numbers (m)",
            ));
        }
        let tensor = self.inertia_matrix();
        if let Some(v) = tensor.iter().find(|v| !v.is_finite()) {
            return Err(Error::invalid(
                format!("{prefix}.inertia"),
                v,
                "must be finite numbers (kg m^2)",
            ));
        }
        rigid_body_tensor(&tensor).map_err(|reason| {
            Error::invalid(format!("{prefix}.inertia"), format!("{:?}", self.inertia), reason)
        })
    }
}

/// Refuses an inertia tensor (finite, symmetric as URDF's six entries make it) that no rigid
/// body has: a negative principal moment, or one moment above the sum of the other two (the
/// triangle inequality every rigid body's moments satisfy), each up to 1e-12 of the largest
/// moment. Zero passes (a point mass). The reason says why, to follow the element it names.
fn rigid_body_tensor(tensor: &Matrix3<f64>) -> std::result::Result<(), String> {
    let moments = nalgebra::SymmetricEigen::new(*tensor).eigenvalues;
    let scale = moments.amax().max(1e-300);
    let (lo, sum) = (moments.min(), moments.sum());
    let widest = moments.max();
    if lo < -1e-12 * scale || widest > sum - widest + 1e-12 * scale {
        return Err(format!(
            "is not a rigid body's inertia: its principal moments {:.6e}, {:.6e}, {:.6e} kg m^2 must be >= 0 and none above the sum of the other two",
            moments[0], moments[1], moments[2]
        ));
    }
    Ok(())
}

impl ChainSpec {
    /// The chain from `base_link` to `tool_link`, no tool offset, everything off the chain at 0.
    pub fn new(base_link: impl Into<String>, tool_link: impl Into<String>) -> Self {
        ChainSpec {
            base_link: base_link.into(),
            tool_link: tool_link.into(),
            tool_offset: None,
            locked: BTreeMap::new(),
            payload: None,
        }
    }
}

/// A fixed transform, URDF style: translation `xyz` (m), then rotation `rpy` (rad; roll about x,
/// pitch about y, yaw about z, fixed axes, R = Rz(yaw) Ry(pitch) Rx(roll)).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ToolOffset {
    /// Translation (m).
    #[serde(default)]
    pub xyz: [f64; 3],
    /// Roll, pitch, yaw (rad).
    #[serde(default)]
    pub rpy: [f64; 3],
}

/// The URDF transform of `xyz` and `rpy`.
pub fn urdf_transform(xyz: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

/// A URDF indexed for loading one chain: its links and joints by name, its tree by link, and
/// the positions of the joints off the chain (set by [`Loader::check_locked`]).
struct Loader<'a> {
    source: &'a str,
    links: HashMap<&'a str, &'a urdf_rs::Link>,
    joints: HashMap<&'a str, &'a urdf_rs::Joint>,
    parent_joint: HashMap<&'a str, &'a urdf_rs::Joint>,
    child_joints: HashMap<&'a str, Vec<&'a urdf_rs::Joint>>,
    locked: BTreeMap<String, f64>,
}

fn joint_type_name(kind: &urdf_rs::JointType) -> &'static str {
    match kind {
        urdf_rs::JointType::Revolute => "revolute",
        urdf_rs::JointType::Continuous => "continuous",
        urdf_rs::JointType::Prismatic => "prismatic",
        urdf_rs::JointType::Fixed => "fixed",
        urdf_rs::JointType::Floating => "floating",
        urdf_rs::JointType::Planar => "planar",
        urdf_rs::JointType::Spherical => "spherical",
    }
}

impl<'a> Loader<'a> {
    fn err(&self, element: impl Into<String>, reason: impl Into<String>) -> Error {
        Error::Urdf {
            source_name: self.source.to_string(),
            element: element.into(),
            reason: reason.into(),
        }
    }

    /// Refuses non-finite numbers, and numbers above `largest` in size: no robot has them, and the
    /// dynamics of such an arm overflow.
    fn bounded(&self, element: &str, what: &str, values: &[f64], largest: f64, unit: &str) -> Result<()> {
        match values.iter().find(|v| !(v.is_finite() && v.abs() <= largest)) {
            Some(v) if v.is_finite() => Err(self.err(
                element,
                format!("{what} must be at most {largest:e} {unit} in size (got {v:e}): a unit error?"),
            )),
            Some(v) => Err(self.err(element, format!("{what} must be finite numbers (got {v})"))),
            None => Ok(()),
        }
    }

    fn pose(&self, element: &str, pose: &urdf_rs::Pose) -> Result<Isometry3<f64>> {
        self.bounded(element, "<origin xyz>", &pose.xyz.0, MAX_LENGTH, "m")?;
        self.bounded(element, "<origin rpy>", &pose.rpy.0, MAX_ANGLE, "rad")?;
        Ok(urdf_transform(pose.xyz.0, pose.rpy.0))
    }

    fn axis(&self, element: &str, joint: &urdf_rs::Joint) -> Result<Unit<Vector3<f64>>> {
        self.bounded(element, "<axis xyz>", &joint.axis.xyz.0, MAX_LENGTH, "")?;
        let [x, y, z] = joint.axis.xyz.0;
        Unit::try_new(Vector3::new(x, y, z), 1e-12)
            .ok_or_else(|| self.err(element, format!("<axis xyz=\"{x} {y} {z}\"> is the zero vector")))
    }

    /// The link's own inertia in its frame (zero mass when it has no `<inertial>`).
    fn link_inertia(&self, link: &urdf_rs::Link) -> Result<BodyInertia> {
        let element = format!("link '{}'", link.name);
        let inertial = &link.inertial;
        let i = &inertial.inertia;
        let mass = inertial.mass.value;
        self.bounded(&element, "<mass value>", &[mass], MAX_MASS, "kg")?;
        let moments = [i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz];
        self.bounded(&element, "<inertia>", &moments, MAX_INERTIA, "kg m^2")?;
        if mass < 0.0 {
            return Err(self.err(&element, format!("<mass value=\"{mass}\"> must not be negative")));
        }
        let frame = self.pose(&element, &inertial.origin)?;
        let tensor = Matrix3::new(
            i.ixx, i.ixy, i.ixz, //
            i.ixy, i.iyy, i.iyz, //
            i.ixz, i.iyz, i.izz,
        );
        rigid_body_tensor(&tensor).map_err(|reason| {
            self.err(
                &element,
                format!(
                    "<inertia ixx=\"{}\" iyy=\"{}\" izz=\"{}\" ixy=\"{}\" ixz=\"{}\" iyz=\"{}\"> {reason}",
                    i.ixx, i.iyy, i.izz, i.ixy, i.ixz, i.iyz
                ),
            )
        })?;
        Ok(BodyInertia {
            mass,
            com: Vector3::zeros(),
            inertia: tensor,
        }
        .transformed(&frame))
    }

    /// Adds `link` and everything below it (except the chain joint `skip`) to `body`, with
    /// `body_from_link` the link's frame in the body's frame. A loop over a stack, not recursion:
    /// a long branch cannot overflow the stack (the tree has no cycle, [`Loader::index`]).
    fn lump(
        &self,
        link: &'a urdf_rs::Link,
        body_from_link: Isometry3<f64>,
        skip: Option<&str>,
        body: &mut BodyInertia,
        lumped: &mut Vec<String>,
        collision: &mut Vec<CollisionElement>,
    ) -> Result<()> {
        *body = body.combined(&self.link_inertia(link)?.transformed(&body_from_link));
        collect_collision(link, &body_from_link, collision);
        // The joints still to follow, each with its parent link's frame in the body's frame;
        // pushed in reverse so that they are taken in the file's order, depth first.
        let mut stack: Vec<(&urdf_rs::Joint, Isometry3<f64>)> = Vec::new();
        let below = |link: &urdf_rs::Link| {
            self.child_joints
                .get(link.name.as_str())
                .into_iter()
                .flatten()
                .rev()
        };
        stack.extend(
            below(link)
                .filter(|j| Some(j.name.as_str()) != skip)
                .map(|&j| (j, body_from_link)),
        );
        while let Some((joint, parent_frame)) = stack.pop() {
            let element = format!("joint '{}'", joint.name);
            let child = self.link(&element, &joint.child.link)?;
            let frame = parent_frame * self.pose(&element, &joint.origin)? * self.locked_motion(joint)?;
            lumped.push(child.name.clone());
            *body = body.combined(&self.link_inertia(child)?.transformed(&frame));
            collect_collision(child, &frame, collision);
            stack.extend(below(child).map(|&j| (j, frame)));
        }
        Ok(())
    }

    fn link(&self, element: &str, name: &str) -> Result<&'a urdf_rs::Link> {
        self.links.get(name).copied().ok_or_else(|| {
            self.err(
                element,
                format!("names the link '{name}', which the URDF does not have"),
            )
        })
    }
}

impl SpatialArm {
    /// Loads the chain `spec` from a URDF file.
    pub fn from_urdf_file(path: &Path, spec: &ChainSpec) -> Result<SpatialArm> {
        let text = read_text_file(path)?;
        let mut arm = SpatialArm::from_urdf_str(&text, &path.display().to_string(), spec)?;
        // Mesh files are found relative to the URDF's directory.
        arm.collision.dir = Some(match path.parent() {
            Some(dir) if !dir.as_os_str().is_empty() => dir.to_path_buf(),
            _ => std::path::PathBuf::from("."),
        });
        Ok(arm)
    }

    /// Loads the chain `spec` from URDF text; `source_name` names it in errors.
    pub fn from_urdf_str(text: &str, source_name: &str, spec: &ChainSpec) -> Result<SpatialArm> {
        let robot = parse_urdf(text, source_name)?;
        build(&robot, source_name, spec)
    }
}

/// Largest length (m) and angle (rad) a URDF's origins and axes may hold, largest link mass (kg)
/// and moment of inertia (kg m^2): far above any robot, below where its dynamics overflow.
const MAX_LENGTH: f64 = 1e3;
const MAX_ANGLE: f64 = 1e3;
const MAX_MASS: f64 = 1e5;
const MAX_INERTIA: f64 = 1e6;

/// A link of the chain: its body (None: the base), its frame in the body's frame and the chain
/// joint leaving it.
type Placement<'a> = (&'a urdf_rs::Link, Option<usize>, Isometry3<f64>, Option<&'a str>);

fn build(robot: &urdf_rs::Robot, source: &str, spec: &ChainSpec) -> Result<SpatialArm> {
    let mut loader = Loader::index(robot, source)?;
    let base = loader.chain_end("chain.base_link", &spec.base_link)?;
    let tool_link = loader.chain_end("chain.tool_link", &spec.tool_link)?;
    let chain = loader.chain(base, tool_link, spec)?;
    loader.locked = loader.check_locked(robot, spec, &chain)?;
    let (mut joints, placement, tool_in_body) = loader.chain_joints(base, &chain, spec)?;
    let mut bodies = vec![Vec::new(); joints.len() + 1];
    let lumped = loader.lump_bodies(&mut joints, placement, &mut bodies)?;
    let tool = tool_frame(spec, tool_in_body)?;
    if let Some(payload) = &spec.payload {
        payload.validate("chain.payload")?;
        // The tool frame is fixed in the last joint's frame: the payload joins that body.
        if let Some(last) = joints.last_mut() {
            last.body = last.body.combined(&payload.body().transformed(&tool));
        }
    }
    Ok(SpatialArm {
        name: robot.name.clone(),
        base_link: spec.base_link.clone(),
        tool_link: spec.tool_link.clone(),
        joints,
        tool,
        lumped,
        locked: loader.locked,
        collision: CollisionSource {
            source: source.to_string(),
            dir: None,
            bodies,
        },
    })
}

/// The tool frame in the last body's frame: the tool link's frame there, then the tool offset.
fn tool_frame(spec: &ChainSpec, tool_link_in_body: Isometry3<f64>) -> Result<Isometry3<f64>> {
    let mut tool = tool_link_in_body;
    if let Some(offset) = &spec.tool_offset {
        for (field, values) in [
            ("chain.tool_offset.xyz", offset.xyz),
            ("chain.tool_offset.rpy", offset.rpy),
        ] {
            if let Some(v) = values.iter().find(|v| !v.is_finite()) {
                return Err(Error::invalid(field, v, "must be finite numbers"));
            }
        }
        tool *= urdf_transform(offset.xyz, offset.rpy);
    }
    Ok(tool)
}

impl<'a> Loader<'a> {
    /// Indexes `robot`, refusing a link or joint defined twice, a joint that names a link the
    /// URDF does not have and a link with two parent joints.
    fn index(robot: &'a urdf_rs::Robot, source: &'a str) -> Result<Self> {
        let mut loader = Loader {
            source,
            links: HashMap::new(),
            joints: HashMap::new(),
            parent_joint: HashMap::new(),
            child_joints: HashMap::new(),
            locked: BTreeMap::new(),
        };
        for link in &robot.links {
            if loader.links.insert(link.name.as_str(), link).is_some() {
                return Err(loader.err(format!("link '{}'", link.name), "is defined twice"));
            }
        }
        for joint in &robot.joints {
            let element = format!("joint '{}'", joint.name);
            if loader.joints.insert(joint.name.as_str(), joint).is_some() {
                return Err(loader.err(element, "is defined twice"));
            }
            loader.link(&element, &joint.parent.link)?;
            loader.link(&element, &joint.child.link)?;
            if let Some(other) = loader.parent_joint.insert(joint.child.link.as_str(), joint) {
                return Err(loader.err(
                    element,
                    format!(
                        "its child link '{}' already has the parent joint '{}' (a URDF is a tree)",
                        joint.child.link, other.name
                    ),
                ));
            }
            loader
                .child_joints
                .entry(joint.parent.link.as_str())
                .or_default()
                .push(joint);
        }
        loader.check_acyclic(robot)?;
        Ok(loader)
    }

    /// Refuses joints that form a cycle. Every link has at most one parent joint, so a link no
    /// walk down from a root (a link without parent) reaches lies on a cycle or below one; the
    /// walk up from it finds the cycle. Both walks are loops, not recursion: a long chain
    /// cannot overflow the stack.
    fn check_acyclic(&self, robot: &'a urdf_rs::Robot) -> Result<()> {
        let mut reached: HashSet<&str> = HashSet::new();
        let mut stack: Vec<&str> = robot
            .links
            .iter()
            .map(|l| l.name.as_str())
            .filter(|name| !self.parent_joint.contains_key(name))
            .collect();
        while let Some(link) = stack.pop() {
            if reached.insert(link) {
                let children = self.child_joints.get(link).into_iter().flatten();
                stack.extend(children.map(|j| j.child.link.as_str()));
            }
        }
        let Some(start) = robot.links.iter().find(|l| !reached.contains(l.name.as_str())) else {
            return Ok(());
        };
        let mut seen: HashSet<&str> = HashSet::new();
        let mut at = start.name.as_str();
        while seen.insert(at) {
            at = self.parent_joint[at].parent.link.as_str();
        }
        // `at` is on the cycle: name its joints in order, from its parent joint on.
        let mut names = Vec::new();
        let mut link = at;
        loop {
            let joint = self.parent_joint[link];
            names.push(format!("'{}'", joint.name));
            link = joint.parent.link.as_str();
            if link == at {
                break;
            }
        }
        names.reverse();
        Err(self.err(
            format!("link '{at}'"),
            format!(
                "the joints {} form a cycle through it (a URDF is a tree: every link but the root \
                 has one parent joint)",
                names.join(", ")
            ),
        ))
    }

    /// The link the chain spec's `field` names.
    fn chain_end(&self, field: &str, name: &str) -> Result<&'a urdf_rs::Link> {
        self.links
            .get(name)
            .copied()
            .ok_or_else(|| Error::invalid(field, name, format!("{} has no link of that name", self.source)))
    }

    /// The joints from `base` down to `tool`, found by walking up from the tool.
    fn chain(
        &self,
        base: &urdf_rs::Link,
        tool: &'a urdf_rs::Link,
        spec: &ChainSpec,
    ) -> Result<Vec<&'a urdf_rs::Joint>> {
        let mut chain: Vec<&urdf_rs::Joint> = Vec::new();
        let mut at = tool.name.as_str();
        while at != base.name {
            match self.parent_joint.get(at) {
                Some(joint) => {
                    chain.push(joint);
                    at = joint.parent.link.as_str();
                }
                None => {
                    return Err(self.err(
                        format!("link '{}'", spec.tool_link),
                        format!(
                            "no chain of joints leads from the base link '{}' down to it (walking up \
                             from it ends at the root link '{at}')",
                            spec.base_link
                        ),
                    ));
                }
            }
        }
        chain.reverse();
        Ok(chain)
    }

    /// The arm's joints along `chain` from `base` (their bodies still empty), where each chain
    /// link sits on its body, and the frame of the chain's last link in the last body's frame.
    /// Fixed joints merge into the joint after them.
    fn chain_joints(
        &self,
        base: &'a urdf_rs::Link,
        chain: &[&'a urdf_rs::Joint],
        spec: &ChainSpec,
    ) -> Result<(Vec<SpatialJoint>, Vec<Placement<'a>>, Isometry3<f64>)> {
        let mut joints: Vec<SpatialJoint> = Vec::new();
        let mut placement: Vec<Placement<'a>> = Vec::new();
        let mut body_from_link = Isometry3::identity();
        let mut current: Option<usize> = None;
        let mut link = base;
        for &joint in chain {
            placement.push((link, current, body_from_link, Some(joint.name.as_str())));
            let element = format!("joint '{}'", joint.name);
            let origin = self.pose(&element, &joint.origin)?;
            let kind = self.chain_kind(&element, joint, spec)?;
            link = self.link(&element, &joint.child.link)?;
            match kind {
                None => body_from_link *= origin,
                Some(kind) => {
                    joints.push(self.moving_joint(&element, joint, kind, link, body_from_link * origin)?);
                    current = Some(joints.len() - 1);
                    body_from_link = Isometry3::identity();
                }
            }
        }
        placement.push((link, current, body_from_link, None));
        if joints.is_empty() {
            return Err(self.err(
                format!("link '{}'", spec.tool_link),
                format!(
                    "the chain from '{}' has no revolute or continuous joint",
                    spec.base_link
                ),
            ));
        }
        Ok((joints, placement, body_from_link))
    }

    /// What a chain joint becomes: a moving joint of a kind, or None for a fixed joint; other
    /// types are refused.
    fn chain_kind(
        &self,
        element: &str,
        joint: &urdf_rs::Joint,
        spec: &ChainSpec,
    ) -> Result<Option<JointKind>> {
        match joint.joint_type {
            urdf_rs::JointType::Fixed => Ok(None),
            urdf_rs::JointType::Revolute => Ok(Some(JointKind::Revolute)),
            urdf_rs::JointType::Continuous => Ok(Some(JointKind::Continuous)),
            ref other => Err(self.err(
                element,
                format!(
                    "is a {} joint on the chain from '{}' to '{}'; only revolute, continuous \
                     and fixed joints are supported there",
                    joint_type_name(other),
                    spec.base_link,
                    spec.tool_link
                ),
            )),
        }
    }

    /// A moving joint of the chain, its body still empty, at `origin` in the previous body's
    /// frame and moving `child`; refuses a mimic joint and missing or inverted limits.
    fn moving_joint(
        &self,
        element: &str,
        joint: &urdf_rs::Joint,
        kind: JointKind,
        child: &urdf_rs::Link,
        origin: Isometry3<f64>,
    ) -> Result<SpatialJoint> {
        if let Some(mimic) = &joint.mimic {
            return Err(self.err(
                element,
                format!(
                    "mimics the joint '{}', so it is not an independent joint; coupled joints on \
                     the chain are not supported",
                    mimic.joint
                ),
            ));
        }
        let axis = self.axis(element, joint)?;
        let limit = &joint.limit;
        for (what, value) in [("effort", limit.effort), ("velocity", limit.velocity)] {
            if value.is_nan() || value <= 0.0 {
                return Err(self.err(
                    element,
                    format!(
                        "needs a <limit {what}=\"...\"> greater than 0 (got {value}); the \
                         planner keeps the torques and speeds within them"
                    ),
                ));
            }
        }
        let (lower, upper) = match kind {
            JointKind::Continuous => (f64::NEG_INFINITY, f64::INFINITY),
            JointKind::Revolute => {
                if limit.lower.is_nan() || limit.upper.is_nan() || limit.lower > limit.upper {
                    return Err(self.err(
                        element,
                        format!(
                            "<limit lower=\"{}\" upper=\"{}\"> must have lower <= upper",
                            limit.lower, limit.upper
                        ),
                    ));
                }
                (limit.lower, limit.upper)
            }
        };
        Ok(SpatialJoint {
            name: joint.name.clone(),
            child_link: child.name.clone(),
            kind,
            origin,
            axis,
            lower,
            upper,
            effort: limit.effort,
            velocity: limit.velocity,
            body: BodyInertia::zero(),
        })
    }

    /// Lumps every chain link, with what hangs from it, onto its body (the base's only checked),
    /// and refuses a moving body without mass; the names of the links lumped off the chain.
    fn lump_bodies(
        &self,
        joints: &mut [SpatialJoint],
        placement: Vec<Placement<'a>>,
        collision: &mut [Vec<CollisionElement>],
    ) -> Result<Vec<String>> {
        let mut lumped = Vec::new();
        for (link, body, frame, skip) in placement {
            match body {
                Some(k) => {
                    let mut inertia = joints[k].body;
                    self.lump(
                        link,
                        frame,
                        skip,
                        &mut inertia,
                        &mut lumped,
                        &mut collision[k + 1],
                    )?;
                    joints[k].body = inertia;
                }
                None => {
                    // Fixed in the world: its inertia only checked, not used; its collision
                    // geometry is the base's.
                    let mut ignored = BodyInertia::zero();
                    self.lump(
                        link,
                        frame,
                        skip,
                        &mut ignored,
                        &mut Vec::new(),
                        &mut collision[0],
                    )?;
                }
            }
        }
        for joint in joints.iter() {
            if joint.body.mass <= 0.0 {
                return Err(self.err(
                    format!("link '{}'", joint.child_link),
                    format!(
                        "moved by joint '{}', has no inertial data (mass 0), nor has anything fixed \
                         to it; every moving body needs a mass greater than 0",
                        joint.name
                    ),
                ));
            }
        }
        Ok(lumped)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

    use super::text::check_xml_depth;
    use super::*;

    const INERTIAL: &str = r#"<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>"#;

    fn link(name: &str) -> String {
        format!(r#"<link name="{name}">{INERTIAL}</link>"#)
    }

    fn joint(name: &str, kind: &str, parent: &str, child: &str) -> String {
        format!(
            r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>"#
        )
    }

    fn robot(parts: &[String]) -> String {
        format!(r#"<robot name="r">{}</robot>"#, parts.concat())
    }

    /// A robot of the links (all of mass 1) and the joints (name, type, parent, child).
    fn robot_of(links: &[&str], joints: &[(&str, &str, &str, &str)]) -> String {
        let mut parts: Vec<String> = links.iter().map(|name| link(name)).collect();
        parts.extend(
            joints
                .iter()
                .map(|&(name, kind, parent, child)| joint(name, kind, parent, child)),
        );
        robot(&parts)
    }

    fn urdf_error(text: &str, spec: &ChainSpec) -> (String, String, String) {
        match SpatialArm::from_urdf_str(text, "arm.urdf", spec) {
            Err(Error::Urdf {
                source_name,
                element,
                reason,
            }) => (source_name, element, reason),
            other => panic!("expected a URDF error, got {other:?}"),
        }
    }

    #[test]
    fn joints_forming_a_cycle_are_refused_naming_them() {
        // Through the root: the base hangs from the tool again.
        let through_root = robot_of(
            &["base", "a", "b"],
            &[
                ("j1", "revolute", "base", "a"),
                ("j2", "revolute", "a", "b"),
                ("back", "fixed", "b", "base"),
            ],
        );
        let (source, element, reason) = urdf_error(&through_root, &ChainSpec::new("base", "b"));
        assert_eq!(source, "arm.urdf");
        assert!(element.starts_with("link '"), "{element}");
        assert!(
            reason.contains("cycle") && reason.contains("'j1'") && reason.contains("'back'"),
            "{reason}"
        );
        // A cycle below a root the chain does not touch.
        let below = robot_of(
            &["base", "tool", "c", "d"],
            &[
                ("j", "revolute", "base", "tool"),
                ("cd", "fixed", "c", "d"),
                ("dc", "fixed", "d", "c"),
            ],
        );
        let (_, _, reason) = urdf_error(&below, &ChainSpec::new("base", "tool"));
        assert!(reason.contains("'cd'") && reason.contains("'dc'"), "{reason}");
    }

    #[test]
    fn a_link_with_two_parent_joints_is_refused() {
        let text = robot_of(
            &["base", "a", "tool"],
            &[
                ("j1", "revolute", "base", "a"),
                ("j2", "revolute", "a", "tool"),
                ("again", "revolute", "base", "tool"),
            ],
        );
        let (source, element, reason) = urdf_error(&text, &ChainSpec::new("base", "tool"));
        assert_eq!((source.as_str(), element.as_str()), ("arm.urdf", "joint 'again'"));
        assert!(reason.contains("already has the parent joint 'j2'"), "{reason}");
    }

    #[test]
    fn deeply_nested_xml_is_refused_before_it_is_parsed() {
        let levels = 200_000;
        let text = format!(
            r#"<robot name="r">{}{}</robot>"#,
            "<a>".repeat(levels),
            "</a>".repeat(levels)
        );
        match SpatialArm::from_urdf_str(&text, "deep.urdf", &ChainSpec::new("base", "tool")) {
            Err(Error::Parse { source_name, message }) => {
                assert_eq!(source_name, "deep.urdf");
                assert!(message.contains("nested more than 64 levels"), "{message}");
            }
            other => panic!("expected a parse error, got {other:?}"),
        }
        // At the cap, the scan lets it through to the parser.
        let at_cap = format!(
            "{}{}",
            "<a>".repeat(MAX_URDF_DEPTH),
            "</a>".repeat(MAX_URDF_DEPTH)
        );
        assert!(check_xml_depth(&at_cap, "x").is_ok());
        assert!(check_xml_depth(&format!("<a>{at_cap}</a>"), "x").is_err());
    }

    #[test]
    fn the_depth_scan_reads_tags_only() {
        // One level below the cap: empty elements, closing tags, comments, CDATA, declarations,
        // processing instructions and '>' or "/>" inside attribute values add no level, `<c>`
        // adds the last one.
        let open = "<a>".repeat(MAX_URDF_DEPTH - 1);
        let text = format!(
            "<?xml version=\"1.0\"?><!DOCTYPE r [<!ENTITY e \"<x>\">]>{open}<!-- <b><b><b> -->\
             <![CDATA[<b><b>]]><?pi <b> ?><b/><c x='>' y=\"/>\"></c><d/></a>"
        );
        assert!(check_xml_depth(&text, "x").is_ok());
        assert!(check_xml_depth(&format!("{open}<a><c x='/>'>"), "x").is_err());
        // Unterminated text is left to the parser.
        for junk in ["<a", "<!-- <a>", "<![CDATA[", "<a x='>", "</", "<!DOCTYPE [", ""] {
            assert!(check_xml_depth(junk, "x").is_ok(), "{junk}");
        }
    }

    #[test]
    fn link_inertias_no_rigid_body_has_are_refused_naming_the_link() {
        let good = robot_of(
            &["base", "tool", "side"],
            &[("j", "revolute", "base", "tool"), ("s", "fixed", "tool", "side")],
        );
        let spec = ChainSpec::new("base", "tool");
        assert!(SpatialArm::from_urdf_str(&good, "arm.urdf", &spec).is_ok());
        let diagonal = r#"ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0""#;
        for (what, tensor) in [
            (
                "a negative moment",
                r#"ixx="-0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0""#,
            ),
            (
                "indefinite",
                r#"ixx="0.01" iyy="0.01" izz="0.01" ixy="0.02" ixz="0" iyz="0""#,
            ),
            (
                "one moment above the sum of the others",
                r#"ixx="0.01" iyy="0.01" izz="0.03" ixy="0" ixz="0" iyz="0""#,
            ),
        ] {
            // On the moving body and on a link lumped onto it.
            for link in ["tool", "side"] {
                let start = good.find(&format!(r#"<link name="{link}">"#)).unwrap();
                let at = start + good[start..].find(diagonal).unwrap();
                let bad = format!("{}{tensor}{}", &good[..at], &good[at + diagonal.len()..]);
                let (source, element, reason) = urdf_error(&bad, &spec);
                assert_eq!(source, "arm.urdf", "{what}");
                assert_eq!(element, format!("link '{link}'"), "{what}");
                assert!(reason.contains("not a rigid body's inertia"), "{what}: {reason}");
            }
        }
        // Within the tolerance: a thin rod (one moment 0, the others equal) and a point mass.
        let rod = good.replacen(
            diagonal,
            r#"ixx="0" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0""#,
            2,
        );
        assert!(SpatialArm::from_urdf_str(&rod, "arm.urdf", &spec).is_ok());
        assert!(rigid_body_tensor(&Matrix3::zeros()).is_ok());
    }

    #[test]
    fn a_long_branch_off_the_chain_is_lumped_without_recursion() {
        // 5000 links hanging from the tool, one below the other.
        let n = 5000;
        let mut parts = vec![link("base"), link("tool"), joint("j", "revolute", "base", "tool")];
        let mut parent = "tool".to_string();
        for k in 0..n {
            let name = format!("l{k}");
            parts.push(link(&name));
            parts.push(joint(&format!("f{k}"), "fixed", &parent, &name));
            parent = name;
        }
        let arm =
            SpatialArm::from_urdf_str(&robot(&parts), "long.urdf", &ChainSpec::new("base", "tool")).unwrap();
        assert_eq!(arm.lumped.len(), n);
        assert_eq!(arm.lumped[n - 1], format!("l{}", n - 1));
        assert!((arm.joints[0].body.mass - (n + 1) as f64).abs() < 1e-9);
    }
}
