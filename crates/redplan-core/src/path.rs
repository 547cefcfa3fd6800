//! Hand paths parametrised by arc length s in [0, L]: f(s), the unit tangent f'(s) and the
//! curvature vector f''(s).

use std::f64::consts::PI;

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::arm::{finite, positive};
use crate::error::{Error, Result};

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

/// A path ready to evaluate: pieces with their cumulative arc lengths.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    pieces: Vec<Piece>,
    /// Arc length at the start of each piece, plus the total length at the end.
    breaks: Vec<f64>,
}

/// Largest gap (m) between the end of one chain segment and the start of the next.
const JOIN_TOLERANCE: f64 = 1e-9;
/// Largest angle (rad) between the tangents of two joined segments.
const TANGENT_TOLERANCE: f64 = 1e-6;

impl Path {
    /// Builds the path of a spec, refusing degenerate or disjoint geometry. `field` names the spec
    /// in error messages.
    pub fn from_spec(spec: &PathSpec, field: &str) -> Result<Path> {
        let segments = spec.segments(field)?;
        let mut pieces = Vec::with_capacity(segments.len());
        let mut breaks = vec![0.0];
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
            pieces.push(piece);
            breaks.push(breaks[breaks.len() - 1] + length);
        }
        Ok(Path { pieces, breaks })
    }

    /// Total arc length L.
    pub fn length(&self) -> f64 {
        self.breaks[self.breaks.len() - 1]
    }

    /// f, f', f'' at arc length s (clamped to [0, L]); at a joint, those of the piece that
    /// starts there.
    pub fn at(&self, s: f64) -> PathPoint {
        let s = s.clamp(0.0, self.length());
        // The piece whose interval holds s; the last piece owns the end point.
        let k = match self.breaks[1..].iter().position(|&b| s < b) {
            Some(k) => k,
            None => self.pieces.len() - 1,
        };
        self.pieces[k].at(s - self.breaks[k])
    }

    /// Like [`Path::at`], but at a joint those of the piece that ends there (the left limit,
    /// where the curvature jumps).
    pub fn at_left(&self, s: f64) -> PathPoint {
        let s = s.clamp(0.0, self.length());
        let k = match self.breaks[1..].iter().position(|&b| s <= b) {
            Some(k) => k,
            None => self.pieces.len() - 1,
        };
        self.pieces[k].at(s - self.breaks[k])
    }

    /// Arc lengths where the curvature may jump (the joints of a chain), without 0 and L.
    pub fn joints(&self) -> &[f64] {
        &self.breaks[1..self.breaks.len() - 1]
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

    fn segments(&self, field: &str) -> Result<Vec<Segment>> {
        Ok(match self {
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
                if length <= 1e-12 {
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
    Ok(match direction {
        Direction::Ccw => ccw,
        Direction::Cw => ccw
            .into_iter()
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
