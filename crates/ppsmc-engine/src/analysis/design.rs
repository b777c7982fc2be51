//! A controller's design as the theory sees it (restoring rates, r*, the residual
//! radius) and the certificates S, Xi, P and U derived from it (see the module docs).

use super::AnalysisError;
use crate::scenario::{BuiltPlant, ControllerDef, Scenario};
use ppsmc_core::prelude::*;
use ppsmc_core::{roots, theory};
use ppsmc_sim::prelude::*;

/// 2 / sqrt(pi).
const TWO_OVER_SQRT_PI: f64 = std::f64::consts::FRAC_2_SQRT_PI;

/// The bisection budget of r*, the residual radius and the barrier root.
const BISECTION_STEPS: usize = 200;

/// The doublings allowed while bracketing r* or the residual radius from above.
const MAX_DOUBLINGS: usize = 2000;

/// A controller of a scenario with its validated law parameters (k0 resolved for one
/// initial condition).
#[derive(Debug, Clone, Copy)]
pub struct Design {
    /// Which law.
    pub kind: LawKind,
    /// The hybrid gain.
    pub gain: HybridGain<f64>,
    /// The sign function.
    pub sign: SignFn<f64>,
    /// Surface slope (second-order laws).
    pub c: f64,
    /// Actuator limit.
    pub u_max: Option<f64>,
}

impl Design {
    /// The design of controller `def` for a run from `x0`.
    pub fn new(scn: &Scenario, def: &ControllerDef, x0: State) -> Result<Self, AnalysisError> {
        let law = scn
            .law(&def.spec, x0)
            .map_err(|source| AnalysisError::Controller {
                key: def.key.clone(),
                source,
            })?;
        let core = law.core();
        Ok(Self {
            kind: law.kind(),
            gain: *core.gain(),
            sign: core.sign(),
            c: def.spec.c.unwrap_or(1.0),
            u_max: core.u_max(),
        })
    }
    /// The hybrid gain's configuration.
    pub fn cfg(&self) -> &HybridGainConfig<f64> {
        self.gain.config()
    }
    /// sigma(r) = |sign(r)| for r > 0.
    pub fn sigma(&self, r: f64) -> f64 {
        sigma(self.sign, r)
    }
    /// The inner law's restoring rate G_in(r) sigma(r).
    pub fn h_in(&self, r: f64) -> f64 {
        self.gain.inner(r) * self.sigma(r)
    }
    /// The outer law's restoring rate G_out(r) sigma(r).
    pub fn h_out(&self, r: f64) -> f64 {
        self.gain.outer(r) * self.sigma(r)
    }
    /// The hybrid restoring rate h(r) = G_hyb(r) sigma(r).
    pub fn h(&self, r: f64) -> f64 {
        self.gain.eval(r).gain * self.sigma(r)
    }

    /// r* = sup { r > 0 : h(r) <= dbar }: outside it |s| decreases. `None` when h never
    /// exceeds dbar for large r (k0 + k1 <= dbar).
    pub fn r_star(&self, dbar: f64) -> Option<f64> {
        let c = self.cfg();
        let eps = c.eps;
        if !(c.k0 + c.k1 > dbar) {
            return None;
        }
        if !(self.h_out(eps) > dbar) {
            let hi = roots::double_until(2.0 * eps, MAX_DOUBLINGS, |r| self.h_out(r) > dbar)?;
            return Some(last_le(|r| self.h_out(r) - dbar, eps, hi));
        }
        Some(self.inner_sup_le(dbar))
    }

    /// sup { r in (0, eps] : h_in(r) <= dbar } (0 when h_in > dbar on all of (0, eps]).
    fn inner_sup_le(&self, dbar: f64) -> f64 {
        let eps = self.cfg().eps;
        let grid = tube_grid(eps);
        let last = grid.iter().rposition(|r| !(self.h_in(*r) > dbar));
        match last {
            None => 0.0,
            Some(i) => match (grid.get(i), grid.get(i + 1)) {
                (Some(lo), Some(hi)) => last_le(|r| self.h_in(r) - dbar, *lo, *hi),
                _ => eps,
            },
        }
    }

