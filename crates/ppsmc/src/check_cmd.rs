//! `ppsmc check`: renders the analysis of [`ppsmc_engine::analysis`] (the conditions and
//! bounds of the paper's theory next to a simulation) as text or JSON.
//!
//! The report types here ([`CheckReport`], [`Condition`], [`Bound`]) are the engine's
//! typed results with their explanations for humans (`detail`, `premises`) rendered;
//! `--json` is their serialisation.
//!
//! # Exit code
//!
//! - 0: every condition holds and no bound is `broken`;
//! - 1: at least one condition fails, or at least one bound is `broken` (premises met and
//!   exceeded by the simulation). Bounds that are `not_applicable` or `no_bound` never
//!   decide the exit code;
//! - 2: invalid input: bad command-line arguments, or the scenario does not load
//!   (unknown name, unreadable file, bad TOML, invalid parameters, a controller that
//!   cannot be built from them). Any other error is printed on stderr and exits 1.

use crate::cli::Failure;
use crate::output::fmt3;
use crate::scenario::{self, Scenario};
use anyhow::Context;
use ppsmc_core::prelude::*;
use ppsmc_engine::analysis::{
    self, BoundFacts, BoundId, BoundItem, BoundStatus, ConditionId, ConditionItem, Facts, Premise,
    Relation,
};
use serde::Serialize;
use std::fmt::Write as _;

/// One condition of the theory, evaluated and explained.
#[derive(Debug, Clone, Serialize)]
pub struct Condition {
    /// Condition name (`k0_outer`, `inner_tube`, ...).
    pub name: String,
    /// Whether it holds.
    pub holds: bool,
    /// Left side (null when not finite: the text's "unbounded").
    pub lhs: Option<f64>,
    /// Right side (null when not finite: the text's "unbounded").
    pub rhs: Option<f64>,
    /// What the condition is and where its numbers come from.
    pub detail: String,
    /// lhs REL rhs.
    pub relation: Relation,
    /// Signed margin: lhs - rhs for > and >=, rhs - lhs for < and <= (null when not
    /// finite).
    pub margin: Option<f64>,
    /// What the left side is.
    pub lhs_name: String,
    /// What the right side is.
    pub rhs_name: String,
    /// The paper's equation label(s) or the note it comes from.
    pub equation: String,
    /// The controller's key (null for conditions on the scenario only).
    pub controller: Option<String>,
    /// The initial condition (null for conditions that do not depend on it).
    pub x0: Option<Vec<f64>>,
}

impl Condition {
    /// The engine's condition with its explanation.
    pub fn of(c: &analysis::Condition) -> Self {
        Self {
            name: c.name().into(),
            holds: c.holds,
            lhs: c.lhs.value,
            rhs: c.rhs.value,
            detail: condition_detail(c),
            relation: c.relation,
            margin: c.margin,
            lhs_name: c.lhs.name.into(),
            rhs_name: c.rhs.name.into(),
            equation: c.equation.into(),
            controller: c.controller.clone(),
            x0: c.x0.clone(),
        }
    }

    /// What the condition requires and what was found, from its two sides, relation and
    /// margin. Holding: "LHS = a REL RHS = b, margin m". Failing: "needs LHS REL RHS,
    /// but LHS = a NOT-REL RHS = b (short by |m|)", never the relation with the found
    /// values as if it held. With `named = false` the found values are given without
    /// their names ("needs LHS REL RHS, but a NOT-REL b (short by |m|)").
    pub fn statement(&self, named: bool) -> String {
        let value = |name: &str, v: Option<f64>| {
            if named {
                format!("{name} = {}", side(v))
            } else {
                side(v)
            }
        };
        let lhs = value(&self.lhs_name, self.lhs);
        let rhs = value(&self.rhs_name, self.rhs);
        if self.holds {
            return format!(
                "{lhs} {} {rhs}, margin {}",
                self.relation.symbol(),
                num(self.margin)
            );
        }
        let short = match self.margin {
            Some(m) if m == 0.0 && self.relation.strict() => {
                "the two sides are equal, and the inequality is strict".to_string()
            }
            Some(m) => format!("short by {}", num(Some(m.abs()))),
            None => "short by an unbounded amount".to_string(),
        };
        format!(
            "needs {} {} {}, but {lhs} {} {rhs} ({short})",
            self.lhs_name,
            self.relation.symbol(),
            self.rhs_name,
            self.relation.negated_symbol()
        )
    }

