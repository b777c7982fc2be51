//! `summary.json`: aggregates over all runs, per grid point and per axis value, and the
//! worst run of each metric; the data of the summary figures.

use super::file::{METRICS, Manifest, MetricName, Stat};
use super::grid::grid_indices;
use super::record::{Record, StopCode};
use crate::montecarlo::DisturbanceDraw;
use indexmap::IndexMap;
use serde::Serialize;

mod acc;

use acc::MetricAcc;
pub use acc::{EXACT_CAP, MAX_BUCKETS, SKETCH_ALPHA};

/// Counts of non-finite values of a metric (left out of min / median / mean / max).
#[derive(Debug, Clone, Copy, Serialize, Default, PartialEq, Eq)]
pub struct NonFinite {
    /// `inf` values.
    pub inf: u64,
    /// `-inf` values.
    #[serde(rename = "-inf")]
    pub neg_inf: u64,
    /// `nan` values.
    pub nan: u64,
}

impl NonFinite {
    /// No non-finite value.
    pub fn is_none(&self) -> bool {
        *self == Self::default()
    }
}

/// min / median / mean / max of a metric over a group of runs (`null` when empty), over
/// its finite values; the non-finite ones are counted in `non_finite` (written only
/// when there are some).
#[derive(Debug, Clone, Copy, Serialize, Default, PartialEq)]
pub struct Agg {
    /// Smallest.
    pub min: Option<f64>,
    /// Median (mean of the two middle values for an even count; from the sketch of
    /// [`SummaryAcc`] for a group of more than [`EXACT_CAP`] values).
    pub median: Option<f64>,
    /// Mean.
    pub mean: Option<f64>,
    /// Largest.
    pub max: Option<f64>,
    /// Non-finite values, not in the aggregates above.
    #[serde(skip_serializing_if = "NonFinite::is_none")]
    pub non_finite: NonFinite,
}

impl Agg {
    /// The exact aggregates of the finite values of `v` (non-finite ones counted).
    pub fn of(v: Vec<f64>) -> Self {
        let mut a = MetricAcc::exact();
        for x in v {
            a.push(x);
        }
        a.finish()
    }
    /// Statistic `s` (NaN when empty).
    pub fn stat(&self, s: Stat) -> f64 {
        match s {
            Stat::Median => self.median,
            Stat::Mean => self.mean,
            Stat::Min => self.min,
            Stat::Max => self.max,
        }
        .unwrap_or(f64::NAN)
    }
}

/// At most this many indices of runs that did not complete are listed per group.
pub const LISTED: usize = 20;

/// Aggregates of a group of runs.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Group {
    /// Runs in the group.
    pub runs: u64,
    /// Runs that reached the horizon.
    pub completed: u64,
    /// Runs that reached the horizon with J_viol = 0.
    pub envelope_held: u64,
    /// Runs that left the envelope (some |e1| >= rho, or stopped there).
    pub exited: u64,
    /// Count per stop reason.
    pub stops: IndexMap<String, u64>,
    /// The first [`LISTED`] runs (indices) that did not reach the horizon, whose
    /// metrics are not in `metrics` (written only when there are some).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub not_completed: Vec<u64>,
    /// Per metric (J_u, J_peak, J_viol, IAE, ISE, peak_u, reaching_time, then
    /// time_outside, left_envelope_at over the runs that left, and the online
    /// step-response metrics overshoot, peak_time, settling_time_rho_inf,
    /// steady_state_error over the runs that have them), over the **completed** runs
    /// only (stop = horizon): a run that stopped early, or at its first step, does not
    /// enter them.
    pub metrics: IndexMap<String, Agg>,
}

/// A run's optional value of a metric.
type Value = fn(&Record) -> Option<f64>;

/// The optional per-run values aggregated after the [`METRICS`] and reaching_time.
const OPTIONAL: [(&str, Value); 6] = [
    ("time_outside", |r| Some(r.time_outside)),
    ("left_envelope_at", |r| r.left_envelope_at),
    ("overshoot", |r| r.step.overshoot),
    ("peak_time", |r| r.step.peak_time),
    ("settling_time_rho_inf", |r| r.step.settling_time_rho_inf),
    ("steady_state_error", |r| r.step.steady_state_error),
];

/// The names of the aggregated metrics, in order.
fn metric_names() -> impl Iterator<Item = &'static str> {
    METRICS
        .iter()
        .map(|m| m.name())
        .chain(["reaching_time"])
        .chain(OPTIONAL.iter().map(|(n, _)| *n))
}

