//! Collision geometry of a spatial arm (docs/design.md, "Collision"): the shapes of every body
//! from the URDF's `<collision>` elements, where they are at a configuration, their distances to
//! obstacles in the world and between non-adjacent bodies, and how far any of their points moves
//! for a change of the joints.
//!
//! Bodies are counted as the arm's joints are: body 0 is the base (fixed in the world), body k
//! the one joint k moves (joints from 1), each named by its chain link. A body's shapes are its
//! chain link's and those of every link lumped onto it (fixed children, the bodies of locked
//! joints), in the body's frame. Primitives are taken exactly (parry3d's ball, cuboid, cylinder,
//! capsule); a mesh by the convex hull of its vertices, which keeps a distance conservative and
//! lets parry answer it by GJK. Distances are parry's, 0 for shapes that touch or overlap.
//!
//! A broad phase skips the pairs whose bounding spheres are farther apart than the smallest
//! distance found so far (or than a cutoff the caller gives), so a query costs a handful of exact
//! distances at most poses.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::math::{Pose, Rotation, Vector};
use parry3d_f64::query::{self, ClosestPoints};
use parry3d_f64::shape::{Ball, Capsule, ConvexPolyhedron, Cuboid, Cylinder, HalfSpace, SharedShape};

use super::model::SpatialArm;
use super::urdf::{CollisionElement, CollisionGeometry};
use crate::error::{Error, Result, compact};

pub mod mesh;

pub use mesh::read_mesh_vertices;

/// Largest size and distance from the origin (m) of a shape: far beyond any cell, below where
/// parry's arithmetic overflows.
pub const MAX_SIZE: f64 = 1e6;

/// A shape in its own frame (lengths in m).
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A ball of `radius` about the origin.
    Sphere {
        /// Radius.
        radius: f64,
    },
    /// A cuboid of edge lengths `size`, centred.
    Box {
        /// Edge lengths along x, y, z.
        size: [f64; 3],
    },
    /// A cylinder of `radius` and `length` along z, centred.
    Cylinder {
        /// Radius.
        radius: f64,
        /// Length along z.
        length: f64,
    },
    /// The segment of `length` along z, centred, swept by `radius`.
    Capsule {
        /// Radius.
        radius: f64,
        /// Length of the segment.
        length: f64,
    },
    /// Everything behind the plane through the origin with the outward `normal` (an obstacle
    /// only: a floor, a wall, a table top).
    HalfSpace {
        /// The outward normal (any length but zero).
        normal: [f64; 3],
    },
    /// The convex hull of `points` (a mesh's vertices, already scaled).
    Convex {
        /// The points.
        points: Vec<Point3<f64>>,
    },
}

impl Shape {
    /// Refuses what is no shape, with the reason (naming the attribute as a URDF or scenario
    /// writes it): non-finite or non-positive sizes, a zero normal, a hull of fewer than 4
    /// points.
    pub fn check(&self) -> std::result::Result<(), String> {
        let positive = |what: &str, v: f64| {
            if v.is_finite() && v > 0.0 && v <= MAX_SIZE {
                Ok(())
            } else {
                Err(format!(
                    "{what} must be a finite length greater than 0 and at most {MAX_SIZE:e} m (got {v})"
                ))
            }
        };
        match self {
            Shape::Sphere { radius } => positive("radius", *radius),
            Shape::Box { size } => size.iter().try_for_each(|&s| positive("size", s)),
            Shape::Cylinder { radius, length } | Shape::Capsule { radius, length } => {
                positive("radius", *radius)?;
                match self {
                    // A capsule of length 0 is a ball.
                    Shape::Capsule { .. } if *length == 0.0 => Ok(()),
                    _ => positive("length", *length),
                }
            }
            Shape::HalfSpace { normal } => {
                let n = Vector3::from(*normal);
                if n.iter().all(|v| v.is_finite()) && n.norm() > 1e-12 {
                    Ok(())
                } else {
                    Err(format!(
                        "normal must be a finite vector other than 0 (got {normal:?})"
                    ))
                }
            }
            Shape::Convex { points } => {
                if points
                    .iter()
                    .any(|p| !p.iter().all(|v| v.is_finite() && v.abs() <= MAX_SIZE))
                {
                    Err(format!(
                        "the mesh has a vertex not finite or beyond {MAX_SIZE:e} m"
                    ))
                } else if points.len() < 4 {
                    Err(format!(
                        "a convex hull needs at least 4 points (got {})",
                        points.len()
                    ))
                } else {
                    Ok(())
                }
            }
        }
    }

