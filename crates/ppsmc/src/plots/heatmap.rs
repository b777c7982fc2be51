//! The sweep heat map: a metric over two swept parameters on an even grid of cells,
//! with a colour bar (viridis) and, on small grids, the value printed in each cell.

use std::ops::Range;

use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::canvas::{AXIS, AXIS_DESC_PX, Chart, Figure, TICK_PX, font};
use super::layout::{Extent, axis_range, clamp_coord, tick_formatter};
use super::panel::{KEY_STRIP, key_below, plot_px, titled};
use crate::format;

/// Colour of a cell without a value.
const MISSING: RGBColor = RGBColor(200, 200, 200);
/// Tick labels of the colour bar.
const Z_TICKS: usize = 8;

/// The heat map's data: `values[i][j]` at (`xs[i]`, `ys[j]`).
pub(super) struct HeatmapFig<'s> {
    /// The figure's title.
    pub(super) title: &'s str,
    /// Description of the x axis.
    pub(super) x_label: &'s str,
    /// The axis key path written below the x description (when that is in words).
    pub(super) x_key: Option<&'s str>,
    /// Description of the y axis.
    pub(super) y_label: &'s str,
    /// Description of the colour bar.
    pub(super) z_label: &'s str,
    /// The swept values along x.
    pub(super) xs: &'s [f64],
    /// The swept values along y.
    pub(super) ys: &'s [f64],
    /// One row per x value, one value per y value.
    pub(super) values: &'s [Vec<f64>],
    /// The level whose contour is drawn (between cells on either side of it).
    pub(super) contour: Option<f64>,
}

/// Colour of the contour line.
const CONTOUR: RGBColor = RGBColor(230, 30, 30);

/// The viridis colour map (matplotlib's), `f` in [0, 1] (clamped; NaN is the low end).
fn viridis(f: f64) -> RGBColor {
    let f = if f.is_finite() {
        f.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let c = colorous::VIRIDIS.eval_continuous(f);
    RGBColor(c.r, c.g, c.b)
}

/// Index of the tick at `v` if it sits on a grid point.
fn grid_index(v: f64, n: usize) -> Option<usize> {
    let r = v.round();
    ((v - r).abs() < 1e-6 && r >= 0.0 && (r as usize) < n).then_some(r as usize)
}

impl HeatmapFig<'_> {
    /// The colour bar's range: the finite values (a single value gets some width).
    fn z_range(&self) -> Range<f64> {
        let mut z = Extent::new();
        for row in self.values {
            z.add_all(row);
        }
        axis_range(if z.is_empty() {
            (0.0, 1.0)
        } else if z.hi - z.lo <= 1e-12 * z.hi.abs().max(1e-300) {
            z.padded(0.0)
        } else {
            (z.lo, z.hi)
        })
    }

    /// The grid of cells with the swept values as tick labels.
    fn draw_grid<DB: DrawingBackend>(
        &self,
        main: &DrawingArea<DB, Shift>,
        foot: &DrawingArea<DB, Shift>,
        z: &Range<f64>,
    ) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let (nx, ny) = (self.xs.len(), self.ys.len());
        let x_fmt = |v: &f64| {
            grid_index(*v, nx)
                .map(|i| format::short(self.xs[i]))
                .unwrap_or_default()
        };
        let y_fmt = |v: &f64| {
            grid_index(*v, ny)
                .map(|i| format::short(self.ys[i]))
                .unwrap_or_default()
        };
        let y_chars = (0..ny)
            .map(|j| format::short(self.ys[j]).chars().count())
            .max()
            .unwrap_or(4) as f64;
        let y_label_area = (y_chars * 0.62 * TICK_PX + 44.0) as u32;
        let mut chart = ChartBuilder::on(main)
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
            .x_desc(self.x_label)
            .y_desc(self.y_label)
            .x_labels(nx.min(12))
            .y_labels(ny.min(12))
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .label_style(font(TICK_PX))
            .axis_desc_style(font(AXIS_DESC_PX))
            .axis_style(AXIS)
            .set_all_tick_mark_size(5)
            .draw()?;
        self.draw_cells(&mut chart, z)?;
        self.draw_contour(&mut chart)?;
        if let Some(key) = self.x_key {
            key_below(foot, chart.plotting_area().get_pixel_range().0, key)?;
        }
        Ok(())
    }

    /// The contour at `contour` on the cell grid: the cell edges between a cell at or
    /// below the level and a neighbour above it (cells without a value have no side).
    fn draw_contour<'a, DB: DrawingBackend + 'a>(&self, chart: &mut Chart<'a, DB>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let Some(level) = self.contour else {
            return Ok(());
        };
        let side = |i: usize, j: usize| -> Option<bool> {
            let v = *self.values.get(i)?.get(j)?;
            v.is_finite().then_some(v > level)
        };
        let mut edges: Vec<[(f64, f64); 2]> = Vec::new();
        for i in 0..self.xs.len() {
            for j in 0..self.ys.len() {
                let (x, y) = (i as f64, j as f64);
                let Some(a) = side(i, j) else { continue };
                if side(i + 1, j).is_some_and(|b| b != a) {
                    edges.push([(x + 0.5, y - 0.5), (x + 0.5, y + 0.5)]);
                }
                if side(i, j + 1).is_some_and(|b| b != a) {
                    edges.push([(x - 0.5, y + 0.5), (x + 0.5, y + 0.5)]);
                }
            }
        }
        let style = CONTOUR.stroke_width(4);
        chart.draw_series(
            edges
                .into_iter()
                .map(|e| PathElement::new(e.to_vec(), style)),
        )?;
        Ok(())
    }

    /// The cells, and their values when the cells are large enough to hold them.
    fn draw_cells<'a, DB: DrawingBackend + 'a>(
        &self,
        chart: &mut Chart<'a, DB>,
        z: &Range<f64>,
    ) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let frac = |v: f64| (clamp_coord(v) - z.start) / (z.end - z.start);
        let (nx, ny) = (self.xs.len(), self.ys.len());
        let mut cells = Vec::with_capacity(nx * ny);
        for (i, row) in self.values.iter().enumerate() {
            for (j, &v) in row.iter().enumerate() {
                let c = if v.is_finite() {
                    viridis(frac(v))
                } else {
                    MISSING
                };
                let (x, y) = (i as f64, j as f64);
                cells.push(Rectangle::new(
                    [(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)],
                    c.filled(),
                ));
            }
        }
        chart.draw_series(cells)?;

        let (pw, ph) = plot_px(chart);
        let (cell_w, cell_h) = (pw / nx as f64, ph / ny as f64);
        if cell_w < 58.0 || cell_h < 24.0 {
            return Ok(());
        }
        let px = (cell_h * 0.35).clamp(11.0, 16.0);
        for (i, row) in self.values.iter().enumerate() {
            for (j, &v) in row.iter().enumerate() {
                let dark = !v.is_finite() || frac(v) > 0.6;
                let c = if dark { BLACK } else { WHITE };
                let style = font(px).color(&c).pos(Pos::new(HPos::Center, VPos::Center));
                chart.draw_series(std::iter::once(Text::new(
                    format::short(v),
                    (i as f64, j as f64),
                    style,
                )))?;
            }
        }
        Ok(())
    }

    /// The colour bar over `z`, and the "no value" swatch when a cell has none.
    fn draw_colour_bar<DB: DrawingBackend>(
        &self,
        bar: &DrawingArea<DB, Shift>,
        z: Range<f64>,
    ) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        if self.values.iter().flatten().any(|v| !v.is_finite()) {
            let (_, h) = bar.dim_in_pixel();
            let y = h as i32 - 28;
            let style = font(TICK_PX)
                .into_text_style(bar)
                .pos(Pos::new(HPos::Left, VPos::Center));
            bar.draw(&Rectangle::new(
                [(14, y - 10), (38, y + 10)],
                MISSING.filled(),
            ))?;
            bar.draw(&Text::new("no value", (46, y), style))?;
        }
        let (z_lo, z_hi) = (z.start, z.end);
        let z_fmt = tick_formatter(&z, Z_TICKS);
        let z_chars = [z_lo, z_hi, (z_lo + z_hi) / 2.0]
            .iter()
            .map(|v| z_fmt(v).chars().count())
            .max()
            .unwrap_or(4) as f64;
        let bar_label_area = (z_chars * 0.62 * TICK_PX + 46.0) as u32;
        let mut cb = ChartBuilder::on(bar)
            .margin_top(8)
            .margin_bottom(8 + 56)
            .margin_left(14)
            .set_label_area_size(LabelAreaPosition::Right, bar_label_area)
            .build_cartesian_2d(axis_range((0.0, 1.0)), z)?;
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
            .y_desc(self.z_label)
            .y_labels(Z_TICKS)
            .y_label_formatter(&z_fmt)
            .label_style(font(TICK_PX))
            .axis_desc_style(font(AXIS_DESC_PX))
            .axis_style(AXIS)
            .set_all_tick_mark_size(5)
            .draw()?;
        cb.draw_series(std::iter::once(Rectangle::new(
            [(0.0, z_lo), (1.0, z_hi)],
            AXIS.stroke_width(1),
        )))?;
        if let Some(level) = self.contour.filter(|l| *l > z_lo && *l < z_hi) {
            cb.draw_series(std::iter::once(PathElement::new(
                vec![(0.0, level), (1.0, level)],
                CONTOUR.stroke_width(4),
            )))?;
        }
        Ok(())
    }
}

