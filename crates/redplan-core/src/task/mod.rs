//! The seam between arms and planners (docs/design.md, "The seam"): an arm whose hand follows a
//! path with a task that leaves at most one redundant degree of freedom, seen through a scalar
//! redundancy eta.
//!
//! Every planner, the prohibited-area bounds, the profiles and the motion writer see an arm only
//! through [`ArmTask`]: inverse kinematics at (path point, eta, branch), the joint rates and
//! accelerations that a hand speed v and eta's rates imply, the unit null vector U of the task
//! Jacobian, inverse dynamics and the joint limits. Whatever the arm, the paper's quantities carry
//! over: Ra = U^T qdd, tau = c1 Ra + c2, F <= Ra <= G, and without gravity tau = v^2 b(s).
//!
//! A task is built once, where a scenario is prepared ([`prepare`]); that is also the one place
//! that answers "can this arm and task be planned?".

pub mod atlas;
pub mod full_pose;
pub mod path;
pub mod planar;
pub mod spatial_seam;
pub mod tool_axis;

use nalgebra::SVector;

use crate::error::{Error, Result};

use crate::planar::kinematics::Elbow;
use crate::planar::path::{Path, PathPoint};
use crate::scenario::Scenario;
use crate::task::path::ScenarioPath;

pub use planar::{PlanarCache, PlanarTask};

pub use full_pose::{FullPoseCache, FullPoseSeamTask, FullPoseTask};
pub use spatial_seam::{SeamSolver, SpatialSeamTask};
pub use tool_axis::{SpatialCache, ToolAxisSeamTask, ToolAxisTask};

/// A vector with one entry per joint.
pub type Joints<const N: usize> = SVector<f64, N>;

pub use crate::limits::JointLimits;

/// The configuration at one path point and redundancy, with what a task keeps to evaluate rates
/// and torques there quickly (`cache`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose<const N: usize, C> {
    /// Joint angles.
    pub q: Joints<N>,
    /// Unit vector spanning the null space of the task Jacobian (zero when the task leaves no
    /// redundancy). A smooth function of q, so its sign never flips along a motion.
    pub null: Joints<N>,
    /// The joint motion one unit of eta buys at a fixed path point: d qd / d eta_dot =
    /// d qdd / d eta_ddot, parallel to `null` (zero without redundancy).
    pub eta_column: Joints<N>,
    /// Task-specific data (link directions, factorised Jacobians).
    pub cache: C,
}

/// Joint position, velocity and acceleration, with the null vector they were computed with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointState<const N: usize> {
    /// Joint angles.
    pub q: Joints<N>,
    /// Joint rates.
    pub qd: Joints<N>,
    /// Joint accelerations.
    pub qdd: Joints<N>,
    /// Unit null-space vector U at q.
    pub null: Joints<N>,
}

impl<const N: usize> JointState<N> {
    /// The redundant velocity Rv = U^T qd.
    pub fn rv(&self) -> f64 {
        self.null.dot(&self.qd)
    }

    /// The redundant acceleration Ra = U^T qdd.
    pub fn ra(&self) -> f64 {
        self.null.dot(&self.qdd)
    }
}

/// An arm on a path whose task leaves `redundancy()` (0 or 1) degrees of freedom, the remaining
/// one (if any) parametrised by eta.
pub trait ArmTask<const N: usize>: Sync {
    /// What [`Pose::cache`] holds.
    type Cache: Copy + Send + Sync + std::fmt::Debug;

    /// The limits of the N joints.
    fn limits(&self) -> &[JointLimits];

    /// The inverse-kinematics branches a plan may stay on.
    fn branches(&self) -> &[Elbow];

    /// True when gravity acts on the arm (torques then do not scale with v^2).
    fn has_gravity(&self) -> bool;

    /// Degrees of freedom the task leaves: 1, or 0 when the joint path is fixed by the task.
    fn redundancy(&self) -> usize;

