//! The paper's sufficient conditions and bounds, evaluated for a scenario as typed data:
//! each condition with its two sides, its margin and the equation it comes from, and each
//! bound next to what a simulation of the scenario measures (`ppsmc check` renders it).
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
//! - `surface_invariance` (as-written law, docs/paper-notes.md#claim-6): c >= R. On s = 0,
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
//! box (reported as sampled, not a proof). The box bound is conservative (a box, not
//! the reachable set; sup of each term separately). For the second-order barrier and
//! as-written laws on the integrator or oscillator, U and P are the smaller of that and
//! the tube bound of [`command_bound`] (an interval tube of every trajectory from x0,
//! bounded by branch and bound; docs/certificates.md), and [`certified_set`] gives the
//! largest box of initial conditions around x0 from which the command never reaches
//! u_max (saturation never acts, so the certificate holds under the limit).
//!
//! # Bounds
//!
//! T_A (`eq:TA`), T_B (`eq:TB`), T_out = T_A + T_B (`eq:Tout_split`), T_in
//! (`eq:Tin-mixedpower`; the Gaussian corollary as printed with eps0 and corrected with
//! eps) and T_tot = T_out + T_in, each next to the time the simulation measures (first
//! grid time with |s| <= eps0, <= eps, and from tube entry into the residual set); and the
//! certificates' S, Xi, P and U next to the simulated sup |s|, sup |xi|, J_peak and peak
//! |u_unsat|. docs/paper-notes.md#claim-4: T_in (mixed) ignores the disturbance and is a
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

mod bounds;
mod command;
mod conditions;
pub mod deployed;
mod design;
mod interval;
mod report;
mod saturated;
mod types;

pub use bounds::{Probe, ProbedRun, run_bounds, run_summary, simulate_point};
pub use command::{CertifiedSet, CommandBound, REL_TOL, certified_set, command_bound};
pub use conditions::{
    ControllerAnalysis, Point, analyse_controller, conditions, dbar_in, dbar_out, feasibility,
    feasible_initial, least_gaussian_lambda, least_k0, least_mixed_inner, static_conditions,
};
pub use design::{
    Certificate, Design, barrier_xi_root, certificate, certificate_with_tube, model_bound, sigma,
    u_bound,
};
pub use interval::{Iv, next_down, next_up};
pub use report::{CheckReport, ReportItem};
pub use saturated::{SatBounds, SaturatedBound, SaturatedSet, saturated_bound, saturated_set};
pub use types::{
    Bound, BoundFacts, BoundId, BoundStatus, Condition, ConditionId, Facts, Premise, Relation,
    RunPremises, RunSummary, Setup, Side,
};

use crate::scenario::Scenario;
use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::*;

/// What can go wrong in the analysis (not the input's fault: the scenario was
/// validated when it loaded).
#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    /// The scenario has no initial condition.
    #[error("scenario has no initial condition")]
    NoInitialCondition,
    /// A controller could not be built.
    #[error("building controller `{key}`")]
    Controller {
        /// The controller's key.
        key: String,
        /// Why.
        #[source]
        source: ConfigError,
    },
    /// A controller could not be simulated.
    #[error("simulating controller `{key}`")]
    Simulation {
        /// The controller's key.
        key: String,
        /// Why.
        #[source]
        source: ConfigError,
    },
}

impl From<AnalysisError> for crate::Error {
    fn from(e: AnalysisError) -> Self {
        let mut text = e.to_string();
        let mut src = std::error::Error::source(&e);
        while let Some(s) = src {
            text = format!("{text}: {s}");
            src = s.source();
        }
        crate::Error::Failed(text)
    }
}

/// The initial condition as written in the file (one value for a first-order plant).
pub fn x0_vec(scn: &Scenario, x0: &State) -> Vec<f64> {
    match scn.order() {
        Order::First => vec![x0[0]],
        Order::Second => vec![x0[0], x0[1]],
    }
}

impl Setup {
    /// The numbers of scenario `scn` behind the conditions.
    pub fn of(scn: &Scenario) -> Self {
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

/// Evaluates every condition and bound of scenario `scn`, simulating each controller
/// from each feasible initial condition.
pub fn evaluate(scn: &Scenario) -> Result<CheckReport, AnalysisError> {
    let mut conditions = feasibility(scn);
    let mut bounds = Vec::new();
    let mut runs = Vec::new();
    let mut deployed = Vec::new();
    for def in &scn.controllers {
        let a = analyse_controller(scn, def)?;
        deployed.extend(a.deployed.clone());
        conditions.extend(a.conditions);
        for p in &a.points {
            let run = simulate_point(scn, def, p, a.dbar_in)?;
            runs.push(run_summary(scn, def, p, &run));
            bounds.extend(run_bounds(scn, def, p, &run, a.dbar_in));
        }
    }
    Ok(CheckReport {
        scenario: scn.name.clone(),
        setup: Setup::of(scn),
        conditions,
        bounds,
        runs,
        deployed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario;

    /// `conditions` (no simulation) gives exactly the conditions `evaluate` reports for
    /// each controller, in order, after the `initial_feasible` ones.
    #[test]
    fn conditions_without_simulation_are_those_of_the_report() {
        for name in ["paper-first-order", "paper-second-order"] {
            let scn = scenario::load(name).unwrap();
            let rep = evaluate(&scn).unwrap();
            let feasibility = feasibility(&scn);
            assert!(
                feasibility
                    .iter()
                    .all(|c| c.id == ConditionId::InitialFeasible)
            );
            let mut expected = feasibility;
            for def in &scn.controllers {
                expected.extend(conditions(&scn, def).unwrap());
            }
            assert_eq!(rep.conditions, expected, "{name}");
            assert_eq!(rep.exit_code(), 1, "{name}");
            assert_eq!(
                rep.runs.len(),
                rep.bounds.iter().filter(|b| b.id == BoundId::TA).count()
            );
        }
    }

    #[test]
    fn statuses_and_premises_agree() {
        let scn = scenario::load("paper-second-order").unwrap();
        let rep = evaluate(&scn).unwrap();
        for b in &rep.bounds {
            assert_eq!(
                b.premises_met(),
                b.status != BoundStatus::NotApplicable,
                "{b:?}"
            );
            assert_eq!(b.broken(), b.status == BoundStatus::Broken);
            assert_eq!(b.unit() == "s", b.id.is_time());
        }
        // The smoothed sign fails the time bounds' hard-sign premise.
        let t = rep.bound("T_out", Some("ppf")).unwrap();
        assert!(t.premises_not_met.contains(&Premise::HardSign));
        let k0 = rep.condition("k0_outer", Some("ppf")).unwrap();
        assert!(k0.holds && k0.lhs.name == "k0" && k0.rhs.value == Some(0.25));
    }
}
