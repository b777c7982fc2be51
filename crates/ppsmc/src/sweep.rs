//! `ppsmc sweep SWEEP.toml` and `ppsmc merge`: parameter grids and Monte Carlo runs of
//! one controller of a scenario, in parallel, keeping only the metrics of each run.
//!
//! # The sweep file
//!
//! ```toml
//! name = "c-lambda"                  # optional; default: the file's stem
//! base = "../paper-second-order.toml" # a built-in scenario name, or a path relative
//!                                    # to this file
//! controller = "ppf"                 # the key of one controller of the base
//! traces = [0, 17]                   # runs whose full trace is written (default none)
//!
//! [grid]                             # any numeric key path of the base scenario
//! "controllers.ppf.c" = [0.5, 1.0, 2.0]
//! "ppf.lambda" = { linspace = [0.5, 3.0, 11] }   # also { logspace = [lo, hi, n] }
//!
//! [monte_carlo]
//! runs = 1000                        # runs per grid point
//! seed = 42
//! # Each value: a number (fixed) or [lo, hi] (uniform). Defaults: amplitude uniform in
//! # [0, d_max] (d_max: the base disturbance's bound, which the controller is designed
//! # for), omega the base sine's, phase uniform in [0, 2 pi].
//! disturbance = { kind = "sine", amplitude = [0.0, 0.25], omega = [5.0, 20.0] }
//! # or { kind = "random", bound = 0.25, tau = [0.02, 0.2] }: a seeded random signal
//! # e1 (alias x): number, [lo, hi], or { envelope = f }: uniform in [-f rho0, f rho0].
//! initial = { e1 = { envelope = 0.9 }, e2 = [-0.5, 0.5] }
//!
//! [plot]
//! metric = "J_viol"                  # J_u, J_peak, J_viol, IAE, ISE or peak_u
//! stat = "median"                    # heat map cell: median, mean, min or max
//! ```
//!
//! Grid values are written into the base scenario's parsed TOML tree before it is
//! validated, so every rule of a scenario file holds at every grid point (a point that
//! breaks one is an error naming the point and the key). Path parts are separated by
//! `.`; a number indexes an array (`"initial.0.0"` is e1(0)). `linspace` and `logspace`
//! give n points with the endpoints exact; logspace point i is
//! `lo * (hi/lo)^(i/(n-1))`, a value within 4 ulps of a power of ten being that power
//! (`logspace = [0.1, 10, 5]` is 0.1, 0.316227766016838, 1, 3.1622776601683795, 10). A
//! grid key that the base scenario does not have and a scenario cannot have (a typo such
//! as `controllers.ppf.cc`) is an error naming the sweep file and the grid key.
//!
//! # The initial state of a run
//!
//! Every run starts from the base scenario's **first** initial condition, `initial.0`
//! (after the grid's substitution); the `initial` draws of `[monte_carlo]` replace its
//! e1(0) and/or e2(0). The further initial conditions of the base are not used, so a grid
//! axis on `initial.K` with K > 0 is an error (exit 2). A run whose initial state lies
//! outside the envelope (|e1(0)| >= rho0, possible when the base sets
//! `allow_infeasible_initial = true`) is not simulated and no other initial condition is
//! picked instead: its row has `stop = infeasible_initial`, its `e1_0`, `e2_0` and draws,
//! and empty metrics; it counts in `runs` and `stops` of `summary.json` but not in
//! `completed`, `envelope_held` or any metric, and no trace is written for it. `ppsmc
//! sweep` says on stderr how many runs were not simulated.
//!
//! A sweep with neither grid axes nor `[monte_carlo]` is one run of the base scenario (a
//! note on stderr says so).
//!
//! # Runs, seeds and determinism
//!
//! With G grid points (the product of the axes, the last axis varying fastest) and R
//! Monte Carlo runs per point (R = 1 without `[monte_carlo]`), run `i` in `0..G*R` is
//! grid point `i / R`, Monte Carlo draw `r = i % R`. Its random draws come from ChaCha8
//! seeded with `splitmix64(seed ^ splitmix64(r))`, the `seed` column of `runs.csv`: the
//! same draw `r` at every grid point (common random numbers, so differences between grid
//! points come from the parameters), and every run can be replayed alone. No state is
//! shared between runs, so `runs.csv` is byte-identical for any `--threads` and any
//! `--shard`; rows are written in run order.
//!
//! # Output
//!
//! - `runs.csv`: `index,grid_point,mc_run,<one column per axis>,seed,<draws>,e1_0,e2_0,`
//!   `J_u,J_peak,J_viol,IAE,ISE,peak_u,reaching_time,chattering,saturated_fraction,`
//!   `violation_intervals,first_violation_t,stop,stop_t` (first-order plants: e1_0 is
//!   x(0), e2_0 is 0). `<draws>` are
//!   `d_amplitude,d_omega,d_phase` (sine) or `d_bound,d_tau,d_seed` (random). Numbers in
//!   Rust's shortest round-trip form; an absent value (no seed, never reached, horizon
//!   reached) is empty, never NaN. `stop` is `horizon`, `envelope_left`, `non_finite`,
//!   `input_gain_too_small` or `infeasible_initial` (not simulated, empty metrics);
//!   metrics of a run that stopped early cover its duration.
//! - `summary.json`: overall and per grid point, and for each axis per value: runs,
//!   completed runs, runs with the envelope held (horizon reached and J_viol = 0), stop
//!   reasons, and min / median / mean / max of each metric; and the worst case (largest
//!   value, lowest index on ties) of each metric with its parameters and draws.
//! - `sweep.json`: the resolved definition, its fingerprint, the shard.
//! - `summary.png` / `.svg`: `plot.metric` against the axis (median line, min..max band)
//!   for one axis, a heat map of `plot.stat` for two; for three or more, one line figure
//!   per axis (`summary_<k>.png`, aggregated over the other axes).
//! - `trace_<index>.csv` for the runs listed in `traces`.
//!
//! # Sharding on a cluster
//!
//! `--shard K/N` runs the indices `i` with `i % N == K`; `ppsmc merge` joins the shard
//! folders into the `runs.csv`, `summary.json` and figure that one unsharded run gives
//! (it checks that every shard is of the same sweep and that together they cover every
//! run exactly once, and refuses a `runs.csv` row that is cut short, has a number that
//! is not finite such as `nan`, or an axis value that is not its grid point's, naming the
//! file, the run and the column; `--out` must not be one of the shard folders). A Slurm
//! job array:
//!
//! ```sh
//! #!/bin/bash
//! #SBATCH --array=0-15
//! #SBATCH --cpus-per-task=4
//! ppsmc sweep sweep.toml --shard ${SLURM_ARRAY_TASK_ID}/16 \
//!     --threads ${SLURM_CPUS_PER_TASK} --out shards/${SLURM_ARRAY_TASK_ID}
//! ```
//!
//! then, after the array (`sbatch --dependency=afterok:<jobid>`):
//! `ppsmc merge shards/* --out merged`.

use crate::output::{write_atomic, write_json, write_trace};
use crate::plots;
use crate::run_cmd::file_safe;
use crate::scenario::{self, ControllerDef, Scenario, ScenarioError, ScenarioFile};
use anyhow::{Context, Result, anyhow};
use indexmap::IndexMap;
use ppsmc_sim::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Format tag of `sweep.json`.
pub const FORMAT: &str = "ppsmc-sweep-1";
/// At most this many runs in one sweep.
pub const MAX_RUNS: u64 = 1_000_000_000_000;
/// At most this many grid points (each is a validated scenario held in memory).
pub const MAX_GRID_POINTS: u64 = 100_000;
/// Runs simulated per parallel batch (rows are written after each batch).
const BATCH: usize = 4096;

// ---------------------------------------------------------------------------------------
// The sweep file
// ---------------------------------------------------------------------------------------

/// A sweep file as written.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// Name (default: the file's stem).
    #[serde(default)]
    pub name: Option<String>,
    /// What the sweep asks.
    #[serde(default)]
    pub description: String,
    /// A built-in scenario name or a path relative to the sweep file.
    pub base: String,
    /// The controller (key in the base's `[controllers]`).
    pub controller: String,
    /// Axes: key path -> list, `{ linspace = [lo, hi, n] }` or `{ logspace = [lo, hi, n] }`.
    #[serde(default)]
    pub grid: IndexMap<String, toml::Value>,
    /// Monte Carlo draws per grid point.
    #[serde(default)]
    pub monte_carlo: Option<McSpec>,
    /// Run indices whose full trace is written.
    #[serde(default)]
    pub traces: Vec<u64>,
    /// The summary figure.
    #[serde(default)]
    pub plot: PlotSpec,
}

/// Monte Carlo settings.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct McSpec {
    /// Runs per grid point (>= 1).
    pub runs: u64,
    /// Sweep seed (default 0).
    #[serde(default)]
    pub seed: u64,
    /// Random disturbance (default: the base disturbance, unchanged).
    #[serde(default)]
    pub disturbance: Option<McDisturbance>,
    /// Random initial state (default: the base's first initial condition).
    #[serde(default)]
    pub initial: Option<McInitial>,
}

/// A number (fixed) or `[lo, hi]` (uniform).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(untagged, expecting = "a number, or [lo, hi] for a uniform draw")]
pub enum Draw {
    /// A fixed value.
    Fixed(f64),
    /// Uniform in [lo, hi].
    Uniform([f64; 2]),
}

impl Draw {
    fn range(self) -> [f64; 2] {
        match self {
            Draw::Fixed(v) => [v, v],
            Draw::Uniform(r) => r,
        }
    }
}

/// The random disturbance of a Monte Carlo run.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum McDisturbance {
    /// amplitude sin(omega t + phase).
    Sine {
        /// Default: uniform in [0, d_max].
        #[serde(default)]
        amplitude: Option<Draw>,
        /// rad/s; default: the base sine's.
        #[serde(default)]
        omega: Option<Draw>,
        /// rad; default: uniform in [0, 2 pi].
        #[serde(default)]
        phase: Option<Draw>,
    },
    /// A seeded random signal (knots every tau, uniform in [-bound, bound]).
    Random {
        /// Default: d_max.
        #[serde(default)]
        bound: Option<Draw>,
        /// s; default 0.05.
        #[serde(default)]
        tau: Option<Draw>,
    },
}

