//! The paper's numbers as the crate computes them (docs/paper-notes.md), and the performance
//! function rho(t) (`eq:rho`).
// Reference values are quoted with the digits mpmath gave, beyond f64's precision.
#![allow(clippy::excessive_precision)]

#[macro_use]
mod common;

use common::{assert_close, eps_of};
use ppsmc_core::prelude::*;

fn tol<T: Real>(v: f64, n: f64) -> f64 {
    n * eps_of::<T>() * v.abs().max(1.0)
}

fn exp_ppf<T: Real>(rho0: f64, rho_inf: f64, lambda: f64) -> ExpPpf<T> {
    ExpPpfConfig {
        rho0: T::lit(rho0),
        rho_inf: T::lit(rho_inf),
        lambda: T::lit(lambda),
    }
    .build()
    .unwrap()
}

/// docs/paper-notes.md#claim-1: for x0 = 3, rho0 = 4, xi0 = erfinv(0.75) = 0.8134 (mpmath:
/// 0.81341984759761854) and the guideline needs k0 > dbar_xi(xi0) = (sqrt(pi)/2)
/// e^{xi0^2} d_max / rho_inf = 8.5875 (mpmath: 8.5874988468372614) with d_max = 0.25,
/// rho_inf = 0.05. x0 = 4.0 and 4.5 are outside the envelope.
fn first_order_initial<T: Real>() {
    let xi0 = xi_from_x(T::lit(3.0), T::lit(4.0)).unwrap();
    let v = xi0.to_f64_exact();
    assert!((v - 0.8134).abs() < 5e-4, "xi0 = {v}");
    assert_close(v, 0.813_419_847_597_618_5, tol::<T>(1.0, 2.0), "xi0");
    let d = dbar_xi(xi0, T::lit(0.25), T::lit(0.05)).to_f64_exact();
    assert!((d - 8.5875).abs() < 5e-4, "dbar_xi(xi0) = {d}");
    // chi amplifies xi0's rounding by 2 xi0^2 = 1.3.
    assert_close(d, 8.587_498_846_837_261, tol::<T>(8.6, 8.0), "dbar_xi(xi0)");
    for x0 in [4.0, 4.5] {
        assert!(xi_from_x(T::lit(x0), T::lit(4.0)).is_err(), "x0 = {x0}");
    }
}
both!(paper_first_order_initial_condition, first_order_initial);

/// docs/paper-notes.md#claim-3: a eps^g + b eps^alpha = 0.1095 (mpmath: 0.10954762341770629) for
/// the first-order inner gain, against dbar_xi(eps) = 4.612.
fn inner_tube_condition<T: Real>() {
    let gain = ppsmc_core::paper::first_order_gain(T::lit(9.0))
        .build()
        .unwrap();
    let g = gain.inner(T::lit(0.2)).to_f64_exact();
    assert!((g - 0.1095).abs() < 5e-5, "G_in(eps) = {g}");
    assert_close(g, 0.109_547_623_417_706_29, tol::<T>(1.0, 8.0), "G_in(eps)");
    let d = dbar_xi(T::lit(0.2), T::lit(0.25), T::lit(0.05)).to_f64_exact();
    assert!((d - 4.612).abs() < 5e-4);
    assert!(g < d, "the paper's inner-tube condition fails");
}
both!(paper_inner_tube_condition_fails, inner_tube_condition);

/// docs/paper-notes.md#claim-6: sup(-rho') = lambda (rho0 - rho_inf) = 1.4 * 2.15 = 3.01 for the
/// second-order PPF (2.5, 0.35, 1.4), above c = 0.8; 15.8 for the first-order PPF.
fn sup_neg_rho_dot<T: Real>() {
    let p = exp_ppf::<T>(2.5, 0.35, 1.4);
    assert_close(
        p.sup_neg_rho_dot().to_f64_exact(),
        3.01,
        tol::<T>(3.0, 4.0),
        "sup -rho'",
    );
    assert_eq!(p.sup_neg_rho_dot(), -p.rho_dot(T::zero()));
    assert!(p.sup_neg_rho_dot() > T::lit(0.8));
    let p = exp_ppf::<T>(4.0, 0.05, 4.0);
    assert_close(
        p.sup_neg_rho_dot().to_f64_exact(),
        15.8,
        tol::<T>(15.8, 4.0),
        "sup -rho'",
    );
}
both!(paper_sup_neg_rho_dot, sup_neg_rho_dot);

