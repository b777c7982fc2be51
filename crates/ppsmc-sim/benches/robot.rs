//! Criterion bench of the two-link arm's closed loop (the arm and barrier design of
//! `scenarios/robots/two-link-regulation.toml`, computed torque on the exact model, no
//! recorder), Euler and RK4, one thread: `cargo bench -p ppsmc-sim --bench robot`.
//! The throughput line gives steps per second (ns per step = 1e3 / Melem/s).
// `criterion_group!` defines an undocumented `pub fn`.
#![allow(missing_docs)]
use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use ppsmc_sim::prelude::*;
use ppsmc_sim::robot::simulate_robot_into;

mod common {
    pub mod robot_arm;
}
use common::robot_arm::{ArmLoop, arm_loop};

fn two_link_arm(c: &mut Criterion) {
    let ArmLoop {
        arm,
        ctl,
        dist,
        reference,
    } = arm_loop();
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

criterion_group!(benches, two_link_arm);
criterion_main!(benches);
