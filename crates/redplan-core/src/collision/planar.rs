//! A planar arm's collision model: every link a capsule of `collision.link_radius` around the
//! segment between its joints, the obstacles circles, rectangles and half-planes.

use parry2d_f64::math::{Pose, Vector};
use parry2d_f64::query;
use parry2d_f64::shape::{Ball, Cuboid, HalfSpace, Segment, SharedShape};

use crate::collision::{Closest, Pair};
use crate::error::{Error, Result};
use crate::scenario::collision::planar_link_names;
use crate::scenario::{Scenario, ShapeKind};

/// One obstacle as parry sees it, with a bounding circle (none for a half-plane) to skip the
/// links far from it.
#[derive(Clone, Debug)]
struct Obstacle {
    name: String,
    shape: SharedShape,
    pose: Pose,
    bound: Option<(Vector, f64)>,
}

/// The planar arm's links and the scenario's obstacles.
#[derive(Clone, Debug)]
pub struct PlanarModel {
    lengths: Vec<f64>,
    radius: f64,
    clearance: f64,
    obstacles: Vec<Obstacle>,
    /// Pairs of non-adjacent links checked against each other.
    self_pairs: Vec<(usize, usize)>,
    obstacle_pairs: Vec<(usize, usize)>,
    links: Vec<String>,
}

/// Most links a planar arm has here; joint positions live on the stack.
const MAX_LINKS: usize = 8;

impl PlanarModel {
    /// The model of a planar scenario's `[collision]` section; `None` without one.
    pub fn of(scenario: &Scenario) -> Result<Option<PlanarModel>> {
        let Some(spec) = &scenario.collision else {
            return Ok(None);
        };
        let arm = scenario.planar_arm("collision")?;
        let n = arm.dof();
        if n > MAX_LINKS {
            return Err(Error::invalid(
                "collision",
                n,
                format!("collision is checked for planar arms of up to {MAX_LINKS} links"),
            ));
        }
        let links = planar_link_names(n);
        let self_pairs = crate::collision::self_pairs(spec, &links);
        let obstacle_pairs = crate::collision::obstacle_pairs(spec, &links);
        let obstacles = spec
            .obstacles
            .iter()
            .map(|o| {
                let position = Vector::new(o.position[0], o.position[1]);
                let pose = Pose::new(position, o.planar_angle());
                let (shape, bound) = match o.shape {
                    ShapeKind::Circle => {
                        let r = o.radius.unwrap_or(0.0);
                        (SharedShape::new(Ball::new(r)), Some((position, r)))
                    }
                    ShapeKind::Box => {
                        let size = o.size.as_deref().unwrap_or(&[0.0, 0.0]);
                        let half = Vector::new(size[0] / 2.0, size[1] / 2.0);
                        (
                            SharedShape::new(Cuboid::new(half)),
                            Some((position, half.length())),
                        )
                    }
                    _ => {
                        let normal = o.normal.as_deref().unwrap_or(&[0.0, 1.0]);
                        let normal = Vector::new(normal[0], normal[1]).normalize();
                        // The normal is given in the world frame: the pose only places it.
                        (SharedShape::new(HalfSpace::new(normal)), None)
                    }
                };
                let pose = if o.shape == ShapeKind::HalfPlane {
                    Pose::new(position, 0.0)
                } else {
                    pose
                };
                Obstacle {
                    name: o.name.clone(),
                    shape,
                    pose,
                    bound,
                }
            })
            .collect();
        Ok(Some(PlanarModel {
            lengths: arm.links.iter().map(|l| l.length).collect(),
            radius: spec.link_radius,
            clearance: spec.clearance,
            obstacles,
            self_pairs,
            obstacle_pairs,
            links,
        }))
    }

    /// The clearance the arm keeps (m).
    pub fn clearance(&self) -> f64 {
        self.clearance
    }

    /// The number of links.
    pub fn links(&self) -> usize {
        self.lengths.len()
    }

    /// True when there is nothing to check (no obstacle, no pair of links).
    pub fn is_empty(&self) -> bool {
        self.obstacle_pairs.is_empty() && self.self_pairs.is_empty()
    }

    /// The joint positions (base first, hand last) from the links' unit directions.
    fn joints(&self, directions: &[[f64; 2]]) -> [Vector; MAX_LINKS + 1] {
        let mut p = [Vector::ZERO; MAX_LINKS + 1];
        for (k, (l, d)) in self.lengths.iter().zip(directions).enumerate() {
            p[k + 1] = p[k] + Vector::new(d[0], d[1]) * *l;
        }
        p
    }

