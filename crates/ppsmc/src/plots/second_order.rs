//! Fig. 2: the six panels of second-order runs (e1 in the envelope, the normalised
//! error, e2, the phase portrait, the control u and the sliding variable s) and one
//! legend below them for the whole figure.

use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;

use ppsmc_sim::trace::Trace;

use super::canvas::{Figure, REFERENCE};
use super::layout::{Extent, extent_of, segments};
use super::legend::{Entry, Swatch, draw_strip};
use super::panel::{
    LegendSpec, PanelText, Stroke, draw_lines, envelope_entry, envelope_panel, envelope_source,
    panel, time_panel, titled,
};
use super::runs::{Dash, draw_all, entries, shade_violations, start_markers};
use super::{Meta, Series};
use crate::format;

/// A trace column drawn against time.
type Column = fn(&Trace) -> &[f64];

/// Legend text of the limit line of the normalised-error panel.
const LIMIT_LABEL: &str = "|e1| = rho (normalised-error panel)";
/// Legend text of the start markers.
const START_LABEL: &str = "start (phase portrait)";

/// Fig. 2 of any number of overlaid second-order runs.
pub(super) struct SecondOrder<'s, 't> {
    /// Title, labels, horizon.
    pub(super) meta: Meta<'s>,
    /// The runs (at least one, none empty).
    pub(super) series: &'s [Series<'t>],
    /// The legend's entries.
    pub(super) legend: Vec<Entry>,
    /// Height of the legend strip, pixels.
    pub(super) legend_height: u32,
}

/// The time axis: from 0 (or the first sample) to the horizon or the last sample.
pub(super) fn t_axis(series: &[Series<'_>], t_end: Option<f64>) -> (f64, f64) {
    let (lo, hi) = super::layout::time_range(series);
    match t_end {
        Some(t) if t.is_finite() && t > lo => (lo, hi.max(t)),
        _ => (lo, hi),
    }
}

/// The legend of Fig. 2.
pub(super) fn legend(series: &[Series<'_>]) -> Vec<Entry> {
    let mut out = vec![envelope_entry()];
    out.extend(entries(series, "e1"));
    out.push(Entry::new(
        Swatch::Line(BLACK.stroke_width(2), Dash::Dashed(9, 6)),
        LIMIT_LABEL,
    ));
    if let Some((_, label)) = final_envelope(series, phase_x_range(&phase_lines(series))) {
        out.push(Entry::new(
            Swatch::Line(REFERENCE.mix(0.7).stroke_width(1), Dash::Dashed(9, 6)),
            format!("{label} (phase portrait)"),
        ));
    }
    out.push(Entry::new(
        Swatch::Circle(BLACK.stroke_width(2)),
        START_LABEL,
    ));
    out
}

impl Figure for SecondOrder<'_, '_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let body = titled(root, self.meta.title)?;
        let (_, body_h) = body.dim_in_pixel();
        let (plots, strip) = body.split_vertically(body_h.saturating_sub(self.legend_height));
        let panels = plots.margin(0, 6, 6, 6).split_evenly((3, 2));
        let series = self.series;
        let l = self.meta.labels;
        let t = l.time();
        let t_range = t_axis(series, self.meta.t_end);
        let e1 = l.e1_or("e1");
        envelope_panel(
            &panels[0],
            &PanelText {
                caption: "(a) e1(t) and the prescribed envelope ±rho(t)",
                x_desc: t,
                y_desc: e1,
            },
            series,
            t_range,
        )?;
        let norm_text = PanelText {
            caption: "(b) Normalised error |e1|/rho(t)  (above 1: outside the envelope)",
            x_desc: t,
            y_desc: "|e1|/rho [-]",
        };
        normalised_panel(&panels[1], series, t_range, &norm_text)?;
        phase_panel(&panels[3], series, e1, l.e2())?;
        let columns: [(usize, &str, &str, Column); 3] = [
            (2, "(c) e2(t) = e1'(t)", l.e2(), |tr| &tr.e2),
            (4, "(e) Control input u(t)", l.u(), |tr| &tr.u),
            (5, "(f) Sliding variable s(t)", "s", |tr| &tr.s),
        ];
        for (k, caption, y_desc, column) in columns {
            let text = PanelText {
                caption,
                x_desc: t,
                y_desc,
            };
            time_panel(&panels[k], &text, series, t_range, column)?;
        }
        draw_strip(&strip, &self.legend)
    }
}

