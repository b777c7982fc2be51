//! Running a robot scenario: every controller on every initial condition, with
//! per-joint metrics, the worst joint (largest J_peak), and one trace per run.

use super::build::{JointSetup, RobotScenario, RobotSetups};
use indexmap::IndexMap;
use ppsmc_sim::prelude::*;
use ppsmc_sim::robot::{JointRecorder, RigidBody, RobotStop, simulate_robot_into};
use serde::Serialize;
use std::fmt::Write as _;

/// One run: a controller from an initial condition.
#[derive(Debug, Clone)]
pub struct RobotRun {
    /// The entry key: the controller's key for the first initial condition,
    /// `KEY@q0=V` (V the positions as written, joined by `,`) for the others.
    pub key: String,
    /// Index of the controller in the scenario.
    pub controller: usize,
    /// Index of the initial condition.
    pub initial: usize,
    /// Why it ended.
    pub stop: RobotStop,
    /// Each joint's metrics (e1 = joint error, u = joint torque).
    pub joints: Vec<Metrics>,
    /// Each joint's effective disturbance along the run.
    pub effective: Vec<Effective>,
    /// Each joint's trace (rows as [`ppsmc_sim::robot::JointRecorder`] describes).
    pub traces: Vec<Trace>,
    /// Each joint's reference q_d at the trace's times.
    pub reference: Vec<Vec<f64>>,
}

impl RobotRun {
    /// The joint with the largest J_peak (the first of equals).
    pub fn worst_joint(&self) -> usize {
        worst_of(&self.joints)
    }

    /// The trace as CSV: `t`, then per joint NAME: `q_NAME` (position), `qd_ref_NAME`
    /// (q_d), `e_NAME`, `de_NAME` (e'), `rho_NAME`, `s_NAME`, `tau_NAME` (applied),
    /// `tau_unsat_NAME`, `d_NAME`; one row per grid point common to every joint.
    pub fn csv(&self, names: &[String]) -> String {
        let mut out = String::from("t");
        for n in names {
            for c in ["q", "q_ref", "e", "de", "rho", "s", "tau", "tau_unsat", "d"] {
                let _ = write!(out, ",{c}_{n}");
            }
        }
        out.push('\n');
        let rows = self.traces.iter().map(Trace::len).min().unwrap_or(0);
        for k in 0..rows {
            let t = self.traces.first().map_or(0.0, |tr| tr.t[k]);
            let _ = write!(out, "{t}");
            for (tr, r) in self.traces.iter().zip(&self.reference) {
                let qr = r.get(k).copied().unwrap_or(0.0);
                let cells = [
                    tr.e1[k] + qr,
                    qr,
                    tr.e1[k],
                    tr.e2[k],
                    tr.rho[k],
                    tr.s[k],
                    tr.u[k],
                    tr.u_unsat[k],
                    tr.d[k],
                ];
                for v in cells {
                    let _ = write!(out, ",{v}");
                }
            }
            out.push('\n');
        }
        out
    }
}

/// The joint with the largest J_peak among `joints` (the first of equals; 0 when empty).
pub fn worst_of(joints: &[Metrics]) -> usize {
    let mut best = 0;
    for (i, m) in joints.iter().enumerate() {
        if joints.get(best).is_some_and(|b| m.j_peak > b.j_peak) {
            best = i;
        }
    }
    best
}

/// The effective disturbance delta_i = e_i'' - u_i a joint's law saw along a run
/// (docs/robots.md): the sliding dynamics are s_i' = -G_i(s_i) sgn_i(s_i) + delta_i
/// (barrier and baseline laws). Outside the tube |s_i| > eps_i the switching term is
/// at least k0_i |sgn_i(eps_i)| (`switching`), so `switching > delta_peak` says that
/// |s_i| decreased outside the tube along this run (measured on the grid: verified by
/// simulation only), and `switching > bound` that it does for every run of the
/// exact-model loop without torque saturation (the bound of [`super::theory`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Effective {
    /// max_k |delta_i(t_k)| over the run's grid points.
    pub delta_peak: f64,
    /// k0_i |sgn_i(eps_i)|.
    pub switching: f64,
    /// Whether switching > delta_peak (along this run).
    pub holds_along_run: bool,
    /// sup |(M^-1 d)_i| over the workspace (exact model, two-link arm), else null.
    pub bound: Option<f64>,
    /// Whether switching > bound (null without a bound). Valid while the torque limit
    /// is not reached: see the joint's `saturated_fraction`.
    pub holds_for_bound: Option<bool>,
}

/// One entry of a robot scenario's `metrics.json`.
#[derive(Debug, Clone, Serialize)]
pub struct RobotRunMetrics {
    /// The controller's label.
    pub label: String,
    /// The law on each joint.
    pub law: &'static str,
    /// q(0), rad.
    pub q0: Vec<f64>,
    /// q'(0), rad/s.
    pub qd0: Vec<f64>,
    /// Why the run ended (`joint`: which joint's law stopped it).
    pub stop: RobotStop,
    /// The same, in words.
    pub stop_description: String,
    /// Whether every joint stayed inside its envelope over the whole horizon.
    pub all_inside: bool,
    /// The joint with the largest J_peak.
    pub worst_joint: String,
    /// That joint's metrics.
    pub worst: Metrics,
    /// Every joint's metrics, by name.
    pub joints: IndexMap<String, Metrics>,
    /// Every joint's effective disturbance along the run, by name (measured: verified
    /// by simulation only).
    pub effective: IndexMap<String, Effective>,
}

