//! The replay both engines share, over any rapier multibody ([`Engine`]): the engine's inverse
//! dynamics from unit-torque probes, the open-loop drive with the torques of the plan's motion
//! between samples,
//! its repetition at shorter steps while the drift exceeds its limits, and the report made of
//! them ([`judge`]).

use nalgebra::{DMatrix, DVector};

use super::drift::{DRIFT_REFINEMENT, DRIFT_REFINEMENTS, within, worse};
use super::report::{ReplayKind, ReplayLimits, ReplayReport, ReplaySample};
use super::settings::ReplaySettings;
use crate::error::{Error, Result};
use crate::limits::JointLimits;
use crate::motion::certificate::quintic_hermite;
use crate::motion::sample::Sample;

/// One planned row as the engines replay it (a plan's [`Sample`] or a spatial
/// `SpatialSample`), joints in chain order.
pub(crate) trait PlannedRow {
    /// Time (s).
    fn time(&self) -> f64;
    /// Joint angles (rad).
    fn angles(&self) -> &[f64];
    /// Joint rates (rad/s).
    fn rates(&self) -> &[f64];
    /// Joint accelerations (rad/s^2).
    fn accelerations(&self) -> &[f64];
    /// Joint torques (N m).
    fn torques(&self) -> &[f64];
}

/// Every sample type carries `t`, `q`, `qd`, `qdd` and `tau`.
macro_rules! planned_row {
    ($row:ty) => {
        impl $crate::replay::engine::PlannedRow for $row {
            fn time(&self) -> f64 {
                self.t
            }
            fn angles(&self) -> &[f64] {
                &self.q
            }
            fn rates(&self) -> &[f64] {
                &self.qd
            }
            fn accelerations(&self) -> &[f64] {
                &self.qdd
            }
            fn torques(&self) -> &[f64] {
                &self.tau
            }
        }
    };
}
pub(crate) use planned_row;
planned_row!(Sample);

/// What the shared replay needs of a rapier multibody (rapier2d's planar arm, rapier3d's URDF
/// chain), joints in chain order.
pub(crate) trait Engine {
    /// Puts the multibody in the state (q, qd).
    fn put_state(&mut self, q: &[f64], qd: &[f64]) -> Result<()>;
    /// Sets the joint torques of the next steps.
    fn put_torques(&mut self, tau: &[f64]);
    /// One pipeline step of `dt` with `substeps` solver iterations.
    fn advance(&mut self, dt: f64, substeps: usize);
    /// The accelerations rapier computed at the start of the last step.
    fn chain_accelerations(&mut self) -> Result<DVector<f64>>;
}

pub(crate) fn lost_multibody() -> Error {
    Error::Unsupported {
        what: "rapier lost the arm's multibody".to_string(),
    }
}

/// rapier's accelerations at (q, qd) under the torques `tau`, from one tiny step.
fn probe(engine: &mut impl Engine, q: &[f64], qd: &[f64], tau: &[f64], dt: f64) -> Result<DVector<f64>> {
    engine.put_state(q, qd)?;
    engine.put_torques(tau);
    engine.advance(dt, 1);
    engine.chain_accelerations()
}

/// The joint torques rapier needs for accelerations `qdd` at (q, qd): its accelerations are
/// linear in the torques, `a0 + B tau`, so one probe without torque and one with a unit torque
/// per joint give B and a0, and the torques solve `B tau = qdd - a0`.
pub(crate) fn engine_inverse_dynamics(
    engine: &mut impl Engine,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    dt: f64,
) -> Result<Vec<f64>> {
    let n = qdd.len();
    let mut unit = vec![0.0; n];
    let free = probe(engine, q, qd, &unit, dt)?;
    let mut response = DMatrix::zeros(n, n);
    for j in 0..n {
        unit.fill(0.0);
        unit[j] = 1.0;
        let a = probe(engine, q, qd, &unit, dt)?;
        response.set_column(j, &(a - &free));
    }
    let rhs = DVector::from_column_slice(qdd) - free;
    let tau = response.lu().solve(&rhs).ok_or_else(|| Error::NoMotionFound {
        reason: "rapier's response to unit joint torques is singular".to_string(),
    })?;
    Ok(tau.iter().copied().collect())
}

