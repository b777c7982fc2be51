//! The engine of `ppsmc reproduce`: the paper's Fig. 1, Fig. 2 and Table I as the
//! equations give them, next to what the paper printed, with every discrepancy of
//! claims of `docs/paper-notes.md` checked by the numbers of this run ([`claims`]). Everything is typed
//! data; the `ppsmc` binary writes the tables, report, figures and traces.
//!
//! The certified design's robustness check is the tuner's ([`crate::tune::robustness`],
//! [`ROBUSTNESS_RUNS`] runs from seed [`ROBUSTNESS_SEED`]), run here with the rest.

pub mod claims;

use crate::tune::RobustnessReport;

use crate::error::{Error, Result};
use crate::output::TableMetrics;
use crate::scenario::{self, ControllerDef, GainSpec, K0Spec, RunResult, Scenario};
use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::*;
use serde::Serialize;

pub use claims::{Claim, Finding, GaussianTin, TubeEscape, TubeRun, tube_escape};

/// The paper's Table I, non-PPF column: J_u, J_peak, J_viol, IAE, ISE.
pub const PAPER_NON_PPF: [f64; 5] = [35.947, 1.169, 0.159, 2.821, 3.106];
/// The paper's Table I, PPF-aware column (see [`PAPER_NON_PPF`]).
pub const PAPER_PPF: [f64; 5] = [32.559, 0.999, 0.0, 2.559, 2.733];
/// The paper's matched peak control.
pub const PAPER_U_MAX: f64 = 6.097;
/// The paper's gain column (%), for J_u, IAE, ISE.
pub const PAPER_GAIN: [Option<f64>; 5] = [Some(9.4), None, None, Some(9.3), Some(12.0)];
/// Monte Carlo runs of the certified design's robustness check.
pub const ROBUSTNESS_RUNS: usize = 1000;
/// Seed of the robustness check.
pub const ROBUSTNESS_SEED: u64 = 1;
/// The names of Table I's metrics, in the order of [`table_values`].
pub const METRIC_NAMES: [&str; 5] = ["J_u", "J_peak", "J_viol", "IAE", "ISE"];
/// Where the xi-clamped simulation clamps |e1|/rho (docs/paper-notes.md#claim-7).
pub const XI_CLAMP: f64 = 0.999;

/// Table I's metrics of a run, in the order of [`METRIC_NAMES`].
pub fn table_values(m: &Metrics) -> [f64; 5] {
    [m.j_u, m.j_peak, m.j_viol, m.iae, m.ise]
}

/// The gain of the PPF-aware run over the non-PPF one, %: (non - ppf) / non; `None`
/// when the non-PPF value is 0.
pub fn gain_pct(non: f64, ppf: f64) -> Option<f64> {
    if non.abs() > 0.0 {
        Some(100.0 * (non - ppf) / non)
    } else {
        None
    }
}

/// How far `ours` is from the paper's value, %: (ours - paper) / paper (0 when the
/// paper's value is 0).
pub fn gap_pct(ours: f64, paper: f64) -> f64 {
    if paper != 0.0 {
        100.0 * (ours - paper) / paper
    } else {
        0.0
    }
}

/// One reading of Table I: a non-PPF and a PPF-aware run compared.
#[derive(Debug, Clone)]
pub struct Reading {
    /// Name (`as_written`, `xi_clamped`, `certified`).
    pub name: &'static str,
    /// What it is.
    pub description: String,
    /// The non-PPF run.
    pub non_ppf: Metrics,
    /// The PPF-aware run.
    pub ppf: Metrics,
    /// Why the PPF-aware run stopped.
    pub ppf_stop: Stop,
}

/// One initial condition of the first-order scenario (Fig. 1).
#[derive(Debug, Clone)]
pub enum FirstOrderCase {
    /// Inside the envelope: simulated.
    Simulated {
        /// The initial state.
        x0: f64,
        /// The outer gain used (1.001 dbar_xi(xi0)).
        k0: f64,
        /// The run (boxed: it holds the trace).
        run: Box<RunResult>,
    },
    /// Outside the envelope at t = 0 (|x0| >= rho0): not simulated.
    NotSimulated {
        /// The initial state.
        x0: f64,
        /// The envelope's start rho0.
        rho0: f64,
        /// |x0| = rho0: xi0 is infinite (else undefined).
        on_boundary: bool,
    },
}