    /// True when [`ArmTask::pose`] gives joint angles only up to whole turns (a planar arm in
    /// closed form): the written motion then starts with the first joint in (-pi, pi]. False
    /// when the angles are the joints' own positions, which their position limits apply to.
    fn angles_up_to_turns(&self) -> bool {
        true
    }

    /// The tool frame's orientation at q as a unit quaternion [x, y, z, w], its sign nearest
    /// `previous`; `None` for a planar arm, whose plans write none.
    fn tool_orientation(&self, _q: &[f64], _previous: Option<&[f64; 4]>) -> Option<[f64; 4]> {
        None
    }

    /// The configuration at arc length `s` (whose path point, left or right limit at a path
    /// joint, is `point`) with redundancy eta on a branch; `None` out of reach, at a singularity
    /// or off the branch.
    fn pose(&self, s: f64, point: &PathPoint, eta: f64, branch: Elbow) -> Option<Pose<N, Self::Cache>>;

    /// [`ArmTask::pose`] for callers that never read `q` (the paper planner's inner loop: rates,
    /// accelerations and torques come from the cache): a task may skip computing the angles
    /// and leave `q` as NaN.
    fn pose_for_rates(
        &self,
        s: f64,
        point: &PathPoint,
        eta: f64,
        branch: Elbow,
    ) -> Option<Pose<N, Self::Cache>> {
        self.pose(s, point, eta, branch)
    }

    /// Joint rates at hand speed `v` (along the path) and redundancy rate `eta_dot`.
    fn joint_rates(&self, pose: &Pose<N, Self::Cache>, point: &PathPoint, v: f64, eta_dot: f64) -> Joints<N>;

    /// Joint accelerations at hand speed `v` (constant), joint rates `qd` and redundancy
    /// acceleration `eta_ddot`.
    fn joint_accelerations(
        &self,
        pose: &Pose<N, Self::Cache>,
        point: &PathPoint,
        v: f64,
        qd: &Joints<N>,
        eta_ddot: f64,
    ) -> Joints<N>;

    /// Inverse dynamics M(q) qdd + H(q, qd), plus gravity when `with_gravity`.
    fn torques(
        &self,
        pose: &Pose<N, Self::Cache>,
        qd: &Joints<N>,
        qdd: &Joints<N>,
        with_gravity: bool,
    ) -> Joints<N>;

    /// The full joint state at hand speed `v`.
    fn joint_state(
        &self,
        pose: &Pose<N, Self::Cache>,
        point: &PathPoint,
        v: f64,
        eta_dot: f64,
        eta_ddot: f64,
    ) -> JointState<N> {
        let qd = self.joint_rates(pose, point, v, eta_dot);
        let qdd = self.joint_accelerations(pose, point, v, &qd, eta_ddot);
        JointState {
            q: pose.q,
            qd,
            qdd,
            null: pose.null,
        }
    }

    /// The torques of [`ArmTask::torques`] over the scenario's box of model errors
    /// (`planner.model_error`): the centre's torque and each parameter's weighted regressor
    /// column. `None` when the task plans against the nominal model.
    fn torque_spread(
        &self,
        _pose: &Pose<N, Self::Cache>,
        _qd: &Joints<N>,
        _qdd: &Joints<N>,
        _with_gravity: bool,
    ) -> Option<crate::planar::robust::TorqueSpread<N>> {
        None
    }

    /// True when the task plans against the worst case of a model-error box.
    fn is_robust(&self) -> bool {
        false
    }

    /// True when torques scale with v^2 along a geometric path (no gravity, no joint speed
    /// limits), so a profile's fastest speed follows from its torques at unit speed.
    fn homogeneous(&self) -> bool {
        !self.has_gravity() && self.limits().iter().all(|l| l.velocity_max.is_none())
    }
}

