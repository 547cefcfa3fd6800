//! The tool axis along a seam: a fixed direction, or the normal of the seam's plane leaned by a
//! travel (push/drag) angle and a work angle (docs/spatial.md, "The tool axis").
//!
//! With n the unit normal of the seam's plane (the tool is on the +n side and points into the
//! plane), t(s) the seam's unit tangent and b(s) = n x t(s) (in the plane, to the left of travel
//! seen from the tool's side), the tool axis is
//!
//!   d(s) = sin(tilt) t(s) + cos(tilt) sin(work) b(s) - cos(tilt) cos(work) n
//!
//! tilt > 0 leans the axis toward the travel direction (a push or forehand angle: the tool
//! points ahead of the tool point), tilt < 0 away from it (drag); work > 0 leans it to the left
//! of travel. tilt = work = 0 is d = -n. In the plane the tangent turns about n by the angle
//! theta(s) (theta' = +-1/r on an arc, 0 on a line), so d(s) = Rot(n, theta(s)) d(0) and
//!
//!   d' = theta' n x d,   d'' = theta'^2 n x (n x d)   (theta'' = 0 inside a piece).
//!
//! The frame the roll about the axis is measured from is R(s) = Rot(n, theta) R0 Rz(theta), R0
//! the fixed-axis frame of d(0) ([`axis_frame`]): it follows the tangent about n and turns back
//! about its own axis by the same angle, so it is constant when the axis is (tilt = work = 0),
//! smooth, and closes after a full circle. Its angular velocity per unit arc length is
//! omega = theta' (n + d) and omega' = theta' d'.

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};
use serde::de::{self, SeqAccess, Unexpected, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::seam::Seam3;
use crate::error::{Error, Result};

/// How far two normals may be from parallel, a line from the plane, or the turning rates of two
/// pieces apart (rad, rad/m).
pub const PLANE_TOLERANCE: f64 = 1e-9;

/// The tool axis as a scenario gives it: `axis = [x, y, z]` (a fixed unit direction in the base
/// frame) or `axis = "seam_normal"` (the normal of the seam's plane, with `tilt`, `work_angle`
/// and `plane_normal` beside it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AxisSpec {
    /// A fixed unit direction (base frame).
    Fixed([f64; 3]),
    /// Into the seam's plane along its normal, leaned by the tilt and work angles.
    SeamNormal,
}

impl Serialize for AxisSpec {
    fn serialize<S: Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            AxisSpec::Fixed(v) => v.serialize(serializer),
            AxisSpec::SeamNormal => serializer.serialize_str("seam_normal"),
        }
    }
}

impl<'de> Deserialize<'de> for AxisSpec {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> std::result::Result<Self, D::Error> {
        struct AxisVisitor;
        impl<'de> Visitor<'de> for AxisVisitor {
            type Value = AxisSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("task.axis to be a unit vector [x, y, z] or \"seam_normal\"")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> std::result::Result<AxisSpec, E> {
                if v == "seam_normal" {
                    Ok(AxisSpec::SeamNormal)
                } else {
                    Err(E::invalid_value(Unexpected::Str(v), &self))
                }
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> std::result::Result<AxisSpec, A::Error> {
                let mut out = [0.0; 3];
                for (i, x) in out.iter_mut().enumerate() {
                    *x = seq
                        .next_element::<f64>()?
                        .ok_or_else(|| de::Error::invalid_length(i, &self))?;
                }
                if seq.next_element::<f64>()?.is_some() {
                    return Err(de::Error::invalid_length(4, &self));
                }
                Ok(AxisSpec::Fixed(out))
            }
        }
        deserializer.deserialize_any(AxisVisitor)
    }
}

/// Everything a task says about its tool axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToolAxisSpec {
    /// Fixed, or the seam's normal.
    pub axis: AxisSpec,
    /// Travel angle (rad): + leans the axis toward the travel direction (push), - away (drag).
    pub tilt: f64,
    /// Work angle (rad): a rotation about the tangent, + leans the axis to the left of travel.
    pub work_angle: f64,
    /// The unit normal of the seam's plane, pointing to the side the tool is on: required when
    /// the seam has no arc, else optional (+- the arcs' normal; default the first arc's).
    pub plane_normal: Option<[f64; 3]>,
}

impl ToolAxisSpec {
    /// A fixed direction.
    pub fn fixed(axis: [f64; 3]) -> Self {
        ToolAxisSpec {
            axis: AxisSpec::Fixed(axis),
            tilt: 0.0,
            work_angle: 0.0,
            plane_normal: None,
        }
    }
}

/// The tool axis and its roll reference at one arc length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisAt {
    /// d(s), unit.
    pub axis: Vector3<f64>,
    /// d'(s) (1/m).
    pub axis_rate: Vector3<f64>,
    /// d''(s) (1/m^2).
    pub axis_accel: Vector3<f64>,
    /// R(s): the frame rolls are measured from; its z column is d(s).
    pub frame: Rotation3<f64>,
    /// Angular velocity of R per unit arc length (rad/m), base frame.
    pub omega: Vector3<f64>,
    /// Its derivative along s (rad/m^2).
    pub omega_rate: Vector3<f64>,
}