/// e1(0): a number, `[lo, hi]`, or `{ envelope = f }`.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(
    untagged,
    expecting = "a number, [lo, hi] for a uniform draw, or { envelope = f } with 0 < f < 1"
)]
pub enum E1Draw {
    /// A fixed value.
    Fixed(f64),
    /// Uniform in [lo, hi].
    Uniform([f64; 2]),
    /// Uniform in [-f rho0, f rho0], 0 < f < 1.
    Envelope {
        /// The fraction f of rho0.
        envelope: f64,
    },
}

/// The random initial state of a Monte Carlo run.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct McInitial {
    /// e1(0) (x(0) for first-order plants); default the base's.
    #[serde(default, alias = "x")]
    pub e1: Option<E1Draw>,
    /// e2(0); default the base's.
    #[serde(default)]
    pub e2: Option<Draw>,
}

/// A metric of a run.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
pub enum MetricName {
    /// J_u.
    #[serde(rename = "J_u")]
    JU,
    /// J_peak.
    #[serde(rename = "J_peak")]
    JPeak,
    /// J_viol.
    #[default]
    #[serde(rename = "J_viol")]
    JViol,
    /// IAE.
    #[serde(rename = "IAE")]
    Iae,
    /// ISE.
    #[serde(rename = "ISE")]
    Ise,
    /// peak |u|.
    #[serde(rename = "peak_u")]
    PeakU,
}

/// The metrics aggregated in `summary.json`, in order.
pub const METRICS: [MetricName; 6] = [
    MetricName::JU,
    MetricName::JPeak,
    MetricName::JViol,
    MetricName::Iae,
    MetricName::Ise,
    MetricName::PeakU,
];

impl MetricName {
    /// The column name.
    pub const fn name(self) -> &'static str {
        match self {
            MetricName::JU => "J_u",
            MetricName::JPeak => "J_peak",
            MetricName::JViol => "J_viol",
            MetricName::Iae => "IAE",
            MetricName::Ise => "ISE",
            MetricName::PeakU => "peak_u",
        }
    }
    fn of(self, r: &Record) -> f64 {
        match self {
            MetricName::JU => r.j_u,
            MetricName::JPeak => r.j_peak,
            MetricName::JViol => r.j_viol,
            MetricName::Iae => r.iae,
            MetricName::Ise => r.ise,
            MetricName::PeakU => r.peak_u,
        }
    }
}

/// A statistic of a group of runs.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum Stat {
    /// The median.
    #[default]
    Median,
    /// The mean.
    Mean,
    /// The smallest value.
    Min,
    /// The largest value (worst case).
    Max,
}

/// The summary figure.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct PlotSpec {
    /// Metric plotted (default J_viol).
    #[serde(default)]
    pub metric: MetricName,
    /// Statistic of a heat-map cell (default median).
    #[serde(default)]
    pub stat: Stat,
}

/// One grid axis.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Axis {
    /// Key path in the base scenario.
    pub key: String,
    /// The values, in order.
    pub values: Vec<f64>,
}

/// The resolved definition of a sweep (`sweep.json`); shards of one sweep agree on all of
/// it but `shard` and `runs_in_shard`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Manifest {
    /// [`FORMAT`].
    pub format: String,
    /// Sweep name.
    pub name: String,
    /// What it asks.
    pub description: String,
    /// The base as written in the sweep file.
    pub base: String,
    /// The base scenario's name.
    pub scenario: String,
    /// FNV-1a 64 of the base scenario's text, hex.
    pub base_fingerprint: String,
    /// The controller.
    pub controller: String,
    /// Grid axes.
    pub axes: Vec<Axis>,
    /// Monte Carlo settings.
    pub monte_carlo: Option<McSpec>,
    /// Runs with traces.
    pub traces: Vec<u64>,
    /// The figure.
    pub plot: PlotSpec,
    /// Grid points.
    pub grid_points: u64,
    /// Runs per grid point.
    pub runs_per_point: u64,
    /// All runs of the sweep.
    pub runs_total: u64,
    /// Design bound d_max of the base disturbance (at the first grid point).
    pub d_max: f64,
    /// FNV-1a 64 of everything above, hex.
    pub fingerprint: String,
    /// `[K, N]`: this folder holds the runs i with i % N == K.
    pub shard: [u64; 2],
    /// Runs in this folder.
    pub runs_in_shard: u64,
}

fn fnv1a(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// SplitMix64's finaliser.
pub fn splitmix64(z: u64) -> u64 {
    let mut z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of Monte Carlo draw `r` of a sweep with seed `seed`.
pub fn run_seed(seed: u64, r: u64) -> u64 {
    splitmix64(seed ^ splitmix64(r))
}

// ---------------------------------------------------------------------------------------
// Loading and validating
// ---------------------------------------------------------------------------------------

/// One grid point: its validated scenario and the controller.
struct Point {
    scn: Scenario,
    def: ControllerDef,
    x0: State,
    /// Sine omega of the base disturbance, if it is a sine.
    base_omega: Option<f64>,
}

/// A validated sweep, ready to run.
pub struct Sweep {
    /// The resolved definition (shard 0/1 until run).
    pub manifest: Manifest,
    points: Vec<Point>,
}

struct Ctx<'a> {
    text: &'a str,
    source: &'a str,
}

impl Ctx<'_> {
    fn err(&self, parts: &[&str], message: impl Into<String>) -> ScenarioError {
        ScenarioError {
            source_name: self.source.into(),
            key: Some(
                parts
                    .iter()
                    .map(|p| {
                        if p.contains('.') || p.contains(' ') {
                            format!("\"{p}\"")
                        } else {
                            (*p).to_string()
                        }
                    })
                    .collect::<Vec<_>>()
                    .join("."),
            ),
            line: scenario::line_of_parts(self.text, parts),
            message: message.into(),
        }
    }
}

fn axis_values(ctx: &Ctx<'_>, key: &str, v: &toml::Value) -> Result<Vec<f64>, ScenarioError> {
    let num = |v: &toml::Value| match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    };
    let bad = |m: &str| ctx.err(&["grid", key], m.to_string());
    let values = match v {
        toml::Value::Array(a) => a
            .iter()
            .map(|x| num(x).ok_or_else(|| bad("grid values must be numbers")))
            .collect::<Result<Vec<_>, _>>()?,
        toml::Value::Table(t) if t.len() == 1 => {
            let (kind, spec) = t.iter().next().ok_or_else(|| bad("empty table"))?;
            let arr = spec.as_array().filter(|a| a.len() == 3);
            let Some(arr) = arr else {
                return Err(bad(&format!("{kind} takes [lo, hi, n]")));
            };
            let lo = arr.first().and_then(num);
            let hi = arr.get(1).and_then(num);
            let n = arr.get(2).and_then(toml::Value::as_integer);
            let (Some(lo), Some(hi), Some(n)) = (lo, hi, n) else {
                return Err(bad(&format!(
                    "{kind} takes [lo, hi, n] with numbers lo, hi and an integer n"
                )));
            };
            if !(1..=1_000_000).contains(&n) {
                return Err(bad("n must be between 1 and 1000000"));
            }
            let n = n as usize;
            let frac = |i: usize| {
                if n == 1 {
                    0.0
                } else {
                    i as f64 / (n - 1) as f64
                }
            };
            match kind.as_str() {
                "linspace" => (0..n)
                    .map(|i| {
                        if i + 1 == n && n > 1 {
                            hi
                        } else {
                            lo + (hi - lo) * frac(i)
                        }
                    })
                    .collect(),
                "logspace" => {
                    if !(lo > 0.0 && hi > 0.0) {
                        return Err(bad("logspace needs lo > 0 and hi > 0"));
                    }
                    let ratio = hi / lo;
                    (0..n)
                        .map(|i| {
                            if i == 0 {
                                lo
                            } else if i + 1 == n {
                                hi
                            } else {
                                snap_power_of_ten(lo * ratio.powf(frac(i)))
                            }
                        })
                        .collect()
                }
                other => {
                    return Err(bad(&format!(
                        "unknown axis kind `{other}`; use a list, {{ linspace = [lo, hi, n] }} or {{ logspace = [lo, hi, n] }}"
                    )));
                }
            }
        }
        _ => {
            return Err(bad(
                "an axis is a list of numbers, { linspace = [lo, hi, n] } or { logspace = [lo, hi, n] }",
            ));
        }
    };
    if values.is_empty() {
        return Err(bad("an axis needs at least one value"));
    }
    if let Some(v) = values.iter().find(|v| !v.is_finite()) {
        return Err(bad(&format!("grid values must be finite, got {v}")));
    }
    Ok(values)
}

/// `v`, or the power of ten within 4 ulps of it (rounding noise of a logspace point).
fn snap_power_of_ten(v: f64) -> f64 {
    if !(v.is_finite() && v > 0.0) {
        return v;
    }
    let k = v.log10().round();
    // The double nearest 10^k, from its decimal text (powi would round twice).
    let Ok(p) = format!("1e{k}").parse::<f64>() else {
        return v;
    };
    if !(p.is_finite() && p > 0.0) {
        return v;
    }
    let ulp = f64::from_bits(p.to_bits() + 1) - p;
    if (v - p).abs() <= 4.0 * ulp { p } else { v }
}

