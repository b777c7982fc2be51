//! The saturated loop's certificate (docs/certificates.md, section 3b).
//!
//! With g = 1 (integrator, oscillator) the command splits as u_unsat = u_eq - phi(s):
//! the equivalent command u_eq = -f - c chi (e2 - rho' erf(xi)) (barrier) or
//! -f - (c/rho)(e2 - rho' p) (as written), and the switching term phi(s) = G_hyb sgn_fn(s).
//! Under |u| <= u_max the sliding variable obeys, exactly,
//!
//!   s' = sat(u_eq - phi(s)) - u_eq + d = clamp(-phi(s), -u_max - u_eq, u_max - u_eq) + d,
//!
//! which is nondecreasing in u_eq's bounds. On each slab of the tube of
//! [`super::command`], a guessed cell (t, y, s) gives interval bounds u_eq in [B+, A+]
//! where s >= 0 and [B-, A-] where s <= 0; the slab is built with these clamped rates
//! and accepted when its hulls lie inside the guess (otherwise the guess grows: a fixed
//! point per slab, from the unsaturated slab). The y-dynamics do not involve u, so the
//! tube's peak bounds |e1|/rho. After the horizon the static certificate needs |s| to
//! keep decreasing outside r*: u_max + B+ > d_max and u_max - A- > d_max on the tail.

use super::command::{Ctx, initial_box, slab, tube, tube_peak};
use super::design::Design;
use super::interval::Iv;
use crate::scenario::Scenario;

/// Assumed (or verified) bounds on u_eq on each side of the sliding surface.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SatBounds {
    /// The actuator limit.
    pub u_max: f64,
    /// [inf, sup] of u_eq where s >= 0.
    pub pos: [f64; 2],
    /// [inf, sup] of u_eq where s <= 0.
    pub neg: [f64; 2],
}

impl SatBounds {
    /// The least assumed u_eq over the sides an interval of s touches.
    pub(super) fn least(&self, s: Iv) -> f64 {
        match (s.hi >= 0.0, s.lo <= 0.0) {
            (true, true) => self.pos[0].min(self.neg[0]),
            (true, false) => self.pos[0],
            _ => self.neg[0],
        }
    }
    /// The largest assumed u_eq over the sides an interval of s touches.
    pub(super) fn most(&self, s: Iv) -> f64 {
        match (s.hi >= 0.0, s.lo <= 0.0) {
            (true, true) => self.pos[1].max(self.neg[1]),
            (true, false) => self.pos[1],
            _ => self.neg[1],
        }
    }
    /// The switching authority the limit leaves after the equivalent command, on the
    /// worse side: min(u_max + B+, u_max - A-); it must exceed d_max.
    pub fn authority(&self) -> f64 {
        (self.u_max + self.pos[0]).min(self.u_max - self.neg[1])
    }
    /// Whether the authority exceeds d_max (with a relative margin for rounding).
    pub(super) fn reaches(&self, d_max: f64) -> bool {
        self.authority() > d_max * (1.0 + 1e-9) + 1e-12
    }
}

/// The saturated loop's certificate from a box of initial conditions.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SaturatedBound {
    /// The bound on sup |e1|/rho over the saturated tube (infinite when the tube is not
    /// bounded).
    pub peak: f64,
    /// u_max.
    pub u_max: f64,
}

impl SaturatedBound {
    /// Whether the envelope is certified under |u| <= u_max.
    pub fn certified(&self) -> bool {
        self.peak < 1.0
    }
}

/// Subdivisions of a cell's y and s sides for the interval bounds of u_eq.
const SPLITS: usize = 4;

/// Guesses tried per slab.
const MAX_GUESSES: usize = 8;

/// Interval bounds of u_eq over the cell (t, y, s), split by the sign of s.
pub(super) fn local_bounds(ctx: &Ctx, t: Iv, y: Iv, s: Iv, u_max: f64) -> SatBounds {
    let part = |s: Iv| {
        let mut acc: Option<Iv> = None;
        for i in 0..SPLITS {
            let yi = Iv::new(piece(y, i).lo, piece(y, i).hi);
            for j in 0..SPLITS {
                let v = ctx.u_eq(t, yi, piece(s, j));
                acc = Some(acc.map_or(v, |a| a.hull(v)));
            }
        }
        acc.map(|v| [v.lo, v.hi])
    };
    let pos = (s.hi >= 0.0)
        .then(|| part(Iv::new(s.lo.max(0.0), s.hi)))
        .flatten();
    let neg = (s.lo <= 0.0)
        .then(|| part(Iv::new(s.lo, s.hi.min(0.0))))
        .flatten();
    let none = [f64::NEG_INFINITY, f64::INFINITY];
    SatBounds {
        u_max,
        pos: pos.or(neg).unwrap_or(none),
        neg: neg.or(pos).unwrap_or(none),
    }
}

