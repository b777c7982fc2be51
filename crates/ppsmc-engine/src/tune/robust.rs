//! The robustness check of a design over many disturbances and initial conditions (see
//! the module docs of [`crate::tune`], "Robustness").

use crate::lanes_batch::{Job, LANES, lane_run_in_box, simulate_jobs};
use crate::montecarlo::Sampler;
use crate::scenario::uncertainty::Uncertainty;
use crate::scenario::{ControllerDef, ControllerSpec, Scenario};
use ppsmc_core::law::Law;
use ppsmc_core::ppf::ExpPpf;
use ppsmc_sim::lanes::Isa;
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

/// [`robustness`] for a controller spec and explicit settings; the runs that can share
/// SIMD lanes are stepped in lanes ([`crate::lanes_batch`]; the same bits as the scalar
/// loop) on the path `PPSMC_ISA` names, or the widest this CPU runs (also when
/// `PPSMC_ISA` is not a valid name: the paths differ only in speed).
pub fn robustness_spec(
    scn: &Scenario,
    spec: &ControllerSpec,
    o: &RobustnessOptions,
) -> RobustnessReport {
    let isa = crate::lanes_batch::isa_from_env().unwrap_or_else(|_| Isa::detect());
    robustness_on(scn, spec, o, isa)
}

/// One run's draws: the initial state, the disturbance, the box point and the law.
struct Drawn {
    x0: [f64; 2],
    dist: Signal,
    name: String,
    params: Vec<(String, f64)>,
    hold: Option<usize>,
    law: Option<Law<f64, ExpPpf<f64>>>,
}

/// Run i's draws (the one sampler, with tune's sequential seeding: run i, seed + i).
fn draw(scn: &Scenario, spec: &ControllerSpec, o: &RobustnessOptions, i: usize) -> Drawn {
    let (rho0, d_max, t_end) = (scn.ppf.rho0(), scn.d_max, scn.sim.t_end);
    let mut draws = Sampler::sequential(o.seed).run(i as u64);
    let e1 = draws.symmetric(o.e1_margin * rho0);
    let e2 = if scn.order() == Order::Second {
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
    // The uncertainty box, drawn after everything else (so runs without one keep
    // their numbers).
    let (params, hold) = scn.uncertainty.draw(|| draws.unit());
    Drawn {
        x0,
        dist,
        name,
        params,
        hold,
        law: scn.law(spec, x0).ok(),
    }
}

impl Drawn {
    /// The run's report from its metrics and stop.
    fn run(&self, i: usize, m: &Metrics, stop: &Stop, dt: f64) -> RobustRun {
        RobustRun {
            index: i,
            x0: self.x0,
            disturbance: self.name.clone(),
            j_peak: m.j_peak,
            j_viol: m.j_viol,
            peak_u: m.peak_u,
            saturated_fraction: m.saturated_fraction,
            completed: stop.completed(),
            stop: stop.describe(),
            params: self.params.clone(),
            ts: self.hold.map(|h| h as f64 * dt),
        }
    }
}

/// [`robustness_spec`] on instruction-set path `isa` ([`Isa::Scalar`]: every run
/// through the scalar loop; any path gives the same report, bit for bit).
pub fn robustness_on(
    scn: &Scenario,
    spec: &ControllerSpec,
    o: &RobustnessOptions,
    isa: Isa,
) -> RobustnessReport {
    let d_max = scn.d_max;
    let results = runs_on(scn, spec, o, isa);
    report(scn, spec, o, d_max, &results)
}

/// Every run of the check, in order, on path `isa`.
fn runs_on(
    scn: &Scenario,
    spec: &ControllerSpec,
    o: &RobustnessOptions,
    isa: Isa,
) -> Vec<RobustRun> {
    let dt = scn.sim.dt;
    let idx: Vec<usize> = (0..o.runs).collect();
    idx.par_chunks(LANES)
        .flat_map_iter(|chunk| {
            let drawn: Vec<Drawn> = chunk.iter().map(|&i| draw(scn, spec, o, i)).collect();
            let jobs: Vec<Job> = drawn
                .iter()
                .map(|d| Job {
                    lane: d
                        .law
                        .as_ref()
                        .and_then(|law| lane_run_in_box(scn, law, &d.dist, d.x0)),
                    cfg: scn.sim,
                    eps: spec.gain.eps,
                    rho_inf: scn.ppf.rho_inf(),
                })
                .collect();
            simulate_jobs(
                &jobs,
                isa,
                false,
                |k, out| drawn[k].run(chunk[k], &out.metrics, &out.stop, dt),
                |k| {
                    let d = &drawn[k];
                    let mut acc = MetricsAcc::new(spec.gain.eps);
                    let stop = match &d.law {
                        Some(law) => {
                            scn.simulate_in_box((&d.params, d.hold), law, &d.dist, d.x0, &mut acc)
                        }
                        None => Stop::NonFinite { t: 0.0 },
                    };
                    d.run(chunk[k], &acc.finish(), &stop, dt)
                },
            )
        })
        .collect()
}

/// The report of `results`.
fn report(
    scn: &Scenario,
    spec: &ControllerSpec,
    o: &RobustnessOptions,
    d_max: f64,
    results: &[RobustRun],
) -> RobustnessReport {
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
    for r in results {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario;

    /// The robustness check with its runs in lanes is the scalar loop's report, field
    /// by field bit for bit (sine and random disturbances, every lanes path this CPU
    /// runs).
    #[test]
    fn lanes_give_the_scalar_report_bit_for_bit() {
        let mut scn = scenario::load("paper-second-order").unwrap();
        scn.sim.t_end = 2.0;
        let def = &scn.controllers[0];
        // 2 lane batches, the second partial; sines and random signals mixed.
        let o = RobustnessOptions::for_scenario(&scn, 13, 3);
        let d = draw(&scn, &def.spec, &o, 1);
        let law = d.law.as_ref().unwrap();
        assert!(matches!(d.dist, Signal::Random(_)));
        assert!(lane_run_in_box(&scn, law, &d.dist, d.x0).is_some());
        let want = format!("{:?}", robustness_on(&scn, &def.spec, &o, Isa::Scalar));
        let runs = format!("{:?}", runs_on(&scn, &def.spec, &o, Isa::Scalar));
        for isa in [Isa::Sse2, Isa::Avx2, Isa::Avx512] {
            if isa.supported() {
                let got = format!("{:?}", robustness_on(&scn, &def.spec, &o, isa));
                assert_eq!(got, want, "{isa:?}");
                // Every run, not only the worst ones the report keeps.
                let got = format!("{:?}", runs_on(&scn, &def.spec, &o, isa));
                assert_eq!(got, runs, "{isa:?}");
            }
        }
        let rep = robustness_on(&scn, &def.spec, &o, Isa::Sse2);
        assert_eq!(rep.runs, 13);
        assert!(rep.worst_j_peak > 0.05 && rep.worst_peak_u > 0.0, "{rep:?}");
    }
}
