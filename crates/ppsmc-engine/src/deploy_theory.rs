//! Theory for the deployed loop, where it applies (derivations and assumptions in
//! `docs/deployment.md`):
//!
//! - [`mismatch_bound`]: the effective matched disturbance
//!   d_eff = d_max + sup |(f - f_hat) + (g - g_hat) u| over a state box and |u| <= u_max,
//!   **sampled** on a grid of the box (exact in u, where the term is affine, so only
//!   the endpoints +-u_max are needed; a lower estimate of the sup in the state unless
//!   the term is affine in the state too, when the grid's vertices attain it).
//! - [`tube_ts_bound`]: the largest controller period ts for which the sliding
//!   variable cannot cross the tube |s| <= eps in one period:
//!   ts (G_max + d_eff) + Lambda ts^2 / 2 < 2 eps.
//! - [`gain_sup`]: G_max = sup_s G_hyb(s) (sampled on [0, s_max]; the outer law is
//!   below k0 + k1, which is included).
//! - [`tube_crossings`]: the simulation side: how often a run's sampled s jumped from
//!   one side of the tube to the other in one period.
//!
//! Noise, quantization, estimator error and actuator lag: n/a, verified by simulation
//! only.

use ppsmc_core::gain::{HybridGain, HybridGainConfig};
use ppsmc_sim::plant::{Plant, State};
use ppsmc_sim::trace::Trace;
use serde::Serialize;

/// A box of states (of the plant's physical state x = [y, y']).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StateBox {
    /// [lo, hi] of x[0].
    pub x0: [f64; 2],
    /// [lo, hi] of x[1] (ignored for first-order plants: use [0, 0]).
    pub x1: [f64; 2],
}

/// The effective disturbance bound and where the mismatch term peaked.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MismatchBound {
    /// d_eff = d_max + sup_mismatch.
    pub d_eff: f64,
    /// The sampled sup of |(f - f_hat) + (g - g_hat) u|.
    pub sup_mismatch: f64,
    /// The (x0, x1, u) where it was found.
    pub at: [f64; 3],
    /// Grid points per state axis.
    pub grid: usize,
    /// Always "sampled": the sup is taken on an n x n grid of the box (vertices
    /// included) at u = +-u_max and times `t`; it is a lower estimate of the true sup
    /// unless the term is affine in the state.
    pub method: &'static str,
}

/// d_eff = d_max + sup |(f - f_hat) + (g - g_hat) u| over `bx` x [-u_max, u_max] at the
/// times `times`, the state sampled on an `n` x `n` grid (n >= 2) including the box's
/// vertices. The term is affine in u, so u = +-u_max attains its sup in u exactly.
pub fn mismatch_bound<P: Plant, M: Plant>(
    plant: &P,
    model: &M,
    bx: &StateBox,
    u_max: f64,
    d_max: f64,
    times: &[f64],
    n: usize,
) -> MismatchBound {
    let n = n.max(2);
    let lerp = |r: [f64; 2], i: usize| r[0] + (r[1] - r[0]) * i as f64 / (n - 1) as f64;
    let mut best = (0.0_f64, [0.0; 3]);
    for &t in times {
        for i in 0..n {
            for j in 0..n {
                let x: State = [lerp(bx.x0, i), lerp(bx.x1, j)];
                let (f, g) = plant.model(t, &x);
                let (fh, gh) = model.model(t, &x);
                for u in [-u_max, u_max] {
                    let m = ((f - fh) + (g - gh) * u).abs();
                    if m > best.0 || !m.is_finite() {
                        best = (m, [x[0], x[1], u]);
                    }
                }
            }
        }
    }
    MismatchBound {
        d_eff: d_max + best.0,
        sup_mismatch: best.0,
        at: best.1,
        grid: n,
        method: "sampled",
    }
}

/// The actual mismatch term |(f - f_hat) + (g - g_hat) u| at state x, time t and the
/// applied command u (for checking [`mismatch_bound`] along runs).
pub fn mismatch_at<P: Plant, M: Plant>(plant: &P, model: &M, t: f64, x: &State, u: f64) -> f64 {
    let (f, g) = plant.model(t, x);
    let (fh, gh) = model.model(t, x);
    ((f - fh) + (g - gh) * u).abs()
}

/// G_max = sup over s of G_hyb(s): sampled at `n` points of [0, s_max] and at least
/// k0 + k1 (the outer law's supremum as |s| grows).
pub fn gain_sup(cfg: &HybridGainConfig<f64>, s_max: f64, n: usize) -> Option<f64> {
    let g = HybridGain::new(*cfg).ok()?;
    let n = n.max(2);
    let sampled = (0..n)
        .map(|i| g.eval(s_max * i as f64 / (n - 1) as f64).gain)
        .fold(0.0, f64::max);
    Some(sampled.max(cfg.k0 + cfg.k1))
}

/// The sample-period condition for the tube (see `docs/deployment.md`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TsBound {
    /// The largest ts with ts (G_max + d_eff) + Lambda ts^2 / 2 < 2 eps.
    pub ts_max: f64,
    /// G_max used.
    pub g_max: f64,
    /// d_eff used.
    pub d_eff: f64,
    /// Lambda used: the bound on |d/dt (f_hat + g_hat u_k + c sigma')| along a held
    /// period (the law's Lipschitz constant in time).
    pub lambda: f64,
    /// The tube half-width eps.
    pub eps: f64,
}

impl TsBound {
    /// Whether `ts` satisfies the condition.
    pub fn holds(&self, ts: f64) -> bool {
        ts < self.ts_max
    }
}

/// The largest ts for which |s(t_{k+1}) - s(t_k)| <= ts (G_max + d_eff) + Lambda ts^2/2
/// stays below the tube's width 2 eps, so that s cannot jump across the tube in one
/// period: the positive root of Lambda/2 ts^2 + A ts - 2 eps = 0, A = G_max + d_eff.
pub fn tube_ts_bound(g_max: f64, d_eff: f64, lambda: f64, eps: f64) -> TsBound {
    let a = g_max + d_eff;
    let ts_max = if lambda > 0.0 {
        // (-a + sqrt(a^2 + 4 eps lambda)) / lambda, written without cancellation.
        4.0 * eps / (a + (a * a + 4.0 * eps * lambda).sqrt())
    } else {
        2.0 * eps / a
    };
    TsBound {
        ts_max,
        g_max,
        d_eff,
        lambda,
        eps,
    }
}

/// The number of controller periods in which the sampled sliding variable jumped from
/// one side of the tube to the other (s_k > eps and s_{k+1} < -eps, or the reverse),
/// read from a trace of a run without delay whose rows at multiples of `hold` are the
/// sample instants (there `s` is the law's s of that sample).
pub fn tube_crossings(trace: &Trace, hold: usize, eps: f64) -> usize {
    let s: Vec<f64> = trace.rows().step_by(hold.max(1)).map(|r| r.s).collect();
    s.windows(2)
        .filter(|w| (w[0] > eps && w[1] < -eps) || (w[0] < -eps && w[1] > eps))
        .count()
}
