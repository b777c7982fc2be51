//! Sign functions used in the switching term G sgn(s).

use crate::Real;
use crate::error::{ConfigError, Param, positive};

/// A (possibly smoothed) sign function.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)
)]
pub enum SignFn<T> {
    /// sgn(s) in {-1, 0, 1}.
    #[default]
    Hard,
    /// The paper's smoothed sign s / (|s| + delta).
    Smooth {
        /// Boundary-layer width delta > 0.
        delta: T,
    },
    /// sat(s / delta) = clamp(s / delta, -1, 1).
    Saturation {
        /// Boundary-layer width delta > 0.
        delta: T,
    },
    /// tanh(s / delta).
    Tanh {
        /// Boundary-layer width delta > 0.
        delta: T,
    },
}

impl<T: Real> SignFn<T> {
    /// Checks delta > 0 (finite) where the function has one.
    pub fn validate(self) -> Result<Self, ConfigError> {
        match self {
            SignFn::Hard => {}
            SignFn::Smooth { delta } | SignFn::Saturation { delta } | SignFn::Tanh { delta } => {
                positive(Param::Delta, delta)?;
            }
        }
        Ok(self)
    }

    /// Evaluates the function at s; the result lies in [-1, 1].
    #[inline]
    pub fn eval(&self, s: T) -> T {
        match *self {
            SignFn::Hard => {
                if s > T::zero() {
                    T::one()
                } else if s < T::zero() {
                    -T::one()
                } else {
                    T::zero()
                }
            }
            SignFn::Smooth { delta } => s / (s.abs() + delta),
            SignFn::Saturation { delta } => (s / delta).max(-T::one()).min(T::one()),
            SignFn::Tanh { delta } => (s / delta).tanh_kernel(),
        }
    }
}
