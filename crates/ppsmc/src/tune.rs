//! `ppsmc tune`: gains for a scenario's plant, PPF, disturbance bound and actuator limit
//! such that the sufficient conditions of `check` that can hold do hold and the
//! simulation of the physical state keeps the envelope (J_viol = 0) at |u| <= u_max,
//! minimising IAE or J_u; and [`robustness`], the check of a design over many
//! disturbances and initial conditions.
//!
//! # Search
//!
//! The template is the scenario's first PPF-aware controller (else its first
//! controller): its sign function, gamma, eps0 and inner-law kind (and alpha) are kept;
//! u_max is its limit unless `--u-max` is given. Searched, for each law (first order:
//! `first_order_ppf`; second order: `ppf_barrier` and `ppf_as_written`), over a unit cube
//! mapped to:
//!
//! - c: log-uniform in [0.5, 30] (barrier; below about 0.9 the certified bound erf(Xi)
//!   rounds to 1 for the paper's numbers) or [R, 10 R] with R = sup(-rho') (as written, so
//!   that `surface_invariance` holds by construction);
//! - k1 = 20 x^2; eps log-uniform in [eps0/100, eps0];
//! - k0 = k0_min (1 + m), m log-uniform in [0.01, 50], with k0_min the least k0 for which
//!   `k0_outer` and `outer_boundary_layer` hold (so both hold by construction);
//! - the inner gain likewise from the least value for which `inner_tube` holds (Gaussian
//!   Lambda; mixed power a eps^gamma + b eps^alpha with a split fraction).
//!
//! Every candidate is checked again against those conditions (and, for the mixed-power
//! law, `t_in_within_horizon`), then simulated from every feasible initial condition;
//! it is feasible when every run covers the horizon with J_viol = 0, J_peak <= the peak
//! limit and peak |u| <= u_max (the law saturates at u_max, so the limit is the
//! actuator's). Stage 1 evaluates seeded random points of the cube in parallel (rayon);
//! stage 2 refines the best distinct feasible points by a bounded pattern search (the
//! 2 d neighbours x +- h e_i evaluated in parallel, h halved when none improves).
//! Infeasible candidates are rejected. Finally the best candidates, in order, get a
//! short robustness check and the first that keeps the envelope in every run is chosen
//! (when none does, the best nominal design is kept and the report says so).
//!
//! When no design is feasible at the limit, the search is repeated with u_max raised
//! geometrically (x 1.25) and then bisected, and the smallest u_max with a feasible
//! design is reported.
//!
//! # Robustness
//!
//! [`robustness`] simulates a design `runs` times; run i uses a ChaCha8 generator seeded
//! with `seed + i`, so the result is the same on every machine and thread count:
//! - initial condition: e1 uniform in (-m rho0, m rho0) with m the largest |e1(0)|/rho0
//!   of the scenario's feasible initial conditions (at least 0.5), and for second-order
//!   plants e2 uniform in [-E, E] with E the largest |e2(0)| of the scenario's initial
//!   conditions: states no closer to the boundary and no faster than the scenario's own,
//!   in every direction (including moving outward);
//! - disturbance: even runs d = d_max sin(omega t + phase) with omega uniform in [1, 20]
//!   rad/s and phase uniform in [0, 2 pi); odd runs a seeded random signal bounded by
//!   d_max (ppsmc_sim `RandomSignal`, knots every tau uniform in [0.05, 0.5] s).
//!
//! A run passes when it covers the horizon with J_viol = 0. Runs are independent and
//! spread over rayon's pool; each uses the online metrics only (no trace).

use crate::check::{self, CheckReport};
use crate::cli::Failure;
use crate::output::write_atomic;
use crate::scenario::{
    self, ControllerDef, ControllerSpec, GainSpec, K0Spec, Scenario, ScenarioFile,
};
use anyhow::{Context, anyhow};
use indexmap::IndexMap;
use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// What `tune` minimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// IAE = int |e1| dt, summed over the initial conditions.
    Iae,
    /// J_u = int u^2 dt, summed over the initial conditions.
    Ju,
}

impl Objective {
    /// The name.
    pub fn name(self) -> &'static str {
        match self {
            Objective::Iae => "IAE",
            Objective::Ju => "J_u",
        }
    }
    fn of(self, m: &Metrics) -> f64 {
        match self {
            Objective::Iae => m.iae,
            Objective::Ju => m.j_u,
        }
    }
}

/// Search budget of `tune`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Budget {
    /// A few dozen simulations (tests, smoke runs).
    Quick,
    /// The default: a few thousand simulations (seconds in a release build).
    Normal,
    /// About four times `normal`.
    Thorough,
}

/// Settings of [`tune`].
#[derive(Debug, Clone)]
pub struct TuneOptions {
    /// What to minimise.
    pub objective: Objective,
    /// Actuator limit; `None`: the template controller's (or no limit when it has none).
    pub u_max: Option<f64>,
    /// Random points per law in stage 1.
    pub samples: usize,
    /// Distinct points refined per law in stage 2.
    pub starts: usize,
    /// Pattern-search iterations per start.
    pub iters: usize,
    /// Runs of the short robustness check used to choose among the best candidates (0:
    /// choose by the nominal objective only).
    pub filter_runs: usize,
    /// How many of the best candidates the short robustness check may try.
    pub filter_candidates: usize,
    /// Runs of the final robustness check of the chosen design (0: none).
    pub robust_runs: usize,
    /// Seed of the search and of the robustness checks.
    pub seed: u64,
    /// Feasible designs must have J_peak <= this in every nominal run.
    pub peak_limit: f64,
    /// When nothing is feasible at the limit, search for the smallest u_max that works.
    pub search_u_max: bool,
    /// Accept designs whose nominal command saturates at u_max (default: the nominal
    /// runs must never ask for more than u_max, so the unsaturated analysis of `check`
    /// applies along them).
    pub allow_saturation: bool,
}