/// Writes `v` at `path` (parts split at `.`, numbers index arrays) in a parsed scenario;
/// `Ok(true)` when the last key was not in the base and was added.
fn set_path(root: &mut toml::Table, key: &str, v: f64) -> Result<bool, String> {
    let parts: Vec<&str> = key.split('.').collect();
    let Some((last, init)) = parts.split_last() else {
        return Err("empty key path".into());
    };
    let mut cur: &mut toml::Value = root
        .get_mut(init.first().copied().unwrap_or(last))
        .ok_or_else(|| {
            format!(
                "the base scenario has no key `{}`",
                parts.first().unwrap_or(&"")
            )
        })?;
    if init.is_empty() {
        return set_leaf_value(cur, key, v).map(|()| false);
    }
    for (i, p) in init.iter().enumerate().skip(1) {
        let here = parts.get(..=i).unwrap_or(&[]).join(".");
        cur = match cur {
            toml::Value::Table(t) => t
                .get_mut(*p)
                .ok_or_else(|| format!("the base scenario has no key `{here}`"))?,
            toml::Value::Array(a) => p
                .parse::<usize>()
                .ok()
                .and_then(|i| a.get_mut(i))
                .ok_or_else(|| format!("`{here}`: no such array element"))?,
            _ => return Err(format!("`{here}`: not a table or array")),
        };
    }
    match cur {
        toml::Value::Table(t) => match t.get_mut(*last) {
            Some(leaf) => set_leaf_value(leaf, key, v).map(|()| false),
            None => {
                t.insert((*last).to_string(), toml::Value::Float(v));
                Ok(true)
            }
        },
        toml::Value::Array(a) => {
            let leaf = last
                .parse::<usize>()
                .ok()
                .and_then(|i| a.get_mut(i))
                .ok_or_else(|| format!("`{key}`: no such array element"))?;
            set_leaf_value(leaf, key, v).map(|()| false)
        }
        _ => Err(format!("`{}`: not a table or array", init.join("."))),
    }
}

fn set_leaf_value(leaf: &mut toml::Value, key: &str, v: f64) -> Result<(), String> {
    match leaf {
        toml::Value::Float(f) => {
            *f = v;
            Ok(())
        }
        toml::Value::Integer(i) => {
            if v.fract() == 0.0 && v.abs() < 9.0e15 {
                *i = v as i64;
            } else {
                *leaf = toml::Value::Float(v);
            }
            Ok(())
        }
        other => Err(format!(
            "`{key}` is not a number in the base scenario (it is a {})",
            other.type_str()
        )),
    }
}

