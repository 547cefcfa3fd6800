//! How a replay's errors are compared, kept and freed of the engine's own integration error.

/// Largest hand drift accepted in the open-loop replay (m): 0.1 mm. A spatial arm's tool point
/// is held to the same.
pub const HAND_DRIFT_LIMIT: f64 = 1e-4;

/// Times the open-loop replay is repeated with shorter steps when it drifts, and the factor.
pub(crate) const DRIFT_REFINEMENTS: usize = 2;
pub(crate) const DRIFT_REFINEMENT: f64 = 5.0;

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

/// The part of an open-loop drift that no shorter step removes, from the drifts of the runs
/// with steps [`DRIFT_REFINEMENT`] times shorter each: rapier's integration error is first order
/// in its step, d(h) = d0 + c h, so the last two runs give d0 = (r d(h / r) - d(h)) / (r - 1).
/// Only when the last refinement shrank the drift by at least half of the first-order factor r
/// (otherwise the drift is not the engine's error and the finest run's drift stands). A joint
/// that carries no torque, such as a hand held at an angle on a circle, drifts slowly and
/// converges at the expected rate.
pub(crate) fn plan_drift(runs: &[f64]) -> f64 {
    match runs {
        [.., coarse, fine] if *fine <= coarse / (0.5 * DRIFT_REFINEMENT) => {
            ((DRIFT_REFINEMENT * fine - coarse) / (DRIFT_REFINEMENT - 1.0)).max(0.0)
        }
        [.., fine] => *fine,
        [] => f64::INFINITY,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_a_drift_that_shrinks_at_the_first_order_rate_is_put_down_to_the_engine() {
        // The held-angle example's torque-free hand link: 5x shorter steps, 6.9x and 5.2x less.
        let converging = [6.44e-2, 9.37e-3, 1.81e-3];
        assert!(plan_drift(&converging) < 1e-4, "{}", plan_drift(&converging));
        // A wrong plan drifts whatever the step: its finest drift stands.
        assert_eq!(plan_drift(&[2.0e-3, 1.9e-3]), 1.9e-3);
        assert_eq!(plan_drift(&[5.0e-3, 2.1e-3]), 2.1e-3);
        // One run (or none) cannot show convergence.
        assert_eq!(plan_drift(&[3.0e-3]), 3.0e-3);
        assert!(plan_drift(&[]).is_infinite());
    }

    #[test]
    fn nan_is_never_within_and_always_worst() {
        assert!(!within(f64::NAN, 1.0));
        assert_eq!(worse(0.5, f64::NAN), f64::INFINITY);
        assert_eq!(worse(0.5, 0.25), 0.5);
    }
}
