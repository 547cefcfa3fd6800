//! `redplan.Scenario`: the arm, the path and the planner settings, editable from Python. Every
//! edit builds a new core scenario and validates it whole; a refused edit leaves the scenario as
//! it was.

use pyo3::prelude::*;
use pyo3::types::PyDict;
use redplan_core::planner::PlannerKind;
use redplan_core::{Error, Scenario};

use crate::convert::{json_to_py, scenario_from_dict, scenario_from_toml_value, serialize_toml, to_toml};
use crate::errors::{IntoPyResult, field_err};

/// A planning problem: the arm, the hand path and the planner settings.
#[pyclass(module = "redplan", name = "Scenario")]
#[derive(Debug, Clone)]
pub struct PyScenario {
    pub inner: Scenario,
}

/// The table of `planner` that holds a planner's own settings.
pub fn settings_table(kind: PlannerKind) -> &'static str {
    match kind {
        PlannerKind::Paper => "paper",
        PlannerKind::Global => "global",
        PlannerKind::Pinv | PlannerKind::Fixed => "baseline",
    }
}

/// Settings of `planner` shared by every planner, which keywords may also set.
const SHARED_SETTINGS: [&str; 2] = ["elbow", "periodic"];

/// The scenario as TOML with `edit` applied, parsed and validated again.
fn edited(
    py: Python<'_>,
    scenario: &Scenario,
    edit: impl FnOnce(&mut toml::Table) -> PyResult<()>,
) -> PyResult<Scenario> {
    let mut value = serialize_toml(scenario, "scenario").py_err(py)?;
    let table = value
        .as_table_mut()
        .ok_or_else(|| field_err(py, "scenario", None, "is not a table"))?;
    edit(table)?;
    scenario_from_toml_value(py, value)
}

/// Table `key` inside `table`, created when missing.
fn sub_table<'a>(
    py: Python<'_>,
    table: &'a mut toml::Table,
    key: &str,
    field: &str,
) -> PyResult<&'a mut toml::Table> {
    table
        .entry(key.to_string())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()))
        .as_table_mut()
        .ok_or_else(|| field_err(py, field, None, "is not a table"))
}

/// Merges `changes` into `target`: tables key by key, anything else replaced.
fn deep_merge(target: &mut toml::Table, changes: toml::Table) {
    for (key, value) in changes {
        match (target.get_mut(&key), value) {
            (Some(toml::Value::Table(old)), toml::Value::Table(new)) => deep_merge(old, new),
            (_, value) => {
                target.insert(key, value);
            }
        }
    }
}

/// The scenario with planner keywords applied: each name is looked up in the planner's own table
/// (`planner.paper`, `planner.global`, or `planner.baseline` for pinv and fixed), then among the
/// shared settings (`elbow`, `periodic`).
pub fn with_planner_settings(
    py: Python<'_>,
    scenario: &Scenario,
    kind: PlannerKind,
    settings: Option<&Bound<'_, PyDict>>,
) -> PyResult<Scenario> {
    let Some(settings) = settings.filter(|s| !s.is_empty()) else {
        return Ok(scenario.clone());
    };
    let table_name = settings_table(kind);
    edited(py, scenario, |root| {
        let planner = sub_table(py, root, "planner", "planner")?;
        for (key, value) in settings.iter() {
            let key: String = key.extract()?;
            let own = planner
                .get(table_name)
                .and_then(toml::Value::as_table)
                .is_some_and(|t| t.contains_key(&key));
            let field = if own {
                format!("planner.{table_name}.{key}")
            } else if SHARED_SETTINGS.contains(&key.as_str()) {
                format!("planner.{key}")
            } else {
                let known: Vec<String> = planner
                    .get(table_name)
                    .and_then(toml::Value::as_table)
                    .map(|t| t.keys().cloned().collect())
                    .unwrap_or_default();
                return Err(field_err(
                    py,
                    format!("planner.{table_name}.{key}"),
                    None,
                    format!(
                        "unknown setting of the {kind} planner (known: {}, and the shared {})",
                        known.join(", "),
                        SHARED_SETTINGS.join(", ")
                    ),
                ));
            };
            let value = to_toml(&value, &field)?
                .ok_or_else(|| field_err(py, &field, Some("None".to_string()), "None is not a setting"))?;
            let target = if own {
                sub_table(py, planner, table_name, &field)?
            } else {
                &mut *planner
            };
            target.insert(key, value);
        }
        Ok(())
    })
}

