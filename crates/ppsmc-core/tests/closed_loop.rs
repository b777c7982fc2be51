//! The closed-loop identities the laws are built to produce, checked numerically from
//! each controller's own output by finite differences along the plant's flow:
//!
//! - first order (`eq:xi_cl`): xi' = -G_hyb(xi) sgn(xi) + chi d on x' = f + g u + d;
//! - second order (`eq:sdot_closed`): s' = -G_hyb(s) sgn(s) + d on e1' = e2,
//!   e2' = f + g u + d, with s each law's own surface.
//!
//! The controller runs in `T` (f32 or f64); the plant, the surface and the finite
//! differences are in f64 on the same (rounded) parameters, so the f32 runs check that
//! the f32 command is the right one to f32 precision. The command u is held over the
//! difference interval, as under a zero-order hold.
//!
//! Steps and tolerances: h = 1e-6 s. Each identity is checked twice: by the forward
//! difference (y(t+h) - y(t)) / h along an Euler step, and by the central difference
//! (y(t+h) - y(t-h)) / 2h along the exact flow with u held (one RK4 step of +-h). Each
//! must match the expected value within base (1 + |expected|) + 2 |D(h) - D(2h)| +
//! rounding, with base = 1e-5 (forward) and 1e-7 (central). The middle term is a
//! multiple of the Richardson estimate of the truncation error (h/2 y'' forward, h^2/6
//! y''' central; 2x and 6x the estimate): near the boundary of a narrow envelope y''
//! reaches ~1e5 and no fixed tolerance would do, while a wrong command would leave D(h)
//! and D(2h) agreeing on the wrong value. The rounding term allows for the controller's
//! arithmetic in T: 64 eps_T times the sum of the magnitudes of the terms of the law
//! (times 1 + 2 xi^2 where xi enters through chi).
// Reference values are quoted with the digits mpmath gave, beyond f64's precision.
#![allow(clippy::excessive_precision)]

#[macro_use]
mod common;

use common::{eps_of, rk4_1, rk4_2};
use ppsmc_core::prelude::*;

const H: f64 = 1e-6;
const TOL_FORWARD: f64 = 1e-5;
const TOL_CENTRAL: f64 = 1e-7;
/// Disturbance values tried (constant over the difference interval): 0, the paper's
/// amplitude 0.25 and its negative.
const DS: [f64; 3] = [0.0, 0.25, -0.25];

/// Rounds a parameter to T and back, so the f64 plant uses exactly the controller's
/// parameter values.
fn r<T: Real>(v: f64) -> f64 {
    T::lit(v).to_f64_exact()
}

fn ppf_pair<T: Real>(rho0: f64, rho_inf: f64, lambda: f64) -> (ExpPpf<T>, ExpPpf<f64>) {
    let t = ExpPpf::new(ExpPpfConfig {
        rho0: T::lit(rho0),
        rho_inf: T::lit(rho_inf),
        lambda: T::lit(lambda),
    })
    .unwrap();
    let c = ExpPpf::new(ExpPpfConfig {
        rho0: r::<T>(rho0),
        rho_inf: r::<T>(rho_inf),
        lambda: r::<T>(lambda),
    })
    .unwrap();
    (t, c)
}

/// The paper's first-order gain with k0 = 9 (> dbar_xi(xi0) = 8.5875).
fn first_order_gain<T: Real>() -> HybridGainConfig<T> {
    ppsmc_core::paper::first_order_gain(T::lit(9.0))
}

/// The paper's second-order gain.
fn second_order_gain<T: Real>() -> HybridGainConfig<T> {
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
}

/// A known first-order model x' = f(x) + g(x) u + d, in f64 (for the plant) and T (for
/// the measurement).
#[derive(Clone, Copy)]
struct FoModel {
    name: &'static str,
    f: fn(f64) -> f64,
    g: fn(f64) -> f64,
}

const FO_MODELS: [FoModel; 3] = [
    FoModel {
        name: "paper: f = 0, g = 1",
        f: |_| 0.0,
        g: |_| 1.0,
    },
    FoModel {
        name: "f = -x^3, g = 2 + sin x",
        f: |x| -x * x * x,
        g: |x| 2.0 + x.sin(),
    },
    FoModel {
        name: "f = 3 cos x, g = -0.5 - x^2",
        f: |x| 3.0 * x.cos(),
        g: |x| -0.5 - x * x,
    },
];

