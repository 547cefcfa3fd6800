//! The planner settings of a scenario: which planner, which elbow branches, the paper planner's,
//! the global planner's and the baselines' grids, the certificate's tolerance and the budget.

use std::f64::consts::PI;
use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::budget::BudgetSettings;
use crate::error::{Error, MAX_SECONDS, Result, finite, positive};
use crate::planar::kinematics::Elbow;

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
    /// (docs/design.md, "The paper planner"). 0 keeps every success and tries every state: the paper's exact
    /// procedure, whose work grows with the number of successes.
    pub carried: usize,
}

impl PaperSettings {
    /// Successful speed levels kept as fall-back candidates for the certificate.
    pub const KEPT_LEVELS: usize = 3;
    /// Output substeps per path-finding step.
    pub const OUTPUT_POINTS: usize = 8;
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
    /// With `include_other_planners`: no contenders along the path travelled the other way (the
    /// own search and the greedy there, reversed in time; docs/design.md "The global planner").
    /// Cheaper where the reversal is not the path's mirror image, but a seam and its reversal may
    /// then get different speeds.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub forward_only: bool,
    /// Write a C2 profile (eta'' continuous, docs/design.md "Smooth motion"): the search's C1
    /// winner averaged over a window, at its fastest speed again. Always on when a joint has a
    /// torque-rate limit.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub smooth: bool,
}

impl GlobalSettings {
    /// Output states per stage of the written motion (ends included).
    pub const OUTPUT_POINTS: usize = 8;
    /// Speed rounds (DP at one speed, refinement, new speed) when the torques do not scale with
    /// v^2.
    pub const SPEED_ROUNDS: usize = 6;
    /// Times the rate ranges of the grid may double when the winner runs into their edge.
    pub const WIDENINGS: usize = 2;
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
            forward_only: false,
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

/// Settings of the certificate (docs/design.md, "The certificate").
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

/// Which planner to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PlannerKind {
    /// The seed paper's greedy path finding and speed search.
    Paper,
    /// The resolution-complete bottleneck search with local refinement.
    Global,
    /// The pseudo-inverse controller (k1 = 0) from the best initial orientation.
    Pinv,
    /// A constant hand orientation, the best one.
    Fixed,
}

impl PlannerKind {
    /// Every planner, the default first: the one list the CLI, the plan files and Python take
    /// the names from.
    pub const ALL: [PlannerKind; 4] = [
        PlannerKind::Paper,
        PlannerKind::Global,
        PlannerKind::Pinv,
        PlannerKind::Fixed,
    ];

    /// The name used on the command line, in outputs and in Python.
    pub fn name(self) -> &'static str {
        match self {
            PlannerKind::Paper => "paper",
            PlannerKind::Global => "global",
            PlannerKind::Pinv => "pinv",
            PlannerKind::Fixed => "fixed",
        }
    }

    /// True for the two baselines the planners are measured against (pinv and fixed).
    pub fn is_baseline(self) -> bool {
        matches!(self, PlannerKind::Pinv | PlannerKind::Fixed)
    }
}

impl fmt::Display for PlannerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for PlannerKind {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        PlannerKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = PlannerKind::ALL.iter().map(|k| k.name()).collect();
                Error::invalid("planner", s, format!("must be one of {}", names.join(", ")))
            })
    }
}

/// The paper planner's step for a URDF arm (s), and the fewest steps it takes over a seam at its
/// first speed.
const SPATIAL_DT: f64 = 2e-3;
const SPATIAL_MIN_STEPS: f64 = 100.0;
/// The baselines' samples along a seam: at least every millimetre.
const SPATIAL_SAMPLE_SPACING: f64 = 1e-3;

impl PlannerSettings {
    /// The defaults of a URDF arm on a seam of `seam_length` (m) (docs/spatial.md,
    /// "Budgets"): a spatial pose is a Newton solve on the URDF chain, hundreds of times dearer
    /// than the planar closed form, and its seams are metres rather than millimetres of roll, so
    /// the grids are coarser and the rate ranges smaller than the planar defaults. The paper
    /// planner's step is 2 ms, shorter on a seam it would cross in fewer than 100 steps at its
    /// first speed; the baselines sample the seam at least every millimetre.
    pub fn spatial_budgets(&mut self, seam_length: f64) {
        let speed_start = 0.5;
        self.paper = PaperSettings {
            dt: SPATIAL_DT.min(seam_length / (SPATIAL_MIN_STEPS * speed_start)),
            substeps: 1,
            speed_start,
            speed_step: 0.25,
            speed_resolution: 0.01,
            eta_count: 12,
            rv_count: 5,
            rv_range: [-2.0, 2.0],
            min_successes: 2,
            densify_levels: 1,
            ..self.paper.clone()
        };
        self.global = GlobalSettings {
            stages: 8,
            eta_cells: 24,
            deta_cells: 9,
            deta_range: [-20.0, 20.0],
            controls: 5,
            ddeta_max: 400.0,
            checks_per_stage: 2,
            refine_iterations: 10,
            refine_subdivisions: 2,
            candidates: 1,
            ..self.global.clone()
        };
        self.baseline.eta_count = 48;
        self.baseline.samples = 400.max((seam_length / SPATIAL_SAMPLE_SPACING).ceil() as usize);
    }

    /// Every setting of `[planner.paper]`, `[planner.global]` and `[planner.baseline]` that the
    /// scenario document `written` (as parsed, before defaults) does not give takes its value
    /// from `defaults`; what it gives is kept.
    pub(crate) fn take_unwritten(&mut self, defaults: &PlannerSettings, written: &serde_json::Value) {
        let sections = ["paper", "global", "baseline"];
        let (Ok(mut mine), Ok(theirs)) = (serde_json::to_value(&*self), serde_json::to_value(defaults))
        else {
            return;
        };
        for section in sections {
            let given = written.get("planner").and_then(|p| p.get(section));
            let (Some(mine), Some(theirs)) = (
                mine.get_mut(section).and_then(|v| v.as_object_mut()),
                theirs.get(section).and_then(|v| v.as_object()),
            ) else {
                continue;
            };
            for (key, value) in theirs {
                if given.and_then(|g| g.get(key)).is_none() {
                    mine.insert(key.clone(), value.clone());
                }
            }
        }
        if let Ok(settings) = serde_json::from_value(mine) {
            *self = settings;
        }
    }

    /// Every setting within its stated range (the README lists them), and the step ratios that
    /// set the speed search's length bounded. Counts are bounded so that no arithmetic on them
    /// wraps; the work and memory they add up to are checked by [`crate::scenario::budget`].
    pub(crate) fn validate(&self) -> Result<()> {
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
        within("planner.global.time_budget_s", g.time_budget_s, 1e-3, MAX_SECONDS)?;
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
mod tests {
    use super::PlannerKind;

    #[test]
    fn every_name_parses_back_and_an_unknown_one_lists_them_all() {
        for kind in PlannerKind::ALL {
            assert_eq!(kind.name().parse::<PlannerKind>(), Ok(kind));
        }
        let err = "fastest".parse::<PlannerKind>().unwrap_err();
        assert_eq!(
            err.to_string(),
            "planner: must be one of paper, global, pinv, fixed (got fastest)"
        );
    }
}
