//! The arm of a scenario as written: a planar chain of links, or a spatial arm from URDF.

use serde::{Deserialize, Serialize};

use crate::planar::arm::{Arm, Link};
use crate::spatial::UrdfArmSpec;

/// The arm of a scenario: a planar chain of links (`[[arm.links]]`, `arm.gravity`), or a spatial
/// arm from URDF (`[arm.urdf]`, docs/spatial.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ArmFile", into = "ArmFile")]
pub enum ArmSpec {
    /// A planar arm.
    Planar(Arm),
    /// A spatial arm from URDF.
    Urdf(Box<UrdfArmSpec>),
}

impl ArmSpec {
    /// The planar arm, when it is one.
    pub fn planar(&self) -> Option<&Arm> {
        match self {
            ArmSpec::Planar(arm) => Some(arm),
            ArmSpec::Urdf(_) => None,
        }
    }

    /// The planar arm to edit, when it is one.
    pub fn planar_mut(&mut self) -> Option<&mut Arm> {
        match self {
            ArmSpec::Planar(arm) => Some(arm),
            ArmSpec::Urdf(_) => None,
        }
    }

    /// The URDF arm, when it is one.
    pub fn urdf(&self) -> Option<&UrdfArmSpec> {
        match self {
            ArmSpec::Planar(_) => None,
            ArmSpec::Urdf(urdf) => Some(urdf),
        }
    }

    /// True when a planar arm's joints have torque-rate limits (a spatial arm has none).
    pub fn has_torque_rate_limits(&self) -> bool {
        self.planar().is_some_and(Arm::has_torque_rate_limits)
    }

    /// The URDF arm to edit, when it is one.
    pub fn urdf_mut(&mut self) -> Option<&mut UrdfArmSpec> {
        match self {
            ArmSpec::Planar(_) => None,
            ArmSpec::Urdf(urdf) => Some(urdf),
        }
    }
}

impl From<Arm> for ArmSpec {
    fn from(arm: Arm) -> Self {
        ArmSpec::Planar(arm)
    }
}

/// `[arm]` as the file writes it: planar links and gravity, or a URDF table, never both.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ArmFile {
    #[serde(default)]
    gravity: f64,
    #[serde(default)]
    links: Vec<Link>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    urdf: Option<UrdfArmSpec>,
}

impl TryFrom<ArmFile> for ArmSpec {
    type Error = String;
    fn try_from(file: ArmFile) -> Result<Self, String> {
        let Some(urdf) = file.urdf else {
            return Ok(ArmSpec::Planar(Arm {
                gravity: file.gravity,
                links: file.links,
            }));
        };
        if !file.links.is_empty() {
            return Err(format!(
                "arm.links: a spatial arm takes its links from arm.urdf; remove the planar links (got {})",
                file.links.len()
            ));
        }
        if file.gravity != 0.0 {
            return Err(format!(
                "arm.gravity: a spatial arm's gravity is the vector arm.urdf.gravity (got {})",
                file.gravity
            ));
        }
        Ok(ArmSpec::Urdf(Box::new(urdf)))
    }
}

impl From<ArmSpec> for ArmFile {
    fn from(arm: ArmSpec) -> Self {
        match arm {
            ArmSpec::Planar(Arm { gravity, links }) => ArmFile {
                gravity,
                links,
                urdf: None,
            },
            ArmSpec::Urdf(urdf) => ArmFile {
                gravity: 0.0,
                links: Vec::new(),
                urdf: Some(*urdf),
            },
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use crate::scenario::{ArmSpec, Scenario};

    #[test]
    fn a_planar_and_a_urdf_arm_read_back_as_written() {
        for name in ["paper", "panda-circle"] {
            let s = Scenario::example(name).expect("example");
            let again = Scenario::from_toml_str(&s.to_toml_string(), "again.toml").expect("reads back");
            assert_eq!(again.arm, s.arm, "{name}");
            let json = Scenario::from_json_str(&s.to_json_string(), "again.json").expect("reads back");
            assert_eq!(json.arm, s.arm, "{name}");
        }
        assert!(matches!(Scenario::paper().arm, ArmSpec::Planar(_)));
        assert!(
            Scenario::example("panda-circle")
                .expect("example")
                .arm
                .urdf()
                .is_some()
        );
    }

    #[test]
    fn a_urdf_arm_with_planar_links_or_gravity_is_refused_naming_the_field() {
        let text = Scenario::example_file("ur5-weld-line").expect("example");
        let with_links = text.replace(
            "[arm.urdf]",
            "[[arm.links]]\nlength = 0.2\nmass = 0.2\ncom = 0.1\ninertia = 0.001\ntorque_min = -1.0\ntorque_max = 1.0\n\n[arm.urdf]",
        );
        let e = Scenario::from_toml_str(&with_links, "links.toml").expect_err("links and urdf");
        assert!(e.is_bad_input() && e.to_string().contains("arm.links"), "{e}");
        let with_gravity = text.replace("[arm.urdf]", "[arm]\ngravity = 9.81\n\n[arm.urdf]");
        let e = Scenario::from_toml_str(&with_gravity, "gravity.toml").expect_err("gravity and urdf");
        assert!(e.is_bad_input() && e.to_string().contains("arm.gravity"), "{e}");
    }
}
