//! The map `ppsmc bench` times, without the engine: the paper's second-order scenario
//! (ppsmc_core::paper) through `simulate_signal_into` with the online metrics, for one
//! law and integrator, `RUNS` times. For profilers (callgrind instructions per step:
//! run with RUNS = 1 and 2 and take the difference over 10^4 steps) and for the
//! cross-check of `bench/compare` (prints the metrics as JSON).
//!
//! With LANES = 4 or 8, each of the RUNS is a batch of LANES copies stepped together
//! in lanes (`ppsmc_sim::lanes`, on `PPSMC_ISA` or the widest instruction set), and the
//! metrics printed are lane 0's (the same bits).
//!
//! `cargo run --release -p ppsmc-sim --example paper_runs -- LAW [euler|rk4] [RUNS] [LANES]`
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
    let lanes: usize = args.get(4).and_then(|r| r.parse().ok()).unwrap_or(1);
    let mut last = None;
    if lanes > 1 {
        let isa = ppsmc_sim::lanes::Isa::from_env().unwrap_or_else(|e| {
            eprintln!("{e}");
            std::process::exit(2);
        });
        let run = ppsmc_sim::lanes::LaneRun {
            plant,
            law,
            signal: ppsmc_sim::lanes::LaneSignal::of(&Signal::paper()).expect("a sine"),
            x0: ppsmc_core::paper::E0,
        };
        for _ in 0..runs {
            last = Some(match lanes {
                4 => lanes_of::<4>(run, &cfg, isa),
                _ => lanes_of::<8>(run, &cfg, isa),
            });
        }
    }
    for _ in 0..if lanes > 1 { 0 } else { runs } {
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

/// One batch of N copies of `run` in lanes with the lane metrics; lane 0's stop and
/// metrics.
fn lanes_of<const N: usize>(
    run: ppsmc_sim::lanes::LaneRun,
    cfg: &SimConfig,
    isa: ppsmc_sim::lanes::Isa,
) -> (Stop, Metrics) {
    let runs = [std::hint::black_box(run); N];
    let batch = ppsmc_sim::lanes::Batch::<N>::new(&runs, cfg).expect("one shape");
    let mut rec = ppsmc_sim::lanes::LaneMetrics::<N>::new([0.01; N]);
    let stop = ppsmc_sim::lanes::simulate_lanes_into(isa, &batch, &mut rec)[0];
    let m = rec.finish().into_iter().next().unwrap_or_default();
    (stop, m)
}
