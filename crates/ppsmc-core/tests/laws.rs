//! The control laws at the paper's operating points: hand-computed commands (the
//! non-PPF baseline's u(0) = 6.097, the paper's u_max), saturation, the run-time error
//! paths, the law-kind dispatch and the running state.
// Reference values are quoted with the digits mpmath gave, beyond f64's precision.
#![allow(clippy::excessive_precision)]

#[macro_use]
mod common;

use common::{assert_close, eps_of};
use ppsmc_core::prelude::*;

/// The paper's second-order PPF (2.5, 0.35, 1.4).
fn ppf<T: Real>() -> ExpPpf<T> {
    ExpPpf::new(ExpPpfConfig {
        rho0: T::lit(2.5),
        rho_inf: T::lit(0.35),
        lambda: T::lit(1.4),
    })
    .unwrap()
}

/// The paper's first-order PPF (4, 0.05, 4).
fn ppf_first<T: Real>() -> ExpPpf<T> {
    ExpPpf::new(ExpPpfConfig {
        rho0: T::lit(4.0),
        rho_inf: T::lit(0.05),
        lambda: T::lit(4.0),
    })
    .unwrap()
}

/// The paper's second-order law settings: k0 = 0.8, k1 = 1.6, gamma = 0.7, eps0 = 0.3,
/// eps = 0.01, Gaussian Lambda = 0.9, smoothed sign s / (|s| + 0.01).
fn paper_cfg<T: Real>() -> LawConfig<T> {
    LawConfig::new(HybridGainConfig {
        k0: T::lit(0.8),
        k1: T::lit(1.6),
        gamma: T::lit(0.7),
        eps0: T::lit(0.3),
        eps: T::lit(0.01),
        inner: InnerLaw::Gaussian {
            lambda: T::lit(0.9),
        },
    })
    .with_sign(SignFn::Smooth {
        delta: T::lit(0.01),
    })
}

/// The paper's first-order gain with k0 = 9.
fn first_cfg<T: Real>() -> LawConfig<T> {
    LawConfig::new(ppsmc_core::paper::first_order_gain(T::lit(9.0)))
}

/// The paper's second-order initial measurement e(0) = [2, -0.3] with the oscillator's
/// f (wn = 2, zeta = 0.15): f = -2 zeta wn e2 - wn^2 e1 = -7.82.
fn paper_ic<T: Real>(e1: f64, e2: f64) -> Measurement<T> {
    let osc = Oscillator::new(T::lit(2.0), T::lit(0.15)).unwrap();
    let (e1, e2) = (T::lit(e1), T::lit(e2));
    Measurement::second_order(T::zero(), e1, e2).with_model(osc.f(e1, e2), T::one())
}

fn step<T: Real, C: Controller<T>>(law: &C, m: &Measurement<T>) -> ControlOutput<T> {
    law.step(&mut LawState::default(), m).unwrap()
}

/// Tolerance on a hand-computed command: 1e-12 in f64, 32 eps relative in f32.
fn u_tol<T: Real>(u: f64) -> f64 {
    (32.0 * eps_of::<T>() * u.abs()).max(1e-12)
}

/// The non-PPF baseline at the paper's e(0) = [2, -0.3]: s = e2 + c e1 = 1.3,
/// G(1.3) = 1.977958954951684, u = wn^2 e1 + (2 zeta wn - c) e2 - G s/(|s| + 0.01)
/// = 6.0971399683685579 (mpmath); 6.097 to 3 decimals, the paper's u_max.
fn baseline_u0<T: Real>() {
    let law = NonPpf::new(ppf(), T::lit(0.8), paper_cfg()).unwrap();
    let out = step(&law, &paper_ic(2.0, -0.3));
    let u = out.u.to_f64_exact();
    assert!((u - 6.097).abs() < 5e-4, "u(0) = {u}");
    assert_close(u, 6.097_139_968_368_557_9, u_tol::<T>(6.1), "baseline u(0)");
    assert_close(out.s.to_f64_exact(), 1.3, 4.0 * eps_of::<T>(), "s(0)");
    assert_close(
        out.gain.to_f64_exact(),
        1.977_958_954_951_684,
        u_tol::<T>(2.0),
        "G(s(0))",
    );
    assert_eq!(out.region, Region::Outer);
    assert!(!out.saturated);
    assert_eq!(out.u, out.u_unsat);
    assert_eq!(out.rho, T::lit(2.5));
    assert_close(
        out.rho_dot.to_f64_exact(),
        -3.01,
        4.0 * eps_of::<T>() * 3.01,
        "rho'(0)",
    );
    // The baseline is odd in the state: e(0) -> -e(0) flips u.
    let out_neg = step(&law, &paper_ic(-2.0, 0.3));
    assert_eq!(out_neg.u, -out.u);
}
both!(baseline_u0_is_6_097, baseline_u0);