    /// The residual radius of `residual_in_tube`: with the hard sign the paper's root
    /// (`theory::mixed_power_root`, `eq:residual_guideline`) or `theory::residual_radius`
    /// (Gaussian, `eq:residual_general`); with another sign sup { r <= eps : G_in(r)
    /// sigma(r) <= dbar } when the tube holds, else the root of the extended mixed-power
    /// law. `None` when there is none (Gaussian law that cannot hold dbar at eps).
    pub fn residual(&self, dbar: f64) -> Option<f64> {
        let c = *self.cfg();
        if !(dbar > 0.0) {
            return Some(0.0);
        }
        match (self.sign, c.inner) {
            (SignFn::Hard, InnerLaw::MixedPower { a, b, alpha }) => {
                theory::mixed_power_root(a, b, c.gamma, alpha, dbar)
            }
            (SignFn::Hard, InnerLaw::Gaussian { .. }) => theory::residual_radius(&self.gain, dbar),
            (_, inner) => {
                if self.h_in(c.eps) > dbar {
                    return Some(self.inner_sup_le(dbar));
                }
                match inner {
                    InnerLaw::MixedPower { .. } => {
                        // The extended inner law G_in(r) sigma(r) increases without bound.
                        let hi = roots::double_until(2.0 * c.eps, MAX_DOUBLINGS, |r| {
                            self.h_in(r) > dbar
                        })?;
                        Some(last_le(|r| self.h_in(r) - dbar, c.eps, hi))
                    }
                    InnerLaw::Gaussian { .. } => None,
                }
            }
        }
    }

    /// sup_{0 < r <= upto} h(r): the largest switching term while |s| <= upto.
    pub fn h_sup(&self, upto: f64) -> f64 {
        let eps = self.cfg().eps;
        let inner_top = upto.min(eps);
        let inner = tube_grid(inner_top.max(f64::MIN_POSITIVE))
            .iter()
            .map(|r| self.h_in(*r))
            .fold(0.0_f64, f64::max);
        if upto > eps {
            // G_out and sigma are nondecreasing in r.
            inner.max(self.h_out(upto))
        } else {
            inner
        }
    }
}

/// sigma(r) = |sign(r)|: the sign function's magnitude at r > 0 (1 for the hard sign).
pub fn sigma(sign: SignFn<f64>, r: f64) -> f64 {
    sign.eval(r).abs()
}

/// A grid of (0, top]: 600 geometric points from top 1e-9 and 600 uniform ones, sorted.
fn tube_grid(top: f64) -> Vec<f64> {
    let n = 600;
    let mut g: Vec<f64> = (0..=n)
        .map(|i| top * 1e-9_f64.powf(1.0 - i as f64 / n as f64))
        .chain((1..=n).map(|i| top * i as f64 / n as f64))
        .filter(|r| r.is_finite() && *r > 0.0)
        .collect();
    g.sort_by(f64::total_cmp);
    g
}

/// For g(lo) <= 0 < g(hi): the largest point found with g <= 0 (bisection).
fn last_le<F: Fn(f64) -> f64>(g: F, lo: f64, hi: f64) -> f64 {
    roots::last_le(g, lo, hi, BISECTION_STEPS)
}

/// The unique positive root of c x = s + r erf(x) (barrier certificate); 0 when s = 0
/// and the root is 0.
pub fn barrier_xi_root(s: f64, c: f64, r: f64) -> f64 {
    let f = |x: f64| c * x - s - r * psi(x);
    let hi = (s + r) / c;
    if !(hi > 0.0 && hi.is_finite()) {
        return if hi.is_finite() { 0.0 } else { f64::INFINITY };
    }
    roots::bisect(0.0, hi, BISECTION_STEPS, |x| f(x) > 0.0).1
}

