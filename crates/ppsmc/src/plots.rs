//! Figures: the paper's Fig. 1 (first order) and Fig. 2 (second order) for any number of
//! overlaid runs, and plots of parameter sweeps (a line with a min..max band, a heat map).
//!
//! Every figure is written twice, as `<stem>.png` (raster) and `<stem>.svg` (vector, text as
//! `<text>` elements). Both files are rendered to a hidden temporary file in the same
//! folder and then renamed into place, so a reader never sees a half-written figure.
//! Text uses the DejaVu Sans font embedded in the binary (no system fonts are needed).
//! Non-finite samples are skipped (a line is broken where they occur); an empty trace is
//! an error, not a panic.

use std::ffi::OsString;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use anyhow::{Context, Result, anyhow, bail};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use ppsmc_sim::trace::Trace;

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
/// At most this many points per drawn line (min/max decimation keeps the peaks).
const MAX_POINTS: usize = 4000;

/// Font family name under which the embedded DejaVu Sans is registered.
const FAMILY: &str = "sans-serif";

const TITLE_PX: f64 = 30.0;
const CAPTION_PX: f64 = 21.0;
const AXIS_DESC_PX: f64 = 18.0;
const TICK_PX: f64 = 15.0;
const LEGEND_PX: f64 = 15.0;
const NOTE_PX: f64 = 17.0;

/// Line colours of the overlaid runs (the "tab10" palette); cycled past ten runs.
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];
/// Fill of the ±rho envelope.
const ENVELOPE_FILL: RGBColor = RGBColor(110, 150, 200);
/// Boundary lines of the envelope and reference lines.
const REFERENCE: RGBColor = RGBColor(70, 70, 70);
/// Light grid lines.
const GRID: RGBColor = RGBColor(228, 228, 228);

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

// ---------------------------------------------------------------------------------------
// Public API
// ---------------------------------------------------------------------------------------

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
    let fig = SecondOrder { title, series };
    render(stem, FIG2_SIZE, |root| fig.draw(root))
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
    ensure_fonts()?;
    let note_lines = wrap_notes(notes, f64::from(FIG1_WIDTH) - 100.0);
    let notes_height = notes_box_height(note_lines.len());
    let fig = FirstOrder {
        title,
        series,
        note_lines: &note_lines,
        notes_height,
    };
    let size = (FIG1_WIDTH, FIG1_PANELS_HEIGHT + notes_height);
    render(stem, size, |root| fig.draw(root))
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
    let fig = SweepLineFig {
        title,
        x_label,
        y_label,
        xs,
        median,
        min,
        max,
    };
    render(stem, SWEEP_LINE_SIZE, |root| fig.draw(root))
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
    let fig = HeatmapFig {
        title,
        x_label,
        y_label,
        z_label,
        xs,
        ys,
        values,
    };
    render(stem, HEATMAP_SIZE, |root| fig.draw(root))
}

// ---------------------------------------------------------------------------------------
// Fonts and file output
// ---------------------------------------------------------------------------------------

/// Registers the embedded DejaVu Sans (regular and bold) as `"sans-serif"`, once per
/// process; later calls return the first call's outcome.
fn ensure_fonts() -> Result<()> {
    static REGISTERED: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font(FAMILY, FontStyle::Normal, dejavu::sans::regular())
                .map_err(|_| "cannot load the embedded DejaVu Sans font".to_string())?;
            plotters::style::register_font(FAMILY, FontStyle::Bold, dejavu::sans::bold())
                .map_err(|_| "cannot load the embedded DejaVu Sans Bold font".to_string())
        })
        .clone()
        .map_err(|e| anyhow!(e))
}

fn font(px: f64) -> FontDesc<'static> {
    FontDesc::new(FontFamily::Name(FAMILY), px, FontStyle::Normal)
}

/// Width of `text` in pixels in the embedded font (an estimate if the font is missing).
fn text_width(px: f64, text: &str) -> f64 {
    font(px)
        .box_size(text)
        .map(|(w, _)| f64::from(w))
        .unwrap_or(text.chars().count() as f64 * 0.6 * px)
}

fn bold(px: f64) -> FontDesc<'static> {
    FontDesc::new(FontFamily::Name(FAMILY), px, FontStyle::Bold)
}

/// `<stem>.<ext>`, appending (a stem such as `fig.v2` keeps its dot).
fn with_ext(stem: &Path, ext: &str) -> PathBuf {
    let mut s: OsString = stem.as_os_str().to_owned();
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}

/// A hidden temporary name beside `target` that keeps `target`'s extension (the bitmap
/// encoder picks the format from the extension): `dir/.name.png.<pid>.tmp.png`.
fn tmp_path(target: &Path) -> PathBuf {
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "figure".into());
    let ext = target
        .extension()
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_default();
    target.with_file_name(format!(".{name}.{}.tmp.{ext}", std::process::id()))
}

/// Draws the figure on a PNG and an SVG backend and moves both files into place.
fn render<F>(stem: &Path, size: (u32, u32), draw: F) -> Result<()>
where
    F: Fn(&mut dyn Canvas) -> Result<()>,
{
    ensure_fonts()?;
    if let Some(dir) = stem.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create folder {}", dir.display()))?;
    }

    let png = with_ext(stem, "png");
    let tmp = tmp_path(&png);
    let drawn = (|| -> Result<()> {
        let root = BitMapBackend::new(&tmp, size).into_drawing_area();
        let mut canvas = Area(root);
        draw(&mut canvas)?;
        canvas.0.present()?;
        Ok(())
    })();
    let moved = drawn.and_then(|()| {
        std::fs::rename(&tmp, &png).with_context(|| format!("cannot write {}", png.display()))
    });
    if let Err(e) = moved {
        let _ = std::fs::remove_file(&tmp);
        return Err(e.context(format!("rendering {}", png.display())));
    }

    let svg = with_ext(stem, "svg");
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
        let mut canvas = Area(root);
        draw(&mut canvas).with_context(|| format!("rendering {}", svg.display()))?;
        canvas.0.present()?;
    }
    let tmp = tmp_path(&svg);
    let written = std::fs::write(&tmp, text.as_bytes())
        .and_then(|()| std::fs::rename(&tmp, &svg))
        .with_context(|| format!("cannot write {}", svg.display()));
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written
}