/// Forward and central differences of y along the flow at steps h and 2h.
struct Diffs {
    /// (y(t+h) - y(t)) / h along an Euler step; at h and at 2h.
    fwd: [f64; 2],
    /// (y(t+h) - y(t-h)) / 2h along the exact flow; at h and at 2h.
    cen: [f64; 2],
}

impl Diffs {
    /// `euler(h)` and `flow(h)` give y at t + h (h may be negative) by an Euler step and
    /// by the exact flow; `y0` is y(t).
    fn new(y0: f64, euler: impl Fn(f64) -> f64, flow: impl Fn(f64) -> f64) -> Self {
        let fwd = |h: f64| (euler(h) - y0) / h;
        let cen = |h: f64| (flow(h) - flow(-h)) / (2.0 * h);
        Self {
            fwd: [fwd(H), fwd(2.0 * H)],
            cen: [cen(H), cen(2.0 * H)],
        }
    }

    /// The allowed |D(h) - want| for the forward and the central difference.
    fn tolerances(&self, want: f64, round: f64) -> (f64, f64) {
        let scale = 1.0 + want.abs();
        (
            TOL_FORWARD * scale + 2.0 * (self.fwd[0] - self.fwd[1]).abs() + round,
            TOL_CENTRAL * scale + 2.0 * (self.cen[0] - self.cen[1]).abs() + round,
        )
    }
}

/// Worst observed errors relative to their tolerance, for a report at the end.
#[derive(Default)]
struct Worst {
    fwd: f64,
    cen: f64,
    n: usize,
}

impl Worst {
    #[track_caller]
    fn check(&mut self, what: &str, d: &Diffs, want: f64, round: f64) {
        let (tf, tc) = d.tolerances(want, round);
        let (fwd, cen) = (d.fwd[0], d.cen[0]);
        assert!(
            (fwd - want).abs() <= tf,
            "{what}: forward difference {fwd:.12e} vs {want:.12e} (|diff| {:.3e} > {tf:.3e})",
            (fwd - want).abs()
        );
        assert!(
            (cen - want).abs() <= tc,
            "{what}: central difference {cen:.12e} vs {want:.12e} (|diff| {:.3e} > {tc:.3e})",
            (cen - want).abs()
        );
        self.fwd = self.fwd.max((fwd - want).abs() / tf);
        self.cen = self.cen.max((cen - want).abs() / tc);
        self.n += 1;
    }
}

/// xi' = -G sgn(xi) + chi d for the first-order law, over PPFs, models, states (as
/// fractions q of rho(t), covering the outer region, the tube boundary region and the
/// inner tube), times, disturbances and sign functions.
fn first_order_identity<T: Real>() {
    let mut worst = Worst::default();
    let signs = [
        SignFn::Hard,
        SignFn::Smooth {
            delta: T::lit(0.01),
        },
    ];
    for (rho0, rho_inf, lambda) in [(4.0, 0.05, 4.0), (2.5, 0.35, 1.4)] {
        let (ppf_t, ppf) = ppf_pair::<T>(rho0, rho_inf, lambda);
        for sign in signs {
            let law = FirstOrderPpf::new(ppf_t, LawConfig::new(first_order_gain()).with_sign(sign))
                .unwrap();
            for model in FO_MODELS {
                for t in [0.0, 0.3, 1.0, 2.5] {
                    for q in [0.75, -0.9, 0.5, -0.2, 0.1, 0.05, -0.01, 0.995] {
                        let x = T::lit(q * ppf.rho(t)).to_f64_exact();
                        let (f, g) = ((model.f)(x), (model.g)(x));
                        let m = Measurement::first_order(T::lit(t), T::lit(x))
                            .with_model(T::lit(f), T::lit(g));
                        let out = law.step(&mut LawState::default(), &m).unwrap();
                        let u = out.u.to_f64_exact();
                        assert!(!out.saturated && out.u == out.u_unsat);
                        let xi0 = out.xi.unwrap().to_f64_exact();
                        assert_eq!(out.s, out.xi.unwrap(), "s is xi for the first-order law");
                        let rho = out.rho.to_f64_exact();
                        let chi0 = chi(xi0, rho);
                        let sw = (out.gain * sign.eval(out.s)).to_f64_exact();
                        let xi_at = |t: f64, x: f64| xi_from_x(x, ppf.rho(t)).unwrap();
                        for d in DS {
                            let rhs = |y: f64| (model.f)(y) + (model.g)(y) * u + d;
                            let want = -sw + chi0 * d;
                            let diffs = Diffs::new(
                                xi_at(t, x),
                                |h| xi_at(t + h, x + h * rhs(x)),
                                |h| xi_at(t + h, rk4_1(x, h, rhs)),
                            );
                            // Rounding in T: the terms of xi' = chi (f + g u + d - rho' Psi).
                            let psi = x / rho;
                            let terms = out.gain.to_f64_exact()
                                + chi0 * (f.abs() + (g * u).abs() + (ppf.rho_dot(t) * psi).abs());
                            let round = 64.0 * eps_of::<T>() * terms * (1.0 + 2.0 * xi0 * xi0);
                            let what = format!(
                                "{} t={t} q={q} d={d} {sign:?} rho0={rho0}: xi={xi0}",
                                model.name
                            );
                            worst.check(&what, &diffs, want, round);
                        }
                    }
                }
            }
        }
    }
    assert!(worst.n > 1000);
    eprintln!(
        "first order: {} checks, worst forward {:.2} and central {:.2} of tolerance",
        worst.n, worst.fwd, worst.cen
    );
}
both!(first_order_xi_dot, first_order_identity);

