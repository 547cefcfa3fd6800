//! Taylor forms shared by the cells of one block, a column and a segment of a stage
//! (docs/bound.md, "Column forms").
//!
//! At hand speed v the torque is v^2 (a + c eta'') + g, and a is a quadratic in eta' (rho) whose
//! coefficients depend on (s, eta) alone, like c and g ([`super::model`]: the rates are affine
//! in rho, the accelerations and the Newton-Euler terms quadratic). So each end of a joint's
//! admitted eta'', ((T - g) kappa - a) / c, is
//!
//!   T kappa (1 / c) - kappa (g / c) - A0 / c - (A1 / c) rho - (A2 / c) rho^2,
//!
//! five functions of (s, eta) with rho exact. Their second derivatives are enclosed once over a
//! block (with the first derivatives, for the mixed terms in rho), their values and gradients at
//! its centre, and every cell and substep there reuses them: a box's Taylor form is the
//! combination at the centre of the block under its middle, with the remainder over the blocks
//! the box spans. The coefficients are enclosed as such ([`model::enclose_in_rate`]: each power
//! of rho carried through the model separately), so the rho terms add no width of their own.

use std::collections::HashMap;
use std::f64::consts::{PI, TAU};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, RwLock};

use super::dual::{Dual, Dual2, Scalar, pair};
use super::interval::Interval;
use super::model::{self, Enclosure, InRate};
use super::{Admitted, Limits, Problem, Slope, SpeedRange, admissible, path_jet, path_jet2};

/// A stage is cut into segments about as long as the path over which an eta' of a quarter of
/// the grid's range moves eta by this many cells (a substep's length there, roughly): each
/// segment and column has its own forms.
const SEGMENT_CELLS: f64 = 4.0;
/// Segments per stage at most.
const MAX_SEGMENTS: usize = 16;
/// Blocks kept at most per grid and elbow (about 2.5 kB each): beyond it the grid's blocks are
/// dropped and found again when asked, so a long run on fine grids stays within bounded memory
/// (a block is a pure function of the grid, so dropping it changes no result).
const MAX_BLOCKS: usize = 1 << 15;
/// Columns of blocks around the circle at least (a grid of fewer cells has several columns of
/// blocks per column of cells): the forms pay where a box spans a few narrow blocks, and a
/// column much wider than the box would loosen its remainder. A grid of this many cells or more
/// has one column of blocks per column of cells: on the default's coarse start (256 cells
/// around) two per cell built four times the blocks (half as wide, and segments half as long)
/// for no tighter sets.
const MIN_COLUMNS: usize = 256;
/// Columns a box may span; a wider one is enclosed directly (the caller's fallback).
const MAX_SPAN: i64 = 6;
/// Margin (rad) by which a column is widened, and by which a centre moved by whole turns may
/// differ from the one its forms were found at.
const MARGIN: f64 = 1e-12;

/// The five functions of one joint: 1 / c, g / c, A0 / c, A1 / c, A2 / c.
const FORMS: usize = 5;

/// A function of (s, eta) over a column and stage: values, first and second derivatives
/// (ss, s eta, eta eta).
#[derive(Debug, Clone, Copy)]
struct Over {
    v: Interval,
    d: [Interval; 2],
    h: [Interval; 3],
}

impl Over {
    fn of(x: Dual2) -> Self {
        Over {
            v: x.v,
            d: [x.d[0], x.d[1]],
            h: [x.h[pair(0, 0)], x.h[pair(0, 1)], x.h[pair(1, 1)]],
        }
    }

    fn hull(self, o: Over) -> Over {
        Over {
            v: self.v.hull(o.v),
            d: std::array::from_fn(|k| self.d[k].hull(o.d[k])),
            h: std::array::from_fn(|k| self.h[k].hull(o.h[k])),
        }
    }
}

/// A function of (s, eta) at a point: value and gradient.
#[derive(Debug, Clone, Copy)]
struct At {
    v: Interval,
    d: [Interval; 2],
}

impl At {
    fn of(x: Dual) -> Self {
        At {
            v: x.v,
            d: [x.d[0], x.d[1]],
        }
    }
}

/// One joint's forms over a block (a segment of a stage and a column), when c keeps its sign
/// there: over the block, and at its centre.
#[derive(Debug, Clone)]
struct JointForms {
    over: [Over; FORMS],
    at: [At; FORMS],
}