impl TuneOptions {
    /// The options of a budget.
    pub fn with_budget(budget: Budget, objective: Objective) -> Self {
        let (samples, starts, iters, filter_runs, filter_candidates) = match budget {
            Budget::Quick => (24, 1, 4, 16, 3),
            Budget::Normal => (600, 3, 40, 200, 24),
            Budget::Thorough => (2400, 6, 80, 400, 48),
        };
        Self {
            objective,
            u_max: None,
            samples,
            starts,
            iters,
            filter_runs,
            filter_candidates,
            robust_runs: 1000,
            seed: 1,
            peak_limit: 1.0,
            search_u_max: true,
            allow_saturation: false,
        }
    }
}

/// One run of a robustness check that did not pass, or the worst one.
#[derive(Debug, Clone, Serialize)]
pub struct RobustRun {
    /// Run index (its seed is seed + index).
    pub index: usize,
    /// Initial state [e1, e2] ([x, 0] for first order).
    pub x0: [f64; 2],
    /// The disturbance.
    pub disturbance: String,
    /// max |e1|/rho (including the ratio at which a run that left the envelope stopped).
    #[serde(rename = "J_peak")]
    pub j_peak: f64,
    /// int max(0, |e1| - rho) dt.
    #[serde(rename = "J_viol")]
    pub j_viol: f64,
    /// max |u| applied.
    pub peak_u: f64,
    /// Fraction of saturated steps.
    pub saturated_fraction: f64,
    /// Whether the run covered the horizon.
    pub completed: bool,
    /// Why the run ended.
    pub stop: String,
}

/// The result of [`robustness`].
#[derive(Debug, Clone, Serialize)]
pub struct RobustnessReport {
    /// Runs simulated.
    pub runs: usize,
    /// The seed (run i uses seed + i).
    pub seed: u64,
    /// Runs that covered the horizon with J_viol = 0.
    pub passed: usize,
    /// passed / runs.
    pub fraction_ok: f64,
    /// The largest J_peak of any run.
    pub worst_j_peak: f64,
    /// The largest J_viol of any run.
    pub worst_j_viol: f64,
    /// The largest applied |u| of any run.
    pub worst_peak_u: f64,
    /// The largest fraction of saturated steps of any run.
    pub worst_saturated_fraction: f64,
    /// The run with the largest J_peak.
    pub worst_run: Option<RobustRun>,
    /// The first failing runs (at most 10).
    pub failures: Vec<RobustRun>,
    /// Initial e1 is uniform in (-m rho0, m rho0) with this m.
    pub e1_margin: f64,
    /// Initial e2 is uniform in [-E, E] with this E (second order).
    pub e2_range: f64,
    /// |d| <= d_max.
    pub d_max: f64,
    /// The design's actuator limit.
    pub u_max: Option<f64>,
}

/// Settings of a robustness check (see the module docs for the defaults).
#[derive(Debug, Clone, Copy)]
pub struct RobustnessOptions {
    /// Number of runs.
    pub runs: usize,
    /// Base seed.
    pub seed: u64,
    /// m in e1 ~ U(-m rho0, m rho0).
    pub e1_margin: f64,
    /// E in e2 ~ U(-E, E).
    pub e2_range: f64,
}

impl RobustnessOptions {
    /// The defaults for scenario `scn`.
    pub fn for_scenario(scn: &Scenario, runs: usize, seed: u64) -> Self {
        let rho0 = scn.ppf.rho0();
        let m = scn
            .initial
            .iter()
            .filter(|x| scn.feasible(x))
            .map(|x| x[0].abs() / rho0)
            .fold(0.5_f64, f64::max);
        let e = if scn.order() == Order::Second {
            scn.initial.iter().map(|x| x[1].abs()).fold(0.0, f64::max)
        } else {
            0.0
        };
        Self {
            runs,
            seed,
            e1_margin: m,
            e2_range: e,
        }
    }
}

/// The robustness check of controller `def` of `scn` with the default settings: `runs`
/// simulations over random disturbances |d| <= d_max and initial conditions inside the
/// envelope (module docs), in parallel, deterministic per `seed`.
pub fn robustness(scn: &Scenario, def: &ControllerDef, runs: usize, seed: u64) -> RobustnessReport {
    robustness_spec(
        scn,
        &def.spec,
        &RobustnessOptions::for_scenario(scn, runs, seed),
    )
}