/// Everything `ppsmc reproduce` computes.
pub struct Reproduction {
    /// The built-in `paper-second-order` scenario (Fig. 2, Table I).
    pub second_order: Scenario,
    /// The built-in `paper-second-order-certified` scenario.
    pub certified_scenario: Scenario,
    /// Its (first) controller, the tuned design.
    pub certified: ControllerDef,
    /// The built-in `paper-first-order` scenario (Fig. 1).
    pub first_order: Scenario,
    /// The non-PPF baseline from the first initial condition.
    pub non_ppf: RunResult,
    /// The PPF-aware law as written, physical state integrated.
    pub ppf: RunResult,
    /// The PPF-aware law simulated in xi with xi clamped ([`XI_CLAMP`]).
    pub clamped: RunResult,
    /// The certified design on the paper's plant.
    pub certified_run: RunResult,
    /// Table I's readings: `as_written`, `xi_clamped`, `certified`.
    pub readings: Vec<Reading>,
    /// Fig. 1's initial conditions, in the scenario's order.
    pub first_order_cases: Vec<FirstOrderCase>,
    /// Five of the paper's claims, checked (docs/paper-notes.md#claims).
    pub claims: Vec<Claim>,
    /// The certified design's robustness check.
    pub robustness: RobustnessReport,
}

/// The paper's Table I metrics as JSON (`J_u`, `J_peak`, `J_viol`, `IAE`, `ISE`).
#[derive(Debug, Clone, Serialize)]
#[allow(non_snake_case)]
pub struct PaperMetrics {
    /// See [`Metrics`].
    pub J_u: f64,
    /// See [`Metrics`].
    pub J_peak: f64,
    /// See [`Metrics`].
    pub J_viol: f64,
    /// See [`Metrics`].
    pub IAE: f64,
    /// See [`Metrics`].
    pub ISE: f64,
}

impl From<[f64; 5]> for PaperMetrics {
    fn from(v: [f64; 5]) -> Self {
        Self {
            J_u: v[0],
            J_peak: v[1],
            J_viol: v[2],
            IAE: v[3],
            ISE: v[4],
        }
    }
}

/// The paper's printed numbers: `{"non_ppf": M, "ppf": M, "u_max": 6.097}`.
#[derive(Debug, Clone, Serialize)]
pub struct PaperTable {
    /// [`PAPER_NON_PPF`].
    pub non_ppf: PaperMetrics,
    /// [`PAPER_PPF`].
    pub ppf: PaperMetrics,
    /// [`PAPER_U_MAX`].
    pub u_max: f64,
}

/// One reading in `table1.json`.
#[derive(Debug, Clone, Serialize)]
pub struct ReadingRecord<'a> {
    /// [`Reading::name`].
    pub name: &'a str,
    /// [`Reading::description`].
    pub description: &'a str,
    /// The non-PPF run's metrics.
    pub non_ppf: TableMetrics,
    /// The PPF-aware run's metrics.
    pub ppf: TableMetrics,
}

/// `table1.json`: the paper's numbers, ours per reading, the certified design and its
/// robustness report.
#[derive(Debug, Clone, Serialize)]
pub struct Table1<'a> {
    /// The paper's numbers.
    pub paper: PaperTable,
    /// Ours, per reading.
    pub readings: Vec<ReadingRecord<'a>>,
    /// The certified design as written in its scenario file.
    pub certified_gains: &'a scenario::ControllerSpec,
    /// Its robustness check.
    pub certified_robustness: &'a RobustnessReport,
}

impl Reproduction {
    /// The content of `table1.json`.
    pub fn table1(&self) -> Table1<'_> {
        Table1 {
            paper: PaperTable {
                non_ppf: PAPER_NON_PPF.into(),
                ppf: PAPER_PPF.into(),
                u_max: PAPER_U_MAX,
            },
            readings: self
                .readings
                .iter()
                .map(|r| ReadingRecord {
                    name: r.name,
                    description: &r.description,
                    non_ppf: TableMetrics::from(&r.non_ppf),
                    ppf: TableMetrics::from(&r.ppf),
                })
                .collect(),
            certified_gains: &self.certified.spec,
            certified_robustness: &self.robustness,
        }
    }
}

