//! Collision (docs/design.md, "Collision"): how far the arm at a configuration is from the
//! scenario's obstacles and its links from each other, and which pair is closest.
//!
//! The geometry is built from the scenario alone, so the planners' task and the certificate each
//! build their own model and share only this code. Distances come from parry between a link's
//! segment and an obstacle's shape, less the link's radius.

pub mod planar;
pub mod spatial;

pub use planar::PlanarModel;
pub use spatial::SpatialModel;

use crate::error::Result;
use crate::scenario::{CollisionSpec, Scenario};

/// The collision model of a scenario's arm, planar or spatial.
#[derive(Clone, Debug)]
pub enum Model {
    /// A planar arm's.
    Planar(PlanarModel),
    /// A spatial arm's.
    Spatial(Box<SpatialModel>),
}

impl Model {
    /// The model of the scenario's `[collision]` section; `None` without one.
    pub fn of(scenario: &Scenario) -> Result<Option<Model>> {
        let Some(spec) = &scenario.collision else {
            return Ok(None);
        };
        match scenario.arm.urdf() {
            Some(urdf) => Ok(Some(Model::Spatial(Box::new(SpatialModel::new(
                &urdf.load()?,
                spec,
            )?)))),
            None => Ok(PlanarModel::of(scenario)?.map(Model::Planar)),
        }
    }

    /// The clearance (m).
    pub fn clearance(&self) -> f64 {
        match self {
            Model::Planar(m) => m.clearance(),
            Model::Spatial(m) => m.clearance(),
        }
    }

    /// True when there is nothing to check.
    pub fn is_empty(&self) -> bool {
        match self {
            Model::Planar(m) => m.is_empty(),
            Model::Spatial(m) => m.is_empty(),
        }
    }

    /// The smallest distances at joint angles `q`: to the obstacles and between links.
    pub fn closest_of_angles(&self, q: &[f64]) -> (Option<Closest>, Option<Closest>) {
        match self {
            Model::Planar(m) => m.closest_of_angles(q),
            Model::Spatial(m) => m.closest_of_angles(q),
        }
    }

    /// The closest pair at joint angles `q` when it is closer than the clearance.
    pub fn too_close(&self, q: &[f64]) -> Option<Closest> {
        smallest(self.closest_of_angles(q)).filter(|c| c.distance < self.clearance())
    }

    /// Per joint, the farthest any point after it is from its axis (m).
    pub fn reaches(&self) -> Vec<f64> {
        match self {
            Model::Planar(m) => m.reaches(),
            Model::Spatial(m) => m.reaches(),
        }
    }

    /// For joints turning by at most `dq` (rad, per joint), whatever the path: how far a
    /// distance to an obstacle and one between two links can change at most (m).
    pub fn motion_bounds(&self, dq: &[f64]) -> (f64, f64) {
        match self {
            Model::Planar(m) => {
                let moved: f64 = m.reaches().iter().zip(dq).map(|(r, d)| r * d.abs()).sum();
                (moved, 2.0 * moved)
            }
            Model::Spatial(m) => m.motion_bounds(dq),
        }
    }

    /// The names of a pair.
    pub fn names(&self, pair: &Pair) -> [String; 2] {
        match self {
            Model::Planar(m) => m.names(pair),
            Model::Spatial(m) => m.names(pair),
        }
    }
}

/// "link 'link 3' within 0.005 m of obstacle 'post'" (or "of link 'link 1'").
pub fn describe(names: [String; 2], pair: &Pair, clearance: f64) -> String {
    let [link, other] = names;
    let what = match pair.other {
        Other::Obstacle(_) => "obstacle",
        Other::Link(_) => "link",
    };
    format!(
        "link '{link}' within {} m of {what} '{other}'",
        crate::error::compact(clearance)
    )
}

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

/// The pairs of links (i, j), j >= i + 2, checked against each other: none without
/// `self_collision`, and none `exclude` names.
pub(crate) fn self_pairs(spec: &CollisionSpec, links: &[String]) -> Vec<(usize, usize)> {
    let n = links.len();
    if !spec.self_collision {
        return Vec::new();
    }
    (0..n)
        .flat_map(|i| (i + 2..n).map(move |j| (i, j)))
        .filter(|&(i, j)| !spec.excludes(&links[i], &links[j]))
        .collect()
}

/// The (link, obstacle) pairs checked, obstacle by obstacle: all but those `exclude` names.
pub(crate) fn obstacle_pairs(spec: &CollisionSpec, links: &[String]) -> Vec<(usize, usize)> {
    let obstacles = &spec.obstacles;
    (0..obstacles.len())
        .flat_map(|m| (0..links.len()).map(move |k| (k, m)))
        .filter(|&(k, m)| !spec.excludes(&links[k], &obstacles[m].name))
        .collect()
}

/// What the search for the closest pair needs of a model at one configuration.
pub(crate) trait Measure {
    /// The (link, obstacle) pairs checked.
    fn obstacle_pairs(&self) -> &[(usize, usize)];
    /// The pairs of links checked against each other.
    fn self_pairs(&self) -> &[(usize, usize)];
    /// Distance of link k to obstacle m.
    fn to_obstacle(&self, k: usize, m: usize) -> f64;
    /// A lower bound on it from bounding volumes (cheap).
    fn far_bound(&self, k: usize, m: usize) -> f64;
    /// Distance between links i and j.
    fn between(&self, i: usize, j: usize) -> f64;
}

/// The smallest distances to the obstacles and between links.
pub(crate) fn closest_of(at: &impl Measure) -> (Option<Closest>, Option<Closest>) {
    let mut obstacle: Option<Closest> = None;
    for &(k, m) in at.obstacle_pairs() {
        let c = Closest {
            distance: at.to_obstacle(k, m),
            pair: Pair {
                link: k,
                other: Other::Obstacle(m),
            },
        };
        obstacle = Some(obstacle.map_or(c, |b| b.min(c)));
    }
    let mut between: Option<Closest> = None;
    for &(i, j) in at.self_pairs() {
        let c = Closest {
            distance: at.between(i, j),
            pair: Pair {
                link: i,
                other: Other::Link(j),
            },
        };
        between = Some(between.map_or(c, |b| b.min(c)));
    }
    (obstacle, between)
}

/// True when every distance is at least `margin`; pairs whose bounding volumes are farther
/// apart are not measured.
pub(crate) fn clear_of(at: &impl Measure, margin: f64) -> bool {
    for &(k, m) in at.obstacle_pairs() {
        if at.far_bound(k, m) < margin && at.to_obstacle(k, m) < margin {
            return false;
        }
    }
    at.self_pairs().iter().all(|&(i, j)| at.between(i, j) >= margin)
}

/// The smaller of the two distances [`Model::closest_of_angles`] gives.
pub fn smallest((a, b): (Option<Closest>, Option<Closest>)) -> Option<Closest> {
    match (a, b) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

/// The names of a pair: `links[pair.link]` and the obstacle's (`obstacle(m)`) or link's.
pub(crate) fn pair_names(links: &[String], obstacle: impl Fn(usize) -> String, pair: &Pair) -> [String; 2] {
    let other = match pair.other {
        Other::Obstacle(m) => obstacle(m),
        Other::Link(j) => links[j].clone(),
    };
    [links[pair.link].clone(), other]
}
