//! Falsification (`ppsmc falsify`): search for the worst case of the requirement
//! "always |e1| < rho" instead of sampling it, as S-TaLiRo and Breach do for Simulink
//! models, with the sliding-mode structure used to seed the search.
//!
//! The robustness of a run is min_t (rho - |e1|)/rho = 1 - J_peak (including the ratio
//! at which a run that left the envelope stopped); the search minimises it, i.e.
//! maximises J_peak, and among runs that leave the envelope (which stop there, so their
//! J_peak is 1 plus one step's overshoot) prefers the earliest exit: it maximises the
//! severity J_peak (kept) or 1 + (T - t_exit)/T (left), over:
//!
//! - the initial condition in a box (default |e1(0)| <= 0.9 rho0, |e2(0)| <= the largest
//!   |e2(0)| of the scenario's initial conditions, at least 0.3), and
//! - disturbances bounded by the scenario's d_max, in three families:
//!   - `multi_sine`: the sum of [`SINES`] sines whose amplitudes add up to d_max, with
//!     free frequencies (log-uniform in [0.5, 40] rad/s) and phases;
//!   - `bang_bang`: [`SEGMENTS`] piecewise-constant levels in [-d_max, d_max] (pushed to
//!     +-d_max by a steep map) of free durations in [0.02, 1] s;
//!   - `sliding_aligned`: d = +-d_max sgn(s(t)) on the run's own sliding variable (the
//!     disturbance that keeps |s| largest while s has a sign, which delays the reaching
//!     phase), found by a fixed-point iteration on the switching times from the best
//!     initial condition of the other families.
//!
//! The first two are searched by CMA-ES with BIPOP restarts (the `cmaes` crate) over the
//! unit cube of their parameters (values outside folded back), the two families in
//! parallel (rayon), each search sequential (a population evaluated in parallel would
//! race for the budget's last evaluations); the seed fixes every draw, so a run gives
//! the same report for a seed on any number of threads.
//! The same number of simulations is then spent on uniform Monte Carlo
//! ([`crate::montecarlo`]: x0 uniform in the box, a sine of amplitude d_max with uniform
//! frequency and phase on even runs, a seeded random signal bounded by d_max on odd
//! runs), so the two can be compared at equal budget.

mod family;

pub use family::Family;

use crate::analysis::Design;
use crate::lanes_batch::{Job, LANES, lane_run_in_box, simulate_jobs};
use crate::montecarlo::Sampler;
use crate::scenario::{ControllerDef, Scenario, ScenarioFile, SignalSpec};
use cmaes::DVector;
use cmaes::restart::{RestartOptions, RestartStrategy};
use ppsmc_sim::lanes::Isa;
use ppsmc_sim::prelude::*;
use rayon::prelude::*;
use serde::Serialize;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Sines of the multi-sine family.
pub const SINES: usize = 3;

/// Segments of the bang-bang family.
pub const SEGMENTS: usize = 12;

/// What `falsify` is asked.
#[derive(Debug, Clone, PartialEq)]
pub struct FalsifyOptions {
    /// The controller's key (default: the scenario's first controller).
    pub controller: Option<String>,
    /// Simulations for the search, at most (and exactly as many for Monte Carlo).
    pub budget: usize,
    /// The seed of every draw.
    pub seed: u64,
    /// The box of e1(0) (default +-0.9 rho0).
    pub e1: Option<[f64; 2]>,
    /// The box of e2(0) (second order; default +- max(0.3, max |e2(0)|)).
    pub e2: Option<[f64; 2]>,
}

impl Default for FalsifyOptions {
    fn default() -> Self {
        Self {
            controller: None,
            budget: 2000,
            seed: 1,
            e1: None,
            e2: None,
        }
    }
}

/// One simulated case.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Case {
    /// The family that produced it (`uniform` for Monte Carlo).
    pub family: Family,
    /// The initial condition (one value for a first-order plant).
    pub x0: Vec<f64>,
    /// The disturbance as a scenario file writes it.
    pub disturbance: SignalSpec,
    /// J_peak = max |e1|/rho (with the ratio at an exit).
    pub j_peak: f64,
    /// The robustness 1 - J_peak (negative: the requirement is violated).
    pub robustness: f64,
    /// Whether the run left the envelope (J_peak >= 1).
    pub left_envelope: bool,
    /// Peak |u| applied.
    pub peak_u: f64,
    /// When the run left the envelope, s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exit_t: Option<f64>,
    /// What the search maximises: J_peak for a run that keeps the envelope, and
    /// 1 + (T - t_exit)/T for one that leaves it (the run stops at the exit, so J_peak
    /// past 1 only measures one step's overshoot; an earlier exit ranks worse).
    pub severity: f64,
    /// The plant parameters of the case (`[uncertainty] params`; empty without).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub params: Vec<(String, f64)>,
    /// The controller period of the case (`[uncertainty] ts`), s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ts: Option<f64>,
}

