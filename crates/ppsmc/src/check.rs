//! `ppsmc check`: the paper's sufficient conditions and bounds, evaluated for a
//! scenario, each with its two sides, its margin and the equation it comes from, next to
//! what a simulation of the scenario measures.
//!
//! # Conditions
//!
//! Notation: R = sup_t(-rho'(t)) = lambda (rho0 - rho_inf); sigma the sign function of
//! the law (sigma = 1 for the hard sign; for the smoothed sign s / (|s| + delta) the
//! switching term G sigma(s) is smaller than G, which the paper's conditions ignore);
//! h(r) = G_hyb(r) sigma(r), the restoring rate of the law at |s| = r.
//!
//! - `initial_feasible` (`eq:ppf_req`): |e1(0)| < rho(0), per initial condition.
//! - `k0_outer` (`eq:k0_outer_guideline`): first order k0 > dbar_xi(max(xi0, eps)) (the
//!   paper's dbar_xi(xi0) when xi0 >= eps, as in the paper's example), per initial
//!   condition; second order k0 > d_max (`thm:second_order`).
//! - `outer_boundary_layer` (only for a non-hard sign): G_out(eps) sigma(eps) > dbar, the
//!   outer law's restoring rate just outside the tube with the sign's boundary layer.
//! - `inner_tube` (`eq:inner_tube_guideline`, `eq:ab_feas_guideline`, `eq:Gin_gauss`):
//!   G_in(eps) sigma(eps) > dbar, with dbar = dbar_xi(eps) (first order) or d_max; the
//!   margin is eta_eps, and the condition holds when it is > 0.
//! - `residual_in_tube` (`eq:residual_general`, `eq:residual_guideline`): the residual
//!   radius r <= eps. With the hard sign r comes from `ppsmc_core::theory`
//!   (`mixed_power_root`: the root of a r^gamma + b r^alpha = dbar, which may lie
//!   outside the tube; `residual_radius` for the Gaussian law). With another sign it is
//!   sup { r in (0, eps] : G_in(r) sigma(r) <= dbar } (found on a grid and refined by
//!   bisection): the smoothed sign vanishes at 0, so r > 0 even for the Gaussian law.
//! - `surface_invariance` (as-written law, PAPER-NOTES item 3): c >= R. On s = 0,
//!   d/dt(e1/rho) = -(c + rho')(e1/rho)/rho, which grows while c < -rho'(t).
//! - `envelope_certificate` (PPF-aware laws): a certified bound P on sup_t |e1|/rho, which
//!   must be < 1. Derived below.
//! - `u_bound_within_limit` (PPF-aware laws with an actuator limit): a bound U on the
//!   command the law can ask for along certified trajectories, U <= u_max.
//!
//! # The certificates
//!
//! Every certificate assumes the unsaturated closed loop in continuous time. When
//! `u_bound_within_limit` holds the law never saturates on the certified set, so the
//! certificate is self-consistent; when it fails, saturation may be active and the
//! envelope under saturation is verified by simulation only.
//!
//! **Sliding variable.** For the second-order laws (as written, barrier, baseline) the
//! unsaturated loop is s' = -G_hyb(s) sigma(s) + d, |d| <= d_max. Let
//! r* = sup { r > 0 : h(r) <= d_max } (finite when k0 + k1 > d_max; r* <= eps when
//! `outer_boundary_layer`/`k0_outer` hold; r* <= the residual radius when `inner_tube`
//! holds too). Whenever |s| > r*, d|s|/dt <= -h(|s|) + d_max < 0, so
//! |s(t)| <= S := max(|s(0)|, r*) for all t.
//!
//! **First order.** xi' = -G_hyb(xi) sgn(xi) + chi d with |chi d| <= dbar_xi(Xi) while
//! |xi| <= Xi (rho >= rho_inf). With Xi = max(|xi0|, eps) and
//! G_out(eps) sigma(eps) > dbar_xi(Xi) (implied by `k0_outer` for the hard sign), |xi|
//! decreases whenever eps < |xi| <= Xi, so |xi(t)| <= max(|xi0|, r*) <= Xi and
//! |x| / rho <= erf(Xi) < 1, whether or not the inner tube is invariant.
//!
//! **As-written law.** With p = e1/rho = Psi(xi) and s = e2 + c p,
//! p' = (e2 - rho' p)/rho = (s - (c + rho') p)/rho. If c > R, then at |p| > S / (c - R)
//! the sign of p' opposes p, so |p(t)| <= P := max(|p0|, S / (c - R)); the envelope is
//! certified when P < 1, i.e. S < c - R (c >= R, `surface_invariance`, is only the
//! condition on the surface s = 0).
//!
//! **Barrier law** (s = e2 + c xi, u = -f - c chi (e2 - rho' Psi) - G sigma(s), so
//! s' = -G sigma(s) + d). From xi' = chi (e2 - rho' Psi) = chi (s - c xi - rho' erf(xi))
//! and -rho' erf(xi) <= R erf(xi) for xi > 0: xi' <= -chi (c xi - S - R erf(xi)) < 0
//! whenever xi exceeds the unique positive root xi* of c xi = S + R erf(xi) (the left
//! side minus the right is convex in xi >= 0 and <= 0 at 0), and symmetrically for
//! xi < 0. So |xi(t)| <= Xi := max(|xi0|, xi*) <= max(|xi0|, (S + R)/c) and
//! |e1| / rho <= erf(Xi) < 1 for every c > 0: the barrier law certifies the envelope
//! whenever S is finite.
//!
//! **Command bound.** On the certified set |e1| <= rho(t) P, |Psi| <= P, and
//! |e2| <= E2 := S + c P (as written) or S + c Xi (barrier); |G sigma| <= sup_{r <= S} h(r).
//! Then, term by term, sup over t on a grid of the horizon:
//! - as written: |u| <= (|f|max + c (E2 + |rho'| P)/rho + G)/|g|min,
//! - barrier: |u| <= (|f|max + c chi(Xi, rho) (E2 + |rho'| P) + G)/|g|min,
//! - first order: |u| <= (|rho'| P + G (2/sqrt(pi)) rho + |f|max)/|g|min,
//!
//! with |f| <= wn^2 |e1| + 2 zeta wn |e2| for the oscillator (f = 0, g = 1 for the
//! integrator); for expression plants f and g are sampled on a grid of the certified
//! box (reported as sampled, not a proof). The bound is conservative (a box, not the
//! reachable set; sup of each term separately): for the paper's u_max it fails, which
//! says that saturation cannot be excluded by this argument, not that it happens.
//!
//! # Bounds
//!
//! T_A (`eq:TA`), T_B (`eq:TB`), T_out = T_A + T_B (`eq:Tout_split`), T_in
//! (`eq:Tin-mixedpower`; the Gaussian corollary as printed with eps0 and corrected with
//! eps) and T_tot = T_out + T_in, each next to the time the simulation measures (first
//! grid time with |s| <= eps0, <= eps, and from tube entry into the residual set); and the
//! certificates' S, Xi, P and U next to the simulated sup |s|, sup |xi|, J_peak and peak
//! |u_unsat|. PAPER-NOTES item 5: T_in (mixed) ignores the disturbance and is a
//! fixed-time estimate that can exceed the horizon; the printed Gaussian bound uses eps0
//! where eps belongs.
//!
//! Each bound has premises, checked on its run and listed on the report's `premises`
//! line (with `premises_met` and `premises_not_met` in `--json`):
//! - time bounds: k0 > dbar (dbar_xi(max(xi0, eps)) first order, d_max second order),
//!   the hard sign, and a command that never saturated in the run;
//! - the certificates' S, Xi, P and U: a command that never saturated in the run (they
//!   are also continuous-time results; that is a caveat, not a checked premise).
//!
//! Each bound then has one status (`status` in `--json`):
//! - `ok`: its premises hold and the simulation stays within it;
//! - `broken` (text: BROKEN): its premises hold and the simulation exceeds it (by more
//!   than one step dt for times, or a time the bound promises within the horizon never
//!   comes);
//! - `not_applicable` (text: "n/a (premises not met: ...)"): some premise fails in the
//!   run, so the bound says nothing about the simulation; `exceeded` still says whether
//!   the simulated value is past it, for information;
//! - `no_bound` (text: none): its premises hold but the formula gives no value here
//!   (e.g. no certified P), so there is nothing to compare; the failing condition
//!   behind it is what counts.
//!
//! `broken` in `--json` is true exactly for the status `broken`.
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
use crate::scenario::{self, BuiltPlant, ControllerDef, Scenario};
use anyhow::{Context, anyhow};
use ppsmc_core::prelude::*;
use ppsmc_core::theory;
use ppsmc_sim::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;

