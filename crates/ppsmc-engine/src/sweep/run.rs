//! Running a sweep: the runs of one shard in parallel batches, `runs.csv` streamed in
//! run order, the traces asked for, `summary.json` and `sweep.json`.

use super::file::{E1Draw, Manifest, McDisturbance, McSpec};
use super::load::{Point, Sweep};
use super::record::{Record, StopCode};
use super::runs_csv;
use super::summary::{Summary, summarize};
use crate::error::{Error, Result};
use crate::montecarlo::{DisturbanceDraw, Draw, Sampler};
use crate::output::{create_out_dir, write_json, write_trace};
use ppsmc_sim::prelude::*;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Runs simulated per parallel batch (rows are written after each batch).
const BATCH: usize = 4096;

/// `--shard K/N`: the runs i with i % N == K.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This shard, 0-based.
    pub k: u64,
    /// Number of shards.
    pub n: u64,
}

impl Shard {
    /// The whole sweep (0/1).
    pub const ALL: Shard = Shard { k: 0, n: 1 };

    /// How many of `total` runs this shard holds.
    pub fn runs_of(&self, total: u64) -> u64 {
        if self.k < total {
            (total - self.k).div_ceil(self.n)
        } else {
            0
        }
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| format!("`{s}`: expected K/N, e.g. 0/4"))?;
        let k: u64 = k
            .trim()
            .parse()
            .map_err(|_| format!("`{s}`: K is not a number"))?;
        let n: u64 = n
            .trim()
            .parse()
            .map_err(|_| format!("`{s}`: N is not a number"))?;
        if n == 0 || k >= n {
            return Err(format!("`{s}`: need N >= 1 and 0 <= K < N"));
        }
        Ok(Self { k, n })
    }
}

/// How to run a sweep.
#[derive(Debug, Clone)]
pub struct SweepOptions {
    /// Output folder (created if missing).
    pub out: PathBuf,
    /// Run only this shard (default: all runs).
    pub shard: Option<Shard>,
    /// Worker threads (default: one per core).
    pub threads: Option<usize>,
}

/// Progress of a sweep, told from the worker threads.
pub trait Progress: Sync {
    /// Before the first run: the number of runs of the shard.
    fn start(&self, _runs: u64) {}
    /// `runs` more runs are done.
    fn advance(&self, runs: u64);
    /// After the last run (before the traces and the summary are written).
    fn finish(&self) {}
}

/// No progress reports.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoProgress;

impl Progress for NoProgress {
    fn advance(&self, _runs: u64) {}
}

impl<F: Fn(u64) + Sync> Progress for F {
    fn advance(&self, runs: u64) {
        self(runs);
    }
}

/// What a sweep did; its files are written.
#[derive(Debug, Clone)]
pub struct SweepReport {
    /// Output folder.
    pub out: PathBuf,
    /// Runs simulated (those of the shard).
    pub runs: u64,
    /// Wall time of the runs and `runs.csv`, s.
    pub seconds: f64,
    /// Threads used.
    pub threads: usize,
    /// Runs not simulated because they start outside the envelope.
    pub infeasible: u64,
    /// Runs listed in `traces` (of this shard) with no trace: not simulated.
    pub untraced: Vec<u64>,
    /// `sweep.json` as written (with the shard).
    pub manifest: Manifest,
    /// `summary.json` as written.
    pub summary: Summary,
}

/// Runs a validated sweep and writes `runs.csv`, the traces, `summary.json` and
/// `sweep.json` into `opts.out` (figures are the caller's: see
/// [`figures`](super::figures)).
pub fn run_sweep(
    sweep: &Sweep,
    opts: &SweepOptions,
    progress: &dyn Progress,
) -> Result<SweepReport> {
    let shard = opts.shard.unwrap_or(Shard::ALL);
    let out = opts.out.clone();
    let mut m = sweep.manifest.clone();
    create_out_dir(&out)?;
    let in_shard = shard.runs_of(m.runs_total);
    m.shard = [shard.k, shard.n];
    m.runs_in_shard = in_shard;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads.unwrap_or(0))
        .build()
        .map_err(|e| Error::Failed(format!("starting the worker threads: {e}")))?;
    let threads = pool.current_num_threads();
    progress.start(in_shard);
    let t0 = Instant::now();
    let recs = run_rows(sweep, &m, shard, &pool, &out, progress)?;
    progress.finish();
    let seconds = t0.elapsed().as_secs_f64();
    let infeasible = recs
        .iter()
        .filter(|r| r.stop == StopCode::InfeasibleInitial)
        .count() as u64;
    let mut untraced = Vec::new();
    for &i in &m.traces {
        if i % shard.n == shard.k {
            let mut tr = Trace::default();
            let r = sweep.run_one(i, Some(&mut tr))?;
            if r.stop == StopCode::InfeasibleInitial {
                untraced.push(i);
            } else {
                write_trace(&out.join(format!("trace_{i}.csv")), &tr)?;
            }
        }
    }
    let summary = finish(&out, &m, &recs)?;
    Ok(SweepReport {
        out,
        runs: in_shard,
        seconds,
        threads,
        infeasible,
        untraced,
        manifest: m,
        summary,
    })
}