/// Where a case starts: the initial condition and the point of the uncertainty box.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Start {
    /// The initial state.
    pub x0: State,
    /// Plant parameters (empty without `[uncertainty] params`).
    pub params: Vec<(String, f64)>,
    /// Controller period in steps of dt (`None`: the scenario's).
    pub hold: Option<usize>,
}

impl Start {
    /// The start of `case`.
    fn of(case: &Case, dt: f64) -> Self {
        Self {
            x0: [
                case.x0.first().copied().unwrap_or(0.0),
                case.x0.get(1).copied().unwrap_or(0.0),
            ],
            params: case.params.clone(),
            hold: case.ts.map(|t| ((t / dt).round() as usize).max(1)),
        }
    }
}

/// Uniform Monte Carlo at the same budget.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MonteCarlo {
    /// Runs.
    pub runs: usize,
    /// Runs that left the envelope.
    pub exits: usize,
    /// The worst run.
    pub worst: Case,
}

/// The result of a falsification.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FalsifyReport {
    /// The scenario's name.
    pub scenario: String,
    /// The controller's key.
    pub controller: String,
    /// Simulations of the search.
    pub budget: usize,
    /// The seed.
    pub seed: u64,
    /// The box of e1(0).
    pub e1_box: [f64; 2],
    /// The box of e2(0).
    pub e2_box: [f64; 2],
    /// d_max.
    pub d_max: f64,
    /// The worst case found.
    pub worst: Case,
    /// The best case of each family.
    pub families: Vec<Case>,
    /// Simulations of the search, as counted.
    pub evaluations: usize,
    /// Monte Carlo at the same budget.
    pub monte_carlo: MonteCarlo,
    /// The integration step (the unit of the box's periods).
    pub dt: f64,
    /// The uncertainty box searched (and sampled) with the rest.
    #[serde(skip_serializing_if = "crate::scenario::uncertainty::Uncertainty::is_empty")]
    pub uncertainty: crate::scenario::uncertainty::Uncertainty,
}

/// What can go wrong.
#[derive(Debug, thiserror::Error)]
pub enum FalsifyError {
    /// No such controller.
    #[error("no controller `{0}` in the scenario")]
    NoController(String),
    /// The budget is too small.
    #[error("budget must be at least 20 simulations (got {0})")]
    Budget(usize),
    /// `PPSMC_ISA` is not a path this CPU runs (an input error).
    #[error("choosing the instruction set")]
    Isa(#[source] crate::scenario::ScenarioError),
    /// A controller could not be built.
    #[error("building controller `{key}`: {reason}")]
    Controller {
        /// The controller's key.
        key: String,
        /// Why.
        reason: String,
    },
}

impl From<FalsifyError> for crate::Error {
    fn from(e: FalsifyError) -> Self {
        match e {
            // An input error naming the variable (as `ppsmc sweep` reports it).
            FalsifyError::Isa(e) => e.into(),
            e => crate::Error::Failed(e.to_string()),
        }
    }
}

/// The problem: a scenario, a controller, a box.
struct Problem<'a> {
    scn: &'a Scenario,
    def: &'a ControllerDef,
    e1: [f64; 2],
    e2: [f64; 2],
    second: bool,
    eps: f64,
    /// The instruction-set path of the Monte Carlo's lanes.
    isa: Isa,
}

