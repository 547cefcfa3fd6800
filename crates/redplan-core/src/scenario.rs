//! Scenarios: the arm, its path and the planner settings, as read from TOML or JSON.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::arm::{Arm, finite, positive};
use crate::error::{Error, Result};
use crate::kinematics::Elbow;
use crate::path::{Path, PathSpec};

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
    /// Planner settings; every field has a default.
    #[serde(default)]
    pub planner: PlannerSettings,
}

fn default_name() -> String {
    "unnamed".to_string()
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
}

impl Default for PaperSettings {
    fn default() -> Self {
        PaperSettings {
            dt: 2.5e-4,
            substeps: 2,
            propagation: Propagation::Exact,
            speed_start: 0.5,
            speed_step: 0.1,
            speed_resolution: 0.002,
            eta_count: 48,
            rv_count: 41,
            rv_range: [-100.0, 100.0],
            min_successes: 8,
            densify_levels: 3,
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
    /// Paths per elbow branch refined from the screening search, from distinct start orientations.
    pub candidates: usize,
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
            refine_iterations: 40,
            refine_subdivisions: 8,
            candidates: 2,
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

/// Settings of the certificate (DESIGN.md sect. 4).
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
            planner: PlannerSettings::default(),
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
        let scenario: Scenario = serde_json::from_str(text).map_err(|e| Error::Parse {
            source_name: source_name.to_string(),
            message: e.to_string(),
        })?;
        scenario.validate()?;
        Ok(scenario)
    }

    /// Reads a `.json` file as JSON and anything else as TOML.
    pub fn from_file(path: impl AsRef<std::path::Path>) -> Result<Self> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| Error::Io {
            path: name.clone(),
            message: e.to_string(),
        })?;
        if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"))
        {
            Self::from_json_str(&text, &name)
        } else {
            Self::from_toml_str(&text, &name)
        }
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

    /// The path, built and checked.
    pub fn build_path(&self) -> Result<Path> {
        Path::from_spec(&self.path, "path")
    }

    /// Checks every field, the path's geometry and that the arm reaches every point of the path.
    pub fn validate(&self) -> Result<()> {
        self.arm.validate("arm")?;
        let path = self.build_path()?;
        check_reach(&self.arm, &path)?;
        if self.planner.periodic && !path.is_closed() {
            return Err(Error::invalid(
                "planner.periodic",
                true,
                "a periodic motion needs a closed path (its end must meet its start with the same tangent)",
            ));
        }
        self.planner.validate()
    }
}

/// Samples per path metre at which reach is checked, and the least number of samples.
const REACH_SAMPLES_MIN: usize = 2000;

fn check_reach(arm: &Arm, path: &Path) -> Result<()> {
    let (min_reach, max_reach) = arm.reach();
    // A margin keeps the path off the workspace boundary, where the arm is singular.
    let margin = 1e-6;
    let n = REACH_SAMPLES_MIN;
    for k in 0..=n {
        let s = path.length() * k as f64 / n as f64;
        let p = path.at(s).position;
        let distance = p.norm();
        if distance > max_reach - margin || distance < min_reach + margin {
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
    fn validate(&self) -> Result<()> {
        let p = &self.paper;
        positive("planner.paper.dt", p.dt)?;
        at_least("planner.paper.substeps", p.substeps, 1)?;
        positive("planner.paper.speed_start", p.speed_start)?;
        positive("planner.paper.speed_step", p.speed_step)?;
        positive("planner.paper.speed_resolution", p.speed_resolution)?;
        if p.speed_resolution > p.speed_step {
            return Err(Error::invalid(
                "planner.paper.speed_resolution",
                p.speed_resolution,
                format!("must not exceed speed_step = {}", p.speed_step),
            ));
        }
        at_least("planner.paper.eta_count", p.eta_count, 1)?;
        at_least("planner.paper.rv_count", p.rv_count, 1)?;
        range("planner.paper.rv_range", p.rv_range)?;
        at_least("planner.paper.min_successes", p.min_successes, 1)?;
        let g = &self.global;
        at_least("planner.global.stages", g.stages, 2)?;
        at_least("planner.global.eta_cells", g.eta_cells, 2)?;
        at_least("planner.global.deta_cells", g.deta_cells, 1)?;
        range("planner.global.deta_range", g.deta_range)?;
        at_least("planner.global.controls", g.controls, 1)?;
        positive("planner.global.ddeta_max", g.ddeta_max)?;
        at_least("planner.global.checks_per_stage", g.checks_per_stage, 1)?;
        at_least(
            "planner.global.refine_subdivisions",
            g.refine_subdivisions,
            1,
        )?;
        let b = &self.baseline;
        at_least("planner.baseline.eta_count", b.eta_count, 1)?;
        at_least("planner.baseline.samples", b.samples, 2)?;
        let c = &self.certificate;
        finite("planner.certificate.tolerance", c.tolerance)?;
        if !(0.0..0.1).contains(&c.tolerance) {
            return Err(Error::invalid(
                "planner.certificate.tolerance",
                c.tolerance,
                "must be in [0, 0.1)",
            ));
        }
        Ok(())
    }
}

fn at_least(field: &str, value: usize, min: usize) -> Result<()> {
    if value >= min {
        Ok(())
    } else {
        Err(Error::invalid(
            field,
            value,
            format!("must be at least {min}"),
        ))
    }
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