fn describe_point(axes: &[Axis], idx: &[usize]) -> String {
    axes.iter()
        .zip(idx)
        .map(|(a, &i)| {
            format!(
                "{} = {}",
                a.key,
                a.values.get(i).copied().unwrap_or(f64::NAN)
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Per-axis indices of grid point `g` (last axis fastest).
fn grid_indices(axes: &[Axis], mut g: u64) -> Vec<usize> {
    let mut idx = vec![0usize; axes.len()];
    for (a, slot) in axes.iter().zip(idx.iter_mut()).rev() {
        let n = a.values.len() as u64;
        *slot = (g % n) as usize;
        g /= n;
    }
    idx
}

fn check_draw(
    ctx: &Ctx<'_>,
    parts: &[&str],
    d: Draw,
    rule: impl Fn(f64) -> bool,
    what: &str,
) -> Result<(), ScenarioError> {
    let [lo, hi] = d.range();
    if !(lo.is_finite() && hi.is_finite()) {
        return Err(ctx.err(parts, "values must be finite"));
    }
    if lo > hi {
        return Err(ctx.err(parts, format!("range [{lo}, {hi}] has lo > hi")));
    }
    if !(rule(lo) && rule(hi)) {
        return Err(ctx.err(parts, format!("values must be {what}")));
    }
    Ok(())
}

impl Sweep {
    /// Reads and validates a sweep file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let source = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
            source_name: source.clone(),
            key: None,
            line: None,
            message: format!("cannot read sweep file ({e})"),
        })?;
        let default_name = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("sweep")
            .to_string();
        Self::from_text(&text, &source, path.parent(), &default_name)
    }

    /// Parses and validates sweep text; `dir` resolves a relative `base`.
    pub fn from_text(
        text: &str,
        source: &str,
        dir: Option<&Path>,
        default_name: &str,
    ) -> Result<Self, ScenarioError> {
        let ctx = Ctx { text, source };
        let file: SweepFile = toml::from_str(text).map_err(|e| {
            let (key, line) = scenario::locate_error(text, &e);
            let mut message = e.message().trim().to_string();
            if looks_like_scenario(text) {
                message.push_str(
                    "; this looks like a scenario file: `ppsmc run` runs scenarios, a sweep \
                     file has `base`, `controller`, [grid] and/or [monte_carlo] (see \
                     docs/sweeps.md)",
                );
            }
            ScenarioError {
                source_name: source.into(),
                key,
                line,
                message,
            }
        })?;
        // The base scenario: built-in name, else a path relative to the sweep file.
        let (base_text, base_source) =
            if let Some((n, t)) = scenario::BUILTIN.iter().find(|(n, _)| *n == file.base) {
                ((*t).to_string(), (*n).to_string())
            } else {
                let p = dir
                    .map(|d| d.join(&file.base))
                    .unwrap_or_else(|| PathBuf::from(&file.base));
                let t = std::fs::read_to_string(&p).map_err(|e| {
                    ctx.err(
                        &["base"],
                        format!(
                            "cannot read base scenario {} ({e}); built-in scenarios are: {}",
                            p.display(),
                            scenario::BUILTIN
                                .iter()
                                .map(|(n, _)| *n)
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    )
                })?;
                (t, p.display().to_string())
            };
        let base = Scenario::from_text(&base_text, &base_source)?;
        if base.controller(&file.controller).is_none() {
            return Err(ctx.err(
                &["controller"],
                format!(
                    "the base scenario has no controller `{}`; it has: {}",
                    file.controller,
                    base.controllers
                        .iter()
                        .map(|c| c.key.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        }
        let mut axes = Vec::new();
        for (key, v) in &file.grid {
            let mut parts = key.split('.');
            if parts.next() == Some("initial")
                && let Some(k) = parts.next().and_then(|k| k.parse::<usize>().ok())
                && k > 0
            {
                return Err(ctx.err(
                    &["grid", key],
                    format!(
                        "only initial.0 is used: every run of a sweep starts from the base \
                         scenario's first initial condition, so `{key}` (initial condition \
                         {k}) would change nothing; sweep `initial.0...` instead, or make \
                         that state the base's first"
                    ),
                ));
            }
            axes.push(Axis {
                key: key.clone(),
                values: axis_values(&ctx, key, v)?,
            });
        }
        let grid_points = axes
            .iter()
            .try_fold(1u64, |acc, a| acc.checked_mul(a.values.len() as u64))
            .filter(|g| *g <= MAX_GRID_POINTS)
            .ok_or_else(|| {
                let m = format!("more than {MAX_GRID_POINTS} grid points; split the grid");
                ctx.err(&["grid"], m)
            })?;
        let runs_per_point = match &file.monte_carlo {
            Some(mc) => {
                if mc.runs == 0 {
                    return Err(ctx.err(&["monte_carlo", "runs"], "runs must be >= 1"));
                }
                mc.runs
            }
            None => 1,
        };
        let runs_total = grid_points
            .checked_mul(runs_per_point)
            .filter(|t| *t <= MAX_RUNS)
            .ok_or_else(|| {
                ctx.err(
                    &["monte_carlo", "runs"],
                    format!("more than {MAX_RUNS} runs"),
                )
            })?;
        if let Some(&i) = file.traces.iter().find(|&&i| i >= runs_total) {
            return Err(ctx.err(
                &["traces"],
                format!("run {i} does not exist (the sweep has {runs_total} runs)"),
            ));
        }
        if file.traces.len() > 1000 {
            return Err(ctx.err(&["traces"], "at most 1000 traces"));
        }

        // Every grid point, validated as a scenario.
        let base_tree: toml::Table = toml::from_str(&base_text).map_err(|e| ScenarioError {
            source_name: base_source.clone(),
            key: None,
            line: None,
            message: e.message().trim().to_string(),
        })?;
        let mut points = Vec::with_capacity(grid_points as usize);
        for g in 0..grid_points {
            let idx = grid_indices(&axes, g);
            let scn = if axes.is_empty() {
                Scenario::from_text(&base_text, &base_source)?
            } else {
                let mut tree = base_tree.clone();
                // Axes whose last key the base does not have (added by the edit).
                let mut added: Vec<&Axis> = Vec::new();
                for (a, &i) in axes.iter().zip(&idx) {
                    let v = a.values.get(i).copied().unwrap_or(f64::NAN);
                    if set_path(&mut tree, &a.key, v).map_err(|m| ctx.err(&["grid", &a.key], m))? {
                        added.push(a);
                    }
                }
                let point = describe_point(&axes, &idx);
                let label = format!("{base_source} at grid point {g} ({point})");
                // Parsed from the edited tree's text so that errors name their key; the
                // lines of that text are not the user's, so they are dropped.
                let edited =
                    toml::to_string(&tree).map_err(|e| ctx.err(&["grid"], e.to_string()))?;
                let sf = ScenarioFile::parse(&edited, &label).map_err(|e| {
                    grid_parse_error(&ctx, &axes, &added, &base_source, g, &point, e)
                })?;
                Scenario::from_file(sf, None, &label)?
            };
            let def = scn
                .controller(&file.controller)
                .cloned()
                .ok_or_else(|| ctx.err(&["controller"], "controller missing at a grid point"))?;
            // The first initial condition, feasible or not (see the module docs).
            let x0 = scn.initial.first().copied().ok_or_else(|| {
                ctx.err(
                    &["base"],
                    format!(
                        "grid point {g} ({}): the base scenario has no initial condition",
                        describe_point(&axes, &idx)
                    ),
                )
            })?;
            let base_omega = match scn.disturbance {
                Signal::Sine { omega, .. } => Some(omega),
                _ => None,
            };
            if let Some(mc) = &file.monte_carlo {
                check_mc(&ctx, mc, &scn, base_omega, g, &describe_point(&axes, &idx))?;
            }
            points.push(Point {
                scn,
                def,
                x0,
                base_omega,
            });
        }
        let d_max = points.first().map(|p| p.scn.d_max).unwrap_or(0.0);
        let mut manifest = Manifest {
            format: FORMAT.into(),
            name: file
                .name
                .clone()
                .unwrap_or_else(|| default_name.to_string()),
            description: file.description.clone(),
            base: file.base.clone(),
            scenario: base.name.clone(),
            base_fingerprint: fnv1a(base_text.as_bytes()),
            controller: file.controller.clone(),
            axes,
            monte_carlo: file.monte_carlo.clone(),
            traces: file.traces.clone(),
            plot: file.plot,
            grid_points,
            runs_per_point,
            runs_total,
            d_max,
            fingerprint: String::new(),
            shard: [0, 1],
            runs_in_shard: runs_total,
        };
        manifest.fingerprint = fnv1a(
            serde_json::to_string(&manifest)
                .unwrap_or_default()
                .as_bytes(),
        );
        Ok(Self { manifest, points })
    }

    /// The number of runs.
    pub fn runs_total(&self) -> u64 {
        self.manifest.runs_total
    }

    /// Simulates run `i` (metrics only, or also into `trace`).
    fn run_one(&self, i: u64, trace: Option<&mut Trace>) -> Result<Record> {
        let m = &self.manifest;
        let g = i / m.runs_per_point;
        let r = i % m.runs_per_point;
        let p = self
            .points
            .get(g as usize)
            .ok_or_else(|| anyhow!("run {i} is out of range"))?;
        let mut x0 = p.x0;
        let mut dist = DistDraw::None;
        let mut seed = None;
        let owned: Signal;
        let mut signal = &p.scn.disturbance;
        if let Some(mc) = &m.monte_carlo {
            let s = run_seed(mc.seed, r);
            seed = Some(s);
            let mut rng = ChaCha8Rng::seed_from_u64(s);
            let draw = |rng: &mut ChaCha8Rng, d: Draw| {
                let [lo, hi] = d.range();
                lo + (hi - lo) * rng.random::<f64>()
            };
            match mc.disturbance {
                Some(McDisturbance::Sine {
                    amplitude,
                    omega,
                    phase,
                }) => {
                    let a = draw(
                        &mut rng,
                        amplitude.unwrap_or(Draw::Uniform([0.0, p.scn.d_max])),
                    );
                    let w = draw(
                        &mut rng,
                        omega.unwrap_or(Draw::Fixed(p.base_omega.unwrap_or(0.0))),
                    );
                    let ph = draw(
                        &mut rng,
                        phase.unwrap_or(Draw::Uniform([0.0, std::f64::consts::TAU])),
                    );
                    dist = DistDraw::Sine([a, w, ph]);
                    owned = Signal::Sine {
                        amplitude: a,
                        omega: w,
                        phase: ph,
                    };
                    signal = &owned;
                }
                Some(McDisturbance::Random { bound, tau }) => {
                    let b = draw(&mut rng, bound.unwrap_or(Draw::Fixed(p.scn.d_max)));
                    let t = draw(&mut rng, tau.unwrap_or(Draw::Fixed(0.05)));
                    let sd = rng.random::<u64>();
                    dist = DistDraw::Random(b, t, sd);
                    owned = Signal::Random(RandomSignal::new(b, t, p.scn.sim.t_end, sd));
                    signal = &owned;
                }
                None => {}
            }
            if let Some(init) = mc.initial {
                let rho0 = p.scn.ppf.rho0();
                if let Some(e1) = init.e1 {
                    x0[0] = match e1 {
                        E1Draw::Fixed(v) => v,
                        E1Draw::Uniform(r) => draw(&mut rng, Draw::Uniform(r)),
                        E1Draw::Envelope { envelope } => {
                            draw(&mut rng, Draw::Uniform([-envelope * rho0, envelope * rho0]))
                        }
                    };
                }
                if let Some(e2) = init.e2 {
                    x0[1] = draw(&mut rng, e2);
                }
            }
        }
        if !p.scn.feasible(&x0) {
            // Outside the envelope at t = 0: reported, not simulated (module docs).
            return Ok(Record::infeasible(i, g, r, seed, dist, x0));
        }
        let law = p
            .scn
            .law(&p.def.spec, x0)
            .with_context(|| format!("building the controller for run {i}"))?;
        let mut acc = MetricsAcc::new(p.def.spec.gain.eps);
        let stop = match trace {
            Some(t) => p.scn.simulate(&law, signal, x0, &mut (&mut acc, t)),
            None => p.scn.simulate(&law, signal, x0, &mut acc),
        };
        let mt = acc.finish();
        let (stop_code, stop_t) = match stop {
            Stop::Horizon => (StopCode::Horizon, None),
            Stop::EnvelopeLeft { t, .. } => (StopCode::EnvelopeLeft, Some(t)),
            Stop::NonFinite { t } => (StopCode::NonFinite, Some(t)),
            Stop::InputGainTooSmall { t, .. } => (StopCode::InputGainTooSmall, Some(t)),
        };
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
            stop: stop_code,
            stop_t,
        })
    }
}

/// Whether a file that is not a valid sweep file reads as a scenario file.
fn looks_like_scenario(text: &str) -> bool {
    toml::from_str::<toml::Table>(text).is_ok_and(|t| {
        ["plant", "controllers", "initial"]
            .iter()
            .any(|k| t.contains_key(*k))
    })
}

/// A grid point's edited scenario that does not parse. The base parses alone, so the
/// grid's edit broke it: the error names the sweep file and the grid key (an added key
/// first: a key the base does not have and a scenario cannot have is a typo).
fn grid_parse_error(
    ctx: &Ctx<'_>,
    axes: &[Axis],
    added: &[&Axis],
    base_source: &str,
    g: u64,
    point: &str,
    e: ScenarioError,
) -> ScenarioError {
    let ekey = e.key.clone().unwrap_or_default();
    let related = |a: &&Axis| {
        !ekey.is_empty()
            && (a.key == ekey
                || a.key.starts_with(&format!("{ekey}."))
                || ekey.starts_with(&format!("{}.", a.key)))
    };
    if let Some(a) = added.iter().find(|a| related(a)).or_else(|| added.first()) {
        return ctx.err(
            &["grid", &a.key],
            format!(
                "the base scenario {base_source} has no key `{}`, and a scenario cannot \
                 have it: {}",
                a.key, e.message
            ),
        );
    }
    match axes.iter().find(|a| related(a)) {
        Some(a) => ctx.err(
            &["grid", &a.key],
            format!(
                "at grid point {g} ({point}), the value does not fit the base scenario \
                 {base_source}: {}",
                e.message
            ),
        ),
        None => ctx.err(
            &["grid"],
            format!(
                "at grid point {g} ({point}), the edited base scenario {base_source} does \
                 not parse: {}{}",
                e.key.map(|k| format!("key `{k}`: ")).unwrap_or_default(),
                e.message
            ),
        ),
    }
}

fn check_mc(
    ctx: &Ctx<'_>,
    mc: &McSpec,
    scn: &Scenario,
    base_omega: Option<f64>,
    g: u64,
    point: &str,
) -> Result<(), ScenarioError> {
    let at = |m: String| {
        if point.is_empty() {
            m
        } else {
            format!("{m} (at grid point {g}: {point})")
        }
    };
    match mc.disturbance {
        Some(McDisturbance::Sine {
            amplitude,
            omega,
            phase,
        }) => {
            if let Some(a) = amplitude {
                check_draw(
                    ctx,
                    &["monte_carlo", "disturbance", "amplitude"],
                    a,
                    |v| v >= 0.0,
                    ">= 0",
                )?;
            }
            match omega {
                Some(w) => check_draw(
                    ctx,
                    &["monte_carlo", "disturbance", "omega"],
                    w,
                    |_| true,
                    "finite",
                )?,
                None if base_omega.is_none() => {
                    return Err(ctx.err(
                        &["monte_carlo", "disturbance"],
                        at("omega is required: the base disturbance is not a sine".into()),
                    ));
                }
                None => {}
            }
            if let Some(p) = phase {
                check_draw(
                    ctx,
                    &["monte_carlo", "disturbance", "phase"],
                    p,
                    |_| true,
                    "finite",
                )?;
            }
        }
        Some(McDisturbance::Random { bound, tau }) => {
            if let Some(b) = bound {
                check_draw(
                    ctx,
                    &["monte_carlo", "disturbance", "bound"],
                    b,
                    |v| v >= 0.0,
                    ">= 0",
                )?;
            }
            if let Some(t) = tau {
                check_draw(
                    ctx,
                    &["monte_carlo", "disturbance", "tau"],
                    t,
                    |v| v >= 1e-6 * scn.sim.t_end && v > 0.0,
                    "> 0 (and at least 1e-6 t_end)",
                )?;
            }
        }
        None => {}
    }
    if let Some(init) = mc.initial {
        let rho0 = scn.ppf.rho0();
        if let Some(e1) = init.e1 {
            let parts = ["monte_carlo", "initial", "e1"];
            match e1 {
                E1Draw::Envelope { envelope } => {
                    if !(envelope > 0.0 && envelope < 1.0) {
                        return Err(ctx.err(&parts, "envelope must satisfy 0 < f < 1"));
                    }
                }
                E1Draw::Fixed(v) => check_draw(ctx, &parts, Draw::Fixed(v), |_| true, "finite")?,
                E1Draw::Uniform(r) => {
                    check_draw(ctx, &parts, Draw::Uniform(r), |_| true, "finite")?
                }
            }
            let [lo, hi] = match e1 {
                E1Draw::Fixed(v) => [v, v],
                E1Draw::Uniform(r) => r,
                E1Draw::Envelope { envelope } => [-envelope * rho0, envelope * rho0],
            };
            if lo.abs() >= rho0 || hi.abs() >= rho0 {
                return Err(ctx.err(
                    &parts,
                    at(format!(
                        "e1(0) in [{lo}, {hi}] must lie inside the envelope |e1| < rho0 = {rho0}"
                    )),
                ));
            }
        }
        if let Some(e2) = init.e2 {
            if scn.order() == Order::First {
                return Err(ctx.err(
                    &["monte_carlo", "initial", "e2"],
                    "a first-order plant has no e2",
                ));
            }
            check_draw(
                ctx,
                &["monte_carlo", "initial", "e2"],
                e2,
                |_| true,
                "finite",
            )?;
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Records: one row of runs.csv
// ---------------------------------------------------------------------------------------

/// Why a run ended, as a `runs.csv` word.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum StopCode {
    /// `horizon`.
    Horizon,
    /// `envelope_left`.
    EnvelopeLeft,
    /// `non_finite`.
    NonFinite,
    /// `input_gain_too_small`.
    InputGainTooSmall,
    /// `infeasible_initial`: the initial state is outside the envelope; not simulated.
    InfeasibleInitial,
}

impl StopCode {
    /// The word.
    pub const fn name(self) -> &'static str {
        match self {
            StopCode::Horizon => "horizon",
            StopCode::EnvelopeLeft => "envelope_left",
            StopCode::NonFinite => "non_finite",
            StopCode::InputGainTooSmall => "input_gain_too_small",
            StopCode::InfeasibleInitial => "infeasible_initial",
        }
    }
    fn parse(s: &str) -> Option<Self> {
        [
            StopCode::Horizon,
            StopCode::EnvelopeLeft,
            StopCode::NonFinite,
            StopCode::InputGainTooSmall,
            StopCode::InfeasibleInitial,
        ]
        .into_iter()
        .find(|c| c.name() == s)
    }
}

/// The Monte Carlo disturbance of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
enum DistDraw {
    None,
    Sine([f64; 3]),
    Random(f64, f64, u64),
}

/// One run's parameters and metrics.
#[derive(Debug, Clone, PartialEq)]
struct Record {
    index: u64,
    grid: u64,
    mc: u64,
    seed: Option<u64>,
    dist: DistDraw,
    x0: State,
    j_u: f64,
    j_peak: f64,
    j_viol: f64,
    iae: f64,
    ise: f64,
    peak_u: f64,
    reaching_time: Option<f64>,
    chattering: f64,
    saturated_fraction: f64,
    /// Number of violation intervals (`None`: not simulated).
    violations: Option<u64>,
    first_violation: Option<f64>,
    stop: StopCode,
    stop_t: Option<f64>,
}

impl Record {
    /// A run that starts outside the envelope: its parameters, no metrics (they are
    /// written as empty cells), stop `infeasible_initial`.
    fn infeasible(
        index: u64,
        grid: u64,
        mc: u64,
        seed: Option<u64>,
        dist: DistDraw,
        x0: State,
    ) -> Self {
        Self {
            index,
            grid,
            mc,
            seed,
            dist,
            x0,
            j_u: f64::NAN,
            j_peak: f64::NAN,
            j_viol: f64::NAN,
            iae: f64::NAN,
            ise: f64::NAN,
            peak_u: f64::NAN,
            reaching_time: None,
            chattering: f64::NAN,
            saturated_fraction: f64::NAN,
            violations: None,
            first_violation: None,
            stop: StopCode::InfeasibleInitial,
            stop_t: None,
        }
    }
    fn held(&self) -> bool {
        self.stop == StopCode::Horizon && self.j_viol == 0.0
    }
}

/// A number for CSV: shortest round-trip form, empty when not finite.
fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v:?}")
    } else {
        String::new()
    }
}

fn opt(v: Option<f64>) -> String {
    v.map(num).unwrap_or_default()
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Which disturbance columns runs.csv has.
#[derive(Clone, Copy, PartialEq)]
enum DistCols {
    None,
    Sine,
    Random,
}

fn dist_cols(m: &Manifest) -> DistCols {
    match m.monte_carlo.as_ref().and_then(|mc| mc.disturbance) {
        Some(McDisturbance::Sine { .. }) => DistCols::Sine,
        Some(McDisturbance::Random { .. }) => DistCols::Random,
        None => DistCols::None,
    }
}

const METRIC_COLS: [&str; 15] = [
    "e1_0",
    "e2_0",
    "J_u",
    "J_peak",
    "J_viol",
    "IAE",
    "ISE",
    "peak_u",
    "reaching_time",
    "chattering",
    "saturated_fraction",
    "violation_intervals",
    "first_violation_t",
    "stop",
    "stop_t",
];

/// The header of runs.csv.
fn header(m: &Manifest) -> String {
    let mut cols: Vec<String> = vec!["index".into(), "grid_point".into(), "mc_run".into()];
    cols.extend(m.axes.iter().map(|a| csv_field(&a.key)));
    cols.push("seed".into());
    match dist_cols(m) {
        DistCols::Sine => cols.extend(["d_amplitude", "d_omega", "d_phase"].map(String::from)),
        DistCols::Random => cols.extend(["d_bound", "d_tau", "d_seed"].map(String::from)),
        DistCols::None => {}
    }
    cols.extend(METRIC_COLS.map(String::from));
    cols.join(",")
}

fn row(m: &Manifest, r: &Record) -> String {
    let mut s = String::with_capacity(256);
    let _ = write!(s, "{},{},{}", r.index, r.grid, r.mc);
    for (a, &i) in m.axes.iter().zip(&grid_indices(&m.axes, r.grid)) {
        let _ = write!(s, ",{}", num(a.values.get(i).copied().unwrap_or(f64::NAN)));
    }
    let _ = write!(s, ",{}", r.seed.map(|v| v.to_string()).unwrap_or_default());
    match (dist_cols(m), r.dist) {
        (DistCols::Sine, DistDraw::Sine([a, w, p])) => {
            let _ = write!(s, ",{},{},{}", num(a), num(w), num(p));
        }
        (DistCols::Random, DistDraw::Random(b, t, sd)) => {
            let _ = write!(s, ",{},{},{sd}", num(b), num(t));
        }
        (DistCols::None, _) => {}
        _ => s.push_str(",,,"),
    }
    let _ = write!(
        s,
        ",{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
        num(r.x0[0]),
        num(r.x0[1]),
        num(r.j_u),
        num(r.j_peak),
        num(r.j_viol),
        num(r.iae),
        num(r.ise),
        num(r.peak_u),
        opt(r.reaching_time),
        num(r.chattering),
        num(r.saturated_fraction),
        r.violations.map(|v| v.to_string()).unwrap_or_default(),
        opt(r.first_violation),
        r.stop.name(),
        opt(r.stop_t)
    );
    s
}

/// Splits one CSV line (numbers and words, and quoted header fields) into fields.
fn split_csv(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            ('"', _) => quoted = !quoted,
            (',', false) => out.push(std::mem::take(&mut cur)),
            (c, _) => cur.push(c),
        }
    }
    out.push(cur);
    out
}

/// A finite number of a `runs.csv` cell; `None` when empty. `nan`, `inf` and the like
/// are refused: `runs.csv` writes an absent value as an empty cell.
fn finite_cell(s: &str, what: &str) -> Result<Option<f64>, String> {
    if s.is_empty() {
        return Ok(None);
    }
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(Some(v)),
        Ok(_) => Err(format!(
            "column {what}: `{s}` is not a finite number (an absent value is an empty cell)"
        )),
        Err(_) => Err(format!("column {what}: `{s}` is not a number")),
    }
}