    /// The one-line summary of the condition, as in the report's summary: "name [k] x0 =
    /// ...: " followed by [`Condition::statement`] without names.
    pub fn summary(&self) -> String {
        format!(
            "{}: {}",
            place(&self.name, self.controller.as_deref(), self.x0.as_deref()),
            self.statement(false)
        )
    }
}

/// A bound of the theory next to what the simulation measured, explained.
#[derive(Debug, Clone, Serialize)]
pub struct Bound {
    /// Bound name (`T_A`, `T_out`, `sup_abs_s`, ...).
    pub name: String,
    /// The bound (null when the formula gives none, e.g. its premise fails).
    pub bound: Option<f64>,
    /// The simulated counterpart (null when not reached or not simulated).
    pub simulated: Option<f64>,
    /// Whether the simulation exceeds the bound while its premises hold (`status` is
    /// `broken`): only then does the bound count against the exit code.
    pub broken: bool,
    /// `ok`, `broken`, `not_applicable` (a premise fails) or `no_bound`.
    pub status: BoundStatus,
    /// Whether the simulated value is past the bound, whatever the premises (for a
    /// `not_applicable` bound: information only).
    pub exceeded: bool,
    /// Whether every premise of the bound holds in this run.
    pub premises_met: bool,
    /// The premises that fail in this run (empty when `premises_met`).
    pub premises_not_met: Vec<String>,
    /// Unit ("s" for times).
    pub unit: String,
    /// The paper's equation label(s) or note.
    pub equation: String,
    /// What the simulated value is, and the bound's caveats.
    pub detail: String,
    /// The premises of the bound and whether they hold in this run, as text.
    pub premises: String,
    /// The controller's key.
    pub controller: Option<String>,
    /// The initial condition.
    pub x0: Option<Vec<f64>>,
}

impl Bound {
    /// The engine's bound with its explanation.
    pub fn of(b: &analysis::Bound) -> Self {
        Self {
            name: b.name().into(),
            bound: b.bound,
            simulated: b.simulated,
            broken: b.broken(),
            status: b.status,
            exceeded: b.exceeded,
            premises_met: b.premises_met(),
            premises_not_met: b.premises_not_met.iter().map(premise_text).collect(),
            unit: b.unit().into(),
            equation: b.equation.into(),
            detail: bound_detail(b),
            premises: premises_text(b),
            controller: b.controller.clone(),
            x0: b.x0.clone(),
        }
    }
}

/// The whole evaluation of one scenario, explained (the JSON of `check --json`).
pub type CheckReport = analysis::CheckReport<Condition, Bound>;

impl ConditionItem for Condition {
    fn item_name(&self) -> &str {
        &self.name
    }
    fn item_holds(&self) -> bool {
        self.holds
    }
    fn item_controller(&self) -> Option<&str> {
        self.controller.as_deref()
    }
}

impl BoundItem for Bound {
    fn item_name(&self) -> &str {
        &self.name
    }
    fn item_status(&self) -> BoundStatus {
        self.status
    }
    fn item_controller(&self) -> Option<&str> {
        self.controller.as_deref()
    }
}

/// The engine's report with its explanations.
pub fn explain(rep: &analysis::CheckReport) -> CheckReport {
    rep.map(Condition::of, Bound::of)
}

/// Evaluates scenario `scn` ([`analysis::evaluate`]) and explains the result.
pub fn evaluate(scn: &Scenario) -> anyhow::Result<CheckReport> {
    Ok(explain(&analysis::evaluate(scn)?))
}

/// A number with 5 significant digits, or "none" / "inf".
pub fn num(v: Option<f64>) -> String {
    match v {
        None => "none".into(),
        Some(v) if v.is_infinite() => "inf".into(),
        Some(0.0) => "0".into(),
        Some(v) if v.abs() >= 1e-3 && v.abs() < 1e5 => {
            let digits = (4 - v.abs().log10().floor() as i32).clamp(0, 7) as usize;
            let t = format!("{v:.digits$}");
            if t.contains('.') {
                t.trim_end_matches('0').trim_end_matches('.').to_string()
            } else {
                t
            }
        }
        Some(v) => format!("{v:.3e}"),
    }
}

