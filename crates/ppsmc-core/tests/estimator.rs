//! Levant's differentiator: finite-time convergence on signals with a closed form, and
//! the accuracy asymptotics under bounded noise (error ~ eps^(1/2) for n = 1, eps^(2/3)
//! for the first derivative with n = 2); the high-gain observer on a ramp.

use ppsmc_core::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Max |z_1 - f'| over t in [t_from, t_end] for f = sin(t) + 0.5 t (|f''|, |f'''| <= 1,
/// differentiated with L = 2), sampled every tau with uniform noise bounded by eps.
fn worst_error(order: DiffOrder, tau: f64, eps: f64, t_from: f64, t_end: f64, seed: u64) -> f64 {
    let (a, b) = (1.0, 0.5);
    let d = DifferentiatorConfig::levant(order, 2.0, tau)
        .build()
        .unwrap();
    let mut st = DiffState::default();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = (t_end / tau).round() as usize;
    let mut worst: f64 = 0.0;
    for j in 0..=n {
        let t = j as f64 * tau;
        let noise = eps * (2.0 * rng.random::<f64>() - 1.0);
        let z = d.step(&mut st, a * t.sin() + b * t + noise);
        if t >= t_from {
            worst = worst.max((z[1] - (a * t.cos() + b)).abs());
        }
    }
    worst
}

#[test]
fn first_order_converges_in_finite_time_to_sampling_accuracy() {
    // Started at z = (f(0), 0) while f'(0) = 1.5: after the transient the error is
    // O(L tau) (observed 2.9 L tau with L = 2), far below the initial 1.5.
    for tau in [1e-3, 1e-4] {
        let e = worst_error(DiffOrder::First, tau, 0.0, 3.0, 10.0, 0);
        assert!(e < 10.0 * tau, "tau {tau}: error {e}");
    }
}

#[test]
fn second_order_converges_in_finite_time_to_sampling_accuracy() {
    // n = 2: the first derivative's error is O(L tau^2).
    for tau in [1e-2, 1e-3] {
        let e = worst_error(DiffOrder::Second, tau, 0.0, 7.0, 10.0, 0);
        assert!(e < 20.0 * tau * tau, "tau {tau}: error {e}");
    }
}

/// The least-squares slope of log(err) against log(eps).
fn fitted_exponent(order: DiffOrder, tau: f64, t_from: f64) -> f64 {
    let levels: Vec<f64> = (0..6).map(|i| 1e-4 * 10f64.powf(i as f64 / 5.0)).collect();
    let pts: Vec<(f64, f64)> = levels
        .iter()
        .map(|&eps| {
            // The worst over three noise realisations.
            let e = (0..3)
                .map(|s| worst_error(order, tau, eps, t_from, t_from + 3.0, s))
                .fold(0.0, f64::max);
            (eps.ln(), e.ln())
        })
        .collect();
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    sxy / sxx
}

#[test]
fn noise_error_scales_as_eps_to_the_half_for_n1() {
    let k = fitted_exponent(DiffOrder::First, 1e-4, 3.0);
    assert!((k - 0.5).abs() < 0.1, "fitted exponent {k}");
}

#[test]
fn noise_error_scales_as_eps_to_two_thirds_for_n2() {
    let k = fitted_exponent(DiffOrder::Second, 1e-4, 7.0);
    assert!((k - 2.0 / 3.0).abs() < 0.1, "fitted exponent {k}");
}

#[test]
fn runs_in_f32() {
    let d = DifferentiatorConfig::levant(DiffOrder::First, 1.0_f32, 1e-3)
        .build()
        .unwrap();
    let mut st = DiffState::default();
    let mut last = [0.0_f32; 3];
    for j in 0..5000 {
        let t = j as f32 * 1e-3;
        last = d.step(&mut st, 2.0 * t);
    }
    assert!((last[1] - 2.0).abs() < 1e-2, "{last:?}");
}

#[test]
fn config_is_validated() {
    let bad = [
        DifferentiatorConfig::levant(DiffOrder::First, 0.0, 1e-3),
        DifferentiatorConfig::levant(DiffOrder::First, 1.0, -1.0),
        DifferentiatorConfig::levant(DiffOrder::Second, f64::NAN, 1e-3),
        DifferentiatorConfig {
            lambda: [2.0, 1.5, 0.0],
            ..DifferentiatorConfig::levant(DiffOrder::Second, 1.0, 1e-3)
        },
    ];
    for c in bad {
        assert!(c.build().is_err(), "{c:?}");
    }
    // n = 1 ignores the third lambda.
    let ok = DifferentiatorConfig {
        lambda: [1.5, 1.1, 0.0],
        ..DifferentiatorConfig::levant(DiffOrder::First, 1.0, 1e-3)
    };
    assert!(ok.build().is_ok());
    assert!(HighGainObserver::new(0.0, 1e-3).is_err());
}

#[test]
fn high_gain_observer_tracks_a_ramp() {
    let h = HighGainObserver::new(0.01, 1e-3).unwrap();
    let est = Estimator::HighGain(h);
    let mut st = DiffState::default();
    let mut z = [0.0; 3];
    for j in 0..2000 {
        z = est.step(&mut st, 3.0 * j as f64 * 1e-3);
    }
    // Exact discretisation of a sampled (staircase) ramp: z_1 = v up to the ripple of
    // the sampled input, O(v tau / eps) = 0.3 here, observed 0.0025.
    assert!((z[1] - 3.0).abs() < 1e-2, "{z:?}");
}
