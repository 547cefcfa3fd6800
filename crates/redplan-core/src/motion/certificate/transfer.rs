//! The certificate of transfers (docs/design.md, "Transfers"): a motion from rest to rest that
//! starts from `run.start` (ends at `run.end`) begins (ends) with samples in which the hand does
//! not move along the path (sd = sdd = 0) while the joints move. Those samples are checked like
//! every other for torques, joint speeds, position limits, clearance and the consistency of q, qd
//! and qdd, but not against the path; the motion's first (last) sample must be the given
//! configuration, at rest.

use std::ops::Range;

use crate::motion::sample::Sample;
use crate::scenario::Scenario;

/// A written configuration equals the given one to this (rad, m).
const CONFIGURATION_TOLERANCE: f64 = 1e-9;

/// The samples on the path: all but the transfers' (a leading run with sd = sdd = 0 when the
/// scenario has `run.start`, a trailing one when it has `run.end`).
pub(crate) fn on_path(scenario: &Scenario, samples: &[Sample]) -> Range<usize> {
    let still = |x: &Sample| x.sd == Some(0.0) && x.sdd == Some(0.0);
    let run = &scenario.run;
    let first = if run.start.is_some() {
        samples.iter().position(|x| !still(x)).unwrap_or(samples.len())
    } else {
        0
    };
    let end = if run.end.is_some() {
        samples.iter().rposition(|x| !still(x)).map_or(first, |k| k + 1)
    } else {
        samples.len()
    };
    first..end.max(first)
}

/// The first sample at `run.start` and the last at `run.end`, where given.
pub(super) fn check_ends(scenario: &Scenario, samples: &[Sample], failures: &mut Vec<String>) {
    let run = &scenario.run;
    let ends = [
        ("first", "run.start", run.start.as_deref(), samples.first()),
        ("last", "run.end", run.end.as_deref(), samples.last()),
    ];
    for (which, field, given, sample) in ends {
        let (Some(given), Some(sample)) = (given, sample) else {
            continue;
        };
        let gap = if given.len() == sample.q.len() {
            given
                .iter()
                .zip(&sample.q)
                .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()))
        } else {
            f64::INFINITY
        };
        if gap.is_nan() || gap > CONFIGURATION_TOLERANCE {
            failures.push(format!("the {which} sample's q is {gap:.3e} from {field}"));
        }
    }
}
