//! Geometric redundancy profiles eta(s) and time scaling (docs/design.md, "The global planner").
//!
//! A profile fixes the hand orientation along the path, independently of time. At constant hand
//! speed v, qd = v q' and qdd = v^2 q'', so without gravity the torque is v^2 b(s) with b the
//! torque at unit speed, and the fastest speed of the profile is read off b directly.

use std::f64::consts::TAU;

use crate::motion::{Motion, RedundancyState};
use crate::planar::kinematics::Elbow;
use crate::planar::path::PathPoint;
use crate::planar::robust::{MAX_PARAMS, TorqueSpread, robust_interval};
use crate::task::path::ArcLengthPath;
use crate::task::{ArmTask, JointLimits, Joints, Pose};

/// eta(s) as a C1 curve with constant eta'' on each stage.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    /// Elbow branch.
    pub elbow: Elbow,
    /// Stage boundaries s_0 = 0 < s_1 < ... < s_N = L.
    pub knots: Vec<f64>,
    /// eta at s = 0 (rad).
    pub eta0: f64,
    /// eta' at s = 0 (rad/m).
    pub deta0: f64,
    /// eta'' on each stage (rad/m^2); one fewer than knots.
    pub ddeta: Vec<f64>,
}

/// Orientation and its first two s-derivatives at one arc length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Orientation {
    /// eta (rad).
    pub eta: f64,
    /// d eta / ds (rad/m).
    pub deta: f64,
    /// d2 eta / ds2 (rad/m^2).
    pub ddeta: f64,
}

impl Orientation {
    /// The state at arc length `s` of a motion at constant hand speed `v` (t = s / v, time
    /// derivatives v and v^2 times the s-derivatives).
    pub fn at_speed(&self, s: f64, v: f64) -> RedundancyState {
        RedundancyState {
            t: s / v,
            s,
            eta: self.eta,
            eta_dot: v * self.deta,
            eta_ddot: v * v * self.ddeta,
        }
    }
}

impl Profile {
    /// A profile of constant orientation.
    pub fn constant(elbow: Elbow, knots: Vec<f64>, eta: f64) -> Self {
        let stages = knots.len() - 1;
        Profile {
            elbow,
            knots,
            eta0: eta,
            deta0: 0.0,
            ddeta: vec![0.0; stages],
        }
    }

    /// (eta, eta') at every knot.
    pub fn knot_states(&self) -> Vec<(f64, f64)> {
        let mut out = Vec::with_capacity(self.knots.len());
        let (mut eta, mut deta) = (self.eta0, self.deta0);
        out.push((eta, deta));
        for (k, a) in self.ddeta.iter().enumerate() {
            let h = self.knots[k + 1] - self.knots[k];
            eta += deta * h + 0.5 * a * h * h;
            deta += a * h;
            out.push((eta, deta));
        }
        out
    }

    /// Orientation at fraction `u` in [0, 1] of stage `k`, from that stage's start state.
    pub fn within(&self, k: usize, start: (f64, f64), u: f64) -> (f64, Orientation) {
        let h = self.knots[k + 1] - self.knots[k];
        let ds = u * h;
        let a = self.ddeta[k];
        (
            self.knots[k] + ds,
            Orientation {
                eta: start.0 + start.1 * ds + 0.5 * a * ds * ds,
                deta: start.1 + a * ds,
                ddeta: a,
            },
        )
    }

    /// Another planner's motion as a profile on `knots`: eta' at every knot from the motion's
    /// states (between two states, the mean of the extrapolations from each by its own eta''),
    /// eta'' on each stage the constant that joins the knots' eta'. `None` for an empty motion.
    pub fn from_motion(motion: &Motion, knots: Vec<f64>) -> Option<Self> {
        let v = motion.speed;
        let mut states: Vec<&RedundancyState> = motion.pieces.iter().flatten().collect();
        states.sort_by(|a, b| a.s.total_cmp(&b.s));
        let (first, last) = (*states.first()?, *states.last()?);
        let rate = |r: &RedundancyState| (r.eta_dot / v, r.eta_ddot / (v * v));
        let deta_at = |s: f64| {
            let i = states.partition_point(|r| r.s <= s);
            if i == 0 {
                return rate(first).0;
            }
            if i == states.len() {
                return rate(last).0;
            }
            let (a, b) = (states[i - 1], states[i]);
            let ((da, aa), (db, ab)) = (rate(a), rate(b));
            0.5 * (da + aa * (s - a.s) + db - ab * (b.s - s))
        };
        let deta: Vec<f64> = knots.iter().map(|&s| deta_at(s)).collect();
        let ddeta = knots
            .windows(2)
            .zip(deta.windows(2))
            .map(|(k, d)| (d[1] - d[0]) / (k[1] - k[0]))
            .collect();
        Some(Profile {
            elbow: motion.elbow,
            eta0: first.eta,
            deta0: deta[0],
            knots,
            ddeta,
        })
    }

