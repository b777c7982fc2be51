//! The tight command bound and the saturation-aware certificate (docs/certificates.md).
//!
//! For the second-order PPF-aware laws (barrier, as written) on the integrator or the
//! oscillator, the unsaturated loop is the cascade
//!
//! - s' = -G_hyb(s) sigma(s) + d, |d| <= d_max, and
//! - y' = F(t, y, s), increasing in s: y = xi with F = chi(y, rho) (s - c y - rho' erf(y))
//!   (barrier), y = e1/rho with F = (s - (c + rho') y)/rho (as written).
//!
//! From a box X of initial conditions, upper and lower solutions of both (linear on each
//! time slab, with a slope that bounds the right-hand side over the slab's interval
//! enclosure, see [`Iv`]) give a tube [s_lo(t), s_hi(t)] x [y_lo(t), y_hi(t)] that holds
//! every trajectory from X under every admissible disturbance, on [0, t_end]; after
//! t_end the static certificate (|s| <= max(S, r*), y inside its root) from the tube's
//! end covers t >= t_end. The command |u_unsat| is then bounded over the tube by
//! branch and bound on boxes of (t, y, s): each box's interval enclosure is an upper
//! bound, its midpoint's value a lower bound (a sampled point of the tube), and boxes
//! are split until the largest upper bound is within [`REL_TOL`] of the best lower
//! bound (or the decision against a threshold is made).
//!
//! When the bound is <= u_max the saturation never acts from X, so the saturated loop
//! is the unsaturated one and the envelope certificate (sup |e1|/rho <= erf(max |y|) or
//! max |y|) holds under |u| <= u_max.

use super::design::{Design, barrier_xi_root};
use super::interval::Iv;
use crate::scenario::{BuiltPlant, Scenario};
use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::*;
use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// The relative tolerance of the branch and bound: upper - lower <= REL_TOL * lower.
pub const REL_TOL: f64 = 1e-3;

/// Time slabs of the tube over the horizon.
const SLABS: usize = 3000;

/// Substeps of the sliding variable's solutions in one slab (its rate changes fast at
/// the tube's edge).
const S_SUBSTEPS: usize = 64;

/// Box evaluations allowed in one branch and bound.
const MAX_EVALS: usize = 40_000;

/// The command bound over the tube from a box of initial conditions.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CommandBound {
    /// A rigorous upper bound on sup |u_unsat| over the tube (infinite when the tube is
    /// not bounded).
    pub upper: f64,
    /// The largest |u_unsat| found at a point of the tube (a lower bound of the sup over
    /// the tube, not necessarily reached by a trajectory).
    pub lower: f64,
    /// The bound on sup |e1|/rho over the tube.
    pub peak: f64,
    /// Boxes evaluated.
    pub boxes: usize,
}

/// The certified set: the largest box X(r) = [e1 - r, e1 + r] x [e2 - r, e2 + r] around
/// an initial condition on which the command bound is <= u_max.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CertifiedSet {
    /// The centre (the scenario's initial condition).
    pub center: [f64; 2],
    /// The half-width r (None when even the point fails).
    pub radius: Option<f64>,
    /// The bound from the point itself (r = 0).
    pub at_point: CommandBound,
    /// u_max.
    pub u_max: f64,
}

/// The law's numbers the tube needs.
#[derive(Debug, Clone, Copy)]
pub(super) struct Ctx {
    barrier: bool,
    c: f64,
    wn2: f64,
    damp: f64,
    pub(super) d_max: f64,
    rho0: f64,
    rho_inf: f64,
    lambda: f64,
    t_end: f64,
    design: Design,
    /// The actuator limit of the saturated loop's tube (docs/certificates.md, section
    /// 3b); `None` for the unsaturated loop.
    pub(super) sat: Option<f64>,
}

