//! `ppsmc.load`, `ppsmc.Scenario`, `ppsmc.Result` and `ppsmc.sweep`.

use crate::convert::{array, engine_error, to_python, toml_value};
use ppsmc_engine::api::{self, Column};
use ppsmc_engine::output::json_text;
use ppsmc_engine::run::{RunOutput, run_scenario};
use ppsmc_engine::sweep::Progress;
use ppsmc_sim::prelude::Trace;
use pyo3::exceptions::{PyImportError, PyKeyError, PyRuntimeError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};

/// Adds the classes and functions of this file to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Scenario>()?;
    m.add_class::<RunResult>()?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(check, m)?)?;
    Ok(())
}

/// A validated scenario, ready to run (the checks of `ppsmc run`).
#[pyclass(module = "ppsmc", frozen)]
pub struct Scenario {
    scn: ppsmc_engine::scenario::Scenario,
}

/// Loads a scenario file or a built-in scenario name, as `ppsmc run NAME` does.
#[pyfunction]
fn load(py: Python<'_>, path_or_name: PathBuf) -> PyResult<Scenario> {
    let name = path_or_name.to_string_lossy().into_owned();
    let scn = ppsmc_engine::run::load(&name).map_err(|e| engine_error(py, e))?;
    Ok(Scenario { scn })
}

#[pymethods]
impl Scenario {
    /// A scenario from TOML text; `source` names it in error messages.
    #[staticmethod]
    #[pyo3(signature = (text, source = "<string>"))]
    fn from_toml(py: Python<'_>, text: &str, source: &str) -> PyResult<Self> {
        let scn = api::scenario_for_run(text, source).map_err(|e| engine_error(py, e))?;
        Ok(Self { scn })
    }

    /// A scenario from a dict shaped like the TOML file (e.g. `tomllib.load`'s);
    /// validated as its TOML text, whose line numbers the error messages give.
    #[staticmethod]
    #[pyo3(signature = (d, source = "<dict>"))]
    fn from_dict(py: Python<'_>, d: &Bound<'_, PyDict>, source: &str) -> PyResult<Self> {
        let text = toml_text(d)?;
        Self::from_toml(py, &text, source)
    }

    /// The TOML text `from_dict` validates for `d`.
    #[staticmethod]
    fn dict_to_toml(d: &Bound<'_, PyDict>) -> PyResult<String> {
        toml_text(d)
    }

    /// The scenario's name.
    #[getter]
    fn name(&self) -> String {
        self.scn.name.clone()
    }

    /// The controller keys, in file order.
    #[getter]
    fn controllers(&self) -> Vec<String> {
        self.scn.controllers.iter().map(|c| c.key.clone()).collect()
    }

    /// Runs every controller on every feasible initial condition (`ppsmc run`),
    /// without the GIL.
    fn run(&self, py: Python<'_>) -> PyResult<RunResult> {
        let out = py
            .detach(|| run_scenario(&self.scn))
            .map_err(|e| engine_error(py, e))?;
        Ok(RunResult { out })
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario({:?}, controllers={:?})",
            self.scn.name,
            self.controllers()
        )
    }
}

fn toml_text(d: &Bound<'_, PyDict>) -> PyResult<String> {
    let v = toml_value(d.as_any(), "")?;
    toml::to_string(&v).map_err(|e| PyRuntimeError::new_err(format!("writing TOML: {e}")))
}

/// What `Scenario.run()` gives: the metrics and one trace per entry.
#[pyclass(module = "ppsmc", name = "Result", frozen)]
pub struct RunResult {
    out: RunOutput,
}

#[pymethods]
impl RunResult {
    /// The `controllers` part of metrics.json: entry key -> metrics dict.
    #[getter]
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.out.metrics.controllers)
    }

    /// The whole metrics.json as a dict (scenario, controllers, infeasible_initial).
    #[getter]
    fn metrics_file<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.out.metrics)
    }

    /// The text of metrics.json, byte for byte as `ppsmc run` writes it.
    fn metrics_json(&self, py: Python<'_>) -> PyResult<String> {
        json_text(&self.out.metrics).map_err(|e| engine_error(py, e))
    }

    /// The entry keys (metrics and traces), in order.
    #[getter]
    fn names(&self) -> Vec<String> {
        self.out.traces.iter().map(|(k, _)| k.clone()).collect()
    }

    /// The trace of entry `name` as numpy arrays: t, e1, e2, u, u_unsat, s, xi (NaN
    /// where absent), rho, gain, region (uint8: 0 inner, 1 outer), saturated (bool), d.
    fn trace<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyDict>> {
        trace_dict(py, self.find(name)?)
    }

    /// The trace of entry `name` as a pandas DataFrame (needs pandas).
    fn to_pandas<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        let tr = trace_dict(py, self.find(name)?)?;
        let pd = py
            .import("pandas")
            .map_err(|_| PyImportError::new_err("to_pandas needs pandas: pip install pandas"))?;
        pd.call_method1("DataFrame", (tr,))
    }

    fn __repr__(&self) -> String {
        format!(
            "Result({:?}, entries={:?})",
            self.out.metrics.scenario,
            self.names()
        )
    }
}

