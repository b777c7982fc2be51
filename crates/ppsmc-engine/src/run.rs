//! The engine of `ppsmc run`: every controller of a scenario on every feasible initial
//! condition, compared on the same plant and disturbance, as typed data (the content of
//! `metrics.json` and one trace per run), with the checks that the files a run writes
//! are named uniquely.
//!
//! Entry keys: a controller's key in `[controllers]` for the first simulated initial
//! condition and `KEY@x0=V` for every further one, V being the initial state as written,
//! its values joined by `,` (`ppf@x0=2,-0.3`). Trace files are `trace_KEY.csv` with the
//! characters other than letters, digits and `._-@=,+` replaced by `_` ([`file_safe`]).
//!
//! A run that ends early (envelope left by a law that needs xi, a non-finite value, |g|
//! below `plant.g_min`) is a result, not an error: its [`Stop`] says why.

use crate::error::{Error, Result};
use crate::output::TableMetrics;
use crate::scenario::{self, Scenario, ScenarioError};
use indexmap::IndexMap;
use ppsmc_sim::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// One entry of `metrics.json`.
#[derive(Debug, Clone, Serialize)]
pub struct RunMetrics {
    /// The controller's label.
    pub label: String,
    /// The initial state, as written (one value for first-order plants).
    pub x0: Vec<f64>,
    /// The outer gain k0 used (resolved from the guideline when given so).
    pub k0: f64,
    /// J_u, J_peak, J_viol, IAE, ISE, peak_u and violation_intervals.
    #[serde(flatten)]
    pub table: TableMetrics,
    /// First time with |s| <= eps, s.
    pub reaching_time: Option<f64>,
    /// Whether the run left the envelope (some |e1| >= rho, or it stopped there).
    pub exited: bool,
    /// First time with |e1| >= rho (the exit time of a run stopped at the envelope), s.
    pub left_envelope_at: Option<f64>,
    /// Total time with |e1| > rho, s.
    pub time_outside: f64,
    /// The time the metrics cover, s: the horizon, or t_stop for a run that stopped
    /// early (every metric covers 0..t_stop).
    pub duration: f64,
    /// Rise time, settling times, overshoot, peak time, steady-state error of the
    /// response y = e1(0) - e1 with yfinal its last sample ([`ppsmc_sim::step`]).
    #[serde(flatten)]
    pub step: StepInfo,
    /// Why the run ended.
    pub stop: Stop,
    /// The same, in words.
    pub stop_description: String,
}

/// `metrics.json`: `{"scenario": NAME, "controllers": {KEY: M}}` and the initial
/// conditions not simulated.
#[derive(Debug, Clone, Serialize)]
pub struct MetricsFile {
    /// The scenario's name.
    pub scenario: String,
    /// One entry per controller and simulated initial condition.
    pub controllers: IndexMap<String, RunMetrics>,
    /// Initial conditions outside the envelope, not simulated, with the reason.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub infeasible_initial: Vec<String>,
}

/// Everything a run of a scenario gives: the metrics and, per entry key (in the order of
/// [`MetricsFile::controllers`]), the recorded trace.
#[derive(Debug, Clone)]
pub struct RunOutput {
    /// The content of `metrics.json`.
    pub metrics: MetricsFile,
    /// `(entry key, trace)` of every run.
    pub traces: Vec<(String, Trace)>,
}

/// The most steps `ppsmc run` takes (it keeps every trace in memory).
pub const MAX_TRACE_STEPS: usize = 2_000_000;

/// The JSON key (and trace file suffix) of controller `key` at initial condition `x0`;
/// `first` for the first simulated initial condition.
pub fn entry_key(key: &str, x0: &[f64], first: bool) -> String {
    if first {
        key.to_string()
    } else {
        let v: Vec<String> = x0.iter().map(|v| v.to_string()).collect();
        format!("{key}@x0={}", v.join(","))
    }
}