    /// The shape as parry takes it and the pose of parry's frame in the shape's (parry's
    /// cylinder stands along y, this one along z).
    fn parry(&self) -> std::result::Result<(SharedShape, Isometry3<f64>), String> {
        self.check()?;
        let identity = Isometry3::identity();
        Ok(match self {
            Shape::Sphere { radius } => (SharedShape::new(Ball::new(*radius)), identity),
            Shape::Box { size } => (
                SharedShape::new(Cuboid::new(Vector::new(
                    size[0] / 2.0,
                    size[1] / 2.0,
                    size[2] / 2.0,
                ))),
                identity,
            ),
            Shape::Cylinder { radius, length } => (
                SharedShape::new(Cylinder::new(length / 2.0, *radius)),
                Isometry3::from_parts(
                    Translation3::identity(),
                    UnitQuaternion::from_euler_angles(std::f64::consts::FRAC_PI_2, 0.0, 0.0),
                ),
            ),
            Shape::Capsule { radius, length } => {
                (SharedShape::new(Capsule::new_z(length / 2.0, *radius)), identity)
            }
            Shape::HalfSpace { normal } => {
                let n = Vector3::from(*normal).normalize();
                (
                    SharedShape::new(HalfSpace::new(Vector::new(n.x, n.y, n.z))),
                    identity,
                )
            }
            Shape::Convex { points } => {
                let points: Vec<Vector> = points.iter().map(|p| Vector::new(p.x, p.y, p.z)).collect();
                let hull = ConvexPolyhedron::from_convex_hull(&points)
                    .ok_or("its convex hull is flat or degenerate (no volume)")?;
                (SharedShape::new(hull), identity)
            }
        })
    }

    /// A sphere holding the shape (centre in the shape's frame, radius); None for a half-space.
    fn bounding_sphere(&self) -> Option<(Vector3<f64>, f64)> {
        match self {
            Shape::Sphere { radius } => Some((Vector3::zeros(), *radius)),
            Shape::Box { size } => Some((Vector3::zeros(), Vector3::from(*size).norm() / 2.0)),
            Shape::Cylinder { radius, length } => Some((Vector3::zeros(), radius.hypot(length / 2.0))),
            Shape::Capsule { radius, length } => Some((Vector3::zeros(), length / 2.0 + radius)),
            Shape::HalfSpace { .. } => None,
            Shape::Convex { points } => {
                let (mut lo, mut hi) = (Vector3::repeat(f64::INFINITY), Vector3::repeat(f64::NEG_INFINITY));
                for p in points {
                    lo = lo.inf(&p.coords);
                    hi = hi.sup(&p.coords);
                }
                let centre = (lo + hi) / 2.0;
                let radius = points
                    .iter()
                    .map(|p| (p.coords - centre).norm())
                    .fold(0.0, f64::max);
                Some((centre, radius))
            }
        }
    }
}

/// A shape placed in the world: an obstacle.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldShape {
    /// The name messages use.
    pub name: String,
    /// The shape.
    pub shape: Shape,
    /// Its frame in the world (the base link's frame).
    pub pose: Isometry3<f64>,
}

/// The obstacles, ready for distance queries.
#[derive(Debug, Clone)]
pub struct Obstacles {
    items: Vec<Placed>,
}

