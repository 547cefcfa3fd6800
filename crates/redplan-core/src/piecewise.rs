//! A path made of pieces laid end to end along its arc length: the planar path and the 3D seam
//! are both one, with their own kind of piece, and both give the same [`CurvePoint`].

use nalgebra::SVector;

use crate::error::{Error, Result};

/// Distance from a joint, as a fraction of the path length, within which an arc length counts as
/// at the joint (rounding of s = v t).
pub const JOINT_SNAP: f64 = 1e-12;

/// Smallest arc radius and shortest path (m), planar or spatial: 10 um, a hundred times the
/// certificate's 0.1 um path tolerance. Smaller geometry is too small to plan (the torques of its
/// curvature overflow).
pub const MIN_FEATURE: f64 = 1e-5;

/// Refuses an arc radius (already known to be a positive number) below [`MIN_FEATURE`], naming
/// `field`.
pub(crate) fn check_radius(field: &str, radius: f64) -> Result<()> {
    if radius < MIN_FEATURE {
        return Err(Error::invalid(
            field,
            format!("{radius:e}"),
            format!("too small to plan: an arc's radius must be at least {MIN_FEATURE:e} m"),
        ));
    }
    Ok(())
}

/// Refuses a path or seam of total length `length` shorter than [`MIN_FEATURE`] (or not finite),
/// naming `field`.
pub(crate) fn check_length(field: &str, length: f64) -> Result<()> {
    if !(length >= MIN_FEATURE && length.is_finite()) {
        return Err(Error::invalid(
            field,
            format!("a path of {length:e} m"),
            format!("too small to plan: the path must be at least {MIN_FEATURE:e} m long"),
        ));
    }
    Ok(())
}

/// A curve parametrised by arc length at one arc length s, in D dimensions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvePoint<const D: usize> {
    /// f(s) (m).
    pub position: SVector<f64, D>,
    /// f'(s), of unit length.
    pub tangent: SVector<f64, D>,
    /// f''(s) (1/m): normal to the tangent, towards the centre of curvature, of length 1/radius
    /// on arcs and 0 on lines.
    pub curvature: SVector<f64, D>,
}

impl<const D: usize> CurvePoint<D> {
    /// The point `u` along a line from `start` with unit `direction`.
    pub fn on_line(start: SVector<f64, D>, direction: SVector<f64, D>, u: f64) -> Self {
        CurvePoint {
            position: start + direction * u,
            tangent: direction,
            curvature: SVector::zeros(),
        }
    }

    /// The point of a circle round `center` of `radius` in the unit direction `radial` from the
    /// centre, travelling along the unit `tangent`.
    pub fn on_circle(
        center: SVector<f64, D>,
        radius: f64,
        radial: SVector<f64, D>,
        tangent: SVector<f64, D>,
    ) -> Self {
        CurvePoint {
            position: center + radial * radius,
            tangent,
            curvature: -radial / radius,
        }
    }
}

/// Sense of travel along a circle or a closed contour (about the plane's normal for a 3D seam).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    /// Counter-clockwise.
    #[default]
    Ccw,
    /// Clockwise.
    Cw,
}

impl Direction {
    /// +1 counter-clockwise, -1 clockwise.
    pub(crate) fn sign(self) -> f64 {
        match self {
            Direction::Ccw => 1.0,
            Direction::Cw => -1.0,
        }
    }
}

/// What a piece tells about its shape.
pub trait Piece {
    /// The radius of an arc, `None` on a line.
    fn radius(&self) -> Option<f64>;
}

/// Pieces with the arc length where each starts, plus the total length at the end.
#[derive(Debug, Clone, PartialEq)]
pub struct Piecewise<P> {
    pieces: Vec<P>,
    breaks: Vec<f64>,
}

impl<P: Piece> Piecewise<P> {
    /// The pieces in order of travel, each with its length.
    pub fn new(pieces: impl IntoIterator<Item = (P, f64)>) -> Self {
        let mut breaks = vec![0.0];
        let pieces = pieces
            .into_iter()
            .map(|(piece, length)| {
                breaks.push(breaks[breaks.len() - 1] + length);
                piece
            })
            .collect();
        Piecewise { pieces, breaks }
    }

    /// Pieces and their break points as they are (`breaks` one longer than `pieces`, from 0).
    pub fn from_parts(pieces: Vec<P>, breaks: Vec<f64>) -> Self {
        debug_assert_eq!(breaks.len(), pieces.len() + 1);
        Piecewise { pieces, breaks }
    }

    /// Total arc length L.
    pub fn length(&self) -> f64 {
        self.breaks[self.breaks.len() - 1]
    }

    /// Arc lengths where pieces meet, without 0 and L.
    pub fn joints(&self) -> &[f64] {
        &self.breaks[1..self.breaks.len() - 1]
    }

    /// The pieces in order of travel.
    pub fn pieces(&self) -> &[P] {
        &self.pieces
    }

    /// The arc length where each piece starts, plus L.
    pub fn breaks(&self) -> &[f64] {
        &self.breaks
    }

    /// The piece that holds arc length s (clamped to [0, L]) and the arc length into it; at a
    /// joint, or within `snap` before one, the piece that starts there. The last piece owns L.
    pub fn locate(&self, s: f64, snap: f64) -> (&P, f64) {
        let s = s.clamp(0.0, self.length());
        let k = match self.breaks[1..].iter().position(|&b| s < b - snap) {
            Some(k) => k,
            None => self.pieces.len() - 1,
        };
        (&self.pieces[k], s - self.breaks[k])
    }

    /// Like [`Piecewise::locate`], but at a joint, or within `snap` after one, the piece that
    /// ends there (the left limit).
    pub fn locate_left(&self, s: f64, snap: f64) -> (&P, f64) {
        let s = s.clamp(0.0, self.length());
        let k = match self.breaks[1..].iter().position(|&b| s <= b + snap) {
            Some(k) => k,
            None => self.pieces.len() - 1,
        };
        (&self.pieces[k], s - self.breaks[k])
    }

    /// The pieces as (start s, end s, radius): radius `None` on a line.
    pub fn spans(&self) -> Vec<(f64, f64, Option<f64>)> {
        self.pieces
            .iter()
            .enumerate()
            .map(|(k, piece)| (self.breaks[k], self.breaks[k + 1], piece.radius()))
            .collect()
    }

    /// Each piece with its start and end arc length.
    pub fn iter(&self) -> impl Iterator<Item = (f64, f64, &P)> {
        self.pieces
            .iter()
            .zip(self.breaks.windows(2))
            .map(|(piece, b)| (b[0], b[1], piece))
    }
}