/// `key` made safe as part of a file name.
pub fn file_safe(key: &str) -> String {
    key.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._-@=,+".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The trace file of entry `key`: `trace_KEY.csv` (see [`file_safe`]).
pub fn trace_file_name(key: &str) -> String {
    format!("trace_{}.csv", file_safe(key))
}

/// The default output folder of a scenario: `results/<name>`.
pub fn default_out(scn: &Scenario) -> PathBuf {
    let name = file_safe(&scn.name);
    // An empty name, `.` or `..` would write into results/ itself or above it.
    let name = if name.chars().all(|c| c == '.') {
        "scenario".to_string()
    } else {
        name
    };
    Path::new("results").join(name)
}

/// Refuses a scenario whose runs would write the same file twice (two identical initial
/// conditions, or two controller keys that map to the same `trace_KEY.csv`) or that has
/// nothing to simulate. `scenario` names the source in the error.
pub fn check_unique_outputs(scenario: &str, scn: &Scenario) -> Result<(), ScenarioError> {
    let err = |key: &str, message: String| ScenarioError {
        source_name: scenario.into(),
        key: Some(key.into()),
        line: None,
        message,
    };
    for (i, a) in scn.initial_written.iter().enumerate() {
        if let Some(j) = scn.initial_written.iter().take(i).position(|b| b == a) {
            return Err(err(
                "initial",
                format!(
                    "initial conditions {j} and {i} are the same ({a:?}); each run's files are named by it, so give each initial condition once"
                ),
            ));
        }
    }
    let mut seen: Vec<(String, &str)> = Vec::new();
    for def in &scn.controllers {
        let file = file_safe(&def.key);
        if let Some((_, other)) = seen.iter().find(|(f, _)| *f == file) {
            return Err(err(
                "controllers",
                format!(
                    "controllers `{other}` and `{}` would both write trace_{file}.csv; rename one (keys keep letters, digits and ._-@=,+; other characters become _)",
                    def.key
                ),
            ));
        }
        seen.push((file, &def.key));
    }
    if !scn.initial.iter().any(|x0| scn.feasible(x0)) {
        return Err(err(
            "initial",
            format!(
                "no initial condition is inside the envelope |e1(0)| < rho0 = {}, so there is nothing to simulate",
                scn.ppf.rho0()
            ),
        ));
    }
    Ok(())
}

/// Loads `scenario` (a file or a built-in name) for `ppsmc run`: refuses more than
/// [`MAX_TRACE_STEPS`] steps and outputs that would collide ([`check_unique_outputs`]).
pub fn load(scenario: &str) -> Result<Scenario> {
    let scn = scenario::load(scenario)?;
    check_runnable(scenario, &scn)?;
    Ok(scn)
}

/// The checks `ppsmc run` adds to a valid scenario (named `source` in errors): at most
/// [`MAX_TRACE_STEPS`] steps per trace, and output names that do not collide.
///
/// # Errors
/// A [`ScenarioError`] naming the key.
pub fn check_runnable(source: &str, scn: &Scenario) -> Result<(), ScenarioError> {
    let steps = scn.sim.steps();
    if steps > MAX_TRACE_STEPS {
        return Err(ScenarioError {
            source_name: source.into(),
            key: Some("sim.dt".into()),
            line: None,
            message: format!(
                "t_end / dt = {steps} steps, but `ppsmc run` keeps and writes every step of every trace (about 100 bytes of memory and 200 bytes of CSV per step and controller), so it takes at most {MAX_TRACE_STEPS} steps; use a larger dt or a shorter t_end, or `ppsmc sweep`, which keeps only the metrics"
            ),
        });
    }
    check_unique_outputs(source, scn)
}

/// Runs every controller of a validated scenario on every feasible initial condition.
///
/// # Errors
/// [`Error::Failed`] when a controller cannot be built.
pub fn run_scenario(scn: &Scenario) -> Result<RunOutput> {
    run_scenario_with(scn, &crate::NoProgress)
}

/// [`run_scenario`], telling `progress` of each finished run (controller x initial
/// condition).
///
/// # Errors
/// [`Error::Failed`] when a controller cannot be built.
pub fn run_scenario_with(scn: &Scenario, progress: &dyn crate::Progress) -> Result<RunOutput> {
    let feasible = scn.initial.iter().filter(|x| scn.feasible(x)).count();
    progress.start((feasible * scn.controllers.len()) as u64);
    let mut entries = IndexMap::new();
    let mut traces: Vec<(String, Trace)> = Vec::new();
    let mut infeasible = Vec::new();
    let mut first = true;
    for (i, (x0, written)) in scn.initial.iter().zip(&scn.initial_written).enumerate() {
        if !scn.feasible(x0) {
            infeasible.push(format!(
                "initial condition {i} ({written:?}): |e1(0)| = {} >= rho0 = {}, outside the envelope at t = 0; not simulated",
                x0[0].abs(),
                scn.ppf.rho0()
            ));
            continue;
        }
        for def in &scn.controllers {
            let key = entry_key(&def.key, written, first);
            let r = scn
                .run(def, *x0)
                .map_err(|e| Error::Failed(format!("building controller `{}`: {e}", def.key)))?;
            let m = &r.metrics;
            let label = if first {
                def.label.clone()
            } else {
                format!("{}, x0 = {written:?}", def.label)
            };
            entries.insert(
                key.clone(),
                RunMetrics {
                    label,
                    x0: written.clone(),
                    k0: scn.k0(&def.spec, *x0),
                    table: TableMetrics::from(m),
                    reaching_time: m.reaching_time,
                    exited: m.exited,
                    left_envelope_at: m.left_envelope_at,
                    time_outside: m.time_outside,
                    duration: m.duration,
                    step: step_info(&r.trace, scn.ppf.rho_inf()),
                    stop: r.stop,
                    stop_description: describe_stop(scn, &r.stop),
                },
            );
            traces.push((key, r.trace));
            progress.advance(1);
        }
        first = false;
    }
    progress.finish();
    let metrics = MetricsFile {
        scenario: scn.name.clone(),
        controllers: entries,
        infeasible_initial: infeasible,
    };
    Ok(RunOutput { metrics, traces })
}

/// A stop reason in words, naming the scenario's tolerance for |g|; for a run that
/// stopped early, also that its metrics cover only the part before the stop.
pub fn describe_stop(scn: &Scenario, stop: &Stop) -> String {
    let why = match stop {
        Stop::InputGainTooSmall { .. } => format!(
            "{} (below plant.g_min = {}): the law cannot cancel the model there",
            stop.describe(),
            scn.g_min
        ),
        s => s.describe(),
    };
    match stop {
        Stop::Horizon => why,
        Stop::EnvelopeLeft { t, .. }
        | Stop::NonFinite { t }
        | Stop::InputGainTooSmall { t, .. } => {
            format!("{why}; the metrics cover 0..{t} s only (the run stopped there)")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_and_file_names() {
        assert_eq!(entry_key("ppf", &[2.0, -0.3], true), "ppf");
        assert_eq!(entry_key("ppf", &[2.0, -0.3], false), "ppf@x0=2,-0.3");
        assert_eq!(file_safe("a b/c@x0=1,2"), "a_b_c@x0=1,2");
        assert_eq!(trace_file_name("x y"), "trace_x_y.csv");
    }

    #[test]
    fn the_paper_scenario_runs_every_controller() {
        let scn = load("paper-second-order").unwrap();
        let out = run_scenario(&scn).unwrap();
        let keys: Vec<&String> = out.metrics.controllers.keys().collect();
        assert_eq!(keys.len(), scn.controllers.len());
        assert_eq!(out.traces.len(), keys.len());
        for ((k, t), key) in out.traces.iter().zip(keys) {
            assert_eq!(k, key);
            assert!(!t.is_empty());
        }
    }
}
