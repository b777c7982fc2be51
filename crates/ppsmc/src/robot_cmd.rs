//! `ppsmc run ROBOT.toml [--out DIR]` for robot scenarios (a top-level `[robot]` table;
//! `docs/robots.md`): every controller on every initial condition, with computed
//! torque and per-joint prescribed-performance laws. The runs are
//! [`ppsmc_engine::robot`]'s; this command writes their files and prints the table.
//!
//! Files written into `DIR` (default `results/<scenario name>`), each atomically:
//!
//! - `metrics.json`: `{"scenario", "robot", "joints": [NAMES], "runs": {KEY: R}}` with R
//!   holding `label`, `law`, `q0`, `qd0`, `stop` (`reason`, its time and value, and
//!   `joint`: the 0-based joint whose law stopped the run, or null),
//!   `stop_description`, `all_inside`, `worst_joint` (the joint with the largest
//!   J_peak), `worst` (its metrics) and `joints` (`{NAME: metrics}`, each as a scalar
//!   run's: e1 = the joint's error, u = its applied torque).
//! - `trace_KEY.csv`: `t`, then per joint NAME `q_NAME, q_ref_NAME, e_NAME, de_NAME,
//!   rho_NAME, s_NAME, tau_NAME, tau_unsat_NAME, d_NAME`.
//! - `figure.png` / `figure.svg`: per joint, the error in its envelope and the torque.
//!
//! `ppsmc sweep SWEEP.toml` whose `base` is a robot scenario is [`sweep`]: the runs are
//! [`ppsmc_engine::robot::sweep`]'s; this prints the summary.

use crate::format::fmt3;
use crate::output::{create_out_dir, write_atomic, write_json};
use crate::plots::{JointPanels, Series, robot_figure};
use anyhow::Result;
use ppsmc_engine::robot::{RobotMetricsFile, RobotScenario, run_robot};
use ppsmc_engine::run::{file_safe, trace_file_name};
use std::path::{Path, PathBuf};

/// Whether `scenario` (a file or a built-in name) is a robot scenario: its text has a
/// top-level `[robot]` table. A file that cannot be read is not (the scalar command
/// then reports the error).
pub fn is_robot(scenario: &str) -> bool {
    ppsmc_engine::scenario::read_text(scenario)
        .is_ok_and(|t| ppsmc_engine::robot::is_robot_text(&t))
}

/// Loads the robot scenario at `scenario`, runs it and writes its files into `out`
/// (default `results/<name>`).
pub fn run(scenario: &str, out: Option<&Path>) -> Result<RobotMetricsFile> {
    let scn = ppsmc_engine::robot::load(scenario).map_err(ppsmc_engine::Error::from)?;
    let out = out.map_or_else(|| default_out(&scn), Path::to_path_buf);
    run_scenario(&scn, &out)
}

fn default_out(scn: &RobotScenario) -> PathBuf {
    // As for scalar scenarios: an empty name, `.` or `..` would write above results/.
    match file_safe(&scn.name) {
        n if n.chars().all(|c| c == '.') => Path::new("results").join("scenario"),
        n => Path::new("results").join(n),
    }
}

/// Runs a validated robot scenario, writes its files into `out` and prints the table.
pub fn run_scenario(scn: &RobotScenario, out: &Path) -> Result<RobotMetricsFile> {
    create_out_dir(out)?;
    let output = run_robot(scn);
    for r in &output.runs {
        let csv = r.csv(&scn.joint_names);
        write_atomic(&out.join(trace_file_name(&r.key)), csv.as_bytes())?;
    }
    write_json(&out.join("metrics.json"), &output.metrics)?;
    let n_ctl = scn.file.controllers.len().max(1);
    let joints: Vec<Vec<Series<'_>>> = (0..scn.joint_names.len())
        .map(|j| {
            output
                .runs
                .iter()
                .filter(|r| r.traces.get(j).is_some_and(|t| !t.is_empty()))
                .map(|r| {
                    let label = output.metrics.runs[&r.key].label.clone();
                    let q0: Vec<String> = scn.file.initial[r.initial]
                        .q
                        .iter()
                        .map(|v| crate::format::short(*v))
                        .collect();
                    Series::new(label, &r.traces[j], r.controller % n_ctl)
                        .initial(r.initial, format!("q(0) = [{}]", q0.join(", ")))
                        .stopped(r.stop.stop)
                })
                .collect()
        })
        .collect();
    let panels: Vec<JointPanels<'_, '_>> = scn
        .joint_names
        .iter()
        .zip(&joints)
        .map(|(name, series)| JointPanels { name, series })
        .collect();
    let figure = panels.iter().all(|p| !p.series.is_empty());
    if figure {
        let title = if scn.description.is_empty() || scn.description.len() + scn.name.len() > 90 {
            scn.name.clone()
        } else {
            format!("{}: {}", scn.name, scn.description)
        };
        robot_figure(&out.join("figure"), &title, scn.sim.t_end, &panels)?;
    }
    print_table(&output.metrics);
    println!(
        "\nWrote {} (metrics.json, trace_*.csv{})",
        out.display(),
        if figure { ", figure.png/.svg" } else { "" }
    );
    Ok(output.metrics)
}

/// The width of the run column (at least 10).
fn key_width(file: &RobotMetricsFile) -> usize {
    file.runs
        .keys()
        .map(|k| k.chars().count())
        .fold(10, usize::max)
}

