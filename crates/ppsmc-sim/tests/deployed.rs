//! The deployed loop: at its defaults it is the ideal loop; sample-and-hold with delay,
//! the actuator, the sensor and reference tracking do what `docs/deployment.md` says.

use ppsmc_core::paper;
use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::*;

fn ideal<M: Plant, Rf: Reference>(model: M, reference: Rf) -> Deployment<M, Rf> {
    Deployment {
        model,
        reference,
        sensor: SensorConfig::default(),
        estimator: None,
        actuator: ActuatorConfig::default(),
        hold: 1,
        delay: 0,
    }
}

fn run<M: Plant, Rf: Reference, C: Controller<f64>>(
    dep: &Deployment<M, Rf>,
    law: &C,
    x0: State,
) -> (Trace, Stop) {
    let plant = OscillatorPlant::new(2.0, 0.15).unwrap();
    let ppf = paper::ppf::<f64>().unwrap();
    let mut trace = Trace::default();
    let stop = simulate_deployed_into(
        &plant,
        dep,
        law,
        &ppf,
        &Signal::paper(),
        x0,
        &SimConfig::default(),
        &mut trace,
    );
    (trace, stop)
}

#[test]
fn defaults_reproduce_the_ideal_loop() {
    let plant = OscillatorPlant::new(2.0, 0.15).unwrap();
    for kind in [LawKind::NonPpf, LawKind::PpfBarrier, LawKind::PpfAsWritten] {
        let law = paper::law::<f64>(kind).unwrap();
        let want = simulate(
            &plant,
            &law,
            &Signal::paper(),
            paper::E0,
            &SimConfig::default(),
        );
        let (got, stop) = run(&ideal(plant, RefSignal::Zero), &law, paper::E0);
        assert_eq!(stop, want.stop, "{kind:?}");
        assert_eq!(got.len(), want.trace.len(), "{kind:?}");
        for (a, b) in got.rows().zip(want.trace.rows()) {
            assert_eq!(a, b, "{kind:?}");
        }
    }
}

/// A law that returns a constant command (and counts nothing).
struct ConstLaw(f64);

impl Controller<f64> for ConstLaw {
    fn step(
        &self,
        _: &mut LawState<f64>,
        m: &Measurement<f64>,
    ) -> Result<ControlOutput<f64>, StepError> {
        Ok(ControlOutput {
            u: self.0 + 0.0 * m.t,
            u_unsat: self.0,
            rho: 1.0,
            ..ControlOutput::default()
        })
    }
}

/// A law whose command is the sample time: shows when each command was computed.
struct ClockLaw;

impl Controller<f64> for ClockLaw {
    fn step(
        &self,
        _: &mut LawState<f64>,
        m: &Measurement<f64>,
    ) -> Result<ControlOutput<f64>, StepError> {
        Ok(ControlOutput {
            u: 1.0 + m.t,
            u_unsat: 1.0 + m.t,
            rho: 1.0,
            ..ControlOutput::default()
        })
    }
}

#[test]
fn command_is_held_over_ts_and_applied_after_the_delay() {
    let plant = OscillatorPlant::new(2.0, 0.15).unwrap();
    let dep = Deployment {
        hold: 5,
        delay: 2,
        ..ideal(plant, RefSignal::Zero)
    };
    let (trace, _) = run(&dep, &ClockLaw, [0.1, 0.0]);
    for (k, r) in trace.rows().enumerate().take(200) {
        let j = k / 5; // the current period
        let want = if j < 2 {
            0.0
        } else {
            1.0 + ((j - 2) * 5) as f64 * 1e-3
        };
        assert!((r.u - want).abs() < 1e-12, "k {k}: u {} want {want}", r.u);
    }
}

#[test]
fn actuator_lag_is_exact_and_rate_limit_ramps() {
    let plant = OscillatorPlant::new(2.0, 0.15).unwrap();
    let tau = 0.05;
    let dep = Deployment {
        actuator: ActuatorConfig {
            rate_limit: None,
            time_constant: tau,
        },
        ..ideal(plant, RefSignal::Zero)
    };
    let (trace, _) = run(&dep, &ConstLaw(2.0), [0.1, 0.0]);
    for (k, r) in trace.rows().enumerate().take(500) {
        let want = 2.0 * (1.0 - (-(k as f64) * 1e-3 / tau).exp());
        assert!((r.u - want).abs() < 1e-9, "k {k}: {} vs {want}", r.u);
    }
    let dep = Deployment {
        actuator: ActuatorConfig {
            rate_limit: Some(10.0),
            time_constant: 0.0,
        },
        ..ideal(plant, RefSignal::Zero)
    };
    let (trace, _) = run(&dep, &ConstLaw(2.0), [0.1, 0.0]);
    for (k, r) in trace.rows().enumerate().take(500) {
        let want = (10.0 * (k + 1) as f64 * 1e-3).min(2.0);
        assert!((r.u - want).abs() < 1e-9, "k {k}: {} vs {want}", r.u);
    }
}

