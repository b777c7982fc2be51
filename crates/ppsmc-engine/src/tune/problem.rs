//! The tuning problem apart from the search: the parameterisation of each law on a unit
//! cube (candidate -> controller), the theory's conditions a candidate must meet (from
//! [`crate::analysis`]) and its nominal simulations.

use super::Objective;
use crate::analysis::{self, ConditionId};
use crate::scenario::{ControllerDef, ControllerSpec, GainSpec, K0Spec, Scenario};
use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::*;

/// Why a candidate was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reject {
    /// A condition of the theory that tune enforces fails.
    Conditions,
    /// A nominal run leaves the envelope, breaks the peak limit or the actuator limit.
    Simulation,
}

/// The search space of one scenario: the tuning problem without its search strategy.
#[derive(Clone)]
pub struct Space<'a> {
    /// The scenario.
    pub scn: &'a Scenario,
    /// The template controller (its sign, gamma, eps0 and inner-law kind are kept).
    pub tmpl: ControllerSpec,
    /// The feasible initial conditions.
    pub x0s: Vec<State>,
    /// The actuator limit of the candidates.
    pub u_max: Option<f64>,
    /// The template's sign function.
    pub sign: SignFn<f64>,
    /// What is minimised.
    pub objective: Objective,
    /// Feasible candidates have J_peak <= this in every nominal run.
    pub peak_limit: f64,
    /// Accept nominal runs whose command saturates.
    pub allow_saturation: bool,
    /// Search this law only (default: every law of the plant's order).
    pub only_law: Option<LawKind>,
}

fn lerp_log(lo: f64, hi: f64, u: f64) -> f64 {
    lo * (hi / lo).powf(u.clamp(0.0, 1.0))
}

/// v rounded to 5 significant digits (so that tuned files read well; every evaluation
/// uses the rounded values).
fn round5(v: f64) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let e = v.abs().log10().floor() as i32;
    let scale = 10f64.powi(4 - e);
    let r = (v * scale).round() / scale;
    if r.is_finite() { r } else { v }
}

fn get(x: &[f64], i: usize) -> f64 {
    x.get(i).copied().unwrap_or(0.5).clamp(0.0, 1.0)
}

/// A feasible candidate's nominal result.
#[derive(Debug, Clone)]
pub struct Eval {
    /// The objective, summed over the initial conditions.
    pub obj: f64,
    /// The nominal metrics, one per feasible initial condition.
    pub metrics: Vec<Metrics>,
}

/// Whether `tune` enforces condition `id` (with `mixed`: the inner law is mixed power,
/// whose settling bound must fall within the horizon). `u_bound_within_limit` is left
/// to the simulations: the command bound is conservative.
pub fn enforced(id: ConditionId, mixed: bool) -> bool {
    match id {
        ConditionId::K0Outer
        | ConditionId::OuterBoundaryLayer
        | ConditionId::InnerTube
        | ConditionId::ResidualInTube
        | ConditionId::SurfaceInvariance
        | ConditionId::EnvelopeCertificate => true,
        ConditionId::TInWithinHorizon => mixed,
        ConditionId::SamplePeriodTube => true,
        ConditionId::InitialFeasible
        | ConditionId::UBoundWithinLimit
        | ConditionId::SaturatedEnvelope => false,
    }
}

