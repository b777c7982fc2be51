//! The report of `ppsmc check`: renders the analysis of [`ppsmc_engine::analysis`] (the conditions and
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

use crate::format::fmt3;
use ppsmc_engine::analysis::{self, BoundStatus, Relation, ReportItem};
use ppsmc_engine::scenario::Scenario;
use serde::Serialize;

mod explain;
use explain::{bound_detail, condition_detail, premise_text, premises_text};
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

    /// The one-line summary of the condition, as in the report's summary: `name [k] x0 =
    /// ...: ` followed by [`Condition::statement`] without names.
    pub fn summary(&self) -> String {
        format!(
            "{}: {}",
            place(&self.name, self.controller.as_deref(), self.x0.as_deref()),
            self.statement(false)
        )
    }
}

impl ReportItem for Condition {
    type Verdict = bool;
    fn item(&self) -> (&str, Option<&str>, bool) {
        (&self.name, self.controller.as_deref(), self.holds)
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

impl ReportItem for Bound {
    type Verdict = BoundStatus;
    fn item(&self) -> (&str, Option<&str>, BoundStatus) {
        (&self.name, self.controller.as_deref(), self.status)
    }
}

/// The whole evaluation of one scenario, explained (the JSON of `check --json`).
pub type CheckReport = analysis::CheckReport<Condition, Bound>;

/// The engine's report with its explanations.
pub fn explain(rep: &analysis::CheckReport) -> CheckReport {
    rep.map(Condition::of, Bound::of)
}

/// Evaluates scenario `scn` ([`analysis::evaluate`]) and explains the result.
///
/// # Errors
/// The analysis's error (a controller that cannot be built or simulated).
pub fn evaluate(scn: &Scenario) -> Result<CheckReport, analysis::AnalysisError> {
    Ok(explain(&analysis::evaluate(scn)?))
}

pub use crate::format::num;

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
    render_deployed(&mut s, rep);
    render_bounds(&mut s, rep);
    render_runs(&mut s, rep);
    render_summary(&mut s, rep);
    s
}

/// The deployed loop's part: which disturbance bound the conditions used, the
/// mismatch's fixed point, the period condition, and what no bound covers.
fn render_deployed(s: &mut String, rep: &CheckReport) {
    if rep.deployed.is_empty() {
        return;
    }
    let _ = writeln!(s, "\nDeployed loop (docs/deployment.md)");
    for d in &rep.deployed {
        let _ = writeln!(s, "  [{}] conditions use {}", d.controller, d.bound_used);
        if let Some(m) = &d.mismatch {
            let params = m
                .params_at
                .iter()
                .map(|(n, v)| format!(", {n} = {}", num(Some(*v))))
                .collect::<String>();
            let _ = writeln!(
                s,
                "    model mismatch: d_eff = d_max + sup |(f - f_hat) + (g - g_hat) u| = {} + {} = {} over |e1| <= {}, |e2| <= {}, |u| <= {} and {} plant(s) of the uncertainty box ({}; peak at y = {}, y' = {}, u = {}{params}); {}",
                num(Some(m.d_max)),
                num(Some(m.sup_mismatch)),
                side(m.d_eff.is_finite().then_some(m.d_eff)),
                num(Some(m.e1)),
                num(Some(m.e2)),
                side(m.u.is_finite().then_some(m.u)),
                m.plants,
                m.method,
                num(Some(m.at[0])),
                num(Some(m.at[1])),
                num(Some(m.at[2])),
                if m.closed {
                    format!(
                        "the certificate under d_eff stays inside that box (fixed point in {} iteration(s))",
                        m.iterations
                    )
                } else {
                    "the certificate under d_eff does not stay inside any box tried, so d_eff is unbounded and every condition using it fails".into()
                }
            );
        }
        if let Some(f) = &d.sampling {
            match (f.ts_max, d.sampling_not_covered) {
                (_, Some(why)) => {
                    let _ = writeln!(
                        s,
                        "    sampled control at ts = {} s: n/a ({why}): verified by simulation only",
                        num(Some(f.ts))
                    );
                }
                (Some(m), None) => {
                    let _ = writeln!(
                        s,
                        "    sampled control: ts = {} s {} ts_max = {} s (condition sample_period_tube)",
                        num(Some(f.ts)),
                        if f.ts < m { "<" } else { ">=" },
                        num(Some(m))
                    );
                }
                (None, None) => {
                    let _ = writeln!(
                        s,
                        "    sampled control at ts = {} s: no ts_max (an unbounded term)",
                        num(Some(f.ts))
                    );
                }
            }
        }
        if !d.not_covered.is_empty() {
            let _ = writeln!(
                s,
                "    not covered by any bound (n/a: verified by simulation only): {}",
                d.not_covered.join("; ")
            );
        }
    }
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
