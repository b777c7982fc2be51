//! The analysis of the deployed loop (docs/deployment.md, "Theory where it applies"):
//!
//! - **Model mismatch** (`[model]` apart from the plant, or `[uncertainty] params`): the
//!   controller cancels the model, so e2' = f_hat + g_hat u + [d + (f - f_hat) +
//!   (g - g_hat) u] and every condition holds with d_max replaced by
//!   d_eff = d_max + sup |(f - f_hat) + (g - g_hat) u| over a state box B, |u| <= U_B and
//!   the plants of the uncertainty grid. B must contain the states the certificate
//!   allows under d_eff; [`effective`] finds such a box by a fixed-point iteration
//!   (start from the envelope, certify with d_eff(B), grow B until the certified box
//!   lies inside it). When it does not close, d_eff is reported as unbounded and every
//!   condition that uses it fails. The sup over the state is sampled on a grid
//!   (`method = "sampled"`, exact in u).
//! - **Sampled control** (`control.ts` > `sim.dt`, or an `[uncertainty] ts` range): the
//!   tube condition ts < ts_max of [`crate::deploy_theory::tube_ts_bound`] at the
//!   largest period, with G_max from the gain, d_eff, and the Lipschitz constant Lambda
//!   of the law's drift bounded term by term over the certified box (integrator and
//!   oscillator models, regulation; otherwise n/a).
//! - Everything else the deployed loop adds (noise, quantization, the estimator, the
//!   delay, the actuator's rate limit and lag, a reference for the command bound) is
//!   listed as not covered: verified by simulation only.

use super::AnalysisError;
use super::conditions::feasible_initial;
use super::design::{Certificate, Design, certificate};
use super::types::{Condition, ConditionId, Facts, Relation};
use crate::deploy_theory::{StateBox, gain_sup, mismatch_bound, tube_ts_bound};
use crate::scenario::deploy::BuiltReference;
use crate::scenario::{BuiltPlant, ControllerDef, Scenario};
use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::*;
use ppsmc_sim::stages::{RefSignal, Reference};
use serde::Serialize;
use std::borrow::Cow;

/// Fixed-point iterations allowed for the mismatch box.
const MAX_ITERATIONS: usize = 40;
/// Growth of the box between iterations (so that it closes in finitely many steps).
const GROWTH: f64 = 1.1;
/// Grid points per state axis of the mismatch sup.
const GRID: usize = 9;
/// Times of the horizon at which the mismatch is sampled.
const TIMES: usize = 11;

/// How the mismatch entered the analysis of one controller.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MismatchFacts {
    /// The scenario's d_max.
    pub d_max: f64,
    /// d_eff = d_max + sup_mismatch (infinite when the box did not close).
    pub d_eff: f64,
    /// The sampled sup of |(f - f_hat) + (g - g_hat) u| over the final box.
    pub sup_mismatch: f64,
    /// Where it peaked: physical state (y, y') and u.
    pub at: [f64; 3],
    /// The plant parameters where it peaked (uncertainty grid).
    pub params_at: Vec<(String, f64)>,
    /// The box of errors |e1| <= e1, |e2| <= e2 and commands |u| <= u it was taken over.
    pub e1: f64,
    /// See `e1`.
    pub e2: f64,
    /// See `e1`.
    pub u: f64,
    /// Plants of the uncertainty grid (1 without `[uncertainty] params`).
    pub plants: usize,
    /// Iterations of the fixed point.
    pub iterations: usize,
    /// Whether the certified box under d_eff lies inside the box d_eff was taken over
    /// (the analysis is then self-consistent); otherwise d_eff is reported unbounded.
    pub closed: bool,
    /// "sampled": the sup in the state is taken on a grid (a lower estimate of the
    /// true sup unless the term is affine in the state, as for an inertia mismatch of a
    /// linear plant); exact in u.
    pub method: &'static str,
}

/// The sample-period condition's numbers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SamplingFacts {
    /// The period checked (the largest of `control.ts` and the uncertainty range).
    pub ts: f64,
    /// The bound (None: not derived here, see `why_not`).
    pub ts_max: Option<f64>,
    /// G_max.
    pub g_max: f64,
    /// d_eff (d_max without mismatch).
    pub d_eff: f64,
    /// Lambda.
    pub lambda: f64,
    /// The tube half-width eps.
    pub eps: f64,
}

