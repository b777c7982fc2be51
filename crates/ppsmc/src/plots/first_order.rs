//! Fig. 1: the two panels of a first-order run (state in the envelope, control) and a
//! box of notes below them.

use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::Series;
use super::canvas::{Figure, NOTE_PX, bold, font};
use super::layout::time_range;
use super::panel::{PanelText, envelope_panel, time_panel, titled};

/// Fig. 1 of any number of overlaid first-order runs.
pub(super) struct FirstOrder<'s, 't> {
    /// The figure's title.
    pub(super) title: &'s str,
    /// The runs (at least one, none empty).
    pub(super) series: &'s [Series<'t>],
    /// The notes, wrapped to the figure's width.
    pub(super) note_lines: &'s [String],
    /// Height of the notes box, pixels (0 without notes).
    pub(super) notes_height: u32,
}

impl Figure for FirstOrder<'_, '_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let fig = self;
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