/// 2 / sqrt(pi).
const TWO_OVER_SQRT_PI: f64 = std::f64::consts::FRAC_2_SQRT_PI;

/// How the two sides of a condition compare.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Relation {
    /// lhs > rhs.
    #[serde(rename = ">")]
    Gt,
    /// lhs >= rhs.
    #[serde(rename = ">=")]
    Ge,
    /// lhs < rhs.
    #[serde(rename = "<")]
    Lt,
    /// lhs <= rhs.
    #[serde(rename = "<=")]
    Le,
}

impl Relation {
    /// The symbol.
    pub fn symbol(self) -> &'static str {
        match self {
            Relation::Gt => ">",
            Relation::Ge => ">=",
            Relation::Lt => "<",
            Relation::Le => "<=",
        }
    }
    /// The symbol of the negation (what is found when lhs REL rhs fails).
    pub fn negated_symbol(self) -> &'static str {
        match self {
            Relation::Gt => "<=",
            Relation::Ge => "<",
            Relation::Lt => ">=",
            Relation::Le => ">",
        }
    }
    /// Whether the relation is strict (< or >: equal sides fail it).
    pub fn strict(self) -> bool {
        matches!(self, Relation::Gt | Relation::Lt)
    }
    /// The signed amount by which the condition holds (negative: fails).
    pub fn margin(self, lhs: f64, rhs: f64) -> f64 {
        match self {
            Relation::Gt | Relation::Ge => lhs - rhs,
            Relation::Lt | Relation::Le => rhs - lhs,
        }
    }
    /// Whether lhs REL rhs (false when either side is NaN).
    pub fn holds(self, lhs: f64, rhs: f64) -> bool {
        match self {
            Relation::Gt => lhs > rhs,
            Relation::Ge => lhs >= rhs,
            Relation::Lt => lhs < rhs,
            Relation::Le => lhs <= rhs,
        }
    }
}

fn fin(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// One condition of the theory, evaluated.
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
    fn new(
        name: &str,
        equation: &str,
        lhs: (&str, f64),
        relation: Relation,
        rhs: (&str, f64),
        detail: String,
    ) -> Self {
        let m = relation.margin(lhs.1, rhs.1);
        Self {
            name: name.into(),
            holds: relation.holds(lhs.1, rhs.1),
            lhs: fin(lhs.1),
            rhs: fin(rhs.1),
            detail,
            relation,
            margin: fin(m),
            lhs_name: lhs.0.into(),
            rhs_name: rhs.0.into(),
            equation: equation.into(),
            controller: None,
            x0: None,
        }
    }
    fn on(mut self, controller: Option<&str>, x0: Option<Vec<f64>>) -> Self {
        self.controller = controller.map(str::to_string);
        self.x0 = x0;
        self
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

    /// Where the condition applies: " [controller]", " x0 = ..." (empty when neither).
    fn place(&self) -> String {
        format!(
            "{}{}",
            self.controller
                .as_ref()
                .map(|k| format!(" [{k}]"))
                .unwrap_or_default(),
            self.x0
                .as_ref()
                .map(|x| format!(" x0 = {}", fmt_x0(x)))
                .unwrap_or_default()
        )
    }

    /// The one-line summary of the condition, as in the report's summary: "name [k] x0 =
    /// ...: " followed by [`Condition::statement`] without names.
    pub fn summary(&self) -> String {
        format!("{}{}: {}", self.name, self.place(), self.statement(false))
    }
}

/// How a bound compares with its simulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundStatus {
    /// Its premises hold and the simulation stays within it.
    Ok,
    /// Its premises hold and the simulation exceeds it: `check` exits 1.
    Broken,
    /// Some premise fails in this run: the bound says nothing about the simulation,
    /// whatever the simulated value; never a failure.
    NotApplicable,
    /// Its premises hold but the formula gives no value here: nothing to compare.
    NoBound,
}

