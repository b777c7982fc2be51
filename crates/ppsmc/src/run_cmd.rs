//! `ppsmc run SCENARIO [--out DIR]`: every controller of a scenario on every feasible
//! initial condition, compared on the same plant and disturbance. The runs are
//! [`ppsmc_engine::run`]'s; this command writes their files and prints the table.
//!
//! Files written into `DIR` (default `results/<scenario name>`), built in a temporary
//! folder beside it and swapped in as one unit with `manifest.json` (see
//! [`ppsmc_engine::output::ResultFolder`]; no file of an earlier run survives):
//!
//! - `metrics.json`: `{"scenario": NAME, "controllers": {KEY: M}}`. KEY is the
//!   controller's key in `[controllers]` for the first simulated initial condition and
//!   `KEY@x0=V` for every further one, V being the initial state as written, its values
//!   joined by `,` (`ppf@x0=2,-0.3`). M holds Table I's `J_u`, `J_peak`, `J_viol`, `IAE`,
//!   `ISE`, plus `peak_u`, `violation_intervals` (`[[t0, t1], ...]`, s), `reaching_time`
//!   (s or `null`), `exited`, `left_envelope_at`, `time_outside`, `duration`, the
//!   step-response metrics `rise_time`, `settling_time`, `overshoot`, `peak_time`,
//!   `settling_time_rho_inf`, `steady_state_error` ([`ppsmc_sim::step`]), `x0`, `k0`
//!   (the resolved outer gain), `label`, and `stop`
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

use crate::format::fmt3;
use crate::output::{write_json, write_trace};
use crate::plots::{self, Series};
use crate::scenario::Scenario;
use anyhow::Result;
use ppsmc_engine::output::ResultFolder;
use ppsmc_engine::run::{RunOutput, trace_file_name};
use ppsmc_sim::prelude::*;
use std::path::Path;

pub use ppsmc_engine::run::{
    MAX_TRACE_STEPS, MetricsFile, RunMetrics, default_out, entry_key, file_safe,
};

/// Loads `scenario` (a file or a built-in name), runs it and writes the files into `out`
/// (default `results/<name>`). Returns the metrics written.
pub fn run(scenario: &str, out: Option<&Path>) -> Result<MetricsFile> {
    let scn = ppsmc_engine::run::load(scenario)?;
    let out = out
        .map(Path::to_path_buf)
        .unwrap_or_else(|| default_out(&scn));
    let text = ppsmc_engine::scenario::read_text(scenario)?;
    let fingerprint = ppsmc_engine::output::sha256_hex(text.as_bytes());
    run_scenario(&scn, &out, Some(&fingerprint))
}

/// Runs a validated scenario, writes its files into a new folder that replaces `out`
/// as one unit ([`ResultFolder`]; `fingerprint` goes to its manifest) and prints the
/// table.
pub fn run_scenario(scn: &Scenario, out: &Path, fingerprint: Option<&str>) -> Result<MetricsFile> {
    let folder = ResultFolder::create(out, "run", &crate::interrupt::command_line())?;
    let dir = folder.path();
    let bar = crate::progress::Bar::new(false, "runs");
    let RunOutput { metrics, traces } = ppsmc_engine::run::run_scenario_with(scn, &bar)?;
    let written: Vec<String> = traces.iter().map(|(k, _)| trace_file_name(k)).collect();
    for ((_, trace), name) in traces.iter().zip(&written) {
        write_trace(&dir.join(name), trace)?;
    }
    write_json(&dir.join("metrics.json"), &metrics)?;
    let figure = write_figure(scn, dir, &metrics, &traces)?;
    folder.commit(fingerprint)?;
    print_table(&metrics);
    for n in &metrics.infeasible_initial {
        println!("  note: {n}");
    }
    println!(
        "\nWrote {} (metrics.json, trace_*.csv{})",
        out.display(),
        if figure { ", figure.png/.svg" } else { "" }
    );
    Ok(metrics)
}

/// The figure's title: `name: description` when it fits the figure's width (about 90
/// characters), else the name.
fn figure_title(scn: &Scenario) -> String {
    let long = format!("{}: {}", scn.name, scn.description);
    if scn.description.is_empty() || long.chars().count() > 90 {
        scn.name.clone()
    } else {
        long
    }
}

