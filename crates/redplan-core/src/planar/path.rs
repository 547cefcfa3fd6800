//! Hand paths parametrised by arc length s in [0, L]: f(s), the unit tangent f'(s) and the
//! curvature vector f''(s).

use std::f64::consts::PI;

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::error::{finite, positive};
use crate::piecewise::{CurvePoint, JOINT_SNAP, Piecewise};

pub use crate::piecewise::Direction;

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

/// Where the path is, its unit tangent and its curvature vector at one arc length.
pub type PathPoint = CurvePoint<2>;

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
            Piece::Line { start, direction } => PathPoint::on_line(start, direction, u),
            Piece::Arc {
                center,
                radius,
                start_angle,
                sense,
            } => {
                let phi = start_angle + sense * u / radius;
                let (s, c) = phi.sin_cos();
                PathPoint::on_circle(center, radius, Vector2::new(c, s), Vector2::new(-s, c) * sense)
            }
        }
    }
}

impl Piece {
    /// The same curve starting `d` (m) further along it.
    fn advanced(&self, d: f64) -> Piece {
        match *self {
            Piece::Line { start, direction } => Piece::Line {
                start: start + direction * d,
                direction,
            },
            Piece::Arc {
                center,
                radius,
                start_angle,
                sense,
            } => Piece::Arc {
                center,
                radius,
                start_angle: start_angle + sense * d / radius,
                sense,
            },
        }
    }

    /// The same curve travelled the other way from its start point.
    fn turned_back(&self) -> Piece {
        match *self {
            Piece::Line { start, direction } => Piece::Line {
                start,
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
                start_angle,
                sense: -sense,
            },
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

impl Path {
    /// Builds the path of segments laid end to end, refusing degenerate or disjoint geometry.
    /// `field` names them in error messages, each as `field.segments[i]` when `chain`.
    pub fn from_segments(segments: &[Segment], field: &str, chain: bool) -> Result<Path> {
        let mut pieces = Vec::with_capacity(segments.len());
        let mut previous_end: Option<PathPoint> = None;
        for (i, seg) in segments.iter().enumerate() {
            let seg_field = if chain {
                format!("{field}.segments[{i}]")
            } else {
                field.to_string()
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
        crate::piecewise::check_length(field, pieces.length())?;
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
            // The piece's last point is the reversed piece's first.
            .map(|(piece, b)| piece.advanced(b[1] - b[0]).turned_back())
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

    /// The part of the path from arc length `a` to `b` (0 <= a < b <= L), as a path of its own:
    /// `stretch(a, b).at(u)` is at `at(a + u)`. A motion along this path restricted to [a, b] is
    /// a motion along the stretch (with its start free), which is what the bound uses where the
    /// rest of the path comes too near an elbow singularity (docs/bound.md, "Near the reach").
    pub fn stretch(&self, a: f64, b: f64) -> Path {
        let mut pieces = Vec::new();
        let mut breaks = vec![0.0];
        for (piece, w) in self.pieces.pieces().iter().zip(self.pieces.breaks().windows(2)) {
            let (lo, hi) = (w[0].max(a), w[1].min(b));
            if hi <= lo {
                continue;
            }
            pieces.push(piece.advanced(lo - w[0]));
            breaks.push(hi - a);
        }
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
                crate::piecewise::check_radius(&format!("{field}.radius"), radius)?;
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

/// The segments of a rectangle with rounded corners, starting in the middle of the bottom side.
pub(crate) fn rounded_rectangle(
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
    crate::piecewise::check_radius(&format!("{field}.corner_radius"), r)?;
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
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// A stretch of a chain (a line, then an arc) is at, tangent to and curved like the chain at
    /// the same arc length, its ends and joints included.
    #[test]
    fn a_stretch_follows_the_path() {
        let chain = [
            Segment::Line {
                start: [0.2, -0.01],
                end: [0.25, -0.01],
            },
            Segment::Arc {
                center: [0.25, 0.0],
                radius: 0.01,
                start_angle: -PI / 2.0,
                sweep: 2.0,
            },
        ];
        let path = Path::from_segments(&chain, "path", true).unwrap();
        for (a, b) in [
            (0.0, path.length()),
            (0.01, 0.06),
            (0.05, 0.055),
            (0.06, path.length()),
        ] {
            let part = path.stretch(a, b);
            assert!((part.length() - (b - a)).abs() < 1e-15);
            for k in 0..=20 {
                let u = (b - a) * k as f64 / 20.0;
                let (p, q) = (part.at(u), path.at(a + u));
                for (x, y) in [
                    (p.position, q.position),
                    (p.tangent, q.tangent),
                    (p.curvature, q.curvature),
                ] {
                    assert!((x - y).norm() < 1e-12, "{x:?} vs {y:?} at {u} of [{a}, {b}]");
                }
            }
        }
    }
}
