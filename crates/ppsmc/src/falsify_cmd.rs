//! `ppsmc falsify`: the engine's search for the worst case (`ppsmc_engine::falsify`)
//! with a progress bar, a text report and the output folder: `falsify.json`, the worst
//! case's `trace.csv` and figure (`worst.png`, `worst.svg`) and `worst.toml`, a scenario
//! file that reproduces it with `ppsmc run`.

use crate::output::{write_atomic, write_json, write_trace};
use crate::plots::{self, Series};
use anyhow::{Context, Result};
use ppsmc_engine::falsify::{self, Case, FalsifyOptions, FalsifyReport};
use ppsmc_engine::output::ResultFolder;
use ppsmc_sim::prelude::*;
use std::path::Path;
use std::time::Instant;

/// The progress bar (hidden when stderr is not a terminal).
fn bar() -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let pb = indicatif::ProgressBar::new(0);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{elapsed_precise} [{wide_bar}] {human_pos}/{human_len} simulations, ETA {eta}",
    ) {
        pb.set_style(style.progress_chars("=> "));
    }
    pb
}

fn case_line(c: &Case) -> String {
    let x0: Vec<String> = c.x0.iter().map(|v| format!("{v:.5}")).collect();
    let drawn = crate::tune_cmd::drawn_text(&c.params, c.ts);
    format!(
        "J_peak = {:.5} (robustness {:+.5}{}) from x0 = [{}]{drawn}, {}, peak |u| = {:.4}",
        c.j_peak,
        c.robustness,
        match c.exit_t {
            Some(t) => format!(", LEFT THE ENVELOPE at t = {t:.4} s"),
            None => String::new(),
        },
        x0.join(", "),
        c.family.name(),
        c.peak_u
    )
}

/// The text report.
pub fn render(rep: &FalsifyReport, seconds: f64) -> String {
    let mut s = format!(
        "ppsmc falsify {} [{}]: budget {} simulations (seed {}), x0 in e1 [{}, {}] x e2 [{}, {}], |d| <= {}\n",
        rep.scenario,
        rep.controller,
        rep.budget,
        rep.seed,
        rep.e1_box[0],
        rep.e1_box[1],
        rep.e2_box[0],
        rep.e2_box[1],
        rep.d_max
    );
    if let Some(b) = crate::tune_cmd::uncertainty_text(&rep.uncertainty, rep.dt) {
        s += &format!("  with the plant and period in the uncertainty box: {b}\n");
    }
    s += &format!("  worst found: {}\n", case_line(&rep.worst));
    for c in &rep.families {
        s += &format!("    {:<16} {}\n", c.family.name(), case_line(c));
    }
    s += &format!(
        "  uniform Monte Carlo, {} runs: worst {}; {} of {} runs left the envelope\n",
        rep.monte_carlo.runs,
        case_line(&rep.monte_carlo.worst),
        rep.monte_carlo.exits,
        rep.monte_carlo.runs
    );
    s += &format!(
        "  search {} simulations + Monte Carlo {}, {seconds:.2} s\n",
        rep.evaluations, rep.monte_carlo.runs
    );
    s
}

/// Runs `ppsmc falsify`; exit code 1 when the worst case left the envelope, else 0.
pub fn run(scenario: &str, opts: &FalsifyOptions, out: Option<&Path>) -> Result<u8> {
    let (file, scn) = ppsmc_engine::scenario::load_with_file(scenario)?;
    let pb = bar();
    pb.set_length(2 * opts.budget as u64);
    let start = Instant::now();
    let rep = falsify::falsify(&scn, opts, &|done, _| pb.set_position(done as u64))?;
    pb.finish_and_clear();
    let seconds = start.elapsed().as_secs_f64();
    print!("{}", render(&rep, seconds));
    if let Some(out) = out {
        let folder = ResultFolder::create(out, "falsify", &crate::interrupt::command_line())?;
        let dir = folder.path();
        write_json(&dir.join("falsify.json"), &rep)?;
        let trace = falsify::trace_of(&scn, &rep);
        write_trace(&dir.join("trace.csv"), &trace)?;
        let worst = falsify::reproducing_file(&file, &rep);
        let text = toml::to_string(&worst).context("writing worst.toml")?;
        write_atomic(&dir.join("worst.toml"), text.as_bytes())?;
        let mut one = Series::new(format!("{} (worst case)", rep.controller), &trace, 0);
        let t_last = trace.t.last().copied().unwrap_or(0.0);
        if rep.worst.left_envelope && t_last < scn.sim.t_end {
            one = one.stopped(ppsmc_sim::simulate::Stop::EnvelopeLeft {
                t: t_last,
                ratio: rep.worst.j_peak,
            });
        }
        let series = [one];
        let title = format!("falsify {}: J_peak = {:.4}", rep.scenario, rep.worst.j_peak);
        let meta = plots::Meta {
            title: &title,
            labels: &scn.labels,
            t_end: Some(scn.sim.t_end),
        };
        match scn.order() {
            Order::Second => plots::second_order_figure(&dir.join("worst"), &meta, &series)?,
            Order::First => plots::first_order_figure(&dir.join("worst"), &meta, &series, &[])?,
        }
        let text = ppsmc_engine::scenario::read_text(scenario)?;
        folder.commit(Some(&ppsmc_engine::output::sha256_hex(text.as_bytes())))?;
        println!("  wrote {}", out.display());
    }
    Ok(u8::from(rep.worst.left_envelope))
}
