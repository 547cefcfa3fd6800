//! A spatial arm from URDF on the planners' seam ([`ArmTask`]), whatever it holds of the tool's
//! pose: one branch, the seed configuration's, found for every (s, eta) by Newton from the
//! nearest node of an [`Atlas`] built once by continuation along s and eta from the seed.
//!
//! What differs between the tool-axis task (6 joints, eta the roll about the tool axis) and the
//! full-pose task (7 joints, eta a joint's angle) is the pose solver, [`SeamSolver`]: the Newton
//! system, what eta means at the seed and over which range, and the rates and accelerations the
//! task Jacobian gives. The atlas, the limits, gravity and the dynamics are the same and live
//! here once.
//!
//! The task ignores the planar `PathPoint` the seam passes: its own 3D seam gives the point,
//! tangent and curvature at s (on a tangent-continuous seam only the curvature differs between
//! the two sides of a joint; `at(s)` takes the later piece).

use nalgebra::{Vector3, Vector6};

use crate::collision::SpatialModel;
use crate::error::{Error, Result};
use crate::planar::kinematics::Elbow;
use crate::planar::path::PathPoint;
use crate::spatial::model::SpatialArm;
use crate::spatial::seam::Seam3;
use crate::task::atlas::{Atlas, AtlasGrid, NewtonSettings, Solve};
use crate::task::{ArmTask, JointLimits, Joints, Pose};

/// Newton stops when the norm of the position error (m) and the rotation error (rad) is below
/// this.
pub const IK_TOLERANCE: f64 = 1e-12;

/// The tool-pose Newton iteration: to [`IK_TOLERANCE`], accepted when it stalls within a
/// thousand times that (rounding in the pose), steps of at most 0.5 rad.
pub(crate) const IK_NEWTON: NewtonSettings = NewtonSettings {
    tolerance: IK_TOLERANCE,
    accept: IK_TOLERANCE * 1e3,
    iterations: 100,
    max_step: 0.5,
};

/// Arc-length spacing (m) and bounds of the atlas's path nodes, and its eta nodes over eta's
/// range ([-pi, pi) when eta is periodic).
const ATLAS_SPACING: f64 = 2e-3;
const ATLAS_MIN_NODES: usize = 17;
const ATLAS_MAX_NODES: usize = 513;
const ATLAS_ETA_NODES: usize = 96;
/// How far inside its position limits (rad) every planned pose keeps each joint: the motion
/// between two samples, which the certificate checks against the limits themselves, may bulge a
/// few micro-radians past the samples.
pub const POSITION_MARGIN: f64 = 1e-4;
/// Largest joint motion (rad) between neighbouring atlas nodes or from a node to a query: more
/// means Newton left the branch.
const MAX_JUMP: f64 = 0.5;

/// The pose solver of a [`SpatialSeamTask`]: Newton at (s, eta) ([`Solve`]) and what the task
/// Jacobian gives at a solution.
pub trait SeamSolver<const N: usize>: Solve<N> + Sync {
    /// What a pose keeps to evaluate rates quickly.
    type Cache: Copy + Send + Sync + std::fmt::Debug;

    /// Why a seed is refused when Newton does not reach the seam's start from it.
    const NO_START: &'static str;

    /// The arm.
    fn arm(&self) -> &SpatialArm;

    /// The seam.
    fn seam(&self) -> &Seam3;

    /// The redundancy eta of the seed configuration; an error when `seed` is no configuration of
    /// the arm.
    fn seed_eta(&self, seed: &[f64]) -> Result<f64>;

    /// The atlas's grid with eta's nodes over the range eta takes.
    fn eta_range(&self, grid: AtlasGrid) -> AtlasGrid;

    /// The pose at a solution q at arc length s; `None` at a singularity.
    fn pose_from(&self, s: f64, q: Joints<N>) -> Option<Pose<N, Self::Cache>>;

    /// Joint rates at hand speed `v` and redundancy rate `eta_dot`.
    fn rates(&self, pose: &Pose<N, Self::Cache>, v: f64, eta_dot: f64) -> Joints<N>;

    /// Joint accelerations at constant hand speed `v`, joint rates `qd` (with the tool's
    /// `jdot_qd` = Jdot qd) and redundancy acceleration `eta_ddot`.
    fn accelerations(
        &self,
        pose: &Pose<N, Self::Cache>,
        v: f64,
        qd: &Joints<N>,
        jdot_qd: &Vector6<f64>,
        eta_ddot: f64,
    ) -> Joints<N>;
}

