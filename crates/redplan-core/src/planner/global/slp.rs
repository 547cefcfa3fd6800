//! Sequential linear programming on a profile's (eta_0, eta'_0, eta''_1..N): the torques are
//! linearised at every check point, an LP (clarabel) minimises the worst ratio inside a trust
//! region, and a step is kept only when the true worst ratio falls.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT,
    ZeroConeT,
};
use rayon::prelude::*;

use super::Search;
use crate::planar::kinematics::Elbow;
use crate::planar::path::PathPoint;
use crate::planner::profile::{Checks, Orientation, Profile, TorqueModel, advance, close_loop, closure_gap};
use crate::task::{ArmTask, Joints};

/// Rows whose ratio is below this fraction of the worst stay out of the LP.
const ACTIVE_FRACTION: f64 = 0.5;
/// Trust-region radius (in units of the variable scales) at the start, its bounds and factors.
const TRUST_START: f64 = 0.05;
const TRUST_MAX: f64 = 1.0;
const TRUST_MIN: f64 = 1e-7;
/// The LP's gap and feasibility tolerances, without iterative refinement of its linear solves:
/// every step is judged by the true worst ratio afterwards, so a step needs only to point the
/// right way. Clarabel's defaults (1e-8, refinement on) cost a third more CPU on the default
/// scenario for the same speed to eight digits.
const LP_TOLERANCE: f64 = 1e-6;
/// The refinement stops when the LP promises less than this relative decrease of the worst ratio.
const CONVERGED: f64 = 1e-7;

/// Torques and joint rates at one check point, with their derivatives with respect to the
/// orientation state (eta, eta', eta'').
#[derive(Debug, Clone, Copy)]
struct Linearisation<const N: usize> {
    ratio: f64,
    tau: Joints<N>,
    /// d tau_i / d (eta, eta', eta'').
    dtau: [[f64; 3]; N],
    rate: Joints<N>,
    /// d qd_i / d (eta, eta').
    drate: [[f64; 2]; N],
}

/// A check point of a profile: where on the path, and with which orientation.
#[derive(Debug, Clone, Copy)]
struct Site<'p> {
    s: f64,
    point: &'p PathPoint,
    orientation: Orientation,
    elbow: Elbow,
}

fn loads<const N: usize, T: ArmTask<N>>(
    model: &TorqueModel<N, T>,
    site: &Site,
    v: f64,
) -> Option<(Joints<N>, Joints<N>)> {
    let g = model.geometric_state_at(site.s, site.point, &site.orientation, site.elbow)?;
    let tau = model.torques(&g, v);
    Some((tau, g.dq * v))
}

fn linearise<const N: usize, T: ArmTask<N>>(
    model: &TorqueModel<N, T>,
    site: &Site,
    v: f64,
) -> Option<Linearisation<N>> {
    let o = &site.orientation;
    let g = model.geometric_state_at(site.s, site.point, o, site.elbow)?;
    let (tau, rate) = (model.torques(&g, v), g.dq * v);
    let ratio = model.ratio(&g, v);
    let de = 1e-6;
    let dd = 1e-3 * (1.0 + o.deta.abs());
    let da = 1.0 + 1e-3 * o.ddeta.abs();
    let turned = |e: f64| {
        let moved = Site {
            orientation: Orientation { eta: o.eta + e, ..*o },
            ..*site
        };
        loads(model, &moved, v)
    };
    // Other rates at the same eta keep the pose.
    let rates = |d: f64, a: f64| {
        let moved = model.with_rates(&g, site.point, o.deta + d, o.ddeta + a);
        (model.torques(&moved, v), moved.dq * v)
    };
    let (tep, rep) = turned(de)?;
    let (tem, rem) = turned(-de)?;
    // Torques are quadratic in eta' and linear in eta'': these differences are exact.
    let (tdp, rdp) = rates(dd, 0.0);
    let (tdm, rdm) = rates(-dd, 0.0);
    let (tap, _) = rates(0.0, da);
    let mut dtau = [[0.0; 3]; N];
    let mut drate = [[0.0; 2]; N];
    for i in 0..N {
        dtau[i] = [
            (tep[i] - tem[i]) / (2.0 * de),
            (tdp[i] - tdm[i]) / (2.0 * dd),
            (tap[i] - tau[i]) / da,
        ];
        drate[i] = [(rep[i] - rem[i]) / (2.0 * de), (rdp[i] - rdm[i]) / (2.0 * dd)];
    }
    Some(Linearisation {
        ratio,
        tau,
        dtau,
        rate,
        drate,
    })
}

