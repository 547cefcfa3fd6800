//! The scenario's `[collision]` section (docs/scenario.md, "Collision"): the clearance every
//! planner keeps from the obstacles and between the arm's own links, and the obstacles.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, finite};

/// What the arm must not come near: obstacles, and its own non-adjacent links.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CollisionSpec {
    /// The smallest distance (m) the arm keeps from every obstacle and between its links.
    #[serde(default)]
    pub clearance: f64,
    /// True to keep non-adjacent links apart too.
    #[serde(default = "yes")]
    pub self_collision: bool,
    /// A planar arm's links are capsules of this radius (m) around the segments between joints.
    #[serde(default)]
    pub link_radius: f64,
    /// Pairs never checked against each other: two links (names as in outputs: "link 1" .. for
    /// a planar arm), or a link and an obstacle (by its name).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub exclude: Vec<[String; 2]>,
    /// The obstacles.
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
}

/// The names of a planar arm's links in messages and outputs: "link 1", "link 2", ...
pub fn planar_link_names(n: usize) -> Vec<String> {
    (1..=n).map(|i| format!("link {i}")).collect()
}

fn yes() -> bool {
    true
}

/// The kind of an obstacle's shape. A planar arm takes circle, box (a rectangle) and
/// half_plane; a spatial arm plane, box, sphere, cylinder, capsule and mesh.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShapeKind {
    /// A disc of `radius` (planar).
    Circle,
    /// A rectangle (planar) or cuboid (spatial) of edge lengths `size`, centred on `position`.
    Box,
    /// Everything behind a line through `position` whose outward `normal` points to free space
    /// (planar).
    HalfPlane,
    /// Everything behind a plane through `position` whose outward `normal` points to free
    /// space (spatial).
    Plane,
    /// A ball of `radius` (spatial).
    Sphere,
    /// A cylinder of `radius` and `length` along its local z axis, centred on `position`.
    Cylinder,
    /// A capsule: the segment of `length` along the local z axis, centred, swept by `radius`.
    Capsule,
    /// A triangle mesh from `file` (STL or OBJ), scaled by `scale`.
    Mesh,
}

impl ShapeKind {
    /// The name as written.
    pub fn name(self) -> &'static str {
        match self {
            ShapeKind::Circle => "circle",
            ShapeKind::Box => "box",
            ShapeKind::HalfPlane => "half_plane",
            ShapeKind::Plane => "plane",
            ShapeKind::Sphere => "sphere",
            ShapeKind::Cylinder => "cylinder",
            ShapeKind::Capsule => "capsule",
            ShapeKind::Mesh => "mesh",
        }
    }

    /// True for a shape a planar (`dim` 2) or spatial (3) arm's scenario takes.
    pub fn fits(self, dim: usize) -> bool {
        match self {
            ShapeKind::Box => true,
            ShapeKind::Circle | ShapeKind::HalfPlane => dim == 2,
            _ => dim == 3,
        }
    }
}

/// One obstacle: a shape at a pose in the world frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    /// The name messages and outputs use.
    pub name: String,
    /// The shape's kind.
    pub shape: ShapeKind,
    /// Where the shape's centre (a point of the boundary for a half-plane or plane) is (m):
    /// 2 entries for a planar arm, 3 for a spatial one.
    pub position: Vec<f64>,
    /// A planar shape's rotation (rad, counter-clockwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle: Option<f64>,
    /// A spatial shape's rotation as roll, pitch, yaw (rad, as in URDF).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rpy: Option<[f64; 3]>,
    /// Radius (m) of a circle, sphere, cylinder or capsule.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    /// Edge lengths (m) of a box: 2 entries for a planar arm, 3 for a spatial one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size: Option<Vec<f64>>,
    /// Length (m) of a cylinder or of a capsule's segment.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length: Option<f64>,
    /// The outward normal of a half-plane or plane (any length but zero).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normal: Option<Vec<f64>>,
    /// A mesh's file (STL or OBJ), relative to the scenario file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// A mesh's scale factor (its file's units to m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<f64>,
}

impl CollisionSpec {
    /// True when `exclude` names the pair `a`, `b` (in either order).
    pub fn excludes(&self, a: &str, b: &str) -> bool {
        self.exclude
            .iter()
            .any(|[x, y]| (x == a && y == b) || (x == b && y == a))
    }

    /// The obstacles' names, in their order.
    pub fn obstacle_names(&self) -> Vec<String> {
        self.obstacles.iter().map(|o| o.name.clone()).collect()
    }

    /// Names a mesh file relative to `base` (the scenario file's directory).
    pub fn resolve_files(&mut self, base: &std::path::Path) {
        for o in &mut self.obstacles {
            if let Some(file) = &mut o.file
                && std::path::Path::new(file.as_str()).is_relative()
            {
                *file = base.join(&*file).display().to_string();
            }
        }
    }