    /// The motion at hand speed `v`, with `points` states per stage (ends included).
    pub fn to_motion(&self, v: f64, points: usize) -> Motion {
        let points = points.max(2);
        let starts = self.knot_states();
        let pieces = (0..self.ddeta.len())
            .map(|k| {
                (0..points)
                    .map(|m| {
                        let (s, o) = self.within(k, starts[k], m as f64 / (points - 1) as f64);
                        o.at_speed(s, v)
                    })
                    .collect()
            })
            .collect();
        Motion {
            speed: v,
            elbow: self.elbow,
            pieces,
        }
    }
}

/// Poses solved so far in this process while tracing (a measure of work that does not depend on
/// the machine's load).
static EVALUATIONS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// `REDPLAN_TRACE_GLOBAL` is set: the global planner prints the work of every phase to stderr
/// (docs/benchmarks.md, "Where the global planner's time goes").
pub(crate) fn tracing() -> bool {
    static ON: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ON.get_or_init(|| std::env::var_os("REDPLAN_TRACE_GLOBAL").is_some())
}

/// The poses solved so far in this process while tracing.
pub fn evaluations() -> u64 {
    EVALUATIONS.load(std::sync::atomic::Ordering::Relaxed)
}

/// Stage boundaries: `stages` equal stages, with the path's own joints (where its curvature jumps)
/// added so that no stage straddles one.
pub fn stage_knots(path: &dyn ArcLengthPath, stages: usize) -> Vec<f64> {
    let l = path.length();
    let mut knots: Vec<f64> = (0..=stages).map(|k| l * k as f64 / stages as f64).collect();
    for &j in path.joints() {
        if knots.iter().all(|&k| (k - j).abs() > 1e-12 * l) {
            knots.push(j);
        }
    }
    knots.sort_by(f64::total_cmp);
    knots
}

/// Largest turn of the tangent (rad) and largest length of a straight piece (m) within one stage
/// of a path-following resolution.
pub const STAGE_TURN: f64 = std::f64::consts::TAU / 24.0;
/// See [`STAGE_TURN`].
pub const STAGE_LINE: f64 = 0.01;

/// Stage boundaries that follow the path: each piece gets stages of equal length, as many as its
/// tangent turn needs (at most [`STAGE_TURN`] per stage) or its length (at most [`STAGE_LINE`]
/// on a line), and the whole path at least `min_stages`. A piece never shares a stage with
/// another, so no stage straddles a curvature jump.
pub fn path_knots(path: &dyn ArcLengthPath, min_stages: usize) -> Vec<f64> {
    let pieces = path.pieces();
    let need = |(a, b, radius): &(f64, f64, Option<f64>)| -> usize {
        let length = b - a;
        let by_shape = match radius {
            Some(r) => length / r / STAGE_TURN,
            None => length / STAGE_LINE,
        };
        (by_shape.ceil() as usize).max(1)
    };
    let mut counts: Vec<usize> = pieces.iter().map(need).collect();
    // Spread the floor over the pieces in proportion to their length.
    let total: usize = counts.iter().sum();
    if total < min_stages {
        let length = path.length();
        for (count, (a, b, _)) in counts.iter_mut().zip(&pieces) {
            *count = (*count).max((min_stages as f64 * (b - a) / length).ceil() as usize);
        }
    }
    let mut knots = vec![0.0];
    for (count, (a, b, _)) in counts.iter().zip(&pieces) {
        for k in 1..=*count {
            knots.push(if k == *count {
                *b
            } else {
                a + (b - a) * k as f64 / *count as f64
            });
        }
    }
    knots
}

