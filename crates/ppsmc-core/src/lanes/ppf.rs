//! The exponential performance function of N lanes stepped through time together:
//! [`ExpPpf::eval_seq`](crate::ppf::PerformanceFunction::eval_seq) with its memo, for
//! N lanes that share the time grid (so the memo's decisions, which depend on t only,
//! are shared) and may differ in (rho0, rho_inf, lambda). Mirrors ppf.rs operation for
//! operation: w advances by one product per step and is recomputed exactly (the
//! crate's `exp` kernel, per lane) every [`PpfMemo::anchor_every`] calls or when
//! the step changes.

use super::F64x;
use crate::ppf::{ExpPpf, PpfMemo, StepClock};

/// N exponential performance functions and their shared memo.
#[derive(Debug, Clone, Copy)]
pub struct LanePpf<const N: usize> {
    rho0: F64x<N>,
    rho_inf: F64x<N>,
    lambda: F64x<N>,
    w: F64x<N>,
    q: F64x<N>,
    clock: StepClock<f64>,
}

impl<const N: usize> LanePpf<N> {
    /// The lanes' functions, memo empty (as a fresh [`PpfMemo`]).
    pub fn new(ppf: [ExpPpf<f64>; N]) -> Self {
        let z = F64x::splat(0.0);
        Self {
            rho0: F64x(ppf.map(|p| p.rho0())),
            rho_inf: F64x(ppf.map(|p| p.rho_inf())),
            lambda: F64x(ppf.map(|p| p.lambda())),
            w: z,
            q: z,
            clock: StepClock::default(),
        }
    }

    /// Lane l's inf rho (rho_inf).
    pub fn rho_inf(&self, l: usize) -> f64 {
        self.rho_inf.lane(l)
    }

    /// (rho(t), rho'(t)) of every lane, for calls in time order.
    #[inline(always)]
    pub fn eval_seq(&mut self, t: f64) -> (F64x<N>, F64x<N>) {
        let every = PpfMemo::<f64>::anchor_every();
        let h_now = self.clock.since(t);
        let w = if self.clock.on_step(h_now) {
            self.w * self.q
        } else {
            self.anchor(t, h_now, every)
        };
        self.clock.set(t);
        self.w = w;
        (w + self.rho_inf, -self.lambda * w)
    }

    /// The exact w(t) = (rho0 - rho_inf) e^{-lambda t}; learns the step when it is new.
    #[cold]
    #[inline(never)]
    fn anchor(&mut self, t: f64, h_now: f64, every: u32) -> F64x<N> {
        if let Some(h) = self.clock.anchor(t, h_now, every) {
            self.q = (-self.lambda).map(|nl| crate::kernels::exp(nl * h));
        }
        let mut w = self.rho0 - self.rho_inf;
        for l in 0..N {
            let e = crate::kernels::exp(-self.lambda.lane(l) * t);
            w.set(l, w.lane(l) * e);
        }
        w
    }
}