    /// The joint positions from the joint angles (each relative to the link before).
    fn joints_of_angles(&self, q: &[f64]) -> [Vector; MAX_LINKS + 1] {
        let mut d = [[0.0; 2]; MAX_LINKS];
        crate::planar::dynamics::link_directions(q, &mut d[..q.len().min(MAX_LINKS)]);
        self.joints(&d[..self.lengths.len().min(q.len())])
    }

    /// Distance of link `k`'s capsule to obstacle `o`.
    fn to_obstacle(&self, p: &[Vector], k: usize, o: &Obstacle) -> f64 {
        let segment = Segment::new(p[k], p[k + 1]);
        let d =
            query::distance(&Pose::IDENTITY, &segment, &o.pose, o.shape.as_ref()).map_or(0.0, |d| d.distance);
        d - self.radius
    }

    /// Distance between the capsules of links `i` and `j`.
    fn between(&self, p: &[Vector], i: usize, j: usize) -> f64 {
        let (a, b) = (Segment::new(p[i], p[i + 1]), Segment::new(p[j], p[j + 1]));
        let d = query::distance(&Pose::IDENTITY, &a, &Pose::IDENTITY, &b).map_or(0.0, |d| d.distance);
        d - 2.0 * self.radius
    }

    /// A lower bound on the distance of link `k` to obstacle `o` from bounding circles.
    fn far_bound(&self, p: &[Vector], k: usize, o: &Obstacle) -> f64 {
        match o.bound {
            Some((c, r)) => {
                let mid = (p[k] + p[k + 1]) / 2.0;
                (mid - c).length() - self.lengths[k] / 2.0 - r - self.radius
            }
            None => f64::NEG_INFINITY,
        }
    }

    /// The smallest distances at the links' unit `directions`: to the obstacles and between
    /// links (each `None` when there is none to measure).
    pub fn closest(&self, directions: &[[f64; 2]]) -> (Option<Closest>, Option<Closest>) {
        self.closest_at(&self.joints(directions))
    }

    /// [`PlanarModel::closest`] at joint angles `q`.
    pub fn closest_of_angles(&self, q: &[f64]) -> (Option<Closest>, Option<Closest>) {
        self.closest_at(&self.joints_of_angles(q))
    }

    fn closest_at(&self, p: &[Vector]) -> (Option<Closest>, Option<Closest>) {
        crate::collision::closest_of(&At { model: self, p })
    }

    /// True when every distance at the links' unit `directions` is at least `margin` (m); the
    /// pairs whose bounding circles are farther apart than that are not measured.
    pub fn clear(&self, directions: &[[f64; 2]], margin: f64) -> bool {
        let p = self.joints(directions);
        crate::collision::clear_of(&At { model: self, p: &p }, margin)
    }

    /// Per joint, the farthest any point of the links after it can be from its axis (m): a
    /// turn of dq moves no point of the arm by more than the sum of reach_i |dq_i|.
    pub fn reaches(&self) -> Vec<f64> {
        let mut r: Vec<f64> = self
            .lengths
            .iter()
            .rev()
            .scan(0.0, |sum, l| {
                *sum += l;
                Some(*sum)
            })
            .collect();
        r.reverse();
        r
    }

    /// The names of a pair: the link's and the obstacle's or other link's.
    pub fn names(&self, pair: &Pair) -> [String; 2] {
        crate::collision::pair_names(&self.links, |m| self.obstacles[m].name.clone(), pair)
    }

    /// "link 'link 3' within 0.005 m of obstacle 'post'".
    pub fn describe(&self, pair: &Pair) -> String {
        crate::collision::describe(self.names(pair), pair, self.clearance)
    }
}

/// A model at one configuration (its joint points `p`).
struct At<'a> {
    model: &'a PlanarModel,
    p: &'a [Vector],
}

impl crate::collision::Measure for At<'_> {
    fn obstacle_pairs(&self) -> &[(usize, usize)] {
        &self.model.obstacle_pairs
    }

    fn self_pairs(&self) -> &[(usize, usize)] {
        &self.model.self_pairs
    }

    fn to_obstacle(&self, k: usize, m: usize) -> f64 {
        self.model.to_obstacle(self.p, k, &self.model.obstacles[m])
    }

    fn far_bound(&self, k: usize, m: usize) -> f64 {
        self.model.far_bound(self.p, k, &self.model.obstacles[m])
    }

    fn between(&self, i: usize, j: usize) -> f64 {
        self.model.between(self.p, i, j)
    }
}
