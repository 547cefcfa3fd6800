//! Planar serial arms on planar paths: the task holds the hand point on the path, and optionally
//! the hand's angle (relative to the path tangent or to the world).
//!
//! The redundancy coordinate eta is the absolute angle of link 3 (theta_3 = q1 + q2 + q3): the hand
//! orientation of the paper's 3-link arm, and for a 4-link arm holding its hand angle the angle of
//! the link before the last. With C(q) = [task(q) - x(s); theta_3(q) - eta] = 0 the augmented
//! Jacobian A = [J_task; w^T] (w = 1 1 1 0 ...) gives the joint motion exactly:
//! `qd = A^-1 [x' v; eta_dot]`, `qdd = A^-1 [x'' v^2 - Jdot qd; eta_ddot]` (docs/design.md,
//! "General arms"). Without redundancy A = J_task is square and eta plays no part.
//!
//! Inverse kinematics: the paper's 3-link arm has a closed form ([`Arm3`]); every other task uses
//! Newton's method from the nearest node of an atlas of solutions ([`crate::task::atlas`]) built
//! once per branch by continuation along s and eta. A branch is the sign of q2 (the elbow of the
//! first two links).

use std::f64::consts::{PI, TAU};

use nalgebra::SMatrix;

use crate::angle::wrap_angle;
use crate::collision::PlanarModel;
use crate::error::{Error, Result};
use crate::planar::arm::Arm;
use crate::planar::dynamics::inverse_dynamics_from_directions;
use crate::planar::kinematics::{Arm3, Elbow};
use crate::planar::path::{Path, PathPoint};
use crate::planar::robust::{MAX_PARAMS, ModelError, ParameterBox, TorqueSpread, regressor_from_directions};
use crate::scenario::{AngleReference, TaskSpec};
use crate::task::atlas::{Atlas, AtlasGrid, Solve};
use crate::task::{ArmTask, JointLimits, Joints, Pose};

/// What a planar pose keeps: the link directions (cos theta_i, sin theta_i) for the RNEA and the
/// Jacobian terms, and A^-1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarCache<const N: usize> {
    /// Unit directions of the links.
    pub directions: [[f64; 2]; N],
    /// Inverse of the augmented Jacobian.
    pub a_inv: SMatrix<f64, N, N>,
}

/// The hand angle a task holds.
#[derive(Debug, Clone, Copy, PartialEq)]
struct HeldAngle {
    /// Angle (rad) relative to the reference.
    angle: f64,
    reference: AngleReference,
}

impl HeldAngle {
    /// The hand's absolute angle at a path point and its derivative d/ds (the signed curvature
    /// when held to the tangent; the paths' curvature is constant on every piece, so the second
    /// derivative is zero).
    fn at(&self, point: &PathPoint) -> (f64, f64) {
        match self.reference {
            AngleReference::World => (self.angle, 0.0),
            AngleReference::Tangent => {
                let t = point.tangent;
                let kappa = t.x * point.curvature.y - t.y * point.curvature.x;
                (t.y.atan2(t.x) + self.angle, kappa)
            }
        }
    }
}

/// How a planar task solves its inverse kinematics.
#[derive(Debug, Clone)]
enum Ik<const N: usize> {
    /// The paper's 3-link arm with the hand point held: closed form.
    ClosedForm(Arm3),
    /// Newton's method from an atlas of solutions per branch (in `Elbow::BOTH` order; `None` for
    /// a branch the task does not plan on).
    Newton([Option<Atlas<N>>; 2]),
}

/// A planar arm with its task on one path.
#[derive(Debug, Clone)]
pub struct PlanarTask<const N: usize> {
    arm: Arm,
    /// Link lengths, as a fixed-size array for the hot loops.
    lengths: [f64; N],
    limits: Vec<JointLimits>,
    branches: Vec<Elbow>,
    held: Option<HeldAngle>,
    /// Rows of A: 2 hand rows, the angle row when held, the eta row when redundant.
    redundant: bool,
    ik: Ik<N>,
    /// The box of base parameters a robust plan holds against (`planner.model_error`).
    parameter_box: Option<ParameterBox>,
    /// True when some joint has a position limit: every pose then computes its angles and
    /// refuses one that puts a joint outside.
    position_limited: bool,
    /// The obstacles and link pairs a pose keeps its clearance from (`[collision]`).
    collision: Option<PlanarModel>,
}