fn run_named(scn: &Scenario, key: &str, x0: State) -> Result<RunResult> {
    let def = scn
        .controller(key)
        .ok_or_else(|| Error::Failed(format!("scenario {} has no controller `{key}`", scn.name)))?;
    scn.run(def, x0)
        .map_err(|e| Error::Failed(format!("building controller `{key}` of {}: {e}", scn.name)))
}

fn first_x0(scn: &Scenario) -> Result<State> {
    scn.initial
        .first()
        .copied()
        .ok_or_else(|| Error::Failed(format!("scenario {} has no initial condition", scn.name)))
}

/// The PPF-aware controller `ppf` of `so` simulated in xi, clamped at [`XI_CLAMP`].
fn run_xi_clamped(so: &Scenario, x0: State) -> Result<RunResult> {
    let def = so
        .controller("ppf")
        .ok_or_else(|| Error::Failed("paper-second-order has no `ppf` controller".into()))?;
    let law = so
        .law(&def.spec, x0)
        .map_err(|e| Error::Failed(e.to_string()))?;
    let mut trace = Trace::default();
    let stop = simulate_xi_clamped(
        &so.plant,
        &law,
        &so.ppf,
        &so.disturbance,
        x0,
        &so.sim,
        XI_CLAMP,
        &mut trace,
    );
    let metrics = metrics(&trace, def.spec.gain.eps);
    Ok(RunResult {
        trace,
        metrics,
        stop,
    })
}

/// The first-order scenario from each of its initial conditions.
fn first_order_cases(fo: &Scenario) -> Result<Vec<FirstOrderCase>> {
    let def = fo
        .controllers
        .first()
        .ok_or_else(|| Error::Failed("paper-first-order has no controller".into()))?;
    let mut cases = Vec::new();
    for x in &fo.initial {
        if fo.feasible(x) {
            let k0 = fo.k0(&def.spec, *x);
            let run = fo.run(def, *x).map_err(|e| Error::Failed(e.to_string()))?;
            cases.push(FirstOrderCase::Simulated {
                x0: x[0],
                k0,
                run: Box::new(run),
            });
        } else {
            cases.push(FirstOrderCase::NotSimulated {
                x0: x[0],
                rho0: fo.ppf.rho0(),
                on_boundary: x[0].abs() == fo.ppf.rho0(),
            });
        }
    }
    Ok(cases)
}

/// The gains of a controller in words, as the report names them.
pub fn gains_text(g: &GainSpec) -> String {
    let k0 = match g.k0 {
        K0Spec::Value(v) => format!("k0 = {v}"),
        K0Spec::Guideline { guideline } => format!("k0 = {guideline} x guideline"),
    };
    let inner = match g.inner {
        InnerLaw::Gaussian { lambda } => {
            format!("Gaussian inner gain Lambda = {lambda}")
        }
        InnerLaw::MixedPower { a, b, alpha } => {
            format!("mixed-power inner gain a = {a}, b = {b}, alpha = {alpha}")
        }
    };
    format!(
        "{k0}, k1 = {}, gamma = {}, eps0 = {}, eps = {}, {inner}",
        g.k1, g.gamma, g.eps0, g.eps
    )
}

/// Table I's three readings of the same non-PPF baseline.
fn readings(
    non: &RunResult,
    ppf: &RunResult,
    clamped: &RunResult,
    cdef: &ControllerDef,
    certified: &RunResult,
) -> Vec<Reading> {
    let reading = |name, description, run: &RunResult| Reading {
        name,
        description,
        non_ppf: non.metrics.clone(),
        ppf: run.metrics.clone(),
        ppf_stop: run.stop,
    };
    vec![
        reading(
            "as_written",
            "Both laws exactly as written (eq:u_law sos and the non-PPF baseline), the physical state (e1, e2) integrated by forward Euler, both saturated at |u| <= 6.097.".into(),
            ppf,
        ),
        reading(
            "xi_clamped",
            "The PPF-aware loop simulated in the xi coordinate with xi clamped at erfinv(0.999) and e1 reported as rho erf(xi) (docs/paper-notes.md#claim-7). The clamp makes |e1|/rho <= 0.999 by construction: it HIDES the real violation of the physical state shown by `as_written`; it is not a valid simulation of the plant.".into(),
            clamped,
        ),
        reading(
            "certified",
            format!(
                "The tuned PPF-aware design (scenarios/paper-second-order-certified.toml, written by `ppsmc tune paper-second-order`) on the paper's plant, PPF and disturbance, physical state integrated, against the same non-PPF baseline. Gains: law {}, c = {}, {}, |u| <= {}.",
                cdef.spec.law.name(),
                cdef.spec.c.unwrap_or(f64::NAN),
                gains_text(&cdef.spec.gain),
                cdef.spec.u_max.map(|u| u.to_string()).unwrap_or("none".into())
            ),
            certified,
        ),
    ]
}

