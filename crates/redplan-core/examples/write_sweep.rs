//! Writes the first scenarios of the seeded test sweep (tests/support/sweep.rs: radii up to
//! 50 mm, light planner settings, as tests/global_sweep.rs plans them) as scenario files
//! `sweep-00.toml`, `sweep-01.toml`, ... into a directory, for planning them with the CLI
//! (scripts/compare-plans.sh plans them with two builds).
//!
//! `cargo run --release --example write_sweep -- DIR [COUNT]` (COUNT 10 unless given)

#![allow(clippy::panic)]

#[path = "../../../tests/support/mod.rs"]
mod support;

use support::sweep::{light, scenarios};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (dir, count) = match args.as_slice() {
        [dir] => (dir, 10),
        [dir, count] => match count.parse() {
            Ok(n) => (dir, n),
            Err(e) => panic!("COUNT {count:?}: {e}"),
        },
        _ => panic!("usage: write_sweep DIR [COUNT]"),
    };
    let dir = std::path::Path::new(dir);
    if let Err(e) = std::fs::create_dir_all(dir) {
        panic!("{}: {e}", dir.display());
    }
    for (k, scenario) in scenarios(0.05).take(count).map(light).enumerate() {
        let file = dir.join(format!("sweep-{k:02}.toml"));
        if let Err(e) = std::fs::write(&file, scenario.to_toml_string()) {
            panic!("{}: {e}", file.display());
        }
    }
}