fn fmt_x0(v: &[f64]) -> String {
    if let [x] = v {
        format!("{x}")
    } else {
        format!(
            "[{}]",
            v.iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )
    }
}

/// "name [k] x0 = ..." (the parts that exist).
fn place(name: &str, controller: Option<&str>, x0: Option<&[f64]>) -> String {
    format!(
        "{name}{}{}",
        controller.map(|k| format!(" [{k}]")).unwrap_or_default(),
        x0.map(|x| format!(" x0 = {}", fmt_x0(x)))
            .unwrap_or_default()
    )
}

/// A side of a condition: the number, or "unbounded" when it is not finite.
fn side(v: Option<f64>) -> String {
    v.map(|v| num(Some(v)))
        .unwrap_or_else(|| "unbounded".into())
}

fn sign_name(s: SignFn<f64>) -> String {
    match s {
        SignFn::Hard => "hard sign".into(),
        SignFn::Smooth { delta } => format!("smoothed sign s/(|s| + {delta})"),
        SignFn::Saturation { delta } => format!("saturation sign sat(s/{delta})"),
        SignFn::Tanh { delta } => format!("tanh(s/{delta}) sign"),
    }
}

/// The note on a non-hard sign (empty for the hard sign).
fn sign_note(sign: SignFn<f64>, sigma_eps: f64) -> String {
    if sign == SignFn::Hard {
        String::new()
    } else {
        format!(
            " The law uses the {}: the switching term is G sigma(s) with sigma(eps) = {}, which the paper's condition ignores; it is included here.",
            sign_name(sign),
            num(Some(sigma_eps))
        )
    }
}

/// What a condition is and where its numbers come from.
fn condition_detail(c: &analysis::Condition) -> String {
    match (c.id, c.facts) {
        (ConditionId::InitialFeasible, Facts::Initial { e1, rho0, xi0 }) => {
            let a = e1.abs();
            if a < rho0 {
                format!("inside the envelope: xi0 = erfinv({e1}/{rho0}) = {}", num(xi0))
            } else {
                format!(
                    "|e1(0)| >= rho(0): xi0 = erfinv(e1(0)/rho0) is {} (PAPER-NOTES item 1); this initial condition is not simulated and no gain can satisfy the guidelines for it",
                    if a == rho0 { "infinite" } else { "undefined" }
                )
            }
        }
        (ConditionId::K0Outer, Facts::K0First { xi0, eps }) => format!(
            "xi0 = |erfinv(x0/rho0)| = {}; dbar_xi = sqrt(pi)/2 e^(xi^2) d_max / rho_inf at xi = max(xi0, eps) = {}",
            num(Some(xi0)),
            num(Some(xi0.max(eps)))
        ),
        (ConditionId::K0Outer, _) => "second order: s' = -G_hyb(s) sgn(s) + d is perturbed by d itself, so the outer law needs k0 > d_max".into(),
        (_, Facts::SignLayer { sign, sigma_eps }) => sign_note(sign, sigma_eps).trim().to_string(),
        (_, Facts::OuterLayer { sign, sigma_eps, g_out_eps }) => format!(
            "just outside the tube the outer law pushes with G_out(eps) sigma(eps) = {} x {}.{}",
            num(Some(g_out_eps)),
            num(Some(sigma_eps)),
            sign_note(sign, sigma_eps)
        ),
        (_, Facts::InnerTube { inner, eps, gamma, g_in_eps, dbar, sign, sigma_eps }) => {
            inner_tube_detail(c.rhs.name, inner, eps, gamma, (g_in_eps, dbar))
                + &sign_note(sign, sigma_eps)
        }
        (_, Facts::Residual { sign, inner, r, eps, dbar, dbar_name }) => {
            residual_detail(sign, inner, r, eps, (dbar, dbar_name))
        }
        (_, Facts::TIn { inner: InnerLaw::MixedPower { .. } }) => "the inner-tube settling bound of Theorem 1 must fall within the horizon for the theorem to say anything about the run; it is a fixed-time estimate that ignores the disturbance (PAPER-NOTES item 5)".into(),
        (_, Facts::TIn { inner: InnerLaw::Gaussian { .. } }) => "the Gaussian corollary's settling bound (with the tube width eps; the paper prints eps0, PAPER-NOTES item 5) must fall within the horizon; none exists unless Lambda sqrt(pi/2) > dbar".into(),
        (ConditionId::SurfaceInvariance, _) => "Psi(xi) = e1/rho, so s = e2 + (c/rho) e1 is a linear time-varying surface; on s = 0, d/dt(e1/rho) = -(c + rho')(e1/rho)/rho grows while c < -rho'(t)".into(),
        (_, Facts::Envelope { .. }) => envelope_detail(&c.facts),
        (_, Facts::UBound { kind, certified, sampled }) => u_bound_detail(kind, certified, sampled, c.holds),
        _ => String::new(),
    }
}