impl Ctx {
    pub(super) fn new(scn: &Scenario, d: &Design) -> Option<Self> {
        let (wn2, damp) = match scn.model_plant() {
            BuiltPlant::Integrator(_) => (0.0, 0.0),
            BuiltPlant::Oscillator(p) => {
                let (wn, z) = (p.0.wn(), p.0.zeta());
                (wn * wn, 2.0 * z * wn)
            }
            BuiltPlant::Expr(_) => return None,
        };
        let barrier = match d.kind {
            LawKind::PpfBarrier => true,
            LawKind::PpfAsWritten => false,
            _ => return None,
        };
        (scn.order() == Order::Second).then_some(Self {
            barrier,
            c: d.c,
            wn2,
            damp,
            d_max: scn.d_bound(),
            rho0: scn.ppf.rho0(),
            rho_inf: scn.ppf.rho_inf(),
            lambda: scn.ppf.lambda(),
            t_end: scn.sim.t_end,
            design: *d,
            sat: None,
        })
    }
    /// rho and rho' over a time interval.
    fn rho(&self, t: Iv) -> (Iv, Iv) {
        let amp = Iv::point(self.rho0).sub(Iv::point(self.rho_inf));
        let e = t.scale(-self.lambda).exp();
        let rho = Iv::point(self.rho_inf).add(e.mul(amp));
        let rho_dot = e.mul(amp).scale(-self.lambda);
        (rho, rho_dot)
    }
    /// G_hyb(r) sigma(r) over r >= 0.
    fn h_pos(&self, r: Iv) -> Iv {
        let d = &self.design;
        let eps = d.cfg().eps;
        let ulps = 8;
        let sig = match d.sign {
            SignFn::Hard => Iv::new(if r.lo > 0.0 { 1.0 } else { 0.0 }, 1.0),
            _ => r.mono_up_ulps(|x| d.sigma(x), ulps),
        };
        let mut g: Option<Iv> = None;
        if r.lo <= eps {
            let ri = Iv::new(r.lo, r.hi.min(eps));
            let gi = match d.cfg().inner {
                InnerLaw::Gaussian { .. } => ri.neg().mono_up_ulps(|x| d.gain.inner(-x), ulps),
                InnerLaw::MixedPower { .. } => ri.mono_up_ulps(|x| d.gain.inner(x), ulps),
            };
            g = Some(gi);
        }
        if r.hi > eps {
            let go = Iv::new(r.lo.max(eps), r.hi).mono_up_ulps(|x| d.gain.outer(x), ulps);
            g = Some(g.map_or(go, |a| a.hull(go)));
        }
        g.unwrap_or(Iv::point(0.0)).mul(sig)
    }
    /// G_hyb(|s|) sign(s) over an interval of s (odd in s).
    fn phi(&self, s: Iv) -> Iv {
        let mut out: Option<Iv> = None;
        if s.hi >= 0.0 {
            out = Some(self.h_pos(Iv::new(s.lo.max(0.0), s.hi)));
        }
        if s.lo < 0.0 {
            let n = self.h_pos(Iv::new((-s.hi).max(0.0), -s.lo)).neg();
            out = Some(out.map_or(n, |a| a.hull(n)));
        }
        out.unwrap_or(Iv::point(0.0))
    }
    /// An upper bound of s' over an interval of s: -phi(s) + d_max, or under saturation
    /// clamp(-phi, -u_max - B, u_max - B) + d_max with B the least assumed u_eq
    /// (section 3b).
    fn s_rate_up(&self, s: Iv, sat: Option<&super::saturated::SatBounds>) -> f64 {
        let x = -self.phi(s).lo;
        let x = match sat {
            None => x,
            Some(b) => {
                let lo = b.least(s);
                x.clamp(-b.u_max - lo, b.u_max - lo)
            }
        };
        x + self.d_max
    }
    /// An upper bound of (-s)' over an interval of s: phi(s) + d_max, or under
    /// saturation clamp(phi, A - u_max, A + u_max) + d_max with A the largest assumed u_eq.
    fn s_rate_down(&self, s: Iv, sat: Option<&super::saturated::SatBounds>) -> f64 {
        let x = self.phi(s).hi;
        let x = match sat {
            None => x,
            Some(b) => {
                let hi = b.most(s);
                x.clamp(hi - b.u_max, hi + b.u_max)
            }
        };
        x + self.d_max
    }
    /// F(t, y, s) of the y-dynamics.
    fn f_y(&self, t: Iv, y: Iv, s: Iv) -> Iv {
        let (rho, rho_dot) = self.rho(t);
        if self.barrier {
            let chi = y
                .sqr()
                .exp()
                .scale(std::f64::consts::PI.sqrt() / 2.0)
                .div(rho);
            let br = s.sub(y.scale(self.c)).sub(rho_dot.mul(y.erf()));
            chi.mul(br)
        } else {
            s.sub(rho_dot.add(Iv::point(self.c)).mul(y)).div(rho)
        }
    }
    /// u_unsat over a box (g = 1 for the integrator and oscillator).
    fn u(&self, t: Iv, y: Iv, s: Iv) -> Iv {
        self.u_eq(t, y, s).sub(self.phi(s))
    }
    /// The equivalent command u_eq = u_unsat + phi(s) (everything but the switching
    /// term) over a box.
    pub(super) fn u_eq(&self, t: Iv, y: Iv, s: Iv) -> Iv {
        let (rho, rho_dot) = self.rho(t);
        let psi = if self.barrier { y.erf() } else { y };
        let e1 = rho.mul(psi);
        let e2 = s.sub(y.scale(self.c));
        let minus_f = e2.scale(self.damp).add(e1.scale(self.wn2));
        let inner = e2.sub(rho_dot.mul(psi));
        let coupling = if self.barrier {
            let chi = y
                .sqr()
                .exp()
                .scale(std::f64::consts::PI.sqrt() / 2.0)
                .div(rho);
            chi.mul(inner).scale(self.c)
        } else {
            inner.scale(self.c).div(rho)
        };
        minus_f.sub(coupling)
    }
}

