//! The one legend of a figure: a strip of entries (swatch + text) below the panels,
//! flowing over as many rows as needed, instead of a legend repeated in every panel.

use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::canvas::{LEGEND_PX, font, text_width};
use super::runs::Dash;

/// How an entry's swatch is drawn.
#[derive(Debug, Clone, Copy)]
pub(super) enum Swatch {
    /// A short line in the style, solid or dashed.
    Line(ShapeStyle, Dash),
    /// A filled box.
    Box(ShapeStyle),
    /// A cross (the exit marker).
    Cross(ShapeStyle),
    /// A hollow circle (the start marker).
    Circle(ShapeStyle),
}

/// One legend entry.
#[derive(Debug, Clone)]
pub(super) struct Entry {
    /// What is drawn before the text.
    pub(super) swatch: Swatch,
    /// The text.
    pub(super) label: String,
}

impl Entry {
    /// An entry.
    pub(super) fn new(swatch: Swatch, label: impl Into<String>) -> Self {
        Self {
            swatch,
            label: label.into(),
        }
    }
}

const SWATCH_W: i32 = 34;
const GAP: f64 = 30.0;
const ROW_H: f64 = LEGEND_PX + 12.0;
const PAD: f64 = 12.0;

/// The x offsets of the entries and their row, for a strip `width` pixels wide.
fn flow(entries: &[Entry], width: f64) -> Vec<(f64, usize)> {
    let mut out = Vec::with_capacity(entries.len());
    let (mut x, mut row) = (PAD, 0);
    for e in entries {
        let w = f64::from(SWATCH_W) + 8.0 + text_width(LEGEND_PX, &e.label);
        if x > PAD && x + w > width - PAD {
            x = PAD;
            row += 1;
        }
        out.push((x, row));
        x += w + GAP;
    }
    out
}

/// Height in pixels of the legend strip of `entries` in a figure `width` pixels wide.
pub(super) fn strip_height(entries: &[Entry], width: u32) -> u32 {
    let rows = flow(entries, f64::from(width) - 40.0)
        .last()
        .map_or(0, |&(_, r)| r + 1);
    (rows as f64 * ROW_H + 2.0 * PAD + 6.0) as u32
}

/// Draws `entries` in a framed strip filling `area` (less a side margin of 20 px).
pub(super) fn draw_strip<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[Entry],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let (w, h) = area.dim_in_pixel();
    let (x0, y0, x1, y1) = (20, 2, w as i32 - 20, h as i32 - 4);
    area.draw(&Rectangle::new(
        [(x0, y0), (x1, y1)],
        RGBColor(160, 160, 160).stroke_width(1),
    ))?;
    let style = font(LEGEND_PX)
        .into_text_style(area)
        .pos(Pos::new(HPos::Left, VPos::Center));
    for (e, (x, row)) in entries.iter().zip(flow(entries, f64::from(w) - 40.0)) {
        let x = x0 + x as i32;
        let y = y0 + (PAD + (row as f64 + 0.5) * ROW_H) as i32;
        draw_swatch(area, e.swatch, (x, y))?;
        area.draw(&Text::new(
            e.label.clone(),
            (x + SWATCH_W + 8, y),
            style.clone(),
        ))?;
    }
    Ok(())
}

fn draw_swatch<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    swatch: Swatch,
    (x, y): (i32, i32),
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    match swatch {
        Swatch::Line(style, dash) => {
            let mut x_at = x;
            let (on, off) = dash.pattern().unwrap_or((SWATCH_W as u32, 0));
            while x_at < x + SWATCH_W {
                let end = (x_at + on as i32).min(x + SWATCH_W);
                area.draw(&PathElement::new(vec![(x_at, y), (end, y)], style))?;
                x_at = end + off as i32;
            }
        }
        Swatch::Box(style) => {
            area.draw(&Rectangle::new([(x, y - 8), (x + SWATCH_W, y + 8)], style))?;
        }
        Swatch::Cross(style) => {
            area.draw(&Cross::new((x + SWATCH_W / 2, y), 7, style))?;
        }
        Swatch::Circle(style) => {
            area.draw(&Circle::new((x + SWATCH_W / 2, y), 6, style))?;
        }
    }
    Ok(())
}
