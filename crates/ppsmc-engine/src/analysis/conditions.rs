//! The conditions of the theory, by group: feasibility of the initial conditions, the
//! gain conditions, the tube and its residual set, and the certificates with the
//! command bound; and the least gains for which the gain conditions hold.

use super::design::{Certificate, Design, certificate, certificate_with_tube};
use super::types::{Condition, ConditionId as Id, Facts, Relation};
use super::{AnalysisError, x0_vec};
use crate::scenario::{ControllerDef, Scenario};
use ppsmc_core::prelude::*;
use ppsmc_core::theory;
use ppsmc_sim::prelude::*;

/// The disturbance bound the inner law must beat: dbar_xi(eps) (first order) or d_max.
pub fn dbar_in(scn: &Scenario, eps: f64) -> f64 {
    if scn.order() == Order::First {
        dbar_xi(eps, scn.d_bound(), scn.ppf.rho_inf())
    } else {
        scn.d_bound()
    }
}

/// The name of [`dbar_in`].
fn dbar_in_name(scn: &Scenario) -> &'static str {
    if scn.order() == Order::First {
        "dbar_xi(eps)"
    } else {
        d_name(scn)
    }
}

/// The name of the disturbance bound: `d_eff` when the analysis uses the effective
/// bound (model mismatch), else `d_max`.
fn d_name(scn: &Scenario) -> &'static str {
    if scn.d_analysis.is_some() {
        "d_eff"
    } else {
        "d_max"
    }
}

/// |xi0| = |erfinv(e1(0)/rho0)| (infinite when x0 is outside the envelope).
fn abs_xi0(scn: &Scenario, x0: &State) -> f64 {
    xi_from_x(x0[0], scn.ppf.rho0())
        .map(f64::abs)
        .unwrap_or(f64::INFINITY)
}

/// The disturbance bound the outer law must beat from x0, and its name: first order
/// dbar_xi(max(|xi0|, eps)), second order d_max.
pub fn dbar_out(scn: &Scenario, x0: &State, eps: f64) -> (f64, &'static str) {
    if scn.order() == Order::First {
        let xi0 = abs_xi0(scn, x0);
        let name = if xi0 >= eps {
            "dbar_xi(xi0)"
        } else {
            "dbar_xi(eps)"
        };
        (
            dbar_xi(xi0.max(eps), scn.d_bound(), scn.ppf.rho_inf()),
            name,
        )
    } else {
        (scn.d_bound(), d_name(scn))
    }
}

/// The least k0 for which `k0_outer` (k0 > dbar) and `outer_boundary_layer`
/// (G_out(eps) sigma(eps) = (k0 + k1 q) sigma(eps) > dbar, with q = eps^gamma /
/// (eps0^gamma + eps^gamma)) hold, for a gain with k1 and (gamma, eps0, eps).
pub fn least_k0(dbar: f64, sigma_eps: f64, k1: f64, (gamma, eps0, eps): (f64, f64, f64)) -> f64 {
    let q = eps.powf(gamma) / (eps0.powf(gamma) + eps.powf(gamma));
    dbar.max(dbar / sigma_eps - k1 * q)
}

/// The least Gaussian Lambda for which `inner_tube` holds: G_in(eps) sigma(eps) =
/// Lambda sqrt(pi/2) e^(-eps^2/2) sigma(eps) = dbar.
pub fn least_gaussian_lambda(dbar: f64, eps: f64, sigma_eps: f64) -> f64 {
    dbar / ((std::f64::consts::PI / 2.0).sqrt() * (-eps * eps / 2.0).exp() * sigma_eps)
}

/// The least a eps^gamma + b eps^alpha for which `inner_tube` holds (mixed-power law).
pub fn least_mixed_inner(dbar: f64, sigma_eps: f64) -> f64 {
    dbar / sigma_eps
}

