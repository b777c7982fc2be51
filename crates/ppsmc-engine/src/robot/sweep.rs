//! Robot sweeps (`ppsmc sweep` on a sweep file whose base is a robot scenario): one
//! controller of the base over a grid of key values and/or Monte Carlo draws of the
//! initial joint state and of plant parameters, keeping each run's per-joint metrics.
//!
//! The file is the scalar sweep's where it fits (`name`, `description`, `base`,
//! `controller`, `[grid]` with lists, `linspace`, `logspace` on any numeric key path,
//! `[monte_carlo]` with `runs` and `seed`, run `i` = grid point `i / R`, draw
//! `r = i % R` seeded with `splitmix64(seed ^ splitmix64(r))`), with robot draws:
//! `initial = { q = [D1, ..., DN], qd = [...] }` (one draw per joint) and
//! `robot = { NAME = D }` (a key of `[robot]`, e.g. `payload`, or `"params.m2"` for an
//! expression robot; without `[model]` in the base the controller keeps the base's
//! written plant as its model). Grid values and draws are written into the base's
//! TOML tree before validation, so every scenario rule holds for every run.
//!
//! This is a focused sweep, not the scalar machinery: that one is built around the
//! scalar [`crate::sweep::Record`] (one e1, one u) in its chunks, shards, merge and
//! figures. Here the runs are computed in parallel (rayon) and collected in run order,
//! so the files are byte-identical for any thread count; they are written through
//! [`crate::output::ResultFolder`] (`runs.csv`, `summary.json`, `sweep.json`, the manifest). Not
//! here: chunks and `--resume`, `--shard` and `merge`, traces and the summary figure.

use super::build::{JointSetup, KeyErr, RobotScenario, RobotSetups};
use super::{RobotFile, error_at, is_robot_text};
use crate::error::{Error, Result};
use crate::montecarlo::{Draw, Draws, run_seed};
use crate::output::{json_text, sha256_hex};
use crate::scenario::{ScenarioError, locate_error, read_input_file, read_text};
use crate::sweep::grid::{Ctx, axis_values, grid_indices, set_path};
use crate::sweep::{Axis, MAX_GRID_POINTS, MAX_RUNS, MAX_THREADS};
use indexmap::IndexMap;
use ppsmc_sim::prelude::*;
use ppsmc_sim::robot::{RigidBody, RobotStop, simulate_robot_into};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Format tag of a robot sweep's `sweep.json`.
pub const ROBOT_FORMAT: &str = "ppsmc-robot-sweep-1";

/// A robot sweep file as written.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotSweepFile {
    /// Name (default: the file's stem).
    #[serde(default)]
    pub name: Option<String>,
    /// What the sweep asks.
    #[serde(default)]
    pub description: String,
    /// The base robot scenario: a path relative to the sweep file.
    pub base: String,
    /// The controller (key in the base's `[controllers]`).
    pub controller: String,
    /// Axes: key path -> list, `{ linspace = [lo, hi, n] }` or `{ logspace = [lo, hi, n] }`.
    #[serde(default)]
    pub grid: IndexMap<String, toml::Value>,
    /// Monte Carlo draws per grid point.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub monte_carlo: Option<RobotMc>,
}

/// `[monte_carlo]` of a robot sweep.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotMc {
    /// Runs per grid point (>= 1).
    pub runs: u64,
    /// Sweep seed (default 0).
    #[serde(default)]
    pub seed: u64,
    /// The initial joint state (default: the base's first initial condition).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial: Option<RobotMcInitial>,
    /// Plant parameters: key under `[robot]` -> draw, drawn in this order after the
    /// initial state.
    #[serde(default, skip_serializing_if = "IndexMap::is_empty")]
    pub robot: IndexMap<String, Draw>,
}

/// The drawn initial state: one draw per joint.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotMcInitial {
    /// q(0), rad: one number or `[lo, hi]` per joint.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub q: Option<Vec<Draw>>,
    /// q'(0), rad/s: one number or `[lo, hi]` per joint.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub qd: Option<Vec<Draw>>,
}

