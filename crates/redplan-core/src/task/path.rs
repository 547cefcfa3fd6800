//! The path as the planners see it: its arc length, the point handed to the task, the joints
//! where the curvature may jump and its pieces, for a planar path and a 3D seam alike.

use crate::piecewise::JOINT_SNAP;
use crate::planar::path::{Path, PathPoint};
use crate::spatial::Seam3;

/// What the planners need of the path the hand follows (docs/design.md, "The seam"): its arc length,
/// the point handed to the task at s (from either side of a joint), the joints where the
/// curvature may jump, and its pieces for the stage knots. The planar [`Path`] and the 3D
/// [`Seam3`] both satisfy it, so every planner runs on either.
pub trait ArcLengthPath: Sync + std::fmt::Debug {
    /// Total arc length L (m).
    fn length(&self) -> f64;
    /// The point handed to the task at arc length s; at a joint, the piece that starts there.
    fn at(&self, s: f64) -> PathPoint;
    /// Like [`ArcLengthPath::at`], but at a joint the piece that ends there.
    fn at_left(&self, s: f64) -> PathPoint;
    /// Arc lengths where the curvature may jump, without 0 and L.
    fn joints(&self) -> &[f64];
    /// The pieces as (start s, end s, radius): radius `None` on a line.
    fn pieces(&self) -> Vec<(f64, f64, Option<f64>)>;
    /// True when [`ArcLengthPath::at`] and [`ArcLengthPath::at_left`] may differ at `s`: within
    /// the snapping distance of a joint.
    fn at_joint(&self, s: f64) -> bool {
        let snap = JOINT_SNAP * self.length();
        self.joints().iter().any(|&b| (s - b).abs() <= snap)
    }
    /// The point at s in space, for a 3D seam (the written samples' x, y, z); `None` for a planar
    /// path, whose point is [`ArcLengthPath::at`]'s.
    fn position3(&self, _s: f64) -> Option<[f64; 3]> {
        None
    }
}

impl ArcLengthPath for Path {
    fn length(&self) -> f64 {
        Path::length(self)
    }
    fn at(&self, s: f64) -> PathPoint {
        Path::at(self, s)
    }
    fn at_left(&self, s: f64) -> PathPoint {
        Path::at_left(self, s)
    }
    fn joints(&self) -> &[f64] {
        Path::joints(self)
    }
    fn pieces(&self) -> Vec<(f64, f64, Option<f64>)> {
        Path::pieces(self)
    }
}

/// A scenario's path as built: the planar path of a planar arm, or the 3D seam of a spatial arm
/// from URDF. Both are what the planners need ([`ArcLengthPath`]).
#[derive(Debug, Clone, PartialEq)]
pub enum ScenarioPath {
    /// A planar path.
    Planar(Path),
    /// A 3D seam.
    Spatial(Seam3),
}

impl ScenarioPath {
    /// The planar path, when it is one.
    pub fn planar(&self) -> Option<&Path> {
        match self {
            ScenarioPath::Planar(p) => Some(p),
            ScenarioPath::Spatial(_) => None,
        }
    }

    /// The 3D seam, when it is one.
    pub fn spatial(&self) -> Option<&Seam3> {
        match self {
            ScenarioPath::Planar(_) => None,
            ScenarioPath::Spatial(s) => Some(s),
        }
    }

    fn inner(&self) -> &dyn ArcLengthPath {
        match self {
            ScenarioPath::Planar(p) => p,
            ScenarioPath::Spatial(s) => s,
        }
    }
}

impl ArcLengthPath for ScenarioPath {
    fn length(&self) -> f64 {
        self.inner().length()
    }
    fn at(&self, s: f64) -> PathPoint {
        match self {
            ScenarioPath::Planar(p) => p.at(s),
            ScenarioPath::Spatial(seam) => ArcLengthPath::at(seam, s),
        }
    }
    fn at_left(&self, s: f64) -> PathPoint {
        match self {
            ScenarioPath::Planar(p) => p.at_left(s),
            ScenarioPath::Spatial(seam) => ArcLengthPath::at_left(seam, s),
        }
    }
    fn joints(&self) -> &[f64] {
        self.inner().joints()
    }
    fn pieces(&self) -> Vec<(f64, f64, Option<f64>)> {
        self.inner().pieces()
    }
    fn position3(&self, s: f64) -> Option<[f64; 3]> {
        self.inner().position3(s)
    }
}

/// The planners see a 3D seam through its arc length, joints and pieces; the point they hand to
/// the task is planar and means nothing here (NaN) but the side of a joint it was taken from
/// ([`left_limit`]), since a spatial task evaluates its own seam at the pose's s.
impl ArcLengthPath for Seam3 {
    fn length(&self) -> f64 {
        Seam3::length(self)
    }
    fn at(&self, _s: f64) -> PathPoint {
        no_planar_point(false)
    }
    fn at_left(&self, _s: f64) -> PathPoint {
        no_planar_point(true)
    }
    fn joints(&self) -> &[f64] {
        Seam3::joints(self)
    }
    fn pieces(&self) -> Vec<(f64, f64, Option<f64>)> {
        Seam3::pieces(self)
    }
    fn position3(&self, s: f64) -> Option<[f64; 3]> {
        let p = Seam3::at(self, s).position;
        Some([p.x, p.y, p.z])
    }
}

/// The point a 3D seam hands its task: NaN, but for its tangent's x, which is -1 for the left
/// limit at a joint ([`ArcLengthPath::at_left`]) and +1 otherwise.
fn no_planar_point(left: bool) -> PathPoint {
    let nan = nalgebra::Vector2::repeat(f64::NAN);
    PathPoint {
        position: nan,
        tangent: nalgebra::Vector2::new(if left { -1.0 } else { 1.0 }, f64::NAN),
        curvature: nan,
    }
}

/// True when a 3D seam's point was taken as the left limit at a joint (the piece that ends
/// there): a spatial task then takes the seam's curvature from that piece.
pub(crate) fn left_limit(point: &PathPoint) -> bool {
    point.position.x.is_nan() && point.tangent.x == -1.0
}

/// True when a 3D seam's point was moved onto a tangent line beyond the seam's end (a run-in
/// or run-out, [`PathPoint::on_line`]: curvature 0 where the seam's point has NaN): a spatial
/// task then takes the curvature as 0, also at the seam's end itself.
pub(crate) fn on_tangent_line(point: &PathPoint) -> bool {
    point.position.x.is_nan() && point.curvature == nalgebra::Vector2::zeros()
}
