//! Criterion benches of the hot paths (short profile: 20 samples, 2 s each).
//!
//! `cargo bench -p ppsmc-sim` (one group: `cargo bench -p ppsmc-sim -- controller_step`).
//!
//! - `controller_step/<law>/<f64|f32>`: one `Controller::step`, fed the measurements of
//!   the law's own 10 s paper run in turn (so the gain regions and the saturation are
//!   visited as in a real run).
//! - `sim_step/<integrator>/<law>`: a whole paper second-order run with the [`Discard`]
//!   recorder, through `simulate_signal_into` (the path of every CLI command); the throughput line gives the steps per second (ns per step =
//!   1e3 / Melem/s).
//! - `paper_run/<law>/<recorder>`: one full paper second-order run (10 s, 10^4 steps)
//!   with the online metrics (what a sweep does) or the whole trace.
// `criterion_group!` defines an undocumented `pub fn`.
#![allow(missing_docs)]
use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::*;

/// The paper's second-order laws (c = 0.8) and the first-order law of Fig. 1 (x0 = 3).
fn paper_law<T: Real>(kind: LawKind) -> Law<T, ExpPpf<T>> {
    let (rho0, rho_inf, lambda) = if kind.second_order() {
        (2.5, 0.35, 1.4)
    } else {
        (4.0, 0.05, 4.0)
    };
    let ppf = ExpPpf::new(ExpPpfConfig {
        rho0: T::lit(rho0),
        rho_inf: T::lit(rho_inf),
        lambda: T::lit(lambda),
    })
    .expect("paper PPF");
    let lc = if kind.second_order() {
        ppsmc_core::paper::law_config::<T>()
    } else {
        // Fig. 1: k0 above the guideline dbar_xi(xi0) = 8.5875 for x0 = 3.
        LawConfig::new(ppsmc_core::paper::first_order_gain(T::lit(9.0)))
    };
    Law::new(kind, ppf, T::lit(0.8), lc).expect("paper law")
}

const KINDS: [LawKind; 4] = [
    LawKind::NonPpf,
    LawKind::PpfAsWritten,
    LawKind::PpfBarrier,
    LawKind::FirstOrderPpf,
];

/// The measurements of the law's own f64 paper run.
fn measurements(kind: LawKind) -> Vec<Measurement<f64>> {
    let law = paper_law::<f64>(kind);
    let dist = Signal::paper();
    let cfg = SimConfig::default();
    let osc = Oscillator::new(2.0, 0.15).expect("oscillator");
    let run = if kind.second_order() {
        simulate(&OscillatorPlant(osc), &law, &dist, [2.0, -0.3], &cfg)
    } else {
        simulate(&Integrator1, &law, &dist, [3.0, 0.0], &cfg)
    };
    assert!(run.stop.completed(), "{}: {:?}", kind.name(), run.stop);
    run.trace
        .rows()
        .map(|r| {
            if kind.second_order() {
                Measurement::second_order(r.t, r.e1, r.e2).with_model(osc.f(r.e1, r.e2), 1.0)
            } else {
                Measurement::first_order(r.t, r.e1)
            }
        })
        .collect()
}

fn to_f32(m: &Measurement<f64>) -> Measurement<f32> {
    Measurement {
        t: m.t as f32,
        e1: m.e1 as f32,
        e2: m.e2 as f32,
        f: m.f as f32,
        g: m.g as f32,
    }
}

fn bench_law<T: Real>(c: &mut Criterion, kind: LawKind, ms: &[Measurement<T>], ty: &str) {
    let law = paper_law::<T>(kind);
    let mut st = LawState::default();
    let mut i = 0usize;
    c.bench_function(&format!("controller_step/{}/{ty}", kind.name()), |b| {
        b.iter(|| {
            i += 1;
            if i >= ms.len() {
                i = 0;
            }
            let m = ms.get(i).copied().unwrap_or(Measurement::second_order(
                T::zero(),
                T::zero(),
                T::zero(),
            ));
            law.step(&mut st, black_box(&m))
        });
    });
}

fn controller_step(c: &mut Criterion) {
    for kind in KINDS {
        let ms = measurements(kind);
        bench_law::<f64>(c, kind, &ms, "f64");
        let ms32: Vec<_> = ms.iter().map(to_f32).collect();
        bench_law::<f32>(c, kind, &ms32, "f32");
    }
}

fn sim_step(c: &mut Criterion) {
    let plant = OscillatorPlant::new(2.0, 0.15).expect("oscillator");
    let dist = Signal::paper();
    let mut g = c.benchmark_group("sim_step");
    for integrator in [Integrator::Euler, Integrator::Rk4] {
        let cfg = SimConfig {
            integrator,
            ..SimConfig::default()
        };
        g.throughput(Throughput::Elements(cfg.steps() as u64));
        for kind in [LawKind::NonPpf, LawKind::PpfAsWritten, LawKind::PpfBarrier] {
            let law = paper_law::<f64>(kind);
            g.bench_function(format!("{}/{}", integrator.name(), kind.name()), |b| {
                b.iter(|| {
                    simulate_signal_into(
                        black_box(&plant),
                        black_box(&law),
                        &dist,
                        black_box([2.0, -0.3]),
                        &cfg,
                        &mut Discard,
                    )
                });
            });
        }
    }
    g.finish();
}

fn paper_run(c: &mut Criterion) {
    let plant = OscillatorPlant::new(2.0, 0.15).expect("oscillator");
    let dist = Signal::paper();
    let cfg = SimConfig::default();
    let mut g = c.benchmark_group("paper_run");
    for kind in [LawKind::NonPpf, LawKind::PpfAsWritten] {
        let law = paper_law::<f64>(kind);
        g.bench_function(format!("{}/metrics", kind.name()), |b| {
            b.iter(|| {
                let mut acc = MetricsAcc::new(0.01);
                let stop = simulate_signal_into(
                    black_box(&plant),
                    black_box(&law),
                    &dist,
                    black_box([2.0, -0.3]),
                    &cfg,
                    &mut acc,
                );
                (stop, acc.finish())
            });
        });
        g.bench_function(format!("{}/trace", kind.name()), |b| {
            b.iter(|| simulate(black_box(&plant), black_box(&law), &dist, [2.0, -0.3], &cfg));
        });
    }
    g.finish();
}

fn short() -> Criterion {
    Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
}

criterion_group! {
    name = benches;
    config = short();
    targets = controller_step, sim_step, paper_run
}
criterion_main!(benches);
