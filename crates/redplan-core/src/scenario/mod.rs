//! Scenarios: the arm, its path and the planner settings, as read from TOML or JSON.

use serde::{Deserialize, Serialize};

pub mod arm;
pub mod budget;
pub mod collision;
mod examples;
pub mod path;
pub mod run;
pub mod settings;
pub mod task;

use crate::error::finite;
use crate::error::{Error, Result};
use crate::planar::arm::Arm;
pub use arm::ArmSpec;
pub use budget::BudgetSettings;
pub use collision::{CollisionSpec, ObstacleSpec, ShapeKind};
pub use path::PathSpec;
pub use run::{Ends, RunSpec};
pub use settings::{
    BaselineSettings, CertificateSettings, ElbowChoice, GlobalSettings, PaperSettings, PlannerKind,
    PlannerSettings, Propagation, orientation_grid,
};
pub use task::{AngleReference, TaskSpec};

use crate::planar::path::Path;

/// Everything a plan depends on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// A free-text name shown in outputs.
    #[serde(default = "default_name")]
    pub name: String,
    /// The arm.
    pub arm: ArmSpec,
    /// The hand path.
    pub path: PathSpec,
    /// What the arm must do on the path: hold its hand point on it (the default), or the hand
    /// point and the hand's angle.
    #[serde(default)]
    pub task: TaskSpec,
    /// Planner settings; every field has a default.
    #[serde(default)]
    pub planner: PlannerSettings,
    /// How the motion starts and ends: the seam alone (the default), or from rest to rest with a
    /// run-in and a run-out.
    #[serde(default, skip_serializing_if = "RunSpec::is_default")]
    pub run: RunSpec,
    /// Obstacles and the clearance every planner keeps from them and between the arm's links;
    /// none by default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub collision: Option<CollisionSpec>,
}

fn default_name() -> String {
    "unnamed".to_string()
}

impl Scenario {
    /// The embedded default: the paper's Table I arm in a horizontal plane and its 5 mm circle.
    pub fn paper() -> Self {
        Scenario {
            name: "paper: Table I arm, 5 mm circle at (0.25, 0) m".to_string(),
            arm: ArmSpec::Planar(Arm::paper()),
            path: PathSpec::paper_circle(),
            task: TaskSpec::Position,
            planner: PlannerSettings::default(),
            run: RunSpec::default(),
            collision: None,
        }
    }

    /// The planar arm; an error saying that `what` needs one for a spatial arm.
    pub fn planar_arm(&self, what: &str) -> Result<&Arm> {
        self.arm.planar().ok_or_else(|| Error::Unsupported {
            what: format!("{what} of a spatial (URDF) arm: it is implemented for planar arms"),
        })
    }

    /// True for a spatial arm from URDF.
    pub fn is_spatial(&self) -> bool {
        self.arm.urdf().is_some()
    }

    /// The 3D seam of a spatial scenario, built and checked; continued along its tangent lines
    /// beyond its ends for a motion from rest to rest (the run-in and run-out).
    pub fn build_seam(&self) -> Result<crate::spatial::Seam3> {
        match &self.path {
            PathSpec::Spatial { seam } => {
                let seam = crate::spatial::Seam3::from_spec(seam, "path.seam")?;
                Ok(if self.run.at_rest() {
                    seam.continued()
                } else {
                    seam
                })
            }
            _ => Err(Error::invalid(
                "path.kind",
                "a planar path",
                "a spatial arm (arm.urdf) follows a 3D seam: kind = \"spatial\" with a [path.seam] table",
            )),
        }
    }