#[derive(Debug, Clone, PartialEq)]
struct Turning {
    normal: Unit<Vector3<f64>>,
    /// d(0).
    d0: Vector3<f64>,
    /// Per piece: start s, theta at the start, theta' (rad/m).
    pieces: Vec<(f64, f64, f64)>,
    length: f64,
}

/// The tool axis d(s) along a seam and the frame R(s) its roll is measured from.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisField {
    /// R(0).
    r0: Rotation3<f64>,
    /// `None` when the axis is constant (then R(s) = R0).
    turning: Option<Turning>,
}

/// `v` as a unit vector: finite, of length 1 within 1e-9 (then normalised); `field` names it.
pub(crate) fn unit_field(field: &str, v: [f64; 3]) -> Result<Unit<Vector3<f64>>> {
    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
        return Err(Error::invalid(field, x, "must be finite numbers"));
    }
    let x = Vector3::from(v);
    let norm = x.norm();
    if (norm - 1.0).abs() > 1e-9 {
        return Err(Error::invalid(
            field,
            format!("{v:?}"),
            format!("must be a unit vector (its length is {norm:.12})"),
        ));
    }
    Ok(Unit::new_normalize(x))
}

fn angle_field(field: &str, a: f64) -> Result<()> {
    if !a.is_finite() || a.abs() >= std::f64::consts::FRAC_PI_2 {
        return Err(Error::invalid(
            field,
            a,
            "must be a finite angle in (-pi/2, pi/2) rad (the tool axis must point into the seam's plane)",
        ));
    }
    Ok(())
}

impl AxisField {
    /// A constant axis: the z column of `frame`, rolls measured from `frame`.
    pub fn constant(frame: Rotation3<f64>) -> Self {
        AxisField {
            r0: frame,
            turning: None,
        }
    }

    /// A fixed unit direction (base frame), rolls measured from [`axis_frame`]; `field` names it
    /// in errors.
    pub fn fixed(axis: [f64; 3], field: &str) -> Result<Self> {
        Ok(AxisField::constant(axis_frame(axis, field)?))
    }

    /// The axis a task specifies on `seam`. Errors name the task's fields (`task.axis`,
    /// `task.tilt`, `task.work_angle`, `task.plane_normal`): angles in (-pi/2, pi/2), the
    /// angles or a plane normal given with a fixed axis, a seam without an arc and no plane
    /// normal, pieces in different planes (the axis would jump: an unbounded joint
    /// acceleration), and, when the axis leans (tilt or work angle not 0), a curvature that
    /// jumps where pieces meet (the axis's turning rate, so the joint velocities, would jump).
    pub fn new(spec: &ToolAxisSpec, seam: &Seam3) -> Result<Self> {
        if let AxisSpec::Fixed(axis) = spec.axis {
            for (name, value) in [("task.tilt", spec.tilt), ("task.work_angle", spec.work_angle)] {
                if value != 0.0 {
                    return Err(Error::invalid(
                        name,
                        value,
                        "leans a tool axis taken from the seam: it needs axis = \"seam_normal\" (a fixed axis is given as the direction itself)",
                    ));
                }
            }
            if let Some(n) = spec.plane_normal {
                return Err(Error::invalid(
                    "task.plane_normal",
                    format!("{n:?}"),
                    "is the seam plane's normal for axis = \"seam_normal\"; a fixed axis does not use it",
                ));
            }
            return AxisField::fixed(axis, "task.axis");
        }
        angle_field("task.tilt", spec.tilt)?;
        angle_field("task.work_angle", spec.work_angle)?;
        let planes = seam.planes();
        let normal = match spec.plane_normal {
            Some(n) => unit_field("task.plane_normal", n)?,
            None => match planes.iter().find_map(|p| p.normal) {
                Some(n) => Unit::new_normalize(n),
                None => {
                    return Err(Error::invalid(
                        "task.plane_normal",
                        "(missing)",
                        "the seam has no arc, so its plane is not defined: give the plane's unit normal, pointing to the side the tool is on (axis = \"seam_normal\" points the tool along -plane_normal)",
                    ));
                }
            },
        };
        let n = normal.into_inner();
        let leans = spec.tilt != 0.0 || spec.work_angle != 0.0;
        let mut pieces: Vec<(f64, f64, f64)> = Vec::with_capacity(planes.len());
        let mut theta = 0.0;
        for (k, p) in planes.iter().enumerate() {
            let rate = match p.normal {
                Some(m) => {
                    let off = m.cross(&n).norm();
                    if off > PLANE_TOLERANCE {
                        return Err(Error::invalid(
                            "task.axis",
                            "seam_normal",
                            format!(
                                "piece {k} of the seam (from s = {:.6} m) is an arc in another plane (its normal is {:.3e} rad off the plane normal {:?}): the tool axis would jump where the plane changes, an unbounded joint acceleration; keep the seam in one plane or give a fixed axis",
                                p.start,
                                off.asin(),
                                [n.x, n.y, n.z]
                            ),
                        ));
                    }
                    p.turn * m.dot(&n).signum()
                }
                None => {
                    let off = p.tangent.dot(&n);
                    if off.abs() > PLANE_TOLERANCE {
                        let name = if spec.plane_normal.is_some() {
                            "task.plane_normal"
                        } else {
                            "task.axis"
                        };
                        return Err(Error::invalid(
                            name,
                            format!("{:?}", [n.x, n.y, n.z]),
                            format!(
                                "line piece {k} of the seam (from s = {:.6} m) is not in the plane of this normal (its direction's dot product with it is {off:.3e})",
                                p.start
                            ),
                        ));
                    }
                    0.0
                }
            };
            if let Some(&(_, _, prev)) = pieces.last()
                && leans
                && (rate - prev).abs() > PLANE_TOLERANCE
            {
                return Err(Error::invalid(
                    if spec.tilt != 0.0 {
                        "task.tilt"
                    } else {
                        "task.work_angle"
                    },
                    if spec.tilt != 0.0 {
                        spec.tilt
                    } else {
                        spec.work_angle
                    },
                    format!(
                        "the seam's curvature jumps at s = {:.6} m (the tangent's turning rate from {prev:.6} to {rate:.6} rad/m): a leaning tool axis turns with the tangent, so its angular velocity and the joint velocities would jump there, an unbounded acceleration; lean the axis only on a seam of constant curvature (one arc, a circle or a line), or set tilt = work_angle = 0",
                        p.start
                    ),
                ));
            }
            pieces.push((p.start, theta, rate));
            theta += rate * (p.end - p.start);
        }
        let t0 = planes.first().map_or(Vector3::x(), |p| p.tangent);
        let (st, ct) = spec.tilt.sin_cos();
        let (sw, cw) = spec.work_angle.sin_cos();
        // + 0.0 turns -0.0 into 0.0, so that tilt = 0 gives exactly the frame of the fixed -n.
        let d0 = (t0 * st + n.cross(&t0) * (ct * sw) - n * (ct * cw)).map(|x| x + 0.0);
        let d0 = d0 / d0.norm();
        let r0 = axis_frame([d0.x, d0.y, d0.z], "task.axis")?;
        let constant = !leans || pieces.iter().all(|&(_, _, rate)| rate == 0.0);
        Ok(AxisField {
            r0,
            turning: (!constant).then(|| Turning {
                normal,
                d0: r0 * Vector3::z(),
                pieces,
                length: seam.length(),
            }),
        })
    }