/// Every stage between `knots` split into `factor` equal stages.
pub fn subdivide_knots(knots: &[f64], factor: usize) -> Vec<f64> {
    let mut out = vec![knots[0]];
    for w in knots.windows(2) {
        for j in 1..=factor {
            out.push(if j == factor {
                w[1]
            } else {
                w[0] + (w[1] - w[0]) * j as f64 / factor as f64
            });
        }
    }
    out
}

/// Joint motion at unit speed: q (with its pose), q' = dq/ds and q'' = d2q/ds2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeometricState<const N: usize, C> {
    /// The configuration.
    pub pose: Pose<N, C>,
    /// dq/ds.
    pub dq: Joints<N>,
    /// d2q/ds2.
    pub ddq: Joints<N>,
}

impl<const N: usize, C> GeometricState<N, C> {
    /// Joint angles.
    pub fn q(&self) -> &Joints<N> {
        &self.pose.q
    }
}

/// The torque model of a task along its path: torque ratios of a geometric state at any speed.
#[derive(Debug)]
pub struct TorqueModel<'a, const N: usize, T: ArmTask<N>> {
    /// The arm and its task.
    pub task: &'a T,
    /// The path.
    pub path: &'a dyn ArcLengthPath,
    /// No gravity and no velocity limits: ratios scale with v^2.
    pub homogeneous: bool,
}

impl<const N: usize, T: ArmTask<N>> Clone for TorqueModel<'_, N, T> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<const N: usize, T: ArmTask<N>> Copy for TorqueModel<'_, N, T> {}

impl<'a, const N: usize, T: ArmTask<N>> TorqueModel<'a, N, T> {
    /// The model of a task on its path.
    pub fn new(task: &'a T, path: &'a dyn ArcLengthPath) -> Self {
        TorqueModel {
            task,
            path,
            homogeneous: task.homogeneous(),
        }
    }

    /// The joint limits.
    pub fn limits(&self) -> &[JointLimits] {
        self.task.limits()
    }

    /// q, q', q'' at arc length s with orientation `o`; `None` out of reach or singular.
    pub fn geometric_state(
        &self,
        s: f64,
        o: &Orientation,
        elbow: Elbow,
    ) -> Option<GeometricState<N, T::Cache>> {
        self.geometric_state_at(s, &self.path.at(s), o, elbow)
    }

    /// [`TorqueModel::geometric_state`] at a path point already evaluated (for example the left
    /// limit at a path joint).
    pub fn geometric_state_at(
        &self,
        s: f64,
        point: &PathPoint,
        o: &Orientation,
        elbow: Elbow,
    ) -> Option<GeometricState<N, T::Cache>> {
        if tracing() {
            EVALUATIONS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        }
        let pose = self.task.pose(s, point, o.eta, elbow)?;
        let js = self.task.joint_state(&pose, point, 1.0, o.deta, o.ddeta);
        Some(GeometricState {
            pose,
            dq: js.qd,
            ddq: js.qdd,
        })
    }

    /// The state at the pose of `g` (at path point `point`) with other rates eta' and eta'': the
    /// pose depends on eta alone, so it need not be solved again.
    pub fn with_rates(
        &self,
        g: &GeometricState<N, T::Cache>,
        point: &PathPoint,
        deta: f64,
        ddeta: f64,
    ) -> GeometricState<N, T::Cache> {
        let js = self.task.joint_state(&g.pose, point, 1.0, deta, ddeta);
        GeometricState {
            pose: g.pose,
            dq: js.qd,
            ddq: js.qdd,
        }
    }

    /// The worst torque (or joint speed) ratio at hand speed `v`; with a homogeneous model,
    /// `ratio(v) = v^2 ratio(1)`.
    pub fn ratio(&self, g: &GeometricState<N, T::Cache>, v: f64) -> f64 {
        let spread = self.spread(g, v);
        let tau = if spread.is_some() {
            Joints::<N>::zeros()
        } else {
            self.torques(g, v)
        };
        let mut worst: f64 = 0.0;
        for (i, limit) in self.limits().iter().enumerate() {
            worst = worst.max(match &spread {
                Some(spread) => spread.ratio(i, limit.torque_min, limit.torque_max),
                None => limit.torque_ratio(tau[i]),
            });
            if let Some(vmax) = limit.velocity_max {
                worst = worst.max(v * g.dq[i].abs() / vmax);
            }
        }
        worst
    }