/// Link whose absolute angle is eta (0-based).
const ETA_LINK: usize = 2;

impl<const N: usize> PlanarTask<N> {
    /// The task of `arm` following `path` under `spec`, on the given branches. The paper's
    /// 3-link arm with the hand point held gets the closed-form IK.
    pub fn new(arm: &Arm, spec: &TaskSpec, path: &Path, branches: &[Elbow]) -> Result<Self> {
        Self::build(arm, spec, path, branches, true)
    }

    /// Like [`PlanarTask::new`] but always with Newton's IK (to check it against the closed form).
    pub fn with_newton_ik(arm: &Arm, spec: &TaskSpec, path: &Path, branches: &[Elbow]) -> Result<Self> {
        Self::build(arm, spec, path, branches, false)
    }

    fn build(arm: &Arm, spec: &TaskSpec, path: &Path, branches: &[Elbow], closed_form: bool) -> Result<Self> {
        if arm.dof() != N {
            return Err(Error::invalid(
                "arm.links",
                arm.dof(),
                format!("this task needs {N} links"),
            ));
        }
        let held = match spec {
            TaskSpec::Position => None,
            TaskSpec::PositionAndAngle { angle, relative_to } => Some(HeldAngle {
                angle: *angle,
                reference: *relative_to,
            }),
            TaskSpec::ToolAxis { .. } | TaskSpec::FullPose { .. } => {
                return Err(Error::invalid(
                    "task.kind",
                    spec.name(),
                    "is a task of a spatial arm from URDF, not of a planar arm",
                ));
            }
        };
        let redundant = N == spec.dimension() + 1;
        if !(redundant || N == spec.dimension()) {
            return Err(Error::invalid(
                "task",
                spec.name(),
                format!(
                    "leaves {} redundant degrees of freedom with {N} joints",
                    N as i64 - spec.dimension() as i64
                ),
            ));
        }
        if let Some(h) = held {
            check_held_angle(arm, path, &h)?;
        }
        let mut lengths = [0.0; N];
        for (l, link) in lengths.iter_mut().zip(&arm.links) {
            *l = link.length;
        }
        let mut task = PlanarTask {
            arm: arm.clone(),
            lengths,
            limits: arm.joint_limits(),
            branches: branches.to_vec(),
            held,
            redundant,
            ik: Ik::Newton([None, None]),
            parameter_box: None,
            position_limited: arm.has_position_limits(),
            collision: None,
        };
        task.ik = match Arm3::new(arm) {
            Some(arm3) if closed_form && held.is_none() && N == 3 => Ik::ClosedForm(arm3),
            _ => Ik::Newton(newton_atlases(&task, path)),
        };
        if task.position_limited {
            task.check_limits_leave_a_way(path)?;
        }
        Ok(task)
    }

    /// Refuses, before any search, a path on which the position limits leave no way on any
    /// branch the task plans on: an arc length of the atlas's grid where no redundancy value
    /// keeps every joint inside its limits (up to whole turns).
    fn check_limits_leave_a_way(&self, path: &Path) -> Result<()> {
        let grid = atlas_grid(self, path);
        let mut first_failure = None;
        for &branch in &self.branches {
            let stations = (0..grid.s_nodes).map(|i| {
                let s = grid.s_of(i);
                let point = path.at(s);
                let reached: Vec<[f64; N]> = (0..grid.eta_nodes)
                    .filter_map(|j| match &self.ik {
                        Ik::ClosedForm(arm3) => self
                            .closed_form_pose(arm3, &point, grid.eta_of(j), branch, true)
                            .map(|p| p.q),
                        Ik::Newton(atlases) => atlases[usize::from(branch == Elbow::Negative)]
                            .as_ref()
                            .and_then(|a| a.node(i, j)),
                    })
                    .map(Into::into)
                    .collect();
                (s, reached)
            });
            let reached = format!("on the {} elbow branch", branch.name());
            match crate::limits::check_limits_leave_a_way(
                &self.limits,
                true,
                &reached,
                |k| format!("joint {}", k + 1),
                stations,
            ) {
                Ok(()) => return Ok(()),
                Err(e) => {
                    first_failure.get_or_insert(e);
                }
            }
        }
        first_failure.map_or(Ok(()), Err)
    }