/// Sequential linear programming on the profile at hand speed `v`: minimise the worst ratio over
/// the check points. Returns the best profile met (never worse than the start) and the LPs solved.
pub(super) fn refine<const N: usize, T: ArmTask<N>>(
    search: &Search<N, T>,
    checks: &Checks,
    start: Profile,
    v: f64,
) -> (Profile, u64) {
    let (model, settings) = (&search.model, search.settings);
    let mut profile = start;
    let mut current = checks.ratio(model, &profile, v);
    if !current.is_finite() || settings.refine_iterations == 0 {
        return (profile, 0);
    }
    let step = Step {
        model,
        checks,
        layout: Layout::new(checks, settings.ddeta_max),
        periodic: search.periodic,
        v,
    };
    let mut trust = TRUST_START;
    let mut solved = 0;
    for _ in 0..settings.refine_iterations {
        if trust < TRUST_MIN || search.out_of_time() {
            break;
        }
        let Some(lp) = step.programme(&profile, trust) else {
            break;
        };
        let solution = lp.solve(&step.layout);
        if matches!(solution, Solution::Unavailable) {
            break;
        }
        solved += 1;
        search.progress.advance(1);
        let Solution::Solved(x) = solution else {
            trust *= 0.25;
            continue;
        };
        let predicted = x[step.layout.ir];
        // A linear model that promises nothing more: a local optimum at this resolution.
        if current - predicted <= CONVERGED * current {
            break;
        }
        let trial = step.moved(&profile, &x);
        let ratio = checks.ratio(model, &trial, v);
        if ratio < current {
            let achieved = current - ratio;
            let expected = (current - predicted).max(1e-300);
            profile = trial;
            current = ratio;
            if achieved > 0.5 * expected {
                trust = (trust * 2.0).min(TRUST_MAX);
            }
        } else {
            trust *= 0.25;
        }
    }
    (profile, solved)
}

/// Where the LP's variables sit and their scales: eta'' per stage from `ia`, the knot eta from
/// `ie`, the knot eta' from `id`, and the worst ratio at `ir`; `vars` in all.
#[derive(Debug, Clone, Copy)]
struct Layout {
    n: usize,
    ia: usize,
    ie: usize,
    id: usize,
    ir: usize,
    vars: usize,
    /// eta'' (rad/m^2).
    scale_a: f64,
    /// Knot eta (rad).
    scale_e: f64,
    /// Knot eta' (rad/m).
    scale_d: f64,
}

impl Layout {
    fn new(checks: &Checks, ddeta_max: f64) -> Self {
        let n = checks.stages();
        let length = checks.knots[n];
        Layout {
            n,
            ia: 0,
            ie: n,
            id: 2 * n + 1,
            ir: 3 * n + 2,
            vars: 3 * n + 3,
            scale_a: ddeta_max,
            scale_e: 1.0,
            scale_d: 1.0 / length,
        }
    }
}

/// One refinement step's fixed parts: the torque model, the check points, the LP's layout,
/// whether the motion loops, and the hand speed.
struct Step<'s, 'm, const N: usize, T: ArmTask<N>> {
    model: &'s TorqueModel<'m, N, T>,
    checks: &'s Checks,
    layout: Layout,
    periodic: bool,
    v: f64,
}

