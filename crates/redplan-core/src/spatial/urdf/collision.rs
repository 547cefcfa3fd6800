//! The links' `<collision>` elements as the loader gathers them: each on the body it moves with,
//! placed in that body's frame, as written (checked only when a collision model is built from
//! them, [`crate::spatial::geometry`]).

use std::path::PathBuf;

use nalgebra::Isometry3;

use super::urdf_transform;
use crate::spatial::geometry::Shape;

/// A `<collision>` element's `<geometry>`, as the URDF writes it (lengths in m).
#[derive(Debug, Clone, PartialEq)]
pub enum CollisionGeometry {
    /// `<box>`, `<cylinder>`, `<capsule>` or `<sphere>` (its tag, for messages), not yet checked.
    Primitive {
        /// The element's tag.
        tag: &'static str,
        /// The shape it describes.
        shape: Shape,
    },
    /// `<mesh filename scale>`.
    Mesh {
        /// The file as written (a path or a `package://` or `file://` URI).
        filename: String,
        /// Scale along x, y, z (1 when absent).
        scale: [f64; 3],
    },
}

/// One `<collision>` element on a body.
#[derive(Debug, Clone, PartialEq)]
pub struct CollisionElement {
    /// The link the element belongs to (a chain link or a link lumped onto it).
    pub link: String,
    /// Its position among that link's `<collision>` elements (0-based).
    pub index: usize,
    /// The element's frame in the body's frame: the link's fixed (and locked) transforms, then
    /// the element's `<origin>`.
    pub pose: Isometry3<f64>,
    /// The geometry.
    pub geometry: CollisionGeometry,
}

/// Every body's collision elements and where the URDF came from, for the errors and the mesh
/// files.
#[derive(Debug, Clone, PartialEq)]
pub struct CollisionSource {
    /// The name errors call the URDF by.
    pub source: String,
    /// The URDF file's directory, which relative mesh files are read from (None for URDF text).
    pub dir: Option<PathBuf>,
    /// Per body: 0 the base (fixed in the world), k the body of joint k (joints counted from 1).
    pub bodies: Vec<Vec<CollisionElement>>,
}

/// Adds `link`'s `<collision>` elements, the link's frame being `body_from_link` in the body's.
pub(super) fn collect_collision(
    link: &urdf_rs::Link,
    body_from_link: &Isometry3<f64>,
    out: &mut Vec<CollisionElement>,
) {
    for (index, element) in link.collision.iter().enumerate() {
        let primitive = |tag, shape| CollisionGeometry::Primitive { tag, shape };
        let geometry = match &element.geometry {
            urdf_rs::Geometry::Box { size } => primitive("box", Shape::Box { size: size.0 }),
            &urdf_rs::Geometry::Cylinder { radius, length } => {
                primitive("cylinder", Shape::Cylinder { radius, length })
            }
            &urdf_rs::Geometry::Capsule { radius, length } => {
                primitive("capsule", Shape::Capsule { radius, length })
            }
            &urdf_rs::Geometry::Sphere { radius } => primitive("sphere", Shape::Sphere { radius }),
            urdf_rs::Geometry::Mesh { filename, scale } => CollisionGeometry::Mesh {
                filename: filename.clone(),
                scale: scale.map_or([1.0; 3], |s| s.0),
            },
        };
        out.push(CollisionElement {
            link: link.name.clone(),
            index,
            pose: body_from_link * urdf_transform(element.origin.xyz.0, element.origin.rpy.0),
            geometry,
        });
    }
}