/// One slab of an upper solution of z' <= f(z) (f gives an upper bound of the
/// right-hand side over an interval of z, the slab's time fixed inside f): the end
/// value and the slab's hull, or None when no slope is found.
fn upper_slab(z: f64, dt: f64, f: impl Fn(Iv) -> f64) -> Option<(f64, Iv)> {
    let mut v = f(Iv::point(z));
    for _ in 0..40 {
        if !v.is_finite() {
            return None;
        }
        let end = super::interval::next_up(z + dt * v);
        let hull = Iv::new(z, end);
        let w = f(hull);
        if w <= (end - z) / dt {
            return Some((end, hull));
        }
        v = w + w.abs() * 1e-9 + 1e-300;
    }
    None
}

/// [`upper_slab`] over [`S_SUBSTEPS`] equal parts of a slab: the end value and the hull.
fn substeps(z: f64, dt: f64, f: impl Fn(Iv) -> f64) -> Option<(f64, Iv)> {
    let h = dt / S_SUBSTEPS as f64;
    let mut hull = Iv::point(z);
    let mut z = z;
    for _ in 0..S_SUBSTEPS {
        let (end, part) = upper_slab(z, h, &f)?;
        hull = hull.hull(part);
        z = end;
    }
    Some((z, hull))
}

/// One slab of the tube from z = [s_lo, s_hi, y_lo, y_hi] at its start, with the s rates
/// of the unsaturated loop or of the saturated loop with u_eq's bounds `sat` on the
/// slab: the end state, the y-hull and the s-hull.
pub(super) fn slab(
    ctx: &Ctx,
    t: Iv,
    dt: f64,
    z: [f64; 4],
    sat: Option<&super::saturated::SatBounds>,
) -> Option<([f64; 4], Iv, Iv)> {
    let [s_lo, s_hi, y_lo, y_hi] = z;
    let (sh, sh_hull) = substeps(s_hi, dt, |s| ctx.s_rate_up(s, sat))?;
    let (sl, sl_hull) = substeps(-s_lo, dt, |z| ctx.s_rate_down(z.neg(), sat))?;
    let s_max = Iv::point(sh_hull.hi);
    let s_min = Iv::point(-sl_hull.hi);
    let (yh, yh_hull) = upper_slab(y_hi, dt, |y| ctx.f_y(t, y, s_max).hi)?;
    let (yl, yl_hull) = upper_slab(-y_lo, dt, |z| ctx.f_y(t, z.neg(), s_min).neg().hi)?;
    let yb = Iv::new(-yl_hull.hi, yh_hull.hi);
    Some(([-sl, sh, -yl, yh], yb, Iv::new(-sl_hull.hi, sh_hull.hi)))
}

