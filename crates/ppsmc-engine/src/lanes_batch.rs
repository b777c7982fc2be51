//! Independent runs stepped in SIMD lanes where they can share them, the scalar loop
//! otherwise: the one helper behind `ppsmc sweep`, the robustness check of
//! `ppsmc tune` (and `reproduce`), and the Monte Carlo of `ppsmc falsify`.
//!
//! A run can take a lane when it is on the second-order oscillator, in the ideal loop
//! (no deployment stage), with no plant parameters drawn from an uncertainty box and a
//! second-order law ([`lane_run`]); any disturbance (sines or constants in every lane
//! are read in lanes, any other signal lane by lane with the scalar loop's reader).
//! [`simulate_jobs`] batches the lane-able runs in order, up to [`LANES`] with one
//! horizon, and steps each batch together (`ppsmc_sim::lanes`); a batch whose laws
//! differ in shape, and every run on [`Isa::Scalar`], takes the scalar loop. Each
//! lane's metrics, step response and stop are the scalar loop's bits, so every report is
//! the same bytes on every path (`PPSMC_ISA=scalar` forces the scalar loop).
//!
//! A run that stops early (the barrier law leaving the envelope, a non-finite value)
//! leaves its lane idle until the batch ends (see `ppsmc_sim::lanes`).

use crate::error::Result;
use crate::scenario::{BuiltPlant, Scenario, ScenarioError};
use ppsmc_core::law::Law;
use ppsmc_core::ppf::ExpPpf;
use ppsmc_sim::lanes::{Batch, Isa, LaneMetrics, LaneRun, LaneStep, simulate_lanes_into};
use ppsmc_sim::prelude::*;

/// Runs per lane batch (8 f64 lanes: two AVX2 registers, one AVX-512 register, so two
/// independent chains per step on AVX2; `ppsmc bench` measures 4 and 8: 8 was as fast
/// or faster per run for the paper laws, with the same instructions per run-step).
/// 16 lanes on AVX-512F (`ppsmc_sim::lanes::simulate_wide_avx512`, the bench's
/// 16-lane case) were faster on one thread but made the two-thread 100,000-run sweep
/// slower (median 4.52 -> 5.13 s in 8 alternating rounds, 2026-12-25), so sweeps keep 8.
pub const LANES: usize = 8;

/// The instruction-set path: `PPSMC_ISA` if set (an unknown or unsupported value is an
/// input error naming it), else the widest this CPU runs.
pub fn isa_from_env() -> Result<Isa> {
    Isa::from_env().map_err(|e| {
        ScenarioError {
            source_name: "PPSMC_ISA".into(),
            key: None,
            line: None,
            message: e.to_string(),
        }
        .into()
    })
}

/// One run to simulate: the lane run when it can take a lane ([`lane_run`]), its
/// horizon and the tube and final envelope of its recorders.
#[derive(Debug, Clone)]
pub struct Job {
    /// The run as a lane (`None`: the scalar loop).
    pub lane: Option<LaneRun<Signal>>,
    /// The run's horizon and integrator.
    pub cfg: SimConfig,
    /// The tube |s| <= eps of its metrics.
    pub eps: f64,
    /// The final envelope rho_inf of its step response.
    pub rho_inf: f64,
}

/// What a lane gives: the metrics, the step response (when asked) and the stop.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The online metrics (`MetricsAcc`).
    pub metrics: Metrics,
    /// The step response (`StepAcc`), when [`simulate_jobs`] was asked for it.
    pub step: Option<OnlineStep>,
    /// Why the run ended.
    pub stop: Stop,
}

/// Run `law` of `scn` from `x0` under `signal` as a lane, when it can be one: the
/// oscillator plant, the ideal loop (its scalar loop is then `scn.simulate`).
pub fn lane_run(
    scn: &Scenario,
    law: &Law<f64, ExpPpf<f64>>,
    signal: &Signal,
    x0: State,
) -> Option<LaneRun<Signal>> {
    if !scn.deploy.is_ideal() {
        return None;
    }
    let BuiltPlant::Oscillator(plant) = &scn.plant else {
        return None;
    };
    (!matches!(law, Law::FirstOrderPpf(_))).then(|| LaneRun {
        plant: *plant,
        law: *law,
        signal: signal.clone(),
        x0,
    })
}

