//! The envelope-exit metrics (exited, left_envelope_at, time_outside) and the
//! step-response metrics against hand-computed traces, online equal to a trace.

use ppsmc_sim::prelude::*;

/// A trace of (e1, rho) samples at t_k = k h.
fn trace(h: f64, samples: &[(f64, f64)]) -> Trace {
    let mut tr = Trace::default();
    for (k, &(e1, rho)) in samples.iter().enumerate() {
        tr.record(&Row {
            t: k as f64 * h,
            e1,
            rho,
            s: 1.0,
            ..Default::default()
        });
    }
    tr
}

#[test]
fn a_ramp_through_the_envelope_is_outside_for_the_time_above_it() {
    // e1 = t on [0, 2], rho = 1: outside on (1, 2].
    let h = 0.01;
    let s: Vec<(f64, f64)> = (0..=200).map(|k| (k as f64 * h, 1.0)).collect();
    let m = metrics(&trace(h, &s), 0.1);
    assert!(m.exited);
    assert_eq!(m.left_envelope_at, Some(1.0));
    assert!((m.time_outside - 1.0).abs() < 1e-12, "{}", m.time_outside);
    // A crossing inside a step counts its fraction: v = -0.5 -> 0.5 is outside half of h.
    let m = metrics(&trace(0.1, &[(0.5, 1.0), (1.5, 1.0)]), 0.1);
    assert!((m.time_outside - 0.05).abs() < 1e-15);
    assert_eq!(m.left_envelope_at, Some(0.1));
    let m = metrics(&trace(0.1, &[(0.5, 1.0), (0.9, 1.0)]), 0.1);
    assert!(!m.exited && m.left_envelope_at.is_none() && m.time_outside == 0.0);
}

#[test]
fn a_run_stopped_at_the_envelope_has_exited_at_the_stop() {
    let mut acc = MetricsAcc::new(0.1);
    acc.record(&Row {
        t: 0.0,
        e1: 0.5,
        rho: 1.0,
        ..Default::default()
    });
    acc.stopped(&Stop::EnvelopeLeft { t: 0.2, ratio: 1.0 });
    let m = acc.finish();
    assert!(m.exited);
    assert_eq!(m.left_envelope_at, Some(0.2));
}

#[test]
fn an_underdamped_response_has_the_step_info_numbers() {
    // e1 = [1, 0.5, -0.2, 0.1, 0]: y = [0, 0.5, 1.2, 0.9, 1], yfinal = 1.
    let h = 0.5;
    let tr = trace(
        h,
        &[(1.0, 9.0), (0.5, 9.0), (-0.2, 9.0), (0.1, 9.0), (0.0, 9.0)],
    );
    let s = step_info(&tr, 0.15);
    // First y >= 0.1 at t = 0.5, first y >= 0.9 at t = 1.0.
    assert_eq!(s.rise_time, Some(0.5));
    // |y - 1| >= 0.02 up to t = 1.5: settled at t = 2.
    assert_eq!(s.settling_time, Some(2.0));
    assert!((s.online.overshoot.unwrap_or(0.0) - 20.0).abs() < 1e-12);
    assert_eq!(s.online.peak_time, Some(1.0));
    // |e1| >= 0.15 up to t = 1: inside rho_inf from t = 1.5.
    assert_eq!(s.online.settling_time_rho_inf, Some(1.5));
    assert_eq!(s.online.steady_state_error, Some(0.0));
}

#[test]
fn a_response_that_ends_where_it_started_has_no_relative_metrics() {
    let tr = trace(0.1, &[(1.0, 9.0), (0.5, 9.0), (1.0, 9.0)]);
    let s = step_info(&tr, 0.15);
    assert_eq!((s.rise_time, s.settling_time), (None, None));
    assert_eq!(s.online.overshoot, None);
    assert_eq!(s.online.peak_time, Some(0.1));
    assert_eq!(s.online.settling_time_rho_inf, None);
    assert_eq!(step_info(&Trace::default(), 0.1), StepInfo::default());
}

#[test]
fn online_step_metrics_equal_the_traces() {
    let h = 1e-3;
    let s: Vec<(f64, f64)> = (0..=3000)
        .map(|k| {
            let t = k as f64 * h;
            (-2.0 * (-t).exp() * (6.0 * t).cos(), 3.0)
        })
        .collect();
    let tr = trace(h, &s);
    let mut acc = StepAcc::new(0.05);
    for r in tr.rows() {
        acc.record(&r);
    }
    let full = step_info(&tr, 0.05);
    assert_eq!(acc.finish(), full.online);
    assert!(full.online.overshoot.is_some_and(|o| o > 0.0));
    assert!(full.rise_time.is_some_and(|r| r > 0.0));
}
