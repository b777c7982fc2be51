//! Sweeps: parameter grids and Monte Carlo runs of one controller of a scenario, in
//! parallel, keeping only the metrics of each run (the engine of `ppsmc sweep` and
//! `ppsmc merge`; the binary draws the figures, the progress bar and the report).
//!
//! # The sweep file
//!
//! ```toml
//! name = "c-lambda"                  # optional; default: the file's stem
//! base = "../paper-second-order.toml" # a built-in scenario name, or a path relative
//!                                    # to this file
//! controller = "ppf"                 # the key of one controller of the base
//! traces = [0, 17]                   # runs whose full trace is written (default none)
//!
//! [grid]                             # any numeric key path of the base scenario
//! "controllers.ppf.c" = [0.5, 1.0, 2.0]
//! "ppf.lambda" = { linspace = [0.5, 3.0, 11] }   # also { logspace = [lo, hi, n] }
//!
//! [monte_carlo]
//! runs = 1000                        # runs per grid point
//! seed = 42
//! # Each value: a number (fixed) or [lo, hi] (uniform). Defaults: amplitude uniform in
//! # [0, d_max] (d_max: the base disturbance's bound, which the controller is designed
//! # for), omega the base sine's, phase uniform in [0, 2 pi].
//! disturbance = { kind = "sine", amplitude = [0.0, 0.25], omega = [5.0, 20.0] }
//! # or { kind = "random", bound = 0.25, tau = [0.02, 0.2] }: a seeded random signal
//! # e1 (alias x): number, [lo, hi], or { envelope = f }: uniform in [-f rho0, f rho0].
//! initial = { e1 = { envelope = 0.9 }, e2 = [-0.5, 0.5] }
//!
//! [plot]
//! metric = "J_viol"                  # J_u, J_peak, J_viol, IAE, ISE or peak_u
//! stat = "median"                    # heat map cell: median, mean, min or max
//! ```
//!
//! Grid values are written into the base scenario's parsed TOML tree before it is
//! validated, so every rule of a scenario file holds at every grid point (a point that
//! breaks one is an error naming the point and the key). Path parts are separated by
//! `.`; a number indexes an array (`"initial.0.0"` is e1(0)). `linspace` and `logspace`
//! give n points with the endpoints exact; logspace point i is
//! `lo * (hi/lo)^(i/(n-1))`, a value within 4 ulps of a power of ten being that power
//! (`logspace = [0.1, 10, 5]` is 0.1, 0.316227766016838, 1, 3.1622776601683795, 10). A
//! grid key that the base scenario does not have and a scenario cannot have (a typo such
//! as `controllers.ppf.cc`) is an error naming the sweep file and the grid key.
//!
//! # The initial state of a run
//!
//! Every run starts from the base scenario's **first** initial condition, `initial.0`
//! (after the grid's substitution); the `initial` draws of `[monte_carlo]` replace its
//! e1(0) and/or e2(0). The further initial conditions of the base are not used, so a grid
//! axis on `initial.K` with K > 0 is an error (exit 2). A run whose initial state lies
//! outside the envelope (|e1(0)| >= rho0, possible when the base sets
//! `allow_infeasible_initial = true`) is not simulated and no other initial condition is
//! picked instead: its row has `stop = infeasible_initial`, its `e1_0`, `e2_0` and draws,
//! and empty metrics; it counts in `runs` and `stops` of `summary.json` but not in
//! `completed`, `envelope_held` or any metric, and no trace is written for it. `ppsmc
//! sweep` says on stderr how many runs were not simulated.
//!
//! A sweep with neither grid axes nor `[monte_carlo]` is one run of the base scenario (a
//! note on stderr says so).
//!
//! # Runs, seeds and determinism
//!
//! With G grid points (the product of the axes, the last axis varying fastest) and R
//! Monte Carlo runs per point (R = 1 without `[monte_carlo]`), run `i` in `0..G*R` is
//! grid point `i / R`, Monte Carlo draw `r = i % R`. Its random draws come from ChaCha8
//! seeded with `splitmix64(seed ^ splitmix64(r))`, the `seed` column of `runs.csv`: the
//! same draw `r` at every grid point (common random numbers, so differences between grid
//! points come from the parameters), and every run can be replayed alone. No state is
//! shared between runs, so `runs.csv` is byte-identical for any `--threads` and any
//! `--shard`; rows are written in run order.
//!
//! # Output
//!
//! - `runs.csv`: `index,grid_point,mc_run,<one column per axis>,seed,<draws>,e1_0,e2_0,`
//!   `J_u,J_peak,J_viol,IAE,ISE,peak_u,reaching_time,chattering,saturated_fraction,`
//!   `violation_intervals,first_violation_t,exited,left_envelope_at,time_outside,`
//!   `overshoot,peak_time,settling_time_rho_inf,steady_state_error,stop,stop_t`
//!   (first-order plants: e1_0 is x(0), e2_0 is 0; `exited` is 1 or 0; the step-response
//!   metrics are the ones computable online, see [`ppsmc_sim::step`]: rise time and
//!   the 2 % settling time need the final value first and are in `run`'s metrics.json
//!   only). `<draws>` are
//!   `d_amplitude,d_omega,d_phase` (sine) or `d_bound,d_tau,d_seed` (random). Numbers in
//!   Rust's shortest round-trip form; an absent value (no seed, never reached, horizon
//!   reached) is empty; a non-finite metric of a simulated run is `inf`, `-inf` or
//!   `nan` (flagged in the summary's `non_finite`). `stop` is `horizon`, `envelope_left`, `non_finite`,
//!   `input_gain_too_small` or `infeasible_initial` (not simulated, empty metrics);
//!   metrics of a run that stopped early cover its duration.
//! - `summary.json`: overall and per grid point, and for each axis per value: runs,
//!   completed runs, runs with the envelope held (horizon reached and J_viol = 0), runs
//!   that left the envelope (`exited`), stop reasons, and min / median / mean / max of
//!   each metric (and of time_outside, left_envelope_at and the online step metrics); and the worst case (largest
//!   value, lowest index on ties) of each metric with its parameters and draws.
//! - `sweep.json`: the resolved definition, its fingerprint, the shard.
//! - `summary.png` / `.svg`: `plot.metric` against the axis (median line, min..max band)
//!   for one axis, a heat map of `plot.stat` for two; for three or more, one line figure
//!   per axis (`summary_<k>.png`, aggregated over the other axes).
//! - `trace_<index>.csv` for the runs listed in `traces`.
//! - `manifest.json`: every other file with its size and SHA-256, the ppsmc version and
//!   the sweep's fingerprint, written last.
//!
//! The folder is built beside `--out` and swapped in whole
//! ([`crate::output::ResultFolder`], under the lock `OUT.lock`): no file of an earlier
//! run survives, and an error or interrupt leaves the previous folder untouched. While
//! the runs go, they are saved in chunks in `OUT.partial/` (`chunks`); a sweep stopped by
//! [`Progress::cancelled`] (the binary: SIGINT, SIGTERM) or killed continues with
//! [`SweepOptions::resume`] (`ppsmc sweep --resume`), byte-identical to an uninterrupted
//! run. See docs/reliability.md.
//!
//! # Sharding on a cluster
//!
//! `--shard K/N` runs the indices `i` with `i % N == K`; `ppsmc merge` joins the shard
//! folders into the `runs.csv`, `summary.json` and figure that one unsharded run gives
//! (it checks that every shard is of the same sweep and that together they cover every
//! run exactly once, and refuses a `runs.csv` row that is cut short, has a number that
//! is not finite such as `nan`, or an axis value that is not its grid point's, naming the
//! file, the run and the column; `--out` must not be one of the shard folders). A Slurm
//! job array:
//!
//! ```sh
//! #!/bin/bash
//! #SBATCH --array=0-15
//! #SBATCH --cpus-per-task=4
//! ppsmc sweep sweep.toml --shard ${SLURM_ARRAY_TASK_ID}/16 \
//!     --threads ${SLURM_CPUS_PER_TASK} --out shards/${SLURM_ARRAY_TASK_ID}
//! ```
//!
//! then, after the array (`sbatch --dependency=afterok:<jobid>`):
//! `ppsmc merge shards/* --out merged`.
//!
//! # Layout
//!
//! - `file`: the sweep file's types ([`SweepFile`], [`McSpec`], ...) and [`Manifest`];
//! - `grid`: axes (lists, linspace, logspace) and the typed edit of a grid point;
//! - `load`: [`Sweep::load`] / [`Sweep::from_text`], every rule of the file;
//! - `record` and `runs_csv`: one run's [`Record`] and its `runs.csv` row;
//! - `summary`: [`Summary`] (`summary.json`) and the figures' data ([`figures`]);
//! - `chunks`: the saved chunks of `OUT.partial/` (checksummed; read by a resume);
//! - `run`: [`run_sweep`] and [`run_sweep_in`] (threads, shards, a [`Progress`]
//!   callback, resume);
//! - `merge`: [`merge`] of shard folders.