fn inner_tube_detail(
    dbar_name: &str,
    inner: InnerLaw<f64>,
    eps: f64,
    gamma: f64,
    (g_in, dbar): (f64, f64),
) -> String {
    match inner {
        InnerLaw::MixedPower { a, b, alpha } => format!(
            "mixed-power inner law: a eps^gamma + b eps^alpha = {a} * {eps}^{gamma} + {b} * {eps}^{alpha} = {}; {dbar_name} = {}; the margin is eta_eps, which must be > 0.",
            num(Some(g_in)),
            num(Some(dbar))
        ),
        InnerLaw::Gaussian { lambda } => format!(
            "Gaussian inner law: G_in(eps) = Lambda sqrt(pi/2) e^(-eps^2/2) = {lambda} * 1.2533 * e^(-{eps}^2/2) = {}; {dbar_name} = {}; the margin is eta_eps, which must be > 0.",
            num(Some(g_in)),
            num(Some(dbar))
        ),
    }
}

fn residual_detail(
    sign: SignFn<f64>,
    inner: InnerLaw<f64>,
    r: Option<f64>,
    eps: f64,
    (dbar, dbar_name): (f64, &str),
) -> String {
    if r.is_none() {
        return format!("no residual radius: the inner law cannot hold {dbar_name} in the tube");
    }
    match (sign, inner) {
        (SignFn::Hard, InnerLaw::MixedPower { .. }) => format!(
            "r solves a r^gamma + b r^alpha = {dbar_name} = {} (eq:residual_guideline, bracketed bisection){}",
            num(Some(dbar)),
            if r.is_some_and(|r| r > eps) {
                "; r > eps: no rr in (0, eps] has G_in(rr) >= dbar (eq:residual_general), so Lemma 1 gives no residual set inside the tube"
            } else {
                ""
            }
        ),
        (SignFn::Hard, InnerLaw::Gaussian { .. }) => {
            "r = inf { rr in (0, eps] : G_in(rr) >= dbar } (eq:residual_general); the Gaussian law is largest at 0, so r = 0 when Lambda sqrt(pi/2) >= dbar and none otherwise".into()
        }
        _ => format!(
            "r = sup {{ rr in (0, eps] : G_in(rr) sigma(rr) <= {dbar_name} }}: the {} vanishes at 0, so |s| settles at r > 0",
            sign_name(sign)
        ),
    }
}

fn envelope_detail(facts: &Facts) -> String {
    let Facts::Envelope {
        kind,
        cert,
        s0,
        h_out_eps,
        dbar_out,
        dbar_out_name,
        c_margin,
    } = *facts
    else {
        return String::new();
    };
    let detail = match kind {
        LawKind::FirstOrderPpf => format!(
            "with G_out(eps) sigma(eps) = {} > {dbar_out_name} = {}, |xi| decreases wherever eps < |xi| <= max(xi0, eps), so |xi(t)| <= Xi = {} and |x|/rho <= erf(Xi)",
            num(Some(h_out_eps)),
            num(Some(dbar_out)),
            num(Some(cert.xi_bound))
        ),
        LawKind::PpfAsWritten => format!(
            "|s(t)| <= S = max(|s(0)|, r*) = {} (s(0) = {}); the envelope needs c - sup(-rho') = {} > S, then |e1|/rho <= max(|e1(0)|/rho0, S/(c - sup(-rho'))); c >= sup(-rho') alone is only invariance on s = 0",
            num(Some(cert.s_bound)),
            num(Some(s0)),
            num(Some(c_margin))
        ),
        _ => format!(
            "|s(t)| <= S = max(|s(0)|, r*) = {} (s(0) = {}), so |xi(t)| <= Xi = max(|xi0|, root of c xi = S + sup(-rho') erf(xi)) = {} and |e1|/rho <= erf(Xi); holds for every c > 0 once S is finite (k0 + k1 > d_max)",
            num(Some(cert.s_bound)),
            num(Some(s0)),
            num(Some(cert.xi_bound))
        ),
    };
    let rounding = if cert.xi_bound.is_finite() && cert.peak >= 1.0 {
        "; erf(Xi) rounds to 1 in double precision (Xi > 5.9), so no usable margin is left"
    } else {
        ""
    };
    format!(
        "{detail}{rounding}. Assumes the unsaturated law in continuous time (see u_bound_within_limit)."
    )
}

