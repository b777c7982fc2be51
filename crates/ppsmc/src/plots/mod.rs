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
mod heatmap;
mod layout;
mod panel;
mod second_order;
mod sweep;
#[cfg(test)]
mod tests;

use std::path::Path;

use anyhow::{Result, bail};

use ppsmc_sim::trace::Trace;

use canvas::render;

/// One run to draw: its legend label and its trace.
#[derive(Debug, Clone)]
pub struct Series<'a> {
    /// Legend label, e.g. `"PPF-aware SMC"`.
    pub label: String,
    /// The recorded run.
    pub trace: &'a Trace,
}

/// Size of the second-order figure (Fig. 2), pixels.
const FIG2_SIZE: (u32, u32) = (1400, 1000);
/// Width of the first-order figure (Fig. 1); its height grows with the notes box.
const FIG1_WIDTH: u32 = 1400;
/// Height of the two panels of Fig. 1 plus the title, pixels.
const FIG1_PANELS_HEIGHT: u32 = 960;
/// Size of the sweep line plot.
const SWEEP_LINE_SIZE: (u32, u32) = (1200, 800);
/// Size of the sweep heat map.
const HEATMAP_SIZE: (u32, u32) = (1300, 950);

/// Writes `<stem>.png` and `<stem>.svg` with the four panels of the paper's Fig. 2 for any
/// number of overlaid second-order runs: (a) position e1(t) with the shaded ±rho(t)
/// envelope, (b) velocity e2(t), (c) the normalised error |e1|/rho(t) with the line
/// |e1| = rho, (d) the phase portrait e2 vs e1.
///
/// Each run gets its own colour and a legend entry in every panel. The envelope is drawn
/// once, from the first series' `rho` column; the normalised error of each run uses that
/// run's own `rho`.
///
/// # Errors
/// If `series` is empty, a trace is empty, or a file cannot be written.
pub fn second_order_figure(stem: &Path, title: &str, series: &[Series<'_>]) -> Result<()> {
    check_series(series)?;
    render(
        stem,
        FIG2_SIZE,
        &second_order::SecondOrder { title, series },
    )
}

/// Writes `<stem>.png` and `<stem>.svg` with the two panels of the paper's Fig. 1 for any
/// number of overlaid first-order runs: (a) the state x(t) with the shaded ±rho(t)
/// envelope (from the first series' `rho`), (b) the control u(t).
///
/// `notes` are lines of text drawn in a box below the panels (long lines are wrapped),
/// e.g. `"x0 = 4.0 not simulated: |x0| >= rho0 = 4 (outside the envelope at t = 0)"`.
///
/// # Errors
/// If `series` is empty, a trace is empty, or a file cannot be written.
pub fn first_order_figure(
    stem: &Path,
    title: &str,
    series: &[Series<'_>],
    notes: &[String],
) -> Result<()> {
    check_series(series)?;
    canvas::ensure_fonts()?;
    let note_lines = layout::wrap_notes(notes, f64::from(FIG1_WIDTH) - 100.0);
    let notes_height = layout::notes_box_height(note_lines.len());
    let fig = first_order::FirstOrder {
        title,
        series,
        note_lines: &note_lines,
        notes_height,
    };
    let size = (FIG1_WIDTH, FIG1_PANELS_HEIGHT + notes_height);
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
    if xs.is_empty() {
        bail!("sweep_line {title:?}: no points to plot");
    }
    if median.len() != xs.len() || min.len() != xs.len() || max.len() != xs.len() {
        bail!(
            "sweep_line {title:?}: length mismatch (xs {}, median {}, min {}, max {})",
            xs.len(),
            median.len(),
            min.len(),
            max.len()
        );
    }
    let fig = sweep::SweepLineFig {
        title,
        x_label,
        y_label,
        xs,
        median,
        min,
        max,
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
    let fig = heatmap::HeatmapFig {
        title,
        x_label,
        y_label,
        z_label,
        xs,
        ys,
        values,
    };
    render(stem, HEATMAP_SIZE, &fig)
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