impl RunResult {
    fn find(&self, name: &str) -> PyResult<&Trace> {
        self.out
            .traces
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, t)| t)
            .ok_or_else(|| {
                PyKeyError::new_err(format!(
                    "no entry `{name}`; the entries are: {}",
                    self.names().join(", ")
                ))
            })
    }
}

fn trace_dict<'py>(py: Python<'py>, t: &Trace) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let xi: Vec<f64> = t.xi.iter().map(|x| x.unwrap_or(f64::NAN)).collect();
    for (k, v) in [
        ("t", &t.t),
        ("e1", &t.e1),
        ("e2", &t.e2),
        ("u", &t.u),
        ("u_unsat", &t.u_unsat),
        ("s", &t.s),
        ("xi", &xi),
        ("rho", &t.rho),
        ("gain", &t.gain),
    ] {
        d.set_item(k, array(py, v.clone()))?;
    }
    d.set_item("region", array(py, t.region.clone()))?;
    d.set_item("saturated", array(py, t.saturated.clone()))?;
    d.set_item("d", array(py, t.d.clone()))?;
    Ok(d)
}

/// Progress on stderr: `sweep: done/total runs`, redrawn at every percent.
struct Bar {
    total: AtomicU64,
    done: AtomicU64,
    on: bool,
}

impl Bar {
    fn draw(&self, done: u64) {
        let total = self.total.load(Ordering::Relaxed);
        let mut err = std::io::stderr().lock();
        // Progress is best effort: a closed stderr must not fail the sweep.
        let _ = write!(err, "\rsweep: {done}/{total} runs");
        let _ = err.flush();
    }
}

impl Progress for Bar {
    fn start(&self, runs: u64) {
        self.total.store(runs, Ordering::Relaxed);
        if self.on {
            self.draw(0);
        }
    }
    fn advance(&self, runs: u64) {
        let before = self.done.fetch_add(runs, Ordering::Relaxed);
        let step = (self.total.load(Ordering::Relaxed) / 100).max(1);
        if self.on && (before + runs) / step != before / step {
            self.draw(before + runs);
        }
    }
    fn finish(&self) {
        if self.on {
            self.draw(self.done.load(Ordering::Relaxed));
            let _ = writeln!(std::io::stderr());
        }
    }
}

/// Runs the sweep file `path` in memory without the GIL and returns
/// `{"runs": {column: array}, "summary": dict, "sweep": dict, "traces": {index:
/// trace dict}, "threads": n, "seconds": s}`.
#[pyfunction]
#[pyo3(signature = (path, threads = None, progress = true))]
fn sweep<'py>(
    py: Python<'py>,
    path: PathBuf,
    threads: Option<usize>,
    progress: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let bar = Bar {
        total: AtomicU64::new(0),
        done: AtomicU64::new(0),
        on: progress,
    };
    let table = py
        .detach(|| api::sweep_table(&path, threads, &bar))
        .map_err(|e| engine_error(py, e))?;
    let runs = PyDict::new(py);
    let np = py.import("numpy")?;
    for (name, col) in table.columns {
        let v = match col {
            Column::UInt(v) => array(py, v),
            Column::Float(v) => array(py, v),
            Column::Text(v) => np.call_method1("array", (v,))?,
        };
        runs.set_item(name, v)?;
    }
    let d = PyDict::new(py);
    d.set_item("runs", runs)?;
    let traces = PyDict::new(py);
    for (i, tr) in &table.traces {
        traces.set_item(i, trace_dict(py, tr)?)?;
    }
    d.set_item("traces", traces)?;
    d.set_item("summary", to_python(py, &table.summary)?)?;
    d.set_item("sweep", to_python(py, &table.manifest)?)?;
    d.set_item("threads", table.threads)?;
    d.set_item("seconds", table.seconds)?;
    Ok(d)
}

/// `ppsmc check SCENARIO --json` as a dict: every condition and bound of the theory next
/// to a simulation (the layout of `check --json`), computed without the GIL.
#[pyfunction]
fn check<'py>(py: Python<'py>, scenario: &Scenario) -> PyResult<Bound<'py, PyAny>> {
    let rep = py
        .detach(|| ppsmc_report::check::evaluate(&scenario.scn))
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    let d = to_python(py, &rep)?;
    d.set_item("exit_code", rep.exit_code())?;
    Ok(d)
}
