//! 8 lanes against 16 on AVX-512F, side by side: RUNS runs shaped as the 100,000-run
//! sweep's (the paper's second-order scenario, the PPF-aware law as written, a random
//! sine of amplitude up to d_max and omega in [5, 20] rad/s, a random initial state
//! inside the envelope), each batch recorded as a sweep records it (the online metrics
//! and the step response), through `simulate_wide_avx512` for both widths. Prints ns
//! per step per run for each width and round, and checks that both widths give every
//! run the same bits.
//!
//! `cargo run --release -p ppsmc-sim --example lanes_wide -- [RUNS] [ROUNDS]`
use ppsmc_core::prelude::*;
use ppsmc_sim::lanes::{Batch, LaneMetrics, LaneRun, LaneSignal, LaneStep};
use ppsmc_sim::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

fn runs(n: usize) -> Vec<LaneRun> {
    let law = ppsmc_core::paper::law::<f64>(LawKind::PpfAsWritten).expect("paper law");
    let plant = OscillatorPlant(ppsmc_core::paper::oscillator().expect("paper oscillator"));
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    (0..n)
        .map(|_| {
            let signal = LaneSignal::Sine(Sine {
                amplitude: ppsmc_core::paper::D_MAX * rng.random::<f64>(),
                omega: 5.0 + 15.0 * rng.random::<f64>(),
                phase: std::f64::consts::TAU * rng.random::<f64>(),
            });
            let x0 = [
                0.95 * 2.5 * (2.0 * rng.random::<f64>() - 1.0),
                2.0 * rng.random::<f64>() - 1.0,
            ];
            LaneRun {
                plant,
                law,
                signal,
                x0,
            }
        })
        .collect()
}

/// Every run in batches of N: each run's metrics, step response and stop as text, and
/// the seconds the batches took to step.
fn batches<const N: usize>(runs: &[LaneRun], cfg: &SimConfig) -> Option<(Vec<String>, f64)> {
    let mut secs = 0.0;
    let mut out = Vec::with_capacity(runs.len());
    for chunk in runs.chunks(N) {
        let batch = Batch::<N>::new(chunk, cfg)?;
        let mut rec = (
            LaneMetrics::<N>::new([0.01; N]),
            LaneStep::<N>::new([0.35; N]),
        );
        let start = Instant::now();
        let stops = ppsmc_sim::lanes::simulate_wide_avx512(&batch, &mut rec)?;
        secs += start.elapsed().as_secs_f64();
        let (m, s) = (rec.0.finish(), rec.1.finish());
        for l in 0..chunk.len() {
            out.push(format!("{:?} {:?} {:?}", m[l], s[l], stops[l]));
        }
    }
    Some((out, secs))
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|r| r.parse().ok()).unwrap_or(4096);
    let rounds: usize = args.get(2).and_then(|r| r.parse().ok()).unwrap_or(5);
    let cfg = SimConfig::default();
    let runs = runs(n);
    let steps = (cfg.steps() * n) as f64;
    for r in 0..rounds {
        let (a, b) = if r % 2 == 0 {
            (batches::<8>(&runs, &cfg), batches::<16>(&runs, &cfg))
        } else {
            let b = batches::<16>(&runs, &cfg);
            (batches::<8>(&runs, &cfg), b)
        };
        let (Some((ha, ta)), Some((hb, tb))) = (a, b) else {
            eprintln!("this CPU has no AVX-512F");
            std::process::exit(2);
        };
        println!(
            "round {r}: 8 lanes {:.3} ns, 16 lanes {:.3} ns per step per run, ratio {:.3}, same bits: {}",
            ta * 1e9 / steps,
            tb * 1e9 / steps,
            tb / ta,
            ha == hb
        );
        if ha != hb {
            eprintln!("8 and 16 lanes gave different results");
            std::process::exit(1);
        }
    }
}