impl Problem<'_> {
    fn x0(&self, u: &[f64]) -> State {
        let at = |b: [f64; 2], v: f64| b[0] + (b[1] - b[0]) * fold(v);
        let e1 = at(self.e1, u.first().copied().unwrap_or(0.5));
        let e2 = if self.second {
            at(self.e2, u.get(1).copied().unwrap_or(0.5))
        } else {
            0.0
        };
        [e1, e2]
    }
    fn x0_vec(&self, x0: State) -> Vec<f64> {
        if self.second {
            vec![x0[0], x0[1]]
        } else {
            vec![x0[0]]
        }
    }
    /// Dimensions of the uncertainty box in the search vector.
    fn box_dims(&self) -> usize {
        let u = &self.scn.uncertainty;
        u.params.len() + usize::from(u.hold.is_some())
    }
    /// The start at unit values `x` (initial condition) and `b` (box).
    fn start(&self, x: &[f64], b: &[f64]) -> Start {
        let mut it = b.iter().map(|v| fold(*v).min(1.0 - 1e-12));
        let (params, hold) = self.scn.uncertainty.draw(|| it.next().unwrap_or(0.5));
        Start {
            x0: self.x0(x),
            params,
            hold,
        }
    }
    /// Simulates `law` from `st` on the plant and period of the box point.
    fn simulate<R: Recorder>(&self, st: &Start, signal: &Signal, rec: &mut R) -> Stop {
        let Ok(law) = self.scn.law(&self.def.spec, st.x0) else {
            return Stop::NonFinite { t: 0.0 };
        };
        self.scn
            .simulate_in_box((&st.params, st.hold), &law, signal, st.x0, rec)
    }
    /// Simulates one case; with `trace`, also its trace.
    fn run(&self, family: Family, st: &Start, spec: SignalSpec, trace: Option<&mut Trace>) -> Case {
        let signal = family::signal_of(&spec, self.scn.sim.t_end);
        let mut acc = MetricsAcc::new(self.eps);
        let stop = match trace {
            Some(t) => self.simulate(st, &signal, &mut (&mut acc, t)),
            None => self.simulate(st, &signal, &mut acc),
        };
        self.case(family, st, spec, &acc.finish(), stop)
    }
    /// The case of a run from `st` under `spec` that gave metrics `m` and `stop`.
    fn case(&self, family: Family, st: &Start, spec: SignalSpec, m: &Metrics, stop: Stop) -> Case {
        let (ratio, exit_t) = match stop {
            Stop::EnvelopeLeft { ratio, t } => (ratio, Some(t)),
            _ => (0.0, None),
        };
        let j = m.j_peak.max(ratio);
        let t_end = self.scn.sim.t_end;
        let severity = match exit_t {
            Some(t) => 1.0 + (t_end - t).max(0.0) / t_end,
            None => j,
        };
        Case {
            family,
            x0: self.x0_vec(st.x0),
            disturbance: spec,
            j_peak: j,
            robustness: 1.0 - j,
            left_envelope: j >= 1.0,
            peak_u: m.peak_u,
            exit_t,
            severity,
            params: st.params.clone(),
            ts: st.hold.map(|h| h as f64 * self.scn.sim.dt),
        }
    }
    /// The cases of `runs` (a start and a disturbance each) of `family`, in order: the
    /// runs that can share SIMD lanes stepped in lanes on `self.isa`
    /// ([`crate::lanes_batch`]; the same bits as [`Problem::run`]), the others as
    /// [`Problem::run`].
    fn run_all(&self, family: Family, runs: Vec<(Start, SignalSpec)>) -> Vec<Case> {
        let t_end = self.scn.sim.t_end;
        let jobs: Vec<Job> = runs
            .iter()
            .map(|(st, spec)| Job {
                lane: self.scn.law(&self.def.spec, st.x0).ok().and_then(|law| {
                    let signal = family::signal_of(spec, t_end);
                    lane_run_in_box(self.scn, &law, &signal, st.x0)
                }),
                cfg: self.scn.sim,
                eps: self.eps,
                rho_inf: self.scn.ppf.rho_inf(),
            })
            .collect();
        simulate_jobs(
            &jobs,
            self.isa,
            false,
            |i, o| {
                let (st, spec) = &runs[i];
                self.case(family, st, spec.clone(), &o.metrics, o.stop)
            },
            |i| {
                let (st, spec) = &runs[i];
                self.run(family, st, spec.clone(), None)
            },
        )
    }
}

/// Folds a real number into [0, 1] (reflection), so CMA-ES may step outside the cube.
pub(crate) fn fold(v: f64) -> f64 {
    if !v.is_finite() {
        return 0.5;
    }
    let r = v.rem_euclid(2.0);
    if r > 1.0 { 2.0 - r } else { r }
}

/// The default box of e1(0) and e2(0).
fn default_box(scn: &Scenario) -> ([f64; 2], [f64; 2]) {
    let m = 0.9 * scn.ppf.rho0();
    let e2 = scn.initial.iter().fold(0.3_f64, |a, x| a.max(x[1].abs()));
    ([-m, m], [-e2, e2])
}

