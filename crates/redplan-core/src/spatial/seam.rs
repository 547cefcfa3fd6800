//! 3D seams parametrised by arc length s in [0, L]: the point f(s), the unit tangent f'(s) and
//! the curvature vector f''(s). Lines, arcs and full circles in any plane, tangent-continuous
//! chains of them, and rounded rectangles (a closed chain of four lines and four quarter arcs).

use std::f64::consts::PI;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::piecewise::{CurvePoint, Direction, JOINT_SNAP, Piecewise};

/// How far two pieces of a chain may be apart where they meet (m).
pub const JOINT_GAP_TOLERANCE: f64 = 1e-9;
/// How much the tangents of two pieces may differ where they meet (rad).
pub const TANGENT_TOLERANCE: f64 = 1e-9;
/// How far a direction may be from unit length.
pub const UNIT_TOLERANCE: f64 = 1e-9;

/// One piece of a 3D seam.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SeamPiece3 {
    /// A straight segment from `start` to `end` (m).
    Line {
        /// First point.
        start: [f64; 3],
        /// Last point.
        end: [f64; 3],
    },
    /// A circular arc in the plane through `center` with unit `normal`: the first point is
    /// center + radius * start_direction, and it turns by `sweep` (rad, positive counter-clockwise
    /// seen from the tip of the normal, i.e. right-handed about it).
    Arc {
        /// Centre (m).
        center: [f64; 3],
        /// Unit normal of the plane.
        normal: [f64; 3],
        /// Radius (m).
        radius: f64,
        /// Unit vector from the centre to the first point, perpendicular to the normal.
        start_direction: [f64; 3],
        /// Signed angle swept (rad), not zero.
        sweep: f64,
    },
}

/// A seam as a user writes it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SeamSpec3 {
    /// A straight seam.
    Line {
        /// First point (m).
        start: [f64; 3],
        /// Last point (m).
        end: [f64; 3],
    },
    /// An arc (see [`SeamPiece3::Arc`]).
    Arc {
        /// Centre (m).
        center: [f64; 3],
        /// Unit normal of the plane.
        normal: [f64; 3],
        /// Radius (m).
        radius: f64,
        /// Unit vector from the centre to the first point.
        start_direction: [f64; 3],
        /// Signed angle swept (rad).
        sweep: f64,
    },
    /// A full circle, once round counter-clockwise about the normal.
    Circle {
        /// Centre (m).
        center: [f64; 3],
        /// Unit normal of the plane.
        normal: [f64; 3],
        /// Radius (m).
        radius: f64,
        /// Unit vector from the centre to the first point.
        start_direction: [f64; 3],
    },
    /// Pieces end to end, each starting where the previous one ends with the same tangent.
    Chain {
        /// The pieces in order of travel.
        pieces: Vec<SeamPiece3>,
    },
    /// A rectangle with rounded corners in the plane through `center` with unit `normal`: a
    /// closed chain of four lines and four quarter arcs. It starts in the middle of the side at
    /// -height/2 along normal x width_direction and travels counter-clockwise about the normal,
    /// along `width_direction` first (against it, clockwise, with `direction = "cw"`).
    RoundedRectangle {
        /// Centre (m).
        center: [f64; 3],
        /// Unit normal of the plane.
        normal: [f64; 3],
        /// Unit direction of the width, perpendicular to the normal.
        width_direction: [f64; 3],
        /// Full width along `width_direction` (m).
        width: f64,
        /// Full height across it, in the plane (m).
        height: f64,
        /// Corner radius (m): greater than 0, at most half the shorter side.
        corner_radius: f64,
        /// Sense of travel about the normal.
        #[serde(default)]
        direction: Direction,
    },
}

/// The seam at one arc length.
pub type SeamPoint3 = CurvePoint<3>;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Piece {
    Line {
        start: Vector3<f64>,
        direction: Vector3<f64>,
    },
    Arc {
        center: Vector3<f64>,
        radius: f64,
        /// Unit vector to the first point.
        u: Vector3<f64>,
        /// sense * normal x u: the tangent at the first point.
        w: Vector3<f64>,
        /// The unit normal as given.
        normal: Vector3<f64>,
        /// The tangent's turning rate about `normal` (rad/m): sense / radius.
        turn: f64,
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
    fn at(&self, t: f64) -> SeamPoint3 {
        match *self {
            Piece::Line { start, direction } => SeamPoint3::on_line(start, direction, t),
            Piece::Arc {
                center, radius, u, w, ..
            } => {
                let (s, c) = (t / radius).sin_cos();
                SeamPoint3::on_circle(center, radius, u * c + w * s, w * c - u * s)
            }
        }
    }
}

/// The plane of one piece of a seam, for a tool axis taken from the seam's normal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PiecePlane {
    /// Arc length where the piece starts (m).
    pub start: f64,
    /// Arc length where it ends (m).
    pub end: f64,
    /// The unit normal of an arc as given; `None` for a line (its plane is not defined).
    pub normal: Option<Vector3<f64>>,
    /// The rate (rad/m) at which the tangent turns about `normal`: +-1/radius on an arc
    /// (positive counter-clockwise about the normal), 0 on a line.
    pub turn: f64,
    /// The tangent at the piece's start.
    pub tangent: Vector3<f64>,
}