/// The initial condition as a legend label: `x0 = 2` or `e(0) = [2, -0.3]`.
fn initial_label(x0: &[f64]) -> String {
    let v: Vec<String> = x0.iter().map(|v| crate::format::short(*v)).collect();
    match v.as_slice() {
        [one] => format!("x0 = {one}"),
        _ => format!("e(0) = [{}]", v.join(", ")),
    }
}

/// Writes `figure.png/.svg` of the runs with a trace; `false` when there is none. The
/// traces come initial condition by initial condition, every controller for each, so
/// run `k` is controller `k % n` (its colour) from initial condition `k / n` (its dash).
fn write_figure(
    scn: &Scenario,
    out: &Path,
    file: &MetricsFile,
    traces: &[(String, Trace)],
) -> Result<bool> {
    let n = scn.controllers.len().max(1);
    let series: Vec<Series<'_>> = traces
        .iter()
        .enumerate()
        .filter(|(_, (_, t))| !t.is_empty())
        .map(|(k, (key, t))| {
            let def = &scn.controllers[(k % n).min(scn.controllers.len() - 1)];
            let m = file.controllers.get(key);
            let x0 = m.map(|m| m.x0.clone()).unwrap_or_default();
            let s = Series::new(def.label.clone(), t, k % n).initial(k / n, initial_label(&x0));
            match m {
                Some(m) => s.stopped(m.stop),
                None => s,
            }
        })
        .collect();
    if series.is_empty() {
        return Ok(false);
    }
    let title = figure_title(scn);
    let stem = out.join("figure");
    let meta = plots::Meta {
        title: &title,
        labels: &scn.labels,
        t_end: Some(scn.sim.t_end),
    };
    match scn.order() {
        Order::Second => plots::second_order_figure(&stem, &meta, &series)?,
        Order::First => plots::first_order_figure(&stem, &meta, &series, &file.infeasible_initial)?,
    }
    Ok(true)
}

/// A run's stop in the table's last column.
fn stop_cell(stop: &Stop) -> String {
    match stop {
        Stop::Horizon => "horizon".to_string(),
        Stop::EnvelopeLeft { t, .. } => format!("envelope left at t = {t:.3} s"),
        Stop::NonFinite { t } => format!("non-finite at t = {t:.3} s"),
        Stop::InputGainTooSmall { t, .. } => format!("|g| too small at t = {t:.3} s"),
    }
}

/// An optional table cell: [`fmt3`] or `-`.
fn opt3(v: Option<f64>) -> String {
    v.map(fmt3).unwrap_or_else(|| "-".into())
}

/// Prints the comparison table, then the step-response table, with a footnote when a
/// run stopped early (its metrics cover 0..t_stop).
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
        "  {:<w$} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}  stop",
        "controller", "J_u", "J_peak", "J_viol", "IAE", "ISE", "peak|u|", "left at", "t_outside"
    );
    for (k, m) in &file.controllers {
        println!(
            "  {:<w$} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}  {}{}",
            k,
            fmt3(m.table.j_u),
            fmt3(m.table.j_peak),
            fmt3(m.table.j_viol),
            fmt3(m.table.iae),
            fmt3(m.table.ise),
            fmt3(m.table.peak_u),
            opt3(m.left_envelope_at),
            fmt3(m.time_outside),
            stop_cell(&m.stop),
            if m.stop.completed() { "" } else { " *" }
        );
    }
    println!(
        "\n  Step response of y = e1(0) - e1 with yfinal = y at the last sample, as python-control's step_info"
    );
    println!(
        "  (rise 10..90 %, settling to 2 % of yfinal; settle rho: |e1| < rho_inf from then on; e_ss = e1 at the last sample)"
    );
    println!(
        "  {:<w$} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}",
        "controller", "rise", "settle 2%", "settle rho", "overshoot%", "peak t", "e_ss"
    );
    for (k, m) in &file.controllers {
        let st = &m.step;
        println!(
            "  {:<w$} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}{}",
            k,
            opt3(st.rise_time),
            opt3(st.settling_time),
            opt3(st.online.settling_time_rho_inf),
            opt3(st.online.overshoot),
            opt3(st.online.peak_time),
            opt3(st.online.steady_state_error),
            if m.stop.completed() { "" } else { " *" }
        );
    }
    if file.controllers.values().any(|m| !m.stop.completed()) {
        println!(
            "  * stopped early: the run's metrics (both tables) cover 0..t_stop only; `left at` and `t_outside` say when it left the envelope and for how long it was outside (times in s)"
        );
    }
}
