//! Fig. 2: the four panels of a second-order run (position in the envelope, velocity,
//! normalised error, phase portrait).

use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::Series;
use super::canvas::{Chart, Figure, REFERENCE, colour};
use super::layout::{Extent, extent_of, segments, time_range};
use super::panel::{
    LegendSpec, Mark, PanelText, Stroke, draw_legend, draw_lines, draw_runs, envelope_panel,
    legend_entry, panel, time_panel, titled,
};
use crate::format;

const LIMIT_LABEL: &str = "envelope |e1| = rho";
const START_LABEL: &str = "start (t = 0)";

/// Fig. 2 of any number of overlaid second-order runs.
pub(super) struct SecondOrder<'s, 't> {
    /// The figure's title.
    pub(super) title: &'s str,
    /// The runs (at least one, none empty).
    pub(super) series: &'s [Series<'t>],
}

impl Figure for SecondOrder<'_, '_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let body = titled(root, self.title)?;
        let body = body.margin(0, 6, 6, 6);
        let panels = body.split_evenly((2, 2));
        let series = self.series;
        let t_range = time_range(series);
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
        normalised_panel(&panels[2], series, t_range)?;
        phase_panel(&panels[3], series)
    }
}

/// (c) The normalised error |e1|/rho of every run, with the limit line at 1 and the
/// region above it tinted.
fn normalised_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    series: &[Series<'_>],
    t_range: (f64, f64),
) -> Result<()>
where
    DB::ErrorType: 'static,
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
        y.add(extent_of(segs).hi);
    }
    y.add(0.0);
    y.add(1.0);
    let (_, y_hi) = y.padded(0.06);
    let y_range = (0.0, y_hi.max(1.15));
    let limit = vec![vec![(t_range.0, 1.0), (t_range.1, 1.0)]];
    let mut l: Vec<&str> = vec![LIMIT_LABEL];
    l.extend(series.iter().map(|s| s.label.as_str()));
    let legend = LegendSpec::new(&l, norm.iter().flatten().chain(&limit));
    let (mut chart, pos) = panel(
        area,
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
    draw_lines(&mut chart, &limit, style, Stroke::Dashed)?;
    legend_entry(&mut chart, LIMIT_LABEL, style, Mark::Dashed)?;
    draw_runs(&mut chart, series, &norm)?;
    draw_legend(&mut chart, pos)
}

/// The final envelope ±rho(T) of the first series: the values that lie inside the x
/// range of the phase portrait, and the legend label naming only those (one of them may
/// lie outside the panel). `None` when rho has no finite value or no line is drawn.
fn final_envelope(series: &[Series<'_>], x_range: (f64, f64)) -> Option<(Vec<f64>, String)> {
    let rho_end = series[0]
        .trace
        .rho
        .iter()
        .rev()
        .copied()
        .find(|r| r.is_finite())?;
    let finals: Vec<f64> = [-rho_end, rho_end]
        .into_iter()
        .filter(|v| *v > x_range.0 && *v < x_range.1)
        .collect();
    let r = format::short(rho_end);
    let label = match finals.as_slice() {
        [] => return None,
        [v] if *v < 0.0 => format!("final envelope -rho(T) = -{r}"),
        [_] => format!("final envelope rho(T) = {r}"),
        _ => format!("final envelope ±rho(T) = ±{r}"),
    };
    Some((finals, label))
}

/// (d) The phase portrait e2 vs e1 of every run, with the final envelope and a marker at
/// each start.
fn phase_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    series: &[Series<'_>],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let phase: Vec<Vec<Vec<(f64, f64)>>> = series
        .iter()
        .map(|s| segments(&s.trace.e1, s.trace.e2.iter().copied()))
        .collect();
    let mut x = Extent::new();
    let mut y = Extent::new();
    for p in phase.iter().flatten().flatten() {
        x.add(p.0);
        y.add(p.1);
    }
    let x_range = x.padded(0.06);
    let finals = final_envelope(series, x_range);
    let mut l: Vec<&str> = Vec::new();
    if let Some((_, f)) = &finals {
        l.push(f);
    }
    l.extend(series.iter().map(|s| s.label.as_str()));
    l.push(START_LABEL);
    let legend = LegendSpec::new(&l, phase.iter().flatten());
    let (mut chart, pos) = panel(
        area,
        &PanelText {
            caption: "(d) Phase portrait e2 vs e1",
            x_desc: "position e1 [unit]",
            y_desc: "velocity e2 [unit/s]",
        },
        x_range,
        y.padded(0.06),
        &legend,
    )?;
    if let Some((values, label)) = &finals {
        let r = chart.y_range();
        let style = REFERENCE.mix(0.7).stroke_width(1);
        for &xv in values {
            let seg = vec![vec![(xv, r.start), (xv, r.end)]];
            draw_lines(&mut chart, &seg, style, Stroke::Dashed)?;
        }
        legend_entry(&mut chart, label, style, Mark::Dashed)?;
    }
    draw_runs(&mut chart, series, &phase)?;
    start_markers(&mut chart, &phase)?;
    draw_legend(&mut chart, pos)
}

/// A filled circle (in the run's colour) at the first point of each run, and the legend
/// entry for them.
fn start_markers<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    phase: &[Vec<Vec<(f64, f64)>>],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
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
    Ok(())
}
