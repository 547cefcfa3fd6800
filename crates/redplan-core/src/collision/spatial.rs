//! A spatial arm's collision model: every moving link a capsule of `collision.link_radius`
//! around the segment from its joint's origin to the next joint's (the last to the tool point),
//! the obstacles planes, boxes, spheres, cylinders and capsules.

use nalgebra::{Isometry3, UnitQuaternion};
use parry3d_f64::math::{Pose, Rot3, Vector};
use parry3d_f64::query;
use parry3d_f64::shape::{Ball, Capsule, Cuboid, Cylinder, HalfSpace, Segment, SharedShape};

use crate::collision::{Closest, Pair};
use crate::error::{Error, Result};
use crate::scenario::{CollisionSpec, ShapeKind};
use crate::spatial::SpatialArm;
use crate::spatial::geometry::certified_distance;

#[derive(Clone, Debug)]
struct Obstacle {
    name: String,
    shape: SharedShape,
    pose: Pose,
    /// A bounding sphere (none for a plane).
    bound: Option<(Vector, f64)>,
}

/// The spatial arm's links and the scenario's obstacles.
#[derive(Clone, Debug)]
pub struct SpatialModel {
    arm: SpatialArm,
    radius: f64,
    clearance: f64,
    obstacles: Vec<Obstacle>,
    self_pairs: Vec<(usize, usize)>,
    links: Vec<String>,
}