/// A drawing area on either backend, so one drawing routine serves PNG and SVG.
trait Canvas {
    fn second_order(&mut self, fig: &SecondOrder<'_, '_>) -> Result<()>;
    fn first_order(&mut self, fig: &FirstOrder<'_, '_>) -> Result<()>;
    fn sweep_line(&mut self, fig: &SweepLineFig<'_>) -> Result<()>;
    fn heatmap(&mut self, fig: &HeatmapFig<'_>) -> Result<()>;
}

struct Area<DB: DrawingBackend>(DrawingArea<DB, Shift>);

impl<DB: DrawingBackend> Canvas for Area<DB>
where
    DB::ErrorType: 'static,
{
    fn second_order(&mut self, fig: &SecondOrder<'_, '_>) -> Result<()> {
        draw_second_order(&self.0, fig)
    }
    fn first_order(&mut self, fig: &FirstOrder<'_, '_>) -> Result<()> {
        draw_first_order(&self.0, fig)
    }
    fn sweep_line(&mut self, fig: &SweepLineFig<'_>) -> Result<()> {
        draw_sweep_line(&self.0, fig)
    }
    fn heatmap(&mut self, fig: &HeatmapFig<'_>) -> Result<()> {
        draw_heatmap(&self.0, fig)
    }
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

// ---------------------------------------------------------------------------------------
// Data helpers
// ---------------------------------------------------------------------------------------

/// Running min/max of finite values.
#[derive(Debug, Clone, Copy)]
struct Extent {
    lo: f64,
    hi: f64,
}

impl Extent {
    fn new() -> Self {
        Self {
            lo: f64::INFINITY,
            hi: f64::NEG_INFINITY,
        }
    }
    fn add(&mut self, v: f64) {
        if v.is_finite() {
            self.lo = self.lo.min(v);
            self.hi = self.hi.max(v);
        }
    }
    fn add_all<'v>(&mut self, vs: impl IntoIterator<Item = &'v f64>) {
        for v in vs {
            self.add(*v);
        }
    }
    fn is_empty(&self) -> bool {
        self.lo > self.hi
    }
    /// The range widened by `frac` of its span on both sides (a degenerate or empty range
    /// gets a sensible width).
    fn padded(&self, frac: f64) -> (f64, f64) {
        if self.is_empty() {
            return (0.0, 1.0);
        }
        let span = self.hi - self.lo;
        if span <= 1e-12 * self.lo.abs().max(self.hi.abs()).max(1e-300) {
            let w = (self.lo.abs() * 0.1).max(0.5);
            return (self.lo - w, self.hi + w);
        }
        (self.lo - frac * span, self.hi + frac * span)
    }
}

/// The finite (x, y) pairs of two columns (pulled into ±[`AXIS_LIMIT`]), split into runs
/// wherever a value is not finite, each run decimated to at most [`MAX_POINTS`] points.
fn segments<'v>(
    xs: impl IntoIterator<Item = &'v f64>,
    ys: impl IntoIterator<Item = f64>,
) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for (&x, y) in xs.into_iter().zip(ys) {
        if x.is_finite() && y.is_finite() {
            cur.push((clamp_coord(x), clamp_coord(y)));
        } else if !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out.into_iter().map(|s| decimate(s, MAX_POINTS)).collect()
}

/// Keeps, per bucket of consecutive points, the first, the lowest, the highest and the
/// last (in their original order), so peaks survive and the path order is kept.
fn decimate(points: Vec<(f64, f64)>, max_points: usize) -> Vec<(f64, f64)> {
    if points.len() <= max_points {
        return points;
    }
    let buckets = (max_points / 4).max(1);
    let n = points.len();
    let mut out = Vec::with_capacity(max_points);
    for b in 0..buckets {
        let lo = b * n / buckets;
        let hi = ((b + 1) * n / buckets).clamp(lo + 1, n);
        let slice = &points[lo..hi];
        let (mut imin, mut imax) = (0, 0);
        for (k, p) in slice.iter().enumerate() {
            if p.1 < slice[imin].1 {
                imin = k;
            }
            if p.1 > slice[imax].1 {
                imax = k;
            }
        }
        let mut idx = [0, imin, imax, slice.len() - 1];
        idx.sort_unstable();
        let mut last = usize::MAX;
        for k in idx {
            if k != last {
                out.push(slice[k]);
                last = k;
            }
        }
    }
    out
}

fn colour(k: usize) -> RGBColor {
    PALETTE[k % PALETTE.len()]
}

fn line_style(k: usize) -> ShapeStyle {
    colour(k).stroke_width(2)
}

/// Corners a legend can take: (position, x from, x to, y from, y to) as fractions of the
/// plot, y upwards, for a legend of relative size (w, h).
fn corners(w: f64, h: f64) -> [(SeriesLabelPosition, f64, f64, f64, f64); 4] {
    [
        (SeriesLabelPosition::UpperRight, 1.0 - w, 1.0, 1.0 - h, 1.0),
        (SeriesLabelPosition::UpperLeft, 0.0, w, 1.0 - h, 1.0),
        (SeriesLabelPosition::LowerRight, 1.0 - w, 1.0, 0.0, h),
        (SeriesLabelPosition::LowerLeft, 0.0, w, 0.0, h),
    ]
}

/// How many data points (lines resampled finely enough that a long straight segment
/// counts too) fall under a legend in each corner.
fn corner_counts(
    data: &[&[(f64, f64)]],
    x: (f64, f64),
    y: (f64, f64),
    w: f64,
    h: f64,
) -> [usize; 4] {
    let boxes = corners(w, h);
    let mut counts = [0usize; 4];
    let mut hit = |fx: f64, fy: f64| {
        for (c, b) in boxes.iter().enumerate() {
            if fx >= b.1 && fx <= b.2 && fy >= b.3 && fy <= b.4 {
                counts[c] += 1;
            }
        }
    };
    let norm = |p: (f64, f64)| ((p.0 - x.0) / (x.1 - x.0), (p.1 - y.0) / (y.1 - y.0));
    for pts in data {
        let mut prev: Option<(f64, f64)> = None;
        for &p in pts.iter() {
            let q = norm(p);
            if let Some(o) = prev {
                let d = (q.0 - o.0).hypot(q.1 - o.1);
                let steps = ((d / 0.01).ceil() as usize).min(200);
                for k in 1..steps {
                    let f = k as f64 / steps as f64;
                    hit(o.0 + f * (q.0 - o.0), o.1 + f * (q.1 - o.1));
                }
            }
            hit(q.0, q.1);
            prev = Some(q);
        }
    }
    counts
}

/// Picks the legend corner that covers the fewest data points; if every corner covers
/// some, widens the y range upwards so that the legend sits above the data. Returns the
/// (possibly widened) y range and the corner.
fn fit_legend(
    data: &[&[(f64, f64)]],
    labels: &[&str],
    plot_px: (f64, f64),
    x: (f64, f64),
    y: (f64, f64),
) -> ((f64, f64), SeriesLabelPosition) {
    let (w, h) = legend_fracs(labels, plot_px);
    let (w, h) = (w.clamp(0.05, 0.95), h.clamp(0.05, 0.6));
    let counts = corner_counts(data, x, y, w, h);
    let best = (0..4).min_by_key(|&c| counts[c]).unwrap_or(0);
    if counts[best] == 0 {
        return (y, corners(w, h)[best].0.clone());
    }
    let keep = 1.0 - h - 0.02;
    let hi = y.0 + (y.1 - y.0) / keep;
    let counts = corner_counts(data, x, (y.0, hi), w, h);
    let pos = if counts[1] < counts[0] {
        SeriesLabelPosition::UpperLeft
    } else {
        SeriesLabelPosition::UpperRight
    };
    ((y.0, hi), pos)
}

/// Estimated legend box size as fractions of a plot of `plot_px` pixels (the legend is
/// placed 10 px from the plot edge; the estimate includes that margin).
fn legend_fracs(labels: &[&str], plot_px: (f64, f64)) -> (f64, f64) {
    let widest = labels
        .iter()
        .map(|l| text_width(LEGEND_PX, l))
        .fold(0.0, f64::max);
    let w = widest + 70.0;
    let h = labels.len() as f64 * (LEGEND_PX + 4.0) + 26.0;
    (w / plot_px.0, h / plot_px.1)
}

/// Shortest readable form of a value (about 4 significant digits); see [`fmt_sig`].
fn fmt_num(v: f64) -> String {
    fmt_sig(v, 4)
}

/// The one number formatter of the figures (tick labels of every numeric axis, heat-map
/// cells, legend values): scientific notation with `sig - 1` significant digits, trailing
/// zeros trimmed (`1.5e90`, `1.97e199`, `1e-4`), when |v| >= 1e5 or 0 < |v| < 1e-3;
/// otherwise a decimal with about `sig` significant digits, trailing zeros trimmed
/// (`1.5`, `-2.25`, `1235`). Zero, of either sign, is `0`; a non-finite value is `n/a`.
fn fmt_sig(v: f64, sig: usize) -> String {
    if !v.is_finite() {
        return "n/a".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let sig = sig.clamp(2, 17);
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        let s = format!("{v:.prec$e}", prec = sig - 2);
        return match s.split_once('e') {
            Some((mantissa, exp)) => format!("{}e{exp}", trim_decimals(mantissa)),
            None => s,
        };
    }
    let decimals = (sig as i32 - 1 - a.log10().floor() as i32).clamp(0, 17) as usize;
    trim_decimals(&format!("{v:.decimals$}")).to_string()
}

/// `"1.2500"` -> `"1.25"`, `"3.000"` -> `"3"`; a string without a decimal point is kept.
fn trim_decimals(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

/// No axis end lies beyond ±this, and no drawn coordinate either (see [`clamp_coord`]):
/// plotters' tick search needs a finite span (2e300 at most here), and an infinite one
/// (±1e308 data) makes it loop forever.
const AXIS_LIMIT: f64 = 1e300;
/// The smallest axis span; a narrower range is widened around its middle.
const MIN_AXIS_SPAN: f64 = 1e-200;

/// The coordinate range of a chart axis, from the wanted `(lo, hi)`: every
/// `build_cartesian_2d` goes through here, so plotters always gets a finite range with a
/// finite, positive span. Ends beyond ±[`AXIS_LIMIT`] (or infinite) are clamped to it, a
/// NaN end is replaced by the other end (or the range is 0..1), and a range narrower than
/// [`MIN_AXIS_SPAN`] or 1e-12 of its magnitude is widened around its middle.
fn axis_range((a, b): (f64, f64)) -> Range<f64> {
    let fix = |v: f64| (!v.is_nan()).then(|| v.clamp(-AXIS_LIMIT, AXIS_LIMIT));
    let (lo, hi) = match (fix(a), fix(b)) {
        (Some(a), Some(b)) => (a.min(b), a.max(b)),
        (Some(v), None) | (None, Some(v)) => (v, v),
        (None, None) => (0.0, 1.0),
    };
    let mag = lo.abs().max(hi.abs());
    if hi - lo >= (mag * 1e-12).max(MIN_AXIS_SPAN) {
        return lo..hi;
    }
    let mid = lo / 2.0 + hi / 2.0;
    let w = (mag * 0.1).max(0.5);
    (mid - w).max(-AXIS_LIMIT)..(mid + w).min(AXIS_LIMIT)
}

/// A value to draw, pulled into ±[`AXIS_LIMIT`] so that it lies inside an axis built by
/// [`axis_range`] from the data (plotters does not clip polygons, and a vertex millions of
/// plot heights away would make the fill sweep over billions of pixel rows).
fn clamp_coord(v: f64) -> f64 {
    v.clamp(-AXIS_LIMIT, AXIS_LIMIT)
}

/// Tick-label formatter of an axis over `range` with at most `ticks` labels:
/// [`fmt_sig`] with enough significant digits to tell neighbouring ticks apart (at least
/// 4), and rounding noise around zero (e.g. `-1.4e-17` for the tick at 0) printed as `0`.
fn tick_formatter(range: &Range<f64>, ticks: usize) -> impl Fn(&f64) -> String + use<> {
    let span = (range.end - range.start).abs();
    // Plotters' tick step is at least span / ticks.
    let step = span / ticks.max(1) as f64;
    let mag = range.start.abs().max(range.end.abs());
    let sig = if step > 0.0 && step.is_finite() && mag > 0.0 && mag.is_finite() {
        (mag.log10().floor() - step.log10().floor() + 1.0).clamp(4.0, 15.0) as usize
    } else {
        4
    };
    let zero = step * 1e-6;
    move |v: &f64| {
        let v = if v.abs() <= zero { 0.0 } else { *v };
        fmt_sig(v, sig)
    }
}

/// Greedy word wrap of each note to `width_px` pixels of [`NOTE_PX`] text; continuation
/// lines are indented.
fn wrap_notes(notes: &[String], width_px: f64) -> Vec<String> {
    const INDENT: &str = "    ";
    let mut lines = Vec::new();
    for note in notes {
        let mut line = String::new();
        for word in note.split_whitespace() {
            let candidate = if line.is_empty() || line == INDENT {
                format!("{line}{word}")
            } else {
                format!("{line} {word}")
            };
            if line.trim().is_empty() || text_width(NOTE_PX, &candidate) <= width_px {
                line = candidate;
            } else {
                lines.push(std::mem::replace(&mut line, format!("{INDENT}{word}")));
            }
        }
        if !line.trim().is_empty() {
            lines.push(line);
        }
    }
    lines
}

fn notes_box_height(lines: usize) -> u32 {
    if lines == 0 {
        0
    } else {
        (lines as f64 * (NOTE_PX * 1.45) + 60.0).ceil() as u32
    }
}

// ---------------------------------------------------------------------------------------
// Shared drawing pieces
// ---------------------------------------------------------------------------------------

/// Labels of one panel.
struct PanelText<'t> {
    caption: &'t str,
    x_desc: &'t str,
    y_desc: &'t str,
}

const X_LABEL_AREA: u32 = 52;
const Y_LABEL_AREA: u32 = 84;
const PANEL_MARGIN: (u32, u32, u32, u32) = (8, 8, 12, 28);

/// What a panel's legend lists and the data it should avoid covering.
struct LegendSpec<'d> {
    labels: Vec<&'d str>,
    data: Vec<&'d [(f64, f64)]>,
}

