//! Hand paths parametrised by arc length s in [0, L]: f(s), the unit tangent f'(s) and the
//! curvature vector f''(s).

use std::f64::consts::PI;

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::error::{finite, positive};
use crate::piecewise::{JOINT_SNAP, Piecewise};

/// Sense of travel along a circle or a closed contour.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    /// Counter-clockwise.
    #[default]
    Ccw,
    /// Clockwise.
    Cw,
}

impl Direction {
    fn sign(self) -> f64 {
        match self {
            Direction::Ccw => 1.0,
            Direction::Cw => -1.0,
        }
    }
}

/// One piece of a chain.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Segment {
    /// A straight segment from `start` to `end` (m).
    Line {
        /// First point.
        start: [f64; 2],
        /// Last point.
        end: [f64; 2],
    },
    /// A circular arc around `center`, from `start_angle` (rad) through `sweep` (rad, positive
    /// counter-clockwise).
    Arc {
        /// Centre (m).
        center: [f64; 2],
        /// Radius (m).
        radius: f64,
        /// Polar angle of the first point about the centre (rad).
        start_angle: f64,
        /// Signed angle swept (rad).
        sweep: f64,
    },
}

/// The path of a scenario, as written in the scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PathSpec {
    /// A full circle (or several turns, or a fraction of one).
    Circle {
        /// Centre (m).
        center: [f64; 2],
        /// Radius (m).
        radius: f64,
        /// Polar angle of the start point about the centre (rad).
        #[serde(default)]
        start_angle: f64,
        /// Sense of travel.
        #[serde(default)]
        direction: Direction,
        /// Number of turns (1 for a closed circle).
        #[serde(default = "one")]
        turns: f64,
    },
    /// An arc given by its sweep.
    Arc {
        /// Centre (m).
        center: [f64; 2],
        /// Radius (m).
        radius: f64,
        /// Polar angle of the first point (rad).
        start_angle: f64,
        /// Signed angle swept (rad, positive counter-clockwise).
        sweep: f64,
    },
    /// A straight segment.
    Line {
        /// First point (m).
        start: [f64; 2],
        /// Last point (m).
        end: [f64; 2],
    },
    /// Segments joined end to start with equal tangents.
    Chain {
        /// The pieces, in order.
        segments: Vec<Segment>,
    },
    /// A rectangle with rounded corners, the typical sealing seam; it starts in the middle of the
    /// bottom side.
    RoundedRectangle {
        /// Centre (m).
        center: [f64; 2],
        /// Full width along x (m).
        width: f64,
        /// Full height along y (m).
        height: f64,
        /// Corner radius (m), at most half the shorter side.
        corner_radius: f64,
        /// Sense of travel.
        #[serde(default)]
        direction: Direction,
    },
    /// A 3D seam for a spatial arm from URDF (`[arm.urdf]`): a line, arc, circle or chain in any
    /// plane (docs/spatial.md). The planar path kinds above are for planar arms.
    Spatial {
        /// The seam.
        seam: crate::spatial::SeamSpec3,
    },
}

fn one() -> f64 {
    1.0
}

/// Where the path is, its unit tangent and its curvature vector at one arc length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPoint {
    /// f(s).
    pub position: Vector2<f64>,
    /// f'(s), of unit length.
    pub tangent: Vector2<f64>,
    /// f''(s), normal to the tangent, of length 1/radius on arcs and 0 on lines.
    pub curvature: Vector2<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Piece {
    Line {
        start: Vector2<f64>,
        direction: Vector2<f64>,
    },
    Arc {
        center: Vector2<f64>,
        radius: f64,
        start_angle: f64,
        /// +1 counter-clockwise, -1 clockwise.
        sense: f64,
    },
}

impl crate::piecewise::Piece for Piece {
    fn radius(&self) -> Option<f64> {
        match self {
            Piece::Line { .. } => None,
            Piece::Arc { radius, .. } => Some(*radius),
        }
    }
}

impl Piece {
    fn at(&self, u: f64) -> PathPoint {
        match *self {
            Piece::Line { start, direction } => PathPoint {
                position: start + direction * u,
                tangent: direction,
                curvature: Vector2::zeros(),
            },
            Piece::Arc {
                center,
                radius,
                start_angle,
                sense,
            } => {
                let phi = start_angle + sense * u / radius;
                let (s, c) = phi.sin_cos();
                let radial = Vector2::new(c, s);
                PathPoint {
                    position: center + radial * radius,
                    tangent: Vector2::new(-s, c) * sense,
                    curvature: -radial / radius,
                }
            }
        }
    }
}

impl Piece {
    /// Arc lengths in [0, length] where the distance from the origin may be extreme: the ends,
    /// the foot of the perpendicular on a line, the points of a circle on the line through its
    /// centre and the origin when the arc sweeps over them.
    fn distance_candidates(&self, length: f64) -> Vec<f64> {
        let mut out = vec![0.0, length];
        match *self {
            Piece::Line { start, direction } => {
                out.push((-start.dot(&direction)).clamp(0.0, length));
            }
            Piece::Arc {
                center,
                radius,
                start_angle,
                sense,
            } => {
                let farthest = center.y.atan2(center.x);
                for angle in [farthest, farthest + PI] {
                    let u = radius * (sense * (angle - start_angle)).rem_euclid(2.0 * PI);
                    if u <= length {
                        out.push(u);
                    }
                }
            }
        }
        out
    }
}

impl Piece {
    /// Arc lengths in [0, length] where x or y may be extreme: the ends and, on an arc, the
    /// points at polar angles 0, pi/2, pi and 3 pi/2 that the arc sweeps over.
    fn extent_candidates(&self, length: f64) -> Vec<f64> {
        let mut out = vec![0.0, length];
        if let Piece::Arc {
            radius,
            start_angle,
            sense,
            ..
        } = *self
        {
            for k in 0..4 {
                let angle = f64::from(k) * PI / 2.0;
                let u = radius * (sense * (angle - start_angle)).rem_euclid(2.0 * PI);
                if u <= length {
                    out.push(u);
                }
            }
        }
        out
    }
}

