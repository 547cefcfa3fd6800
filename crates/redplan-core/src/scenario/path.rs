//! The path of a scenario as written: a planar path (circle, arc, line, chain, rounded
//! rectangle) for a planar arm, or a 3D seam for a spatial arm from URDF.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, finite, positive};
use crate::planar::path::{Direction, Path, Segment, rounded_rectangle};
use crate::spatial::SeamSpec3;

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
        seam: SeamSpec3,
    },
}

fn one() -> f64 {
    1.0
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
        let (lo, hi) = self.build(field)?.bounding_box();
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
            // One segment, placed as a segment.
            PathSpec::Arc { .. } | PathSpec::Line { .. } => match place_segment(&self.segments("path")?[0]) {
                Segment::Arc {
                    center,
                    radius,
                    start_angle,
                    sweep,
                } => PathSpec::Arc {
                    center,
                    radius,
                    start_angle,
                    sweep,
                },
                Segment::Line { start, end } => PathSpec::Line { start, end },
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

    /// Builds the planar path of the spec, refusing degenerate or disjoint geometry and a 3D
    /// seam. `field` names the spec in error messages.
    pub fn build(&self, field: &str) -> Result<Path> {
        let chain = matches!(self, PathSpec::Chain { .. });
        Path::from_segments(&self.segments(field)?, field, chain)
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

#[cfg(test)]
mod tests;
