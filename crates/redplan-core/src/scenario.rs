//! Scenarios: the arm, its path and the planner settings, as read from TOML or JSON.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

use serde::{Deserialize, Serialize};

pub use crate::budget::BudgetSettings;
use crate::error::{Error, Result};
use crate::planar::arm::{Arm, finite, positive};
use crate::planar::kinematics::Elbow;
use crate::planar::path::{Path, PathSpec};

/// Everything a plan depends on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// A free-text name shown in outputs.
    #[serde(default = "default_name")]
    pub name: String,
    /// The arm.
    pub arm: Arm,
    /// The hand path.
    pub path: PathSpec,
    /// What the arm must do on the path: hold its hand point on it (the default), or the hand
    /// point and the hand's angle.
    #[serde(default)]
    pub task: TaskSpec,
    /// Planner settings; every field has a default.
    #[serde(default)]
    pub planner: PlannerSettings,
}

fn default_name() -> String {
    "unnamed".to_string()
}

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

/// Which elbow branches a planner may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ElbowChoice {
    /// Try both and keep the faster.
    #[default]
    Both,
    /// q2 >= 0 only.
    Positive,
    /// q2 <= 0 only.
    Negative,
}

impl ElbowChoice {
    /// The branches to search.
    pub fn branches(self) -> &'static [Elbow] {
        match self {
            ElbowChoice::Both => &Elbow::BOTH,
            ElbowChoice::Positive => &Elbow::BOTH[..1],
            ElbowChoice::Negative => &Elbow::BOTH[1..],
        }
    }
}

/// How the paper planner advances the redundancy over one step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Propagation {
    /// The true motion: integrate eta with the joint accelerations Ra implies (U moves).
    #[default]
    Exact,
    /// The paper's eq. (20)-(21): d(Rv)/dt = Ra, as if U were constant. Only for reproducing it;
    /// the certificate judges the motion this actually produces.
    Paper,
}

/// Settings shared by all planners, and one table per planner.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerSettings {
    /// Elbow branches to search.
    pub elbow: ElbowChoice,
    /// Require the end state (q, qd) to equal the start state so the motion can loop; needs a
    /// closed path.
    pub periodic: bool,
    /// The paper planner (greedy path finding and speed search).
    pub paper: PaperSettings,
    /// The resolution-complete planner.
    pub global: GlobalSettings,
    /// The pseudo-inverse and fixed-orientation baselines.
    pub baseline: BaselineSettings,
    /// The certificate every plan passes before its speed is reported.
    pub certificate: CertificateSettings,
    /// Caps on the work and memory a search is estimated to need (checked before it starts).
    pub budget: BudgetSettings,
    /// The fraction of every torque limit held in reserve (0.05 plans against 95 % of each
    /// limit); 0 plans against the full limits, as the paper does.
    pub torque_margin: f64,
    /// Plan against the worst case over a box of inertial-parameter errors (planar arms);
    /// none plans against the nominal model.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model_error: Option<crate::planar::robust::ModelError>,
}

impl Default for PlannerSettings {
    fn default() -> Self {
        PlannerSettings {
            elbow: ElbowChoice::Both,
            periodic: false,
            paper: PaperSettings::default(),
            global: GlobalSettings::default(),
            baseline: BaselineSettings::default(),
            certificate: CertificateSettings::default(),
            budget: BudgetSettings::default(),
            torque_margin: 0.0,
            model_error: None,
        }
    }
}

/// Settings of the paper's planner (sect. III-D and III-E).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PaperSettings {
    /// Step of the path finding (s): Ra is held for dt.
    pub dt: f64,
    /// Integration substeps per step; torques are checked at each.
    pub substeps: usize,
    /// Propagation model.
    pub propagation: Propagation,
    /// First hand speed tried (m/s).
    pub speed_start: f64,
    /// Initial speed increment dv (m/s).
    pub speed_step: f64,
    /// The increment is halved after a failed speed until it is below this (m/s); equal to
    /// `speed_step` gives the paper's fixed increment.
    pub speed_resolution: f64,
    /// Initial orientations eta0 on the sparse grid, spread over [-pi, pi).
    pub eta_count: usize,
    /// Initial redundant velocities Rv0 on the sparse grid, spread over `rv_range`.
    pub rv_count: usize,
    /// Range of Rv0 (rad/s).
    pub rv_range: [f64; 2],
    /// Densify around the successes when fewer than this many initial states succeed.
    pub min_successes: usize,
    /// How many times the grid spacing may be halved by densification.
    pub densify_levels: usize,
    /// Successes a speed keeps (the widest margins) and carries to the next speed; once this many
    /// are found a speed tries no further initial states, so the work per speed is bounded
    /// (docs/design.md, sect. 3). 0 keeps every success and tries every state: the paper's exact
    /// procedure, whose work grows with the number of successes.
    pub carried: usize,
}

impl Default for PaperSettings {
    fn default() -> Self {
        PaperSettings {
            dt: 2.5e-4,
            substeps: 2,
            propagation: Propagation::Exact,
            speed_start: 0.8,
            speed_step: 0.1,
            speed_resolution: 0.002,
            eta_count: 48,
            rv_count: 41,
            rv_range: [-100.0, 100.0],
            min_successes: 8,
            densify_levels: 3,
            carried: 384,
        }
    }
}

/// Settings of the resolution-complete planner.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GlobalSettings {
    /// Path stages; eta'' = d2 eta / ds2 is constant on each.
    pub stages: usize,
    /// Orientation cells of the search grid over [-pi, pi).
    pub eta_cells: usize,
    /// Cells of eta' = d eta / ds over `deta_range`.
    pub deta_cells: usize,
    /// Range of eta' (rad/m).
    pub deta_range: [f64; 2],
    /// Candidate eta'' per stage, spread symmetrically over +- `ddeta_max`.
    pub controls: usize,
    /// Largest |eta''| (rad/m^2).
    pub ddeta_max: f64,
    /// Torque checks inside each stage.
    pub checks_per_stage: usize,
    /// Iterations of the local refinement (0 switches it off).
    pub refine_iterations: usize,
    /// The refinement splits every stage into this many, each with its own eta''.
    pub refine_subdivisions: usize,
    /// Paths per elbow branch refined from each pass of the search, distinct in start orientation
    /// or in the net rotation of eta over the path.
    pub candidates: usize,
    /// The refinement goes on to finer stages while a level raises the speed by more than this
    /// fraction (deterministic); `refine_subdivisions` caps it.
    pub refine_tolerance: f64,
    /// Wall-clock cap on the search (s): past it, the best profile so far is the answer. A cap
    /// that is reached makes the result depend on the machine; the default is rarely reached.
    pub time_budget_s: f64,
    /// Let the other planners' certified motions compete, so that the global planner's answer is
    /// never below theirs (its own search's speed stays in the plan's stats).
    pub include_other_planners: bool,
    /// Write a C2 profile (eta'' continuous, docs/design.md "Smooth motion"): the search's C1
    /// winner averaged over a window, at its fastest speed again. Always on when a joint has a
    /// torque-rate limit.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub smooth: bool,
}

