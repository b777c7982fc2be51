//! `ppsmc run SCENARIO [--out DIR]`: every controller of a scenario on every feasible
//! initial condition, compared on the same plant and disturbance.
//!
//! Files written into `DIR` (default `results/<scenario name>`), each atomically:
//!
//! - `metrics.json`: `{"scenario": NAME, "controllers": {KEY: M}}`. KEY is the
//!   controller's key in `[controllers]` for the first simulated initial condition and
//!   `KEY@x0=V` for every further one, V being the initial state as written, its values
//!   joined by `,` (`ppf@x0=2,-0.3`). M holds Table I's `J_u`, `J_peak`, `J_viol`, `IAE`,
//!   `ISE`, plus `peak_u`, `violation_intervals` (`[[t0, t1], ...]`, s), `reaching_time`
//!   (s or `null`), `x0`, `k0` (the resolved outer gain), `label`, and `stop`
//!   (`{"reason": "horizon" | "envelope_left" | "non_finite" | "input_gain_too_small",
//!   ...}` with the time and value where a run ended early) with `stop_description`.
//!   Initial conditions outside the envelope (kept by `allow_infeasible_initial`) are
//!   listed under `"infeasible_initial"`, not simulated.
//! - `trace_KEY.csv` (one per entry of `controllers`, with the same KEY; characters other
//!   than letters, digits and `._-@=,+` become `_`): one row per step.
//! - `figure.png` / `figure.svg`: all runs overlaid, as the paper's Fig. 2 (second-order
//!   plants: e1 with the envelope, e2, |e1|/rho, phase portrait) or Fig. 1 (first order:
//!   x with the envelope, u).
//!
//! A run that ends early (envelope left by a law that needs xi, a non-finite value, |g|
//! below `plant.g_min`) is a result, not an error: it is reported with its reason and
//! the command still exits 0. Invalid scenario files exit 2.

use crate::output::{TableMetrics, fmt3, write_json, write_trace};
use crate::plots::{self, Series};
use crate::scenario::{self, Scenario};
use anyhow::{Context, Result};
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
    /// Why the run ended.
    pub stop: Stop,
    /// The same, in words.
    pub stop_description: String,
}

/// `metrics.json`.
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

/// Refuses a scenario whose runs would write the same file twice: two identical initial
/// conditions, or two controller keys that map to the same `trace_KEY.csv`.
fn check_unique_outputs(scenario: &str, scn: &Scenario) -> Result<(), scenario::ScenarioError> {
    let err = |key: &str, message: String| scenario::ScenarioError {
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

/// The most steps `ppsmc run` takes (it keeps every trace in memory).
pub const MAX_TRACE_STEPS: usize = 2_000_000;

/// Loads `scenario` (a file or a built-in name), runs it and writes the files into `out`
/// (default `results/<name>`). Returns the metrics written.
pub fn run(scenario: &str, out: Option<&Path>) -> Result<MetricsFile> {
    let scn = scenario::load(scenario)?;
    let steps = scn.sim.steps();
    if steps > MAX_TRACE_STEPS {
        return Err(scenario::ScenarioError {
            source_name: scenario.into(),
            key: Some("sim.dt".into()),
            line: None,
            message: format!(
                "t_end / dt = {steps} steps, but `ppsmc run` keeps and writes every step of every trace (about 100 bytes of memory and 200 bytes of CSV per step and controller), so it takes at most {MAX_TRACE_STEPS} steps; use a larger dt or a shorter t_end, or `ppsmc sweep`, which keeps only the metrics"
            ),
        }
        .into());
    }
    check_unique_outputs(scenario, &scn)?;
    let out = out
        .map(Path::to_path_buf)
        .unwrap_or_else(|| default_out(&scn));
    run_scenario(&scn, &out)
}

/// Runs a validated scenario and writes its files into `out`.
pub fn run_scenario(scn: &Scenario, out: &Path) -> Result<MetricsFile> {
    crate::output::create_out_dir(out)?;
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
                .with_context(|| format!("building controller `{}`", def.key))?;
            let m = &r.metrics;
            entries.insert(
                key.clone(),
                RunMetrics {
                    label: if first {
                        def.label.clone()
                    } else {
                        format!("{}, x0 = {written:?}", def.label)
                    },
                    x0: written.clone(),
                    k0: scn.k0(&def.spec, *x0),
                    table: TableMetrics::from(m),
                    reaching_time: m.reaching_time,
                    stop: r.stop,
                    stop_description: describe_stop(scn, &r.stop),
                },
            );
            traces.push((key, r.trace));
        }
        first = false;
    }
    let file = MetricsFile {
        scenario: scn.name.clone(),
        controllers: entries,
        infeasible_initial: infeasible,
    };
    for (key, trace) in &traces {
        write_trace(&out.join(format!("trace_{}.csv", file_safe(key))), trace)?;
    }
    write_json(&out.join("metrics.json"), &file)?;
    let figure = write_figure(scn, out, &file, &traces)?;
    print_table(&file);
    for n in &file.infeasible_initial {
        println!("  note: {n}");
    }
    for stale in stale_traces(out, &traces) {
        println!(
            "  note: {stale} in {} is from an earlier run (this run did not write it)",
            out.display()
        );
    }
    println!(
        "\nWrote {} (metrics.json, trace_*.csv{})",
        out.display(),
        if figure { ", figure.png/.svg" } else { "" }
    );
    Ok(file)
}

