//! Scenario files: one experiment (plant, disturbance, PPF, horizon, controllers) as
//! TOML, parsed with `deny_unknown_fields`, validated into a [`Scenario`] whose
//! invariants hold. Errors name the key path and the line.

use indexmap::IndexMap;
use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

mod build;
pub mod deploy;
pub mod expr;
mod locate;
pub mod uncertainty;

pub use build::{BuiltPlant, ControllerDef, RunResult, Scenario};
pub(crate) use build::{cfg_err, signal};
pub use deploy::{ControlSpec, DeploySetup, EstimatorSpec, ReferenceSpec, SensorSpec};
pub use locate::{line_of, line_of_parts, locate_error, path_at};

/// The scenarios that ship with the tool (the same files as `scenarios/`).
pub const BUILTIN: &[(&str, &str)] = &[
    (
        "paper-first-order",
        include_str!("../../../../scenarios/paper-first-order.toml"),
    ),
    (
        "paper-second-order",
        include_str!("../../../../scenarios/paper-second-order.toml"),
    ),
    (
        "paper-second-order-certified",
        include_str!("../../../../scenarios/paper-second-order-certified.toml"),
    ),
];

/// A scenario file as written by the user.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Scenario name (names the default output folder `results/<name>`).
    pub name: String,
    /// What the scenario is.
    #[serde(default)]
    pub description: String,
    /// Keep initial conditions outside the envelope (reported, not simulated) instead
    /// of rejecting the file; the paper's first-order scenario needs it.
    #[serde(default)]
    pub allow_infeasible_initial: bool,
    /// The plant.
    pub plant: PlantSpec,
    /// Initial conditions, one run each: `[[x0]]` (first order) or `[[e1, e2]]`; finite,
    /// at least one, |e1(0)| < rho0 unless `allow_infeasible_initial`.
    pub initial: Vec<Vec<f64>>,
    /// The disturbance.
    pub disturbance: SignalSpec,
    /// The performance function (`eq:rho`).
    pub ppf: ExpPpfConfig<f64>,
    /// Horizon and method.
    #[serde(default)]
    pub sim: SimConfig,
    /// The controllers (at least one), compared on the same plant and disturbance; the
    /// key names the controller in outputs (`[controllers.NAME]`).
    pub controllers: IndexMap<String, ControllerSpec>,
    /// Names and units of the variables for the figures' axes (`[labels]`), e.g.
    /// `labels = { e1 = "theta [rad]", e2 = "omega [rad/s]", u = "torque [N m]" }`;
    /// every key is optional.
    #[serde(default, skip_serializing_if = "Labels::is_empty")]
    pub labels: Labels,
    // The deployed loop (docs/deployment.md); every key optional, the defaults are the
    // ideal loop.
    /// The controller's nominal model f_hat, g_hat, in the forms of `[plant]` (default:
    /// the plant itself, so the law cancels the model exactly). With `[reference]`,
    /// plant and model expressions are in the physical state: `e1` stands for y, `e2`
    /// for y'.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<PlantSpec>,
    /// The controller's sample period and delay (default: every `sim.dt`, no delay).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub control: Option<deploy::ControlSpec>,
    /// Measurement noise, quantization and bias per channel (default: exact).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor: Option<deploy::SensorSpec>,
    /// e2 estimated from the sampled e1 (default: measured).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimator: Option<deploy::EstimatorSpec>,
    /// Actuator rate limit and first-order lag after the law's saturation (default:
    /// none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub actuator: Option<ActuatorConfig>,
    /// The reference r(t) that y tracks (default r = 0: regulation). `initial` then
    /// gives the errors e(0) = (y(0) - r(0), y'(0) - r'(0)).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<deploy::ReferenceSpec>,
    /// Ranges of plant parameters and of the controller period the design must hold
    /// over (default: none, the plant as written): the analysis's d_eff and period
    /// condition, `tune`'s robustness check and `falsify` cover them
    /// (docs/deployment.md).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uncertainty: Option<uncertainty::UncertaintySpec>,
}

/// Names and units of a scenario's variables, used as axis labels of its figures. Every
/// key is optional; a missing one gets a neutral default (the variable's name, no unit).
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq, Eq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Labels {
    /// The first state e1 (x of a first-order plant) with its unit, e.g.
    /// `"theta [rad]"`; default `"e1"` (`"x"` for a first-order plant).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub e1: Option<String>,
    /// The second state e2 = e1' with its unit, e.g. `"omega [rad/s]"`; default `"e2"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub e2: Option<String>,
    /// The control input u with its unit, e.g. `"torque [N m]"`; default `"u"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub u: Option<String>,
    /// The time axis, e.g. `"t [s]"`; default `"t [s]"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<String>,
}