impl Default for GlobalSettings {
    fn default() -> Self {
        GlobalSettings {
            stages: 24,
            eta_cells: 64,
            deta_cells: 41,
            deta_range: [-100.0, 100.0],
            controls: 7,
            ddeta_max: 2.0e4,
            checks_per_stage: 3,
            refine_iterations: 80,
            refine_subdivisions: 32,
            candidates: 2,
            refine_tolerance: 1e-4,
            time_budget_s: 60.0,
            include_other_planners: true,
            smooth: false,
        }
    }
}

/// Settings of the baselines.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BaselineSettings {
    /// Initial (pseudo-inverse) or constant (fixed) orientations tried over [-pi, pi).
    pub eta_count: usize,
    /// Path samples at which the torques are evaluated.
    pub samples: usize,
}

impl Default for BaselineSettings {
    fn default() -> Self {
        BaselineSettings {
            eta_count: 360,
            samples: 400,
        }
    }
}

/// Settings of the certificate (docs/design.md, sect. 6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CertificateSettings {
    /// Allowed excess of |tau| / limit over 1 (0.001 = 0.1 %).
    pub tolerance: f64,
    /// Extra check points inside every interval between written samples.
    pub subsamples: usize,
}

impl Default for CertificateSettings {
    fn default() -> Self {
        CertificateSettings {
            tolerance: 1e-3,
            subsamples: 4,
        }
    }
}

impl Scenario {
    /// The embedded default: the paper's Table I arm in a horizontal plane and its 5 mm circle.
    pub fn paper() -> Self {
        Scenario {
            name: "paper: Table I arm, 5 mm circle at (0.25, 0) m".to_string(),
            arm: Arm::paper(),
            path: PathSpec::paper_circle(),
            task: TaskSpec::Position,
            planner: PlannerSettings::default(),
        }
    }

    /// The names of the embedded examples, with one line on each.
    pub const EXAMPLES: [(&'static str, &'static str); 10] = [
        (
            "paper",
            "the default: the paper's Table I arm and its 5 mm circle",
        ),
        (
            "paper-margin",
            "the default with 5 % of every torque limit held in reserve (planner.torque_margin = 0.05)",
        ),
        (
            "paper-rate-limited",
            "the default with torque-rate limits of three times each torque limit per 10 ms: smooth motion",
        ),
        (
            "planar4-nozzle",
            "a 4-link arm whose nozzle stays perpendicular to a 10 mm circular seam",
        ),
        (
            "planar3-held-angle",
            "the paper's arm with its hand angle held to the tangent: no redundancy, time scaling alone",
        ),
        (
            "ur5-weld-line",
            "a UR5 (built-in URDF) welding a 300 mm straight seam, torch pointing down, roll free, gravity on",
        ),
        (
            "panda-circle",
            "a Franka Panda (built-in URDF) on a 100 mm circle in a horizontal plane, tool pointing down, gravity on",
        ),
        (
            "ur5-torch-circle",
            "the UR5 with a 5 kg welding torch (its rated payload) on a 60 mm circle, torch down, roll free: torque-limited",
        ),
        (
            "ur5-tilted-circle",
            "ur5-torch-circle with the torch along the seam plane's normal at a 15 deg push (travel) angle: the axis turns round the circle",
        ),
        (
            "panda-dispense",
            "panda-circle with a 2.5 kg dispensing head at the flange (the Panda's rated payload is 3 kg): torque-limited",
        ),
    ];

    /// An embedded example by name (see [`Scenario::EXAMPLES`]).
    pub fn example(name: &str) -> Result<Self> {
        match name {
            "paper" => Ok(Scenario::paper()),
            "paper-margin" => {
                let mut s = Scenario::paper();
                s.name = "paper-margin: the default with a 5 % torque margin".to_string();
                s.planner.torque_margin = 0.05;
                Ok(s)
            }
            "paper-rate-limited" => {
                let mut s = Scenario::paper();
                s.name = "paper-rate-limited: Table I arm, 5 mm circle, torque rates <= 3 limits per 10 ms"
                    .to_string();
                // 3 x (6.4, 2.7, 0.1) N m per 10 ms.
                for (link, rate) in s.arm.links.iter_mut().zip([1920.0, 810.0, 30.0]) {
                    link.torque_rate_max = Some(rate);
                }
                Ok(s)
            }
            "planar4-nozzle" => {
                let mut s = Scenario::paper();
                s.name = "planar4-nozzle: 4-link arm, nozzle perpendicular to a 10 mm circle".to_string();
                s.arm.links[2] = crate::planar::arm::Link::new(0.05, 0.05, 0.025, 1.0e-5, 0.4);
                s.arm
                    .links
                    .push(crate::planar::arm::Link::new(0.04, 0.03, 0.02, 4.0e-6, 0.1));
                s.path = PathSpec::Circle {
                    center: [0.25, 0.0],
                    radius: 0.01,
                    start_angle: 0.0,
                    direction: crate::planar::path::Direction::Ccw,
                    turns: 1.0,
                };
                // Perpendicular to the seam, pointing at the centre of the circle (inward normal
                // of a counter-clockwise circle is +90 degrees from the tangent): the nozzle sits
                // outside the circle and points at it.
                s.task = TaskSpec::PositionAndAngle {
                    angle: std::f64::consts::FRAC_PI_2,
                    relative_to: AngleReference::Tangent,
                };
                Ok(s)
            }
            "planar3-held-angle" => {
                let mut s = Scenario::paper();
                s.name = "planar3-held-angle: the paper's arm, hand angle held to the tangent".to_string();
                s.task = TaskSpec::PositionAndAngle {
                    angle: std::f64::consts::FRAC_PI_2,
                    relative_to: AngleReference::Tangent,
                };
                Ok(s)
            }
            "ur5-weld-line" => Ok(Scenario::ur5_weld_line()),
            "panda-circle" => Ok(Scenario::panda_circle()),
            "ur5-torch-circle" => Ok(Scenario::ur5_torch_circle()),
            "ur5-tilted-circle" => Ok(Scenario::ur5_tilted_circle()),
            "panda-dispense" => Ok(Scenario::panda_dispense()),
            _ => Err(Error::invalid(
                "example",
                name,
                format!("must be one of {}", Self::EXAMPLES.map(|(n, _)| n).join(", ")),
            )),
        }
    }