/// A path ready to evaluate: pieces with their cumulative arc lengths.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    pieces: Piecewise<Piece>,
}

/// Largest gap (m) between the end of one chain segment and the start of the next.
const JOIN_TOLERANCE: f64 = 1e-9;
/// Largest angle (rad) between the tangents of two joined segments.
const TANGENT_TOLERANCE: f64 = 1e-6;
/// Shortest line segment (m); anything shorter is a point.
const MIN_LINE_LENGTH: f64 = 1e-12;
/// Smallest arc radius and shortest path (m): 10 um, a hundred times the certificate's 0.1 um
/// path tolerance. Smaller geometry is too small to plan (the torques of its curvature overflow).
pub const MIN_FEATURE: f64 = 1e-5;

impl Path {
    /// Builds the path of a spec, refusing degenerate or disjoint geometry. `field` names the spec
    /// in error messages.
    pub fn from_spec(spec: &PathSpec, field: &str) -> Result<Path> {
        let segments = spec.segments(field)?;
        let mut pieces = Vec::with_capacity(segments.len());
        let mut previous_end: Option<PathPoint> = None;
        for (i, seg) in segments.iter().enumerate() {
            let seg_field = match spec {
                PathSpec::Chain { .. } => format!("{field}.segments[{i}]"),
                _ => field.to_string(),
            };
            let (piece, length) = seg.piece(&seg_field)?;
            let start = piece.at(0.0);
            if let Some(end) = previous_end {
                let gap = (start.position - end.position).norm();
                if gap > JOIN_TOLERANCE {
                    return Err(Error::invalid(
                        format!("{seg_field}.start"),
                        format!("({:.9}, {:.9})", start.position.x, start.position.y),
                        format!(
                            "does not meet the end of the previous segment at ({:.9}, {:.9}) (gap {gap:.3e} m)",
                            end.position.x, end.position.y
                        ),
                    ));
                }
                let angle = end
                    .tangent
                    .perp(&start.tangent)
                    .atan2(end.tangent.dot(&start.tangent));
                if angle.abs() > TANGENT_TOLERANCE {
                    return Err(Error::invalid(
                        seg_field.clone(),
                        format!("tangent turn of {angle:.6} rad"),
                        "its tangent must continue the previous segment's (a chain has no corners; round them with arcs)",
                    ));
                }
            }
            previous_end = Some(piece.at(length));
            pieces.push((piece, length));
        }
        let pieces = Piecewise::new(pieces);
        let total = pieces.length();
        if !(total >= MIN_FEATURE && total.is_finite()) {
            return Err(Error::invalid(
                field,
                format!("a path of {total:e} m"),
                format!("too small to plan: the path must be at least {MIN_FEATURE:e} m long"),
            ));
        }
        Ok(Path { pieces })
    }

    /// Total arc length L.
    pub fn length(&self) -> f64 {
        self.pieces.length()
    }

    /// f, f', f'' at arc length s (clamped to [0, L]); at a joint, those of the piece that
    /// starts there.
    pub fn at(&self, s: f64) -> PathPoint {
        // A time step that lands on a joint computes its s with rounding, so within JOINT_SNAP of
        // a joint counts as at it.
        let (piece, u) = self.pieces.locate(s, JOINT_SNAP * self.length());
        piece.at(u)
    }

    /// Like [`Path::at`], but at a joint those of the piece that ends there (the left limit,
    /// where the curvature jumps).
    pub fn at_left(&self, s: f64) -> PathPoint {
        let (piece, u) = self.pieces.locate_left(s, JOINT_SNAP * self.length());
        piece.at(u)
    }

    /// The pieces as (start s, end s, radius): radius `None` on a line.
    pub fn pieces(&self) -> Vec<(f64, f64, Option<f64>)> {
        self.pieces.spans()
    }

    /// Arc lengths where the curvature may jump (the joints of a chain), without 0 and L.
    pub fn joints(&self) -> &[f64] {
        self.pieces.joints()
    }

    /// The points nearest to and farthest from the origin (the arm's base) as (s, position):
    /// exact, so that no stretch of the path between samples escapes a reach check.
    pub(crate) fn nearest_and_farthest_from_origin(&self) -> [(f64, Vector2<f64>); 2] {
        let start = (0.0, self.at(0.0).position);
        let (mut nearest, mut farthest) = (start, start);
        for (start, end, piece) in self.pieces.iter() {
            for u in piece.distance_candidates(end - start) {
                let p = piece.at(u).position;
                if p.norm() < nearest.1.norm() {
                    nearest = (start + u, p);
                }
                if p.norm() > farthest.1.norm() {
                    farthest = (start + u, p);
                }
            }
        }
        [nearest, farthest]
    }

    /// The axis-aligned bounding box of the path as (`[x_min, y_min]`, `[x_max, y_max]`), exact
    /// (arcs contribute their extreme points, not samples).
    pub fn bounding_box(&self) -> ([f64; 2], [f64; 2]) {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for (start, end, piece) in self.pieces.iter() {
            for u in piece.extent_candidates(end - start) {
                let p = piece.at(u).position;
                for (axis, value) in [p.x, p.y].into_iter().enumerate() {
                    lo[axis] = lo[axis].min(value);
                    hi[axis] = hi[axis].max(value);
                }
            }
        }
        (lo, hi)
    }