/// The deployed-loop part of the analysis of one controller.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeployedFacts {
    /// The controller's key.
    pub controller: String,
    /// The disturbance bound every condition of this controller used: "d_max" or
    /// "d_eff".
    pub bound_used: &'static str,
    /// The mismatch analysis, when the model differs from the plant.
    pub mismatch: Option<MismatchFacts>,
    /// The sample-period condition, when ts > dt.
    pub sampling: Option<SamplingFacts>,
    /// Why the sample-period condition was not evaluated, when it was not.
    pub sampling_not_covered: Option<&'static str>,
    /// Stages no bound covers here: verified by simulation only.
    pub not_covered: Vec<&'static str>,
}

/// Whether the analysis must account for mismatch.
fn has_mismatch(scn: &Scenario) -> bool {
    scn.deploy.model.is_some() || !scn.uncertainty.params.is_empty()
}

/// The largest controller period in steps of dt.
fn max_hold(scn: &Scenario) -> usize {
    scn.uncertainty
        .hold
        .map_or(scn.deploy.hold, |[_, hi]| hi.max(scn.deploy.hold))
}

/// Whether the scenario's loop is the ideal one for the analysis (no mismatch, no
/// sampling, nothing else): then the analysis is the paper's, unchanged.
pub fn is_ideal(scn: &Scenario) -> bool {
    scn.deploy.is_ideal() && scn.uncertainty.is_empty()
}

/// The plants of the uncertainty grid (the plant as written when there is none).
fn grid_plants(scn: &Scenario) -> Vec<(Vec<(String, f64)>, BuiltPlant)> {
    scn.uncertainty
        .grid()
        .into_iter()
        .filter_map(|p| {
            if p.is_empty() {
                Some((p, scn.plant.clone()))
            } else {
                scn.plant_with(&p).ok().map(|b| (p, b))
            }
        })
        .collect()
}

/// The reference's range on the horizon: ([min r, max r], [min r', max r']).
fn reference_range(scn: &Scenario) -> ([f64; 2], [f64; 2]) {
    let n = 2000;
    let mut r = [f64::INFINITY, f64::NEG_INFINITY];
    let mut dr = r;
    for k in 0..=n {
        let t = scn.sim.t_end * k as f64 / n as f64;
        let [a, b, _] = scn.deploy.reference.eval(t);
        r = [r[0].min(a), r[1].max(a)];
        dr = [dr[0].min(b), dr[1].max(b)];
    }
    (r, dr)
}

/// The certified error box (|e1| <= E1, |e2| <= E2) and command bound of one design
/// from one x0, or None when the certificate does not bound the state.
pub(crate) fn error_box(
    scn: &Scenario,
    d: &Design,
    x0: State,
    cert: &Certificate,
) -> Option<[f64; 3]> {
    let rho0 = scn.ppf.rho0();
    let s = cert.s_bound;
    let (e1, e2) = match d.kind {
        LawKind::FirstOrderPpf => (cert.peak * rho0, 0.0),
        LawKind::PpfAsWritten => (cert.peak * rho0, s + d.c * cert.peak),
        LawKind::PpfBarrier => (cert.peak * rho0, s + d.c * cert.xi_bound),
        LawKind::NonPpf => {
            // e1' = s - c e1: |e1| <= max(|e1(0)|, S/c); e2 = s - c e1.
            let e1 = x0[0].abs().max(s / d.c);
            (e1, s + d.c * e1)
        }
    };
    let ok = e1.is_finite() && e2.is_finite() && (d.kind == LawKind::NonPpf || cert.peak < 1.0);
    ok.then_some([e1, e2, cert.u_bound])
}