#[pymethods]
impl PyScenario {
    /// A scenario from a dict (as `to_dict` gives), or the default when none is given.
    #[new]
    #[pyo3(signature = (data = None))]
    fn new(data: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        Ok(PyScenario {
            inner: match data {
                Some(d) => scenario_from_dict(d)?,
                None => Scenario::paper(),
            },
        })
    }

    /// The embedded default: the paper's Table I arm in a horizontal plane and its 5 mm circle.
    #[staticmethod]
    fn default() -> Self {
        PyScenario {
            inner: Scenario::paper(),
        }
    }

    /// An embedded example by name: "paper" (the default), "planar4-nozzle",
    /// "planar3-held-angle" (see `Scenario.examples()`).
    #[staticmethod]
    fn example(py: Python<'_>, name: &str) -> PyResult<Self> {
        Scenario::example(name)
            .py_err(py)
            .map(|inner| PyScenario { inner })
    }

    /// The names of the embedded examples, each with one line on what it is.
    #[staticmethod]
    fn examples() -> Vec<(&'static str, &'static str)> {
        Scenario::examples().collect()
    }

    /// Reads a scenario file: `.json` as JSON, anything else as TOML.
    #[staticmethod]
    fn from_file(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Self> {
        crate::errors::file_must_exist(&path)?;
        Scenario::from_file(&path)
            .py_err(py)
            .map(|inner| PyScenario { inner })
    }

    /// A scenario from a dict of the scenario file's structure.
    #[staticmethod]
    fn from_dict(data: &Bound<'_, PyAny>) -> PyResult<Self> {
        scenario_from_dict(data).map(|inner| PyScenario { inner })
    }

    /// Parses TOML text.
    #[staticmethod]
    fn from_toml(py: Python<'_>, text: &str) -> PyResult<Self> {
        Scenario::from_toml_str(text, "<string>")
            .py_err(py)
            .map(|inner| PyScenario { inner })
    }

    /// Parses JSON text.
    #[staticmethod]
    fn from_json(py: Python<'_>, text: &str) -> PyResult<Self> {
        Scenario::from_json_str(text, "<string>")
            .py_err(py)
            .map(|inner| PyScenario { inner })
    }

    /// The scenario as plain dicts and lists (the JSON file's structure).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &self.inner.to_json_string())
    }

    /// TOML text, as the CLI reads it.
    fn to_toml(&self) -> String {
        self.inner.to_toml_string()
    }

    /// JSON text, as the CLI reads it.
    fn to_json(&self) -> String {
        self.inner.to_json_string()
    }

    /// Writes the scenario to a file: `.json` as JSON, anything else as TOML.
    fn save(&self, path: std::path::PathBuf) -> PyResult<()> {
        let json = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json"));
        let text = if json {
            self.inner.to_json_string()
        } else {
            self.inner.to_toml_string()
        };
        std::fs::write(&path, text)
            .map_err(|e| pyo3::exceptions::PyOSError::new_err(format!("{}: {e}", path.display())))
    }

    /// A copy.
    fn copy(&self) -> Self {
        self.clone()
    }

    fn __copy__(&self) -> Self {
        self.clone()
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
        self.clone()
    }

