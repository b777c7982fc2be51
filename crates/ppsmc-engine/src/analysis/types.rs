//! The typed results of the analysis: conditions, bounds, runs and the report.

use super::design::Certificate;
use super::report::ReportItem;
use ppsmc_core::prelude::*;
use serde::Serialize;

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

/// `Some(v)` when v is finite.
pub(crate) fn fin(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// Which condition of the theory (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ConditionId {
    /// `initial_feasible`: |e1(0)| < rho(0).
    InitialFeasible,
    /// `k0_outer`: k0 > dbar.
    K0Outer,
    /// `outer_boundary_layer`: G_out(eps) sigma(eps) > dbar (non-hard sign).
    OuterBoundaryLayer,
    /// `inner_tube`: G_in(eps) sigma(eps) > dbar.
    InnerTube,
    /// `residual_in_tube`: r <= eps.
    ResidualInTube,
    /// `t_in_within_horizon`: T_in <= T.
    TInWithinHorizon,
    /// `surface_invariance`: c >= sup(-rho') (as-written law).
    SurfaceInvariance,
    /// `envelope_certificate`: P < 1.
    EnvelopeCertificate,
    /// `u_bound_within_limit`: U <= u_max.
    UBoundWithinLimit,
    /// `saturated_envelope`: P_sat < 1, the saturated loop's certificate (stated in
    /// place of `u_bound_within_limit` when U > u_max and it holds).
    SaturatedEnvelope,
    /// `sample_period_tube`: ts < ts_max (sampled control, docs/deployment.md).
    SamplePeriodTube,
}

impl ConditionId {
    /// The condition's name (`k0_outer`, `inner_tube`, ...).
    pub fn name(self) -> &'static str {
        match self {
            ConditionId::InitialFeasible => "initial_feasible",
            ConditionId::K0Outer => "k0_outer",
            ConditionId::OuterBoundaryLayer => "outer_boundary_layer",
            ConditionId::InnerTube => "inner_tube",
            ConditionId::ResidualInTube => "residual_in_tube",
            ConditionId::TInWithinHorizon => "t_in_within_horizon",
            ConditionId::SurfaceInvariance => "surface_invariance",
            ConditionId::EnvelopeCertificate => "envelope_certificate",
            ConditionId::UBoundWithinLimit => "u_bound_within_limit",
            ConditionId::SaturatedEnvelope => "saturated_envelope",
            ConditionId::SamplePeriodTube => "sample_period_tube",
        }
    }
}

/// The numbers behind a condition beyond its two sides (what a report explains it with).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Facts {
    /// Nothing beyond the sides.
    None,
    /// `initial_feasible`: e1(0), rho0 and xi0 = erfinv(e1(0)/rho0) (`None` when it does
    /// not exist).
    Initial {
        /// e1(0).
        e1: f64,
        /// rho(0).
        rho0: f64,
        /// xi0, when |e1(0)| < rho0.
        xi0: Option<f64>,
    },
    /// `k0_outer` of the first-order law: |xi0| and eps.
    K0First {
        /// |xi0|.
        xi0: f64,
        /// The tube width.
        eps: f64,
    },
    /// `outer_boundary_layer` of the first-order law: the sign function.
    SignLayer {
        /// The sign function.
        sign: SignFn<f64>,
        /// sigma(eps).
        sigma_eps: f64,
    },
    /// `outer_boundary_layer` of a second-order law: the sign function and the outer
    /// gain at eps.
    OuterLayer {
        /// The sign function.
        sign: SignFn<f64>,
        /// sigma(eps).
        sigma_eps: f64,
        /// G_out(eps).
        g_out_eps: f64,
    },
    /// `inner_tube`: the inner law and its gain at eps.
    InnerTube {
        /// The inner law.
        inner: InnerLaw<f64>,
        /// The tube width.
        eps: f64,
        /// gamma.
        gamma: f64,
        /// G_in(eps).
        g_in_eps: f64,
        /// The disturbance bound of the inner law.
        dbar: f64,
        /// The sign function.
        sign: SignFn<f64>,
        /// sigma(eps).
        sigma_eps: f64,
    },
    /// `residual_in_tube`: how the radius was found.
    Residual {
        /// The sign function.
        sign: SignFn<f64>,
        /// The inner law.
        inner: InnerLaw<f64>,
        /// The residual radius (`None`: there is none).
        r: Option<f64>,
        /// The tube width.
        eps: f64,
        /// The disturbance bound of the inner law.
        dbar: f64,
        /// Its name (`dbar_xi(eps)` or `d_max`).
        dbar_name: &'static str,
    },
    /// `t_in_within_horizon`: the inner law the bound comes from.
    TIn {
        /// The inner law.
        inner: InnerLaw<f64>,
    },
    /// `envelope_certificate`: the certificate and what it is built from.
    Envelope {
        /// The law.
        kind: LawKind,
        /// The certificate.
        cert: Certificate,
        /// s(0) (|xi0| for the first-order law).
        s0: f64,
        /// G_out(eps) sigma(eps).
        h_out_eps: f64,
        /// The disturbance bound of the outer law.
        dbar_out: f64,
        /// Its name.
        dbar_out_name: &'static str,
        /// c - sup(-rho').
        c_margin: f64,
    },
    /// `u_bound_within_limit`.
    UBound {
        /// The law.
        kind: LawKind,
        /// Whether the envelope is certified (P < 1), so that U is a bound.
        certified: bool,
        /// Whether U relies on sampling an expression plant.
        sampled: bool,
        /// The box bound (before the tube).
        u_box: f64,
        /// The tube's sampled lower bound, when U comes from the tube.
        u_lower: Option<f64>,
        /// The certified set's half-width r around x0.
        radius: Option<f64>,
        /// x0.
        x0: [f64; 2],
        /// The saturated loop's P from x0 when it was tried (U > u_max): infinite when
        /// its tube is not bounded.
        saturated_peak: Option<f64>,
    },
    /// `saturated_envelope`: the unsaturated bound U (> u_max) and the saturated
    /// loop's certified set.
    Saturated {
        /// The unsaturated tube bound U (> u_max: saturation acts).
        u_bound: f64,
        /// The certified set's half-width r around x0 (None: only x0 itself).
        radius: Option<f64>,
        /// P_sat over X(r) (the point's P_sat when r is None).
        peak_on_set: f64,
        /// x0.
        x0: [f64; 2],
    },
    /// `sample_period_tube`: the numbers of ts_max.
    Sampling {
        /// G_max = sup G_hyb on the certified |s|.
        g_max: f64,
        /// The disturbance bound (d_eff under mismatch).
        d_eff: f64,
        /// Lambda, the drift's Lipschitz constant in time.
        lambda: f64,
        /// The tube half-width.
        eps: f64,
    },
}