/// A spatial task on the planners' seam ([`ArmTask`]) with the pose solver `T`: one branch, the
/// seed's, each pose by Newton from the nearest node of an atlas over (s, eta), refused where a
/// joint is not [`POSITION_MARGIN`] inside its position limits.
#[derive(Debug, Clone)]
pub struct SpatialSeamTask<T, const N: usize> {
    task: T,
    gravity: Vector3<f64>,
    limits: Vec<JointLimits>,
    atlas: Atlas<N>,
    /// The obstacles and link pairs a pose keeps its clearance from (`[collision]`).
    collision: Option<SpatialModel>,
}

impl<T: SeamSolver<N>, const N: usize> SpatialSeamTask<T, N> {
    /// The joint limits, to hold a torque margin in reserve.
    pub(crate) fn limits_mut(&mut self) -> &mut [JointLimits] {
        &mut self.limits
    }

    /// The task with gravity `gravity` (base frame, m/s^2), the arm's torque limits (+-effort)
    /// and, when `velocity_limits`, its speed limits; the branch is that of `seed`, a
    /// configuration whose tool is near the seam's start at the task's pose.
    pub fn new(task: T, seed: &[f64], gravity: Vector3<f64>, velocity_limits: bool) -> Result<Self> {
        if let Some(v) = gravity.iter().find(|v| !v.is_finite()) {
            return Err(Error::invalid("gravity", v, "must be finite numbers"));
        }
        let eta_seed = task.seed_eta(seed)?;
        let limits = task.arm().joint_limits(velocity_limits);
        check_within_position_limits(task.arm(), &limits, seed)?;
        let no_start = || Error::invalid("seed", format!("{seed:?}"), T::NO_START);
        let first = task
            .solve(0.0, eta_seed, &Joints::<N>::from_column_slice(seed))
            .ok_or_else(no_start)?;
        let grid = task.eta_range(AtlasGrid::along(
            task.seam().length(),
            ATLAS_SPACING,
            ATLAS_MIN_NODES,
            ATLAS_MAX_NODES,
            ATLAS_ETA_NODES,
        ));
        let atlas = Atlas::from_seed(&task, grid, eta_seed, &first, MAX_JUMP).ok_or_else(no_start)?;
        if let Some(s) = atlas.first_unreached_s() {
            let p = task.seam().at(s).position;
            let compact = crate::error::compact;
            return Err(Error::invalid(
                "path.seam",
                format!("s = {} m", compact(s)),
                format!(
                    "the arm leaves its reach here: no configuration on the branch of arm.urdf.seed holds the tool as the task asks at ({}, {}, {}) m, {} m from the base, at any redundancy angle (out of reach, or past a singularity)",
                    compact(p.x),
                    compact(p.y),
                    compact(p.z),
                    compact(p.norm())
                ),
            ));
        }
        check_limits_leave_a_way(task.arm(), &limits, &atlas)?;
        Ok(SpatialSeamTask {
            task,
            gravity,
            limits,
            atlas,
            collision: None,
        })
    }

    /// Prohibits every pose closer to an obstacle, or between two links, than the model's
    /// clearance; refuses a seam along which some atlas station leaves no pose clear.
    pub fn apply_collision(&mut self, model: Option<SpatialModel>) -> Result<()> {
        self.collision = model.filter(|m| !m.is_empty());
        let Some(m) = &self.collision else {
            return Ok(());
        };
        let grid = self.atlas.grid();
        let margin = crate::task::planar::planner_clearance(m.clearance());
        for i in 0..grid.s_nodes {
            let mut best: Option<crate::collision::Closest> = None;
            let mut clear = false;
            for q in (0..grid.eta_nodes).filter_map(|j| self.atlas.node(i, j)) {
                if m.clear(q.as_slice(), margin) {
                    clear = true;
                    break;
                }
                let (a, b) = m.closest_of_angles(q.as_slice());
                let Some(worst) = crate::collision::smallest((a, b)) else {
                    continue;
                };
                if best.is_none_or(|b| worst.distance > b.distance) {
                    best = Some(worst);
                }
            }
            if let (false, Some(best)) = (clear, best) {
                return Err(Error::NoMotionFound {
                    reason: format!(
                        "collision leaves no way along the seam: at s = {:.4} m every orientation brings {}",
                        grid.s_of(i),
                        crate::collision::describe(m.names(&best.pair), &best.pair, m.clearance())
                    ),
                });
            }
        }
        Ok(())
    }

    /// The underlying task.
    pub fn task(&self) -> &T {
        &self.task
    }

    /// The atlas (for tests and diagnostics).
    pub fn atlas(&self) -> &Atlas<N> {
        &self.atlas
    }
}