/// The streaming aggregate of a [`Group`].
#[derive(Debug, Clone, Default)]
struct GroupAcc {
    runs: u64,
    completed: u64,
    held: u64,
    exited: u64,
    stops: [u64; StopCode::ALL.len()],
    not_completed: Vec<u64>,
    metrics: Vec<MetricAcc>,
}

impl GroupAcc {
    fn push(&mut self, r: &Record) {
        self.runs += 1;
        self.held += u64::from(r.held());
        self.exited += u64::from(r.exited == Some(true));
        if let Some(i) = StopCode::ALL.iter().position(|c| *c == r.stop)
            && let Some(c) = self.stops.get_mut(i)
        {
            *c += 1;
        }
        if r.stop != StopCode::Horizon {
            if self.not_completed.len() < LISTED {
                self.not_completed.push(r.index);
            }
            return;
        }
        self.completed += 1;
        if self.metrics.is_empty() {
            self.metrics = metric_names().map(|_| MetricAcc::default()).collect();
        }
        let values = METRICS
            .iter()
            .map(|&mn| Some(r.metric(mn)))
            .chain([r.reaching_time])
            .chain(OPTIONAL.iter().map(|(_, f)| f(r)));
        for (a, v) in self.metrics.iter_mut().zip(values) {
            if let Some(v) = v {
                a.push(v);
            }
        }
    }

    fn sketched(&self) -> bool {
        self.metrics.iter().any(MetricAcc::sketched)
    }

    fn finish(self) -> Group {
        let mut stops: IndexMap<String, u64> = StopCode::ALL
            .iter()
            .zip(self.stops)
            .filter(|(_, n)| *n > 0)
            .map(|(c, n)| (c.name().to_string(), n))
            .collect();
        stops.sort_keys();
        let mut accs = self.metrics.into_iter();
        let metrics = metric_names()
            .map(|n| {
                (
                    n.to_string(),
                    accs.next().map(MetricAcc::finish).unwrap_or_default(),
                )
            })
            .collect();
        Group {
            runs: self.runs,
            completed: self.completed,
            envelope_held: self.held,
            exited: self.exited,
            stops,
            not_completed: self.not_completed,
            metrics,
        }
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
    /// The metric's value (`"inf"` in `summary.json` when infinite: a run with
    /// J_u = +inf is the worst case of J_u).
    #[serde(serialize_with = "number_or_token")]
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
    /// How the medians were computed, when not all exactly: a group of more than
    /// [`EXACT_CAP`] values has its median from a sketch (absent: every median exact).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub median_method: Option<String>,
}

/// A number, or `"inf"`, `"-inf"`, `"nan"` (JSON has no non-finite numbers).
fn number_or_token<S: serde::Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    if v.is_finite() {
        s.serialize_f64(*v)
    } else {
        s.serialize_str(&super::runs_csv::token(*v))
    }
}

/// The disturbance of a worst case as `summary.json` writes it.
fn dist_json(d: DisturbanceDraw) -> serde_json::Value {
    match d {
        DisturbanceDraw::Sine {
            amplitude,
            omega,
            phase,
        } => serde_json::json!({"amplitude": amplitude, "omega": omega, "phase": phase}),
        DisturbanceDraw::Random { bound, tau, seed } => {
            serde_json::json!({"bound": bound, "tau": tau, "seed": seed})
        }
    }
}

fn params(m: &Manifest, g: u64) -> IndexMap<String, f64> {
    m.axes
        .iter()
        .zip(grid_indices(&m.axes, g))
        .map(|(a, i)| (a.key.clone(), a.values.get(i).copied().unwrap_or(f64::NAN)))
        .collect()
}

/// The summary of records `recs` (sorted by index) of sweep `m`: [`SummaryAcc`] fed
/// every record.
pub(super) fn summarize(m: &Manifest, recs: &[Record]) -> Summary {
    let mut acc = SummaryAcc::new(m);
    for r in recs {
        acc.push(r);
    }
    acc.finish()
}

