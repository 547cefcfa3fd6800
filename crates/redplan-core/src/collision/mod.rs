//! Collision (docs/design.md, "Collision"): how far the arm at a configuration is from the
//! scenario's obstacles and its links from each other, and which pair is closest.
//!
//! The geometry is built from the scenario alone, so the planners' task and the certificate each
//! build their own model and share only this code. Distances come from parry between a link's
//! segment and an obstacle's shape, less the link's radius.

pub mod planar;

pub use planar::PlanarModel;

/// The two things a distance is measured between: a link (0-based) and an obstacle or another
/// link.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Pair {
    /// The link.
    pub link: usize,
    /// What it is measured to.
    pub other: Other,
}

/// The second member of a [`Pair`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Other {
    /// An obstacle (index in `collision.obstacles`).
    Obstacle(usize),
    /// Another link of the arm (0-based).
    Link(usize),
}

/// The smallest distance at one configuration and the pair it is between.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Closest {
    /// Distance (m); zero or less when the shapes touch.
    pub distance: f64,
    /// Between what.
    pub pair: Pair,
}

impl Closest {
    /// The smaller of two.
    pub fn min(self, other: Closest) -> Closest {
        if other.distance < self.distance {
            other
        } else {
            self
        }
    }
}
