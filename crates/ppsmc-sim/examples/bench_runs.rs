//! Seconds per run of the paper's second-order scenario (10 s, dt = 1e-3, 10^4 steps,
//! Euler) for the non-PPF baseline and the PPF-aware law as written, on one thread and
//! on all threads (independent runs on `available_parallelism` scoped threads), with
//! the metrics of each, printed as one JSON object (read by `bench/compare/compare.py`).
//! Each run is `simulate_signal_into` with the online metrics, as a sweep does it.
//!
//! `cargo run --release -p ppsmc-sim --example bench_runs [-- REPEATS]`
use std::hint::black_box;
use std::thread;
use std::time::Instant;

use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::*;

fn paper_law(kind: LawKind) -> Result<Law<f64, ExpPpf<f64>>, ConfigError> {
    ppsmc_core::paper::law(kind)
}

/// One paper run with the online metrics.
fn one_run(plant: &OscillatorPlant, law: &Law<f64, ExpPpf<f64>>, dist: &Signal) -> f64 {
    let mut acc = MetricsAcc::new(0.01);
    let s = simulate_signal_into(
        black_box(plant),
        black_box(law),
        dist,
        black_box([2.0, -0.3]),
        &SimConfig::default(),
        &mut acc,
    );
    black_box(s);
    acc.finish().j_u
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

fn main() -> Result<(), ConfigError> {
    let repeats: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(200);
    let plant = OscillatorPlant::new(2.0, 0.15)?;
    let dist = Signal::paper();
    let cfg = SimConfig::default();
    let steps = cfg.steps();
    let threads = thread::available_parallelism().map_or(1, usize::from);
    let mut cases = Vec::new();
    for (name, kind) in [
        ("non_ppf", LawKind::NonPpf),
        ("ppf_as_written", LawKind::PpfAsWritten),
    ] {
        let law = paper_law(kind)?;
        let mut acc = MetricsAcc::new(0.01);
        let stop = simulate_signal_into(&plant, &law, &dist, [2.0, -0.3], &cfg, &mut acc);
        let m = acc.finish();
        // Timed runs: the loop with the online metrics (what a sweep does), in batches of
        // 10 runs so that the clock's resolution does not matter.
        let mut per_run = Vec::with_capacity(repeats);
        for _ in 0..repeats {
            let t0 = Instant::now();
            for _ in 0..10 {
                black_box(one_run(&plant, &law, &dist));
            }
            per_run.push(t0.elapsed().as_secs_f64() / 10.0);
        }
        let s = median(&mut per_run);
        // All threads: each of `threads` threads does 10 runs; wall time / all runs.
        let mut wall = Vec::with_capacity(repeats / 2 + 1);
        for _ in 0..repeats / 2 + 1 {
            let t0 = Instant::now();
            thread::scope(|sc| {
                for _ in 0..threads {
                    sc.spawn(|| {
                        for _ in 0..10 {
                            black_box(one_run(&plant, &law, &dist));
                        }
                    });
                }
            });
            wall.push(t0.elapsed().as_secs_f64() / (10 * threads) as f64);
        }
        let s_all = median(&mut wall);
        cases.push(format!(
            concat!(
                "{{\"name\":\"{}\",\"stop\":\"{:?}\",\"steps\":{},\"seconds_per_run\":{:e},",
                "\"threads\":{},\"seconds_per_run_all_threads\":{:e},",
                "\"ns_per_step\":{:.3},\"metrics\":{{\"J_u\":{},\"J_peak\":{},\"J_viol\":{},",
                "\"IAE\":{},\"ISE\":{},\"peak_u\":{}}}}}"
            ),
            name,
            stop,
            steps,
            s,
            threads,
            s_all,
            s * 1e9 / steps as f64,
            m.j_u,
            m.j_peak,
            m.j_viol,
            m.iae,
            m.ise,
            m.peak_u
        ));
    }
    println!("{{\"cases\":[{}]}}", cases.join(","));
    Ok(())
}