impl<const N: usize, T: ArmTask<N>> Step<'_, '_, N, T> {
    /// The check points as (stage, fraction) pairs, stage by stage.
    fn sites(&self) -> Vec<(usize, usize)> {
        let fractions = self.checks.fractions.len();
        (0..self.layout.n)
            .flat_map(|k| (0..fractions).map(move |m| (k, m)))
            .collect()
    }

    /// The linearisation of `profile` at every one of `sites`; `None` when one has no geometric
    /// state.
    fn linearised(&self, profile: &Profile, sites: &[(usize, usize)]) -> Option<Vec<Linearisation<N>>> {
        let checks = self.checks;
        let states = profile.knot_states();
        sites
            .par_iter()
            .map(|&(k, m)| {
                let o = advance(states[k], profile.ddeta[k], checks.fractions[m] * checks.step(k));
                let (s, point) = &checks.points[k][m];
                let site = Site {
                    s: *s,
                    point,
                    orientation: o,
                    elbow: profile.elbow,
                };
                linearise(self.model, &site, self.v)
            })
            .collect()
    }

    /// The LP of one step from `profile` within the trust region `trust`; `None` when a check
    /// point has no geometric state.
    fn programme(&self, profile: &Profile, trust: f64) -> Option<Programme> {
        let sites = self.sites();
        let lin = self.linearised(profile, &sites)?;
        let layout = &self.layout;
        let mut lp = Programme::default();
        self.continuity_rows(&mut lp);
        if self.periodic {
            let (ge, gd) = closure_gap(profile);
            lp.push(
                &[
                    (layout.ie + layout.n, layout.scale_e),
                    (layout.ie, -layout.scale_e),
                ],
                -ge,
            );
            lp.push(
                &[
                    (layout.id + layout.n, layout.scale_d),
                    (layout.id, -layout.scale_d),
                ],
                -gd,
            );
        }
        lp.zero_rows = lp.row;
        self.limit_rows(&mut lp, &sites, &lin);
        // The trust region on the free variables.
        let mut free: Vec<usize> = (0..layout.n).map(|k| layout.ia + k).collect();
        free.extend([layout.ie, layout.id]);
        for &c in &free {
            lp.push(&[(c, 1.0)], trust);
            lp.push(&[(c, -1.0)], trust);
        }
        Some(lp)
    }

    /// Continuity of (eta, eta') at every knot.
    fn continuity_rows(&self, lp: &mut Programme) {
        let Layout {
            n,
            ia,
            ie,
            id,
            scale_a,
            scale_e,
            scale_d,
            ..
        } = self.layout;
        for k in 0..n {
            let h = self.checks.step(k);
            lp.push(
                &[
                    (ie + k + 1, scale_e),
                    (ie + k, -scale_e),
                    (id + k, -h * scale_d),
                    (ia + k, -0.5 * h * h * scale_a),
                ],
                0.0,
            );
            lp.push(
                &[(id + k + 1, scale_d), (id + k, -scale_d), (ia + k, -h * scale_a)],
                0.0,
            );
        }
    }