/// The resolved definition (`sweep.json`).
#[derive(Debug, Clone, Serialize)]
pub struct RobotManifest {
    /// [`ROBOT_FORMAT`].
    pub format: String,
    /// The sweep's name.
    pub name: String,
    /// What it asks.
    pub description: String,
    /// The base as written in the sweep file.
    pub base: String,
    /// The controller.
    pub controller: String,
    /// `robot.kind` of the base.
    pub robot: &'static str,
    /// The joints' names.
    pub joints: Vec<String>,
    /// The grid axes with their values.
    pub axes: Vec<Axis>,
    /// The Monte Carlo draws.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub monte_carlo: Option<RobotMc>,
    /// Grid points, runs per point, runs.
    pub grid_points: u64,
    /// Runs per grid point.
    pub runs_per_point: u64,
    /// All runs.
    pub runs_total: u64,
    /// SHA-256 of this definition (without the fingerprint) and the base's text.
    pub fingerprint: String,
}

/// A validated robot sweep.
pub struct RobotSweep {
    /// The resolved definition.
    pub manifest: RobotManifest,
    /// Where errors point.
    source: String,
    /// The base's tree at each grid point (one controller, one initial condition).
    points: Vec<toml::Table>,
}

/// Whether `path` is a sweep file whose `base` is a robot scenario (a file that cannot
/// be read or parsed is not: the scalar loader reports its errors).
pub fn is_robot_sweep(path: &Path) -> bool {
    let Ok(text) = read_input_file(path, &path.display().to_string()) else {
        return false;
    };
    let Some(base) = text
        .parse::<toml::Table>()
        .ok()
        .and_then(|t| t.get("base").and_then(|b| b.as_str()).map(str::to_string))
    else {
        return false;
    };
    let p = base_path(path.parent(), &base);
    read_text(&p).is_ok_and(|t| is_robot_text(&t))
}

fn base_path(dir: Option<&Path>, base: &str) -> String {
    dir.map_or_else(|| base.to_string(), |d| d.join(base).display().to_string())
}

/// Re-keys a scenario error at a key of the sweep file.
fn at(ctx: &Ctx<'_>, parts: &[&str], what: &str, e: &ScenarioError) -> ScenarioError {
    let key = e
        .key
        .as_deref()
        .map(|k| format!("key `{k}`: "))
        .unwrap_or_default();
    ctx.err(parts, format!("{what}: {key}{}", e.message))
}