fn vector(v: &nalgebra::Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

impl SpatialModel {
    /// The model of `spec` for `arm`.
    pub fn new(arm: &SpatialArm, spec: &CollisionSpec) -> Result<SpatialModel> {
        let links: Vec<String> = arm.joints().iter().map(|j| j.child_link.clone()).collect();
        let n = links.len();
        let excluded = |i: usize, j: usize| {
            spec.exclude
                .iter()
                .any(|[a, b]| (a == &links[i] && b == &links[j]) || (a == &links[j] && b == &links[i]))
        };
        let mut self_pairs = Vec::new();
        if spec.self_collision {
            for i in 0..n {
                for j in i + 2..n {
                    if !excluded(i, j) {
                        self_pairs.push((i, j));
                    }
                }
            }
        }
        let mut obstacles = Vec::new();
        for (k, o) in spec.obstacles.iter().enumerate() {
            let position = Vector::new(o.position[0], o.position[1], o.position[2]);
            let [roll, pitch, yaw] = o.rpy.unwrap_or([0.0; 3]);
            let q = UnitQuaternion::from_euler_angles(roll, pitch, yaw);
            let rotation = Rot3::from_xyzw(q.i, q.j, q.k, q.w);
            let pose = Pose::from_parts(position, rotation);
            let r = o.radius.unwrap_or(0.0);
            let length = o.length.unwrap_or(0.0);
            let (shape, pose, bound) = match o.shape {
                ShapeKind::Sphere => (SharedShape::new(Ball::new(r)), pose, Some(r)),
                ShapeKind::Box => {
                    let s = o.size.as_deref().unwrap_or(&[0.0; 3]);
                    let half = Vector::new(s[0] / 2.0, s[1] / 2.0, s[2] / 2.0);
                    (SharedShape::new(Cuboid::new(half)), pose, Some(half.length()))
                }
                ShapeKind::Capsule => (
                    SharedShape::new(Capsule::new_z(length / 2.0, r)),
                    pose,
                    Some(length / 2.0 + r),
                ),
                ShapeKind::Cylinder => {
                    // parry's cylinder is along its y axis; the scenario's along z.
                    let to_z = Pose::from_rotation(Rot3::from_rotation_x(std::f64::consts::FRAC_PI_2));
                    (
                        SharedShape::new(Cylinder::new(length / 2.0, r)),
                        pose * to_z,
                        Some((length / 2.0).hypot(r)),
                    )
                }
                ShapeKind::Plane => {
                    let n = o.normal.as_deref().unwrap_or(&[0.0, 0.0, 1.0]);
                    let normal = Vector::new(n[0], n[1], n[2]).normalize();
                    (
                        SharedShape::new(HalfSpace::new(normal)),
                        Pose::from_translation(position),
                        None,
                    )
                }
                _ => {
                    return Err(Error::invalid(
                        format!("collision.obstacles[{k}].shape"),
                        o.shape.name(),
                        "mesh obstacles are not planned with yet; use plane, box, sphere, cylinder or capsule",
                    ));
                }
            };
            obstacles.push(Obstacle {
                name: o.name.clone(),
                shape,
                pose,
                bound: bound.map(|r| (position, r)),
            });
        }
        Ok(SpatialModel {
            arm: arm.clone(),
            radius: spec.link_radius,
            clearance: spec.clearance,
            obstacles,
            self_pairs,
            links,
        })
    }

    /// The clearance the arm keeps (m).
    pub fn clearance(&self) -> f64 {
        self.clearance
    }

    /// True when there is nothing to check.
    pub fn is_empty(&self) -> bool {
        self.obstacles.is_empty() && self.self_pairs.is_empty()
    }

    /// The joint origins and the tool point in the base frame at q: link k's segment runs
    /// from point k to point k + 1.
    pub fn points(&self, q: &[f64]) -> Vec<Vector> {
        let mut t = Isometry3::identity();
        let mut p = Vec::with_capacity(q.len() + 1);
        for (joint, &qi) in self.arm.joints().iter().zip(q) {
            t *= joint.transform(qi);
            p.push(vector(&t.translation.vector));
        }
        p.push(vector(&(t * self.arm.tool()).translation.vector));
        p
    }

    fn to_obstacle(&self, p: &[Vector], k: usize, o: &Obstacle) -> f64 {
        // Never above the true distance (parry's GJK may stop high on curved shapes).
        let segment = SharedShape::new(Segment::new(p[k], p[k + 1]));
        certified_distance(&Pose::IDENTITY, &segment, &o.pose, &o.shape) - self.radius
    }

    fn between(&self, p: &[Vector], i: usize, j: usize) -> f64 {
        let (a, b) = (Segment::new(p[i], p[i + 1]), Segment::new(p[j], p[j + 1]));
        query::distance(&Pose::IDENTITY, &a, &Pose::IDENTITY, &b).map_or(0.0, |d| d.distance)
            - 2.0 * self.radius
    }

    fn far_bound(&self, p: &[Vector], k: usize, o: &Obstacle) -> f64 {
        match o.bound {
            Some((c, r)) => {
                let mid = (p[k] + p[k + 1]) / 2.0;
                (mid - c).length() - (p[k + 1] - p[k]).length() / 2.0 - r - self.radius
            }
            None => f64::NEG_INFINITY,
        }
    }

    /// The smallest distances at joint angles `q`: to the obstacles and between links.
    pub fn closest_of_angles(&self, q: &[f64]) -> (Option<Closest>, Option<Closest>) {
        let p = self.points(q);
        crate::collision::closest_of(&At { model: self, p: &p })
    }

    /// True when every distance at `q` is at least `margin` (m).
    pub fn clear(&self, q: &[f64], margin: f64) -> bool {
        let p = self.points(q);
        crate::collision::clear_of(&At { model: self, p: &p }, margin)
    }

    /// Per joint, a bound on the distance from its axis of any point after it (m): the lengths
    /// of the joint offsets after it and the tool's.
    pub fn reaches(&self) -> Vec<f64> {
        let joints = self.arm.joints();
        let offsets: Vec<f64> = joints
            .iter()
            .skip(1)
            .map(|j| j.origin.translation.vector.norm())
            .chain(std::iter::once(self.arm.tool().translation.vector.norm()))
            .collect();
        (0..joints.len()).map(|i| offsets[i..].iter().sum()).collect()
    }

    /// The moving links' names (each joint's child link).
    pub fn link_names(&self) -> &[String] {
        &self.links
    }

    /// The names of a pair: the link's and the obstacle's or other link's.
    pub fn names(&self, pair: &Pair) -> [String; 2] {
        crate::collision::pair_names(&self.links, |m| self.obstacles[m].name.clone(), pair)
    }
}

/// A model at one configuration (its joint points `p`).
struct At<'a> {
    model: &'a SpatialModel,
    p: &'a [Vector],
}

impl crate::collision::Measure for At<'_> {
    fn counts(&self) -> (usize, usize) {
        (self.model.links.len(), self.model.obstacles.len())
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
