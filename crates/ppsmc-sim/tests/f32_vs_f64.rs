//! The f32 controller on the f64 plant versus the all-f64 loop, for the paper's
//! second-order scenario (oscillator wn = 2, zeta = 0.15, e(0) = [2, -0.3], PPF
//! (2.5, 0.35, 1.4), the paper's gains, u_max = 6.097, d = 0.25 sin(10 t), T = 10 s,
//! dt = 1e-3, Euler).
//!
//! The f32 loop models a firmware controller: it is given t, e1 and e2 rounded to f32,
//! evaluates its own f32 copy of the plant model f(e1, e2), and its f32 command is
//! applied to the f64 plant. The metrics of both runs use the f64 state and the f64
//! envelope, so they measure what the plant did.
//!
//! `cargo test -p ppsmc-sim --test f32_vs_f64 -- --nocapture` prints the figures.

use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::*;
use ppsmc_sim::simulate::advance;

fn paper_law<T: Real>(kind: LawKind, c: f64) -> Law<T, ExpPpf<T>> {
    let ppf = ExpPpf::new(ExpPpfConfig {
        rho0: T::lit(2.5),
        rho_inf: T::lit(0.35),
        lambda: T::lit(1.4),
    })
    .unwrap();
    let gain = HybridGainConfig {
        k0: T::lit(0.8),
        k1: T::lit(1.6),
        gamma: T::lit(0.7),
        eps0: T::lit(0.3),
        eps: T::lit(0.01),
        inner: InnerLaw::Gaussian {
            lambda: T::lit(0.9),
        },
    };
    let lc = LawConfig::new(gain)
        .with_sign(SignFn::Smooth {
            delta: T::lit(0.01),
        })
        .with_u_max(Some(T::lit(6.097)));
    Law::new(kind, ppf, T::lit(c), lc).unwrap()
}

/// The command sequence and metrics of one run whose controller works in `T`.
fn run<T: Real>(kind: LawKind, c: f64, to_t: impl Fn(f64) -> T) -> (Vec<f64>, Metrics) {
    let law = paper_law::<T>(kind, c);
    let ppf64 = ExpPpf::new(ExpPpfConfig {
        rho0: 2.5,
        rho_inf: 0.35,
        lambda: 1.4,
    })
    .unwrap();
    let model = Oscillator::<T>::new(T::lit(2.0), T::lit(0.15)).unwrap();
    let plant = OscillatorPlant::new(2.0, 0.15).unwrap();
    let dist = Signal::paper();
    let cfg = SimConfig::default();
    let (n, dt) = (cfg.steps(), cfg.dt);
    let mut acc = MetricsAcc::new(0.01);
    let mut us = Vec::with_capacity(n + 1);
    let mut st = LawState::default();
    // The f64 envelope of the metrics and d(t_k), read on the grid as the library does.
    let mut memo = PpfMemo::default();
    let mut d_grid = dist.on_grid(dt);
    let mut x = [2.0, -0.3];
    for k in 0..=n {
        let t = k as f64 * dt;
        let (e1, e2) = (to_t(x[0]), to_t(x[1]));
        let m = Measurement::second_order(to_t(t), e1, e2).with_model(model.f(e1, e2), T::one());
        let out = law.step(&mut st, &m).unwrap_or_else(|e| {
            panic!(
                "{} ({}): {e:?} at t = {t}",
                kind.name(),
                core::any::type_name::<T>()
            )
        });
        let u = out.u.to_f64_exact();
        let d = d_grid.next_value();
        acc.record(&Row {
            t,
            e1: x[0],
            e2: x[1],
            u,
            u_unsat: out.u_unsat.to_f64_exact(),
            s: out.s.to_f64_exact(),
            xi: out.xi.map(Real::to_f64_exact),
            rho: ppf64.eval_seq(&mut memo, t).0,
            gain: out.gain.to_f64_exact(),
            region: out.region,
            saturated: out.saturated,
            d,
        });
        us.push(u);
        if k < n {
            x = advance(Integrator::Euler, &plant, &dist, t, &x, u, d, dt);
        }
    }
    (us, acc.finish())
}