/// One side of a condition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Side {
    /// What it is (`k0`, `d_max`, `G_in(eps) sigma(eps)`, ...).
    pub name: &'static str,
    /// Its value (`None` when not finite: unbounded).
    pub value: Option<f64>,
}

/// One condition of the theory, evaluated: lhs REL rhs.
#[derive(Debug, Clone, PartialEq)]
pub struct Condition {
    /// Which condition.
    pub id: ConditionId,
    /// Whether it holds.
    pub holds: bool,
    /// The left side.
    pub lhs: Side,
    /// The right side.
    pub rhs: Side,
    /// How the sides must compare.
    pub relation: Relation,
    /// Signed margin: lhs - rhs for > and >=, rhs - lhs for < and <= (`None` when not
    /// finite).
    pub margin: Option<f64>,
    /// The paper's equation label(s) or the note it comes from.
    pub equation: &'static str,
    /// The controller's key (`None` for conditions on the scenario only).
    pub controller: Option<String>,
    /// The initial condition (`None` for conditions that do not depend on it).
    pub x0: Option<Vec<f64>>,
    /// The numbers behind it.
    pub facts: Facts,
}

impl Condition {
    pub(crate) fn new(
        id: ConditionId,
        equation: &'static str,
        lhs: (&'static str, f64),
        relation: Relation,
        rhs: (&'static str, f64),
        facts: Facts,
    ) -> Self {
        Self {
            id,
            holds: relation.holds(lhs.1, rhs.1),
            lhs: Side {
                name: lhs.0,
                value: fin(lhs.1),
            },
            rhs: Side {
                name: rhs.0,
                value: fin(rhs.1),
            },
            relation,
            margin: fin(relation.margin(lhs.1, rhs.1)),
            equation,
            controller: None,
            x0: None,
            facts,
        }
    }
    pub(crate) fn on(mut self, controller: Option<&str>, x0: Option<Vec<f64>>) -> Self {
        self.controller = controller.map(str::to_string);
        self.x0 = x0;
        self
    }
    /// The condition's name.
    pub fn name(&self) -> &'static str {
        self.id.name()
    }
}

impl ReportItem for Condition {
    type Verdict = bool;
    fn item(&self) -> (&str, Option<&str>, bool) {
        (self.name(), self.controller.as_deref(), self.holds)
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
}

/// Which bound of the theory.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BoundId {
    /// T_A (`eq:TA`).
    TA,
    /// T_B (`eq:TB`).
    TB,
    /// T_out = T_A + T_B.
    TOut,
    /// T_in of the mixed-power law.
    TInMixed,
    /// The Gaussian corollary's T_in as printed (with eps0).
    TInGaussPrinted,
    /// The Gaussian corollary's T_in with eps.
    TInGauss,
    /// T_tot = T_out + T_in.
    TTot,
    /// Xi: certified sup |xi|.
    SupAbsXi,
    /// S: certified sup |s|.
    SupAbsS,
    /// P: certified sup |e1|/rho.
    JPeak,
    /// U: certified sup of the command asked for.
    PeakUUnsat,
}

impl BoundId {
    /// The bound's name (`T_A`, `sup_abs_s`, ...).
    pub fn name(self) -> &'static str {
        match self {
            BoundId::TA => "T_A",
            BoundId::TB => "T_B",
            BoundId::TOut => "T_out",
            BoundId::TInMixed => "T_in_mixed",
            BoundId::TInGaussPrinted => "T_in_gauss_printed",
            BoundId::TInGauss => "T_in_gauss",
            BoundId::TTot => "T_tot",
            BoundId::SupAbsXi => "sup_abs_xi",
            BoundId::SupAbsS => "sup_abs_s",
            BoundId::JPeak => "J_peak",
            BoundId::PeakUUnsat => "peak_u_unsat",
        }
    }
    /// Whether it is a time bound (unit s).
    pub fn is_time(self) -> bool {
        !matches!(
            self,
            BoundId::SupAbsXi | BoundId::SupAbsS | BoundId::JPeak | BoundId::PeakUUnsat
        )
    }
    /// Whether it is an inner-tube time (T_in...).
    pub fn is_inner_time(self) -> bool {
        matches!(
            self,
            BoundId::TInMixed | BoundId::TInGaussPrinted | BoundId::TInGauss
        )
    }
}