/// The task a scenario's arm has on its path, built and checked once: the only place that
/// decides whether a scenario can be planned.
#[derive(Debug, Clone)]
pub enum PreparedTask {
    /// A planar 2-joint task (the hand point alone leaves no redundancy).
    Planar2(PlanarTask<2>),
    /// A planar 3-joint task (the paper's arm; or the hand angle held too, with no redundancy).
    Planar3(PlanarTask<3>),
    /// A planar 4-joint task with the hand angle held.
    Planar4(PlanarTask<4>),
    /// A spatial 6-axis arm from URDF holding the tool point and tool axis, roll free.
    Spatial6(Box<ToolAxisSeamTask>),
    /// A spatial 7-axis arm from URDF holding the tool's full pose, eta a joint's angle.
    Spatial7(Box<FullPoseSeamTask>),
}

/// Runs `$body` with `$t` bound to the concrete task inside a [`PreparedTask`] (each arm size is
/// its own monomorphised code, so the planar 3-link arm runs on fixed-size vectors).
#[macro_export]
macro_rules! with_task {
    ($prepared:expr, $t:ident => $body:expr) => {
        match $prepared {
            $crate::task::PreparedTask::Planar2($t) => $body,
            $crate::task::PreparedTask::Planar3($t) => $body,
            $crate::task::PreparedTask::Planar4($t) => $body,
            $crate::task::PreparedTask::Spatial6(boxed) => {
                let $t = &**boxed;
                $body
            }
            $crate::task::PreparedTask::Spatial7(boxed) => {
                let $t = &**boxed;
                $body
            }
        }
    };
}

impl PreparedTask {
    /// Degrees of freedom the task leaves (0 or 1).
    pub fn redundancy(&self) -> usize {
        with_task!(self, t => t.redundancy())
    }

    /// The joint count n.
    pub fn dof(&self) -> usize {
        with_task!(self, t => t.limits().len())
    }

    /// The same task planning against `factor` (in (0, 1]) of every torque limit it plans
    /// against now: a search for a motion with that much torque left in reserve.
    pub fn with_torques_scaled(&self, factor: f64) -> PreparedTask {
        let mut scaled = self.clone();
        let limits = match &mut scaled {
            PreparedTask::Planar2(t) => t.limits_mut(),
            PreparedTask::Planar3(t) => t.limits_mut(),
            PreparedTask::Planar4(t) => t.limits_mut(),
            PreparedTask::Spatial6(t) => t.limits_mut(),
            PreparedTask::Spatial7(t) => t.limits_mut(),
        };
        JointLimits::reserve(limits, 1.0 - factor);
        scaled
    }

    /// The task inside, when it is of type `T` (the planners, generic over the task, pair it
    /// with another task of the same scenario this way).
    pub fn as_task<T: 'static>(&self) -> Option<&T> {
        let inner: &dyn std::any::Any = match self {
            PreparedTask::Planar2(t) => t,
            PreparedTask::Planar3(t) => t,
            PreparedTask::Planar4(t) => t,
            PreparedTask::Spatial6(t) => &**t,
            PreparedTask::Spatial7(t) => &**t,
        };
        inner.downcast_ref()
    }

    /// The seed configuration a spatial task's branch starts from (the scenario's, or the one
    /// it found when the scenario gives none); `None` for a planar task.
    pub fn seed(&self) -> Option<&[f64]> {
        match self {
            PreparedTask::Spatial6(t) => Some(t.seed()),
            PreparedTask::Spatial7(t) => Some(t.seed()),
            _ => None,
        }
    }
}

/// Validates the scenario and builds its task: the arm, the path and the task section must fit
/// together, leaving 0 or 1 redundant degrees of freedom.
pub fn prepare(scenario: &Scenario) -> Result<(PreparedTask, ScenarioPath)> {
    scenario.validate()?;
    clear_configurations(scenario)?;
    if let Some(urdf) = scenario.arm.urdf() {
        let seam = scenario.build_seam()?;
        let task = build_spatial(scenario, urdf, &seam)?;
        return Ok((task, ScenarioPath::Spatial(seam)));
    }
    let path = scenario.build_path()?;
    let task = build(scenario, &path)?;
    Ok((task, ScenarioPath::Planar(path)))
}