    /// The pose without the position limits: q as the inverse kinematics gives it.
    fn free_pose(
        &self,
        s: f64,
        point: &PathPoint,
        eta: f64,
        branch: Elbow,
    ) -> Option<Pose<N, PlanarCache<N>>> {
        match &self.ik {
            Ik::ClosedForm(arm3) => self.closed_form_pose(arm3, point, eta, branch, true),
            Ik::Newton(atlases) => atlases[usize::from(branch == Elbow::Negative)]
                .as_ref()?
                .seeds(s, eta)
                .find_map(|seed| self.newton(point, eta, branch, &seed)),
        }
    }

    /// Holds `margin` of every torque limit in reserve and, with a model error, plans against
    /// the worst case over its parameter box.
    pub fn apply_torque_settings(&mut self, margin: f64, model_error: Option<&ModelError>) -> Result<()> {
        JointLimits::reserve(&mut self.limits, margin);
        self.parameter_box = model_error
            .map(|e| ParameterBox::of_arm(&self.arm, e))
            .transpose()?;
        Ok(())
    }

    /// The joint limits, to scale the torque limits.
    pub(crate) fn limits_mut(&mut self) -> &mut [JointLimits] {
        &mut self.limits
    }

    /// Prohibits every pose closer to an obstacle, or between two links, than the model's
    /// clearance; refuses a path along which some point leaves no pose clear.
    pub fn apply_collision(&mut self, model: Option<PlanarModel>, path: &Path) -> Result<()> {
        self.collision = model.filter(|m| !m.is_empty());
        match &self.collision {
            Some(m) => check_collision_leaves_a_way(self, m, path),
            None => Ok(()),
        }
    }

    /// True when the pose at the links' `directions` keeps its clearance (with a little to
    /// spare for the motion between the planner's states).
    #[inline]
    fn clear(&self, directions: &[[f64; 2]; N]) -> bool {
        self.collision
            .as_ref()
            .is_none_or(|m| m.clear(directions, planner_clearance(m.clearance())))
    }

    /// The arm.
    pub fn arm(&self) -> &Arm {
        &self.arm
    }

    /// True when the inverse kinematics is the closed form of the paper's arm.
    pub fn closed_form(&self) -> bool {
        matches!(self.ik, Ik::ClosedForm(_))
    }

    /// Rows of the task targets at a path point: (value, d/ds, d2/ds2) for x, y and the held angle.
    #[inline]
    fn targets(&self, point: &PathPoint) -> ([f64; 3], [f64; 3], [f64; 3], usize) {
        let p = point.position;
        let (t, c) = (point.tangent, point.curvature);
        match self.held {
            None => ([p.x, p.y, 0.0], [t.x, t.y, 0.0], [c.x, c.y, 0.0], 2),
            Some(h) => {
                let (angle, rate) = h.at(point);
                ([p.x, p.y, angle], [t.x, t.y, rate], [c.x, c.y, 0.0], 3)
            }
        }
    }

