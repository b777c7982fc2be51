//! How overlaid runs look: a colour per controller, a dash pattern per initial
//! condition, the intervals where |e1| > rho shaded, a cross where a run stopped early,
//! a circle at each distinct start, and the figure legend's entries for all of them.

use anyhow::Result;
use plotters::prelude::*;

use super::Series;
use super::canvas::{Chart, REFERENCE, colour};
use super::legend::{Entry, Swatch};
use super::panel::{Stroke, draw_lines};
use crate::format;

/// The dash pattern of a run's line (one per initial condition).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Dash {
    /// Solid.
    Solid,
    /// `on` px drawn, `off` px left out.
    Dashed(u32, u32),
}

impl Dash {
    /// The pattern of initial condition `k` (cycled after four).
    pub(super) fn of(k: usize) -> Self {
        match k % 4 {
            0 => Self::Solid,
            1 => Self::Dashed(12, 6),
            2 => Self::Dashed(4, 4),
            _ => Self::Dashed(20, 5),
        }
    }

    /// `(on, off)` of a dashed pattern.
    pub(super) fn pattern(self) -> Option<(u32, u32)> {
        match self {
            Self::Solid => None,
            Self::Dashed(on, off) => Some((on, off)),
        }
    }
}

/// The stroke of series `s`: its controller's colour, lighter past the fourth initial
/// condition (where the dash patterns repeat).
pub(super) fn stroke(s: &Series<'_>) -> ShapeStyle {
    let c = colour(s.group);
    let c = if s.variant >= 4 {
        let m = |v: u8| ((u16::from(v) + 255) / 2) as u8;
        RGBColor(m(c.0), m(c.1), m(c.2))
    } else {
        c
    };
    c.stroke_width(2)
}

/// Draws the lines `segs` of series `s` in its style.
pub(super) fn draw_run<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    s: &Series<'_>,
    segs: &[Vec<(f64, f64)>],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let style = stroke(s);
    match Dash::of(s.variant).pattern() {
        None => draw_lines(chart, segs, style, Stroke::Solid),
        Some((on, off)) => {
            for seg in segs {
                chart.draw_series(DashedLineSeries::new(seg.iter().copied(), on, off, style))?;
            }
            Ok(())
        }
    }
}

/// Every run's lines (`lines[k]` of `series[k]`), then a cross at the last point of
/// each run that stopped before the horizon, with "exit t = T s" beside it when
/// `label_exits`.
pub(super) fn draw_all<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    series: &[Series<'_>],
    lines: &[Vec<Vec<(f64, f64)>>],
    label_exits: bool,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    for (s, segs) in series.iter().zip(lines) {
        draw_run(chart, s, segs)?;
    }
    let font = super::canvas::bold(super::canvas::LEGEND_PX);
    for (s, segs) in series.iter().zip(lines) {
        let (Some(t), Some(&p)) = (exit_time(s), segs.last().and_then(|l| l.last())) else {
            continue;
        };
        chart.draw_series(std::iter::once(Cross::new(p, 8, stroke(s).stroke_width(3))))?;
        if label_exits {
            let text = format!("exit t = {} s", format::short(t));
            let col = colour(s.group);
            chart.draw_series(std::iter::once(
                EmptyElement::at(p) + Text::new(text, (10, -22), font.clone().color(&col)),
            ))?;
        }
    }
    Ok(())
}

/// The time at which series `s` stopped before the horizon, if it did.
pub(super) fn exit_time(s: &Series<'_>) -> Option<f64> {
    match s.stop {
        ppsmc_sim::prelude::Stop::Horizon => None,
        ppsmc_sim::prelude::Stop::EnvelopeLeft { t, .. }
        | ppsmc_sim::prelude::Stop::NonFinite { t }
        | ppsmc_sim::prelude::Stop::InputGainTooSmall { t, .. } => Some(t),
    }
}

/// The time intervals where |e1| > rho in series `s`, as `(t0, t1)`.
pub(super) fn violations(s: &Series<'_>) -> Vec<(f64, f64)> {
    let tr = s.trace;
    let mut out = Vec::new();
    let mut start: Option<f64> = None;
    let mut last = 0.0;
    for ((&t, &e), &r) in tr.t.iter().zip(&tr.e1).zip(&tr.rho) {
        let out_of = e.abs() > r;
        match (out_of, start) {
            (true, None) => start = Some(t),
            (false, Some(t0)) => {
                out.push((t0, t));
                start = None;
            }
            _ => {}
        }
        last = t;
    }
    if let Some(t0) = start {
        out.push((t0, last));
    }
    out
}