/// Runs the falsification of `opts` on `scn`; `progress(done, total)` is called after
/// each simulation (search and Monte Carlo: total = 2 budget). The Monte Carlo's runs
/// that can share SIMD lanes are stepped in lanes on the path `PPSMC_ISA` names, or the
/// widest this CPU runs ([`falsify_on`]).
pub fn falsify(
    scn: &Scenario,
    opts: &FalsifyOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<FalsifyReport, FalsifyError> {
    let isa = Isa::from_env().map_err(|e| {
        FalsifyError::Isa(crate::scenario::ScenarioError {
            source_name: "PPSMC_ISA".into(),
            key: None,
            line: None,
            message: e.to_string(),
        })
    })?;
    falsify_on(scn, opts, progress, isa)
}

/// [`falsify`] with the Monte Carlo's lanes on instruction-set path `isa`
/// ([`Isa::Scalar`]: the scalar loop; every path gives the same report, bit for bit).
pub fn falsify_on(
    scn: &Scenario,
    opts: &FalsifyOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
    isa: Isa,
) -> Result<FalsifyReport, FalsifyError> {
    if opts.budget < 20 {
        return Err(FalsifyError::Budget(opts.budget));
    }
    let def = match &opts.controller {
        Some(k) => scn
            .controllers
            .iter()
            .find(|d| &d.key == k)
            .ok_or_else(|| FalsifyError::NoController(k.clone()))?,
        None => scn
            .controllers
            .first()
            .ok_or_else(|| FalsifyError::NoController(String::new()))?,
    };
    let (b1, b2) = default_box(scn);
    let second = scn.order() == Order::Second;
    let x_mid = [0.0, 0.0];
    let eps = Design::new(scn, def, x_mid)
        .map_err(|e| FalsifyError::Controller {
            key: def.key.clone(),
            reason: e.to_string(),
        })?
        .cfg()
        .eps;
    let pb = Problem {
        scn,
        def,
        e1: opts.e1.unwrap_or(b1),
        e2: if second {
            opts.e2.unwrap_or(b2)
        } else {
            [0.0, 0.0]
        },
        second,
        eps,
        isa,
    };
    let total = 2 * opts.budget;
    let done = AtomicUsize::new(0);
    let tick = || progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
    // 35 % for each CMA family, 10 % for the sliding-aligned family, the rest (20 %)
    // to refine the best CMA point locally.
    let aligned_budget = (opts.budget / 10).max(4);
    let family_budget = opts.budget * 35 / 100;
    let refine_budget = opts.budget - aligned_budget - 2 * family_budget;
    // The two families in parallel, each search sequential: its budget cap then cuts
    // the same evaluations every time (a parallel population would race for the cap),
    // so the result is the same for a seed on any number of threads.
    let mut searched: Vec<_> = [Family::MultiSine, Family::BangBang]
        .into_par_iter()
        .enumerate()
        .map(|(i, fam)| {
            let seed = opts.seed.wrapping_add(i as u64);
            (fam, cma(&pb, fam, family_budget, seed, &tick))
        })
        .collect();
    if let Some(k) = (0..searched.len()).max_by(|&a, &b| {
        searched[a]
            .1
            .0
            .severity
            .total_cmp(&searched[b].1.0.severity)
    }) {
        let (fam, best) = searched[k].clone();
        let seed = opts.seed.wrapping_add(7);
        searched[k].1 = refine(&pb, fam, best, refine_budget, seed, &tick);
    }
    let mut families: Vec<Case> = searched.into_iter().map(|(_, (c, _))| c).collect();
    let seed_case = families
        .iter()
        .max_by(|a, b| a.severity.total_cmp(&b.severity))
        .cloned()
        .unwrap_or_else(|| {
            pb.run(
                Family::MultiSine,
                &pb.start(&[0.5, 0.5], &[0.5; 8]),
                SignalSpec::None,
                None,
            )
        });
    families.push(family::aligned(&pb, &seed_case, aligned_budget, &tick));
    let evaluations = done.load(Ordering::Relaxed);
    let worst = families
        .iter()
        .max_by(|a, b| a.severity.total_cmp(&b.severity))
        .cloned()
        .unwrap_or(seed_case);
    let monte_carlo = monte_carlo(&pb, opts.budget, opts.seed, &tick);
    Ok(FalsifyReport {
        scenario: scn.name.clone(),
        controller: def.key.clone(),
        budget: opts.budget,
        seed: opts.seed,
        e1_box: pb.e1,
        e2_box: pb.e2,
        d_max: scn.d_max,
        worst,
        families,
        evaluations,
        monte_carlo,
        uncertainty: scn.uncertainty.clone(),
        dt: scn.sim.dt,
    })
}

/// The objective of family `fam` on the unit cube (-J_peak), counting simulations in
/// `evals` and telling the search nothing is better once `budget` is spent.
fn objective<'a>(
    pb: &'a Problem<'_>,
    fam: Family,
    budget: usize,
    evals: &'a AtomicUsize,
    tick: &'a (dyn Fn() + Sync),
) -> impl Fn(&DVector<f64>) -> f64 + Sync + 'a {
    let nb = pb.box_dims();
    move |u: &DVector<f64>| {
        let u: Vec<f64> = u.iter().copied().collect();
        let (x, rest) = u.split_at(2);
        let (b, d) = rest.split_at(nb.min(rest.len()));
        // The budget is a hard cap: past it the search is told nothing is better.
        if evals.fetch_add(1, Ordering::Relaxed) + 1 >= budget {
            return 0.0;
        }
        let spec = fam.spec(d, pb.scn.d_max, pb.scn.sim.t_end);
        tick();
        -pb.run(fam, &pb.start(x, b), spec, None).severity
    }
}