    /// Pickles as its JSON text.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let rebuild = py.get_type::<PyScenario>().getattr("from_json")?;
        Ok((rebuild, (self.inner.to_json_string(),)))
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyScenario>()
            .is_ok_and(|o| o.borrow().inner == self.inner)
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(name={:?}, links={}, path={}, path_length={:.6} m)",
            self.inner.name,
            planar_links(&self.inner).len(),
            path_kind(&self.inner),
            self.inner.path_length().unwrap_or(f64::NAN)
        )
    }

    /// Free-text name shown in outputs.
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    #[setter]
    fn set_name(&mut self, name: String) {
        self.inner.name = name;
    }

    /// Number of links (joints) n.
    #[getter]
    fn n_links(&self) -> usize {
        planar_links(&self.inner).len()
    }

    /// Length of the hand path (m).
    #[getter]
    fn path_length(&self, py: Python<'_>) -> PyResult<f64> {
        self.inner.path_length().py_err(py)
    }

    /// Link lengths (m), base to hand.
    #[getter]
    fn link_lengths(&self) -> Vec<f64> {
        planar_links(&self.inner).iter().map(|l| l.length).collect()
    }

    /// Torque limits per joint as (torque_min, torque_max) in N m.
    #[getter]
    fn torque_limits(&self) -> Vec<(f64, f64)> {
        planar_links(&self.inner)
            .iter()
            .map(|l| (l.torque_min, l.torque_max))
            .collect()
    }

    /// The arm as a dict (a copy: assign it back to change the scenario).
    #[getter]
    fn arm<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::convert::to_py(py, &self.inner.arm)
    }

    #[setter]
    fn set_arm(&mut self, py: Python<'_>, arm: &Bound<'_, PyAny>) -> PyResult<()> {
        self.replace_section(py, "arm", arm)
    }

    /// The path spec as a dict (a copy: assign it back to change the scenario).
    #[getter]
    fn path<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::convert::to_py(py, &self.inner.path)
    }

    #[setter]
    fn set_path(&mut self, py: Python<'_>, path: &Bound<'_, PyAny>) -> PyResult<()> {
        self.replace_section(py, "path", path)
    }

    /// The planner settings as a dict (a copy: assign it back to change the scenario).
    #[getter]
    fn planner<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::convert::to_py(py, &self.inner.planner)
    }

    #[setter]
    fn set_planner(&mut self, py: Python<'_>, planner: &Bound<'_, PyAny>) -> PyResult<()> {
        self.replace_section(py, "planner", planner)
    }

    /// Sets the torque limits: one number per joint for |tau| <= limit, or one
    /// (torque_min, torque_max) pair per joint.
    fn set_torque_limits(&mut self, py: Python<'_>, limits: Vec<Bound<'_, PyAny>>) -> PyResult<()> {
        let n = planar_links(&self.inner).len();
        if limits.len() != n {
            return Err(to_err(
                py,
                Error::invalid(
                    "arm.links",
                    format!("{} limits", limits.len()),
                    format!("set_torque_limits needs one limit per joint ({n})"),
                ),
            ));
        }
        let mut pairs = Vec::with_capacity(n);
        for (i, limit) in limits.iter().enumerate() {
            // Errors quote what the caller wrote, not the pair a number stands for.
            let written = limit.repr().map_or_else(|_| "?".to_string(), |r| r.to_string());
            let pair = match limit.extract::<f64>() {
                Ok(x) if x.is_finite() && x > 0.0 => (-x, x),
                Ok(_) => {
                    return Err(to_err(
                        py,
                        Error::invalid(
                            format!("arm.links[{i}]"),
                            written,
                            "a single torque limit means |tau| <= limit and must be a finite number above 0",
                        ),
                    ));
                }
                Err(_) => limit.extract::<(f64, f64)>().map_err(|_| {
                    to_err(
                        py,
                        Error::invalid(
                            format!("arm.links[{i}]"),
                            &written,
                            "a torque limit is a number or a (torque_min, torque_max) pair",
                        ),
                    )
                })?,
            };
            let (lo, hi) = pair;
            let bad = if !(lo.is_finite() && lo < 0.0) {
                Some("torque_min")
            } else if !(hi.is_finite() && hi > 0.0) {
                Some("torque_max")
            } else {
                None
            };
            if let Some(name) = bad {
                return Err(to_err(
                    py,
                    Error::invalid(
                        format!("arm.links[{i}].{name}"),
                        written,
                        "a (torque_min, torque_max) pair needs finite limits with torque_min < 0 < torque_max",
                    ),
                ));
            }
            pairs.push(pair);
        }
        let mut candidate = self.inner.clone();
        let links = candidate
            .arm
            .planar_mut()
            .map_or(&mut [][..], |arm| &mut arm.links[..]);
        for (link, (lo, hi)) in links.iter_mut().zip(pairs) {
            link.torque_min = lo;
            link.torque_max = hi;
        }
        candidate.validate().py_err(py)?;
        self.inner = candidate;
        Ok(())
    }

    /// Changes fields of link `index` (0-based): length, mass, com, inertia, torque_min,
    /// torque_max, velocity_max, torque_rate_max, position_min, position_max (None removes an
    /// optional limit).
    #[pyo3(signature = (index, **fields))]
    fn set_link(
        &mut self,
        py: Python<'_>,
        index: &Bound<'_, PyAny>,
        fields: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<()> {
        let n = planar_links(&self.inner).len();
        let written = index.repr().map_or_else(|_| "?".to_string(), |r| r.to_string());
        // Any int (negative, huge) or anything else is refused by value, not by an OverflowError.
        let position = index
            .extract::<i64>()
            .ok()
            .filter(|_| !index.is_instance_of::<pyo3::types::PyBool>())
            .and_then(|i| usize::try_from(i).ok())
            .filter(|i| *i < n);
        let Some(index) = position else {
            return Err(to_err(
                py,
                Error::invalid(
                    "arm.links",
                    written,
                    format!("link index out of range (the arm has {n} links, 0 to {})", n - 1),
                ),
            ));
        };
        let Some(fields) = fields else {
            return Ok(());
        };
        self.inner = edited(py, &self.inner, |root| {
            let link = root
                .get_mut("arm")
                .and_then(|a| a.get_mut("links"))
                .and_then(|l| l.get_mut(index))
                .and_then(toml::Value::as_table_mut)
                .ok_or_else(|| field_err(py, format!("arm.links[{index}]"), None, "missing"))?;
            for (key, value) in fields.iter() {
                let key: String = key.extract()?;
                let field = format!("arm.links[{index}].{key}");
                // Every field of a link is a number (an optional limit may be None).
                let numeric = value.is_none()
                    || value.extract::<f64>().is_ok() && !value.is_instance_of::<pyo3::types::PyBool>();
                if !numeric {
                    let written = value.repr().map_or_else(|_| "?".to_string(), |r| r.to_string());
                    return Err(to_err(py, Error::invalid(field, written, "must be a number")));
                }
                match to_toml(&value, &field)? {
                    Some(v) => {
                        link.insert(key, v);
                    }
                    None => {
                        link.remove(&key);
                    }
                }
            }
            Ok(())
        })?;
        Ok(())
    }

    /// Merges a dict of changes into the scenario: dicts are merged key by key, anything else
    /// (numbers, lists, the path) replaced, e.g.
    /// `update({"arm": {"gravity": 9.81}, "planner": {"paper": {"dt": 1e-4}}})`.
    fn update(&mut self, py: Python<'_>, changes: &Bound<'_, PyDict>) -> PyResult<()> {
        let changes = match to_toml(changes.as_any(), "")? {
            Some(toml::Value::Table(t)) => t,
            _ => toml::Table::new(),
        };
        self.inner = edited(py, &self.inner, |root| {
            deep_merge(root, changes);
            Ok(())
        })?;
        Ok(())
    }

    /// A copy with planner settings changed, as `plan(..., **settings)` does: each keyword is a
    /// field of `planner.paper`, `planner.global` or `planner.baseline` (pinv and fixed), or a
    /// shared setting (`elbow`, `periodic`).
    #[pyo3(signature = (planner, **settings))]
    fn with_settings(
        &self,
        py: Python<'_>,
        planner: &str,
        settings: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let kind: PlannerKind = planner.parse().py_err(py)?;
        with_planner_settings(py, &self.inner, kind, settings).map(|inner| PyScenario { inner })
    }
}

