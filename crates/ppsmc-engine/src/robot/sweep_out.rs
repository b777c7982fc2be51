//! The files of a robot sweep ([`super::sweep`]): `runs.csv` with per-joint columns and
//! the worst joint, `summary.json`, `sweep.json`, written through [`ResultFolder`].

use super::sweep::{RobotManifest, RobotOutcome, RobotRecord, RobotSweep};
use crate::error::Result;
use crate::output::{ResultFolder, json_text, write_atomic};
use crate::sweep::Agg;
use crate::sweep::runs_csv::{num, token};
use indexmap::IndexMap;
use ppsmc_sim::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// A per-joint metric: its column suffix and value (None: absent).
type Col = (&'static str, fn(&Metrics) -> Option<f64>);

/// The per-joint metric columns, in order (`jK_` + name, `worst_` + name).
const COLUMNS: [Col; 8] = [
    ("J_u", |m| Some(m.j_u)),
    ("J_peak", |m| Some(m.j_peak)),
    ("J_viol", |m| Some(m.j_viol)),
    ("IAE", |m| Some(m.iae)),
    ("ISE", |m| Some(m.ise)),
    ("peak_tau", |m| Some(m.peak_u)),
    ("reaching_time", |m| m.reaching_time),
    ("saturated_fraction", |m| Some(m.saturated_fraction)),
];

fn stop_name(s: &Stop) -> &'static str {
    match s {
        Stop::Horizon => "horizon",
        Stop::EnvelopeLeft { .. } => "envelope_left",
        Stop::NonFinite { .. } => "non_finite",
        Stop::InputGainTooSmall { .. } => "input_gain_too_small",
    }
}

fn stop_t(s: &Stop) -> Option<f64> {
    match s {
        Stop::Horizon => None,
        Stop::EnvelopeLeft { t, .. }
        | Stop::NonFinite { t }
        | Stop::InputGainTooSmall { t, .. } => Some(*t),
    }
}

/// The header of `runs.csv`.
fn header(m: &RobotManifest) -> Vec<String> {
    let mut h: Vec<String> = ["index", "grid_point", "mc_run"].map(String::from).into();
    h.extend(m.axes.iter().map(|a| a.key.clone()));
    h.push("seed".into());
    if let Some(mc) = &m.monte_carlo {
        h.extend(mc.robot.keys().map(|k| format!("robot.{k}")));
    }
    for p in ["q0", "qd0"] {
        h.extend(m.joints.iter().map(|j| format!("{p}_{j}")));
    }
    for k in 1..=m.joints.len() {
        h.extend(COLUMNS.iter().map(|(c, _)| format!("j{k}_{c}")));
        h.push(format!("j{k}_exited"));
    }
    h.push("worst_joint".into());
    h.extend(COLUMNS.iter().map(|(c, _)| format!("worst_{c}")));
    h.extend(["all_inside", "stop", "stop_joint", "stop_t"].map(String::from));
    h
}

/// Whether a run reached the horizon with every joint inside its envelope.
fn all_inside(r: &RobotRecord) -> bool {
    matches!(&r.outcome, RobotOutcome::Ran { stop, joints } if stop.stop.completed() && joints.iter().all(|m| !m.exited))
}

/// The stop reason and the joint named by it (0-based).
fn stop_of(r: &RobotRecord) -> (&'static str, Option<usize>, Option<f64>) {
    match &r.outcome {
        RobotOutcome::Infeasible { joint } => ("infeasible_initial", *joint, None),
        RobotOutcome::Ran { stop, .. } => (stop_name(&stop.stop), stop.joint, stop_t(&stop.stop)),
    }
}