/// The scenario the analysis of controller `def` uses: `scn` itself when the model is
/// the plant, else a copy whose `d_analysis` is d_eff (with the facts of how it was
/// found).
pub fn effective<'a>(
    scn: &'a Scenario,
    def: &ControllerDef,
) -> Result<(Cow<'a, Scenario>, Option<MismatchFacts>), AnalysisError> {
    if !has_mismatch(scn) {
        return Ok((Cow::Borrowed(scn), None));
    }
    let plants = grid_plants(scn);
    let model = scn.model_plant();
    let second = scn.order() == Order::Second;
    let (r, dr) = reference_range(scn);
    let times: Vec<f64> = (0..TIMES)
        .map(|k| scn.sim.t_end * k as f64 / (TIMES - 1) as f64)
        .collect();
    let u_cap = def.spec.u_max.unwrap_or(f64::INFINITY);
    let feasible = feasible_initial(scn);
    let e2_0 = feasible.iter().map(|x| x[1].abs()).fold(0.0, f64::max);
    let mut bx = [scn.ppf.rho0(), if second { e2_0 } else { 0.0 }, u_cap];
    let mut eff = scn.clone();
    let mut facts = MismatchFacts {
        d_max: scn.d_max,
        d_eff: f64::INFINITY,
        sup_mismatch: f64::INFINITY,
        at: [0.0; 3],
        params_at: Vec::new(),
        e1: bx[0],
        e2: bx[1],
        u: bx[2],
        plants: plants.len(),
        iterations: 0,
        closed: false,
        method: "sampled",
    };
    for it in 1..=MAX_ITERATIONS {
        facts.iterations = it;
        let state = StateBox {
            x0: [r[0] - bx[0], r[1] + bx[0]],
            x1: if second {
                [dr[0] - bx[1], dr[1] + bx[1]]
            } else {
                [0.0, 0.0]
            },
        };
        let mut sup = (f64::NEG_INFINITY, [0.0; 3], Vec::new());
        for (params, plant) in &plants {
            let b = mismatch_bound(plant, model, &state, bx[2], 0.0, &times, GRID);
            if b.sup_mismatch > sup.0 || !b.sup_mismatch.is_finite() {
                sup = (b.sup_mismatch, b.at, params.clone());
            }
        }
        let d_eff = scn.d_max + sup.0;
        (facts.sup_mismatch, facts.at, facts.params_at) = sup;
        facts.d_eff = d_eff;
        [facts.e1, facts.e2, facts.u] = bx;
        if !d_eff.is_finite() {
            break;
        }
        eff.d_analysis = Some(d_eff);
        let mut next = [0.0_f64, 0.0, 0.0];
        let mut bounded = true;
        for x0 in &feasible {
            let d = Design::new(&eff, def, *x0)?;
            let cert = certificate(&eff, &d, *x0);
            match error_box(&eff, &d, *x0, &cert) {
                Some(b) => {
                    next = [next[0].max(b[0]), next[1].max(b[1]), next[2].max(b[2])];
                }
                None => bounded = false,
            }
        }
        next[2] = next[2].min(u_cap);
        if !bounded {
            break;
        }
        if next.iter().zip(&bx).all(|(n, b)| n <= b) {
            facts.closed = true;
            break;
        }
        for k in 0..3 {
            bx[k] = (bx[k].max(next[k]) * GROWTH).min(if k == 2 { u_cap } else { f64::INFINITY });
        }
    }
    if !facts.closed {
        facts.d_eff = f64::INFINITY;
    }
    eff.d_analysis = Some(facts.d_eff);
    Ok((Cow::Owned(eff), Some(facts)))
}

/// Why the sample-period condition cannot be evaluated for `scn`, if it cannot.
fn sampling_gap(scn: &Scenario, d: &Design) -> Option<&'static str> {
    if scn.order() != Order::Second {
        return Some("first-order plants: no period condition derived here");
    }
    if !matches!(
        scn.deploy.reference,
        BuiltReference::Signal(RefSignal::Zero)
    ) {
        return Some("a reference adds r''' to the drift: no Lambda derived here");
    }
    if matches!(scn.model_plant(), BuiltPlant::Expr(_)) {
        return Some("expression models: no Lipschitz constant derived here");
    }
    if d.kind == LawKind::FirstOrderPpf {
        return Some("first-order law");
    }
    None
}

/// Lambda: a bound on |d/dt (f_hat + g_hat u_k + c sigma')| with u_k held, term by term
/// over the certified box (docs/deployment.md), sup over a grid of the horizon.
fn lambda(scn: &Scenario, d: &Design, cert: &Certificate, bx: [f64; 3]) -> f64 {
    let (wn2, damp) = match scn.model_plant() {
        BuiltPlant::Oscillator(p) => (p.0.wn() * p.0.wn(), 2.0 * p.0.zeta() * p.0.wn()),
        _ => (0.0, 0.0),
    };
    let [e1, e2, u] = bx;
    let acc = wn2 * e1 + damp * e2 + u + scn.d_bound();
    let df = wn2 * e2 + damp * acc;
    let p = cert.peak.min(1.0);
    let xi = cert.xi_bound;
    let lam = scn.ppf.lambda();
    let n = 2000;
    let mut best = 0.0_f64;
    for k in 0..=n {
        let t = scn.sim.t_end * k as f64 / n as f64;
        let (rho, rho_dot) = scn.ppf.eval(t);
        let rho_ddot = (lam * rho_dot).abs();
        let dp = (e2 + rho_dot.abs() * p) / rho;
        let ddp = (acc + rho_ddot * p + 2.0 * rho_dot.abs() * dp) / rho;
        let sigma2 = match d.kind {
            LawKind::NonPpf => acc,
            LawKind::PpfAsWritten => ddp,
            LawKind::PpfBarrier => {
                let ch = ppsmc_core::transform::chi(xi, 1.0);
                2.0 * xi * ch * ch * dp * dp + ch * ddp
            }
            LawKind::FirstOrderPpf => f64::INFINITY,
        };
        best = best.max(df + d.c.abs() * sigma2);
    }
    best
}