/// The `trace_*.csv` files in `out` that this run did not write (left by an earlier run
/// into the same folder; they are not removed).
fn stale_traces(out: &Path, traces: &[(String, Trace)]) -> Vec<String> {
    let written: Vec<String> = traces
        .iter()
        .map(|(k, _)| format!("trace_{}.csv", file_safe(k)))
        .collect();
    let Ok(dir) = std::fs::read_dir(out) else {
        return Vec::new();
    };
    let mut stale: Vec<String> = dir
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.starts_with("trace_") && n.ends_with(".csv") && !written.contains(n))
        .collect();
    stale.sort();
    stale
}

/// A stop reason in words, naming the scenario's tolerance for |g|.
fn describe_stop(scn: &Scenario, stop: &Stop) -> String {
    match stop {
        Stop::InputGainTooSmall { .. } => format!(
            "{} (below plant.g_min = {}): the law cannot cancel the model there",
            stop.describe(),
            scn.g_min
        ),
        s => s.describe(),
    }
}

fn write_figure(
    scn: &Scenario,
    out: &Path,
    file: &MetricsFile,
    traces: &[(String, Trace)],
) -> Result<bool> {
    let series: Vec<Series<'_>> = traces
        .iter()
        .filter(|(_, t)| !t.is_empty())
        .map(|(k, t)| Series {
            label: file
                .controllers
                .get(k)
                .map(|m| m.label.clone())
                .unwrap_or_else(|| k.clone()),
            trace: t,
        })
        .collect();
    if series.is_empty() {
        return Ok(false);
    }
    // The figure's width fits about 90 characters of title.
    let long = format!("{}: {}", scn.name, scn.description);
    let title = if scn.description.is_empty() || long.chars().count() > 90 {
        scn.name.clone()
    } else {
        long
    };
    let stem = out.join("figure");
    match scn.order() {
        Order::Second => plots::second_order_figure(&stem, &title, &series)?,
        Order::First => {
            plots::first_order_figure(&stem, &title, &series, &file.infeasible_initial)?
        }
    }
    Ok(true)
}

/// Prints the comparison table.
pub fn print_table(file: &MetricsFile) {
    let w = file
        .controllers
        .keys()
        .map(|k| k.chars().count())
        .max()
        .unwrap_or(0)
        .max(10);
    println!("\nScenario `{}`", file.scenario);
    println!(
        "  {:<w$} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}  stop",
        "controller", "J_u", "J_peak", "J_viol", "IAE", "ISE", "peak|u|"
    );
    for (k, m) in &file.controllers {
        let stop = match m.stop {
            Stop::Horizon => "horizon".to_string(),
            Stop::EnvelopeLeft { t, .. } => format!("envelope left at t = {t:.3} s"),
            Stop::NonFinite { t } => format!("non-finite at t = {t:.3} s"),
            Stop::InputGainTooSmall { t, .. } => format!("|g| too small at t = {t:.3} s"),
        };
        println!(
            "  {:<w$} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}  {}",
            k,
            fmt3(m.table.j_u),
            fmt3(m.table.j_peak),
            fmt3(m.table.j_viol),
            fmt3(m.table.iae),
            fmt3(m.table.ise),
            fmt3(m.table.peak_u),
            stop
        );
    }
}
