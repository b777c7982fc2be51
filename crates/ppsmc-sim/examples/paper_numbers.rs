//! Prints the paper's second-order metrics for the non-PPF and PPF-aware laws.
use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::*;

fn main() -> Result<(), ConfigError> {
    let ppf = ExpPpf::new(ExpPpfConfig {
        rho0: 2.5,
        rho_inf: 0.35,
        lambda: 1.4,
    })?;
    let gain = HybridGainConfig {
        k0: 0.8,
        k1: 1.6,
        gamma: 0.7,
        eps0: 0.3,
        eps: 0.01,
        inner: InnerLaw::Gaussian { lambda: 0.9 },
    };
    let lc = LawConfig::new(gain)
        .with_sign(SignFn::Smooth { delta: 0.01 })
        .with_u_max(Some(6.097));
    let plant = OscillatorPlant::new(2.0, 0.15)?;
    let cfg = SimConfig::default();
    for (name, law) in [
        ("non_ppf", Law::new(LawKind::Baseline, ppf, 0.8, lc)?),
        (
            "ppf_as_written",
            Law::new(LawKind::SecondOrderPpf, ppf, 0.8, lc)?,
        ),
        (
            "barrier c=0.8",
            Law::new(LawKind::BarrierPpf, ppf, 0.8, lc)?,
        ),
        ("barrier c=3", Law::new(LawKind::BarrierPpf, ppf, 3.0, lc)?),
    ] {
        let r = simulate(&plant, &law, &Signal::paper(), [2.0, -0.3], &cfg);
        let m = metrics(&r.trace, 0.01);
        println!(
            "{name}: {:?} Ju={:.3} Jpeak={:.3} Jviol={:.3} IAE={:.3} ISE={:.3} peak_u={:.3} viol={:?}",
            r.stop, m.j_u, m.j_peak, m.j_viol, m.iae, m.ise, m.peak_u, m.violation_intervals
        );
    }
    let law = SecondOrderPpf::new(ppf, 0.8, lc)?;
    let mut tr = Trace::default();
    let stop = simulate_xi_clamped(
        &plant,
        &law,
        &ppf,
        &Signal::paper(),
        [2.0, -0.3],
        &cfg,
        0.999,
        &mut tr,
    );
    let m = metrics(&tr, 0.01);
    println!(
        "xi_clamped: {stop:?} Ju={:.3} Jpeak={:.3} Jviol={:.3} IAE={:.3} ISE={:.3} peak_u={:.3}",
        m.j_u, m.j_peak, m.j_viol, m.iae, m.ise, m.peak_u
    );
    Ok(())
}