    /// Parses TOML and validates.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Self> {
        let mut scenario: Scenario = toml::from_str(text).map_err(|e| Error::Parse {
            source_name: source_name.to_string(),
            message: e.to_string(),
        })?;
        scenario.take_arm_defaults_toml(text);
        scenario.validate()?;
        Ok(scenario)
    }

    /// Parses JSON and validates.
    pub fn from_json_str(text: &str, source_name: &str) -> Result<Self> {
        let mut scenario: Scenario = parse_json(text, source_name)?;
        scenario.take_arm_defaults_json(text);
        scenario.validate()?;
        Ok(scenario)
    }

    /// The planner settings a URDF arm's scenario does not write take the defaults of a URDF
    /// arm on its seam ([`PlannerSettings::spatial_budgets`]) instead of the planar ones;
    /// `written` is the scenario document as parsed (JSON values), before any default. A
    /// planar scenario, or a seam that does not build (validation names it), is left as it is.
    pub fn take_arm_defaults(&mut self, written: &serde_json::Value) {
        if !self.is_spatial() {
            return;
        }
        let Ok(seam) = self.build_seam() else {
            return;
        };
        let mut defaults = PlannerSettings::default();
        defaults.spatial_budgets(seam.length());
        self.planner.take_unwritten(&defaults, written);
    }

    fn take_arm_defaults_toml(&mut self, text: &str) {
        if self.is_spatial()
            && let Ok(doc) = toml::from_str::<toml::Value>(text)
            && let Ok(written) = serde_json::to_value(doc)
        {
            self.take_arm_defaults(&written);
        }
    }

    fn take_arm_defaults_json(&mut self, text: &str) {
        if self.is_spatial()
            && let Ok(written) = serde_json::from_str::<serde_json::Value>(text)
        {
            self.take_arm_defaults(&written);
        }
    }

    /// Reads a `.json` file as JSON and anything else as TOML.
    pub fn from_file(path: impl AsRef<std::path::Path>) -> Result<Self> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let text = crate::error::read_text_file(path)?;
        let json = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json"));
        let mut scenario: Scenario = if json {
            parse_json(&text, &name)?
        } else {
            toml::from_str(&text).map_err(|e| Error::Parse {
                source_name: name.clone(),
                message: e.to_string(),
            })?
        };
        if json {
            scenario.take_arm_defaults_json(&text);
        } else {
            scenario.take_arm_defaults_toml(&text);
        }
        // A URDF file named relative to the scenario is found from any working directory.
        if let Some(urdf) = scenario.arm.urdf_mut() {
            urdf.resolve_file(path.parent().unwrap_or(std::path::Path::new(".")));
        }
        if let Some(collision) = &mut scenario.collision {
            collision.resolve_files(path.parent().unwrap_or(std::path::Path::new(".")));
        }
        scenario.validate()?;
        Ok(scenario)
    }

    /// TOML text of the scenario.
    pub fn to_toml_string(&self) -> String {
        // Serialising plain data with finite numbers cannot fail.
        toml::to_string_pretty(self).unwrap_or_else(|e| format!("# cannot serialise: {e}\n"))
    }

    /// JSON text of the scenario.
    pub fn to_json_string(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }

    /// The arc length of the path (planar) or seam (spatial), built and checked.
    pub fn path_length(&self) -> Result<f64> {
        if self.is_spatial() {
            Ok(self.build_seam()?.length())
        } else {
            Ok(self.build_path()?.length())
        }
    }

    /// The path, built and checked.
    pub fn build_path(&self) -> Result<Path> {
        self.path.build("path")
    }

    /// Checks every field, the path's geometry and that the arm reaches every point of the path.
    pub fn validate(&self) -> Result<()> {
        let arm = match &self.arm {
            ArmSpec::Urdf(urdf) => return self.validate_spatial(urdf),
            ArmSpec::Planar(arm) => arm,
        };
        if let TaskSpec::ToolAxis { .. } | TaskSpec::FullPose { .. } = self.task {
            return Err(Error::invalid(
                "task.kind",
                self.task.name(),
                "is a task of a spatial arm from URDF ([arm.urdf]); a planar arm holds position or position_and_angle",
            ));
        }
        arm.validate("arm")?;
        if let Some(collision) = &self.collision {
            collision.validate(2, &crate::scenario::collision::planar_link_names(arm.dof()))?;
        }
        if let TaskSpec::PositionAndAngle { angle, .. } = self.task {
            finite("task.angle", angle)?;
        }
        let path = self.build_path()?;
        check_reach(arm, &path)?;
        if self.planner.periodic && !path.is_closed() {
            return Err(Error::invalid(
                "planner.periodic",
                true,
                "a periodic motion needs a closed path (its end must meet its start with the same tangent)",
            ));
        }
        self.planner.validate()?;
        self.run.validate(self.planner.periodic)?;
        self.run.validate_configurations(&arm.joint_limits())?;
        crate::scenario::budget::check_all(self, path.length())
    }
}

