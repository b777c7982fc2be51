//! `ppsmc sweep SWEEP.toml` and `ppsmc merge`: the engine ([`ppsmc_engine::sweep`]) runs
//! and writes the data files; this module adds the default output folder, the progress
//! bar, the notes and warnings on stderr, the summary figures and the report.

use crate::plots;
use crate::run_cmd::file_safe;
use anyhow::{Context as _, Result};
use ppsmc_engine::output::ResultFolder;
use ppsmc_engine::sweep::{
    self, Figure, FigureKind, Manifest, Shard, Summary, Sweep, SweepEnd, SweepReport,
};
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
    /// Continue from the chunks an interrupted run saved in `OUT.partial/`.
    pub resume: bool,
    /// The sweep file as given (for the resume command printed on an interrupt).
    pub file: Option<PathBuf>,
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
    let mut o = opts.clone();
    o.file.get_or_insert_with(|| path.to_path_buf());
    run_sweep(&sweep, &o)
}

/// The progress bar, which also tells the engine when a signal asks it to stop.
struct Listened<'a>(&'a crate::progress::Bar);

impl sweep::Progress for Listened<'_> {
    fn start(&self, runs: u64) {
        sweep::Progress::start(self.0, runs);
    }
    fn advance(&self, runs: u64) {
        sweep::Progress::advance(self.0, runs);
    }
    fn finish(&self) {
        sweep::Progress::finish(self.0);
    }
    fn cancelled(&self) -> bool {
        crate::interrupt::requested().is_some()
    }
}

/// Runs a validated sweep into a [`ResultFolder`]: its files, the notes and warnings on
/// stderr, the figures, then the commit. A signal stops it between chunks
/// ([`crate::interrupt::Stopped`], with the resume command).
pub fn run_sweep(sweep: &Sweep, opts: &SweepOptions) -> Result<SweepReport> {
    let m = &sweep.manifest;
    let shard = opts.shard.unwrap_or(Shard::ALL);
    let engine_opts = sweep::SweepOptions {
        out: opts
            .out
            .clone()
            .unwrap_or_else(|| default_out(&m.name, shard)),
        shard: opts.shard,
        threads: opts.threads,
        resume: opts.resume,
    };
    sweep::check_options(m, &engine_opts)?;
    if m.axes.is_empty() && m.monte_carlo.is_none() {
        eprintln!(
            "note: sweep `{}` has no [grid] axes and no [monte_carlo]: one run of controller \
             `{}` of the base scenario",
            m.name, m.controller
        );
    }
    let mut folder =
        ResultFolder::create(&engine_opts.out, "sweep", &crate::interrupt::command_line())?;
    let bar = crate::progress::Bar::new(opts.quiet, "runs");
    // Until the commit, a signal stops the sweep cleanly (chunks kept, resume command).
    let listening = crate::interrupt::Listening::start();
    let r = match sweep::run_sweep_in(sweep, &engine_opts, &mut folder, &Listened(&bar))? {
        SweepEnd::Done(r) => r,
        SweepEnd::Interrupted(i) => {
            let sig = crate::interrupt::requested().unwrap_or(2);
            return Err(stopped(sig, i.saved, i.runs, &engine_opts, opts).into());
        }
    };
    if r.resumed > 0 || r.recomputed_chunks > 0 {
        eprintln!(
            "note: resumed {} of {} runs from the saved chunks{}",
            r.resumed,
            r.runs,
            if r.recomputed_chunks > 0 {
                format!(
                    "; {} saved chunk(s) failed their check and were simulated again",
                    r.recomputed_chunks
                )
            } else {
                String::new()
            }
        );
    }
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
        draw_figures(folder.path(), &r.manifest, &r.summary, Some(sweep))?;
    }
    // From here a signal ends the process at once (the commit's renames finish first);
    // one that came before is seen here (both flags are sequentially consistent).
    drop(listening);
    if let Some(sig) = crate::interrupt::requested() {
        return Err(stopped(sig, r.runs, r.runs, &engine_opts, opts).into());
    }
    folder.commit(Some(&r.manifest.fingerprint))?;
    Ok(*r)
}

/// The error of a stopped sweep: how many runs are saved and the resume command.
fn stopped(
    sig: i32,
    saved: u64,
    runs: u64,
    eo: &sweep::SweepOptions,
    opts: &SweepOptions,
) -> crate::interrupt::Stopped {
    use crate::interrupt::shell_word;
    let mut cmd = vec!["ppsmc".to_string(), "sweep".into()];
    if let Some(f) = &opts.file {
        cmd.push(shell_word(&f.to_string_lossy()));
    }
    cmd.extend(["--out".into(), shell_word(&eo.out.to_string_lossy())]);
    if let Some(s) = eo.shard {
        cmd.push(format!("--shard {}/{}", s.k, s.n));
    }
    if let Some(t) = eo.threads {
        cmd.push(format!("--threads {t}"));
    }
    cmd.push("--resume".into());
    let partial = sweep_partial(&eo.out);
    crate::interrupt::Stopped {
        code: u8::try_from(128 + sig).unwrap_or(130),
        message: format!(
            "interrupted by {}: {saved} of {runs} runs saved in {}; {} is as it was\n  \
             resume with: {}",
            crate::interrupt::name(sig),
            partial,
            eo.out.display(),
            cmd.join(" ")
        ),
    }
}

/// The chunks' folder beside `out`, for messages.
fn sweep_partial(out: &Path) -> String {
    ppsmc_engine::output::beside(out, ".partial")
        .map(|p| p.display().to_string())
        .unwrap_or_default()
}

/// Joins shard folders into `out` as one unit ([`ResultFolder`]), re-simulating
/// `verify` runs (see [`ppsmc_engine::sweep::merge_verified`]), and draws the figure.
pub fn merge(dirs: &[PathBuf], out: &Path, verify: u64) -> Result<Summary> {
    let folder = ResultFolder::create(out, "merge", &crate::interrupt::command_line())?;
    let r = sweep::merge_into(dirs, out, folder.path(), verify)?;
    draw_figures(folder.path(), &r.manifest, &r.summary, None)?;
    folder.commit(Some(&r.manifest.fingerprint))?;
    Ok(r.summary)
}

/// Draws the summary figures into `out` (with the theory's threshold when the loaded
/// `sweep` is at hand; a sweep without axes gets the J_peak histogram read back from
/// `runs.csv`); one that cannot be drawn is an error (exit 1: the folder is not
/// committed, so no stale figure is left).
fn draw_figures(out: &Path, m: &Manifest, s: &Summary, sweep: Option<&Sweep>) -> Result<()> {
    let mut figs = sweep::figures(m, s);
    if let Some(sw) = sweep {
        sweep::annotate(&mut figs, sw);
    }
    figs.extend(sweep::histogram(out, m, s));
    for f in figs {
        draw(out, &f).with_context(|| format!("drawing the summary figure {}", f.stem))?;
    }
    Ok(())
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
