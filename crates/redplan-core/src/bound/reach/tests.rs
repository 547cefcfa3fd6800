//! Checks of the reachable sets against certified motions and admitted trajectories.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::f64::consts::{PI, TAU};

use super::*;
use crate::bound::admissible::admissible;
use crate::bound::interval::Interval;
use crate::bound::jets::path_box;
use crate::bound::model;
use crate::bound::polygon;
use crate::bound::testing::{problem_of, uniform};
use crate::motion::plan_bound::Resolution;
use crate::planner::NoProgress;
use crate::scenario::Scenario;

/// The run of one test without progress.
fn run(elbow: Elbow, speed: &SpeedRange, deadline: Instant) -> Run<'_> {
    Run {
        elbow,
        speed,
        deadline,
        progress: &NoProgress,
    }
}

/// The global planner's certified default motion: its speed, elbow branch and its state
/// (eta, eta') at any s, by cubic Hermite interpolation of the samples (eta' is the hand's
/// rate q1' + q2' + q3' over the hand speed).
fn certified_motion() -> (f64, Elbow, impl Fn(f64) -> (f64, f64)) {
    let scenario = Scenario::paper();
    let plan = crate::plan(&scenario, crate::planner::PlannerKind::Global, &NoProgress).unwrap();
    assert!(plan.certificate.ok);
    let v = plan.speed;
    let elbow = if plan.samples[0].q[1] >= 0.0 {
        Elbow::Positive
    } else {
        Elbow::Negative
    };
    let samples = plan.samples;
    let state = move |s: f64| {
        let i = samples.partition_point(|p| p.s <= s).clamp(1, samples.len() - 1) - 1;
        let (a, b) = (&samples[i], &samples[i + 1]);
        let h = b.s - a.s;
        let t = ((s - a.s) / h).clamp(0.0, 1.0);
        let (da, db) = (a.qd.iter().sum::<f64>() / v, b.qd.iter().sum::<f64>() / v);
        let (h00, h10, h01, h11) = (
            2.0 * t.powi(3) - 3.0 * t * t + 1.0,
            t.powi(3) - 2.0 * t * t + t,
            -2.0 * t.powi(3) + 3.0 * t * t,
            t.powi(3) - t * t,
        );
        let eta = h00 * a.eta + h10 * h * da + h01 * b.eta + h11 * h * db;
        let deta = ((6.0 * t * t - 6.0 * t) * a.eta
            + (3.0 * t * t - 4.0 * t + 1.0) * h * da
            + (-6.0 * t * t + 6.0 * t) * b.eta
            + (3.0 * t * t - 2.0 * t) * h * db)
            / h;
        (eta, deta)
    };
    // eta' is the rate of the hand orientation q1 + q2 + q3 along the path.
    let (e0, _) = state(1e-3);
    let (e1, d) = state(1e-3 + 1e-6);
    assert!(
        ((e1 - e0) / 1e-6 - d).abs() < 1e-2 * (1.0 + d.abs()),
        "eta' is not d eta / ds"
    );
    (v, elbow, state)
}

/// Whether a live set holds the state (eta, eta'): in the polygon of its cell or of a
/// neighbour (the interpolated motion may cross a cell side), margins included.
fn holds(grid: &Grid, live: &Live, (eta, deta): (f64, f64)) -> bool {
    let eta = (eta + PI).rem_euclid(TAU) - PI;
    let (i, j) = grid.cell_at(eta, deta).unwrap();
    (-1i64..=1).any(|di| {
        (-1i64..=1).any(|dj| {
            let ci = (i as i64 + di).rem_euclid(grid.nx as i64) as usize;
            let cj = j as i64 + dj;
            if cj < 0 || cj >= grid.ny as i64 {
                return false;
            }
            let code = grid.code_of((ci, cj as usize));
            let Ok(at) = live.binary_search_by_key(&code, |p| p.0) else {
                return false;
            };
            let poly = grid.piece_polygon(code, &live[at].1).unwrap();
            [-TAU, 0.0, TAU]
                .iter()
                .any(|turn| polygon::contains(&poly, [eta + turn, deta], 1e-9))
        })
    })
}