impl<'d> LegendSpec<'d> {
    fn new(labels: &[&'d str], segs: impl IntoIterator<Item = &'d Vec<(f64, f64)>>) -> Self {
        Self {
            labels: labels.to_vec(),
            data: segs.into_iter().map(Vec::as_slice).collect(),
        }
    }
}

/// A titled cartesian panel with a light grid and labelled axes. The y range is widened
/// if the legend needs room above the data; returns the chart and the legend corner.
fn panel<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    text: &PanelText<'_>,
    x: (f64, f64),
    y: (f64, f64),
    legend: &LegendSpec<'_>,
) -> Result<(Chart<'a, DB>, SeriesLabelPosition)>
where
    DB::ErrorType: 'static,
{
    let (w, h) = area.dim_in_pixel();
    let caption_px = if text.caption.is_empty() {
        0.0
    } else {
        CAPTION_PX * 1.6 + 4.0
    };
    let (mt, mb, ml, mr) = PANEL_MARGIN;
    let plot = (
        (f64::from(w) - f64::from(Y_LABEL_AREA + ml + mr)).max(50.0),
        (f64::from(h) - f64::from(X_LABEL_AREA + mt + mb) - caption_px).max(50.0),
    );
    let x = axis_range(x);
    let y = axis_range(y);
    let (y, pos) = fit_legend(
        &legend.data,
        &legend.labels,
        plot,
        (x.start, x.end),
        (y.start, y.end),
    );
    let y = axis_range(y);
    const X_TICKS: usize = 9;
    const Y_TICKS: usize = 8;
    let x_fmt = tick_formatter(&x, X_TICKS);
    let y_fmt = tick_formatter(&y, Y_TICKS);
    let mut builder = ChartBuilder::on(area);
    if !text.caption.is_empty() {
        builder.caption(text.caption, bold(CAPTION_PX));
    }
    let mut chart = builder
        .margin_top(mt)
        .margin_bottom(mb)
        .margin_left(ml)
        .margin_right(mr)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(x, y)?;
    chart
        .configure_mesh()
        .x_desc(text.x_desc)
        .y_desc(text.y_desc)
        .x_labels(X_TICKS)
        .y_labels(Y_TICKS)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style(font(TICK_PX))
        .axis_desc_style(font(AXIS_DESC_PX))
        .bold_line_style(GRID)
        .light_line_style(TRANSPARENT)
        .axis_style(RGBColor(60, 60, 60))
        .set_all_tick_mark_size(5)
        .draw()?;
    Ok((chart, pos))
}

/// Plot-area size of a panel in pixels (for the legend size estimate).
fn plot_px<'a, DB: DrawingBackend + 'a>(chart: &Chart<'a, DB>) -> (f64, f64) {
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    (
        f64::from((xr.end - xr.start).max(1)),
        f64::from((yr.end - yr.start).max(1)),
    )
}

fn draw_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    pos: SeriesLabelPosition,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .position(pos)
        .margin(10)
        .legend_area_size(30)
        .background_style(WHITE.mix(0.9))
        .border_style(RGBColor(160, 160, 160))
        .label_font(font(LEGEND_PX))
        .draw()?;
    Ok(())
}

