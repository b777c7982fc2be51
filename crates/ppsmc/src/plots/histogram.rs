//! The Monte Carlo histogram: the distribution of a metric (J_peak) over all runs, with
//! the reference line (J_peak = 1, the envelope's edge) and the worst run marked.

use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;

use ppsmc_engine::sweep::HistogramFigure;

use super::canvas::{Figure, colour};
use super::layout::Extent;
use super::panel::{
    LegendSpec, Mark, PanelText, Stroke, draw_legend, draw_lines, legend_entry, panel, titled,
};
use crate::format;

/// The histogram figure.
pub(super) struct HistogramFig<'s> {
    /// The figure's title.
    pub(super) title: &'s str,
    /// The data.
    pub(super) h: &'s HistogramFigure,
}

/// Bin edges and counts of `values` over `range`, about sqrt(n) bins (10 to 60).
fn bins(values: &[f64], range: (f64, f64)) -> (Vec<f64>, Vec<u64>) {
    let n = ((values.len() as f64).sqrt().round() as usize).clamp(10, 60);
    let (lo, hi) = range;
    let w = (hi - lo) / n as f64;
    let edges: Vec<f64> = (0..=n).map(|k| lo + w * k as f64).collect();
    let mut counts = vec![0u64; n];
    for &v in values {
        let k = (((v - lo) / w).floor().max(0.0) as usize).min(n - 1);
        counts[k] += 1;
    }
    (edges, counts)
}

impl Figure for HistogramFig<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let h = self.h;
        let body = titled(root, self.title)?.margin(0, 10, 10, 10);
        let values: Vec<f64> = h.values.iter().copied().filter(|v| v.is_finite()).collect();
        let mut x = Extent::new();
        x.add_all(&values);
        let (edges, counts) = bins(&values, x.padded(0.02));
        x.add_all(h.reference.iter());
        let x_range = x.padded(0.04);
        let top = counts.iter().copied().max().unwrap_or(1) as f64;
        let y_range = (0.0, top * 1.08);
        let ref_label = h
            .reference
            .map(|r| format!("{} (envelope edge)", format::short(r)));
        let worst_label = h
            .worst
            .map(|(v, i)| format!("worst run: {} (run {i})", format::short(v)));
        let mut labels = vec!["runs per bin"];
        labels.extend(ref_label.as_deref());
        labels.extend(worst_label.as_deref());
        // Each bar as points up its middle, so the legend goes where no bar is.
        let outline: Vec<Vec<(f64, f64)>> = edges
            .windows(2)
            .zip(&counts)
            .map(|(e, &c)| {
                let mid = (e[0] + e[1]) / 2.0;
                (0..=8)
                    .map(|k| (mid, c as f64 * f64::from(k) / 8.0))
                    .collect()
            })
            .collect();
        let legend = LegendSpec::new(&labels, outline.iter());
        let (mut chart, pos) = panel(
            &body,
            &PanelText {
                caption: "",
                x_desc: &h.x_label,
                y_desc: "runs",
            },
            x_range,
            y_range,
            &legend,
        )?;
        let fill = colour(0).mix(0.55).filled();
        chart.draw_series(
            edges
                .windows(2)
                .zip(&counts)
                .filter(|(_, c)| **c > 0)
                .map(|(e, &c)| Rectangle::new([(e[0], 0.0), (e[1], c as f64)], fill)),
        )?;
        legend_entry(&mut chart, "runs per bin", fill, Mark::Box)?;
        let y_top = chart.y_range().end;
        if let (Some((v, _)), Some(label)) = (h.worst, &worst_label) {
            let style = BLACK.stroke_width(2);
            let seg = vec![vec![(v, 0.0), (v, y_top)]];
            draw_lines(&mut chart, &seg, style, Stroke::Solid)?;
            chart.draw_series(std::iter::once(TriangleMarker::new(
                (v, y_top * 0.015),
                10,
                BLACK.filled(),
            )))?;
            legend_entry(&mut chart, label, style, Mark::Line)?;
        }
        if let (Some(r), Some(label)) = (h.reference, &ref_label) {
            let style = RGBColor(214, 39, 40).stroke_width(3);
            let seg = vec![vec![(r, 0.0), (r, y_top)]];
            draw_lines(&mut chart, &seg, style, Stroke::Dashed)?;
            legend_entry(&mut chart, label, style, Mark::Dashed)?;
        }
        draw_legend(&mut chart, pos)
    }
}