/// sup |f| and inf |g| of the plant at time t over |e1| <= e1max, |e2| <= e2max, and
/// whether they were sampled (expression plants) rather than bounded.
pub fn model_bound(scn: &Scenario, t: f64, e1max: f64, e2max: f64) -> (f64, f64, bool) {
    match scn.model_plant() {
        BuiltPlant::Integrator(_) => (0.0, 1.0, false),
        BuiltPlant::Oscillator(p) => {
            let (wn, z) = (p.0.wn(), p.0.zeta());
            (wn * wn * e1max + 2.0 * z * wn * e2max, 1.0, false)
        }
        BuiltPlant::Expr(p) => {
            let n = 8;
            let second = scn.order() == Order::Second;
            let mut fmax = 0.0_f64;
            let mut gmin = f64::INFINITY;
            for i in 0..=n {
                let e1 = -e1max + 2.0 * e1max * i as f64 / n as f64;
                for j in 0..=(if second { n } else { 0 }) {
                    let e2 = if second {
                        -e2max + 2.0 * e2max * j as f64 / n as f64
                    } else {
                        0.0
                    };
                    let (f, g) = p.model(t, &[e1, e2]);
                    fmax = if f.is_finite() {
                        fmax.max(f.abs())
                    } else {
                        f64::INFINITY
                    };
                    gmin = if g.is_finite() {
                        gmin.min(g.abs())
                    } else {
                        0.0
                    };
                }
            }
            (fmax, gmin, true)
        }
    }
}

/// The certified state bounds of one design from one initial condition.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Certificate {
    /// S: sup |s| (|xi| for the first-order law); infinite when not bounded.
    pub s_bound: f64,
    /// Xi: sup |xi| (first-order and barrier laws); infinite when not bounded.
    pub xi_bound: f64,
    /// P: sup |e1| / rho; >= 1 (or infinite) when the envelope is not certified.
    pub peak: f64,
    /// U: sup |u| asked for on the certified set; infinite when not certified.
    pub u_bound: f64,
    /// Whether U relies on sampling an expression plant.
    pub u_sampled: bool,
    /// The box bound on |u| (the term-by-term bound over the certified box).
    pub u_box: f64,
    /// The largest |u| found at a point of the tube (the lower side of the branch and
    /// bound), when the tube bound applies.
    pub u_lower: Option<f64>,
    /// The half-width r of the certified set X(r) around x0 under the actuator limit
    /// (see [`super::certified_set`]), when the point itself is certified.
    pub radius: Option<f64>,
}

/// The static certificate of `d` (controller of `scn`) from x0 (inside the envelope):
/// S, Xi, P and the box bound U, without the tube (cheap: tune's filter uses it).
pub fn certificate(scn: &Scenario, d: &Design, x0: State) -> Certificate {
    let ppf = &scn.ppf;
    let rho0 = ppf.rho0();
    let r_sup = ppf.sup_neg_rho_dot();
    let xi0 = xi_from_x(x0[0], rho0).unwrap_or(f64::INFINITY);
    let p0 = x0[0] / rho0;
    let eps = d.cfg().eps;
    let inf = f64::INFINITY;
    let mut cert = Certificate {
        s_bound: inf,
        xi_bound: inf,
        peak: inf,
        u_bound: inf,
        u_sampled: false,
        u_box: inf,
        u_lower: None,
        radius: None,
    };
    if !xi0.is_finite() {
        return cert;
    }
    match d.kind {
        LawKind::FirstOrderPpf => {
            let xi_top = xi0.abs().max(eps);
            let dbar = dbar_xi(xi_top, scn.d_bound(), ppf.rho_inf());
            if d.h_out(eps) > dbar
                && let Some(r) = d.r_star(dbar)
            {
                cert.xi_bound = xi0.abs().max(r);
                cert.s_bound = cert.xi_bound;
                cert.peak = psi(cert.xi_bound);
            }
        }
        LawKind::PpfAsWritten | LawKind::PpfBarrier | LawKind::NonPpf => {
            let s0 = match d.kind {
                LawKind::PpfAsWritten => x0[1] + d.c * p0,
                LawKind::PpfBarrier => x0[1] + d.c * xi0,
                _ => x0[1] + d.c * x0[0],
            };
            if let Some(r) = d.r_star(scn.d_bound()) {
                cert.s_bound = s0.abs().max(r);
            }
            let s = cert.s_bound;
            match d.kind {
                LawKind::PpfAsWritten if d.c > r_sup && s.is_finite() => {
                    cert.peak = p0.abs().max(s / (d.c - r_sup));
                }
                LawKind::PpfBarrier if s.is_finite() => {
                    cert.xi_bound = xi0.abs().max(barrier_xi_root(s, d.c, r_sup));
                    cert.peak = psi(cert.xi_bound);
                }
                _ => {}
            }
        }
    }
    if cert.peak < 1.0 && d.kind != LawKind::NonPpf {
        let (u, sampled) = u_bound(scn, d, &cert);
        cert.u_bound = u;
        cert.u_box = u;
        cert.u_sampled = sampled;
    }
    cert
}