/// The task of a planar scenario on its path travelled the other way ([`Path::reversed`], built
/// from the scenario's `path`), with eta meaning the same configuration at the same point: the
/// absolute angle of link 3, a hand angle held to the world kept, one held to the tangent turned
/// by pi (the reversed tangent points the other way). So the time reversal of a motion of the
/// reversed task ([`crate::motion::Motion::reversed`]) is one of the scenario's task with the same
/// joint path. `None` for a spatial arm, whose tool frame and redundancy follow the seam's sense.
pub fn prepare_reversed(scenario: &Scenario, path: &Path) -> Result<Option<(PreparedTask, Path)>> {
    if scenario.arm.urdf().is_some() {
        return Ok(None);
    }
    let reversed = path.reversed();
    let mut turned = scenario.clone();
    if let crate::scenario::TaskSpec::PositionAndAngle {
        angle,
        relative_to: crate::scenario::AngleReference::Tangent,
    } = &mut turned.task
    {
        *angle = crate::angle::wrap_angle(*angle + std::f64::consts::PI);
    }
    Ok(Some((build(&turned, &reversed)?, reversed)))
}

/// Refuses a `run.start` or `run.end` closer to an obstacle, or its links closer to each other,
/// than the collision clearance.
fn clear_configurations(scenario: &Scenario) -> Result<()> {
    if scenario.run.configurations().next().is_none() {
        return Ok(());
    }
    let Some(model) = crate::collision::Model::of(scenario)? else {
        return Ok(());
    };
    for (field, q) in scenario.run.configurations() {
        if let Some(c) = model.too_close(q) {
            return Err(Error::invalid(
                field,
                crate::scenario::run::list_text(q),
                format!(
                    "puts {} ({} m away)",
                    crate::collision::describe(model.names(&c.pair), &c.pair, model.clearance()),
                    crate::error::compact(c.distance)
                ),
            ));
        }
    }
    Ok(())
}

impl PreparedTask {
    /// Applies the scenario's torque margin and model-error box to a built task.
    fn with_torque_settings(mut self, scenario: &Scenario) -> Result<Self> {
        let margin = scenario.planner.torque_margin;
        match &mut self {
            PreparedTask::Planar2(t) => {
                t.apply_torque_settings(margin, scenario.planner.model_error.as_ref())?
            }
            PreparedTask::Planar3(t) => {
                t.apply_torque_settings(margin, scenario.planner.model_error.as_ref())?
            }
            PreparedTask::Planar4(t) => {
                t.apply_torque_settings(margin, scenario.planner.model_error.as_ref())?
            }
            PreparedTask::Spatial6(t) => JointLimits::reserve(t.limits_mut(), margin),
            PreparedTask::Spatial7(t) => JointLimits::reserve(t.limits_mut(), margin),
        }
        Ok(self)
    }
}