impl PyScenario {
    /// Replaces a top-level section with a dict and validates.
    fn replace_section(&mut self, py: Python<'_>, section: &str, data: &Bound<'_, PyAny>) -> PyResult<()> {
        let value = to_toml(data, section)?
            .ok_or_else(|| field_err(py, section, Some("None".to_string()), "cannot be None"))?;
        self.inner = edited(py, &self.inner, |root| {
            root.insert(section.to_string(), value);
            Ok(())
        })?;
        Ok(())
    }
}

fn to_err(py: Python<'_>, e: Error) -> PyErr {
    crate::errors::to_py_err(py, &e)
}

fn path_kind(scenario: &Scenario) -> &'static str {
    use redplan_core::PathSpec;
    match scenario.path {
        PathSpec::Circle { .. } => "circle",
        PathSpec::Arc { .. } => "arc",
        PathSpec::Line { .. } => "line",
        PathSpec::Chain { .. } => "chain",
        PathSpec::RoundedRectangle { .. } => "rounded_rectangle",
        PathSpec::Spatial { .. } => "spatial",
    }
}

/// The links of a planar arm; none for a spatial arm from URDF.
fn planar_links(scenario: &Scenario) -> &[redplan_core::Link] {
    scenario.arm.planar().map_or(&[], |arm| &arm.links)
}
