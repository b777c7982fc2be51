//! ns per step of the ideal paper loop and of the deployed loop with sampling, noise and
//! the differentiator switched on, side by side (medians of 21 runs of the paper's
//! second-order scenario, barrier law, Discard recorder).
//!
//! `cargo run --release -p ppsmc-sim --example deployed_timing`

use ppsmc_core::paper;
use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::*;
use std::hint::black_box;
use std::time::Instant;

fn median_ns_per_step(mut f: impl FnMut() -> Stop, steps: usize) -> f64 {
    let mut v: Vec<f64> = (0..21)
        .map(|_| {
            let t = Instant::now();
            black_box(f());
            t.elapsed().as_nanos() as f64 / steps as f64
        })
        .collect();
    v.sort_by(f64::total_cmp);
    v[10]
}

fn main() {
    let plant = OscillatorPlant::new(2.0, 0.15).unwrap();
    let law = paper::law::<f64>(LawKind::PpfBarrier).unwrap();
    let ppf = paper::ppf::<f64>().unwrap();
    let cfg = SimConfig::default();
    let sig = Signal::paper();
    let sine = sig.as_sine().unwrap();
    let steps = cfg.steps() + 1;
    let ideal = median_ns_per_step(
        || simulate_signal_into(&plant, &law, &sig, paper::E0, &cfg, &mut Discard),
        steps,
    );
    println!("ideal loop (simulate_signal_into)            {ideal:6.1} ns/step");
    let base = Deployment {
        model: plant,
        reference: RefSignal::Zero,
        sensor: SensorConfig::default(),
        estimator: None,
        actuator: ActuatorConfig::default(),
        hold: 1,
        delay: 0,
    };
    let noisy = SensorConfig {
        position: Channel {
            noise: Noise::Gaussian { std: 2e-4 },
            quantum: 1.534e-3,
            bias: 0.0,
        },
        ..SensorConfig::default()
    };
    let diff = DifferentiatorConfig::levant(DiffOrder::Second, 200.0, 1e-3)
        .build()
        .unwrap();
    let diff2 = DifferentiatorConfig::levant(DiffOrder::Second, 200.0, 2e-3)
        .build()
        .unwrap();
    let cases = [
        ("deployed, every stage at its default", base.clone()),
        (
            "deployed, noise + encoder + Levant n=2",
            Deployment {
                sensor: noisy,
                estimator: Some(Estimator::Levant(diff)),
                ..base.clone()
            },
        ),
        (
            "same, ts = 2 dt",
            Deployment {
                sensor: noisy,
                estimator: Some(Estimator::Levant(diff2)),
                hold: 2,
                delay: 0,
                ..base.clone()
            },
        ),
    ];
    for (name, dep) in cases {
        let stop = simulate_deployed_into(
            &plant,
            &dep,
            &law,
            &ppf,
            &sine,
            paper::E0,
            &cfg,
            &mut Discard,
        );
        assert!(stop.completed(), "{name}: {stop:?}");
        let ns = median_ns_per_step(
            || {
                simulate_deployed_into(
                    &plant,
                    &dep,
                    &law,
                    &ppf,
                    &sine,
                    paper::E0,
                    &cfg,
                    &mut Discard,
                )
            },
            steps,
        );
        println!("{name:44} {ns:6.1} ns/step");
    }
}
