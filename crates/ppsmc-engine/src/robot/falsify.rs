//! `ppsmc falsify ROBOT.toml`: search joint-space initial conditions and disturbances
//! for the worst case of "every joint always inside its envelope" (docs/robots.md,
//! "Checking, tuning and falsifying a robot").
//!
//! As the scalar falsify ([`crate::falsify`]): the severity of a run is max_i J_peak,i
//! when it keeps every envelope, and 1 + (T - t_exit)/T when a joint's law stops it at
//! an exit (a non-PPF law does not stop: its J_peak >= 1 marks the exit). Searched over
//! the unit cube, folded:
//!
//! - e_i(0) = q_i(0) - q_d,i(0) in a box (default +-0.9 rho0,i) and e_i'(0) in a box
//!   (default +- max(0.3, the largest |e_i'(0)| of the scenario)), per joint;
//! - per joint a disturbance bounded by that joint's d_max,j (the bound of its
//!   `[[disturbance]]`): the scalar falsify's `multi_sine` and `bang_bang` families.
//!
//! Each family gets half the budget of CMA-ES with BIPOP restarts (the `cmaes` crate,
//! generations in parallel with rayon; the seed fixes every draw). The same budget is
//! spent on uniform Monte Carlo (initial conditions uniform in the box; per joint a sine
//! of amplitude d_max,j with uniform frequency in [0.5, 40] rad/s and phase on even
//! runs, a seeded random signal bounded by d_max,j on odd runs). The scalar falsify's
//! sliding-aligned family and local refinement are not used here.

use super::build::{JointSetup, RobotScenario, RobotSetups};
use super::{InitialSpec, PerJoint, RobotFile};
use crate::falsify::{Family, fold};
use crate::montecarlo::Sampler;
use crate::scenario::{SignalSpec, signal};
use cmaes::DVector;
use cmaes::restart::{RestartOptions, RestartStrategy};
use ppsmc_sim::prelude::*;
use ppsmc_sim::robot::{RigidBody, simulate_robot_into};
use rayon::prelude::*;
use serde::Serialize;
use std::sync::atomic::{AtomicUsize, Ordering};

/// What `falsify` is asked.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotFalsifyOptions {
    /// The controller's key (default: the first).
    pub controller: Option<String>,
    /// Simulations of the search (and of Monte Carlo).
    pub budget: usize,
    /// The seed of every draw.
    pub seed: u64,
    /// Per joint the box of e_i(0) (default +-0.9 rho0,i).
    pub e_box: Option<Vec<[f64; 2]>>,
    /// Per joint the box of e_i'(0).
    pub de_box: Option<Vec<[f64; 2]>>,
}

impl Default for RobotFalsifyOptions {
    fn default() -> Self {
        Self {
            controller: None,
            budget: 2000,
            seed: 1,
            e_box: None,
            de_box: None,
        }
    }
}

/// One simulated case.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotCase {
    /// The family (`uniform` for Monte Carlo).
    pub family: Family,
    /// q(0), rad.
    pub q0: Vec<f64>,
    /// q'(0), rad/s.
    pub qd0: Vec<f64>,
    /// The disturbance of each joint, as a scenario file writes it.
    pub disturbance: Vec<SignalSpec>,
    /// Each joint's J_peak (with the ratio at an exit).
    pub j_peak: Vec<f64>,
    /// The joint with the largest J_peak.
    pub worst_joint: usize,
    /// Whether a joint left its envelope.
    pub left_envelope: bool,
    /// When the run stopped at an exit, s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exit_t: Option<f64>,
    /// What the search maximises.
    pub severity: f64,
}

/// Uniform Monte Carlo at the same budget.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotMonteCarlo {
    /// Runs.
    pub runs: usize,
    /// Runs that left an envelope.
    pub exits: usize,
    /// The worst run.
    pub worst: RobotCase,
}

