//! The paper's theory as functions (`eq:TA`, `eq:TB`, `eq:Tin-mixedpower`, the Gaussian
//! corollary, `eq:residual_xi`, `eq:residual_general`) against closed forms and
//! hand-computed values (mpmath, 40 digits), including where the paper's own numbers
//! break its premises (docs/paper-notes.md, claims 3 and 4).
// Reference values are quoted with the digits mpmath gave, beyond f64's precision.
#![allow(clippy::excessive_precision)]

#[macro_use]
mod common;

use common::{assert_close, eps_of, first_order_gain, ulps};
use ppsmc_core::prelude::*;
use ppsmc_core::theory::{mixed_power_root, residual_radius, t_a, t_b, t_in_gauss, t_in_mixed};
use proptest::prelude::*;

fn tol<T: Real>(v: f64, n: f64) -> f64 {
    n * eps_of::<T>() * v.abs().max(1.0)
}

/// With b = 0 the root of a r^gamma = dbar is (dbar / a)^(1/gamma); with a = 0 the root
/// of b r^alpha = dbar is (dbar / b)^(1/alpha). Bisection must agree with the closed
/// form to a few ulps (the closed form itself carries ~|ln r| ulps from 1/gamma).
fn single_power_roots<T: Real>() {
    for (coef, p, dbar) in [
        (0.2, 0.7, 4.611_972_661_953_125),
        (0.5, 0.7, 0.25),
        (1.0, 0.5, 1e-3),
        (3.0, 0.9, 123.0),
        (0.01, 0.3, 0.5),
    ] {
        let (c, pg, d) = (T::lit(coef), T::lit(p), T::lit(dbar));
        let want = (d / c).powf(T::one() / pg);
        let got = mixed_power_root(c, T::zero(), pg, T::lit(1.5), d).unwrap();
        let n = 4.0 + 2.0 * want.to_f64_exact().ln().abs();
        assert!(ulps(got, want) <= n, "b = 0: {got} vs {want}");
        // a = 0, power alpha > 1.
        let alpha = T::one() + T::one() / pg;
        let want = (d / c).powf(T::one() / alpha);
        let got = mixed_power_root(T::zero(), c, pg, alpha, d).unwrap();
        assert!(ulps(got, want) <= n, "a = 0: {got} vs {want}");
    }
}
both!(mixed_power_root_closed_forms, single_power_roots);

/// Mixed roots against mpmath, and the degenerate inputs that have no positive root.
fn mixed_roots<T: Real>() {
    let (a, b, g, al) = (T::lit(0.2), T::lit(0.5), T::lit(0.7), T::lit(1.5));
    for (dbar, want) in [
        (4.611_972_661_953_125, 4.052_700_996_447_982_6),
        (0.05, 0.088_893_008_588_684_09),
        (1e6, 15_872.165_150_157_357),
    ] {
        let r = mixed_power_root(a, b, g, al, T::lit(dbar)).unwrap();
        assert_close(r.to_f64_exact(), want, tol::<T>(want, 8.0), "root");
    }
    for (a, b, d) in [
        (0.0, 0.0, 1.0),
        (0.2, 0.5, 0.0),
        (0.2, 0.5, -1.0),
        (-0.2, 0.5, 1.0),
        (0.2, -0.5, 1.0),
    ] {
        assert_eq!(
            mixed_power_root(T::lit(a), T::lit(b), g, al, T::lit(d)),
            None,
            "{a} {b} {d}"
        );
    }
    assert_eq!(mixed_power_root(T::nan(), b, g, al, T::one()), None);
    assert_eq!(mixed_power_root(a, b, g, al, T::nan()), None);
}
both!(mixed_power_root_values, mixed_roots);

/// docs/paper-notes.md#claim-3: with the paper's first-order numbers the inner tube cannot hold
/// the scaled disturbance. dbar = dbar_xi(eps = 0.2, d_max = 0.25, rho_inf = 0.05)
/// = 4.6119726619531250, G_in(eps) = 0.1095, so Lemma 1 gives no residual radius
/// inside the tube (None) and the root of a r^g + b r^alpha = dbar is r = 4.0527 > eps.
fn residual_paper_first_order<T: Real>() {
    let gain = first_order_gain::<T>();
    let dbar = dbar_xi(T::lit(0.2), T::lit(0.25), T::lit(0.05));
    assert_close(
        dbar.to_f64_exact(),
        4.611_972_661_953_125,
        tol::<T>(4.6, 8.0),
        "dbar_xi(eps)",
    );
    assert!((dbar.to_f64_exact() - 4.612).abs() < 5e-4);
    assert_eq!(residual_radius(&gain, dbar), None);
    let r = mixed_power_root(T::lit(0.2), T::lit(0.5), T::lit(0.7), T::lit(1.5), dbar).unwrap();
    assert!(r > T::lit(0.2), "r = {r}");
    assert_close(
        r.to_f64_exact(),
        4.052_700_996_447_982_6,
        tol::<T>(4.05, 8.0),
        "r",
    );
}
both!(
    residual_radius_fails_for_paper_first_order,
    residual_paper_first_order
);

