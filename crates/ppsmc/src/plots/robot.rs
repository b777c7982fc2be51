//! The figure of a robot scenario: one row per joint, the joint's error e_i(t) inside
//! its envelope ±rho_i(t) on the left and its torque tau_i(t) on the right, with one
//! legend below (controllers by colour, initial conditions by dash).

use anyhow::{Result, bail};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

use super::canvas::{Figure, ensure_fonts, render};
use super::legend::{Entry, draw_strip, strip_height};
use super::panel::{PanelText, envelope_entry, envelope_panel, time_panel, titled};
use super::runs::entries;
use super::second_order::t_axis;
use super::{FIG_WIDTH, Series};

/// Height of one joint's row of panels, pixels.
const ROW_HEIGHT: u32 = 400;
/// Height of the title, pixels.
const TITLE_HEIGHT: u32 = 60;

/// One joint: its name (for captions and axes) and its runs.
pub struct JointPanels<'s, 't> {
    /// The joint's name, e.g. `q1` or `roll`.
    pub name: &'s str,
    /// Its runs (the joint's trace of every run), none empty.
    pub series: &'s [Series<'t>],
}

struct RobotFig<'s, 't> {
    title: &'s str,
    t_end: f64,
    joints: &'s [JointPanels<'s, 't>],
    legend: Vec<Entry>,
    legend_height: u32,
}

impl Figure for RobotFig<'_, '_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let body = titled(root, self.title)?;
        let (_, body_h) = body.dim_in_pixel();
        let (plots, strip) = body.split_vertically(body_h.saturating_sub(self.legend_height));
        let panels = plots
            .margin(0, 6, 6, 6)
            .split_evenly((self.joints.len(), 2));
        for (i, j) in self.joints.iter().enumerate() {
            let t_range = t_axis(j.series, Some(self.t_end));
            let letter = |k: usize| char::from(b'a' + ((2 * i + k) % 26) as u8);
            let e_caption = format!(
                "({}) Joint {}: error e = {} - q_d within ±rho(t)",
                letter(0),
                j.name,
                j.name
            );
            let e_desc = format!("e_{} [rad]", j.name);
            envelope_panel(
                &panels[2 * i],
                &PanelText {
                    caption: &e_caption,
                    x_desc: "t [s]",
                    y_desc: &e_desc,
                },
                j.series,
                t_range,
            )?;
            let u_caption = format!("({}) Joint {}: applied torque", letter(1), j.name);
            let u_desc = format!("tau_{} [N m]", j.name);
            time_panel(
                &panels[2 * i + 1],
                &PanelText {
                    caption: &u_caption,
                    x_desc: "t [s]",
                    y_desc: &u_desc,
                },
                j.series,
                t_range,
                |tr| &tr.u,
            )?;
        }
        draw_strip(&strip, &self.legend)
    }
}

/// Writes `<stem>.png` and `<stem>.svg`: per joint, e_i in its envelope and tau_i.
///
/// # Errors
/// If there is no joint, a joint has no series or an empty trace, or a file cannot be
/// written.
pub fn robot_figure(
    stem: &Path,
    title: &str,
    t_end: f64,
    joints: &[JointPanels<'_, '_>],
) -> Result<()> {
    if joints.is_empty() {
        bail!("no joint to plot");
    }
    for j in joints {
        super::check_series(j.series)?;
    }
    ensure_fonts()?;
    // Every joint's runs, so that a violation on any joint gets its legend entry.
    let all: Vec<Series<'_>> = joints
        .iter()
        .flat_map(|j| j.series.iter().cloned())
        .collect();
    let mut legend = vec![envelope_entry()];
    legend.extend(entries(&all, "e"));
    let legend_height = strip_height(&legend, FIG_WIDTH);
    let n = u32::try_from(joints.len()).unwrap_or(1);
    let fig = RobotFig {
        title,
        t_end,
        joints,
        legend,
        legend_height,
    };
    render(
        stem,
        (FIG_WIDTH, TITLE_HEIGHT + n * ROW_HEIGHT + legend_height),
        &fig,
    )
}