/// The tube: per slab, (t, y-hull, s-hull); and the tail after t_end.
pub(super) type Tube = Vec<(Iv, Iv, Iv)>;

/// The tube from initial boxes y0 and s0, or None when it is not bounded.
pub(super) fn tube(ctx: &Ctx, y0: Iv, s0: Iv) -> Option<Tube> {
    let dt = ctx.t_end / SLABS as f64;
    let mut z = [s0.lo, s0.hi, y0.lo, y0.hi];
    let mut out = Vec::with_capacity(SLABS + 1);
    let y_cap = if ctx.barrier { 6.0 } else { 1.0 };
    for k in 0..SLABS {
        let t = Iv::new(k as f64 * dt, ((k + 1) as f64 * dt).min(ctx.t_end));
        let (next, yb, sb) = match ctx.sat {
            None => slab(ctx, t, dt, z, None)?,
            Some(u_max) => super::saturated::slab_saturated(ctx, t, dt, z, u_max)?,
        };
        if !(yb.mag() < y_cap) {
            return None;
        }
        out.push((t, yb, sb));
        z = next;
    }
    let [s_lo, s_hi, y_lo, y_hi] = z;
    // After t_end: |s| <= max(|s|, r*) and |y| inside the static root with R(t_end).
    let r = ctx.design.r_star(ctx.d_max)?;
    let s_top = s_lo.abs().max(s_hi.abs()).max(r);
    let r_end = ctx.rho(Iv::point(ctx.t_end)).1.mag();
    let y_top = y_lo.abs().max(y_hi.abs()).max(if ctx.barrier {
        barrier_xi_root(s_top, ctx.c, r_end) * (1.0 + 1e-9)
    } else if ctx.c > r_end {
        s_top / (ctx.c - r_end) * (1.0 + 1e-9)
    } else {
        return None;
    });
    if !(y_top < y_cap) {
        return None;
    }
    let tail = (
        Iv::new(ctx.t_end, f64::INFINITY),
        Iv::new(-y_top, y_top),
        Iv::new(-s_top, s_top),
    );
    // Saturated: |s| keeps decreasing outside r* only with authority > d_max there.
    if let Some(u_max) = ctx.sat
        && !super::saturated::local_bounds(ctx, tail.0, tail.1, tail.2, u_max).reaches(ctx.d_max)
    {
        return None;
    }
    out.push(tail);
    Some(out)
}

/// A box of the branch and bound with its upper bound.
#[derive(Debug, Clone, Copy)]
struct Cell {
    ub: f64,
    t: Iv,
    y: Iv,
    s: Iv,
}