fn u_bound_detail(kind: LawKind, certified: bool, sampled: bool, holds: bool) -> String {
    if !certified {
        return "no certified state bound, so no bound on the command; saturation may be active and the envelope is verified by simulation only".into();
    }
    format!(
        "the largest |u| the law can ask for on the certified set (|e1| <= rho P, |e2| <= {}, |s| <= S), a conservative box bound{}. {}",
        match kind {
            LawKind::PpfBarrier => "S + c Xi",
            LawKind::PpfAsWritten => "S + c P",
            _ => "-",
        },
        if sampled {
            "; f and g of the expression plant sampled on a grid, not a proof"
        } else {
            ""
        },
        if holds {
            "The law never saturates on the certified set, so the certificate holds with the actuator limit."
        } else {
            "The bound exceeds u_max: saturation may be active, and then the envelope under saturation is verified by simulation only (see the runs)."
        }
    )
}

/// A premise that fails, as text.
fn premise_text(p: &Premise) -> String {
    match *p {
        Premise::K0(dbar) => format!("k0 > {dbar}"),
        Premise::HardSign => "hard sign".into(),
        Premise::Unsaturated => "unsaturated command".into(),
        Premise::ResidualTarget { target, eps } => format!(
            "a residual target below eps (target {} >= eps {}: the simulated time is 0 by construction)",
            num(Some(target)),
            num(Some(eps))
        ),
    }
}

/// The premises of a bound and whether they hold in its run.
fn premises_text(b: &analysis::Bound) -> String {
    let p = b.facts.premises;
    let sat = p.saturated_fraction;
    if !b.id.is_time() {
        let note = if sat > 0.0 {
            format!(
                " The command saturated on {:.2} % of the steps, where the unsaturated analysis does not apply.",
                100.0 * sat
            )
        } else {
            String::new()
        };
        return format!("premises: the unsaturated loop in continuous time.{note}");
    }
    format!(
        "premises: k0 > {} ({}), hard sign ({}), unsaturated command ({}){}.",
        p.dbar_name,
        if p.k0_ok { "holds" } else { "fails" },
        if p.sign == SignFn::Hard {
            "yes".to_string()
        } else {
            format!(
                "no: {}, the rate near the tube is G sigma(s) < G",
                sign_name(p.sign)
            )
        },
        if sat > 0.0 {
            format!("no: saturated on {:.2} % of the steps", 100.0 * sat)
        } else {
            "yes".to_string()
        },
        if p.first_order {
            ""
        } else {
            "; d enters s' unscaled"
        },
    )
}

/// What a bound's simulated value is, and its caveats.
fn bound_detail(b: &analysis::Bound) -> String {
    let f: &BoundFacts = &b.facts;
    let w = if f.premises.first_order {
        "|xi|"
    } else {
        "|s|"
    };
    let target = num(Some(f.r_target));
    let what_in = format!(
        "time from tube entry to {w} <= {target} (min(residual radius, eps), at least one step's motion dt (G_in + dbar))"
    );
    let (what, caveat) = match b.id {
        BoundId::TA => (
            format!("first grid time with {w} <= eps0 (W0 = {})", num(Some(f.w0))),
            String::new(),
        ),
        BoundId::TB => (
            format!("time from {w} <= eps0 to {w} <= eps"),
            "Drops eta0 (conservative).".into(),
        ),
        BoundId::TOut => (
            format!("reaching time, first grid time with {w} <= eps"),
            String::new(),
        ),
        BoundId::TInMixed => (
            what_in,
            format!(
                "PAPER-NOTES item 5: a fixed-time estimate that ignores the disturbance ({}).",
                match f.raw {
                    Some(t) if t > f.t_end =>
                        format!("here {} s > the horizon T = {} s", num(Some(t)), f.t_end),
                    Some(_) => "here within the horizon".into(),
                    None => "infinite: a or b is 0".into(),
                }
            ),
        ),
        BoundId::TInGaussPrinted => (
            what_in,
            "PAPER-NOTES item 5: eps0/(Lambda sqrt(pi/2) - dbar) uses eps0 where the tube width eps belongs.".into(),
        ),
        BoundId::TInGauss => (
            what_in,
            "eps/(Lambda sqrt(pi/2) - dbar): the corollary with the tube width eps (PAPER-NOTES item 5); it uses G_in(0), not min G_in = G_in(eps), and reaching 0 needs the hard sign.".into(),
        ),
        BoundId::TTot => (format!("first grid time with {w} <= {target}"), String::new()),
        _ => return sup_detail(b.id, f.kind).into(),
    };
    format!(
        "simulated: {what}{}.{}{caveat}",
        if b.simulated.is_none() {
            " (never, within the horizon)"
        } else {
            ""
        },
        if caveat.is_empty() { "" } else { " " }
    )
}