    /// The augmented Jacobian at the link directions.
    #[inline]
    fn augmented(&self, d: &[[f64; 2]; N]) -> SMatrix<f64, N, N> {
        let mut a = SMatrix::<f64, N, N>::zeros();
        // Hand rows: d hand / d q_j = sum over links i >= j of l_i (-sin, cos).
        let (mut x, mut y) = (0.0, 0.0);
        for j in (0..N).rev() {
            let l = self.lengths[j];
            x += l * d[j][0];
            y += l * d[j][1];
            a[(0, j)] = -y;
            a[(1, j)] = x;
        }
        let mut row = 2;
        if self.held.is_some() {
            for j in 0..N {
                a[(row, j)] = 1.0;
            }
            row += 1;
        }
        if self.redundant {
            for j in 0..=ETA_LINK.min(N - 1) {
                a[(row, j)] = 1.0;
            }
        }
        a
    }

    /// The closed-form pose of the paper's arm; without `angles`, q is left NaN (two atan2 saved
    /// where only the link directions are used).
    #[inline]
    fn closed_form_pose(
        &self,
        arm3: &Arm3,
        point: &PathPoint,
        eta: f64,
        branch: Elbow,
        angles: bool,
    ) -> Option<Pose<N, PlanarCache<N>>> {
        let (dirs, (sin_q2, cos_q2)) = arm3.inverse_kinematics_directions(point.position, eta, branch)?;
        let mut q = Joints::<N>::from_element(f64::NAN);
        if angles {
            let q1 = dirs[0][1].atan2(dirs[0][0]);
            let q2 = sin_q2.atan2(cos_q2);
            let values = [q1, q2, eta - q1 - q2];
            for k in 0..N.min(3) {
                q[k] = values[k];
            }
        }
        let mut d = [[0.0; 2]; N];
        let k = N.min(3);
        d[..k].copy_from_slice(&dirs[..k]);
        self.pose_from(q, d)
    }

    /// The pose from the link directions (and the angles they came from).
    #[inline]
    fn pose_from(&self, q: Joints<N>, directions: [[f64; 2]; N]) -> Option<Pose<N, PlanarCache<N>>> {
        let a = self.augmented(&directions);
        if N == 3 {
            return self.pose_from_rows(q, directions, &a);
        }
        let a_inv = a.try_inverse()?;
        let (null, eta_column) = if self.redundant {
            let g: Joints<N> = a_inv.column(N - 1).into_owned();
            // U = the generalised cross product of the task Jacobian's rows, normalised:
            // (-1)^(N-1) sign(det A) g / |g| (A g = e_N, so g spans the null space).
            let sign = determinant_sign(a);
            let parity = if (N - 1).is_multiple_of(2) { 1.0 } else { -1.0 };
            (g * (sign * parity / g.norm()), g)
        } else {
            (Joints::<N>::zeros(), Joints::<N>::zeros())
        };
        Some(Pose {
            q,
            null,
            eta_column,
            cache: PlanarCache { directions, a_inv },
        })
    }

    /// [`PlanarTask::pose_from`] for three joints (the paper's arm, in the planners' hot loops):
    /// with rows r0, r1, r2 of A, A^-1 = [r1 x r2, r2 x r0, r0 x r1] / det A and det A =
    /// r2 . (r0 x r1); the general U = sign(det A) g / |g| with g = (r0 x r1) / det A is then
    /// the normalised cross product of the task Jacobian's rows, r0 x r1 / |r0 x r1|.
    #[inline]
    fn pose_from_rows(
        &self,
        q: Joints<N>,
        directions: [[f64; 2]; N],
        a: &SMatrix<f64, N, N>,
    ) -> Option<Pose<N, PlanarCache<N>>> {
        let row = |i: usize| nalgebra::Vector3::new(a[(i, 0)], a[(i, 1)], a[(i, 2)]);
        let (r0, r1, r2) = (row(0), row(1), row(2));
        let c01 = r0.cross(&r1);
        let det = r2.dot(&c01);
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let inv_det = 1.0 / det;
        let columns = [r1.cross(&r2) * inv_det, r2.cross(&r0) * inv_det, c01 * inv_det];
        let mut a_inv = SMatrix::<f64, N, N>::zeros();
        for (j, column) in columns.iter().enumerate() {
            for i in 0..3 {
                a_inv[(i, j)] = column[i];
            }
        }
        let (mut null, mut eta_column) = (Joints::<N>::zeros(), Joints::<N>::zeros());
        if self.redundant {
            let unit = c01 / c01.norm();
            for i in 0..3 {
                null[i] = unit[i];
                eta_column[i] = columns[2][i];
            }
        }
        Some(Pose {
            q,
            null,
            eta_column,
            cache: PlanarCache { directions, a_inv },
        })
    }

