//! The sweep file as written ([`SweepFile`]) and its resolved definition ([`Manifest`],
//! `sweep.json`).

pub use crate::montecarlo::Draw;
use indexmap::IndexMap;
use serde::{Deserialize, Serialize};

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
    /// Random plant parameters (parametric uncertainty; docs/deployment.md):
    /// `plant.params.NAME = [lo, hi]` or a number, for expression plants. The
    /// controller keeps its model (`[model]`, else the base's plant).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plant: Option<McPlant>,
}

/// The plant parameters drawn per Monte Carlo run.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct McPlant {
    /// Parameter name (a key of the base's `[plant.params]`) -> draw, drawn in this
    /// order after the disturbance and the initial state.
    pub params: IndexMap<String, Draw>,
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

impl Stat {
    /// The word, as in the sweep file.
    pub const fn name(self) -> &'static str {
        match self {
            Stat::Median => "median",
            Stat::Mean => "mean",
            Stat::Min => "min",
            Stat::Max => "max",
        }
    }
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
    /// [`super::FORMAT`].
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
    /// The base scenario's text and source name when the base is a file (not in
    /// `sweep.json`: `shard.json` keeps it, so that `merge` can rebuild the sweep).
    #[serde(skip)]
    pub base_text: Option<(String, String)>,
}

/// FNV-1a 64 of `bytes`, as 16 hex digits.
pub(super) fn fnv1a(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}
