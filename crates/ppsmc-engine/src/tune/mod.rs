//! Tuning (`ppsmc tune`): gains for a scenario's plant, PPF, disturbance bound and actuator limit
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
//!
//! The problem ([`Space`]: the parameterisation, candidate -> controller, the
//! conditions from [`crate::analysis`] and the nominal simulations) is apart from the
//! search strategy ([`search()`]: random stage, then pattern search).

mod problem;
mod robust;
mod search;

pub use problem::{Eval, Reject, Space, enforced};
pub use robust::{RobustRun, RobustnessOptions, RobustnessReport, robustness, robustness_spec};
pub use search::{Cand, SearchResult, dist, pattern_search, search};

use crate::analysis::{self, AnalysisError, Design, x0_vec};
use crate::scenario::{ControllerDef, ControllerSpec, Scenario, ScenarioFile};
use indexmap::IndexMap;
use ppsmc_core::prelude::*;
use ppsmc_core::roots;
use ppsmc_sim::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// What `tune` minimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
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
    /// The key of the command line (`iae`, `ju`).
    pub fn key(self) -> &'static str {
        match self {
            Objective::Iae => "iae",
            Objective::Ju => "ju",
        }
    }
    /// The objective of one run's metrics.
    pub fn of(self, m: &Metrics) -> f64 {
        match self {
            Objective::Iae => m.iae,
            Objective::Ju => m.j_u,
        }
    }
}

/// Search budget of `tune`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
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
    /// Search this law only (default: every law of the plant's order); the per-joint
    /// tuning of a robot keeps the controller's law.
    pub only_law: Option<LawKind>,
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
            only_law: None,
        }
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
    /// The tube certificate under the actuator limit (second-order tube laws with a
    /// limit): whether the chosen design is certified, and how many candidates were tried.
    pub certificate: Option<CertifyStage>,
    /// The tuned scenario.
    #[serde(skip)]
    pub file: ScenarioFile,
}

/// The certify stage: the best candidates, in order, tried against the tube
/// certificate (`u_bound_within_limit` with the interval command bound, else the
/// saturated loop's `saturated_envelope`) at every feasible initial condition.
#[derive(Debug, Clone, Serialize)]
pub struct CertifyStage {
    /// Distinct candidates tried.
    pub tried: usize,
    /// Whether the chosen design is certified under |u| <= u_max.
    pub certified: bool,
    /// Whether that certificate is the saturated loop's (`saturated_envelope`: U > u_max,
    /// saturation acts) at some initial condition.
    pub saturated: bool,
    /// The smallest tube bound U found among the tried candidates (the largest over
    /// its initial conditions), next to u_max.
    pub best_u: f64,
}

/// The first `limit` candidates (in order) that differ from every earlier one returned
/// (another law, or a distance >= 0.02 in the unit cube).
fn distinct(cands: &[Cand], limit: usize) -> impl Iterator<Item = &Cand> {
    let mut kept: Vec<&Cand> = Vec::new();
    cands
        .iter()
        .filter(move |c| {
            let new = kept.len() < limit
                && !kept
                    .iter()
                    .any(|t| t.law == c.law && dist(&t.x, &c.x) < 0.02);
            if new {
                kept.push(c);
            }
            new
        })
        .take(limit)
}

/// Candidates the certify stage may try.
const CERTIFY_CANDIDATES: usize = 200;

/// The tube bound of `spec` at every x0 (the largest U, with early decision at u_max),
/// and whether every x0 is certified under |u| <= u_max: by U <= u_max (saturation never
/// acts) or, where U > u_max, by the saturated loop's certificate (`saturated_envelope`);
/// the last flag says whether any x0 needed the latter.
fn tube_u(sp: &Space<'_>, spec: &ControllerSpec, u_max: f64) -> Option<(f64, bool, bool)> {
    let def = ControllerDef {
        key: "certified".into(),
        label: String::new(),
        spec: spec.clone(),
    };
    // Under model mismatch the tube is that of the candidate's own d_eff.
    let (eff, _) = analysis::deployed::effective(sp.scn, &def).ok()?;
    let scn = eff.as_ref();
    let (mut worst, mut saturated) = (0.0_f64, false);
    for x in &sp.x0s {
        let d = Design::new(scn, &def, *x).ok()?;
        let b = analysis::command_bound(scn, &d, (x[0], x[0]), (x[1], x[1]), Some(u_max))?;
        let u = if b.peak < 1.0 { b.upper } else { f64::INFINITY };
        worst = worst.max(u);
        if u > u_max {
            let sat = u.is_finite()
                && analysis::saturated_bound(scn, &d, (x[0], x[0]), (x[1], x[1]), u_max)
                    .is_some_and(|s| s.certified());
            if !sat {
                return Some((worst, false, saturated));
            }
            saturated = true;
        }
    }
    Some((worst, true, saturated))
}

