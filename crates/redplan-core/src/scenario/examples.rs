//! The example scenarios: TOML files in `examples/scenarios/` that users can open and copy,
//! embedded in the library. Each file's first line is a comment that says what it shows.

use crate::error::{Error, Result};

use super::Scenario;

/// Each example's name and its scenario file.
const FILES: [(&str, &str); 13] = [
    ("paper", include_str!("../../../../examples/scenarios/paper.toml")),
    (
        "paper-margin",
        include_str!("../../../../examples/scenarios/paper-margin.toml"),
    ),
    (
        "paper-rate-limited",
        include_str!("../../../../examples/scenarios/paper-rate-limited.toml"),
    ),
    (
        "planar4-nozzle",
        include_str!("../../../../examples/scenarios/planar4-nozzle.toml"),
    ),
    (
        "planar3-held-angle",
        include_str!("../../../../examples/scenarios/planar3-held-angle.toml"),
    ),
    (
        "ur5-weld-line",
        include_str!("../../../../examples/scenarios/ur5-weld-line.toml"),
    ),
    (
        "panda-circle",
        include_str!("../../../../examples/scenarios/panda-circle.toml"),
    ),
    (
        "ur5-torch-circle",
        include_str!("../../../../examples/scenarios/ur5-torch-circle.toml"),
    ),
    (
        "ur5-tilted-circle",
        include_str!("../../../../examples/scenarios/ur5-tilted-circle.toml"),
    ),
    (
        "panda-dispense",
        include_str!("../../../../examples/scenarios/panda-dispense.toml"),
    ),
    (
        "paper-cell",
        include_str!("../../../../examples/scenarios/paper-cell.toml"),
    ),
    (
        "ur5-weld-cell",
        include_str!("../../../../examples/scenarios/ur5-weld-cell.toml"),
    ),
    (
        "panda-dispense-cell",
        include_str!("../../../../examples/scenarios/panda-dispense-cell.toml"),
    ),
];

impl Scenario {
    /// The embedded examples' names, each with the line that says what it shows.
    pub fn examples() -> impl Iterator<Item = (&'static str, &'static str)> {
        FILES.iter().map(|(name, text)| {
            let first = text.lines().next().unwrap_or_default();
            (*name, first.trim_start_matches('#').trim())
        })
    }

    /// The scenario file of an embedded example, as a user would copy it.
    pub fn example_file(name: &str) -> Result<&'static str> {
        FILES
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, text)| *text)
            .ok_or_else(|| {
                let names: Vec<&str> = FILES.iter().map(|(n, _)| *n).collect();
                Error::invalid("example", name, format!("must be one of {}", names.join(", ")))
            })
    }

    /// An embedded example by name (see [`Scenario::examples`]).
    pub fn example(name: &str) -> Result<Self> {
        Scenario::from_toml_str(
            Scenario::example_file(name)?,
            &format!("examples/scenarios/{name}.toml"),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_example_loads_names_itself_and_says_what_it_shows() {
        for (name, what) in Scenario::examples() {
            let s = Scenario::example(name).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(
                s.name.starts_with(&format!("{name}: ")),
                "{name}: named {:?}",
                s.name
            );
            assert!(what.len() > 20, "{name}: says only {what:?}");
        }
        assert_eq!(Scenario::examples().count(), FILES.len());
        let e = Scenario::example("nope").expect_err("unknown");
        assert!(
            e.to_string().contains("must be one of paper, paper-margin"),
            "{e}"
        );
    }

    #[test]
    fn the_paper_example_is_the_embedded_default() {
        assert_eq!(Scenario::example("paper").expect("paper"), Scenario::paper());
    }
}
