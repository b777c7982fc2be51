//! Metric formulas against hand-computed traces.

use ppsmc_core::gain::Region;
use ppsmc_sim::prelude::*;

fn trace_of(n: usize, h: f64, f: impl Fn(f64) -> (f64, f64, f64)) -> Trace {
    let mut tr = Trace::default();
    for k in 0..=n {
        let t = k as f64 * h;
        let (e1, rho, u) = f(t);
        tr.record(&Row {
            t,
            e1,
            rho,
            u,
            u_unsat: u,
            s: e1,
            region: Region::Outer,
            ..Default::default()
        });
    }
    tr
}

#[test]
fn constant_trace() {
    let tr = trace_of(100, 0.01, |_| (1.0, 2.0, -3.0));
    let m = metrics(&tr, 0.1);
    assert!((m.j_u - 9.0).abs() < 1e-12);
    assert!((m.iae - 1.0).abs() < 1e-12);
    assert!((m.ise - 1.0).abs() < 1e-12);
    assert_eq!(m.j_viol, 0.0);
    assert!((m.j_peak - 0.5).abs() < 1e-15);
    assert!((m.peak_u - 3.0).abs() < 1e-15);
    assert!(m.violation_intervals.is_empty());
    assert_eq!(m.reaching_time, None);
    assert_eq!(m.chattering, 0.0);
    assert!((m.duration - 1.0).abs() < 1e-12);
}

#[test]
fn ramp_with_a_known_violation() {
    // e1 = t on [0, 2], rho = 1: |e1| > rho on (1, 2].
    let h = 0.01;
    let tr = trace_of(200, h, |t| (t, 1.0, 2.0 * t));
    let m = metrics(&tr, 0.05);
    // Trapezoid is exact for piecewise-linear integrands with kinks on the grid.
    assert!((m.iae - 2.0).abs() < 1e-12);
    assert!((m.j_viol - 0.5).abs() < 1e-12, "J_viol {}", m.j_viol);
    // int t^2 = 8/3; the trapezoid rule adds (b - a) h^2 f'' / 12 = h^2 / 3.
    assert!(
        (m.ise - (8.0 / 3.0 + h * h / 3.0)).abs() < 1e-12,
        "ISE {}",
        m.ise
    );
    // int (2t)^2 = 32/3, trapezoid error 4 h^2 / 3.
    assert!((m.j_u - (32.0 / 3.0 + 4.0 * h * h / 3.0)).abs() < 1e-10);
    assert!((m.j_peak - 2.0).abs() < 1e-12);
    assert_eq!(m.violation_intervals.len(), 1);
    let [a, b] = m.violation_intervals[0];
    assert!(
        (a - 1.01).abs() < 1e-12 && (b - 2.0).abs() < 1e-12,
        "[{a}, {b}]"
    );
    // |s| = t <= 0.05 at t = 0.
    assert_eq!(m.reaching_time, Some(0.0));
    // Total variation of u = 2 t over [0, 2] is 4; divided by T = 2.
    assert!((m.chattering - 2.0).abs() < 1e-9);
}

#[test]
fn two_separate_violations_and_chattering() {
    // rho = 1; e1 = 1.5 on [0.2, 0.3] and [0.6, 0.7], else 0; u alternates +-1.
    let tr = trace_of(100, 0.01, |t| {
        let inside = (0.195..0.305).contains(&t) || (0.595..0.705).contains(&t);
        let k = (t / 0.01).round() as i64;
        (
            if inside { 1.5 } else { 0.0 },
            1.0,
            if k % 2 == 0 { 1.0 } else { -1.0 },
        )
    });
    let m = metrics(&tr, 0.1);
    assert_eq!(m.violation_intervals.len(), 2);
    let [a, b] = m.violation_intervals[0];
    assert!((a - 0.2).abs() < 1e-9 && (b - 0.3).abs() < 1e-9);
    let [a, b] = m.violation_intervals[1];
    assert!((a - 0.6).abs() < 1e-9 && (b - 0.7).abs() < 1e-9);
    // Each plateau: 11 points at 0.5 excess -> trapezoid 10 h 0.5 + two half ramps h 0.25.
    let per = 10.0 * 0.01 * 0.5 + 2.0 * 0.01 * 0.25;
    assert!((m.j_viol - 2.0 * per).abs() < 1e-12, "J_viol {}", m.j_viol);
    // 100 jumps of size 2 over T = 1 s.
    assert!((m.chattering - 200.0).abs() < 1e-9);
    assert!((m.j_u - 1.0).abs() < 1e-12);
}

#[test]
fn online_and_trace_metrics_agree() {
    let tr = trace_of(500, 0.002, |t| ((3.0 * t).sin() * 2.0, 1.0 + t, t.cos()));
    let mut acc = MetricsAcc::new(0.2);
    for r in tr.rows() {
        acc.record(&r);
    }
    assert_eq!(acc.finish(), metrics(&tr, 0.2));
}

/// Trace CSV numbers read back exactly, and very large or small ones are written in
/// exponent form rather than as hundreds of digits.
#[test]
fn csv_numbers_round_trip_and_stay_short() {
    use ppsmc_sim::trace::csv_num;
    for (v, text) in [
        (0.0, "0"),
        (2.0, "2"),
        (-0.25, "-0.25"),
        (1.5e-5, "0.000015"),
        (3e-7, "3e-7"),
        (-1.97e199, "-1.97e199"),
        (1e16, "1e16"),
        (123456789.0, "123456789"),
    ] {
        assert_eq!(csv_num(v), text);
        assert_eq!(csv_num(v).parse::<f64>().unwrap(), v);
    }
    for v in [
        1e-300,
        5e-324,
        f64::MAX,
        0.1 + 0.2,
        std::f64::consts::PI * 1e20,
    ] {
        let t = csv_num(v);
        assert!(t.len() <= 24, "{t}");
        assert_eq!(t.parse::<f64>().unwrap(), v, "{t}");
    }
}

#[test]
fn grid_times_print_as_the_grids_decimals_within_two_ulps() {
    use ppsmc_sim::trace::csv_time;
    for (k, dt, text) in [
        (18u32, 1e-3, "0.018"),
        (3, 0.1, "0.3"),
        (10_000, 1e-3, "10"),
        (7, 2.5e-4, "0.00175"),
        (123_457, 1e-6, "0.123457"),
        (0, 1e-3, "0"),
    ] {
        let t = f64::from(k) * dt;
        assert_eq!(csv_time(t), text, "k = {k}, dt = {dt}: t = {t:?}");
        let back: f64 = csv_time(t).parse().unwrap();
        assert!(
            (back - t).abs() <= 2.0 * (t.abs().next_up() - t.abs()),
            "{t}"
        );
    }
    // A time with no short form keeps its digits.
    let t = std::f64::consts::PI;
    assert_eq!(csv_time(t).parse::<f64>().unwrap(), t);
}