/// Prints one line per run and joint.
pub fn print_table(file: &RobotMetricsFile) {
    println!("\nRobot scenario `{}` ({})", file.scenario, file.robot);
    let w = key_width(file);
    println!(
        "  {:<w$} {:>6} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}  stop",
        "run", "joint", "J_peak", "J_viol", "IAE", "J_u", "peak|tau|", "reach t"
    );
    for (k, r) in &file.runs {
        for (name, m) in &r.joints {
            let worst = if *name == r.worst_joint { "*" } else { "" };
            println!(
                "  {:<w$} {:>6} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}  {}",
                k,
                format!("{name}{worst}"),
                fmt3(m.j_peak),
                fmt3(m.j_viol),
                fmt3(m.iae),
                fmt3(m.j_u),
                fmt3(m.peak_u),
                m.reaching_time.map_or_else(|| "-".into(), fmt3),
                r.stop_description
            );
        }
    }
    println!("  (* the worst joint of the run: largest J_peak = max |e|/rho)");
    print_effective(file);
}

/// The effective disturbance table.
fn print_effective(file: &RobotMetricsFile) {
    let w = key_width(file);
    println!(
        "\n  Effective disturbance delta = e'' - u of each joint (s' = -G sgn(s) + delta); switching = k0 |sgn(eps)|"
    );
    println!(
        "  {:<w$} {:>6} {:>12} {:>10} {:>8} {:>12} {:>8}",
        "run", "joint", "max|delta|", "switching", "holds", "sup|M^-1 d|", "holds"
    );
    for (k, r) in &file.runs {
        for (name, e) in &r.effective {
            let yn = |b: bool| if b { "yes" } else { "no" };
            println!(
                "  {:<w$} {:>6} {:>12} {:>10} {:>8} {:>12} {:>8}",
                k,
                name,
                fmt3(e.delta_peak),
                fmt3(e.switching),
                yn(e.holds_along_run),
                e.bound.map_or_else(|| "-".into(), fmt3),
                e.holds_for_bound.map_or("-", yn)
            );
        }
    }
    println!(
        "  (max|delta|: measured on the grid, verified by simulation only; sup|M^-1 d|: exact bound for the exact-model arm, valid without torque saturation)"
    );
}

/// Whether `file` is a sweep file whose base is a robot scenario.
pub fn is_robot_sweep(file: &Path) -> bool {
    ppsmc_engine::robot::is_robot_sweep(file)
}

/// `ppsmc sweep` of a robot sweep file into `--out` (default `results/<name>`).
pub fn sweep(
    file: &Path,
    opts: &crate::sweep_cmd::SweepOptions,
) -> Result<ppsmc_engine::robot::RobotSummary> {
    let refuse = |flag: &str| -> anyhow::Error {
        ppsmc_engine::Error::from(ppsmc_engine::scenario::ScenarioError {
            source_name: flag.into(),
            key: None,
            line: None,
            message: format!(
                "{flag} is not available for robot sweeps (they run in one piece; docs/robots.md, Sweeps)"
            ),
        })
        .into()
    };
    if opts.shard.is_some() {
        return Err(refuse("--shard"));
    }
    if opts.resume {
        return Err(refuse("--resume"));
    }
    let sw = ppsmc_engine::robot::RobotSweep::load(file).map_err(ppsmc_engine::Error::from)?;
    let out = opts
        .out
        .clone()
        .unwrap_or_else(|| Path::new("results").join(file_safe(&sw.manifest.name)));
    let holder = crate::interrupt::command_line();
    let r = ppsmc_engine::robot::run_robot_sweep(&sw, &out, opts.threads, &holder)?;
    print_sweep(&sw.manifest.name, &sw.manifest.joints, &r.summary);
    println!(
        "\nWrote {} (runs.csv, summary.json, sweep.json)",
        r.out.display()
    );
    Ok(r.summary)
}

fn print_sweep(name: &str, joints: &[String], s: &ppsmc_engine::robot::RobotSummary) {
    println!(
        "\nRobot sweep `{name}`: {} runs, {} completed, {} with every joint inside its envelope, {} infeasible initial states",
        s.runs, s.completed, s.all_inside, s.infeasible
    );
    let stops: Vec<String> = s.stops.iter().map(|(k, v)| format!("{k}: {v}")).collect();
    println!("  stops: {}", stops.join(", "));
    println!(
        "  {:<8} {:>10} {:>10} {:>10} {:>12} {:>12}",
        "joint", "J_peak med", "J_peak max", "J_viol max", "peak|tau| med", "peak|tau| max"
    );
    let names = (1..=joints.len())
        .map(|k| format!("j{k}"))
        .chain(["worst".to_string()]);
    for (label, col) in joints
        .iter()
        .cloned()
        .chain(["worst".to_string()])
        .zip(names)
    {
        let g = |m: &str, f: fn(&ppsmc_engine::sweep::Agg) -> Option<f64>| {
            s.metrics
                .get(&format!("{col}_{m}"))
                .and_then(f)
                .map_or_else(|| "-".into(), fmt3)
        };
        println!(
            "  {:<8} {:>10} {:>10} {:>10} {:>12} {:>12}",
            label,
            g("J_peak", |a| a.median),
            g("J_peak", |a| a.max),
            g("J_viol", |a| a.max),
            g("peak_tau", |a| a.median),
            g("peak_tau", |a| a.max)
        );
    }
    if let Some(w) = &s.worst {
        println!(
            "  worst run: {} (joint {}, J_peak = {}; {})",
            w.index,
            w.worst_joint,
            fmt3(w.worst_j_peak),
            w.stop
        );
    }
    println!(
        "  (metrics over the completed runs; the worst joint of a run has the largest J_peak)"
    );
}