/// Parses one `runs.csv` row of sweep `m`; errors name the column.
fn parse_row(m: &Manifest, line: &str) -> Result<Record, String> {
    let f = split_csv(line);
    let mut it = f.iter().map(String::as_str);
    let mut next = |what: &str| it.next().ok_or_else(|| format!("missing column {what}"));
    let int = |s: &str, what: &str| {
        s.parse::<u64>()
            .map_err(|_| format!("column {what}: `{s}` is not a non-negative integer"))
    };
    let flt = |s: &str, what: &str| finite_cell(s, what).map(|v| v.unwrap_or(f64::NAN));
    let optf = finite_cell;
    let index = int(next("index")?, "index")?;
    let grid = int(next("grid_point")?, "grid_point")?;
    let mc = int(next("mc_run")?, "mc_run")?;
    let rpp = m.runs_per_point.max(1);
    if grid != index / rpp || mc != index % rpp {
        return Err(format!(
            "columns grid_point, mc_run: {grid}, {mc} should be {}, {} for this run",
            index / rpp,
            index % rpp
        ));
    }
    for (a, vi) in m.axes.iter().zip(grid_indices(&m.axes, grid)) {
        let cell = next(&a.key)?;
        let want = a.values.get(vi).copied().unwrap_or(f64::NAN);
        if finite_cell(cell, &a.key)? != Some(want) {
            return Err(format!(
                "column {}: `{cell}` is not the value {} of grid point {grid}",
                a.key,
                num(want)
            ));
        }
    }
    let seed_s = next("seed")?;
    let seed = if seed_s.is_empty() {
        None
    } else {
        Some(int(seed_s, "seed")?)
    };
    let dist = match dist_cols(m) {
        DistCols::Sine => DistDraw::Sine([
            flt(next("d_amplitude")?, "d_amplitude")?,
            flt(next("d_omega")?, "d_omega")?,
            flt(next("d_phase")?, "d_phase")?,
        ]),
        DistCols::Random => DistDraw::Random(
            flt(next("d_bound")?, "d_bound")?,
            flt(next("d_tau")?, "d_tau")?,
            int(next("d_seed")?, "d_seed")?,
        ),
        DistCols::None => DistDraw::None,
    };
    let x0 = [flt(next("e1_0")?, "e1_0")?, flt(next("e2_0")?, "e2_0")?];
    let j_u = flt(next("J_u")?, "J_u")?;
    let j_peak = flt(next("J_peak")?, "J_peak")?;
    let j_viol = flt(next("J_viol")?, "J_viol")?;
    let iae = flt(next("IAE")?, "IAE")?;
    let ise = flt(next("ISE")?, "ISE")?;
    let peak_u = flt(next("peak_u")?, "peak_u")?;
    let reaching_time = optf(next("reaching_time")?, "reaching_time")?;
    let chattering = flt(next("chattering")?, "chattering")?;
    let saturated_fraction = flt(next("saturated_fraction")?, "saturated_fraction")?;
    let violations = match next("violation_intervals")? {
        "" => None,
        v => Some(int(v, "violation_intervals")?),
    };
    let first_violation = optf(next("first_violation_t")?, "first_violation_t")?;
    let stop_s = next("stop")?;
    let stop =
        StopCode::parse(stop_s).ok_or_else(|| format!("column stop: `{stop_s}` is not a stop"))?;
    let stop_t = optf(next("stop_t")?, "stop_t")?;
    if it.next().is_some() {
        return Err("too many columns".into());
    }
    Ok(Record {
        index,
        grid,
        mc,
        seed,
        dist,
        x0,
        j_u,
        j_peak,
        j_viol,
        iae,
        ise,
        peak_u,
        reaching_time,
        chattering,
        saturated_fraction,
        violations,
        first_violation,
        stop,
        stop_t,
    })
}

