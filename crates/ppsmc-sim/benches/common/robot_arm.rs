//! The two-link arm of `scenarios/robots/two-link-regulation.toml` with its barrier
//! design (k0 = 5 and 14), shared by `benches/robot.rs` and `examples/robot_runs.rs`.
#![allow(dead_code)]
use ppsmc_core::multi::ComputedTorque;
use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::*;
use ppsmc_sim::robot::{TwoLinkArm, TwoLinkArmParams};

/// The arm, its controller, the disturbances and the references.
pub struct ArmLoop {
    pub arm: TwoLinkArm,
    pub ctl: ComputedTorque<f64, ExpPpf<f64>, TwoLinkArm, 2>,
    pub dist: [Signal; 2],
    pub reference: [RefSignal; 2],
}

pub fn arm_loop() -> ArmLoop {
    let arm = TwoLinkArm::new(TwoLinkArmParams::default()).expect("arm");
    let ppf = ExpPpf::new(ExpPpfConfig {
        rho0: 1.2,
        rho_inf: 0.02,
        lambda: 1.5,
    })
    .expect("ppf");
    // k0 = 5 on joint 1 and 14 on joint 2, as the scenario.
    let gain = |k0: f64| HybridGainConfig {
        k0,
        k1: 4.0,
        gamma: 0.7,
        eps0: 0.3,
        eps: 0.01,
        inner: InnerLaw::Gaussian { lambda: 2.0 },
    };
    let law = |k0: f64| {
        let cfg = LawConfig::new(gain(k0)).with_sign(SignFn::Smooth { delta: 0.002 });
        Law::new(LawKind::PpfBarrier, ppf, 3.0, cfg).expect("law")
    };
    let laws = [law(5.0), law(14.0)];
    let ctl = ComputedTorque::new(laws, arm, [Some(80.0), Some(40.0)]).expect("ctl");
    let dist = [
        Signal::Sine {
            amplitude: 1.0,
            omega: 6.0,
            phase: 0.0,
        },
        Signal::Sine {
            amplitude: 0.5,
            omega: 9.0,
            phase: 0.0,
        },
    ];
    let reference = [
        RefSignal::Step {
            t0: 0.0,
            before: 0.0,
            after: 0.8,
        },
        RefSignal::Step {
            t0: 0.0,
            before: 0.0,
            after: -0.5,
        },
    ];
    ArmLoop {
        arm,
        ctl,
        dist,
        reference,
    }
}