    /// The `ur5-weld-line` example: the built-in UR5 with a 15 cm torch, a 300 mm line across
    /// the front of the robot at 20 cm height, the torch pointing straight down, gravity on.
    /// Its planner budgets are coarser than the planar defaults (docs/spatial.md, "Budgets"):
    /// every spatial pose is a Newton solve, hundreds of times dearer than the planar closed form.
    pub fn ur5_weld_line() -> Self {
        let mut s = Scenario::paper();
        s.name = "ur5-weld-line: UR5, 300 mm straight seam, torch down, roll free".to_string();
        s.arm = Arm {
            gravity: 0.0,
            links: Vec::new(),
            urdf: Some(crate::spatial::UrdfArmSpec {
                model: Some("ur5".to_string()),
                file: None,
                base_link: "base_link".to_string(),
                tool_link: "tool0".to_string(),
                tool_offset: Some(crate::spatial::ToolOffset {
                    xyz: [0.0, 0.0, 0.15],
                    rpy: [0.0; 3],
                }),
                locked: Default::default(),
                payload: None,
                gravity: [0.0, 0.0, -9.81],
                velocity_limits: true,
                // Elbow up, wrist down, found by Newton from the UR5's usual working pose.
                seed: vec![-0.5539, -1.6101, 1.8195, -1.7802, -FRAC_PI_2, -2.1247],
            }),
        };
        s.path = PathSpec::Spatial {
            seam: crate::spatial::SeamSpec3::Line {
                start: [0.45, -0.15, 0.2],
                end: [0.45, 0.15, 0.2],
            },
        };
        s.task = TaskSpec::tool_axis([0.0, 0.0, -1.0]);
        s.planner.elbow = ElbowChoice::Positive;
        s.planner.spatial_budgets();
        s
    }

    /// The `ur5-torch-circle` example: `ur5-weld-line`'s arm, torch and seed carrying a 5 kg
    /// torch (the UR5's rated payload; its centre of mass 8 cm back from the TCP towards the
    /// flange and 5 cm to the side, where a torch's body and cable hang) round a 60 mm circle
    /// starting where the line starts. The seam's curvature makes the arm accelerate the torch,
    /// so torque limits bind rather than joint speeds.
    pub fn ur5_torch_circle() -> Self {
        let mut s = Scenario::ur5_weld_line();
        s.name = "ur5-torch-circle: UR5 with a 5 kg torch, 60 mm circle, torch down, roll free".to_string();
        if let Some(urdf) = s.arm.urdf.as_mut() {
            urdf.payload = Some(crate::spatial::Payload {
                mass: 5.0,
                com: [0.0, 0.05, -0.08],
                // About a 5 kg cylinder 15 cm long, 6 cm across, along the tool axis.
                inertia: crate::spatial::PayloadInertia {
                    ixx: 0.012,
                    iyy: 0.012,
                    izz: 0.004,
                    ..Default::default()
                },
            });
        }
        s.path = PathSpec::Spatial {
            seam: crate::spatial::SeamSpec3::Circle {
                center: [0.45, -0.12, 0.2],
                normal: [0.0, 0.0, 1.0],
                radius: 0.03,
                start_direction: [0.0, -1.0, 0.0],
            },
        };
        s
    }

    /// The `ur5-tilted-circle` example: `ur5-torch-circle` with the torch axis taken from the
    /// seam's plane (`axis = "seam_normal"`, the plane's normal points up, so the torch points
    /// down into it) leaned 15 degrees toward the travel direction (a push angle), so that the
    /// axis turns once round the circle with the tangent.
    pub fn ur5_tilted_circle() -> Self {
        let mut s = Scenario::ur5_torch_circle();
        s.name = "ur5-tilted-circle: UR5 with a 5 kg torch, 60 mm circle, 15 deg push angle, roll free"
            .to_string();
        s.task = TaskSpec::ToolAxis {
            axis: crate::spatial::AxisSpec::SeamNormal,
            tilt: 15f64.to_radians(),
            work_angle: 0.0,
            plane_normal: None,
        };
        s
    }

    /// The `panda-dispense` example: `panda-circle` carrying a 2.5 kg dispensing head (the
    /// Panda's rated payload is 3 kg), its centre of mass 5 cm back from the TCP on the tool
    /// axis, inertia of a cylinder 10 cm long and 8 cm across.
    pub fn panda_dispense() -> Self {
        let mut s = Scenario::panda_circle();
        s.name = "panda-dispense: Franka Panda with a 2.5 kg dispensing head, 100 mm circle".to_string();
        if let Some(urdf) = s.arm.urdf.as_mut() {
            urdf.payload = Some(crate::spatial::Payload {
                mass: 2.5,
                com: [0.0, 0.0, -0.05],
                inertia: crate::spatial::PayloadInertia {
                    ixx: 0.0031,
                    iyy: 0.0031,
                    izz: 0.002,
                    ..Default::default()
                },
            });
        }
        s
    }