/// What the plain enclosure of a box needs, over the block: per joint A0, A1, A2, c,
/// g and the joint rate's two coefficients (q' = Q0 + Q1 rho).
#[derive(Debug, Clone, Copy)]
struct Plain {
    a: [[Interval; 3]; 3],
    c: [Interval; 3],
    g: [Interval; 3],
    qd: [[Interval; 2]; 3],
}

impl Plain {
    fn hull(self, o: Plain) -> Plain {
        let h3 = |x: [Interval; 3], y: [Interval; 3]| std::array::from_fn(|k| x[k].hull(y[k]));
        Plain {
            a: std::array::from_fn(|i| h3(self.a[i], o.a[i])),
            c: h3(self.c, o.c),
            g: h3(self.g, o.g),
            qd: std::array::from_fn(|i| [self.qd[i][0].hull(o.qd[i][0]), self.qd[i][1].hull(o.qd[i][1])]),
        }
    }
}

/// A block's forms.
#[derive(Debug, Clone)]
struct Block {
    plain: Plain,
    joints: [Option<JointForms>; 3],
}

/// The forms of every block of one grid on one elbow branch, found when first asked.
#[derive(Debug)]
pub struct Columns {
    nx: usize,
    dx: f64,
    knots: Vec<f64>,
    segments: usize,
    sign: f64,
    /// By stage, the blocks found so far. Sparse: a fine grid touches few of its blocks.
    blocks: Vec<RwLock<Found>>,
    /// Blocks kept, and at most.
    kept: AtomicUsize,
    cap: usize,
}

/// The blocks of a stage found so far, by (segment, column); `None` where the model is undefined
/// somewhere in the block.
type Found = HashMap<(usize, usize), Arc<Option<Block>>>;

/// A grid as the forms see it: the elbow's sign, the columns, the eta' range and the stage
/// boundaries (bits).
type GridKey = (u64, usize, u64, Vec<u64>);

/// The forms of the grids a proof has used, shared by its passes and speeds.
#[derive(Debug, Clone, Default)]
pub struct Cache {
    grids: Arc<Mutex<HashMap<GridKey, Arc<Columns>>>>,
    /// Blocks kept per grid ([`MAX_BLOCKS`] when `None`; the tests set a small one).
    cap: Option<usize>,
}

impl Cache {
    /// The forms of the grid of `nx` columns over |eta'| <= `ymax` and these stages on the
    /// elbow of `sign`.
    pub fn columns(&self, nx: usize, ymax: f64, knots: &[f64], sign: f64) -> Arc<Columns> {
        let key = (
            sign.to_bits(),
            nx,
            ymax.to_bits(),
            knots.iter().map(|k| k.to_bits()).collect(),
        );
        let mut grids = self.grids.lock().unwrap_or_else(|e| e.into_inner());
        grids
            .entry(key)
            .or_insert_with(|| {
                let nx = nx.max(MIN_COLUMNS);
                let dx = TAU / nx as f64;
                let longest = knots.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
                let segment = SEGMENT_CELLS * dx / (0.25 * ymax);
                let segments = ((longest / segment).ceil() as usize).clamp(1, MAX_SEGMENTS);
                Arc::new(Columns {
                    nx,
                    dx,
                    knots: knots.to_vec(),
                    segments,
                    sign,
                    blocks: (1..knots.len()).map(|_| RwLock::default()).collect(),
                    kept: AtomicUsize::new(0),
                    cap: self.cap.unwrap_or(MAX_BLOCKS),
                })
            })
            .clone()
    }
}

/// An end of a joint's admitted eta'' as its Taylor form over a box and its range there.
pub(super) struct End {
    pub(super) slope: Slope,
    pub(super) range: Interval,
}

impl Columns {
    /// The centre of column i (in the turn [-pi, pi)).
    fn column_centre(&self, i: usize) -> f64 {
        -PI + (i as f64 + 0.5) * self.dx
    }

    /// Segment p of stage k, widened by a relative 1e-9 of the stage against the rounding of
    /// [`Columns::segment_of`], within the stage.
    fn segment(&self, k: usize, p: usize) -> (f64, f64) {
        let (s0, s1) = (self.knots[k], self.knots[k + 1]);
        let at = |q: usize| s0 + (s1 - s0) * q as f64 / self.segments as f64;
        let slack = 1e-9 * (s1 - s0);
        ((at(p) - slack).max(s0), (at(p + 1) + slack).min(s1))
    }

