//! # ppsmc-core
//!
//! The mathematics and controllers of "Prescribed-Performance-Aware Hybrid-Gain-Based
//! Robust Controller" (Shivam, Kumari, Fontes), as a `no_std`, allocation-free library
//! generic over `f32` and `f64` ([`Real`]). Equation names in the docs are the paper's
//! `\label{}`s.
//!
//! - [`ppf`]: the performance function rho(t) (`eq:rho`).
//! - [`transform`]: the erf transformation xi = erfinv(x/rho) (`eq:ppf_transform`) and chi.
//! - [`gain`]: the hybrid gain (`eq: Ghyb`, `eq:Gin_gauss`).
//! - [`sign`]: sign functions.
//! - [`law`]: the first- and second-order PPF-aware laws, the non-PPF baseline and a
//!   barrier-surface law, with actuator saturation.
//! - [`theory`]: reaching-time bounds and residual radii.
//!
//! ```
//! use ppsmc_core::prelude::*;
//! let ppf = ExpPpf::new(ExpPpfConfig { rho0: 2.5_f64, rho_inf: 0.35, lambda: 1.4 })?;
//! let gain = HybridGainConfig {
//!     k0: 0.8, k1: 1.6, gamma: 0.7, eps0: 0.3, eps: 0.01,
//!     inner: InnerLaw::Gaussian { lambda: 0.9 },
//! };
//! let law = NonPpf::new(ppf, 0.8, LawConfig::new(gain).with_sign(SignFn::Smooth { delta: 0.01 }))?;
//! let osc = Oscillator::new(2.0, 0.15)?;
//! let m = Measurement::second_order(0.0, 2.0, -0.3).with_model(osc.f(2.0, -0.3), 1.0);
//! let out = law.step(&mut LawState::default(), &m).unwrap();
//! assert!((out.u - 6.097).abs() < 5e-4);
//! # Ok::<(), ppsmc_core::ConfigError>(())
//! ```
#![no_std]
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::indexing_slicing
    )
)]
// `!(v > 0)` is the crate's deliberate NaN-rejecting test (NaN fails every comparison,
// so the negated form sends it down the error path); `partial_cmp` would only obscure it.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod error;
pub mod estimator;
pub mod gain;
mod kernels;
pub mod lanes;
pub mod law;
pub mod multi;
pub mod paper;
pub mod ppf;
mod real;
pub mod roots;
pub mod sign;
pub mod theory;
pub mod transform;

pub use error::{ConfigError, Constraint, Param, StepError};
pub use real::Real;

/// Everything needed to build and step a controller.
pub mod prelude {
    pub use crate::Real;
    pub use crate::error::{ConfigError, Constraint, Param, StepError};
    pub use crate::estimator::{
        DiffOrder, DiffState, Differentiator, DifferentiatorConfig, Estimator, HighGainObserver,
    };
    pub use crate::gain::{GainEval, HybridGain, HybridGainConfig, InnerLaw, Region};
    pub use crate::law::{
        ControlOutput, Controller, FirstOrderPpf, Law, LawConfig, LawCore, LawKind, LawState,
        LawVisitor, Measurement, NonPpf, Oscillator, PpfAsWritten, PpfBarrier,
    };
    pub use crate::ppf::{ExpPpf, ExpPpfConfig, PerformanceFunction, PpfMemo};
    pub use crate::sign::SignFn;
    pub use crate::transform::{chi, dbar_xi, inv_chi, psi, psi_prime, xi_from_x};
}