impl PartialEq for Cell {
    fn eq(&self, o: &Self) -> bool {
        self.ub.total_cmp(&o.ub) == Ordering::Equal
    }
}
impl Eq for Cell {}
impl PartialOrd for Cell {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Cell {
    fn cmp(&self, o: &Self) -> Ordering {
        self.ub.total_cmp(&o.ub)
    }
}

/// The command or the equivalent command over a box ([`Ctx::u`], [`Ctx::u_eq`]).
pub(super) type Of = fn(&Ctx, Iv, Iv, Iv) -> Iv;

/// sup |u| over the tube by branch and bound; stops early once the answer to
/// "sup <= threshold" is known (when a threshold is given).
fn sup_u(ctx: &Ctx, tube: &Tube, threshold: Option<f64>) -> (f64, f64, usize) {
    sup_of(ctx, Ctx::u, false, tube, threshold)
}

/// sup |of| (sup of, when `signed`) over the tube by branch and bound ([`sup_u`]):
/// (upper bound, sampled lower bound, boxes).
pub(super) fn sup_of(
    ctx: &Ctx,
    of: Of,
    signed: bool,
    tube: &Tube,
    threshold: Option<f64>,
) -> (f64, f64, usize) {
    let mid = |b: Iv| if b.hi.is_finite() { b.mid() } else { b.lo };
    let point = |t: Iv, y: Iv, s: Iv| {
        let v = of(
            ctx,
            Iv::point(mid(t)),
            Iv::point(y.mid()),
            Iv::point(s.mid()),
        )
        .mid();
        if signed { v } else { v.abs() }
    };
    let mut heap = BinaryHeap::new();
    let mut lower = if signed { f64::NEG_INFINITY } else { 0.0_f64 };
    let mut evals = 0;
    let ext = tube.iter().fold((0.0_f64, 0.0_f64), |a, (_, y, s)| {
        (a.0.max(y.width()), a.1.max(s.width()))
    });
    let push = |heap: &mut BinaryHeap<Cell>, lower: &mut f64, t: Iv, y: Iv, s: Iv| {
        let v = of(ctx, t, y, s);
        let ub = if signed { v.hi } else { v.mag() };
        *lower = lower.max(point(t, y, s));
        heap.push(Cell {
            ub: if ub.is_nan() { f64::INFINITY } else { ub },
            t,
            y,
            s,
        });
    };
    for &(t, y, s) in tube {
        push(&mut heap, &mut lower, t, y, s);
        evals += 1;
    }
    let dt = ctx.t_end / SLABS as f64;
    while let Some(c) = heap.pop() {
        let close = if signed {
            c.ub <= lower + REL_TOL * lower.abs() + 1e-12
        } else {
            c.ub <= lower * (1.0 + REL_TOL) + 1e-12
        };
        let done =
            close || threshold.is_some_and(|th| lower > th || c.ub <= th) || evals >= MAX_EVALS;
        if done {
            return (c.ub, lower, evals);
        }
        // Split the widest side relative to the tube's extent (time: a slab).
        let wt = if c.t.hi.is_finite() {
            c.t.width() / dt
        } else {
            0.0
        };
        let wy = c.y.width() / ext.0.max(1e-300);
        let ws = c.s.width() / ext.1.max(1e-300);
        let halves = if wt >= wy && wt >= ws {
            let (a, b) = c.t.split();
            [(a, c.y, c.s), (b, c.y, c.s)]
        } else if wy >= ws {
            let (a, b) = c.y.split();
            [(c.t, a, c.s), (c.t, b, c.s)]
        } else {
            let (a, b) = c.s.split();
            [(c.t, c.y, a), (c.t, c.y, b)]
        };
        for (t, y, s) in halves {
            push(&mut heap, &mut lower, t, y, s);
            evals += 1;
        }
    }
    (lower, lower, evals)
}

/// The bound on sup |e1|/rho over the tube.
pub(super) fn tube_peak(ctx: &Ctx, tube: &Tube) -> f64 {
    let y_top = tube.iter().map(|(_, y, _)| y.mag()).fold(0.0, f64::max);
    if ctx.barrier {
        Iv::point(y_top).erf().hi
    } else {
        y_top
    }
}

/// The tube's initial boxes from a box of (e1, e2).
pub(super) fn initial_box(ctx: &Ctx, e1: Iv, e2: Iv) -> Option<(Iv, Iv)> {
    let rho0 = ctx.rho0;
    let y0 = if ctx.barrier {
        let a = xi_from_x(e1.lo, rho0).ok()?;
        let b = xi_from_x(e1.hi, rho0).ok()?;
        // erfinv's error is a few ulps; widen by a relative 1e-12.
        Iv::new(a - a.abs() * 1e-12 - 1e-300, b + b.abs() * 1e-12 + 1e-300)
    } else {
        if !(e1.mag() < rho0) {
            return None;
        }
        e1.div(Iv::point(rho0))
    };
    Some((y0, e2.add(y0.scale(ctx.c))))
}

/// The command bound from the box e1 x e2 of initial conditions (None when the law,
/// plant or order has no tube, or the box is not inside the envelope).
pub fn command_bound(
    scn: &Scenario,
    d: &Design,
    e1: (f64, f64),
    e2: (f64, f64),
    threshold: Option<f64>,
) -> Option<CommandBound> {
    let ctx = Ctx::new(scn, d)?;
    let (y0, s0) = initial_box(&ctx, Iv::new(e1.0, e1.1), Iv::new(e2.0, e2.1))?;
    let inf = CommandBound {
        upper: f64::INFINITY,
        lower: 0.0,
        peak: f64::INFINITY,
        boxes: 0,
    };
    let Some(tube) = tube(&ctx, y0, s0) else {
        return Some(inf);
    };
    let peak = tube_peak(&ctx, &tube);
    let (upper, lower, boxes) = sup_u(&ctx, &tube, threshold);
    Some(CommandBound {
        upper,
        lower,
        peak,
        boxes,
    })
}

/// The largest r in [0, cap] with ok(r), by bisection to `tol` (ok(0) assumed).
fn bisect(ok: impl Fn(f64) -> bool, cap: f64, tol: f64) -> f64 {
    if ok(cap) {
        return cap;
    }
    bisect_in(ok, 0.0, cap, |lo, hi| hi - lo <= tol)
}

/// Bisection of [lo, hi] with ok(lo) and not ok(hi) until `done(lo, hi)`: the last lo.
pub(super) fn bisect_in(
    ok: impl Fn(f64) -> bool,
    mut lo: f64,
    mut hi: f64,
    done: impl Fn(f64, f64) -> bool,
) -> f64 {
    while !done(lo, hi) {
        let m = 0.5 * (lo + hi);
        if ok(m) {
            lo = m;
        } else {
            hi = m;
        }
    }
    lo
}

/// The certified set around x0 for design `d` with actuator limit `u_max`: the
/// largest r (bisection to a relative 1e-3 of rho0) with the bound over X(r) <= u_max
/// and peak < 1. None when the law has no tube.
pub fn certified_set(scn: &Scenario, d: &Design, x0: [f64; 2], u_max: f64) -> Option<CertifiedSet> {
    let ok = |r: f64| {
        command_bound(
            scn,
            d,
            (x0[0] - r, x0[0] + r),
            (x0[1] - r, x0[1] + r),
            Some(u_max),
        )
        .is_some_and(|b| b.upper <= u_max && b.peak < 1.0)
    };
    let at_point = command_bound(scn, d, (x0[0], x0[0]), (x0[1], x0[1]), None)?;
    let radius = (at_point.upper <= u_max && at_point.peak < 1.0).then(|| {
        let cap = (scn.ppf.rho0() - x0[0].abs()) * (1.0 - 1e-9);
        bisect(ok, cap, 1e-3 * scn.ppf.rho0())
    });
    Some(CertifiedSet {
        center: x0,
        radius,
        at_point,
        u_max,
    })
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::analysis::{Probe, certificate_with_tube};
    use crate::scenario::{self, Scenario};

    /// The certified scenario's text with `from` replaced by `to`.
    fn variant(edits: &[(&str, &str)]) -> Scenario {
        variant_of("paper-second-order-certified.toml", edits)
    }

    /// The shipped scenario `scenarios/FILE` with each `from` replaced by `to` (each must
    /// occur).
    pub(in crate::analysis) fn variant_of(file: &str, edits: &[(&str, &str)]) -> Scenario {
        let path = format!("{}/../../scenarios/{file}", env!("CARGO_MANIFEST_DIR"));
        let mut text = std::fs::read_to_string(path).unwrap();
        for (from, to) in edits {
            assert!(text.contains(from), "{from}");
            text = text.replace(from, to);
        }
        Scenario::from_text(&text, "variant.toml").unwrap()
    }

    /// Peak |u_unsat| and J_peak of controller 0 from x0.
    fn simulate(scn: &Scenario, x0: [f64; 2]) -> (f64, f64) {
        let mut rec = (ppsmc_sim::prelude::MetricsAcc::new(0.01), Probe::default());
        let stop = scn
            .run_into(&scn.controllers[0], [x0[0], x0[1]], &mut rec)
            .unwrap();
        assert!(stop.completed(), "{stop:?}");
        (rec.1.peak_u_unsat, rec.0.finish().j_peak)
    }

    fn design(scn: &Scenario) -> Design {
        Design::new(scn, &scn.controllers[0], scn.initial[0]).unwrap()
    }

    /// On the shipped certified design the tube bound is a bound (above the simulated
    /// peak |u| and J_peak), far below the box bound, and within REL_TOL of its sampled
    /// lower side; it exceeds u_max, so no set is certified at the limit.
    #[test]
    fn tube_bound_encloses_simulation_on_the_certified_design() {
        let scn = scenario::load("paper-second-order-certified").unwrap();
        let d = design(&scn);
        let x0 = scn.initial[0];
        let b = command_bound(&scn, &d, (x0[0], x0[0]), (x0[1], x0[1]), None).unwrap();
        let (u_sim, j_sim) = simulate(&scn, [x0[0], x0[1]]);
        assert!(b.lower <= b.upper && b.upper <= b.lower * (1.0 + REL_TOL) + 1e-12);
        assert!(
            u_sim <= b.upper && j_sim <= b.peak && b.peak < 1.0,
            "{b:?} {u_sim} {j_sim}"
        );
        let cert = certificate_with_tube(&scn, &d, x0);
        assert!(b.upper < cert.u_box / 100.0 && cert.u_bound == b.upper);
        let set = certified_set(&scn, &d, [x0[0], x0[1]], 6.097).unwrap();
        assert!(set.radius.is_none() && set.at_point.upper > 6.097);
    }

    /// With a larger actuator limit the point and a set around it are certified; runs
    /// from the set's corners under several disturbances never ask for more than the
    /// bound nor leave the bound on |e1|/rho, and never saturate.
    #[test]
    fn certified_set_holds_in_simulation() {
        let dists = [
            "kind = \"sine\"\namplitude = 0.25\nomega = 10.0\nphase = 0.0",
            "kind = \"sine\"\namplitude = 0.25\nomega = 3.0\nphase = 3.1",
            "kind = \"constant\"\nvalue = 0.25",
            "kind = \"constant\"\nvalue = -0.25",
        ];
        let base = variant(&[("u_max = 6.097", "u_max = 9.0")]);
        let d = design(&base);
        let x0 = [2.0, -0.3];
        let set = certified_set(&base, &d, x0, 9.0).unwrap();
        let r = set.radius.expect("certified at u_max = 9");
        assert!(r > 0.0, "{set:?}");
        let b = command_bound(
            &base,
            &d,
            (x0[0] - r, x0[0] + r),
            (x0[1] - r, x0[1] + r),
            None,
        )
        .unwrap();
        assert!(b.upper <= 9.0 * (1.0 + REL_TOL) && b.peak < 1.0, "{b:?}");
        for dist in dists {
            let scn = variant(&[
                ("u_max = 6.097", "u_max = 9.0"),
                (
                    "kind = \"sine\"\namplitude = 0.25\nomega = 10.0\nphase = 0.0",
                    dist,
                ),
            ]);
            for (i, j) in [
                (-1.0, -1.0),
                (-1.0, 1.0),
                (1.0, -1.0),
                (1.0, 1.0),
                (0.0, 0.0),
            ] {
                let (u, jp) = simulate(&scn, [x0[0] + i * r, x0[1] + j * r]);
                assert!(
                    u <= b.upper && u <= 9.0 && jp <= b.peak,
                    "{dist} {i} {j}: {u} {jp} {b:?}"
                );
            }
        }
    }

    /// Without a disturbance the tube is one trajectory (up to the slabs' width), and
    /// the bound is tight: within 1 % of the simulated peak |u| and J_peak.
    #[test]
    fn tube_bound_is_tight_without_disturbance() {
        let scn = variant(&[
            ("amplitude = 0.25", "amplitude = 0.0"),
            ("u_max = 6.097", "u_max = 100.0"),
        ]);
        assert_eq!(scn.d_bound(), 0.0);
        let d = design(&scn);
        let x0 = scn.initial[0];
        let b = command_bound(&scn, &d, (x0[0], x0[0]), (x0[1], x0[1]), None).unwrap();
        let (u_sim, j_sim) = simulate(&scn, [x0[0], x0[1]]);
        assert!(u_sim <= b.upper && b.upper <= u_sim * 1.01, "{b:?} {u_sim}");
        assert!(j_sim <= b.peak && b.peak <= j_sim * 1.01, "{b:?} {j_sim}");
    }
}
