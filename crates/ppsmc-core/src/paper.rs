//! The paper's second-order example (Fig. 2, Table I) as values, shared by tests,
//! benches and examples: oscillator wn = 2, zeta = 0.15, e(0) = [2, -0.3], PPF
//! (2.5, 0.35, 1.4), k0 = 0.8, k1 = 1.6, gamma = 0.7, eps0 = 0.3, eps = 0.01 (the
//! default of docs/paper-notes.md#default-tube-eps), Gaussian Lambda = 0.9, c = 0.8, smoothed sign delta = 0.01, matched peak
//! u_max = 6.097, d(t) = 0.25 sin(10 t).

use crate::Real;
use crate::error::ConfigError;
use crate::gain::{HybridGainConfig, InnerLaw};
use crate::law::{Law, LawConfig, LawKind, Oscillator};
use crate::ppf::{ExpPpf, ExpPpfConfig};
use crate::sign::SignFn;

/// e(0) = [2, -0.3].
pub const E0: [f64; 2] = [2.0, -0.3];
/// The surface slope c = 0.8.
pub const C: f64 = 0.8;
/// The matched peak control u_max = 6.097.
pub const U_MAX: f64 = 6.097;
/// The disturbance bound d_max = 0.25 (d = 0.25 sin(10 t)).
pub const D_MAX: f64 = 0.25;

/// The PPF (rho0, rho_inf, lambda) = (2.5, 0.35, 1.4).
pub fn ppf<T: Real>() -> Result<ExpPpf<T>, ConfigError> {
    ExpPpf::new(ExpPpfConfig {
        rho0: T::lit(2.5),
        rho_inf: T::lit(0.35),
        lambda: T::lit(1.4),
    })
}

/// The hybrid gain with the Gaussian inner law.
pub fn gain<T: Real>() -> HybridGainConfig<T> {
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

/// Gain, smoothed sign (delta = 0.01) and saturation at u_max = 6.097.
pub fn law_config<T: Real>() -> LawConfig<T> {
    LawConfig::new(gain())
        .with_sign(SignFn::Smooth {
            delta: T::lit(0.01),
        })
        .with_u_max(Some(T::lit(U_MAX)))
}

/// The paper's law of `kind` with c = 0.8.
pub fn law<T: Real>(kind: LawKind) -> Result<Law<T, ExpPpf<T>>, ConfigError> {
    Law::new(kind, ppf()?, T::lit(C), law_config())
}

/// The oscillator model wn = 2, zeta = 0.15.
pub fn oscillator<T: Real>() -> Result<Oscillator<T>, ConfigError> {
    Oscillator::new(T::lit(2.0), T::lit(0.15))
}

/// The paper's first-order hybrid gain (Fig. 1) with outer gain `k0`: k1 = 1.9,
/// gamma = 0.7, eps0 = 0.6, eps = 0.2, mixed-power inner law a = 0.2, b = 0.5,
/// alpha = 1.5. The paper takes k0 from the guideline k0 > dbar_xi(xi0) = 8.5875 (x0 = 3).
pub fn first_order_gain<T: Real>(k0: T) -> HybridGainConfig<T> {
    HybridGainConfig {
        k0,
        k1: T::lit(1.9),
        gamma: T::lit(0.7),
        eps0: T::lit(0.6),
        eps: T::lit(0.2),
        inner: InnerLaw::MixedPower {
            a: T::lit(0.2),
            b: T::lit(0.5),
            alpha: T::lit(1.5),
        },
    }
}