    /// The `panda-circle` example: the built-in Franka Panda (fingers locked 2 cm open) holding
    /// its tool pointing straight down on a 100 mm circle (radius 50 mm) in the horizontal plane
    /// 40 cm above its base, in front of it; eta is joint 7 (the flange's rotation, the joint
    /// Franka's own analytic IK parametrises by: with joint 3 the self-motion folds back within
    /// +-0.55 rad of it, see docs/spatial.md), gravity on, the URDF's joint speed limits on.
    /// Coarser budgets as for `ur5-weld-line`.
    pub fn panda_circle() -> Self {
        let mut s = Scenario::paper();
        s.name = "panda-circle: Franka Panda, 100 mm circle, tool down".to_string();
        let mut locked = std::collections::BTreeMap::new();
        locked.insert("panda_finger_joint1".to_string(), 0.02);
        s.arm = Arm {
            gravity: 0.0,
            links: Vec::new(),
            urdf: Some(crate::spatial::UrdfArmSpec {
                model: Some("panda".to_string()),
                file: None,
                base_link: "panda_link0".to_string(),
                tool_link: "panda_hand_tcp".to_string(),
                tool_offset: None,
                locked,
                payload: None,
                gravity: [0.0, 0.0, -9.81],
                velocity_limits: true,
                // The Panda's "ready" pose (tool down at (0.307, 0, 0.487) m).
                seed: vec![0.0, -FRAC_PI_4, 0.0, -3.0 * FRAC_PI_4, 0.0, FRAC_PI_2, FRAC_PI_4],
            }),
        };
        s.path = PathSpec::Spatial {
            seam: crate::spatial::SeamSpec3::Circle {
                center: [0.4, 0.0, 0.4],
                normal: [0.0, 0.0, 1.0],
                radius: 0.05,
                start_direction: [-1.0, 0.0, 0.0],
            },
        };
        s.task = TaskSpec::FullPose {
            axis: crate::spatial::AxisSpec::Fixed([0.0, 0.0, -1.0]),
            tilt: 0.0,
            work_angle: 0.0,
            plane_normal: None,
            roll: 0.0,
            eta_joint: 7,
        };
        s.planner.elbow = ElbowChoice::Positive;
        s.planner.spatial_budgets();
        s
    }

    /// True for a spatial arm from URDF.
    pub fn is_spatial(&self) -> bool {
        self.arm.urdf.is_some()
    }

    /// The 3D seam of a spatial scenario, built and checked.
    pub fn build_seam(&self) -> Result<crate::spatial::Seam3> {
        match &self.path {
            PathSpec::Spatial { seam } => crate::spatial::Seam3::from_spec(seam, "path.seam"),
            _ => Err(Error::invalid(
                "path.kind",
                "a planar path",
                "a spatial arm (arm.urdf) follows a 3D seam: kind = \"spatial\" with a [path.seam] table",
            )),
        }
    }

    /// Parses TOML and validates.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Self> {
        let scenario: Scenario = toml::from_str(text).map_err(|e| Error::Parse {
            source_name: source_name.to_string(),
            message: e.to_string(),
        })?;
        scenario.validate()?;
        Ok(scenario)
    }

    /// Parses JSON and validates.
    pub fn from_json_str(text: &str, source_name: &str) -> Result<Self> {
        let scenario: Scenario = parse_json(text, source_name)?;
        scenario.validate()?;
        Ok(scenario)
    }

    /// Reads a `.json` file as JSON and anything else as TOML.
    pub fn from_file(path: impl AsRef<std::path::Path>) -> Result<Self> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let text = crate::error::read_text_file(path)?;
        let mut scenario: Scenario = if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json")) {
            parse_json(&text, &name)?
        } else {
            toml::from_str(&text).map_err(|e| Error::Parse {
                source_name: name.clone(),
                message: e.to_string(),
            })?
        };
        // A URDF file named relative to the scenario is found from any working directory.
        if let Some(urdf) = scenario.arm.urdf.as_mut() {
            urdf.resolve_file(path.parent().unwrap_or(std::path::Path::new(".")));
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
        Path::from_spec(&self.path, "path")
    }

    /// Checks every field, the path's geometry and that the arm reaches every point of the path.
    pub fn validate(&self) -> Result<()> {
        if let Some(urdf) = &self.arm.urdf {
            return self.validate_spatial(urdf);
        }
        if let TaskSpec::ToolAxis { .. } | TaskSpec::FullPose { .. } = self.task {
            return Err(Error::invalid(
                "task.kind",
                self.task.name(),
                "is a task of a spatial arm from URDF ([arm.urdf]); a planar arm holds position or position_and_angle",
            ));
        }
        self.arm.validate("arm")?;
        if let TaskSpec::PositionAndAngle { angle, .. } = self.task {
            finite("task.angle", angle)?;
        }
        let path = self.build_path()?;
        check_reach(&self.arm, &path)?;
        if self.planner.periodic && !path.is_closed() {
            return Err(Error::invalid(
                "planner.periodic",
                true,
                "a periodic motion needs a closed path (its end must meet its start with the same tangent)",
            ));
        }
        self.planner.validate()?;
        crate::budget::check_all(self, path.length())
    }
}