/// [`robustness`] for a controller spec and explicit settings.
pub fn robustness_spec(
    scn: &Scenario,
    spec: &ControllerSpec,
    o: &RobustnessOptions,
) -> RobustnessReport {
    let rho0 = scn.ppf.rho0();
    let d_max = scn.d_max;
    let t_end = scn.sim.t_end;
    let second = scn.order() == Order::Second;
    let results: Vec<RobustRun> = (0..o.runs)
        .into_par_iter()
        .map(|i| {
            let mut rng = ChaCha8Rng::seed_from_u64(o.seed.wrapping_add(i as u64));
            let e1 = o.e1_margin * rho0 * (2.0 * rng.random::<f64>() - 1.0);
            let e2 = if second {
                o.e2_range * (2.0 * rng.random::<f64>() - 1.0)
            } else {
                0.0
            };
            let x0 = [e1, e2];
            let (dist, name) = if i % 2 == 0 {
                let omega = 1.0 + 19.0 * rng.random::<f64>();
                let phase = std::f64::consts::TAU * rng.random::<f64>();
                (
                    Signal::Sine {
                        amplitude: d_max,
                        omega,
                        phase,
                    },
                    format!("{d_max} sin({omega:.4} t + {phase:.4})"),
                )
            } else {
                let tau = 0.05 + 0.45 * rng.random::<f64>();
                let s = rng.random::<u64>();
                (
                    Signal::Random(RandomSignal::new(d_max, tau, t_end, s)),
                    format!("random |d| <= {d_max}, tau = {tau:.4} s, seed {s}"),
                )
            };
            let mut acc = MetricsAcc::new(spec.gain.eps);
            let stop = match scn.law(spec, x0) {
                Ok(law) => scn.simulate(&law, &dist, x0, &mut acc),
                Err(_) => Stop::NonFinite { t: 0.0 },
            };
            let m = acc.finish();
            RobustRun {
                index: i,
                x0,
                disturbance: name,
                j_peak: m.j_peak,
                j_viol: m.j_viol,
                peak_u: m.peak_u,
                saturated_fraction: m.saturated_fraction,
                completed: stop.completed(),
                stop: stop.describe(),
            }
        })
        .collect();
    let mut rep = RobustnessReport {
        runs: o.runs,
        seed: o.seed,
        passed: 0,
        fraction_ok: 0.0,
        worst_j_peak: 0.0,
        worst_j_viol: 0.0,
        worst_peak_u: 0.0,
        worst_saturated_fraction: 0.0,
        worst_run: None,
        failures: Vec::new(),
        e1_margin: o.e1_margin,
        e2_range: o.e2_range,
        d_max,
        u_max: spec.u_max,
    };
    for r in &results {
        let ok = r.ok();
        if ok {
            rep.passed += 1;
        } else if rep.failures.len() < 10 {
            rep.failures.push(r.clone());
        }
        if rep.worst_run.is_none() || r.j_peak > rep.worst_j_peak {
            rep.worst_j_peak = r.j_peak;
            rep.worst_run = Some(r.clone());
        }
        rep.worst_j_viol = rep.worst_j_viol.max(r.j_viol);
        rep.worst_peak_u = rep.worst_peak_u.max(r.peak_u);
        rep.worst_saturated_fraction = rep.worst_saturated_fraction.max(r.saturated_fraction);
    }
    rep.fraction_ok = if o.runs > 0 {
        rep.passed as f64 / o.runs as f64
    } else {
        0.0
    };
    rep
}

impl RobustRun {
    /// Whether the run passed: it covered the horizon with J_viol = 0.
    pub fn ok(&self) -> bool {
        self.completed && self.j_viol == 0.0
    }
}

/// The chosen design and what it achieves.
#[derive(Debug, Clone, Serialize)]
pub struct TuneOutcome {
    /// Whether a design was found at the requested limit.
    pub met_limit: bool,
    /// The requested actuator limit.
    pub u_max: Option<f64>,
    /// When no design met the limit: the smallest u_max for which one was found.
    pub smallest_u_max: Option<f64>,
    /// The objective.
    pub objective: Objective,
    /// The objective's value (summed over the initial conditions).
    pub objective_value: f64,
    /// The chosen controller.
    pub spec: ControllerSpec,
    /// Its nominal metrics, one per feasible initial condition.
    pub metrics: Vec<Metrics>,
    /// Simulations run by the search.
    pub evaluations: usize,
    /// Feasible candidates found.
    pub feasible: usize,
    /// Per law searched: its best objective and why candidates were rejected.
    pub per_law: Vec<LawSummary>,
    /// The short robustness check that chose the design (runs, passed).
    pub filter: Option<(usize, usize)>,
    /// The final robustness check.
    pub robustness: Option<RobustnessReport>,
    /// Wall-clock seconds of the final robustness check.
    pub robustness_seconds: f64,
    /// The tuned scenario.
    #[serde(skip)]
    pub file: ScenarioFile,
}

/// What the search found for one law.
#[derive(Debug, Clone, Serialize)]
pub struct LawSummary {
    /// The law's name.
    pub law: String,
    /// The best objective among its feasible candidates (null when none was feasible).
    pub best: Option<f64>,
    /// Stage-1 candidates evaluated.
    pub sampled: usize,
    /// Of those, rejected by the theory's conditions.
    pub rejected_conditions: usize,
    /// Of those, rejected by the simulation (envelope left, J_viol > 0, J_peak over the
    /// limit, or the command over u_max).
    pub rejected_simulation: usize,
}

/// Why a candidate was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Reject {
    Conditions,
    Simulation,
}

/// The search space of one scenario.
struct Space<'a> {
    scn: &'a Scenario,
    tmpl: ControllerSpec,
    x0s: Vec<State>,
    u_max: Option<f64>,
    sign: SignFn<f64>,
    objective: Objective,
    peak_limit: f64,
    allow_saturation: bool,
}

fn lerp_log(lo: f64, hi: f64, u: f64) -> f64 {
    lo * (hi / lo).powf(u.clamp(0.0, 1.0))
}

/// v rounded to 5 significant digits (so that tuned files read well; every evaluation
/// uses the rounded values).
fn round5(v: f64) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let e = v.abs().log10().floor() as i32;
    let scale = 10f64.powi(4 - e);
    let r = (v * scale).round() / scale;
    if r.is_finite() { r } else { v }
}

fn get(x: &[f64], i: usize) -> f64 {
    x.get(i).copied().unwrap_or(0.5).clamp(0.0, 1.0)
}

#[derive(Debug, Clone)]
struct Eval {
    obj: f64,
    metrics: Vec<Metrics>,
}

