//! Angles.

use std::f64::consts::{PI, TAU};

/// The angle plus a multiple of 2 pi that lies in (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    let w = a - TAU * (a / TAU).round();
    if w <= -PI { w + TAU } else { w }
}