    /// Joint torques of a geometric state run at hand speed `v`: `v^2 b + gravity`.
    pub fn torques(&self, g: &GeometricState<N, T::Cache>, v: f64) -> Joints<N> {
        let (b, grav) = self.torque_parts(g);
        at_speed(&b, grav.as_ref(), v)
    }

    /// The unit-speed torques b of a geometric state and gravity's (`None` without gravity).
    fn torque_parts(&self, g: &GeometricState<N, T::Cache>) -> (Joints<N>, Option<Joints<N>>) {
        let b = self.task.torques(&g.pose, &g.dq, &g.ddq, false);
        let grav = self.task.has_gravity().then(|| {
            let zero = Joints::<N>::zeros();
            self.task.torques(&g.pose, &zero, &zero, true)
        });
        (b, grav)
    }

    /// The torques of a geometric state run at hand speed `v` over the task's model-error box
    /// (`v^2` times the unit-speed spread plus gravity's); `None` for a nominal task.
    pub fn spread(&self, g: &GeometricState<N, T::Cache>, v: f64) -> Option<TorqueSpread<N>> {
        let (unit, rest) = self.spread_parts(g)?;
        Some(unit.combine(v * v, &rest, 1.0))
    }

    /// The spread at unit speed without gravity and the spread of gravity at rest (zero without
    /// gravity); `None` for a nominal task.
    fn spread_parts(&self, g: &GeometricState<N, T::Cache>) -> Option<(TorqueSpread<N>, TorqueSpread<N>)> {
        if !self.task.is_robust() {
            return None;
        }
        let unit = self.task.torque_spread(&g.pose, &g.dq, &g.ddq, false)?;
        let rest = if self.task.has_gravity() {
            let zero = Joints::<N>::zeros();
            self.task.torque_spread(&g.pose, &zero, &zero, true)?
        } else {
            unit.combine(0.0, &unit, 0.0)
        };
        Some((unit, rest))
    }

    /// The largest v^2 at which a geometric state keeps its limits, exactly: run at speed v it
    /// needs torques v^2 b + gravity and joint rates v q', so each limit bounds v^2 (assuming, as
    /// a speed search does, that slower is never harder); infinite when nothing bounds it,
    /// `None` when the state breaks a limit even at rest.
    pub fn v2_max(&self, g: &GeometricState<N, T::Cache>) -> Option<f64> {
        let mut v2_max = f64::INFINITY;
        let velocity = |v2_max: &mut f64, i: usize, link: &JointLimits| {
            if let Some(vmax) = link.velocity_max {
                *v2_max = v2_max.min((vmax / g.dq[i].abs()).powi(2));
            }
        };
        if let Some((unit, rest)) = self.spread_parts(g) {
            // Each joint's worst torque over the box is convex and piecewise linear in v^2.
            let mut terms = [(0.0, 0.0); MAX_PARAMS];
            for (i, link) in self.limits().iter().enumerate() {
                for (k, term) in terms.iter_mut().enumerate().take(unit.count) {
                    *term = (unit.weighted[i][k], rest.weighted[i][k]);
                }
                match robust_interval(
                    unit.center[i],
                    rest.center[i],
                    &terms[..unit.count],
                    link.torque_min,
                    link.torque_max,
                ) {
                    Some((lo, hi)) if lo <= 0.0 && hi >= 0.0 => v2_max = v2_max.min(hi),
                    _ => return None,
                }
                velocity(&mut v2_max, i, link);
            }
            return Some(v2_max);
        }
        // One pair of inverse-dynamics calls serves both speeds.
        let (b, grav) = self.torque_parts(g);
        let (rest, unit) = (at_speed(&b, grav.as_ref(), 0.0), at_speed(&b, grav.as_ref(), 1.0));
        for (i, link) in self.limits().iter().enumerate() {
            let b = unit[i] - rest[i];
            if rest[i] > link.torque_max || rest[i] < link.torque_min {
                return None;
            }
            if b > 0.0 {
                v2_max = v2_max.min((link.torque_max - rest[i]) / b);
            } else if b < 0.0 {
                v2_max = v2_max.min((link.torque_min - rest[i]) / b);
            }
            velocity(&mut v2_max, i, link);
        }
        Some(v2_max)
    }

