//! Python bindings of redplan: the native module `redplan._redplan`, under the pure-Python package
//! `redplan` (see `python/redplan`). Thin wrappers over redplan-core; heavy work runs with the GIL
//! released.

mod bound;
mod convert;
mod errors;
mod map;
mod plan;
mod prohibited;
mod replay;
mod scenario;
mod spatial;
mod sweep;

/// Native core of the redplan package: scenarios, planners, plans, the prohibited area of the
/// configuration space, the proven speed bound and the rapier replay (rapier2d, or rapier3d for a
/// URDF arm).
#[pyo3::pymodule]
mod _redplan {
    use pyo3::prelude::*;

    #[pymodule_export]
    use crate::bound::bound;
    #[pymodule_export]
    use crate::map::map;
    #[pymodule_export]
    use crate::plan::{PyPlan, PyVerdict, evaluate, plan};
    #[pymodule_export]
    use crate::prohibited::{PyProhibitedArea, prohibited_area};
    #[pymodule_export]
    use crate::replay::{PyReplay, verify};
    #[pymodule_export]
    use crate::scenario::PyScenario;
    #[pymodule_export]
    use crate::spatial::PySpatialArm;
    #[pymodule_export]
    use crate::sweep::sweep;

    #[pymodule_init]
    fn init(m: &Bound<'_, PyModule>) -> PyResult<()> {
        let py = m.py();
        m.add("RedplanError", crate::errors::redplan_error(py)?)?;
        m.add("ScenarioError", crate::errors::scenario_error(py)?)?;
        m.add("InfeasibleError", crate::errors::infeasible_error(py)?)?;
        m.add("PLANNERS", redplan_core::PlannerKind::ALL.map(|k| k.name()))?;
        m.add("__version__", env!("CARGO_PKG_VERSION"))?;
        Ok(())
    }
}