/// The result of falsifying a robot scenario.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotFalsifyReport {
    /// The scenario.
    pub scenario: String,
    /// The controller's key.
    pub controller: String,
    /// The joints' names.
    pub joints: Vec<String>,
    /// Simulations of the search.
    pub budget: usize,
    /// The seed.
    pub seed: u64,
    /// The boxes of e_i(0).
    pub e_box: Vec<[f64; 2]>,
    /// The boxes of e_i'(0).
    pub de_box: Vec<[f64; 2]>,
    /// d_max,j per joint.
    pub d_max: Vec<f64>,
    /// The worst case of the search.
    pub worst: RobotCase,
    /// The best case of each family.
    pub families: Vec<RobotCase>,
    /// Simulations of the search, as counted.
    pub evaluations: usize,
    /// Monte Carlo.
    pub monte_carlo: RobotMonteCarlo,
}

/// The problem on one setup.
struct Problem<'a, B, const N: usize> {
    s: &'a JointSetup<B, N>,
    ctl: usize,
    sim: SimConfig,
    e_box: [[f64; 2]; N],
    de_box: [[f64; 2]; N],
    d_max: [f64; N],
}

impl<B: RigidBody<f64, N> + Sync, const N: usize> Problem<'_, B, N> {
    /// (q(0), q'(0)) of the errors e, e'.
    fn state(&self, e: [f64; N], de: [f64; N]) -> ([f64; N], [f64; N]) {
        let r: [[f64; 3]; N] = core::array::from_fn(|i| self.s.reference[i].eval(0.0));
        (
            core::array::from_fn(|i| r[i][0] + e[i]),
            core::array::from_fn(|i| r[i][1] + de[i]),
        )
    }
    /// The case at unit point `u` of family `fam`.
    fn at(&self, fam: Family, u: &[f64]) -> RobotCase {
        let g = |k: usize| fold(u.get(k).copied().unwrap_or(0.5));
        let lerp = |b: [f64; 2], v: f64| b[0] + (b[1] - b[0]) * v;
        let e = core::array::from_fn(|i| lerp(self.e_box[i], g(i)));
        let de = core::array::from_fn(|i| lerp(self.de_box[i], g(N + i)));
        let dims = fam.dims();
        let specs = (0..N)
            .map(|j| {
                let lo = (2 * N + j * dims).min(u.len());
                let hi = (lo + dims).min(u.len());
                fam.spec(&u[lo..hi], self.d_max[j], self.sim.t_end)
            })
            .collect();
        self.run(fam, self.state(e, de), specs)
    }
    /// Simulates one case.
    fn run(&self, family: Family, x0: ([f64; N], [f64; N]), specs: Vec<SignalSpec>) -> RobotCase {
        let t_end = self.sim.t_end;
        let signals: Vec<Signal> = specs
            .iter()
            .map(|sp| signal(sp, "disturbance", t_end).unwrap_or(Signal::Constant(0.0)))
            .collect();
        let signals: [Signal; N] = match signals.try_into() {
            Ok(s) => s,
            Err(_) => core::array::from_fn(|_| Signal::Constant(0.0)),
        };
        let c = &self.s.controllers[self.ctl];
        let mut rec: [MetricsAcc; N] = core::array::from_fn(|i| MetricsAcc::new(c.eps[i]));
        let stop = simulate_robot_into(
            &self.s.plant,
            &c.ctl,
            &signals,
            &self.s.reference,
            x0,
            &self.sim,
            &mut rec,
        );
        let m: Vec<Metrics> = rec.into_iter().map(MetricsAcc::finish).collect();
        let (ratio, exit_t) = match stop.stop {
            Stop::EnvelopeLeft { ratio, t } => (ratio, Some(t)),
            _ => (0.0, None),
        };
        let j_peak: Vec<f64> = m
            .iter()
            .enumerate()
            .map(|(i, x)| {
                if stop.joint == Some(i) {
                    x.j_peak.max(ratio)
                } else {
                    x.j_peak
                }
            })
            .collect();
        let worst_joint = (0..N)
            .max_by(|a, b| j_peak[*a].total_cmp(&j_peak[*b]))
            .unwrap_or(0);
        let j = j_peak.get(worst_joint).copied().unwrap_or(0.0);
        let severity = match exit_t {
            Some(t) => 1.0 + (t_end - t).max(0.0) / t_end,
            None if stop.stop.completed() => j,
            // A non-finite state: the worst outcome at its time.
            None => 2.0,
        };
        RobotCase {
            family,
            q0: x0.0.to_vec(),
            qd0: x0.1.to_vec(),
            disturbance: specs,
            j_peak,
            worst_joint,
            left_envelope: j >= 1.0 || exit_t.is_some(),
            exit_t,
            severity,
        }
    }
    /// CMA-ES with BIPOP restarts on one family.
    fn cma(&self, fam: Family, budget: usize, seed: u64, done: &AtomicUsize) -> RobotCase {
        let dim = 2 * N + N * fam.dims();
        let evals = AtomicUsize::new(0);
        let objective = |u: &DVector<f64>| {
            if evals.fetch_add(1, Ordering::Relaxed) + 1 >= budget {
                return 0.0;
            }
            done.fetch_add(1, Ordering::Relaxed);
            let u: Vec<f64> = u.iter().copied().collect();
            -self.at(fam, &u).severity
        };
        let best = RestartOptions::new(dim, 0.0..=1.0, RestartStrategy::BIPOP(Default::default()))
            .max_function_evals(budget)
            .max_function_evals_per_run(budget)
            .seed(seed)
            .build()
            .ok()
            .and_then(|r| r.run_parallel(|| &objective).best)
            .map(|b| b.point.iter().copied().collect::<Vec<f64>>());
        let u = best.unwrap_or_else(|| vec![0.5; dim]);
        done.fetch_add(1, Ordering::Relaxed);
        self.at(fam, &u)
    }
    /// Uniform Monte Carlo.
    fn monte_carlo(&self, runs: usize, seed: u64) -> RobotMonteCarlo {
        let sampler = Sampler::new(seed);
        let cases: Vec<RobotCase> = (0..runs as u64)
            .into_par_iter()
            .map(|r| {
                let mut d = sampler.run(r);
                let e = core::array::from_fn(|i| d.uniform(self.e_box[i]));
                let de = core::array::from_fn(|i| d.uniform(self.de_box[i]));
                let specs = (0..N)
                    .map(|j| {
                        if r % 2 == 0 {
                            SignalSpec::Sine {
                                amplitude: self.d_max[j],
                                omega: d.uniform([0.5, 40.0]),
                                phase: d.uniform([0.0, std::f64::consts::TAU]),
                            }
                        } else {
                            SignalSpec::Random {
                                bound: self.d_max[j],
                                tau: d.uniform([0.05, 0.5]),
                                seed: d.bits(),
                            }
                        }
                    })
                    .collect();
                self.run(Family::Uniform, self.state(e, de), specs)
            })
            .collect();
        let exits = cases.iter().filter(|c| c.left_envelope).count();
        let worst = cases
            .into_iter()
            .reduce(|a, b| if b.severity > a.severity { b } else { a })
            .unwrap_or_else(|| self.at(Family::Uniform, &[]));
        RobotMonteCarlo { runs, exits, worst }
    }
}

