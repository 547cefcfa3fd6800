//! Helpers shared by the integration tests: the workspace's test random source, random arms and
//! finite differences.

#![allow(dead_code)]

use nalgebra::{DVector, Vector3};
use redplan_core::spatial::{ChainSpec, Seam3, SeamSpec3, ToolOffset};
use redplan_core::task::{ArmTask, Joints};
use redplan_core::{Arm, Elbow, Link, Path, PathPoint};

#[path = "../../../../tests/support/rng.rs"]
mod rng;
pub use rng::Rng;

#[path = "../../../../tests/support/paths.rs"]
pub mod paths;

/// The 7-axis test fixture's chain (tests/data/arm7.urdf) from base to tcp, with its tool offset
/// and the two side joints locked.
pub fn fixture_chain() -> ChainSpec {
    let mut spec = ChainSpec::new("base", "tcp");
    spec.tool_offset = Some(ToolOffset {
        xyz: [0.01, -0.02, 0.03],
        rpy: [0.1, 0.2, -0.3],
    });
    spec.locked.insert("left_finger_joint".into(), 0.02);
    spec.locked.insert("camera_joint".into(), 0.3);
    spec
}

/// A random valid arm of `n` links built with the public builder.
pub fn random_arm(rng: &mut Rng, n: usize, gravity: f64) -> Arm {
    let mut builder = Arm::builder().gravity(gravity);
    for _ in 0..n {
        let length = rng.uniform(0.05, 0.5);
        let link = Link {
            length,
            mass: rng.uniform(0.05, 2.0),
            com: rng.uniform(0.0, length),
            inertia: rng.uniform(1e-5, 5e-2),
            torque_min: -rng.uniform(0.5, 10.0),
            torque_max: rng.uniform(0.5, 10.0),
            velocity_max: None,
            torque_rate_max: None,
            position_min: None,
            position_max: None,
        };
        builder = builder.link(link);
    }
    match builder.build() {
        Ok(arm) => arm,
        Err(e) => panic!("random arm refused: {e}"),
    }
}

/// A random state on `path`: arc length, its point, eta in [-pi, pi) and an elbow branch.
pub fn random_state(rng: &mut Rng, path: &Path) -> (f64, PathPoint, f64, Elbow) {
    let s = rng.uniform(0.0, path.length());
    let eta = rng.uniform(-std::f64::consts::PI, std::f64::consts::PI);
    let elbow = if rng.uniform(0.0, 1.0) < 0.5 {
        Elbow::Positive
    } else {
        Elbow::Negative
    };
    (s, path.at(s), eta, elbow)
}

/// Prints each `(what, error, bound)` under `name`, then asserts every error is below its bound.
pub fn assert_errors_below(name: &str, errors: &[(&str, f64, f64)]) {
    let line: Vec<String> = errors
        .iter()
        .map(|(what, e, _)| format!("{what} {e:.2e}"))
        .collect();
    eprintln!("{name}: {}", line.join(", "));
    for &(what, error, bound) in errors {
        assert!(error < bound, "{name}: {what} {error:.3e}, not below {bound:e}");
    }
}

/// Worst relative errors of `qd` and `qdd` against the central differences with step `h` of
/// `at(t)`, the joint motion with `at(0) = q`.
pub fn central_difference_errors(
    at: impl Fn(f64) -> DVector<f64>,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    qdd: &DVector<f64>,
    h: f64,
) -> (f64, f64) {
    let (qp, qm) = (at(h), at(-h));
    let fd_qd = (&qp - &qm) / (2.0 * h);
    let fd_qdd = (&qp - q * 2.0 + &qm) / (h * h);
    (
        (&fd_qd - qd).amax() / (1.0 + qd.amax()),
        (&fd_qdd - qdd).amax() / (1.0 + qdd.amax()),
    )
}

/// The circle seam of `radius` through `point`, in the plane perpendicular to the unit `normal`,
/// starting there with its centre `radius` from `point` against the unit `start_direction`.
pub fn circle_through(
    point: Vector3<f64>,
    normal: Vector3<f64>,
    start_direction: Vector3<f64>,
    radius: f64,
) -> Seam3 {
    let spec = SeamSpec3::Circle {
        center: (point - start_direction * radius).into(),
        normal: normal.into(),
        radius,
        start_direction: start_direction.into(),
    };
    Seam3::from_spec(&spec, "seam").unwrap_or_else(|e| panic!("{spec:?}: {e}"))
}

/// Each of `sizes` `times` times over, in order: the arm sizes of a randomised test.
pub fn repeated(sizes: impl IntoIterator<Item = usize>, times: usize) -> impl Iterator<Item = usize> {
    sizes.into_iter().flat_map(move |n| std::iter::repeat_n(n, times))
}

/// Derivative at 0 of `f` by the fourth-order central difference with step `h`.
pub fn derivative(h: f64, mut f: impl FnMut(f64) -> f64) -> f64 {
    (-f(2.0 * h) + 8.0 * f(h) - 8.0 * f(-h) + f(-2.0 * h)) / (12.0 * h)
}

/// Largest absolute entry.
pub fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// Largest absolute difference.
pub fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

/// The planar point a seam passes to a spatial task, which ignores it.
pub fn no_point() -> PathPoint {
    PathPoint {
        position: nalgebra::Vector2::zeros(),
        tangent: nalgebra::Vector2::x(),
        curvature: nalgebra::Vector2::zeros(),
    }
}

/// eta(t) = eta0 + a sin(w t) at hand speed v: the joint motion from the poses alone,
/// differentiated numerically, against the task's linear systems; returns the worst relative
/// errors of qd and qdd over `points - 1` times inside the seam.
pub fn finite_difference_errors<const N: usize, T: ArmTask<N>>(
    task: &T,
    eta0: f64,
    length: f64,
    points: usize,
) -> (f64, f64) {
    let (v, a, w) = (0.2, 0.3, 3.0);
    let q_at = |t: f64| {
        let eta = eta0 + a * (w * t).sin();
        task.pose(v * t, &no_point(), eta, Elbow::Positive)
            .unwrap_or_else(|| panic!("no pose at s = {}", v * t))
            .q
    };
    let mut worst = (0.0f64, 0.0f64);
    for k in 1..points {
        let t = (length / v) * k as f64 / points as f64;
        let eta_dot = a * w * (w * t).cos();
        let eta_ddot = -a * w * w * (w * t).sin();
        let pose = task
            .pose(v * t, &no_point(), eta0 + a * (w * t).sin(), Elbow::Positive)
            .unwrap();
        let state = task.joint_state(&pose, &no_point(), v, eta_dot, eta_ddot);
        let h = 1e-4;
        let qd_fd: Joints<N> = (q_at(t + h) - q_at(t - h)) / (2.0 * h);
        let h2 = 2e-3;
        let qdd_fd: Joints<N> = (q_at(t + h2) - 2.0 * q_at(t) + q_at(t - h2)) / (h2 * h2);
        worst.0 = worst.0.max((state.qd - qd_fd).amax() / state.qd.amax());
        worst.1 = worst.1.max((state.qdd - qdd_fd).amax() / state.qdd.amax());
    }
    worst
}
