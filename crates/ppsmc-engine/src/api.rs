//! Entry points for the bindings (the Python module `ppsmc`): a scenario from text with
//! the checks of `ppsmc run`, a sweep run in memory, and the laws built from plain
//! parameters and stepped over whole arrays. Each is a thin composition of the engines
//! above; the bindings only convert values and errors.

use crate::error::{Error, Result};
use crate::scenario::Scenario;
use crate::sweep::{Manifest, Progress, Summary, Sweep, SweepOptions, run_sweep};
use indexmap::IndexMap;
use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::Trace;
use std::path::Path;

/// Parses and validates scenario `text` (errors name `source`) with the checks of
/// [`crate::run::load`]: at most [`MAX_TRACE_STEPS`] steps, outputs that do not collide
/// and at least one feasible initial condition. The same errors as `ppsmc run FILE`.
pub fn scenario_for_run(text: &str, source: &str) -> Result<Scenario> {
    let scn = Scenario::from_text(text, source)?;
    crate::run::check_runnable(source, &scn)?;
    Ok(scn)
}

/// One column of `runs.csv`, typed.
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    /// An integer column (`index`, `grid_point`, `mc_run`, and `seed`, `d_seed`,
    /// `violation_intervals` when no cell is empty), exact.
    UInt(Vec<u64>),
    /// A number column; an empty cell (absent value) is NaN.
    Float(Vec<f64>),
    /// The `stop` column.
    Text(Vec<String>),
}

/// A sweep run in memory: `runs.csv` as columns, `summary.json` and `sweep.json`.
#[derive(Debug, Clone)]
pub struct SweepTable {
    /// The columns of `runs.csv`, in its order, one entry per run.
    pub columns: IndexMap<String, Column>,
    /// `summary.json`.
    pub summary: Summary,
    /// `sweep.json`.
    pub manifest: Manifest,
    /// Wall time of the runs, s.
    pub seconds: f64,
    /// Worker threads used.
    pub threads: usize,
    /// `(run index, trace)` of the runs listed in the sweep file's `traces` (those
    /// simulated: a run outside the envelope at t = 0 has none).
    pub traces: Vec<(u64, Trace)>,
}

/// Loads and runs the sweep file `path` on `threads` worker threads (default: one per
/// core; a pool of its own) and returns its tables. The files of [`run_sweep`] go to a
/// temporary folder that is removed afterwards, so the columns are `runs.csv` as the
/// command writes it (the same for any thread count), read back. The traces the sweep
/// file asks for are simulated again into memory.
pub fn sweep_table(
    path: &Path,
    threads: Option<usize>,
    progress: &dyn Progress,
) -> Result<SweepTable> {
    let sweep = Sweep::load(path)?;
    let tmp = tempfile::tempdir().map_err(|e| Error::io(std::env::temp_dir(), e))?;
    let opts = SweepOptions {
        out: tmp.path().to_path_buf(),
        shard: None,
        threads,
        resume: false,
    };
    let report = run_sweep(&sweep, &opts, progress)?;
    let csv_path = tmp.path().join("runs.csv");
    let text = std::fs::read_to_string(&csv_path).map_err(|e| Error::io(&csv_path, e))?;
    let columns = columns_of(&text).map_err(|e| Error::Failed(format!("reading runs.csv: {e}")))?;
    let mut traces = Vec::new();
    for &i in &report.manifest.traces {
        if !report.untraced.contains(&i) {
            // The same run again (a run is a pure function of its index).
            let mut tr = Trace::default();
            sweep.run_one(i, Some(&mut tr))?;
            traces.push((i, tr));
        }
    }
    Ok(SweepTable {
        columns,
        summary: report.summary,
        manifest: report.manifest,
        seconds: report.seconds,
        threads: report.threads,
        traces,
    })
}

/// Columns that hold integers.
const INT_COLUMNS: [&str; 6] = [
    "index",
    "grid_point",
    "mc_run",
    "seed",
    "d_seed",
    "violation_intervals",
];

/// `runs.csv` text as typed columns (see [`Column`]).
fn columns_of(text: &str) -> std::result::Result<IndexMap<String, Column>, csv::Error> {
    let mut rd = csv::Reader::from_reader(text.as_bytes());
    let header: Vec<String> = rd.headers()?.iter().map(String::from).collect();
    let mut cells: Vec<Vec<String>> = vec![Vec::new(); header.len()];
    for row in rd.records() {
        for (col, cell) in cells.iter_mut().zip(row?.iter()) {
            col.push(cell.to_string());
        }
    }
    Ok(header
        .into_iter()
        .zip(cells)
        .map(|(name, col)| {
            let typed = typed_column(&name, col);
            (name, typed)
        })
        .collect())
}

fn typed_column(name: &str, col: Vec<String>) -> Column {
    if name == "stop" {
        return Column::Text(col);
    }
    if INT_COLUMNS.contains(&name) {
        let ints: Option<Vec<u64>> = col.iter().map(|c| c.parse().ok()).collect();
        if let Some(v) = ints {
            return Column::UInt(v);
        }
    }
    Column::Float(col.iter().map(|c| c.parse().unwrap_or(f64::NAN)).collect())
}

/// A law from plain parameters, for the user's own simulation loops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawSpec {
    /// Which law.
    pub kind: LawKind,
    /// The exponential performance function rho(t) = (rho0 - rho_inf) e^{-lambda t} +
    /// rho_inf.
    pub ppf: ExpPpfConfig<f64>,
    /// Surface slope c (ignored by the first-order law).
    pub c: f64,
    /// The hybrid gain.
    pub gain: HybridGainConfig<f64>,
    /// The sign function.
    pub sign: SignFn<f64>,
    /// The actuator limit.
    pub u_max: Option<f64>,
}