    /// True when d(s) and R(s) do not depend on s.
    pub fn is_constant(&self) -> bool {
        self.turning.is_none()
    }

    /// R(0).
    pub fn reference(&self) -> &Rotation3<f64> {
        &self.r0
    }

    /// R(s).
    pub fn frame(&self, s: f64) -> Rotation3<f64> {
        match &self.turning {
            None => self.r0,
            Some(turning) => {
                let (theta, _) = turning.theta(s);
                Rotation3::from_axis_angle(&turning.normal, theta)
                    * self.r0
                    * Rotation3::from_axis_angle(&Vector3::z_axis(), theta)
            }
        }
    }

    /// d(s), R(s) and their rates at arc length s (clamped to the seam; at a joint the later
    /// piece).
    pub fn at(&self, s: f64) -> AxisAt {
        let zero = Vector3::zeros();
        match &self.turning {
            None => AxisAt {
                axis: self.r0 * Vector3::z(),
                axis_rate: zero,
                axis_accel: zero,
                frame: self.r0,
                omega: zero,
                omega_rate: zero,
            },
            Some(turning) => {
                let (theta, rate) = turning.theta(s);
                let n = turning.normal.into_inner();
                let turn = Rotation3::from_axis_angle(&turning.normal, theta);
                let d = turn * turning.d0;
                let axis_rate = n.cross(&d) * rate;
                AxisAt {
                    axis: d,
                    axis_rate,
                    axis_accel: n.cross(&n.cross(&d)) * (rate * rate),
                    frame: turn * self.r0 * Rotation3::from_axis_angle(&Vector3::z_axis(), theta),
                    omega: (n + d) * rate,
                    omega_rate: axis_rate * rate,
                }
            }
        }
    }
}

impl Turning {
    /// theta(s) and theta'(s).
    fn theta(&self, s: f64) -> (f64, f64) {
        let s = s.clamp(0.0, self.length);
        let k = self
            .pieces
            .partition_point(|&(start, _, _)| start <= s)
            .saturating_sub(1);
        let (start, theta, rate) = self.pieces[k];
        (theta + rate * (s - start), rate)
    }
}

/// A frame R0 whose z column is the unit vector `axis` (base frame) and whose x column is the
/// base x axis (or y when `axis` is nearly along x) made perpendicular to it: the reference for
/// rolls about a tool axis. `field` names the axis in errors.
pub fn axis_frame(axis: [f64; 3], field: &str) -> Result<Rotation3<f64>> {
    let d = unit_field(field, axis)?.into_inner();
    let pick = if d.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = (pick - d * pick.dot(&d)).normalize();
    let e2 = d.cross(&e1);
    Ok(Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[
        e1, e2, d,
    ])))
}