    /// The same curve travelled the other way: `reversed().at(L - s)` is at `at(s)` with the
    /// tangent negated and the same curvature vector. A motion along it is the time reversal of
    /// one along this path, with the same torques (they are even in the joint rates), which is
    /// what the bound's backward pass uses (docs/bound.md, "Forward and backward passes").
    pub fn reversed(&self) -> Path {
        let length = self.length();
        let pieces = self
            .pieces
            .pieces()
            .iter()
            .zip(self.pieces.breaks().windows(2))
            .rev()
            .map(|(piece, b)| {
                let l = b[1] - b[0];
                match *piece {
                    Piece::Line { start, direction } => Piece::Line {
                        start: start + direction * l,
                        direction: -direction,
                    },
                    Piece::Arc {
                        center,
                        radius,
                        start_angle,
                        sense,
                    } => Piece::Arc {
                        center,
                        radius,
                        start_angle: start_angle + sense * l / radius,
                        sense: -sense,
                    },
                }
            })
            .collect();
        let mut breaks: Vec<f64> = self.pieces.breaks().iter().rev().map(|&b| length - b).collect();
        // Exactly 0 and L at the ends, whatever the rounding of L - b.
        let last = breaks.len() - 1;
        breaks[0] = 0.0;
        breaks[last] = length;
        Path {
            pieces: Piecewise::from_parts(pieces, breaks),
        }
    }

    /// True when the end point and tangent equal the start's (a loop).
    pub fn is_closed(&self) -> bool {
        let a = self.at(0.0);
        let b = self.at(self.length());
        (a.position - b.position).norm() < 1e-9 && (a.tangent - b.tangent).norm() < 1e-6
    }
}

impl PathSpec {
    /// The paper's seam: a circle of radius 5 mm centred at (0.25, 0) m, counter-clockwise from
    /// angle 0 (the hand starts at (0.255, 0) m), one turn.
    pub fn paper_circle() -> Self {
        PathSpec::Circle {
            center: [0.25, 0.0],
            radius: 0.005,
            start_angle: 0.0,
            direction: Direction::Ccw,
            turns: 1.0,
        }
    }