    /// The constraint residual C(q) at a path point and eta (angles wrapped).
    fn residual(&self, q: &Joints<N>, d: &[[f64; 2]; N], point: &PathPoint, eta: f64) -> Joints<N> {
        let (target, _, _, rows) = self.targets(point);
        let mut r = Joints::<N>::zeros();
        let (mut x, mut y) = (0.0, 0.0);
        for (link, dir) in self.arm.links.iter().zip(d) {
            x += link.length * dir[0];
            y += link.length * dir[1];
        }
        r[0] = x - target[0];
        r[1] = y - target[1];
        if rows == 3 {
            r[2] = wrap_angle(q.sum() - target[2]);
        }
        if self.redundant {
            let theta: f64 = q.iter().take(ETA_LINK + 1).sum();
            r[N - 1] = wrap_angle(theta - eta);
        }
        r
    }

    /// Newton's method from `seed`; the solution when it converges on `branch`.
    fn newton(
        &self,
        point: &PathPoint,
        eta: f64,
        branch: Elbow,
        seed: &Joints<N>,
    ) -> Option<Pose<N, PlanarCache<N>>> {
        let scale = self.arm.links.iter().map(|l| l.length).sum::<f64>();
        let mut q = *seed;
        for _ in 0..NEWTON_ITERATIONS {
            let d = directions(&q);
            let r = self.residual(&q, &d, point, eta);
            let size = (r[0].hypot(r[1]) / scale).max(r.rows(2, N - 2).amax());
            if size < NEWTON_TOLERANCE {
                let q = q.map(wrap_angle);
                if q[1].sin() * branch.sign() <= 0.0 {
                    return None;
                }
                return self.pose_from(q, directions(&q));
            }
            let step = self.augmented(&d).try_inverse()? * r;
            // Damped: no joint moves more than MAX_STEP rad per iteration.
            let largest = step.amax();
            let factor = if largest > MAX_STEP {
                MAX_STEP / largest
            } else {
                1.0
            };
            q -= step * factor;
        }
        None
    }
}

/// Newton iterations before giving up, the converged residual (relative to the arm's size for
/// positions, rad for angles) and the largest step per iteration (rad).
const NEWTON_ITERATIONS: usize = 40;
const NEWTON_TOLERANCE: f64 = 1e-14;
const MAX_STEP: f64 = 0.5;

/// The sign of det A by Gaussian elimination with partial pivoting (+1 for a zero determinant).
fn determinant_sign<const N: usize>(mut a: SMatrix<f64, N, N>) -> f64 {
    let mut sign = 1.0;
    for col in 0..N {
        let pivot = (col..N)
            .max_by(|&i, &j| a[(i, col)].abs().total_cmp(&a[(j, col)].abs()))
            .unwrap_or(col);
        if a[(pivot, col)] == 0.0 {
            return 1.0;
        }
        if pivot != col {
            a.swap_rows(pivot, col);
            sign = -sign;
        }
        if a[(col, col)] < 0.0 {
            sign = -sign;
        }
        for row in col + 1..N {
            let f = a[(row, col)] / a[(col, col)];
            for k in col..N {
                let x = a[(col, k)];
                a[(row, k)] -= f * x;
            }
        }
    }
    sign
}

fn directions<const N: usize>(q: &Joints<N>) -> [[f64; 2]; N] {
    let mut d = [[0.0; 2]; N];
    crate::planar::dynamics::link_directions(q.as_slice(), &mut d);
    d
}

