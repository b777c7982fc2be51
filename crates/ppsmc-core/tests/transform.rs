//! The erf transformation (`eq:ppf_transform`) and the chi factors (`eq: chi defined`):
//! round trips, the margin form's precision near the envelope, errors outside it.
// Reference values are quoted with the digits mpmath gave, beyond f64's precision.
#![allow(clippy::excessive_precision)]

#[macro_use]
mod common;

use common::{assert_close, eps_of, is_f32, ulps};
use ppsmc_core::prelude::*;
use ppsmc_core::transform::OutsideEnvelope;
use proptest::prelude::*;

/// Envelope half-widths used on the grids: the paper's rho_inf values, its rho0 values,
/// and a few others (including non-powers of two, where x / rho rounds).
const RHOS: &[f64] = &[0.05, 0.35, 1.0, 2.5, 4.0, 1e-3, 7.3e3];

/// x / rho on a grid over (-1, 1): steps of 1/1000, plus points 10^-k from +-1.
fn ratio_grid<T: Real>() -> Vec<f64> {
    let mut q: Vec<f64> = (-999..=999).map(|k| f64::from(k) / 1000.0).collect();
    let deepest = if is_f32::<T>() { 6 } else { 15 };
    for k in 4..=deepest {
        let m = 10f64.powi(-k);
        q.push(1.0 - m);
        q.push(m - 1.0);
    }
    q
}

/// rho erf(xi_from_x(x, rho)) = x within 4 ulps of x, for x / rho on a grid over (-1, 1).
fn round_trip_grid<T: Real>() {
    let mut worst = 0.0_f64;
    for &rho in RHOS {
        let rho = T::lit(rho);
        for q in ratio_grid::<T>() {
            let x = T::lit(q) * rho;
            if x.abs() >= rho {
                continue; // q rho rounded up to rho (q within an ulp or so of 1)
            }
            let xi = xi_from_x(x, rho).unwrap();
            assert!(xi.is_finite());
            assert_eq!(xi > T::zero(), x > T::zero(), "sign of xi at x = {x}");
            let back = rho * psi(xi);
            if x == T::zero() {
                assert_eq!(xi, T::zero());
                continue;
            }
            let e = ulps(back, x);
            worst = worst.max(e);
            assert!(
                e <= 4.0,
                "rho = {rho}, x = {x}: rho erf(xi) = {back}, {e} ulps"
            );
        }
    }
    // The whole grid actually round-trips to about 2 ulps.
    assert!(worst <= 4.0);
}
both!(round_trip, round_trip_grid);

/// xi_from_x is odd: xi(-x) = -xi(x) exactly.
fn odd<T: Real>() {
    for &rho in RHOS {
        let rho = T::lit(rho);
        for q in ratio_grid::<T>() {
            let x = T::lit(q) * rho;
            if let Ok(xi) = xi_from_x(x, rho) {
                assert_eq!(xi_from_x(-x, rho).unwrap(), -xi);
            }
        }
    }
}
both!(xi_is_odd, odd);