/// `summary.json` computed in one pass over the records, in index order, with memory
/// independent of the number of runs (per group and metric: at most [`EXACT_CAP`]
/// values, then a sketch of at most 2 x [`MAX_BUCKETS`] buckets; the groups are the
/// axis values, every grid point's summary, and the whole sweep).
///
/// Every statistic is exact (the same as [`Agg::of`] over all values) but the median of
/// a group of more than [`EXACT_CAP`] values, which comes from a DDSketch-style
/// logarithmic histogram within a relative error of [`SKETCH_ALPHA`] (`median_method`
/// says so in `summary.json`).
///
/// Metric statistics cover the completed runs only (stop = horizon); the others are
/// counted in `stops` and listed in `not_completed`. The worst case of a metric is
/// over every simulated run, whatever its stop (the stop is in the entry): its
/// largest value, `+inf` above every number, NaN never, the lowest index on ties.
pub struct SummaryAcc<'m> {
    m: &'m Manifest,
    overall: GroupAcc,
    axes: Vec<Vec<GroupAcc>>,
    grid: Vec<GridPoint>,
    open: Option<(u64, GroupAcc)>,
    idx: (u64, Vec<usize>),
    worst: Vec<Option<(f64, Record)>>,
    runs: u64,
    grid_sketched: bool,
}

impl<'m> SummaryAcc<'m> {
    /// An empty summary of sweep `m`.
    pub fn new(m: &'m Manifest) -> Self {
        Self {
            m,
            overall: GroupAcc::default(),
            axes: m
                .axes
                .iter()
                .map(|a| vec![GroupAcc::default(); a.values.len()])
                .collect(),
            grid: Vec::new(),
            open: None,
            idx: (0, grid_indices(&m.axes, 0)),
            worst: vec![None; METRICS.len()],
            runs: 0,
            grid_sketched: false,
        }
    }

    /// Adds the next run (records must come in increasing index order).
    pub fn push(&mut self, r: &Record) {
        self.runs += 1;
        self.overall.push(r);
        if self.idx.0 != r.grid {
            self.idx = (r.grid, grid_indices(&self.m.axes, r.grid));
        }
        for (vals, &vi) in self.axes.iter_mut().zip(&self.idx.1) {
            if let Some(g) = vals.get_mut(vi) {
                g.push(r);
            }
        }
        if !self.m.axes.is_empty() {
            if self.open.as_ref().is_some_and(|(g, _)| *g != r.grid) {
                self.close_grid_point();
            }
            self.open
                .get_or_insert_with(|| (r.grid, GroupAcc::default()))
                .1
                .push(r);
        }
        if r.stop == StopCode::InfeasibleInitial {
            return;
        }
        for (w, &mn) in self.worst.iter_mut().zip(&METRICS) {
            let v = r.metric(mn);
            if !v.is_nan() && w.as_ref().is_none_or(|(best, _)| v > *best) {
                *w = Some((v, r.clone()));
            }
        }
    }

    fn close_grid_point(&mut self) {
        if let Some((g, acc)) = self.open.take() {
            self.grid_sketched |= acc.sketched();
            self.grid.push(GridPoint {
                grid_point: g,
                params: params(self.m, g),
                group: acc.finish(),
            });
        }
    }

    /// The summary of the runs pushed.
    pub fn finish(mut self) -> Summary {
        self.close_grid_point();
        let m = self.m;
        let sketched = self.overall.sketched()
            || self.axes.iter().flatten().any(GroupAcc::sketched)
            || self.grid_sketched;
        let axes = m
            .axes
            .iter()
            .zip(self.axes)
            .map(|(a, accs)| {
                let vals = a
                    .values
                    .iter()
                    .zip(accs)
                    .map(|(&value, g)| AxisValue {
                        value,
                        group: g.finish(),
                    })
                    .collect();
                (a.key.clone(), vals)
            })
            .collect();
        let mut worst_case = IndexMap::new();
        for (mn, w) in METRICS.iter().zip(self.worst) {
            if let Some((value, r)) = w {
                worst_case.insert(
                    mn.name().to_string(),
                    Worst {
                        value,
                        index: r.index,
                        grid_point: r.grid,
                        params: params(m, r.grid),
                        seed: r.seed,
                        x0: r.x0,
                        disturbance: r.dist.map(dist_json),
                        stop: r.stop.name().to_string(),
                    },
                );
            }
        }
        Summary {
            sweep: m.name.clone(),
            scenario: m.scenario.clone(),
            controller: m.controller.clone(),
            runs_total: self.runs,
            d_max: m.d_max,
            overall: self.overall.finish(),
            axes,
            grid: self.grid,
            worst_case,
            median_method: sketched.then(|| {
                format!(
                    "exact for groups of at most {EXACT_CAP} values; above, a DDSketch \
                     logarithmic histogram with relative error <= {SKETCH_ALPHA}"
                )
            }),
        }
    }
}