    /// The segment of stage k holding s.
    fn segment_of(&self, k: usize, s: f64) -> usize {
        let (s0, s1) = (self.knots[k], self.knots[k + 1]);
        (((s - s0) / (s1 - s0) * self.segments as f64).floor().max(0.0) as usize).min(self.segments - 1)
    }

    /// The middle of segment p of stage k (its forms' centre in s).
    fn segment_centre(&self, k: usize, p: usize) -> f64 {
        let (s0, s1) = (self.knots[k], self.knots[k + 1]);
        s0 + (s1 - s0) * (p as f64 + 0.5) / self.segments as f64
    }

    /// The forms of a block, found when first asked (a pure function of the block, so which
    /// thread finds it first, or whether it was dropped and found again, does not matter);
    /// `None` inside where the model is undefined somewhere in it.
    fn block(&self, problem: &Problem, k: usize, p: usize, i: usize) -> Arc<Option<Block>> {
        let stage = &self.blocks[k];
        if let Some(b) = stage.read().unwrap_or_else(|e| e.into_inner()).get(&(p, i)) {
            return b.clone();
        }
        if self.kept.fetch_add(1, Ordering::Relaxed) >= self.cap {
            for other in &self.blocks {
                other.write().unwrap_or_else(|e| e.into_inner()).clear();
            }
            self.kept.store(1, Ordering::Relaxed);
        }
        let found = Arc::new(self.find(problem, k, p, i));
        let mut stage = stage.write().unwrap_or_else(|e| e.into_inner());
        stage.entry((p, i)).or_insert(found).clone()
    }

    /// The forms of segment p of stage k and column i; `None` where the model is undefined
    /// somewhere.
    fn find(&self, problem: &Problem, k: usize, p: usize, i: usize) -> Option<Block> {
        let arm = &problem.arm;
        let (a, b) = self.segment(k, p);
        let eta = Interval::new(-PI + i as f64 * self.dx, -PI + (i + 1) as f64 * self.dx).inflate(MARGIN);
        let jet2 = path_jet2(problem.path, a, b);
        let over = model::enclose_in_rate(arm, self.sign, &jet2, Dual2::variable(eta, 1))?;
        let s = self.segment_centre(k, p);
        let jet = path_jet(problem.path, s, s);
        let centre = Dual::variable(Interval::point(self.column_centre(i)), 1);
        let at = model::enclose_in_rate(arm, self.sign, &jet, centre)?;
        let plain = Plain {
            a: over.a.map(|a| a.map(|x| x.v)),
            c: over.c.map(|c| c.v),
            g: over.g.map(|g| g.v),
            qd: over.qd.map(|q| q.map(|x| x.v)),
        };
        // 1 / c, g / c and the coefficients of a over c.
        fn forms<S: Scalar>(e: &InRate<S>, j: usize) -> [S; FORMS] {
            let c = e.c[j];
            let [a0, a1, a2] = e.a[j];
            [c.recip(), e.g[j] / c, a0 / c, a1 / c, a2 / c]
        }
        let joints = std::array::from_fn(|j| {
            let c = plain.c[j];
            if !(c.lo > 0.0 || c.hi < 0.0) {
                return None;
            }
            Some(JointForms {
                over: forms(&over, j).map(Over::of),
                at: forms(&at, j).map(At::of),
            })
        });
        Some(Block { plain, joints })
    }

