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
    /// [`eval`](Self::eval) for a caller that steps through time in order, with `memo`
    /// (kept in the law's [`LawState`](crate::law::LawState)) holding what the previous
    /// call learned. The default ignores the memo; [`ExpPpf`] uses it to replace the
    /// exponential by one multiplication on a fixed time step.
    #[inline]
    fn eval_seq(&self, memo: &mut PpfMemo<T>, t: T) -> (T, T) {
        let _ = memo;
        self.eval(t)
    }
}

/// What a performance function remembers between the calls of
/// [`PerformanceFunction::eval_seq`]: the last value, the clock (last time, and the step
/// once two calls have shown one) and the decay factor of that step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PpfMemo<T> {
    clock: StepClock<T>,
    w: T,
    q: T,
}

impl<T: Real> PpfMemo<T> {
    /// Calls between exact evaluations: 64 in f64, whose products then stay within
    /// about 64 ulps (1e-14) of the exact value; 1 (every call exact, the memo unused)
    /// in f32, where 64 products could drift by 4e-6, enough to move the barrier law's
    /// erfinv near the boundary.
    #[inline]
    pub fn anchor_every() -> u32 {
        if T::epsilon() < T::lit(1e-10) { 64 } else { 1 }
    }
}

/// The memo's clock, shared by the scalar memo and the lanes' (whose lanes share one
/// time grid): the last call's time, and the fixed step two calls showed.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct StepClock<T> {
    t: T,
    h: T,
    /// The tolerance of [`StepClock::on_step`] until the next anchor.
    tol: T,
    /// Calls left that may advance by the step before the next anchor (0 while no step
    /// is known).
    left: u32,
    has_prev: bool,
    has_step: bool,
}

impl<T: Real> StepClock<T> {
    /// Whether the call at t = last t + `h_now` is one more call on the learned step
    /// within `every` calls of the anchor (counted when it is). One subtraction and one
    /// comparison against the tolerance fixed at the anchor: 4 ulps of the largest t
    /// the window can reach, plus 1e-9 h.
    #[inline(always)]
    pub(crate) fn on_step(&mut self, h_now: T) -> bool {
        let on = self.left > 0 && (h_now - self.h).abs() <= self.tol;
        if on {
            self.left -= 1;
        }
        on
    }

    /// The time from the last call to `t`.
    #[inline(always)]
    pub(crate) fn since(&self, t: T) -> T {
        t - self.t
    }

    /// Records the call at `t`.
    #[inline(always)]
    pub(crate) fn set(&mut self, t: T) {
        self.t = t;
    }

    /// An exact evaluation at t (`h_now` from the last call): starts a new window and
    /// returns the step when it is new (the caller recomputes its factor), `None` when
    /// it is the known step or there is none (time went backwards, a first call, a
    /// non-finite time).
    #[inline(always)]
    pub(crate) fn anchor(&mut self, t: T, h_now: T, every: u32) -> Option<T> {
        let mut learned = None;
        if self.has_prev && h_now > T::zero() && h_now.is_finite() {
            if !(self.has_step && self.same_step(h_now, t)) {
                self.h = h_now;
                self.has_step = true;
                learned = Some(h_now);
            }
        } else {
            self.has_step = false;
        }
        self.has_prev = t.is_finite();
        self.left = if self.has_step { every - 1 } else { 0 };
        let reach = t.abs() + T::lit(f64::from(every)) * self.h;
        self.tol = self.h * T::lit(1e-9) + T::lit(4.0) * T::epsilon() * reach;
        learned
    }

    /// Whether `h_now` is the remembered step, to within the rounding of `t`'s grid
    /// (4 ulps of t, plus 1e-9 h).
    #[inline]
    fn same_step(&self, h_now: T, t: T) -> bool {
        let tol = self.h * T::lit(1e-9) + T::lit(4.0) * T::epsilon() * t.abs();
        (h_now - self.h).abs() <= tol
    }
}

impl<T: Real> ExpPpf<T> {
    /// w(t) = (rho0 - rho_inf) e^{-lambda t}.
    #[inline]
    fn w(&self, t: T) -> T {
        (self.rho0 - self.rho_inf) * (-self.lambda * t).exp_kernel()
    }
}

/// Parameters of the exponential performance function (`eq:rho`):
/// rho(t) = (rho0 - rho_inf) e^{-lambda t} + rho_inf.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields)
)]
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
        (self.rho0 - self.rho_inf) * (-self.lambda * t).exp_kernel() + self.rho_inf
    }
    #[inline]
    fn rho_dot(&self, t: T) -> T {
        -self.lambda * (self.rho0 - self.rho_inf) * (-self.lambda * t).exp_kernel()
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
        let w = self.w(t);
        (w + self.rho_inf, -self.lambda * w)
    }
    /// On a fixed step h, w(t + h) = w(t) q with q = e^{-lambda h}: one multiplication
    /// instead of an exponential. Every [`PpfMemo::anchor_every`] calls, and whenever the step
    /// changes (or time goes backwards), w is recomputed exactly, so the rounding of the
    /// products cannot build up: between anchors the relative error is at most about
    /// 64 ulps in f64 (a test bounds it by 1e-13 on a 10^6-step grid); f32 evaluates
    /// exactly every time.
    #[inline]
    fn eval_seq(&self, memo: &mut PpfMemo<T>, t: T) -> (T, T) {
        let every = PpfMemo::<T>::anchor_every();
        if every == 1 {
            return self.eval(t);
        }
        let h_now = memo.clock.since(t);
        let w = if memo.clock.on_step(h_now) {
            memo.w * memo.q
        } else {
            self.anchor(memo, t, h_now, every)
        };
        memo.clock.set(t);
        memo.w = w;
        (w + self.rho_inf, -self.lambda * w)
    }
}

impl<T: Real> ExpPpf<T> {
    /// The exact w(t); learns the step h_now (and its factor q) when it is new.
    #[cold]
    fn anchor(&self, memo: &mut PpfMemo<T>, t: T, h_now: T, every: u32) -> T {
        if let Some(h) = memo.clock.anchor(t, h_now, every) {
            memo.q = (-self.lambda * h).exp_kernel();
        }
        self.w(t)
    }
}