/// Path points of the atlas: at least this many, and no farther apart than ATLAS_SPACING (m).
const ATLAS_MIN_NODES: usize = 17;
const ATLAS_SPACING: f64 = 2e-3;
const ATLAS_MAX_NODES: usize = 1025;
/// Redundancy values of the atlas over [-pi, pi).
const ATLAS_ETA_NODES: usize = 256;

/// Newton's method on one branch, for the atlas.
struct OnBranch<'a, const N: usize> {
    task: &'a PlanarTask<N>,
    path: &'a Path,
    branch: Elbow,
}

impl<const N: usize> Solve<N> for OnBranch<'_, N> {
    fn solve(&self, s: f64, eta: f64, guess: &Joints<N>) -> Option<Joints<N>> {
        self.task
            .newton(&self.path.at(s), eta, self.branch, guess)
            .map(|p| p.q)
    }
}

/// The atlas of every branch the task plans on: each node by Newton from the same eta one node
/// back along s, else from the previous eta at this s, else from a cold start
/// ([`Atlas::by_sweep`]; Newton itself refuses a solution off the branch).
fn newton_atlases<const N: usize>(task: &PlanarTask<N>, path: &Path) -> [Option<Atlas<N>>; 2] {
    let grid = atlas_grid(task, path);
    Elbow::BOTH.map(|branch| {
        task.branches.contains(&branch).then(|| {
            let solver = OnBranch { task, path, branch };
            Atlas::by_sweep(&solver, grid, |s, eta| {
                cold_start(task, &path.at(s), eta, branch).map(|p| p.q)
            })
        })
    })
}

/// The grid of the atlas along `path`: one eta node without redundancy.
fn atlas_grid<const N: usize>(task: &PlanarTask<N>, path: &Path) -> AtlasGrid {
    let eta_nodes = if task.redundant { ATLAS_ETA_NODES } else { 1 };
    AtlasGrid::along(
        path.length(),
        ATLAS_SPACING,
        ATLAS_MIN_NODES,
        ATLAS_MAX_NODES,
        eta_nodes,
    )
}

/// Newton from a spread of starting configurations on the branch.
fn cold_start<const N: usize>(
    task: &PlanarTask<N>,
    point: &PathPoint,
    eta: f64,
    branch: Elbow,
) -> Option<Pose<N, PlanarCache<N>>> {
    for k in 0..16 {
        let mut seed = Joints::<N>::zeros();
        seed[0] = -PI + TAU * k as f64 / 16.0;
        seed[1] = branch.sign() * (0.4 + 0.5 * (k % 5) as f64);
        if N > 2 {
            let theta: f64 = seed[0] + seed[1];
            seed[2] = wrap_angle(eta - theta);
        }
        if let Some(p) = task.newton(point, eta, branch, &seed) {
            return Some(p);
        }
    }
    None
}

/// With the hand angle held, the base of the last link follows a path of its own: the other links
/// must reach all of it, and a held tangent angle needs a curvature that never jumps.
fn check_held_angle(arm: &Arm, path: &Path, held: &HeldAngle) -> Result<()> {
    if held.reference == AngleReference::Tangent {
        for &j in path.joints() {
            let (before, after) = (path.at_left(j), path.at(j));
            let k = |p: &PathPoint| p.tangent.x * p.curvature.y - p.tangent.y * p.curvature.x;
            if (k(&before) - k(&after)).abs() > 1e-9 * (1.0 + k(&before).abs()) {
                return Err(Error::invalid(
                    "task.relative_to",
                    "tangent",
                    format!(
                        "the path's curvature jumps at s = {j:.6} m, so a hand angle held to the tangent would turn at a jumping rate (an infinite joint acceleration); hold it relative to the world, or use a circle or an arc"
                    ),
                ));
            }
        }
    }
    let n = arm.dof();
    let last = arm.links[n - 1].length;
    let inner_links = Arm {
        gravity: arm.gravity,
        links: arm.links[..n - 1].to_vec(),
    };
    let (min_reach, max_reach) = inner_links.reach();
    // Sampled finely: the wrist path is an offset of the path, not one of its kinds.
    const SAMPLES: usize = 4096;
    let margin = 1e-6;
    let mut stations: Vec<f64> = (0..=SAMPLES)
        .map(|k| path.length() * k as f64 / SAMPLES as f64)
        .collect();
    stations.extend_from_slice(path.joints());
    for s in stations {
        let point = path.at(s);
        let (angle, _) = held.at(&point);
        let wrist = point.position - nalgebra::Vector2::new(angle.cos(), angle.sin()) * last;
        let d = wrist.norm();
        if d > max_reach - margin || d < min_reach + margin {
            return Err(Error::invalid(
                "path",
                format!("s = {s:.6} m"),
                format!(
                    "with the hand angle held, the base of the last link must be at ({:.6}, {:.6}) m, {d:.6} m from the base, outside the reach {min_reach:.6} to {max_reach:.6} m of the other links",
                    wrist.x, wrist.y
                ),
            ));
        }
    }
    Ok(())
}