/// How far the torque of the plan's motion bows away from its chord over each interval: the
/// motion between two samples is the quintic that matches (q, qd, qdd) at both (the certificate's
/// interpolant, [`quintic_hermite`]), and its torque is not linear in time. A linear torque would
/// err by about h^2 tau'' / 8 per interval whatever the replay's step, and open loop that error
/// accumulates. rapier's own inverse dynamics at the interpolant's midpoint, less the mean of its
/// torques at the two samples (`tau_engine`), gives the bow; the replay adds it to the plan's
/// torques as a parabola through the samples' torques, so the samples' torques still drive the
/// arm (a plan with wrong torques drifts as before). One entry per interval, zero for an
/// interval of no duration.
pub(crate) fn interval_bows(
    engine: &mut impl Engine,
    samples: &[impl PlannedRow],
    tau_engine: &[Vec<f64>],
    probe_step: f64,
) -> Result<Vec<Vec<f64>>> {
    samples
        .windows(2)
        .zip(tau_engine.windows(2))
        .map(|(pair, tau)| {
            let (a, b) = (&pair[0], &pair[1]);
            let span = b.time() - a.time();
            let n = a.angles().len();
            if span <= 0.0 {
                return Ok(vec![0.0; n]);
            }
            let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            for j in 0..n {
                let end = |s: &dyn PlannedRow| [s.angles()[j], s.rates()[j], s.accelerations()[j]];
                (q[j], qd[j], qdd[j]) = quintic_hermite(span, 0.5, end(a), end(b));
            }
            let mid = engine_inverse_dynamics(engine, &q, &qd, &qdd, probe_step)?;
            Ok(mid
                .iter()
                .zip(&tau[0])
                .zip(&tau[1])
                .map(|((m, ta), tb)| m - 0.5 * (ta + tb))
                .collect())
        })
        .collect()
}

/// The mean over [u0, u1] of the parabola 4 u (1 - u), which is 1 at an interval's middle and 0
/// at its ends.
fn mean_bow(u0: f64, u1: f64) -> f64 {
    let integral = |u: f64| u * u * (2.0 - 4.0 * u / 3.0);
    (integral(u1) - integral(u0)) / (u1 - u0)
}

/// Drives the multibody open loop with the plan's torques from its first state, in steps of at
/// most `step`: over each interval the torque is linear between the samples' torques plus the
/// interval's bow (`bows`, from [`interval_bows`]) as a parabola; `record(engine, k)` reads the
/// state at sample `k`, the first and after every interval. Returns the records and the pipeline
/// steps taken.
pub(crate) fn drive_open_loop<E: Engine, R: PlannedRow, S>(
    engine: &mut E,
    samples: &[R],
    bows: &[Vec<f64>],
    step: f64,
    substeps: usize,
    mut record: impl FnMut(&mut E, usize) -> Result<S>,
) -> Result<(Vec<S>, usize)> {
    let first = &samples[0];
    engine.put_state(first.angles(), first.rates())?;
    let mut states = Vec::with_capacity(samples.len());
    states.push(record(engine, 0)?);
    let mut steps = 0;
    let mut tau = vec![0.0; first.torques().len()];
    for (k, (pair, bow)) in samples.windows(2).zip(bows).enumerate() {
        let (a, b) = (&pair[0], &pair[1]);
        let span = b.time() - a.time();
        if span > 0.0 {
            let count = (span / step).ceil().max(1.0) as usize;
            let dt = span / count as f64;
            for i in 0..count {
                // The torque's mean over the step: the chord's is its value at the step's
                // midpoint, the bow's is the parabola's mean.
                let (u0, u1) = (i as f64 / count as f64, (i + 1) as f64 / count as f64);
                let (u, w) = (0.5 * (u0 + u1), mean_bow(u0, u1));
                for (((t, ta), tb), c) in tau.iter_mut().zip(a.torques()).zip(b.torques()).zip(bow) {
                    *t = ta + u * (tb - ta) + w * c;
                }
                engine.put_torques(&tau);
                engine.advance(dt, substeps);
                steps += 1;
            }
        }
        states.push(record(engine, k + 1)?);
    }
    Ok((states, steps))
}