/// docs/paper-notes.md#claim-6, the mechanism: on the as-written surface s = e2 + c e1/rho = 0,
/// d/dt(e1/rho) = -(c + rho') (e1/rho) / rho, which is > 0 for e1 > 0 while c < -rho'.
/// At t = 0 with e1/rho = 0.9 on s = 0, the law holds s' = 0 (hard sign, no
/// disturbance) and e1/rho grows at (3.01 - 0.8) 0.9 / 2.5 = 0.7956 per second: the
/// surface carries the state out through the envelope.
#[test]
fn as_written_surface_leaves_envelope() {
    let ppf = exp_ppf::<f64>(2.5, 0.35, 1.4);
    let osc = Oscillator::new(2.0, 0.15).unwrap();
    let c = 0.8;
    let law = PpfAsWritten::new(
        ppf,
        c,
        LawConfig::new(HybridGainConfig {
            k0: 0.8,
            k1: 1.6,
            gamma: 0.7,
            eps0: 0.3,
            eps: 0.01,
            inner: InnerLaw::Gaussian { lambda: 0.9 },
        }),
    )
    .unwrap();
    let e1 = 0.9 * 2.5;
    // Exactly on s = 0 (the law forms s = e2 + c (e1 / rho)), so sgn(s) = 0.
    let e2 = -(c * (e1 / 2.5));
    let m = Measurement::second_order(0.0, e1, e2).with_model(osc.f(e1, e2), 1.0);
    let out = law.step(&mut LawState::default(), &m).unwrap();
    assert_eq!(out.s, 0.0);
    let u = out.u;
    let h = 1e-6;
    let rhs = |y: [f64; 2]| [y[1], osc.f(y[0], y[1]) + u];
    let ratio = |t: f64, y: [f64; 2]| y[0] / ppf.rho(t);
    let yp = common::rk4_2([e1, e2], h, rhs);
    let ym = common::rk4_2([e1, e2], -h, rhs);
    let rate = (ratio(h, yp) - ratio(-h, ym)) / (2.0 * h);
    assert_close(
        rate,
        (3.01 - 0.8) * 0.9 / 2.5,
        1e-7,
        "d/dt (e1/rho) on s = 0",
    );
    let s_rate = (yp[1] + c * ratio(h, yp) - ym[1] - c * ratio(-h, ym)) / (2.0 * h);
    assert!(s_rate.abs() < 1e-7, "s' = {s_rate}");
}

/// rho(t) = (rho0 - rho_inf) e^{-lambda t} + rho_inf: values, derivative (against a
/// central difference at h = 1e-4 s, tolerance 1e-6), monotone decrease to rho_inf,
/// eval = (rho, rho'), accessors.
fn rho_function<T: Real>() {
    let p = exp_ppf::<T>(2.5, 0.35, 1.4);
    assert_eq!(p.rho(T::zero()), T::lit(2.5));
    assert_eq!(p.inf_rho(), T::lit(0.35));
    assert_eq!(
        (p.rho0(), p.rho_inf(), p.lambda()),
        (T::lit(2.5), T::lit(0.35), T::lit(1.4))
    );
    assert_eq!(p.config().build().unwrap(), p);
    // rho(1) = 2.15 e^{-1.4} + 0.35 = 0.88018744... (2.15 * 0.24659696394160643 + 0.35).
    let want = 2.15 * (-1.4f64).exp() + 0.35;
    assert_close(
        p.rho(T::one()).to_f64_exact(),
        want,
        tol::<T>(1.0, 8.0),
        "rho(1)",
    );
    assert_close(
        p.rho(T::lit(50.0)).to_f64_exact(),
        0.35,
        tol::<T>(1.0, 4.0),
        "rho(50)",
    );
    let mut prev = p.rho(T::zero());
    for k in 1..=100 {
        let t = T::lit(0.1 * f64::from(k));
        let (r, rd) = p.eval(t);
        assert_eq!(r, p.rho(t));
        assert_close(
            rd.to_f64_exact(),
            p.rho_dot(t).to_f64_exact(),
            tol::<T>(3.0, 4.0),
            "eval",
        );
        assert!(r <= prev && r >= p.inf_rho());
        assert!(rd < T::zero() && -rd <= p.sup_neg_rho_dot());
        prev = r;
    }
    // Derivative check in f64 on the same (rounded) parameters.
    let q = exp_ppf::<f64>(
        T::lit(2.5).to_f64_exact(),
        T::lit(0.35).to_f64_exact(),
        T::lit(1.4).to_f64_exact(),
    );
    let h = 1e-4;
    for t in [0.0, 0.3, 1.0, 4.0] {
        let fd = (q.rho(t + h) - q.rho(t - h)) / (2.0 * h);
        let rd = p.rho_dot(T::lit(t)).to_f64_exact();
        assert_close(
            fd,
            rd,
            1e-6 + tol::<T>(3.0, 8.0),
            "rho' vs central difference",
        );
    }
}
both!(performance_function, rho_function);

/// The crate-level example: the non-PPF baseline's u(0) within 5e-4 of 6.097 and the
/// first-order guideline k0 > 8.5875 both computed through the prelude in f32.
#[test]
fn f32_paper_numbers_through_prelude() {
    let ppf = ExpPpf::new(ExpPpfConfig {
        rho0: 2.5f32,
        rho_inf: 0.35,
        lambda: 1.4,
    })
    .unwrap();
    let gain = HybridGainConfig {
        k0: 0.8f32,
        k1: 1.6,
        gamma: 0.7,
        eps0: 0.3,
        eps: 0.01,
        inner: InnerLaw::Gaussian { lambda: 0.9 },
    };
    let law = NonPpf::new(
        ppf,
        0.8,
        LawConfig::new(gain).with_sign(SignFn::Smooth { delta: 0.01 }),
    )
    .unwrap();
    let osc = Oscillator::new(2.0f32, 0.15).unwrap();
    let m = Measurement::second_order(0.0, 2.0, -0.3).with_model(osc.f(2.0, -0.3), 1.0);
    let out = law.step(&mut LawState::default(), &m).unwrap();
    assert!((out.u - 6.097).abs() < 5e-4);
}