/// The as-written PPF law at e(0): Psi = e1/rho = 0.8, s = e2 + c Psi = 0.34,
/// u = wn^2 rho Psi + (2 zeta wn - c/rho) e2 + c rho'/rho Psi - G(s) sgn(s)
/// = 5.5571316718821620 (mpmath).
fn as_written_u0<T: Real>() {
    let law = PpfAsWritten::new(ppf(), T::lit(0.8), paper_cfg()).unwrap();
    let out = step(&law, &paper_ic(2.0, -0.3));
    assert_close(out.s.to_f64_exact(), 0.34, 8.0 * eps_of::<T>(), "s(0)");
    assert_close(
        out.u.to_f64_exact(),
        5.557_131_671_882_162,
        u_tol::<T>(5.6),
        "u(0)",
    );
    assert_eq!(out.region, Region::Outer);
}
both!(as_written_u0_hand_value, as_written_u0);

/// The barrier law at e(0): xi = erfinv(0.8) = 0.90619380243682322, s = e2 + c xi
/// = 0.42495504194945858, u = wn^2 e1 + 2 zeta wn e2 - c chi (e2 - rho' Psi) - G sgn(s)
/// = 4.8030522361184439 (mpmath).
fn barrier_u0<T: Real>() {
    let law = PpfBarrier::new(ppf(), T::lit(0.8), paper_cfg()).unwrap();
    let out = step(&law, &paper_ic(2.0, -0.3));
    let xi = out.xi.unwrap().to_f64_exact();
    assert_close(xi, 0.906_193_802_436_823_2, 4.0 * eps_of::<T>(), "xi(0)");
    assert_close(
        out.s.to_f64_exact(),
        0.424_955_041_949_458_6,
        8.0 * eps_of::<T>(),
        "s(0)",
    );
    assert_close(
        out.u.to_f64_exact(),
        4.803_052_236_118_443_9,
        u_tol::<T>(4.8),
        "u(0)",
    );
}
both!(barrier_u0_hand_value, barrier_u0);

/// The first-order law divides by g and cancels f: u(f, g) = (u(0, 1) - f) / g.
fn first_order_model<T: Real>() {
    let law = FirstOrderPpf::new(ppf_first(), first_cfg()).unwrap();
    for (t, x) in [(0.0, 3.0), (0.2, -1.0), (1.0, 0.01)] {
        let m = Measurement::first_order(T::lit(t), T::lit(x));
        let u0 = step(&law, &m).u.to_f64_exact();
        for (f, g) in [(0.5, 2.0), (-3.0, -0.25), (10.0, 1.0)] {
            let mm = m.with_model(T::lit(f), T::lit(g));
            let u = step(&law, &mm).u.to_f64_exact();
            let want = (u0 - f) / g;
            assert_close(
                u,
                want,
                8.0 * eps_of::<T>() * (u0.abs() + f.abs()) / g.abs(),
                "u(f, g)",
            );
        }
    }
}
both!(first_order_divides_by_g, first_order_model);

