//! Integrators against closed forms and against each other.

use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::*;

/// A law that always commands a constant u (for closed-form checks).
struct ConstU(f64);

impl Controller<f64> for ConstU {
    fn step(
        &self,
        _state: &mut LawState<f64>,
        m: &Measurement<f64>,
    ) -> Result<ControlOutput<f64>, StepError> {
        Ok(ControlOutput {
            u: self.0,
            u_unsat: self.0,
            s: m.e1,
            rho: 1.0,
            ..Default::default()
        })
    }
}

/// e1(t) of the free oscillator e1'' + 2 zeta wn e1' + wn^2 e1 = 0.
fn free_oscillator(t: f64, wn: f64, zeta: f64, e10: f64, e20: f64) -> (f64, f64) {
    let wd = wn * (1.0 - zeta * zeta).sqrt();
    let sigma = zeta * wn;
    let a = e10;
    let b = (e20 + sigma * e10) / wd;
    let ex = (-sigma * t).exp();
    let (s, c) = (wd * t).sin_cos();
    let e1 = ex * (a * c + b * s);
    let e2 = ex * (-sigma * (a * c + b * s) + (-a * wd * s + b * wd * c));
    (e1, e2)
}

fn final_error(integrator: Integrator, dt: f64) -> f64 {
    let plant = OscillatorPlant::new(2.0, 0.15).unwrap();
    let cfg = SimConfig {
        t_end: 5.0,
        dt,
        integrator,
    };
    let run = simulate(
        &plant,
        &ConstU(0.0),
        &Signal::Constant(0.0),
        [2.0, -0.3],
        &cfg,
    );
    assert!(run.stop.completed());
    let k = run.trace.len() - 1;
    let (e1, e2) = free_oscillator(run.trace.t[k], 2.0, 0.15, 2.0, -0.3);
    (run.trace.e1[k] - e1)
        .abs()
        .max((run.trace.e2[k] - e2).abs())
}

#[test]
fn free_oscillator_matches_closed_form_with_rk4_order_4_and_euler_order_1() {
    let rk_a = final_error(Integrator::Rk4, 1e-2);
    let rk_b = final_error(Integrator::Rk4, 5e-3);
    assert!(rk_a < 1e-7, "RK4 error {rk_a}");
    let ratio = rk_a / rk_b;
    assert!((12.0..20.0).contains(&ratio), "RK4 halving ratio {ratio}");
    let eu_a = final_error(Integrator::Euler, 1e-3);
    let eu_b = final_error(Integrator::Euler, 5e-4);
    let ratio = eu_a / eu_b;
    assert!((1.8..2.2).contains(&ratio), "Euler halving ratio {ratio}");
    assert!(eu_a < 2e-2, "Euler error {eu_a}");
}

#[test]
fn first_order_plant_with_constant_input_is_a_ramp() {
    let cfg = SimConfig {
        t_end: 2.0,
        dt: 1e-3,
        integrator: Integrator::Euler,
    };
    for integrator in [Integrator::Euler, Integrator::Rk4] {
        let cfg = SimConfig { integrator, ..cfg };
        let run = simulate(
            &Integrator1,
            &ConstU(0.7),
            &Signal::Constant(0.1),
            [0.5, 0.0],
            &cfg,
        );
        assert_eq!(run.trace.len(), 2001);
        for (t, x) in run.trace.t.iter().zip(&run.trace.e1) {
            assert!((x - (0.5 + 0.8 * t)).abs() < 1e-12, "x({t}) = {x}");
        }
    }
}

#[test]
fn grid_times_are_k_dt_without_drift() {
    let cfg = SimConfig {
        t_end: 10.0,
        dt: 1e-3,
        integrator: Integrator::Euler,
    };
    let run = simulate(
        &Integrator1,
        &ConstU(0.0),
        &Signal::Constant(0.0),
        [0.0, 0.0],
        &cfg,
    );
    assert_eq!(run.trace.len(), 10_001);
    assert_eq!(run.trace.t[10_000], 10.0);
    assert_eq!(run.trace.t[1234], 1234.0 * 1e-3);
}