/// The open-loop replay, repeated while it drifts: `run(step)` replays at `step` and returns its
/// result, its drift and whether the drift is within its limits. The drift is the engine's
/// integration error (first order in its step) plus anything wrong in the plan, which no step
/// removes: while it exceeds its limits the replay is repeated with steps [`DRIFT_REFINEMENT`]
/// times shorter, up to [`DRIFT_REFINEMENTS`] times, as long as `affordable(finer step)` (a finer
/// replay past the work cap is not run: the coarser verdict stands). A light link (a nozzle)
/// needs finer steps than the engine's default, a wrong plan fails at all. Returns the last run,
/// its step, and (step, drift) of every run, the asked step first.
pub(crate) fn refine_open_loop<R>(
    step: f64,
    affordable: impl Fn(f64) -> bool,
    mut run: impl FnMut(f64) -> Result<(R, f64, bool)>,
) -> Result<(R, f64, Vec<[f64; 2]>)> {
    let mut step = step;
    let mut drift_by_step = Vec::new();
    loop {
        let (result, drift, settled) = run(step)?;
        drift_by_step.push([step, drift]);
        let finer = step / DRIFT_REFINEMENT;
        if settled || drift_by_step.len() > DRIFT_REFINEMENTS || !affordable(finer) {
            return Ok((result, step, drift_by_step));
        }
        step = finer;
    }
}

/// One sample of an open-loop run as the engine has it.
pub(crate) struct Observed {
    /// Joint angles (rad).
    pub(crate) q: Vec<f64>,
    /// The hand (the tool point) from rapier's link poses (m).
    pub(crate) hand: Vec<f64>,
    /// Distance of `hand` from the planned hand (m).
    pub(crate) hand_error: f64,
    /// Distance of `hand` from the path (m), for a planar arm.
    pub(crate) path_error: Option<f64>,
    /// Angle between the replayed and the planned tool frames (rad), for a spatial arm.
    pub(crate) rotation_error: Option<f64>,
}

/// How far an open-loop run strays from the plan, at its worst.
struct Drift {
    joints: Vec<f64>,
    hand: f64,
    path: Option<f64>,
    rotation: Option<f64>,
    worst_t: f64,
}

impl Drift {
    fn of(samples: &[impl PlannedRow], states: &[Observed]) -> Drift {
        let mut drift = Drift {
            joints: vec![0.0; samples[0].angles().len()],
            hand: 0.0,
            path: None,
            rotation: None,
            worst_t: samples[0].time(),
        };
        for (sample, state) in samples.iter().zip(states) {
            for ((worst, q), planned) in drift.joints.iter_mut().zip(&state.q).zip(sample.angles()) {
                *worst = worse(*worst, (q - planned).abs());
            }
            let d = state.hand_error;
            if !within(d, drift.hand) {
                drift.hand = if d.is_finite() { d } else { f64::INFINITY };
                drift.worst_t = sample.time();
            }
            keep_worst(&mut drift.path, state.path_error);
            keep_worst(&mut drift.rotation, state.rotation_error);
        }
        drift
    }

    /// True when the hand, and the joints where they are judged, are within their limits.
    fn settled(&self, limits: &ReplayLimits) -> bool {
        within(self.hand, limits.hand_drift)
            && limits
                .joint_drift
                .is_none_or(|limit| self.joints.iter().all(|d| within(*d, limit)))
    }
}

/// `worst` becomes the worse of itself (0 when unset) and `error`, when there is an error.
fn keep_worst(worst: &mut Option<f64>, error: Option<f64>) {
    if let Some(e) = error {
        *worst = Some(worse(worst.unwrap_or(0.0), e));
    }
}