/// A robot scenario's `metrics.json`.
#[derive(Debug, Clone, Serialize)]
pub struct RobotMetricsFile {
    /// The scenario's name.
    pub scenario: String,
    /// `robot.kind`.
    pub robot: &'static str,
    /// The joints' names.
    pub joints: Vec<String>,
    /// The runs, by entry key.
    pub runs: IndexMap<String, RobotRunMetrics>,
}

/// The runs of a robot scenario and its metrics file.
#[derive(Debug, Clone)]
pub struct RobotOutput {
    /// metrics.json's content.
    pub metrics: RobotMetricsFile,
    /// The runs with their traces, in the order of the metrics.
    pub runs: Vec<RobotRun>,
}

/// Each joint's metrics and trace, and the largest |delta_i| seen.
struct Probe<const N: usize> {
    joints: [(MetricsAcc, Trace); N],
    delta_peak: [f64; N],
}

impl<const N: usize> JointRecorder<N> for Probe<N> {
    fn record(&mut self, rows: &[Row; N]) {
        self.joints.record(rows);
    }
    fn exit(&mut self, joint: usize, exit: &Exit) {
        self.joints.exit(joint, exit);
    }
    fn stopped(&mut self, stop: &RobotStop) {
        self.joints.stopped(stop);
    }
    fn wants_effective(&self) -> bool {
        true
    }
    fn effective(&mut self, delta: &[f64; N]) {
        for (p, d) in self.delta_peak.iter_mut().zip(delta) {
            *p = p.max(d.abs());
        }
    }
}

fn run_setup<B: RigidBody<f64, N>, const N: usize>(
    s: &JointSetup<B, N>,
    sim: &SimConfig,
) -> Vec<RobotRun> {
    let mut out = Vec::new();
    for (k, x0) in s.initial.iter().enumerate() {
        for (ci, c) in s.controllers.iter().enumerate() {
            let mut rec = Probe {
                joints: core::array::from_fn(|i| (MetricsAcc::new(c.eps[i]), Trace::default())),
                delta_peak: [0.0; N],
            };
            let stop = simulate_robot_into(
                &s.plant,
                &c.ctl,
                &s.disturbance,
                &s.reference,
                *x0,
                sim,
                &mut rec,
            );
            let (joints, traces): (Vec<Metrics>, Vec<Trace>) =
                rec.joints.into_iter().map(|(m, t)| (m.finish(), t)).unzip();
            let effective = (0..N)
                .map(|i| {
                    let (d, sw) = (rec.delta_peak[i], c.switching[i]);
                    let bound = s.effective_bound.map(|b| b[i]);
                    Effective {
                        delta_peak: d,
                        switching: sw,
                        holds_along_run: sw > d,
                        bound,
                        holds_for_bound: bound.map(|b| sw > b),
                    }
                })
                .collect();
            let reference = traces
                .iter()
                .zip(&s.reference)
                .map(|(tr, r)| tr.t.iter().map(|t| r.eval(*t)[0]).collect())
                .collect();
            let key = if k == 0 {
                c.key.clone()
            } else {
                let v: Vec<String> = x0.0.iter().map(|v| format!("{v}")).collect();
                format!("{}@q0={}", c.key, v.join(","))
            };
            out.push(RobotRun {
                key,
                controller: ci,
                initial: k,
                stop,
                joints,
                effective,
                traces,
                reference,
            });
        }
    }
    out
}

/// Every controller of `scn` on every initial condition.
pub fn run_robot(scn: &RobotScenario) -> RobotOutput {
    let runs = match &scn.setups {
        RobotSetups::Arm(s) => run_setup(s, &scn.sim),
        RobotSetups::Quad(s) => run_setup(s, &scn.sim),
        RobotSetups::Expr1(s) => run_setup(s, &scn.sim),
        RobotSetups::Expr2(s) => run_setup(s, &scn.sim),
        RobotSetups::Expr3(s) => run_setup(s, &scn.sim),
    };
    let specs: Vec<_> = scn.file.controllers.iter().collect();
    let mut entries = IndexMap::new();
    for r in &runs {
        let (key, spec) = specs[r.controller];
        let ic = &scn.file.initial[r.initial];
        let w = r.worst_joint();
        let n = scn.joint_names.len();
        let inside = r.stop.stop.completed() && r.joints.iter().all(|m| !m.exited);
        entries.insert(
            r.key.clone(),
            RobotRunMetrics {
                label: spec.label.clone().unwrap_or_else(|| key.clone()),
                law: spec.law.name(),
                q0: ic.q.clone(),
                qd0: if ic.qd.is_empty() {
                    vec![0.0; n]
                } else {
                    ic.qd.clone()
                },
                stop: r.stop,
                stop_description: r.stop.describe(),
                all_inside: inside,
                worst_joint: scn.joint_names[w].clone(),
                worst: r.joints[w].clone(),
                joints: scn
                    .joint_names
                    .iter()
                    .cloned()
                    .zip(r.joints.iter().cloned())
                    .collect(),
                effective: scn
                    .joint_names
                    .iter()
                    .cloned()
                    .zip(r.effective.iter().copied())
                    .collect(),
            },
        );
    }
    RobotOutput {
        metrics: RobotMetricsFile {
            scenario: scn.name.clone(),
            robot: scn.kind,
            joints: scn.joint_names.clone(),
            runs: entries,
        },
        runs,
    }
}