impl Figure for HeatmapFig<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let body = titled(root, self.title)?;
        let body = body.margin(0, 10, 10, 10);
        let (w, _) = body.dim_in_pixel();
        let (_, h) = body.dim_in_pixel();
        let (body, foot) = body.split_vertically(h.saturating_sub(KEY_STRIP));
        let (main, bar) = body.split_horizontally(w.saturating_sub(170));
        let z = self.z_range();
        self.draw_grid(&main, &foot, &z)?;
        self.draw_colour_bar(&bar, z)?;
        self.contour_note(&foot)
    }
}

impl HeatmapFig<'_> {
    /// "red line: <z> = level" at the right of the foot strip, when a contour is drawn.
    fn contour_note<DB: DrawingBackend>(&self, foot: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let Some(level) = self.contour else {
            return Ok(());
        };
        let (w, _) = foot.dim_in_pixel();
        let x = w as i32 - 10;
        let style = font(TICK_PX)
            .into_text_style(foot)
            .pos(Pos::new(HPos::Right, VPos::Top));
        let text = format!(
            "red line: {} = {} (between cells below and above it)",
            self.z_label,
            format::short(level)
        );
        let tw = super::canvas::text_width(TICK_PX, &text) as i32;
        foot.draw(&PathElement::new(
            vec![(x - tw - 40, 8), (x - tw - 10, 8)],
            CONTOUR.stroke_width(4),
        ))?;
        foot.draw(&Text::new(text, (x, 0), style))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_runs_from_purple_to_yellow() {
        let lo = viridis(0.0);
        let hi = viridis(1.0);
        assert!(lo.2 > lo.1 && lo.0 < 100, "{lo:?}");
        assert!(hi.0 > 200 && hi.1 > 200 && hi.2 < 100, "{hi:?}");
        assert_eq!(viridis(f64::NAN), lo);
        assert_eq!(viridis(2.0), hi);
    }
}