// ---------------------------------------------------------------------------------------
// Summary
// ---------------------------------------------------------------------------------------

/// min / median / mean / max of a metric over a group of runs (`null` when empty).
#[derive(Debug, Clone, Copy, Serialize, Default, PartialEq)]
pub struct Agg {
    /// Smallest.
    pub min: Option<f64>,
    /// Median (mean of the two middle values for an even count).
    pub median: Option<f64>,
    /// Mean.
    pub mean: Option<f64>,
    /// Largest.
    pub max: Option<f64>,
}

impl Agg {
    fn of(mut v: Vec<f64>) -> Self {
        v.retain(|x| x.is_finite());
        if v.is_empty() {
            return Self::default();
        }
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let median = if n % 2 == 1 {
            v.get(n / 2).copied()
        } else {
            match (v.get(n / 2 - 1), v.get(n / 2)) {
                (Some(a), Some(b)) => Some(0.5 * (a + b)),
                _ => None,
            }
        };
        Self {
            min: v.first().copied(),
            median,
            mean: Some(mean),
            max: v.last().copied(),
        }
    }
    fn stat(&self, s: Stat) -> f64 {
        match s {
            Stat::Median => self.median,
            Stat::Mean => self.mean,
            Stat::Min => self.min,
            Stat::Max => self.max,
        }
        .unwrap_or(f64::NAN)
    }
}

/// Aggregates of a group of runs.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Group {
    /// Runs in the group.
    pub runs: u64,
    /// Runs that reached the horizon.
    pub completed: u64,
    /// Runs that reached the horizon with J_viol = 0.
    pub envelope_held: u64,
    /// Count per stop reason.
    pub stops: IndexMap<String, u64>,
    /// Per metric (J_u, J_peak, J_viol, IAE, ISE, peak_u, reaching_time).
    pub metrics: IndexMap<String, Agg>,
}

fn group<'a>(rs: impl Iterator<Item = &'a Record> + Clone) -> Group {
    let mut stops: IndexMap<String, u64> = IndexMap::new();
    let (mut runs, mut completed, mut held) = (0, 0, 0);
    for r in rs.clone() {
        runs += 1;
        completed += u64::from(r.stop == StopCode::Horizon);
        held += u64::from(r.held());
        *stops.entry(r.stop.name().to_string()).or_default() += 1;
    }
    stops.sort_keys();
    let mut metrics = IndexMap::new();
    for mn in METRICS {
        metrics.insert(
            mn.name().to_string(),
            Agg::of(rs.clone().map(|r| mn.of(r)).collect()),
        );
    }
    metrics.insert(
        "reaching_time".into(),
        Agg::of(rs.filter_map(|r| r.reaching_time).collect()),
    );
    Group {
        runs,
        completed,
        envelope_held: held,
        stops,
        metrics,
    }
}

/// One value of one axis.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct AxisValue {
    /// The value.
    pub value: f64,
    /// Aggregates over every run with this value.
    #[serde(flatten)]
    pub group: Group,
}

/// One grid point.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct GridPoint {
    /// Its index.
    pub grid_point: u64,
    /// Axis key -> value.
    pub params: IndexMap<String, f64>,
    /// Aggregates over its runs.
    #[serde(flatten)]
    pub group: Group,
}

/// The worst run for one metric.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Worst {
    /// The metric's value.
    pub value: f64,
    /// Run index.
    pub index: u64,
    /// Grid point.
    pub grid_point: u64,
    /// Axis key -> value.
    pub params: IndexMap<String, f64>,
    /// Monte Carlo seed of the run.
    pub seed: Option<u64>,
    /// Initial state.
    pub x0: [f64; 2],
    /// The disturbance drawn: {amplitude, omega, phase} or {bound, tau, seed}.
    pub disturbance: Option<serde_json::Value>,
    /// Why it ended.
    pub stop: String,
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Summary {
    /// Sweep name.
    pub sweep: String,
    /// Base scenario name.
    pub scenario: String,
    /// Controller.
    pub controller: String,
    /// Runs summarised.
    pub runs_total: u64,
    /// Design bound d_max of the base disturbance.
    pub d_max: f64,
    /// All runs.
    pub overall: Group,
    /// Axis key -> one entry per value.
    pub axes: IndexMap<String, Vec<AxisValue>>,
    /// One entry per grid point (empty without a grid).
    pub grid: Vec<GridPoint>,
    /// Metric -> its worst run.
    pub worst_case: IndexMap<String, Worst>,
}

fn params(m: &Manifest, g: u64) -> IndexMap<String, f64> {
    m.axes
        .iter()
        .zip(grid_indices(&m.axes, g))
        .map(|(a, i)| (a.key.clone(), a.values.get(i).copied().unwrap_or(f64::NAN)))
        .collect()
}

fn summarize(m: &Manifest, recs: &[Record]) -> Summary {
    let mut axes = IndexMap::new();
    // Grid point -> per-axis indices, computed once per grid point.
    let idx: Vec<Vec<usize>> = (0..m.grid_points)
        .map(|g| grid_indices(&m.axes, g))
        .collect();
    for (ai, a) in m.axes.iter().enumerate() {
        let mut buckets: Vec<Vec<&Record>> = vec![Vec::new(); a.values.len()];
        for r in recs {
            if let Some(b) = idx
                .get(r.grid as usize)
                .and_then(|v| v.get(ai))
                .and_then(|&vi| buckets.get_mut(vi))
            {
                b.push(r);
            }
        }
        let vals = a
            .values
            .iter()
            .zip(&buckets)
            .map(|(&value, b)| AxisValue {
                value,
                group: group(b.iter().copied()),
            })
            .collect();
        axes.insert(a.key.clone(), vals);
    }
    let mut grid = Vec::new();
    if !m.axes.is_empty() {
        // Records are sorted by index, so each grid point's runs are contiguous.
        let mut start = 0;
        while start < recs.len() {
            let g = recs.get(start).map(|r| r.grid).unwrap_or(0);
            let len = recs
                .get(start..)
                .unwrap_or(&[])
                .iter()
                .take_while(|r| r.grid == g)
                .count();
            let slice = recs.get(start..start + len).unwrap_or(&[]);
            grid.push(GridPoint {
                grid_point: g,
                params: params(m, g),
                group: group(slice.iter()),
            });
            start += len.max(1);
        }
    }
    let mut worst_case = IndexMap::new();
    for mn in METRICS {
        let w = recs
            .iter()
            .filter(|r| mn.of(r).is_finite())
            .fold(None::<&Record>, |best, r| match best {
                Some(b) if mn.of(b) >= mn.of(r) => Some(b),
                _ => Some(r),
            });
        if let Some(r) = w {
            worst_case.insert(
                mn.name().to_string(),
                Worst {
                    value: mn.of(r),
                    index: r.index,
                    grid_point: r.grid,
                    params: params(m, r.grid),
                    seed: r.seed,
                    x0: r.x0,
                    disturbance: match r.dist {
                        DistDraw::None => None,
                        DistDraw::Sine([a, w, p]) => {
                            Some(serde_json::json!({"amplitude": a, "omega": w, "phase": p}))
                        }
                        DistDraw::Random(b, t, s) => {
                            Some(serde_json::json!({"bound": b, "tau": t, "seed": s}))
                        }
                    },
                    stop: r.stop.name().to_string(),
                },
            );
        }
    }
    Summary {
        sweep: m.name.clone(),
        scenario: m.scenario.clone(),
        controller: m.controller.clone(),
        runs_total: recs.len() as u64,
        d_max: m.d_max,
        overall: group(recs.iter()),
        axes,
        grid,
        worst_case,
    }
}

fn write_figures(out: &Path, m: &Manifest, s: &Summary) -> Result<Vec<String>> {
    let metric = m.plot.metric.name();
    let mut written = Vec::new();
    let line = |stem: &str, ai: usize| -> Result<()> {
        let a = m.axes.get(ai).ok_or_else(|| anyhow!("no axis {ai}"))?;
        let vals = s.axes.get(&a.key).ok_or_else(|| anyhow!("no aggregates"))?;
        let get = |f: fn(&Agg) -> Option<f64>| -> Vec<f64> {
            vals.iter()
                .map(|v| v.group.metrics.get(metric).and_then(f).unwrap_or(f64::NAN))
                .collect()
        };
        plots::sweep_line(
            &out.join(stem),
            &format!(
                "{}: {metric} against {} ({} runs)",
                m.name, a.key, s.runs_total
            ),
            &a.key,
            metric,
            &a.values,
            &get(|g| g.median),
            &get(|g| g.min),
            &get(|g| g.max),
        )
    };
    match m.axes.len() {
        0 => {}
        1 => {
            line("summary", 0)?;
            written.push("summary".into());
        }
        2 => {
            let (ax, ay) = match (m.axes.first(), m.axes.get(1)) {
                (Some(x), Some(y)) => (x, y),
                _ => return Ok(written),
            };
            let mut values = vec![vec![f64::NAN; ay.values.len()]; ax.values.len()];
            for gp in &s.grid {
                let idx = grid_indices(&m.axes, gp.grid_point);
                if let (Some(&i), Some(&j)) = (idx.first(), idx.get(1))
                    && let Some(cell) = values.get_mut(i).and_then(|r| r.get_mut(j))
                {
                    *cell = gp
                        .group
                        .metrics
                        .get(metric)
                        .map(|a| a.stat(m.plot.stat))
                        .unwrap_or(f64::NAN);
                }
            }
            let stat = serde_json::to_value(m.plot.stat)
                .ok()
                .and_then(|v| v.as_str().map(String::from))
                .unwrap_or_default();
            plots::sweep_heatmap(
                &out.join("summary"),
                &format!("{}: {stat} {metric} ({} runs)", m.name, s.runs_total),
                &ax.key,
                &ay.key,
                &format!("{stat} {metric}"),
                &ax.values,
                &ay.values,
                &values,
            )?;
            written.push("summary".into());
        }
        n => {
            for ai in 0..n {
                let stem = format!("summary_{ai}");
                line(&stem, ai)?;
                written.push(stem);
            }
        }
    }
    Ok(written)
}