/// Adds a legend entry drawn as a line of `style` (an empty series carries the label).
fn legend_line<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    label: &str,
    style: ShapeStyle,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    chart
        .draw_series(LineSeries::new(Vec::<(f64, f64)>::new(), style))?
        .label(label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 26, y)], style));
    Ok(())
}

/// Adds a legend entry drawn as a filled box.
fn legend_box<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    label: &str,
    fill: ShapeStyle,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    chart
        .draw_series(LineSeries::new(Vec::<(f64, f64)>::new(), fill))?
        .label(label)
        .legend(move |(x, y)| Rectangle::new([(x, y - 7), (x + 26, y + 7)], fill));
    Ok(())
}

/// Adds a legend entry drawn as a dashed line.
fn legend_dashed<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    label: &str,
    style: ShapeStyle,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    chart
        .draw_series(LineSeries::new(Vec::<(f64, f64)>::new(), style))?
        .label(label)
        .legend(move |(x, y)| {
            EmptyElement::at((x, y))
                + PathElement::new(vec![(0, 0), (9, 0)], style)
                + PathElement::new(vec![(15, 0), (26, 0)], style)
        });
    Ok(())
}

fn draw_lines<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    segs: &[Vec<(f64, f64)>],
    style: ShapeStyle,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    for seg in segs {
        chart.draw_series(LineSeries::new(seg.iter().copied(), style))?;
    }
    Ok(())
}

fn draw_dashed<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    segs: &[Vec<(f64, f64)>],
    style: ShapeStyle,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    for seg in segs {
        chart.draw_series(DashedLineSeries::new(seg.iter().copied(), 9, 6, style))?;
    }
    Ok(())
}

/// The ±rho band of `trace` as filled polygons, with dashed boundary lines.
fn draw_envelope<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    trace: &Trace,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let upper = segments(&trace.t, trace.rho.iter().copied());
    let fill = ENVELOPE_FILL.mix(0.22).filled();
    for seg in &upper {
        let mut poly: Vec<(f64, f64)> = seg.clone();
        poly.extend(seg.iter().rev().map(|&(t, r)| (t, -r)));
        chart.draw_series(std::iter::once(Polygon::new(poly, fill)))?;
    }
    let lower: Vec<Vec<(f64, f64)>> = upper
        .iter()
        .map(|s| s.iter().map(|&(t, r)| (t, -r)).collect())
        .collect();
    let edge = REFERENCE.mix(0.8).stroke_width(1);
    draw_dashed(chart, &upper, edge)?;
    draw_dashed(chart, &lower, edge)?;
    Ok(())
}

/// The figure title above everything; returns the area below it.
fn titled<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<DrawingArea<DB, Shift>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (w, _) = root.dim_in_pixel();
    let (top, rest) = root.split_vertically(58);
    top.draw(&Text::new(
        title.to_string(),
        (w as i32 / 2, 32),
        bold(TITLE_PX)
            .into_text_style(&top)
            .pos(Pos::new(HPos::Center, VPos::Center)),
    ))?;
    Ok(rest)
}

// ---------------------------------------------------------------------------------------
// Fig. 2: second order
// ---------------------------------------------------------------------------------------

struct SecondOrder<'s, 't> {
    title: &'s str,
    series: &'s [Series<'t>],
}

impl SecondOrder<'_, '_> {
    fn draw(&self, canvas: &mut dyn Canvas) -> Result<()> {
        canvas.second_order(self)
    }
}