    /// The eta'' admitted in the box (the stretch `s` of stage k) x `eta` x `rate`, as
    /// [`super::admitted_taylor`] gives it, from the column forms: `Ok(None)` when none is
    /// admitted, `Err(())` when the box spans too many columns or the model is undefined in one
    /// (the caller encloses the box itself).
    #[allow(clippy::result_unit_err)]
    pub fn admitted(
        &self,
        problem: &Problem,
        speed: &SpeedRange,
        k: usize,
        s: (f64, f64),
        eta: Interval,
        rate: Interval,
    ) -> Result<Option<Admitted>, ()> {
        if !(eta.is_bounded() && rate.is_bounded()) {
            return Err(());
        }
        let column_of = |x: f64| ((x + PI) / self.dx).floor() as i64;
        let (first, last) = (column_of(eta.lo), column_of(eta.hi));
        if last - first + 1 > MAX_SPAN {
            return Err(());
        }
        let nx = self.nx as i64;
        let segments = self.segment_of(k, s.0)..=self.segment_of(k, s.1);
        // The expansion point: the centre of the block under the box's middle, the middle of
        // the rate.
        let centre_segment = self
            .segment_of(k, 0.5 * (s.0 + s.1))
            .clamp(*segments.start(), *segments.end());
        let centre_column = column_of(eta.mid()).clamp(first, last);
        let mut plain: Option<Plain> = None;
        let mut over: [Option<[Over; FORMS]>; 3] = [None; 3];
        let mut signed = [true; 3];
        let mut at_centre = None;
        for p in segments {
            for col in first..=last {
                let found = self.block(problem, k, p, col.rem_euclid(nx) as usize);
                if (p, col) == (centre_segment, centre_column) {
                    at_centre = Some(found.clone());
                }
                let block = found.as_ref().as_ref().ok_or(())?;
                plain = Some(plain.map_or(block.plain, |x| x.hull(block.plain)));
                for j in 0..3 {
                    match (&block.joints[j], over[j]) {
                        (None, _) => signed[j] = false,
                        (Some(f), None) => over[j] = Some(f.over),
                        (Some(f), Some(o)) => over[j] = Some(std::array::from_fn(|n| o[n].hull(f.over[n]))),
                    }
                }
            }
        }
        let (Some(plain), Some(found)) = (plain, at_centre) else {
            return Err(());
        };
        let r2 = rate.sqr();
        let enc = Enclosure {
            a: plain.a.map(|[a0, a1, a2]| a0 + a1 * rate + a2 * r2),
            c: plain.c,
            g: plain.g,
            qd: plain.qd.map(|[q0, q1]| q0 + q1 * rate),
        };
        let Some(u) = admissible(&enc, &problem.limits, speed, Interval::point(1.0)) else {
            return Ok(None);
        };
        let turn = centre_column.div_euclid(nx);
        let canonical = centre_column.rem_euclid(nx) as usize;
        let centre_eta = self.column_centre(canonical) + turn as f64 * TAU;
        let centre = [self.segment_centre(k, centre_segment), centre_eta, rate.mid()];
        let range = [Interval::new(s.0, s.1), eta, rate];
        let mut offsets: [Interval; 3] = std::array::from_fn(|n| range[n] - centre[n]);
        // A centre moved by whole turns is within rounding of the one its forms were found at.
        let moved = if turn != 0 { MARGIN } else { 0.0 };
        offsets[1] = offsets[1].inflate(moved);
        let mut admitted = Admitted {
            u,
            centre,
            range,
            upper: [None; 3],
            lower: [None; 3],
        };
        if !u.is_bounded() {
            return Ok(Some(admitted));
        }
        let block = found.as_ref().as_ref().ok_or(())?;
        let terms = remainder_terms(offsets);
        let kappa = speed.kappa.hi;
        let limits = &problem.limits;
        let mut u = u;
        for j in 0..3 {
            let (Some(over), Some(forms), true) = (over[j], &block.joints[j], signed[j]) else {
                continue;
            };
            // The ends T kappa (1/c) - kappa (g/c) - (p0 + p1 rho + p2 rho^2): at kappa = 0, and
            // at the largest kappa for each limit T.
            let at = &forms.at;
            let q = Pieces::quadratic(&over[2..], &at[2..], centre[2], rate);
            let ic = Pieces::flat(&over[0], &at[0]);
            let gc = Pieces::flat(&over[1], &at[1]);
            let pt = Interval::point;
            let at_kappa = q.neg().plus(-pt(kappa), &gc);
            let ends = (
                q.neg().end(offsets, &terms, moved),
                at_kappa
                    .plus(pt(limits.lo[j]) * pt(kappa), &ic)
                    .end(offsets, &terms, moved),
                at_kappa
                    .plus(pt(limits.hi[j]) * pt(kappa), &ic)
                    .end(offsets, &terms, moved),
            );
            let (joint_u, upper, lower) = joint_bounds(limits, j, plain.c[j], plain.g[j], ends);
            u = match u.intersect(joint_u) {
                Some(u) => u,
                None => return Ok(None),
            };
            admitted.upper[j] = upper;
            admitted.lower[j] = lower;
        }
        admitted.u = u;
        Ok(Some(admitted))
    }
}