/// Simulates the shard's runs in batches and streams `runs.csv` (a temporary file in
/// `out`, renamed when complete); returns the records in run order.
fn run_rows(
    sweep: &Sweep,
    m: &Manifest,
    shard: Shard,
    pool: &rayon::ThreadPool,
    out: &Path,
    progress: &dyn Progress,
) -> Result<Vec<Record>> {
    let total = m.runs_total;
    let mut w = runs_csv::RowWriter::create(out, m)?;
    let mut recs: Vec<Record> = Vec::with_capacity(m.runs_in_shard.min(1 << 20) as usize);
    let mut next = shard.k;
    let mut batch: Vec<u64> = Vec::with_capacity(BATCH);
    while next < total {
        batch.clear();
        while next < total && batch.len() < BATCH {
            batch.push(next);
            next += shard.n;
        }
        let res: Vec<Result<Record>> = pool.install(|| {
            batch
                .par_iter()
                .map(|&i| {
                    let r = sweep.run_one(i, None);
                    progress.advance(1);
                    r
                })
                .collect()
        });
        for r in res {
            let r = r?;
            w.write(&r)?;
            recs.push(r);
        }
    }
    w.finish()?;
    Ok(recs)
}

/// Writes summary.json and sweep.json.
pub(super) fn finish(out: &Path, m: &Manifest, recs: &[Record]) -> Result<Summary> {
    let s = summarize(m, recs);
    write_json(&out.join("summary.json"), &s)?;
    write_json(&out.join("sweep.json"), m)?;
    Ok(s)
}

impl Sweep {
    /// Simulates run `i` alone (metrics only, or also into `trace`): the same record as
    /// in a whole sweep's `runs.csv`.
    pub fn run_one(&self, i: u64, trace: Option<&mut Trace>) -> Result<Record> {
        let m = &self.manifest;
        let g = i / m.runs_per_point;
        let r = i % m.runs_per_point;
        let p = self
            .points
            .get(g as usize)
            .ok_or_else(|| Error::Failed(format!("run {i} is out of range")))?;
        let (x0, dist, seed, params) = match &m.monte_carlo {
            Some(mc) => draw_run(mc, p, r),
            None => (p.x0, None, None, Vec::new()),
        };
        if !p.scn.feasible(&x0) {
            // Outside the envelope at t = 0: reported, not simulated (module docs).
            let mut rec = Record::infeasible(i, g, r, seed, dist, x0);
            rec.params = params.iter().map(|(_, v)| *v).collect();
            return Ok(rec);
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
        let owned: Signal;
        let signal = match &dist {
            Some(d) => {
                owned = d.signal(p.scn.sim.t_end);
                &owned
            }
            None => &p.scn.disturbance,
        };
        let mut acc = MetricsAcc::new(p.def.spec.gain.eps);
        let mut step = StepAcc::new(p.scn.ppf.rho_inf());
        let stop = match (trace, &drawn) {
            (Some(t), None) => p
                .scn
                .simulate(&law, signal, x0, &mut ((&mut acc, &mut step), t)),
            (None, None) => p.scn.simulate(&law, signal, x0, &mut (&mut acc, &mut step)),
            (Some(t), Some(pl)) => {
                p.scn
                    .simulate_deployed_on(pl, &law, signal, x0, &mut ((&mut acc, &mut step), t))
            }
            (None, Some(pl)) => {
                p.scn
                    .simulate_deployed_on(pl, &law, signal, x0, &mut (&mut acc, &mut step))
            }
        };
        let mt = acc.finish();
        let (stop, stop_t) = StopCode::of(&stop);
        Ok(Record {
            index: i,
            grid: g,
            mc: r,
            seed,
            dist,
            x0,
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
            step: step.finish(),
            stop,
            stop_t,
            params: params.iter().map(|(_, v)| *v).collect(),
        })
    }
}

/// The Monte Carlo draws of draw `r` at grid point `p`: the initial state, the
/// disturbance and the seed (module docs of [`crate::montecarlo`]).
/// The plant parameters (name, value) are drawn last, so that adding them leaves the
/// other draws of a run unchanged.
#[allow(clippy::type_complexity)]
fn draw_run(
    mc: &McSpec,
    p: &Point,
    r: u64,
) -> (
    State,
    Option<DisturbanceDraw>,
    Option<u64>,
    Vec<(String, f64)>,
) {
    let mut d = Sampler::new(mc.seed).run(r);
    let d_max = p.scn.d_max;
    let dist = match mc.disturbance {
        Some(McDisturbance::Sine {
            amplitude,
            omega,
            phase,
        }) => Some(d.sine(
            amplitude.unwrap_or(Draw::Uniform([0.0, d_max])),
            omega.unwrap_or(Draw::Fixed(p.base_omega.unwrap_or(0.0))),
            phase.unwrap_or(Draw::Uniform([0.0, std::f64::consts::TAU])),
        )),
        Some(McDisturbance::Random { bound, tau }) => Some(d.random(
            bound.unwrap_or(Draw::Fixed(d_max)),
            tau.unwrap_or(Draw::Fixed(0.05)),
        )),
        None => None,
    };
    let mut x0 = p.x0;
    if let Some(init) = mc.initial {
        if let Some(e1) = init.e1 {
            x0[0] = match e1 {
                E1Draw::Fixed(v) => v,
                E1Draw::Uniform(range) => d.uniform(range),
                E1Draw::Envelope { envelope } => d.envelope(envelope, p.scn.ppf.rho0()),
            };
        }
        if let Some(e2) = init.e2 {
            x0[1] = d.draw(e2);
        }
    }
    let params = mc.plant.as_ref().map_or_else(Vec::new, |pl| {
        pl.params
            .iter()
            .map(|(name, draw)| (name.clone(), d.draw(*draw)))
            .collect()
    });
    (x0, dist, Some(d.seed()), params)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_parses_and_rejects() {
        assert_eq!("1/4".parse::<Shard>(), Ok(Shard { k: 1, n: 4 }));
        assert!("4/4".parse::<Shard>().is_err());
        assert!("0/0".parse::<Shard>().is_err());
        assert!("x".parse::<Shard>().is_err());
    }
}