impl RobotSweep {
    /// Reads and validates a robot sweep file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let source = path.display().to_string();
        let text = read_input_file(path, &source).map_err(|e| {
            error_at(
                &source,
                None,
                None,
                &format!("cannot read sweep file ({e})"),
            )
        })?;
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("sweep");
        Self::from_text(&text, &source, path.parent(), stem)
    }

    /// Parses and validates sweep text; `dir` resolves the relative `base`.
    pub fn from_text(
        text: &str,
        source: &str,
        dir: Option<&Path>,
        default_name: &str,
    ) -> Result<Self, ScenarioError> {
        let ctx = Ctx { text, source };
        let file: RobotSweepFile = toml::from_str(text).map_err(|e| {
            let (key, line) = locate_error(text, &e);
            error_at(source, key, line, e.message().trim())
        })?;
        let bp = base_path(dir, &file.base);
        let base_text = read_text(&bp).map_err(|e| at(&ctx, &["base"], "the base", &e))?;
        let base = RobotScenario::from_text(&base_text, &bp)?;
        let n = base.joint_names.len();
        let mut tree: toml::Table = toml::from_str(&base_text)
            .map_err(|e| ctx.err(&["base"], format!("the base: {}", e.message())))?;
        reduce(&ctx, &mut tree, &file, &base)?;
        let axes = file
            .grid
            .iter()
            .map(|(k, v)| {
                Ok(Axis {
                    key: k.clone(),
                    values: axis_values(&ctx, k, v)?,
                })
            })
            .collect::<Result<Vec<_>, ScenarioError>>()?;
        let grid_points = axes
            .iter()
            .try_fold(1_u64, |acc, a| acc.checked_mul(a.values.len() as u64))
            .filter(|g| *g <= MAX_GRID_POINTS)
            .ok_or_else(|| ctx.err(&["grid"], format!("at most {MAX_GRID_POINTS} grid points")))?;
        let mc = file.monte_carlo.clone();
        let runs_per_point = check_mc(&ctx, mc.as_ref(), n)?;
        let runs_total = grid_points
            .checked_mul(runs_per_point)
            .filter(|r| *r <= MAX_RUNS)
            .ok_or_else(|| ctx.err(&["monte_carlo", "runs"], format!("at most {MAX_RUNS} runs")))?;
        let mut points = Vec::new();
        for g in 0..grid_points {
            let mut t = tree.clone();
            for (a, i) in axes.iter().zip(grid_indices(&axes, g)) {
                let v = a.values.get(i).copied().unwrap_or(f64::NAN);
                set_path(&mut t, &a.key, v).map_err(|m| ctx.err(&["grid", &a.key], m))?;
            }
            pin_model(&mut t, mc.as_ref());
            check_point(&ctx, &t, mc.as_ref(), n, g)?;
            points.push(t);
        }
        let mut manifest = RobotManifest {
            format: ROBOT_FORMAT.into(),
            name: file
                .name
                .clone()
                .unwrap_or_else(|| default_name.to_string()),
            description: file.description.clone(),
            base: file.base.clone(),
            controller: file.controller.clone(),
            robot: base.kind,
            joints: base.joint_names.clone(),
            axes,
            monte_carlo: mc,
            grid_points,
            runs_per_point,
            runs_total,
            fingerprint: String::new(),
        };
        let body = json_text(&manifest).map_err(|e| ctx.err(&["name"], e.to_string()))?;
        manifest.fingerprint = sha256_hex(format!("{body}\n{base_text}").as_bytes());
        Ok(Self {
            manifest,
            source: source.to_string(),
            points,
        })
    }
}

/// Keeps only the sweep's controller and the base's first initial condition (with
/// q'(0) written out, so that it can be drawn).
fn reduce(
    ctx: &Ctx<'_>,
    tree: &mut toml::Table,
    file: &RobotSweepFile,
    base: &RobotScenario,
) -> Result<(), ScenarioError> {
    let ctl = tree
        .get("controllers")
        .and_then(|c| c.get(&file.controller))
        .cloned()
        .ok_or_else(|| {
            let keys: Vec<&str> = base.file.controllers.keys().map(String::as_str).collect();
            ctx.err(
                &["controller"],
                format!(
                    "the base scenario has no controller `{}`; it has: {}",
                    file.controller,
                    keys.join(", ")
                ),
            )
        })?;
    let mut one = toml::Table::new();
    one.insert(file.controller.clone(), ctl);
    tree.insert("controllers".into(), toml::Value::Table(one));
    if let Some(toml::Value::Array(a)) = tree.get_mut("initial") {
        a.truncate(1);
        if let Some(toml::Value::Table(ic)) = a.first_mut()
            && !ic.contains_key("qd")
        {
            let zeros = vec![toml::Value::Float(0.0); base.joint_names.len()];
            ic.insert("qd".into(), toml::Value::Array(zeros));
        }
    }
    Ok(())
}

/// Pins the controller's model to the written plant of grid point tree `t` (after the
/// grid values: a grid axis on `robot.NAME` changes both) when plant parameters are
/// drawn and the base has no `[model]`.
fn pin_model(t: &mut toml::Table, mc: Option<&RobotMc>) {
    let draws_plant = mc.is_some_and(|m| !m.robot.is_empty());
    if draws_plant
        && !t.contains_key("model")
        && let Some(r) = t.get("robot").cloned()
    {
        t.insert("model".into(), r);
    }
}