impl Obstacles {
    /// The obstacles `shapes`, refusing (as `field[i]`, i from 0) a shape [`Shape::check`]
    /// refuses or a non-finite pose.
    pub fn new(shapes: &[WorldShape], field: &str) -> Result<Obstacles> {
        let items = shapes
            .iter()
            .enumerate()
            .map(|(i, o)| {
                Placed::new(o.name.clone(), &o.shape, &o.pose)
                    .map_err(|reason| Error::invalid(format!("{field}[{i}]"), &o.name, reason))
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Obstacles { items })
    }

    /// Number of obstacles.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// True without obstacles.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// The name of obstacle `i`.
    pub fn name(&self, i: usize) -> &str {
        &self.items[i].label
    }
}

/// A shape as parry takes it, placed in a frame (a body's or the world's), with a bounding
/// sphere there (infinite for a half-space).
#[derive(Debug, Clone)]
struct Placed {
    label: String,
    shape: Shape,
    parry: SharedShape,
    /// The shape's frame in the body's (or world) frame.
    own: Isometry3<f64>,
    /// parry's frame in the body's (or world) frame.
    pose: Isometry3<f64>,
    centre: Vector3<f64>,
    radius: f64,
}

impl Placed {
    fn new(label: String, shape: &Shape, pose: &Isometry3<f64>) -> std::result::Result<Placed, String> {
        let finite = pose
            .translation
            .vector
            .iter()
            .all(|v| v.is_finite() && v.abs() <= MAX_SIZE)
            && pose.rotation.coords.iter().all(|v| v.is_finite());
        if !finite {
            return Err(format!(
                "its position and rotation must be finite numbers, the position within {MAX_SIZE:e} m"
            ));
        }
        let (parry, correction) = shape.parry()?;
        let (centre, radius) = shape
            .bounding_sphere()
            .map_or((pose.translation.vector, f64::INFINITY), |(c, r)| {
                ((pose * Point3::from(c)).coords, r)
            });
        Ok(Placed {
            label,
            shape: shape.clone(),
            parry,
            own: *pose,
            pose: pose * correction,
            centre,
            radius,
        })
    }

    /// The signed gap between the bounding spheres (a lower bound on the distance), the
    /// half-space's signed distance to the other sphere for a half-space.
    fn gap(&self, centre: &Vector3<f64>, radius: f64, other_centre: &Vector3<f64>) -> f64 {
        if self.radius.is_finite() {
            (centre - other_centre).norm() - radius - self.radius
        } else if let Shape::HalfSpace { normal } = &self.shape {
            let n = self.pose.rotation * Vector3::from(*normal).normalize();
            n.dot(&(centre - self.pose.translation.vector)) - radius
        } else {
            f64::NEG_INFINITY
        }
    }
}

fn parry_pose(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    let q = iso.rotation.coords;
    Pose::from_parts(
        Vector::new(t.x, t.y, t.z),
        Rotation::from_xyzw(q[0], q[1], q[2], q[3]),
    )
}

/// One body's shapes in its frame and a sphere holding them all.
#[derive(Debug, Clone)]
struct Body {
    name: String,
    parts: Vec<Placed>,
    centre: Vector3<f64>,
    radius: f64,
}

/// What a distance is measured to from a body.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Other {
    /// An obstacle (its index in the [`Obstacles`]).
    Obstacle(usize),
    /// Another body of the arm.
    Body(usize),
}

/// A distance and the pair it is between.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Closest {
    /// Distance (m); 0 when the shapes touch or overlap.
    pub distance: f64,
    /// The body (0 the base, k the body of joint k).
    pub body: usize,
    /// What it is measured to.
    pub other: Other,
}

/// A shape of a body where it is at a configuration (for figures).
#[derive(Debug, Clone, PartialEq)]
pub struct PlacedShape {
    /// The body.
    pub body: usize,
    /// The URDF element, e.g. `link 'forearm_link' <collision> 1`.
    pub label: String,
    /// The shape.
    pub shape: Shape,
    /// Its frame in the world.
    pub pose: Isometry3<f64>,
}

/// The `exclude` pairs, the obstacles' names and the field that names the pairs in errors.
type Exclusions<'a> = (&'a [[String; 2]], &'a [String], &'a str);

/// An arm's collision model: its bodies' shapes, the pairs of bodies checked against each other
/// and how far each body's points can move per joint.
#[derive(Debug, Clone)]
pub struct ArmGeometry {
    bodies: Vec<Body>,
    pairs: Vec<(usize, usize)>,
    /// (body, obstacle) pairs never measured.
    skipped: Vec<(usize, usize)>,
    /// `reach[b][j]`: the farthest any point of body b's shapes is from joint j's axis (j from
    /// 0, below b), in every configuration.
    reach: Vec<Vec<f64>>,
}