impl Labels {
    /// No key set.
    pub fn is_empty(&self) -> bool {
        self == &Self::default()
    }

    /// The label of e1, or `default` when not set.
    pub fn e1_or<'a>(&'a self, default: &'a str) -> &'a str {
        self.e1.as_deref().unwrap_or(default)
    }

    /// The label of e2 (default `"e2"`).
    pub fn e2(&self) -> &str {
        self.e2.as_deref().unwrap_or("e2")
    }

    /// The label of u (default `"u"`).
    pub fn u(&self) -> &str {
        self.u.as_deref().unwrap_or("u")
    }

    /// The label of the time axis (default `"t [s]"`).
    pub fn time(&self) -> &str {
        self.time.as_deref().unwrap_or("t [s]")
    }
}

/// The plant.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PlantSpec {
    /// The paper's first-order plant x' = u + d.
    Integrator,
    /// The paper's oscillator e2' = -2 zeta wn e2 - wn^2 e1 + u + d.
    Oscillator {
        /// Natural frequency wn > 0, rad/s.
        wn: f64,
        /// Damping ratio zeta >= 0 (dimensionless).
        zeta: f64,
    },
    /// x' = f(x, t) + g(x, t) u + d with f, g expressions in `x` and `t`.
    FirstOrder {
        /// f(x, t): an expression (`+ - * / ^`, `sin cos tan exp ln sqrt abs ...`)
        /// in `x`, `t` and the names in `params`.
        f: String,
        /// g(x, t) (default "1").
        #[serde(default = "one")]
        g: String,
        /// Named constants usable in f and g.
        #[serde(default)]
        params: IndexMap<String, f64>,
        /// Tolerance on the input gain: a run stops (`input_gain_too_small`) at the
        /// first step where |g| < g_min (default 1e-6).
        #[serde(default = "default_g_min")]
        g_min: f64,
    },
    /// e1' = e2, e2' = f(e1, e2, t) + g(e1, e2, t) u + d, expressions in `e1`, `e2`, `t`.
    SecondOrder {
        /// f(e1, e2, t): an expression (`+ - * / ^`, `sin cos tan exp ln sqrt abs ...`)
        /// in `e1`, `e2`, `t` and the names in `params`.
        f: String,
        /// g(e1, e2, t) (default "1").
        #[serde(default = "one")]
        g: String,
        /// Named constants usable in f and g.
        #[serde(default)]
        params: IndexMap<String, f64>,
        /// Tolerance on the input gain: a run stops (`input_gain_too_small`) at the
        /// first step where |g| < g_min (default 1e-6).
        #[serde(default = "default_g_min")]
        g_min: f64,
    },
}

fn one() -> String {
    "1".into()
}

fn default_g_min() -> f64 {
    1e-6
}

/// |g| tolerance of the built-in plants (whose g is 1): the core's default.
const BUILTIN_G_MIN: f64 = 1e-9;

impl PlantSpec {
    /// The |g| tolerance below which a run stops (`plant.g_min`; 1e-9 for the built-in
    /// plants, whose g is 1).
    pub fn g_min(&self) -> f64 {
        match self {
            PlantSpec::FirstOrder { g_min, .. } | PlantSpec::SecondOrder { g_min, .. } => *g_min,
            PlantSpec::Integrator | PlantSpec::Oscillator { .. } => BUILTIN_G_MIN,
        }
    }
}

/// A disturbance signal.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SignalSpec {
    /// amplitude sin(omega t + phase).
    Sine {
        /// Amplitude (the unit of d: that of x' or e2'); its absolute value is d_max.
        amplitude: f64,
        /// Angular frequency, rad/s.
        omega: f64,
        /// Phase, rad (default 0).
        #[serde(default)]
        phase: f64,
    },
    /// A constant.
    Constant {
        /// The value (unit of d); |value| is d_max.
        value: f64,
    },
    /// `before` until t0, then `after`.
    Step {
        /// Switching time, s.
        t0: f64,
        /// Value before t0 (default 0).
        #[serde(default)]
        before: f64,
        /// Value from t0.
        after: f64,
    },
    /// Seeded random, bounded by `bound`, knots every `tau` s.
    Random {
        /// |d| <= bound (>= 0, unit of d).
        bound: f64,
        /// Knot spacing tau > 0, s (default 0.05); values are joined linearly.
        #[serde(default = "default_tau")]
        tau: f64,
        /// Seed of the ChaCha8 generator (default 0): the same seed gives the same signal
        /// on every machine.
        #[serde(default)]
        seed: u64,
    },
    /// Sum of parts.
    Sum {
        /// The parts, each a disturbance table; d_max is the sum of their bounds.
        parts: Vec<SignalSpec>,
    },
    /// Piecewise constant (bang-bang when every level is +-d_max): `levels[0]` before
    /// `times[0]`, `levels[i]` from `times[i-1]`; d_max is max |level|. Written by
    /// `ppsmc falsify` for the worst case it finds.
    PiecewiseConstant {
        /// Switching times, s, increasing (one fewer than the levels).
        times: Vec<f64>,
        /// The levels (unit of d).
        levels: Vec<f64>,
    },
    /// No disturbance.
    None,
}

