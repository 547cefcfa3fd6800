//! The generic Newton atlas (task::atlas) on a task whose solutions are known exactly.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::f64::consts::{PI, TAU};

use nalgebra::SMatrix;
use redplan_core::task::Joints;
use redplan_core::task::atlas::{Atlas, AtlasGrid, NewtonSettings, Solve, continue_to, damped_newton};

/// Newton to 1e-14, accepting 1e-12, with at most `iterations` steps of at most `max_step`.
fn tight(iterations: usize, max_step: f64) -> NewtonSettings {
    NewtonSettings {
        tolerance: 1e-14,
        accept: 1e-12,
        iterations,
        max_step,
    }
}

/// A 2-joint "arm" whose task is q1 + q2 = s, q1 - q2 = eta: solutions are exact, so the
/// atlas machinery is tested on its own.
struct Linear;

impl Solve<2> for Linear {
    fn solve(&self, s: f64, eta: f64, guess: &Joints<2>) -> Option<Joints<2>> {
        damped_newton(
            guess,
            &tight(50, 0.5),
            |q| Some(Joints::<2>::new(s - (q[0] + q[1]), eta - (q[0] - q[1]))),
            |_| Some(SMatrix::<f64, 2, 2>::new(1.0, 1.0, 1.0, -1.0)),
        )
    }
}

#[test]
fn newton_and_atlas_solve_a_linear_task() {
    let grid = AtlasGrid::along(1.0, 0.1, 3, 100, 8).with_eta_range(-1.0, 1.0);
    let atlas = Atlas::from_seed(&Linear, grid, 0.3, &Joints::<2>::new(0.0, 0.0), 0.5)
        .expect("the seed's node is reached");
    for (i, j) in [(0, 0), (5, 3), (10, 7)] {
        let q = atlas.node(i, j).expect("every node of a linear task is reached");
        let (s, eta) = (grid.s_of(i), grid.eta_of(j));
        assert!((q[0] - (s + eta) / 2.0).abs() < 1e-12 && (q[1] - (s - eta) / 2.0).abs() < 1e-12);
    }
    let q = atlas.solve(&Linear, 0.55, -0.2).expect("inside the grid");
    assert!((q[0] - 0.175).abs() < 1e-12 && (q[1] - 0.375).abs() < 1e-12);
    assert_eq!(grid.wrap(5.0), 5.0);
    let periodic = AtlasGrid::along(1.0, 0.1, 3, 100, 8);
    assert!((periodic.wrap(PI + 0.25) - (-PI + 0.25)).abs() < 1e-12);
    assert!((periodic.eta_of(8) - PI).abs() < 1e-12);
    assert!((TAU - (periodic.eta_max - periodic.eta_min)).abs() < 1e-12);
}

/// Two branches, q = +-sqrt(1 + s + eta^2): Newton lands on whichever root is nearer its guess.
struct Roots;

impl Solve<1> for Roots {
    fn solve(&self, s: f64, eta: f64, guess: &Joints<1>) -> Option<Joints<1>> {
        damped_newton(
            guess,
            &tight(60, 10.0),
            |q| Some(Joints::<1>::new(1.0 + s + eta * eta - q[0] * q[0])),
            |q| Some(SMatrix::<f64, 1, 1>::new(2.0 * q[0])),
        )
    }
}

#[test]
fn continuation_and_the_atlas_keep_the_seed_branch() {
    // From the negative root at s = 0, continuation with a jump limit (which forces small steps)
    // stays on the negative root all the way.
    let start = Joints::<1>::new(-1.0);
    let q = continue_to(&Roots, (0.0, 0.0), &start, (8.0, 0.0), 0.2).expect("continuation reaches s = 8");
    assert!((q[0] + 3.0).abs() < 1e-12, "left the branch: {}", q[0]);
    let grid = AtlasGrid::along(8.0, 0.5, 3, 100, 16);
    let atlas = Atlas::from_seed(&Roots, grid, 0.0, &start, 0.5).expect("seed node reached");
    for i in 0..grid.s_nodes {
        for j in 0..grid.eta_nodes {
            let q = atlas.node(i, j).expect("every node is reachable");
            let exact = -(1.0 + grid.s_of(i) + grid.eta_of(j).powi(2)).sqrt();
            assert!(
                (q[0] - exact).abs() < 1e-12,
                "node ({i}, {j}) is {} not {exact}",
                q[0]
            );
        }
    }
    let q = atlas.solve(&Roots, 5.3, 2.0).expect("inside the grid");
    assert!((q[0] + (1.0 + 5.3 + 4.0f64).sqrt()).abs() < 1e-12);
}
