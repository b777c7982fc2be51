//! `Disturbance::on_grid`: the sine read by rotation against `Sine::value` (the exact
//! `libm::sin`), and the default reader of every other signal, which must be exact.

use ppsmc_sim::prelude::*;

/// Over 10^6 steps for several frequencies, steps and phases (omega dt from 1e-4 to
/// 2.5 rad), the rotation stays within (64 + 4 |theta|) ulps of |amplitude| of the exact
/// sine at every step and within 1e-13 |amplitude| while |theta| <= 100, and every 64th
/// value (the anchors) is bit-identical.
#[test]
fn sine_grid_matches_exact_sine() {
    for (amplitude, omega, phase, dt) in [
        (0.25, 10.0, 0.0, 1e-3),
        (1.0, 1.0, 1.3, 1e-4),
        (3.0, 250.0, -2.0, 1e-2),
        (0.5, 2.0 * std::f64::consts::PI, 0.7, 1e-3),
    ] {
        let sine = Sine {
            amplitude,
            omega,
            phase,
        };
        let mut g = sine.on_grid(dt);
        let mut worst = 0.0f64;
        for k in 0..1_000_000u64 {
            let t = k as f64 * dt;
            let (a, b) = (g.next_value(), sine.value(t));
            if k % 64 == 0 {
                assert_eq!(a, b, "anchor k = {k}");
            }
            // The exact sine carries the rounding of its argument theta = omega t + phase
            // (|theta| ulps), so the two may differ by that much more than the
            // rotation's own rounding.
            let theta = omega * t + phase;
            let err = (a - b).abs() / amplitude;
            let allow = (64.0 + 4.0 * theta.abs()) * f64::EPSILON;
            assert!(err <= allow, "k = {k}: {err:e} > {allow:e}");
            if theta.abs() <= 100.0 {
                worst = worst.max(err);
            }
        }
        println!("omega {omega} dt {dt}: worst |grid - exact| / A (|theta| <= 100) = {worst:.2e}");
        assert!(worst <= 1e-13, "omega {omega} dt {dt}: {worst:e}");
    }
}

/// A `Signal::Sine` reads the same as its `Sine`; other signals read exactly
/// `value(k dt)`.
#[test]
fn signal_grid_is_the_sine_grid_or_exact() {
    let dt = 1e-3;
    let paper = Signal::paper();
    let (mut a, mut b) = (paper.on_grid(dt), paper.as_sine().unwrap().grid(dt));
    for _ in 0..10_000 {
        assert_eq!(a.next_value(), b.next_value());
    }
    for sig in [
        Signal::Constant(0.3),
        Signal::Step {
            t0: 1.0,
            before: -0.1,
            after: 0.2,
        },
        Signal::Sum(vec![Signal::paper(), Signal::Constant(0.1)]),
        Signal::Random(RandomSignal::new(0.5, 0.05, 10.0, 3)),
    ] {
        let mut g = sig.on_grid(dt);
        for k in 0..10_001u64 {
            let t = k as f64 * dt;
            assert_eq!(g.next_value(), sig.value(t), "{sig:?} at t = {t}");
        }
    }
}