fn paper_metrics(integrator: Integrator, dt: f64, kind: LawKind) -> Metrics {
    let law = ppsmc_core::paper::law(kind).unwrap();
    let plant = OscillatorPlant::new(2.0, 0.15).unwrap();
    let cfg = SimConfig {
        t_end: 10.0,
        dt,
        integrator,
    };
    let run = simulate(&plant, &law, &Signal::paper(), [2.0, -0.3], &cfg);
    assert!(run.stop.completed());
    metrics(&run.trace, 0.01)
}

fn vec5(m: &Metrics) -> [f64; 5] {
    [m.j_u, m.j_peak, m.j_viol, m.iae, m.ise]
}

/// Euler and RK4 simulate the same sampled-data loop (the command is held over each
/// step), so their difference is Euler's integration error: first order in dt.
#[test]
fn euler_and_rk4_agree_on_paper_metrics_and_the_gap_shrinks_tenfold_with_dt() {
    for kind in [LawKind::NonPpf, LawKind::PpfAsWritten] {
        let e = vec5(&paper_metrics(Integrator::Euler, 1e-3, kind));
        let r = vec5(&paper_metrics(Integrator::Rk4, 1e-3, kind));
        let ef = vec5(&paper_metrics(Integrator::Euler, 1e-4, kind));
        let rf = vec5(&paper_metrics(Integrator::Rk4, 1e-4, kind));
        for i in 0..5 {
            let gap = (e[i] - r[i]).abs();
            let gap_f = (ef[i] - rf[i]).abs();
            // Stated tolerance: within 2 % (relative, or 0.01 absolute for J_viol).
            assert!(
                gap <= 0.02 * r[i].abs().max(0.5),
                "{kind:?} metric {i}: euler {} rk4 {}",
                e[i],
                r[i]
            );
            // The 10x finer step agrees with the dt = 1e-3 RK4 run to within 2 %.
            assert!(
                (rf[i] - r[i]).abs() <= 0.02 * r[i].abs().max(0.5),
                "{kind:?} metric {i}: rk4 {} rk4/10 {}",
                r[i],
                rf[i]
            );
            eprintln!(
                "{kind:?} metric {i}: euler {:.5} rk4 {:.5} gap {gap:.2e} gap/10 {gap_f:.2e}",
                e[i], r[i]
            );
            if gap > 1e-4 {
                let ratio = gap / gap_f.max(1e-300);
                assert!(
                    (5.0..20.0).contains(&ratio),
                    "{kind:?} metric {i}: euler-rk4 gap {gap} at 1e-3, {gap_f} at 1e-4 (ratio {ratio})"
                );
            }
        }
    }
}

/// A first-order run pushed out of the envelope by a disturbance far above the gain
/// stops with `EnvelopeLeft`, and its J_peak records the exit (>= 1) although the
/// outside state has no row.
#[test]
fn leaving_the_envelope_stops_the_run_and_shows_in_j_peak() {
    let ppf = ExpPpf::new(ExpPpfConfig {
        rho0: 1.0,
        rho_inf: 0.5,
        lambda: 1.0,
    })
    .unwrap();
    let gain = HybridGainConfig {
        k0: 0.1,
        k1: 0.0,
        gamma: 0.5,
        eps0: 0.2,
        eps: 0.1,
        inner: InnerLaw::MixedPower {
            a: 0.1,
            b: 0.1,
            alpha: 2.0,
        },
    };
    let law = FirstOrderPpf::new(ppf, LawConfig::new(gain)).unwrap();
    let cfg = SimConfig {
        t_end: 2.0,
        dt: 1e-3,
        integrator: Integrator::Euler,
    };
    let mut acc = MetricsAcc::new(0.1);
    let stop = simulate_into(
        &Integrator1,
        &law,
        &Signal::Constant(5.0),
        [0.5, 0.0],
        &cfg,
        &mut acc,
    );
    let Stop::EnvelopeLeft { t, ratio } = stop else {
        panic!("expected EnvelopeLeft, got {stop:?}");
    };
    // x' ~ 5 - (small): from 0.5 the boundary rho ~ 1 is reached after about 0.1 s.
    assert!((0.05..0.2).contains(&t), "left at t = {t}");
    assert!(ratio >= 1.0);
    let m = acc.finish();
    assert!(m.j_peak >= 1.0, "J_peak {}", m.j_peak);
    assert_eq!(m.j_peak, ratio);
}
