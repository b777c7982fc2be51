//! The f64 kernels on the barrier law's path against independent references: the
//! inverse error functions against statrs' (the same rational approximations, in
//! Horner's form), chi's exponential against the standard library's `exp`, and the
//! Gaussian inner gain's polynomial against `exp`; each within a stated number of ulps,
//! measured on dense grids (and the worst case printed for the record).

mod common;

use common::ulps;
use ppsmc_core::Real;
use ppsmc_core::gain::{HybridGainConfig, InnerLaw};
use ppsmc_core::transform::chi;

/// Points in (0, 1): a uniform grid and a geometric one towards 0 and towards 1.
fn unit_grid() -> Vec<f64> {
    let mut v: Vec<f64> = (1..20_000).map(|k| k as f64 / 20_000.0).collect();
    let mut m = 0.5;
    while m > 1e-300 {
        v.push(m);
        v.push(1.0 - m);
        m *= 0.83;
    }
    v.retain(|x| *x > 0.0 && *x < 1.0);
    v
}

#[test]
fn erf_inv_agrees_with_statrs_within_2_ulps() {
    let mut worst = 0.0_f64;
    for x in unit_grid() {
        for x in [x, -x] {
            let (a, b) = (x.erf_inv(), statrs::function::erf::erf_inv(x));
            assert_eq!(a.signum(), b.signum(), "x = {x}");
            if a == b {
                continue;
            }
            let e = ulps(a, b);
            assert!(e <= 2.0, "erf_inv({x}) = {a}, statrs {b}: {e} ulps");
            worst = worst.max(e);
        }
    }
    println!("erf_inv: worst {worst} ulps from statrs");
    assert_eq!(0.0_f64.erf_inv(), 0.0);
    assert_eq!(1.0_f64.erf_inv(), f64::INFINITY);
    assert_eq!((-1.0_f64).erf_inv(), f64::NEG_INFINITY);
    assert!(f64::NAN.erf_inv().is_nan());
}

#[test]
fn erfc_inv_agrees_with_statrs_within_2_ulps() {
    let mut worst = 0.0_f64;
    for m in unit_grid() {
        for x in [m, 2.0 - m] {
            let (a, b) = (x.erfc_inv(), statrs::function::erf::erfc_inv(x));
            if a == b {
                continue; // includes +-inf at the ends
            }
            let e = ulps(a, b);
            assert!(e <= 2.0, "erfc_inv({x}) = {a}, statrs {b}: {e} ulps");
            worst = worst.max(e);
        }
    }
    println!("erfc_inv: worst {worst} ulps from statrs");
    assert_eq!(0.0_f64.erfc_inv(), f64::INFINITY);
    assert_eq!(2.0_f64.erfc_inv(), f64::NEG_INFINITY);
    assert!(f64::NAN.erfc_inv().is_nan());
}

/// chi = (sqrt(pi)/2) e^{xi^2} / rho with the kernel's exponential, against the same
/// formula with `f64::exp`, for xi^2 from 0 to past overflow.
#[test]
fn chi_exponential_agrees_with_std_within_2_ulps() {
    let sqrt_pi_2 = core::f64::consts::PI.sqrt() / 2.0;
    let mut worst = 0.0_f64;
    for k in 0..=200_000 {
        let xi = k as f64 * 27.0 / 200_000.0;
        for rho in [0.35, 1.0, 2.5] {
            let got = chi(xi, rho);
            let want = sqrt_pi_2 * (xi * xi).exp() / rho;
            if want.is_infinite() {
                assert!(got.is_infinite() && got > 0.0, "xi = {xi}: chi = {got}");
                continue;
            }
            let e = ulps(got, want);
            assert!(
                e <= 2.0,
                "xi = {xi}, rho = {rho}: chi {got}, want {want}: {e} ulps"
            );
            worst = worst.max(e);
        }
    }
    println!("chi: worst {worst} ulps from the std exp");
    assert!(chi(f64::NAN, 1.0).is_nan());
}