impl Scenario {
    /// [`Scenario::validate`] for a spatial arm: the URDF loads with the seed, the path is a 3D
    /// seam, the task is one a spatial arm has. Whether the arm reaches the seam is answered
    /// where the task is built (`task::prepare`), by continuation from the seed.
    fn validate_spatial(&self, urdf: &crate::spatial::UrdfArmSpec) -> Result<()> {
        if !self.arm.links.is_empty() {
            return Err(Error::invalid(
                "arm.links",
                self.arm.links.len(),
                "a spatial arm takes its links from arm.urdf; remove the planar links",
            ));
        }
        if self.arm.gravity != 0.0 {
            return Err(Error::invalid(
                "arm.gravity",
                self.arm.gravity,
                "a spatial arm's gravity is the vector arm.urdf.gravity",
            ));
        }
        if self.planner.model_error.is_some() {
            return Err(Error::invalid(
                "planner.model_error",
                "a spatial arm",
                "robust planning against model error is implemented for planar arms only; remove [planner.model_error] (planner.torque_margin works for spatial arms)",
            ));
        }
        urdf.load()?;
        let seam = self.build_seam()?;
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
                if eta_joint == 0 {
                    return Err(Error::invalid(
                        "task.eta_joint",
                        eta_joint,
                        "joints count from 1 at the base",
                    ));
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
        crate::budget::check_all(self, seam.length())
    }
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

impl PlannerSettings {
    /// The settings the spatial examples use (docs/spatial.md, "Budgets"): a spatial pose is a
    /// Newton solve on the URDF chain, hundreds of times dearer than the planar closed form, and
    /// its seams are metres rather than millimetres of roll, so the grids are coarser and the
    /// rate ranges smaller than the planar defaults.
    pub fn spatial_budgets(&mut self) {
        let p = &mut self.paper;
        p.dt = 2e-3;
        p.substeps = 1;
        p.speed_start = 0.5;
        p.speed_step = 0.25;
        p.speed_resolution = 0.01;
        p.eta_count = 12;
        p.rv_count = 5;
        p.rv_range = [-2.0, 2.0];
        p.min_successes = 2;
        p.densify_levels = 1;
        let g = &mut self.global;
        g.stages = 8;
        g.eta_cells = 24;
        g.deta_cells = 9;
        g.deta_range = [-20.0, 20.0];
        g.controls = 5;
        g.ddeta_max = 400.0;
        g.checks_per_stage = 2;
        g.refine_iterations = 10;
        g.refine_subdivisions = 2;
        g.candidates = 1;
        let b = &mut self.baseline;
        b.eta_count = 48;
        b.samples = 400;
    }

    /// Every setting within its stated range (the README lists them), and the step ratios that
    /// set the speed search's length bounded. Counts are bounded so that no arithmetic on them
    /// wraps; the work and memory they add up to are checked by [`crate::budget`].
    fn validate(&self) -> Result<()> {
        let p = &self.paper;
        within("planner.paper.dt", p.dt, 1e-9, 1.0)?;
        count("planner.paper.substeps", p.substeps, 1, 1_000)?;
        within("planner.paper.speed_start", p.speed_start, 1e-6, 1e3)?;
        within("planner.paper.speed_step", p.speed_step, 1e-9, 1e3)?;
        within("planner.paper.speed_resolution", p.speed_resolution, 1e-9, 1e3)?;
        if p.speed_resolution > p.speed_step {
            return Err(Error::invalid(
                "planner.paper.speed_resolution",
                p.speed_resolution,
                format!("must not exceed speed_step = {}", p.speed_step),
            ));
        }
        if p.speed_step / p.speed_resolution > MAX_STEP_RATIO {
            return Err(Error::invalid(
                "planner.paper.speed_resolution",
                p.speed_resolution,
                format!(
                    "must be at least speed_step / {MAX_STEP_RATIO:e} = {:e} (the increment is halved at most {} times)",
                    p.speed_step / MAX_STEP_RATIO,
                    MAX_STEP_RATIO.log2()
                ),
            ));
        }
        count("planner.paper.eta_count", p.eta_count, 1, MAX_GRID)?;
        count("planner.paper.rv_count", p.rv_count, 1, MAX_GRID)?;
        range("planner.paper.rv_range", p.rv_range)?;
        count("planner.paper.min_successes", p.min_successes, 1, MAX_GRID)?;
        // The finest lattice has 2^densify_levels points per cell, in 64-bit integers.
        count("planner.paper.densify_levels", p.densify_levels, 0, 20)?;
        // Fewer kept than `min_successes` would densify around a speed that stopped early.
        if p.carried != 0 && p.carried < p.min_successes {
            return Err(Error::invalid(
                "planner.paper.carried",
                p.carried,
                format!(
                    "must be 0 (keep every success) or at least min_successes = {}",
                    p.min_successes
                ),
            ));
        }
        let g = &self.global;
        count("planner.global.stages", g.stages, 2, MAX_GRID)?;
        count("planner.global.eta_cells", g.eta_cells, 2, MAX_GRID)?;
        count("planner.global.deta_cells", g.deta_cells, 1, MAX_GRID)?;
        // Grid cells are numbered in 32 bits.
        if g.eta_cells.saturating_mul(g.deta_cells) > MAX_CELLS {
            return Err(Error::invalid(
                "planner.global.deta_cells",
                g.deta_cells,
                format!(
                    "eta_cells x deta_cells = {} x {} must be at most {MAX_CELLS}",
                    g.eta_cells, g.deta_cells
                ),
            ));
        }
        range("planner.global.deta_range", g.deta_range)?;
        count("planner.global.controls", g.controls, 1, 1_001)?;
        positive("planner.global.ddeta_max", g.ddeta_max)?;
        count("planner.global.checks_per_stage", g.checks_per_stage, 1, 1_000)?;
        count(
            "planner.global.refine_iterations",
            g.refine_iterations,
            0,
            100_000,
        )?;
        count(
            "planner.global.refine_subdivisions",
            g.refine_subdivisions,
            1,
            1_024,
        )?;
        count("planner.global.candidates", g.candidates, 0, 1_000)?;
        within("planner.global.refine_tolerance", g.refine_tolerance, 1e-12, 1.0)?;
        within("planner.global.time_budget_s", g.time_budget_s, 1e-3, 1e6)?;
        let b = &self.baseline;
        count("planner.baseline.eta_count", b.eta_count, 1, MAX_GRID)?;
        count("planner.baseline.samples", b.samples, 2, 10_000_000)?;
        let c = &self.certificate;
        finite("planner.certificate.tolerance", c.tolerance)?;
        if !(0.0..0.1).contains(&c.tolerance) {
            return Err(Error::invalid(
                "planner.certificate.tolerance",
                c.tolerance,
                "must be in [0, 0.1)",
            ));
        }
        count("planner.certificate.subsamples", c.subsamples, 0, 1_000)?;
        finite("planner.torque_margin", self.torque_margin)?;
        if !(0.0..1.0).contains(&self.torque_margin) {
            return Err(Error::invalid(
                "planner.torque_margin",
                self.torque_margin,
                "must be in [0, 1) (the fraction of each torque limit held in reserve; 0.05 for 5 %)",
            ));
        }
        if let Some(error) = &self.model_error {
            error.validate("planner.model_error")?;
        }
        self.budget.validate()
    }
}

/// Largest count of a grid axis, a stage count or a number of successes.
const MAX_GRID: usize = 1_000_000;
/// Largest number of cells of the global planner's grid.
const MAX_CELLS: usize = 1 << 31;
/// Largest speed_step / speed_resolution.
const MAX_STEP_RATIO: f64 = 1_048_576.0;

/// A count in [min, max].
fn count(field: &str, value: usize, min: usize, max: usize) -> Result<()> {
    if (min..=max).contains(&value) {
        Ok(())
    } else {
        let reason = if value < min {
            format!("must be at least {min} (and at most {max})")
        } else {
            format!("must be at most {max} (and at least {min})")
        };
        Err(Error::invalid(field, value, reason))
    }
}

/// A finite number in [min, max].
fn within(field: &str, value: f64, min: f64, max: f64) -> Result<()> {
    finite(field, value)?;
    if value > 0.0 && (min..=max).contains(&value) {
        Ok(())
    } else if value <= 0.0 {
        Err(Error::invalid(field, value, "must be greater than 0"))
    } else {
        Err(Error::invalid(
            field,
            format!("{value:e}"),
            format!("must be in {min:e} to {max:e}"),
        ))
    }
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

fn range(field: &str, r: [f64; 2]) -> Result<()> {
    finite(&format!("{field}[0]"), r[0])?;
    finite(&format!("{field}[1]"), r[1])?;
    if r[0] >= r[1] {
        return Err(Error::invalid(
            field,
            format!("[{}, {}]", r[0], r[1]),
            "the first value must be below the second",
        ));
    }
    Ok(())
}

/// Orientation grid of `count` values spread over [-pi, pi).
pub fn orientation_grid(count: usize) -> impl Iterator<Item = f64> {
    (0..count).map(move |k| -PI + 2.0 * PI * k as f64 / count as f64)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use crate::planar::arm::Link;
    use crate::planar::path::{Direction, Segment};

    /// The default scenario's TOML with `from` replaced by `to` (which must occur exactly once).
    fn edited(from: &str, to: &str) -> String {
        let text = Scenario::paper().to_toml_string();
        assert_eq!(text.matches(from).count(), 1, "`{from}` is not unique in\n{text}");
        text.replacen(from, to, 1)
    }

    /// The message of the error `text` gives, which must be bad input.
    fn refusal(text: &str) -> String {
        match Scenario::from_toml_str(text, "test.toml") {
            Ok(_) => panic!("accepted:\n{text}"),
            Err(e) => {
                assert!(e.is_bad_input(), "{e} is not bad input");
                e.to_string()
            }
        }
    }

    fn assert_names(message: &str, words: &[&str]) {
        for w in words {
            assert!(message.contains(w), "`{w}` missing from: {message}");
        }
    }

    /// A scenario that uses the optional fields and the nested enums.
    fn elaborate() -> Scenario {
        let mut s = Scenario::paper();
        s.name = "elaborate".into();
        s.arm.gravity = 9.81;
        s.arm.links[1].velocity_max = Some(12.5);
        s.arm.links.push(Link::new(0.04, 0.02, 0.02, 2e-6, 0.05));
        s.path = PathSpec::Chain {
            segments: vec![
                Segment::Line {
                    start: [0.2, 0.0],
                    end: [0.25, 0.0],
                },
                Segment::Arc {
                    center: [0.25, 0.01],
                    radius: 0.01,
                    start_angle: -PI / 2.0,
                    sweep: PI,
                },
            ],
        };
        s.planner.elbow = ElbowChoice::Negative;
        s.planner.paper.propagation = Propagation::Paper;
        s.planner.paper.rv_range = [-12.25, 7.0 / 3.0];
        s
    }

    #[test]
    fn a_cap_on_carried_successes_below_min_successes_is_refused_by_name() {
        let message = refusal(&edited("carried = 384\n", "carried = 4\n"));
        assert_names(&message, &["planner.paper.carried", "min_successes = 8"]);
        for fine in ["carried = 0\n", "carried = 8\n"] {
            let text = edited("carried = 384\n", fine);
            assert!(Scenario::from_toml_str(&text, "test.toml").is_ok(), "{fine}");
        }
    }

    fn rectangle() -> Scenario {
        let mut s = Scenario::paper();
        s.path = PathSpec::RoundedRectangle {
            center: [0.25, 0.02],
            width: 0.06,
            height: 0.03,
            corner_radius: 0.004,
            direction: Direction::Cw,
        };
        s.planner.periodic = true;
        s
    }

    #[test]
    fn scenarios_round_trip_through_toml() {
        for scenario in [Scenario::paper(), elaborate(), rectangle()] {
            let text = scenario.to_toml_string();
            let back = Scenario::from_toml_str(&text, "round trip").unwrap_or_else(|e| panic!("{e}\n{text}"));
            assert_eq!(back, scenario);
            assert_eq!(back.to_toml_string(), text);
        }
    }

    #[test]
    fn scenarios_round_trip_through_json() {
        for scenario in [Scenario::paper(), elaborate(), rectangle()] {
            let text = scenario.to_json_string();
            let back = Scenario::from_json_str(&text, "round trip").unwrap_or_else(|e| panic!("{e}\n{text}"));
            assert_eq!(back, scenario);
            assert_eq!(back.to_json_string(), text);
            // And across the formats.
            let toml = Scenario::from_toml_str(&back.to_toml_string(), "toml").expect("toml");
            assert_eq!(toml, scenario);
        }
    }

    #[test]
    fn the_default_is_the_papers_circle_and_table_one_arm() {
        let s = Scenario::paper();
        assert_eq!(s.arm, Arm::paper());
        assert_eq!(s.arm.gravity, 0.0);
        let path = s.build_path().expect("default path");
        let start = path.at(0.0).position;
        assert!((start.x - 0.255).abs() < 1e-15 && start.y.abs() < 1e-15);
        assert!(path.at(0.0).tangent.y > 0.0, "counter-clockwise");
        assert!((path.length() - 2.0 * PI * 0.005).abs() < 1e-15);
        s.validate().expect("valid");
    }

    #[test]
    fn a_minimal_file_takes_the_defaults() {
        let text = r#"
            [[arm.links]]
            length = 0.2
            mass = 0.2
            com = 0.1
            inertia = 6.66e-4
            torque_min = -6.4
            torque_max = 6.4

            [[arm.links]]
            length = 0.15
            mass = 0.15
            com = 0.075
            inertia = 2.81e-4
            torque_min = -2.7
            torque_max = 2.7

            [path]
            kind = "circle"
            center = [0.25, 0.0]
            radius = 0.005
        "#;
        let s = Scenario::from_toml_str(text, "minimal").expect("valid");
        assert_eq!(s.planner, PlannerSettings::default());
        assert_eq!(s.name, "unnamed");
        assert_eq!(s.path, {
            let mut p = PathSpec::paper_circle();
            if let PathSpec::Circle { turns, .. } = &mut p {
                *turns = 1.0;
            }
            p
        });
    }

    #[test]
    fn unknown_fields_are_refused_by_name() {
        for (from, to) in [
            ("[arm]\n", "[arm]\ncolour = \"red\"\n"),
            ("mass = 0.15\n", "mass = 0.15\nmasss = 0.15\n"),
            ("radius = 0.005\n", "radius = 0.005\nradiuss = 0.005\n"),
            ("dt = 0.00025\n", "dt = 0.00025\ntime_step = 0.1\n"),
            ("[planner.certificate]\n", "[planner.certificat]\n"),
        ] {
            let message = refusal(&edited(from, to));
            let unknown = to
                .trim_start_matches(from)
                .split([' ', '[', ']', '='])
                .find(|w| !w.is_empty())
                .unwrap_or_default()
                .trim()
                .to_string();
            let unknown = unknown.rsplit('.').next().unwrap_or_default().to_string();
            assert_names(&message, &["unknown field", &unknown]);
        }
    }

    #[test]
    fn bad_values_are_refused_naming_the_field() {
        let cases: &[(&str, &str, &[&str])] = &[
            (
                "mass = 0.15\n",
                "mass = -0.15\n",
                &["arm.links[1].mass", "greater than 0"],
            ),
            ("mass = 0.2\n", "mass = 0.0\n", &["arm.links[0].mass"]),
            ("length = 0.05\n", "length = -0.05\n", &["arm.links[2].length"]),
            (
                "inertia = 0.00001\n",
                "inertia = nan\n",
                &["arm.links[2].inertia", "finite"],
            ),
            (
                "com = 0.075\n",
                "com = 0.2\n",
                &["arm.links[1].com", "on the link"],
            ),
            (
                "torque_min = -6.4\n",
                "torque_min = 6.4\n",
                &["arm.links[0].torque_min", "torque_max"],
            ),
            (
                "torque_min = -2.7\n",
                "torque_min = 3.0\n",
                &["arm.links[1].torque_min", "torque_max"],
            ),
            (
                "torque_max = 0.1\n",
                "torque_max = -0.2\n",
                &["arm.links[2]", "torque"],
            ),
            (
                "torque_max = 2.7\n",
                "torque_max = inf\n",
                &["arm.links[1].torque_max", "finite"],
            ),
            ("gravity = 0.0\n", "gravity = nan\n", &["arm.gravity"]),
            ("gravity = 0.0\n", "gravity = -9.81\n", &["arm.gravity"]),
            (
                "radius = 0.005\n",
                "radius = 0.0\n",
                &["path.radius", "greater than 0"],
            ),
            ("radius = 0.005\n", "radius = nan\n", &["path.radius"]),
            ("turns = 1.0\n", "turns = -1.0\n", &["path.turns"]),
            ("    0.25,\n", "    nan,\n", &["path.center[0]", "finite"]),
            (
                "start_angle = 0.0\n",
                "start_angle = inf\n",
                &["path.start_angle"],
            ),
            ("dt = 0.00025\n", "dt = 0.0\n", &["planner.paper.dt"]),
            ("dt = 0.00025\n", "dt = nan\n", &["planner.paper.dt"]),
            ("substeps = 2\n", "substeps = 0\n", &["planner.paper.substeps"]),
            (
                "speed_resolution = 0.002\n",
                "speed_resolution = 0.5\n",
                &["planner.paper.speed_resolution"],
            ),
            (
                "rv_range = [\n    -100.0,\n",
                "rv_range = [\n    200.0,\n",
                &["planner.paper.rv_range"],
            ),
            (
                "tolerance = 0.001\n",
                "tolerance = -0.001\n",
                &["planner.certificate.tolerance"],
            ),
            (
                "periodic = false\n",
                "periodic = true\nturns_extra = 1\n",
                &["turns_extra"],
            ),
            (
                "torque_margin = 0.0\n",
                "torque_margin = 1.0\n",
                &["planner.torque_margin", "[0, 1)"],
            ),
            (
                "torque_margin = 0.0\n",
                "torque_margin = -0.05\n",
                &["planner.torque_margin"],
            ),
            (
                "torque_margin = 0.0\n",
                "torque_margin = nan\n",
                &["planner.torque_margin", "finite"],
            ),
            (
                "torque_margin = 0.0\n",
                "torque_margin = 0.0\n\n[planner.model_error]\nmass = 1.5\n",
                &["planner.model_error.mass", "[0, 1)"],
            ),
            (
                "torque_margin = 0.0\n",
                "torque_margin = 0.0\n\n[planner.model_error]\ninertia = -0.1\n",
                &["planner.model_error.inertia"],
            ),
            (
                "torque_margin = 0.0\n",
                "torque_margin = 0.0\n\n[planner.model_error]\npayload = [0.2, 0.1]\n",
                &["planner.model_error.payload"],
            ),
        ];
        for (from, to, words) in cases {
            assert_names(&refusal(&edited(from, to)), words);
        }
    }

    #[test]
    fn a_model_error_round_trips_and_a_spatial_arm_refuses_it() {
        let mut s = Scenario::paper();
        s.planner.torque_margin = 0.05;
        s.planner.model_error = Some(crate::planar::robust::ModelError {
            payload: Some([0.0, 0.01]),
            ..crate::planar::robust::ModelError::uniform(0.05)
        });
        let back = Scenario::from_toml_str(&s.to_toml_string(), "toml").expect("valid");
        assert_eq!(back, s);
        let unknown = s.to_toml_string().replacen("com = 0.05\n", "comm = 0.05\n", 1);
        assert_names(&refusal(&unknown), &["unknown field", "comm"]);
        let mut spatial = Scenario::panda_circle();
        spatial.planner.model_error = Some(crate::planar::robust::ModelError::uniform(0.05));
        let message = spatial.validate().expect_err("spatial").to_string();
        assert_names(&message, &["planner.model_error", "planar"]);
    }

    #[test]
    fn a_path_out_of_reach_is_refused() {
        // Beyond the outer radius 0.4 m.
        let message = refusal(&edited("    0.25,\n", "    0.5,\n"));
        assert_names(&message, &["path", "out of the arm's reach"]);
        // Through the hole of an arm whose first link is longer than the others together.
        let mut s = Scenario::paper();
        s.arm.links[0].length = 0.3;
        s.arm.links[0].com = 0.15;
        s.path = PathSpec::Circle {
            center: [0.05, 0.0],
            radius: 0.02,
            start_angle: 0.0,
            direction: Direction::Ccw,
            turns: 1.0,
        };
        let message = s.validate().expect_err("in the hole").to_string();
        assert_names(&message, &["path", "out of the arm's reach"]);
        // A line whose ends are reachable but whose middle crosses the hole is caught too.
        let mut holed = Scenario::paper();
        holed.arm.links[0].length = 0.3;
        holed.arm.links[0].com = 0.15;
        holed.path = PathSpec::Line {
            start: [-0.3, 0.05],
            end: [0.3, 0.05],
        };
        let message = holed.validate().expect_err("crosses the hole").to_string();
        assert_names(&message, &["path", "out of the arm's reach"]);
        // A long path that dips into the hole (inner radius 0.1 m) for a few millimetres per turn,
        // between the points a fixed number of samples would look at.
        let circle = |center_x: f64| PathSpec::Circle {
            center: [center_x, 0.0],
            radius: 0.15,
            start_angle: PI + PI / 100.0,
            direction: Direction::Ccw,
            turns: 20.0,
        };
        // 20 turns of 0.94 m: the paper planner's default grid would keep 9 GB of controls and
        // need 5e10 torque evaluations, over the default caps; this test is about reach.
        holed.planner.budget.max_memory_mb = 1e5;
        holed.planner.budget.max_evaluations = 1e12;
        holed.path = circle(0.2501);
        holed.validate().expect("0.1001 m from the base at the closest");
        holed.path = circle(0.2499);
        let message = holed.validate().expect_err("dips into the hole").to_string();
        assert_names(&message, &["path", "out of the arm's reach"]);
    }

    #[test]
    fn a_periodic_plan_needs_a_closed_path() {
        let mut s = Scenario::paper();
        s.planner.periodic = true;
        s.validate().expect("a circle is closed");
        s.path = PathSpec::Arc {
            center: [0.25, 0.0],
            radius: 0.005,
            start_angle: 0.0,
            sweep: 3.0,
        };
        let message = s.validate().expect_err("open").to_string();
        assert_names(&message, &["planner.periodic"]);
    }

    #[test]
    fn malformed_text_is_a_parse_error() {
        for text in [
            edited("mass = 0.15\n", "mass = = 0.15\n"),
            edited("[path]\n", "[path\n"),
            edited("mass = 0.15\n", "mass = \"heavy\"\n"),
            edited("kind = \"circle\"\n", "kind = \"spiral\"\n"),
            String::new(),
        ] {
            match Scenario::from_toml_str(&text, "broken.toml") {
                Err(e @ Error::Parse { .. }) => {
                    assert!(e.is_bad_input());
                    assert!(e.to_string().starts_with("broken.toml: "), "{e}");
                }
                other => panic!("not a parse error: {other:?}\n{text}"),
            }
        }
        let e = Scenario::from_json_str("{\"arm\": ", "broken.json").expect_err("cut short");
        assert!(matches!(e, Error::Parse { .. }), "{e}");
    }

    #[test]
    fn json_is_validated_like_toml() {
        let text = Scenario::paper()
            .to_json_string()
            .replacen("\"mass\": 0.15", "\"mass\": -0.15", 1);
        let message = Scenario::from_json_str(&text, "bad.json")
            .expect_err("negative mass")
            .to_string();
        assert_names(&message, &["arm.links[1].mass"]);
        let text = Scenario::paper().to_json_string().replacen(
            "\"radius\": 0.005",
            "\"radius\": 0.005, \"radiuss\": 1",
            1,
        );
        let message = Scenario::from_json_str(&text, "bad.json")
            .expect_err("unknown")
            .to_string();
        assert_names(&message, &["unknown field", "radiuss"]);
    }

    #[test]
    fn files_are_read_by_extension() {
        let dir = std::env::temp_dir().join(format!("redplan-scenario-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let toml = dir.join("s.toml");
        let json = dir.join("s.json");
        std::fs::write(&toml, Scenario::paper().to_toml_string()).expect("write");
        std::fs::write(&json, Scenario::paper().to_json_string()).expect("write");
        assert_eq!(Scenario::from_file(&toml).expect("toml"), Scenario::paper());
        assert_eq!(Scenario::from_file(&json).expect("json"), Scenario::paper());
        let missing = dir.join("missing.toml");
        match Scenario::from_file(&missing) {
            Err(e @ Error::Io { .. }) => {
                assert!(e.is_bad_input());
                assert!(e.to_string().contains("missing.toml"), "{e}");
            }
            other => panic!("{other:?}"),
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn every_number_survives_the_round_trips_bit_for_bit() {
        // Awkward doubles (long mantissas, tiny and huge exponents) in a field that takes any value.
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut s = Scenario::paper();
        for _ in 0..300 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let x = f64::from_bits(state & !(1 << 63));
            if !x.is_finite() || x <= 0.0 {
                continue;
            }
            s.planner.paper.rv_range = [-x, x];
            let json = Scenario::from_json_str(&s.to_json_string(), "json").expect("json");
            assert_eq!(
                json.planner.paper.rv_range[1].to_bits(),
                x.to_bits(),
                "json: {x:e}"
            );
            let toml = Scenario::from_toml_str(&s.to_toml_string(), "toml").expect("toml");
            assert_eq!(
                toml.planner.paper.rv_range[1].to_bits(),
                x.to_bits(),
                "toml: {x:e}"
            );
        }
    }

    #[test]
    fn chain_segments_are_checked_field_by_field() {
        let text = elaborate().to_toml_string();
        assert_eq!(text.matches("sweep = ").count(), 1, "{text}");
        let unknown = text.replacen("sweep = ", "bulge = 1.0\nsweep = ", 1);
        assert_names(&refusal(&unknown), &["unknown field", "bulge"]);
        let flat = text.replacen("radius = 0.01\n", "radius = 0.0\n", 1);
        assert_names(&refusal(&flat), &["path.segments[1].radius"]);
        let moved = text.replacen("    0.25,\n    0.01,\n", "    0.25,\n    0.02,\n", 1);
        assert_ne!(moved, text);
        assert_names(&refusal(&moved), &["path.segments[1].start", "does not meet"]);
    }
}