/// The default scenario, its path and the path reversed (the problems borrow the paths).
fn default_paths() -> (Scenario, crate::planar::path::Path, crate::planar::path::Path) {
    let scenario = Scenario::paper();
    let path = scenario.build_path().unwrap();
    let reversed = path.reversed();
    (scenario, path, reversed)
}

/// The grid of `eta_cells` x `deta_cells` cells over |eta'| < 400 rad/m and `stages` stages.
fn grid_of(problem: &Problem, eta_cells: usize, deta_cells: usize, stages: usize) -> Grid {
    let resolution = Resolution {
        eta_cells,
        deta_cells,
        stages,
    };
    Grid::new(problem, resolution, 400.0)
}

/// A deadline no test reaches.
fn an_hour_away() -> Instant {
    Instant::now() + std::time::Duration::from_secs(3600)
}

/// The stage boundaries of `grid` whose set in `sets` does not hold the motion `state`.
fn misses(grid: &Grid, sets: &Within, state: &dyn Fn(f64) -> (f64, f64)) -> Vec<usize> {
    (0..grid.knots().len())
        .filter(|&k| !holds(grid, sets.at(k).unwrap(), state(grid.knots()[k])))
        .collect()
}

/// A motion that keeps the limits must stay inside the over-approximation: the global
/// planner's certified default motion, at every stage boundary, lies in a live piece, with
/// the proof run for every speed from 0.99 times the certified one (the certificate allows
/// 0.1 % of torque).
#[test]
#[cfg_attr(debug_assertions, ignore = "a minute unoptimised: run with --release")]
fn the_live_sets_hold_a_certified_motion() {
    let (v, elbow, state) = certified_motion();
    let scenario = Scenario::paper();
    let path = scenario.build_path().unwrap();
    let problem = problem_of(&scenario, &path);
    let grid = grid_of(&problem, 512, 256, 64);
    let far = an_hour_away();
    let mut boundary = 0;
    let mut misses = Vec::new();
    let speed = SpeedRange::from(0.99 * v);
    let outcome = run(elbow, &speed, far).traced(&problem, &grid, &mut |live| {
        boundary += 1;
        let at = state(grid.knots()[boundary]);
        if !holds(&grid, live, at) {
            misses.push((boundary, at));
        }
    });
    assert_eq!(outcome, Outcome::Survives);
    assert!(
        misses.is_empty(),
        "the certified motion leaves the live set at {misses:?}"
    );
    assert_eq!(boundary, grid.knots().len() - 1);
}

/// The same for the forward and backward passes and the levels cut to the coarser level's
/// sets: at every stage boundary of two levels (512 x 256 x 64, then 1024 x 512 x 256), the
/// sets the last of three passes leaves (each cut to every pass before it, so the smallest)
/// hold the certified motion, the start included. A backward pass run on the forward path (its
/// eta' mirrored but the path not reversed) fails it.
#[test]
#[cfg_attr(debug_assertions, ignore = "minutes unoptimised: run with --release")]
fn the_passes_and_levels_hold_a_certified_motion() {
    let (v, elbow, state) = certified_motion();
    let (scenario, path, reversed) = default_paths();
    let problem = problem_of(&scenario, &path);
    let backward = problem_of(&scenario, &reversed);
    let far = an_hour_away();
    let mut within = Within::default();
    let mut coarser: Option<Grid> = None;
    for level in 0..2 {
        let grid = grid_of(&problem, 512 << level, 256 << level, 64 << (2 * level));
        if let Some(c) = &coarser {
            within = within.refined(c, &grid);
        }
        let speed = SpeedRange::from(0.99 * v);
        let (outcome, sets) = run(elbow, &speed, far).passes(&problem, &backward, &grid, 3, within);
        assert_eq!(outcome, Outcome::Survives, "level {level}");
        let sets = sets.unwrap();
        assert_eq!(sets.sets.len(), grid.knots().len());
        let misses = misses(&grid, &sets, &state);
        assert!(
            misses.is_empty(),
            "level {level}: the certified motion leaves the sets at boundaries {misses:?}"
        );
        within = sets;
        coarser = Some(grid);
    }
}