/// The scenario's initial conditions inside the envelope (those that are simulated).
pub fn feasible_initial(scn: &Scenario) -> Vec<State> {
    scn.initial
        .iter()
        .copied()
        .filter(|x| scn.feasible(x))
        .collect()
}

/// `initial_feasible` for every initial condition of the scenario.
pub fn feasibility(scn: &Scenario) -> Vec<Condition> {
    let rho0 = scn.ppf.rho0();
    scn.initial
        .iter()
        .map(|x0| {
            let a = x0[0].abs();
            Condition::new(
                Id::InitialFeasible,
                "eq:ppf_req",
                ("|e1(0)|", a),
                Relation::Lt,
                ("rho(0)", rho0),
                Facts::Initial {
                    e1: x0[0],
                    rho0,
                    xi0: (a < rho0).then(|| xi_from_x(x0[0], rho0).ok()).flatten(),
                },
            )
            .on(None, Some(x0_vec(scn, x0)))
        })
        .collect()
}

/// What the analysis of one controller from one feasible initial condition found
/// (what its simulation is compared with).
#[derive(Debug, Clone)]
pub struct Point {
    /// The initial condition.
    pub x0: State,
    /// The design for a run from x0.
    pub design: Design,
    /// Its certificate.
    pub cert: Certificate,
    /// s(0) (|xi0| for the first-order law).
    pub s0: f64,
    /// The disturbance bound of the outer law from x0.
    pub dbar_out: f64,
    /// Its name.
    pub dbar_out_name: &'static str,
}

/// The conditions of one controller and its analysis per feasible initial condition.
#[derive(Debug, Clone)]
pub struct ControllerAnalysis {
    /// Its conditions (those that do not depend on x0 first, then per x0).
    pub conditions: Vec<Condition>,
    /// Per feasible initial condition.
    pub points: Vec<Point>,
    /// The disturbance bound of the inner law.
    pub dbar_in: f64,
    /// The deployed loop's part (model mismatch, sampling), when the loop is not the
    /// ideal one.
    pub deployed: Option<super::deployed::DeployedFacts>,
}

/// The conditions of controller `def` of `scn` (every condition but `initial_feasible`),
/// without simulating.
pub fn conditions(scn: &Scenario, def: &ControllerDef) -> Result<Vec<Condition>, AnalysisError> {
    Ok(analyse(scn, def, true)?.conditions)
}

/// [`conditions`] with the static certificates only (no interval tube: P and U as the
/// box bounds give them), for filters that evaluate many candidates (tune).
pub fn static_conditions(
    scn: &Scenario,
    def: &ControllerDef,
) -> Result<Vec<Condition>, AnalysisError> {
    Ok(analyse(scn, def, false)?.conditions)
}

/// The conditions of controller `def` of `scn` and what they are built from.
pub fn analyse_controller(
    scn: &Scenario,
    def: &ControllerDef,
) -> Result<ControllerAnalysis, AnalysisError> {
    analyse(scn, def, true)
}

/// [`analyse_controller`], with the tube or with the static certificates only.
fn analyse(
    scn: &Scenario,
    def: &ControllerDef,
    tube: bool,
) -> Result<ControllerAnalysis, AnalysisError> {
    if super::deployed::is_ideal(scn) {
        return analyse_on(scn, def, tube);
    }
    // The deployed loop: every condition on the effective scenario (d_eff, the model),
    // plus the sample-period condition.
    let (eff, mismatch) = super::deployed::effective(scn, def)?;
    let mut a = analyse_on(&eff, def, tube)?;
    let mut facts = super::deployed::DeployedFacts {
        controller: def.key.clone(),
        bound_used: if mismatch.is_some() { "d_eff" } else { "d_max" },
        mismatch,
        sampling: None,
        sampling_not_covered: None,
        not_covered: super::deployed::not_covered(scn),
    };
    if let Some((cond, sf, why)) = super::deployed::sampling_condition(&eff, def)? {
        facts.sampling = Some(sf);
        facts.sampling_not_covered = why;
        if let Some(c) = cond {
            a.conditions.push(c.on(Some(def.key.as_str()), None));
        }
    }
    a.deployed = Some(facts);
    Ok(a)
}

