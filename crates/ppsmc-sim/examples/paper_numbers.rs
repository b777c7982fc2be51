//! Prints the paper's second-order metrics for each second-order law:
//! `cargo run --release -p ppsmc-sim --example paper_numbers`.
use ppsmc_core::paper;
use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::*;

fn main() -> Result<(), ConfigError> {
    let plant = OscillatorPlant::new(2.0, 0.15)?;
    let cfg = SimConfig::default();
    for kind in [LawKind::NonPpf, LawKind::PpfAsWritten, LawKind::PpfBarrier] {
        let law = paper::law::<f64>(kind)?;
        let r = simulate(&plant, &law, &Signal::paper(), paper::E0, &cfg);
        let m = metrics(&r.trace, 0.01);
        println!(
            "{}: {} J_u={:.3} J_peak={:.3} J_viol={:.3} IAE={:.3} ISE={:.3} peak_u={:.3}",
            kind.name(),
            r.stop.describe(),
            m.j_u,
            m.j_peak,
            m.j_viol,
            m.iae,
            m.ise,
            m.peak_u
        );
    }
    let Law::PpfAsWritten(law) = paper::law::<f64>(LawKind::PpfAsWritten)? else {
        return Ok(());
    };
    let mut tr = Trace::default();
    let stop = simulate_xi_clamped(
        &plant,
        &law,
        law.ppf(),
        &Signal::paper(),
        paper::E0,
        &cfg,
        0.999,
        &mut tr,
    );
    let m = metrics(&tr, 0.01);
    println!(
        "xi_clamped: {} J_u={:.3} J_peak={:.3} J_viol={:.3}",
        stop.describe(),
        m.j_u,
        m.j_peak,
        m.j_viol
    );
    Ok(())
}