/// Reference values (rho, x, xi) with xi = erfc_inv((rho - x) / rho) for the exact
/// binary values of rho and x, from mpmath at 60 digits. x = rho (1 - 10^-k) rounded,
/// k = 1..15 (f64) and 1..6 (f32; the x values there are exact f32 values).
const F64: &[(f64, f64, f64)] = &[
    (0.35, 0.315, 1.1630871536766743042),
    (0.35, 0.3465, 1.8213863677184494404),
    (0.35, 0.34964999999999996, 2.3267537655135150155),
    (0.35, 0.34996499999999997, 2.7510639057120252581),
    (0.35, 0.3499965, 3.1234132743413283562),
    (0.35, 0.34999965, 3.4589107372865333),
    (0.35, 0.34999996499999997, 3.7665625815365741604),
    (0.35, 0.34999999649999997, 4.0522372434589783144),
    (0.35, 0.34999999965, 4.3200053934753826445),
    (0.35, 0.349999999965, 4.5728249585449249311),
    (0.35, 0.3499999999965, 4.8129247046276228334),
    (0.35, 0.34999999999965, 5.0420303550064474637),
    (0.35, 0.34999999999996495, 5.2614389152275049448),
    (0.35, 0.3499999999999965, 5.4725525174145354089),
    (0.35, 0.34999999999999964, 5.6801483884215992769),
    (2.5, 2.25, 1.1630871536766740867),
    (2.5, 2.475, 1.8213863677184505417),
    (2.5, 2.4975, 2.3267537655135289112),
    (2.5, 2.49975, 2.7510639057121558837),
    (2.5, 2.499975, 3.1234132743412313667),
    (2.5, 2.4999975, 3.4589107372847677838),
    (2.5, 2.49999975, 3.7665625816670019704),
    (2.5, 2.499999975, 4.0522372446002681281),
    (2.5, 2.4999999975, 4.3200053755753149349),
    (2.5, 2.49999999975, 4.5728249585449249378),
    (2.5, 2.499999999975, 4.8129240589448325449),
    (2.5, 2.4999999999975, 5.0420383818133201201),
    (2.5, 2.49999999999975, 5.2615040660136312668),
    (2.5, 2.499999999999975, 5.4729529954670001114),
    (2.5, 2.4999999999999973, 5.670312174692081166),
];
const F32: &[(f64, f64, f64)] = &[
    (
        0.3499999940395355,
        0.3149999976158142,
        1.1630871828662861536,
    ),
    (
        0.3499999940395355,
        0.3464999794960022,
        1.8213853475502632318,
    ),
    (
        0.3499999940395355,
        0.34964999556541443,
        2.3267546294348241125,
    ),
    (
        0.3499999940395355,
        0.34996500611305237,
        2.7511230964494511031,
    ),
    (
        0.3499999940395355,
        0.34999650716781616,
        3.1239878049454514886,
    ),
    (
        0.3499999940395355,
        0.34999963641166687,
        3.4559095549518501932,
    ),
    (2.5, 2.25, 1.1630871536766740867),
    (2.5, 2.4749999046325684, 1.8213854349931179726),
    (2.5, 2.497499942779541, 2.3267492121975581915),
    (2.5, 2.4997498989105225, 2.7509945436832936633),
    (2.5, 2.4999749660491943, 3.1232057711650707555),
    (2.5, 2.499997615814209, 3.4655050258033307173),
];

fn reference_table<T: Real>() -> &'static [(f64, f64, f64)] {
    if is_f32::<T>() { F32 } else { F64 }
}

/// Near the boundary the margin form gives xi to within 2 ulps of the exact value for
/// margins down to 1e-15 (f64) and 1e-6 (f32), while the naive erf_inv(x / rho) is off
/// by many orders of magnitude more: the rounding of x / rho destroys the margin.
fn margin_form_vs_reference<T: Real>() {
    let mut worst_naive_deepest = 0.0_f64;
    for &(rho, x, xi_ref) in reference_table::<T>() {
        let (rho, x, xi_ref) = (T::lit(rho), T::lit(x), T::lit(xi_ref));
        assert_eq!(T::lit(x.to_f64_exact()), x);
        let xi = xi_from_x(x, rho).unwrap();
        let e = ulps(xi, xi_ref);
        assert!(
            e <= 2.0,
            "rho = {rho}, x = {x}: xi = {xi}, want {xi_ref} ({e} ulps)"
        );
        let naive = (x / rho).erf_inv();
        let m = ((rho - x) / rho).to_f64_exact();
        let deepest = if is_f32::<T>() { 2e-6 } else { 2e-15 };
        if m < deepest {
            worst_naive_deepest = worst_naive_deepest.max(ulps(naive, xi_ref));
        }
    }
    // At the deepest margins the naive form is off by > 1000 ulps in xi (f64: ~1e11).
    assert!(
        worst_naive_deepest > 1000.0,
        "naive erf_inv unexpectedly accurate: {worst_naive_deepest} ulps"
    );
}
both!(margin_form_reference, margin_form_vs_reference);