fn cells(m: &RobotManifest, r: &RobotRecord) -> Vec<String> {
    let opt = |v: Option<f64>| v.map(token).unwrap_or_default();
    let mut c = vec![
        r.index.to_string(),
        r.grid_point.to_string(),
        r.mc_run.to_string(),
    ];
    let idx = crate::sweep::grid::grid_indices(&m.axes, r.grid_point);
    for (a, i) in m.axes.iter().zip(idx) {
        c.push(a.values.get(i).copied().map(num).unwrap_or_default());
    }
    c.push(r.seed.map(|s| s.to_string()).unwrap_or_default());
    c.extend(r.params.iter().map(|v| num(*v)));
    for v in [&r.q0, &r.qd0] {
        c.extend((0..m.joints.len()).map(|j| v.get(j).copied().map(num).unwrap_or_default()));
    }
    let joints: &[Metrics] = match &r.outcome {
        RobotOutcome::Ran { joints, .. } => joints,
        RobotOutcome::Infeasible { .. } => &[],
    };
    for j in 0..m.joints.len() {
        let jm = joints.get(j);
        c.extend(COLUMNS.iter().map(|(_, f)| opt(jm.and_then(f))));
        c.push(
            jm.map(|x| u8::from(x.exited).to_string())
                .unwrap_or_default(),
        );
    }
    let w = r.worst_joint();
    c.push(w.and_then(|w| m.joints.get(w).cloned()).unwrap_or_default());
    let wm = w.and_then(|w| joints.get(w));
    c.extend(COLUMNS.iter().map(|(_, f)| opt(wm.and_then(f))));
    let (stop, joint, t) = stop_of(r);
    c.push(u8::from(all_inside(r)).to_string());
    c.push(stop.into());
    c.push(
        joint
            .and_then(|j| m.joints.get(j).cloned())
            .unwrap_or_default(),
    );
    c.push(t.map(num).unwrap_or_default());
    c
}

/// `runs.csv`: one row per run, in run order (numbers in the shortest round-trip form,
/// an absent value empty, a non-finite metric `inf`, `-inf` or `nan`).
pub fn runs_csv(m: &RobotManifest, records: &[RobotRecord]) -> Result<String> {
    let mut w = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    let io = |e: csv::Error| crate::error::Error::io("runs.csv", std::io::Error::other(e));
    w.write_record(header(m)).map_err(io)?;
    for r in records {
        w.write_record(cells(m, r)).map_err(io)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| crate::error::Error::io("runs.csv", std::io::Error::other(e.to_string())))?;
    Ok(String::from_utf8_lossy(&bytes).into_owned())
}

/// The worst run of `worst_J_peak`.
#[derive(Debug, Clone, Serialize)]
pub struct WorstRun {
    /// Run index.
    pub index: u64,
    /// Its worst joint's J_peak.
    pub worst_j_peak: f64,
    /// The joint.
    pub worst_joint: String,
    /// q(0).
    pub q0: Vec<f64>,
    /// The drawn plant parameters, by key.
    pub params: IndexMap<String, f64>,
    /// Why it ended.
    pub stop: String,
}