impl<'a> Space<'a> {
    fn first_order(&self) -> bool {
        self.scn.order() == Order::First
    }
    fn mixed(&self) -> bool {
        matches!(self.tmpl.gain.inner, InnerLaw::MixedPower { .. })
    }
    fn laws(&self) -> Vec<LawKind> {
        if self.first_order() {
            vec![LawKind::FirstOrderPpf]
        } else {
            vec![LawKind::PpfBarrier, LawKind::PpfAsWritten]
        }
    }
    fn dims(&self, law: LawKind) -> usize {
        let base = 4 + usize::from(self.mixed());
        if law == LawKind::FirstOrderPpf {
            base
        } else {
            base + 1
        }
    }
    fn sigma(&self, r: f64) -> f64 {
        self.sign.eval(r).abs()
    }
    /// The disturbance bound the outer law must beat (first order: the worst
    /// dbar_xi(max(xi0, eps)) over the initial conditions).
    fn dbar_out(&self, eps: f64) -> f64 {
        let ppf = &self.scn.ppf;
        if self.first_order() {
            self.x0s
                .iter()
                .map(|x| {
                    let xi0 = xi_from_x(x[0], ppf.rho0()).map_or(0.0, f64::abs);
                    dbar_xi(xi0.max(eps), self.scn.d_max, ppf.rho_inf())
                })
                .fold(0.0, f64::max)
        } else {
            self.scn.d_max
        }
    }
    fn dbar_in(&self, eps: f64) -> f64 {
        if self.first_order() {
            dbar_xi(eps, self.scn.d_max, self.scn.ppf.rho_inf())
        } else {
            self.scn.d_max
        }
    }

    /// The controller at point x of the unit cube.
    fn spec(&self, law: LawKind, x: &[f64]) -> ControllerSpec {
        let g = &self.tmpl.gain;
        let r_sup = self.scn.ppf.sup_neg_rho_dot();
        let mut i = 0;
        let mut next = || {
            let v = get(x, i);
            i += 1;
            v
        };
        let c = match law {
            LawKind::PpfBarrier => Some(round5(lerp_log(0.5, 30.0, next()))),
            LawKind::PpfAsWritten | LawKind::NonPpf => {
                Some(round5(lerp_log(r_sup, 10.0 * r_sup, next())).max(r_sup))
            }
            LawKind::FirstOrderPpf => None,
        };
        let k1 = round5(20.0 * next().powi(2));
        let eps = round5(lerp_log(g.eps0 / 100.0, g.eps0, next())).min(g.eps0);
        let sig = self.sigma(eps);
        let q = eps.powf(g.gamma) / (g.eps0.powf(g.gamma) + eps.powf(g.gamma));
        let dbar_out = self.dbar_out(eps);
        let k0_min = dbar_out.max(dbar_out / sig - k1 * q).max(0.01);
        let k0 = round5(k0_min * (1.0 + lerp_log(0.01, 50.0, next())));
        let dbar_in = self.dbar_in(eps);
        let m_in = 1.0 + lerp_log(0.01, 50.0, next());
        let inner = match g.inner {
            InnerLaw::Gaussian { .. } => {
                let base = dbar_in
                    / ((std::f64::consts::PI / 2.0).sqrt() * (-eps * eps / 2.0).exp() * sig);
                InnerLaw::Gaussian {
                    lambda: round5(base.max(0.01) * m_in),
                }
            }
            InnerLaw::MixedPower { alpha, .. } => {
                let total = (dbar_in / sig).max(0.01) * m_in;
                let w = 0.02 + 0.96 * next();
                InnerLaw::MixedPower {
                    a: round5(w * total / eps.powf(g.gamma)),
                    b: round5((1.0 - w) * total / eps.powf(alpha)),
                    alpha,
                }
            }
        };
        ControllerSpec {
            law,
            label: Some(match law {
                LawKind::PpfBarrier => "PPF-aware (barrier, tuned)".into(),
                LawKind::PpfAsWritten => "PPF-aware (as written, tuned)".into(),
                LawKind::FirstOrderPpf => "PPF-aware (first order, tuned)".into(),
                LawKind::NonPpf => "non-PPF (tuned)".into(),
            }),
            c,
            gain: GainSpec {
                k0: K0Spec::Value(k0),
                k1,
                gamma: g.gamma,
                eps0: g.eps0,
                eps,
                inner,
            },
            sign: self.tmpl.sign,
            u_max: self.u_max,
        }
    }

    /// The conditions tune enforces, evaluated as `check` does.
    fn conditions_hold(&self, spec: &ControllerSpec) -> bool {
        let Some(x0) = self.x0s.first().copied() else {
            return false;
        };
        let def = ControllerDef {
            key: "candidate".into(),
            label: String::new(),
            spec: spec.clone(),
        };
        let Ok(d) = check::Design::new(self.scn, &def, x0) else {
            return false;
        };
        let cfg = *d.gain.config();
        let eps = cfg.eps;
        let dbar_in = self.dbar_in(eps);
        let dbar_out = self.dbar_out(eps);
        let mut ok = cfg.k0 > dbar_out && d.h_out(eps) > dbar_out && d.h_in(eps) > dbar_in;
        ok &= d.residual(dbar_in).is_some_and(|r| r <= eps);
        if spec.law == LawKind::PpfAsWritten {
            ok &= spec.c.unwrap_or(0.0) >= self.scn.ppf.sup_neg_rho_dot();
        }
        if let InnerLaw::MixedPower { a, b, alpha } = cfg.inner {
            ok &= ppsmc_core::theory::t_in_mixed(a, b, cfg.gamma, alpha)
                .is_some_and(|t| t <= self.scn.sim.t_end);
        }
        // The envelope certificate (it can hold for every law tuned here).
        ok && self.x0s.iter().all(|x0| {
            check::Design::new(self.scn, &def, *x0)
                .is_ok_and(|d| check::certificate(self.scn, &d, *x0).peak < 1.0)
        })
    }