/// Saturation at the paper's matched peak u_max = 6.097: the baseline's u(0) = 6.09714
/// clamps to +6.097 (and the mirrored state to -6.097) with `saturated` set and u_unsat
/// kept; the surface and gain diagnostics are unchanged by the clamp.
fn saturation<T: Real>() {
    let lim = T::lit(6.097);
    let free = NonPpf::new(ppf(), T::lit(0.8), paper_cfg()).unwrap();
    let sat = NonPpf::new(ppf(), T::lit(0.8), paper_cfg().with_u_max(Some(lim))).unwrap();
    for (e1, e2, sign) in [(2.0, -0.3, 1.0), (-2.0, 0.3, -1.0)] {
        let m = paper_ic(e1, e2);
        let a = step(&free, &m);
        let b = step(&sat, &m);
        assert!(b.saturated);
        assert_eq!(b.u, T::lit(sign) * lim);
        assert_eq!(b.u_unsat, a.u);
        assert_close(
            b.u_unsat.to_f64_exact(),
            sign * 6.097_139_968_368_558,
            u_tol::<T>(6.1),
            "u_unsat",
        );
        assert_eq!((b.s, b.gain, b.region), (a.s, a.gain, a.region));
    }
    // A limit above |u| leaves the command alone, as does a limit equal to |u| (the
    // clamp is strict).
    for lim in [T::lit(6.1), step(&free, &paper_ic(2.0, -0.3)).u] {
        let law = NonPpf::new(ppf(), T::lit(0.8), paper_cfg().with_u_max(Some(lim))).unwrap();
        let out = step(&law, &paper_ic(2.0, -0.3));
        assert!(!out.saturated);
        assert_eq!(out.u, out.u_unsat);
    }
    assert_eq!(sat.core().u_max(), Some(lim));
    // Every law saturates the same way: the first-order law at x0 = 3 asks for about -17.
    let law = FirstOrderPpf::new(ppf_first(), first_cfg().with_u_max(Some(T::one()))).unwrap();
    let out = step(&law, &Measurement::first_order(T::zero(), T::lit(3.0)));
    assert!(out.saturated && out.u == -T::one() && out.u_unsat < T::lit(-16.0));
    for kind in [LawKind::PpfAsWritten, LawKind::PpfBarrier] {
        let law = Law::new(
            kind,
            ppf(),
            T::lit(0.8),
            paper_cfg().with_u_max(Some(T::lit(2.0))),
        )
        .unwrap();
        let out = step(&law, &paper_ic(2.0, -0.3));
        assert!(
            out.saturated && out.u == T::lit(2.0) && out.u_unsat > T::lit(4.0),
            "{kind:?}"
        );
    }
}
both!(saturation_clamps_to_u_max, saturation);

/// Outside the envelope: the laws that need xi (first-order, barrier) fail with
/// `OutsideEnvelope { ratio = |e1|/rho }`; the as-written and baseline laws stay defined
/// (they use e1/rho directly) and report no xi.
fn outside_envelope<T: Real>() {
    let fo = FirstOrderPpf::new(ppf_first(), first_cfg()).unwrap();
    // x0 = 4.0 and 4.5 with rho0 = 4 (docs/paper-notes.md#claim-1): infeasible.
    for (x, ratio) in [(4.0, 1.0), (4.5, 1.125), (-6.0, 1.5)] {
        let e = fo
            .step(
                &mut LawState::default(),
                &Measurement::first_order(T::zero(), T::lit(x)),
            )
            .unwrap_err();
        match e {
            StepError::OutsideEnvelope { ratio: r, rho } => {
                assert_close(r, ratio, 4.0 * eps_of::<T>(), "ratio");
                // The first-order PPF at t = 0: rho0 = 4.
                assert_close(rho, 4.0, 4.0 * eps_of::<T>(), "rho");
            }
            other => panic!("x = {x}: {other:?}"),
        }
    }
    let barrier = PpfBarrier::new(ppf(), T::lit(0.8), paper_cfg()).unwrap();
    let e = barrier
        .step(&mut LawState::default(), &paper_ic(2.5, 0.0))
        .unwrap_err();
    assert_eq!(
        e,
        StepError::OutsideEnvelope {
            ratio: 1.0,
            rho: 2.5
        }
    );
    for kind in [LawKind::PpfAsWritten, LawKind::NonPpf] {
        let law = Law::new(kind, ppf(), T::lit(0.8), paper_cfg()).unwrap();
        let out = step(&law, &paper_ic(7.5, 0.0));
        assert!(out.u.is_finite() && out.xi.is_none(), "{kind:?}: {out:?}");
        // As written: s = e2 + c e1/rho = 0.8 * 3 = 2.4; baseline: s = 0.8 * 7.5 = 6.
        let s = if kind == LawKind::NonPpf { 6.0 } else { 2.4 };
        assert_close(
            out.s.to_f64_exact(),
            s,
            8.0 * eps_of::<T>() * s,
            "s outside",
        );
    }
}
both!(outside_envelope_behaviour, outside_envelope);

/// A command that overflows is `NonFiniteOutput`, never an infinite u.
fn non_finite_output<T: Real>() {
    let big = T::max_value() / T::lit(4.0);
    let law = NonPpf::new(ppf(), T::lit(0.8), paper_cfg()).unwrap();
    let m =
        Measurement::second_order(T::zero(), T::zero(), big).with_model(T::zero(), T::lit(1e-9));
    assert_eq!(
        law.step(&mut LawState::default(), &m),
        Err(StepError::NonFiniteOutput)
    );
    let law = PpfBarrier::new(ppf(), T::lit(0.8), paper_cfg()).unwrap();
    let e1 = T::lit(2.5) - T::lit(2.5) * T::epsilon();
    let m = Measurement::second_order(T::zero(), e1, big);
    assert_eq!(
        law.step(&mut LawState::default(), &m),
        Err(StepError::NonFiniteOutput)
    );
}
both!(overflow_is_non_finite_output, non_finite_output);