/// Checks `[monte_carlo]` and returns the runs per grid point.
fn check_mc(ctx: &Ctx<'_>, mc: Option<&RobotMc>, n: usize) -> Result<u64, ScenarioError> {
    let Some(mc) = mc else { return Ok(1) };
    if mc.runs == 0 {
        return Err(ctx.err(&["monte_carlo", "runs"], "runs must be >= 1, got 0"));
    }
    let ok = |d: &Draw| {
        let [lo, hi] = d.range();
        lo.is_finite() && hi.is_finite() && lo <= hi
    };
    let init = mc.initial.as_ref();
    for (name, v) in [
        ("q", init.and_then(|i| i.q.as_ref())),
        ("qd", init.and_then(|i| i.qd.as_ref())),
    ] {
        let Some(v) = v else { continue };
        let parts = ["monte_carlo", "initial", name];
        if v.len() != n {
            return Err(ctx.err(
                &parts,
                format!("needs one draw per joint ({n}), got {}", v.len()),
            ));
        }
        if let Some(j) = v.iter().position(|d| !ok(d)) {
            return Err(ctx.err(
                &parts,
                format!(
                    "joint {}: a draw is a finite number or [lo, hi] with lo <= hi",
                    j + 1
                ),
            ));
        }
    }
    for (k, d) in &mc.robot {
        if !ok(d) {
            return Err(ctx.err(
                &["monte_carlo", "robot", k],
                "a draw is a finite number or [lo, hi] with lo <= hi",
            ));
        }
    }
    Ok(mc.runs)
}

/// The values of run draws fixed at one end of their ranges (`hi`: the upper one).
fn ends(hi: bool) -> impl FnMut(Draw) -> f64 {
    move |d| d.range()[usize::from(hi)]
}

/// Writes the run's draws (from `next`) into `t`; returns the plant parameter values.
fn apply_draws(
    t: &mut toml::Table,
    mc: &RobotMc,
    mut next: impl FnMut(Draw) -> f64,
) -> Result<Vec<f64>, String> {
    if let Some(init) = &mc.initial {
        for (name, v) in [("q", &init.q), ("qd", &init.qd)] {
            for (j, d) in v.iter().flatten().enumerate() {
                set_path(t, &format!("initial.0.{name}.{j}"), next(*d))?;
            }
        }
    }
    let mut params = Vec::with_capacity(mc.robot.len());
    for (k, d) in &mc.robot {
        let v = next(*d);
        set_path(t, &format!("robot.{k}"), v)?;
        params.push(v);
    }
    Ok(params)
}

/// The scenario of a tree, keyed errors.
fn scenario(t: &toml::Table) -> Result<RobotScenario, KeyErr> {
    let file = RobotFile::deserialize(toml::Value::Table(t.clone()))
        .map_err(|e| (String::new(), e.message().trim().to_string()))?;
    RobotScenario::validate(file)
}

/// Validates grid point `g` with every draw at its lower and at its upper end (an
/// initial state outside the envelope is a run's result, not an error).
fn check_point(
    ctx: &Ctx<'_>,
    t: &toml::Table,
    mc: Option<&RobotMc>,
    n: usize,
    g: u64,
) -> Result<(), ScenarioError> {
    let what = format!("grid point {g}");
    let fail = |parts: &[&str], (k, m): KeyErr| {
        let key = if k.is_empty() {
            String::new()
        } else {
            format!("key `{k}`: ")
        };
        ctx.err(parts, format!("{what}: {key}{m}"))
    };
    let mut trees = vec![t.clone()];
    if let Some(mc) = mc {
        for hi in [false, true] {
            let mut e = t.clone();
            apply_draws(&mut e, mc, ends(hi)).map_err(|m| ctx.err(&["monte_carlo"], m))?;
            trees.push(e);
        }
    }
    for (i, tr) in trees.iter().enumerate() {
        let parts: &[&str] = if i == 0 { &["grid"] } else { &["monte_carlo"] };
        match scenario(tr) {
            Ok(s) if s.joint_names.len() != n => {
                return Err(fail(
                    parts,
                    (
                        "robot.joints".into(),
                        "the grid changes the number of joints".into(),
                    ),
                ));
            }
            Ok(_) => {}
            Err((k, _)) if i > 0 && k.starts_with("initial") => {}
            Err(e) => return Err(fail(parts, e)),
        }
    }
    Ok(())
}