/// Builds the task of a validated spatial scenario: the IK atlas by continuation from the seed,
/// which is where a seam out of the arm's reach (or through a singularity) is found.
fn build_spatial(
    scenario: &Scenario,
    urdf: &crate::spatial::UrdfArmSpec,
    seam: &crate::spatial::Seam3,
) -> Result<PreparedTask> {
    let arm = urdf.load()?;
    let arm_for_collision = arm.clone();
    if scenario.planner.elbow != crate::scenario::ElbowChoice::Positive {
        return Err(Error::invalid(
            "planner.elbow",
            format!("{:?}", scenario.planner.elbow).to_lowercase(),
            "a spatial arm stays on the branch of arm.urdf.seed: set planner.elbow = \"positive\"",
        ));
    }
    let gravity = nalgebra::Vector3::from(urdf.gravity);
    match scenario.task {
        crate::scenario::TaskSpec::ToolAxis { .. } => {
            let axis = scenario.task.axis_field(seam)?;
            let task = ToolAxisTask::with_axis(arm, seam.clone(), axis)?;
            let collision = spatial_collision(scenario, &arm_for_collision)?;
            let task = if urdf.seed.is_empty() {
                ToolAxisSeamTask::with_found_seed(task, gravity, urdf.velocity_limits, collision)?
            } else {
                let mut task = ToolAxisSeamTask::new(task, &urdf.seed, gravity, urdf.velocity_limits)?;
                task.apply_collision(collision)?;
                task
            };
            PreparedTask::Spatial6(Box::new(task)).with_torque_settings(scenario)
        }
        crate::scenario::TaskSpec::FullPose { roll, eta_joint, .. } => {
            let axis = scenario.task.axis_field(seam)?;
            let task = FullPoseTask::with_axis(arm, seam.clone(), axis, roll, eta_joint.saturating_sub(1))?;
            let collision = spatial_collision(scenario, &arm_for_collision)?;
            let task = if urdf.seed.is_empty() {
                FullPoseSeamTask::with_found_seed(task, gravity, urdf.velocity_limits, collision)?
            } else {
                let mut task = FullPoseSeamTask::new(task, &urdf.seed, gravity, urdf.velocity_limits)?;
                task.apply_collision(collision)?;
                task
            };
            PreparedTask::Spatial7(Box::new(task)).with_torque_settings(scenario)
        }
        _ => Err(Error::invalid(
            "task.kind",
            scenario.task.name(),
            "a spatial arm holds kind = \"tool_axis\" or \"full_pose\"",
        )),
    }
}

/// The spatial arm's collision model of the scenario's `[collision]` section.
fn spatial_collision(
    scenario: &Scenario,
    arm: &crate::spatial::SpatialArm,
) -> Result<Option<crate::collision::SpatialModel>> {
    scenario
        .collision
        .as_ref()
        .map(|spec| crate::collision::SpatialModel::new(arm, spec))
        .transpose()
}

/// Builds the task of an already validated scenario.
fn build(scenario: &Scenario, path: &Path) -> Result<PreparedTask> {
    let arm = scenario.planar_arm("a planar task")?;
    let n = arm.dof();
    let dimension = scenario.task.dimension();
    if n < dimension || n - dimension > 1 {
        return Err(Error::invalid(
            "task",
            scenario.task.name(),
            format!(
                "an arm with {n} joints and a task of dimension {dimension} leaves {} redundant degrees of freedom; the planners need 0 or 1 (use {} or {} joints, or another task)",
                n as i64 - dimension as i64,
                dimension,
                dimension + 1
            ),
        ));
    }
    let collision = crate::collision::PlanarModel::of(scenario)?;
    let task = match n {
        2 => PreparedTask::Planar2(planar_task(arm, scenario, path, collision)?),
        3 => PreparedTask::Planar3(planar_task(arm, scenario, path, collision)?),
        4 => PreparedTask::Planar4(planar_task(arm, scenario, path, collision)?),
        _ => unreachable_arm(n)?,
    };
    task.with_torque_settings(scenario)
}

/// A planar task on the scenario's branches, keeping its clearance from the obstacles.
fn planar_task<const N: usize>(
    arm: &crate::planar::arm::Arm,
    scenario: &Scenario,
    path: &Path,
    collision: Option<crate::collision::PlanarModel>,
) -> Result<PlanarTask<N>> {
    let mut task = PlanarTask::new(arm, &scenario.task, path, scenario.planner.elbow.branches())?;
    task.apply_collision(collision, path)?;
    Ok(task)
}

fn unreachable_arm(n: usize) -> Result<PreparedTask> {
    Err(Error::invalid(
        "arm.links",
        n,
        "a planar task has dimension 2 (hand point) or 3 (hand point and angle), so the arm needs 2 to 4 links",
    ))
}