/// [`certificate`] with the interval tube's P and U (and the certified set under the
/// actuator limit) where the law has a tube: what `check` reports.
pub fn certificate_with_tube(scn: &Scenario, d: &Design, x0: State) -> Certificate {
    let mut cert = certificate(scn, d, x0);
    if cert.s_bound.is_finite() {
        tighten(scn, d, x0, &mut cert);
    }
    cert
}

/// The tube's bounds (docs/certificates.md): P and U from the interval tube when the
/// law has one (second-order barrier and as-written laws on the integrator or
/// oscillator), and the certified set under the actuator limit.
fn tighten(scn: &Scenario, d: &Design, x0: State, cert: &mut Certificate) {
    let x = [x0[0], x0[1]];
    let (b, radius) = match d.u_max {
        Some(u_max) => match super::certified_set(scn, d, x, u_max) {
            Some(set) => (set.at_point, set.radius),
            None => return,
        },
        None => match super::command_bound(scn, d, (x[0], x[0]), (x[1], x[1]), None) {
            Some(b) => (b, None),
            None => return,
        },
    };
    if b.upper.is_finite() && b.peak < 1.0 {
        cert.peak = cert.peak.min(b.peak);
        cert.u_bound = cert.u_bound.min(b.upper);
        cert.u_lower = Some(b.lower);
        cert.radius = radius;
    }
}

/// U: the bound on |u| over the certified set (see the module docs), and whether it
/// relies on sampling an expression plant.
pub fn u_bound(scn: &Scenario, d: &Design, cert: &Certificate) -> (f64, bool) {
    let n = match scn.model_plant() {
        BuiltPlant::Expr(_) => 200,
        _ => 2000,
    };
    let t_end = scn.sim.t_end;
    let p = cert.peak;
    let mut sampled = false;
    let g_sup = d.h_sup(cert.s_bound);
    let mut best = 0.0_f64;
    for k in 0..=n {
        let t = t_end * k as f64 / n as f64;
        let (rho, rho_dot) = scn.ppf.eval(t);
        let e1max = rho * p;
        let (u, s) = match d.kind {
            LawKind::FirstOrderPpf => {
                let (f, g, s) = model_bound(scn, t, e1max, 0.0);
                (
                    (rho_dot.abs() * p + g_sup * TWO_OVER_SQRT_PI * rho + f) / g,
                    s,
                )
            }
            LawKind::PpfAsWritten => {
                let e2 = cert.s_bound + d.c * p;
                let (f, g, s) = model_bound(scn, t, e1max, e2);
                ((f + d.c * (e2 + rho_dot.abs() * p) / rho + g_sup) / g, s)
            }
            LawKind::PpfBarrier => {
                let e2 = cert.s_bound + d.c * cert.xi_bound;
                let (f, g, s) = model_bound(scn, t, e1max, e2);
                let chi_max = chi(cert.xi_bound, rho);
                (
                    (f + d.c * chi_max * (e2 + rho_dot.abs() * p) + g_sup) / g,
                    s,
                )
            }
            LawKind::NonPpf => (f64::INFINITY, false),
        };
        sampled |= s;
        best = if u.is_nan() {
            f64::INFINITY
        } else {
            best.max(u)
        };
    }
    (best, sampled)
}
