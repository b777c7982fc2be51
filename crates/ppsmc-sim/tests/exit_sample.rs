//! A run whose law needs xi stops when the state leaves the envelope. The sample at
//! which it left is recorded with the last command held, so that the metrics count the
//! last step: J_peak >= 1 (the exit ratio), J_viol > 0, a violation interval at the exit
//! time, and u^2 over the step. The online metrics and the metrics of the trace agree.

use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::*;

/// The paper's barrier law with too small an actuator (|u| <= 0.3): the oscillator's
/// initial velocity carries e1 out of the envelope.
fn leaving_run() -> (SimResult, Metrics, SimConfig) {
    let lc = ppsmc_core::paper::law_config::<f64>().with_u_max(Some(0.3));
    let law = Law::new(
        LawKind::PpfBarrier,
        ppsmc_core::paper::ppf().unwrap(),
        0.8,
        lc,
    )
    .unwrap();
    let plant = OscillatorPlant::new(2.0, 0.15).unwrap();
    let cfg = SimConfig::default();
    let x0 = [2.0, 1.0];
    let run = simulate(&plant, &law, &Signal::paper(), x0, &cfg);
    let mut acc = MetricsAcc::new(0.01);
    let stop = simulate_into(&plant, &law, &Signal::paper(), x0, &cfg, &mut acc);
    assert_eq!(stop, run.stop);
    (run, acc.finish(), cfg)
}

#[test]
fn exit_sample_is_recorded_with_the_held_command() {
    let (run, online, cfg) = leaving_run();
    let Stop::EnvelopeLeft { t, ratio } = run.stop else {
        panic!("expected the run to leave the envelope: {:?}", run.stop);
    };
    assert!(ratio >= 1.0, "{ratio}");
    let n = run.trace.len();
    assert!(n >= 2, "{n} rows");
    let last = run.trace.row(n - 1).unwrap();
    let before = run.trace.row(n - 2).unwrap();
    assert_eq!(last.t, t);
    assert_eq!(last.xi, None);
    assert_eq!(last.u, before.u, "the last command is held");
    assert_eq!(last.saturated, before.saturated);
    assert!(
        (last.e1.abs() / last.rho - ratio).abs() <= 1e-15 * ratio,
        "{} against {ratio}",
        last.e1.abs() / last.rho
    );
    assert!((last.t - before.t - cfg.dt).abs() < 1e-12);

    // The metrics of the trace and the online metrics are the same numbers.
    let from_trace = metrics(&run.trace, 0.01);
    assert_eq!(from_trace, online);

    // J_peak is the exit ratio; J_viol and the violation interval cover the last step.
    assert_eq!(online.j_peak, ratio);
    let ex = last.e1.abs() - last.rho;
    let ex_before = (before.e1.abs() - before.rho).max(0.0);
    assert!(ex > 0.0);
    assert_eq!(online.violation_intervals.last().map(|iv| iv[1]), Some(t));
    let h = 0.5 * (last.t - before.t);
    // J_viol and J_u against the same metrics without the exit row: exactly the
    // trapezoid of the last step.
    let mut without = MetricsAcc::new(0.01);
    for r in run.trace.rows().take(n - 1) {
        without.record(&r);
    }
    let without = without.finish();
    let dv = online.j_viol - without.j_viol;
    assert!((dv - h * (ex_before + ex)).abs() <= 1e-15, "{dv}");
    let du = online.j_u - without.j_u;
    assert!((du - h * 2.0 * before.u * before.u).abs() <= 1e-15, "{du}");
    assert!(online.duration > without.duration);
    println!(
        "left at t = {t} s, |e1|/rho = {ratio:.6}; last step adds J_viol {dv:.3e}, J_u {du:.3e}"
    );
}