    /// Checks every field: `dim` is 2 for a planar arm and 3 for a spatial one, `links` the
    /// names of the arm's links.
    pub fn validate(&self, dim: usize, links: &[String]) -> Result<()> {
        nonnegative("collision.clearance", self.clearance)?;
        nonnegative("collision.link_radius", self.link_radius)?;
        let is_obstacle = |name: &String| self.obstacles.iter().any(|o| &o.name == name);
        for (k, [a, b]) in self.exclude.iter().enumerate() {
            let field = format!("collision.exclude[{k}]");
            for name in [a, b] {
                if !links.contains(name) && !is_obstacle(name) {
                    return Err(Error::invalid(
                        &field,
                        name,
                        format!(
                            "names no link of the arm and no obstacle (its links: {})",
                            links.join(", ")
                        ),
                    ));
                }
            }
            if is_obstacle(a) && is_obstacle(b) {
                return Err(Error::invalid(
                    &field,
                    format!("[{a}, {b}]"),
                    "names two obstacles: obstacles are never checked against each other; a pair names a link and a link or an obstacle",
                ));
            }
        }
        for (k, o) in self.obstacles.iter().enumerate() {
            let field = format!("collision.obstacles[{k}]");
            if o.name.trim().is_empty() {
                return Err(Error::invalid(
                    format!("{field}.name"),
                    "\"\"",
                    "an obstacle needs a name",
                ));
            }
            if self.obstacles[..k].iter().any(|p| p.name == o.name) {
                return Err(Error::invalid(
                    format!("{field}.name"),
                    &o.name,
                    "another obstacle has this name",
                ));
            }
            o.validate(&field, dim)?;
        }
        Ok(())
    }
}

impl ObstacleSpec {
    fn validate(&self, field: &str, dim: usize) -> Result<()> {
        let kind = self.shape;
        if kind == ShapeKind::Mesh {
            if let Some(s) = self.scale {
                positive(&format!("{field}.scale"), s)?;
            }
            let Some(file) = self.file.as_deref() else {
                return Err(Error::invalid(
                    format!("{field}.file"),
                    "nothing",
                    "a mesh needs it",
                ));
            };
            if let Err(e) = std::fs::File::open(file) {
                return Err(Error::invalid(
                    format!("{field}.file"),
                    file,
                    format!("cannot be read: {e}"),
                ));
            }
        }
        if !kind.fits(dim) {
            return Err(Error::invalid(
                format!("{field}.shape"),
                kind.name(),
                if dim == 2 {
                    "a planar arm's obstacles are circle, box or half_plane"
                } else {
                    "a spatial arm's obstacles are plane, box, sphere, cylinder, capsule or mesh"
                },
            ));
        }
        vector(&format!("{field}.position"), &self.position, dim)?;
        if let Some(a) = self.angle {
            finite(&format!("{field}.angle"), a)?;
        }
        if let Some(rpy) = self.rpy {
            vector(&format!("{field}.rpy"), &rpy, 3)?;
        }
        let needs = |name: &str, present: bool| -> Result<()> {
            if present {
                Ok(())
            } else {
                Err(Error::invalid(
                    format!("{field}.{name}"),
                    "nothing",
                    format!("a {} needs it", kind.name()),
                ))
            }
        };
        let positive_field = |name: &str, value: Option<f64>| -> Result<()> {
            needs(name, value.is_some())?;
            positive(&format!("{field}.{name}"), value.unwrap_or(0.0))
        };
        match kind {
            ShapeKind::Circle | ShapeKind::Sphere => positive_field("radius", self.radius)?,
            ShapeKind::Cylinder | ShapeKind::Capsule => {
                positive_field("radius", self.radius)?;
                positive_field("length", self.length)?;
            }
            ShapeKind::Box => {
                needs("size", self.size.is_some())?;
                let size = self.size.as_deref().unwrap_or_default();
                vector(&format!("{field}.size"), size, dim)?;
                for (i, &x) in size.iter().enumerate() {
                    positive(&format!("{field}.size[{i}]"), x)?;
                }
            }
            ShapeKind::HalfPlane | ShapeKind::Plane => {
                needs("normal", self.normal.is_some())?;
                let normal = self.normal.as_deref().unwrap_or_default();
                vector(&format!("{field}.normal"), normal, dim)?;
                if normal.iter().all(|&x| x == 0.0) {
                    return Err(Error::invalid(
                        format!("{field}.normal"),
                        "0",
                        "a normal cannot be zero",
                    ));
                }
            }
            ShapeKind::Mesh => {}
        }
        Ok(())
    }

    /// The rotation angle of a planar shape (rad).
    pub fn planar_angle(&self) -> f64 {
        self.angle.unwrap_or(0.0)
    }
}

fn vector(field: &str, values: &[f64], dim: usize) -> Result<()> {
    if values.len() != dim {
        return Err(Error::invalid(
            field,
            format!("{} entries", values.len()),
            format!("needs {dim} entries"),
        ));
    }
    for (i, &x) in values.iter().enumerate() {
        finite(&format!("{field}[{i}]"), x)?;
    }
    Ok(())
}

fn nonnegative(field: &str, x: f64) -> Result<()> {
    finite(field, x)?;
    if x < 0.0 {
        return Err(Error::invalid(field, x, "must be zero or positive (m)"));
    }
    Ok(())
}

fn positive(field: &str, x: f64) -> Result<()> {
    finite(field, x)?;
    if x <= 0.0 {
        return Err(Error::invalid(field, x, "must be positive"));
    }
    Ok(())
}