/// Writes summary.json, sweep.json and the figure (a figure that cannot be drawn is a
/// warning: the data files are already written).
fn finish(out: &Path, m: &Manifest, recs: &[Record]) -> Result<Summary> {
    let s = summarize(m, recs);
    write_json(&out.join("summary.json"), &s)?;
    write_json(&out.join("sweep.json"), m)?;
    if m.shard == [0, 1] {
        match write_figures(out, m, &s) {
            Ok(_) => {}
            Err(e) => eprintln!("warning: summary figure not written: {e:#}"),
        }
    }
    Ok(s)
}

// ---------------------------------------------------------------------------------------
// Running
// ---------------------------------------------------------------------------------------

/// `--shard K/N`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This shard, 0-based.
    pub k: u64,
    /// Number of shards.
    pub n: u64,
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

/// Options of `ppsmc sweep`.
#[derive(Debug, Clone, Default)]
pub struct SweepOptions {
    /// Output folder (default `results/<sweep name>`, plus `/shard-K-of-N` when sharded).
    pub out: Option<PathBuf>,
    /// Run only this shard.
    pub shard: Option<Shard>,
    /// Worker threads (default: one per core).
    pub threads: Option<usize>,
    /// Never show the progress bar.
    pub quiet: bool,
}

/// What a sweep did.
#[derive(Debug, Clone)]
pub struct SweepReport {
    /// Output folder.
    pub out: PathBuf,
    /// Runs simulated.
    pub runs: u64,
    /// Wall time, s.
    pub seconds: f64,
    /// Threads used.
    pub threads: usize,
    /// The summary.
    pub summary: Summary,
}

fn progress(len: u64, quiet: bool) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if quiet || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let pb = indicatif::ProgressBar::new(len);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{elapsed_precise} [{wide_bar}] {human_pos}/{human_len} runs, {rate}, ETA {eta}",
    ) {
        let style = style.progress_chars("=> ").with_key(
            "rate",
            |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                let _ = write!(w, "{:.0} runs/s", s.per_sec());
            },
        );
        pb.set_style(style);
    }
    pb
}

/// Loads and runs a sweep file.
pub fn run(path: &Path, opts: &SweepOptions) -> Result<SweepReport> {
    let sweep = Sweep::load(path)?;
    run_sweep(&sweep, opts)
}

/// Runs a validated sweep and writes its files.
pub fn run_sweep(sweep: &Sweep, opts: &SweepOptions) -> Result<SweepReport> {
    let shard = opts.shard.unwrap_or(Shard { k: 0, n: 1 });
    let mut m = sweep.manifest.clone();
    let out = opts.out.clone().unwrap_or_else(|| {
        let base = Path::new("results").join(file_safe(&m.name));
        if shard.n > 1 {
            base.join(format!("shard-{}-of-{}", shard.k, shard.n))
        } else {
            base
        }
    });
    if m.axes.is_empty() && m.monte_carlo.is_none() {
        eprintln!(
            "note: sweep `{}` has no [grid] axes and no [monte_carlo]: one run of controller \
             `{}` of the base scenario",
            m.name, m.controller
        );
    }
    crate::output::create_out_dir(&out)?;
    let total = m.runs_total;
    let in_shard = if shard.k < total {
        (total - shard.k).div_ceil(shard.n)
    } else {
        0
    };
    m.shard = [shard.k, shard.n];
    m.runs_in_shard = in_shard;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads.unwrap_or(0))
        .build()
        .context("starting the worker threads")?;
    let threads = pool.current_num_threads();
    let pb = progress(in_shard, opts.quiet);
    let t0 = Instant::now();

    let csv_path = out.join("runs.csv");
    let tmp = out.join(".runs.csv.tmp");
    let file = std::fs::File::create(&tmp).with_context(|| format!("writing {}", tmp.display()))?;
    let mut w = std::io::BufWriter::with_capacity(1 << 20, file);
    writeln!(w, "{}", header(&m))?;
    let mut recs: Vec<Record> = Vec::with_capacity(in_shard.min(1 << 20) as usize);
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
                    pb.inc(1);
                    r
                })
                .collect()
        });
        for r in res {
            let r = r?;
            w.write_all(row(&m, &r).as_bytes())?;
            w.write_all(b"\n")?;
            recs.push(r);
        }
    }
    pb.finish_and_clear();
    w.flush()?;
    drop(w);
    std::fs::rename(&tmp, &csv_path)
        .with_context(|| format!("renaming to {}", csv_path.display()))?;
    let seconds = t0.elapsed().as_secs_f64();
    let infeasible = recs
        .iter()
        .filter(|r| r.stop == StopCode::InfeasibleInitial)
        .count();
    if infeasible > 0 {
        eprintln!(
            "warning: {infeasible} of {} runs start outside the envelope (|e1(0)| >= rho0) and \
             were not simulated (stop = infeasible_initial, empty metrics); a sweep starts \
             from the base's first initial condition only",
            recs.len()
        );
    }

    for &i in &m.traces {
        if i % shard.n == shard.k {
            let mut tr = Trace::default();
            let r = sweep.run_one(i, Some(&mut tr))?;
            if r.stop == StopCode::InfeasibleInitial {
                eprintln!("warning: no trace_{i}.csv: run {i} was not simulated");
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
        summary,
    })
}

/// Prints a short report of a sweep or merge.
pub fn print_report(s: &Summary, out: &Path, timing: Option<(u64, f64, usize)>) {
    println!(
        "\nSweep `{}`: controller `{}` of `{}`",
        s.sweep, s.controller, s.scenario
    );
    if let Some((runs, secs, threads)) = timing {
        println!(
            "  {runs} runs in {secs:.2} s ({:.0} runs/s, {threads} thread{})",
            if secs > 0.0 { runs as f64 / secs } else { 0.0 },
            if threads == 1 { "" } else { "s" }
        );
    }
    let o = &s.overall;
    println!(
        "  completed {} / {}, envelope held (horizon reached, J_viol = 0) in {}; stops: {}",
        o.completed,
        o.runs,
        o.envelope_held,
        o.stops
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    for (k, a) in &o.metrics {
        let f = |v: Option<f64>| v.map(crate::output::fmt3).unwrap_or("-".into());
        println!(
            "  {k:<14} min {:>10}  median {:>10}  max {:>10}",
            f(a.min),
            f(a.median),
            f(a.max)
        );
    }
    for k in ["J_viol", "J_peak"] {
        if let Some(w) = s.worst_case.get(k) {
            let p: Vec<String> = w.params.iter().map(|(k, v)| format!("{k} = {v}")).collect();
            println!(
                "  worst {k} = {} at run {}{}",
                crate::output::fmt3(w.value),
                w.index,
                if p.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", p.join(", "))
                }
            );
        }
    }
    println!("Wrote {}", out.display());
}

// ---------------------------------------------------------------------------------------
// Merging shards
// ---------------------------------------------------------------------------------------

fn merge_err(dir: &Path, message: impl Into<String>) -> anyhow::Error {
    ScenarioError {
        source_name: dir.display().to_string(),
        key: None,
        line: None,
        message: message.into(),
    }
    .into()
}

