//! The simulate-and-probe step and the bounds compared with it: the times T_A, T_B,
//! T_out, T_in and T_tot, and the certificates' S, Xi, P and U.

use super::conditions::Point;
use super::types::{
    Bound, BoundFacts, BoundId, BoundStatus, Premise, RunPremises, RunSummary, fin,
};
use super::{AnalysisError, x0_vec};
use crate::scenario::{ControllerDef, Scenario};
use ppsmc_core::prelude::*;
use ppsmc_core::theory;
use ppsmc_sim::prelude::*;

/// What `check` compares with the bounds, recorded beside the Table I metrics as the
/// pair `(MetricsAcc, Probe)`, so the metrics see the exit sample and the stop.
#[derive(Debug, Clone, Default)]
pub struct Probe {
    eps0: f64,
    eps: f64,
    r_target: f64,
    /// First grid time with |s| <= eps0.
    pub t_eps0: Option<f64>,
    /// First grid time with |s| <= eps.
    pub t_eps: Option<f64>,
    /// First grid time after `t_eps` with |s| <= the residual target.
    pub t_res: Option<f64>,
    /// max |s|.
    pub max_s: f64,
    /// max |xi| when the law computes it.
    pub max_xi: Option<f64>,
    /// max |u| asked for.
    pub peak_u_unsat: f64,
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

/// One simulated run of a point: its metrics, probe and stop.
#[derive(Debug, Clone)]
pub struct ProbedRun {
    /// The Table I metrics.
    pub metrics: Metrics,
    /// What the bounds are compared with.
    pub probe: Probe,
    /// Why the run ended.
    pub stop: Stop,
    /// max |e1|/rho including the ratio at which a run that left the envelope stopped.
    pub j_peak: f64,
    /// The residual target of the inner-tube times.
    pub r_target: f64,
}

/// Simulates controller `def` from the point's x0 and probes the run.
pub fn simulate_point(
    scn: &Scenario,
    def: &ControllerDef,
    p: &Point,
    dbar_in: f64,
) -> Result<ProbedRun, AnalysisError> {
    let d = &p.design;
    let cfg = *d.cfg();
    let eps = cfg.eps;
    let r_in = d.residual(dbar_in).unwrap_or(eps).min(eps);
    let floor = scn.sim.dt * (d.h_sup(eps) + dbar_in);
    let r_target = r_in.max(floor);
    let mut rec = (
        MetricsAcc::new(eps),
        Probe {
            eps0: cfg.eps0,
            eps,
            r_target,
            ..Probe::default()
        },
    );
    let stop = scn
        .run_into(def, p.x0, &mut rec)
        .map_err(|source| AnalysisError::Simulation {
            key: def.key.clone(),
            source,
        })?;
    let (acc, probe) = rec;
    let metrics = acc.finish();
    let stop_ratio = match stop {
        Stop::EnvelopeLeft { ratio, .. } => ratio,
        _ => 0.0,
    };
    Ok(ProbedRun {
        j_peak: metrics.j_peak.max(stop_ratio),
        metrics,
        probe,
        stop,
        r_target,
    })
}

/// The summary of a probed run.
pub fn run_summary(scn: &Scenario, def: &ControllerDef, p: &Point, run: &ProbedRun) -> RunSummary {
    let m = &run.metrics;
    RunSummary {
        controller: def.key.clone(),
        x0: x0_vec(scn, &p.x0),
        stop: run.stop.describe(),
        completed: run.stop.completed(),
        j_peak: run.j_peak,
        j_viol: m.j_viol,
        iae: m.iae,
        j_u: m.j_u,
        peak_u: m.peak_u,
        peak_u_unsat: run.probe.peak_u_unsat,
        saturated_fraction: m.saturated_fraction,
        reaching_time: m.reaching_time,
        max_abs_s: run.probe.max_s,
        max_abs_xi: run.probe.max_xi,
    }
}

/// Builds the bounds of one run.
struct BoundMaker<'a> {
    facts: BoundFacts,
    controller: &'a str,
    x0: Vec<f64>,
    dt: f64,
    completed: bool,
}