/// How far (m, per metre of 1 + L) s must lie beyond [0, L] for a continued seam to be on its
/// tangent lines.
const BEYOND_TOLERANCE: f64 = 1e-9;

/// An arc-length parametrised 3D seam.
#[derive(Debug, Clone, PartialEq)]
pub struct Seam3 {
    pieces: Piecewise<Piece>,
    /// Beyond [0, L] the seam runs on along its tangent lines (a run-in and run-out) instead of
    /// stopping at its ends.
    continued: bool,
}

fn vector(field: &str, v: [f64; 3]) -> Result<Vector3<f64>> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(Error::invalid(
            format!("{field}[{i}]"),
            v[i],
            "must be a finite number",
        )),
        None => Ok(Vector3::new(v[0], v[1], v[2])),
    }
}

fn unit(field: &str, v: [f64; 3]) -> Result<Vector3<f64>> {
    let x = vector(field, v)?;
    let norm = x.norm();
    if norm == 0.0 {
        return Err(Error::invalid(
            field,
            format!("{v:?}"),
            "must not be the zero vector",
        ));
    }
    if (norm - 1.0).abs() > UNIT_TOLERANCE {
        return Err(Error::invalid(
            field,
            format!("{v:?}"),
            format!("must be a unit vector (its length is {norm:.12})"),
        ));
    }
    Ok(x)
}