/// What the shared replay is told of the arm it judges.
pub(crate) struct ReplayCase<'a> {
    pub(crate) kind: ReplayKind,
    /// The joints' names (empty for a planar arm).
    pub(crate) joint_names: Vec<String>,
    /// Each joint's torque limits.
    pub(crate) joints: &'a [JointLimits],
    pub(crate) limits: ReplayLimits,
}

/// `|tau| / limit` on the side of the limit that `tau` is on (1 means at the limit).
fn torque_ratio(joint: &JointLimits, tau: f64) -> f64 {
    if tau >= 0.0 {
        tau / joint.torque_max
    } else {
        tau / joint.torque_min
    }
}

/// Judges `samples` (checked: at least two, one value per joint) on `engine`: rapier's torques
/// for every sample against the plan's and the limits, then the open-loop replay, refined while
/// it drifts. `targets(engine)` prepares what `observe(engine, targets, k)` compares the state at
/// sample `k` with (it runs between the two checks, so it may use the engine).
pub(crate) fn judge<E: Engine, R: PlannedRow, T>(
    engine: &mut E,
    samples: &[R],
    case: ReplayCase<'_>,
    settings: &ReplaySettings,
    targets: impl FnOnce(&mut E) -> Result<T>,
    mut observe: impl FnMut(&mut E, &T, usize) -> Result<Observed>,
) -> Result<ReplayReport> {
    let n = case.joints.len();
    let mut torque_difference = vec![0.0; n];
    let mut engine_torque_ratio = vec![0.0; n];
    let mut tau_engine = Vec::with_capacity(samples.len());
    for sample in samples {
        let (q, qd, qdd) = (sample.angles(), sample.rates(), sample.accelerations());
        let tau = engine_inverse_dynamics(engine, q, qd, qdd, settings.probe_step)?;
        for (i, joint) in case.joints.iter().enumerate() {
            let scale = joint.torque_max.min(-joint.torque_min);
            let d = (tau[i] - sample.torques()[i]).abs() / scale;
            torque_difference[i] = worse(torque_difference[i], d);
            engine_torque_ratio[i] = worse(engine_torque_ratio[i], torque_ratio(joint, tau[i]));
        }
        tau_engine.push(tau);
    }
    let bows = interval_bows(engine, samples, &tau_engine, settings.probe_step)?;
    let limits = case.limits;
    let within_limits = limits
        .torque_tolerance
        .map(|tolerance| engine_torque_ratio.iter().all(|r| *r <= 1.0 + tolerance));
    let targets = targets(engine)?;

    let duration = samples[samples.len() - 1].time() - samples[0].time();
    let mut joint_drift_by_step = Vec::new();
    let ((drift, states, steps), step, drift_by_step) = refine_open_loop(
        settings.step,
        |step| {
            settings
                .with_step(step)
                .check_work(duration, samples.len())
                .is_ok()
        },
        |step| {
            let (states, steps) =
                drive_open_loop(engine, samples, &bows, step, settings.substeps, |e, k| {
                    observe(e, &targets, k)
                })?;
            let drift = Drift::of(samples, &states);
            joint_drift_by_step.push(drift.joints.clone());
            let (hand, settled) = (drift.hand, drift.settled(&limits));
            Ok(((drift, states, steps), hand, settled))
        },
    )?;
    let series = samples
        .iter()
        .zip(states)
        .zip(tau_engine)
        .map(|((sample, state), tau)| ReplaySample {
            t: sample.time(),
            tau_engine: tau,
            q_replay: state.q,
            hand_replay: state.hand,
        })
        .collect();
    Ok(ReplayReport {
        kind: case.kind,
        joint_names: case.joint_names,
        limits,
        torque_difference,
        engine_torque_ratio,
        within_limits,
        joint_drift: drift.joints,
        hand_drift: drift.hand,
        path_drift: drift.path,
        rotation_drift: drift.rotation,
        worst_drift_t: drift.worst_t,
        steps,
        settings: settings.with_step(step),
        drift_by_step,
        joint_drift_by_step,
        series,
    })
}
