//! `ppsmc sweep SWEEP.toml` and `ppsmc merge`: the engine ([`ppsmc_engine::sweep`]) runs
//! and writes the data files; this module adds the default output folder, the progress
//! bar, the notes and warnings on stderr, the summary figures and the report.

use crate::plots;
use crate::run_cmd::file_safe;
use anyhow::Result;
use ppsmc_engine::sweep::{self, Figure, FigureKind, Manifest, Shard, Summary, Sweep, SweepReport};
use std::path::{Path, PathBuf};

/// Options of `ppsmc sweep`.
#[derive(Debug, Clone, Default)]
pub struct SweepOptions {
    /// Output folder (default `results/<sweep name>`, plus `/shard-K-of-N` when sharded).
    pub out: Option<PathBuf>,
    /// Run only this shard.
    pub shard: Option<Shard>,
    /// Worker threads (default: one per core).
    pub threads: Option<usize>,
    /// Never show the progress bar.
    pub quiet: bool,
}

/// The default output folder: `results/<name>`, plus `/shard-K-of-N` when sharded.
fn default_out(name: &str, shard: Shard) -> PathBuf {
    let base = Path::new("results").join(file_safe(name));
    if shard.n > 1 {
        base.join(format!("shard-{}-of-{}", shard.k, shard.n))
    } else {
        base
    }
}

/// Loads and runs a sweep file and draws its figure (see [`run_sweep`]).
pub fn run(path: &Path, opts: &SweepOptions) -> Result<SweepReport> {
    let sweep = Sweep::load(path)?;
    run_sweep(&sweep, opts)
}

/// Runs a validated sweep: its files, the notes and warnings on stderr, the figure.
pub fn run_sweep(sweep: &Sweep, opts: &SweepOptions) -> Result<SweepReport> {
    let m = &sweep.manifest;
    let shard = opts.shard.unwrap_or(Shard::ALL);
    let out = opts
        .out
        .clone()
        .unwrap_or_else(|| default_out(&m.name, shard));
    if m.axes.is_empty() && m.monte_carlo.is_none() {
        eprintln!(
            "note: sweep `{}` has no [grid] axes and no [monte_carlo]: one run of controller \
             `{}` of the base scenario",
            m.name, m.controller
        );
    }
    let engine_opts = sweep::SweepOptions {
        out,
        shard: opts.shard,
        threads: opts.threads,
    };
    let r = sweep::run_sweep(
        sweep,
        &engine_opts,
        &crate::progress::Bar::new(opts.quiet, "runs"),
    )?;
    if r.infeasible > 0 {
        eprintln!(
            "warning: {} of {} runs start outside the envelope (|e1(0)| >= rho0) and \
             were not simulated (stop = infeasible_initial, empty metrics); a sweep starts \
             from the base's first initial condition only",
            r.infeasible, r.runs
        );
    }
    for i in &r.untraced {
        eprintln!("warning: no trace_{i}.csv: run {i} was not simulated");
    }
    if r.manifest.shard == [0, 1] {
        draw_figures(&r.out, &r.manifest, &r.summary, Some(sweep));
    }
    Ok(r)
}

/// Joins shard folders into `out`, re-simulating `verify` runs (see
/// [`ppsmc_engine::sweep::merge_verified`]), and draws the figure.
pub fn merge(dirs: &[PathBuf], out: &Path, verify: u64) -> Result<Summary> {
    let r = sweep::merge_verified(dirs, out, verify)?;
    draw_figures(out, &r.manifest, &r.summary, None);
    Ok(r.summary)
}

/// Draws the summary figures (with the theory's threshold when the loaded `sweep` is
/// at hand; a sweep without axes gets the J_peak histogram read back from `runs.csv`);
/// one that cannot be drawn is a warning (the data files are already written).
fn draw_figures(out: &Path, m: &Manifest, s: &Summary, sweep: Option<&Sweep>) {
    let mut figs = sweep::figures(m, s);
    if let Some(sw) = sweep {
        sweep::annotate(&mut figs, sw);
    }
    figs.extend(sweep::histogram(out, m, s));
    for f in figs {
        if let Err(e) = draw(out, &f) {
            eprintln!("warning: summary figure not written: {e:#}");
            return;
        }
    }
}

fn draw(out: &Path, f: &Figure) -> Result<()> {
    let stem = out.join(&f.stem);
    match &f.kind {
        FigureKind::Line(l) => plots::line_figure(&stem, &f.title, l),
        FigureKind::Heatmap(h) => plots::heatmap_figure(&stem, &f.title, h),
        FigureKind::Histogram(h) => plots::histogram_figure(&stem, &f.title, h),
    }
}

/// Prints a short report of a sweep or merge.
pub fn print_report(s: &Summary, out: &Path, timing: Option<(u64, f64, usize)>) {
    println!(
        "\nSweep `{}`: controller `{}` of `{}`",
        s.sweep, s.controller, s.scenario
    );
    if let Some((runs, secs, threads)) = timing {
        println!(
            "  {runs} runs in {secs:.2} s ({:.0} runs/s, {threads} thread{})",
            if secs > 0.0 { runs as f64 / secs } else { 0.0 },
            if threads == 1 { "" } else { "s" }
        );
    }
    let o = &s.overall;
    println!(
        "  completed {} / {}, envelope held (horizon reached, J_viol = 0) in {}, left the envelope in {}; stops: {}",
        o.completed,
        o.runs,
        o.envelope_held,
        o.exited,
        o.stops
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if o.completed < o.runs {
        println!("  (the metrics of a run that stopped early cover 0..t_stop)");
    }
    for (k, a) in &o.metrics {
        let f = |v: Option<f64>| v.map(crate::output::fmt3).unwrap_or("-".into());
        println!(
            "  {k:<14} min {:>10}  median {:>10}  max {:>10}",
            f(a.min),
            f(a.median),
            f(a.max)
        );
    }
    for k in ["J_viol", "J_peak"] {
        if let Some(w) = s.worst_case.get(k) {
            let p: Vec<String> = w.params.iter().map(|(k, v)| format!("{k} = {v}")).collect();
            println!(
                "  worst {k} = {} at run {}{}",
                crate::output::fmt3(w.value),
                w.index,
                if p.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", p.join(", "))
                }
            );
        }
    }
    println!("Wrote {}", out.display());
}
