//! The explanations of a report for humans, made from the analysis's typed facts: what
//! each condition is and where its numbers come from, each bound's premises and what
//! its simulated value is.

use super::num;
use ppsmc_core::prelude::*;
use ppsmc_engine::analysis::{self, BoundFacts, BoundId, ConditionId, Facts, Premise};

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
pub(super) fn condition_detail(c: &analysis::Condition) -> String {
    match (c.id, c.facts) {
        (ConditionId::InitialFeasible, Facts::Initial { e1, rho0, xi0 }) => {
            let a = e1.abs();
            if a < rho0 {
                format!("inside the envelope: xi0 = erfinv({e1}/{rho0}) = {}", num(xi0))
            } else {
                format!(
                    "|e1(0)| >= rho(0): xi0 = erfinv(e1(0)/rho0) is {} (docs/paper-notes.md#claim-1); this initial condition is not simulated and no gain can satisfy the guidelines for it",
                    if a == rho0 { "infinite" } else { "undefined" }
                )
            }
        }
        (ConditionId::K0Outer, Facts::K0First { xi0, eps }) => format!(
            "xi0 = |erfinv(x0/rho0)| = {}; dbar_xi = sqrt(pi)/2 e^(xi^2) d_max / rho_inf at xi = max(xi0, eps) = {}",
            num(Some(xi0)),
            num(Some(xi0.max(eps)))
        ),
        (ConditionId::K0Outer, _) if c.rhs.name == "d_eff" => "second order: s' = -G_hyb(s) sgn(s) + d + (f - f_hat) + (g - g_hat) u is perturbed by d and the model mismatch, so the outer law needs k0 > d_eff (d_max plus the mismatch's sup over the certified set; see Deployed loop below)".into(),
        (_, Facts::Sampling { g_max, d_eff, lambda, eps }) => format!(
            "the sampled s must not jump across the tube |s| <= eps in one period: ts (G_max + d_eff) + Lambda ts^2/2 < 2 eps with G_max = {}, d_eff = {}, Lambda = {} (the drift's Lipschitz constant in time on the certified box, term by term), eps = {}; assumes exact sampling without delay and an unsaturated command at the samples",
            num(Some(g_max)),
            num(Some(d_eff)),
            num(Some(lambda)),
            num(Some(eps))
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
        (_, Facts::TIn { inner: InnerLaw::MixedPower { .. } }) => "the inner-tube settling bound of Theorem 1 must fall within the horizon for the theorem to say anything about the run; it is a fixed-time estimate that ignores the disturbance (docs/paper-notes.md#claim-4)".into(),
        (_, Facts::TIn { inner: InnerLaw::Gaussian { .. } }) => "the Gaussian corollary's settling bound (with the tube width eps; the paper prints eps0, docs/paper-notes.md#claim-4) must fall within the horizon; none exists unless Lambda sqrt(pi/2) > dbar".into(),
        (ConditionId::SurfaceInvariance, _) => "Psi(xi) = e1/rho, so s = e2 + (c/rho) e1 is a linear time-varying surface; on s = 0, d/dt(e1/rho) = -(c + rho')(e1/rho)/rho grows while c < -rho'(t)".into(),
        (_, Facts::Envelope { .. }) => envelope_detail(&c.facts),
        (_, Facts::UBound { kind, certified, sampled, u_lower, saturated_peak, .. }) => {
            let tube = u_lower.is_some();
            u_bound_detail(kind, certified, (sampled, tube), c.holds)
                + &tube_detail(&c.facts, c.holds)
                + &saturated_tried(saturated_peak)
        }
        (_, Facts::Saturated { u_bound, radius, peak_on_set, x0 }) => {
            saturated_detail(u_bound, radius, peak_on_set, x0)
        }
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
    let tube = if cert.u_lower.is_some() {
        "; P is the smaller of that and the interval tube's bound on |e1|/rho from x0 (docs/certificates.md)"
    } else {
        ""
    };
    format!(
        "{detail}{rounding}{tube}. Assumes the unsaturated law in continuous time (see u_bound_within_limit)."
    )
}

/// `saturated_envelope`: what the saturated loop's certificate states.
fn saturated_detail(u_bound: f64, radius: Option<f64>, peak_on_set: f64, x0: [f64; 2]) -> String {
    let set = match radius {
        Some(r) => format!(
            "Envelope certified for x0 in X = [{}, {}] x [{}, {}] (r = {}) under |u| <= u_max, with |e1|/rho <= {} on X",
            num(Some(x0[0] - r)),
            num(Some(x0[0] + r)),
            num(Some(x0[1] - r)),
            num(Some(x0[1] + r)),
            num(Some(r)),
            num(Some(peak_on_set)),
        ),
        None => "Envelope certified from x0 itself under |u| <= u_max (no box around it)".into(),
    };
    format!(
        "the unsaturated command could reach U = {} > u_max on the tube, so saturation may act. Under the limit, s' = clamp(-phi(s), -u_max - u_eq, u_max - u_eq) + d with u_eq the equivalent command; the tube of every trajectory from x0 under |d| <= d_max is built slab by slab with interval bounds on u_eq, and P_sat bounds |e1|/rho on it (docs/certificates.md, section 3b). {set}. Assumes the loop in continuous time; the discretisation is verified by simulation only.",
        num(Some(u_bound)),
    )
}

/// The note on the saturated loop's certificate when it was tried and failed.
fn saturated_tried(peak: Option<f64>) -> String {
    match peak {
        None => String::new(),
        Some(p) if p.is_finite() => format!(
            " The saturated loop's certificate (docs/certificates.md, section 3b) was tried as well: its bound P_sat = {} is not < 1.",
            num(Some(p))
        ),
        Some(_) => " The saturated loop's certificate (docs/certificates.md, section 3b) was tried as well: its tube from x0 is not bounded (the equivalent command alone exceeds u_max where the tube reaches the sliding surface), so nothing is certified under saturation.".into(),
    }
}

/// The tube's part of `u_bound_within_limit`: the box bound it replaces, the sampled
/// lower bound, and the certified set.
fn tube_detail(facts: &Facts, holds: bool) -> String {
    let Facts::UBound {
        u_box,
        u_lower: Some(lower),
        radius,
        x0,
        ..
    } = *facts
    else {
        return String::new();
    };
    let set = match radius {
        Some(r) if holds => format!(
            " Envelope certified for x0 in X = [{}, {}] x [{}, {}] (|e1(0) - {}| <= r, |e2(0) - {}| <= r, r = {}) under |u| <= u_max: from X the command never reaches u_max, so saturation never acts and the unsaturated certificate applies.",
            num(Some(x0[0] - r)),
            num(Some(x0[0] + r)),
            num(Some(x0[1] - r)),
            num(Some(x0[1] + r)),
            num(Some(x0[0])),
            num(Some(x0[1])),
            num(Some(r)),
        ),
        _ => " No set of initial conditions around x0 is certified under the actuator limit: the tube from x0 alone already asks for more than u_max.".into(),
    };
    format!(
        " U is the interval branch-and-bound bound over the tube of every trajectory from x0 under |d| <= d_max (docs/certificates.md), within {} % of the largest sampled |u| on the tube, {}; the box bound was {}.{set}",
        num(Some(analysis::REL_TOL * 100.0)),
        num(Some(lower)),
        num(Some(u_box)),
    )
}

/// `sampled_tube`: whether f and g were sampled, and whether U comes from the tube.
fn u_bound_detail(
    kind: LawKind,
    certified: bool,
    sampled_tube: (bool, bool),
    holds: bool,
) -> String {
    let (sampled, tube) = sampled_tube;
    if !certified {
        return "no certified state bound, so no bound on the command; saturation may be active and the envelope is verified by simulation only".into();
    }
    format!(
        "the largest |u| the law can ask for on the certified set (|e1| <= rho P, |e2| <= {}, |s| <= S){}{}. {}",
        match kind {
            LawKind::PpfBarrier => "S + c Xi",
            LawKind::PpfAsWritten => "S + c P",
            _ => "-",
        },
        if tube {
            ""
        } else {
            ", a conservative box bound"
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
pub(super) fn premise_text(p: &Premise) -> String {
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
pub(super) fn premises_text(b: &analysis::Bound) -> String {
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
pub(super) fn bound_detail(b: &analysis::Bound) -> String {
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
                "docs/paper-notes.md#claim-4: a fixed-time estimate that ignores the disturbance ({}).",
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
            "docs/paper-notes.md#claim-4: eps0/(Lambda sqrt(pi/2) - dbar) uses eps0 where the tube width eps belongs.".into(),
        ),
        BoundId::TInGauss => (
            what_in,
            "eps/(Lambda sqrt(pi/2) - dbar): the corollary with the tube width eps (docs/paper-notes.md#claim-4); it uses G_in(0), not min G_in = G_in(eps), and reaching 0 needs the hard sign.".into(),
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
