//! What the planar (rapier2d) and the spatial (rapier3d) replays share: the multibody seen as an
//! engine, the open-loop drive with the plan's torques, the refinement of its step, the
//! engine's inverse dynamics, and the replay CSV.

use nalgebra::{DMatrix, DVector};

use crate::error::{Error, Result};

/// Times the open-loop replay is repeated with shorter steps when it drifts, and the factor.
pub(crate) const DRIFT_REFINEMENTS: usize = 2;
pub(crate) const DRIFT_REFINEMENT: f64 = 5.0;

/// The open-loop replay of the planar and the spatial check (shared): `run(step)` replays at
/// `step` and returns its result, its drift and whether the drift is within its limits. The
/// drift is the engine's integration error (first order in its step) plus anything wrong in the
/// plan, which no step removes: while it exceeds its limits the replay is repeated with steps
/// [`DRIFT_REFINEMENT`] times shorter, up to [`DRIFT_REFINEMENTS`] times, as long as
/// `affordable(finer step)` (a finer replay past the work cap is not run: the coarser verdict
/// stands). Returns the last run, its step, and (step, drift) of every run, the asked step first.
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

/// One planned row as the engines replay it (a planar [`Sample`] or a spatial
/// [`super::spatial::SpatialSample`]).
pub(crate) trait PlannedRow {
    /// Time (s).
    fn time(&self) -> f64;
    /// Joint angles (rad).
    fn angles(&self) -> &[f64];
    /// Joint rates (rad/s).
    fn rates(&self) -> &[f64];
    /// Joint torques (N m).
    fn torques(&self) -> &[f64];
}

/// Both sample types carry `t`, `q`, `qd` and `tau`.
macro_rules! planned_row {
    ($row:ty) => {
        impl PlannedRow for $row {
            fn time(&self) -> f64 {
                self.t
            }
            fn angles(&self) -> &[f64] {
                &self.q
            }
            fn rates(&self) -> &[f64] {
                &self.qd
            }
            fn torques(&self) -> &[f64] {
                &self.tau
            }
        }
    };
}
pub(crate) use planned_row;

/// What the shared replay steps need of a rapier multibody (rapier2d's planar arm, rapier3d's
/// URDF chain), joints in chain order.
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

/// Drives the multibody open loop with the plan's torques (linear between samples, in steps of
/// at most `step`) from its first state; `record` reads the state at the first sample and after
/// every interval. Returns the records and the pipeline steps taken.
pub(crate) fn drive_open_loop<E: Engine, R: PlannedRow, S>(
    engine: &mut E,
    samples: &[R],
    step: f64,
    substeps: usize,
    mut record: impl FnMut(&mut E) -> Result<S>,
) -> Result<(Vec<S>, usize)> {
    let first = &samples[0];
    engine.put_state(first.angles(), first.rates())?;
    let mut states = Vec::with_capacity(samples.len());
    states.push(record(engine)?);
    let mut steps = 0;
    let mut tau = vec![0.0; first.torques().len()];
    for pair in samples.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        let span = b.time() - a.time();
        if span > 0.0 {
            let count = (span / step).ceil().max(1.0) as usize;
            let dt = span / count as f64;
            for k in 0..count {
                // The torque is linear over the interval: its mean over a step is its value
                // at the step's midpoint.
                let u = (k as f64 + 0.5) / count as f64;
                for ((t, ta), tb) in tau.iter_mut().zip(a.torques()).zip(b.torques()) {
                    *t = ta + u * (tb - ta);
                }
                engine.put_torques(&tau);
                engine.advance(dt, substeps);
                steps += 1;
            }
        }
        states.push(record(engine)?);
    }
    Ok((states, steps))
}

/// A replay's per-sample series as CSV: `t`, `tau_engine1..n`, `q_replay1..n`, then the named
/// `tail` columns (the replayed hand or tool point), one row per sample.
pub(crate) fn replay_csv<'a>(
    n: usize,
    tail: &[&str],
    rows: impl Iterator<Item = (f64, &'a [f64], &'a [f64], &'a [f64])>,
) -> String {
    let mut header = vec!["t".to_string()];
    header.extend((1..=n).map(|i| format!("tau_engine{i}")));
    header.extend((1..=n).map(|i| format!("q_replay{i}")));
    header.extend(tail.iter().map(|c| (*c).to_string()));
    let mut text = header.join(",");
    text.push('\n');
    for (t, tau, q, point) in rows {
        let mut fields = vec![format!("{t:e}")];
        fields.extend(tau.iter().chain(q).chain(point).map(|x| format!("{x:e}")));
        text.push_str(&fields.join(","));
        text.push('\n');
    }
    text
}

/// `value <= limit`, false for NaN.
pub(crate) fn within(value: f64, limit: f64) -> bool {
    value <= limit
}

/// The larger of two errors; NaN counts as infinitely bad.
pub(crate) fn worse(current: f64, candidate: f64) -> f64 {
    if candidate.is_nan() {
        f64::INFINITY
    } else {
        current.max(candidate)
    }
}

pub(crate) fn lost_multibody() -> Error {
    Error::Unsupported {
        what: "rapier lost the arm's multibody".to_string(),
    }
}