    /// Torque and joint-speed rows near the worst, on the side of the limit each is on.
    fn limit_rows(&self, lp: &mut Programme, sites: &[(usize, usize)], lin: &[Linearisation<N>]) {
        let Layout {
            ia,
            ie,
            id,
            ir,
            scale_a,
            scale_e,
            scale_d,
            ..
        } = self.layout;
        let worst = lin.iter().fold(0.0_f64, |w, l| w.max(l.ratio));
        let threshold = ACTIVE_FRACTION * worst;
        for (&(k, m), l) in sites.iter().zip(lin) {
            let ds = self.checks.fractions[m] * self.checks.step(k);
            let chain = |g: [f64; 3]| -> [(usize, f64); 3] {
                [
                    (ia + k, (g[0] * 0.5 * ds * ds + g[1] * ds + g[2]) * scale_a),
                    (ie + k, g[0] * scale_e),
                    (id + k, (g[0] * ds + g[1]) * scale_d),
                ]
            };
            for (i, link) in self.model.limits().iter().enumerate() {
                if link.torque_ratio(l.tau[i]) >= threshold {
                    let limit = if l.tau[i] >= 0.0 {
                        link.torque_max
                    } else {
                        -link.torque_min
                    };
                    let sign = if l.tau[i] >= 0.0 { 1.0 } else { -1.0 };
                    let e = chain(l.dtau[i]).map(|(c, x)| (c, sign * x / limit));
                    lp.push(&[e[0], e[1], e[2], (ir, -1.0)], -sign * l.tau[i] / limit);
                }
                if let Some(vmax) = link.velocity_max
                    && l.rate[i].abs() / vmax >= threshold
                {
                    let sign = if l.rate[i] >= 0.0 { 1.0 } else { -1.0 };
                    let g = [l.drate[i][0], l.drate[i][1], 0.0];
                    let e = chain(g).map(|(c, x)| (c, sign * x / vmax));
                    lp.push(&[e[0], e[1], e[2], (ir, -1.0)], -sign * l.rate[i] / vmax);
                }
            }
        }
    }

    /// `profile` moved by the LP's solution `x` (loop closed again for a periodic motion).
    fn moved(&self, profile: &Profile, x: &[f64]) -> Profile {
        let layout = &self.layout;
        let mut trial = profile.clone();
        trial.eta0 += x[layout.ie] * layout.scale_e;
        trial.deta0 += x[layout.id] * layout.scale_d;
        for k in 0..layout.n {
            trial.ddeta[k] += x[layout.ia + k] * layout.scale_a;
        }
        if self.periodic {
            // Remove the linearisation's rounding from the loop's closure.
            close_loop(&mut trial);
        }
        trial
    }
}

/// An LP's constraints as triplets of A and the right-hand side b: A x + s = b, s in the cones
/// (the first `zero_rows` rows equalities, the rest inequalities).
#[derive(Debug, Default)]
struct Programme {
    rows: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
    b: Vec<f64>,
    row: usize,
    zero_rows: usize,
}

/// What solving an LP gave.
enum Solution {
    /// The solver could not be set up.
    Unavailable,
    /// Solved, but neither to optimality nor nearly.
    Failed,
    /// The optimal point.
    Solved(Vec<f64>),
}

impl Programme {
    /// Appends the row `entries . x + s = rhs` (zero entries left out).
    fn push(&mut self, entries: &[(usize, f64)], rhs: f64) {
        for &(c, x) in entries {
            if x != 0.0 {
                self.rows.push(self.row);
                self.cols.push(c);
                self.vals.push(x);
            }
        }
        self.b.push(rhs);
        self.row += 1;
    }

    /// Minimises the worst ratio (variable `ir` of `layout`) subject to the rows.
    fn solve(self, layout: &Layout) -> Solution {
        let vars = layout.vars;
        let nonneg_rows = self.row - self.zero_rows;
        let a = CscMatrix::new_from_triplets(self.row, vars, self.rows, self.cols, self.vals);
        let p = CscMatrix::<f64>::zeros((vars, vars));
        let mut q = vec![0.0; vars];
        q[layout.ir] = 1.0;
        let cones: Vec<SupportedConeT<f64>> = vec![ZeroConeT(self.zero_rows), NonnegativeConeT(nonneg_rows)];
        let Ok(lp_settings) = DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(100)
            .tol_gap_abs(LP_TOLERANCE)
            .tol_gap_rel(LP_TOLERANCE)
            .tol_feas(LP_TOLERANCE)
            .iterative_refinement_enable(false)
            .build()
        else {
            return Solution::Unavailable;
        };
        let Ok(mut solver) = DefaultSolver::new(&p, &q, &a, &self.b, &cones, lp_settings) else {
            return Solution::Unavailable;
        };
        solver.solve();
        if !matches!(
            solver.solution.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        ) {
            return Solution::Failed;
        }
        Solution::Solved(solver.solution.x)
    }
}
