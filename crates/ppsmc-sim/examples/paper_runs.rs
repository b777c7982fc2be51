//! The map `ppsmc bench` times, without the engine: the paper's second-order scenario
//! (ppsmc_core::paper) through `simulate_signal_into` with the online metrics, for one
//! law and integrator, `RUNS` times. For profilers (callgrind instructions per step:
//! run with RUNS = 1 and 2 and take the difference over 10^4 steps) and for the
//! cross-check of `bench/compare` (prints the metrics as JSON).
//!
//! `cargo run --release -p ppsmc-sim --example paper_runs -- LAW [euler|rk4] [RUNS]`
use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::*;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let kind = match args.get(1).map(String::as_str).unwrap_or("non_ppf") {
        "non_ppf" => LawKind::NonPpf,
        "ppf_as_written" => LawKind::PpfAsWritten,
        "ppf_barrier" => LawKind::PpfBarrier,
        other => {
            eprintln!("unknown law {other} (non_ppf, ppf_as_written, ppf_barrier)");
            std::process::exit(2);
        }
    };
    let integrator = match args.get(2).map(String::as_str).unwrap_or("euler") {
        "rk4" => Integrator::Rk4,
        _ => Integrator::Euler,
    };
    let runs: usize = args.get(3).and_then(|r| r.parse().ok()).unwrap_or(1);
    let law = ppsmc_core::paper::law::<f64>(kind).expect("paper law");
    let plant = OscillatorPlant(ppsmc_core::paper::oscillator().expect("paper oscillator"));
    let cfg = SimConfig {
        integrator,
        ..SimConfig::default()
    };
    let mut last = None;
    for _ in 0..runs {
        let mut acc = MetricsAcc::new(0.01);
        let stop = simulate_signal_into(
            &plant,
            std::hint::black_box(&law),
            &Signal::paper(),
            std::hint::black_box(ppsmc_core::paper::E0),
            &cfg,
            &mut acc,
        );
        last = Some((stop, acc.finish()));
    }
    if let Some((stop, m)) = last {
        println!(
            "{{\"law\": \"{}\", \"integrator\": \"{}\", \"completed\": {}, \"J_u\": {:e}, \"J_peak\": {:e}, \"J_viol\": {:e}, \"IAE\": {:e}, \"ISE\": {:e}, \"peak_u\": {:e}, \"chattering\": {:e}, \"saturated_fraction\": {:e}, \"reaching_time\": {:e}, \"time_outside\": {:e}}}",
            kind.name(),
            integrator.name(),
            stop.completed(),
            m.j_u,
            m.j_peak,
            m.j_viol,
            m.iae,
            m.ise,
            m.peak_u,
            m.chattering,
            m.saturated_fraction,
            m.reaching_time.unwrap_or(f64::NAN),
            m.time_outside
        );
    }
}