impl ArmGeometry {
    /// The collision model of `arm` from its URDF's `<collision>` elements, the meshes read from
    /// their files. Self-collision is checked between every two bodies that are not parent and
    /// child on the chain, both with shapes, except the pairs in `exclude` (link names: a chain
    /// link or any link lumped onto a body; `exclude_field` names the list in errors). An
    /// `exclude` entry naming one of `obstacles` (the obstacles' names, in their order) takes
    /// that body and obstacle out of [`ArmGeometry::closest_obstacle`] and
    /// [`ArmGeometry::all_distances`].
    ///
    /// Refused ([`Error::Urdf`], naming the URDF, the link and the element): a size that is not a
    /// finite length above 0, a non-finite origin, a mesh file that cannot be found or read
    /// (URIs: `file://` and `package://NAME/...`, the directory called NAME that holds the URDF
    /// or one of its parents, or a directory NAME beside one of them; other schemes are
    /// refused), a mesh scale of 0 or non-finite, a mesh without volume. An exclude entry naming
    /// no link of the arm is refused as `exclude_field[i]`.
    pub fn new(
        arm: &SpatialArm,
        exclude: &[[String; 2]],
        obstacles: &[String],
        exclude_field: &str,
    ) -> Result<ArmGeometry> {
        let source = arm.collision_source();
        ArmGeometry::assemble(arm, (exclude, obstacles, exclude_field), |b, _| {
            let elements = source.bodies.get(b).map_or(&[][..], Vec::as_slice);
            elements
                .iter()
                .map(|e| {
                    let label = format!("link '{}' <collision> {}", e.link, e.index + 1);
                    let shape = element_shape(e, source.dir.as_deref())
                        .and_then(|shape| Placed::new(label.clone(), &shape, &e.pose));
                    shape.map_err(|reason| Error::Urdf {
                        source_name: source.source.clone(),
                        element: label,
                        reason,
                    })
                })
                .collect()
        })
    }

    /// The model with the given shapes per body (0 the base, k the body of joint k; each shape
    /// in its body's frame) instead of the URDF's: for arms whose URDF has no collision
    /// geometry. Pairs as in [`ArmGeometry::new`]; a bad shape is refused as `field[b][i]`.
    pub fn from_shapes(
        arm: &SpatialArm,
        shapes: &[Vec<(Shape, Isometry3<f64>)>],
        field: &str,
        exclude: &[[String; 2]],
        exclude_field: &str,
    ) -> Result<ArmGeometry> {
        ArmGeometry::assemble(arm, (exclude, &[], exclude_field), |b, name| {
            let given = shapes.get(b).map_or(&[][..], Vec::as_slice);
            given
                .iter()
                .enumerate()
                .map(|(i, (shape, pose))| {
                    Placed::new(format!("link '{name}' shape {}", i + 1), shape, pose)
                        .map_err(|reason| Error::invalid(format!("{field}[{b}][{i}]"), name, reason))
                })
                .collect()
        })
    }

    /// The model whose body b (named `name`) has the shapes `parts_of(b, name)`.
    fn assemble(
        arm: &SpatialArm,
        exclude: Exclusions<'_>,
        parts_of: impl Fn(usize, &str) -> Result<Vec<Placed>>,
    ) -> Result<ArmGeometry> {
        let bodies = body_names(arm)
            .into_iter()
            .enumerate()
            .map(|(b, name)| Ok(Body::new(parts_of(b, &name)?, name)))
            .collect::<Result<Vec<_>>>()?;
        let geometry = ArmGeometry {
            reach: reaches(arm, &bodies),
            pairs: Vec::new(),
            skipped: Vec::new(),
            bodies,
        };
        geometry.with_pairs(arm, exclude)
    }

