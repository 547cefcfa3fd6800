//! Test helpers shared across the workspace's test crates: `mod support;` from tests/, or
//! `#[path = ".../tests/support/rng.rs"] mod rng;` from a crate's own tests and examples.
#![allow(dead_code)]

pub mod paths;
pub mod rng;
pub mod sweep;