struct Diff {
    du: f64,
    du_t: f64,
    metrics: [(&'static str, f64, f64); 6],
}

fn compare(kind: LawKind, c: f64) -> Diff {
    let (u64s, m64) = run::<f64>(kind, c, |v| v);
    // The hand-written f64 loop is the library's loop: same metrics, bit for bit.
    let mut acc = MetricsAcc::new(0.01);
    let stop = simulate_into(
        &OscillatorPlant::new(2.0, 0.15).unwrap(),
        &paper_law::<f64>(kind, c),
        &Signal::paper(),
        [2.0, -0.3],
        &SimConfig::default(),
        &mut acc,
    );
    assert!(stop.completed());
    assert_eq!(
        acc.finish(),
        m64,
        "{}: hand loop != simulate_into",
        kind.name()
    );
    let (u32s, m32) = run::<f32>(kind, c, |v| v as f32);
    assert_eq!(u64s.len(), u32s.len());
    let (mut du, mut k_max) = (0.0f64, 0usize);
    for (k, (a, b)) in u64s.iter().zip(&u32s).enumerate() {
        if (a - b).abs() > du {
            du = (a - b).abs();
            k_max = k;
        }
    }
    let pick = |m: &Metrics| [m.j_u, m.j_peak, m.j_viol, m.iae, m.ise, m.peak_u];
    let names = ["J_u", "J_peak", "J_viol", "IAE", "ISE", "peak_u"];
    let (a, b) = (pick(&m64), pick(&m32));
    let metrics = core::array::from_fn(|i| (names[i], a[i], b[i]));
    let d = Diff {
        du,
        du_t: k_max as f64 * 1e-3,
        metrics,
    };
    println!(
        "{} c={c}: max |u_f32 - u_f64| = {:.3e} at t = {:.3} s",
        kind.name(),
        d.du,
        d.du_t
    );
    for (name, a, b) in d.metrics {
        println!(
            "    {name:7} f64 {a:.9}  f32 {b:.9}  |diff| {:.3e}  rel {:.3e}",
            (a - b).abs(),
            (a - b).abs() / a.abs().max(1e-300)
        );
    }
    d
}

fn rel(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a - b).abs() / a.abs().max(b.abs())
    }
}

/// The paper's two laws: the f32 controller reproduces the f64 loop's command to within
/// 2e-4 (measured: 9.5e-6 non-PPF, 2.2e-5 PPF as written) and every metric to a relative
/// 1e-6 (measured: at most 8e-8).
#[test]
fn f32_controller_matches_f64_on_the_paper_scenario() {
    for kind in [LawKind::NonPpf, LawKind::PpfAsWritten] {
        let d = compare(kind, 0.8);
        assert!(d.du < 2e-4, "{}: max |du| = {:e}", kind.name(), d.du);
        for (name, a, b) in d.metrics {
            assert!(rel(a, b) < 1e-6, "{} {name}: f64 {a} f32 {b}", kind.name());
        }
    }
}

/// The barrier law in f32, at c = 3 (well inside the envelope; measured max |du| =
/// 7.2e-6) and at the paper's c = 0.8, where J_peak = 0.9995: the state passes close to
/// the boundary, where xi = erfinv(e1 / rho) is steep in e1 and the f32 rounding of e1
/// is amplified (measured max |du| = 9.6e-4 at t = 0.32 s; metrics still within a
/// relative 3.2e-7).
#[test]
fn f32_barrier_law_matches_f64() {
    for (c, du_max) in [(3.0, 2e-4), (0.8, 5e-3)] {
        let d = compare(LawKind::PpfBarrier, c);
        assert!(d.du < du_max, "barrier c={c}: max |du| = {:e}", d.du);
        for (name, a, b) in d.metrics {
            assert!(rel(a, b) < 1e-5, "barrier c={c} {name}: f64 {a} f32 {b}");
        }
    }
}
