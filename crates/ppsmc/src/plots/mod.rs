//! Figures: the paper's Fig. 1 (first order) and Fig. 2 (second order) for any number of
//! overlaid runs, and plots of parameter sweeps (a line with a min..max band, a heat map).
//!
//! Every figure is written twice, as `<stem>.png` (raster) and `<stem>.svg` (vector, text as
//! `<text>` elements). Both files are rendered to a hidden temporary file in the same
//! folder and then renamed into place, so a reader never sees a half-written figure.
//! Text uses the DejaVu Sans font embedded in the binary (no system fonts are needed).
//! Non-finite samples are skipped (a line is broken where they occur); an empty trace is
//! an error, not a panic.
//!
//! Layout of the module: `canvas` (fonts, colours, rendering to both files), `layout`
//! (axis ranges, ticks, legend placement, line preparation), `panel` (the drawing
//! pieces every figure shares), and one file per figure (`second_order`,
//! `first_order`, `sweep`, `heatmap`).

mod canvas;
mod first_order;
mod glyphs;
mod heatmap;
mod histogram;
mod layout;
mod legend;
mod panel;
mod robot;
mod runs;
mod second_order;
mod sweep;
#[cfg(test)]
mod tests;

use std::path::Path;

use anyhow::{Result, bail};

use ppsmc_sim::prelude::Stop;
use ppsmc_sim::trace::Trace;

pub use crate::scenario::Labels;
use ppsmc_engine::sweep::{HeatmapFigure, HistogramFigure, LineFigure};

use canvas::render;
pub use robot::{JointPanels, robot_figure};

/// One run to draw: its controller's label and colour, its initial condition's dash
/// pattern and label, its trace and how it ended.
#[derive(Debug, Clone)]
pub struct Series<'a> {
    /// The controller's legend label, e.g. `"PPF-aware SMC"` (one entry per `group`).
    pub label: String,
    /// The recorded run.
    pub trace: &'a Trace,
    /// The controller's index: runs of one controller share a colour.
    pub group: usize,
    /// The initial condition's index: runs from one initial condition share a dash
    /// pattern (solid for the first).
    pub variant: usize,
    /// The initial condition's legend label, e.g. `"e(0) = [1, 0]"` (listed when the
    /// figure has several initial conditions).
    pub variant_label: String,
    /// How the run ended; one that stopped before the horizon gets an exit marker with
    /// its time.
    pub stop: Stop,
}

impl<'a> Series<'a> {
    /// Run `trace` of controller `group` (the only initial condition, ran to the
    /// horizon).
    pub fn new(label: impl Into<String>, trace: &'a Trace, group: usize) -> Self {
        Self {
            label: label.into(),
            trace,
            group,
            variant: 0,
            variant_label: String::new(),
            stop: Stop::Horizon,
        }
    }

    /// The same run from initial condition `variant`, labelled `label`.
    #[must_use]
    pub fn initial(mut self, variant: usize, label: impl Into<String>) -> Self {
        self.variant = variant;
        self.variant_label = label.into();
        self
    }

    /// The same run, ended by `stop`.
    #[must_use]
    pub fn stopped(mut self, stop: Stop) -> Self {
        self.stop = stop;
        self
    }
}

/// What a run figure says besides its runs: the title, the variables' names and units,
/// and the horizon (the time axis ends there even when every run stopped earlier).
#[derive(Debug, Clone, Copy)]
pub struct Meta<'a> {
    /// The figure's title.
    pub title: &'a str,
    /// Axis labels (names and units).
    pub labels: &'a Labels,
    /// The horizon t_end, s (`None`: the longest trace's end).
    pub t_end: Option<f64>,
}

/// The neutral labels ("e1", "e2", "u", "t [s]").
static NEUTRAL: Labels = Labels {
    e1: None,
    e2: None,
    u: None,
    time: None,
};

impl<'a> Meta<'a> {
    /// Title `title` with neutral labels and the time axis ending with the longest trace.
    pub fn new(title: &'a str) -> Self {
        Self {
            title,
            labels: &NEUTRAL,
            t_end: None,
        }
    }
}

/// Width of the run figures (Fig. 1, Fig. 2), pixels.
const FIG_WIDTH: u32 = 1400;
/// Height of the six panels of Fig. 2 plus the title, pixels (the legend adds to it).
const FIG2_PANELS_HEIGHT: u32 = 1440;
/// Height of the three panels of Fig. 1 plus the title, pixels (the legend and notes
/// add to it).
const FIG1_PANELS_HEIGHT: u32 = 1260;
/// Size of the sweep line plot.
const SWEEP_LINE_SIZE: (u32, u32) = (1200, 800);
/// Size of the sweep heat map.
const HEATMAP_SIZE: (u32, u32) = (1300, 950);

