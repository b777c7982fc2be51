//! Prescribed-performance functions rho(t) (`eq:rho`).

use crate::Real;
use crate::error::{ConfigError, Constraint, Param, err, positive};

/// A performance function: the envelope half-width rho(t) > 0 that |e(t)| must stay below
/// (`eq:ppf_req`). Implement it to add other envelope shapes; the controllers only use
/// these methods.
pub trait PerformanceFunction<T: Real> {
    /// rho(t), in the unit of the constrained error.
    fn rho(&self, t: T) -> T;
    /// d rho / dt at t, unit per second.
    fn rho_dot(&self, t: T) -> T;
    /// sup over t >= 0 of -rho'(t): the fastest shrink rate of the envelope.
    fn sup_neg_rho_dot(&self) -> T;
    /// inf over t >= 0 of rho(t) (rho_inf for the exponential law).
    fn inf_rho(&self) -> T;
    /// rho and rho' together (one exponential for the default law).
    #[inline]
    fn eval(&self, t: T) -> (T, T) {
        (self.rho(t), self.rho_dot(t))
    }
}

/// Parameters of the exponential performance function (`eq:rho`):
/// rho(t) = (rho0 - rho_inf) e^{-lambda t} + rho_inf.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExpPpfConfig<T> {
    /// rho(0) > rho_inf (unit of the error).
    pub rho0: T,
    /// rho(inf) > 0 (unit of the error).
    pub rho_inf: T,
    /// Decay rate lambda > 0, 1/s.
    pub lambda: T,
}

/// The validated exponential performance function of `eq:rho`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExpPpf<T> {
    rho0: T,
    rho_inf: T,
    lambda: T,
}

impl<T: Real> ExpPpfConfig<T> {
    /// Checks rho0 > rho_inf > 0 and lambda > 0, all finite.
    pub fn build(self) -> Result<ExpPpf<T>, ConfigError> {
        ExpPpf::new(self)
    }
}

impl<T: Real> ExpPpf<T> {
    /// Validates the configuration (rho0 > rho_inf > 0, lambda > 0, all finite).
    pub fn new(c: ExpPpfConfig<T>) -> Result<Self, ConfigError> {
        let rho_inf = positive(Param::RhoInf, c.rho_inf)?;
        let rho0 = positive(Param::Rho0, c.rho0)?;
        if rho0 <= rho_inf {
            return Err(err(Param::Rho0, Constraint::GreaterThanRhoInf));
        }
        let lambda = positive(Param::Lambda, c.lambda)?;
        Ok(Self {
            rho0,
            rho_inf,
            lambda,
        })
    }
    /// rho(0).
    pub fn rho0(&self) -> T {
        self.rho0
    }
    /// rho(inf).
    pub fn rho_inf(&self) -> T {
        self.rho_inf
    }
    /// lambda, 1/s.
    pub fn lambda(&self) -> T {
        self.lambda
    }
    /// The configuration this was built from.
    pub fn config(&self) -> ExpPpfConfig<T> {
        ExpPpfConfig {
            rho0: self.rho0,
            rho_inf: self.rho_inf,
            lambda: self.lambda,
        }
    }
}

impl<T: Real> PerformanceFunction<T> for ExpPpf<T> {
    #[inline]
    fn rho(&self, t: T) -> T {
        (self.rho0 - self.rho_inf) * (-self.lambda * t).exp() + self.rho_inf
    }
    #[inline]
    fn rho_dot(&self, t: T) -> T {
        -self.lambda * (self.rho0 - self.rho_inf) * (-self.lambda * t).exp()
    }
    /// lambda (rho0 - rho_inf), attained at t = 0.
    fn sup_neg_rho_dot(&self) -> T {
        self.lambda * (self.rho0 - self.rho_inf)
    }
    fn inf_rho(&self) -> T {
        self.rho_inf
    }
    #[inline]
    fn eval(&self, t: T) -> (T, T) {
        let w = (self.rho0 - self.rho_inf) * (-self.lambda * t).exp();
        (w + self.rho_inf, -self.lambda * w)
    }
}