/// The case at unit point `u` of family `fam`.
fn case_at(pb: &Problem<'_>, fam: Family, u: &[f64]) -> Case {
    let (x, rest) = u.split_at(2.min(u.len()));
    let (b, d) = rest.split_at(pb.box_dims().min(rest.len()));
    pb.run(
        fam,
        &pb.start(x, b),
        fam.spec(d, pb.scn.d_max, pb.scn.sim.t_end),
        None,
    )
}

/// Local refinement: CMA-ES started at the best point `u` of family `fam` with a small
/// step (halved at each restart), `budget` simulations; the best case found (never
/// worse than `best`).
fn refine(
    pb: &Problem<'_>,
    fam: Family,
    best: (Case, Vec<f64>),
    budget: usize,
    seed: u64,
    tick: &(dyn Fn() + Sync),
) -> (Case, Vec<f64>) {
    let (mut case, mut u) = best;
    // Worst cases of a box constraint sit at its corners often: try the corners of the
    // initial-condition box with the best disturbance first.
    let corners: &[[f64; 2]] = if pb.second {
        &[[0.0, 0.0], [0.0, 1.0], [1.0, 0.0], [1.0, 1.0]]
    } else {
        &[[0.0, 0.5], [1.0, 0.5]]
    };
    let mut spent = 0;
    for c in corners {
        if spent + 8 >= budget {
            break;
        }
        let mut v = u.clone();
        if let Some(x) = v.get_mut(..2) {
            x.copy_from_slice(c);
        }
        let k = case_at(pb, fam, &v);
        tick();
        spent += 1;
        if k.severity > case.severity {
            (case, u) = (k, v);
        }
    }
    let mut sigma = 0.05;
    for round in 0..4 {
        if budget.saturating_sub(spent) < 8 {
            break;
        }
        let evals = AtomicUsize::new(0);
        let share = budget - spent;
        let f = objective(pb, fam, share, &evals, tick);
        let found = cmaes::CMAESOptions::new(u.clone(), sigma)
            .max_function_evals(share)
            .seed(seed.wrapping_add(round))
            .build(f)
            .ok()
            .and_then(|mut c| c.run().overall_best)
            .map(|b| (b.value, b.point.iter().copied().collect::<Vec<f64>>()));
        spent += evals.load(Ordering::Relaxed).min(share);
        if let Some((v, p)) = found
            && -v > case.severity
        {
            tick();
            case = case_at(pb, fam, &p);
            u = p;
        }
        sigma *= 0.5;
    }
    (case, u)
}

/// CMA-ES with BIPOP restarts on one family, `budget` simulations: the best case and
/// its unit point.
fn cma(
    pb: &Problem<'_>,
    fam: Family,
    budget: usize,
    seed: u64,
    tick: &(dyn Fn() + Sync),
) -> (Case, Vec<f64>) {
    let dim = 2 + pb.box_dims() + fam.dims();
    let evals = AtomicUsize::new(0);
    let objective = objective(pb, fam, budget, &evals, tick);
    let restarter = RestartOptions::new(dim, 0.0..=1.0, RestartStrategy::BIPOP(Default::default()))
        .max_function_evals(budget)
        .max_function_evals_per_run(budget)
        .seed(seed)
        .build();
    let best = restarter
        .ok()
        .and_then(|r| r.run(|| &objective).best)
        .map(|b| b.point.iter().copied().collect::<Vec<f64>>());
    let u = best.unwrap_or_else(|| vec![0.5; dim]);
    tick();
    (case_at(pb, fam, &u), u)
}

