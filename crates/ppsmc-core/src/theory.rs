//! The paper's theory as functions: reaching-time bounds (`eq:TA`, `eq:TB`,
//! `eq:Tin-mixedpower`, the Gaussian corollary) and residual radii (`eq:residual_xi`,
//! `eq:residual_general`).
//!
//! These return what the paper's formulas give; whether the formula's premises hold is
//! for the caller to check (see the `check` command), and docs/paper-notes.md#claim-4 lists
//! where the formulas themselves are doubtful.

use crate::Real;
use crate::gain::{HybridGain, InnerLaw};
use crate::roots;

/// The bisection budget of the residual radii (enough for full precision from any
/// bracket of one octave, or from [0, eps]).
const BISECTION_STEPS: usize = 400;

/// T_A <= (W0 - eps0) / (eta0 + k1/2) (`eq:TA`): the time for W = |z| to fall from W0 to
/// eps0, with eta0 = k0 - dbar. Zero when W0 <= eps0. `None` when eta0 + k1/2 <= 0
/// (the premise k0 > dbar fails and no finite bound follows).
pub fn t_a<T: Real>(w0: T, eps0: T, eta0: T, k1: T) -> Option<T> {
    let rate = eta0 + k1 / T::lit(2.0);
    if !(rate > T::zero()) {
        return None;
    }
    Some(((w0 - eps0).max(T::zero())) / rate)
}

/// T_B <= 2 eps0^gamma / (k1 (1 - gamma)) (eps0^(1-gamma) - eps^(1-gamma)) (`eq:TB`):
/// the time from W = eps0 down to W = eps, dropping eta0. `None` when k1 <= 0.
/// Starting below eps0 (W0 < eps0) the same integral from W0 is used.
pub fn t_b<T: Real>(w0: T, k1: T, gamma: T, eps0: T, eps: T) -> Option<T> {
    if !(k1 > T::zero()) {
        return None;
    }
    let top = w0.min(eps0);
    if top <= eps {
        return Some(T::zero());
    }
    let one_g = T::one() - gamma;
    Some(T::lit(2.0) * eps0.powf(gamma) / (k1 * one_g) * (top.powf(one_g) - eps.powf(one_g)))
}

/// T_in <= 1 / (a (1 - gamma)) + 1 / (b (alpha - 1)) (`eq:Tin-mixedpower`), the paper's
/// fixed-time estimate. It ignores the disturbance (docs/paper-notes.md#claim-4). `None` when a
/// or b is 0 (the formula is infinite).
pub fn t_in_mixed<T: Real>(a: T, b: T, gamma: T, alpha: T) -> Option<T> {
    if !(a > T::zero() && b > T::zero()) {
        return None;
    }
    Some(T::one() / (a * (T::one() - gamma)) + T::one() / (b * (alpha - T::one())))
}

/// T_in^gauss <= eps0 / (Lambda sqrt(pi/2) - dbar) (Gaussian corollary), as printed: it
/// uses eps0 where the tube width eps belongs (docs/paper-notes.md#claim-4); pass `eps` instead
/// of `eps0` for the corrected reading. `None` when Lambda sqrt(pi/2) <= dbar.
pub fn t_in_gauss<T: Real>(width: T, gauss_lambda: T, dbar: T) -> Option<T> {
    let margin = gauss_lambda * (T::PI() / T::lit(2.0)).sqrt() - dbar;
    if !(margin > T::zero()) {
        return None;
    }
    Some(width / margin)
}

/// The positive root r of a r^gamma + b r^alpha = dbar over (0, inf)
/// (`eq:residual_xi`, `eq:residual_guideline`), by bracketing and bisection to full
/// precision. `None` when the inputs admit no positive root (a + b <= 0 or dbar <= 0).
pub fn mixed_power_root<T: Real>(a: T, b: T, gamma: T, alpha: T, dbar: T) -> Option<T> {
    if !(a >= T::zero() && b >= T::zero() && a + b > T::zero() && dbar > T::zero()) {
        return None;
    }
    let g = |r: T| a * r.powf(gamma) + b * r.powf(alpha) - dbar;
    // Bracket the root within one octave [lo, hi = 2 lo] first (doubling up or halving
    // down), so that bisection reaches full precision for roots of any magnitude (a
    // bracket [0, 1] needs ~1100 halvings for a root near 1e-300).
    let mut hi = roots::double_until(T::one(), 2000, |x| !(g(x) < T::zero()))?;
    let mut lo = hi / T::lit(2.0);
    while lo > T::zero() && g(lo) >= T::zero() {
        hi = lo;
        lo = lo / T::lit(2.0);
    }
    Some(roots::first_ge(g, lo, hi, BISECTION_STEPS))
}

/// The residual radius of Lemma 1 (`eq:residual_general`):
/// r = inf { rr in (0, eps] : G_in(rr) >= dbar }.
///
/// `None` when no such rr exists in (0, eps] (the inner law cannot hold dbar anywhere
/// in the tube, so the lemma gives no residual set inside it). For the increasing
/// mixed-power law this is the root of G_in(r) = dbar when it is <= eps; for the
/// decreasing Gaussian law it is 0 whenever G_in(0+) = Lambda sqrt(pi/2) >= dbar.
pub fn residual_radius<T: Real>(gain: &HybridGain<T>, dbar: T) -> Option<T> {
    let c = gain.config();
    let eps = c.eps;
    match c.inner {
        InnerLaw::MixedPower { .. } => {
            if gain.inner(eps) < dbar {
                return None;
            }
            let g = |r: T| gain.inner(r) - dbar;
            Some(roots::first_ge(g, T::zero(), eps, BISECTION_STEPS))
        }
        InnerLaw::Gaussian { .. } => {
            if gain.inner(T::zero()) >= dbar {
                Some(T::zero())
            } else {
                None
            }
        }
    }
}
