//! `PerformanceFunction::eval_seq` with a `PpfMemo`: the exponential PPF stepped at a
//! fixed rate advances rho by one multiplication between exact anchors. These tests
//! bound its error against the exact `eval`, check that it falls back to exact values
//! whenever the step is irregular or time goes backwards, and that f32 never uses it.

#[macro_use]
mod common;

use common::is_f32;
use ppsmc_core::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn ppf<T: Real>() -> ExpPpf<T> {
    ppsmc_core::paper::ppf().unwrap()
}

/// Relative difference, with a floor far below any envelope rate of interest: past
/// t ~ 500 s the paper's e^{-1.4 t} is subnormal and has no relative precision left.
fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-250)
}

/// On the grid t_k = k dt (10^6 steps of 1e-3 s, and 10^5 of 0.1 s with a slow
/// lambda and a wide envelope), in f64: rho and rho' within a relative
/// (64 + 4 lambda t) ulps of `eval` at every step, and within 1e-13 while lambda t <= 50
/// (the envelope has then settled to rho_inf within e^-50); bit-identical at least at
/// the anchors. In f32, bit-identical everywhere.
fn grid_matches_exact<T: Real>() {
    for (cfg, dt, n) in [
        (
            ExpPpfConfig {
                rho0: 2.5,
                rho_inf: 0.35,
                lambda: 1.4,
            },
            1e-3,
            1_000_000usize,
        ),
        (
            ExpPpfConfig {
                rho0: 40.0,
                rho_inf: 0.01,
                lambda: 0.05,
            },
            0.1,
            100_000,
        ),
    ] {
        let p = ExpPpf::new(ExpPpfConfig {
            rho0: T::lit(cfg.rho0),
            rho_inf: T::lit(cfg.rho_inf),
            lambda: T::lit(cfg.lambda),
        })
        .unwrap();
        let mut memo = PpfMemo::default();
        let (mut worst, mut worst_dot) = (0.0f64, 0.0f64);
        let mut exact = 0usize;
        for k in 0..n {
            let t = T::lit(k as f64 * dt);
            let (r, rd) = p.eval_seq(&mut memo, t);
            let (re, rde) = p.eval(t);
            if is_f32::<T>() {
                assert_eq!((r, rd), (re, rde), "k = {k}: f32 must be exact");
            }
            exact += usize::from((r, rd) == (re, rde));
            // e^{-lambda t} itself carries the rounding of its argument, |lambda t| ulps,
            // so the two evaluations may differ by that much more than the products'.
            let allow = (64.0 + 4.0 * cfg.lambda * k as f64 * dt) * f64::EPSILON;
            let (e, e_dot) = (
                rel(r.to_f64_exact(), re.to_f64_exact()),
                rel(rd.to_f64_exact(), rde.to_f64_exact()),
            );
            assert!(
                e.max(e_dot) <= allow,
                "k = {k}: {e:e} {e_dot:e} > {allow:e}"
            );
            if k as f64 * dt * cfg.lambda <= 50.0 {
                worst = worst.max(e);
                worst_dot = worst_dot.max(e_dot);
            }
        }
        println!(
            "dt {dt}: worst relative error (lambda t <= 50) rho {worst:.2e}, rho' {worst_dot:.2e}; {exact} of {n} bit-identical"
        );
        // At least the anchors (one call in 64) are exact.
        assert!(exact >= n / 64, "{exact} exact of {n}");
        assert!(worst <= 1e-13, "rho: {worst:e}");
        assert!(worst_dot <= 1e-13, "rho': {worst_dot:e}");
    }
}
both!(grid_matches_exact, grid_matches_exact);

/// Irregular steps (random jitter of 1 % of the step), a restart at t = 0 and steps
/// backwards: every value is exact, since the memo only ever applies a step it has seen.
#[test]
fn irregular_or_backward_times_are_exact() {
    let p = ppf::<f64>();
    let mut memo = PpfMemo::default();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut t = 0.0;
    for _ in 0..10_000 {
        t += 1e-3 * (1.0 + 0.01 * (2.0 * rng.random::<f64>() - 1.0));
        assert_eq!(p.eval_seq(&mut memo, t), p.eval(t), "jittered t = {t}");
    }
    for t in [0.0, 5.0, 4.0, 4.0, 3.999, -1.0] {
        assert_eq!(p.eval_seq(&mut memo, t), p.eval(t), "t = {t}");
    }
    // A regular grid after all that still goes through the fast path within 1e-13.
    for k in 0..1000 {
        let t = 2.0 + k as f64 * 0.01;
        assert!(rel(p.eval_seq(&mut memo, t).0, p.eval(t).0) <= 1e-13);
    }
}

/// A law stepped through a whole paper run with one `LawState` gives the same commands
/// as the same law stepped with a fresh state (no memo) every time, to 1e-12.
#[test]
fn law_with_memo_matches_law_without() {
    let law = ppsmc_core::paper::law::<f64>(LawKind::PpfAsWritten).unwrap();
    let osc = ppsmc_core::paper::oscillator::<f64>().unwrap();
    let mut st = LawState::default();
    let (mut e1, mut e2) = (2.0, -0.3);
    let mut worst = 0.0f64;
    for k in 0..10_000 {
        let t = k as f64 * 1e-3;
        let m = Measurement::second_order(t, e1, e2).with_model(osc.f(e1, e2), 1.0);
        let u = law.step(&mut st, &m).unwrap().u;
        let u0 = law.step(&mut LawState::default(), &m).unwrap().u;
        worst = worst.max((u - u0).abs());
        let d = 0.25 * (10.0 * t).sin();
        (e1, e2) = (e1 + 1e-3 * e2, e2 + 1e-3 * (osc.f(e1, e2) + u + d));
    }
    println!("max |u_memo - u_exact| = {worst:.2e}");
    assert!(worst <= 1e-12, "{worst:e}");
}