/// Uniform Monte Carlo with `runs` simulations (in lane batches: [`Problem::run_all`]).
fn monte_carlo(pb: &Problem<'_>, runs: usize, seed: u64, tick: &(dyn Fn() + Sync)) -> MonteCarlo {
    let sampler = Sampler::new(seed);
    let d_max = pb.scn.d_max;
    let draw = |r: u64| {
        let mut d = sampler.run(r);
        let x0 = [
            d.uniform(pb.e1),
            if pb.second { d.uniform(pb.e2) } else { 0.0 },
        ];
        let spec = if r % 2 == 0 {
            let om = d.uniform([0.5, 40.0]);
            let ph = d.uniform([0.0, std::f64::consts::TAU]);
            SignalSpec::Sine {
                amplitude: d_max,
                omega: om,
                phase: ph,
            }
        } else {
            SignalSpec::Random {
                bound: d_max,
                tau: d.uniform([0.05, 0.5]),
                seed: d.bits(),
            }
        };
        // The uncertainty box, drawn after the rest.
        let (params, hold) = pb.scn.uncertainty.draw(|| d.unit());
        (Start { x0, params, hold }, spec)
    };
    let idx: Vec<u64> = (0..runs as u64).collect();
    let cases: Vec<Case> = idx
        .par_chunks(LANES)
        .flat_map_iter(|chunk| {
            let cases = pb.run_all(Family::Uniform, chunk.iter().map(|&r| draw(r)).collect());
            for _ in &cases {
                tick();
            }
            cases
        })
        .collect();
    let exits = cases.iter().filter(|c| c.left_envelope).count();
    let worst = cases
        .into_iter()
        .reduce(|a, b| if b.severity > a.severity { b } else { a })
        .unwrap_or_else(|| {
            let st = pb.start(&[0.5, 0.5], &[0.5; 8]);
            pb.run(Family::Uniform, &st, SignalSpec::None, None)
        });
    MonteCarlo { runs, exits, worst }
}

/// The worst case's trace.
pub fn trace_of(scn: &Scenario, report: &FalsifyReport) -> Trace {
    let def = scn.controllers.iter().find(|d| d.key == report.controller);
    let mut trace = Trace::default();
    if let Some(def) = def {
        let pb = Problem {
            scn,
            def,
            e1: report.e1_box,
            e2: report.e2_box,
            second: scn.order() == Order::Second,
            eps: 0.0,
            isa: Isa::Scalar,
        };
        pb.run(
            report.worst.family,
            &Start::of(&report.worst, scn.sim.dt),
            report.worst.disturbance.clone(),
            Some(&mut trace),
        );
    }
    trace
}

/// The scenario file that reproduces the worst case with `ppsmc run`: `file` with the
/// worst initial condition, disturbance and only the falsified controller.
pub fn reproducing_file(file: &ScenarioFile, report: &FalsifyReport) -> ScenarioFile {
    let mut f = file.clone();
    f.name = format!("{}-worst", file.name);
    f.description = format!(
        "Worst case found by `ppsmc falsify` (seed {}, budget {}): J_peak = {}, family {}",
        report.seed,
        report.budget,
        report.worst.j_peak,
        report.worst.family.name()
    );
    f.initial = vec![report.worst.x0.clone()];
    f.disturbance = report.worst.disturbance.clone();
    // The worst point of the uncertainty box becomes the plant (and period) of the file;
    // the controller keeps its model (the plant as written when there was no [model]).
    if !report.worst.params.is_empty() && f.model.is_none() {
        f.model = Some(file.plant.clone());
    }
    if let crate::scenario::PlantSpec::FirstOrder { params, .. }
    | crate::scenario::PlantSpec::SecondOrder { params, .. } = &mut f.plant
    {
        for (n, v) in &report.worst.params {
            if let Some(slot) = params.get_mut(n) {
                *slot = *v;
            }
        }
    }
    if let Some(ts) = report.worst.ts {
        let mut c = f.control.unwrap_or_default();
        c.ts = Some(ts);
        f.control = Some(c);
    }
    if !report.worst.params.is_empty() || report.worst.ts.is_some() {
        f.uncertainty = None;
    }
    f.controllers.retain(|k, _| *k == report.controller);
    f
}

#[cfg(test)]
mod tests;