    /// Simulates `spec` from every feasible initial condition; `None` when infeasible.
    fn simulate(&self, spec: &ControllerSpec) -> Option<Eval> {
        let mut obj = 0.0;
        let mut metrics = Vec::with_capacity(self.x0s.len());
        for x0 in &self.x0s {
            let law = self.scn.law(spec, *x0).ok()?;
            let mut acc = MetricsAcc::new(spec.gain.eps);
            let stop = self
                .scn
                .simulate(&law, &self.scn.disturbance, *x0, &mut acc);
            let m = acc.finish();
            let u_ok = self.u_max.is_none_or(|u| m.peak_u <= u * (1.0 + 1e-12))
                && (self.allow_saturation || m.saturated_fraction == 0.0);
            if !stop.completed() || m.j_viol > 0.0 || m.j_peak > self.peak_limit || !u_ok {
                return None;
            }
            obj += self.objective.of(&m);
            metrics.push(m);
        }
        obj.is_finite().then_some(Eval { obj, metrics })
    }

    fn eval(&self, law: LawKind, x: &[f64]) -> Option<Eval> {
        self.eval_why(law, x).ok()
    }

    fn eval_why(&self, law: LawKind, x: &[f64]) -> Result<Eval, Reject> {
        let spec = self.spec(law, x);
        if !self.conditions_hold(&spec) {
            return Err(Reject::Conditions);
        }
        self.simulate(&spec).ok_or(Reject::Simulation)
    }
}

/// A feasible point of the search.
#[derive(Debug, Clone)]
struct Cand {
    law: LawKind,
    x: Vec<f64>,
    eval: Eval,
}

struct SearchResult {
    cands: Vec<Cand>,
    evaluations: usize,
    per_law: Vec<LawSummary>,
}

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max)
}

fn search(sp: &Space<'_>, o: &TuneOptions) -> SearchResult {
    let mut cands = Vec::new();
    let mut evaluations = 0;
    let mut per_law = Vec::new();
    for (li, law) in sp.laws().into_iter().enumerate() {
        let d = sp.dims(law);
        // Stage 1: seeded random points of the cube (and its centre).
        let pts: Vec<Vec<f64>> = (0..o.samples.max(1))
            .map(|i| {
                if i == 0 {
                    return vec![0.5; d];
                }
                let mut rng = ChaCha8Rng::seed_from_u64(
                    o.seed
                        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
                        .wrapping_add((li as u64) << 40)
                        .wrapping_add(i as u64),
                );
                (0..d).map(|_| rng.random::<f64>()).collect()
            })
            .collect();
        let evals: Vec<Result<Eval, Reject>> =
            pts.par_iter().map(|x| sp.eval_why(law, x)).collect();
        evaluations += pts.len();
        let sampled = pts.len();
        let rejected_conditions = evals
            .iter()
            .filter(|e| matches!(e, Err(Reject::Conditions)))
            .count();
        let rejected_simulation = evals
            .iter()
            .filter(|e| matches!(e, Err(Reject::Simulation)))
            .count();
        let mut found: Vec<Cand> = pts
            .into_iter()
            .zip(evals)
            .filter_map(|(x, e)| e.ok().map(|eval| Cand { law, x, eval }))
            .collect();
        found.sort_by(|a, b| a.eval.obj.total_cmp(&b.eval.obj));
        // Stage 2: pattern search from the best distinct points, in parallel.
        let mut starts: Vec<Cand> = Vec::new();
        for c in &found {
            if starts.len() >= o.starts {
                break;
            }
            if starts.iter().all(|s| dist(&s.x, &c.x) > 0.15) {
                starts.push(c.clone());
            }
        }
        let refined: Vec<(Vec<Cand>, usize)> = starts
            .into_par_iter()
            .map(|s| pattern_search(sp, law, s, o.iters))
            .collect();
        for (cs, n) in refined {
            evaluations += n;
            found.extend(cs);
        }
        found.sort_by(|a, b| a.eval.obj.total_cmp(&b.eval.obj));
        per_law.push(LawSummary {
            law: law.name().to_string(),
            best: found.first().map(|c| c.eval.obj),
            sampled,
            rejected_conditions,
            rejected_simulation,
        });
        cands.extend(found);
    }
    cands.sort_by(|a, b| a.eval.obj.total_cmp(&b.eval.obj));
    SearchResult {
        cands,
        evaluations,
        per_law,
    }
}

/// Bounded pattern search from `start`; returns every feasible point it accepted and
/// the number of simulations.
fn pattern_search(sp: &Space<'_>, law: LawKind, start: Cand, iters: usize) -> (Vec<Cand>, usize) {
    let mut cur = start;
    let mut h = 0.1;
    let mut n = 0;
    let mut path = Vec::new();
    for _ in 0..iters {
        if h < 1e-3 {
            break;
        }
        let nbrs: Vec<Vec<f64>> = (0..cur.x.len())
            .flat_map(|i| {
                [h, -h].into_iter().filter_map({
                    let x = cur.x.clone();
                    move |step| {
                        let mut y = x.clone();
                        let v = y.get_mut(i)?;
                        let nv = (*v + step).clamp(0.0, 1.0);
                        if nv == *v {
                            return None;
                        }
                        *v = nv;
                        Some(y)
                    }
                })
            })
            .collect();
        n += nbrs.len();
        let best = nbrs
            .into_par_iter()
            .filter_map(|y| sp.eval(law, &y).map(|e| (y, e)))
            .min_by(|a, b| a.1.obj.total_cmp(&b.1.obj));
        match best {
            Some((y, e)) if e.obj < cur.eval.obj * (1.0 - 1e-9) => {
                cur = Cand { law, x: y, eval: e };
                path.push(cur.clone());
            }
            _ => h *= 0.5,
        }
    }
    (path, n)
}