/// Joins shard folders into `out`: the same `runs.csv`, `summary.json`, `sweep.json` and
/// figure as the unsharded sweep. Trace files of the shards are copied.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<Summary> {
    if dirs.is_empty() {
        return Err(merge_err(out, "no shard folders given"));
    }
    // Writing into a shard folder would overwrite that shard (a folder that does not
    // exist yet cannot be one of the shards).
    if let Ok(out_c) = std::fs::canonicalize(out) {
        for d in dirs {
            if std::fs::canonicalize(d).is_ok_and(|dc| dc == out_c) {
                return Err(merge_err(
                    out,
                    format!(
                        "the --out folder is the input shard folder {}: merging would \
                         overwrite that shard; choose another output folder",
                        d.display()
                    ),
                ));
            }
        }
    }
    let mut manifests: Vec<Manifest> = Vec::new();
    let mut lines: Vec<(u64, String, Record)> = Vec::new();
    let mut head: Option<String> = None;
    for d in dirs {
        let mt = std::fs::read_to_string(d.join("sweep.json")).map_err(|e| {
            merge_err(
                d,
                format!("cannot read sweep.json ({e}); is this a sweep folder?"),
            )
        })?;
        let m: Manifest =
            serde_json::from_str(&mt).map_err(|e| merge_err(d, format!("sweep.json: {e}")))?;
        if m.format != FORMAT {
            return Err(merge_err(
                d,
                format!("sweep.json has format `{}`, expected `{FORMAT}`", m.format),
            ));
        }
        if let Some(first) = manifests.first() {
            if m.fingerprint != first.fingerprint {
                return Err(merge_err(
                    d,
                    format!(
                        "a shard of a different sweep (fingerprint {} vs {} in {})",
                        m.fingerprint,
                        first.fingerprint,
                        dirs.first()
                            .map(|p| p.display().to_string())
                            .unwrap_or_default()
                    ),
                ));
            }
            if m.shard[1] != first.shard[1] {
                return Err(merge_err(
                    d,
                    format!("shard of {} vs {}", m.shard[1], first.shard[1]),
                ));
            }
        }
        if manifests.iter().any(|o| o.shard == m.shard) {
            return Err(merge_err(
                d,
                format!("shard {}/{} given twice", m.shard[0], m.shard[1]),
            ));
        }
        let csv = d.join("runs.csv");
        let text = std::fs::read_to_string(&csv)
            .map_err(|e| merge_err(d, format!("cannot read runs.csv ({e})")))?;
        let mut it = text.lines();
        let h = it.next().unwrap_or_default().to_string();
        if h != header(&m) {
            return Err(merge_err(d, "runs.csv has an unexpected header"));
        }
        head.get_or_insert(h);
        let mut n = 0;
        for (ln, l) in it.enumerate() {
            if l.is_empty() {
                continue;
            }
            let idx: u64 = l
                .split(',')
                .next()
                .and_then(|s| s.parse().ok())
                .ok_or_else(|| merge_err(d, format!("runs.csv line {}: bad index", ln + 2)))?;
            if idx % m.shard[1] != m.shard[0] {
                return Err(merge_err(
                    d,
                    format!(
                        "runs.csv line {}: run {idx} is not in shard {}/{}",
                        ln + 2,
                        m.shard[0],
                        m.shard[1]
                    ),
                ));
            }
            if idx >= m.runs_total {
                return Err(merge_err(
                    &csv,
                    format!(
                        "line {}: run {idx} does not exist (the sweep has {} runs)",
                        ln + 2,
                        m.runs_total
                    ),
                ));
            }
            let rec = parse_row(&m, l).map_err(|e| merge_err(&csv, format!("run {idx}: {e}")))?;
            lines.push((idx, l.to_string(), rec));
            n += 1;
        }
        if n != m.runs_in_shard {
            return Err(merge_err(
                d,
                format!("runs.csv has {n} runs, sweep.json says {}", m.runs_in_shard),
            ));
        }
        manifests.push(m);
    }
    let Some(first) = manifests.first() else {
        return Err(merge_err(out, "no shard folders given"));
    };
    let n = first.shard[1];
    if manifests.len() as u64 != n {
        let have: Vec<u64> = manifests.iter().map(|m| m.shard[0]).collect();
        let missing: Vec<String> = (0..n)
            .filter(|k| !have.contains(k))
            .map(|k| format!("{k}/{n}"))
            .collect();
        return Err(merge_err(
            out,
            format!("missing shards: {}", missing.join(", ")),
        ));
    }
    lines.sort_by_key(|(i, _, _)| *i);
    if let Some((pos, (i, _, _))) = lines
        .iter()
        .enumerate()
        .find(|(p, (i, _, _))| *i != *p as u64)
    {
        return Err(merge_err(
            out,
            format!("run {pos} is missing or duplicated (found run {i})"),
        ));
    }
    if lines.len() as u64 != first.runs_total {
        return Err(merge_err(
            out,
            format!("{} runs, the sweep has {}", lines.len(), first.runs_total),
        ));
    }
    let mut m = first.clone();
    m.shard = [0, 1];
    m.runs_in_shard = m.runs_total;
    let mut buf =
        String::with_capacity(lines.iter().map(|(_, l, _)| l.len() + 1).sum::<usize>() + 256);
    buf.push_str(head.as_deref().unwrap_or_default());
    buf.push('\n');
    let mut recs = Vec::with_capacity(lines.len());
    for (_, l, r) in lines {
        buf.push_str(&l);
        buf.push('\n');
        recs.push(r);
    }
    crate::output::create_out_dir(out)?;
    write_atomic(&out.join("runs.csv"), buf.as_bytes())?;
    drop(buf);
    for d in dirs {
        for &i in &m.traces {
            let p = d.join(format!("trace_{i}.csv"));
            if p.exists() {
                let bytes =
                    std::fs::read(&p).with_context(|| format!("reading {}", p.display()))?;
                write_atomic(&out.join(format!("trace_{i}.csv")), &bytes)?;
            }
        }
    }
    finish(out, &m, &recs)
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

    #[test]
    fn grid_indices_last_axis_fastest() {
        let axes = vec![
            Axis {
                key: "a".into(),
                values: vec![1.0, 2.0],
            },
            Axis {
                key: "b".into(),
                values: vec![1.0, 2.0, 3.0],
            },
        ];
        assert_eq!(grid_indices(&axes, 0), vec![0, 0]);
        assert_eq!(grid_indices(&axes, 1), vec![0, 1]);
        assert_eq!(grid_indices(&axes, 3), vec![1, 0]);
        assert_eq!(grid_indices(&axes, 5), vec![1, 2]);
    }

    #[test]
    fn median_of_even_and_odd_counts() {
        assert_eq!(Agg::of(vec![3.0, 1.0, 2.0]).median, Some(2.0));
        assert_eq!(Agg::of(vec![4.0, 1.0, 2.0, 3.0]).median, Some(2.5));
        assert_eq!(Agg::of(vec![]).median, None);
    }

    #[test]
    fn csv_numbers_round_trip() {
        for v in [0.1, 1e-300, 123456789.125, -2.5e17, 0.0] {
            assert_eq!(num(v).parse::<f64>().ok(), Some(v));
        }
        assert_eq!(num(f64::NAN), "");
    }

    fn axis(spec: &str) -> Vec<f64> {
        let v: toml::Value = toml::from_str::<toml::Table>(&format!("a = {spec}"))
            .ok()
            .and_then(|t| t.get("a").cloned())
            .unwrap_or(toml::Value::Boolean(false));
        let ctx = Ctx {
            text: "",
            source: "t",
        };
        axis_values(&ctx, "k", &v).unwrap_or_default()
    }

    #[test]
    fn logspace_points_are_exact_at_the_ends_and_at_powers_of_ten() {
        let v = axis("{ logspace = [0.1, 10, 5] }");
        assert_eq!(v.len(), 5);
        assert_eq!(v[0], 0.1);
        assert_eq!(v[2], 1.0, "not 1.0000000000000004");
        assert_eq!(v[4], 10.0);
        assert_eq!(num(v[2]), "1.0");
        assert!((v[1] - 10f64.powf(-0.5)).abs() < 1e-15);
        assert!((v[3] - 10f64.powf(0.5)).abs() < 1e-15);
        assert_eq!(
            axis("{ logspace = [1, 1000, 4] }"),
            vec![1.0, 10.0, 100.0, 1000.0]
        );
        assert_eq!(
            axis("{ logspace = [0.001, 1000, 7] }"),
            vec![0.001, 0.01, 0.1, 1.0, 10.0, 100.0, 1000.0]
        );
        // Values that are not near a power of ten are left alone.
        let w = axis("{ logspace = [2, 8, 3] }");
        assert!((w[1] - 4.0).abs() < 1e-14);
        assert_eq!(snap_power_of_ten(1.0000000000000004), 1.0);
        assert_eq!(snap_power_of_ten(1.000000000000002), 1.000000000000002);
        assert_eq!(snap_power_of_ten(0.30000000000000004), 0.30000000000000004);
    }

    #[test]
    fn runs_csv_rows_refuse_non_finite_numbers_and_round_trip_unsimulated_runs() {
        let m = Manifest {
            format: FORMAT.into(),
            name: "t".into(),
            description: String::new(),
            base: "b".into(),
            scenario: "b".into(),
            base_fingerprint: String::new(),
            controller: "c".into(),
            axes: vec![Axis {
                key: "ppf.lambda".into(),
                values: vec![1.0, 2.0],
            }],
            monte_carlo: None,
            traces: vec![],
            plot: PlotSpec::default(),
            grid_points: 2,
            runs_per_point: 1,
            runs_total: 2,
            d_max: 0.25,
            fingerprint: String::new(),
            shard: [0, 1],
            runs_in_shard: 2,
        };
        let rec = Record::infeasible(1, 1, 0, None, DistDraw::None, [5.0, 0.0]);
        let line = row(&m, &rec);
        assert_eq!(line, "1,1,0,2.0,,5.0,0.0,,,,,,,,,,,,infeasible_initial,");
        let back = parse_row(&m, &line).map(|r| (r.stop, r.x0, r.violations));
        assert_eq!(back, Ok((StopCode::InfeasibleInitial, [5.0, 0.0], None)));
        let nan = line.replacen(",,,,,,,,,,,,", ",nan,,,,,,,,,,,", 1);
        let e = parse_row(&m, &nan).err().unwrap_or_default();
        assert!(
            e.contains("column J_u") && e.contains("not a finite"),
            "{e}"
        );
        let bad_axis = line.replacen("1,1,0,2.0,", "1,1,0,inf,", 1);
        let e = parse_row(&m, &bad_axis).err().unwrap_or_default();
        assert!(e.contains("column ppf.lambda"), "{e}");
        let cut = &line[..line.len() - 25];
        assert!(parse_row(&m, cut).is_err_and(|e| e.starts_with("missing column")));
    }

    #[test]
    fn set_path_edits_numbers_and_arrays() {
        let mut t: toml::Table = toml::from_str(
            "initial = [[2.0, -0.3]]\n[ppf]\nrho0 = 2\n[sim]\nintegrator = 'euler'\n",
        )
        .unwrap_or_default();
        assert!(set_path(&mut t, "ppf.rho0", 3.0).is_ok());
        assert!(set_path(&mut t, "initial.0.1", 0.5).is_ok());
        assert!(set_path(&mut t, "sim.integrator", 1.0).is_err());
        assert!(set_path(&mut t, "nope.x", 1.0).is_err());
        assert_eq!(set_path(&mut t, "ppf.lambdaa", 1.0), Ok(true), "added");
        assert_eq!(set_path(&mut t, "ppf.rho0", 2.0), Ok(false));
        assert_eq!(t["ppf"]["rho0"].as_integer(), Some(2));
        assert_eq!(t["initial"][0][1].as_float(), Some(0.5));
    }
}