/// [`analyse`] on a scenario whose `d_bound` and `model_plant` are the analysis's.
fn analyse_on(
    scn: &Scenario,
    def: &ControllerDef,
    tube: bool,
) -> Result<ControllerAnalysis, AnalysisError> {
    let feasible = feasible_initial(scn);
    let probe_x0 = feasible
        .first()
        .or(scn.initial.first())
        .copied()
        .ok_or(AnalysisError::NoInitialCondition)?;
    let d = Design::new(scn, def, probe_x0)?;
    let key = Some(def.key.as_str());
    let dbar_in = dbar_in(scn, d.cfg().eps);
    let mut conditions = Vec::new();
    if scn.order() == Order::Second {
        conditions.extend(gain_conditions_second(scn, &d));
    }
    conditions.extend(tube_conditions(scn, &d, dbar_in));
    if d.kind == LawKind::PpfAsWritten {
        conditions.push(surface_invariance(scn, &d));
    }
    for c in &mut conditions {
        c.controller = key.map(str::to_string);
    }
    let mut points = Vec::new();
    for x0 in feasible {
        let d = Design::new(scn, def, x0)?;
        let (p, conds) = point(scn, d, x0, tube);
        let xv = Some(x0_vec(scn, &x0));
        conditions.extend(conds.into_iter().map(|c| c.on(key, xv.clone())));
        points.push(p);
    }
    Ok(ControllerAnalysis {
        conditions,
        points,
        dbar_in,
        deployed: None,
    })
}

/// `k0_outer` and `outer_boundary_layer` of a second-order law (x0-independent).
fn gain_conditions_second(scn: &Scenario, d: &Design) -> Vec<Condition> {
    let cfg = d.cfg();
    let mut v = vec![Condition::new(
        Id::K0Outer,
        "eq:k0_outer_guideline (second-order case), thm:second_order",
        ("k0", cfg.k0),
        Relation::Gt,
        (d_name(scn), scn.d_bound()),
        Facts::None,
    )];
    if d.sign != SignFn::Hard {
        v.push(Condition::new(
            Id::OuterBoundaryLayer,
            "eq:Vdot_s second order with the sign's boundary layer",
            ("G_out(eps) sigma(eps)", d.h_out(cfg.eps)),
            Relation::Gt,
            (d_name(scn), scn.d_bound()),
            Facts::OuterLayer {
                sign: d.sign,
                sigma_eps: d.sigma(cfg.eps),
                g_out_eps: d.gain.outer(cfg.eps),
            },
        ));
    }
    v
}