/// Above this many runs with violations, they are drawn as bars along the top of the
/// panel (one row per run) instead of shaded over its height.
const MAX_SHADED: usize = 3;

/// Marks each interval where a run has |e1| > rho, in that run's colour: shaded over
/// the whole height of `chart` for up to [`MAX_SHADED`] such runs, else as a bar in a
/// row of its own along the top (overlaid shades of many runs cannot be told apart).
pub(super) fn shade_violations<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    series: &[Series<'_>],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let y = chart.y_range();
    let marked: Vec<(&Series<'_>, Vec<(f64, f64)>)> = series
        .iter()
        .map(|s| (s, violations(s)))
        .filter(|(_, v)| !v.is_empty())
        .collect();
    let rows = marked.len() > MAX_SHADED;
    let row_h = (y.end - y.start) * 0.018;
    for (k, (s, intervals)) in marked.iter().enumerate() {
        let (lo, hi, fill) = if rows {
            let hi = y.end - row_h * k as f64;
            (hi - row_h * 0.8, hi, stroke(s).color.mix(0.9).filled())
        } else {
            (y.start, y.end, colour(s.group).mix(0.12).filled())
        };
        for &(t0, t1) in intervals {
            chart.draw_series(std::iter::once(Rectangle::new(
                [(t0, lo), (t1.max(t0), hi)],
                fill,
            )))?;
        }
    }
    Ok(())
}

/// The legend text of the violation marks, `var` naming the first state (`e1`, `x`).
fn violation_label(series: &[Series<'_>], var: &str) -> String {
    let n = series.iter().filter(|s| !violations(s).is_empty()).count();
    if n > MAX_SHADED {
        format!("|{var}| > rho: bars along the top of (a) and (b), one row per run, in its colour")
    } else {
        format!("|{var}| > rho (shaded in the run's colour)")
    }
}

/// A hollow black circle at each distinct first point of `lines` (runs from the same
/// initial condition share one).
pub(super) fn start_markers<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    lines: &[Vec<Vec<(f64, f64)>>],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let mut seen: Vec<(f64, f64)> = Vec::new();
    for p in lines
        .iter()
        .filter_map(|l| l.first().and_then(|s| s.first()))
    {
        if !seen.contains(p) {
            seen.push(*p);
        }
    }
    chart.draw_series(
        seen.into_iter()
            .map(|p| Circle::new(p, 7, BLACK.stroke_width(2))),
    )?;
    Ok(())
}

/// The figure legend's entries for the runs: one per controller (its colour), one per
/// initial condition when there are several (its dash pattern, in grey), and the
/// violation shading and exit cross when any run has them (`var` names the first
/// state: `e1`, or `x` of a first-order plant).
pub(super) fn entries(series: &[Series<'_>], var: &str) -> Vec<Entry> {
    let mut out = Vec::new();
    let mut groups: Vec<usize> = Vec::new();
    for s in series {
        if !groups.contains(&s.group) {
            groups.push(s.group);
            out.push(Entry::new(
                Swatch::Line(colour(s.group).stroke_width(3), Dash::Solid),
                s.label.clone(),
            ));
        }
    }
    let mut variants: Vec<usize> = Vec::new();
    for s in series {
        if !variants.contains(&s.variant) {
            variants.push(s.variant);
        }
    }
    if variants.len() > 1 {
        for &v in &variants {
            if let Some(s) = series.iter().find(|s| s.variant == v) {
                let g = if v >= 4 { 170 } else { 90 };
                let grey = RGBColor(g, g, g).stroke_width(2);
                out.push(Entry::new(
                    Swatch::Line(grey, Dash::of(v)),
                    s.variant_label.clone(),
                ));
            }
        }
    }
    if let Some(v) = series.iter().find(|s| !violations(s).is_empty()) {
        let fill = colour(v.group).mix(0.2).filled();
        out.push(Entry::new(Swatch::Box(fill), violation_label(series, var)));
    }
    if series.iter().any(|s| exit_time(s).is_some()) {
        out.push(Entry::new(
            Swatch::Cross(REFERENCE.stroke_width(3)),
            "run stopped before the horizon (exit time written)",
        ));
    }
    out
}