/// The sample-period condition (when evaluated), its facts, and why it was not.
pub type SamplingOutcome = (Option<Condition>, SamplingFacts, Option<&'static str>);

/// The sample-period condition of controller `def` (on the effective scenario) with
/// its facts, or why it is not evaluated. `None` when the loop samples every step.
pub fn sampling_condition(
    eff: &Scenario,
    def: &ControllerDef,
) -> Result<Option<SamplingOutcome>, AnalysisError> {
    let hold = max_hold(eff);
    if hold <= 1 {
        return Ok(None);
    }
    let ts = hold as f64 * eff.sim.dt;
    let feasible = feasible_initial(eff);
    let Some(x0) = feasible.first().copied() else {
        return Ok(None);
    };
    let d = Design::new(eff, def, x0)?;
    let eps = d.cfg().eps;
    let d_eff = eff.d_bound();
    let mut facts = SamplingFacts {
        ts,
        ts_max: None,
        g_max: f64::INFINITY,
        d_eff,
        lambda: f64::INFINITY,
        eps,
    };
    if let Some(why) = sampling_gap(eff, &d) {
        return Ok(Some((None, facts, Some(why))));
    }
    // The largest box and Lambda over the feasible initial conditions.
    let mut lam = 0.0_f64;
    let mut s_max = 0.0_f64;
    for x0 in &feasible {
        let d = Design::new(eff, def, *x0)?;
        let cert = certificate(eff, &d, *x0);
        let bx = error_box(eff, &d, *x0, &cert).map_or([f64::INFINITY; 3], |b| {
            [
                b[0],
                b[1],
                b[2].min(def.spec.u_max.unwrap_or(f64::INFINITY)),
            ]
        });
        lam = lam.max(lambda(eff, &d, &cert, bx));
        s_max = s_max.max(cert.s_bound);
    }
    facts.lambda = lam;
    facts.g_max = if s_max.is_finite() {
        gain_sup(d.cfg(), s_max, 1001).unwrap_or(f64::INFINITY)
    } else {
        f64::INFINITY
    };
    let b = tube_ts_bound(facts.g_max, d_eff, lam, eps);
    facts.ts_max = b.ts_max.is_finite().then_some(b.ts_max);
    let cond = Condition::new(
        ConditionId::SamplePeriodTube,
        "docs/deployment.md (sampled control, A1-A5)",
        ("ts", ts),
        Relation::Lt,
        ("ts_max", if b.ts_max.is_nan() { 0.0 } else { b.ts_max }),
        Facts::Sampling {
            g_max: facts.g_max,
            d_eff,
            lambda: lam,
            eps,
        },
    );
    Ok(Some((Some(cond), facts, None)))
}

/// The stages of the deployed loop that no bound covers (verified by simulation only).
pub fn not_covered(scn: &Scenario) -> Vec<&'static str> {
    let dep = &scn.deploy;
    let mut v = Vec::new();
    if !dep.sensor.is_exact() {
        v.push("sensor noise, quantization and bias");
    }
    if dep.estimator.is_some() {
        v.push("the velocity estimator's error");
    }
    if dep.delay > 0 {
        v.push("the computation delay");
    }
    if !dep.actuator.is_ideal() {
        v.push("the actuator's rate limit and lag");
    }
    if max_hold(scn) > 1 {
        v.push("the envelope under sampling (the certificates are continuous-time; only the tube condition on ts is checked)");
    }
    if !matches!(dep.reference, BuiltReference::Signal(RefSignal::Zero)) {
        v.push("the reference in the command bound U (U and the tube assume r = 0)");
    }
    v
}
