//! `ppsmc bench [--json]`: how fast the paper's second-order scenario runs on this
//! machine, for each second-order law, with Euler and RK4.
//!
//! What is timed is the path every command takes: the built-in scenario
//! `paper-second-order` (oscillator wn = 2, zeta = 0.15, e(0) = [2, -0.3], PPF
//! (2.5, 0.35, 1.4), k0 = 0.8, k1 = 1.6, gamma = 0.7, eps0 = 0.3, eps = 0.01, Gaussian
//! Lambda = 0.9, c = 0.8, smoothed sign delta = 0.01, u_max = 6.097,
//! d = 0.25 sin(10 t), T = 10 s, dt = 1e-3: 10^4 steps), with a third controller, the
//! barrier law with the same gains, and `Scenario::run_into` with the online metrics and
//! no trace, as `ppsmc sweep` runs it (the law is built and validated in each run).
//!
//! - One thread: batches of runs timed back to back; ns per step = batch time / (runs x
//!   steps); runs per second = 1 / time per run.
//! - All threads: a batch of independent runs spread over rayon's pool; the figures are
//!   throughput (wall time of the batch / runs), so ns per step is wall time per step
//!   of all the runs together.
//!
//! - Lanes: the same runs stepped 4 or 8 at a time by `ppsmc_sim::lanes` (as `ppsmc
//!   sweep` steps them) on the instruction set `PPSMC_ISA` names or the widest this CPU
//!   runs, and 16 at a time on AVX-512F for Euler (`simulate_wide_avx512`; measured
//!   here, not used by sweeps: see `ppsmc_engine::lanes_batch::LANES`); ns per step is
//!   per run (batch time / (lanes x steps)).
//!
//! Every figure is the median over repeats. `--json` prints
//! `{"cases": [{"name", "law", "threads", "lanes", "isa", "ns_per_step", "runs_per_s"}]}`.

use std::hint::black_box;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use ppsmc_sim::lanes::dispatch::one_run_isa;
use ppsmc_sim::lanes::{
    Batch, Isa, LaneMetrics, LaneRun, LaneSignal, simulate_lanes_into, simulate_wide_avx512,
};
use ppsmc_sim::prelude::*;
use rayon::prelude::*;
use serde::Serialize;

use crate::scenario::{self, ControllerDef};

/// One measured case.
#[derive(Debug, Clone, Serialize)]
struct Case {
    /// `paper_second_order/<integrator>`.
    name: String,
    /// The law's scenario-file name.
    law: &'static str,
    /// Threads used.
    threads: usize,
    /// Runs stepped together per thread: 1 for the scalar loop, 4, 8 or 16 for the lanes.
    lanes: usize,
    /// The instruction-set path: `scalar`, or the lanes' (`sse2`, `avx2`, `avx512`).
    isa: &'static str,
    /// Median nanoseconds per simulation step (plant + controller + integrator +
    /// online metrics).
    ns_per_step: f64,
    /// Median runs per second.
    runs_per_s: f64,
}

#[derive(Serialize)]
struct Report {
    cases: Vec<Case>,
}

/// The barrier law with the paper's gains, added to the built-in scenario's two.
const BARRIER: &str = r#"
[controllers.ppf_barrier]
label = "PPF barrier (paper gains)"
law = "ppf_barrier"
c = 0.8
u_max = 6.097
sign = { kind = "smooth", delta = 0.01 }
gain = { k0 = 0.8, k1 = 1.6, gamma = 0.7, eps0 = 0.3, eps = 0.01, inner = { kind = "gaussian", lambda = 0.9 } }
"#;

/// The built-in paper scenario with the barrier controller and `integrator`.
fn paper_scenario(integrator: Integrator) -> Result<scenario::Scenario> {
    let (_, text) = scenario::BUILTIN
        .iter()
        .find(|(n, _)| *n == "paper-second-order")
        .context("the built-in scenario paper-second-order is missing")?;
    let text = format!("{text}{BARRIER}");
    let mut sc = scenario::Scenario::from_text(&text, "paper-second-order (bench)")
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    sc.sim.integrator = integrator;
    Ok(sc)
}

/// One controller of the scenario, ready to run.
struct Bench<'a> {
    sc: &'a scenario::Scenario,
    def: &'a ControllerDef,
    x0: State,
}