impl BoundStatus {
    /// The status of a bound: `NotApplicable` when a premise fails, else `Broken` when
    /// the simulation exceeds it, else `NoBound` without a value, else `Ok`.
    pub fn of(bound: Option<f64>, exceeded: bool, premises_met: bool) -> Self {
        if !premises_met {
            BoundStatus::NotApplicable
        } else if exceeded {
            BoundStatus::Broken
        } else if bound.is_none() {
            BoundStatus::NoBound
        } else {
            BoundStatus::Ok
        }
    }
    /// The label of the text report (6 characters).
    pub fn label(self) -> &'static str {
        match self {
            BoundStatus::Ok => "ok    ",
            BoundStatus::Broken => "BROKEN",
            BoundStatus::NotApplicable => "n/a   ",
            BoundStatus::NoBound => "none  ",
        }
    }
}

/// A bound of the theory next to what the simulation measured.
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

/// What one simulation of the scenario measured.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    /// The controller's key.
    pub controller: String,
    /// The initial condition.
    pub x0: Vec<f64>,
    /// Why the run ended.
    pub stop: String,
    /// Whether it covered the horizon.
    pub completed: bool,
    /// max |e1|/rho (including the ratio at which a run that left the envelope stopped).
    #[serde(rename = "J_peak")]
    pub j_peak: f64,
    /// int max(0, |e1| - rho) dt.
    #[serde(rename = "J_viol")]
    pub j_viol: f64,
    /// int |e1| dt.
    #[serde(rename = "IAE")]
    pub iae: f64,
    /// int u^2 dt.
    #[serde(rename = "J_u")]
    pub j_u: f64,
    /// max |u| applied.
    pub peak_u: f64,
    /// max |u| asked for (before saturation).
    pub peak_u_unsat: f64,
    /// Fraction of saturated steps.
    pub saturated_fraction: f64,
    /// First grid time with |s| <= eps.
    pub reaching_time: Option<f64>,
    /// max |s| (|xi| for the first-order law).
    pub max_abs_s: f64,
    /// max |xi| when the law computes it.
    pub max_abs_xi: Option<f64>,
}

/// The whole evaluation of one scenario.
#[derive(Debug, Clone, Serialize)]
pub struct CheckReport {
    /// Scenario name.
    pub scenario: String,
    /// The scenario's numbers that the conditions use (the header of the text report).
    pub setup: Setup,
    /// Every condition.
    pub conditions: Vec<Condition>,
    /// Every bound.
    pub bounds: Vec<Bound>,
    /// The simulations behind the bounds.
    pub runs: Vec<RunSummary>,
}

/// The scenario's numbers behind the conditions.
#[derive(Debug, Clone, Serialize)]
pub struct Setup {
    /// Number of controllers.
    pub controllers: usize,
    /// Number of initial conditions.
    pub initial_conditions: usize,
    /// The disturbance bound d_max.
    pub d_max: f64,
    /// PPF rho0.
    pub rho0: f64,
    /// PPF rho_inf.
    pub rho_inf: f64,
    /// PPF lambda, 1/s.
    pub lambda: f64,
    /// sup(-rho') = lambda (rho0 - rho_inf).
    pub sup_neg_rho_dot: f64,
    /// Horizon T, s.
    pub t_end: f64,
    /// Step dt, s.
    pub dt: f64,
}

impl Setup {
    fn of(scn: &Scenario) -> Self {
        Self {
            controllers: scn.controllers.len(),
            initial_conditions: scn.initial.len(),
            d_max: scn.d_max,
            rho0: scn.ppf.rho0(),
            rho_inf: scn.ppf.rho_inf(),
            lambda: scn.ppf.lambda(),
            sup_neg_rho_dot: scn.ppf.sup_neg_rho_dot(),
            t_end: scn.sim.t_end,
            dt: scn.sim.dt,
        }
    }
}