/// The time span of all series (no margin: the curves start and end at the frame), as a
/// drawable axis range (see [`axis_range`]).
fn time_range(series: &[Series<'_>]) -> (f64, f64) {
    let mut t = Extent::new();
    for s in series {
        t.add_all(&s.trace.t);
    }
    let r = axis_range(t.padded(0.0));
    (r.start, r.end)
}

/// The y extent of a set of lines.
fn extent_of(segs: &[Vec<(f64, f64)>]) -> Extent {
    let mut e = Extent::new();
    for seg in segs {
        e.add_all(seg.iter().map(|p| &p.1));
    }
    e
}

const ENVELOPE_LABEL: &str = "envelope ±rho(t)";
const LIMIT_LABEL: &str = "envelope |e1| = rho";
const START_LABEL: &str = "start (t = 0)";

/// Panel "value vs time inside the ±rho envelope" (Fig. 1 (a), Fig. 2 (a)).
fn envelope_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &PanelText<'_>,
    series: &[Series<'_>],
    t_range: (f64, f64),
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let env = series[0].trace;
    let lines: Vec<Vec<Vec<(f64, f64)>>> = series
        .iter()
        .map(|s| segments(&s.trace.t, s.trace.e1.iter().copied()))
        .collect();
    let upper = segments(&env.t, env.rho.iter().copied());
    let lower = segments(&env.t, env.rho.iter().map(|r| -r));
    let mut y = Extent::new();
    for segs in lines.iter().chain([&upper, &lower]) {
        let e = extent_of(segs);
        y.add(e.lo);
        y.add(e.hi);
    }
    let mut labels: Vec<&str> = vec![ENVELOPE_LABEL];
    labels.extend(series.iter().map(|s| s.label.as_str()));
    let legend = LegendSpec::new(&labels, lines.iter().flatten().chain(&upper).chain(&lower));
    let (mut chart, pos) = panel(area, text, t_range, y.padded(0.06), &legend)?;

    draw_envelope(&mut chart, env)?;
    legend_box(&mut chart, ENVELOPE_LABEL, ENVELOPE_FILL.mix(0.35).filled())?;
    for (k, s) in series.iter().enumerate() {
        draw_lines(&mut chart, &lines[k], line_style(k))?;
        legend_line(&mut chart, &s.label, line_style(k))?;
    }
    draw_legend(&mut chart, pos)
}

/// Panel "one column vs time" for every series, with a zero line.
fn time_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &PanelText<'_>,
    series: &[Series<'_>],
    t_range: (f64, f64),
    column: fn(&Trace) -> &[f64],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let lines: Vec<Vec<Vec<(f64, f64)>>> = series
        .iter()
        .map(|s| segments(&s.trace.t, column(s.trace).iter().copied()))
        .collect();
    let mut y = Extent::new();
    for segs in &lines {
        let e = extent_of(segs);
        y.add(e.lo);
        y.add(e.hi);
    }
    let labels: Vec<&str> = series.iter().map(|s| s.label.as_str()).collect();
    let legend = LegendSpec::new(&labels, lines.iter().flatten());
    let (mut chart, pos) = panel(area, text, t_range, y.padded(0.06), &legend)?;
    let (y_lo, y_hi) = {
        let r = chart.y_range();
        (r.start, r.end)
    };
    if y_lo < 0.0 && y_hi > 0.0 {
        let zero = vec![vec![(t_range.0, 0.0), (t_range.1, 0.0)]];
        draw_lines(&mut chart, &zero, REFERENCE.mix(0.5).stroke_width(1))?;
    }
    for (k, s) in series.iter().enumerate() {
        draw_lines(&mut chart, &lines[k], line_style(k))?;
        legend_line(&mut chart, &s.label, line_style(k))?;
    }
    draw_legend(&mut chart, pos)
}

fn draw_second_order<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &SecondOrder<'_, '_>,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let body = titled(root, fig.title)?;
    let body = body.margin(0, 6, 6, 6);
    let panels = body.split_evenly((2, 2));
    let series = fig.series;
    let env = series[0].trace;
    let t_range = time_range(series);
    let labels: Vec<&str> = series.iter().map(|s| s.label.as_str()).collect();

    envelope_panel(
        &panels[0],
        &PanelText {
            caption: "(a) Position e1(t) within the prescribed envelope ±rho(t)",
            x_desc: "t [s]",
            y_desc: "position e1 [unit]",
        },
        series,
        t_range,
    )?;
    time_panel(
        &panels[1],
        &PanelText {
            caption: "(b) Velocity e2(t)",
            x_desc: "t [s]",
            y_desc: "velocity e2 [unit/s]",
        },
        series,
        t_range,
        |tr| &tr.e2,
    )?;

    // (c) normalised error.
    {
        let norm: Vec<Vec<Vec<(f64, f64)>>> = series
            .iter()
            .map(|s| {
                let n = s
                    .trace
                    .e1
                    .iter()
                    .zip(&s.trace.rho)
                    .map(|(e, r)| e.abs() / r);
                segments(&s.trace.t, n)
            })
            .collect();
        let mut y = Extent::new();
        for segs in &norm {
            let e = extent_of(segs);
            y.add(e.hi);
        }
        y.add(0.0);
        y.add(1.0);
        let (_, y_hi) = y.padded(0.06);
        let y_range = (0.0, y_hi.max(1.15));
        let limit = vec![vec![(t_range.0, 1.0), (t_range.1, 1.0)]];
        let mut l: Vec<&str> = vec![LIMIT_LABEL];
        l.extend(&labels);
        let legend = LegendSpec::new(&l, norm.iter().flatten().chain(&limit));
        let (mut chart, pos) = panel(
            &panels[2],
            &PanelText {
                caption: "(c) Normalised error |e1|/rho(t)  (above 1: outside the envelope)",
                x_desc: "t [s]",
                y_desc: "|e1|/rho [-]",
            },
            t_range,
            y_range,
            &legend,
        )?;
        let top = chart.y_range().end;
        chart.draw_series(std::iter::once(Rectangle::new(
            [(t_range.0, 1.0), (t_range.1, top)],
            RGBColor(214, 39, 40).mix(0.07).filled(),
        )))?;
        let style = BLACK.stroke_width(2);
        draw_dashed(&mut chart, &limit, style)?;
        legend_dashed(&mut chart, LIMIT_LABEL, style)?;
        for (k, s) in series.iter().enumerate() {
            draw_lines(&mut chart, &norm[k], line_style(k))?;
            legend_line(&mut chart, &s.label, line_style(k))?;
        }
        draw_legend(&mut chart, pos)?;
    }

    // (d) phase portrait.
    {
        let phase: Vec<Vec<Vec<(f64, f64)>>> = series
            .iter()
            .map(|s| segments(&s.trace.e1, s.trace.e2.iter().copied()))
            .collect();
        let mut x = Extent::new();
        let mut y = Extent::new();
        for segs in phase.iter().flatten() {
            for p in segs {
                x.add(p.0);
                y.add(p.1);
            }
        }
        let x_range = x.padded(0.06);
        let y_range = y.padded(0.06);
        // The final envelope ±rho(T) of the first series, where it lies in the panel.
        let rho_end = env.rho.iter().rev().copied().find(|r| r.is_finite());
        let finals: Vec<f64> = rho_end
            .map(|r| vec![-r, r])
            .unwrap_or_default()
            .into_iter()
            .filter(|v| *v > x_range.0 && *v < x_range.1)
            .collect();
        // Name only the lines that are drawn (one of them may lie outside the panel).
        let final_label = rho_end.map(|r| match finals.as_slice() {
            [v] if *v < 0.0 => format!("final envelope -rho(T) = -{}", fmt_num(r)),
            [_] => format!("final envelope rho(T) = {}", fmt_num(r)),
            _ => format!("final envelope ±rho(T) = ±{}", fmt_num(r)),
        });
        let mut l: Vec<&str> = Vec::new();
        if let (false, Some(f)) = (finals.is_empty(), &final_label) {
            l.push(f);
        }
        l.extend(&labels);
        l.push(START_LABEL);
        let legend = LegendSpec::new(&l, phase.iter().flatten());
        let (mut chart, pos) = panel(
            &panels[3],
            &PanelText {
                caption: "(d) Phase portrait e2 vs e1",
                x_desc: "position e1 [unit]",
                y_desc: "velocity e2 [unit/s]",
            },
            x_range,
            y_range,
            &legend,
        )?;
        let y_full = {
            let r = chart.y_range();
            (r.start, r.end)
        };
        if let (false, Some(f)) = (finals.is_empty(), &final_label) {
            let style = REFERENCE.mix(0.7).stroke_width(1);
            for &xv in &finals {
                let seg = vec![vec![(xv, y_full.0), (xv, y_full.1)]];
                draw_dashed(&mut chart, &seg, style)?;
            }
            legend_dashed(&mut chart, f, style)?;
        }
        for (k, s) in series.iter().enumerate() {
            draw_lines(&mut chart, &phase[k], line_style(k))?;
            legend_line(&mut chart, &s.label, line_style(k))?;
        }
        for (k, segs) in phase.iter().enumerate() {
            if let Some(&p) = segs.first().and_then(|s| s.first()) {
                chart.draw_series(std::iter::once(Circle::new(p, 6, colour(k).filled())))?;
                chart.draw_series(std::iter::once(Circle::new(p, 6, BLACK.stroke_width(1))))?;
            }
        }
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
            .label(START_LABEL)
            .legend(|(x, y)| {
                // Filled like the markers drawn (each in its series' colour).
                EmptyElement::at((x + 13, y))
                    + Circle::new((0, 0), 6, RGBColor(170, 170, 170).filled())
                    + Circle::new((0, 0), 6, BLACK.stroke_width(1))
            });
        draw_legend(&mut chart, pos)?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Fig. 1: first order
// ---------------------------------------------------------------------------------------

struct FirstOrder<'s, 't> {
    title: &'s str,
    series: &'s [Series<'t>],
    note_lines: &'s [String],
    notes_height: u32,
}

impl FirstOrder<'_, '_> {
    fn draw(&self, canvas: &mut dyn Canvas) -> Result<()> {
        canvas.first_order(self)
    }
}

fn draw_first_order<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &FirstOrder<'_, '_>,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let body = titled(root, fig.title)?;
    let (_, body_h) = body.dim_in_pixel();
    let (plots, notes) = body.split_vertically(body_h.saturating_sub(fig.notes_height));
    let plots = plots.margin(0, 6, 6, 6);
    let panels = plots.split_evenly((2, 1));
    let t_range = time_range(fig.series);

    envelope_panel(
        &panels[0],
        &PanelText {
            caption: "(a) State x(t) within the prescribed envelope ±rho(t)",
            x_desc: "t [s]",
            y_desc: "state x [unit]",
        },
        fig.series,
        t_range,
    )?;
    time_panel(
        &panels[1],
        &PanelText {
            caption: "(b) Control input u(t)",
            x_desc: "t [s]",
            y_desc: "control u [unit/s]",
        },
        fig.series,
        t_range,
        |tr| &tr.u,
    )?;
    if !fig.note_lines.is_empty() {
        draw_notes(&notes, fig.note_lines)?;
    }
    Ok(())
}

/// A framed box of text lines filling `area` (less a margin).
fn draw_notes<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, lines: &[String]) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let (w, h) = area.dim_in_pixel();
    let (x0, y0) = (30, 8);
    let (x1, y1) = (w as i32 - 30, h as i32 - 12);
    area.draw(&Rectangle::new(
        [(x0, y0), (x1, y1)],
        RGBColor(250, 247, 235).filled(),
    ))?;
    area.draw(&Rectangle::new(
        [(x0, y0), (x1, y1)],
        RGBColor(170, 160, 120).stroke_width(1),
    ))?;
    let head = bold(NOTE_PX)
        .into_text_style(area)
        .pos(Pos::new(HPos::Left, VPos::Top));
    area.draw(&Text::new("Notes", (x0 + 14, y0 + 10), head))?;
    let style = font(NOTE_PX)
        .into_text_style(area)
        .pos(Pos::new(HPos::Left, VPos::Top));
    let step = NOTE_PX * 1.45;
    for (k, line) in lines.iter().enumerate() {
        let y = y0 + 12 + ((k + 1) as f64 * step) as i32;
        area.draw(&Text::new(line.clone(), (x0 + 14, y), style.clone()))?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Sweeps
// ---------------------------------------------------------------------------------------

struct SweepLineFig<'s> {
    title: &'s str,
    x_label: &'s str,
    y_label: &'s str,
    xs: &'s [f64],
    median: &'s [f64],
    min: &'s [f64],
    max: &'s [f64],
}