/// The three second-order laws with their surfaces.
#[derive(Clone, Copy, Debug, PartialEq)]
enum So {
    AsWritten,
    NonPpf,
    Barrier,
}

impl So {
    fn kind(self) -> LawKind {
        match self {
            So::AsWritten => LawKind::PpfAsWritten,
            So::NonPpf => LawKind::NonPpf,
            So::Barrier => LawKind::PpfBarrier,
        }
    }
    /// The law's surface in f64: as written s = e2 + c e1 / rho(t); baseline
    /// s = e2 + c e1; barrier s = e2 + c xi.
    fn surface(self, ppf: &ExpPpf<f64>, c: f64, t: f64, e1: f64, e2: f64) -> f64 {
        match self {
            So::AsWritten => e2 + c * e1 / ppf.rho(t),
            So::NonPpf => e2 + c * e1,
            So::Barrier => e2 + c * xi_from_x(e1, ppf.rho(t)).unwrap(),
        }
    }
    /// The e2 that puts (t, e1) on s = target.
    fn e2_for(self, ppf: &ExpPpf<f64>, c: f64, t: f64, e1: f64, target: f64) -> f64 {
        target - self.surface(ppf, c, t, e1, 0.0)
    }
    /// |d/dt (s - e2)|-sized term, for the rounding allowance.
    fn surface_term(self, ppf: &ExpPpf<f64>, c: f64, t: f64, e1: f64, e2: f64) -> f64 {
        let rho = ppf.rho(t);
        let inner = e2.abs() + (ppf.rho_dot(t) * e1 / rho).abs();
        match self {
            So::AsWritten => c / rho * inner,
            So::NonPpf => c * e2.abs(),
            So::Barrier => c * chi(xi_from_x(e1, rho).unwrap(), rho) * inner,
        }
    }
}

/// A second-order input gain g(e1) to divide by (the paper's is 1).
#[derive(Clone, Copy)]
struct SoGain {
    name: &'static str,
    g: fn(f64) -> f64,
}

const SO_GAINS: [SoGain; 2] = [
    SoGain {
        name: "g = 1",
        g: |_| 1.0,
    },
    SoGain {
        name: "g = 1.5 + 0.5 cos e1",
        g: |e1| 1.5 + 0.5 * e1.cos(),
    },
];