/// Picks the template controller: the first PPF-aware one, else the first.
fn template(scn: &Scenario) -> anyhow::Result<&ControllerDef> {
    scn.controllers
        .iter()
        .find(|c| c.spec.law != LawKind::NonPpf)
        .or(scn.controllers.first())
        .ok_or_else(|| anyhow!("scenario {} has no controller", scn.name))
}

/// Tunes scenario `scn` (see the module docs).
/// `src` is the file `scn` was built from: the tuned file keeps its plant, disturbance,
/// PPF and horizon.
pub fn tune(scn: &Scenario, src: &ScenarioFile, o: &TuneOptions) -> anyhow::Result<TuneOutcome> {
    let tmpl = template(scn)?;
    let u_max = o.u_max.or(tmpl.spec.u_max);
    if let Some(u) = u_max
        && !(u.is_finite() && u > 0.0)
    {
        return Err(anyhow!("u_max must be finite and > 0, got {u}"));
    }
    let x0s: Vec<State> = scn
        .initial
        .iter()
        .copied()
        .filter(|x| scn.feasible(x))
        .collect();
    if x0s.is_empty() {
        return Err(anyhow!(
            "scenario {} has no initial condition inside the envelope: nothing can be tuned",
            scn.name
        ));
    }
    let sign = check::Design::new(scn, tmpl, x0s.first().copied().unwrap_or_default())?.sign;
    let mk = |u: Option<f64>| Space {
        scn,
        tmpl: tmpl.spec.clone(),
        x0s: x0s.clone(),
        u_max: u,
        sign,
        objective: o.objective,
        peak_limit: o.peak_limit,
        allow_saturation: o.allow_saturation,
    };
    let sp = mk(u_max);
    let res = search(&sp, o);
    let mut evaluations = res.evaluations;
    if res.cands.is_empty() {
        // Nothing at the limit: the smallest u_max that works.
        let mut smallest = None;
        if let (Some(u0), true) = (u_max, o.search_u_max) {
            let small = TuneOptions {
                samples: (o.samples / 2).max(8),
                starts: 1,
                iters: o.iters / 2,
                ..o.clone()
            };
            let mut lo = u0;
            let mut hi = None;
            for k in 1..=16 {
                let u = u0 * 1.25_f64.powi(k);
                let r = search(&mk(Some(u)), &small);
                evaluations += r.evaluations;
                if r.cands.is_empty() {
                    lo = u;
                } else {
                    hi = Some(u);
                    break;
                }
            }
            if let Some(mut h) = hi {
                for _ in 0..4 {
                    let mid = 0.5 * (lo + h);
                    let r = search(&mk(Some(mid)), &small);
                    evaluations += r.evaluations;
                    if r.cands.is_empty() {
                        lo = mid;
                    } else {
                        h = mid;
                    }
                }
                smallest = Some(h);
            }
        }
        return Ok(TuneOutcome {
            met_limit: false,
            u_max,
            smallest_u_max: smallest,
            objective: o.objective,
            objective_value: f64::NAN,
            spec: tmpl.spec.clone(),
            metrics: Vec::new(),
            evaluations,
            feasible: 0,
            per_law: res.per_law,
            filter: None,
            robustness: None,
            robustness_seconds: 0.0,
            file: src.clone(),
        });
    }
    // Choose among the best candidates by a short robustness check.
    let mut chosen = None;
    let mut filter = None;
    if o.filter_runs > 0 {
        let ro = RobustnessOptions::for_scenario(scn, o.filter_runs, o.seed.wrapping_add(1 << 32));
        let mut tried: Vec<&Cand> = Vec::new();
        let mut best_tried: Option<(&Cand, usize)> = None;
        for c in &res.cands {
            if tried.len() >= o.filter_candidates {
                break;
            }
            if tried
                .iter()
                .any(|t| t.law == c.law && dist(&t.x, &c.x) < 0.02)
            {
                continue;
            }
            tried.push(c);
            let rep = robustness_spec(scn, &sp.spec(c.law, &c.x), &ro);
            evaluations += o.filter_runs;
            if best_tried.is_none_or(|(_, p)| rep.passed > p) {
                best_tried = Some((c, rep.passed));
            }
            if rep.passed == o.filter_runs {
                break;
            }
        }
        if let Some((c, p)) = best_tried {
            chosen = Some(c);
            filter = Some((o.filter_runs, p));
        }
    }
    let best = chosen
        .or(res.cands.first())
        .ok_or_else(|| anyhow!("no candidate"))?;
    let spec = sp.spec(best.law, &best.x);
    let t_rob = Instant::now();
    let robustness = (o.robust_runs > 0).then(|| {
        robustness_spec(
            scn,
            &spec,
            &RobustnessOptions::for_scenario(scn, o.robust_runs, o.seed),
        )
    });
    let robustness_seconds = t_rob.elapsed().as_secs_f64();
    let file = tuned_file(scn, src, &spec, o);
    Ok(TuneOutcome {
        met_limit: true,
        u_max,
        smallest_u_max: None,
        objective: o.objective,
        objective_value: best.eval.obj,
        spec,
        metrics: best.eval.metrics.clone(),
        evaluations,
        feasible: res.cands.len(),
        per_law: res.per_law,
        filter,
        robustness,
        robustness_seconds,
        file,
    })
}