/// The i-th of [`SPLITS`] equal parts of an interval (outward: the ends are the
/// interval's own at i = 0 and i = SPLITS - 1).
fn piece(v: Iv, i: usize) -> Iv {
    let w = v.width() / SPLITS as f64;
    let lo = if i == 0 { v.lo } else { v.lo + w * i as f64 };
    let hi = if i + 1 == SPLITS {
        v.hi
    } else {
        v.lo + w * (i + 1) as f64
    };
    Iv::new(lo.min(hi), hi.max(lo))
}

/// One slab of the saturated loop's tube: guesses a cell (from the unsaturated slab,
/// or the start state), bounds u_eq on it, builds the slab with the clamped rates and
/// accepts it when its hulls lie inside the guess; otherwise widens the guess.
pub(super) fn slab_saturated(
    ctx: &Ctx,
    t: Iv,
    dt: f64,
    z: [f64; 4],
    u_max: f64,
) -> Option<([f64; 4], Iv, Iv)> {
    let [s_lo, s_hi, y_lo, y_hi] = z;
    let start = (Iv::new(y_lo, y_hi), Iv::new(s_lo, s_hi));
    let (mut gy, mut gs) = match slab(ctx, t, dt, z, None) {
        Some((_, yb, sb)) => (yb.hull(start.0), sb.hull(start.1)),
        None => start,
    };
    for _ in 0..MAX_GUESSES {
        let b = local_bounds(ctx, t, gy, gs, u_max);
        let (next, yb, sb) = slab(ctx, t, dt, z, Some(&b))?;
        let inside = |g: Iv, h: Iv| g.lo <= h.lo && h.hi <= g.hi;
        if inside(gy, yb) && inside(gs, sb) {
            return Some((next, yb, sb));
        }
        // Grow the guess past the slab's hulls by their own width (at least 1e-9).
        let grow = |g: Iv, h: Iv| {
            let w = h.width().max(g.width()).max(1e-9);
            Iv::new(g.lo.min(h.lo) - 0.5 * w, g.hi.max(h.hi) + 0.5 * w)
        };
        (gy, gs) = (grow(gy, yb), grow(gs, sb));
    }
    None
}

/// The saturated loop's certificate from the box e1 x e2 under |u| <= u_max (see the
/// module docs). `None` when the law or plant has no tube or the box is not inside the
/// envelope; an infinite peak when the saturated tube is not bounded.
pub fn saturated_bound(
    scn: &Scenario,
    d: &Design,
    e1: (f64, f64),
    e2: (f64, f64),
    u_max: f64,
) -> Option<SaturatedBound> {
    let mut ctx = Ctx::new(scn, d)?;
    let (y0, s0) = initial_box(&ctx, Iv::new(e1.0, e1.1), Iv::new(e2.0, e2.1))?;
    ctx.sat = Some(u_max);
    let peak = tube(&ctx, y0, s0).map_or(f64::INFINITY, |tb| tube_peak(&ctx, &tb));
    Some(SaturatedBound { peak, u_max })
}

/// The saturated loop's certified set around x0: the largest r (bisection to 1e-3 rho0)
/// with the saturated certificate on X(r) = [e1 - r, e1 + r] x [e2 - r, e2 + r].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SaturatedSet {
    /// The centre (the scenario's initial condition).
    pub center: [f64; 2],
    /// The half-width r (None when even the point fails).
    pub radius: Option<f64>,
    /// The certificate from the point itself.
    pub at_point: SaturatedBound,
}

/// [`SaturatedSet`] of design `d` around x0 under |u| <= u_max; None when the law has
/// no tube.
pub fn saturated_set(scn: &Scenario, d: &Design, x0: [f64; 2], u_max: f64) -> Option<SaturatedSet> {
    let at = |r: f64| {
        saturated_bound(
            scn,
            d,
            (x0[0] - r, x0[0] + r),
            (x0[1] - r, x0[1] + r),
            u_max,
        )
    };
    let at_point = at(0.0)?;
    let radius = at_point.certified().then(|| {
        let cap = (scn.ppf.rho0() - x0[0].abs()) * (1.0 - 1e-9);
        let ok = |r: f64| at(r).is_some_and(|b| b.certified());
        grow_then_bisect(ok, cap, 1e-5 * scn.ppf.rho0())
    });
    Some(SaturatedSet {
        center: x0,
        radius,
        at_point,
    })
}

/// The largest r in [0, cap] with ok(r) (ok(0) assumed): doubling from `first`, then
/// bisection to 5 % of r. The saturated sets are small (often below 1e-3 rho0), so a
/// fixed absolute tolerance would round them to 0.
fn grow_then_bisect(ok: impl Fn(f64) -> bool, cap: f64, first: f64) -> f64 {
    let mut lo = 0.0;
    let mut r = first.min(cap);
    let hi = loop {
        if !ok(r) {
            break r;
        }
        lo = r;
        if r >= cap {
            return cap;
        }
        r = (2.0 * r).min(cap);
    };
    super::command::bisect_in(ok, lo, hi, |lo, hi| hi - lo <= 0.05 * hi)
}

#[cfg(test)]
#[path = "saturated_tests.rs"]
mod tests;