/// The first candidate (best first) certified under u_max (see [`tube_u`]).
fn certify<'c>(
    sp: &Space<'_>,
    cands: &'c [Cand],
    u_max: f64,
) -> Option<(Option<&'c Cand>, CertifyStage)> {
    let mut tried = 0;
    let mut best_u = f64::INFINITY;
    for c in distinct(cands, CERTIFY_CANDIDATES) {
        tried += 1;
        let (u, certified, saturated) = tube_u(sp, &sp.spec(c.law, &c.x), u_max)?;
        best_u = best_u.min(u);
        if certified {
            let st = CertifyStage {
                tried,
                certified: true,
                saturated,
                best_u,
            };
            return Some((Some(c), st));
        }
    }
    let st = CertifyStage {
        tried,
        certified: false,
        saturated: false,
        best_u,
    };
    Some((None, st))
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

/// Why `tune` could not run.
#[derive(Debug, thiserror::Error)]
pub enum TuneError {
    /// The scenario has no controller to take as the template.
    #[error("scenario {0} has no controller")]
    NoController(String),
    /// The actuator limit is not a finite number > 0.
    #[error("u_max must be finite and > 0, got {0}")]
    BadUMax(f64),
    /// No initial condition lies inside the envelope.
    #[error("scenario {0} has no initial condition inside the envelope: nothing can be tuned")]
    NoFeasibleInitial(String),
    /// The template could not be analysed.
    #[error(transparent)]
    Analysis(#[from] AnalysisError),
}

impl From<TuneError> for crate::Error {
    fn from(e: TuneError) -> Self {
        match e {
            TuneError::Analysis(a) => a.into(),
            e => crate::Error::Failed(e.to_string()),
        }
    }
}

/// Picks the template controller: the first PPF-aware one, else the first.
pub fn template(scn: &Scenario) -> Result<&ControllerDef, TuneError> {
    scn.controllers
        .iter()
        .find(|c| c.spec.law != LawKind::NonPpf)
        .or(scn.controllers.first())
        .ok_or_else(|| TuneError::NoController(scn.name.clone()))
}

/// The smallest u_max above `u0` for which the (smaller) search finds a design: up by
/// x 1.25 (at most 16 times), then 4 bisections. Also returns the simulations run.
fn smallest_u_max<'a>(
    mk: &dyn Fn(Option<f64>) -> Space<'a>,
    u0: f64,
    o: &TuneOptions,
) -> (Option<f64>, usize) {
    let small = TuneOptions {
        samples: (o.samples / 2).max(8),
        starts: 1,
        iters: o.iters / 2,
        ..o.clone()
    };
    let mut evaluations = 0;
    let mut found = |u: f64| {
        let r = search(&mk(Some(u)), &small);
        evaluations += r.evaluations;
        !r.cands.is_empty()
    };
    let mut lo = u0;
    let mut hi = None;
    for k in 1..=16 {
        let u = u0 * 1.25_f64.powi(k);
        if found(u) {
            hi = Some(u);
            break;
        }
        lo = u;
    }
    // The bracket (lo, h) is at least a factor 1.25 wide: 4 halvings never reach
    // the point where the midpoint stops being strictly inside.
    let smallest = hi.map(|h| roots::bisect(lo, h, 4, &mut found).1);
    (smallest, evaluations)
}

/// Chooses among the best candidates by a short robustness check: the first that keeps
/// the envelope in every run, else the one with the most passing runs. Returns it with
/// the runs that passed (`None` without a check) and the simulations run.
fn choose<'c>(
    sp: &Space<'_>,
    cands: &'c [Cand],
    o: &TuneOptions,
) -> (Option<(&'c Cand, usize)>, usize) {
    if o.filter_runs == 0 {
        return (None, 0);
    }
    let scn = sp.scn;
    let ro = RobustnessOptions::for_scenario(scn, o.filter_runs, o.seed.wrapping_add(1 << 32));
    let mut tried = 0;
    let mut best_tried: Option<(&Cand, usize)> = None;
    for c in distinct(cands, o.filter_candidates) {
        tried += 1;
        let rep = robustness_spec(scn, &sp.spec(c.law, &c.x), &ro);
        if best_tried.is_none_or(|(_, p)| rep.passed > p) {
            best_tried = Some((c, rep.passed));
        }
        if rep.passed == o.filter_runs {
            break;
        }
    }
    (best_tried, tried * o.filter_runs)
}

/// The scenario whose d_bound scales tune's gain ranges: under model mismatch a copy
/// with the template's d_eff (when finite; else twice d_max plus the sampled mismatch),
/// `None` for the ideal loop.
fn search_scale(scn: &Scenario, tmpl: &ControllerDef) -> Result<Option<Scenario>, TuneError> {
    let (eff, facts) = analysis::deployed::effective(scn, tmpl)?;
    Ok(facts.map(|f| {
        let mut s = eff.into_owned();
        let d = if f.d_eff.is_finite() {
            f.d_eff
        } else {
            2.0 * (scn.d_max + f.sup_mismatch)
        };
        s.d_analysis = d.is_finite().then_some(d);
        s
    }))
}

/// Tunes scenario `scn` (see the module docs).
/// `src` is the file `scn` was built from: the tuned file keeps its plant, disturbance,
/// PPF and horizon.
pub fn tune(scn: &Scenario, src: &ScenarioFile, o: &TuneOptions) -> Result<TuneOutcome, TuneError> {
    let tmpl = template(scn)?;
    let u_max = o.u_max.or(tmpl.spec.u_max);
    if let Some(u) = u_max
        && !(u.is_finite() && u > 0.0)
    {
        return Err(TuneError::BadUMax(u));
    }
    let x0s = analysis::feasible_initial(scn);
    if x0s.is_empty() {
        return Err(TuneError::NoFeasibleInitial(scn.name.clone()));
    }
    let sign = Design::new(scn, tmpl, x0s.first().copied().unwrap_or_default())?.sign;
    // Under model mismatch the search space's gains scale with the template's d_eff
    // (each candidate is still checked with its own d_eff).
    let scaled = search_scale(scn, tmpl)?;
    let scn = scaled.as_ref().unwrap_or(scn);
    let mk = |u: Option<f64>| Space {
        scn,
        tmpl: tmpl.spec.clone(),
        x0s: x0s.clone(),
        u_max: u,
        sign,
        objective: o.objective,
        peak_limit: o.peak_limit,
        allow_saturation: o.allow_saturation,
        only_law: o.only_law,
    };
    let sp = mk(u_max);
    let res = search(&sp, o);
    let mut evaluations = res.evaluations;
    let mut out = TuneOutcome {
        met_limit: false,
        u_max,
        smallest_u_max: None,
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
        certificate: None,
        file: src.clone(),
    };
    let Some(first) = res.cands.first() else {
        // Nothing at the limit: the smallest u_max that works.
        if let (Some(u0), true) = (u_max, o.search_u_max) {
            let (smallest, n) = smallest_u_max(&mk, u0, o);
            out.smallest_u_max = smallest;
            out.evaluations += n;
        }
        return Ok(out);
    };
    let (chosen, n) = choose(&sp, &res.cands, o);
    evaluations += n;
    let mut best = chosen.map_or(first, |(c, _)| c);
    let mut filter = chosen.map(|(_, p)| (o.filter_runs, p));
    if let Some(u) = u_max
        && let Some((cert, stage)) = certify(&sp, &res.cands, u)
    {
        if let Some(c) = cert
            && !std::ptr::eq(c, best)
        {
            // The short robustness check was about another candidate.
            best = c;
            filter = None;
        }
        out.certificate = Some(stage);
    }
    let spec = sp.spec(best.law, &best.x);
    let t_rob = Instant::now();
    let robustness = (o.robust_runs > 0).then(|| {
        robustness_spec(
            scn,
            &spec,
            &RobustnessOptions::for_scenario(scn, o.robust_runs, o.seed),
        )
    });
    out.robustness_seconds = t_rob.elapsed().as_secs_f64();
    out.file = tuned_file(scn, src, &spec, o);
    out.met_limit = true;
    out.objective_value = best.eval.obj;
    out.metrics.clone_from(&best.eval.metrics);
    out.spec = spec;
    out.evaluations = evaluations;
    out.feasible = res.cands.len();
    out.filter = filter;
    out.robustness = robustness;
    Ok(out)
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
            o.objective.key(),
            spec.law.name(),
            src.name,
            spec.u_max
                .map(|u| format!("|u| <= {u}"))
                .unwrap_or("no actuator limit".into())
        ),
        allow_infeasible_initial: false,
        initial: scn
            .initial
            .iter()
            .filter(|x| scn.feasible(x))
            .map(|x| x0_vec(scn, x))
            .collect(),
        controllers,
        // The rest as in the source: plant, disturbance, PPF, horizon, labels and the
        // deployed-loop tables.
        ..src.clone()
    }
}