/// The per-joint boxes: given, or the defaults.
fn boxes<B, const N: usize>(
    s: &JointSetup<B, N>,
    given: Option<&Vec<[f64; 2]>>,
    default: impl Fn(usize) -> [f64; 2],
    key: &str,
) -> Result<[[f64; 2]; N], crate::Error> {
    match given {
        None => Ok(core::array::from_fn(default)),
        Some(v) => {
            let ok = v.len() == N
                && v.iter()
                    .all(|b| b[0].is_finite() && b[1].is_finite() && b[0] <= b[1]);
            let arr: Option<[[f64; 2]; N]> = v.clone().try_into().ok();
            match (ok, arr) {
                (true, Some(a)) => Ok(a),
                _ => Err(crate::Error::Input(crate::scenario::ScenarioError {
                    source_name: "falsify".into(),
                    key: Some(key.into()),
                    line: None,
                    message: format!(
                        "needs one finite [lo, hi] with lo <= hi per joint ({N}); {} joint(s) in {}",
                        s.ppf.len(),
                        key
                    ),
                })),
            }
        }
    }
}

fn falsify_setup<B: RigidBody<f64, N> + Sync, const N: usize>(
    scn: &RobotScenario,
    s: &JointSetup<B, N>,
    o: &RobotFalsifyOptions,
) -> Result<RobotFalsifyReport, crate::Error> {
    let ctl = match &o.controller {
        None => 0,
        Some(k) => s
            .controllers
            .iter()
            .position(|c| &c.key == k)
            .ok_or_else(|| crate::Error::Failed(format!("no controller `{k}` in the scenario")))?,
    };
    if o.budget < 20 {
        return Err(crate::Error::Input(crate::scenario::ScenarioError {
            source_name: scn.name.clone(),
            key: Some("--budget".into()),
            line: None,
            message: format!("must be at least 20 simulations, got {}", o.budget),
        }));
    }
    let e_box = boxes(
        s,
        o.e_box.as_ref(),
        |i| {
            let m = 0.9 * s.ppf[i].rho0();
            [-m, m]
        },
        "e_box",
    )?;
    let de_box = boxes(
        s,
        o.de_box.as_ref(),
        |i| {
            let r = s.reference[i].eval(0.0)[1];
            let m = s
                .initial
                .iter()
                .fold(0.3_f64, |a, x| a.max((x.1[i] - r).abs()));
            [-m, m]
        },
        "de_box",
    )?;
    let pb = Problem {
        s,
        ctl,
        sim: scn.sim,
        e_box,
        de_box,
        d_max: s.disturbance.each_ref().map(Disturbance::bound),
    };
    let done = AtomicUsize::new(0);
    let half = o.budget / 2;
    let families: Vec<RobotCase> = [Family::MultiSine, Family::BangBang]
        .into_iter()
        .enumerate()
        .map(|(k, fam)| pb.cma(fam, half, o.seed.wrapping_add(k as u64), &done))
        .collect();
    let worst = families
        .iter()
        .max_by(|a, b| a.severity.total_cmp(&b.severity))
        .cloned()
        .unwrap_or_else(|| pb.at(Family::MultiSine, &[]));
    let monte_carlo = pb.monte_carlo(o.budget, o.seed);
    Ok(RobotFalsifyReport {
        scenario: scn.name.clone(),
        controller: s.controllers[ctl].key.clone(),
        joints: scn.joint_names.clone(),
        budget: o.budget,
        seed: o.seed,
        e_box: e_box.to_vec(),
        de_box: de_box.to_vec(),
        d_max: pb.d_max.to_vec(),
        worst,
        families,
        evaluations: done.load(Ordering::Relaxed),
        monte_carlo,
    })
}