/// Writes `<stem>.png` and `<stem>.svg` with the six panels of the paper's Fig. 2 (and
/// more) for any number of overlaid second-order runs: (a) e1(t) with the shaded ±rho(t)
/// envelope, (b) the normalised error |e1|/rho(t) with the line |e1| = rho, (c) e2(t),
/// (d) the phase portrait e2 vs e1, (e) the control u(t), (f) the sliding variable s(t).
///
/// Runs of one controller (`group`) share a colour, runs from one initial condition
/// (`variant`) a dash pattern; one legend below the panels lists them. Intervals where
/// a run has |e1| > rho are shaded in (a) and (b), and a run that stopped before the
/// horizon ends in a cross, with its time written in (a). The envelope is drawn from the
/// longest run's `rho`; the normalised error of each run uses that run's own `rho`.
///
/// # Errors
/// If `series` is empty, a trace is empty, or a file cannot be written.
pub fn second_order_figure(stem: &Path, meta: &Meta<'_>, series: &[Series<'_>]) -> Result<()> {
    check_series(series)?;
    canvas::ensure_fonts()?;
    let legend = second_order::legend(series);
    let legend_height = legend::strip_height(&legend, FIG_WIDTH);
    let fig = second_order::SecondOrder {
        meta: *meta,
        series,
        legend,
        legend_height,
    };
    render(stem, (FIG_WIDTH, FIG2_PANELS_HEIGHT + legend_height), &fig)
}