/// Where the lemma holds: dbar = 0.05 < G_in(eps) = 0.1095 gives the residual radius
/// r = 0.088893008588684 (mpmath) <= eps, equal to the mixed-power root, with G_in(r) = dbar.
fn residual_holds<T: Real>() {
    let gain = first_order_gain::<T>();
    let dbar = T::lit(0.05);
    let r = residual_radius(&gain, dbar).unwrap();
    assert!(r > T::zero() && r <= T::lit(0.2));
    assert_close(
        r.to_f64_exact(),
        0.088_893_008_588_684_09,
        tol::<T>(0.1, 8.0),
        "r",
    );
    let root = mixed_power_root(T::lit(0.2), T::lit(0.5), T::lit(0.7), T::lit(1.5), dbar).unwrap();
    assert!(ulps(r, root) <= 4.0, "{r} vs {root}");
    assert_close(
        gain.inner(r).to_f64_exact(),
        0.05,
        tol::<T>(0.05, 8.0),
        "G_in(r)",
    );
    // At the edge, dbar = G_in(eps): r = eps (to rounding).
    let edge = gain.inner(T::lit(0.2));
    let r = residual_radius(&gain, edge).unwrap();
    assert!(ulps(r, T::lit(0.2)) <= 4.0, "edge r = {r}");
    // Just above the edge: None.
    assert_eq!(
        residual_radius(&gain, edge * (T::one() + T::lit(4.0) * T::epsilon())),
        None
    );
}
both!(residual_radius_when_lemma_holds, residual_holds);

/// Gaussian inner law: r = 0 while G_in(0) = Lambda sqrt(pi/2) >= dbar, else None. The
/// paper's second-order gain (Lambda = 0.9, G_in(0) = 1.128) against d_max = 0.25.
fn residual_gauss<T: Real>() {
    let gain = HybridGainConfig {
        k0: T::lit(0.8),
        k1: T::lit(1.6),
        gamma: T::lit(0.7),
        eps0: T::lit(0.3),
        eps: T::lit(0.01),
        inner: InnerLaw::Gaussian {
            lambda: T::lit(0.9),
        },
    }
    .build()
    .unwrap();
    assert_eq!(residual_radius(&gain, T::lit(0.25)), Some(T::zero()));
    assert_eq!(residual_radius(&gain, T::lit(1.12)), Some(T::zero()));
    assert_eq!(residual_radius(&gain, T::lit(1.13)), None);
}
both!(residual_radius_gaussian, residual_gauss);

/// T_A = (W0 - eps0) / (eta0 + k1/2), paper first-order: W0 = xi0 = erfinv(0.75),
/// eta0 = 9 - dbar_xi(xi0) = 0.41250115316273864, k1 = 1.9: T_A = 0.15663828768306917.
fn reaching_a<T: Real>() {
    let xi0 = xi_from_x(T::lit(3.0), T::lit(4.0)).unwrap();
    let eta0 = T::lit(9.0) - dbar_xi(xi0, T::lit(0.25), T::lit(0.05));
    assert_close(
        eta0.to_f64_exact(),
        0.412_501_153_162_738_64,
        tol::<T>(9.0, 16.0),
        "eta0",
    );
    let ta = t_a(xi0, T::lit(0.6), eta0, T::lit(1.9)).unwrap();
    assert_close(
        ta.to_f64_exact(),
        0.156_638_287_683_069_17,
        tol::<T>(1.0, 64.0),
        "T_A",
    );
    // W0 <= eps0: zero; the premise eta0 + k1/2 > 0 failing: None.
    assert_eq!(
        t_a(T::lit(0.5), T::lit(0.6), eta0, T::lit(1.9)),
        Some(T::zero())
    );
    assert_eq!(
        t_a(T::lit(2.0), T::lit(0.6), T::lit(-1.0), T::lit(2.0)),
        None
    );
    assert_eq!(
        t_a(T::lit(2.0), T::lit(0.6), T::lit(-2.0), T::lit(2.0)),
        None
    );
    // A hand value: (3 - 1) / (0.5 + 1.5) = 1.
    assert_eq!(
        t_a(T::lit(3.0), T::one(), T::lit(0.5), T::lit(3.0)),
        Some(T::one())
    );
}
both!(t_a_values, reaching_a);

