//! Fig. 1: the three panels of first-order runs (state in the envelope, normalised
//! error, control), one legend below them and a box of notes below that.

use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::canvas::{Figure, NOTE_PX, bold, font};
use super::legend::{Entry, Swatch, draw_strip};
use super::panel::{PanelText, envelope_entry, envelope_panel, time_panel, titled};
use super::runs::{Dash, entries};
use super::second_order::{normalised_panel, t_axis};
use super::{Meta, Series};

/// Fig. 1 of any number of overlaid first-order runs.
pub(super) struct FirstOrder<'s, 't> {
    /// Title, labels, horizon.
    pub(super) meta: Meta<'s>,
    /// The runs (at least one, none empty).
    pub(super) series: &'s [Series<'t>],
    /// The notes, wrapped to the figure's width.
    pub(super) note_lines: &'s [String],
    /// Height of the notes box, pixels (0 without notes).
    pub(super) notes_height: u32,
    /// The legend's entries.
    pub(super) legend: Vec<Entry>,
    /// Height of the legend strip, pixels.
    pub(super) legend_height: u32,
}

/// The legend of Fig. 1.
pub(super) fn legend(series: &[Series<'_>]) -> Vec<Entry> {
    let mut out = vec![envelope_entry()];
    out.extend(entries(series, "x"));
    out.push(Entry::new(
        Swatch::Line(BLACK.stroke_width(2), Dash::Dashed(9, 6)),
        "|x| = rho (normalised-error panel)",
    ));
    out
}

impl Figure for FirstOrder<'_, '_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let fig = self;
        let body = titled(root, fig.meta.title)?;
        let (_, body_h) = body.dim_in_pixel();
        let (plots, rest) =
            body.split_vertically(body_h.saturating_sub(fig.notes_height + fig.legend_height));
        let (strip, notes) = rest.split_vertically(fig.legend_height);
        let panels = plots.margin(0, 6, 6, 6).split_evenly((3, 1));
        let t_range = t_axis(fig.series, fig.meta.t_end);
        let l = fig.meta.labels;
        let t = l.time();
        envelope_panel(
            &panels[0],
            &PanelText {
                caption: "(a) State x(t) within the prescribed envelope ±rho(t)",
                x_desc: t,
                y_desc: l.e1_or("x"),
            },
            fig.series,
            t_range,
        )?;
        normalised_panel(
            &panels[1],
            fig.series,
            t_range,
            &PanelText {
                caption: "(b) Normalised error |x|/rho(t): the band near rho_inf and the chattering, to scale",
                x_desc: t,
                y_desc: "|x|/rho [-]",
            },
        )?;
        time_panel(
            &panels[2],
            &PanelText {
                caption: "(c) Control input u(t)",
                x_desc: t,
                y_desc: l.u(),
            },
            fig.series,
            t_range,
            |tr| &tr.u,
        )?;
        draw_strip(&strip, &fig.legend)?;
        if !fig.note_lines.is_empty() {
            draw_notes(&notes, fig.note_lines)?;
        }
        Ok(())
    }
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
