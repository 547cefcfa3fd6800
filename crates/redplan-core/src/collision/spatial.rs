//! A spatial arm's collision model. When the URDF has `<collision>` geometry, its bodies are
//! those shapes ([`ArmGeometry`]); otherwise every moving link is a capsule of
//! `collision.link_radius` around the segment from its joint's origin to the next joint's (the
//! last to the tool point). The obstacles are planes, boxes, spheres, cylinders, capsules and
//! meshes (the convex hull of their vertices).

use nalgebra::{Isometry3, UnitQuaternion};
use parry3d_f64::math::{Pose, Rot3, Vector};
use parry3d_f64::query;
use parry3d_f64::shape::{
    Ball, Capsule, ConvexPolyhedron, Cuboid, Cylinder, HalfSpace, Segment, SharedShape,
};

use crate::collision::{Closest, Other, Pair};
use crate::error::{Error, Result};
use crate::scenario::{CollisionSpec, ObstacleSpec, ShapeKind};
use crate::spatial::SpatialArm;
use crate::spatial::geometry::{self, ArmGeometry, Obstacles, Shape, WorldShape, certified_distance};
use crate::spatial::urdf::urdf_transform;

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
    obstacle_pairs: Vec<(usize, usize)>,
    links: Vec<String>,
    /// The URDF's collision geometry and the obstacles for it; the capsules above stand aside.
    urdf: Option<Box<UrdfShapes>>,
}

/// The URDF's `<collision>` shapes per body (0 the base, k the body of joint k) and the
/// obstacles ready for them.
#[derive(Clone, Debug)]
struct UrdfShapes {
    geometry: ArmGeometry,
    obstacles: Obstacles,
    self_collision: bool,
}