/// `Law` dispatches to the same computation as the concrete laws; kinds and names.
fn dispatch<T: Real>() {
    let cfg = paper_cfg::<T>();
    let c = T::lit(0.8);
    let m = paper_ic::<T>(1.2, 0.4);
    let direct = [
        step(&FirstOrderPpf::new(ppf(), cfg).unwrap(), &m),
        step(&PpfAsWritten::new(ppf(), c, cfg).unwrap(), &m),
        step(&NonPpf::new(ppf(), c, cfg).unwrap(), &m),
        step(&PpfBarrier::new(ppf(), c, cfg).unwrap(), &m),
    ];
    let kinds = [
        (LawKind::FirstOrderPpf, "first_order_ppf", false),
        (LawKind::PpfAsWritten, "ppf_as_written", true),
        (LawKind::NonPpf, "non_ppf", true),
        (LawKind::PpfBarrier, "ppf_barrier", true),
    ];
    for ((kind, name, second), want) in kinds.into_iter().zip(direct) {
        let law = Law::new(kind, ppf(), c, cfg).unwrap();
        assert_eq!(law.kind(), kind);
        assert_eq!(kind.name(), name);
        assert_eq!(kind.second_order(), second);
        assert_eq!(step(&law, &m), want, "{kind:?}");
        assert_eq!(law.core().gain().config(), &cfg.gain);
        assert_eq!(law.core().sign(), cfg.sign);
        assert_eq!(law.core().u_max(), None);
    }
    let l = PpfBarrier::new(ppf(), c, cfg).unwrap();
    assert_eq!((l.c(), l.ppf().rho0()), (c, T::lit(2.5)));
    let l = PpfAsWritten::new(ppf(), c, cfg).unwrap();
    assert_eq!((l.c(), l.ppf().lambda()), (c, T::lit(1.4)));
    assert_eq!(NonPpf::new(ppf(), c, cfg).unwrap().c(), c);
    assert_eq!(
        FirstOrderPpf::new(ppf(), cfg).unwrap().ppf().rho_inf(),
        T::lit(0.35)
    );
}
both!(law_dispatch, dispatch);

/// `LawState` counts steps and records the first time |s| <= eps (and only the first).
fn law_state<T: Real>() {
    let law = NonPpf::new(ppf(), T::lit(0.8), paper_cfg()).unwrap();
    let mut st = LawState::default();
    assert_eq!((st.steps, st.tube_entry), (0, None));
    // Outer (s = 1.3), then inner (s = 0.005), then outer, then inner again.
    let seq = [
        (0.0, 2.0, -0.3),
        (0.5, 0.1, -0.075),
        (1.0, 1.0, 0.0),
        (1.5, 0.0, 0.001),
    ];
    let regions = [Region::Outer, Region::Inner, Region::Outer, Region::Inner];
    for (k, ((t, e1, e2), region)) in seq.into_iter().zip(regions).enumerate() {
        let m = Measurement::second_order(T::lit(t), T::lit(e1), T::lit(e2));
        let out = law.step(&mut st, &m).unwrap();
        assert_eq!(out.region, region, "step {k}");
        assert_eq!(st.steps, k as u64 + 1);
        assert_eq!(st.tube_entry, if k == 0 { None } else { Some(T::lit(0.5)) });
    }
}
both!(law_state_records_tube_entry, law_state);

/// The oscillator model f = -2 zeta wn e2 - wn^2 e1 and its accessors.
fn oscillator<T: Real>() {
    let osc = Oscillator::new(T::lit(2.0), T::lit(0.15)).unwrap();
    assert_eq!((osc.wn(), osc.zeta()), (T::lit(2.0), T::lit(0.15)));
    assert_close(
        osc.f(T::lit(2.0), T::lit(-0.3)).to_f64_exact(),
        -7.82,
        8.0 * eps_of::<T>() * 8.0,
        "f",
    );
    assert_eq!(osc.f(T::zero(), T::zero()), T::zero());
    let undamped = Oscillator::new(T::lit(3.0), T::zero()).unwrap();
    assert_eq!(undamped.f(T::one(), T::lit(5.0)), T::lit(-9.0));
}
both!(oscillator_model, oscillator);