/// The Gaussian inner gain Lambda sqrt(pi/2) e^{-r^2/2} in the tube (the Estrin
/// polynomial for r^2 < 2^-9) against `exp`, up to r = 0.1 (both sides of the switch).
#[test]
fn gaussian_inner_gain_agrees_with_exp_within_2_ulps() {
    for lambda in [0.9, 1.0, 3.7] {
        let g = HybridGainConfig {
            k0: 0.8,
            k1: 1.6,
            gamma: 0.7,
            eps0: 0.3,
            eps: 0.1,
            inner: InnerLaw::Gaussian { lambda },
        }
        .build()
        .unwrap();
        let scale = lambda * (core::f64::consts::PI / 2.0).sqrt();
        for k in 0..=100_000 {
            let r = k as f64 * 0.1 / 100_000.0;
            let want = scale * (-(r * r) / 2.0).exp();
            let e = ulps(g.inner(r), want);
            assert!(
                e <= 2.0,
                "r = {r}: G_in {} want {want}: {e} ulps",
                g.inner(r)
            );
        }
    }
}

/// Positive points from 1e-300 to 1e300 (geometric, irregular ratio) and dense near 1,
/// plus subnormals (the kernels' far path).
fn positive_grid() -> Vec<f64> {
    let mut v = Vec::new();
    let mut x = 1e-300;
    while x < 1e300 {
        v.push(x);
        x *= 1.000_731;
    }
    v.extend((1..40_000).map(|k| 0.75 + k as f64 / 80_000.0));
    v.extend([5e-324, 1e-310, f64::MIN_POSITIVE, 1.0, 2.0, 0.5, f64::MAX]);
    v
}

/// ln by fdlibm's algorithm in Estrin's form, against the standard library's within an
/// ulp (and its special values: 0, negatives, infinity, NaN).
#[test]
fn ln_kernel_agrees_with_std_within_1_ulp() {
    let mut worst = 0.0_f64;
    for x in positive_grid() {
        let (a, b) = (x.ln_kernel(), x.ln());
        if a == b {
            continue;
        }
        let e = ulps(a, b);
        assert!(e <= 1.0, "ln({x}) = {a}, std {b}: {e} ulps");
        worst = worst.max(e);
    }
    println!("ln: worst {worst} ulps from std");
    assert_eq!(1.0_f64.ln_kernel(), 0.0);
    assert_eq!(0.0_f64.ln_kernel(), f64::NEG_INFINITY);
    assert_eq!(f64::INFINITY.ln_kernel(), f64::INFINITY);
    assert!((-1.0_f64).ln_kernel().is_nan());
    assert!(f64::NAN.ln_kernel().is_nan());
}

/// x^y = e^(y ln x) against the standard library's correctly rounded-in-practice
/// powf: within 2 + |y ln x| ulps (the exponential's own 1.5 or so, and e^t turns the
/// absolute error of t = y ln x, its rounding and y times ln's, up to about
/// 1.5 |t| 2^-53, into that relative error), over the gains' exponents
/// (gamma, alpha in [0.05, 3]) and bases from 1e-12 to 1e6; exact where it must be.
#[test]
fn pow_kernel_agrees_with_std_within_its_bound() {
    let mut worst = 0.0_f64;
    let mut worst_scaled = 0.0_f64;
    for k in 0..60 {
        let y = 0.05 + k as f64 * (2.95 / 59.0);
        let mut x = 1e-12;
        while x < 1e6 {
            let (a, b) = (x.pow_kernel(y), x.powf(y));
            let bound = 2.0 + (y * x.ln()).abs();
            let e = ulps(a, b);
            assert!(e <= bound, "{x}^{y} = {a}, std {b}: {e} ulps > {bound}");
            worst = worst.max(e);
            worst_scaled = worst_scaled.max(e / bound);
            x *= 1.003_17;
        }
    }
    println!("pow: worst {worst} ulps from std, {worst_scaled} of the bound");
    assert_eq!(1.0_f64.pow_kernel(0.7), 1.0);
    assert_eq!(0.0_f64.pow_kernel(0.7), 0.0);
    assert_eq!(4.0_f64.pow_kernel(0.5), 2.0);
    assert_eq!(f64::INFINITY.pow_kernel(0.7), f64::INFINITY);
    assert_eq!(1e-320_f64.pow_kernel(1.0), 1e-320);
}