    fn with_pairs(
        mut self,
        arm: &SpatialArm,
        (exclude, obstacles, field): Exclusions<'_>,
    ) -> Result<ArmGeometry> {
        // Every link name a user may write, with the body it is on.
        let mut body_of: HashMap<&str, usize> = HashMap::new();
        for (b, body) in self.bodies.iter().enumerate() {
            body_of.insert(body.name.as_str(), b);
        }
        for (b, elements) in arm.collision_source().bodies.iter().enumerate() {
            for e in elements {
                body_of.entry(e.link.as_str()).or_insert(b);
            }
        }
        let mut excluded = Vec::with_capacity(exclude.len());
        for (i, pair) in exclude.iter().enumerate() {
            let obstacle = pair
                .iter()
                .find_map(|name| obstacles.iter().position(|o| o == name));
            let mut ends = [0; 2];
            for (end, name) in ends.iter_mut().zip(pair) {
                if obstacles.contains(name) {
                    continue;
                }
                *end = *body_of.get(name.as_str()).ok_or_else(|| {
                    Error::invalid(
                        format!("{field}[{i}]"),
                        name,
                        format!(
                            "names no link of the arm (its bodies: {})",
                            self.bodies
                                .iter()
                                .map(|b| b.name.as_str())
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    )
                })?;
            }
            match obstacle {
                // A link and an obstacle (scenario validation refuses two obstacles).
                Some(o) => {
                    let named = pair
                        .iter()
                        .position(|name| !obstacles.contains(name))
                        .unwrap_or(0);
                    self.skipped.push((ends[named], o));
                }
                None => excluded.push((ends[0].min(ends[1]), ends[0].max(ends[1]))),
            }
        }
        let n = self.bodies.len();
        self.pairs = (0..n)
            .flat_map(|a| (a + 2..n).map(move |b| (a, b)))
            .filter(|&(a, b)| {
                !self.bodies[a].parts.is_empty()
                    && !self.bodies[b].parts.is_empty()
                    && !excluded.contains(&(a, b))
            })
            .collect();
        Ok(self)
    }

    /// Number of bodies (the arm's joints and the base).
    pub fn bodies(&self) -> usize {
        self.bodies.len()
    }

    /// The name of body `b`: its chain link (the base link for 0).
    pub fn body_name(&self, b: usize) -> &str {
        &self.bodies[b].name
    }

    /// True when no body has a shape.
    pub fn is_empty(&self) -> bool {
        self.bodies.iter().all(|b| b.parts.is_empty())
    }

    /// The pairs of bodies checked against each other (a < b).
    pub fn self_pairs(&self) -> &[(usize, usize)] {
        &self.pairs
    }

    /// The names of a distance's pair: the body's and the obstacle's or other body's.
    pub fn pair_names(&self, closest: &Closest, obstacles: &Obstacles) -> [String; 2] {
        let other = match closest.other {
            Other::Obstacle(i) => obstacles.name(i).to_string(),
            Other::Body(b) => self.body_name(b).to_string(),
        };
        [self.body_name(closest.body).to_string(), other]
    }

    /// The bodies' frames in the world at `q`: the base's (identity), then each joint's.
    pub fn frames(arm: &SpatialArm, q: &[f64]) -> Result<Vec<Isometry3<f64>>> {
        let mut frames = vec![Isometry3::identity()];
        frames.extend(arm.joint_frames(q)?);
        Ok(frames)
    }

    /// Every shape where it is with the bodies at `frames` ([`ArmGeometry::frames`]).
    pub fn placed_shapes(&self, frames: &[Isometry3<f64>]) -> Vec<PlacedShape> {
        self.bodies
            .iter()
            .zip(frames)
            .enumerate()
            .flat_map(|(b, (body, frame))| {
                body.parts.iter().map(move |p| PlacedShape {
                    body: b,
                    label: p.label.clone(),
                    shape: p.shape.clone(),
                    pose: frame * p.own,
                })
            })
            .collect()
    }

    /// The smallest distance from the arm (bodies at `frames`) to the obstacles and its pair;
    /// None without shapes or obstacles. Exact when below `cutoff`; otherwise a lower bound
    /// of at least `cutoff` (pairs whose bounding spheres are that far apart are not measured).
    pub fn closest_obstacle(
        &self,
        frames: &[Isometry3<f64>],
        obstacles: &Obstacles,
        cutoff: f64,
    ) -> Option<Closest> {
        let mut best: Option<Closest> = None;
        for (b, body) in self.bodies.iter().enumerate() {
            if body.parts.is_empty() {
                continue;
            }
            let centre = (frames[b] * Point3::from(body.centre)).coords;
            for (o, obstacle) in obstacles.items.iter().enumerate() {
                if self.skipped.contains(&(b, o)) {
                    continue;
                }
                let other = Other::Obstacle(o);
                let gap = obstacle.gap(&centre, body.radius, &obstacle.centre);
                if let Some(d) = self.pair_distance(
                    b,
                    &frames[b],
                    &[obstacle],
                    &Isometry3::identity(),
                    gap,
                    cutoff,
                    best,
                ) {
                    best = Some(Closest {
                        distance: d,
                        body: b,
                        other,
                    });
                }
            }
        }
        best
    }

    /// The smallest distance between two checked bodies ([`ArmGeometry::self_pairs`]) at
    /// `frames` and its pair; None without such pairs. Exact when below `cutoff`, as in
    /// [`ArmGeometry::closest_obstacle`].
    pub fn closest_self(&self, frames: &[Isometry3<f64>], cutoff: f64) -> Option<Closest> {
        let mut best: Option<Closest> = None;
        for &(a, b) in &self.pairs {
            let (ba, bb) = (&self.bodies[a], &self.bodies[b]);
            let ca = (frames[a] * Point3::from(ba.centre)).coords;
            let cb = (frames[b] * Point3::from(bb.centre)).coords;
            let gap = (ca - cb).norm() - ba.radius - bb.radius;
            let others: Vec<&Placed> = bb.parts.iter().collect();
            if let Some(d) = self.pair_distance(a, &frames[a], &others, &frames[b], gap, cutoff, best) {
                best = Some(Closest {
                    distance: d,
                    body: a,
                    other: Other::Body(b),
                });
            }
        }
        best
    }

    /// Every obstacle pair and every checked self pair with its exact distance (no broad
    /// phase): for checks and figures, not for the planners.
    pub fn all_distances(&self, frames: &[Isometry3<f64>], obstacles: &Obstacles) -> Vec<Closest> {
        let mut out = Vec::new();
        for (b, body) in self.bodies.iter().enumerate() {
            if body.parts.is_empty() {
                continue;
            }
            for (o, obstacle) in obstacles.items.iter().enumerate() {
                if self.skipped.contains(&(b, o)) {
                    continue;
                }
                let d = min_distance(&body.parts, &frames[b], &[obstacle], &Isometry3::identity());
                out.push(Closest {
                    distance: d,
                    body: b,
                    other: Other::Obstacle(o),
                });
            }
        }
        for &(a, b) in &self.pairs {
            let others: Vec<&Placed> = self.bodies[b].parts.iter().collect();
            let d = min_distance(&self.bodies[a].parts, &frames[a], &others, &frames[b]);
            out.push(Closest {
                distance: d,
                body: a,
                other: Other::Body(b),
            });
        }
        out
    }

    /// The distance between body `b` (its frame `frame`) and `others` (their frame
    /// `others_frame`) when it can be below both `cutoff` and the best so far: exact when below
    /// `cutoff`, else the bounding-sphere `gap` stands in (a lower bound). None when the pair
    /// cannot beat `best`.
    #[allow(clippy::too_many_arguments)]
    fn pair_distance(
        &self,
        b: usize,
        frame: &Isometry3<f64>,
        others: &[&Placed],
        others_frame: &Isometry3<f64>,
        gap: f64,
        cutoff: f64,
        best: Option<Closest>,
    ) -> Option<f64> {
        let beat = best.map_or(f64::INFINITY, |c| c.distance);
        if gap >= beat {
            return None;
        }
        let d = if gap >= cutoff {
            gap
        } else {
            min_distance(&self.bodies[b].parts, frame, others, others_frame)
        };
        (d < beat).then_some(d)
    }

    /// The farthest any point of body `b`'s shapes can be from joint `j`'s axis (m; joints from
    /// 0, j below b), in every configuration.
    pub fn reach(&self, b: usize, j: usize) -> f64 {
        self.reach.get(b).and_then(|r| r.get(j)).copied().unwrap_or(0.0)
    }

    /// How far (m), at most, any point of body `b`'s shapes moves between two configurations
    /// `dq` apart (rad, per joint), whatever the configurations and the path between them:
    /// sum over the joints j before it of |dq_j| times its reach from joint j's axis. A distance
    /// to an obstacle changes by no more than this; one between two bodies by no more than the
    /// sum of theirs.
    pub fn motion_bound(&self, b: usize, dq: &[f64]) -> f64 {
        self.reach
            .get(b)
            .map_or(0.0, |r| r.iter().zip(dq).map(|(r, dq)| r * dq.abs()).sum())
    }
}

impl Body {
    fn new(parts: Vec<Placed>, name: String) -> Body {
        // A sphere about the parts' centres' mean holding every part's sphere.
        let centre = if parts.is_empty() {
            Vector3::zeros()
        } else {
            parts.iter().map(|p| p.centre).sum::<Vector3<f64>>() / parts.len() as f64
        };
        let radius = parts
            .iter()
            .map(|p| (p.centre - centre).norm() + p.radius)
            .fold(0.0, f64::max);
        Body {
            name,
            parts,
            centre,
            radius,
        }
    }
}

/// The names of the bodies: the base link, then each joint's child link.
fn body_names(arm: &SpatialArm) -> Vec<String> {
    std::iter::once(arm.base_link().to_string())
        .chain(arm.joints().iter().map(|j| j.child_link.clone()))
        .collect()
}

/// The smallest distance between `parts` (in a body at `frame`) and `others` (at
/// `others_frame`), pair by pair.
fn min_distance(
    parts: &[Placed],
    frame: &Isometry3<f64>,
    others: &[&Placed],
    others_frame: &Isometry3<f64>,
) -> f64 {
    let mut best = f64::INFINITY;
    let others: Vec<(Pose, Vector3<f64>, &Placed)> = others
        .iter()
        .map(|o| {
            (
                parry_pose(&(others_frame * o.pose)),
                (others_frame * Point3::from(o.centre)).coords,
                *o,
            )
        })
        .collect();
    for part in parts {
        let pose = parry_pose(&(frame * part.pose));
        let centre = (frame * Point3::from(part.centre)).coords;
        for (other_pose, other_centre, other) in &others {
            let gap = if other.radius.is_finite() {
                (centre - other_centre).norm() - part.radius - other.radius
            } else {
                other.gap(&centre, part.radius, other_centre)
            };
            if gap >= best {
                continue;
            }
            best = best.min(certified_distance(&pose, &part.parry, other_pose, &other.parry));
        }
    }
    best
}

/// Rounds of alternate projections that refine GJK's closest points.
const REFINEMENTS: usize = 4;

/// The distance between two placed shapes, never above the true one. parry's GJK (cylinders,
/// hulls) may stop with its estimate up to some 1e-5 m high, so between two convex shapes the
/// answer is the separation its closest points' direction n proves: min over B of n.x minus max
/// over A of n.x (support functions), which no pair of points beats. A half-space's distance
/// is parry's closed form. 0 when the shapes touch or overlap, and for a pair parry does not
/// measure (none of these shapes).
pub fn certified_distance(pose_a: &Pose, a: &SharedShape, pose_b: &Pose, b: &SharedShape) -> f64 {
    let (Some(sa), Some(sb)) = (a.as_support_map(), b.as_support_map()) else {
        return query::distance(pose_a, a.as_ref(), pose_b, b.as_ref()).map_or(0.0, |d| d.distance.max(0.0));
    };
    match query::closest_points(pose_a, a.as_ref(), pose_b, b.as_ref(), f64::INFINITY) {
        Ok(ClosestPoints::WithinMargin(mut pa, mut pb)) => {
            // Alternate projections from GJK's witnesses (exact for the primitives) turn its
            // direction into the closest pair's, so that the proof is tight.
            for _ in 0..REFINEMENTS {
                pb = b.project_point(pose_b, pa, true).point;
                pa = a.project_point(pose_a, pb, true).point;
            }
            let (n, length) = (pb - pa).normalize_and_length();
            if !(length > 0.0 && n.is_finite()) {
                return 0.0;
            }
            let proven = n.dot(sb.support_point(pose_b, -n)) - n.dot(sa.support_point(pose_a, n));
            proven.clamp(0.0, length)
        }
        _ => 0.0,
    }
}

/// `reach[b][j]` for every body b and joint j below it (see [`ArmGeometry::reach`]): the
/// distance from joint j's axis of the offset to the next joint, plus the lengths of the
/// offsets after it up to body b, plus the farthest point of b's shapes from its frame's origin
/// (for b's own joint, the farthest from its axis).
fn reaches(arm: &SpatialArm, bodies: &[Body]) -> Vec<Vec<f64>> {
    let joints = arm.joints();
    let off_axis = |j: usize, v: &Vector3<f64>| {
        let a = joints[j].axis.into_inner();
        (v - a * a.dot(v)).norm()
    };
    bodies
        .iter()
        .enumerate()
        .map(|(b, body)| {
            if b == 0 || body.parts.is_empty() {
                return vec![0.0; b.min(joints.len())];
            }
            let farthest = body
                .parts
                .iter()
                .map(|p| p.centre.norm() + p.radius)
                .fold(0.0, f64::max);
            (0..b)
                .map(|j| {
                    if j + 1 == b {
                        body.parts
                            .iter()
                            .map(|p| off_axis(j, &p.centre) + p.radius)
                            .fold(0.0, f64::max)
                    } else {
                        let between: f64 = (j + 2..b)
                            .map(|i| joints[i].origin.translation.vector.norm())
                            .sum();
                        off_axis(j, &joints[j + 1].origin.translation.vector) + between + farthest
                    }
                })
                .collect()
        })
        .collect()
}

/// The shape of a URDF `<collision>` element, a mesh read from its file.
fn element_shape(e: &CollisionElement, dir: Option<&Path>) -> std::result::Result<Shape, String> {
    match &e.geometry {
        CollisionGeometry::Primitive { tag, shape } => {
            shape.check().map_err(|reason| format!("<{tag}> {reason}"))?;
            Ok(shape.clone())
        }
        CollisionGeometry::Mesh { filename, scale } => {
            if let Some(s) = scale.iter().find(|s| !(s.is_finite() && **s != 0.0)) {
                return Err(format!(
                    "<mesh scale> must be finite numbers other than 0 (got {})",
                    compact(*s)
                ));
            }
            let path = mesh_path(filename, dir)?;
            let points = read_mesh_vertices(&path)
                .map_err(|reason| format!("<mesh filename=\"{filename}\"> ({}) {reason}", path.display()))?;
            let points = points
                .iter()
                .map(|p| Point3::new(p.x * scale[0], p.y * scale[1], p.z * scale[2]))
                .collect();
            let shape = Shape::Convex { points };
            shape
                .parry()
                .map_err(|reason| format!("<mesh filename=\"{filename}\">: {reason}"))?;
            Ok(shape)
        }
    }
}

/// Where a mesh's `filename` is: a path (relative ones from the URDF's directory), `file://`
/// and an absolute path, or `package://NAME/REST` with NAME the URDF's directory or one of its
/// parents, or a directory called NAME in one of them.
fn mesh_path(filename: &str, dir: Option<&Path>) -> std::result::Result<PathBuf, String> {
    let refuse = |why: &str| format!("<mesh filename=\"{filename}\">: {why}");
    if let Some(rest) = filename.strip_prefix("file://") {
        return Ok(PathBuf::from(rest));
    }
    if let Some(rest) = filename.strip_prefix("package://") {
        let (package, inside) = rest
            .split_once('/')
            .ok_or_else(|| refuse("names a package but no file in it"))?;
        let dir = dir.ok_or_else(|| {
            refuse("a package:// file is looked for beside the URDF file; this URDF is not a file")
        })?;
        let dir = dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf());
        for ancestor in dir.ancestors() {
            if ancestor.file_name().is_some_and(|n| n == package) {
                return Ok(ancestor.join(inside));
            }
            let beside = ancestor.join(package);
            if beside.is_dir() {
                return Ok(beside.join(inside));
            }
        }
        return Err(refuse(&format!(
            "no directory called '{package}' holds the URDF file or sits beside one of its parent directories \
             ({}); give the mesh as a path relative to the URDF file instead",
            dir.display()
        )));
    }
    if filename.contains("://") {
        return Err(refuse("only paths, file:// and package:// URIs are read"));
    }
    let path = Path::new(filename);
    if path.is_absolute() {
        return Ok(path.to_path_buf());
    }
    dir.map(|d| d.join(path)).ok_or_else(|| {
        refuse("a relative mesh file is read from the URDF file's directory; this URDF is not a file")
    })
}

#[cfg(test)]
mod tests;
