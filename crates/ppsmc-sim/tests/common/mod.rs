//! Helpers shared by the lane tests (each test file is its own crate).
#![allow(dead_code)]

use ppsmc_core::prelude::*;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// A random second-order law of `kind` on the exponential PPF (rho0, rho_inf) with a
/// random lambda: Gaussian inner gain, smoothed sign, random k0, k1, c and u_max (the
/// lanes' one shape).
pub fn random_law(
    rng: &mut ChaCha8Rng,
    kind: LawKind,
    rho0: f64,
    rho_inf: f64,
) -> Law<f64, ExpPpf<f64>> {
    let ppf = ExpPpf::new(ExpPpfConfig {
        rho0,
        rho_inf,
        lambda: rng.random_range(0.5..2.0),
    })
    .unwrap();
    let gain = HybridGainConfig {
        k0: rng.random_range(0.3..1.5),
        k1: rng.random_range(0.5..2.0),
        gamma: 0.7,
        eps0: 0.3,
        eps: 0.01,
        inner: InnerLaw::Gaussian { lambda: 0.9 },
    };
    let lc = LawConfig::new(gain)
        .with_sign(SignFn::Smooth { delta: 0.01 })
        .with_u_max(Some(rng.random_range(3.0..8.0)));
    Law::new(kind, ppf, rng.random_range(0.5..4.0), lc).unwrap()
}
