//! The drawing pieces every figure shares: a titled figure, a panel (chart with grid,
//! axes, fitted legend), legend entries, lines, the ±rho envelope, and the two panels
//! Fig. 1 and Fig. 2 have in common (value in the envelope, value against time).

use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use ppsmc_sim::trace::Trace;

use super::Series;
use super::canvas::{
    AXIS, AXIS_DESC_PX, CAPTION_PX, Chart, ENVELOPE_FILL, GRID, LEGEND_PX, REFERENCE, TICK_PX,
    TITLE_PX, bold, font,
};
use super::layout::{Extent, axis_range, extent_of, fit_legend, segments, tick_formatter};
use super::legend::{Entry, Swatch};
use super::runs::{draw_all, shade_violations};

/// Labels of one panel.
pub(super) struct PanelText<'t> {
    /// Caption above the panel (none if empty).
    pub(super) caption: &'t str,
    /// Description of the x axis.
    pub(super) x_desc: &'t str,
    /// Description of the y axis.
    pub(super) y_desc: &'t str,
}

const X_LABEL_AREA: u32 = 52;
const Y_LABEL_AREA: u32 = 84;
const PANEL_MARGIN: (u32, u32, u32, u32) = (8, 8, 12, 28);

/// What a panel's legend lists and the data it should avoid covering.
pub(super) struct LegendSpec<'d> {
    labels: Vec<&'d str>,
    data: Vec<&'d [(f64, f64)]>,
}

impl<'d> LegendSpec<'d> {
    /// No legend in the panel (the figure has one legend for all panels).
    pub(super) fn none() -> Self {
        Self {
            labels: Vec::new(),
            data: Vec::new(),
        }
    }

    pub(super) fn new(
        labels: &[&'d str],
        segs: impl IntoIterator<Item = &'d Vec<(f64, f64)>>,
    ) -> Self {
        Self {
            labels: labels.to_vec(),
            data: segs.into_iter().map(Vec::as_slice).collect(),
        }
    }
}

/// A titled cartesian panel with a light grid and labelled axes. The y range is widened
/// if the legend needs room above the data; returns the chart and the legend corner.
pub(super) fn panel<'a, DB: DrawingBackend>(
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
    let (y, pos) = if legend.labels.is_empty() {
        ((y.start, y.end), SeriesLabelPosition::UpperRight)
    } else {
        fit_legend(
            &legend.data,
            &legend.labels,
            plot,
            (x.start, x.end),
            (y.start, y.end),
        )
    };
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
        .axis_style(AXIS)
        .set_all_tick_mark_size(5)
        .draw()?;
    Ok((chart, pos))
}

/// Plot-area size of a panel in pixels (for the legend size estimate).
pub(super) fn plot_px<'a, DB: DrawingBackend + 'a>(chart: &Chart<'a, DB>) -> (f64, f64) {
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    (
        f64::from((xr.end - xr.start).max(1)),
        f64::from((yr.end - yr.start).max(1)),
    )
}

/// Draws the legend of `chart` in corner `pos`.
pub(super) fn draw_legend<'a, DB: DrawingBackend + 'a>(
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

/// How a legend entry is drawn.
#[derive(Debug, Clone, Copy)]
pub(super) enum Mark {
    /// A short line.
    Line,
    /// A filled box.
    Box,
    /// A short dashed line.
    Dashed,
}

/// How a line is stroked.
#[derive(Debug, Clone, Copy)]
pub(super) enum Stroke {
    /// Solid.
    Solid,
    /// Dashed (9 px on, 6 px off).
    Dashed,
}

/// Adds a legend entry for `label` drawn as `mark` in `style` (an empty series carries
/// the label).
pub(super) fn legend_entry<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    label: &str,
    style: ShapeStyle,
    mark: Mark,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let entry = chart
        .draw_series(LineSeries::new(Vec::<(f64, f64)>::new(), style))?
        .label(label);
    match mark {
        Mark::Line => {
            entry.legend(move |(x, y)| {
                EmptyElement::at((x, y)) + PathElement::new(vec![(0, 0), (26, 0)], style)
            });
        }
        Mark::Box => {
            entry.legend(move |(x, y)| {
                EmptyElement::at((x, y)) + Rectangle::new([(0, -7), (26, 7)], style)
            });
        }
        Mark::Dashed => {
            entry.legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(0, 0), (9, 0)], style)
                    + PathElement::new(vec![(15, 0), (26, 0)], style)
            });
        }
    }
    Ok(())
}