impl SweepLineFig<'_> {
    fn draw(&self, canvas: &mut dyn Canvas) -> Result<()> {
        canvas.sweep_line(self)
    }
}

const BAND_LABEL: &str = "min..max";
const MEDIAN_LABEL: &str = "median";

fn draw_sweep_line<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &SweepLineFig<'_>,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let body = titled(root, fig.title)?;
    let body = body.margin(0, 10, 10, 10);
    let mut order: Vec<usize> = (0..fig.xs.len())
        .filter(|&i| fig.xs[i].is_finite())
        .collect();
    order.sort_by(|&a, &b| fig.xs[a].total_cmp(&fig.xs[b]));

    let mut x = Extent::new();
    let mut y = Extent::new();
    for &i in &order {
        x.add(fig.xs[i]);
        for v in [fig.median[i], fig.min[i], fig.max[i]] {
            y.add(v);
        }
    }

    // Band: runs of points where min and max are both finite.
    let mut band_runs: Vec<Vec<(f64, f64, f64)>> = Vec::new();
    let mut cur = Vec::new();
    for &i in &order {
        let (lo, hi) = (fig.min[i], fig.max[i]);
        if lo.is_finite() && hi.is_finite() {
            cur.push((clamp_coord(fig.xs[i]), clamp_coord(lo), clamp_coord(hi)));
        } else if !cur.is_empty() {
            band_runs.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        band_runs.push(cur);
    }
    let med = segments(
        order.iter().map(|&i| &fig.xs[i]),
        order.iter().map(|&i| fig.median[i]),
    );
    let mut edges: Vec<Vec<(f64, f64)>> = Vec::new();
    for run in &band_runs {
        edges.push(run.iter().map(|&(xv, _, hi)| (xv, hi)).collect());
        edges.push(run.iter().map(|&(xv, lo, _)| (xv, lo)).collect());
    }

    let legend = LegendSpec::new(&[BAND_LABEL, MEDIAN_LABEL], med.iter().chain(&edges));
    let (mut chart, pos) = panel(
        &body,
        &PanelText {
            caption: "",
            x_desc: fig.x_label,
            y_desc: fig.y_label,
        },
        x.padded(0.04),
        y.padded(0.08),
        &legend,
    )?;

    let blue = colour(0);
    let band_fill = blue.mix(0.2).filled();
    let band_edge = blue.mix(0.5).stroke_width(1);
    for run in &band_runs {
        if run.len() == 1 {
            let (xv, lo, hi) = run[0];
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(xv, lo), (xv, hi)],
                blue.mix(0.6).stroke_width(3),
            )))?;
            continue;
        }
        let mut poly: Vec<(f64, f64)> = run.iter().map(|&(xv, _, hi)| (xv, hi)).collect();
        poly.extend(run.iter().rev().map(|&(xv, lo, _)| (xv, lo)));
        chart.draw_series(std::iter::once(Polygon::new(poly, band_fill)))?;
    }
    draw_lines(&mut chart, &edges, band_edge)?;
    legend_box(&mut chart, BAND_LABEL, blue.mix(0.3).filled())?;

    let style = blue.stroke_width(2);
    draw_lines(&mut chart, &med, style)?;
    for seg in &med {
        chart.draw_series(seg.iter().map(|&p| Circle::new(p, 4, blue.filled())))?;
    }
    chart
        .draw_series(LineSeries::new(Vec::<(f64, f64)>::new(), style))?
        .label(MEDIAN_LABEL)
        .legend(move |(x, y)| {
            EmptyElement::at((x, y))
                + PathElement::new(vec![(0, 0), (26, 0)], style)
                + Circle::new((13, 0), 4, blue.filled())
        });
    draw_legend(&mut chart, pos)
}

struct HeatmapFig<'s> {
    title: &'s str,
    x_label: &'s str,
    y_label: &'s str,
    z_label: &'s str,
    xs: &'s [f64],
    ys: &'s [f64],
    values: &'s [Vec<f64>],
}

impl HeatmapFig<'_> {
    fn draw(&self, canvas: &mut dyn Canvas) -> Result<()> {
        canvas.heatmap(self)
    }
}

