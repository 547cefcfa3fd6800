//! Planar paths that several tests and examples plan on.

use redplan_core::{Direction, PathSpec};

/// One counter-clockwise turn of a circle from the polar angle 0 (m).
pub fn circle(center: [f64; 2], radius: f64) -> PathSpec {
    turn(center, radius, 0.0, Direction::Ccw)
}

/// One turn of a circle from the polar angle `start` (rad) in `direction`.
pub fn turn(center: [f64; 2], radius: f64, start: f64, direction: Direction) -> PathSpec {
    PathSpec::Circle {
        center,
        radius,
        start_angle: start,
        direction,
        turns: 1.0,
    }
}

/// A counter-clockwise rounded rectangle centred on the paper's circle, sides and corner radius
/// in m: a closed seam whose curvature jumps where the corners meet the sides.
pub fn rounded_rectangle(width: f64, height: f64, corner_radius: f64) -> PathSpec {
    PathSpec::RoundedRectangle {
        center: [0.25, 0.0],
        width,
        height,
        corner_radius,
        direction: Direction::Ccw,
    }
}
