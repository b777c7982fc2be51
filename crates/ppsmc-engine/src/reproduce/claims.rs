//! Five of the paper's claims checked against the numbers of a run (the claims of
//! `docs/paper-notes.md` that a run can test): each [`Claim`] says whether the paper's
//! claim fails in this run and carries the numbers that show it ([`Finding`]); the binary
//! words them.

use super::{FirstOrderCase, XI_CLAMP};
use crate::scenario::{RunResult, Scenario};
use ppsmc_core::prelude::*;
use ppsmc_core::theory;
use ppsmc_sim::prelude::*;

/// One of the paper's claims, checked.
#[derive(Debug, Clone, PartialEq)]
pub struct Claim {
    /// Whether this run's numbers show the paper's claim failing.
    pub fails: bool,
    /// The numbers.
    pub finding: Finding,
}

impl Finding {
    /// The claim's number in `docs/paper-notes.md` (its anchor is `#claim-N`).
    pub fn paper_notes_claim(&self) -> u8 {
        match self {
            Finding::InfeasibleInitial { .. } => 1,
            Finding::InnerTube { .. } => 3,
            Finding::LinearSurface { .. } => 6,
            Finding::ClampHides { .. } => 7,
            Finding::TInBound { .. } => 4,
        }
    }
}

/// The numbers of one checked claim.
#[derive(Debug, Clone, PartialEq)]
pub enum Finding {
    /// Item 1: first-order initial conditions outside the envelope.
    InfeasibleInitial {
        /// The x0 with |x0| >= rho0.
        infeasible: Vec<f64>,
        /// The envelope's start.
        rho0: f64,
        /// xi0 = erfinv(3 / rho0), of the feasible x0 = 3.
        xi0: f64,
        /// dbar_xi(xi0), which the guideline's k0 must exceed.
        dbar_xi0: f64,
    },
    /// Item 2: the first-order inner-tube condition fails.
    InnerTube {
        /// a eps^gamma + b eps^alpha.
        g_in: f64,
        /// dbar_xi(eps).
        dbar_eps: f64,
        /// The residual radius r solving a r^gamma + b r^alpha = dbar_xi(eps).
        residual: f64,
        /// The tube width eps.
        eps: f64,
        /// What |xi| did in the first simulated run.
        tube: TubeRun,
    },
    /// Item 3: the second-order law as written does not enforce the envelope.
    LinearSurface {
        /// sup(-rho') = lambda (rho0 - rho_inf).
        sup_neg_rho_dot: f64,
        /// The law's c.
        c: f64,
        /// J_peak of the as-written run.
        j_peak: f64,
        /// J_viol of the as-written run.
        j_viol: f64,
        /// Where |e1| > rho in the as-written run, s.
        violation_intervals: Vec<[f64; 2]>,
        /// J_peak of the non-PPF baseline.
        baseline_j_peak: f64,
        /// J_viol of the non-PPF baseline.
        baseline_j_viol: f64,
    },
    /// Item 4: Table I's PPF column is the xi-clamped simulation's.
    ClampHides {
        /// J_peak of the clamped simulation.
        clamped_j_peak: f64,
        /// J_viol of the clamped simulation.
        clamped_j_viol: f64,
        /// J_peak of the same law on the physical state.
        j_peak: f64,
        /// J_viol of the same law on the physical state.
        j_viol: f64,
    },
    /// Item 5: the T_in bounds.
    TInBound {
        /// The mixed-power bound 1/(a(1-gamma)) + 1/(b(alpha-1)), s.
        t_in: f64,
        /// The first-order scenario's horizon T, s.
        horizon: f64,
        /// The second-order Gaussian inner gain's bound, if that law has one.
        gaussian: Option<GaussianTin>,
    },
}

/// The printed T_in bound of the Gaussian inner gain, and the corrected one.
#[derive(Debug, Clone, PartialEq)]
pub struct GaussianTin {
    /// eps0/(Lambda sqrt(pi/2) - d_max) as printed (`None`: Lambda sqrt(pi/2) <= d_max).
    pub printed: Option<f64>,
    /// eps0.
    pub eps0: f64,
    /// The tube width eps.
    pub eps: f64,
    /// The same bound with eps in place of eps0.
    pub corrected: Option<f64>,
}

/// What |xi| did in a run after first entering the inner tube.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TubeRun {
    /// No first-order run was simulated.
    NoRun,
    /// It stayed inside (or never entered).
    Stayed,
    /// It left the tube.
    Left(TubeEscape),
}

/// The first exit from the inner tube after the first entry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TubeEscape {
    /// First entry into |xi| <= eps, s.
    pub entered: f64,
    /// First exit after it, s.
    pub left: f64,
    /// The largest |xi| after the entry.
    pub max_after: f64,
}

/// After the first entry into |s| <= eps, the first time |s| left it and the largest
/// |s| afterwards; `None` when it never left (or never entered).
pub fn tube_escape(trace: &Trace, eps: f64) -> Option<TubeEscape> {
    let first = trace.s.iter().position(|s| s.abs() <= eps)?;
    let rest = trace.s.get(first..)?;
    let k = rest.iter().position(|s| s.abs() > eps)?;
    let mx = rest.iter().fold(0.0_f64, |m, s| m.max(s.abs()));
    Some(TubeEscape {
        entered: *trace.t.get(first)?,
        left: *trace.t.get(first + k)?,
        max_after: mx,
    })
}