impl Space<'_> {
    fn first_order(&self) -> bool {
        self.scn.order() == Order::First
    }
    fn mixed(&self) -> bool {
        matches!(self.tmpl.gain.inner, InnerLaw::MixedPower { .. })
    }
    /// The laws searched: `first_order_ppf`, or `ppf_barrier` and `ppf_as_written`.
    pub fn laws(&self) -> Vec<LawKind> {
        if let Some(l) = self.only_law {
            vec![l]
        } else if self.first_order() {
            vec![LawKind::FirstOrderPpf]
        } else {
            vec![LawKind::PpfBarrier, LawKind::PpfAsWritten]
        }
    }
    /// The dimension of law `law`'s unit cube.
    pub fn dims(&self, law: LawKind) -> usize {
        let base = 4 + usize::from(self.mixed());
        if law == LawKind::FirstOrderPpf {
            base
        } else {
            base + 1
        }
    }
    /// The disturbance bound the outer law must beat (first order: the worst
    /// dbar_xi(max(xi0, eps)) over the initial conditions).
    fn dbar_out(&self, eps: f64) -> f64 {
        self.x0s
            .iter()
            .map(|x| analysis::dbar_out(self.scn, x, eps).0)
            .fold(0.0, f64::max)
    }

    /// The controller at point x of the unit cube.
    pub fn spec(&self, law: LawKind, x: &[f64]) -> ControllerSpec {
        let g = &self.tmpl.gain;
        let r_sup = self.scn.ppf.sup_neg_rho_dot();
        let mut i = 0;
        let mut next = || {
            let v = get(x, i);
            i += 1;
            v
        };
        let c = match law {
            LawKind::PpfBarrier => Some(round5(lerp_log(0.5, 30.0, next()))),
            LawKind::PpfAsWritten | LawKind::NonPpf => {
                Some(round5(lerp_log(r_sup, 10.0 * r_sup, next())).max(r_sup))
            }
            LawKind::FirstOrderPpf => None,
        };
        let k1 = round5(20.0 * next().powi(2));
        let eps = round5(lerp_log(g.eps0 / 100.0, g.eps0, next())).min(g.eps0);
        let sig = analysis::sigma(self.sign, eps);
        let dbar_out = self.dbar_out(eps);
        let k0_min = analysis::least_k0(dbar_out, sig, k1, (g.gamma, g.eps0, eps)).max(0.01);
        let k0 = round5(k0_min * (1.0 + lerp_log(0.01, 50.0, next())));
        let dbar_in = analysis::dbar_in(self.scn, eps);
        let m_in = 1.0 + lerp_log(0.01, 50.0, next());
        let inner = match g.inner {
            InnerLaw::Gaussian { .. } => {
                let base = analysis::least_gaussian_lambda(dbar_in, eps, sig);
                InnerLaw::Gaussian {
                    lambda: round5(base.max(0.01) * m_in),
                }
            }
            InnerLaw::MixedPower { alpha, .. } => {
                let total = analysis::least_mixed_inner(dbar_in, sig).max(0.01) * m_in;
                let w = 0.02 + 0.96 * next();
                InnerLaw::MixedPower {
                    a: round5(w * total / eps.powf(g.gamma)),
                    b: round5((1.0 - w) * total / eps.powf(alpha)),
                    alpha,
                }
            }
        };
        ControllerSpec {
            law,
            label: Some(match law {
                LawKind::PpfBarrier => "PPF-aware (barrier, tuned)".into(),
                LawKind::PpfAsWritten => "PPF-aware (as written, tuned)".into(),
                LawKind::FirstOrderPpf => "PPF-aware (first order, tuned)".into(),
                LawKind::NonPpf => "non-PPF (tuned)".into(),
            }),
            c,
            gain: GainSpec {
                k0: K0Spec::Value(k0),
                k1,
                gamma: g.gamma,
                eps0: g.eps0,
                eps,
                inner,
            },
            sign: self.tmpl.sign,
            u_max: self.u_max,
        }
    }

    /// Whether the conditions tune enforces ([`enforced`]) hold for `spec`: the
    /// analysis's conditions, without simulating.
    pub fn conditions_hold(&self, spec: &ControllerSpec) -> bool {
        let def = ControllerDef {
            key: "candidate".into(),
            label: String::new(),
            spec: spec.clone(),
        };
        let mixed = self.mixed();
        analysis::static_conditions(self.scn, &def)
            .is_ok_and(|cs| cs.iter().filter(|c| enforced(c.id, mixed)).all(|c| c.holds))
    }

    /// Simulates `spec` from every feasible initial condition; `None` when infeasible.
    pub fn simulate(&self, spec: &ControllerSpec) -> Option<Eval> {
        let mut obj = 0.0;
        let mut metrics = Vec::with_capacity(self.x0s.len());
        for x0 in &self.x0s {
            let law = self.scn.law(spec, *x0).ok()?;
            let mut acc = MetricsAcc::new(spec.gain.eps);
            let stop = self
                .scn
                .simulate(&law, &self.scn.disturbance, *x0, &mut acc);
            let m = acc.finish();
            let u_ok = self.u_max.is_none_or(|u| m.peak_u <= u * (1.0 + 1e-12))
                && (self.allow_saturation || m.saturated_fraction == 0.0);
            if !stop.completed() || m.j_viol > 0.0 || m.j_peak > self.peak_limit || !u_ok {
                return None;
            }
            obj += self.objective.of(&m);
            metrics.push(m);
        }
        obj.is_finite().then_some(Eval { obj, metrics })
    }

    /// The feasible candidate at point x of law `law`'s cube, or `None`.
    pub fn eval(&self, law: LawKind, x: &[f64]) -> Option<Eval> {
        self.eval_why(law, x).ok()
    }

    /// The candidate at point x of law `law`'s cube, or why it was rejected.
    pub fn eval_why(&self, law: LawKind, x: &[f64]) -> Result<Eval, Reject> {
        let spec = self.spec(law, x);
        if !self.conditions_hold(&spec) {
            return Err(Reject::Conditions);
        }
        self.simulate(&spec).ok_or(Reject::Simulation)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::Design;
    use rand::{Rng, SeedableRng};

    /// The filter tune had before it asked the analysis: the conditions re-implemented.
    fn old_conditions_hold(sp: &Space<'_>, spec: &ControllerSpec) -> bool {
        let scn = sp.scn;
        let x0 = sp.x0s[0];
        let def = ControllerDef {
            key: "candidate".into(),
            label: String::new(),
            spec: spec.clone(),
        };
        let Ok(d) = Design::new(scn, &def, x0) else {
            return false;
        };
        let cfg = *d.gain.config();
        let eps = cfg.eps;
        let first = scn.order() == Order::First;
        let rho_inf = scn.ppf.rho_inf();
        let dbar_in = if first {
            dbar_xi(eps, scn.d_max, rho_inf)
        } else {
            scn.d_max
        };
        let dbar_out = if first {
            sp.x0s
                .iter()
                .map(|x| {
                    let xi0 = xi_from_x(x[0], scn.ppf.rho0()).map_or(0.0, f64::abs);
                    dbar_xi(xi0.max(eps), scn.d_max, rho_inf)
                })
                .fold(0.0, f64::max)
        } else {
            scn.d_max
        };
        let mut ok = cfg.k0 > dbar_out && d.h_out(eps) > dbar_out && d.h_in(eps) > dbar_in;
        ok &= d.residual(dbar_in).is_some_and(|r| r <= eps);
        if spec.law == LawKind::PpfAsWritten {
            ok &= spec.c.unwrap_or(0.0) >= scn.ppf.sup_neg_rho_dot();
        }
        if let InnerLaw::MixedPower { a, b, alpha } = cfg.inner {
            ok &= ppsmc_core::theory::t_in_mixed(a, b, cfg.gamma, alpha)
                .is_some_and(|t| t <= scn.sim.t_end);
        }
        ok && sp.x0s.iter().all(|x0| {
            Design::new(scn, &def, *x0)
                .is_ok_and(|d| analysis::certificate(scn, &d, *x0).peak < 1.0)
        })
    }

    fn space(scn: &Scenario) -> Space<'_> {
        let tmpl = super::super::template(scn).unwrap();
        let x0s = analysis::feasible_initial(scn);
        let sign = Design::new(scn, tmpl, x0s[0]).unwrap().sign;
        Space {
            scn,
            tmpl: tmpl.spec.clone(),
            x0s,
            u_max: tmpl.spec.u_max,
            sign,
            objective: Objective::Iae,
            peak_limit: 1.0,
            allow_saturation: false,
            only_law: None,
        }
    }

    /// The analysis's conditions accept exactly the candidates the re-implemented ones
    /// accepted: first and second order, hard and smoothed sign, Gaussian and mixed
    /// power.
    #[test]
    fn the_analysis_filter_is_the_old_filter() {
        let second = crate::scenario::read_text("paper-second-order").unwrap();
        let hard_mixed = second.replace(
            "sign = { kind = \"smooth\", delta = 0.01 }",
            "sign = { kind = \"hard\" }",
        );
        let hard_mixed = hard_mixed.replace(
            "inner = { kind = \"gaussian\", lambda = 0.9 }",
            "inner = { kind = \"mixed_power\", a = 0.5, b = 0.5, alpha = 1.5 }",
        );
        assert_ne!(hard_mixed, second);
        let scenarios = [
            crate::scenario::load("paper-first-order").unwrap(),
            Scenario::from_text(&second, "second").unwrap(),
            Scenario::from_text(&hard_mixed, "hard-mixed").unwrap(),
        ];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for scn in &scenarios {
            let sp = space(scn);
            let (mut held, mut failed) = (0, 0);
            for law in sp.laws() {
                for _ in 0..150 {
                    let x: Vec<f64> = (0..sp.dims(law)).map(|_| rng.random::<f64>()).collect();
                    let spec = sp.spec(law, &x);
                    // Also the point with its gains scaled (0.3 to 1.3), so that every
                    // condition fails somewhere.
                    let mut weak = spec.clone();
                    let f = 0.3 + rng.random::<f64>();
                    if let K0Spec::Value(k0) = weak.gain.k0 {
                        weak.gain.k0 = K0Spec::Value(k0 * f);
                    }
                    weak.gain.inner = match weak.gain.inner {
                        InnerLaw::Gaussian { lambda } => InnerLaw::Gaussian { lambda: lambda * f },
                        InnerLaw::MixedPower { a, b, alpha } => InnerLaw::MixedPower {
                            a: a * f,
                            b: b * f,
                            alpha,
                        },
                    };
                    for spec in [spec, weak] {
                        let new = sp.conditions_hold(&spec);
                        let old = old_conditions_hold(&sp, &spec);
                        assert_eq!(new, old, "{}: {spec:?}", scn.name);
                        if new {
                            held += 1;
                        } else {
                            failed += 1;
                        }
                    }
                }
            }
            assert!(
                held > 0 && failed > 0,
                "{}: {held} held, {failed} failed",
                scn.name
            );
        }
    }
}