fn vector(v: &nalgebra::Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

impl SpatialModel {
    /// The model of `spec` for `arm`.
    pub fn new(arm: &SpatialArm, spec: &CollisionSpec) -> Result<SpatialModel> {
        let links: Vec<String> = arm.joints().iter().map(|j| j.child_link.clone()).collect();
        let self_pairs = crate::collision::self_pairs(spec, &links);
        let obstacle_pairs = crate::collision::obstacle_pairs(spec, &links);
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
                ShapeKind::Mesh => {
                    let points: Vec<Vector> = mesh_points(o, k)?
                        .iter()
                        .map(|p| Vector::new(p.x, p.y, p.z))
                        .collect();
                    let hull = ConvexPolyhedron::from_convex_hull(&points).ok_or_else(|| {
                        Error::invalid(
                            format!("collision.obstacles[{k}].file"),
                            o.file.as_deref().unwrap_or(""),
                            "its convex hull is flat or degenerate (no volume)",
                        )
                    })?;
                    let radius = points.iter().map(|p| p.length()).fold(0.0, f64::max);
                    (SharedShape::new(hull), pose, Some(radius))
                }
                ShapeKind::Circle | ShapeKind::HalfPlane => {
                    return Err(Error::invalid(
                        format!("collision.obstacles[{k}].shape"),
                        o.shape.name(),
                        "a spatial arm takes plane, box, sphere, cylinder, capsule or mesh",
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
        let geometry = ArmGeometry::new(arm, &spec.exclude, &spec.obstacle_names(), "collision.exclude")?;
        let urdf = if geometry.is_empty() {
            None
        } else {
            let shapes = spec
                .obstacles
                .iter()
                .enumerate()
                .map(|(k, o)| world_shape(o, k))
                .collect::<Result<Vec<_>>>()?;
            Some(Box::new(UrdfShapes {
                geometry,
                obstacles: Obstacles::new(&shapes, "collision.obstacles")?,
                self_collision: spec.self_collision,
            }))
        };
        Ok(SpatialModel {
            arm: arm.clone(),
            radius: spec.link_radius,
            clearance: spec.clearance,
            obstacles,
            self_pairs,
            obstacle_pairs,
            links,
            urdf,
        })
    }

    /// True when the URDF's `<collision>` geometry is checked (not the capsules).
    pub fn uses_urdf_geometry(&self) -> bool {
        self.urdf.is_some()
    }

    /// The bodies' frames at q: the base's, then each joint's.
    fn frames(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        let mut t = Isometry3::identity();
        let mut frames = Vec::with_capacity(q.len() + 1);
        frames.push(t);
        for (joint, &qi) in self.arm.joints().iter().zip(q) {
            t *= joint.transform(qi);
            frames.push(t);
        }
        frames
    }

    /// The clearance the arm keeps (m).
    pub fn clearance(&self) -> f64 {
        self.clearance
    }

    /// True when there is nothing to check.
    pub fn is_empty(&self) -> bool {
        match &self.urdf {
            Some(u) => u.obstacles.is_empty() && (!u.self_collision || u.geometry.self_pairs().is_empty()),
            None => self.obstacle_pairs.is_empty() && self.self_pairs.is_empty(),
        }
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
        if let Some(u) = &self.urdf {
            return u.closest(&self.frames(q), f64::INFINITY);
        }
        let p = self.points(q);
        crate::collision::closest_of(&At { model: self, p: &p })
    }

    /// True when every distance at `q` is at least `margin` (m).
    pub fn clear(&self, q: &[f64], margin: f64) -> bool {
        if let Some(u) = &self.urdf {
            let (a, b) = u.closest(&self.frames(q), margin);
            return [a, b].into_iter().flatten().all(|c| c.distance >= margin);
        }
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

    /// For joints turning by at most `dq` (rad, per joint), whatever the path: how far a
    /// distance to an obstacle and one between two links can change at most (m).
    pub fn motion_bounds(&self, dq: &[f64]) -> (f64, f64) {
        match &self.urdf {
            Some(u) => {
                let g = &u.geometry;
                let moved: Vec<f64> = (0..g.bodies()).map(|b| g.motion_bound(b, dq)).collect();
                let obstacle = moved.iter().copied().fold(0.0, f64::max);
                let between = g
                    .self_pairs()
                    .iter()
                    .map(|&(a, b)| moved[a] + moved[b])
                    .fold(0.0, f64::max);
                (obstacle, between)
            }
            None => {
                let moved: f64 = self.reaches().iter().zip(dq).map(|(r, d)| r * d.abs()).sum();
                (moved, 2.0 * moved)
            }
        }
    }

    /// The moving links' names (each joint's child link).
    pub fn link_names(&self) -> &[String] {
        &self.links
    }

    /// The names of a pair: the link's and the obstacle's or other link's.
    pub fn names(&self, pair: &Pair) -> [String; 2] {
        if let Some(u) = &self.urdf {
            let body = |b: usize| u.geometry.body_name(b).to_string();
            let other = match pair.other {
                Other::Obstacle(m) => u.obstacles.name(m).to_string(),
                Other::Link(b) => body(b),
            };
            return [body(pair.link), other];
        }
        crate::collision::pair_names(&self.links, |m| self.obstacles[m].name.clone(), pair)
    }
}

impl UrdfShapes {
    /// The smallest distances to the obstacles and between bodies at `frames`, exact below
    /// `cutoff` (pairs: [`Pair::link`] a body, 0 the base).
    fn closest(&self, frames: &[Isometry3<f64>], cutoff: f64) -> (Option<Closest>, Option<Closest>) {
        let pair = |c: geometry::Closest| Closest {
            distance: c.distance,
            pair: Pair {
                link: c.body,
                other: match c.other {
                    geometry::Other::Obstacle(m) => Other::Obstacle(m),
                    geometry::Other::Body(b) => Other::Link(b),
                },
            },
        };
        let obstacle = self
            .geometry
            .closest_obstacle(frames, &self.obstacles, cutoff)
            .map(pair);
        let between = if self.self_collision {
            self.geometry.closest_self(frames, cutoff).map(pair)
        } else {
            None
        };
        (obstacle, between)
    }
}

/// The vertices of mesh obstacle `k` (scaled), refused as its `file`.
fn mesh_points(o: &ObstacleSpec, k: usize) -> Result<Vec<nalgebra::Point3<f64>>> {
    let file = o.file.as_deref().unwrap_or("");
    let scale = o.scale.unwrap_or(1.0);
    let points = geometry::read_mesh_vertices(std::path::Path::new(file))
        .map_err(|reason| Error::invalid(format!("collision.obstacles[{k}].file"), file, reason))?;
    Ok(points.into_iter().map(|p| p * scale).collect())
}

/// Obstacle `k` as the URDF geometry takes it: rpy as in URDF, cylinders and capsules along
/// their local z, a plane's normal outward.
fn world_shape(o: &ObstacleSpec, k: usize) -> Result<WorldShape> {
    let position = [o.position[0], o.position[1], o.position[2]];
    let r = o.radius.unwrap_or(0.0);
    let length = o.length.unwrap_or(0.0);
    let mut pose = urdf_transform(position, o.rpy.unwrap_or([0.0; 3]));
    let shape = match o.shape {
        ShapeKind::Sphere => Shape::Sphere { radius: r },
        ShapeKind::Box => {
            let s = o.size.as_deref().unwrap_or(&[0.0; 3]);
            Shape::Box {
                size: [s[0], s[1], s[2]],
            }
        }
        ShapeKind::Cylinder => Shape::Cylinder { radius: r, length },
        ShapeKind::Capsule => Shape::Capsule { radius: r, length },
        ShapeKind::Plane => {
            let n = o.normal.as_deref().unwrap_or(&[0.0, 0.0, 1.0]);
            pose = urdf_transform(position, [0.0; 3]);
            Shape::HalfSpace {
                normal: [n[0], n[1], n[2]],
            }
        }
        ShapeKind::Mesh => Shape::Convex {
            points: mesh_points(o, k)?,
        },
        ShapeKind::Circle | ShapeKind::HalfPlane => {
            return Err(Error::invalid(
                format!("collision.obstacles[{k}].shape"),
                o.shape.name(),
                "a spatial arm takes plane, box, sphere, cylinder, capsule or mesh",
            ));
        }
    };
    Ok(WorldShape {
        name: o.name.clone(),
        shape,
        pose,
    })
}

/// A model at one configuration (its joint points `p`).
struct At<'a> {
    model: &'a SpatialModel,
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
