//! Helpers shared by the integration tests: a small deterministic random source and random arms.

#![allow(dead_code)]

use redplan_core::{Arm, Link};

/// SplitMix64: deterministic, dependency-free and good enough to pick test states.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let unit = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * unit
    }

    pub fn vector(&mut self, n: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..n).map(|_| self.uniform(lo, hi)).collect()
    }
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
        };
        builder = builder.link(link);
    }
    match builder.build() {
        Ok(arm) => arm,
        Err(e) => panic!("random arm refused: {e}"),
    }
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
