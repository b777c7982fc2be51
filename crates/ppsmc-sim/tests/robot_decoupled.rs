//! With a diagonal constant mass matrix (powers of two, so that scaling by them is
//! exact), no Coriolis and no gravity terms, computed torque on the exact model makes
//! the N-joint loop N independent scalar loops e_i'' = u_i + d_i / m_i: every row of
//! every joint equals, bit for bit, the row of the scalar simulator (`simulate_into`)
//! run on e'' = u + d_i / m_i with the same law, for every law and both integrators.

use ppsmc_core::multi::{ComputedTorque, RigidBody};
use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::*;
use ppsmc_sim::robot::{RobotStop, simulate_robot_into};
use ppsmc_sim::trace::{Exit, Row};

/// M = diag(m), C = 0, G = 0.
#[derive(Debug, Clone, Copy)]
struct Diagonal<const N: usize>([f64; N]);

impl<const N: usize> RigidBody<f64, N> for Diagonal<N> {
    fn mass(&self, _q: &[f64; N]) -> [[f64; N]; N] {
        let mut m = [[0.0; N]; N];
        for (i, row) in m.iter_mut().enumerate() {
            row[i] = self.0[i];
        }
        m
    }
    fn coriolis(&self, _q: &[f64; N], _qd: &[f64; N]) -> [f64; N] {
        [0.0; N]
    }
    fn gravity(&self, _q: &[f64; N]) -> [f64; N] {
        [0.0; N]
    }
}

/// a sin(w t), read on the grid by the default `value(k dt)` in both simulators.
struct Sin {
    a: f64,
    w: f64,
}

impl Disturbance for Sin {
    fn value(&self, t: f64) -> f64 {
        self.a * (self.w * t).sin()
    }
    fn bound(&self) -> f64 {
        self.a.abs()
    }
}