#[test]
fn sensor_quantizes_and_its_noise_has_the_stated_spread() {
    let q = 0.01;
    let mut s = Sensor::new(&SensorConfig {
        position: Channel {
            noise: Noise::Gaussian { std: 0.05 },
            quantum: 0.0,
            bias: 0.2,
        },
        velocity: Channel {
            noise: Noise::Uniform { bound: 0.1 },
            quantum: q,
            bias: 0.0,
        },
        seed: 3,
    });
    let n = 20_000;
    let (mut sum, mut sq) = (0.0, 0.0);
    for _ in 0..n {
        let m = s.measure(0, 1.0) - 1.2;
        sum += m;
        sq += m * m;
        let v = s.measure(1, 0.333);
        assert!((v / q - (v / q).round()).abs() < 1e-9 && (v - 0.333).abs() <= 0.1 + q);
    }
    let mean = sum / n as f64;
    let std = (sq / n as f64 - mean * mean).sqrt();
    assert!(
        mean.abs() < 3e-3 && (std - 0.05).abs() < 2e-3,
        "{mean} {std}"
    );
}

#[test]
fn tracking_a_followable_reference_has_the_regulation_error_metrics() {
    // The model is exact, the reference smooth and the command unsaturated (a limit
    // would clip the feedforward differently), so in continuous time e'' = v(e) + d in
    // both problems. On the grid they differ by the hold of the feedforward r'' - f(r)
    // over a step and Euler's error on r, both O(dt): the stated tolerance is 1e-3
    // relative at dt = 1e-3 (observed <= 2e-4), and reaching times within 2 dt. The
    // commands differ by the feedforward.
    let plant = OscillatorPlant::new(2.0, 0.15).unwrap();
    // The certified design (scenarios/paper-second-order-certified.toml) without its
    // limit: J_peak 0.87, away from the barrier where rounding is magnified.
    let gain = HybridGainConfig {
        k0: 1.1814,
        k1: 6.0234,
        gamma: 0.7,
        eps0: 0.3,
        eps: 0.0035885,
        inner: InnerLaw::Gaussian { lambda: 10.802 },
    };
    let lc = LawConfig::new(gain).with_sign(SignFn::Smooth { delta: 0.01 });
    let law = Law::new(LawKind::PpfBarrier, paper::ppf().unwrap(), 4.468, lc).unwrap();
    let reg = simulate(
        &plant,
        &law,
        &Signal::paper(),
        paper::E0,
        &SimConfig::default(),
    );
    let refs = [
        RefSignal::Sine {
            amplitude: 0.5,
            omega: 1.0,
            phase: 0.0,
            offset: 0.2,
        },
        RefSignal::PointToPoint {
            t0: 1.0,
            t1: 4.0,
            from: 0.0,
            to: 1.5,
        },
    ];
    let m_reg = metrics(&reg.trace, 0.0035885);
    for r in refs {
        let (trace, stop) = run(&ideal(plant, r), &law, paper::E0);
        assert!(stop.completed());
        let m = metrics(&trace, 0.0035885);
        assert!(m.j_peak < 1.0, "{r:?}: J_peak {}", m.j_peak);
        for (a, b, what) in [
            (m.j_peak, m_reg.j_peak, "J_peak"),
            (m.iae, m_reg.iae, "IAE"),
            (m.ise, m_reg.ise, "ISE"),
            (m.j_viol, m_reg.j_viol, "J_viol"),
        ] {
            println!(
                "{r:?} {what}: {a} vs {b} ({:.2e})",
                (a - b).abs() / b.abs().max(1e-12)
            );
            assert!(
                (a - b).abs() <= 1e-3 * b.abs().max(1e-12),
                "{r:?} {what}: {a} vs {b}"
            );
        }
        let (ta, tb) = (m.reaching_time.unwrap(), m_reg.reaching_time.unwrap());
        assert!((ta - tb).abs() <= 2.0e-3 + 1e-12, "{r:?}: {ta} vs {tb}");
    }
}

#[test]
fn point_to_point_reference_is_smooth_at_its_ends() {
    let r = RefSignal::PointToPoint {
        t0: 1.0,
        t1: 3.0,
        from: -1.0,
        to: 2.0,
    };
    assert_eq!(r.eval(0.5), [-1.0, 0.0, 0.0]);
    assert_eq!(r.eval(3.5), [2.0, 0.0, 0.0]);
    let [m, v, _] = r.eval(2.0);
    assert!((m - 0.5).abs() < 1e-12 && (v - 3.0 * 30.0 / 16.0 / 2.0).abs() < 1e-12);
    // r' is the derivative of r, r'' that of r'.
    let h = 1e-6;
    for t in [1.3, 2.2, 2.9] {
        let [a, da, dda] = r.eval(t);
        let [b, db, _] = r.eval(t + h);
        assert!(((b - a) / h - da).abs() < 1e-4 && ((db - da) / h - dda).abs() < 1e-4);
    }
}