fn line(field: &str, start: [f64; 3], end: [f64; 3]) -> Result<(Piece, f64)> {
    let a = vector(&format!("{field}.start"), start)?;
    let b = vector(&format!("{field}.end"), end)?;
    let length = (b - a).norm();
    if length <= 0.0 {
        return Err(Error::invalid(
            format!("{field}.end"),
            format!("{end:?}"),
            "must differ from start (a line of zero length)",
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

fn arc(
    field: &str,
    center: [f64; 3],
    normal: [f64; 3],
    radius: f64,
    start_direction: [f64; 3],
    sweep: f64,
) -> Result<(Piece, f64)> {
    let c = vector(&format!("{field}.center"), center)?;
    let n = unit(&format!("{field}.normal"), normal)?;
    if !radius.is_finite() || radius <= 0.0 {
        return Err(Error::invalid(
            format!("{field}.radius"),
            radius,
            "must be a finite number greater than 0",
        ));
    }
    crate::piecewise::check_radius(&format!("{field}.radius"), radius)?;
    let u = unit(&format!("{field}.start_direction"), start_direction)?;
    let off = u.dot(&n);
    if off.abs() > UNIT_TOLERANCE {
        return Err(Error::invalid(
            format!("{field}.start_direction"),
            format!("{start_direction:?}"),
            format!("must be perpendicular to the normal (their dot product is {off:.3e})"),
        ));
    }
    if !sweep.is_finite() || sweep == 0.0 {
        return Err(Error::invalid(
            format!("{field}.sweep"),
            sweep,
            "must be a finite non-zero angle",
        ));
    }
    let w = n.cross(&u) * sweep.signum();
    Ok((
        Piece::Arc {
            center: c,
            radius,
            u,
            w,
            normal: n,
            turn: sweep.signum() / radius,
        },
        radius * sweep.abs(),
    ))
}

fn piece(field: &str, p: &SeamPiece3) -> Result<(Piece, f64)> {
    match *p {
        SeamPiece3::Line { start, end } => line(field, start, end),
        SeamPiece3::Arc {
            center,
            normal,
            radius,
            start_direction,
            sweep,
        } => arc(field, center, normal, radius, start_direction, sweep),
    }
}

/// The pieces of a rounded rectangle (see [`SeamSpec3::RoundedRectangle`]), its fields checked
/// and named under `field`; `sizes` are the width, height and corner radius. A side of length 0
/// (the radius half that side) has no line.
fn rounded_rectangle(
    field: &str,
    center: [f64; 3],
    normal: [f64; 3],
    width_direction: [f64; 3],
    sizes: [f64; 3],
    direction: Direction,
) -> Result<Vec<SeamPiece3>> {
    let c = vector(&format!("{field}.center"), center)?;
    let n = unit(&format!("{field}.normal"), normal)?;
    let u = unit(&format!("{field}.width_direction"), width_direction)?;
    let off = u.dot(&n);
    if off.abs() > UNIT_TOLERANCE {
        return Err(Error::invalid(
            format!("{field}.width_direction"),
            format!("{width_direction:?}"),
            format!("must be perpendicular to the normal (their dot product is {off:.3e})"),
        ));
    }
    let [width, height, radius] = sizes;
    for (name, value) in [("width", width), ("height", height), ("corner_radius", radius)] {
        if !value.is_finite() || value <= 0.0 {
            return Err(Error::invalid(
                format!("{field}.{name}"),
                value,
                if name == "corner_radius" {
                    "must be a finite number greater than 0 (a sharp corner would make the tangent jump)"
                } else {
                    "must be a finite number greater than 0"
                },
            ));
        }
    }
    crate::piecewise::check_radius(&format!("{field}.corner_radius"), radius)?;
    if radius > width.min(height) / 2.0 {
        return Err(Error::invalid(
            format!("{field}.corner_radius"),
            radius,
            format!(
                "must be at most half the shorter side ({} m)",
                crate::error::compact(width.min(height) / 2.0)
            ),
        ));
    }
    let sense = direction.sign();
    // In-plane axes: v = n x width_direction across the width, u along the first side's travel.
    let v = n.cross(&u);
    let u = u * sense;
    let (a, b) = (width / 2.0 - radius, height / 2.0 - radius);
    let arr = |x: Vector3<f64>| [x.x, x.y, x.z];
    // Each corner's centre and the direction from it to its first point.
    let corners = [
        (c + u * a - v * b, -v),
        (c + u * a + v * b, u),
        (c - u * a + v * b, v),
        (c - u * a - v * b, -u),
    ];
    let mut pieces = Vec::with_capacity(9);
    let mut at = c - v * (height / 2.0);
    let push_line = |pieces: &mut Vec<SeamPiece3>, from: Vector3<f64>, to: Vector3<f64>| {
        if (to - from).norm() > JOINT_GAP_TOLERANCE {
            pieces.push(SeamPiece3::Line {
                start: arr(from),
                end: arr(to),
            });
        }
    };
    for (centre, start) in corners {
        push_line(&mut pieces, at, centre + start * radius);
        pieces.push(SeamPiece3::Arc {
            center: arr(centre),
            normal: arr(n),
            radius,
            start_direction: arr(start),
            sweep: sense * std::f64::consts::FRAC_PI_2,
        });
        // A quarter turn about the normal takes x (in the plane) to +-n x x.
        at = centre + n.cross(&start) * (sense * radius);
    }
    push_line(&mut pieces, at, c - v * (height / 2.0));
    Ok(pieces)
}

impl Seam3 {
    /// Builds the seam, naming the field under `field` (e.g. `seam`) when something is wrong.
    pub fn from_spec(spec: &SeamSpec3, field: &str) -> Result<Seam3> {
        let parts = match spec {
            SeamSpec3::Line { start, end } => vec![line(field, *start, *end)?],
            SeamSpec3::Arc {
                center,
                normal,
                radius,
                start_direction,
                sweep,
            } => vec![arc(field, *center, *normal, *radius, *start_direction, *sweep)?],
            SeamSpec3::Circle {
                center,
                normal,
                radius,
                start_direction,
            } => vec![arc(field, *center, *normal, *radius, *start_direction, 2.0 * PI)?],
            SeamSpec3::RoundedRectangle {
                center,
                normal,
                width_direction,
                width,
                height,
                corner_radius,
                direction,
            } => {
                let pieces = rounded_rectangle(
                    field,
                    *center,
                    *normal,
                    *width_direction,
                    [*width, *height, *corner_radius],
                    *direction,
                )?;
                return Seam3::from_spec(&SeamSpec3::Chain { pieces }, field);
            }
            SeamSpec3::Chain { pieces } => {
                if pieces.is_empty() {
                    return Err(Error::invalid(
                        format!("{field}.pieces"),
                        "[]",
                        "must have at least one piece",
                    ));
                }
                let mut out: Vec<(Piece, f64)> = Vec::with_capacity(pieces.len());
                for (k, p) in pieces.iter().enumerate() {
                    let name = format!("{field}.pieces[{k}]");
                    let (next, length) = piece(&name, p)?;
                    if let Some(&(prev, prev_length)) = out.last() {
                        let end = prev.at(prev_length);
                        let start = next.at(0.0);
                        let gap = (start.position - end.position).norm();
                        if gap > JOINT_GAP_TOLERANCE {
                            let at = end.position;
                            return Err(Error::invalid(
                                name,
                                format!("{p:?}"),
                                format!(
                                    "does not start where piece {} ends, at ({:.9}, {:.9}, {:.9}) \
                                     (gap {gap:.3e} m)",
                                    k - 1,
                                    at.x,
                                    at.y,
                                    at.z
                                ),
                            ));
                        }
                        let angle = end.tangent.angle(&start.tangent);
                        if angle > TANGENT_TOLERANCE {
                            return Err(Error::invalid(
                                name,
                                format!("{p:?}"),
                                format!(
                                    "its tangent jumps by {angle:.3e} rad from the end of piece {} \
                                     (the seam must be tangent-continuous)",
                                    k - 1
                                ),
                            ));
                        }
                    }
                    out.push((next, length));
                }
                out
            }
        };
        let pieces = Piecewise::new(parts);
        crate::piecewise::check_length(field, pieces.length())?;
        Ok(Seam3 {
            pieces,
            continued: false,
        })
    }

    /// Total arc length L (m).
    pub fn length(&self) -> f64 {
        self.pieces.length()
    }

    /// Arc lengths where pieces meet (interior joints only).
    pub fn joints(&self) -> &[f64] {
        self.pieces.joints()
    }

    /// The same seam continued beyond its ends along its tangent lines ([`Seam3::at`]).
    pub fn continued(self) -> Seam3 {
        Seam3 {
            continued: true,
            ..self
        }
    }

    /// The seam at s, clamped to [0, L] (on a continued seam, beyond [0, L] by more than
    /// rounding, [`BEYOND_TOLERANCE`]: on the tangent line at the nearer end, [`Seam3::tangent_line`]); at a joint
    /// (within [`JOINT_SNAP`] of the length: the rounding of s = v t) the piece that starts
    /// there.
    pub fn at(&self, s: f64) -> SeamPoint3 {
        if let Some(p) = self.beyond(s) {
            return p;
        }
        let (piece, u) = self.pieces.locate(s, JOINT_SNAP * self.length());
        piece.at(u)
    }

    /// Like [`Seam3::at`], but at a joint the piece that ends there (the left limit: the
    /// position and tangent are the same, the curvature may jump).
    pub fn at_left(&self, s: f64) -> SeamPoint3 {
        if let Some(p) = self.beyond(s) {
            return p;
        }
        let (piece, u) = self.pieces.locate_left(s, JOINT_SNAP * self.length());
        piece.at(u)
    }

    /// The point at s on the tangent line at the seam's nearer end (s < L / 2: the start's, s
    /// measured from it; else the end's, from L), curvature 0.
    pub fn tangent_line(&self, s: f64) -> SeamPoint3 {
        let length = self.length();
        let (end, u) = if s < 0.5 * length {
            (self.pieces.locate(0.0, 0.0), s)
        } else {
            (self.pieces.locate_left(length, 0.0), s - length)
        };
        let p = end.0.at(end.1);
        SeamPoint3::on_line(p.position, p.tangent, u)
    }

    fn beyond(&self, s: f64) -> Option<SeamPoint3> {
        // The rounding of s = v t at the seam's ends stays on the seam, as the certificate's.
        let tol = BEYOND_TOLERANCE * (1.0 + self.length());
        (self.continued && (s < -tol || s > self.length() + tol)).then(|| self.tangent_line(s))
    }

    /// The pieces as (start s, end s, radius): radius `None` on a line.
    pub fn pieces(&self) -> Vec<(f64, f64, Option<f64>)> {
        self.pieces.spans()
    }

    /// Each piece's plane (normal and turning rate), in order of travel.
    pub fn planes(&self) -> Vec<PiecePlane> {
        self.pieces
            .iter()
            .map(|(start, end, piece)| {
                let (normal, turn) = match *piece {
                    Piece::Line { .. } => (None, 0.0),
                    Piece::Arc { normal, turn, .. } => (Some(normal), turn),
                };
                PiecePlane {
                    start,
                    end,
                    normal,
                    turn,
                    tangent: piece.at(0.0).tangent,
                }
            })
            .collect()
    }

    /// True when the last point is the first.
    pub fn is_closed(&self) -> bool {
        let a = self.at(0.0).position;
        let b = self.at(self.length()).position;
        (a - b).norm() <= JOINT_GAP_TOLERANCE
    }
}