/// Checks the five claims against this run's numbers. Items 2 and 5 are left out
/// when the first-order scenario's controller has no mixed-power inner gain.
pub fn check(
    so: &Scenario,
    fo: &Scenario,
    fo_cases: &[FirstOrderCase],
    non: &RunResult,
    ppf: &RunResult,
    clamped: &Metrics,
) -> Vec<Claim> {
    let first_run = fo_cases.iter().find_map(|c| match c {
        FirstOrderCase::Simulated { run, .. } => Some(&**run),
        FirstOrderCase::NotSimulated { .. } => None,
    });
    let mut items = vec![infeasible_initial(fo)];
    items.extend(inner_tube(fo, first_run));
    items.push(linear_surface(so, non, ppf));
    items.push(Claim {
        fails: clamped.j_viol == 0.0
            && clamped.j_peak <= XI_CLAMP + 1e-9
            && ppf.metrics.j_viol > 0.0,
        finding: Finding::ClampHides {
            clamped_j_peak: clamped.j_peak,
            clamped_j_viol: clamped.j_viol,
            j_peak: ppf.metrics.j_peak,
            j_viol: ppf.metrics.j_viol,
        },
    });
    items.extend(t_in_bound(so, fo));
    items
}

/// Item 1.
fn infeasible_initial(fo: &Scenario) -> Claim {
    let infeasible: Vec<f64> = fo
        .initial
        .iter()
        .filter(|x| !fo.feasible(x))
        .map(|x| x[0])
        .collect();
    let xi0 = xi_from_x(3.0, fo.ppf.rho0()).unwrap_or(f64::NAN);
    Claim {
        fails: infeasible.len() == 2,
        finding: Finding::InfeasibleInitial {
            infeasible,
            rho0: fo.ppf.rho0(),
            xi0,
            dbar_xi0: dbar_xi(xi0, fo.d_max, fo.ppf.rho_inf()),
        },
    }
}

/// The first-order controller's gains and mixed-power inner gain (a, b, alpha).
fn mixed_power(fo: &Scenario) -> Option<(crate::scenario::GainSpec, f64, f64, f64)> {
    let g = fo.controllers.first()?.spec.gain;
    match g.inner {
        InnerLaw::MixedPower { a, b, alpha } => Some((g, a, b, alpha)),
        InnerLaw::Gaussian { .. } => None,
    }
}

/// Item 2.
fn inner_tube(fo: &Scenario, first_run: Option<&RunResult>) -> Option<Claim> {
    let (g, a, b, alpha) = mixed_power(fo)?;
    let g_in = a * g.eps.powf(g.gamma) + b * g.eps.powf(alpha);
    let dbar_eps = dbar_xi(g.eps, fo.d_max, fo.ppf.rho_inf());
    let residual = theory::mixed_power_root(a, b, g.gamma, alpha, dbar_eps).unwrap_or(f64::NAN);
    let tube = match first_run.map(|r| tube_escape(&r.trace, g.eps)) {
        None => TubeRun::NoRun,
        Some(None) => TubeRun::Stayed,
        Some(Some(e)) => TubeRun::Left(e),
    };
    Some(Claim {
        fails: g_in < dbar_eps && residual > g.eps,
        finding: Finding::InnerTube {
            g_in,
            dbar_eps,
            residual,
            eps: g.eps,
            tube,
        },
    })
}

/// Item 3.
fn linear_surface(so: &Scenario, non: &RunResult, ppf: &RunResult) -> Claim {
    let c = so
        .controller("ppf")
        .and_then(|d| d.spec.c)
        .unwrap_or(f64::NAN);
    Claim {
        fails: ppf.metrics.j_viol > 0.0,
        finding: Finding::LinearSurface {
            sup_neg_rho_dot: so.ppf.sup_neg_rho_dot(),
            c,
            j_peak: ppf.metrics.j_peak,
            j_viol: ppf.metrics.j_viol,
            violation_intervals: ppf.metrics.violation_intervals.clone(),
            baseline_j_peak: non.metrics.j_peak,
            baseline_j_viol: non.metrics.j_viol,
        },
    }
}

/// Item 5. The claim fails when the mixed-power bound exceeds the second-order scenario's
/// horizon; the finding names the first-order scenario's (the two are the same, 10 s).
fn t_in_bound(so: &Scenario, fo: &Scenario) -> Option<Claim> {
    let (_, a, b, alpha) = mixed_power(fo)?;
    let g = fo.controllers.first()?.spec.gain;
    let t_in = theory::t_in_mixed(a, b, g.gamma, alpha).unwrap_or(f64::INFINITY);
    let gaussian = so.controller("ppf").and_then(|d| match d.spec.gain.inner {
        InnerLaw::Gaussian { lambda } => {
            let gg = d.spec.gain;
            Some(GaussianTin {
                printed: theory::t_in_gauss(gg.eps0, lambda, so.d_max),
                eps0: gg.eps0,
                eps: gg.eps,
                corrected: theory::t_in_gauss(gg.eps, lambda, so.d_max),
            })
        }
        InnerLaw::MixedPower { .. } => None,
    });
    Some(Claim {
        fails: t_in > so.sim.t_end,
        finding: Finding::TInBound {
            t_in,
            horizon: fo.sim.t_end,
            gaussian,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tube_escape_finds_the_first_exit_after_entry() {
        let mut tr = Trace::default();
        for (k, s) in [1.0, 0.05, 0.02, 0.3, 0.01].iter().enumerate() {
            tr.t.push(k as f64);
            tr.s.push(*s);
        }
        let e = tube_escape(&tr, 0.1).unwrap();
        assert_eq!((e.entered, e.left, e.max_after), (1.0, 3.0, 0.3));
        tr.s[3] = 0.0;
        assert_eq!(tube_escape(&tr, 0.1), None);
    }
}