/// A metric against one axis: the median line and the min..max band.
#[derive(Debug, Clone, PartialEq)]
pub struct LineFigure {
    /// The axis key (x label).
    pub x_label: String,
    /// The metric (y label).
    pub y_label: String,
    /// The axis values.
    pub xs: Vec<f64>,
    /// Median per value.
    pub median: Vec<f64>,
    /// Smallest per value.
    pub min: Vec<f64>,
    /// Largest per value.
    pub max: Vec<f64>,
    /// The axis in words (`"surface slope c"`), when the key's last part is known.
    pub x_words: Option<String>,
    /// A horizontal reference line (J_peak = 1 when the metric is J_peak).
    pub y_ref: Option<f64>,
    /// The theory's threshold on the axis, c = sup(-rho') = lambda (rho0 - rho_inf),
    /// when the axis is the surface slope c of an as-written law (see [`annotate`]).
    pub threshold: Option<f64>,
}

/// The distribution of a metric over all runs (a sweep without axes, e.g. Monte Carlo).
#[derive(Debug, Clone, PartialEq)]
pub struct HistogramFigure {
    /// The metric (x label).
    pub x_label: String,
    /// Its finite values, one per run.
    pub values: Vec<f64>,
    /// The worst run: value and run index.
    pub worst: Option<(f64, u64)>,
    /// A reference value on the x axis (J_peak = 1).
    pub reference: Option<f64>,
}

/// A statistic of a metric over two axes.
#[derive(Debug, Clone, PartialEq)]
pub struct HeatmapFigure {
    /// The first axis key.
    pub x_label: String,
    /// The second axis key.
    pub y_label: String,
    /// Colour bar label (`<stat> <metric>`).
    pub z_label: String,
    /// First axis values.
    pub xs: Vec<f64>,
    /// Second axis values.
    pub ys: Vec<f64>,
    /// `values[i][j]` at (xs\[i\], ys\[j\]); NaN where there are no runs.
    pub values: Vec<Vec<f64>>,
    /// The first axis in words, when known.
    pub x_words: Option<String>,
    /// The second axis in words, when known.
    pub y_words: Option<String>,
    /// The level of a contour line (J_peak = 1 when the metric is J_peak).
    pub contour: Option<f64>,
}

/// What a summary figure shows.
#[derive(Debug, Clone, PartialEq)]
pub enum FigureKind {
    /// One axis.
    Line(LineFigure),
    /// Two axes.
    Heatmap(HeatmapFigure),
    /// No axis: the distribution over all runs.
    Histogram(HistogramFigure),
}

/// One summary figure: file stem (`summary`, `summary_<k>`), title and data.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// File name without extension.
    pub stem: String,
    /// Title.
    pub title: String,
    /// What it shows.
    pub kind: FigureKind,
}

/// The summary figures of sweep `m`: none without axes, a line for one axis, a heat map
/// of `plot.stat` for two, one line per axis (over the other axes) for more.
pub fn figures(m: &Manifest, s: &Summary) -> Vec<Figure> {
    let line = |stem: String, a: &super::file::Axis| -> Option<Figure> {
        let metric = m.plot.metric.name();
        let vals = s.axes.get(&a.key)?;
        let get = |f: fn(&Agg) -> Option<f64>| -> Vec<f64> {
            vals.iter()
                .map(|v| v.group.metrics.get(metric).and_then(f).unwrap_or(f64::NAN))
                .collect()
        };
        Some(Figure {
            stem,
            title: format!(
                "{}: {metric} against {} ({} runs)",
                m.name, a.key, s.runs_total
            ),
            kind: FigureKind::Line(LineFigure {
                x_label: a.key.clone(),
                y_label: metric.to_string(),
                xs: a.values.clone(),
                median: get(|g| g.median),
                min: get(|g| g.min),
                max: get(|g| g.max),
                x_words: key_words(&a.key),
                y_ref: (metric == MetricName::JPeak.name()).then_some(1.0),
                threshold: None,
            }),
        })
    };
    match m.axes.as_slice() {
        [] => Vec::new(),
        [a] => line("summary".into(), a).into_iter().collect(),
        [ax, ay] => vec![heatmap(m, s, ax, ay)],
        many => many
            .iter()
            .enumerate()
            .filter_map(|(k, a)| line(format!("summary_{k}"), a))
            .collect(),
    }
}

