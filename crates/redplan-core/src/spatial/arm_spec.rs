//! A spatial arm as a scenario names it (`[arm.urdf]`, docs/spatial.md "Scenarios"): the URDF
//! (a built-in model or a file), the chain in it, gravity, whether the URDF's joint speed limits
//! apply, and the seed configuration that picks the inverse-kinematics branch.

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::model::SpatialArm;
use super::urdf::{ChainSpec, Payload, ToolOffset};
use crate::error::{Error, Result, read_text_file};

/// The URDF models built into redplan, by the name `arm.urdf.model` takes, with their text: the
/// repository's `models/panda.urdf` and `models/ur5.urdf` (example-robot-data's, see
/// models/README.md), embedded so that a scenario naming them works from any directory.
pub const BUILTIN_MODELS: [(&str, &str); 2] = [
    ("panda", include_str!("../../../../models/panda.urdf")),
    ("ur5", include_str!("../../../../models/ur5.urdf")),
];

/// The `[arm.urdf]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UrdfArmSpec {
    /// A built-in model by name (see [`BUILTIN_MODELS`]); exactly one of `model` and `file`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    /// A URDF file: absolute, or relative to the scenario file (resolved when the scenario is
    /// read from a file).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// The link fixed in the world (its frame is the world frame).
    pub base_link: String,
    /// The link that carries the tool.
    pub tool_link: String,
    /// The tool frame (TCP) in the tool link's frame; identity when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tool_offset: Option<ToolOffset>,
    /// Positions (rad or m) of joints off the chain, by name; 0 for the others.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub locked: BTreeMap<String, f64>,
    /// A rigid payload at the tool (`[arm.urdf.payload]`: mass, com and inertia in the tool
    /// frame), part of the arm's dynamics in the planner, the certificate and the replay.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub payload: Option<Payload>,
    /// Gravity in the base frame (m/s^2); zero switches it off.
    #[serde(default)]
    pub gravity: [f64; 3],
    /// When true, the URDF's joint speed limits (`<limit velocity>`) bound |qd| too.
    #[serde(default)]
    pub velocity_limits: bool,
    /// A configuration (rad) near the seam's start with the tool as the task holds it: the
    /// branch the plan stays on. Empty (not given): the planner finds one (docs/spatial.md) and
    /// the plan's scenario records it.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub seed: Vec<f64>,
}

impl UrdfArmSpec {
    /// The chain part of the spec.
    pub fn chain(&self) -> ChainSpec {
        ChainSpec {
            base_link: self.base_link.clone(),
            tool_link: self.tool_link.clone(),
            tool_offset: self.tool_offset,
            locked: self.locked.clone(),
            payload: self.payload,
        }
    }

    /// Loads the arm (the built-in model or the file), refusing what the URDF loader refuses
    /// and a seed that does not have one finite angle per joint.
    pub fn load(&self) -> Result<SpatialArm> {
        if let Some(payload) = &self.payload {
            payload.validate("arm.urdf.payload")?;
        }
        let arm = match (&self.model, &self.file) {
            (Some(name), None) => {
                let text = BUILTIN_MODELS
                    .iter()
                    .find(|(n, _)| n == name)
                    .map(|(_, text)| *text)
                    .ok_or_else(|| {
                        Error::invalid(
                            "arm.urdf.model",
                            name,
                            format!(
                                "must be one of {} (or give arm.urdf.file)",
                                BUILTIN_MODELS.map(|(n, _)| n).join(", ")
                            ),
                        )
                    })?;
                SpatialArm::from_urdf_str(text, &format!("built-in model '{name}'"), &self.chain())
                    .map_err(|e| e.with_field_prefix("chain.", "arm.urdf."))?
            }
            (None, Some(file)) => SpatialArm::from_urdf_file(std::path::Path::new(file), &self.chain())
                .map_err(|e| file_field(e).with_field_prefix("chain.", "arm.urdf."))?,
            (Some(_), Some(_)) => {
                return Err(Error::invalid(
                    "arm.urdf.file",
                    self.file.as_deref().unwrap_or_default(),
                    "give either arm.urdf.model or arm.urdf.file, not both",
                ));
            }
            (None, None) => {
                return Err(Error::invalid(
                    "arm.urdf.model",
                    "(missing)",
                    "a spatial arm needs arm.urdf.model (a built-in model) or arm.urdf.file (a URDF file)",
                ));
            }
        };
        for (i, g) in self.gravity.iter().enumerate() {
            if !g.is_finite() {
                return Err(Error::invalid(
                    format!("arm.urdf.gravity[{i}]"),
                    g,
                    "must be a finite number",
                ));
            }
        }
        if !self.seed.is_empty() && self.seed.len() != arm.dof() {
            return Err(Error::invalid(
                "arm.urdf.seed",
                format!("{:?}", self.seed),
                format!("needs one angle per joint of the chain ({} joints)", arm.dof()),
            ));
        }
        if let Some((i, q)) = self.seed.iter().enumerate().find(|(_, q)| !q.is_finite()) {
            return Err(Error::invalid(
                format!("arm.urdf.seed[{i}]"),
                q,
                "must be a finite number",
            ));
        }
        Ok(arm)
    }