fn default_tau() -> f64 {
    0.05
}
/// One controller.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// The law (see "Which law needs which plant").
    pub law: LawKind,
    /// Label for tables and legends (default: the controller's key).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    /// Surface slope c > 0, 1/s: required by the second-order laws, refused by
    /// `first_order_ppf`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c: Option<f64>,
    /// The hybrid gain.
    pub gain: GainSpec,
    /// Sign function (default hard).
    #[serde(default)]
    pub sign: SignFn<f64>,
    /// Actuator limit |u| <= u_max, > 0, unit of u (default none: unsaturated).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub u_max: Option<f64>,
}

/// The hybrid gain (`eq: Ghyb`).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GainSpec {
    /// k0: a number, or `{ guideline = m }` for k0 = m dbar (first order:
    /// dbar_xi(xi0), `eq:k0_outer_guideline`; second order: d_max).
    pub k0: K0Spec,
    /// Saturating outer gain k1 >= 0.
    pub k1: f64,
    /// Power 0 < gamma < 1 (outer law and mixed-power inner law).
    pub gamma: f64,
    /// Outer-law knee eps0 > 0 (unit of s).
    pub eps0: f64,
    /// Tube half-width 0 < eps <= eps0 (unit of s) between the inner and outer laws.
    pub eps: f64,
    /// The inner law.
    pub inner: InnerLaw<f64>,
}

/// k0 as a number or from the guideline.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(untagged, expecting = "a number, or { guideline = m } for k0 = m dbar")]
pub enum K0Spec {
    /// A number.
    Value(f64),
    /// k0 = guideline * dbar.
    Guideline {
        /// The factor m > 1 in k0 = m dbar.
        guideline: f64,
    },
}

/// A scenario error: the key path, the line where known, and what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{source_name}{}: {}{message}", line.map(|l| format!(":{l}")).unwrap_or_default(), key.as_ref().map(|k| format!("key `{k}`: ")).unwrap_or_default())]
pub struct ScenarioError {
    /// File name or scenario name.
    pub source_name: String,
    /// The key path, e.g. `controllers.ppf.gain.gamma`.
    pub key: Option<String>,
    /// 1-based line.
    pub line: Option<usize>,
    /// What is wrong.
    pub message: String,
}

impl ScenarioFile {
    /// Parses TOML text; `source_name` is used in errors.
    pub fn parse(text: &str, source_name: &str) -> Result<Self, ScenarioError> {
        toml::from_str(text).map_err(|e| {
            let (key, line) = locate_error(text, &e);
            ScenarioError {
                source_name: source_name.into(),
                key,
                line,
                message: e.message().trim().to_string(),
            }
        })
    }
}

/// The text of a built-in scenario (by name) or of a scenario file (by path).
///
/// A built-in name is the copy compiled into this build; when the current folder holds
/// an edited `scenarios/NAME.toml`, [`builtin_shadow`] says so (the commands warn).
pub fn read_text(name_or_path: &str) -> Result<String, ScenarioError> {
    if let Some(text) = builtin(name_or_path) {
        return Ok(text.to_string());
    }
    read_input_file(Path::new(name_or_path), name_or_path).map_err(|e| ScenarioError {
        source_name: name_or_path.into(),
        key: None,
        line: None,
        message: format!(
            "cannot read scenario file ({e}); {}built-in scenarios are: {}",
            did_you_mean(name_or_path, BUILTIN.iter().map(|(n, _)| *n))
                .map(|n| format!("did you mean `{n}`? "))
                .unwrap_or_default(),
            BUILTIN
                .iter()
                .map(|(n, _)| *n)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    })
}

/// The largest scenario or sweep file read, in bytes (1 MiB: a few hundred lines are
/// typical; this keeps `ppsmc run /dev/zero`-like mistakes from exhausting memory).
pub const MAX_INPUT_BYTES: u64 = 1 << 20;

/// Reads an input file as text: only regular files (a FIFO or a device is refused
/// before it is opened, so nothing blocks), at most [`MAX_INPUT_BYTES`].
pub fn read_input_file(path: &Path, shown: &str) -> std::io::Result<String> {
    use std::io::{Error, ErrorKind, Read as _};
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(Error::new(
            ErrorKind::InvalidInput,
            format!("`{shown}` is not a regular file"),
        ));
    }
    let too_big = || {
        Error::new(
            ErrorKind::InvalidInput,
            format!("`{shown}` is larger than {MAX_INPUT_BYTES} bytes"),
        )
    };
    if meta.len() > MAX_INPUT_BYTES {
        return Err(too_big());
    }
    let mut text = String::new();
    std::fs::File::open(path)?
        .take(MAX_INPUT_BYTES + 1)
        .read_to_string(&mut text)?;
    if text.len() as u64 > MAX_INPUT_BYTES {
        return Err(too_big());
    }
    Ok(text)
}

