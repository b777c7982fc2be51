//! Criterion bench of the two-link arm's closed loop (the arm and barrier design of
//! `scenarios/robots/two-link-regulation.toml`, computed torque on the exact model, no
//! recorder), Euler and RK4, one thread: `cargo bench -p ppsmc-sim --bench robot`.
//! The throughput line gives steps per second (ns per step = 1e3 / Melem/s).
// `criterion_group!` defines an undocumented `pub fn`.
#![allow(missing_docs)]
use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use ppsmc_core::multi::ComputedTorque;
use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::*;
use ppsmc_sim::robot::{TwoLinkArm, TwoLinkArmParams, simulate_robot_into};

fn arm_loop(c: &mut Criterion) {
    let arm = TwoLinkArm::new(TwoLinkArmParams::default()).expect("arm");
    let ppf = ExpPpf::new(ExpPpfConfig {
        rho0: 1.2,
        rho_inf: 0.02,
        lambda: 1.5,
    })
    .expect("ppf");
    // k0 = 4 on joint 1 and 12 on joint 2, as the scenario.
    let gain = |k0: f64| HybridGainConfig {
        k0,
        k1: 4.0,
        gamma: 0.7,
        eps0: 0.3,
        eps: 0.01,
        inner: InnerLaw::Gaussian { lambda: 2.0 },
    };
    let law = |k0: f64| {
        let cfg = LawConfig::new(gain(k0)).with_sign(SignFn::Smooth { delta: 0.02 });
        Law::new(LawKind::PpfBarrier, ppf, 3.0, cfg).expect("law")
    };
    let laws = [law(4.0), law(12.0)];
    let ctl = ComputedTorque::new(laws, arm, [Some(80.0), Some(40.0)]).expect("ctl");
    let dist = [
        Signal::Sine {
            amplitude: 1.0,
            omega: 6.0,
            phase: 0.0,
        },
        Signal::Sine {
            amplitude: 0.5,
            omega: 9.0,
            phase: 0.0,
        },
    ];
    let reference = [
        RefSignal::Step {
            t0: 0.0,
            before: 0.0,
            after: 0.8,
        },
        RefSignal::Step {
            t0: 0.0,
            before: 0.0,
            after: -0.5,
        },
    ];
    let mut g = c.benchmark_group("two_link_arm");
    g.sample_size(20).measurement_time(Duration::from_secs(2));
    for integrator in [Integrator::Euler, Integrator::Rk4] {
        let sim = SimConfig {
            t_end: 5.0,
            dt: 1e-3,
            integrator,
        };
        g.throughput(Throughput::Elements(sim.steps() as u64));
        g.bench_function(integrator.name(), |b| {
            b.iter(|| {
                let mut rec = [Discard, Discard];
                black_box(simulate_robot_into(
                    &arm,
                    &ctl,
                    &dist,
                    &reference,
                    ([0.0; 2], [0.0; 2]),
                    &sim,
                    &mut rec,
                ))
            });
        });
    }
    g.finish();
}

criterion_group!(benches, arm_loop);
criterion_main!(benches);