/// Aggregates of one grid point.
#[derive(Debug, Clone, Serialize)]
pub struct RobotPoint {
    /// Grid point index.
    pub index: u64,
    /// Its axis values.
    pub values: IndexMap<String, f64>,
    /// Runs, completed runs, runs with every joint inside over the whole horizon.
    pub runs: u64,
    /// Runs that reached the horizon.
    pub completed: u64,
    /// Runs that reached the horizon with every joint inside its envelope.
    pub all_inside: u64,
    /// worst_J_peak over the runs that ran.
    pub worst_j_peak: Agg,
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct RobotSummary {
    /// Runs.
    pub runs: u64,
    /// Runs that reached the horizon.
    pub completed: u64,
    /// Runs that reached the horizon with every joint inside its envelope.
    pub all_inside: u64,
    /// Runs whose initial state is outside an envelope (not simulated).
    pub infeasible: u64,
    /// Count per stop reason and joint (`envelope_left (q2)`).
    pub stops: IndexMap<String, u64>,
    /// Each `jK_` and `worst_` column over the completed runs.
    pub metrics: IndexMap<String, Agg>,
    /// The run with the largest worst_J_peak.
    pub worst: Option<WorstRun>,
    /// Per grid point.
    pub grid_points: Vec<RobotPoint>,
}

fn summary(m: &RobotManifest, records: &[RobotRecord]) -> RobotSummary {
    let mut stops: IndexMap<String, u64> = IndexMap::new();
    let mut cols: IndexMap<String, Vec<f64>> = IndexMap::new();
    let mut worst: Option<WorstRun> = None;
    let mut points: Vec<(u64, u64, u64, Vec<f64>)> =
        vec![(0, 0, 0, Vec::new()); usize::try_from(m.grid_points).unwrap_or(0)];
    let param_keys: Vec<String> = m
        .monte_carlo
        .iter()
        .flat_map(|mc| mc.robot.keys().map(|k| format!("robot.{k}")))
        .collect();
    for r in records {
        let (stop, joint, _) = stop_of(r);
        let name = joint
            .and_then(|j| m.joints.get(j))
            .map_or_else(|| stop.to_string(), |j| format!("{stop} ({j})"));
        *stops.entry(name).or_default() += 1;
        let p = points.get_mut(usize::try_from(r.grid_point).unwrap_or(usize::MAX));
        let RobotOutcome::Ran { stop, joints } = &r.outcome else {
            if let Some(p) = p {
                p.0 += 1;
            }
            continue;
        };
        let w = r.worst_joint().unwrap_or(0);
        let wm = joints.get(w);
        let wj = wm.map_or(f64::NAN, |x| x.j_peak);
        if let Some(p) = p {
            p.0 += 1;
            p.1 += u64::from(stop.stop.completed());
            p.2 += u64::from(all_inside(r));
            p.3.push(wj);
        }
        if worst.as_ref().is_none_or(|b| wj > b.worst_j_peak) {
            worst = Some(WorstRun {
                index: r.index,
                worst_j_peak: wj,
                worst_joint: m.joints.get(w).cloned().unwrap_or_default(),
                q0: r.q0.clone(),
                params: param_keys
                    .iter()
                    .cloned()
                    .zip(r.params.iter().copied())
                    .collect(),
                stop: stop.describe(),
            });
        }
        if !stop.stop.completed() {
            continue;
        }
        for (k, jm) in joints.iter().enumerate() {
            for (c, f) in COLUMNS {
                if let Some(v) = f(jm) {
                    cols.entry(format!("j{}_{c}", k + 1)).or_default().push(v);
                }
            }
        }
        for (c, f) in COLUMNS {
            if let Some(v) = wm.and_then(f) {
                cols.entry(format!("worst_{c}")).or_default().push(v);
            }
        }
    }
    stops.sort_keys();
    let grid_points = points
        .into_iter()
        .enumerate()
        .map(|(g, (runs, completed, inside, wj))| {
            let g = g as u64;
            let idx = crate::sweep::grid::grid_indices(&m.axes, g);
            RobotPoint {
                index: g,
                values: m
                    .axes
                    .iter()
                    .zip(idx)
                    .map(|(a, i)| (a.key.clone(), a.values.get(i).copied().unwrap_or(f64::NAN)))
                    .collect(),
                runs,
                completed,
                all_inside: inside,
                worst_j_peak: Agg::of(wj),
            }
        })
        .collect();
    RobotSummary {
        runs: records.len() as u64,
        completed: records
            .iter()
            .filter(
                |r| matches!(&r.outcome, RobotOutcome::Ran { stop, .. } if stop.stop.completed()),
            )
            .count() as u64,
        all_inside: records.iter().filter(|r| all_inside(r)).count() as u64,
        infeasible: records
            .iter()
            .filter(|r| matches!(r.outcome, RobotOutcome::Infeasible { .. }))
            .count() as u64,
        stops,
        metrics: cols.into_iter().map(|(k, v)| (k, Agg::of(v))).collect(),
        worst,
        grid_points,
    }
}

/// What a robot sweep wrote.
#[derive(Debug, Clone)]
pub struct RobotSweepReport {
    /// The result folder.
    pub out: PathBuf,
    /// `summary.json`'s content.
    pub summary: RobotSummary,
}

/// Runs every run of `sweep` (on `threads` threads) and writes `runs.csv`,
/// `summary.json` and `sweep.json` into the result folder `out`; `holder` names this
/// process in the folder's lock.
pub fn run_robot_sweep(
    sweep: &RobotSweep,
    out: &Path,
    threads: Option<usize>,
    holder: &str,
) -> Result<RobotSweepReport> {
    let m = &sweep.manifest;
    let folder = ResultFolder::create(out, "sweep", holder)?;
    let records = sweep.run_all(threads)?;
    write_atomic(
        &folder.path().join("runs.csv"),
        runs_csv(m, &records)?.as_bytes(),
    )?;
    let s = summary(m, &records);
    write_atomic(
        &folder.path().join("summary.json"),
        json_text(&s)?.as_bytes(),
    )?;
    write_atomic(&folder.path().join("sweep.json"), json_text(m)?.as_bytes())?;
    folder.commit(Some(&m.fingerprint))?;
    Ok(RobotSweepReport {
        out: out.to_path_buf(),
        summary: s,
    })
}