    /// The joints' limits as the planner and the certificate use them (+-effort; the speed limits
    /// when `velocity_limits`).
    pub fn joint_limits(&self) -> Result<Vec<crate::limits::JointLimits>> {
        Ok(self.load()?.joint_limits(self.velocity_limits))
    }

    /// The URDF as the rapier3d replay reads it (the same text the planner loaded).
    pub fn source(&self) -> Result<UrdfSource> {
        match (&self.model, &self.file) {
            (None, Some(file)) => Ok(UrdfSource::Path(file.into())),
            (Some(name), None) => BUILTIN_MODELS
                .iter()
                .find(|(n, _)| n == name)
                .map(|(n, text)| UrdfSource::Text {
                    text: (*text).to_string(),
                    name: format!("built-in model '{n}'"),
                })
                .ok_or_else(|| Error::invalid("arm.urdf.model", name, "is not a built-in model")),
            _ => Err(Error::invalid(
                "arm.urdf.model",
                format!("{:?} / {:?}", self.model, self.file),
                "give exactly one of arm.urdf.model and arm.urdf.file",
            )),
        }
    }

    /// Makes a relative `file` relative to `dir` (the scenario file's directory), so that the
    /// scenario works from any working directory and inside a plan file.
    pub fn resolve_file(&mut self, dir: &std::path::Path) {
        if let Some(file) = &self.file {
            let p = std::path::Path::new(file);
            if p.is_relative() {
                self.file = Some(dir.join(p).display().to_string());
            }
        }
    }
}

/// The angle (rad) of the rotation from `b` to `a`, robust near zero and pi (atan2 of the
/// rotation's sine and cosine, never NaN for rotation matrices).
pub fn rotation_angle_between(a: &nalgebra::Rotation3<f64>, b: &nalgebra::Rotation3<f64>) -> f64 {
    let e = a.matrix() * b.matrix().transpose();
    let sine = nalgebra::Vector3::new(
        e[(2, 1)] - e[(1, 2)],
        e[(0, 2)] - e[(2, 0)],
        e[(1, 0)] - e[(0, 1)],
    )
    .norm()
        / 2.0;
    let cosine = (e.trace() - 1.0) / 2.0;
    sine.atan2(cosine)
}

/// A URDF file that cannot be read, as the error of the field that names it.
fn file_field(error: Error) -> Error {
    match error {
        Error::Io { path, message } => Error::invalid(
            "arm.urdf.file",
            path,
            format!(
                "cannot be read (a relative path is taken from the scenario file's directory): {message}"
            ),
        ),
        other => other,
    }
}

/// Where the URDF comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum UrdfSource {
    /// A file.
    Path(PathBuf),
    /// URDF text; `name` names it in errors.
    Text {
        /// The URDF.
        text: String,
        /// What errors call it.
        name: String,
    },
}

impl UrdfSource {
    /// The URDF text and the name errors call it by.
    pub fn load(&self) -> Result<(String, String)> {
        match self {
            UrdfSource::Path(path) => Ok((
                read_text_file(path).map_err(file_field)?,
                path.display().to_string(),
            )),
            UrdfSource::Text { text, name } => Ok((text.clone(), name.clone())),
        }
    }
}