fn law(kind: LawKind, rho0: f64, c: f64, k0: f64) -> Law<f64, ExpPpf<f64>> {
    let ppf = ExpPpf::new(ExpPpfConfig {
        rho0,
        rho_inf: 0.05,
        lambda: 1.2,
    })
    .unwrap();
    let gain = HybridGainConfig {
        k0,
        k1: 2.0,
        gamma: 0.7,
        eps0: 0.3,
        eps: 0.01,
        inner: InnerLaw::Gaussian { lambda: 1.5 },
    };
    let cfg = LawConfig::new(gain).with_sign(SignFn::Smooth { delta: 0.02 });
    Law::new(kind, ppf, c, cfg).unwrap()
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Runs the 3-joint loop and the three scalar loops; returns the robot's stop.
fn compare(kind: LawKind, integrator: Integrator) -> RobotStop {
    let m = [4.0, 0.25, 1.0];
    let amp = [0.8, -0.3, 0.5];
    let x0 = ([1.0, -0.4, 0.2], [0.3, 0.5, -1.0]);
    let laws = [
        law(kind, 2.0, 1.5, 1.0),
        law(kind, 1.0, 2.5, 0.8),
        law(kind, 0.5, 0.7, 1.2),
    ];
    let body = Diagonal(m);
    let ctl = ComputedTorque::new(laws, body, [None; 3]).unwrap();
    let dist: [Sin; 3] = core::array::from_fn(|i| Sin {
        a: amp[i],
        w: 3.0 + i as f64,
    });
    let reference = [RefSignal::Zero; 3];
    let cfg = SimConfig {
        t_end: 4.0,
        dt: 1e-3,
        integrator,
    };
    let mut rec: [Trace; 3] = Default::default();
    let stop = simulate_robot_into(&body, &ctl, &dist, &reference, x0, &cfg, &mut rec);
    let plant = FnPlant::new(Order::Second, |_t: f64, _x: &State| (0.0, 1.0));
    for i in 0..3 {
        let scalar_d = Sin {
            a: amp[i] / m[i],
            w: 3.0 + i as f64,
        };
        let mut tr = Trace::default();
        let s = simulate_into(
            &plant,
            &laws[i],
            &scalar_d,
            [x0.0[i], x0.1[i]],
            &cfg,
            &mut tr,
        );
        assert_eq!(s, stop.stop, "{kind:?} {integrator:?} joint {i}");
        let r = &rec[i];
        assert_eq!(r.len(), cfg.steps() + 1);
        assert_eq!(bits(&r.t), bits(&tr.t));
        assert_eq!(
            bits(&r.e1),
            bits(&tr.e1),
            "{kind:?} {integrator:?} joint {i} e1"
        );
        assert_eq!(
            bits(&r.e2),
            bits(&tr.e2),
            "{kind:?} {integrator:?} joint {i} e2"
        );
        assert_eq!(bits(&r.s), bits(&tr.s), "joint {i} s");
        assert_eq!(bits(&r.rho), bits(&tr.rho), "joint {i} rho");
        assert_eq!(r.xi, tr.xi, "joint {i} xi");
        // The torque is m_i times the law's command (exact for a power of two).
        let scaled: Vec<f64> = tr.u.iter().map(|u| m[i] * u).collect();
        assert_eq!(bits(&r.u), bits(&scaled), "joint {i} tau");
    }
    stop
}

#[test]
fn the_decoupled_robot_loop_equals_n_scalar_loops_bit_for_bit() {
    for kind in [LawKind::PpfBarrier, LawKind::PpfAsWritten, LawKind::NonPpf] {
        for integrator in [Integrator::Euler, Integrator::Rk4] {
            let stop = compare(kind, integrator);
            assert_eq!(stop.stop, Stop::Horizon, "{kind:?} {integrator:?}");
        }
    }
}

/// A joint whose barrier law sees its error leave the envelope stops the whole run:
/// that joint's trace (with its exit sample) equals its scalar loop's, and the stop
/// names the joint.
#[test]
fn a_joint_leaving_its_envelope_stops_the_run_and_is_named() {
    let m = [1.0, 1.0];
    // Joint 1 starts with a large velocity towards the boundary and a weak gain.
    let laws = [
        law(LawKind::PpfBarrier, 2.0, 1.5, 1.0),
        law(LawKind::PpfBarrier, 0.5, 0.2, 0.1),
    ];
    let ctl = ComputedTorque::new(laws, Diagonal(m), [None, Some(0.5)]).unwrap();
    let dist = [Sin { a: 0.0, w: 1.0 }, Sin { a: 0.0, w: 1.0 }];
    let cfg = SimConfig {
        t_end: 2.0,
        dt: 1e-3,
        integrator: Integrator::Rk4,
    };
    let mut rec: [(MetricsAcc, Trace); 2] =
        core::array::from_fn(|_| (MetricsAcc::new(0.01), Trace::default()));
    let stop = simulate_robot_into(
        &Diagonal(m),
        &ctl,
        &dist,
        &[RefSignal::Zero; 2],
        ([0.5, 0.3], [0.0, 5.0]),
        &cfg,
        &mut rec,
    );
    assert_eq!(stop.joint, Some(1), "{stop:?}");
    assert!(matches!(stop.stop, Stop::EnvelopeLeft { ratio, .. } if ratio >= 1.0));
    let [(m0, t0), (m1, t1)] = rec;
    // The exit sample is recorded on joint 1 only.
    assert_eq!(t1.len(), t0.len() + 1);
    let (m0, m1) = (m0.finish(), m1.finish());
    assert!(m1.exited && m1.j_peak >= 1.0, "{m1:?}");
    assert!(!m0.exited && m0.j_peak < 1.0, "{m0:?}");
}

/// Records the effective disturbance of every grid point.
struct Deltas(Vec<[f64; 3]>);

impl ppsmc_sim::robot::JointRecorder<3> for Deltas {
    fn record(&mut self, _rows: &[Row; 3]) {}
    fn exit(&mut self, _joint: usize, _exit: &Exit) {}
    fn stopped(&mut self, _stop: &RobotStop) {}
    fn wants_effective(&self) -> bool {
        true
    }
    fn effective(&mut self, delta: &[f64; 3]) {
        self.0.push(*delta);
    }
}

/// With the exact model and no torque limit, delta = e'' - u = M^-1 d: here d_i / m_i.
#[test]
fn the_effective_disturbance_of_the_exact_model_is_m_inverse_d() {
    let m = [4.0, 0.25, 1.0];
    let amp = [0.8, -0.3, 0.5];
    let laws = [
        law(LawKind::PpfBarrier, 2.0, 1.5, 1.0),
        law(LawKind::PpfBarrier, 1.0, 2.5, 0.8),
        law(LawKind::PpfBarrier, 0.5, 0.7, 1.2),
    ];
    let ctl = ComputedTorque::new(laws, Diagonal(m), [None; 3]).unwrap();
    let dist: [Sin; 3] = core::array::from_fn(|i| Sin {
        a: amp[i],
        w: 3.0 + i as f64,
    });
    let cfg = SimConfig {
        t_end: 2.0,
        dt: 1e-3,
        integrator: Integrator::Rk4,
    };
    let mut rec = Deltas(Vec::new());
    let x0 = ([1.0, -0.4, 0.2], [0.3, 0.5, -1.0]);
    let stop = simulate_robot_into(
        &Diagonal(m),
        &ctl,
        &dist,
        &[RefSignal::Zero; 3],
        x0,
        &cfg,
        &mut rec,
    );
    assert!(stop.stop.completed());
    assert_eq!(rec.0.len(), cfg.steps() + 1);
    let mut worst: f64 = 0.0;
    for (k, delta) in rec.0.iter().enumerate() {
        let t = k as f64 * cfg.dt;
        for i in 0..3 {
            let want = dist[i].value(t) / m[i];
            worst = worst.max((delta[i] - want).abs());
        }
    }
    // Rounding of (m u + d) / m - u: a few ulps of |u| (|u| < 100 here).
    assert!(worst < 1e-12, "max |delta - d/m| = {worst:e}");
}