impl LawSpec {
    /// Validates the parameters and builds the law (the rules of a scenario's
    /// controller, with the core's messages).
    pub fn build(&self) -> Result<Law<f64, ExpPpf<f64>>, ConfigError> {
        let ppf = ExpPpf::new(self.ppf)?;
        let cfg = LawConfig::new(self.gain)
            .with_sign(self.sign)
            .with_u_max(self.u_max);
        Law::new(self.kind, ppf, self.c, cfg)
    }
}

/// The outputs of [`step_many`], one entry per step.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepColumns {
    /// The command applied (after saturation).
    pub u: Vec<f64>,
    /// The command before saturation.
    pub u_unsat: Vec<f64>,
    /// The sliding variable.
    pub s: Vec<f64>,
    /// xi, NaN where the law does not compute it.
    pub xi: Vec<f64>,
    /// rho(t).
    pub rho: Vec<f64>,
    /// G_hyb.
    pub gain: Vec<f64>,
    /// Gain region code (0 inner, 1 outer).
    pub region: Vec<u8>,
    /// Whether the command was saturated.
    pub saturated: Vec<bool>,
}

/// A step of [`step_many`] that failed: its index and why.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("step {index}: {error}")]
pub struct StepManyError {
    /// The 0-based index of the failed step (the steps before it were taken).
    pub index: usize,
    /// Why it failed.
    pub error: StepError,
}

/// Steps `law` over the measurements in order with ONE running `state` (as a
/// simulation loop does: the state after step k is the state of step k + 1), exactly
/// as the same sequence of single steps. Stops at the first failed step.
pub fn step_many<C: Controller<f64>>(
    law: &C,
    state: &mut LawState<f64>,
    measurements: impl ExactSizeIterator<Item = Measurement<f64>>,
) -> std::result::Result<StepColumns, StepManyError> {
    let n = measurements.len();
    let mut out = StepColumns {
        u: Vec::with_capacity(n),
        u_unsat: Vec::with_capacity(n),
        s: Vec::with_capacity(n),
        xi: Vec::with_capacity(n),
        rho: Vec::with_capacity(n),
        gain: Vec::with_capacity(n),
        region: Vec::with_capacity(n),
        saturated: Vec::with_capacity(n),
    };
    for (index, m) in measurements.enumerate() {
        let o = law
            .step(state, &m)
            .map_err(|error| StepManyError { index, error })?;
        out.u.push(o.u);
        out.u_unsat.push(o.u_unsat);
        out.s.push(o.s);
        out.xi.push(o.xi.unwrap_or(f64::NAN));
        out.rho.push(o.rho);
        out.gain.push(o.gain);
        out.region.push(o.region.code());
        out.saturated.push(o.saturated);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn typed_columns() {
        let t = "index,seed,x,stop\n0,18446744073709551615,,horizon\n1,3,1.5,envelope_left\n";
        let c = columns_of(t).unwrap();
        assert_eq!(c["index"], Column::UInt(vec![0, 1]));
        assert_eq!(c["seed"], Column::UInt(vec![u64::MAX, 3]));
        match &c["x"] {
            Column::Float(v) => assert!(v[0].is_nan() && v[1] == 1.5),
            other => panic!("{other:?}"),
        }
        assert_eq!(
            c["stop"],
            Column::Text(vec!["horizon".into(), "envelope_left".into()])
        );
    }

    #[test]
    fn text_scenario_has_the_run_checks() {
        let text = crate::scenario::builtin("paper-second-order").unwrap();
        assert!(scenario_for_run(text, "x.toml").is_ok());
        let long = text.replace("dt = 0.001", "dt = 0.000001");
        let Err(e) = scenario_for_run(&long, "x.toml") else {
            panic!("a trace longer than the limit was accepted");
        };
        assert!(
            e.to_string()
                .starts_with("x.toml: key `sim.dt`: t_end / dt"),
            "{e}"
        );
    }

    #[test]
    fn step_many_is_a_loop_of_steps() {
        use ppsmc_core::paper;
        let spec = LawSpec {
            kind: LawKind::PpfBarrier,
            ppf: paper::ppf().unwrap().config(),
            c: paper::C,
            gain: paper::gain(),
            sign: SignFn::Smooth { delta: 0.01 },
            u_max: Some(paper::U_MAX),
        };
        // The same law as the core's paper law.
        assert_eq!(
            spec.build().unwrap(),
            paper::law(LawKind::PpfBarrier).unwrap()
        );
        let law = spec.build().unwrap();
        let ms: Vec<Measurement<f64>> = (0..50)
            .map(|k| Measurement::second_order(k as f64 * 0.01, 2.0 - 0.03 * k as f64, -0.3))
            .collect();
        let mut st = LawState::default();
        let many = step_many(&law, &mut st, ms.iter().copied()).unwrap();
        let mut st1 = LawState::default();
        for (k, m) in ms.iter().enumerate() {
            let o = law.step(&mut st1, m).unwrap();
            assert_eq!(o.u.to_bits(), many.u[k].to_bits());
            assert_eq!(o.rho.to_bits(), many.rho[k].to_bits());
        }
        assert_eq!(st, st1);
        let bad = [Measurement::second_order(0.0, 3.0, 0.0)];
        let e = step_many(&law, &mut LawState::default(), bad.into_iter()).unwrap_err();
        assert_eq!(e.index, 0);
    }
}
