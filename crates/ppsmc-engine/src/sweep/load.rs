//! Loading and validating a sweep file into a [`Sweep`]: every grid point is a validated
//! scenario, every Monte Carlo range is checked against it.

use super::file::{Axis, Draw, E1Draw, Manifest, McDisturbance, McSpec, SweepFile, fnv1a};
use super::grid::{Ctx, axis_values, describe_point, grid_indices, point_scenario};
use super::{FORMAT, MAX_GRID_POINTS, MAX_RUNS};

/// The knot spacing of a `[monte_carlo]` random disturbance without `tau`, s.
pub(crate) const DEFAULT_TAU: f64 = 0.05;
use crate::scenario::{self, ControllerDef, Scenario, ScenarioError};
use ppsmc_sim::prelude::*;
use std::path::{Path, PathBuf};

/// One grid point: its validated scenario and the controller.
pub(super) struct Point {
    pub(super) scn: Scenario,
    pub(super) def: ControllerDef,
    pub(super) x0: State,
    /// Sine omega of the base disturbance, if it is a sine.
    pub(super) base_omega: Option<f64>,
}

/// A validated sweep, ready to run.
pub struct Sweep {
    /// The resolved definition (shard 0/1 until run).
    pub manifest: Manifest,
    pub(super) points: Vec<Point>,
}

/// The counts of a sweep: grid points, runs per point, all runs.
struct Counts {
    grid_points: u64,
    runs_per_point: u64,
    runs_total: u64,
}

