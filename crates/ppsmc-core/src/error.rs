//! Allocation-free, `Copy` error values of the core.

use core::fmt;

/// A parameter that a validation rule refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Param {
    /// Initial envelope half-width rho0 (`eq:rho`).
    Rho0,
    /// Final envelope half-width rho_inf (`eq:rho`).
    RhoInf,
    /// Envelope decay rate lambda, 1/s (`eq:rho`).
    Lambda,
    /// Constant outer gain k0 (`eq: Ghyb`).
    K0,
    /// Saturating outer gain k1 (`eq: Ghyb`).
    K1,
    /// Power gamma, 0 < gamma < 1 (`eq: Ghyb`).
    Gamma,
    /// Power alpha > 1 of the mixed-power inner law (`eq: Ghyb`).
    Alpha,
    /// Tube half-width eps, 0 < eps <= eps0 (`eq: Ghyb`).
    Eps,
    /// Outer-law knee eps0 (`eq: Ghyb`).
    Eps0,
    /// Mixed-power inner coefficient a (`eq: Ghyb`).
    A,
    /// Mixed-power inner coefficient b (`eq: Ghyb`).
    B,
    /// Gaussian inner gain Lambda (`eq:Gin_gauss`).
    GaussLambda,
    /// Surface slope c (`eq:s_def sos`).
    C,
    /// Boundary-layer width delta of a smoothed sign function.
    Delta,
    /// Actuator limit u_max.
    UMax,
    /// Natural frequency wn, rad/s (`eq:so_sys`).
    Wn,
    /// Damping ratio zeta (`eq:so_sys`).
    Zeta,
    /// Disturbance bound d_max (`eq:disturbance`).
    DMax,
    /// Input gain g of the plant model (must stay away from 0).
    G,
    /// A measured state or time value given to a control step.
    Measurement,
    /// Lipschitz bound L of a differentiator (`estimator`).
    Lipschitz,
    /// A sampling period tau (`estimator`).
    Tau,
    /// A differentiator's lambda (`estimator`).
    DiffLambda,
    /// A high-gain observer's eps (`estimator`).
    ObserverEps,
}

impl Param {
    /// The parameter's name as used in scenario files and reports.
    pub const fn name(self) -> &'static str {
        match self {
            Param::Rho0 => "rho0",
            Param::RhoInf => "rho_inf",
            Param::Lambda => "lambda",
            Param::K0 => "k0",
            Param::K1 => "k1",
            Param::Gamma => "gamma",
            Param::Alpha => "alpha",
            Param::Eps => "eps",
            Param::Eps0 => "eps0",
            Param::A => "a",
            Param::B => "b",
            Param::GaussLambda => "gauss_lambda",
            Param::C => "c",
            Param::Delta => "delta",
            Param::UMax => "u_max",
            Param::Wn => "wn",
            Param::Zeta => "zeta",
            Param::DMax => "d_max",
            Param::G => "g",
            Param::Measurement => "measurement",
            Param::Lipschitz => "lipschitz",
            Param::Tau => "tau",
            Param::DiffLambda => "lambda",
            Param::ObserverEps => "eps",
        }
    }
}

/// The rule a parameter broke.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Constraint {
    /// The value is NaN or infinite.
    Finite,
    /// The value must be > 0.
    Positive,
    /// The value must be >= 0.
    NonNegative,
    /// rho0 must exceed rho_inf.
    GreaterThanRhoInf,
    /// gamma must lie in (0, 1).
    OpenUnitInterval,
    /// alpha must exceed 1.
    GreaterThanOne,
    /// eps must not exceed eps0.
    AtMostEps0,
    /// a + b must be > 0.
    SumPositive,
}

impl Constraint {
    /// A short human-readable statement of the rule.
    pub const fn describe(self) -> &'static str {
        match self {
            Constraint::Finite => "must be finite (not NaN or infinite)",
            Constraint::Positive => "must be > 0",
            Constraint::NonNegative => "must be >= 0",
            Constraint::GreaterThanRhoInf => "must be > rho_inf",
            Constraint::OpenUnitInterval => "must satisfy 0 < gamma < 1",
            Constraint::GreaterThanOne => "must be > 1",
            Constraint::AtMostEps0 => "must satisfy 0 < eps <= eps0",
            Constraint::SumPositive => "a + b must be > 0",
        }
    }
}

/// A configuration value broke a validation rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ConfigError {
    /// The offending parameter.
    pub param: Param,
    /// The rule it broke.
    pub constraint: Constraint,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} {}", self.param.name(), self.constraint.describe())
    }
}

impl core::error::Error for ConfigError {}

/// Why a control step could not produce a command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepError {
    /// |x| >= rho: the state is outside the envelope, so xi = erfinv(x/rho) is not
    /// finite and a law that needs xi cannot continue. `ratio` is |x|/rho.
    OutsideEnvelope {
        /// |x| / rho at the step (>= 1).
        ratio: f64,
        /// rho at the step.
        rho: f64,
    },
    /// A measurement (t, e1, e2, f or g) was NaN or infinite.
    NonFiniteInput,
    /// |g| is below the controller's tolerance: the input has no authority.
    InputGainTooSmall {
        /// The value of g given.
        g: f64,
    },
    /// The computed command was not finite.
    NonFiniteOutput,
}

impl fmt::Display for StepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StepError::OutsideEnvelope { ratio, rho } => {
                write!(
                    f,
                    "state outside the envelope (|x|/rho = {ratio}, rho = {rho})"
                )
            }
            StepError::NonFiniteInput => write!(f, "a measurement is NaN or infinite"),
            StepError::InputGainTooSmall { g } => {
                write!(f, "input gain g = {g} is too close to 0")
            }
            StepError::NonFiniteOutput => write!(f, "the control command is not finite"),
        }
    }
}

impl core::error::Error for StepError {}

/// Checks a value is finite, or names it.
pub(crate) fn finite<T: crate::Real>(p: Param, v: T) -> Result<T, ConfigError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(ConfigError {
            param: p,
            constraint: Constraint::Finite,
        })
    }
}

/// Checks a value is finite and > 0.
pub(crate) fn positive<T: crate::Real>(p: Param, v: T) -> Result<T, ConfigError> {
    finite(p, v)?;
    if v > T::zero() {
        Ok(v)
    } else {
        Err(ConfigError {
            param: p,
            constraint: Constraint::Positive,
        })
    }
}

/// Checks a value is finite and >= 0.
pub(crate) fn non_negative<T: crate::Real>(p: Param, v: T) -> Result<T, ConfigError> {
    finite(p, v)?;
    if v >= T::zero() {
        Ok(v)
    } else {
        Err(ConfigError {
            param: p,
            constraint: Constraint::NonNegative,
        })
    }
}

/// Builds a [`ConfigError`].
pub(crate) const fn err(param: Param, constraint: Constraint) -> ConfigError {
    ConfigError { param, constraint }
}
