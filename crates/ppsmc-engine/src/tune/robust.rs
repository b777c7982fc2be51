//! The robustness check of a design over many disturbances and initial conditions (see
//! the module docs of [`crate::tune`], "Robustness").

use crate::montecarlo::Sampler;
use crate::scenario::uncertainty::Uncertainty;
use crate::scenario::{ControllerDef, ControllerSpec, Scenario};
use ppsmc_sim::prelude::*;
use rayon::prelude::*;
use serde::Serialize;

/// One run of a robustness check that did not pass, or the worst one.
#[derive(Debug, Clone, Serialize)]
pub struct RobustRun {
    /// Run index (its seed is seed + index).
    pub index: usize,
    /// Initial state [e1, e2] ([x, 0] for first order).
    pub x0: [f64; 2],
    /// The disturbance.
    pub disturbance: String,
    /// max |e1|/rho (including the ratio at which a run that left the envelope stopped).
    #[serde(rename = "J_peak")]
    pub j_peak: f64,
    /// int max(0, |e1| - rho) dt.
    #[serde(rename = "J_viol")]
    pub j_viol: f64,
    /// max |u| applied.
    pub peak_u: f64,
    /// Fraction of saturated steps.
    pub saturated_fraction: f64,
    /// Whether the run covered the horizon.
    pub completed: bool,
    /// Why the run ended.
    pub stop: String,
    /// The plant parameters drawn from `[uncertainty] params` (empty without).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub params: Vec<(String, f64)>,
    /// The controller period drawn from `[uncertainty] ts`, s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ts: Option<f64>,
}

/// The result of [`robustness`].
#[derive(Debug, Clone, Serialize)]
pub struct RobustnessReport {
    /// Runs simulated.
    pub runs: usize,
    /// The seed (run i uses seed + i).
    pub seed: u64,
    /// Runs that covered the horizon with J_viol = 0.
    pub passed: usize,
    /// passed / runs.
    pub fraction_ok: f64,
    /// The largest J_peak of any run.
    pub worst_j_peak: f64,
    /// The largest J_viol of any run.
    pub worst_j_viol: f64,
    /// The largest applied |u| of any run.
    pub worst_peak_u: f64,
    /// The largest fraction of saturated steps of any run.
    pub worst_saturated_fraction: f64,
    /// The run with the largest J_peak.
    pub worst_run: Option<RobustRun>,
    /// The first failing runs (at most 10).
    pub failures: Vec<RobustRun>,
    /// Initial e1 is uniform in (-m rho0, m rho0) with this m.
    pub e1_margin: f64,
    /// Initial e2 is uniform in [-E, E] with this E (second order).
    pub e2_range: f64,
    /// |d| <= d_max.
    pub d_max: f64,
    /// The design's actuator limit.
    pub u_max: Option<f64>,
    /// The integration step (the unit of the period range).
    #[serde(skip)]
    pub dt: f64,
    /// The uncertainty box the runs drew plant parameters and periods from.
    #[serde(skip_serializing_if = "Uncertainty::is_empty")]
    pub uncertainty: Uncertainty,
}

/// Settings of a robustness check (see the module docs for the defaults).
#[derive(Debug, Clone, Copy)]
pub struct RobustnessOptions {
    /// Number of runs.
    pub runs: usize,
    /// Base seed.
    pub seed: u64,
    /// m in e1 ~ U(-m rho0, m rho0).
    pub e1_margin: f64,
    /// E in e2 ~ U(-E, E).
    pub e2_range: f64,
}

impl RobustnessOptions {
    /// The defaults for scenario `scn`.
    pub fn for_scenario(scn: &Scenario, runs: usize, seed: u64) -> Self {
        let rho0 = scn.ppf.rho0();
        let m = scn
            .initial
            .iter()
            .filter(|x| scn.feasible(x))
            .map(|x| x[0].abs() / rho0)
            .fold(0.5_f64, f64::max);
        let e = if scn.order() == Order::Second {
            scn.initial.iter().map(|x| x[1].abs()).fold(0.0, f64::max)
        } else {
            0.0
        };
        Self {
            runs,
            seed,
            e1_margin: m,
            e2_range: e,
        }
    }
}