    /// Worst ratio of a profile at speed `v`, checking `checks` points per stage (ends included);
    /// infinite where the profile leaves the arm's reach.
    pub fn profile_ratio(&self, profile: &Profile, v: f64, checks: usize) -> f64 {
        let starts = profile.knot_states();
        let mut worst: f64 = 0.0;
        for (k, start) in starts.iter().take(profile.ddeta.len()).enumerate() {
            for m in 0..=checks {
                let (s, o) = profile.within(k, *start, m as f64 / checks as f64);
                match self.geometric_state(s, &o, profile.elbow) {
                    Some(g) => worst = worst.max(self.ratio(&g, v)),
                    None => return f64::INFINITY,
                }
            }
        }
        worst
    }

    /// The fastest speed at which `profile` keeps every ratio within 1 (bisection where the model
    /// is not homogeneous); 0 when it is infeasible at any speed.
    pub fn profile_speed(&self, profile: &Profile, checks: usize) -> f64 {
        self.fastest_speed(|v| self.profile_ratio(profile, v, checks))
    }

    /// Largest v with `ratio(v) <= 1`: exact when homogeneous, else by bisection on v.
    pub fn fastest_speed(&self, ratio: impl Fn(f64) -> f64) -> f64 {
        if self.homogeneous {
            let r = ratio(1.0);
            return if r.is_finite() && r > 0.0 {
                1.0 / r.sqrt()
            } else {
                0.0
            };
        }
        fastest_by_bisection(ratio)
    }
}

/// The torques at hand speed `v` from the unit-speed torques `b` and gravity's.
fn at_speed<const N: usize>(b: &Joints<N>, grav: Option<&Joints<N>>, v: f64) -> Joints<N> {
    let v2 = v * v;
    match grav {
        Some(grav) => b * v2 + grav,
        None => b * v2,
    }
}

/// Where the torques of every stage are checked (the constraints of a profile): fractions u = m / checks of the stage, ends
/// included, with their path points (the end of a stage takes the left limit at a path joint).
#[derive(Debug, Clone)]
pub struct Checks {
    /// Stage boundaries.
    pub knots: Vec<f64>,
    /// Fractions u of a stage where torques are checked, 0 and 1 included.
    pub fractions: Vec<f64>,
    /// Arc length and path point of every check, per stage.
    pub points: Vec<Vec<(f64, PathPoint)>>,
}

impl Checks {
    /// Checks at `per_stage + 1` points of every stage between `knots`.
    pub fn new(path: &dyn ArcLengthPath, knots: Vec<f64>, per_stage: usize) -> Self {
        let fractions: Vec<f64> = (0..=per_stage).map(|m| m as f64 / per_stage as f64).collect();
        let points = knots
            .windows(2)
            .map(|w| {
                fractions
                    .iter()
                    .enumerate()
                    .map(|(m, u)| {
                        let s = w[0] + u * (w[1] - w[0]);
                        if m == per_stage {
                            (s, path.at_left(s))
                        } else {
                            (s, path.at(s))
                        }
                    })
                    .collect()
            })
            .collect();
        Checks {
            knots,
            fractions,
            points,
        }
    }

    /// Number of stages.
    pub fn stages(&self) -> usize {
        self.knots.len() - 1
    }

    /// Length of stage `k`.
    pub fn step(&self, k: usize) -> f64 {
        self.knots[k + 1] - self.knots[k]
    }

    /// The fastest hand speed of a profile on these check points, exactly: a geometric state run
    /// at speed v needs torques v^2 b + gravity and joint rates v q', so each limit bounds v^2
    /// (assuming, as a speed search does, that slower is never harder). 0 when infeasible.
    pub fn speed<const N: usize, T: ArmTask<N>>(&self, model: &TorqueModel<N, T>, profile: &Profile) -> f64 {
        let mut v2_max = f64::INFINITY;
        for ((s, point), o) in self.orientations(profile) {
            let Some(v2) = model
                .geometric_state_at(*s, point, &o, profile.elbow)
                .and_then(|g| model.v2_max(&g))
            else {
                return 0.0;
            };
            v2_max = v2_max.min(v2);
        }
        if v2_max.is_finite() { v2_max.sqrt() } else { 0.0 }
    }

    /// Worst ratio of a profile on these knots at hand speed `v`; infinite out of reach.
    pub fn ratio<const N: usize, T: ArmTask<N>>(
        &self,
        model: &TorqueModel<N, T>,
        profile: &Profile,
        v: f64,
    ) -> f64 {
        self.orientations(profile)
            .map(|((s, point), o)| point_ratio(model, *s, point, &o, profile.elbow, v))
            .fold(0.0, f64::max)
    }