/// `inner_tube`, `residual_in_tube` and `t_in_within_horizon`.
fn tube_conditions(scn: &Scenario, d: &Design, dbar_in: f64) -> Vec<Condition> {
    let cfg = *d.cfg();
    let eps = cfg.eps;
    let dbar_name = dbar_in_name(scn);
    let inner_eq = match cfg.inner {
        InnerLaw::MixedPower { .. } => "eq:inner_tube_guideline, eq:ab_feas_guideline",
        InnerLaw::Gaussian { .. } => "eq:inner_tube_guideline, eq:Gin_gauss",
    };
    let lhs_name = if d.sign == SignFn::Hard {
        "G_in(eps)"
    } else {
        "G_in(eps) sigma(eps)"
    };
    let inner_tube = Condition::new(
        Id::InnerTube,
        inner_eq,
        (lhs_name, d.h_in(eps)),
        Relation::Gt,
        (dbar_name, dbar_in),
        Facts::InnerTube {
            inner: cfg.inner,
            eps,
            gamma: cfg.gamma,
            g_in_eps: d.gain.inner(eps),
            dbar: dbar_in,
            sign: d.sign,
            sigma_eps: d.sigma(eps),
        },
    );
    let r = d.residual(dbar_in);
    let residual = Condition::new(
        Id::ResidualInTube,
        "eq:residual_general",
        ("r", r.unwrap_or(f64::INFINITY)),
        Relation::Le,
        ("eps", eps),
        Facts::Residual {
            sign: d.sign,
            inner: cfg.inner,
            r,
            eps,
            dbar: dbar_in,
            dbar_name,
        },
    );
    let (t_in, t_in_name, t_in_eq) = match cfg.inner {
        InnerLaw::MixedPower { a, b, alpha } => (
            theory::t_in_mixed(a, b, cfg.gamma, alpha),
            "T_in = 1/(a(1-gamma)) + 1/(b(alpha-1))",
            "eq:Tin-mixedpower, docs/paper-notes.md#claim-4",
        ),
        InnerLaw::Gaussian { lambda } => (
            theory::t_in_gauss(eps, lambda, dbar_in),
            "T_in = eps/(Lambda sqrt(pi/2) - dbar)",
            "Gaussian corollary with eps, docs/paper-notes.md#claim-4",
        ),
    };
    let horizon = Condition::new(
        Id::TInWithinHorizon,
        t_in_eq,
        (t_in_name, t_in.unwrap_or(f64::INFINITY)),
        Relation::Le,
        ("T (horizon)", scn.sim.t_end),
        Facts::TIn { inner: cfg.inner },
    );
    vec![inner_tube, residual, horizon]
}

/// `surface_invariance` (as-written law).
fn surface_invariance(scn: &Scenario, d: &Design) -> Condition {
    Condition::new(
        Id::SurfaceInvariance,
        "eq:s_def sos, docs/paper-notes.md#claim-6",
        ("c", d.c),
        Relation::Ge,
        (
            "sup(-rho') = lambda (rho0 - rho_inf)",
            scn.ppf.sup_neg_rho_dot(),
        ),
        Facts::None,
    )
}

/// s(0) of design `d` from x0 (|xi0| for the first-order law).
fn s0_of(scn: &Scenario, d: &Design, x0: &State) -> f64 {
    let rho0 = scn.ppf.rho0();
    match d.kind {
        LawKind::FirstOrderPpf => abs_xi0(scn, x0),
        LawKind::PpfAsWritten => x0[1] + d.c * x0[0] / rho0,
        LawKind::PpfBarrier => x0[1] + d.c * xi_from_x(x0[0], rho0).unwrap_or(0.0),
        LawKind::NonPpf => x0[1] + d.c * x0[0],
    }
}

/// The conditions of design `d` that depend on x0 (`k0_outer` and
/// `outer_boundary_layer` of the first-order law, `envelope_certificate`,
/// `u_bound_within_limit`) and its certificate.
fn point(scn: &Scenario, d: Design, x0: State, tube: bool) -> (Point, Vec<Condition>) {
    let cfg = *d.cfg();
    let eps = cfg.eps;
    let (dbar_out, dbar_out_name) = dbar_out(scn, &x0, eps);
    let mut v = Vec::new();
    if scn.order() == Order::First {
        v.push(Condition::new(
            Id::K0Outer,
            "eq:k0_outer_guideline, eq: dbar zero",
            ("k0", cfg.k0),
            Relation::Gt,
            (dbar_out_name, dbar_out),
            Facts::K0First {
                xi0: abs_xi0(scn, &x0),
                eps,
            },
        ));
        if d.sign != SignFn::Hard {
            v.push(Condition::new(
                Id::OuterBoundaryLayer,
                "eq:Vdot_out_start fos with the sign's boundary layer",
                ("G_out(eps) sigma(eps)", d.h_out(eps)),
                Relation::Gt,
                (dbar_out_name, dbar_out),
                Facts::SignLayer {
                    sign: d.sign,
                    sigma_eps: d.sigma(eps),
                },
            ));
        }
    }
    let cert = if tube {
        certificate_with_tube(scn, &d, x0)
    } else {
        certificate(scn, &d, x0)
    };
    let s0 = s0_of(scn, &d, &x0);
    if d.kind != LawKind::NonPpf {
        v.push(envelope(&d, &cert, s0, (dbar_out, dbar_out_name), scn));
        if let Some(u_max) = d.u_max {
            v.push(actuator_limit(scn, &d, &cert, x0, u_max, tube));
        }
    }
    let p = Point {
        x0,
        design: d,
        cert,
        s0,
        dbar_out,
        dbar_out_name,
    };
    (p, v)
}