/// A test at a higher speed may be cut to the sets a test at a lower one left
/// (`bound::cascade::Memory`): the passes at 0.99 times the certified speed survive, the passes at
/// 0.995 times it cut to their sets survive too, and the certified motion lies in what the
/// second leaves at every boundary, the start included, and they are no larger than the sets
/// they were cut to. (Level 0 cannot tell 1.01 times the certified speed from 0.99 times it:
/// the same check passes with the first test at 1.01; the meet itself is checked exactly in
/// `the_meet_of_two_sets_holds_what_both_hold`.)
#[test]
#[cfg_attr(debug_assertions, ignore = "minutes unoptimised: run with --release")]
fn the_sets_of_a_lower_speed_cut_a_higher_one_and_hold_a_certified_motion() {
    let (v, elbow, state) = certified_motion();
    let (scenario, path, reversed) = default_paths();
    let problem = problem_of(&scenario, &path);
    let backward = problem_of(&scenario, &reversed);
    let far = an_hour_away();
    let grid = grid_of(&problem, 512, 256, 64);
    let test = |speed: f64, within: Within| {
        let range = SpeedRange::from(speed);
        run(elbow, &range, far).passes(&problem, &backward, &grid, 3, within)
    };
    let (outcome, lower) = test(0.99 * v, Within::default());
    assert_eq!(outcome, Outcome::Survives);
    let lower = lower.unwrap();
    let (outcome, higher) = test(0.995 * v, Within::default().meet(&lower));
    assert_eq!(outcome, Outcome::Survives);
    let higher = higher.unwrap();
    let misses = misses(&grid, &higher, &state);
    assert!(
        misses.is_empty(),
        "the certified motion leaves the cut sets at {misses:?}"
    );
    let (cut, alone): (usize, usize) = (
        higher.sets.iter().flatten().map(Vec::len).sum(),
        lower.sets.iter().flatten().map(Vec::len).sum(),
    );
    assert!(
        cut <= alone,
        "the cut sets ({cut} cells) are larger than the ones cut to ({alone})"
    );
}

/// `Within::meet` keeps a state exactly when both sets hold it (random pieces on one grid).
#[test]
fn the_meet_of_two_sets_holds_what_both_hold() {
    let scenario = Scenario::paper();
    let path = scenario.build_path().unwrap();
    let problem = problem_of(&scenario, &path);
    let grid = grid_of(&problem, 16, 8, 2);
    let mut next = uniform(7);
    // A set: some cells, each with the octagon of a random triangle in it (cell units).
    let set = |next: &mut dyn FnMut() -> f64| {
        let mut cells: Vec<(u64, Piece)> = (0..40)
            .map(|_| {
                let cell = ((next() * 16.0) as usize, (next() * 8.0) as usize);
                let tri: Vec<[f64; 2]> = (0..3).map(|_| [next(), next()]).collect();
                (grid.code_of(cell), polygon::piece_of(&tri))
            })
            .collect();
        merge_pieces(&mut cells);
        cells
    };
    let a = set(&mut next);
    let b = set(&mut next);
    let within = |s: &Vec<(u64, Piece)>| Within {
        sets: vec![Some(s.clone()), None, None],
    };
    let met = within(&a).meet(&Within {
        sets: vec![Some(b.clone()), Some(b.clone())],
    });
    assert_eq!(met.sets.len(), 3);
    assert_eq!(met.at(1), Some(&b[..]), "a free boundary takes the other set");
    assert!(met.at(2).is_none(), "free in both stays free");
    let (met0, mut inside, mut outside) = (met.at(0).unwrap(), 0, 0);
    for _ in 0..20_000 {
        let p = (next() * TAU - PI, (next() * 2.0 - 1.0) * 400.0);
        let (i, j) = grid.cell_at(p.0, p.1).unwrap();
        let code = grid.code_of((i, j));
        let held = |s: &[(u64, Piece)]| {
            s.binary_search_by_key(&code, |c| c.0).is_ok_and(|at| {
                let poly = grid.piece_polygon(code, &s[at].1).unwrap();
                polygon::contains(&poly, [p.0, p.1], 1e-9)
            })
        };
        let both = held(&a) && held(&b);
        if both {
            inside += 1;
        } else {
            outside += 1;
        }
        assert!(!both || held(met0), "the meet loses {p:?}, held by both");
        assert!(
            !held(met0) || both,
            "the meet holds {p:?}, which one set does not"
        );
    }
    assert!(inside > 0 && outside > 0, "{inside} inside, {outside} outside");
}