    /// The reference point of a placement: the centre of the path's axis-aligned bounding box
    /// as written (for a full circle, its centre; for a line, its midpoint). `field` names the
    /// spec in error messages.
    pub fn reference_point(&self, field: &str) -> Result<[f64; 2]> {
        let (lo, hi) = Path::from_spec(self, field)?.bounding_box();
        Ok([(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0])
    }

    /// The path placed in the workspace: rotated by `angle` (rad, counter-clockwise) about its
    /// [`reference point`](PathSpec::reference_point), then moved so that the reference point lands
    /// at `at` (m). The sense of travel and the length are kept; a circle keeps its start point
    /// relative to the path (its start angle turns with it). A rounded rectangle stays one when
    /// `angle` is 0 and becomes the equivalent chain otherwise (its sides are axis-aligned by
    /// definition). Refuses a non-finite `at` or `angle` and an invalid spec.
    pub fn placed(&self, at: [f64; 2], angle: f64) -> Result<PathSpec> {
        finite("placement.x", at[0])?;
        finite("placement.y", at[1])?;
        finite("placement.angle", angle)?;
        let reference = self.reference_point("path")?;
        let (sin, cos) = angle.sin_cos();
        let map = |p: [f64; 2]| {
            let (dx, dy) = (p[0] - reference[0], p[1] - reference[1]);
            [at[0] + cos * dx - sin * dy, at[1] + sin * dx + cos * dy]
        };
        let place_segment = |seg: &Segment| match *seg {
            Segment::Line { start, end } => Segment::Line {
                start: map(start),
                end: map(end),
            },
            Segment::Arc {
                center,
                radius,
                start_angle,
                sweep,
            } => Segment::Arc {
                center: map(center),
                radius,
                start_angle: start_angle + angle,
                sweep,
            },
        };
        Ok(match self {
            PathSpec::Spatial { .. } => return Err(spatial_is_not_planar("path")),
            PathSpec::Circle {
                center,
                radius,
                start_angle,
                direction,
                turns,
            } => PathSpec::Circle {
                center: map(*center),
                radius: *radius,
                start_angle: start_angle + angle,
                direction: *direction,
                turns: *turns,
            },
            PathSpec::Arc {
                center,
                radius,
                start_angle,
                sweep,
            } => PathSpec::Arc {
                center: map(*center),
                radius: *radius,
                start_angle: start_angle + angle,
                sweep: *sweep,
            },
            PathSpec::Line { start, end } => PathSpec::Line {
                start: map(*start),
                end: map(*end),
            },
            PathSpec::Chain { segments } => PathSpec::Chain {
                segments: segments.iter().map(place_segment).collect(),
            },
            PathSpec::RoundedRectangle {
                center,
                width,
                height,
                corner_radius,
                direction,
            } if angle == 0.0 => PathSpec::RoundedRectangle {
                center: map(*center),
                width: *width,
                height: *height,
                corner_radius: *corner_radius,
                direction: *direction,
            },
            PathSpec::RoundedRectangle { .. } => PathSpec::Chain {
                segments: self.segments("path")?.iter().map(place_segment).collect(),
            },
        })
    }

    fn segments(&self, field: &str) -> Result<Vec<Segment>> {
        Ok(match self {
            PathSpec::Spatial { .. } => return Err(spatial_is_not_planar(field)),
            PathSpec::Circle {
                center,
                radius,
                start_angle,
                direction,
                turns,
            } => {
                positive(&format!("{field}.turns"), *turns)?;
                vec![Segment::Arc {
                    center: *center,
                    radius: *radius,
                    start_angle: *start_angle,
                    sweep: direction.sign() * turns * 2.0 * PI,
                }]
            }
            PathSpec::Arc {
                center,
                radius,
                start_angle,
                sweep,
            } => vec![Segment::Arc {
                center: *center,
                radius: *radius,
                start_angle: *start_angle,
                sweep: *sweep,
            }],
            PathSpec::Line { start, end } => vec![Segment::Line {
                start: *start,
                end: *end,
            }],
            PathSpec::Chain { segments } => {
                if segments.is_empty() {
                    return Err(Error::invalid(
                        format!("{field}.segments"),
                        "[]",
                        "a chain needs at least one segment",
                    ));
                }
                segments.clone()
            }
            PathSpec::RoundedRectangle {
                center,
                width,
                height,
                corner_radius,
                direction,
            } => rounded_rectangle(field, *center, *width, *height, *corner_radius, *direction)?,
        })
    }
}

fn spatial_is_not_planar(field: &str) -> Error {
    Error::invalid(
        format!("{field}.kind"),
        "spatial",
        "a 3D seam needs a spatial arm (`[arm.urdf]`); this asks for the planar path",
    )
}

impl Segment {
    fn piece(&self, field: &str) -> Result<(Piece, f64)> {
        match *self {
            Segment::Line { start, end } => {
                for (name, p) in [("start", start), ("end", end)] {
                    finite(&format!("{field}.{name}[0]"), p[0])?;
                    finite(&format!("{field}.{name}[1]"), p[1])?;
                }
                let (a, b) = (Vector2::from(start), Vector2::from(end));
                let length = (b - a).norm();
                if length <= MIN_LINE_LENGTH {
                    return Err(Error::invalid(
                        format!("{field}.end"),
                        format!("{end:?}"),
                        "a line needs distinct start and end points",
                    ));
                }
                Ok((
                    Piece::Line {
                        start: a,
                        direction: (b - a) / length,
                    },
                    length,
                ))
            }
            Segment::Arc {
                center,
                radius,
                start_angle,
                sweep,
            } => {
                finite(&format!("{field}.center[0]"), center[0])?;
                finite(&format!("{field}.center[1]"), center[1])?;
                positive(&format!("{field}.radius"), radius)?;
                if radius < MIN_FEATURE {
                    return Err(Error::invalid(
                        format!("{field}.radius"),
                        format!("{radius:e}"),
                        format!("too small to plan: an arc's radius must be at least {MIN_FEATURE:e} m"),
                    ));
                }
                finite(&format!("{field}.start_angle"), start_angle)?;
                finite(&format!("{field}.sweep"), sweep)?;
                if sweep == 0.0 {
                    return Err(Error::invalid(format!("{field}.sweep"), sweep, "must not be 0"));
                }
                Ok((
                    Piece::Arc {
                        center: Vector2::from(center),
                        radius,
                        start_angle,
                        sense: sweep.signum(),
                    },
                    radius * sweep.abs(),
                ))
            }
        }
    }
}

fn rounded_rectangle(
    field: &str,
    center: [f64; 2],
    width: f64,
    height: f64,
    r: f64,
    direction: Direction,
) -> Result<Vec<Segment>> {
    finite(&format!("{field}.center[0]"), center[0])?;
    finite(&format!("{field}.center[1]"), center[1])?;
    positive(&format!("{field}.width"), width)?;
    positive(&format!("{field}.height"), height)?;
    positive(&format!("{field}.corner_radius"), r)?;
    if r < MIN_FEATURE {
        return Err(Error::invalid(
            format!("{field}.corner_radius"),
            format!("{r:e}"),
            format!("too small to plan: must be at least {MIN_FEATURE:e} m"),
        ));
    }
    if 2.0 * r > width.min(height) {
        return Err(Error::invalid(
            format!("{field}.corner_radius"),
            r,
            format!(
                "must be at most half the shorter side ({})",
                width.min(height) / 2.0
            ),
        ));
    }
    let (cx, cy) = (center[0], center[1]);
    let (hw, hh) = (width / 2.0, height / 2.0);
    // Counter-clockwise from the middle of the bottom side; a clockwise contour mirrors it in x.
    let corner = |sx: f64, sy: f64| [cx + sx * (hw - r), cy + sy * (hh - r)];
    let ccw = vec![
        Segment::Line {
            start: [cx, cy - hh],
            end: [cx + hw - r, cy - hh],
        },
        Segment::Arc {
            center: corner(1.0, -1.0),
            radius: r,
            start_angle: -PI / 2.0,
            sweep: PI / 2.0,
        },
        Segment::Line {
            start: [cx + hw, cy - hh + r],
            end: [cx + hw, cy + hh - r],
        },
        Segment::Arc {
            center: corner(1.0, 1.0),
            radius: r,
            start_angle: 0.0,
            sweep: PI / 2.0,
        },
        Segment::Line {
            start: [cx + hw - r, cy + hh],
            end: [cx - hw + r, cy + hh],
        },
        Segment::Arc {
            center: corner(-1.0, 1.0),
            radius: r,
            start_angle: PI / 2.0,
            sweep: PI / 2.0,
        },
        Segment::Line {
            start: [cx - hw, cy + hh - r],
            end: [cx - hw, cy - hh + r],
        },
        Segment::Arc {
            center: corner(-1.0, -1.0),
            radius: r,
            start_angle: PI,
            sweep: PI / 2.0,
        },
        Segment::Line {
            start: [cx - hw + r, cy - hh],
            end: [cx, cy - hh],
        },
    ];
    // With the corner radius at half a side, that side's straight pieces shrink to points.
    let ccw = ccw.into_iter().filter(|seg| match seg {
        Segment::Line { start, end } => {
            (Vector2::from(*end) - Vector2::from(*start)).norm() > MIN_LINE_LENGTH
        }
        Segment::Arc { .. } => true,
    });
    Ok(match direction {
        Direction::Ccw => ccw.collect(),
        Direction::Cw => ccw
            .map(|seg| match seg {
                Segment::Line { start, end } => Segment::Line {
                    start: [2.0 * cx - start[0], start[1]],
                    end: [2.0 * cx - end[0], end[1]],
                },
                Segment::Arc {
                    center,
                    radius,
                    start_angle,
                    sweep,
                } => Segment::Arc {
                    center: [2.0 * cx - center[0], center[1]],
                    radius,
                    start_angle: PI - start_angle,
                    sweep: -sweep,
                },
            })
            .collect(),
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    fn path(spec: &PathSpec) -> Path {
        match Path::from_spec(spec, "path") {
            Ok(p) => p,
            Err(e) => panic!("{spec:?} refused: {e}"),
        }
    }

    /// Derivative at s of `f` by the fourth-order central difference with step `h`.
    fn derivative(h: f64, s: f64, f: impl Fn(f64) -> Vector2<f64>) -> Vector2<f64> {
        (-f(s + 2.0 * h) + f(s + h) * 8.0 - f(s - h) * 8.0 + f(s - 2.0 * h)) / (12.0 * h)
    }

    fn second_derivative(h: f64, s: f64, f: impl Fn(f64) -> Vector2<f64>) -> Vector2<f64> {
        (-f(s + 2.0 * h) + f(s + h) * 16.0 - f(s) * 30.0 + f(s - h) * 16.0 - f(s - 2.0 * h)) / (12.0 * h * h)
    }

    /// |f'| = 1, f' = FD of f, f'' = FD of f' and second FD of f, at points `3 h` away from the
    /// ends and the joints (where f'' jumps).
    fn check_derivatives(name: &str, p: &Path, h: f64) {
        let length = p.length();
        let samples = 400;
        let mut checked = 0;
        for k in 0..=samples {
            let s = length * k as f64 / samples as f64;
            let near_joint = p.joints().iter().any(|&j| (s - j).abs() < 3.0 * h);
            if s < 3.0 * h || s > length - 3.0 * h || near_joint {
                continue;
            }
            checked += 1;
            let point = p.at(s);
            let scale = point.curvature.norm().max(1.0 / length);
            assert!(
                (point.tangent.norm() - 1.0).abs() < 1e-14,
                "{name}: |f'({s})| = {}",
                point.tangent.norm()
            );
            let df = derivative(h, s, |s| p.at(s).position);
            assert!(
                (df - point.tangent).norm() < 1e-8,
                "{name}: f'({s}) = {} but FD of f gives {df}",
                point.tangent
            );
            let ddf = derivative(h, s, |s| p.at(s).tangent);
            assert!(
                (ddf - point.curvature).norm() < 1e-7 * scale,
                "{name}: f''({s}) = {} but FD of f' gives {ddf}",
                point.curvature
            );
            let ddf2 = second_derivative(h, s, |s| p.at(s).position);
            assert!(
                (ddf2 - point.curvature).norm() < 1e-5 * scale,
                "{name}: f''({s}) = {} but the second FD of f gives {ddf2}",
                point.curvature
            );
            assert!(point.curvature.dot(&point.tangent).abs() < 1e-12 * scale);
        }
        assert!(checked > samples / 2, "{name}: only {checked} points checked");
    }

    /// Position and tangent are continuous at every joint.
    fn check_joints(name: &str, p: &Path) {
        for &s in p.joints() {
            let (left, right) = (p.at_left(s), p.at(s));
            assert!(
                (left.position - right.position).norm() < 1e-12,
                "{name}: f jumps at s = {s}"
            );
            assert!(
                (left.tangent - right.tangent).norm() < 1e-9,
                "{name}: f' jumps at s = {s}"
            );
        }
    }

    fn rectangle(direction: Direction) -> PathSpec {
        PathSpec::RoundedRectangle {
            center: [0.25, 0.05],
            width: 0.08,
            height: 0.05,
            corner_radius: 0.01,
            direction,
        }
    }

    fn tangent_chain() -> PathSpec {
        PathSpec::Chain {
            segments: vec![
                Segment::Line {
                    start: [0.2, 0.0],
                    end: [0.3, 0.0],
                },
                Segment::Arc {
                    center: [0.3, 0.05],
                    radius: 0.05,
                    start_angle: -PI / 2.0,
                    sweep: PI,
                },
                Segment::Line {
                    start: [0.3, 0.1],
                    end: [0.2, 0.1],
                },
                Segment::Arc {
                    center: [0.2, 0.13],
                    radius: 0.03,
                    start_angle: -PI / 2.0,
                    sweep: -PI / 2.0,
                },
            ],
        }
    }

    #[test]
    fn circles_have_unit_tangents_and_curvature_matching_finite_differences() {
        let paper = path(&PathSpec::paper_circle());
        check_derivatives("paper circle", &paper, 5e-5);
        assert!((paper.length() - TAU * 0.005).abs() < 1e-15);
        let start = paper.at(0.0);
        assert!((start.position - Vector2::new(0.255, 0.0)).norm() < 1e-15);
        assert!(
            (start.tangent - Vector2::new(0.0, 1.0)).norm() < 1e-15,
            "ccw starts upwards"
        );
        assert!(paper.is_closed());

        let cw = path(&PathSpec::Circle {
            center: [0.1, -0.2],
            radius: 0.04,
            start_angle: 1.0,
            direction: Direction::Cw,
            turns: 2.5,
        });
        check_derivatives("clockwise circle, 2.5 turns", &cw, 4e-4);
        assert!((cw.length() - 2.5 * TAU * 0.04).abs() < 1e-14);
        let start = cw.at(0.0);
        assert!((start.tangent - Vector2::new(1.0_f64.sin(), -(1.0_f64.cos()))).norm() < 1e-15);
        // Half a turn more than two: the end is opposite the start.
        let end = cw.at(cw.length());
        let opposite = Vector2::new(0.1, -0.2) * 2.0 - start.position;
        assert!((end.position - opposite).norm() < 1e-12);
        assert!(!cw.is_closed());
        let three = path(&PathSpec::Circle {
            center: [0.1, -0.2],
            radius: 0.04,
            start_angle: 1.0,
            direction: Direction::Ccw,
            turns: 3.0,
        });
        check_derivatives("three turns", &three, 4e-4);
        assert!(three.is_closed());
    }

    #[test]
    fn arcs_and_lines_have_unit_tangents_and_curvature_matching_finite_differences() {
        for sweep in [2.0, -4.0] {
            let arc = path(&PathSpec::Arc {
                center: [0.2, 0.1],
                radius: 0.03,
                start_angle: -0.5,
                sweep,
            });
            check_derivatives(&format!("arc sweep {sweep}"), &arc, 3e-4);
            assert!((arc.length() - 0.03 * sweep.abs()).abs() < 1e-15);
            let end = arc.at(arc.length()).position;
            let want = Vector2::new(0.2, 0.1) + Vector2::new((sweep - 0.5).cos(), (sweep - 0.5).sin()) * 0.03;
            assert!((end - want).norm() < 1e-15);
        }
        let line = path(&PathSpec::Line {
            start: [0.1, 0.2],
            end: [0.3, -0.1],
        });
        check_derivatives("line", &line, 1e-3);
        assert!((line.length() - 0.2_f64.hypot(0.3)).abs() < 1e-15);
        assert!((line.at(line.length()).position - Vector2::new(0.3, -0.1)).norm() < 1e-15);
        assert_eq!(line.at(0.1).curvature, Vector2::zeros());
        // Outside [0, L] the ends are held.
        assert_eq!(line.at(-1.0), line.at(0.0));
        assert_eq!(line.at(10.0), line.at(line.length()));
    }

    #[test]
    fn chains_have_unit_tangents_and_curvature_matching_finite_differences() {
        let chain = path(&tangent_chain());
        check_derivatives("chain", &chain, 1e-4);
        check_joints("chain", &chain);
        assert_eq!(chain.joints().len(), 3);
        let want = 0.1 + PI * 0.05 + 0.1 + PI / 2.0 * 0.03;
        assert!((chain.length() - want).abs() < 1e-14);
        // The end of the last arc: a quarter turn clockwise from the bottom of its circle.
        let end = chain.at(chain.length());
        assert!((end.position - Vector2::new(0.17, 0.13)).norm() < 1e-14);
        assert!((end.tangent - Vector2::new(0.0, 1.0)).norm() < 1e-14);
    }

    #[test]
    fn rounded_rectangles_have_unit_tangents_and_curvature_matching_finite_differences() {
        for direction in [Direction::Ccw, Direction::Cw] {
            let name = format!("rounded rectangle {direction:?}");
            let p = path(&rectangle(direction));
            check_derivatives(&name, &p, 1e-4);
            check_joints(&name, &p);
            assert!(p.is_closed(), "{name} is not closed");
            let want = 2.0 * (0.08 + 0.05) - 8.0 * 0.01 + TAU * 0.01;
            assert!((p.length() - want).abs() < 1e-14, "{name}: length {}", p.length());
            let start = p.at(0.0);
            assert!((start.position - Vector2::new(0.25, 0.025)).norm() < 1e-15);
            let sense = direction.sign();
            assert!((start.tangent - Vector2::new(sense, 0.0)).norm() < 1e-15);
            // The enclosed area by the shoelace formula has the sign of the sense of travel.
            let n = 4000;
            let area: f64 = (0..n)
                .map(|k| {
                    let a = p.at(p.length() * k as f64 / n as f64).position;
                    let b = p.at(p.length() * (k + 1) as f64 / n as f64).position;
                    a.perp(&b) / 2.0
                })
                .sum();
            let want_area = 0.08 * 0.05 - (4.0 - PI) * 0.01 * 0.01;
            assert!(
                (area - sense * want_area).abs() < 1e-3 * want_area,
                "{name}: area {area}, want {}",
                sense * want_area
            );
        }
    }

    #[test]
    fn a_reversed_path_is_the_same_curve_travelled_backwards() {
        let specs = [
            PathSpec::paper_circle(),
            tangent_chain(),
            rectangle(Direction::Cw),
            PathSpec::Arc {
                center: [0.2, 0.05],
                radius: 0.01,
                start_angle: 0.3,
                sweep: -2.5,
            },
        ];
        for spec in specs {
            let p = path(&spec);
            let r = p.reversed();
            let l = p.length();
            assert_eq!(r.length(), l);
            let joints: Vec<f64> = p.joints().iter().rev().map(|j| l - j).collect();
            assert_eq!(r.joints().len(), joints.len());
            for (a, b) in r.joints().iter().zip(&joints) {
                assert!((a - b).abs() < 1e-15, "{spec:?}: joint {a} against {b}");
            }
            for k in 0..=200 {
                let s = l * k as f64 / 200.0;
                // Away from the joints, where the sides differ in curvature.
                if p.joints().iter().any(|&j| (s - j).abs() < 1e-9) {
                    continue;
                }
                let (f, g) = (p.at(s), r.at(l - s));
                assert!((f.position - g.position).norm() < 1e-12, "{spec:?} at {s}");
                assert!((f.tangent + g.tangent).norm() < 1e-9, "{spec:?} at {s}");
                assert!(
                    (f.curvature - g.curvature).norm() < 1e-9 * (1.0 + f.curvature.norm()),
                    "{spec:?} at {s}"
                );
            }
            // Reversing twice gives the path back.
            let rr = r.reversed();
            for k in 0..=20 {
                let s = l * k as f64 / 20.0;
                assert!((rr.at(s).position - p.at(s).position).norm() < 1e-12);
            }
        }
    }

    #[test]
    fn a_chain_with_a_corner_is_refused() {
        let spec = PathSpec::Chain {
            segments: vec![
                Segment::Line {
                    start: [0.2, 0.0],
                    end: [0.3, 0.0],
                },
                Segment::Line {
                    start: [0.3, 0.0],
                    end: [0.3, 0.1],
                },
            ],
        };
        let err = Path::from_spec(&spec, "path").expect_err("a corner");
        let message = err.to_string();
        assert!(message.contains("path.segments[1]"), "{message}");
        assert!(message.contains("tangent"), "{message}");
        // An arc that meets the line but turns the wrong way is a corner too.
        let spec = PathSpec::Chain {
            segments: vec![
                Segment::Line {
                    start: [0.2, 0.0],
                    end: [0.3, 0.0],
                },
                Segment::Arc {
                    center: [0.3, 0.05],
                    radius: 0.05,
                    start_angle: -PI / 2.0,
                    sweep: -PI,
                },
            ],
        };
        let message = Path::from_spec(&spec, "path").expect_err("reversed").to_string();
        assert!(message.contains("path.segments[1]"), "{message}");
    }

    #[test]
    fn a_chain_with_a_gap_is_refused() {
        let spec = PathSpec::Chain {
            segments: vec![
                Segment::Line {
                    start: [0.2, 0.0],
                    end: [0.3, 0.0],
                },
                Segment::Line {
                    start: [0.3001, 0.0],
                    end: [0.4, 0.0],
                },
            ],
        };
        let message = Path::from_spec(&spec, "path").expect_err("a gap").to_string();
        assert!(message.contains("path.segments[1].start"), "{message}");
        assert!(message.contains("gap"), "{message}");
        let empty = PathSpec::Chain { segments: vec![] };
        let message = Path::from_spec(&empty, "path").expect_err("empty").to_string();
        assert!(message.contains("path.segments"), "{message}");
    }

    #[test]
    fn degenerate_pieces_are_refused_naming_the_field() {
        let cases = [
            (
                PathSpec::Circle {
                    center: [0.25, 0.0],
                    radius: 0.0,
                    start_angle: 0.0,
                    direction: Direction::Ccw,
                    turns: 1.0,
                },
                "path.radius",
            ),
            (
                PathSpec::Circle {
                    center: [0.25, 0.0],
                    radius: 0.01,
                    start_angle: 0.0,
                    direction: Direction::Ccw,
                    turns: 0.0,
                },
                "path.turns",
            ),
            (
                PathSpec::Arc {
                    center: [0.25, 0.0],
                    radius: 0.01,
                    start_angle: f64::NAN,
                    sweep: 1.0,
                },
                "path.start_angle",
            ),
            (
                PathSpec::Arc {
                    center: [0.25, 0.0],
                    radius: 0.01,
                    start_angle: 0.0,
                    sweep: 0.0,
                },
                "path.sweep",
            ),
            (
                PathSpec::Line {
                    start: [0.2, 0.0],
                    end: [0.2, 0.0],
                },
                "path.end",
            ),
            (
                PathSpec::Line {
                    start: [0.2, f64::INFINITY],
                    end: [0.2, 0.0],
                },
                "path.start[1]",
            ),
            (
                PathSpec::RoundedRectangle {
                    center: [0.25, 0.0],
                    width: 0.04,
                    height: 0.02,
                    corner_radius: 0.011,
                    direction: Direction::Ccw,
                },
                "path.corner_radius",
            ),
        ];
        for (spec, field) in cases {
            let message = Path::from_spec(&spec, "path").expect_err(field).to_string();
            assert!(message.starts_with(field), "{field}: {message}");
        }
    }

    #[test]
    fn nearest_and_farthest_points_bound_every_point_of_the_path() {
        let specs = [
            PathSpec::paper_circle(),
            PathSpec::Circle {
                center: [-0.1, 0.2],
                radius: 0.05,
                start_angle: 2.0,
                direction: Direction::Cw,
                turns: 0.3,
            },
            PathSpec::Arc {
                center: [0.2, 0.1],
                radius: 0.03,
                start_angle: -0.5,
                sweep: 2.0,
            },
            PathSpec::Line {
                start: [-0.3, 0.05],
                end: [0.3, 0.07],
            },
            PathSpec::Line {
                start: [0.1, 0.05],
                end: [0.3, 0.07],
            },
            tangent_chain(),
            rectangle(Direction::Ccw),
            rectangle(Direction::Cw),
        ];
        for spec in specs {
            let p = path(&spec);
            let [(s_near, near), (s_far, far)] = p.nearest_and_farthest_from_origin();
            assert!((p.at(s_near).position - near).norm() < 1e-15);
            assert!((p.at(s_far).position - far).norm() < 1e-15);
            let n = 20_000;
            let (mut lo, mut hi) = (f64::INFINITY, 0.0_f64);
            for k in 0..=n {
                let d = p.at(p.length() * k as f64 / n as f64).position.norm();
                assert!(d >= near.norm() - 1e-15 && d <= far.norm() + 1e-15, "{spec:?}");
                lo = lo.min(d);
                hi = hi.max(d);
            }
            // The sampled extremes are close to the exact ones.
            assert!(lo - near.norm() < 1e-6 && far.norm() - hi < 1e-6, "{spec:?}");
        }
    }

    #[test]
    fn a_placed_path_has_its_reference_point_at_the_placement_and_its_length() {
        // A moved circle is centred at the placement, whatever the rotation.
        let circle = PathSpec::paper_circle();
        for angle in [0.0, 0.7, -2.0] {
            let placed = circle.placed([-0.1, 0.3], angle).unwrap();
            let PathSpec::Circle { center, radius, .. } = placed else {
                panic!("a circle stays a circle: {placed:?}");
            };
            assert!((center[0] + 0.1).abs() < 1e-15 && (center[1] - 0.3).abs() < 1e-15);
            assert_eq!(radius, 0.005);
            let p = path(&placed);
            assert!((p.length() - path(&circle).length()).abs() < 1e-15);
            // The start point turned with the path: at `angle` from the centre.
            let start = p.at(0.0).position;
            let want = Vector2::new(-0.1 + 0.005 * angle.cos(), 0.3 + 0.005 * angle.sin());
            assert!((start - want).norm() < 1e-15, "{start} vs {want}");
        }
        // Every kind: the bounding box of the unrotated placement is centred at the placement,
        // the length is kept, every point is the rotated and moved point of the original.
        let specs = [
            PathSpec::Arc {
                center: [0.2, 0.1],
                radius: 0.03,
                start_angle: -0.5,
                sweep: 2.0,
            },
            PathSpec::Line {
                start: [0.1, 0.05],
                end: [0.3, 0.07],
            },
            tangent_chain(),
            rectangle(Direction::Cw),
        ];
        for spec in specs {
            let original = path(&spec);
            let reference = Vector2::from(spec.reference_point("path").unwrap());
            let moved = spec.placed([0.05, -0.12], 0.0).unwrap();
            let centre = Vector2::from(moved.reference_point("path").unwrap());
            assert!(
                (centre - Vector2::new(0.05, -0.12)).norm() < 1e-15,
                "{spec:?}: {centre}"
            );
            for angle in [0.0, 0.4, 3.0] {
                let placed = path(&spec.placed([0.05, -0.12], angle).unwrap());
                assert!((placed.length() - original.length()).abs() < 1e-14, "{spec:?}");
                let rotation = nalgebra::Rotation2::new(angle);
                for k in 0..=50 {
                    let s = original.length() * k as f64 / 50.0;
                    let want = Vector2::new(0.05, -0.12) + rotation * (original.at(s).position - reference);
                    let got = placed.at(s);
                    assert!((got.position - want).norm() < 1e-14, "{spec:?} at s = {s}");
                    assert!((got.tangent - rotation * original.at(s).tangent).norm() < 1e-12);
                }
            }
        }
    }

    #[test]
    fn a_placement_by_a_full_turn_about_the_reference_point_is_the_identity() {
        for spec in [
            PathSpec::paper_circle(),
            tangent_chain(),
            rectangle(Direction::Ccw),
        ] {
            let reference = spec.reference_point("path").unwrap();
            let original = path(&spec);
            let turned = path(&spec.placed(reference, TAU).unwrap());
            assert!((turned.length() - original.length()).abs() < 1e-14);
            for k in 0..=100 {
                let s = original.length() * k as f64 / 100.0;
                let (a, b) = (original.at(s), turned.at(s));
                assert!((a.position - b.position).norm() < 1e-14, "{spec:?} at s = {s}");
                assert!((a.tangent - b.tangent).norm() < 1e-12, "{spec:?} at s = {s}");
                assert!((a.curvature - b.curvature).norm() < 1e-9 * a.curvature.norm().max(1.0));
            }
        }
    }

    #[test]
    fn the_bounding_box_holds_every_point_and_touches_the_extremes() {
        for spec in [
            PathSpec::paper_circle(),
            PathSpec::Arc {
                center: [0.2, 0.1],
                radius: 0.03,
                start_angle: -0.5,
                sweep: 2.0,
            },
            tangent_chain(),
            rectangle(Direction::Cw),
        ] {
            let p = path(&spec);
            let (lo, hi) = p.bounding_box();
            let n = 20_000;
            let (mut slo, mut shi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
            for k in 0..=n {
                let q = p.at(p.length() * k as f64 / n as f64).position;
                for (axis, v) in [q.x, q.y].into_iter().enumerate() {
                    assert!(v >= lo[axis] - 1e-15 && v <= hi[axis] + 1e-15, "{spec:?}");
                    slo[axis] = slo[axis].min(v);
                    shi[axis] = shi[axis].max(v);
                }
            }
            for axis in 0..2 {
                assert!(
                    slo[axis] - lo[axis] < 1e-6 && hi[axis] - shi[axis] < 1e-6,
                    "{spec:?}"
                );
            }
        }
        let (lo, hi) = path(&PathSpec::paper_circle()).bounding_box();
        assert!((lo[0] - 0.245).abs() < 1e-15 && (hi[1] - 0.005).abs() < 1e-15);
    }

    #[test]
    fn a_placement_that_is_not_finite_is_refused_naming_the_field() {
        let circle = PathSpec::paper_circle();
        for (at, angle, field) in [
            ([f64::NAN, 0.0], 0.0, "placement.x"),
            ([0.0, f64::INFINITY], 0.0, "placement.y"),
            ([0.0, 0.0], f64::NAN, "placement.angle"),
        ] {
            let message = circle.placed(at, angle).expect_err(field).to_string();
            assert!(message.starts_with(field), "{field}: {message}");
        }
    }

    #[test]
    fn a_corner_radius_of_half_the_shorter_side_is_accepted() {
        // A stadium (straight sides only along x) and a circle made of four quarter arcs.
        for (width, height, r) in [(0.08, 0.02, 0.01), (0.02, 0.06, 0.01), (0.04, 0.04, 0.02)] {
            for direction in [Direction::Ccw, Direction::Cw] {
                let spec = PathSpec::RoundedRectangle {
                    center: [0.25, 0.0],
                    width,
                    height,
                    corner_radius: r,
                    direction,
                };
                let name = format!("{width} x {height}, r = {r}, {direction:?}");
                let p = Path::from_spec(&spec, "path").unwrap_or_else(|e| panic!("{name}: {e}"));
                check_derivatives(&name, &p, 1e-4);
                check_joints(&name, &p);
                assert!(p.is_closed(), "{name}");
                let want = 2.0 * (width + height) - 8.0 * r + TAU * r;
                assert!((p.length() - want).abs() < 1e-14, "{name}: length {}", p.length());
            }
        }
    }
}
