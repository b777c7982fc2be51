//! A sweep's runs stepped in lanes: the runs of a group (up to [`LANES`] consecutive
//! runs of a chunk) that can share lanes (the oscillator plant, the ideal loop, no
//! drawn plant parameters, a second-order law, one shape and one horizon; any
//! disturbance) are stepped together by [`crate::lanes_batch`]; any other run takes the
//! scalar loop. Each lane's metrics and stop are the scalar loop's bits, so
//! the records, the chunk files, `runs.csv`, `summary.json` and `merge --verify` are
//! the same bytes on every path (`PPSMC_ISA=scalar` forces the scalar loop).

use super::load::{Point, Sweep};
use super::record::{Record, StopCode};
use crate::error::{Error, Result};
use crate::lanes_batch::{Job, simulate_jobs};
use crate::montecarlo::DisturbanceDraw;
use crate::scenario::BuiltPlant;
use ppsmc_core::law::Law;
use ppsmc_core::ppf::ExpPpf;
use ppsmc_sim::lanes::Isa;
use ppsmc_sim::prelude::*;

pub use crate::lanes_batch::{LANES, isa_from_env};

/// A run with its draws, plant, law and disturbance built, ready to simulate.
pub(super) struct Ready<'a> {
    i: u64,
    g: u64,
    r: u64,
    seed: Option<u64>,
    dist: Option<DisturbanceDraw>,
    x0: State,
    params: Vec<(String, f64)>,
    p: &'a Point,
    drawn: Option<BuiltPlant>,
    law: Law<f64, ExpPpf<f64>>,
    signal: Signal,
}

/// A run prepared: its record already (not simulated), or ready to simulate.
pub(super) enum Prep<'a> {
    Done(Box<Record>),
    Ready(Box<Ready<'a>>),
}

impl Sweep {
    /// Run `i`'s draws, plant, law and disturbance (the record itself for a run that
    /// starts outside the envelope).
    pub(super) fn prepare(&self, i: u64) -> Result<Prep<'_>> {
        let m = &self.manifest;
        let g = i / m.runs_per_point;
        let r = i % m.runs_per_point;
        let p = self
            .points
            .get(g as usize)
            .ok_or_else(|| Error::Failed(format!("run {i} is out of range")))?;
        let super::verify::RunDraws {
            x0,
            dist,
            seed,
            params,
        } = super::verify::draws(self, p, r);
        if !p.scn.feasible(&x0) {
            // Outside the envelope at t = 0: reported, not simulated (module docs).
            let mut rec = Record::infeasible(i, g, r, seed, dist, x0);
            rec.params = params.iter().map(|(_, v)| *v).collect();
            return Ok(Prep::Done(Box::new(rec)));
        }
        let drawn = if params.is_empty() {
            None
        } else {
            Some(p.scn.plant_with(&params).map_err(|e| {
                Error::Failed(format!(
                    "building the plant with the drawn parameters of run {i}: {e}"
                ))
            })?)
        };
        let law = p
            .scn
            .law(&p.def.spec, x0)
            .map_err(|e| Error::Failed(format!("building the controller for run {i}: {e}")))?;
        let signal = match &dist {
            Some(d) => d.signal(p.scn.sim.t_end),
            None => p.scn.disturbance.clone(),
        };
        Ok(Prep::Ready(Box::new(Ready {
            i,
            g,
            r,
            seed,
            dist,
            x0,
            params,
            p,
            drawn,
            law,
            signal,
        })))
    }

    /// The records of runs `idx` in order, their lane-able runs stepped in lanes on
    /// `isa` (every run through the scalar loop for [`Isa::Scalar`]).
    pub(super) fn run_group(&self, idx: &[u64], isa: Isa) -> Result<Vec<Record>> {
        let preps = idx
            .iter()
            .map(|&i| self.prepare(i))
            .collect::<Result<Vec<_>>>()?;
        let ready: Vec<&Ready> = preps
            .iter()
            .filter_map(|p| match p {
                Prep::Ready(r) => Some(&**r),
                Prep::Done(_) => None,
            })
            .collect();
        let jobs: Vec<Job> = ready.iter().map(|r| r.job()).collect();
        let mut sims = simulate_jobs(
            &jobs,
            isa,
            true,
            |i, o| ready[i].record(o.metrics, o.step.unwrap_or_default(), &o.stop),
            |i| ready[i].simulate(None),
        )
        .into_iter();
        let mut out = Vec::with_capacity(idx.len());
        for p in preps {
            out.push(match p {
                Prep::Done(r) => *r,
                Prep::Ready(r) => match sims.next() {
                    Some(rec) => rec,
                    None => r.simulate(None),
                },
            });
        }
        Ok(out)
    }
}

impl Ready<'_> {
    /// The run as a job of [`simulate_jobs`]: a lane when it can be one (no drawn
    /// plant parameters, and [`crate::lanes_batch::lane_run`]).
    fn job(&self) -> Job {
        let scn = &self.p.scn;
        Job {
            lane: if self.drawn.is_some() {
                None
            } else {
                crate::lanes_batch::lane_run(scn, &self.law, &self.signal, self.x0)
            },
            cfg: scn.sim,
            eps: self.p.def.spec.gain.eps,
            rho_inf: scn.ppf.rho_inf(),
        }
    }

    /// The run's online recorders: the metrics and the step response.
    fn recorders(&self) -> (MetricsAcc, StepAcc) {
        (
            MetricsAcc::new(self.p.def.spec.gain.eps),
            StepAcc::new(self.p.scn.ppf.rho_inf()),
        )
    }

    /// Simulates the run through the scalar loop (also into `trace`).
    pub(super) fn simulate(&self, trace: Option<&mut Trace>) -> Record {
        let (mut acc, mut step) = self.recorders();
        let (scn, law, signal, x0) = (&self.p.scn, &self.law, &self.signal, self.x0);
        let stop = match (trace, &self.drawn) {
            (Some(t), None) => scn.simulate(law, signal, x0, &mut ((&mut acc, &mut step), t)),
            (None, None) => scn.simulate(law, signal, x0, &mut (&mut acc, &mut step)),
            (Some(t), Some(pl)) => {
                scn.simulate_deployed_on(pl, law, signal, x0, &mut ((&mut acc, &mut step), t))
            }
            (None, Some(pl)) => {
                scn.simulate_deployed_on(pl, law, signal, x0, &mut (&mut acc, &mut step))
            }
        };
        self.record(acc.finish(), step.finish(), &stop)
    }

    /// The run's record from its metrics and stop.
    fn record(&self, mt: Metrics, step: OnlineStep, stop: &Stop) -> Record {
        let (stop, stop_t) = StopCode::of(stop);
        Record {
            index: self.i,
            grid: self.g,
            mc: self.r,
            seed: self.seed,
            dist: self.dist,
            x0: self.x0,
            j_u: mt.j_u,
            j_peak: mt.j_peak,
            j_viol: mt.j_viol,
            iae: mt.iae,
            ise: mt.ise,
            peak_u: mt.peak_u,
            reaching_time: mt.reaching_time,
            chattering: mt.chattering,
            saturated_fraction: mt.saturated_fraction,
            violations: Some(mt.violation_intervals.len() as u64),
            first_violation: mt.violation_intervals.first().map(|iv| iv[0]),
            exited: Some(mt.exited),
            left_envelope_at: mt.left_envelope_at,
            time_outside: mt.time_outside,
            step,
            stop,
            stop_t,
            params: self.params.iter().map(|(_, v)| *v).collect(),
        }
    }
}