    /// Every check point of a profile on these knots with its orientation.
    pub fn orientations<'c>(
        &'c self,
        profile: &'c Profile,
    ) -> impl Iterator<Item = (&'c (f64, PathPoint), Orientation)> + 'c {
        let starts = profile.knot_states();
        self.points.iter().enumerate().flat_map(move |(k, points)| {
            let (start, a, h) = (starts[k], profile.ddeta[k], self.step(k));
            self.fractions
                .iter()
                .zip(points)
                .map(move |(u, point)| (point, advance(start, a, u * h)))
        })
    }
}

/// The orientation `ds` past a state (eta, eta') under constant eta'' = `a`.
pub fn advance(start: (f64, f64), a: f64, ds: f64) -> Orientation {
    Orientation {
        eta: start.0 + start.1 * ds + 0.5 * a * ds * ds,
        deta: start.1 + a * ds,
        ddeta: a,
    }
}

/// The worst ratio at one check point; infinite out of reach.
pub fn point_ratio<const N: usize, T: ArmTask<N>>(
    model: &TorqueModel<N, T>,
    s: f64,
    point: &PathPoint,
    o: &Orientation,
    elbow: Elbow,
    v: f64,
) -> f64 {
    model
        .geometric_state_at(s, point, o, elbow)
        .map_or(f64::INFINITY, |g| model.ratio(&g, v))
}

/// The same profile on finer knots (which include the profile's own).
pub fn subdivide(profile: &Profile, knots: &[f64]) -> Profile {
    let ddeta = knots
        .windows(2)
        .map(|w| {
            let mid = 0.5 * (w[0] + w[1]);
            let k = profile.knots[1..]
                .iter()
                .position(|&b| mid < b)
                .unwrap_or(profile.ddeta.len() - 1);
            profile.ddeta[k]
        })
        .collect();
    Profile {
        elbow: profile.elbow,
        knots: knots.to_vec(),
        eta0: profile.eta0,
        deta0: profile.deta0,
        ddeta,
    }
}

/// Effect of each stage's eta'' on eta(L) and eta'(L), the start state held.
fn closure_weights(profile: &Profile) -> (Vec<f64>, Vec<f64>) {
    let l = profile.knots[profile.knots.len() - 1];
    let on_eta = profile
        .knots
        .windows(2)
        .map(|w| (w[1] - w[0]) * (l - 0.5 * (w[0] + w[1])))
        .collect();
    let on_deta = profile.knots.windows(2).map(|w| w[1] - w[0]).collect();
    (on_eta, on_deta)
}

/// The loop's gaps: eta(L) - eta(0) - 2 pi n (n the nearest number of turns) and
/// eta'(L) - eta'(0).
pub fn closure_gap(profile: &Profile) -> (f64, f64) {
    let states = profile.knot_states();
    let (start, end) = (states[0], states[states.len() - 1]);
    let turn = end.0 - start.0;
    (turn - TAU * (turn / TAU).round(), end.1 - start.1)
}

/// Closes the loop with the least-norm change of the stages' eta''.
pub fn close_loop(profile: &mut Profile) {
    let (we, wd) = closure_weights(profile);
    let (ge, gd) = closure_gap(profile);
    // (W W^T) lambda = -gap with W = [we; wd]; delta = W^T lambda.
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let (m11, m12, m22) = (dot(&we, &we), dot(&we, &wd), dot(&wd, &wd));
    let det = m11 * m22 - m12 * m12;
    if det.abs() < 1e-300 {
        return;
    }
    let l1 = (-ge * m22 + gd * m12) / det;
    let l2 = (-gd * m11 + ge * m12) / det;
    for (k, a) in profile.ddeta.iter_mut().enumerate() {
        *a += l1 * we[k] + l2 * wd[k];
    }
}

/// Speeds tried by bisection (m/s): the search brackets the answer in [0, SPEED_CEILING].
const SPEED_CEILING: f64 = 100.0;