/// |e1|/rho of every run, as lines.
fn normalised(series: &[Series<'_>]) -> Vec<Vec<Vec<(f64, f64)>>> {
    series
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
        .collect()
}

/// (b) The normalised error |e1|/rho of every run, with the limit line at 1, the region
/// above it tinted and the violation intervals shaded.
pub(super) fn normalised_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    series: &[Series<'_>],
    t_range: (f64, f64),
    text: &PanelText<'_>,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let norm = normalised(series);
    let mut y = Extent::new();
    for segs in &norm {
        y.add(extent_of(segs).hi);
    }
    y.add(0.0);
    y.add(1.0);
    let (_, y_hi) = y.padded(0.06);
    let y_range = (0.0, y_hi.max(1.15));
    let limit = vec![vec![(t_range.0, 1.0), (t_range.1, 1.0)]];
    let (mut chart, _) = panel(area, text, t_range, y_range, &LegendSpec::none())?;
    let top = chart.y_range().end;
    chart.draw_series(std::iter::once(Rectangle::new(
        [(t_range.0, 1.0), (t_range.1, top)],
        RGBColor(214, 39, 40).mix(0.05).filled(),
    )))?;
    shade_violations(&mut chart, series)?;
    draw_lines(&mut chart, &limit, BLACK.stroke_width(2), Stroke::Dashed)?;
    draw_all(&mut chart, series, &norm, false)
}

/// The envelope ±rho at the end of the longest run: the values that lie inside the x
/// range of the phase portrait, and the legend label naming them with their time (the
/// horizon, or the stop time when every run stopped early). `None` when rho has no
/// finite value or no line is drawn.
fn final_envelope(series: &[Series<'_>], x_range: (f64, f64)) -> Option<(Vec<f64>, String)> {
    let tr = envelope_source(series);
    let (t_end, rho_end) =
        tr.t.iter()
            .zip(&tr.rho)
            .rev()
            .find(|(_, r)| r.is_finite())
            .map(|(t, r)| (*t, *r))?;
    let finals: Vec<f64> = [-rho_end, rho_end]
        .into_iter()
        .filter(|v| *v > x_range.0 && *v < x_range.1)
        .collect();
    let r = format::short(rho_end);
    let at = format!("rho(t = {} s)", format::short(t_end));
    let label = match finals.as_slice() {
        [] => return None,
        [v] if *v < 0.0 => format!("-{at} = -{r}"),
        [_] => format!("{at} = {r}"),
        _ => format!("±{at} = ±{r}"),
    };
    Some((finals, label))
}

/// The phase-portrait lines (e1, e2) of every run.
fn phase_lines(series: &[Series<'_>]) -> Vec<Vec<Vec<(f64, f64)>>> {
    series
        .iter()
        .map(|s| segments(&s.trace.e1, s.trace.e2.iter().copied()))
        .collect()
}

/// The e1 range of the phase portrait.
fn phase_x_range(phase: &[Vec<Vec<(f64, f64)>>]) -> (f64, f64) {
    let mut x = Extent::new();
    for p in phase.iter().flatten().flatten() {
        x.add(p.0);
    }
    x.padded(0.06)
}

/// (d) The phase portrait e2 vs e1 of every run, with the final envelope and a marker at
/// each distinct start.
fn phase_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    series: &[Series<'_>],
    e1: &str,
    e2: &str,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let phase = phase_lines(series);
    let mut y = Extent::new();
    for p in phase.iter().flatten().flatten() {
        y.add(p.1);
    }
    let x_range = phase_x_range(&phase);
    let (mut chart, _) = panel(
        area,
        &PanelText {
            caption: "(d) Phase portrait e2 vs e1",
            x_desc: e1,
            y_desc: e2,
        },
        x_range,
        y.padded(0.06),
        &LegendSpec::none(),
    )?;
    if let Some((values, _)) = final_envelope(series, x_range) {
        let r = chart.y_range();
        let style = REFERENCE.mix(0.7).stroke_width(1);
        for &xv in &values {
            let seg = vec![vec![(xv, r.start), (xv, r.end)]];
            draw_lines(&mut chart, &seg, style, Stroke::Dashed)?;
        }
    }
    draw_all(&mut chart, series, &phase, false)?;
    start_markers(&mut chart, &phase)
}