/// One stage carried by [`Stage::advance`] (tubes, the flow with the tube's eta'' and its cut
/// by the affine bounds) holds the end of every admitted trajectory from the piece: cells
/// along the certified default motion, random starts in them and random bang-bang eta''
/// between the ends the planners' own torque model admits at each point (any speed from
/// 0.99 of the certified one up), integrated in small steps; the extreme ones start on the
/// cell's boundary and switch once at most. The same from the block of four cells holding
/// it, carried as one unit ([`Grid::units`]). The Taylor forms' remainder dropped, their slopes
/// set to 0, or a unit of four carried as its first cell fail it.
#[test]
#[cfg_attr(debug_assertions, ignore = "slow unoptimised: run with --release")]
fn a_stage_holds_every_admitted_trajectory_from_its_piece() {
    let scenario = Scenario::paper();
    let plan = crate::plan(&scenario, crate::planner::PlannerKind::Global, &NoProgress).unwrap();
    let v = plan.speed;
    let path = scenario.build_path().unwrap();
    let problem = problem_of(&scenario, &path);
    let sign = if plan.samples[0].q[1] >= 0.0 { 1.0 } else { -1.0 };
    let grid = grid_of(&problem, 512, 256, 64);
    let speed = SpeedRange::from(0.99 * v);
    let stage = Stage::new(&problem, &grid, sign, &speed);
    let point_u = |s: f64, e: f64, p: f64| {
        let pb = path_box(&path, s, s);
        let pt = Interval::point;
        let enc = model::enclose(&problem.arm, sign, &pb, pt(e), pt(1.0), pt(p))?;
        admissible(&enc, &problem.limits, &speed, pt(1.0))
    };
    let mut rnd = uniform(17);
    let mut checked = 0;
    for sample in plan.samples.iter().step_by(plan.samples.len() / 12).skip(1) {
        let k = grid.knots().partition_point(|&x| x <= sample.s) - 1;
        if k + 1 >= grid.knots().len() {
            continue;
        }
        let (s0, s1) = (grid.knots()[k], grid.knots()[k + 1]);
        let (eta, deta) = (sample.eta, sample.qd.iter().sum::<f64>() / v);
        let eta = (eta + PI).rem_euclid(TAU) - PI;
        let (i, j) = grid.cell_at(eta, deta).unwrap();
        // The cell alone, and the block of four holding it carried as one unit.
        let mut four: Vec<(u64, Piece)> = [(0, 0), (1, 0), (0, 1), (1, 1)]
            .map(|(a, b)| (grid.code(i & !1 | a, j & !1 | b), polygon::whole()))
            .to_vec();
        four.sort_unstable_by_key(|c| c.0);
        let units = grid.units(&four);
        assert_eq!(units.len(), 1, "a whole block of four is one unit");
        let single = [(grid.code(i, j), polygon::whole())];
        for unit in [&single[..], units[0]] {
            let start = grid.unit_polygon(unit).unwrap();
            let end = stage.advance(k, start);
            // Trajectories start anywhere in the unit's cells (their bounding box: each cell
            // is whole).
            let cells: Vec<[f64; 2]> = unit
                .iter()
                .flat_map(|(code, _)| grid.piece_polygon(*code, &polygon::whole()).unwrap())
                .collect();
            let ((xl, xh), (yl, yh)) = polygon::bounds(&cells);
            for trial in 0..200 {
                // Extreme trajectories start on the cell's boundary (a corner half the time) and
                // switch once at most; the others anywhere, switching three times.
                let (mut e, mut p) = (xl + (xh - xl) * rnd(), yl + (yh - yl) * rnd());
                if trial % 2 == 0 {
                    if rnd() < 0.5 {
                        e = if rnd() < 0.5 { xl } else { xh };
                    } else {
                        p = if rnd() < 0.5 { yl } else { yh };
                    }
                    if trial % 4 == 0 {
                        e = if rnd() < 0.5 { xl } else { xh };
                        p = if rnd() < 0.5 { yl } else { yh };
                    }
                }
                let switches: Vec<f64> = (0..if trial % 2 == 0 { 1 } else { 3 })
                    .map(|_| if rnd() < 0.3 { s1 } else { s0 + (s1 - s0) * rnd() })
                    .collect();
                let mut high = rnd() < 0.5;
                let steps = 400;
                let ds = (s1 - s0) / steps as f64;
                let mut alive = true;
                for n in 0..steps {
                    let s = s0 + ds * n as f64;
                    if switches.iter().any(|&w| w >= s && w < s + ds) {
                        high = !high;
                    }
                    let Some(u) = point_u(s, e, p) else {
                        alive = false;
                        break;
                    };
                    let u = if high { u.hi } else { u.lo };
                    e += p * ds + 0.5 * u * ds * ds;
                    p += u * ds;
                }
                if !alive {
                    continue;
                }
                checked += 1;
                let cells = unit.len();
                let end = end.as_ref().unwrap_or_else(|| panic!("stage {k}: a trajectory from cell ({i}, {j}) (unit of {cells}) reaches ({e}, {p}) but the stage kills it"));
                assert!(
                    polygon::contains(end, [e, p], 1e-6),
                    "stage {k}: a trajectory from cell ({i}, {j}) (unit of {cells}) ends at ({e}, {p}) outside {end:?}"
                );
            }
        }
    }
    println!("{checked} admitted trajectories held");
    assert!(checked > 1000, "only {checked} trajectories were admitted");
}