/// The tuned scenario: the source's plant, disturbance, PPF, horizon and feasible initial
/// conditions (those outside the envelope are dropped: nothing can hold for them) with
/// the one tuned controller `certified`; named `<source>-certified`.
fn tuned_file(
    scn: &Scenario,
    src: &ScenarioFile,
    spec: &ControllerSpec,
    o: &TuneOptions,
) -> ScenarioFile {
    let name = if src.name.ends_with("-certified") {
        src.name.clone()
    } else {
        format!("{}-certified", src.name)
    };
    let mut controllers = IndexMap::new();
    controllers.insert("certified".to_string(), spec.clone());
    ScenarioFile {
        name,
        description: format!(
            "Tuned by `ppsmc tune {} --objective {}`: {} on the plant, PPF and disturbance of {}, {}",
            src.name,
            match o.objective {
                Objective::Iae => "iae",
                Objective::Ju => "ju",
            },
            spec.law.name(),
            src.name,
            spec.u_max
                .map(|u| format!("|u| <= {u}"))
                .unwrap_or("no actuator limit".into())
        ),
        allow_infeasible_initial: false,
        plant: src.plant.clone(),
        initial: scn
            .initial
            .iter()
            .filter(|x| scn.feasible(x))
            .map(|x| check::x0_vec(scn, x))
            .collect(),
        disturbance: src.disturbance.clone(),
        ppf: src.ppf,
        sim: src.sim,
        controllers,
        ..src.clone()
    }
}

/// The tuned scenario file's text: a comment header with the design, its nominal
/// metrics and robustness, then the TOML of [`TuneOutcome::file`].
pub fn tuned_text(scn: &Scenario, o: &TuneOptions, res: &TuneOutcome) -> anyhow::Result<String> {
    let mut h = String::new();
    let _ = writeln!(
        h,
        "# Written by `ppsmc tune {} --objective {}{}{}` (ppsmc {}, seed {}).",
        scn.name,
        match o.objective {
            Objective::Iae => "iae",
            Objective::Ju => "ju",
        },
        o.u_max.map(|u| format!(" --u-max {u}")).unwrap_or_default(),
        if o.allow_saturation {
            " --allow-saturation"
        } else {
            ""
        },
        env!("CARGO_PKG_VERSION"),
        o.seed
    );
    let _ = writeln!(h, "# {}", gains_line(&res.spec));
    for (x0, m) in scn
        .initial
        .iter()
        .filter(|x| scn.feasible(x))
        .zip(&res.metrics)
    {
        let _ = writeln!(
            h,
            "# nominal from {:?}: J_u = {:.4}, J_peak = {:.4}, J_viol = {}, IAE = {:.4}, ISE = {:.4}, peak |u| = {:.4}",
            check::x0_vec(scn, x0),
            m.j_u,
            m.j_peak,
            m.j_viol,
            m.iae,
            m.ise,
            m.peak_u
        );
    }
    if let Some(r) = &res.robustness {
        let _ = writeln!(
            h,
            "# robustness (seed {}): J_viol = 0 in {} of {} runs, worst J_peak = {:.4}, worst peak |u| = {:.4}",
            r.seed, r.passed, r.runs, r.worst_j_peak, r.worst_peak_u
        );
    }
    let _ = writeln!(
        h,
        "# `ppsmc check` on this file lists the theory's conditions; its command bound is conservative, so the envelope at the actuator limit rests on simulation."
    );
    let body = toml::to_string(&res.file).context("serialising the tuned scenario")?;
    Ok(format!("{h}{body}"))
}

/// The gains of a controller as one line.
pub fn gains_line(spec: &ControllerSpec) -> String {
    let g = &spec.gain;
    let k0 = match g.k0 {
        K0Spec::Value(v) => format!("{v}"),
        K0Spec::Guideline { guideline } => format!("{guideline} x guideline"),
    };
    let inner = match g.inner {
        InnerLaw::Gaussian { lambda } => format!("Gaussian Lambda = {lambda}"),
        InnerLaw::MixedPower { a, b, alpha } => {
            format!("mixed power a = {a}, b = {b}, alpha = {alpha}")
        }
    };
    format!(
        "law {}{}, k0 = {k0}, k1 = {}, gamma = {}, eps0 = {}, eps = {}, {inner}, sign {}, u_max = {}",
        spec.law.name(),
        spec.c.map(|c| format!(", c = {c}")).unwrap_or_default(),
        g.k1,
        g.gamma,
        g.eps0,
        g.eps,
        sign_text(spec.sign),
        spec.u_max.map(|u| u.to_string()).unwrap_or("none".into())
    )
}

fn sign_text(s: SignFn<f64>) -> String {
    match s {
        SignFn::Hard => "hard".into(),
        SignFn::Smooth { delta } => format!("s/(|s| + {delta})"),
        SignFn::Saturation { delta } => format!("sat(s/{delta})"),
        SignFn::Tanh { delta } => format!("tanh(s/{delta})"),
    }
}

/// The robustness report as text.
pub fn robustness_text(r: &RobustnessReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "robustness: {} runs (seed {}; e1(0) uniform in +-{:.3} rho0, e2(0) uniform in +-{}, |d| <= {}: sines with omega in [1, 20] rad/s and random phase, and seeded random signals)",
        r.runs, r.seed, r.e1_margin, r.e2_range, r.d_max
    );
    let _ = writeln!(
        s,
        "  J_viol = 0 in {} of {} runs ({:.1} %); worst J_peak = {:.4}; worst J_viol = {}; worst peak |u| = {:.4}{}; worst saturated fraction {:.1} %",
        r.passed,
        r.runs,
        100.0 * r.fraction_ok,
        r.worst_j_peak,
        check::num(Some(r.worst_j_viol)),
        r.worst_peak_u,
        r.u_max.map(|u| format!(" (limit {u})")).unwrap_or_default(),
        100.0 * r.worst_saturated_fraction
    );
    if let Some(w) = &r.worst_run {
        let _ = writeln!(
            s,
            "  worst run #{}: x0 = [{:.4}, {:.4}], d = {}: J_peak = {:.4}, peak |u| = {:.4}, saturated {:.1} % of steps, {}",
            w.index,
            w.x0[0],
            w.x0[1],
            w.disturbance,
            w.j_peak,
            w.peak_u,
            100.0 * w.saturated_fraction,
            w.stop
        );
    }
    for f in r.failures.iter().take(5) {
        let _ = writeln!(
            s,
            "  failed run #{}: x0 = [{:.4}, {:.4}], d = {}: J_peak = {:.4}, J_viol = {}, {}",
            f.index,
            f.x0[0],
            f.x0[1],
            f.disturbance,
            f.j_peak,
            check::num(Some(f.j_viol)),
            f.stop
        );
    }
    s
}