/// s' = -G sgn(s) + d for the as-written, baseline and barrier laws on the paper's
/// oscillator (wn = 2, zeta = 0.15, f = Oscillator::f), over states placed on chosen
/// values of each law's own surface (outer and inner region, both signs).
fn second_order_identity<T: Real>() {
    let mut worst = Worst::default();
    let (ppf_t, ppf) = ppf_pair::<T>(2.5, 0.35, 1.4);
    let osc_t = Oscillator::new(T::lit(2.0), T::lit(0.15)).unwrap();
    let osc = Oscillator::new(r::<T>(2.0), r::<T>(0.15)).unwrap();
    let c = r::<T>(0.8);
    let signs = [
        SignFn::Hard,
        SignFn::Smooth {
            delta: T::lit(0.01),
        },
    ];
    for so in [So::AsWritten, So::NonPpf, So::Barrier] {
        for sign in signs {
            let cfg = LawConfig::new(second_order_gain()).with_sign(sign);
            let law = Law::new(so.kind(), ppf_t, T::lit(0.8), cfg).unwrap();
            for gm in SO_GAINS {
                for t in [0.0, 0.4, 1.5, 4.0] {
                    for q in [0.8, -0.6, 0.3, -0.05, 0.97] {
                        for target in [1.3, -0.7, 0.2, 0.004, -0.006, 0.05] {
                            let e1 = T::lit(q * ppf.rho(t)).to_f64_exact();
                            let e2 = T::lit(so.e2_for(&ppf, c, t, e1, target)).to_f64_exact();
                            let (e1t, e2t) = (T::lit(e1), T::lit(e2));
                            let g = (gm.g)(e1);
                            let m = Measurement::second_order(T::lit(t), e1t, e2t)
                                .with_model(osc_t.f(e1t, e2t), T::lit(g));
                            let out = law.step(&mut LawState::default(), &m).unwrap();
                            let s0 = so.surface(&ppf, c, t, e1, e2);
                            let s_tol = 1e-12 + 16.0 * eps_of::<T>() * (1.0 + e2.abs() + 10.0);
                            assert!(
                                (out.s.to_f64_exact() - s0).abs() <= s_tol,
                                "{so:?}: law's s {} vs surface {s0}",
                                out.s
                            );
                            let u = out.u.to_f64_exact();
                            let sw = (out.gain * sign.eval(out.s)).to_f64_exact();
                            let s_at = |t: f64, y: [f64; 2]| so.surface(&ppf, c, t, y[0], y[1]);
                            for d in DS {
                                let rhs =
                                    |y: [f64; 2]| [y[1], osc.f(y[0], y[1]) + (gm.g)(y[0]) * u + d];
                                let want = -sw + d;
                                let y0 = [e1, e2];
                                let k = rhs(y0);
                                let diffs = Diffs::new(
                                    s_at(t, y0),
                                    |h| s_at(t + h, [e1 + h * k[0], e2 + h * k[1]]),
                                    |h| s_at(t + h, rk4_2(y0, h, rhs)),
                                );
                                let xi = xi_from_x(e1, ppf.rho(t)).unwrap();
                                let terms = osc.f(e1, e2).abs()
                                    + (g * u).abs()
                                    + out.gain.to_f64_exact()
                                    + so.surface_term(&ppf, c, t, e1, e2);
                                let round = 64.0 * eps_of::<T>() * terms * (1.0 + 2.0 * xi * xi);
                                let what = format!(
                                    "{so:?} {} {sign:?} t={t} e1={e1} e2={e2} s={s0} d={d}",
                                    gm.name
                                );
                                worst.check(&what, &diffs, want, round);
                            }
                        }
                    }
                }
            }
        }
    }
    assert!(worst.n > 1000);
    eprintln!(
        "second order: {} checks, worst forward {:.2} and central {:.2} of tolerance",
        worst.n, worst.fwd, worst.cen
    );
}
both!(second_order_s_dot, second_order_identity);

/// The same first-order identity with the state held fixed and time advanced: on the
/// envelope's own motion alone (x' = 0 needs u = -d with f = 0, g = 1), the law's
/// rho' Psi term is what cancels the shrinking envelope. Checked at the paper's
/// first-order x0 = 3, rho0 = 4 (xi0 = erfinv(0.75)) without disturbance.
fn first_order_paper_ic<T: Real>() {
    let (ppf_t, ppf) = ppf_pair::<T>(4.0, 0.05, 4.0);
    let law = FirstOrderPpf::new(ppf_t, LawConfig::new(first_order_gain())).unwrap();
    let out = law
        .step(
            &mut LawState::default(),
            &Measurement::first_order(T::zero(), T::lit(3.0)),
        )
        .unwrap();
    let xi0 = out.xi.unwrap().to_f64_exact();
    assert!((xi0 - 0.813_419_847_597_618_5).abs() <= 4.0 * eps_of::<T>());
    assert_eq!(out.region, Region::Outer);
    // u = rho' Psi - G / chi: rho'(0) = -4 * 3.95 = -15.8, Psi = 0.75,
    // G = 9 + 1.9 xi0^0.7 / (0.6^0.7 + xi0^0.7), 1/chi = (2/sqrt(pi)) 4 e^{-xi0^2}.
    let x0: f64 = 0.813_419_847_597_618_5;
    let g = 9.0 + 1.9 * x0.powf(0.7) / (0.6f64.powf(0.7) + x0.powf(0.7));
    let inv = 2.0 / core::f64::consts::PI.sqrt() * 4.0 * (-x0 * x0).exp();
    let want = -15.8 * 0.75 - g * inv;
    let tol = 64.0 * eps_of::<T>() * want.abs();
    assert!(
        (out.u.to_f64_exact() - want).abs() <= tol,
        "u(0) = {} want {want}",
        out.u
    );
    // And the closed loop xi' = -G (no disturbance) by central difference.
    let u = out.u.to_f64_exact();
    let xp = 3.0 + H * u;
    let xm = 3.0 - H * u;
    let cen =
        (xi_from_x(xp, ppf.rho(H)).unwrap() - xi_from_x(xm, ppf.rho(-H)).unwrap()) / (2.0 * H);
    let round = 64.0 * eps_of::<T>() * (g + chi(x0, 4.0) * (u.abs() + 11.85)) * 3.0;
    assert!(
        (cen + g).abs() <= TOL_CENTRAL * (1.0 + g) + round,
        "xi' = {cen}, want {}",
        -g
    );
}
both!(first_order_at_paper_initial_condition, first_order_paper_ic);