/// The compiled-in text of built-in scenario `name`.
pub fn builtin(name: &str) -> Option<&'static str> {
    BUILTIN.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// When `name` is a built-in scenario and the current folder has a
/// `scenarios/NAME.toml` whose text differs from the compiled-in copy (the shipped file
/// was edited after this build), that file's path: a built-in name never reads it, so
/// the caller should say so.
pub fn builtin_shadow(name: &str) -> Option<std::path::PathBuf> {
    builtin_shadow_in(Path::new(""), name)
}

/// [`builtin_shadow`] for the folder `dir` instead of the current one.
pub fn builtin_shadow_in(dir: &Path, name: &str) -> Option<std::path::PathBuf> {
    let text = builtin(name)?;
    let path = dir.join("scenarios").join(format!("{name}.toml"));
    let on_disk = std::fs::read_to_string(&path).ok()?;
    (on_disk != text).then_some(path)
}

/// The candidate closest to `word` (Jaro-Winkler similarity above 0.8), for "did you
/// mean" hints on misspelled names.
pub fn did_you_mean<'a>(
    word: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<&'a str> {
    let stem = Path::new(word)
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or(word);
    candidates
        .into_iter()
        .map(|c| (strsim::jaro_winkler(stem, c), c))
        .filter(|(score, _)| *score > 0.8)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, c)| c)
}

/// Loads a scenario by built-in name or file path and validates it.
pub fn load(name_or_path: &str) -> Result<Scenario, ScenarioError> {
    Scenario::from_text(&read_text(name_or_path)?, name_or_path)
}

/// [`load`], also returning the file as parsed (for tools that write a scenario file
/// derived from it, such as `tune`).
pub fn load_with_file(name_or_path: &str) -> Result<(ScenarioFile, Scenario), ScenarioError> {
    let text = read_text(name_or_path)?;
    let file = ScenarioFile::parse(&text, name_or_path)?;
    let scn = Scenario::from_file(file.clone(), Some(&text), name_or_path)?;
    Ok((file, scn))
}

/// The JSON Schema (draft 2020-12) of a scenario file, generated from the types that
/// parse it (their doc comments are the descriptions): for editors, and the source of
/// `docs/scenario-reference.md`.
pub fn json_schema() -> serde_json::Value {
    schemars::schema_for!(ScenarioFile).to_value()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> &'static str {
        BUILTIN
            .iter()
            .find(|(n, _)| *n == "paper-second-order")
            .map(|(_, t)| *t)
            .unwrap_or_default()
    }

    #[test]
    fn labels_are_optional_carried_and_checked() {
        let plain = Scenario::from_text(paper(), "paper").unwrap();
        assert!(plain.labels.is_empty());
        assert_eq!(
            (
                plain.labels.e1_or("e1"),
                plain.labels.u(),
                plain.labels.time()
            ),
            ("e1", "u", "t [s]")
        );
        let text = format!(
            "labels = {{ e1 = \"theta [rad]\", u = \"torque [N m]\" }}\n{}",
            paper()
        );
        let s = Scenario::from_text(&text, "labelled").unwrap();
        assert_eq!(s.labels.e1_or("e1"), "theta [rad]");
        assert_eq!((s.labels.e2(), s.labels.u()), ("e2", "torque [N m]"));
        let bad = format!("labels = {{ x = \"theta\" }}\n{}", paper());
        assert!(Scenario::from_text(&bad, "bad").is_err());
        // An empty table is not written back, so files without labels keep their text.
        let file = ScenarioFile::parse(paper(), "paper").unwrap();
        assert!(!toml::to_string(&file).unwrap().contains("labels"));
    }
}
