//! A proven upper bound on the constant hand speed of any motion (docs/bound.md).
//!
//! A motion here is what every planner produces: one elbow branch and a C^1 redundancy profile
//! eta(s) (hand orientation against arc length) with piecewise-continuous eta''. At hand speed v
//! the torques are `v^2 (a(s, eta, eta') + c(s, eta) eta'') + g(s, eta)`; a speed is proven
//! infeasible when an over-approximation of the (eta, eta') reachable along the path under the
//! torque limits becomes empty before the end of the path. The over-approximation uses interval
//! enclosures of the torque model ([`model`]) over grid cells and path stages ([`reach`]), so a
//! "no" is a proof, not a sample. The smallest proven-infeasible speed is the bound; it holds for
//! every speed above it as well, since each proof covers all speeds v >= V at once (the torque
//! limits enter as (T - g) / v^2 with 1 / v^2 in [0, 1 / V^2]).
//!
//! The pieces, bottom up: [`interval`] arithmetic and [`dual`] numbers with their centred and
//! Taylor forms; the interval [`model`] of the torques over a box; the path's boxes and jets over
//! a stretch ([`jets`]); what a proof is about ([`problem`]); the eta'' a box admits
//! ([`admissible`](mod@admissible), [`column`] forms, [`affine`] bounds and [`polygon`]s of states); the eta'
//! range ([`rates`]); the reachable sets along the path ([`reach`]); one speed tested over the
//! levels ([`cascade`]); and the search over speeds and levels ([`driver`]), with its
//! [`settings`] and [`report`] and the [`plan_bound`] block of a plan.

pub use crate::motion::plan_bound::{BoundStatus, PlanBound, Resolution};

pub mod admissible;
pub mod affine;
pub mod cascade;
pub mod column;
pub mod driver;
pub mod dual;
pub mod guess;
pub mod interval;
pub mod jets;
pub mod model;
pub mod plan_bound;
pub mod polygon;
pub mod problem;
pub mod rates;
pub mod reach;
pub mod report;
pub mod settings;
#[cfg(test)]
mod testing;

pub use admissible::{Admitted, Slope, admissible, admissible_centred, admitted_taylor};
pub use driver::{upper_bound, upper_bound_above};
pub use guess::speed_guess;
pub use jets::{Stretch, knots, path_box, path_jet, path_jet2};
pub use problem::{Limits, Problem, SpeedRange};
pub use rates::{RateRange, Spend, prove_rate_range, rate_range};
pub use report::{BoundPoint, BoundReport, relaxations};
pub use settings::BoundSettings;