/// Negative control: the checks above are sharp enough to see a command that is off by
/// 1e-4 (relative, first order at the paper's x0 = 3) or 1e-3 (absolute, each
/// second-order law at the paper's e(0)); the central difference flags both by a
/// factor > 10, the forward difference the second-order ones.
#[test]
fn perturbed_command_is_detected() {
    let (_, ppf) = ppf_pair::<f64>(4.0, 0.05, 4.0);
    let law = FirstOrderPpf::new(ppf, LawConfig::new(first_order_gain())).unwrap();
    let out = law
        .step(
            &mut LawState::default(),
            &Measurement::first_order(0.0, 3.0),
        )
        .unwrap();
    let want = -out.gain;
    let xi_at = |t: f64, x: f64| xi_from_x(x, ppf.rho(t)).unwrap();
    for (u, bad) in [(out.u, false), (out.u * (1.0 + 1e-4), true)] {
        let d = Diffs::new(
            xi_at(0.0, 3.0),
            |h| xi_at(h, 3.0 + h * u),
            |h| xi_at(h, 3.0 + h * u),
        );
        let (_, tc) = d.tolerances(want, 0.0);
        let err = (d.cen[0] - want).abs();
        if bad {
            assert!(
                err > 10.0 * tc,
                "perturbed u not detected: {err:.3e} vs {tc:.3e}"
            );
        } else {
            assert!(err <= tc);
        }
    }

    let (_, ppf) = ppf_pair::<f64>(2.5, 0.35, 1.4);
    let osc = Oscillator::new(2.0, 0.15).unwrap();
    for so in [So::AsWritten, So::NonPpf, So::Barrier] {
        let law = Law::new(so.kind(), ppf, 0.8, LawConfig::new(second_order_gain())).unwrap();
        let m = Measurement::second_order(0.0, 2.0, -0.3).with_model(osc.f(2.0, -0.3), 1.0);
        let out = law.step(&mut LawState::default(), &m).unwrap();
        let want = -out.gain * out.s.signum();
        let s_at = |t: f64, y: [f64; 2]| so.surface(&ppf, 0.8, t, y[0], y[1]);
        for (u, bad) in [(out.u, false), (out.u + 1e-3, true)] {
            let rhs = |y: [f64; 2]| [y[1], osc.f(y[0], y[1]) + u];
            let k = rhs([2.0, -0.3]);
            let d = Diffs::new(
                s_at(0.0, [2.0, -0.3]),
                |h| s_at(h, [2.0 + h * k[0], -0.3 + h * k[1]]),
                |h| s_at(h, rk4_2([2.0, -0.3], h, rhs)),
            );
            let (tf, tc) = d.tolerances(want, 0.0);
            let (ef, ec) = ((d.fwd[0] - want).abs(), (d.cen[0] - want).abs());
            if bad {
                assert!(
                    ec > 10.0 * tc && ef > tf,
                    "{so:?}: {ef:.3e}/{tf:.3e}, {ec:.3e}/{tc:.3e}"
                );
            } else {
                assert!(ec <= tc && ef <= tf, "{so:?}");
            }
        }
    }
}