impl Scenario {
    /// [`Scenario::validate`] for a spatial arm: the URDF loads with the seed, the path is a 3D
    /// seam, the task is one a spatial arm has. Whether the arm reaches the seam is answered
    /// where the task is built (`task::prepare`), by continuation from the seed.
    fn validate_spatial(&self, urdf: &crate::spatial::UrdfArmSpec) -> Result<()> {
        if self.planner.model_error.is_some() {
            return Err(Error::invalid(
                "planner.model_error",
                "a spatial arm",
                "robust planning against model error is implemented for planar arms only; remove [planner.model_error] (planner.torque_margin works for spatial arms)",
            ));
        }
        let arm = urdf.load()?;
        if let Some(collision) = &self.collision {
            // The base link and the links lumped onto a body carry shapes too.
            let mut links = vec![arm.base_link().to_string()];
            links.extend(arm.joints().iter().map(|j| j.child_link.clone()));
            for e in arm.collision_source().bodies.iter().flatten() {
                if !links.contains(&e.link) {
                    links.push(e.link.clone());
                }
            }
            collision.validate(3, &links)?;
        }
        let seam = self.build_seam()?;
        check_seam_reach(&arm, &seam)?;
        if let Some(crate::spatial::ToolAxisSpec {
            axis: crate::spatial::AxisSpec::Fixed(axis),
            ..
        }) = self.task.axis_spec()
        {
            for (i, a) in axis.iter().enumerate() {
                finite(&format!("task.axis[{i}]"), *a)?;
            }
        }
        match self.task {
            TaskSpec::ToolAxis { .. } => {
                self.task.axis_field(&seam)?;
            }
            TaskSpec::FullPose { roll, eta_joint, .. } => {
                self.task.axis_field(&seam)?;
                finite("task.roll", roll)?;
                if !(1..=arm.dof()).contains(&eta_joint) {
                    return Err(crate::scenario::task::eta_joint_out_of_range(eta_joint, &arm));
                }
            }
            _ => {
                return Err(Error::invalid(
                    "task.kind",
                    self.task.name(),
                    "a spatial arm holds kind = \"tool_axis\" (6 axes: tool point and axis, roll free) or \"full_pose\" (7 axes)",
                ));
            }
        }
        if self.planner.periodic && !seam.is_closed() {
            return Err(Error::invalid(
                "planner.periodic",
                true,
                "a periodic motion needs a closed seam (its end must meet its start)",
            ));
        }
        self.planner.validate()?;
        self.run.validate(self.planner.periodic)?;
        self.run
            .validate_configurations(&arm.joint_limits(urdf.velocity_limits))?;
        crate::scenario::budget::check_all(self, seam.length())
    }
}

/// Refuses a seam with a point farther from the base than the arm can reach at all: the sum of
/// its joints' offsets and the tool's bounds the tool point's distance from the base in every
/// configuration. (A seam within that bound may still be out of reach; the task's atlas finds
/// that part.)
fn check_seam_reach(arm: &crate::spatial::SpatialArm, seam: &crate::spatial::Seam3) -> Result<()> {
    let reach = arm.reach();
    // Sampled: a point found beyond the bound is one the arm cannot reach.
    const SAMPLES: usize = 1024;
    let stations = (0..=SAMPLES)
        .map(|k| seam.length() * k as f64 / SAMPLES as f64)
        .chain(seam.joints().iter().copied());
    for s in stations {
        let p = seam.at(s).position;
        let distance = p.norm();
        if distance > reach {
            return Err(Error::invalid(
                "path.seam",
                format!("s = {} m", crate::error::compact(s)),
                format!(
                    "the point ({}, {}, {}) m is {} m from the base, out of the arm's reach of {} m (the sum of its link offsets and the tool's)",
                    crate::error::compact(p.x),
                    crate::error::compact(p.y),
                    crate::error::compact(p.z),
                    crate::error::compact(distance),
                    crate::error::compact(reach)
                ),
            ));
        }
    }
    Ok(())
}

fn check_reach(arm: &Arm, path: &Path) -> Result<()> {
    let (min_reach, max_reach) = arm.reach();
    // A margin keeps the path off the workspace boundary, where the arm is singular.
    let margin = 1e-6;
    let [nearest, farthest] = path.nearest_and_farthest_from_origin();
    for (s, p, out) in [
        (farthest.0, farthest.1, farthest.1.norm() > max_reach - margin),
        (nearest.0, nearest.1, nearest.1.norm() < min_reach + margin),
    ] {
        if out {
            let distance = p.norm();
            return Err(Error::Unreachable {
                s,
                x: p.x,
                y: p.y,
                distance,
                min_reach,
                max_reach,
            });
        }
    }
    Ok(())
}

/// Parses JSON, naming the field path of a type error (`arm.links[1].mass: invalid type ...`).
pub(crate) fn parse_json<T: serde::de::DeserializeOwned>(text: &str, source_name: &str) -> Result<T> {
    let mut de = serde_json::Deserializer::from_str(text);
    let value: T = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        Error::Parse {
            source_name: source_name.to_string(),
            message: if path.is_empty() || path == "." {
                inner.to_string()
            } else {
                format!("{path}: {inner}")
            },
        }
    })?;
    de.end().map_err(|e| Error::Parse {
        source_name: source_name.to_string(),
        message: e.to_string(),
    })?;
    Ok(value)
}

#[cfg(test)]
mod tests;