/// The default scenario (no gravity, no joint speed limits) on 1024 x 512 cells over
/// |eta'| < 400 rad/m (the range proven on the default) and 64 stages: every speed from
/// 3 m/s up is refuted on both elbow branches (the sparse live set empties before the end of
/// the path), while at the global planner's certified 1.1368 m/s some motion exists, so
/// the over-approximation must keep a cell alive to the end on some branch.
#[test]
#[ignore = "slow: about 3 minutes on 2 idle cores"]
fn the_default_dies_at_three_metres_per_second_and_not_at_a_certified_speed() {
    let scenario = Scenario::paper();
    let path = scenario.build_path().unwrap();
    // The default has no joint speed limits.
    let problem = problem_of(&scenario, &path);
    let grid = grid_of(&problem, 1024, 512, 64);
    let far = an_hour_away();
    let outcome = |v: f64, elbow: Elbow| {
        let mut trace = Vec::new();
        let speed = SpeedRange::from(v);
        let out = run(elbow, &speed, far).traced(&problem, &grid, &mut |live| trace.push(live.len()));
        println!("v {v} {elbow:?}: {out:?}, live cells per stage {trace:?}");
        out
    };
    for elbow in [Elbow::Positive, Elbow::Negative] {
        assert!(matches!(outcome(3.0, elbow), Outcome::Dies { .. }));
    }
    assert!(
        [Elbow::Positive, Elbow::Negative]
            .iter()
            .any(|&e| outcome(1.1368, e) == Outcome::Survives),
        "a certified speed is refuted on both branches"
    );
}