/// A function of (s, eta, eta') over a box in the pieces of its Taylor form about the centre:
/// value and gradient there, second derivatives (indexed by [`pair`]) and values over the box.
/// The ends of a joint are linear combinations of such pieces, and so are their forms.
#[derive(Debug, Clone, Copy)]
struct Pieces {
    v: Interval,
    d: [Interval; 3],
    h: [Interval; 6],
    plain: Interval,
}

impl Pieces {
    /// A form of (s, eta) alone.
    fn flat(over: &Over, at: &At) -> Pieces {
        let z = Interval::point(0.0);
        Pieces {
            v: at.v,
            d: [at.d[0], at.d[1], z],
            h: [over.h[0], over.h[1], z, over.h[2], z, z],
            plain: over.v,
        }
    }

    /// p0 + p1 rho + p2 rho^2 about the rate `rho` over the rates `rate`: the rho terms exact.
    fn quadratic(over: &[Over], at: &[At], rho: f64, rate: Interval) -> Pieces {
        let (rc, rc2) = (Interval::point(rho), Interval::point(rho).sqr());
        let r2 = rate.sqr();
        let (o, a) = (over, at);
        let at_c = |f: &dyn Fn(&At) -> Interval| f(&a[0]) + f(&a[1]) * rc + f(&a[2]) * rc2;
        let over_b = |f: &dyn Fn(&Over) -> Interval| f(&o[0]) + f(&o[1]) * rate + f(&o[2]) * r2;
        Pieces {
            v: at_c(&|x| x.v),
            d: [at_c(&|x| x.d[0]), at_c(&|x| x.d[1]), a[1].v + a[2].v * rc * 2.0],
            h: [
                over_b(&|x| x.h[0]),
                over_b(&|x| x.h[1]),
                o[1].d[0] + o[2].d[0] * rate * 2.0,
                over_b(&|x| x.h[2]),
                o[1].d[1] + o[2].d[1] * rate * 2.0,
                o[2].v * 2.0,
            ],
            plain: over_b(&|x| x.v),
        }
    }

    /// self + k x.
    fn plus(self, k: Interval, x: &Pieces) -> Pieces {
        Pieces {
            v: self.v + k * x.v,
            d: std::array::from_fn(|n| self.d[n] + k * x.d[n]),
            h: std::array::from_fn(|n| self.h[n] + k * x.h[n]),
            plain: self.plain + k * x.plain,
        }
    }

    fn neg(self) -> Pieces {
        Pieces {
            v: -self.v,
            d: self.d.map(|x| -x),
            h: self.h.map(|x| -x),
            plain: -self.plain,
        }
    }

    /// The Taylor form over the box of `offsets` (the box minus the centre; `terms` their
    /// products, [`remainder_terms`]) and the range it gives there, cut by the plain enclosure;
    /// the value widened by `moved` times the slope in eta (a centre moved by whole turns).
    fn end(&self, offsets: [Interval; 3], terms: &[Interval; 6], moved: f64) -> End {
        let mut rest = Interval::point(0.0);
        for k in 0..3 {
            for l in k..3 {
                rest = rest + self.h[pair(k, l)] * terms[pair(k, l)];
            }
        }
        let e = self.d[1];
        let value = (self.v + rest).inflate(moved * e.lo.abs().max(e.hi.abs()));
        let range = (0..3).fold(value, |f, n| f + self.d[n] * offsets[n]);
        End {
            slope: Slope { value, slope: self.d },
            range: range.intersect(self.plain).unwrap_or(self.plain),
        }
    }
}

/// The second-order terms of a Taylor remainder over the box of `offsets`, by [`pair`]: d_k^2 / 2
/// and d_k d_l (the same for every end of every joint of a box, so found once).
fn remainder_terms(offsets: [Interval; 3]) -> [Interval; 6] {
    let mut terms = [Interval::point(0.0); 6];
    for k in 0..3 {
        for l in k..3 {
            terms[pair(k, l)] = if k == l {
                offsets[k].sqr() * 0.5
            } else {
                offsets[k] * offsets[l]
            };
        }
    }
    terms
}