fn heatmap(m: &Manifest, s: &Summary, ax: &super::file::Axis, ay: &super::file::Axis) -> Figure {
    let metric = m.plot.metric.name();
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
    let stat = m.plot.stat.name();
    Figure {
        stem: "summary".into(),
        title: format!("{}: {stat} {metric} ({} runs)", m.name, s.runs_total),
        kind: FigureKind::Heatmap(HeatmapFigure {
            x_label: ax.key.clone(),
            y_label: ay.key.clone(),
            z_label: format!("{stat} {metric}"),
            xs: ax.values.clone(),
            ys: ay.values.clone(),
            values,
            x_words: key_words(&ax.key),
            y_words: key_words(&ay.key),
            contour: (metric == MetricName::JPeak.name()).then_some(1.0),
        }),
    }
}

/// The words for an axis key, from its last part (`controllers.ppf.c` -> "surface
/// slope c"); `None` for a key this does not know.
pub fn key_words(key: &str) -> Option<String> {
    let last = key.rsplit('.').next().unwrap_or(key);
    let words = match last {
        "c" => "surface slope c",
        "lambda" => "PPF decay rate lambda",
        "rho0" => "initial envelope width rho0",
        "rho_inf" => "final envelope width rho_inf",
        "u_max" => "actuator limit u_max",
        "k0" => "outer gain k0",
        "k1" => "gain k1",
        "gamma" => "gain exponent gamma",
        "eps0" => "gain eps0",
        "eps" => "gain eps",
        "delta" => "sign smoothing delta",
        "amplitude" => "disturbance amplitude",
        "omega" => "disturbance frequency omega",
        "dt" => "time step dt",
        "t_end" => "horizon t_end",
        _ => return None,
    };
    Some(words.to_string())
}

/// Adds what only the sweep's scenarios know to its figures: the theory's threshold
/// c = sup(-rho') = lambda (rho0 - rho_inf) on a line over `controllers.<C>.c` when
/// controller C is the as-written PPF law (its surface e2 + c e1/rho holds the envelope
/// only for c above it; from the first grid point's PPF, so only when no PPF key is
/// swept).
pub fn annotate(figures: &mut [Figure], sweep: &super::Sweep) {
    let Some(p) = sweep.points.first() else {
        return;
    };
    let m = &sweep.manifest;
    if p.def.spec.law != ppsmc_core::prelude::LawKind::PpfAsWritten
        || m.axes.iter().any(|a| a.key.starts_with("ppf."))
    {
        return;
    }
    let c_key = format!("controllers.{}.c", m.controller);
    let ppf = &p.scn.ppf;
    let c_star = ppf.lambda() * (ppf.rho0() - ppf.rho_inf());
    for f in figures {
        if let FigureKind::Line(l) = &mut f.kind
            && l.x_label == c_key
        {
            l.threshold = Some(c_star);
        }
    }
}

/// The J_peak histogram of a sweep without axes, from `runs.csv` in `out` (`None`
/// when the sweep has axes, one run, or its file cannot be read).
pub fn histogram(out: &std::path::Path, m: &Manifest, s: &Summary) -> Option<Figure> {
    if !m.axes.is_empty() || m.runs_total < 2 {
        return None;
    }
    // Read in pieces: only the J_peak column is parsed and kept (8 B a run; its cells
    // are numbers or the tokens `inf`, `-inf`, `nan`, or empty for a run not
    // simulated, and only the finite numbers count).
    let file = std::fs::File::open(out.join("runs.csv")).ok()?;
    let mut rd = super::runs_csv::reader_of(std::io::BufReader::with_capacity(1 << 16, file));
    let metric = MetricName::JPeak;
    let col = rd.headers().ok()?.iter().position(|h| h == metric.name())?;
    let values: Vec<f64> = rd
        .records()
        .filter_map(|r| r.ok())
        .filter_map(|r| r.get(col).and_then(|c| c.parse::<f64>().ok()))
        .filter(|v| v.is_finite())
        .collect();
    if values.is_empty() {
        return None;
    }
    let name = metric.name();
    let worst = s.worst_case.get(name).map(|w| (w.value, w.index));
    Some(Figure {
        stem: "summary".into(),
        title: format!(
            "{}: {name} of {} runs (|e1| <= rho held where {name} <= 1)",
            m.name,
            values.len()
        ),
        kind: FigureKind::Histogram(HistogramFigure {
            x_label: format!("{name} = max |e1|/rho [-]"),
            values,
            worst,
            reference: Some(1.0),
        }),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_even_and_odd_counts() {
        assert_eq!(Agg::of(vec![3.0, 1.0, 2.0]).median, Some(2.0));
        assert_eq!(Agg::of(vec![4.0, 1.0, 2.0, 3.0]).median, Some(2.5));
        assert_eq!(Agg::of(vec![]).median, None);
    }
}