/// [`lane_run`] for a run of `scn.simulate_in_box`: none with an uncertainty box (its
/// runs draw plant parameters or periods).
pub fn lane_run_in_box(
    scn: &Scenario,
    law: &Law<f64, ExpPpf<f64>>,
    signal: &Signal,
    x0: State,
) -> Option<LaneRun<Signal>> {
    if !scn.uncertainty.is_empty() {
        return None;
    }
    lane_run(scn, law, signal, x0)
}

/// The results of `jobs` in order: the lane-able ones stepped in lanes on `isa`
/// (module docs), given to `lane(i, outcome)`; the others (all of them on
/// [`Isa::Scalar`]) from `scalar(i)`. `step`: record the step response too.
pub fn simulate_jobs<T>(
    jobs: &[Job],
    isa: Isa,
    step: bool,
    lane: impl Fn(usize, Outcome) -> T,
    scalar: impl Fn(usize) -> T,
) -> Vec<T> {
    let mut out: Vec<Option<T>> = jobs.iter().map(|_| None).collect();
    if isa != Isa::Scalar {
        let able: Vec<usize> = (0..jobs.len())
            .filter(|&i| jobs.get(i).is_some_and(|j| j.lane.is_some()))
            .collect();
        let mut rest = able.as_slice();
        while let Some(&first) = rest.first() {
            let cfg = jobs.get(first).map(|j| j.cfg);
            let n = rest
                .iter()
                .take(LANES)
                .take_while(|&&i| jobs.get(i).map(|j| j.cfg) == cfg)
                .count()
                .max(1);
            let (group, tail) = rest.split_at(n);
            rest = tail;
            if let Some(done) = run_batch(jobs, group, isa, step) {
                for (&i, o) in group.iter().zip(done) {
                    if let Some(slot) = out.get_mut(i) {
                        *slot = Some(lane(i, o));
                    }
                }
            }
        }
    }
    out.into_iter()
        .enumerate()
        .map(|(i, o)| o.unwrap_or_else(|| scalar(i)))
        .collect()
}

/// Jobs `group` (lane-able, one horizon, at most [`LANES`]) in one batch; `None` when
/// they cannot share lanes (laws of different shapes).
fn run_batch(jobs: &[Job], group: &[usize], isa: Isa, step: bool) -> Option<Vec<Outcome>> {
    let js: Vec<&Job> = group.iter().filter_map(|&i| jobs.get(i)).collect();
    let runs: Vec<LaneRun<Signal>> = js.iter().filter_map(|j| j.lane.clone()).collect();
    let cfg = js.first()?.cfg;
    let batch = Batch::<LANES>::of_signals(&runs, &cfg)?;
    let lanes = |f: &dyn Fn(&Job) -> f64| core::array::from_fn(|l| js.get(l).map_or(1.0, |j| f(j)));
    let mut metrics = LaneMetrics::<LANES>::new(lanes(&|j| j.eps));
    let (stops, steps) = if step {
        let mut rec = (metrics, LaneStep::<LANES>::new(lanes(&|j| j.rho_inf)));
        let stops = simulate_lanes_into(isa, &batch, &mut rec);
        metrics = rec.0;
        (stops, Some(rec.1.finish()))
    } else {
        (simulate_lanes_into(isa, &batch, &mut metrics), None)
    };
    let mut steps = steps.map(IntoIterator::into_iter);
    Some(
        metrics
            .finish()
            .into_iter()
            .zip(stops)
            .take(js.len())
            .map(|(metrics, stop)| Outcome {
                metrics,
                step: steps.as_mut().and_then(Iterator::next),
                stop,
            })
            .collect(),
    )
}