impl<const N: usize> ArmTask<N> for PlanarTask<N> {
    type Cache = PlanarCache<N>;

    fn limits(&self) -> &[JointLimits] {
        &self.limits
    }

    fn branches(&self) -> &[Elbow] {
        &self.branches
    }

    fn has_gravity(&self) -> bool {
        self.arm.gravity != 0.0
    }

    fn redundancy(&self) -> usize {
        usize::from(self.redundant)
    }

    fn pose(&self, s: f64, point: &PathPoint, eta: f64, branch: Elbow) -> Option<Pose<N, PlanarCache<N>>> {
        let mut pose = self.free_pose(s, point, eta, branch)?;
        if self.position_limited {
            // Each joint's angle is the turn of it inside its limits (docs/scenario.md).
            for (qi, l) in pose.q.iter_mut().zip(&self.limits) {
                *qi = l.turn_inside(*qi, crate::limits::POSITION_MARGIN)?;
            }
        }
        self.clear(&pose.cache.directions).then_some(pose)
    }

    #[inline]
    fn pose_for_rates(
        &self,
        s: f64,
        point: &PathPoint,
        eta: f64,
        branch: Elbow,
    ) -> Option<Pose<N, PlanarCache<N>>> {
        match &self.ik {
            Ik::ClosedForm(arm3) if !self.position_limited => self
                .closed_form_pose(arm3, point, eta, branch, false)
                .filter(|p| self.clear(&p.cache.directions)),
            _ => self.pose(s, point, eta, branch),
        }
    }

    #[inline]
    fn joint_rates(
        &self,
        pose: &Pose<N, PlanarCache<N>>,
        point: &PathPoint,
        v: f64,
        eta_dot: f64,
    ) -> Joints<N> {
        let (_, rate, _, rows) = self.targets(point);
        let mut rhs = Joints::<N>::zeros();
        for k in 0..rows {
            rhs[k] = rate[k] * v;
        }
        if self.redundant {
            rhs[N - 1] = eta_dot;
        }
        pose.cache.a_inv * rhs
    }

    #[inline]
    fn joint_accelerations(
        &self,
        pose: &Pose<N, PlanarCache<N>>,
        point: &PathPoint,
        v: f64,
        qd: &Joints<N>,
        eta_ddot: f64,
    ) -> Joints<N> {
        let (_, _, accel, rows) = self.targets(point);
        // Jdot qd of the hand: -sum_i l_i w_i^2 (cos, sin), w_i the absolute link rate; the angle
        // rows are linear in q and have none.
        let (mut w, mut bx, mut by) = (0.0, 0.0, 0.0);
        for (i, length) in self.lengths.iter().enumerate() {
            w += qd[i];
            let a = length * w * w;
            bx += a * pose.cache.directions[i][0];
            by += a * pose.cache.directions[i][1];
        }
        let mut rhs = Joints::<N>::zeros();
        rhs[0] = accel[0] * (v * v) + bx;
        rhs[1] = accel[1] * (v * v) + by;
        for k in 2..rows {
            rhs[k] = accel[k] * (v * v);
        }
        if self.redundant {
            rhs[N - 1] = eta_ddot;
        }
        pose.cache.a_inv * rhs
    }