/// The margin form's claim measured through erfc: for m = (rho - |x|)/rho down to
/// 1e-15 (f64) or 1e-6 (f32), erfc(xi) reproduces m to within (4 + 2 xi^2) ulps
/// relative. 2 xi^2 is the condition number of erfc at xi (d ln erfc / d ln xi ~ -2 xi^2),
/// so even a correctly rounded xi cannot do better; at m = 1e-15 that is about 68 ulps,
/// i.e. 8e-15 relative. The naive erf_inv(x/rho) misses m by up to 5% there (f64; 1.5% at m = 1e-6 in f32).
fn margin_via_erfc<T: Real>() {
    let lo = if is_f32::<T>() { 6 } else { 15 };
    let mut naive_worst = 0.0_f64;
    let mut margin_worst = 0.0_f64;
    for &rho in &[0.35, 2.5, 0.05, 1.0, 4.0] {
        let rho = T::lit(rho);
        for k in 1..=lo {
            for mant in [1.0, 3.7] {
                let gap = T::lit(mant * 10f64.powi(-k)) * rho;
                let x = rho - gap;
                // The margin as the function forms it: rho - x is exact (Sterbenz).
                let m = (rho - x) / rho;
                let xi = xi_from_x(x, rho).unwrap();
                let cond = 2.0 * xi.to_f64_exact().powi(2);
                let e = ulps(xi.erfc(), m);
                margin_worst = margin_worst.max(e / (4.0 + cond));
                assert!(
                    e <= 4.0 + cond,
                    "rho = {rho}, m = {m}: erfc(xi) = {} is {e} ulps off (allowed {})",
                    xi.erfc(),
                    4.0 + cond
                );
                let naive = (x / rho).erf_inv();
                naive_worst = naive_worst.max(common::rel(naive.erfc(), m));
                // x = -rho + gap is the mirror image.
                let xin = xi_from_x(-x, rho).unwrap();
                assert_eq!(xin, -xi);
            }
        }
    }
    assert!(margin_worst <= 1.0);
    // The naive form loses digits: its erfc round trip is off by up to 5e-2 relative
    // (f64; 1.5e-2 in f32), against at most 9e-15 (f64; 8e-7 in f32) for the margin form.
    assert!(naive_worst > 1e-3, "naive worst {naive_worst}");
    let margin_rel = (4.0 + 2.0 * 6.0_f64.powi(2)) * eps_of::<T>();
    assert!(naive_worst > 1000.0 * margin_rel);
}
both!(margin_erfc, margin_via_erfc);

/// The deepest representable margin, x = the largest value below rho: still finite.
fn deepest_margin<T: Real>() {
    for &rho in RHOS {
        let rho = T::lit(rho);
        // The largest T below rho.
        let x = rho - rho * T::epsilon() / T::lit(2.0);
        let x = if x < rho { x } else { rho - rho * T::epsilon() };
        let xi = xi_from_x(x, rho).unwrap();
        assert!(xi.is_finite() && xi > T::lit(3.0), "xi = {xi}");
        let xin = xi_from_x(-x, rho).unwrap();
        assert_eq!(xin, -xi);
    }
}
both!(deepest_margin_is_finite, deepest_margin);

/// |x| >= rho returns `OutsideEnvelope` with a finite ratio |x|/rho >= 1; NaN and
/// infinite inputs return an error too; nothing returns NaN or infinity.
fn outside<T: Real>() {
    let rho = T::lit(2.5);
    for (x, want) in [
        (rho, Some(1.0)),
        (-rho, Some(1.0)),
        (T::lit(3.75), Some(1.5)),
        (T::lit(-3.75), Some(1.5)),
        (T::lit(25.0), Some(10.0)),
        (rho + rho * T::epsilon(), None),
    ] {
        let e = xi_from_x(x, rho).unwrap_err();
        assert!(e.ratio.is_finite() && e.ratio >= 1.0, "x = {x}: {e:?}");
        if let Some(w) = want {
            assert_close(e.ratio, w, 1e-12, "ratio");
        }
    }
    let nan = T::nan();
    let inf = T::infinity();
    let bad: [(T, T); 9] = [
        (nan, rho),
        (T::one(), nan),
        (nan, nan),
        (inf, rho),
        (-inf, rho),
        (T::one(), inf),
        (inf, inf),
        (T::one(), T::zero()),
        (T::zero(), T::zero()),
    ];
    for (x, r) in bad {
        let e: OutsideEnvelope = xi_from_x(x, r).unwrap_err();
        assert!(!e.ratio.is_nan(), "x = {x}, rho = {r}: ratio NaN");
    }
    // A negative rho is never a valid envelope.
    assert!(xi_from_x(T::zero(), T::lit(-1.0)).is_err());
    assert!(xi_from_x(T::lit(0.5), T::lit(-1.0)).is_err());
    // Infinite x reports the largest finite ratio.
    assert_eq!(xi_from_x(inf, rho).unwrap_err().ratio, f64::MAX);
}
both!(outside_envelope, outside);

