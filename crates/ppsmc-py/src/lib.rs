//! The `ppsmc` Python module (its native part, `ppsmc._ppsmc`): scenarios, runs,
//! sweeps and the control laws of the `ppsmc-engine` crate. Only conversions and error
//! mapping live here; the logic is the engine's (`ppsmc_engine::api` and the engines
//! it composes). The Python package (`python/ppsmc`) re-exports these names and holds
//! the type stubs.

mod convert;
mod laws;
mod run;

use pyo3::prelude::*;

pyo3::create_exception!(
    ppsmc,
    ScenarioError,
    pyo3::exceptions::PyValueError,
    "An invalid scenario or sweep (the CLI's exit code 2): `str(e)` is the CLI's message \
     `file:line: key `path`: message`; attributes `source_name`, `line` (or None), `key` \
     (or None) and `detail` (the message alone)."
);

pyo3::create_exception!(
    ppsmc,
    StepError,
    pyo3::exceptions::PyValueError,
    "A law step that cannot be computed (state outside the envelope for a law that needs \
     xi, a non-finite input or output, |g| too small); `index` is the failed element of \
     `step_many` (None for `step`)."
);

/// The native module.
#[pymodule]
fn _ppsmc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("StepError", py.get_type::<StepError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    run::register(m)?;
    laws::register(m)?;
    Ok(())
}
