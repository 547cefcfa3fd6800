//! What the task prescribes along the path; the joints left over are the redundancy.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// What the task prescribes along the path; the joints left over are the redundancy.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TaskSpec {
    /// The hand point follows the path (dimension 2); the hand's angle is free.
    #[default]
    Position,
    /// The hand point follows the path and the hand (the last link) keeps an angle (dimension
    /// 3): a nozzle that must keep its angle to the seam.
    PositionAndAngle {
        /// The angle (rad) of the last link relative to `relative_to`.
        angle: f64,
        /// What the angle is measured from.
        #[serde(default)]
        relative_to: AngleReference,
    },
    /// A spatial 6-axis arm (`[arm.urdf]`): the tool point on the 3D seam and the tool axis
    /// (the tool frame's z axis) along a fixed direction or the seam plane's normal leaned by a
    /// travel and a work angle (dimension 5); the roll about the tool axis is free and is eta
    /// (docs/spatial.md).
    ToolAxis {
        /// The tool axis: a unit direction `[x, y, z]` in the base frame, or `"seam_normal"`.
        axis: crate::spatial::AxisSpec,
        /// With `"seam_normal"`: the travel angle (rad), + toward the travel direction (push),
        /// - away from it (drag).
        #[serde(default, skip_serializing_if = "is_zero")]
        tilt: f64,
        /// With `"seam_normal"`: the work angle (rad) about the tangent, + to the left of
        /// travel seen from the tool's side.
        #[serde(default, skip_serializing_if = "is_zero")]
        work_angle: f64,
        /// With `"seam_normal"`: the unit normal of the seam's plane, pointing to the side the
        /// tool is on (required on a seam without an arc).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        plane_normal: Option<[f64; 3]>,
    },
    /// A spatial 7-axis arm (`[arm.urdf]`): the tool point on the 3D seam and the tool frame at
    /// a given orientation (dimension 6): the tool axis as for `ToolAxis`, turned by `roll`
    /// about it from the reference frame of docs/spatial.md; eta is the angle of joint
    /// `eta_joint`.
    FullPose {
        /// The tool axis (the tool frame's z axis): `[x, y, z]` or `"seam_normal"`.
        axis: crate::spatial::AxisSpec,
        /// As for `ToolAxis`.
        #[serde(default, skip_serializing_if = "is_zero")]
        tilt: f64,
        /// As for `ToolAxis`.
        #[serde(default, skip_serializing_if = "is_zero")]
        work_angle: f64,
        /// As for `ToolAxis`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        plane_normal: Option<[f64; 3]>,
        /// Roll of the tool frame about its axis (rad).
        #[serde(default)]
        roll: f64,
        /// The joint (counted from 1 at the base) whose angle is the redundancy eta.
        #[serde(deserialize_with = "joint_number")]
        eta_joint: usize,
    },
}

/// What a held hand angle is measured from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum AngleReference {
    /// The path's tangent direction at the hand (the angle turns with the seam).
    #[default]
    Tangent,
    /// The world's x axis (a constant angle).
    World,
}

/// `task.eta_joint` as written: a whole number. Read here rather than by serde's `usize`, whose
/// error inside the tagged `[task]` table names the table, not the field.
fn joint_number<'de, D: serde::Deserializer<'de>>(deserializer: D) -> std::result::Result<usize, D::Error> {
    struct Visitor;
    impl serde::de::Visitor<'_> for Visitor {
        type Value = usize;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a joint number")
        }
        fn visit_u64<E: serde::de::Error>(self, v: u64) -> std::result::Result<usize, E> {
            usize::try_from(v).map_err(|_| refuse(v))
        }
        fn visit_i64<E: serde::de::Error>(self, v: i64) -> std::result::Result<usize, E> {
            usize::try_from(v).map_err(|_| refuse(v))
        }
        fn visit_f64<E: serde::de::Error>(self, v: f64) -> std::result::Result<usize, E> {
            Err(refuse(v))
        }
    }
    fn refuse<E: serde::de::Error>(v: impl ToString) -> E {
        E::custom(Error::invalid(
            "task.eta_joint",
            v,
            "must be a whole joint number, counted from 1 at the base",
        ))
    }
    deserializer.deserialize_any(Visitor)
}

/// The error for a `task.eta_joint` (counted from 1) that names no joint of `arm`.
pub(crate) fn eta_joint_out_of_range(joint: usize, arm: &crate::spatial::SpatialArm) -> Error {
    let names = arm.joint_names();
    let range = match (names.first(), names.last()) {
        (Some(first), Some(last)) => format!(" ('{first}' to '{last}')"),
        _ => String::new(),
    };
    Error::invalid(
        "task.eta_joint",
        joint,
        format!(
            "must name one of the arm's {} joints, counted from 1 at the base: 1 to {}{range}",
            arm.dof(),
            arm.dof()
        ),
    )
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

impl TaskSpec {
    /// A 6-axis tool-axis task with a fixed unit axis (base frame).
    pub fn tool_axis(axis: [f64; 3]) -> Self {
        TaskSpec::ToolAxis {
            axis: crate::spatial::AxisSpec::Fixed(axis),
            tilt: 0.0,
            work_angle: 0.0,
            plane_normal: None,
        }
    }

    /// What a spatial task says about its tool axis; `None` for a planar task.
    pub fn axis_spec(&self) -> Option<crate::spatial::ToolAxisSpec> {
        match *self {
            TaskSpec::ToolAxis {
                axis,
                tilt,
                work_angle,
                plane_normal,
            }
            | TaskSpec::FullPose {
                axis,
                tilt,
                work_angle,
                plane_normal,
                ..
            } => Some(crate::spatial::ToolAxisSpec {
                axis,
                tilt,
                work_angle,
                plane_normal,
            }),
            TaskSpec::Position | TaskSpec::PositionAndAngle { .. } => None,
        }
    }

    /// The tool axis of a spatial task along `seam` ([`crate::spatial::AxisField::new`]).
    pub fn axis_field(&self, seam: &crate::spatial::Seam3) -> Result<crate::spatial::AxisField> {
        match self.axis_spec() {
            Some(spec) => crate::spatial::AxisField::new(&spec, seam),
            None => Err(Error::invalid(
                "task.kind",
                self.name(),
                "a spatial arm holds kind = \"tool_axis\" or \"full_pose\"",
            )),
        }
    }

    /// How many coordinates the task prescribes (2 or 3).
    pub fn dimension(&self) -> usize {
        match self {
            TaskSpec::Position => 2,
            TaskSpec::PositionAndAngle { .. } => 3,
            TaskSpec::ToolAxis { .. } => 5,
            TaskSpec::FullPose { .. } => 6,
        }
    }

    /// The name used in files and messages.
    pub fn name(&self) -> &'static str {
        match self {
            TaskSpec::Position => "position",
            TaskSpec::PositionAndAngle { .. } => "position_and_angle",
            TaskSpec::ToolAxis { .. } => "tool_axis",
            TaskSpec::FullPose { .. } => "full_pose",
        }
    }
}