/// inv_chi(xi, rho) chi(xi, rho) = 1 within 4 ulps wherever chi is finite, and
/// chi = 1 / (rho Psi'(xi)).
fn chi_identities<T: Real>() {
    let top = if is_f32::<T>() { 9.0 } else { 26.0 };
    for &rho in RHOS {
        let rho = T::lit(rho);
        for k in -100..=100 {
            let xi = T::lit(top * f64::from(k) / 100.0);
            let c = chi(xi, rho);
            let ic = inv_chi(xi, rho);
            assert!(c.is_finite() && ic > T::zero(), "xi = {xi}, rho = {rho}");
            let p = c * ic;
            assert!(
                ulps(p, T::one()) <= 4.0,
                "xi = {xi}, rho = {rho}: chi inv_chi = {p}"
            );
            let q = c * rho * psi_prime(xi);
            assert!(ulps(q, T::one()) <= 8.0, "xi = {xi}: chi rho Psi' = {q}");
        }
        // chi(0, rho) = sqrt(pi) / (2 rho).
        let c0 = chi(T::zero(), rho).to_f64_exact();
        let rho64 = rho.to_f64_exact();
        assert_close(
            c0,
            core::f64::consts::PI.sqrt() / (2.0 * rho64),
            4.0 * eps_of::<T>() * c0,
            "chi(0)",
        );
    }
}
both!(chi_times_inv_chi, chi_identities);

/// Far out (xi = 30 in f64, 12 in f32) chi overflows to +inf while inv_chi stays finite
/// (it underflows to 0, never to NaN or inf).
fn inv_chi_large_xi<T: Real>() {
    let xi = T::lit(if is_f32::<T>() { 12.0 } else { 30.0 });
    for &rho in &[0.05, 1.0, 2.5] {
        let rho = T::lit(rho);
        for z in [xi, -xi] {
            let c = chi(z, rho);
            assert!(c.is_infinite() && c > T::zero(), "chi({z}) = {c}");
            let ic = inv_chi(z, rho);
            assert!(ic.is_finite() && ic >= T::zero(), "inv_chi({z}) = {ic}");
            // The law's switching term G sgn(xi) / chi is then finite.
            assert!((T::lit(10.0) * ic).is_finite());
        }
    }
}
both!(inv_chi_does_not_overflow, inv_chi_large_xi);

/// Psi = erf, odd, with Psi(+-inf) = +-1; Psi' = 2/sqrt(pi) at 0.
fn psi_basics<T: Real>() {
    assert_eq!(psi(T::zero()), T::zero());
    assert_eq!(psi(T::infinity()), T::one());
    assert_eq!(psi(-T::infinity()), -T::one());
    for k in 1..=50 {
        let xi = T::lit(f64::from(k) / 10.0);
        assert_eq!(psi(-xi), -psi(xi));
        assert!(psi(xi) > T::zero() && psi(xi) <= T::one());
    }
    assert!(ulps(psi_prime(T::zero()), T::FRAC_2_SQRT_PI()) <= 1.0);
}
both!(psi_is_erf, psi_basics);

proptest! {
    /// The round trip holds for random x / rho in (-1, 1) and rho over six decades (f64).
    #[test]
    fn round_trip_random_f64(q in -0.999_999_999_999f64..0.999_999_999_999, lr in -3.0f64..3.0) {
        let rho = 10f64.powf(lr);
        let x = q * rho;
        prop_assume!(x.abs() < rho);
        let xi = xi_from_x(x, rho).unwrap();
        prop_assert!(xi.is_finite());
        if x != 0.0 {
            prop_assert!(ulps(rho * psi(xi), x) <= 4.0);
        }
    }

    /// The same in f32.
    #[test]
    fn round_trip_random_f32(q in -0.999_99f32..0.999_99, lr in -3.0f32..3.0) {
        let rho = 10f32.powf(lr);
        let x = q * rho;
        prop_assume!(x.abs() < rho);
        let xi = xi_from_x(x, rho).unwrap();
        prop_assert!(xi.is_finite());
        if x != 0.0 {
            prop_assert!(ulps(rho * psi(xi), x) <= 4.0);
        }
    }

    /// Any finite inputs give a finite xi or an error, never NaN or infinity.
    #[test]
    fn never_nan(x in proptest::num::f64::ANY, rho in proptest::num::f64::ANY) {
        match xi_from_x(x, rho) {
            Ok(xi) => prop_assert!(xi.is_finite()),
            Err(e) => prop_assert!(!e.ratio.is_nan()),
        }
    }
}