impl BoundMaker<'_> {
    fn make(
        &self,
        id: BoundId,
        eq: &'static str,
        bound: Option<f64>,
        simulated: Option<f64>,
        exceeded: bool,
        not_met: Vec<Premise>,
    ) -> Bound {
        let status = BoundStatus::of(bound, exceeded, not_met.is_empty());
        Bound {
            id,
            bound,
            simulated: simulated.and_then(fin),
            status,
            exceeded,
            premises_not_met: not_met,
            equation: eq,
            controller: Some(self.controller.to_string()),
            x0: Some(self.x0.clone()),
            facts: self.facts,
        }
    }
    /// A time bound: exceeded by more than one step, or promised within the horizon in
    /// a completed run that never saw the event.
    fn time(&self, id: BoundId, eq: &'static str, raw: Option<f64>, sim: Option<f64>) -> Bound {
        let bound = raw.and_then(fin);
        let exceeded = match (bound, sim) {
            (Some(b), Some(s)) => s > b + self.dt * (1.0 + 1e-9),
            (Some(b), None) => b + self.dt < self.facts.t_end && self.completed,
            _ => false,
        };
        let p = self.facts.premises;
        let mut not_met = Vec::new();
        if !p.k0_ok {
            not_met.push(Premise::K0(p.dbar_name));
        }
        if p.sign != SignFn::Hard {
            not_met.push(Premise::HardSign);
        }
        if p.saturated_fraction > 0.0 {
            not_met.push(Premise::Unsaturated);
        }
        let mut b = self.make(id, eq, bound, sim, exceeded, not_met);
        b.facts.raw = raw;
        b
    }
    /// A certified sup: exceeded beyond a relative 1e-9.
    fn sup(&self, id: BoundId, bound: f64, sim: Option<f64>) -> Bound {
        let b = fin(bound);
        let exceeded = matches!((b, sim), (Some(b), Some(s)) if s > b * (1.0 + 1e-9) + 1e-12);
        let not_met = if self.facts.premises.saturated_fraction > 0.0 {
            vec![Premise::Unsaturated]
        } else {
            Vec::new()
        };
        self.make(
            id,
            "derived in the ppsmc_engine::analysis docs",
            b,
            sim,
            exceeded,
            not_met,
        )
    }
}

/// The bounds of one run of controller `def` from point `p` (`dbar_in`: the
/// disturbance bound of the inner law).
pub fn run_bounds(
    scn: &Scenario,
    def: &ControllerDef,
    p: &Point,
    run: &ProbedRun,
    dbar_in: f64,
) -> Vec<Bound> {
    let d = &p.design;
    let cfg = *d.cfg();
    let first_order = scn.order() == Order::First;
    let premises = RunPremises {
        dbar_name: p.dbar_out_name,
        k0_ok: cfg.k0 - p.dbar_out > 0.0,
        sign: d.sign,
        saturated_fraction: run.metrics.saturated_fraction,
        first_order,
    };
    let mk = BoundMaker {
        facts: BoundFacts {
            premises,
            kind: d.kind,
            w0: p.s0.abs(),
            r_target: run.r_target,
            t_end: scn.sim.t_end,
            raw: None,
        },
        controller: &def.key,
        x0: x0_vec(scn, &p.x0),
        dt: scn.sim.dt,
        completed: run.stop.completed(),
    };
    let mut v = time_bounds(&mk, p, run, dbar_in);
    sup_bounds(&mk, p, run, &mut v);
    v
}