mod assemble;
mod chunks;
mod file;
pub(crate) mod grid;
pub mod lanes;
mod load;
mod merge;
mod record;
mod run;
pub(crate) mod runs_csv;
mod summary;
mod verify;

pub use file::{
    Axis, Draw, E1Draw, METRICS, Manifest, McDisturbance, McInitial, McSpec, MetricName, PlotSpec,
    Stat, SweepFile,
};
pub use load::Sweep;
pub use merge::{DEFAULT_VERIFY, MergeReport, merge, merge_into, merge_verified};
pub use record::{Record, StopCode};
pub use run::{
    Interrupted, MAX_THREADS, NoProgress, Progress, Shard, SweepEnd, SweepOptions, SweepReport,
    check_options, run_sweep, run_sweep_in,
};
pub use summary::{
    Agg, AxisValue, EXACT_CAP, Figure, FigureKind, GridPoint, Group, HeatmapFigure,
    HistogramFigure, LISTED, LineFigure, MAX_BUCKETS, NonFinite, SKETCH_ALPHA, Summary, SummaryAcc,
    Worst, annotate, figures, histogram, key_words,
};

/// Format tag of `sweep.json`.
pub const FORMAT: &str = "ppsmc-sweep-1";
/// At most this many runs in one sweep.
pub const MAX_RUNS: u64 = 1_000_000_000_000;
/// At most this many grid points (each is a validated scenario held in memory).
pub const MAX_GRID_POINTS: u64 = 100_000;