/// The actuator limit's condition: `u_bound_within_limit` (U <= u_max: saturation never
/// acts), or, when U > u_max and the saturated loop's certificate holds from x0,
/// `saturated_envelope` (docs/certificates.md, section 3b).
fn actuator_limit(
    scn: &Scenario,
    d: &Design,
    cert: &Certificate,
    x0: State,
    u_max: f64,
    tube: bool,
) -> Condition {
    let x = [x0[0], x0[1]];
    let sat = (tube && cert.peak < 1.0 && cert.u_bound > u_max)
        .then(|| super::saturated_set(scn, d, x, u_max))
        .flatten();
    if let Some(set) = sat.filter(|s| s.at_point.certified()) {
        let peak_on_set = set.radius.map_or(set.at_point.peak, |r| {
            super::saturated_bound(scn, d, (x[0] - r, x[0] + r), (x[1] - r, x[1] + r), u_max)
                .map_or(f64::INFINITY, |b| b.peak)
        });
        return Condition::new(
            Id::SaturatedEnvelope,
            "docs/certificates.md, section 3b (the saturated loop)",
            (
                "P_sat (bound on |e1|/rho under |u| <= u_max)",
                set.at_point.peak,
            ),
            Relation::Lt,
            ("envelope", 1.0),
            Facts::Saturated {
                u_bound: cert.u_bound,
                radius: set.radius,
                peak_on_set,
                x0: x,
            },
        );
    }
    Condition::new(
        Id::UBoundWithinLimit,
        "derived in the ppsmc_engine::analysis docs (actuator limit)",
        ("U (bound on |u|)", cert.u_bound),
        Relation::Le,
        ("u_max", u_max),
        Facts::UBound {
            kind: d.kind,
            certified: cert.peak < 1.0,
            sampled: cert.u_sampled,
            u_box: cert.u_box,
            u_lower: cert.u_lower,
            radius: cert.radius,
            x0: x,
            saturated_peak: sat.map(|s| s.at_point.peak),
        },
    )
}

/// `envelope_certificate`.
fn envelope(
    d: &Design,
    cert: &Certificate,
    s0: f64,
    dbar_out: (f64, &'static str),
    scn: &Scenario,
) -> Condition {
    let eq = match d.kind {
        LawKind::FirstOrderPpf => "thm:first_order (1); derived in the ppsmc_engine::analysis docs",
        LawKind::PpfAsWritten => {
            "eq:s_def sos; derived in the ppsmc_engine::analysis docs (p' = (s - (c + rho') p)/rho)"
        }
        _ => "docs/paper-notes.md#barrier-surface; derived in the ppsmc_engine::analysis docs",
    };
    Condition::new(
        Id::EnvelopeCertificate,
        eq,
        ("P (bound on sup |e1|/rho)", cert.peak),
        Relation::Lt,
        ("envelope", 1.0),
        Facts::Envelope {
            kind: d.kind,
            cert: *cert,
            s0,
            h_out_eps: d.h_out(d.cfg().eps),
            dbar_out: dbar_out.0,
            dbar_out_name: dbar_out.1,
            c_margin: d.c - scn.ppf.sup_neg_rho_dot(),
        },
    )
}