/// `ppsmc tune`: searches, prints, writes `out`; exit code 0 when a design meeting the
/// limit was found, 1 when none was, 2 for invalid input.
pub fn run(scenario: &str, o: &TuneOptions, out: Option<&Path>) -> Result<u8, Failure> {
    if let Some(u) = o.u_max
        && !(u.is_finite() && u > 0.0)
    {
        return Err(Failure {
            code: 2,
            error: anyhow!("--u-max must be a finite number > 0, got {u}"),
        });
    }
    let (src, scn) = scenario::load_with_file(scenario)?;
    if !scn.initial.iter().any(|x| scn.feasible(x)) {
        return Err(Failure {
            code: 2,
            error: anyhow!(
                "scenario {} has no initial condition inside the envelope (|e1(0)| < rho0): nothing can be tuned",
                scn.name
            ),
        });
    }
    let t0 = Instant::now();
    let res = tune(&scn, &src, o)?;
    let elapsed = t0.elapsed().as_secs_f64();
    println!(
        "ppsmc tune {}: objective {}, u_max = {}, {} simulations in {:.2} s on {} threads",
        scn.name,
        o.objective.name(),
        res.u_max.map(|u| u.to_string()).unwrap_or("none".into()),
        res.evaluations,
        elapsed,
        rayon::current_num_threads()
    );
    for l in &res.per_law {
        println!(
            "  {}: best {} {}; of {} sampled candidates {} failed the theory's conditions{}, {} failed in simulation",
            l.law,
            o.objective.name(),
            l.best
                .map(|v| format!("{v:.6}"))
                .unwrap_or("none (no feasible design)".into()),
            l.sampled,
            l.rejected_conditions,
            if l.law == "ppf_as_written" {
                " (mostly envelope_certificate: it needs c - sup(-rho') > sup |s|)"
            } else {
                ""
            },
            l.rejected_simulation
        );
    }
    if !res.met_limit {
        println!(
            "\nNo design meets the limit u_max = {}: no candidate kept J_viol = 0 with J_peak <= {} at |u| <= u_max{}.",
            res.u_max.map(|u| u.to_string()).unwrap_or("none".into()),
            o.peak_limit,
            if o.allow_saturation {
                ""
            } else {
                " with a nominal command that never saturates (--allow-saturation also accepts designs that saturate, checked by the same simulations)"
            }
        );
        match res.smallest_u_max {
            Some(u) => println!(
                "The smallest u_max for which a design was found: {} (searched upward by x 1.25, then bisected).",
                check::num(Some(u))
            ),
            None => println!(
                "None was found up to u_max = {} (1.25^16 = 35.5 x the limit) either.",
                res.u_max
                    .map(|u| check::num(Some(u * 1.25_f64.powi(16))))
                    .unwrap_or("-".into())
            ),
        }
        return Ok(1);
    }
    println!("\nchosen: {}", gains_line(&res.spec));
    if let Some((n, p)) = res.filter {
        println!(
            "  chosen among the best candidates by a {n}-run robustness check: {p} of {n} kept the envelope"
        );
    }
    for (x0, m) in scn
        .initial
        .iter()
        .filter(|x| scn.feasible(x))
        .zip(&res.metrics)
    {
        println!(
            "  nominal run from {:?}: J_u = {:.4}, J_peak = {:.4}, J_viol = {}, IAE = {:.4}, ISE = {:.4}, peak |u| = {:.4}, reaching time {}",
            check::x0_vec(&scn, x0),
            m.j_u,
            m.j_peak,
            m.j_viol,
            m.iae,
            m.ise,
            m.peak_u,
            m.reaching_time
                .map(|t| format!("{t:.3} s"))
                .unwrap_or("never".into())
        );
    }
    let text = tuned_text(&scn, o, &res)?;
    // The written file must load as a scenario.
    let tuned = Scenario::from_text(&text, "tuned scenario")
        .map_err(|e| anyhow!("the tuned scenario does not load: {e}"))?;
    let rep: CheckReport = check::evaluate(&tuned)?;
    println!("\nconditions of the tuned design (ppsmc check):");
    for c in &rep.conditions {
        println!(
            "  {} {}: {}",
            if c.holds { "ok  " } else { "FAIL" },
            c.name,
            c.statement(true)
        );
    }
    if let Some(c) = rep.condition("u_bound_within_limit", None)
        && !c.holds
    {
        println!(
            "  note: the certified command bound exceeds u_max (conservative), so saturation cannot be excluded by the theory; the envelope under saturation is verified by simulation (nominal and robustness runs)."
        );
    }
    if let Some(r) = &res.robustness {
        println!();
        print!("{}", robustness_text(r));
        println!(
            "  ({} runs in {:.3} s on {} threads)",
            r.runs,
            res.robustness_seconds,
            rayon::current_num_threads()
        );
    }
    match out {
        Some(p) => {
            write_atomic(p, text.as_bytes())?;
            println!("\nwrote {}", p.display());
        }
        None => println!("\n(no --out: the tuned scenario was not written)\n\n{text}"),
    }
    Ok(0)
}