/// How a run ended.
#[derive(Debug, Clone)]
pub enum RobotOutcome {
    /// Its initial state is outside the envelope of joint `joint` (0-based): not run.
    Infeasible {
        /// The joint.
        joint: Option<usize>,
    },
    /// It ran.
    Ran {
        /// Why it ended.
        stop: RobotStop,
        /// Each joint's metrics.
        joints: Vec<Metrics>,
    },
}

/// One run of a robot sweep.
#[derive(Debug, Clone)]
pub struct RobotRecord {
    /// Run index.
    pub index: u64,
    /// Grid point.
    pub grid_point: u64,
    /// Monte Carlo draw.
    pub mc_run: u64,
    /// The draw's generator seed (none without `[monte_carlo]`).
    pub seed: Option<u64>,
    /// The drawn plant parameters, in the order of `[monte_carlo.robot]`.
    pub params: Vec<f64>,
    /// q(0).
    pub q0: Vec<f64>,
    /// q'(0).
    pub qd0: Vec<f64>,
    /// The outcome.
    pub outcome: RobotOutcome,
}

impl RobotRecord {
    /// The joint with the largest J_peak (the first of equals), when the run ran.
    pub fn worst_joint(&self) -> Option<usize> {
        match &self.outcome {
            RobotOutcome::Ran { joints, .. } => Some(super::run::worst_of(joints)),
            RobotOutcome::Infeasible { .. } => None,
        }
    }
}

fn metrics_of<B: RigidBody<f64, N>, const N: usize>(
    s: &JointSetup<B, N>,
    sim: &SimConfig,
) -> Option<(RobotStop, Vec<Metrics>)> {
    let c = s.controllers.first()?;
    let x0 = *s.initial.first()?;
    let mut rec: [MetricsAcc; N] = core::array::from_fn(|i| MetricsAcc::new(c.eps[i]));
    let stop = simulate_robot_into(
        &s.plant,
        &c.ctl,
        &s.disturbance,
        &s.reference,
        x0,
        sim,
        &mut rec,
    );
    Some((stop, rec.into_iter().map(MetricsAcc::finish).collect()))
}

/// The numbers of array `key` of `initial.0` in `t`.
fn numbers(t: &toml::Table, key: &str) -> Vec<f64> {
    let arr = t
        .get("initial")
        .and_then(|i| i.get(0))
        .and_then(|i| i.get(key))
        .and_then(toml::Value::as_array);
    arr.map(|a| {
        a.iter()
            .map(|v| {
                v.as_float()
                    .or_else(|| v.as_integer().map(|i| i as f64))
                    .unwrap_or(f64::NAN)
            })
            .collect()
    })
    .unwrap_or_default()
}

impl RobotSweep {
    /// Run `i`: its grid point's tree with its draws, validated and simulated.
    pub fn run_one(&self, i: u64) -> Result<RobotRecord> {
        let r_per = self.manifest.runs_per_point.max(1);
        let (g, r) = (i / r_per, i % r_per);
        let mut t = self
            .points
            .get(usize::try_from(g).unwrap_or(usize::MAX))
            .cloned()
            .ok_or_else(|| {
                Error::from(error_at(&self.source, None, None, &format!("no run {i}")))
            })?;
        let fail = |k: Option<String>, m: &str| {
            Error::from(error_at(&self.source, k, None, &format!("run {i}: {m}")))
        };
        let (seed, params) = match &self.manifest.monte_carlo {
            Some(mc) => {
                let mut d = Draws::from_seed(run_seed(mc.seed, r));
                let params = apply_draws(&mut t, mc, |x| d.draw(x)).map_err(|m| fail(None, &m))?;
                (Some(d.seed()), params)
            }
            None => (None, Vec::new()),
        };
        let (q0, qd0) = (numbers(&t, "q"), numbers(&t, "qd"));
        let outcome = match scenario(&t) {
            Ok(scn) => {
                let ran = match &scn.setups {
                    RobotSetups::Arm(s) => metrics_of(s, &scn.sim),
                    RobotSetups::Quad(s) => metrics_of(s, &scn.sim),
                    RobotSetups::Expr1(s) => metrics_of(s, &scn.sim),
                    RobotSetups::Expr2(s) => metrics_of(s, &scn.sim),
                    RobotSetups::Expr3(s) => metrics_of(s, &scn.sim),
                };
                let (stop, joints) =
                    ran.ok_or_else(|| fail(None, "no controller or initial condition"))?;
                RobotOutcome::Ran { stop, joints }
            }
            Err((k, m)) if k.starts_with("initial") => {
                // "joint K: |q(0) - q_d(0)| = ... must be < rho0 ..."
                let joint = m
                    .strip_prefix("joint ")
                    .and_then(|s| s.split(':').next())
                    .and_then(|s| s.parse::<usize>().ok())
                    .and_then(|j| j.checked_sub(1));
                RobotOutcome::Infeasible { joint }
            }
            Err((k, m)) => return Err(fail(Some(k), &m)),
        };
        Ok(RobotRecord {
            index: i,
            grid_point: g,
            mc_run: r,
            seed,
            params,
            q0,
            qd0,
            outcome,
        })
    }