/// Draws each line of `segs` in `style`, solid or dashed.
pub(super) fn draw_lines<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    segs: &[Vec<(f64, f64)>],
    style: ShapeStyle,
    stroke: Stroke,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    for seg in segs {
        let points = seg.iter().copied();
        match stroke {
            Stroke::Solid => chart.draw_series(LineSeries::new(points, style))?,
            Stroke::Dashed => chart.draw_series(DashedLineSeries::new(points, 9, 6, style))?,
        };
    }
    Ok(())
}

/// The ±rho band of `trace` as filled polygons, with dashed boundary lines.
pub(super) fn draw_envelope<'a, DB: DrawingBackend + 'a>(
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
    draw_lines(chart, &upper, edge, Stroke::Dashed)?;
    draw_lines(chart, &lower, edge, Stroke::Dashed)?;
    Ok(())
}

/// The figure title above everything; returns the area below it.
pub(super) fn titled<DB: DrawingBackend>(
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

/// The legend label of the envelope band.
pub(super) const ENVELOPE_LABEL: &str = "envelope ±rho(t)";

/// The legend entry of the envelope band.
pub(super) fn envelope_entry() -> Entry {
    Entry::new(
        Swatch::Box(ENVELOPE_FILL.mix(0.35).filled()),
        ENVELOPE_LABEL,
    )
}

/// The series whose `rho` draws the envelope: the longest trace (one that ran to the
/// horizon, when any did).
pub(super) fn envelope_source<'t>(series: &[Series<'t>]) -> &'t Trace {
    series
        .iter()
        .max_by_key(|s| s.trace.len())
        .map_or(series[0].trace, |s| s.trace)
}

/// Panel "value vs time inside the ±rho envelope" (Fig. 1 (a), Fig. 2 (a)), with the
/// intervals where a run is outside shaded and the exit time of runs that stopped early.
pub(super) fn envelope_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &PanelText<'_>,
    series: &[Series<'_>],
    t_range: (f64, f64),
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let env = envelope_source(series);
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
    let (mut chart, _) = panel(area, text, t_range, y.padded(0.06), &LegendSpec::none())?;
    shade_violations(&mut chart, series)?;
    draw_envelope(&mut chart, env)?;
    draw_all(&mut chart, series, &lines, true)
}

/// Panel "one column vs time" for every series, with a zero line.
pub(super) fn time_panel<DB: DrawingBackend>(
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
    let (mut chart, _) = panel(area, text, t_range, y.padded(0.06), &LegendSpec::none())?;
    let (y_lo, y_hi) = {
        let r = chart.y_range();
        (r.start, r.end)
    };
    if y_lo < 0.0 && y_hi > 0.0 {
        let zero = vec![vec![(t_range.0, 0.0), (t_range.1, 0.0)]];
        let style = REFERENCE.mix(0.5).stroke_width(1);
        draw_lines(&mut chart, &zero, style, Stroke::Solid)?;
    }
    draw_all(&mut chart, series, &lines, false)
}

/// Height of the strip below a sweep figure's chart that holds the axis key path.
pub(super) const KEY_STRIP: u32 = 26;

/// Writes `key` (an axis key path such as `controllers.ppf.c`) in grey in `foot`,
/// centred under the pixel columns `x_px` (backend coordinates) of the plot above.
pub(super) fn key_below<DB: DrawingBackend>(
    foot: &DrawingArea<DB, Shift>,
    x_px: std::ops::Range<i32>,
    key: &str,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let x = (x_px.start + x_px.end) / 2 - foot.get_base_pixel().0;
    let style = font(TICK_PX)
        .color(&RGBColor(90, 90, 90))
        .pos(Pos::new(HPos::Center, VPos::Top));
    foot.draw(&Text::new(format!("({key})"), (x, 0), style))?;
    Ok(())
}