/// Largest v in (0, SPEED_CEILING] with `ratio(v) <= 1`, assuming feasibility is monotone in v.
pub fn fastest_by_bisection(ratio: impl Fn(f64) -> f64) -> f64 {
    let (mut lo, mut hi) = (0.0, SPEED_CEILING);
    if ratio(1e-6) > 1.0 {
        return 0.0;
    }
    // Expand from a small speed to find the first infeasible one, then bisect.
    let mut v = 1e-3;
    while v < SPEED_CEILING {
        if ratio(v) > 1.0 {
            hi = v;
            break;
        }
        lo = v;
        v *= 2.0;
    }
    for _ in 0..50 {
        let mid = 0.5 * (lo + hi);
        if ratio(mid) <= 1.0 {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-9 * hi {
            break;
        }
    }
    lo
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    fn profile() -> Profile {
        Profile {
            elbow: Elbow::Negative,
            knots: vec![0.0, 0.004, 0.005, 0.0125, 0.02, 0.031],
            eta0: 0.7,
            deta0: -40.0,
            ddeta: vec![2.0e4, -1.5e5, 3.0e3, 0.0, -8.0e4],
        }
    }

    #[test]
    fn knot_states_are_the_ends_of_the_stages() {
        let p = profile();
        let starts = p.knot_states();
        assert_eq!(starts.len(), p.knots.len());
        assert_eq!(starts[0], (p.eta0, p.deta0));
        for k in 0..p.ddeta.len() {
            let (s0, o0) = p.within(k, starts[k], 0.0);
            assert_eq!(s0, p.knots[k]);
            assert_eq!((o0.eta, o0.deta), starts[k]);
            let (s1, o1) = p.within(k, starts[k], 1.0);
            assert!((s1 - p.knots[k + 1]).abs() < 1e-15);
            let (eta, deta) = starts[k + 1];
            assert!((o1.eta - eta).abs() < 1e-12, "stage {k}: eta {} vs {eta}", o1.eta);
            assert!(
                (o1.deta - deta).abs() < 1e-9,
                "stage {k}: eta' {} vs {deta}",
                o1.deta
            );
        }
    }

    #[test]
    fn within_gives_the_derivatives_of_its_own_orientation() {
        let p = profile();
        let starts = p.knot_states();
        for (k, start) in starts.iter().enumerate().take(p.ddeta.len()) {
            let h = p.knots[k + 1] - p.knots[k];
            let at = |u: f64| p.within(k, *start, u).1;
            for u in [0.2, 0.5, 0.8] {
                let du = 1e-3;
                let o = at(u);
                let deta = (at(u + du).eta - at(u - du).eta) / (2.0 * du * h);
                let ddeta = (at(u + du).deta - at(u - du).deta) / (2.0 * du * h);
                assert!((deta - o.deta).abs() < 1e-6 * (1.0 + o.deta.abs()), "stage {k}");
                assert!(
                    (ddeta - o.ddeta).abs() < 1e-6 * (1.0 + o.ddeta.abs()),
                    "stage {k}"
                );
            }
        }
    }

    #[test]
    fn a_profile_comes_back_from_its_own_motion() {
        let p = profile();
        let v = 1.7;
        let back = Profile::from_motion(&p.to_motion(v, 8), p.knots.clone()).expect("profile");
        assert_eq!(back.elbow, p.elbow);
        assert!((back.eta0 - p.eta0).abs() < 1e-12);
        for ((e, d), (eb, db)) in p.knot_states().into_iter().zip(back.knot_states()) {
            assert!((e - eb).abs() < 1e-9, "eta {e} vs {eb}");
            assert!((d - db).abs() < 1e-6 * (1.0 + d.abs()), "eta' {d} vs {db}");
        }
        // On other knots it follows the same curve to second order in their spacing (each stage
        // across a jump of eta'' moves eta by at most the jump x spacing^2 / 8: 3e-4 rad in all).
        let other: Vec<f64> = (0..=400).map(|k| 0.031 * k as f64 / 400.0).collect();
        let resampled = Profile::from_motion(&p.to_motion(v, 8), other).expect("profile");
        let end = |q: &Profile| q.knot_states()[q.knots.len() - 1];
        assert!(
            (end(&resampled).0 - end(&p).0).abs() < 1e-3,
            "{:?} vs {:?}",
            end(&resampled),
            end(&p)
        );
    }

    #[test]
    fn a_constant_profile_keeps_its_orientation() {
        let p = Profile::constant(Elbow::Positive, vec![0.0, 0.01, 0.03], -1.1);
        for (eta, deta) in p.knot_states() {
            assert_eq!((eta, deta), (-1.1, 0.0));
        }
    }
}
