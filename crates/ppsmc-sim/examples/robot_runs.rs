//! The two-link arm of `scenarios/robots/two-link-regulation.toml` (barrier law on both
//! joints, computed torque on the exact model, from q(0) = 0), run `reps` times; prints
//! the median seconds per run, ns per step and each joint's metrics as JSON (read by
//! `bench/compare/robot_compare.py`).
//!
//! `cargo run --release -p ppsmc-sim --example robot_runs -- [euler|rk4] [reps]`
#![allow(missing_docs)]
use std::time::Instant;

use ppsmc_sim::prelude::*;
use ppsmc_sim::robot::simulate_robot_into;

#[path = "../benches/common/robot_arm.rs"]
mod robot_arm;
use robot_arm::{ArmLoop, arm_loop};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let integrator = match args.get(1).map(String::as_str) {
        Some("euler") => Integrator::Euler,
        _ => Integrator::Rk4,
    };
    let reps: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(20);
    let ArmLoop {
        arm,
        ctl,
        dist,
        reference,
    } = arm_loop();
    let sim = SimConfig {
        t_end: 5.0,
        dt: 1e-3,
        integrator,
    };
    let mut times = Vec::with_capacity(reps);
    let mut metrics = Vec::new();
    for _ in 0..reps.max(1) {
        let mut rec = [MetricsAcc::new(0.01), MetricsAcc::new(0.01)];
        let start = Instant::now();
        let stop = simulate_robot_into(
            &arm,
            &ctl,
            &dist,
            &reference,
            ([0.0; 2], [0.0; 2]),
            &sim,
            &mut rec,
        );
        times.push(start.elapsed().as_secs_f64());
        assert!(stop.stop.completed(), "{}", stop.describe());
        metrics = rec.into_iter().map(MetricsAcc::finish).collect();
    }
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
    let joints: Vec<String> = metrics
        .iter()
        .map(|m| {
            format!(
                "{{\"J_u\": {}, \"J_peak\": {}, \"IAE\": {}, \"ISE\": {}, \"peak_u\": {}}}",
                m.j_u, m.j_peak, m.iae, m.ise, m.peak_u
            )
        })
        .collect();
    println!(
        "{{\"integrator\": \"{}\", \"steps\": {}, \"reps\": {}, \"seconds_per_run\": {median}, \"ns_per_step\": {}, \"joints\": [{}]}}",
        integrator.name(),
        sim.steps(),
        reps,
        median * 1e9 / sim.steps() as f64,
        joints.join(", ")
    );
}