impl Bench<'_> {
    /// One run with the online metrics; returns J_u so that nothing is optimised away.
    #[inline]
    fn run(&self) -> (Stop, f64) {
        let mut acc = MetricsAcc::new(self.def.spec.gain.eps);
        // `measure` builds the law once before timing, so this cannot fail; if it did,
        // the run would count as not completed.
        let stop = self
            .sc
            .run_into(black_box(self.def), black_box(self.x0), &mut acc)
            .unwrap_or(Stop::NonFinite { t: 0.0 });
        (stop, acc.finish().j_u)
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    match n {
        0 => f64::NAN,
        _ if n % 2 == 1 => v[n / 2],
        _ => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// Repeats of each measurement, and the time one repeat should last. Short repeats and
/// a median over many of them keep the figure close to the machine's speed when other
/// processes share the cores (most repeats then fit in one scheduler time slice).
const REPEATS: usize = 51;
const TARGET: Duration = Duration::from_millis(2);

/// How much to measure: the defaults, or `--quick`.
#[derive(Debug, Clone, Copy)]
struct Effort {
    repeats: usize,
    target: Duration,
}

impl Effort {
    fn new(quick: bool) -> Self {
        if quick {
            Self {
                repeats: 5,
                target: Duration::ZERO,
            }
        } else {
            Self {
                repeats: REPEATS,
                target: TARGET,
            }
        }
    }
}

/// Seconds per call of `run`: median over repeats of `batch` calls on this thread.
fn one_thread(run: &(dyn Fn() -> f64 + Sync), batch: usize, repeats: usize) -> f64 {
    let per_run: Vec<f64> = (0..repeats)
        .map(|_| {
            let t0 = Instant::now();
            for _ in 0..batch {
                black_box(run());
            }
            t0.elapsed().as_secs_f64() / batch as f64
        })
        .collect();
    median(per_run)
}

/// Wall seconds per call of `run`: median over repeats of `batch` calls spread over
/// the pool.
fn all_threads(run: &(dyn Fn() -> f64 + Sync), batch: usize, repeats: usize) -> f64 {
    let per_run: Vec<f64> = (0..repeats)
        .map(|_| {
            let t0 = Instant::now();
            let s: f64 = (0..batch).into_par_iter().map(|_| run()).sum();
            black_box(s);
            t0.elapsed().as_secs_f64() / batch as f64
        })
        .collect();
    median(per_run)
}

/// The runs of `Bench` stepped `N` at a time in lanes on `isa`, with the online metrics
/// per lane (`LaneMetrics`, as sweeps record them); returns the sum of J_u.
fn lane_batch<const N: usize>(b: &Bench, isa: Isa) -> f64 {
    lanes_with(b, |batch: &Batch<N>, rec: &mut LaneMetrics<N>| {
        Some(simulate_lanes_into(isa, batch, rec))
    })
}

/// [`lane_batch`] for 16 lanes on AVX-512F (Euler only: `simulate_wide_avx512`); NaN
/// where it cannot run.
fn wide_batch(b: &Bench) -> f64 {
    lanes_with(b, |batch: &Batch<16>, rec: &mut LaneMetrics<16>| {
        simulate_wide_avx512(batch, rec)
    })
}

/// N copies of the run of `Bench` in one batch through `sim`; the sum of J_u (NaN
/// where the batch cannot be formed or run).
fn lanes_with<const N: usize, S>(b: &Bench, sim: S) -> f64
where
    S: Fn(&Batch<N>, &mut LaneMetrics<N>) -> Option<[Stop; N]>,
{
    let scenario::BuiltPlant::Oscillator(plant) = &b.sc.plant else {
        return f64::NAN;
    };
    let (Some(signal), Ok(law)) = (
        LaneSignal::of(&b.sc.disturbance),
        b.sc.law(&black_box(b.def).spec, black_box(b.x0)),
    ) else {
        return f64::NAN;
    };
    let run = LaneRun {
        plant: *plant,
        law,
        signal,
        x0: b.x0,
    };
    let Some(batch) = Batch::<N>::new(&[run; N], &b.sc.sim) else {
        return f64::NAN;
    };
    let mut rec = LaneMetrics::<N>::new([b.def.spec.gain.eps; N]);
    if sim(&batch, &mut rec).is_none() {
        return f64::NAN;
    }
    rec.finish().into_iter().map(|m| m.j_u).sum()
}

/// Whether the 16-lane case runs: on AVX-512F, for Euler (the one loop
/// `simulate_wide_avx512` has), in optimised builds (an unoptimised 16-lane loop's
/// frame overflows a thread's stack).
fn wide(b: &Bench, isa: Isa) -> bool {
    isa == Isa::Avx512 && b.sc.sim.integrator == Integrator::Euler && !cfg!(debug_assertions)
}

/// The one-run loop's path: `scalar` (baseline x86-64) or `scalar-avx2` (the same loop
/// compiled for AVX2, [`one_run_isa`]).
fn one_run_label() -> &'static str {
    match one_run_isa() {
        Isa::Avx2 | Isa::Avx512 => "scalar-avx2",
        Isa::Scalar | Isa::Sse2 => "scalar",
    }
}

/// The cases of one law: the scalar loop and the lanes (4 and 8), one thread and all.
fn law_cases(b: &Bench, name: &str, batch: usize, effort: Effort, isa: Isa) -> Vec<Case> {
    let threads = rayon::current_num_threads().max(1);
    let steps = b.sc.sim.steps() as f64;
    let law = b.def.spec.law.name();
    let scalar = || b.run().1;
    let l4 = || lane_batch::<4>(b, isa);
    let l8 = || lane_batch::<8>(b, isa);
    let l16 = || wide_batch(b);
    let mut variants: Vec<(usize, &'static str, &(dyn Fn() -> f64 + Sync))> = vec![
        (1, one_run_label(), &scalar),
        (4, isa.name(), &l4),
        (8, isa.name(), &l8),
    ];
    if wide(b, isa) {
        variants.push((16, isa.name(), &l16));
    }
    let mut cases = Vec::new();
    for (lanes, isa_name, f) in variants {
        let calls = batch.div_ceil(lanes);
        // `--quick` (a layout check, also in debug builds): one repeat of the lanes.
        let (repeats, spread) = match (lanes, effort.target.is_zero()) {
            (1, _) | (_, false) => (effort.repeats, (2 * calls * threads).max(4 * threads)),
            _ => (1, threads),
        };
        let s1 = one_thread(f, calls, repeats) / lanes as f64;
        let sn = all_threads(f, spread, repeats) / lanes as f64;
        for (t, s) in [(1, s1), (threads, sn)] {
            cases.push(Case {
                name: name.to_string(),
                law,
                threads: t,
                lanes,
                isa: isa_name,
                ns_per_step: s * 1e9 / steps,
                runs_per_s: 1.0 / s,
            });
        }
    }
    cases
}

fn measure(effort: Effort) -> Result<Vec<Case>> {
    let isa = match Isa::from_env()? {
        // `scalar` forces the lanes off in sweeps; the bench's lane cases then use the
        // baseline lanes.
        Isa::Scalar => Isa::Sse2,
        i => i,
    };
    let mut cases = Vec::new();
    for integrator in [Integrator::Euler, Integrator::Rk4] {
        let scen = paper_scenario(integrator)?;
        let x0 = *scen
            .initial
            .first()
            .context("the paper scenario has no initial state")?;
        for def in &scen.controllers {
            let law = def.spec.law.name();
            // Check the law builds and the run completes, warm up, and size the batches.
            scen.law(&def.spec, x0)
                .map_err(|e| anyhow::anyhow!("controllers.{}: {e}", def.key))?;
            let sc = Bench { sc: &scen, def, x0 };
            let t0 = Instant::now();
            let (stop, _) = sc.run();
            if !stop.completed() {
                bail!(
                    "{law} with {}: the paper run did not complete: {}",
                    integrator.name(),
                    stop.describe()
                );
            }
            for _ in 0..3 {
                black_box(sc.run());
            }
            // The lanes give the scalar loop's bits (here: J_u of every lane).
            let j = sc.run().1;
            let (j4, j8) = (lane_batch::<4>(&sc, isa), lane_batch::<8>(&sc, isa));
            let sum = |n: usize| (0..n).map(|_| j).sum::<f64>();
            let j16_ok = !wide(&sc, isa) || wide_batch(&sc).to_bits() == sum(16).to_bits();
            if j4.to_bits() != sum(4).to_bits() || j8.to_bits() != sum(8).to_bits() || !j16_ok {
                bail!(
                    "{law} with {}: the lanes ({}) disagree with the scalar loop",
                    integrator.name(),
                    isa.name()
                );
            }
            let first = t0.elapsed().as_secs_f64() / 4.0;
            let batch = ((effort.target.as_secs_f64() / first.max(1e-7)) as usize).clamp(1, 10_000);
            let name = format!("paper_second_order/{}", integrator.name());
            cases.extend(law_cases(&sc, &name, batch, effort, isa));
        }
    }
    Ok(cases)
}

/// `ppsmc bench [--json] [--quick]`.
pub fn run(json: bool, quick: bool) -> Result<()> {
    let effort = Effort::new(quick);
    let cases = measure(effort)?;
    if json {
        let s = serde_json::to_string_pretty(&Report { cases }).context("serialising")?;
        println!("{s}");
        return Ok(());
    }
    println!(
        "paper second-order scenario (10 s, dt = 1e-3, 10^4 steps, online metrics); medians of {} repeats",
        effort.repeats
    );
    println!(
        "{:<26} {:<16} {:>7} {:>5} {:>6} {:>12} {:>12} {:>12}",
        "case", "law", "threads", "lanes", "isa", "ns/step", "ms/run", "runs/s"
    );
    for c in &cases {
        println!(
            "{:<26} {:<16} {:>7} {:>5} {:>6} {:>12.1} {:>12.3} {:>12.0}",
            c.name,
            c.law,
            c.threads,
            c.lanes,
            c.isa,
            c.ns_per_step,
            1e3 / c.runs_per_s,
            c.runs_per_s
        );
    }
    Ok(())
}