impl CheckReport {
    /// The conditions that fail.
    pub fn failed(&self) -> impl Iterator<Item = &Condition> {
        self.conditions.iter().filter(|c| !c.holds)
    }
    /// The bounds the simulation broke (premises met and exceeded).
    pub fn broken(&self) -> impl Iterator<Item = &Bound> {
        self.bounds.iter().filter(|b| b.broken)
    }
    /// The bounds whose premises fail in their run (never a failure).
    pub fn not_applicable(&self) -> impl Iterator<Item = &Bound> {
        self.bounds
            .iter()
            .filter(|b| b.status == BoundStatus::NotApplicable)
    }
    /// 0 when every condition holds and no bound is broken (premises met and exceeded),
    /// 1 otherwise; bounds whose premises fail (`not_applicable`) or that have no value
    /// (`no_bound`) do not count.
    pub fn exit_code(&self) -> u8 {
        u8::from(self.failed().next().is_some() || self.broken().next().is_some())
    }
    /// The condition with this name (and controller, when given) that fails first, or
    /// else the first one with that name.
    pub fn condition(&self, name: &str, controller: Option<&str>) -> Option<&Condition> {
        let m = |c: &&Condition| {
            c.name == name && controller.is_none_or(|k| c.controller.as_deref() == Some(k))
        };
        self.conditions
            .iter()
            .filter(m)
            .find(|c| !c.holds)
            .or_else(|| self.conditions.iter().find(m))
    }
    /// The bound with this name (and controller, when given).
    pub fn bound(&self, name: &str, controller: Option<&str>) -> Option<&Bound> {
        self.bounds.iter().find(|b| {
            b.name == name && controller.is_none_or(|k| b.controller.as_deref() == Some(k))
        })
    }
}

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
    pub fn new(scn: &Scenario, def: &ControllerDef, x0: State) -> anyhow::Result<Self> {
        let law = scn
            .law(&def.spec, x0)
            .with_context(|| format!("building controller `{}`", def.key))?;
        let core = law.core();
        Ok(Self {
            kind: law.kind(),
            gain: *core.gain(),
            sign: core.sign(),
            c: def.spec.c.unwrap_or(1.0),
            u_max: core.u_max(),
        })
    }
    fn cfg(&self) -> &HybridGainConfig<f64> {
        self.gain.config()
    }
    /// sigma(r) = |sign(r)| for r > 0.
    pub fn sigma(&self, r: f64) -> f64 {
        self.sign.eval(r).abs()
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
            let mut hi = 2.0 * eps;
            let mut guard = 0;
            while !(self.h_out(hi) > dbar) {
                hi *= 2.0;
                guard += 1;
                if guard > 2000 || !hi.is_finite() {
                    return None;
                }
            }
            return Some(bisect_last_le(|r| self.h_out(r) - dbar, eps, hi));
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
                (Some(lo), Some(hi)) => bisect_last_le(|r| self.h_in(r) - dbar, *lo, *hi),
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
                        let mut hi = 2.0 * c.eps;
                        let mut guard = 0;
                        while !(self.h_in(hi) > dbar) {
                            hi *= 2.0;
                            guard += 1;
                            if guard > 2000 || !hi.is_finite() {
                                return None;
                            }
                        }
                        Some(bisect_last_le(|r| self.h_in(r) - dbar, c.eps, hi))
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
fn bisect_last_le<F: Fn(f64) -> f64>(g: F, mut lo: f64, mut hi: f64) -> f64 {
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if !(mid > lo && mid < hi) {
            break;
        }
        if g(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    lo
}

/// The unique positive root of c x = s + r erf(x) (barrier certificate); 0 when s = 0
/// and the root is 0.
pub fn barrier_xi_root(s: f64, c: f64, r: f64) -> f64 {
    let f = |x: f64| c * x - s - r * psi(x);
    let mut lo = 0.0;
    let mut hi = (s + r) / c;
    if !(hi > 0.0 && hi.is_finite()) {
        return if hi.is_finite() { 0.0 } else { f64::INFINITY };
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if !(mid > lo && mid < hi) {
            break;
        }
        if f(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

/// sup |f| and inf |g| of the plant at time t over |e1| <= e1max, |e2| <= e2max, and
/// whether they were sampled (expression plants) rather than bounded.
fn model_bound(scn: &Scenario, t: f64, e1max: f64, e2max: f64) -> (f64, f64, bool) {
    match &scn.plant {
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
#[derive(Debug, Clone, Copy, Default)]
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
}

/// The certificate of `d` (controller of `scn`) from x0 (inside the envelope).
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
    };
    if !xi0.is_finite() {
        return cert;
    }
    match d.kind {
        LawKind::FirstOrderPpf => {
            let xi_top = xi0.abs().max(eps);
            let dbar = dbar_xi(xi_top, scn.d_max, ppf.rho_inf());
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
            if let Some(r) = d.r_star(scn.d_max) {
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
        cert.u_sampled = sampled;
    }
    cert
}

/// U: the bound on |u| over the certified set (see the module docs).
fn u_bound(scn: &Scenario, d: &Design, cert: &Certificate) -> (f64, bool) {
    let n = match scn.plant {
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

/// What `check` compares with the bounds, recorded beside the Table I metrics as the
/// pair `(MetricsAcc, Probe)`, so the metrics see the exit sample and the stop.
struct Probe {
    eps0: f64,
    eps: f64,
    r_target: f64,
    t_eps0: Option<f64>,
    t_eps: Option<f64>,
    t_res: Option<f64>,
    max_s: f64,
    max_xi: Option<f64>,
    peak_u_unsat: f64,
}

impl Recorder for Probe {
    fn record(&mut self, r: &Row) {
        let a = r.s.abs();
        if self.t_eps0.is_none() && a <= self.eps0 {
            self.t_eps0 = Some(r.t);
        }
        if self.t_eps.is_none() && a <= self.eps {
            self.t_eps = Some(r.t);
        }
        if self.t_eps.is_some() && self.t_res.is_none() && a <= self.r_target {
            self.t_res = Some(r.t);
        }
        self.max_s = self.max_s.max(a);
        if let Some(xi) = r.xi {
            self.max_xi = Some(self.max_xi.unwrap_or(0.0).max(xi.abs()));
        }
        self.peak_u_unsat = self.peak_u_unsat.max(r.u_unsat.abs());
    }
    /// The exit sample has no s, xi or unsaturated command: nothing to compare.
    fn exit(&mut self, _exit: &Exit) {}
    fn stopped(&mut self, _stop: &Stop) {}
}

/// The initial condition as written in the file (one value for a first-order plant).
pub fn x0_vec(scn: &Scenario, x0: &State) -> Vec<f64> {
    match scn.order() {
        Order::First => vec![x0[0]],
        Order::Second => vec![x0[0], x0[1]],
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

/// The names of the premises that fail, from (holds, name) pairs.
fn not_met(premises: &[(bool, &str)]) -> Vec<String> {
    premises
        .iter()
        .filter(|(holds, _)| !holds)
        .map(|(_, name)| (*name).to_string())
        .collect()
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

/// Evaluates every condition and bound of scenario `scn` (simulating each controller
/// from each feasible initial condition).
pub fn evaluate(scn: &Scenario) -> anyhow::Result<CheckReport> {
    let mut conditions = Vec::new();
    let mut bounds = Vec::new();
    let mut runs = Vec::new();
    let rho0 = scn.ppf.rho0();
    let rho_inf = scn.ppf.rho_inf();
    let r_sup = scn.ppf.sup_neg_rho_dot();
    let d_max = scn.d_max;
    let first_order = scn.order() == Order::First;

    for x0 in &scn.initial {
        let a = x0[0].abs();
        let detail = if a < rho0 {
            format!(
                "inside the envelope: xi0 = erfinv({}/{rho0}) = {}",
                x0[0],
                num(xi_from_x(x0[0], rho0).ok())
            )
        } else {
            format!(
                "|e1(0)| >= rho(0): xi0 = erfinv(e1(0)/rho0) is {} (PAPER-NOTES item 1); this initial condition is not simulated and no gain can satisfy the guidelines for it",
                if a == rho0 { "infinite" } else { "undefined" }
            )
        };
        conditions.push(
            Condition::new(
                "initial_feasible",
                "eq:ppf_req",
                ("|e1(0)|", a),
                Relation::Lt,
                ("rho(0)", rho0),
                detail,
            )
            .on(None, Some(x0_vec(scn, x0))),
        );
    }

    for def in &scn.controllers {
        let key = Some(def.key.as_str());
        let feasible: Vec<State> = scn
            .initial
            .iter()
            .copied()
            .filter(|x| scn.feasible(x))
            .collect();
        let probe_x0 = feasible
            .first()
            .or(scn.initial.first())
            .copied()
            .ok_or_else(|| anyhow!("scenario has no initial condition"))?;
        let d = Design::new(scn, def, probe_x0)?;
        let cfg = *d.cfg();
        let eps = cfg.eps;
        let sign_note = if d.sign == SignFn::Hard {
            String::new()
        } else {
            format!(
                " The law uses the {}: the switching term is G sigma(s) with sigma(eps) = {}, which the paper's condition ignores; it is included here.",
                sign_name(d.sign),
                num(Some(d.sigma(eps)))
            )
        };
        let dbar_in = if first_order {
            dbar_xi(eps, d_max, rho_inf)
        } else {
            d_max
        };
        let dbar_in_name = if first_order { "dbar_xi(eps)" } else { "d_max" };

        // --- x0-independent conditions ---------------------------------------------
        if !first_order {
            conditions.push(
                Condition::new(
                    "k0_outer",
                    "eq:k0_outer_guideline (second-order case), thm:second_order",
                    ("k0", cfg.k0),
                    Relation::Gt,
                    ("d_max", d_max),
                    "second order: s' = -G_hyb(s) sgn(s) + d is perturbed by d itself, so the outer law needs k0 > d_max".into(),
                )
                .on(key, None),
            );
            if d.sign != SignFn::Hard {
                conditions.push(
                    Condition::new(
                        "outer_boundary_layer",
                        "eq:Vdot_s second order with the sign's boundary layer",
                        ("G_out(eps) sigma(eps)", d.h_out(eps)),
                        Relation::Gt,
                        ("d_max", d_max),
                        format!(
                            "just outside the tube the outer law pushes with G_out(eps) sigma(eps) = {} x {}.{}",
                            num(Some(d.gain.outer(eps))),
                            num(Some(d.sigma(eps))),
                            sign_note
                        ),
                    )
                    .on(key, None),
                );
            }
        }
        let (inner_eq, inner_detail) = match cfg.inner {
            InnerLaw::MixedPower { a, b, alpha } => (
                "eq:inner_tube_guideline, eq:ab_feas_guideline",
                format!(
                    "mixed-power inner law: a eps^gamma + b eps^alpha = {a} * {eps}^{} + {b} * {eps}^{alpha} = {}; {dbar_in_name} = {}; the margin is eta_eps, which must be > 0.",
                    cfg.gamma,
                    num(Some(d.gain.inner(eps))),
                    num(Some(dbar_in))
                ),
            ),
            InnerLaw::Gaussian { lambda } => (
                "eq:inner_tube_guideline, eq:Gin_gauss",
                format!(
                    "Gaussian inner law: G_in(eps) = Lambda sqrt(pi/2) e^(-eps^2/2) = {lambda} * 1.2533 * e^(-{eps}^2/2) = {}; {dbar_in_name} = {}; the margin is eta_eps, which must be > 0.",
                    num(Some(d.gain.inner(eps))),
                    num(Some(dbar_in))
                ),
            ),
        };
        conditions.push(
            Condition::new(
                "inner_tube",
                inner_eq,
                (
                    if d.sign == SignFn::Hard {
                        "G_in(eps)"
                    } else {
                        "G_in(eps) sigma(eps)"
                    },
                    d.h_in(eps),
                ),
                Relation::Gt,
                (dbar_in_name, dbar_in),
                format!("{inner_detail}{sign_note}"),
            )
            .on(key, None),
        );
        let r = d.residual(dbar_in);
        let r_detail = match (d.sign, cfg.inner) {
            (SignFn::Hard, InnerLaw::MixedPower { .. }) => format!(
                "r solves a r^gamma + b r^alpha = {dbar_in_name} = {} (eq:residual_guideline, bracketed bisection){}",
                num(Some(dbar_in)),
                if r.is_some_and(|r| r > eps) {
                    "; r > eps: no rr in (0, eps] has G_in(rr) >= dbar (eq:residual_general), so Lemma 1 gives no residual set inside the tube".to_string()
                } else {
                    String::new()
                }
            ),
            (SignFn::Hard, InnerLaw::Gaussian { .. }) => {
                "r = inf { rr in (0, eps] : G_in(rr) >= dbar } (eq:residual_general); the Gaussian law is largest at 0, so r = 0 when Lambda sqrt(pi/2) >= dbar and none otherwise".into()
            }
            _ => format!(
                "r = sup {{ rr in (0, eps] : G_in(rr) sigma(rr) <= {dbar_in_name} }}: the {} vanishes at 0, so |s| settles at r > 0",
                sign_name(d.sign)
            ),
        };
        conditions.push(
            Condition::new(
                "residual_in_tube",
                "eq:residual_general",
                ("r", r.unwrap_or(f64::INFINITY)),
                Relation::Le,
                ("eps", eps),
                if r.is_none() {
                    format!(
                        "no residual radius: the inner law cannot hold {dbar_in_name} in the tube"
                    )
                } else {
                    r_detail
                },
            )
            .on(key, None),
        );
        let (t_in, t_in_name, t_in_eq) = match cfg.inner {
            InnerLaw::MixedPower { a, b, alpha } => (
                theory::t_in_mixed(a, b, cfg.gamma, alpha),
                "T_in = 1/(a(1-gamma)) + 1/(b(alpha-1))",
                "eq:Tin-mixedpower, PAPER-NOTES item 5",
            ),
            InnerLaw::Gaussian { lambda } => (
                theory::t_in_gauss(eps, lambda, dbar_in),
                "T_in = eps/(Lambda sqrt(pi/2) - dbar)",
                "Gaussian corollary with eps, PAPER-NOTES item 5",
            ),
        };
        conditions.push(
            Condition::new(
                "t_in_within_horizon",
                t_in_eq,
                (t_in_name, t_in.unwrap_or(f64::INFINITY)),
                Relation::Le,
                ("T (horizon)", scn.sim.t_end),
                match cfg.inner {
                    InnerLaw::MixedPower { .. } => "the inner-tube settling bound of Theorem 1 must fall within the horizon for the theorem to say anything about the run; it is a fixed-time estimate that ignores the disturbance (PAPER-NOTES item 5)".to_string(),
                    InnerLaw::Gaussian { .. } => "the Gaussian corollary's settling bound (with the tube width eps; the paper prints eps0, PAPER-NOTES item 5) must fall within the horizon; none exists unless Lambda sqrt(pi/2) > dbar".to_string(),
                },
            )
            .on(key, None),
        );
        if d.kind == LawKind::PpfAsWritten {
            conditions.push(
                Condition::new(
                    "surface_invariance",
                    "eq:s_def sos, PAPER-NOTES item 3",
                    ("c", d.c),
                    Relation::Ge,
                    ("sup(-rho') = lambda (rho0 - rho_inf)", r_sup),
                    "Psi(xi) = e1/rho, so s = e2 + (c/rho) e1 is a linear time-varying surface; on s = 0, d/dt(e1/rho) = -(c + rho')(e1/rho)/rho grows while c < -rho'(t)".into(),
                )
                .on(key, None),
            );
        }

        // --- per initial condition -------------------------------------------------
        for x0 in &feasible {
            let xv = Some(x0_vec(scn, x0));
            let d = Design::new(scn, def, *x0)?;
            let cfg = *d.cfg();
            let xi0 = xi_from_x(x0[0], rho0)
                .map(f64::abs)
                .unwrap_or(f64::INFINITY);
            let (dbar_out, dbar_out_name) = if first_order {
                let top = xi0.max(eps);
                (
                    dbar_xi(top, d_max, rho_inf),
                    if xi0 >= eps {
                        "dbar_xi(xi0)"
                    } else {
                        "dbar_xi(eps)"
                    },
                )
            } else {
                (d_max, "d_max")
            };
            if first_order {
                conditions.push(
                    Condition::new(
                        "k0_outer",
                        "eq:k0_outer_guideline, eq: dbar zero",
                        ("k0", cfg.k0),
                        Relation::Gt,
                        (dbar_out_name, dbar_out),
                        format!(
                            "xi0 = |erfinv(x0/rho0)| = {}; dbar_xi = sqrt(pi)/2 e^(xi^2) d_max / rho_inf at xi = max(xi0, eps) = {}",
                            num(Some(xi0)),
                            num(Some(xi0.max(eps)))
                        ),
                    )
                    .on(key, xv.clone()),
                );
                if d.sign != SignFn::Hard {
                    conditions.push(
                        Condition::new(
                            "outer_boundary_layer",
                            "eq:Vdot_out_start fos with the sign's boundary layer",
                            ("G_out(eps) sigma(eps)", d.h_out(eps)),
                            Relation::Gt,
                            (dbar_out_name, dbar_out),
                            sign_note.trim().to_string(),
                        )
                        .on(key, xv.clone()),
                    );
                }
            }
            let cert = certificate(scn, &d, *x0);
            let s0 = match d.kind {
                LawKind::FirstOrderPpf => xi0,
                LawKind::PpfAsWritten => x0[1] + d.c * x0[0] / rho0,
                LawKind::PpfBarrier => x0[1] + d.c * xi_from_x(x0[0], rho0).unwrap_or(0.0),
                LawKind::NonPpf => x0[1] + d.c * x0[0],
            };
            if d.kind != LawKind::NonPpf {
                let (eq, detail) = match d.kind {
                    LawKind::FirstOrderPpf => (
                        "thm:first_order (1); derived in check.rs",
                        format!(
                            "with G_out(eps) sigma(eps) = {} > {dbar_out_name} = {}, |xi| decreases wherever eps < |xi| <= max(xi0, eps), so |xi(t)| <= Xi = {} and |x|/rho <= erf(Xi)",
                            num(Some(d.h_out(eps))),
                            num(Some(dbar_out)),
                            num(Some(cert.xi_bound))
                        ),
                    ),
                    LawKind::PpfAsWritten => (
                        "eq:s_def sos; derived in check.rs (p' = (s - (c + rho') p)/rho)",
                        format!(
                            "|s(t)| <= S = max(|s(0)|, r*) = {} (s(0) = {}); the envelope needs c - sup(-rho') = {} > S, then |e1|/rho <= max(|e1(0)|/rho0, S/(c - sup(-rho'))); c >= sup(-rho') alone is only invariance on s = 0",
                            num(Some(cert.s_bound)),
                            num(Some(s0)),
                            num(Some(d.c - r_sup))
                        ),
                    ),
                    _ => (
                        "PAPER-NOTES (barrier surface); derived in check.rs",
                        format!(
                            "|s(t)| <= S = max(|s(0)|, r*) = {} (s(0) = {}), so |xi(t)| <= Xi = max(|xi0|, root of c xi = S + sup(-rho') erf(xi)) = {} and |e1|/rho <= erf(Xi); holds for every c > 0 once S is finite (k0 + k1 > d_max)",
                            num(Some(cert.s_bound)),
                            num(Some(s0)),
                            num(Some(cert.xi_bound))
                        ),
                    ),
                };
                let detail = if cert.xi_bound.is_finite() && cert.peak >= 1.0 {
                    format!(
                        "{detail}; erf(Xi) rounds to 1 in double precision (Xi > 5.9), so no usable margin is left"
                    )
                } else {
                    detail
                };
                conditions.push(
                    Condition::new(
                        "envelope_certificate",
                        eq,
                        ("P (bound on sup |e1|/rho)", cert.peak),
                        Relation::Lt,
                        ("envelope", 1.0),
                        format!(
                            "{detail}. Assumes the unsaturated law in continuous time (see u_bound_within_limit)."
                        ),
                    )
                    .on(key, xv.clone()),
                );
                if let Some(u_max) = d.u_max {
                    let detail = if cert.peak < 1.0 {
                        format!(
                            "the largest |u| the law can ask for on the certified set (|e1| <= rho P, |e2| <= {}, |s| <= S), a conservative box bound{}. {}",
                            match d.kind {
                                LawKind::PpfBarrier => "S + c Xi",
                                LawKind::PpfAsWritten => "S + c P",
                                _ => "-",
                            },
                            if cert.u_sampled {
                                "; f and g of the expression plant sampled on a grid, not a proof"
                            } else {
                                ""
                            },
                            if cert.u_bound <= u_max {
                                "The law never saturates on the certified set, so the certificate holds with the actuator limit."
                            } else {
                                "The bound exceeds u_max: saturation may be active, and then the envelope under saturation is verified by simulation only (see the runs)."
                            }
                        )
                    } else {
                        "no certified state bound, so no bound on the command; saturation may be active and the envelope is verified by simulation only".into()
                    };
                    conditions.push(
                        Condition::new(
                            "u_bound_within_limit",
                            "derived in check.rs (actuator limit)",
                            ("U (bound on |u|)", cert.u_bound),
                            Relation::Le,
                            ("u_max", u_max),
                            detail,
                        )
                        .on(key, xv.clone()),
                    );
                }
            }

            // --- simulate ----------------------------------------------------------
            let r_in = d.residual(dbar_in).unwrap_or(eps).min(eps);
            let floor = scn.sim.dt * (d.h_sup(eps) + dbar_in);
            let r_target = r_in.max(floor);
            let mut probe = (
                MetricsAcc::new(eps),
                Probe {
                    eps0: cfg.eps0,
                    eps,
                    r_target,
                    t_eps0: None,
                    t_eps: None,
                    t_res: None,
                    max_s: 0.0,
                    max_xi: None,
                    peak_u_unsat: 0.0,
                },
            );
            let stop = scn
                .run_into(def, *x0, &mut probe)
                .with_context(|| format!("simulating controller `{}`", def.key))?;
            let (acc, probe) = probe;
            let m = acc.finish();
            let stop_ratio = match stop {
                Stop::EnvelopeLeft { ratio, .. } => ratio,
                _ => 0.0,
            };
            let j_peak = m.j_peak.max(stop_ratio);
            let sat_note = if m.saturated_fraction > 0.0 {
                format!(
                    " The command saturated on {:.2} % of the steps, where the unsaturated analysis does not apply.",
                    100.0 * m.saturated_fraction
                )
            } else {
                String::new()
            };
            runs.push(RunSummary {
                controller: def.key.clone(),
                x0: x0_vec(scn, x0),
                stop: stop.describe(),
                completed: stop.completed(),
                j_peak,
                j_viol: m.j_viol,
                iae: m.iae,
                j_u: m.j_u,
                peak_u: m.peak_u,
                peak_u_unsat: probe.peak_u_unsat,
                saturated_fraction: m.saturated_fraction,
                reaching_time: m.reaching_time,
                max_abs_s: probe.max_s,
                max_abs_xi: probe.max_xi,
            });

            // --- bounds --------------------------------------------------------------
            let dt = scn.sim.dt;
            let t_end = scn.sim.t_end;
            let w0 = s0.abs();
            let eta0 = cfg.k0 - dbar_out;
            // The premises of the bounds, each checked on this run; the text and the
            // list of those not met come from the same tests.
            let k0_ok = eta0 > 0.0;
            let hard = d.sign == SignFn::Hard;
            let unsaturated = !(m.saturated_fraction > 0.0);
            let k0_premise = format!("k0 > {dbar_out_name}");
            let time_not_met = not_met(&[
                (k0_ok, k0_premise.as_str()),
                (hard, "hard sign"),
                (unsaturated, "unsaturated command"),
            ]);
            let sup_not_met = not_met(&[(unsaturated, "unsaturated command")]);
            let premise = format!(
                "premises: {k0_premise} ({}), hard sign ({}), unsaturated command ({}){}.",
                if k0_ok { "holds" } else { "fails" },
                if hard {
                    "yes".to_string()
                } else {
                    format!(
                        "no: {}, the rate near the tube is G sigma(s) < G",
                        sign_name(d.sign)
                    )
                },
                if unsaturated {
                    "yes".to_string()
                } else {
                    format!(
                        "no: saturated on {:.2} % of the steps",
                        100.0 * m.saturated_fraction
                    )
                },
                if first_order {
                    ""
                } else {
                    "; d enters s' unscaled"
                },
            );
            let run_start = bounds.len();
            let mut push_time = |name: &str,
                                 eq: &str,
                                 bound: Option<f64>,
                                 sim: Option<f64>,
                                 what: &str,
                                 caveat: &str| {
                let bound = bound.and_then(fin);
                let exceeded = match (bound, sim) {
                    (Some(b), Some(s)) => s > b + dt * (1.0 + 1e-9),
                    // The bound promises the event within the horizon but it never came.
                    (Some(b), None) => b + dt < t_end && stop.completed(),
                    _ => false,
                };
                let status = BoundStatus::of(bound, exceeded, time_not_met.is_empty());
                bounds.push(Bound {
                    name: name.into(),
                    bound,
                    simulated: sim.and_then(fin),
                    broken: status == BoundStatus::Broken,
                    status,
                    exceeded,
                    premises_met: time_not_met.is_empty(),
                    premises_not_met: time_not_met.clone(),
                    unit: "s".into(),
                    equation: eq.into(),
                    detail: format!(
                        "simulated: {what}{}.{}{caveat}",
                        if sim.is_none() {
                            " (never, within the horizon)"
                        } else {
                            ""
                        },
                        if caveat.is_empty() { "" } else { " " }
                    ),
                    premises: premise.clone(),
                    controller: Some(def.key.clone()),
                    x0: xv.clone(),
                });
            };
            let w_name = if first_order { "|xi|" } else { "|s|" };
            let ta = theory::t_a(w0, cfg.eps0, eta0, cfg.k1);
            let tb = theory::t_b(w0, cfg.k1, cfg.gamma, cfg.eps0, eps);
            let t_out = ta.zip(tb).map(|(a, b)| a + b);
            push_time(
                "T_A",
                "eq:TA",
                ta,
                probe.t_eps0,
                &format!(
                    "first grid time with {w_name} <= eps0 (W0 = {})",
                    num(Some(w0))
                ),
                "",
            );
            push_time(
                "T_B",
                "eq:TB",
                tb,
                probe.t_eps.zip(probe.t_eps0).map(|(b, a)| b - a),
                &format!("time from {w_name} <= eps0 to {w_name} <= eps"),
                "Drops eta0 (conservative).",
            );
            push_time(
                "T_out",
                "eq:Tout_split",
                t_out,
                probe.t_eps,
                &format!("reaching time, first grid time with {w_name} <= eps"),
                "",
            );
            let t_in_sim = probe.t_res.zip(probe.t_eps).map(|(r, e)| r - e);
            let what_in = format!(
                "time from tube entry to {w_name} <= {} (min(residual radius, eps), at least one step's motion dt (G_in + dbar))",
                num(Some(r_target))
            );
            let t_in = match cfg.inner {
                InnerLaw::MixedPower { a, b, alpha } => {
                    let t = theory::t_in_mixed(a, b, cfg.gamma, alpha);
                    push_time(
                        "T_in_mixed",
                        "eq:Tin-mixedpower",
                        t,
                        t_in_sim,
                        &what_in,
                        &format!(
                            "PAPER-NOTES item 5: a fixed-time estimate that ignores the disturbance ({}).",
                            match t {
                                Some(t) if t > t_end =>
                                    format!("here {} s > the horizon T = {t_end} s", num(Some(t))),
                                Some(_) => "here within the horizon".into(),
                                None => "infinite: a or b is 0".into(),
                            }
                        ),
                    );
                    t
                }
                InnerLaw::Gaussian { lambda } => {
                    let printed = theory::t_in_gauss(cfg.eps0, lambda, dbar_in);
                    let corrected = theory::t_in_gauss(eps, lambda, dbar_in);
                    push_time(
                        "T_in_gauss_printed",
                        "Gaussian corollary (eq:Gin_gauss), as printed",
                        printed,
                        t_in_sim,
                        &what_in,
                        "PAPER-NOTES item 5: eps0/(Lambda sqrt(pi/2) - dbar) uses eps0 where the tube width eps belongs.",
                    );
                    push_time(
                        "T_in_gauss",
                        "Gaussian corollary (eq:Gin_gauss), with eps",
                        corrected,
                        t_in_sim,
                        &what_in,
                        "eps/(Lambda sqrt(pi/2) - dbar): the corollary with the tube width eps (PAPER-NOTES item 5); it uses G_in(0), not min G_in = G_in(eps), and reaching 0 needs the hard sign.",
                    );
                    corrected
                }
            };
            let t_tot_label = if scn.order() == Order::Second {
                "thm:second_order (T_tot <= T_out + T_in, the bounds inherited from thm:first_order)"
            } else {
                "thm:first_order (T_tot <= T_out + T_in)"
            };
            push_time(
                "T_tot",
                t_tot_label,
                t_out.zip(t_in).map(|(a, b)| a + b),
                probe.t_res,
                &format!("first grid time with {w_name} <= {}", num(Some(r_target))),
                "",
            );
            // The inner-tube times are compared with the time from tube entry to
            // |s| <= target; a target that reaches eps makes that time 0 by construction,
            // so the comparison says nothing.
            if r_target >= eps {
                let why = format!(
                    "a residual target below eps (target {} >= eps {}: the simulated time is 0 by construction)",
                    num(Some(r_target)),
                    num(Some(eps))
                );
                for b in bounds
                    .iter_mut()
                    .skip(run_start)
                    .filter(|b| b.name.starts_with("T_in"))
                {
                    b.status = BoundStatus::NotApplicable;
                    b.broken = false;
                    b.premises_met = false;
                    b.premises_not_met.push(why.clone());
                }
            }
            let mut push_sup =
                |name: &str, eq: &str, bound: f64, sim: Option<f64>, detail: &str| {
                    let b = fin(bound);
                    let exceeded =
                        matches!((b, sim), (Some(b), Some(s)) if s > b * (1.0 + 1e-9) + 1e-12);
                    let status = BoundStatus::of(b, exceeded, sup_not_met.is_empty());
                    bounds.push(Bound {
                        name: name.into(),
                        bound: b,
                        simulated: sim.and_then(fin),
                        broken: status == BoundStatus::Broken,
                        status,
                        exceeded,
                        premises_met: sup_not_met.is_empty(),
                        premises_not_met: sup_not_met.clone(),
                        unit: String::new(),
                        equation: eq.into(),
                        detail: detail.into(),
                        premises: format!(
                            "premises: the unsaturated loop in continuous time.{sat_note}"
                        ),
                        controller: Some(def.key.clone()),
                        x0: xv.clone(),
                    });
                };
            if first_order {
                push_sup(
                    "sup_abs_xi",
                    "derived in check.rs",
                    cert.xi_bound,
                    probe.max_xi,
                    "Xi = max(|xi0|, r*): certified sup |xi| (continuous time); simulated max |xi|",
                );
            } else {
                push_sup(
                    "sup_abs_s",
                    "derived in check.rs",
                    cert.s_bound,
                    Some(probe.max_s),
                    "S = max(|s(0)|, r*): certified sup |s| of the unsaturated loop (continuous time); simulated max |s|",
                );
                if d.kind == LawKind::PpfBarrier {
                    push_sup(
                        "sup_abs_xi",
                        "derived in check.rs",
                        cert.xi_bound,
                        probe.max_xi,
                        "Xi = max(|xi0|, root of c xi = S + sup(-rho') erf(xi)): certified sup |xi|; simulated max |xi|",
                    );
                }
            }
            if d.kind != LawKind::NonPpf {
                push_sup(
                    "J_peak",
                    "derived in check.rs",
                    cert.peak,
                    Some(j_peak),
                    "P: certified sup |e1|/rho; simulated J_peak on the physical state",
                );
                push_sup(
                    "peak_u_unsat",
                    "derived in check.rs",
                    cert.u_bound,
                    Some(probe.peak_u_unsat),
                    "U: certified sup of the command the law asks for; simulated max |u| before saturation",
                );
            }
        }
    }
    Ok(CheckReport {
        scenario: scn.name.clone(),
        setup: Setup::of(scn),
        conditions,
        bounds,
        runs,
    })
}

/// The report as text.
pub fn render(rep: &CheckReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "ppsmc check {}: {} controller(s), {} initial condition(s), d_max = {}, PPF (rho0, rho_inf, lambda) = ({}, {}, {}), sup(-rho') = {}, T = {} s, dt = {} s",
        rep.scenario,
        rep.setup.controllers,
        rep.setup.initial_conditions,
        rep.setup.d_max,
        rep.setup.rho0,
        rep.setup.rho_inf,
        rep.setup.lambda,
        num(Some(rep.setup.sup_neg_rho_dot)),
        rep.setup.t_end,
        rep.setup.dt
    );
    let _ = writeln!(
        s,
        "\nConditions (ok: the relation holds, with its margin; FAIL: what is needed and what was found)"
    );
    for c in &rep.conditions {
        let at = match (&c.controller, &c.x0) {
            (Some(k), Some(x)) => format!("[{k}, x0 = {}]", fmt_x0(x)),
            (Some(k), None) => format!("[{k}]"),
            (None, Some(x)) => format!("[x0 = {}]", fmt_x0(x)),
            (None, None) => String::new(),
        };
        let _ = writeln!(
            s,
            "  {} {} {}: {}   ({})",
            if c.holds { "ok  " } else { "FAIL" },
            c.name,
            at,
            c.statement(true),
            c.equation
        );
        let _ = writeln!(s, "         {}", c.detail);
    }
    let _ = writeln!(
        s,
        "\nBounds next to the simulation (BROKEN: premises met and the simulation exceeds the bound; n/a: a premise fails in the run, so the bound says nothing about it; none: no value to compare)"
    );
    let mut last_premises = String::new();
    for b in &rep.bounds {
        let at = match (&b.controller, &b.x0) {
            (Some(k), Some(x)) => format!("[{k}, x0 = {}]", fmt_x0(x)),
            (Some(k), None) => format!("[{k}]"),
            _ => String::new(),
        };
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
            b.status.label(),
            b.name,
            at,
            b.equation
        );
        let _ = writeln!(s, "           {}", b.detail);
    }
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
    let place = |b: &Bound| {
        format!(
            "{}{}{}",
            b.name,
            b.controller
                .as_ref()
                .map(|k| format!(" [{k}]"))
                .unwrap_or_default(),
            b.x0.as_ref()
                .map(|x| format!(" x0 = {}", fmt_x0(x)))
                .unwrap_or_default()
        )
    };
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
    s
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