/// The robustness check of controller `def` of `scn` with the default settings: `runs`
/// simulations over random disturbances |d| <= d_max and initial conditions inside the
/// envelope (module docs), in parallel, deterministic per `seed`.
pub fn robustness(scn: &Scenario, def: &ControllerDef, runs: usize, seed: u64) -> RobustnessReport {
    robustness_spec(
        scn,
        &def.spec,
        &RobustnessOptions::for_scenario(scn, runs, seed),
    )
}

/// [`robustness`] for a controller spec and explicit settings.
pub fn robustness_spec(
    scn: &Scenario,
    spec: &ControllerSpec,
    o: &RobustnessOptions,
) -> RobustnessReport {
    let rho0 = scn.ppf.rho0();
    let d_max = scn.d_max;
    let t_end = scn.sim.t_end;
    let second = scn.order() == Order::Second;
    let sampler = Sampler::sequential(o.seed);
    let results: Vec<RobustRun> = (0..o.runs)
        .into_par_iter()
        .map(|i| {
            // The one sampler, with tune's sequential seeding (run i: seed + i).
            let mut draws = sampler.run(i as u64);
            let e1 = draws.symmetric(o.e1_margin * rho0);
            let e2 = if second {
                draws.symmetric(o.e2_range)
            } else {
                0.0
            };
            let x0 = [e1, e2];
            let (dist, name) = if i % 2 == 0 {
                let omega = draws.affine(1.0, 19.0);
                let phase = draws.affine(0.0, std::f64::consts::TAU);
                (
                    Signal::Sine {
                        amplitude: d_max,
                        omega,
                        phase,
                    },
                    format!("{d_max} sin({omega:.4} t + {phase:.4})"),
                )
            } else {
                let tau = draws.affine(0.05, 0.45);
                let s = draws.bits();
                (
                    Signal::Random(RandomSignal::new(d_max, tau, t_end, s)),
                    format!("random |d| <= {d_max}, tau = {tau:.4} s, seed {s}"),
                )
            };
            // The uncertainty box, drawn after everything else (so runs without one
            // keep their numbers).
            let (params, hold) = scn.uncertainty.draw(|| draws.unit());
            let mut acc = MetricsAcc::new(spec.gain.eps);
            let stop = match scn.law(spec, x0) {
                Ok(law) => scn.simulate_in_box((&params, hold), &law, &dist, x0, &mut acc),
                Err(_) => Stop::NonFinite { t: 0.0 },
            };
            let m = acc.finish();
            RobustRun {
                index: i,
                x0,
                disturbance: name,
                j_peak: m.j_peak,
                j_viol: m.j_viol,
                peak_u: m.peak_u,
                saturated_fraction: m.saturated_fraction,
                completed: stop.completed(),
                stop: stop.describe(),
                params,
                ts: hold.map(|h| h as f64 * scn.sim.dt),
            }
        })
        .collect();
    let mut rep = RobustnessReport {
        runs: o.runs,
        seed: o.seed,
        passed: 0,
        fraction_ok: 0.0,
        worst_j_peak: 0.0,
        worst_j_viol: 0.0,
        worst_peak_u: 0.0,
        worst_saturated_fraction: 0.0,
        worst_run: None,
        failures: Vec::new(),
        e1_margin: o.e1_margin,
        e2_range: o.e2_range,
        d_max,
        u_max: spec.u_max,
        uncertainty: scn.uncertainty.clone(),
        dt: scn.sim.dt,
    };
    for r in &results {
        let ok = r.ok();
        if ok {
            rep.passed += 1;
        } else if rep.failures.len() < 10 {
            rep.failures.push(r.clone());
        }
        if rep.worst_run.is_none() || r.j_peak > rep.worst_j_peak {
            rep.worst_j_peak = r.j_peak;
            rep.worst_run = Some(r.clone());
        }
        rep.worst_j_viol = rep.worst_j_viol.max(r.j_viol);
        rep.worst_peak_u = rep.worst_peak_u.max(r.peak_u);
        rep.worst_saturated_fraction = rep.worst_saturated_fraction.max(r.saturated_fraction);
    }
    rep.fraction_ok = if o.runs > 0 {
        rep.passed as f64 / o.runs as f64
    } else {
        0.0
    };
    rep
}

impl RobustRun {
    /// Whether the run passed: it covered the horizon with J_viol = 0.
    pub fn ok(&self) -> bool {
        self.completed && self.j_viol == 0.0
    }
}