/// Refuses a seed with a joint outside its position limits: the branch must start where the arm
/// may be.
fn check_within_position_limits(arm: &SpatialArm, limits: &[JointLimits], seed: &[f64]) -> Result<()> {
    let outside = limits
        .iter()
        .zip(seed)
        .zip(arm.joints())
        .enumerate()
        .find(|(_, ((l, q), _))| !l.admits_position(**q));
    match outside {
        None => Ok(()),
        Some((i, ((l, &q), joint))) => Err(Error::invalid(
            "seed",
            format!("{seed:?}"),
            format!(
                "joint {} ('{}') is at {q} rad, outside its position limits [{}, {}] rad",
                i + 1,
                joint.name,
                l.position_min,
                l.position_max
            ),
        )),
    }
}

/// Refuses, before any search, a seam on which the position limits leave no way: an arc length
/// where no node of the atlas (every eta sampled on the seed's branch) keeps every joint within
/// its limits. The message names the joint that is out of its limits at most of those nodes.
fn check_limits_leave_a_way<const N: usize>(
    arm: &SpatialArm,
    limits: &[JointLimits],
    atlas: &Atlas<N>,
) -> Result<()> {
    let grid = atlas.grid();
    for i in 0..grid.s_nodes {
        let mut outside = vec![0_usize; limits.len()];
        let mut reached = 0;
        let mut admitted = false;
        for q in (0..grid.eta_nodes).filter_map(|j| atlas.node(i, j)) {
            reached += 1;
            let mut within = true;
            for ((l, &qi), count) in limits.iter().zip(q.iter()).zip(outside.iter_mut()) {
                if !l.admits_position_inside(qi, POSITION_MARGIN) {
                    *count += 1;
                    within = false;
                }
            }
            if within {
                admitted = true;
                break;
            }
        }
        if admitted || reached == 0 {
            continue;
        }
        let (joint, count) = outside
            .iter()
            .enumerate()
            .max_by_key(|&(k, c)| (*c, std::cmp::Reverse(k)))
            .map(|(k, &c)| (k, c))
            .unwrap_or((0, 0));
        let l = &limits[joint];
        return Err(Error::NoMotionFound {
            reason: format!(
                "the joints' position limits leave no way along the seam: at s = {:.4} m none of the {reached} \
                 redundancy values reached on the seed's branch keeps every joint within its limits \
                 (joint {} '{}' is outside [{}, {}] rad at {count} of them)",
                grid.s_of(i),
                joint + 1,
                arm.joints()[joint].name,
                l.position_min,
                l.position_max
            ),
        });
    }
    Ok(())
}

impl<T: SeamSolver<N>, const N: usize> ArmTask<N> for SpatialSeamTask<T, N> {
    type Cache = T::Cache;

    fn limits(&self) -> &[JointLimits] {
        &self.limits
    }

    fn branches(&self) -> &[Elbow] {
        &[Elbow::Positive]
    }

    fn has_gravity(&self) -> bool {
        self.gravity != Vector3::zeros()
    }

    fn redundancy(&self) -> usize {
        1
    }

    fn angles_up_to_turns(&self) -> bool {
        false
    }

    fn pose(&self, s: f64, _point: &PathPoint, eta: f64, branch: Elbow) -> Option<Pose<N, T::Cache>> {
        if branch != Elbow::Positive {
            return None;
        }
        let q = self.atlas.solve(&self.task, s, eta)?;
        let within = self
            .limits
            .iter()
            .zip(q.iter())
            .all(|(l, &qi)| l.admits_position_inside(qi, POSITION_MARGIN));
        if !within {
            return None;
        }
        if let Some(m) = &self.collision
            && !m.clear(
                q.as_slice(),
                crate::task::planar::planner_clearance(m.clearance()),
            )
        {
            return None;
        }
        self.task.pose_from(s, q)
    }

    fn joint_rates(&self, pose: &Pose<N, T::Cache>, _point: &PathPoint, v: f64, eta_dot: f64) -> Joints<N> {
        self.task.rates(pose, v, eta_dot)
    }

    fn joint_accelerations(
        &self,
        pose: &Pose<N, T::Cache>,
        _point: &PathPoint,
        v: f64,
        qd: &Joints<N>,
        eta_ddot: f64,
    ) -> Joints<N> {
        let jdot_qd = self
            .task
            .arm()
            .jdot_qd(pose.q.as_slice(), qd.as_slice())
            .unwrap_or_else(|_| Vector6::repeat(f64::NAN));
        self.task.accelerations(pose, v, qd, &jdot_qd, eta_ddot)
    }

    fn torques(
        &self,
        pose: &Pose<N, T::Cache>,
        qd: &Joints<N>,
        qdd: &Joints<N>,
        with_gravity: bool,
    ) -> Joints<N> {
        let g = if with_gravity {
            self.gravity
        } else {
            Vector3::zeros()
        };
        let tau = self
            .task
            .arm()
            .rnea_unchecked(pose.q.as_slice(), qd.as_slice(), qdd.as_slice(), &g);
        Joints::<N>::from_iterator(tau.iter().copied())
    }
}
