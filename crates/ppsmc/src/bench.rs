//! `ppsmc bench [--json]`: how fast the paper's second-order scenario runs on this
//! machine, for each second-order law, with Euler and RK4.
//!
//! The scenario is the paper's (oscillator wn = 2, zeta = 0.15, e(0) = [2, -0.3], PPF
//! (2.5, 0.35, 1.4), k0 = 0.8, k1 = 1.6, gamma = 0.7, eps0 = 0.3, eps = 0.01, Gaussian
//! Lambda = 0.9, c = 0.8, smoothed sign delta = 0.01, u_max = 6.097,
//! d = 0.25 sin(10 t), T = 10 s, dt = 1e-3: 10^4 steps). Each run is what a sweep does:
//! `simulate_into` with the online metrics, no trace.
//!
//! - One thread: batches of runs timed back to back; ns per step = batch time / (runs x
//!   steps); runs per second = 1 / time per run.
//! - All threads: a batch of independent runs spread over rayon's pool; the figures are
//!   throughput (wall time of the batch / runs), so ns per step is wall time per step
//!   of all the runs together.
//!
//! Every figure is the median over repeats. `--json` prints
//! `{"cases": [{"name", "law", "threads", "ns_per_step", "runs_per_s"}]}`.

use std::hint::black_box;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::*;
use rayon::prelude::*;
use serde::Serialize;

/// One measured case.
#[derive(Debug, Clone, Serialize)]
struct Case {
    /// `paper_second_order/<integrator>`.
    name: String,
    /// The law's scenario-file name.
    law: &'static str,
    /// Threads used.
    threads: usize,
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

const LAWS: [LawKind; 3] = [
    LawKind::Baseline,
    LawKind::SecondOrderPpf,
    LawKind::BarrierPpf,
];

/// The paper's second-order law of `kind` (c = 0.8, matched peak u_max = 6.097).
fn paper_law(kind: LawKind) -> Result<Law<f64, ExpPpf<f64>>> {
    Ok(ppsmc_core::paper::law(kind)?)
}

struct Scenario {
    plant: OscillatorPlant,
    law: Law<f64, ExpPpf<f64>>,
    dist: Signal,
    cfg: SimConfig,
}

impl Scenario {
    fn new(kind: LawKind, integrator: Integrator) -> Result<Self> {
        Ok(Self {
            plant: OscillatorPlant::new(2.0, 0.15)?,
            law: paper_law(kind)?,
            dist: Signal::paper(),
            cfg: SimConfig {
                integrator,
                ..SimConfig::default()
            },
        })
    }
    /// One run with the online metrics; returns J_u so that nothing is optimised away.
    #[inline]
    fn run(&self) -> (Stop, f64) {
        let mut acc = MetricsAcc::new(0.01);
        let stop = simulate_into(
            black_box(&self.plant),
            black_box(&self.law),
            &self.dist,
            black_box([2.0, -0.3]),
            &self.cfg,
            &mut acc,
        );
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

/// Seconds per run: median over repeats of a batch of `batch` runs on this thread.
fn one_thread(sc: &Scenario, batch: usize) -> f64 {
    let per_run: Vec<f64> = (0..REPEATS)
        .map(|_| {
            let t0 = Instant::now();
            for _ in 0..batch {
                black_box(sc.run());
            }
            t0.elapsed().as_secs_f64() / batch as f64
        })
        .collect();
    median(per_run)
}

/// Wall seconds per run: median over repeats of `batch` runs spread over the pool.
fn all_threads(sc: &Scenario, batch: usize) -> f64 {
    let per_run: Vec<f64> = (0..REPEATS)
        .map(|_| {
            let t0 = Instant::now();
            let s: f64 = (0..batch).into_par_iter().map(|_| sc.run().1).sum();
            black_box(s);
            t0.elapsed().as_secs_f64() / batch as f64
        })
        .collect();
    median(per_run)
}

fn measure() -> Result<Vec<Case>> {
    let threads = rayon::current_num_threads().max(1);
    let mut cases = Vec::new();
    for integrator in [Integrator::Euler, Integrator::Rk4] {
        for kind in LAWS {
            let sc = Scenario::new(kind, integrator)?;
            let steps = sc.cfg.steps() as f64;
            // Check the run completes, warm up, and size the batches.
            let t0 = Instant::now();
            let (stop, _) = sc.run();
            if !stop.completed() {
                bail!(
                    "{} with {}: the paper run did not complete: {}",
                    kind.name(),
                    integrator.name(),
                    stop.describe()
                );
            }
            for _ in 0..3 {
                black_box(sc.run());
            }
            let first = t0.elapsed().as_secs_f64() / 4.0;
            let batch = ((TARGET.as_secs_f64() / first.max(1e-7)) as usize).clamp(1, 10_000);
            let name = format!("paper_second_order/{}", integrator.name());
            let s1 = one_thread(&sc, batch);
            cases.push(Case {
                name: name.clone(),
                law: kind.name(),
                threads: 1,
                ns_per_step: s1 * 1e9 / steps,
                runs_per_s: 1.0 / s1,
            });
            let sn = all_threads(&sc, (2 * batch * threads).max(4 * threads));
            cases.push(Case {
                name,
                law: kind.name(),
                threads,
                ns_per_step: sn * 1e9 / steps,
                runs_per_s: 1.0 / sn,
            });
        }
    }
    Ok(cases)
}

/// `ppsmc bench [--json]`.
pub fn run(json: bool) -> Result<()> {
    let cases = measure()?;
    if json {
        let s = serde_json::to_string_pretty(&Report { cases }).context("serialising")?;
        println!("{s}");
        return Ok(());
    }
    println!(
        "paper second-order scenario (10 s, dt = 1e-3, 10^4 steps, online metrics); medians of {REPEATS} repeats"
    );
    println!(
        "{:<26} {:<16} {:>7} {:>12} {:>12} {:>12}",
        "case", "law", "threads", "ns/step", "ms/run", "runs/s"
    );
    for c in &cases {
        println!(
            "{:<26} {:<16} {:>7} {:>12.1} {:>12.3} {:>12.0}",
            c.name,
            c.law,
            c.threads,
            c.ns_per_step,
            1e3 / c.runs_per_s,
            c.runs_per_s
        );
    }
    Ok(())
}