/// Viridis colour map (matplotlib's), `f` in [0, 1].
fn viridis(f: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 9] = [
        (68.0, 1.0, 84.0),
        (71.0, 44.0, 122.0),
        (59.0, 81.0, 139.0),
        (44.0, 113.0, 142.0),
        (33.0, 144.0, 141.0),
        (39.0, 173.0, 129.0),
        (92.0, 200.0, 99.0),
        (170.0, 220.0, 50.0),
        (253.0, 231.0, 37.0),
    ];
    let f = if f.is_finite() {
        f.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let pos = f * (STOPS.len() - 1) as f64;
    let k = (pos.floor() as usize).min(STOPS.len() - 2);
    let w = pos - k as f64;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    let mix = |p: f64, q: f64| (p + (q - p) * w).round().clamp(0.0, 255.0) as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Index of the tick at `v` if it sits on a grid point.
fn grid_index(v: f64, n: usize) -> Option<usize> {
    let r = v.round();
    ((v - r).abs() < 1e-6 && r >= 0.0 && (r as usize) < n).then_some(r as usize)
}

fn draw_heatmap<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &HeatmapFig<'_>,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let body = titled(root, fig.title)?;
    let body = body.margin(0, 10, 10, 10);
    let (w, _) = body.dim_in_pixel();
    let (main, bar) = body.split_horizontally(w.saturating_sub(170));
    let (nx, ny) = (fig.xs.len(), fig.ys.len());

    let mut z = Extent::new();
    for row in fig.values {
        z.add_all(row);
    }
    let any_missing = fig.values.iter().flatten().any(|v| !v.is_finite());
    let z_range = axis_range(if z.is_empty() {
        (0.0, 1.0)
    } else if z.hi - z.lo <= 1e-12 * z.hi.abs().max(1e-300) {
        z.padded(0.0)
    } else {
        (z.lo, z.hi)
    });
    let (z_lo, z_hi) = (z_range.start, z_range.end);
    let frac = |v: f64| (clamp_coord(v) - z_lo) / (z_hi - z_lo);

    let x_fmt = |v: &f64| {
        grid_index(*v, nx)
            .map(|i| fmt_num(fig.xs[i]))
            .unwrap_or_default()
    };
    let y_fmt = |v: &f64| {
        grid_index(*v, ny)
            .map(|i| fmt_num(fig.ys[i]))
            .unwrap_or_default()
    };
    let y_chars = (0..ny)
        .map(|j| fmt_num(fig.ys[j]).chars().count())
        .max()
        .unwrap_or(4) as f64;
    let y_label_area = (y_chars * 0.62 * TICK_PX + 44.0) as u32;
    let mut chart = ChartBuilder::on(&main)
        .margin_top(8)
        .margin_bottom(8)
        .margin_left(12)
        .margin_right(16)
        .x_label_area_size(56)
        .y_label_area_size(y_label_area)
        .build_cartesian_2d(
            axis_range((-0.5, nx as f64 - 0.5)),
            axis_range((-0.5, ny as f64 - 0.5)),
        )?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(fig.x_label)
        .y_desc(fig.y_label)
        .x_labels(nx.min(12))
        .y_labels(ny.min(12))
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style(font(TICK_PX))
        .axis_desc_style(font(AXIS_DESC_PX))
        .axis_style(RGBColor(60, 60, 60))
        .set_all_tick_mark_size(5)
        .draw()?;

    let missing = RGBColor(200, 200, 200);
    let mut cells = Vec::with_capacity(nx * ny);
    for (i, row) in fig.values.iter().enumerate() {
        for (j, &v) in row.iter().enumerate() {
            let c = if v.is_finite() {
                viridis(frac(v))
            } else {
                missing
            };
            let (x, y) = (i as f64, j as f64);
            cells.push(Rectangle::new(
                [(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)],
                c.filled(),
            ));
        }
    }
    chart.draw_series(cells)?;

    // Values printed in the cells when they are large enough to hold them.
    let (pw, ph) = plot_px(&chart);
    let (cell_w, cell_h) = (pw / nx as f64, ph / ny as f64);
    if cell_w >= 58.0 && cell_h >= 24.0 {
        let px = (cell_h * 0.35).clamp(11.0, 16.0);
        for (i, row) in fig.values.iter().enumerate() {
            for (j, &v) in row.iter().enumerate() {
                let dark = !v.is_finite() || frac(v) > 0.6;
                let c = if dark { BLACK } else { WHITE };
                let style = font(px).color(&c).pos(Pos::new(HPos::Center, VPos::Center));
                chart.draw_series(std::iter::once(Text::new(
                    fmt_num(v),
                    (i as f64, j as f64),
                    style,
                )))?;
            }
        }
    }

    // Colour bar.
    if any_missing {
        let (_, h) = bar.dim_in_pixel();
        let y = h as i32 - 28;
        let style = font(TICK_PX)
            .into_text_style(&bar)
            .pos(Pos::new(HPos::Left, VPos::Center));
        bar.draw(&Rectangle::new(
            [(14, y - 10), (38, y + 10)],
            missing.filled(),
        ))?;
        bar.draw(&Text::new("no value", (46, y), style))?;
    }
    const Z_TICKS: usize = 8;
    let z_fmt = tick_formatter(&z_range, Z_TICKS);
    let z_chars = [z_lo, z_hi, (z_lo + z_hi) / 2.0]
        .iter()
        .map(|v| z_fmt(v).chars().count())
        .max()
        .unwrap_or(4) as f64;
    let bar_label_area = (z_chars * 0.62 * TICK_PX + 46.0) as u32;
    let mut cb = ChartBuilder::on(&bar)
        .margin_top(8)
        .margin_bottom(8 + 56)
        .margin_left(14)
        .set_label_area_size(LabelAreaPosition::Right, bar_label_area)
        .build_cartesian_2d(axis_range((0.0, 1.0)), z_range)?;
    let steps = 240;
    cb.draw_series((0..steps).map(|k| {
        let a = z_lo + (z_hi - z_lo) * k as f64 / steps as f64;
        let b = z_lo + (z_hi - z_lo) * (k + 1) as f64 / steps as f64;
        let c = viridis((k as f64 + 0.5) / steps as f64);
        Rectangle::new([(0.0, a), (1.0, b)], c.filled())
    }))?;
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(fig.z_label)
        .y_labels(Z_TICKS)
        .y_label_formatter(&z_fmt)
        .label_style(font(TICK_PX))
        .axis_desc_style(font(AXIS_DESC_PX))
        .axis_style(RGBColor(60, 60, 60))
        .set_all_tick_mark_size(5)
        .draw()?;
    cb.draw_series(std::iter::once(Rectangle::new(
        [(0.0, z_lo), (1.0, z_hi)],
        RGBColor(60, 60, 60).stroke_width(1),
    )))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trace(n: usize) -> Trace {
        let mut tr = Trace::default();
        for k in 0..n {
            let t = k as f64 * 0.01;
            tr.t.push(t);
            tr.e1.push((2.0 * t).cos() * (-0.5 * t).exp());
            tr.e2.push(-(2.0 * t).sin());
            tr.u.push(t.sin());
            tr.rho.push(2.15 * (-1.4 * t).exp() + 0.35);
        }
        tr
    }

    #[test]
    fn empty_trace_is_an_error() {
        let dir = std::env::temp_dir().join(format!("ppsmc-plots-empty-{}", std::process::id()));
        let empty = Trace::default();
        let s = [Series {
            label: "empty".into(),
            trace: &empty,
        }];
        assert!(second_order_figure(&dir.join("f2"), "t", &s).is_err());
        assert!(first_order_figure(&dir.join("f1"), "t", &s, &[]).is_err());
        assert!(second_order_figure(&dir.join("f2"), "t", &[]).is_err());
        assert!(sweep_line(&dir.join("l"), "t", "x", "y", &[], &[], &[], &[]).is_err());
        assert!(sweep_heatmap(&dir.join("h"), "t", "x", "y", "z", &[1.0], &[1.0], &[]).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn writes_png_and_svg_and_skips_non_finite() {
        let dir = std::env::temp_dir().join(format!("ppsmc-plots-ok-{}", std::process::id()));
        let mut tr = trace(300);
        tr.e1[10] = f64::NAN;
        tr.e2[20] = f64::INFINITY;
        let s = [Series {
            label: "run".into(),
            trace: &tr,
        }];
        second_order_figure(&dir.join("f2"), "Fig 2", &s).unwrap();
        first_order_figure(&dir.join("f1"), "Fig 1", &s, &["a note".into()]).unwrap();
        sweep_line(
            &dir.join("l"),
            "sweep",
            "c [-]",
            "J [-]",
            &[1.0, 2.0, 3.0],
            &[1.0, f64::NAN, 2.0],
            &[0.5, 1.0, 1.5],
            &[1.5, 2.0, 2.5],
        )
        .unwrap();
        sweep_heatmap(
            &dir.join("h"),
            "grid",
            "a",
            "b",
            "z",
            &[1.0, 2.0],
            &[0.1, 0.2, 0.3],
            &[vec![1.0, 2.0, 3.0], vec![4.0, f64::NAN, 6.0]],
        )
        .unwrap();
        for name in ["f2", "f1", "l", "h"] {
            for ext in ["png", "svg"] {
                let p = with_ext(&dir.join(name), ext);
                assert!(
                    std::fs::metadata(&p).unwrap().len() > 1000,
                    "{}",
                    p.display()
                );
            }
        }
        let leftovers: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
            .collect();
        assert!(leftovers.is_empty());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn degenerate_inputs_do_not_panic() {
        let dir = std::env::temp_dir().join(format!("ppsmc-plots-degen-{}", std::process::id()));
        let one = trace(1);
        let mut nan = trace(50);
        nan.e1.iter_mut().for_each(|v| *v = f64::NAN);
        nan.e2.iter_mut().for_each(|v| *v = f64::NAN);
        let mut huge = trace(200);
        huge.e1[150] = 1e12;
        let s = [
            Series {
                label: "one point".into(),
                trace: &one,
            },
            Series {
                label: "all NaN".into(),
                trace: &nan,
            },
            Series {
                label: "blow-up".into(),
                trace: &huge,
            },
        ];
        second_order_figure(&dir.join("f2"), "degenerate", &s).unwrap();
        second_order_figure(&dir.join("f2b"), "one", &s[..1]).unwrap();
        second_order_figure(&dir.join("f2c"), "nan", &s[1..2]).unwrap();
        first_order_figure(&dir.join("f1"), "degenerate", &s, &[String::new()]).unwrap();
        sweep_line(
            &dir.join("l"),
            "one",
            "x",
            "y",
            &[1.0],
            &[2.0],
            &[1.0],
            &[3.0],
        )
        .unwrap();
        sweep_line(
            &dir.join("l2"),
            "nan",
            "x",
            "y",
            &[1.0, 2.0],
            &[f64::NAN; 2],
            &[f64::NAN; 2],
            &[f64::NAN; 2],
        )
        .unwrap();
        sweep_heatmap(
            &dir.join("h"),
            "one",
            "x",
            "y",
            "z",
            &[1.0],
            &[2.0],
            &[vec![3.0]],
        )
        .unwrap();
        sweep_heatmap(
            &dir.join("h2"),
            "nan",
            "x",
            "y",
            "z",
            &[1.0],
            &[2.0],
            &[vec![f64::NAN]],
        )
        .unwrap();
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn decimation_keeps_extremes_and_order() {
        let pts: Vec<(f64, f64)> = (0..10_000)
            .map(|k| (k as f64, if k == 5_003 { 9.0 } else { 0.0 }))
            .collect();
        let d = decimate(pts, 400);
        assert!(d.len() <= 400);
        assert!(d.iter().any(|p| p.1 == 9.0));
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0));
    }

    #[test]
    fn number_format() {
        assert_eq!(fmt_num(0.30000000000000004), "0.3");
        assert_eq!(fmt_num(6.097), "6.097");
        assert_eq!(fmt_num(1234.56), "1235");
        assert_eq!(fmt_num(1e-5), "1e-5");
        assert_eq!(fmt_num(0.0), "0");
    }

    #[test]
    fn label_format_is_short_and_never_negative_zero() {
        let cases = [
            (0.0, "0"),
            (-0.0, "0"),
            (1.5, "1.5"),
            (-2.25, "-2.25"),
            (123456.0, "1.23e5"),
            (1.97e199, "1.97e199"),
            (-1.5e90, "-1.5e90"),
            (0.0001, "1e-4"),
            (1e-300, "1e-300"),
            (99999.0, "99999"),
            (0.001, "0.001"),
            (f64::NAN, "n/a"),
        ];
        for (v, want) in cases {
            assert_eq!(fmt_num(v), want, "fmt_num({v:e})");
        }
        // Tick labels: rounding noise at zero reads 0; huge ticks are short.
        let f = tick_formatter(&(-0.5..0.5), 8);
        assert_eq!(f(&-1.3877787807814457e-17), "0");
        assert_eq!(f(&-0.0), "0");
        assert_eq!(f(&-0.2), "-0.2");
        let f = tick_formatter(&(-1e300..1e300), 8);
        assert_eq!(f(&-5e299), "-5e299");
        assert_eq!(f(&0.0), "0");
        for v in [1.97e199, 1e90, -3.3e120] {
            assert!(f(&v).len() <= 10, "{}", f(&v));
        }
        // A narrow axis far from zero still tells its ticks apart.
        let f = tick_formatter(&(1000.0..1001.0), 8);
        assert_eq!(f(&1000.2), "1000.2");
        assert_eq!(f(&1000.4), "1000.4");
    }

    #[test]
    fn axis_ranges_are_finite_and_plotters_finds_ticks() {
        use plotters::coord::ranged1d::Ranged;
        let m = f64::MAX;
        let cases = [
            (-1.06e308, 1.06e308),
            (-1e308, 1e308),
            (f64::NEG_INFINITY, f64::INFINITY),
            (-m, m),
            (m, m),
            (-m, -m),
            (f64::NAN, f64::NAN),
            (f64::NAN, 3.0),
            (0.0, f64::INFINITY),
            (1e300, 1e300),
            (0.0, 0.0),
            (1e-310, 2e-310),
            (1e-300, 3e-300),
            (1e20, 1e20 + 1.0),
            (5.0, -5.0),
            (-0.5, 0.5),
        ];
        for (a, b) in cases {
            let r = axis_range((a, b));
            let span = r.end - r.start;
            assert!(
                r.start.is_finite() && r.end.is_finite() && span.is_finite() && span > 0.0,
                "({a:e}, {b:e}) -> {r:?}"
            );
            assert!(r.start >= -AXIS_LIMIT && r.end <= AXIS_LIMIT, "{r:?}");
            let inside = |v: f64| (-AXIS_LIMIT..=AXIS_LIMIT).contains(&v);
            if inside(a)
                && inside(b)
                && (b - a).abs() > MIN_AXIS_SPAN.max(1e-9 * a.abs().max(b.abs()))
            {
                assert_eq!(r, a.min(b)..a.max(b), "a drawable range is kept");
            }
            let ticks = RangedCoordf64::from(r.clone()).key_points(8);
            assert!(!ticks.is_empty() && ticks.len() <= 8, "{r:?}: {ticks:?}");
            assert!(ticks.iter().all(|t| t.is_finite()), "{r:?}: {ticks:?}");
        }
        assert_eq!(axis_range((-0.5, 2.0)), -0.5..2.0);
    }

    /// Runs `f` on a thread; fails instead of hanging if it takes longer than a minute.
    fn within_a_minute(what: &str, f: impl FnOnce() -> Result<()> + Send + 'static) {
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let _ = tx.send(f().map_err(|e| format!("{e:#}")));
        });
        match rx.recv_timeout(std::time::Duration::from_secs(60)) {
            Ok(r) => r.unwrap_or_else(|e| panic!("{what}: {e}")),
            Err(_) => panic!("{what}: still drawing after 60 s (hang)"),
        }
    }

    #[test]
    fn extreme_values_render_and_finish() {
        let dir = tempfile::tempdir().unwrap();
        // rho0 = 1e308: the envelope ±1e308 (its span overflows to infinity) around a
        // trace that blows up to 1e199.
        let mut tr = trace(400);
        for (k, v) in tr.rho.iter_mut().enumerate() {
            *v = 1e308 * (-(k as f64) * 1e-3).exp();
        }
        for k in 0..tr.t.len() {
            let g = 10f64.powf(k as f64 / 2.0).min(1.97e199);
            tr.e1[k] *= g;
            tr.e2[k] = -tr.e2[k] * g;
            tr.u[k] = if k % 2 == 0 { g } else { -g };
        }
        tr.e1[7] = f64::MAX;
        tr.u[9] = -f64::MAX;
        let mut other = trace(400);
        other.e1[100] = f64::INFINITY;
        let traces: &'static [Trace] = Box::leak(Box::new([tr, other]));
        let stem = dir.path().to_path_buf();
        let series = || {
            vec![
                Series {
                    label: "blow-up".into(),
                    trace: &traces[0],
                },
                Series {
                    label: "tame".into(),
                    trace: &traces[1],
                },
            ]
        };
        let d = stem.clone();
        within_a_minute("second_order_figure", move || {
            second_order_figure(&d.join("f2"), "rho0 = 1e308", &series())
        });
        let d = stem.clone();
        within_a_minute("first_order_figure", move || {
            first_order_figure(&d.join("f1"), "rho0 = 1e308", &series(), &[])
        });
        let d = stem.clone();
        within_a_minute("sweep_line", move || {
            sweep_line(
                &d.join("l"),
                "huge",
                "x",
                "y",
                &[1.0, 1e308, -1e308],
                &[1e199, -f64::MAX, 0.0],
                &[-1e308, -f64::MAX, -1.0],
                &[1e308, f64::MAX, 1.0],
            )
        });
        let d = stem.clone();
        within_a_minute("sweep_heatmap", move || {
            sweep_heatmap(
                &d.join("h"),
                "huge",
                "x",
                "y",
                "z",
                &[1.0, 2.0],
                &[1e300, 1e308],
                &[vec![-f64::MAX, 1e199], vec![f64::MAX, f64::NAN]],
            )
        });
        for name in ["f2", "f1", "l", "h"] {
            for ext in ["png", "svg"] {
                let p = with_ext(&stem.join(name), ext);
                assert!(
                    std::fs::metadata(&p).unwrap().len() > 1000,
                    "{}",
                    p.display()
                );
            }
        }
        // Tick labels are short: no 90-digit decimals in the vector figure.
        let svg = std::fs::read_to_string(with_ext(&stem.join("f2"), "svg")).unwrap();
        // Text contents are the lines that are not tags.
        let longest_number = svg
            .lines()
            .filter(|l| !l.trim_start().starts_with('<'))
            .flat_map(|l| l.split(|c: char| !(c.is_ascii_digit() || c == '.')))
            .map(str::len)
            .max()
            .unwrap_or(0);
        assert!(
            longest_number < 10,
            "a {longest_number}-character number in a label"
        );
        assert!(
            svg.contains("e307") || svg.contains("e300"),
            "scientific ticks"
        );
    }
}