/// A premise of a bound that fails in its run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Premise {
    /// k0 > dbar, with dbar's name.
    K0(&'static str),
    /// The hard sign.
    HardSign,
    /// A command that never saturated.
    Unsaturated,
    /// A residual target below eps (the inner-tube times).
    ResidualTarget {
        /// The residual target.
        target: f64,
        /// The tube width.
        eps: f64,
    },
}

/// What the premises of a run's bounds are and how they came out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunPremises {
    /// The name of dbar in k0 > dbar.
    pub dbar_name: &'static str,
    /// Whether k0 > dbar.
    pub k0_ok: bool,
    /// The law's sign function.
    pub sign: SignFn<f64>,
    /// The fraction of saturated steps of the run.
    pub saturated_fraction: f64,
    /// Whether the plant is first order.
    pub first_order: bool,
}

/// The numbers behind a bound beyond its value (what a report explains it with).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundFacts {
    /// The premises of the run.
    pub premises: RunPremises,
    /// The law.
    pub kind: LawKind,
    /// W0 = |s(0)| (|xi0| first order).
    pub w0: f64,
    /// The residual target of the inner-tube times.
    pub r_target: f64,
    /// The horizon T.
    pub t_end: f64,
    /// The formula's value before it is reported (may be infinite).
    pub raw: Option<f64>,
}

/// A bound of the theory next to what the simulation measured.
#[derive(Debug, Clone, PartialEq)]
pub struct Bound {
    /// Which bound.
    pub id: BoundId,
    /// `Ok`, `Broken` (premises met, simulation past it), `NotApplicable` (a premise
    /// fails) or `NoBound`.
    pub status: BoundStatus,
    /// The premises that fail in this run.
    pub premises_not_met: Vec<Premise>,
    /// The bound (`None` when the formula gives none).
    pub bound: Option<f64>,
    /// The simulated counterpart (`None` when not reached or not simulated).
    pub simulated: Option<f64>,
    /// Whether the simulated value is past the bound, whatever the premises.
    pub exceeded: bool,
    /// The paper's equation label(s) or note.
    pub equation: &'static str,
    /// The controller's key.
    pub controller: Option<String>,
    /// The initial condition.
    pub x0: Option<Vec<f64>>,
    /// The numbers behind it.
    pub facts: BoundFacts,
}

impl Bound {
    /// The bound's name.
    pub fn name(&self) -> &'static str {
        self.id.name()
    }
    /// Its unit ("s" for times, "" otherwise).
    pub fn unit(&self) -> &'static str {
        if self.id.is_time() { "s" } else { "" }
    }
    /// Whether the simulation exceeds the bound while its premises hold (the status
    /// `Broken`): only then does the bound count against the exit code.
    pub fn broken(&self) -> bool {
        self.status == BoundStatus::Broken
    }
    /// Whether every premise of the bound holds in this run.
    pub fn premises_met(&self) -> bool {
        self.premises_not_met.is_empty()
    }
}

impl ReportItem for Bound {
    type Verdict = BoundStatus;
    fn item(&self) -> (&str, Option<&str>, BoundStatus) {
        (self.name(), self.controller.as_deref(), self.status)
    }
}

/// What one simulation of the scenario measured.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    /// The controller's key.
    pub controller: String,
    /// The initial condition.
    pub x0: Vec<f64>,
    /// Why the run ended (`Stop::describe`).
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