impl Sweep {
    /// Reads and validates a sweep file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let source = path.display().to_string();
        let text = crate::scenario::read_input_file(path, &source).map_err(|e| ScenarioError {
            source_name: source.clone(),
            key: None,
            line: None,
            message: format!("cannot read sweep file ({e})"),
        })?;
        let default_name = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("sweep")
            .to_string();
        Self::from_text(&text, &source, path.parent(), &default_name)
    }

    /// Parses and validates sweep text; `dir` resolves a relative `base`.
    pub fn from_text(
        text: &str,
        source: &str,
        dir: Option<&Path>,
        default_name: &str,
    ) -> Result<Self, ScenarioError> {
        let ctx = Ctx { text, source };
        let file = parse_file(&ctx)?;
        let (base_text, base_source) = base_text(&ctx, &file, dir)?;
        Self::from_file(&ctx, &file, base_text, base_source, default_name)
    }

    /// The sweep that `sweep.json` `m` defines, with its base scenario's text (from
    /// `shard.json` for a base given as a path): what `merge` checks shards against.
    /// The fingerprint is recomputed, never copied from `m`.
    pub(crate) fn from_manifest(
        m: &Manifest,
        base_text: Option<(String, String)>,
        source: &str,
    ) -> Result<Self, ScenarioError> {
        let grid = m
            .axes
            .iter()
            .map(|a| {
                let vals = a.values.iter().map(|&v| toml::Value::Float(v)).collect();
                (a.key.clone(), toml::Value::Array(vals))
            })
            .collect();
        let file = SweepFile {
            name: Some(m.name.clone()),
            description: m.description.clone(),
            base: m.base.clone(),
            controller: m.controller.clone(),
            grid,
            monte_carlo: m.monte_carlo.clone(),
            traces: m.traces.clone(),
            plot: m.plot,
        };
        let ctx = Ctx { text: "", source };
        let (text, base_source) = match base_text {
            Some(b) => b,
            None => self::base_text(&ctx, &file, None)?,
        };
        Self::from_file(&ctx, &file, text, base_source, &m.name)
    }

    /// A parsed sweep file with its base scenario's text.
    fn from_file(
        ctx: &Ctx<'_>,
        file: &SweepFile,
        base_text: String,
        base_source: String,
        default_name: &str,
    ) -> Result<Self, ScenarioError> {
        let base = Scenario::from_text(&base_text, &base_source)?;
        if base.controller(&file.controller).is_none() {
            return Err(ctx.err(
                &["controller"],
                format!(
                    "the base scenario has no controller `{}`; it has: {}",
                    file.controller,
                    base.controllers
                        .iter()
                        .map(|c| c.key.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        }
        let axes = axes(ctx, file)?;
        let counts = counts(ctx, file, &axes)?;
        let points = points(
            ctx,
            file,
            &axes,
            counts.grid_points,
            &base_text,
            &base_source,
        )?;
        let d_max = points.first().map(|p| p.scn.d_max).unwrap_or(0.0);
        let mut manifest = Manifest {
            format: FORMAT.into(),
            name: file
                .name
                .clone()
                .unwrap_or_else(|| default_name.to_string()),
            description: file.description.clone(),
            base: file.base.clone(),
            scenario: base.name.clone(),
            base_fingerprint: fnv1a(base_text.as_bytes()),
            controller: file.controller.clone(),
            axes,
            monte_carlo: file.monte_carlo.clone(),
            traces: file.traces.clone(),
            plot: file.plot,
            grid_points: counts.grid_points,
            runs_per_point: counts.runs_per_point,
            runs_total: counts.runs_total,
            d_max,
            fingerprint: String::new(),
            shard: [0, 1],
            runs_in_shard: counts.runs_total,
            base_text: None,
        };
        manifest.fingerprint = fnv1a(
            serde_json::to_string(&manifest)
                .unwrap_or_default()
                .as_bytes(),
        );
        if !scenario::BUILTIN.iter().any(|(n, _)| *n == file.base) {
            manifest.base_text = Some((base_text, base_source));
        }
        Ok(Self { manifest, points })
    }

    /// The number of runs.
    pub fn runs_total(&self) -> u64 {
        self.manifest.runs_total
    }
}

/// The sweep file itself (a scenario file given by mistake gets a hint).
fn parse_file(ctx: &Ctx<'_>) -> Result<SweepFile, ScenarioError> {
    let text = ctx.text;
    toml::from_str(text).map_err(|e| {
        let (key, line) = scenario::locate_error(text, &e);
        let mut message = e.message().trim().to_string();
        if looks_like_scenario(text) {
            message.push_str(
                "; this looks like a scenario file: `ppsmc run` runs scenarios, a sweep \
                 file has `base`, `controller`, [grid] and/or [monte_carlo] (see \
                 docs/sweeps.md)",
            );
        }
        ScenarioError {
            source_name: ctx.source.into(),
            key,
            line,
            message,
        }
    })
}

/// The base scenario's text and name: a built-in name, else a path relative to the
/// sweep file.
fn base_text(
    ctx: &Ctx<'_>,
    file: &SweepFile,
    dir: Option<&Path>,
) -> Result<(String, String), ScenarioError> {
    if let Some((n, t)) = scenario::BUILTIN.iter().find(|(n, _)| *n == file.base) {
        return Ok(((*t).to_string(), (*n).to_string()));
    }
    let p = dir
        .map(|d| d.join(&file.base))
        .unwrap_or_else(|| PathBuf::from(&file.base));
    let t = crate::scenario::read_input_file(&p, &p.display().to_string()).map_err(|e| {
        ctx.err(
            &["base"],
            format!(
                "cannot read base scenario {} ({e}); built-in scenarios are: {}",
                p.display(),
                scenario::BUILTIN
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )
    })?;
    Ok((t, p.display().to_string()))
}

/// The grid's axes, in the file's order.
fn axes(ctx: &Ctx<'_>, file: &SweepFile) -> Result<Vec<Axis>, ScenarioError> {
    let mut axes = Vec::new();
    for (key, v) in &file.grid {
        let mut parts = key.split('.');
        if parts.next() == Some("initial")
            && let Some(k) = parts.next().and_then(|k| k.parse::<usize>().ok())
            && k > 0
        {
            return Err(ctx.err(
                &["grid", key],
                format!(
                    "only initial.0 is used: every run of a sweep starts from the base \
                     scenario's first initial condition, so `{key}` (initial condition \
                     {k}) would change nothing; sweep `initial.0...` instead, or make \
                     that state the base's first"
                ),
            ));
        }
        axes.push(Axis {
            key: key.clone(),
            values: axis_values(ctx, key, v)?,
        });
    }
    Ok(axes)
}

/// Grid points, runs per point and all runs, within the limits; the traces asked for.
fn counts(ctx: &Ctx<'_>, file: &SweepFile, axes: &[Axis]) -> Result<Counts, ScenarioError> {
    let grid_points = axes
        .iter()
        .try_fold(1u64, |acc, a| acc.checked_mul(a.values.len() as u64))
        .filter(|g| *g <= MAX_GRID_POINTS)
        .ok_or_else(|| {
            let m = format!("more than {MAX_GRID_POINTS} grid points; split the grid");
            ctx.err(&["grid"], m)
        })?;
    let runs_per_point = match &file.monte_carlo {
        Some(mc) => {
            if mc.runs == 0 {
                return Err(ctx.err(&["monte_carlo", "runs"], "runs must be >= 1"));
            }
            mc.runs
        }
        None => 1,
    };
    let runs_total = grid_points
        .checked_mul(runs_per_point)
        .filter(|t| *t <= MAX_RUNS)
        .ok_or_else(|| {
            ctx.err(
                &["monte_carlo", "runs"],
                format!("more than {MAX_RUNS} runs"),
            )
        })?;
    if let Some(&i) = file.traces.iter().find(|&&i| i >= runs_total) {
        return Err(ctx.err(
            &["traces"],
            format!("run {i} does not exist (the sweep has {runs_total} runs)"),
        ));
    }
    if file.traces.len() > 1000 {
        return Err(ctx.err(&["traces"], "at most 1000 traces"));
    }
    Ok(Counts {
        grid_points,
        runs_per_point,
        runs_total,
    })
}

/// Every grid point, validated as a scenario, with its controller, first initial state
/// and Monte Carlo ranges checked.
fn points(
    ctx: &Ctx<'_>,
    file: &SweepFile,
    axes: &[Axis],
    grid_points: u64,
    base_text: &str,
    base_source: &str,
) -> Result<Vec<Point>, ScenarioError> {
    let base_tree: toml::Table = toml::from_str(base_text).map_err(|e| ScenarioError {
        source_name: base_source.to_string(),
        key: None,
        line: None,
        message: e.message().trim().to_string(),
    })?;
    let mut points = Vec::with_capacity(grid_points as usize);
    for g in 0..grid_points {
        let idx = grid_indices(axes, g);
        let scn = if axes.is_empty() {
            Scenario::from_text(base_text, base_source)?
        } else {
            point_scenario(ctx, &base_tree, base_source, axes, g, &idx)?
        };
        let def = scn
            .controller(&file.controller)
            .cloned()
            .ok_or_else(|| ctx.err(&["controller"], "controller missing at a grid point"))?;
        // The first initial condition, feasible or not (see the module docs).
        let x0 = scn.initial.first().copied().ok_or_else(|| {
            ctx.err(
                &["base"],
                format!(
                    "grid point {g} ({}): the base scenario has no initial condition",
                    describe_point(axes, &idx)
                ),
            )
        })?;
        let base_omega = match scn.disturbance {
            Signal::Sine { omega, .. } => Some(omega),
            _ => None,
        };
        if let Some(mc) = &file.monte_carlo {
            let at = At {
                g,
                point: describe_point(axes, &idx),
            };
            check_mc(ctx, mc, &scn, base_omega, &at)?;
        }
        points.push(Point {
            scn,
            def,
            x0,
            base_omega,
        });
    }
    Ok(points)
}

/// Whether a file that is not a valid sweep file reads as a scenario file.
fn looks_like_scenario(text: &str) -> bool {
    toml::from_str::<toml::Table>(text).is_ok_and(|t| {
        ["plant", "controllers", "initial"]
            .iter()
            .any(|k| t.contains_key(*k))
    })
}

/// The grid point a Monte Carlo rule is checked at.
struct At {
    g: u64,
    point: String,
}

impl At {
    fn say(&self, m: String) -> String {
        if self.point.is_empty() {
            m
        } else {
            format!("{m} (at grid point {}: {})", self.g, self.point)
        }
    }
}

fn check_draw(
    ctx: &Ctx<'_>,
    parts: &[&str],
    d: Draw,
    rule: impl Fn(f64) -> bool,
    what: &str,
) -> Result<(), ScenarioError> {
    let [lo, hi] = d.range();
    if !(lo.is_finite() && hi.is_finite()) {
        return Err(ctx.err(parts, "values must be finite"));
    }
    if lo > hi {
        return Err(ctx.err(parts, format!("range [{lo}, {hi}] has lo > hi")));
    }
    if !(hi - lo).is_finite() {
        // A draw is lo + (hi - lo) u: an infinite width makes every value non-finite.
        return Err(ctx.err(
            parts,
            format!(
                "range [{lo}, {hi}]: its width hi - lo overflows (a draw is lo + (hi - lo) u); \
                 use a range narrower than 1.7e308"
            ),
        ));
    }
    if !(rule(lo) && rule(hi)) {
        return Err(ctx.err(parts, format!("values must be {what}")));
    }
    Ok(())
}

/// `check_draw` of an optional value of `[monte_carlo.disturbance]`.
fn check_dist(
    ctx: &Ctx<'_>,
    key: &str,
    d: Option<Draw>,
    rule: impl Fn(f64) -> bool,
    what: &str,
) -> Result<(), ScenarioError> {
    match d {
        Some(d) => check_draw(ctx, &["monte_carlo", "disturbance", key], d, rule, what),
        None => Ok(()),
    }
}

fn check_mc(
    ctx: &Ctx<'_>,
    mc: &McSpec,
    scn: &Scenario,
    base_omega: Option<f64>,
    at: &At,
) -> Result<(), ScenarioError> {
    match mc.disturbance {
        Some(McDisturbance::Sine {
            amplitude,
            omega,
            phase,
        }) => {
            check_dist(ctx, "amplitude", amplitude, |v| v >= 0.0, ">= 0")?;
            if omega.is_none() && base_omega.is_none() {
                return Err(ctx.err(
                    &["monte_carlo", "disturbance"],
                    at.say("omega is required: the base disturbance is not a sine".into()),
                ));
            }
            check_dist(ctx, "omega", omega, |_| true, "finite")?;
            check_dist(ctx, "phase", phase, |_| true, "finite")?;
        }
        Some(McDisturbance::Random { bound, tau }) => {
            check_dist(ctx, "bound", bound, |v| v >= 0.0, ">= 0")?;
            let t_end = scn.sim.t_end;
            let rule = |v: f64| v >= 1e-6 * t_end && v > 0.0;
            // The default tau (0.05 s) obeys the rule too: checked as if written.
            let tau = Some(tau.unwrap_or(Draw::Fixed(DEFAULT_TAU)));
            let what = if t_end > 0.05e6 {
                "> 0 and at least 1e-6 t_end (the default tau is 0.05 s: set `tau`)"
            } else {
                "> 0 (and at least 1e-6 t_end)"
            };
            check_dist(ctx, "tau", tau, rule, what)?;
        }
        None => {}
    }
    if let Some(init) = mc.initial {
        if let Some(e1) = init.e1 {
            check_e1(ctx, e1, scn.ppf.rho0(), at)?;
        }
        if let Some(e2) = init.e2 {
            let parts = ["monte_carlo", "initial", "e2"];
            if scn.order() == Order::First {
                return Err(ctx.err(&parts, "a first-order plant has no e2"));
            }
            check_draw(ctx, &parts, e2, |_| true, "finite")?;
        }
    }
    if let Some(pl) = &mc.plant {
        check_plant_draws(ctx, pl, scn, at)?;
    }
    Ok(())
}

/// `[monte_carlo.plant.params]`: finite ranges of parameters the base's expression plant
/// has, with which the plant builds at both ends.
fn check_plant_draws(
    ctx: &Ctx<'_>,
    pl: &super::file::McPlant,
    scn: &Scenario,
    at: &At,
) -> Result<(), ScenarioError> {
    for (name, draw) in &pl.params {
        let parts = ["monte_carlo", "plant", "params", name.as_str()];
        check_draw(ctx, &parts, *draw, |_| true, "finite")?;
        for v in draw.range() {
            scn.plant_with(&[(name.clone(), v)])
                .map_err(|e| ctx.err(&parts, at.say(e)))?;
        }
    }
    Ok(())
}

/// e1(0): finite, and every value inside the envelope.
fn check_e1(ctx: &Ctx<'_>, e1: E1Draw, rho0: f64, at: &At) -> Result<(), ScenarioError> {
    let parts = ["monte_carlo", "initial", "e1"];
    match e1 {
        E1Draw::Envelope { envelope } => {
            if !(envelope > 0.0 && envelope < 1.0) {
                return Err(ctx.err(&parts, "envelope must satisfy 0 < f < 1"));
            }
        }
        E1Draw::Fixed(v) => check_draw(ctx, &parts, Draw::Fixed(v), |_| true, "finite")?,
        E1Draw::Uniform(r) => check_draw(ctx, &parts, Draw::Uniform(r), |_| true, "finite")?,
    }
    let [lo, hi] = match e1 {
        E1Draw::Fixed(v) => [v, v],
        E1Draw::Uniform(r) => r,
        E1Draw::Envelope { envelope } => [-envelope * rho0, envelope * rho0],
    };
    if lo.abs() >= rho0 || hi.abs() >= rho0 {
        return Err(ctx.err(
            &parts,
            at.say(format!(
                "e1(0) in [{lo}, {hi}] must lie inside the envelope |e1| < rho0 = {rho0}"
            )),
        ));
    }
    Ok(())
}

impl Sweep {
    /// The peak memory and disk space of running shard `shard` of this sweep with
    /// `threads` workers, before anything runs (see [`crate::budget`]).
    pub fn estimate(&self, shard: super::Shard, threads: usize) -> crate::budget::Estimate {
        use crate::budget::{POINT_MEMORY, TRACE_ROW_DISK, TRACE_ROW_MEMORY, csv_row_bytes};
        let m = &self.manifest;
        let mut e = crate::budget::Estimate::default();
        let runs = shard.runs_of(m.runs_total) as f64;
        let steps = self
            .points
            .iter()
            .map(|p| p.scn.sim.steps())
            .max()
            .unwrap_or(0) as u64;
        let points = m.grid_points as f64;
        e.memory(
            format!("{points} validated grid points"),
            points * POINT_MEMORY as f64,
        );
        let mc = m.monte_carlo.as_ref();
        if mc.and_then(|mc| mc.disturbance).is_none() {
            let knots: f64 = self
                .points
                .iter()
                .map(|p| crate::budget::random_knot_bytes(&p.scn.disturbance, steps).0)
                .sum();
            e.memory("the random disturbances' knots of the grid points", knots);
        }
        if let Some(McDisturbance::Random { tau, .. }) = mc.and_then(|mc| mc.disturbance) {
            let lo = tau.map_or(DEFAULT_TAU, |t| t.range()[0]);
            let t_end = self
                .points
                .iter()
                .map(|p| p.scn.sim.t_end)
                .fold(0.0, f64::max);
            let sig = Signal::Random(RandomSignal::new(0.0, lo, t_end, 0));
            let one = crate::budget::random_knot_bytes(&sig, steps).0;
            e.memory(
                format!("a drawn random disturbance per thread ({threads} threads)"),
                one * threads as f64,
            );
        }
        let rec = (std::mem::size_of::<super::Record>() + 8 * self.params_len()) as f64;
        if crate::budget::SWEEP_HOLDS_RECORDS {
            e.memory(format!("{runs} run records held"), runs * rec);
        }
        let cols = super::runs_csv::header(m).len();
        // runs.csv and the saved chunks it is assembled from (both on disk at the end).
        e.disk(
            format!("{runs} rows of runs.csv and of its saved chunks"),
            2.0 * runs * csv_row_bytes(cols),
        );
        let groups = 1.0 + m.axes.iter().map(|a| a.values.len() as f64).sum::<f64>();
        let per_group = (runs / groups.max(1.0))
            .min(super::EXACT_CAP as f64)
            .max(1.0);
        e.memory("the summary's groups", groups * 13.0 * 8.0 * per_group);
        let traced = m.traces.iter().filter(|&&i| i % shard.n == shard.k).count() as f64;
        let rows = steps as f64 + 1.0;
        if traced > 0.0 {
            e.memory("one trace", rows * TRACE_ROW_MEMORY as f64);
            e.disk(
                format!("{traced} traces of {rows} rows"),
                traced * rows * TRACE_ROW_DISK as f64,
            );
        }
        e
    }

    /// The most steps of a run (the longest t_end / dt of the grid points).
    pub fn steps(&self) -> usize {
        self.points
            .iter()
            .map(|p| p.scn.sim.steps())
            .max()
            .unwrap_or(0)
    }

    /// The number of plant parameters drawn per run.
    fn params_len(&self) -> usize {
        self.manifest
            .monte_carlo
            .as_ref()
            .and_then(|mc| mc.plant.as_ref())
            .map_or(0, |pl| pl.params.len())
    }
}