/// Writes `<stem>.png` and `<stem>.svg` with the panels of the paper's Fig. 1 for any
/// number of overlaid first-order runs: (a) the state x(t) with the shaded ±rho(t)
/// envelope (from the longest run's `rho`), (b) the normalised error |x|/rho(t), where
/// the band near rho_inf and the chattering stay readable, (c) the control u(t); one
/// legend below them.
///
/// `notes` are lines of text drawn in a box below the legend (long lines are wrapped),
/// e.g. `"x0 = 4.0 not simulated: |x0| >= rho0 = 4 (outside the envelope at t = 0)"`.
///
/// # Errors
/// If `series` is empty, a trace is empty, or a file cannot be written.
pub fn first_order_figure(
    stem: &Path,
    meta: &Meta<'_>,
    series: &[Series<'_>],
    notes: &[String],
) -> Result<()> {
    check_series(series)?;
    canvas::ensure_fonts()?;
    let note_lines = layout::wrap_notes(notes, f64::from(FIG_WIDTH) - 100.0);
    let notes_height = layout::notes_box_height(note_lines.len());
    let legend = first_order::legend(series);
    let legend_height = legend::strip_height(&legend, FIG_WIDTH);
    let fig = first_order::FirstOrder {
        meta: *meta,
        series,
        note_lines: &note_lines,
        notes_height,
        legend,
        legend_height,
    };
    let size = (FIG_WIDTH, FIG1_PANELS_HEIGHT + legend_height + notes_height);
    render(stem, size, &fig)
}

/// Writes `<stem>.png` and `<stem>.svg`: a metric against one swept parameter, as the
/// median line (with markers) over a shaded min..max band.
///
/// `xs`, `median`, `min` and `max` must have the same length; points are drawn in order of
/// increasing x, and a point whose value is not finite is skipped.
///
/// # Errors
/// If the slices are empty or of different lengths, or a file cannot be written.
#[allow(clippy::too_many_arguments)]
pub fn sweep_line(
    stem: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    xs: &[f64],
    median: &[f64],
    min: &[f64],
    max: &[f64],
) -> Result<()> {
    let fig = LineFigure {
        x_label: x_label.to_string(),
        y_label: y_label.to_string(),
        xs: xs.to_vec(),
        median: median.to_vec(),
        min: min.to_vec(),
        max: max.to_vec(),
        x_words: None,
        y_ref: None,
        threshold: None,
    };
    line_figure(stem, title, &fig)
}

/// Writes `<stem>.png` and `<stem>.svg` of a sweep's line figure: the median line over
/// the min..max band, with the axis in words (the key path below), the horizontal
/// reference line `y_ref` (J_peak = 1) and the theory's threshold on the axis when set.
///
/// # Errors
/// If the data are empty or of different lengths, or a file cannot be written.
pub fn line_figure(stem: &Path, title: &str, l: &LineFigure) -> Result<()> {
    let n = l.xs.len();
    if n == 0 {
        bail!("sweep_line {title:?}: no points to plot");
    }
    if l.median.len() != n || l.min.len() != n || l.max.len() != n {
        bail!(
            "sweep_line {title:?}: length mismatch (xs {n}, median {}, min {}, max {})",
            l.median.len(),
            l.min.len(),
            l.max.len()
        );
    }
    let fig = sweep::SweepLineFig {
        title,
        x_label: l.x_words.as_deref().unwrap_or(&l.x_label),
        x_key: l.x_words.as_ref().map(|_| l.x_label.as_str()),
        y_label: &l.y_label,
        xs: &l.xs,
        median: &l.median,
        min: &l.min,
        max: &l.max,
        y_ref: l.y_ref,
        threshold: l.threshold,
    };
    render(stem, SWEEP_LINE_SIZE, &fig)
}

/// Writes `<stem>.png` and `<stem>.svg`: a heat map of a metric over two swept parameters,
/// `values[i][j]` being the value at (`xs[i]`, `ys[j]`), with a colour bar labelled
/// `z_label` spanning the finite value range.
///
/// Cells are drawn on an even grid (one cell per swept value, ticks labelled with the
/// values), so log-spaced sweeps read as well as linear ones. Small grids get the value
/// printed in each cell; non-finite cells are grey.
///
/// # Errors
/// If the grid is empty or its shape does not match `xs` and `ys`, or a file cannot be
/// written.
#[allow(clippy::too_many_arguments)]
pub fn sweep_heatmap(
    stem: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    z_label: &str,
    xs: &[f64],
    ys: &[f64],
    values: &[Vec<f64>],
) -> Result<()> {
    let fig = HeatmapFigure {
        x_label: x_label.to_string(),
        y_label: y_label.to_string(),
        z_label: z_label.to_string(),
        xs: xs.to_vec(),
        ys: ys.to_vec(),
        values: values.to_vec(),
        x_words: None,
        y_words: None,
        contour: None,
    };
    heatmap_figure(stem, title, &fig)
}

/// Writes `<stem>.png` and `<stem>.svg` of a sweep's heat map (see [`sweep_heatmap`]),
/// with the axes in words (key paths below or beside) and the contour at `contour`
/// (J_peak = 1) drawn as the boundary between the cells on either side of it.
///
/// # Errors
/// If the grid is empty or its shape does not match the axes, or a file cannot be
/// written.
pub fn heatmap_figure(stem: &Path, title: &str, h: &HeatmapFigure) -> Result<()> {
    let (xs, ys, values) = (&h.xs, &h.ys, &h.values);
    if xs.is_empty() || ys.is_empty() {
        bail!(
            "sweep_heatmap {title:?}: empty axis (xs {}, ys {})",
            xs.len(),
            ys.len()
        );
    }
    if values.len() != xs.len() {
        bail!(
            "sweep_heatmap {title:?}: {} rows of values for {} x values",
            values.len(),
            xs.len()
        );
    }
    if let Some((i, row)) = values.iter().enumerate().find(|(_, r)| r.len() != ys.len()) {
        bail!(
            "sweep_heatmap {title:?}: row {i} has {} values for {} y values",
            row.len(),
            ys.len()
        );
    }
    let y_label = match &h.y_words {
        Some(w) => format!("{w}  ({})", h.y_label),
        None => h.y_label.clone(),
    };
    let fig = heatmap::HeatmapFig {
        title,
        x_label: h.x_words.as_deref().unwrap_or(&h.x_label),
        x_key: h.x_words.as_ref().map(|_| h.x_label.as_str()),
        y_label: &y_label,
        z_label: &h.z_label,
        xs,
        ys,
        values,
        contour: h.contour,
    };
    render(stem, HEATMAP_SIZE, &fig)
}

/// Writes `<stem>.png` and `<stem>.svg`: the histogram of a metric over all runs, with
/// the reference line (J_peak = 1: the envelope's edge) and the worst run marked.
///
/// # Errors
/// If there is no finite value, or a file cannot be written.
pub fn histogram_figure(stem: &Path, title: &str, h: &HistogramFigure) -> Result<()> {
    if !h.values.iter().any(|v| v.is_finite()) {
        bail!("histogram {title:?}: no finite value to plot");
    }
    render(stem, SWEEP_LINE_SIZE, &histogram::HistogramFig { title, h })
}

fn check_series(series: &[Series<'_>]) -> Result<()> {
    if series.is_empty() {
        bail!("no series to plot");
    }
    for s in series {
        if s.trace.is_empty() {
            bail!("series {:?} has an empty trace", s.label);
        }
    }
    Ok(())
}