/// A joint's admitted eta'' from its three ends (kappa = 0; each limit at the largest kappa):
/// their hull, and the affine bounds above and below (the end that is extreme over kappa in
/// [0, K], where the sign of (T - g) / c over the box decides it).
pub(super) fn joint_bounds(
    limits: &Limits,
    j: usize,
    c: Interval,
    g: Interval,
    (at_zero, at_lo, at_hi): (End, End, End),
) -> (Interval, Option<Slope>, Option<Slope>) {
    let joint = at_zero.range.hull(at_lo.range).hull(at_hi.range);
    let (up, down) = if c.lo > 0.0 {
        ((limits.hi[j], &at_hi), (limits.lo[j], &at_lo))
    } else {
        ((limits.lo[j], &at_lo), (limits.hi[j], &at_hi))
    };
    let pick = |(t, at_k): (f64, &End), rising: bool| {
        let q = (Interval::point(t) - g) / c;
        if (rising && q.lo > 0.0) || (!rising && q.hi < 0.0) {
            Some(at_k.slope)
        } else if (rising && q.hi < 0.0) || (!rising && q.lo > 0.0) {
            Some(at_zero.slope)
        } else {
            None
        }
    };
    (joint, pick(up, true), pick(down, false))
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use crate::bound::testing::{alternate_elbow, heavier, planar_task, point_admitted, problem_of, uniform};
    use crate::bound::{Stretch, admitted_taylor, knots};
    use crate::planner::profile::TorqueModel;
    use crate::scenario::Scenario;

    /// On random boxes of a 512-column, 64-stage grid (a substep's stretch, up to three columns,
    /// a band of eta'), with and without gravity and with joint speed limits: every eta'' the
    /// planners' own model admits at a point of the box, at a speed of the range, lies in the
    /// column forms' interval and under (over) each joint's affine bound there; a box the forms
    /// call dead admits none. On most boxes the forms are about as tight as the box's own Taylor
    /// forms ([`admitted_taylor`]), and a grid that drops its blocks and finds them again gives
    /// the same forms bit for bit.
    #[test]
    fn the_column_forms_hold_every_admitted_eta_acceleration() {
        let mut lcg = uniform(29);
        for (gravity, vmax) in [(0.0, None), (9.81, None), (0.0, Some(20.0))] {
            let mut scenario = Scenario::paper();
            scenario.arm.planar_mut().expect("a planar arm").gravity = gravity;
            if let Some(v) = vmax {
                scenario
                    .arm
                    .planar_mut()
                    .expect("a planar arm")
                    .links
                    .iter_mut()
                    .for_each(|l| l.velocity_max = Some(v));
            }
            let path = scenario.build_path().unwrap();
            let task = planar_task(&scenario, &path);
            let tm = TorqueModel::new(&task, &path);
            let problem = problem_of(&scenario, &path);
            let (nx, knots) = (512, knots(&path, 64));
            // The same forms from a grid that keeps 8 blocks at most (dropped and found again).
            let small = Cache {
                cap: Some(8),
                ..Cache::default()
            };
            let dx = TAU / nx as f64;
            let (mut points, mut boxes, mut near) = (0, 0, 0);
            for trial in 0..2000 {
                let elbow = alternate_elbow(trial);
                let columns = problem.columns.columns(nx, 400.0, &knots, elbow.sign());
                let v_min = 0.8 + 0.6 * lcg();
                let speed = SpeedRange::from(v_min);
                let k = (lcg() * 64.0) as usize;
                let (s0, s1) = (knots[k], knots[k + 1]);
                let a = s0 + (s1 - s0) * 0.9 * lcg();
                let s = (a, (a + (s1 - s0) * 0.5 * lcg()).min(s1));
                // Past the turn now and then: the forms of a column hold it a turn away.
                let turn = [0.0, 0.0, TAU, -TAU][trial % 4];
                let e0 = -PI + TAU * lcg();
                let eta = Interval::new(e0, e0 + 2.5 * dx * lcg()) + turn;
                let y0 = -150.0 + 300.0 * lcg();
                let rate = Interval::new(y0, y0 + 4.0 * lcg());
                let Ok(forms) = columns.admitted(&problem, &speed, k, s, eta, rate) else {
                    continue;
                };
                let again = small
                    .columns(nx, 400.0, &knots, elbow.sign())
                    .admitted(&problem, &speed, k, s, eta, rate);
                assert_eq!(
                    format!("{forms:?}"),
                    format!("{:?}", again.unwrap()),
                    "dropped blocks found again differ"
                );
                if let (Some(f), Some(t)) = (
                    forms,
                    admitted_taylor(
                        &problem,
                        elbow.sign(),
                        &speed,
                        &Stretch::new(&path, s.0, s.1),
                        eta,
                        rate,
                    ),
                ) && t.u.is_bounded()
                {
                    boxes += 1;
                    near += usize::from(f.u.width() <= 1.5 * t.u.width());
                }
                for _ in 0..20 {
                    let z = [
                        s.0 + (s.1 - s.0) * lcg(),
                        eta.lo + eta.width() * lcg(),
                        rate.lo + rate.width() * lcg(),
                    ];
                    let v = v_min * (1.0 + 0.5 * lcg());
                    let Some(range) = point_admitted(&tm, &problem.limits, elbow, z, v) else {
                        continue;
                    };
                    points += 1;
                    let f = forms.unwrap_or_else(|| panic!("dead box, but {range:?} admitted at {z:?}"));
                    let slack = 1e-7 * (1.0 + range.lo.abs().max(range.hi.abs()));
                    assert!(
                        f.u.inflate(slack).lo <= range.lo && range.hi <= f.u.inflate(slack).hi,
                        "{range:?} at {z:?} (v {v}) outside {:?}",
                        f.u
                    );
                    let at = |b: &Slope| {
                        (0..3).fold(b.value, |x, n| {
                            x + b.slope[n] * (Interval::point(z[n]) - Interval::point(f.centre[n]))
                        })
                    };
                    for b in f.upper.iter().flatten() {
                        assert!(
                            range.hi <= at(b).hi + slack,
                            "{range:?} at {z:?} above {:?}",
                            at(b)
                        );
                    }
                    for b in f.lower.iter().flatten() {
                        assert!(
                            range.lo >= at(b).lo - slack,
                            "{range:?} at {z:?} below {:?}",
                            at(b)
                        );
                    }
                }
            }
            println!(
                "gravity {gravity}, vmax {vmax:?}: {points} points; forms within 1.5 x the box's own on {near} of {boxes}"
            );
            assert!(points > 1000, "only {points} admitted points checked");
            assert!(
                near > boxes * 3 / 4,
                "forms near the box's own on only {near} of {boxes}"
            );
        }
    }

    /// The check above catches a wrong model: with the forms of an arm taken as twice as heavy
    /// ([`heavier`]) they leave out eta'' that the planners' model of the arm admits.
    #[test]
    fn a_wrong_model_gives_column_forms_that_miss_admitted_points() {
        let mut lcg = uniform(31);
        let scenario = Scenario::paper();
        let path = scenario.build_path().unwrap();
        let task = planar_task(&scenario, &path);
        let tm = TorqueModel::new(&task, &path);
        let mut problem = problem_of(&scenario, &path);
        problem.arm = heavier(problem.arm, 2.0);
        let knots = knots(&path, 64);
        let dx = TAU / 512.0;
        let (mut points, mut missed) = (0, 0);
        for trial in 0..400 {
            let elbow = alternate_elbow(trial);
            let columns = problem.columns.columns(512, 400.0, &knots, elbow.sign());
            let speed = SpeedRange::from(1.0);
            let k = (lcg() * 64.0) as usize;
            let (s0, s1) = (knots[k], knots[k + 1]);
            let s = (s0, s0 + 0.5 * (s1 - s0));
            let e0 = -PI + TAU * lcg();
            let eta = Interval::new(e0, e0 + dx);
            let y0 = -100.0 + 200.0 * lcg();
            let rate = Interval::new(y0, y0 + 3.0);
            let Ok(forms) = columns.admitted(&problem, &speed, k, s, eta, rate) else {
                continue;
            };
            for _ in 0..10 {
                let z = [
                    s.0 + (s.1 - s.0) * lcg(),
                    eta.lo + eta.width() * lcg(),
                    rate.lo + rate.width() * lcg(),
                ];
                let Some(range) = point_admitted(&tm, &problem.limits, elbow, z, 1.0 + 0.2 * lcg()) else {
                    continue;
                };
                points += 1;
                missed += usize::from(forms.is_none_or(|f| range.lo < f.u.lo || range.hi > f.u.hi));
            }
        }
        println!("{missed} of {points} admitted points missed");
        assert!(
            points > 200 && missed > 0,
            "{missed} of {points} admitted points missed"
        );
    }
}