/// T_B = 2 eps0^g / (k1 (1 - g)) (top^(1-g) - eps^(1-g)), top = min(W0, eps0); paper
/// first-order (eps0 = 0.6, eps = 0.2, k1 = 1.9, g = 0.7): 0.59110927721081186 from
/// W0 >= eps0 and 0.34998821046461421 from W0 = 0.4.
fn reaching_b<T: Real>() {
    let (k1, g, e0, e) = (T::lit(1.9), T::lit(0.7), T::lit(0.6), T::lit(0.2));
    for w0 in [0.6, 0.8134, 10.0] {
        let tb = t_b(T::lit(w0), k1, g, e0, e).unwrap();
        assert_close(
            tb.to_f64_exact(),
            0.591_109_277_210_811_86,
            tol::<T>(1.0, 32.0),
            "T_B",
        );
    }
    let tb = t_b(T::lit(0.4), k1, g, e0, e).unwrap();
    assert_close(
        tb.to_f64_exact(),
        0.349_988_210_464_614_21,
        tol::<T>(1.0, 32.0),
        "T_B(0.4)",
    );
    assert_eq!(t_b(T::lit(0.2), k1, g, e0, e), Some(T::zero()));
    assert_eq!(t_b(T::lit(0.1), k1, g, e0, e), Some(T::zero()));
    assert_eq!(t_b(T::lit(0.8), T::zero(), g, e0, e), None);
}
both!(t_b_values, reaching_b);

/// T_in = 1/(a(1-g)) + 1/(b(alpha-1)); paper first-order: 1/(0.2*0.3) + 1/(0.5*0.5)
/// = 20.666..., above the 10 s horizon (docs/paper-notes.md#claim-4). None when a or b is 0.
fn inner_times<T: Real>() {
    let t = t_in_mixed(T::lit(0.2), T::lit(0.5), T::lit(0.7), T::lit(1.5)).unwrap();
    assert_close(t.to_f64_exact(), 62.0 / 3.0, tol::<T>(20.7, 16.0), "T_in");
    assert!((t.to_f64_exact() - 20.67).abs() < 5e-3 && t > T::lit(10.0));
    assert_eq!(
        t_in_mixed(T::zero(), T::lit(0.5), T::lit(0.7), T::lit(1.5)),
        None
    );
    assert_eq!(
        t_in_mixed(T::lit(0.2), T::zero(), T::lit(0.7), T::lit(1.5)),
        None
    );
    // Gaussian: width / (Lambda sqrt(pi/2) - dbar). As printed (width eps0 = 0.3):
    // 0.34169237268746194; with the tube eps = 0.01: 0.011389745756248731.
    let (l, d) = (T::lit(0.9), T::lit(0.25));
    let t = t_in_gauss(T::lit(0.3), l, d).unwrap();
    assert_close(
        t.to_f64_exact(),
        0.341_692_372_687_461_94,
        tol::<T>(1.0, 16.0),
        "T_in gauss",
    );
    let t = t_in_gauss(T::lit(0.01), l, d).unwrap();
    assert_close(
        t.to_f64_exact(),
        0.011_389_745_756_248_731,
        tol::<T>(1.0, 16.0),
        "T_in gauss eps",
    );
    // No bound once dbar reaches Lambda sqrt(pi/2) = 1.1279827.
    assert_eq!(t_in_gauss(T::lit(0.3), l, T::lit(1.2)), None);
    assert!(t_in_gauss(T::lit(0.3), l, T::lit(1.127)).is_some());
}
both!(t_in_values, inner_times);

proptest! {
    /// For random a, b >= 0 (a + b > 0), powers and dbar > 0 the root satisfies
    /// a r^g + b r^alpha = dbar to rounding, and is the smallest such point.
    #[test]
    fn root_solves_equation(
        a in 0.0f64..10.0,
        b in 0.0f64..10.0,
        g in 0.05f64..0.95,
        al in 1.05f64..4.0,
        ld in -6.0f64..6.0,
    ) {
        prop_assume!(a + b > 1e-6);
        let dbar = 10f64.powf(ld);
        let r = mixed_power_root(a, b, g, al, dbar).unwrap();
        prop_assert!(r > 0.0 && r.is_finite());
        let f = |r: f64| a * r.powf(g) + b * r.powf(al);
        prop_assert!(f(r) >= dbar * (1.0 - 1e-12));
        let below = r * (1.0 - 1e-12);
        prop_assert!(f(below) <= dbar * (1.0 + 1e-12));
    }
}