    /// Every run, in run order, on `threads` worker threads (default: one per core).
    pub fn run_all(&self, threads: Option<usize>) -> Result<Vec<RobotRecord>> {
        let go = || {
            (0..self.manifest.runs_total)
                .into_par_iter()
                .map(|i| self.run_one(i))
                .collect::<Result<Vec<_>>>()
        };
        match threads {
            None => go(),
            Some(n) => {
                if n == 0 || n > MAX_THREADS {
                    return Err(error_at(
                        "--threads",
                        None,
                        None,
                        &format!("--threads must be 1 to {MAX_THREADS}, got {n}"),
                    )
                    .into());
                }
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build()
                    .map_err(|e| Error::from(error_at("--threads", None, None, &e.to_string())))?;
                pool.install(go)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sweep(body: &str) -> Result<RobotSweep, ScenarioError> {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/robots");
        let text = format!("base = \"two-link-regulation.toml\"\ncontroller = \"barrier\"\n{body}");
        RobotSweep::from_text(&text, "s.toml", Some(&dir), "s")
    }

    fn refused(body: &str) -> ScenarioError {
        match sweep(body) {
            Ok(_) => panic!("accepted: {body}"),
            Err(e) => e,
        }
    }

    /// With plant draws and no [model], the model is the grid point's written plant:
    /// a grid axis on robot.m2 moves both, the drawn payload only the plant.
    #[test]
    fn the_model_is_pinned_after_the_grid_and_before_the_draws() {
        let s = sweep(
            "[grid]\n\"robot.m2\" = [1.0, 1.5]\n[monte_carlo]\nruns = 2\nrobot = { payload = [0.1, 0.2] }\n",
        )
        .unwrap();
        assert_eq!(s.manifest.runs_total, 4);
        let m2 = |t: &toml::Table, table: &str| t[table]["m2"].as_float();
        assert_eq!(m2(&s.points[1], "model"), Some(1.5));
        assert_eq!(m2(&s.points[1], "robot"), Some(1.5));
        assert!(s.points[1]["model"].get("payload").is_none());
        let r = s.run_one(3).unwrap();
        assert_eq!((r.grid_point, r.mc_run), (1, 1));
        assert!((0.1..=0.2).contains(&r.params[0]), "{:?}", r.params);
        // Without plant draws the base's plant is the model (nothing pinned).
        let s = sweep("[grid]\n\"robot.m2\" = [1.0, 1.5]\n").unwrap();
        assert!(s.points[1].get("model").is_none());
    }

    #[test]
    fn a_draw_of_the_wrong_length_or_range_is_named() {
        let e = refused("[monte_carlo]\nruns = 2\ninitial = { qd = [0.0, 0.1, 0.2] }\n");
        assert_eq!(e.key.as_deref(), Some("monte_carlo.initial.qd"));
        assert!(e.message.contains("one draw per joint (2), got 3"), "{e}");
        let e = refused("[monte_carlo]\nruns = 2\nrobot = { payload = [0.3, 0.1] }\n");
        assert!(e.message.contains("lo <= hi"), "{e}");
    }
}