/// Runs the paper's experiments on the built-in
/// scenarios `paper-second-order`, `paper-second-order-certified` and
/// `paper-first-order`, and checks five of the paper's claims.
///
/// # Errors
/// [`Error::Input`] if a built-in scenario does not load, [`Error::Failed`] if one
/// lacks the controllers or initial conditions the experiments use.
pub fn reproduce() -> Result<Reproduction> {
    let so = scenario::load("paper-second-order")?;
    let cert = scenario::load("paper-second-order-certified")?;
    let fo = scenario::load("paper-first-order")?;
    let x0 = first_x0(&so)?;
    let non_ppf = run_named(&so, "non_ppf", x0)?;
    let ppf = run_named(&so, "ppf", x0)?;
    let clamped = run_xi_clamped(&so, x0)?;
    let certified = cert
        .controllers
        .first()
        .cloned()
        .ok_or_else(|| Error::Failed("certified scenario has no controller".into()))?;
    let certified_run = cert
        .run(&certified, first_x0(&cert)?)
        .map_err(|e| Error::Failed(e.to_string()))?;
    let readings = readings(&non_ppf, &ppf, &clamped, &certified, &certified_run);
    let first_order_cases = first_order_cases(&fo)?;
    let claims = claims::check(
        &so,
        &fo,
        &first_order_cases,
        &non_ppf,
        &ppf,
        &clamped.metrics,
    );
    let robustness = crate::tune::robustness(&cert, &certified, ROBUSTNESS_RUNS, ROBUSTNESS_SEED);
    Ok(Reproduction {
        second_order: so,
        certified_scenario: cert,
        certified,
        first_order: fo,
        non_ppf,
        ppf,
        clamped,
        certified_run,
        readings,
        first_order_cases,
        claims,
        robustness,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentages() {
        assert_eq!(gain_pct(0.0, 1.0), None);
        assert!((gain_pct(2.0, 1.0).unwrap() - 50.0).abs() < 1e-12);
        assert_eq!(gap_pct(1.0, 0.0), 0.0);
        assert!((gap_pct(3.0, 2.0) - 50.0).abs() < 1e-12);
    }

    #[test]
    fn the_paper_experiments_confirm_every_item() {
        let r = reproduce().unwrap();
        let names: Vec<&str> = r.readings.iter().map(|r| r.name).collect();
        assert_eq!(names, ["as_written", "xi_clamped", "certified"]);
        assert_eq!(r.claims.len(), 5);
        assert!(r.claims.iter().all(|c| c.fails), "{:?}", r.claims);
        assert!(matches!(
            r.claims[1].finding,
            Finding::InnerTube {
                tube: TubeRun::Left(_),
                ..
            }
        ));
        let simulated = r
            .first_order_cases
            .iter()
            .filter(|c| matches!(c, FirstOrderCase::Simulated { .. }))
            .count();
        assert_eq!((simulated, r.first_order_cases.len()), (1, 3));
        assert_eq!(r.readings[1].ppf.j_viol, 0.0);
        assert!(r.readings[0].ppf.j_viol > 0.0);
        let json = serde_json::to_value(r.table1()).unwrap();
        assert_eq!(json["paper"]["u_max"], PAPER_U_MAX);
        assert_eq!(json["readings"][2]["name"], "certified");
        assert_eq!(json["certified_robustness"]["runs"], ROBUSTNESS_RUNS);
    }
}