/// T_A, T_B, T_out, T_in (mixed, or the Gaussian corollary as printed and with eps)
/// and T_tot.
fn time_bounds(mk: &BoundMaker<'_>, p: &Point, run: &ProbedRun, dbar_in: f64) -> Vec<Bound> {
    let first_order = mk.facts.premises.first_order;
    let cfg = *p.design.cfg();
    let eps = cfg.eps;
    let pr = &run.probe;
    let w0 = p.s0.abs();
    let eta0 = cfg.k0 - p.dbar_out;
    let ta = theory::t_a(w0, cfg.eps0, eta0, cfg.k1);
    let tb = theory::t_b(w0, cfg.k1, cfg.gamma, cfg.eps0, eps);
    let t_out = ta.zip(tb).map(|(a, b)| a + b);
    let mut v = vec![
        mk.time(BoundId::TA, "eq:TA", ta, pr.t_eps0),
        mk.time(
            BoundId::TB,
            "eq:TB",
            tb,
            pr.t_eps.zip(pr.t_eps0).map(|(b, a)| b - a),
        ),
        mk.time(BoundId::TOut, "eq:Tout_split", t_out, pr.t_eps),
    ];
    let t_in_sim = pr.t_res.zip(pr.t_eps).map(|(r, e)| r - e);
    let t_in = match cfg.inner {
        InnerLaw::MixedPower { a, b, alpha } => {
            let t = theory::t_in_mixed(a, b, cfg.gamma, alpha);
            v.push(mk.time(BoundId::TInMixed, "eq:Tin-mixedpower", t, t_in_sim));
            t
        }
        InnerLaw::Gaussian { lambda } => {
            let printed = theory::t_in_gauss(cfg.eps0, lambda, dbar_in);
            let corrected = theory::t_in_gauss(eps, lambda, dbar_in);
            v.push(mk.time(
                BoundId::TInGaussPrinted,
                "Gaussian corollary (eq:Gin_gauss), as printed",
                printed,
                t_in_sim,
            ));
            v.push(mk.time(
                BoundId::TInGauss,
                "Gaussian corollary (eq:Gin_gauss), with eps",
                corrected,
                t_in_sim,
            ));
            corrected
        }
    };
    let t_tot_label = if first_order {
        "thm:first_order (T_tot <= T_out + T_in)"
    } else {
        "thm:second_order (T_tot <= T_out + T_in, the bounds inherited from thm:first_order)"
    };
    v.push(mk.time(
        BoundId::TTot,
        t_tot_label,
        t_out.zip(t_in).map(|(a, b)| a + b),
        pr.t_res,
    ));
    // The inner-tube times are compared with the time from tube entry to
    // |s| <= target; a target that reaches eps makes that time 0 by construction, so
    // the comparison says nothing.
    if run.r_target >= eps {
        for b in v.iter_mut().filter(|b| b.id.is_inner_time()) {
            b.status = BoundStatus::NotApplicable;
            b.premises_not_met.push(Premise::ResidualTarget {
                target: run.r_target,
                eps,
            });
        }
    }
    v
}

/// The certificates' S, Xi, P and U next to the simulated sup |s|, sup |xi|, J_peak and
/// peak |u_unsat|.
fn sup_bounds(mk: &BoundMaker<'_>, p: &Point, run: &ProbedRun, v: &mut Vec<Bound>) {
    let kind = p.design.kind;
    let cert = &p.cert;
    let pr = &run.probe;
    if kind == LawKind::FirstOrderPpf {
        v.push(mk.sup(BoundId::SupAbsXi, cert.xi_bound, pr.max_xi));
    } else {
        v.push(mk.sup(BoundId::SupAbsS, cert.s_bound, Some(pr.max_s)));
        if kind == LawKind::PpfBarrier {
            v.push(mk.sup(BoundId::SupAbsXi, cert.xi_bound, pr.max_xi));
        }
    }
    if kind != LawKind::NonPpf {
        v.push(mk.sup(BoundId::JPeak, cert.peak, Some(run.j_peak)));
        v.push(mk.sup(BoundId::PeakUUnsat, cert.u_bound, Some(pr.peak_u_unsat)));
    }
}
