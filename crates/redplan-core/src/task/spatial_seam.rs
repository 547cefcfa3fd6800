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
//! The task takes the point, tangent and curvature at s from its own 3D seam; of the planar
//! `PathPoint` the planners pass it reads only which side of a joint it stands on
//! ([`crate::task::path::left_limit`]): a seam is tangent-continuous and its tool axis turns at
//! one rate along it (a leaning axis on a seam whose curvature jumps is refused), so only the
//! curvature, hence the joint accelerations, differ between the two sides.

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
pub use crate::limits::POSITION_MARGIN;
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

    /// The arc length a pose was solved at.
    fn arc_length(&self, pose: &Pose<N, Self::Cache>) -> f64;

    /// Joint rates at hand speed `v` and redundancy rate `eta_dot`.
    fn rates(&self, pose: &Pose<N, Self::Cache>, v: f64, eta_dot: f64) -> Joints<N>;

    /// Joint accelerations at constant hand speed `v`, joint rates `qd` (with the tool's
    /// `jdot_qd` = Jdot qd) and redundancy acceleration `eta_ddot`, the seam's curvature vector
    /// f'' at the pose's arc length being `curvature` (from the side of a joint the planner asks).
    fn accelerations(
        &self,
        pose: &Pose<N, Self::Cache>,
        curvature: &Vector3<f64>,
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
    seed: Vec<f64>,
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
            seed: seed.to_vec(),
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

    /// [`SpatialSeamTask::new`] and [`SpatialSeamTask::apply_collision`] from a seed the task
    /// finds itself ([`seed_candidates`]): the first candidate, best first, whose branch reaches
    /// the whole seam and leaves a pose clear of the obstacles at every station. A seam whose
    /// start no candidate holds is refused naming `path.seam`; when every candidate's branch
    /// fails, the best candidate's error is returned.
    pub fn with_found_seed(
        task: T,
        gravity: Vector3<f64>,
        velocity_limits: bool,
        collision: Option<SpatialModel>,
    ) -> Result<Self>
    where
        T: Clone,
    {
        let limits = task.arm().joint_limits(velocity_limits);
        let candidates = seed_candidates(&task, &limits);
        let mut first_failure = None;
        for seed in candidates.iter().take(SEED_TRIES) {
            let found =
                SpatialSeamTask::new(task.clone(), seed, gravity, velocity_limits).and_then(|mut t| {
                    t.apply_collision(collision.clone())?;
                    Ok(t)
                });
            match found {
                Ok(t) => return Ok(t),
                Err(e) => {
                    first_failure.get_or_insert(e);
                }
            }
        }
        Err(first_failure.unwrap_or_else(|| {
            let p = task.seam().at(0.0).position;
            let compact = crate::error::compact;
            Error::invalid(
                "path.seam",
                "s = 0 m",
                format!(
                    "no configuration within the joints' position limits holds the tool as the task asks at the seam's start ({}, {}, {}) m (searched from {} starting configurations; out of reach, or give arm.urdf.seed)",
                    compact(p.x),
                    compact(p.y),
                    compact(p.z),
                    seed_starts(&limits).len()
                ),
            )
        }))
    }

    /// The seed configuration the branch starts from (given, or found).
    pub fn seed(&self) -> &[f64] {
        &self.seed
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

/// Angles per joint the seed search starts from, as fractions of the joint's range within one
/// turn ([-pi, pi] cut to its limits).
const SEED_FRACTIONS: [f64; 3] = [1.0 / 6.0, 0.5, 5.0 / 6.0];
/// Candidates whose branch [`SpatialSeamTask::with_found_seed`] tries, best first.
const SEED_TRIES: usize = 6;
/// A joint closer to a limit than this fraction of its range lowers a candidate's score.
const SEED_LIMIT_FRACTION: f64 = 0.1;
/// Two solutions closer than this (rad, largest joint difference) are one.
const SEED_SAME: f64 = 1e-6;

/// The grid of starting configurations of the seed search: every combination of
/// [`SEED_FRACTIONS`] of each joint's range, in a fixed order.
fn seed_starts(limits: &[JointLimits]) -> Vec<Vec<f64>> {
    let pi = std::f64::consts::PI;
    let mut starts = vec![Vec::with_capacity(limits.len())];
    for l in limits {
        let (lo, hi) = (l.position_min.max(-pi), l.position_max.min(pi));
        starts = starts
            .into_iter()
            .flat_map(|start| {
                SEED_FRACTIONS.iter().map(move |f| {
                    let mut next = start.clone();
                    next.push(lo + f * (hi - lo));
                    next
                })
            })
            .collect();
    }
    starts
}

/// Seeds for a task whose scenario gives none, best first: damped Newton onto the seam's first
/// pose (at the redundancy each start already has) from every start of [`seed_starts`], keeping
/// the solutions [`POSITION_MARGIN`] inside the position limits and off singularities, ranked by
/// manipulability sqrt(det(J J^T)), lowered where a joint is within [`SEED_LIMIT_FRACTION`] of
/// its range from a limit. Serial and from fixed starts: the same scenario gets the same seed.
pub fn seed_candidates<T: SeamSolver<N>, const N: usize>(task: &T, limits: &[JointLimits]) -> Vec<Vec<f64>> {
    let mut found: Vec<(f64, Vec<f64>)> = Vec::new();
    for start in seed_starts(limits) {
        let Ok(eta) = task.seed_eta(&start) else {
            continue;
        };
        let Some(q) = task.solve(0.0, eta, &Joints::<N>::from_column_slice(&start)) else {
            continue;
        };
        let q: Vec<f64> = q.iter().copied().collect();
        if !limits
            .iter()
            .zip(&q)
            .all(|(l, &qi)| l.admits_position_inside(qi, POSITION_MARGIN))
        {
            continue;
        }
        let Ok(j) = task.arm().jacobian(&q) else {
            continue;
        };
        let manipulability = (&j * j.transpose()).determinant().max(0.0).sqrt();
        if !(manipulability.is_finite() && manipulability > 0.0) {
            continue;
        }
        let clearance = limits
            .iter()
            .zip(&q)
            .map(|(l, &qi)| {
                let range = l.position_max - l.position_min;
                if range.is_finite() {
                    (qi - l.position_min).min(l.position_max - qi) / range
                } else {
                    0.5
                }
            })
            .fold(f64::INFINITY, f64::min);
        let score = manipulability * (clearance / SEED_LIMIT_FRACTION).min(1.0);
        let same = |other: &Vec<f64>| other.iter().zip(&q).all(|(a, b)| (a - b).abs() < SEED_SAME);
        if !found.iter().any(|(_, other)| same(other)) {
            found.push((score, q));
        }
    }
    // A stable sort: equal scores keep the starts' order.
    found.sort_by(|a, b| b.0.total_cmp(&a.0));
    found.into_iter().map(|(_, q)| q).collect()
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
/// its limits.
fn check_limits_leave_a_way<const N: usize>(
    arm: &SpatialArm,
    limits: &[JointLimits],
    atlas: &Atlas<N>,
) -> Result<()> {
    let grid = atlas.grid();
    let stations = (0..grid.s_nodes).map(|i| {
        let reached: Vec<[f64; N]> = (0..grid.eta_nodes)
            .filter_map(|j| atlas.node(i, j))
            .map(Into::into)
            .collect();
        (grid.s_of(i), reached)
    });
    crate::limits::check_limits_leave_a_way(
        limits,
        false,
        "on the seed's branch",
        |k| format!("joint {} '{}'", k + 1, arm.joints()[k].name),
        stations,
    )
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

    fn tool_orientation(&self, q: &[f64], previous: Option<&[f64; 4]>) -> Option<[f64; 4]> {
        self.task.arm().tool_quaternion(q, previous).ok()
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
            .all(|(l, &qi)| l.admits_planned(qi, false));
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
        point: &PathPoint,
        v: f64,
        qd: &Joints<N>,
        eta_ddot: f64,
    ) -> Joints<N> {
        let jdot_qd = self
            .task
            .arm()
            .jdot_qd(pose.q.as_slice(), qd.as_slice())
            .unwrap_or_else(|_| Vector6::repeat(f64::NAN));
        let seam = self.task.seam();
        let s = self.task.arc_length(pose);
        let curvature = if crate::task::path::on_tangent_line(point) {
            Vector3::zeros()
        } else if crate::task::path::left_limit(point) {
            seam.at_left(s).curvature
        } else {
            seam.at(s).curvature
        };
        self.task
            .accelerations(pose, &curvature, v, qd, &jdot_qd, eta_ddot)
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