    #[inline]
    fn torques(
        &self,
        pose: &Pose<N, PlanarCache<N>>,
        qd: &Joints<N>,
        qdd: &Joints<N>,
        with_gravity: bool,
    ) -> Joints<N> {
        let mut tau = Joints::<N>::zeros();
        let gravity = if with_gravity { self.arm.gravity } else { 0.0 };
        inverse_dynamics_from_directions(
            &self.arm,
            gravity,
            &pose.cache.directions,
            qd.as_slice(),
            qdd.as_slice(),
            tau.as_mut_slice(),
        );
        tau
    }

    fn torque_spread(
        &self,
        pose: &Pose<N, PlanarCache<N>>,
        qd: &Joints<N>,
        qdd: &Joints<N>,
        with_gravity: bool,
    ) -> Option<TorqueSpread<N>> {
        let bx = self.parameter_box.as_ref()?;
        let gravity = if with_gravity { self.arm.gravity } else { 0.0 };
        let mut rows = [[0.0; MAX_PARAMS]; N];
        regressor_from_directions(
            &self.arm,
            gravity,
            &pose.cache.directions,
            qd.as_slice(),
            qdd.as_slice(),
            bx.has_payload(&self.arm),
            &mut rows,
        );
        Some(TorqueSpread::from_rows(&rows, bx))
    }

    fn is_robust(&self) -> bool {
        self.parameter_box.is_some()
    }
}

/// The clearance the planners keep: the scenario's and a little more, so that the motion between
/// the states a planner checks keeps the scenario's (the certificate proves it does).
pub fn planner_clearance(clearance: f64) -> f64 {
    clearance + (1e-3 * clearance).max(1e-5)
}

/// Stations along the path and redundancy values per branch at which the collision check looks
/// for a pose that keeps its clearance.
const WAY_STATIONS: usize = 512;
const WAY_ETAS: usize = 256;

/// Refuses a path with a point where no pose on any branch the task plans on keeps its clearance,
/// naming the pair that comes closest to keeping it there.
fn check_collision_leaves_a_way<const N: usize>(
    task: &PlanarTask<N>,
    model: &PlanarModel,
    path: &Path,
) -> Result<()> {
    let etas = if task.redundant { WAY_ETAS } else { 1 };
    let mut stations: Vec<f64> = (0..=WAY_STATIONS)
        .map(|k| path.length() * k as f64 / WAY_STATIONS as f64)
        .collect();
    stations.extend_from_slice(path.joints());
    for s in stations {
        let point = path.at(s);
        // The pose that comes closest to clear: the largest of its smallest distances.
        let mut best: Option<crate::collision::Closest> = None;
        let mut clear = false;
        'search: for &branch in &task.branches {
            for j in 0..etas {
                let eta = -PI + TAU * j as f64 / etas as f64;
                let Some(pose) = task.free_pose(s, &point, eta, branch) else {
                    continue;
                };
                if task.clear(&pose.cache.directions) {
                    clear = true;
                    break 'search;
                }
                let (a, b) = model.closest(&pose.cache.directions);
                let Some(worst) = crate::collision::smallest((a, b)) else {
                    continue;
                };
                if best.is_none_or(|b| worst.distance > b.distance) {
                    best = Some(worst);
                }
            }
        }
        if let (false, Some(best)) = (clear, best) {
            let every = if task.redundant {
                "every orientation brings"
            } else {
                "the arm brings"
            };
            return Err(Error::NoMotionFound {
                reason: format!(
                    "collision leaves no way along the path: at s = {:.4} m {every} {}",
                    s,
                    model.describe(&best.pair)
                ),
            });
        }
    }
    Ok(())
}
