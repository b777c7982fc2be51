//! The sweep line plot: a metric against one swept parameter, the median line (with
//! markers) over a shaded min..max band.

use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::canvas::{Chart, Figure, colour};
use super::layout::{Extent, clamp_coord, segments};
use super::panel::{
    KEY_STRIP, LegendSpec, Mark, PanelText, Stroke, draw_legend, draw_lines, key_below,
    legend_entry, panel, titled,
};
use crate::format;

const BAND_LABEL: &str = "min..max";
const MEDIAN_LABEL: &str = "median";

/// The sweep line plot's data (slices of one length).
pub(super) struct SweepLineFig<'s> {
    /// The figure's title.
    pub(super) title: &'s str,
    /// Description of the x axis.
    pub(super) x_label: &'s str,
    /// The axis key path written below the x description (when that is in words).
    pub(super) x_key: Option<&'s str>,
    /// Description of the y axis.
    pub(super) y_label: &'s str,
    /// The swept values.
    pub(super) xs: &'s [f64],
    /// The median at each swept value.
    pub(super) median: &'s [f64],
    /// The smallest value at each swept value.
    pub(super) min: &'s [f64],
    /// The largest value at each swept value.
    pub(super) max: &'s [f64],
    /// A horizontal reference line (J_peak = 1).
    pub(super) y_ref: Option<f64>,
    /// The theory's threshold on the x axis.
    pub(super) threshold: Option<f64>,
}

/// A reference line: legend label, its two end points, colour.
type RefLine = (String, Vec<(f64, f64)>, RGBColor);

/// Runs of consecutive points (x, min, max) where min and max are both finite.
type BandRun = Vec<(f64, f64, f64)>;

impl SweepLineFig<'_> {
    /// The indices of the finite x values, in increasing x.
    fn order(&self) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.xs.len())
            .filter(|&i| self.xs[i].is_finite())
            .collect();
        order.sort_by(|&a, &b| self.xs[a].total_cmp(&self.xs[b]));
        order
    }

    /// The min..max band, split where a bound is not finite.
    fn band_runs(&self, order: &[usize]) -> Vec<BandRun> {
        let mut runs: Vec<BandRun> = Vec::new();
        let mut cur = Vec::new();
        for &i in order {
            let (lo, hi) = (self.min[i], self.max[i]);
            if lo.is_finite() && hi.is_finite() {
                cur.push((clamp_coord(self.xs[i]), clamp_coord(lo), clamp_coord(hi)));
            } else if !cur.is_empty() {
                runs.push(std::mem::take(&mut cur));
            }
        }
        if !cur.is_empty() {
            runs.push(cur);
        }
        runs
    }
}

impl SweepLineFig<'_> {
    /// The reference lines (label, line, colour): y = y_ref across the plot and the
    /// theory's threshold x = c* from bottom to top.
    fn reference_lines(&self, x: (f64, f64), y: (f64, f64)) -> Vec<RefLine> {
        let mut out = Vec::new();
        if let Some(r) = self.y_ref {
            out.push((
                format!("{} = {} (envelope edge)", self.y_label, format::short(r)),
                vec![(x.0, r), (x.1, r)],
                RGBColor(214, 39, 40),
            ));
        }
        if let Some(c) = self.threshold {
            out.push((
                format!(
                    "theory: c > sup(-rho') = lambda (rho0 - rho_inf) = {}",
                    format::short(c)
                ),
                vec![(c, y.0), (c, y.1)],
                RGBColor(40, 40, 40),
            ));
        }
        out
    }
}

impl Figure for SweepLineFig<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let body = titled(root, self.title)?;
        let body = body.margin(0, 10, 10, 10);
        let (_, body_h) = body.dim_in_pixel();
        let (body, foot) = body.split_vertically(body_h.saturating_sub(KEY_STRIP));
        let order = self.order();
        let mut x = Extent::new();
        let mut y = Extent::new();
        for &i in &order {
            x.add(self.xs[i]);
            for v in [self.median[i], self.min[i], self.max[i]] {
                y.add(v);
            }
        }
        y.add_all(self.y_ref.iter());
        x.add_all(self.threshold.iter());
        let band_runs = self.band_runs(&order);
        let med = segments(
            order.iter().map(|&i| &self.xs[i]),
            order.iter().map(|&i| self.median[i]),
        );
        let mut edges: Vec<Vec<(f64, f64)>> = Vec::new();
        for run in &band_runs {
            edges.push(run.iter().map(|&(xv, _, hi)| (xv, hi)).collect());
            edges.push(run.iter().map(|&(xv, lo, _)| (xv, lo)).collect());
        }

        let (x_range, y_range) = (x.padded(0.04), y.padded(0.08));
        let refs = self.reference_lines(x_range, y_range);
        let mut labels = vec![BAND_LABEL, MEDIAN_LABEL];
        labels.extend(refs.iter().map(|(l, _, _)| l.as_str()));
        // Reference lines as many points, so that the legend avoids them.
        let ref_segs: Vec<Vec<(f64, f64)>> = refs
            .iter()
            .map(|(_, s, _)| {
                let (a, b) = (s[0], s[s.len() - 1]);
                (0..=32)
                    .map(|k| {
                        let f = f64::from(k) / 32.0;
                        (a.0 + (b.0 - a.0) * f, a.1 + (b.1 - a.1) * f)
                    })
                    .collect()
            })
            .collect();
        let legend = LegendSpec::new(&labels, med.iter().chain(&edges).chain(&ref_segs));
        let (mut chart, pos) = panel(
            &body,
            &PanelText {
                caption: "",
                x_desc: self.x_label,
                y_desc: self.y_label,
            },
            x_range,
            y_range,
            &legend,
        )?;
        draw_band(&mut chart, &band_runs, &edges)?;
        // The lines end at the data's top: a legend placed above the data stays clear.
        let yr = chart.y_range();
        let refs = self.reference_lines(x_range, (yr.start, y_range.1));
        for (label, seg, colour) in &refs {
            let style = colour.stroke_width(2);
            draw_lines(&mut chart, std::slice::from_ref(seg), style, Stroke::Dashed)?;
            legend_entry(&mut chart, label, style, Mark::Dashed)?;
        }
        draw_median(&mut chart, &med)?;
        draw_legend(&mut chart, pos)?;
        if let Some(key) = self.x_key {
            key_below(&foot, chart.plotting_area().get_pixel_range().0, key)?;
        }
        Ok(())
    }
}

/// The shaded band (a bar where a run has one point), its edges and its legend entry.
fn draw_band<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    band_runs: &[BandRun],
    edges: &[Vec<(f64, f64)>],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let blue = colour(0);
    let band_fill = blue.mix(0.2).filled();
    let band_edge = blue.mix(0.5).stroke_width(1);
    for run in band_runs {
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
    draw_lines(chart, edges, band_edge, Stroke::Solid)?;
    legend_entry(chart, BAND_LABEL, blue.mix(0.3).filled(), Mark::Box)
}

/// The median line with a marker at each point, and its legend entry.
fn draw_median<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    med: &[Vec<(f64, f64)>],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let blue = colour(0);
    let style = blue.stroke_width(2);
    draw_lines(chart, med, style, Stroke::Solid)?;
    for seg in med {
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
    Ok(())
}