/// Falsifies controller `o.controller` of `scn` (see the module docs).
pub fn falsify_robot(
    scn: &RobotScenario,
    o: &RobotFalsifyOptions,
) -> Result<RobotFalsifyReport, crate::Error> {
    match &scn.setups {
        RobotSetups::Arm(s) => falsify_setup(scn, s, o),
        RobotSetups::Quad(s) => falsify_setup(scn, s, o),
        RobotSetups::Expr1(s) => falsify_setup(scn, s, o),
        RobotSetups::Expr2(s) => falsify_setup(scn, s, o),
        RobotSetups::Expr3(s) => falsify_setup(scn, s, o),
    }
}

/// The robot file that reproduces the worst case with `ppsmc run`: the source with the
/// worst initial condition and disturbances and only the falsified controller.
pub fn reproducing_robot_file(src: &RobotFile, rep: &RobotFalsifyReport) -> RobotFile {
    let mut f = src.clone();
    f.name = format!("{}-worst", src.name);
    f.description = format!(
        "Worst case found by `ppsmc falsify` (seed {}, budget {}): severity {}, family {}",
        rep.seed,
        rep.budget,
        rep.worst.severity,
        rep.worst.family.name()
    );
    f.initial = vec![InitialSpec {
        q: rep.worst.q0.clone(),
        qd: rep.worst.qd0.clone(),
    }];
    f.disturbance = Some(PerJoint::Each(rep.worst.disturbance.clone()));
    f.controllers.retain(|k, _| *k == rep.controller);
    f
}