fn sup_detail(id: BoundId, kind: LawKind) -> &'static str {
    match (id, kind) {
        (BoundId::SupAbsXi, LawKind::PpfBarrier) => {
            "Xi = max(|xi0|, root of c xi = S + sup(-rho') erf(xi)): certified sup |xi|; simulated max |xi|"
        }
        (BoundId::SupAbsXi, _) => {
            "Xi = max(|xi0|, r*): certified sup |xi| (continuous time); simulated max |xi|"
        }
        (BoundId::SupAbsS, _) => {
            "S = max(|s(0)|, r*): certified sup |s| of the unsaturated loop (continuous time); simulated max |s|"
        }
        (BoundId::JPeak, _) => "P: certified sup |e1|/rho; simulated J_peak on the physical state",
        _ => {
            "U: certified sup of the command the law asks for; simulated max |u| before saturation"
        }
    }
}

/// "[k, x0 = ...]" / "[k]" / "[x0 = ...]" / "".
fn at(controller: Option<&str>, x0: Option<&[f64]>) -> String {
    match (controller, x0) {
        (Some(k), Some(x)) => format!("[{k}, x0 = {}]", fmt_x0(x)),
        (Some(k), None) => format!("[{k}]"),
        (None, Some(x)) => format!("[x0 = {}]", fmt_x0(x)),
        (None, None) => String::new(),
    }
}

/// The report as text.
pub fn render(rep: &CheckReport) -> String {
    let mut s = String::new();
    let u = &rep.setup;
    let _ = writeln!(
        s,
        "ppsmc check {}: {} controller(s), {} initial condition(s), d_max = {}, PPF (rho0, rho_inf, lambda) = ({}, {}, {}), sup(-rho') = {}, T = {} s, dt = {} s",
        rep.scenario,
        u.controllers,
        u.initial_conditions,
        u.d_max,
        u.rho0,
        u.rho_inf,
        u.lambda,
        num(Some(u.sup_neg_rho_dot)),
        u.t_end,
        u.dt
    );
    let _ = writeln!(
        s,
        "\nConditions (ok: the relation holds, with its margin; FAIL: what is needed and what was found)"
    );
    for c in &rep.conditions {
        let _ = writeln!(
            s,
            "  {} {} {}: {}   ({})",
            if c.holds { "ok  " } else { "FAIL" },
            c.name,
            at(c.controller.as_deref(), c.x0.as_deref()),
            c.statement(true),
            c.equation
        );
        let _ = writeln!(s, "         {}", c.detail);
    }
    render_bounds(&mut s, rep);
    render_runs(&mut s, rep);
    render_summary(&mut s, rep);
    s
}

/// The label of a bound's status in the text report (6 characters).
fn status_label(s: BoundStatus) -> &'static str {
    match s {
        BoundStatus::Ok => "ok    ",
        BoundStatus::Broken => "BROKEN",
        BoundStatus::NotApplicable => "n/a   ",
        BoundStatus::NoBound => "none  ",
    }
}

