//! The hybrid gain (`eq: Ghyb`, `eq:Gin_gauss`): values on both sides of the tube
//! boundary, regions, monotonicity and continuity, and the sign functions.
// Reference values are quoted with the digits mpmath gave, beyond f64's precision.
#![allow(clippy::excessive_precision)]

#[macro_use]
mod common;

use common::{assert_close, eps_of, first_order_gain};
use ppsmc_core::prelude::*;
use proptest::prelude::*;

/// The paper's second-order gain (Fig. 2, Table I): k0 = 0.8, k1 = 1.6, gamma = 0.7,
/// eps0 = 0.3, eps = 0.01 (project default), Gaussian inner law with Lambda = 0.9.
fn second_order_gain<T: Real>() -> HybridGain<T> {
    HybridGainConfig {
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
    .unwrap()
}

/// Tolerance for a hand-computed gain value: 16 ulps of `T` relative.
fn tol<T: Real>(v: f64) -> f64 {
    16.0 * eps_of::<T>() * v.abs().max(1.0)
}

/// Gaussian inner law, second-order paper gain. Just inside (|s| = eps, which is inner):
/// Lambda sqrt(pi/2) e^{-eps^2/2} = 1.1279263258577259; just outside (the next float
/// above eps): k0 + k1 eps^g / (eps0^g + eps^g) = 0.93543296211171457 (mpmath, 40
/// digits). The gain drops by 0.19 across the boundary: G_hyb is discontinuous there.
fn gaussian_boundary<T: Real>() {
    let g = second_order_gain::<T>();
    let eps = T::lit(0.01);
    let inside_want = 1.127_926_325_857_725_9;
    let outside_want = 0.935_432_962_111_714_57;
    let just_out = eps + eps * T::epsilon();
    assert!(just_out > eps);
    for sgn in [T::one(), -T::one()] {
        let e = g.eval(sgn * eps);
        assert_eq!(e.region, Region::Inner, "|s| = eps is inner");
        assert_close(
            e.gain.to_f64_exact(),
            inside_want,
            tol::<T>(1.13),
            "G_in(eps)",
        );
        let e = g.eval(sgn * just_out);
        assert_eq!(e.region, Region::Outer);
        assert_close(
            e.gain.to_f64_exact(),
            outside_want,
            tol::<T>(1.0),
            "G_out(eps+)",
        );
        // Half-way to the boundary, inner.
        let e = g.eval(sgn * eps / T::lit(2.0));
        assert_eq!(e.region, Region::Inner);
        let want = 0.9 * (core::f64::consts::PI / 2.0).sqrt() * (-(0.005f64).powi(2) / 2.0).exp();
        assert_close(e.gain.to_f64_exact(), want, tol::<T>(1.13), "G_in(eps/2)");
    }
    // G_in(0) = Lambda sqrt(pi/2) = 1.1279827235839502.
    let e = g.eval(T::zero());
    assert_eq!(e.region, Region::Inner);
    assert_close(
        e.gain.to_f64_exact(),
        1.127_982_723_583_950_2,
        tol::<T>(1.13),
        "G_in(0)",
    );
    // At the paper's s(0) = e2 + c e1 = -0.3 + 0.8 * 2 = 1.3 (baseline): 1.977958954951684.
    let e = g.eval(T::lit(1.3));
    assert_eq!(e.region, Region::Outer);
    assert_close(
        e.gain.to_f64_exact(),
        1.977_958_954_951_684,
        tol::<T>(2.0),
        "G(1.3)",
    );
    // The methods agree with eval.
    assert_eq!(g.outer(just_out), g.eval(just_out).gain);
    assert_eq!(g.inner(eps), g.eval(eps).gain);
}
both!(gaussian_inner_boundary, gaussian_boundary);

/// Mixed-power inner law, first-order paper gain. Inside, |xi| = eps = 0.2:
/// a eps^g + b eps^alpha = 0.10954762341770629 (docs/paper-notes.md#claim-3: 0.1095); just
/// outside: k0 + k1 eps^g / (eps0^g + eps^g) = 9 + 0.60170962552965255.
fn mixed_boundary<T: Real>() {
    let g = first_order_gain::<T>();
    let eps = T::lit(0.2);
    let just_out = eps + eps * T::epsilon();
    for sgn in [T::one(), -T::one()] {
        let e = g.eval(sgn * eps);
        assert_eq!(e.region, Region::Inner);
        assert_close(
            e.gain.to_f64_exact(),
            0.109_547_623_417_706_29,
            tol::<T>(1.0),
            "G_in(eps)",
        );
        let e = g.eval(sgn * just_out);
        assert_eq!(e.region, Region::Outer);
        assert_close(
            e.gain.to_f64_exact(),
            9.601_709_625_529_652_5,
            tol::<T>(9.6),
            "G_out(eps+)",
        );
    }
    // G_in(0) = 0 for the mixed-power law; G_in(0.1) = 0.2 * 0.1^0.7 + 0.5 * 0.1^1.5.
    assert_eq!(g.eval(T::zero()).gain, T::zero());
    let want = 0.2 * 0.1f64.powf(0.7) + 0.5 * 0.1f64.powf(1.5);
    assert_close(
        g.eval(T::lit(0.1)).gain.to_f64_exact(),
        want,
        tol::<T>(1.0),
        "G_in(0.1)",
    );
    // G_out at the knee eps0 is k0 + k1/2 exactly in exact arithmetic.
    let knee = g.eval(T::lit(0.6));
    assert_eq!(knee.region, Region::Outer);
    assert_close(
        knee.gain.to_f64_exact(),
        9.0 + 1.9 / 2.0,
        tol::<T>(10.0),
        "G_out(eps0)",
    );
}
both!(mixed_power_inner_boundary, mixed_boundary);

/// With k1 = 0 the outer law is the constant k0; G_out tends to k0 + k1 far out.
fn outer_limits<T: Real>() {
    let mut c = *second_order_gain::<T>().config();
    c.k1 = T::zero();
    let g = c.build().unwrap();
    for z in [0.02, 0.3, 1.0, 100.0] {
        assert_eq!(g.eval(T::lit(z)).gain, T::lit(0.8));
    }
    let g = second_order_gain::<T>();
    let far = g.eval(T::lit(1e12)).gain.to_f64_exact();
    assert_close(far, 0.8 + 1.6, 1e-6, "G_out(inf)");
}
both!(outer_law_limits, outer_limits);

/// Region codes used in traces.
#[test]
fn region_codes() {
    assert_eq!(Region::Inner.code(), 0);
    assert_eq!(Region::Outer.code(), 1);
    assert_eq!(Region::default(), Region::Inner);
}

/// The sign functions: hard sgn in {-1, 0, 1}; smooth s/(|s|+delta); saturation; tanh.
fn sign_functions<T: Real>() {
    let d = T::lit(0.01);
    let hard = SignFn::<T>::Hard;
    assert_eq!(hard.eval(T::lit(3.0)), T::one());
    assert_eq!(hard.eval(T::lit(-1e-30)), -T::one());
    assert_eq!(hard.eval(T::zero()), T::zero());
    let smooth = SignFn::Smooth { delta: d };
    // The paper's s(0) = 1.3: 1.3 / 1.31.
    assert_close(
        smooth.eval(T::lit(1.3)).to_f64_exact(),
        1.3 / 1.31,
        tol::<T>(1.0),
        "smooth(1.3)",
    );
    assert_close(
        smooth.eval(d).to_f64_exact(),
        0.5,
        tol::<T>(1.0),
        "smooth(delta)",
    );
    assert_eq!(smooth.eval(T::zero()), T::zero());
    let sat = SignFn::Saturation { delta: d };
    assert_eq!(sat.eval(T::lit(0.02)), T::one());
    assert_eq!(sat.eval(T::lit(-0.02)), -T::one());
    assert_close(
        sat.eval(T::lit(0.005)).to_f64_exact(),
        0.5,
        tol::<T>(1.0),
        "sat",
    );
    let th = SignFn::Tanh { delta: d };
    assert_close(
        th.eval(d).to_f64_exact(),
        1f64.tanh(),
        tol::<T>(1.0),
        "tanh(1)",
    );
    for f in [hard, smooth, sat, th] {
        assert_eq!(f.validate(), Ok(f));
        for k in -50..=50 {
            let s = T::lit(f64::from(k) * 0.013);
            let v = f.eval(s);
            assert!(v >= -T::one() && v <= T::one());
            assert_eq!(f.eval(-s), -v, "odd");
        }
    }
    assert_eq!(SignFn::<T>::default(), SignFn::Hard);
}
both!(sign_function_values, sign_functions);

/// A valid random gain configuration (f64).
fn any_gain() -> impl Strategy<Value = HybridGainConfig<f64>> {
    (
        1e-3f64..50.0,
        0.0f64..50.0,
        0.01f64..0.99,
        1e-3f64..5.0,
        0.001f64..=1.0,
        prop_oneof![
            (0.0f64..10.0, 0.0f64..10.0, 1.01f64..4.0)
                .prop_filter("a + b > 0", |(a, b, _)| a + b > 0.0)
                .prop_map(|(a, b, alpha)| InnerLaw::MixedPower { a, b, alpha }),
            (1e-3f64..10.0).prop_map(|lambda| InnerLaw::Gaussian { lambda }),
        ],
    )
        .prop_map(|(k0, k1, gamma, eps0, frac, inner)| HybridGainConfig {
            k0,
            k1,
            gamma,
            eps0,
            eps: eps0 * frac,
            inner,
        })
}

proptest! {
    /// For random valid gains: G >= 0 everywhere, G_out >= k0 and <= k0 + k1, G_out is
    /// non-decreasing and continuous in the outer region (|G(r + h) - G(r)| is small
    /// for small h), and the mixed-power inner law is non-decreasing.
    #[test]
    fn gain_nonnegative_and_outer_continuous(c in any_gain(), w in 0.0f64..1.0, lz in -3.0f64..3.0) {
        let g = c.build().unwrap();
        let z_in = c.eps * w;
        let e = g.eval(z_in);
        prop_assert_eq!(e.region, Region::Inner);
        prop_assert!(e.gain >= 0.0 && e.gain.is_finite());
        prop_assert_eq!(g.eval(-z_in).gain, e.gain);

        let r = c.eps * (1.0 + 10f64.powf(lz));
        let e = g.eval(r);
        prop_assert_eq!(e.region, Region::Outer);
        prop_assert!(e.gain >= c.k0 * (1.0 - 1e-15) && e.gain <= (c.k0 + c.k1) * (1.0 + 1e-15));
        // Continuity: a relative step of 1e-9 in r changes G_out by at most
        // k1 gamma 1e-9 (times a small factor): |dG/d ln r| <= k1 gamma / 4 <= k1 / 4.
        let h = r * 1e-9;
        let g2 = g.eval(r + h).gain;
        prop_assert!(g2 >= e.gain, "outer law decreasing: {} -> {}", e.gain, g2);
        prop_assert!(g2 - e.gain <= c.k1 * 1e-9 + 1e-12 * (c.k0 + c.k1), "jump {}", g2 - e.gain);

        if let InnerLaw::MixedPower { .. } = c.inner {
            let z2 = z_in + (c.eps - z_in) * 0.5;
            prop_assert!(g.eval(z2).gain >= g.eval(z_in).gain);
        }
    }
}