fn render_bounds(s: &mut String, rep: &CheckReport) {
    let _ = writeln!(
        s,
        "\nBounds next to the simulation (BROKEN: premises met and the simulation exceeds the bound; n/a: a premise fails in the run, so the bound says nothing about it; none: no value to compare)"
    );
    let mut last_premises = String::new();
    for b in &rep.bounds {
        let at = at(b.controller.as_deref(), b.x0.as_deref());
        if b.premises != last_premises {
            let _ = writeln!(s, "  {at} {}", b.premises);
            last_premises.clone_from(&b.premises);
        }
        let unit = if b.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", b.unit)
        };
        let values = format!(
            "bound {}{unit}, simulated {}{unit}",
            num(b.bound),
            num(b.simulated)
        );
        let what = match b.status {
            BoundStatus::NotApplicable => format!(
                "n/a (premises not met: {}); {values}{}",
                b.premises_not_met.join(", "),
                if b.exceeded {
                    ", past the bound, which is not a failure"
                } else {
                    ""
                }
            ),
            BoundStatus::NoBound => format!("{values}: no bound to compare with"),
            BoundStatus::Ok | BoundStatus::Broken => values,
        };
        let _ = writeln!(
            s,
            "  {} {} {}: {what}   ({})",
            status_label(b.status),
            b.name,
            at,
            b.equation
        );
        let _ = writeln!(s, "           {}", b.detail);
    }
}

fn render_runs(s: &mut String, rep: &CheckReport) {
    let _ = writeln!(s, "\nSimulated runs (physical state integrated)");
    for r in &rep.runs {
        let _ = writeln!(
            s,
            "  {} x0 = {}: {}; J_peak = {}, J_viol = {}, IAE = {}, J_u = {}, peak |u| = {} (asked {}), saturated {} % of steps, reaching time {}",
            r.controller,
            fmt_x0(&r.x0),
            r.stop,
            num(Some(r.j_peak)),
            fmt3(r.j_viol),
            num(Some(r.iae)),
            num(Some(r.j_u)),
            num(Some(r.peak_u)),
            num(Some(r.peak_u_unsat)),
            num(Some(100.0 * r.saturated_fraction)),
            r.reaching_time
                .map(|t| format!("{} s", num(Some(t))))
                .unwrap_or("never".into())
        );
    }
}

fn render_summary(s: &mut String, rep: &CheckReport) {
    let failed: Vec<&Condition> = rep.failed().collect();
    let broken: Vec<&Bound> = rep.broken().collect();
    let na: Vec<&Bound> = rep.not_applicable().collect();
    let _ = writeln!(
        s,
        "\nSummary: {} conditions, {} fail; {} bounds, {} broken, {} n/a (premises not met).",
        rep.conditions.len(),
        failed.len(),
        rep.bounds.len(),
        broken.len(),
        na.len()
    );
    for c in &failed {
        let _ = writeln!(s, "  fails: {}", c.summary());
    }
    let place = |b: &Bound| place(&b.name, b.controller.as_deref(), b.x0.as_deref());
    let past = |b: &Bound| match b.simulated {
        Some(v) => format!("simulated {} > bound {}", num(Some(v)), num(b.bound)),
        None => format!(
            "bound {} within the horizon, but never reached in the simulation",
            num(b.bound)
        ),
    };
    for b in &broken {
        let _ = writeln!(s, "  broken: {}: {} (premises met)", place(b), past(b));
    }
    for b in na.iter().filter(|b| b.exceeded) {
        let _ = writeln!(
            s,
            "  n/a: {}: {}, but premises not met ({}), so not a failure",
            place(b),
            past(b),
            b.premises_not_met.join(", ")
        );
    }
    let code = rep.exit_code();
    let _ = writeln!(
        s,
        "Exit code {code}: {}",
        if code == 0 {
            "every condition holds and no bound is broken (n/a bounds do not count).".to_string()
        } else {
            format!(
                "{} failing condition(s), {} broken bound(s) (n/a bounds do not count).",
                failed.len(),
                broken.len()
            )
        }
    );
}

/// `ppsmc check SCENARIO [--json]`: prints the report; the exit code is 0 when every
/// condition holds and no bound is broken (premises met and exceeded), 1 otherwise;
/// bounds whose premises fail (n/a) never count; invalid input is 2. See the module
/// docs, "Exit code".
pub fn run(scenario: &str, json: bool) -> Result<u8, Failure> {
    let scn = scenario::load(scenario)?;
    let rep = evaluate(&scn)?;
    if json {
        let text = serde_json::to_string_pretty(&rep).context("serialising the report")?;
        println!("{text}");
    } else {
        print!("{}", render(&rep));
    }
    Ok(rep.exit_code())
}
