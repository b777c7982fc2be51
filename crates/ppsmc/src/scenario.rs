//! Scenario files: one experiment (plant, disturbance, PPF, horizon, controllers) as
//! TOML, parsed with `deny_unknown_fields`, validated into a [`Scenario`] whose
//! invariants hold. Errors name the key path and the line.

use indexmap::IndexMap;
use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The scenarios that ship with the tool (the same files as `scenarios/`).
pub const BUILTIN: &[(&str, &str)] = &[
    (
        "paper-first-order",
        include_str!("../../../scenarios/paper-first-order.toml"),
    ),
    (
        "paper-second-order",
        include_str!("../../../scenarios/paper-second-order.toml"),
    ),
    (
        "paper-second-order-certified",
        include_str!("../../../scenarios/paper-second-order-certified.toml"),
    ),
];

/// A scenario file as written by the user.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Scenario name.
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
    /// Initial conditions, one run each: `[[x0]]` (first order) or `[[e1, e2]]`.
    pub initial: Vec<Vec<f64>>,
    /// The disturbance.
    pub disturbance: SignalSpec,
    /// The performance function (`eq:rho`).
    pub ppf: PpfSpec,
    /// Horizon and method.
    #[serde(default)]
    pub sim: SimSpec,
    /// The controllers, compared on the same plant and disturbance.
    pub controllers: IndexMap<String, ControllerSpec>,
}

/// The plant.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PlantSpec {
    /// The paper's first-order plant x' = u + d.
    Integrator,
    /// The paper's oscillator e2' = -2 zeta wn e2 - wn^2 e1 + u + d.
    Oscillator {
        /// Natural frequency, rad/s.
        wn: f64,
        /// Damping ratio.
        zeta: f64,
    },
    /// x' = f(x, t) + g(x, t) u + d with f, g expressions in `x` and `t`.
    FirstOrder {
        /// f(x, t).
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
        /// f(e1, e2, t).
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
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SignalSpec {
    /// amplitude sin(omega t + phase).
    Sine {
        /// Amplitude.
        amplitude: f64,
        /// rad/s.
        omega: f64,
        /// rad (default 0).
        #[serde(default)]
        phase: f64,
    },
    /// A constant.
    Constant {
        /// The value.
        value: f64,
    },
    /// `before` until t0, then `after`.
    Step {
        /// s.
        t0: f64,
        /// Value before t0 (default 0).
        #[serde(default)]
        before: f64,
        /// Value from t0.
        after: f64,
    },
    /// Seeded random, bounded by `bound`, knots every `tau` s.
    Random {
        /// |d| <= bound.
        bound: f64,
        /// Knot spacing, s (default 0.05).
        #[serde(default = "default_tau")]
        tau: f64,
        /// Seed (default 0).
        #[serde(default)]
        seed: u64,
    },
    /// Sum of parts.
    Sum {
        /// The parts.
        parts: Vec<SignalSpec>,
    },
    /// No disturbance.
    None,
}

fn default_tau() -> f64 {
    0.05
}

/// The exponential PPF (`eq:rho`).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PpfSpec {
    /// rho(0).
    pub rho0: f64,
    /// rho(inf).
    pub rho_inf: f64,
    /// 1/s.
    pub lambda: f64,
}

/// Horizon and method.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SimSpec {
    /// s (default 10).
    #[serde(default = "default_t_end")]
    pub t_end: f64,
    /// s (default 1e-3).
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// euler (default) or rk4.
    #[serde(default)]
    pub integrator: Integrator,
}

fn default_t_end() -> f64 {
    10.0
}
fn default_dt() -> f64 {
    1e-3
}

impl Default for SimSpec {
    fn default() -> Self {
        Self {
            t_end: 10.0,
            dt: 1e-3,
            integrator: Integrator::Euler,
        }
    }
}

/// One controller.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// first_order_ppf, ppf_as_written, non_ppf or ppf_barrier.
    pub law: LawName,
    /// Label for tables and legends (default: the controller's key).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    /// Surface slope c (second-order laws).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c: Option<f64>,
    /// The hybrid gain.
    pub gain: GainSpec,
    /// Sign function (default hard).
    #[serde(default)]
    pub sign: SignSpec,
    /// Actuator limit |u| <= u_max (default none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub u_max: Option<f64>,
}

/// Law names.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Hash)]
#[serde(rename_all = "snake_case")]
pub enum LawName {
    /// `eq: control law fos`.
    FirstOrderPpf,
    /// `eq:u_law sos` as written.
    PpfAsWritten,
    /// The non-PPF HG-FTSMC baseline.
    NonPpf,
    /// The barrier-surface law s = e2 + c xi.
    PpfBarrier,
}

impl LawName {
    /// The core's kind.
    pub fn kind(self) -> LawKind {
        match self {
            LawName::FirstOrderPpf => LawKind::FirstOrderPpf,
            LawName::PpfAsWritten => LawKind::SecondOrderPpf,
            LawName::NonPpf => LawKind::Baseline,
            LawName::PpfBarrier => LawKind::BarrierPpf,
        }
    }
}

/// The hybrid gain (`eq: Ghyb`).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GainSpec {
    /// k0: a number, or `{ guideline = m }` for k0 = m dbar (first order:
    /// dbar_xi(xi0), `eq:k0_outer_guideline`; second order: d_max).
    pub k0: K0Spec,
    /// k1 >= 0.
    pub k1: f64,
    /// 0 < gamma < 1.
    pub gamma: f64,
    /// eps0 > 0.
    pub eps0: f64,
    /// 0 < eps <= eps0.
    pub eps: f64,
    /// The inner law.
    pub inner: InnerSpec,
}

/// k0 as a number or from the guideline.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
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

/// The inner law.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum InnerSpec {
    /// a |z|^gamma + b |z|^alpha.
    MixedPower {
        /// a >= 0.
        a: f64,
        /// b >= 0.
        b: f64,
        /// alpha > 1.
        alpha: f64,
    },
    /// Lambda sqrt(pi/2) e^{-z^2/2}.
    Gaussian {
        /// Lambda > 0.
        lambda: f64,
    },
}

/// Sign function.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Default)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SignSpec {
    /// sgn(s).
    #[default]
    Hard,
    /// s / (|s| + delta).
    Smooth {
        /// delta > 0.
        delta: f64,
    },
    /// sat(s / delta).
    Saturation {
        /// delta > 0.
        delta: f64,
    },
    /// tanh(s / delta).
    Tanh {
        /// delta > 0.
        delta: f64,
    },
}

impl SignSpec {
    fn build(self) -> SignFn<f64> {
        match self {
            SignSpec::Hard => SignFn::Hard,
            SignSpec::Smooth { delta } => SignFn::Smooth { delta },
            SignSpec::Saturation { delta } => SignFn::Saturation { delta },
            SignSpec::Tanh { delta } => SignFn::Tanh { delta },
        }
    }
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

/// A plant built from a scenario.
pub enum BuiltPlant {
    /// x' = u + d.
    Integrator(Integrator1),
    /// The oscillator.
    Oscillator(OscillatorPlant),
    /// Expressions.
    Expr(Box<crate::expr::ExprPlant>),
}

impl Plant for BuiltPlant {
    fn order(&self) -> Order {
        match self {
            BuiltPlant::Integrator(p) => p.order(),
            BuiltPlant::Oscillator(p) => p.order(),
            BuiltPlant::Expr(p) => p.order(),
        }
    }
    #[inline]
    fn model(&self, t: f64, x: &State) -> (f64, f64) {
        match self {
            BuiltPlant::Integrator(p) => p.model(t, x),
            BuiltPlant::Oscillator(p) => p.model(t, x),
            BuiltPlant::Expr(p) => p.model(t, x),
        }
    }
}

/// One validated controller of a scenario.
#[derive(Debug, Clone)]
pub struct ControllerDef {
    /// Its key in `[controllers]`.
    pub key: String,
    /// Label for tables and legends.
    pub label: String,
    /// As written in the file.
    pub spec: ControllerSpec,
}

/// A validated scenario.
pub struct Scenario {
    /// As parsed.
    pub file: ScenarioFile,
    /// The plant.
    pub plant: BuiltPlant,
    /// Initial states.
    pub initial: Vec<State>,
    /// The disturbance.
    pub disturbance: Signal,
    /// Its bound d_max.
    pub d_max: f64,
    /// The PPF.
    pub ppf: ExpPpf<f64>,
    /// Horizon and method.
    pub sim: SimConfig,
    /// The controllers.
    pub controllers: Vec<ControllerDef>,
}

/// Where a key path sits in the document (1-based line), if it can be found. Parts are
/// separated by `.`; a number indexes an array (`initial.1`, `disturbance.parts.0`).
pub fn line_of(text: &str, path: &str) -> Option<usize> {
    let parts: Vec<&str> = path.split('.').collect();
    line_of_parts(text, &parts)
}

/// [`line_of`] for a path given as its parts (for keys that contain dots themselves,
/// such as a sweep's `grid."controllers.ppf.c"`). The deepest part found gives the line.
pub fn line_of_parts(text: &str, parts: &[&str]) -> Option<usize> {
    use toml::de::{DeTable, DeValue};
    let doc = DeTable::parse(text).ok()?;
    let mut cur: Option<&DeValue<'_>> = None;
    let mut span = None;
    for p in parts {
        let found = match cur {
            None => doc
                .get_ref()
                .iter()
                .find(|(k, _)| k.get_ref().as_ref() == *p)
                .map(|(_, v)| v),
            Some(DeValue::Table(t)) => t
                .iter()
                .find(|(k, _)| k.get_ref().as_ref() == *p)
                .map(|(_, v)| v),
            Some(DeValue::Array(a)) => p.parse::<usize>().ok().and_then(|i| a.get(i)),
            Some(_) => None,
        };
        let Some(v) = found else { break };
        span = Some(v.span());
        cur = Some(v.get_ref());
    }
    let start = span?.start;
    Some(text.get(..start)?.matches('\n').count() + 1)
}

/// The key path of the deepest key or value whose span contains byte `offset` (array
/// elements by index), e.g. `controllers.ppf.gain.gama` for an unknown-field error.
pub fn path_at(text: &str, offset: usize) -> Option<String> {
    use toml::de::{DeTable, DeValue};
    // A `[header]` table's span covers only its header, so tables are searched whether
    // or not their own span contains the offset.
    fn find(v: &DeValue<'_>, offset: usize) -> Option<Vec<String>> {
        match v {
            DeValue::Table(t) => t.iter().find_map(|(k, v)| {
                let key = || k.get_ref().to_string();
                if k.span().contains(&offset) {
                    return Some(vec![key()]);
                }
                if let Some(mut p) = find(v.get_ref(), offset) {
                    p.insert(0, key());
                    return Some(p);
                }
                v.span().contains(&offset).then(|| vec![key()])
            }),
            DeValue::Array(a) => a.iter().enumerate().find_map(|(i, v)| {
                if let Some(mut p) = find(v.get_ref(), offset) {
                    p.insert(0, i.to_string());
                    return Some(p);
                }
                v.span().contains(&offset).then(|| vec![i.to_string()])
            }),
            _ => None,
        }
    }
    let doc = DeTable::parse(text).ok()?;
    let path = find(&DeValue::Table(doc.into_inner()), offset)?;
    Some(path.join("."))
}

/// The key path and line of a TOML deserialization error.
///
/// Errors inside internally tagged tables (`kind = ...`: plant, disturbance, sign, inner
/// gain) carry the span of the whole table; the offending key is then found from the
/// message: the field named by `unknown field` / `missing field`, or the value named by
/// `invalid type` / `invalid value`.
pub fn locate_error(text: &str, e: &toml::de::Error) -> (Option<String>, Option<usize>) {
    use toml::de::{DeTable, DeValue};
    let line_at = |off: usize| text.get(..off).map(|pre| pre.matches('\n').count() + 1);
    let Some(span) = e.span() else {
        return (None, None);
    };
    let mut key = path_at(text, span.start);
    let mut line = line_at(span.start);
    let msg = e.message();
    let quoted = |m: &str| m.split('`').nth(1).map(str::to_string);
    // What the message names: a field, or the unexpected value as serde prints it.
    enum Want {
        Field(String),
        Value(String),
    }
    if msg.starts_with("missing field")
        && let Some(field) = quoted(msg)
    {
        let key = Some(match key {
            Some(k) => format!("{k}.{field}"),
            None => field,
        });
        return (key, line);
    }
    let want = if msg.starts_with("unknown field") {
        quoted(msg).map(Want::Field)
    } else if let Some(rest) = msg
        .strip_prefix("invalid type: ")
        .or_else(|| msg.strip_prefix("invalid value: "))
    {
        let found = rest.split(", expected").next().unwrap_or("");
        found
            .strip_prefix("string \"")
            .and_then(|v| v.strip_suffix('"'))
            .map(|v| Want::Value(format!("s:{v}")))
            .or_else(|| quoted(found).map(|v| Want::Value(format!("n:{v}"))))
    } else {
        None
    };
    let (Some(want), Some(path)) = (want, key.clone()) else {
        return (key, line);
    };
    let Ok(doc) = DeTable::parse(text) else {
        return (key, line);
    };
    // The table the error points at.
    let mut cur = DeValue::Table(doc.into_inner());
    for p in path.split('.') {
        let next = match &cur {
            DeValue::Table(t) => t
                .iter()
                .find(|(k, _)| k.get_ref().as_ref() == p)
                .map(|(_, v)| v.get_ref().clone()),
            DeValue::Array(a) => p
                .parse::<usize>()
                .ok()
                .and_then(|i| a.get(i))
                .map(|v| v.get_ref().clone()),
            _ => None,
        };
        match next {
            Some(v) => cur = v,
            None => return (key, line),
        }
    }
    fn matches(v: &DeValue<'_>, want: &str) -> bool {
        match v {
            DeValue::String(s) => want.strip_prefix("s:") == Some(s.as_ref()),
            DeValue::Integer(i) => want.strip_prefix("n:").is_some_and(|w| {
                i64::from_str_radix(i.as_str(), i.radix())
                    .ok()
                    .map(|n| n.to_string())
                    == Some(w.to_string())
            }),
            DeValue::Float(f) => want.strip_prefix("n:").is_some_and(|w| {
                let a = f.as_str().parse::<f64>().ok();
                a.is_some() && a == w.parse::<f64>().ok()
            }),
            DeValue::Boolean(b) => {
                want.strip_prefix("n:") == Some(if *b { "true" } else { "false" })
            }
            _ => false,
        }
    }
    // Depth-first: the first key (or value) inside that table that the message names.
    fn search(v: &DeValue<'_>, want: &Want, path: &mut Vec<String>) -> Option<usize> {
        match v {
            DeValue::Table(t) => t.iter().find_map(|(k, v)| {
                path.push(k.get_ref().to_string());
                let hit = match want {
                    Want::Field(f) if k.get_ref().as_ref() == f => Some(k.span().start),
                    Want::Value(w) if matches(v.get_ref(), w) => Some(v.span().start),
                    _ => None,
                }
                .or_else(|| search(v.get_ref(), want, path));
                if hit.is_none() {
                    path.pop();
                }
                hit
            }),
            DeValue::Array(a) => a.iter().enumerate().find_map(|(i, v)| {
                path.push(i.to_string());
                let hit = match want {
                    Want::Value(w) if matches(v.get_ref(), w) => Some(v.span().start),
                    _ => None,
                }
                .or_else(|| search(v.get_ref(), want, path));
                if hit.is_none() {
                    path.pop();
                }
                hit
            }),
            _ => None,
        }
    }
    let mut sub = Vec::new();
    if let Some(off) = search(&cur, &want, &mut sub) {
        key = Some(format!("{path}.{}", sub.join(".")));
        line = line_at(off).or(line);
    }
    (key, line)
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

/// Loads a scenario by built-in name or file path and validates it.
pub fn load(name_or_path: &str) -> Result<Scenario, ScenarioError> {
    if let Some((_, text)) = BUILTIN.iter().find(|(n, _)| *n == name_or_path) {
        return Scenario::from_text(text, name_or_path);
    }
    let p = Path::new(name_or_path);
    let text = std::fs::read_to_string(p).map_err(|e| ScenarioError {
        source_name: name_or_path.into(),
        key: None,
        line: None,
        message: format!(
            "cannot read scenario file ({e}); built-in scenarios are: {}",
            BUILTIN
                .iter()
                .map(|(n, _)| *n)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    })?;
    Scenario::from_text(&text, name_or_path)
}

/// The scalar written at dotted key path `path` of TOML `text`, as written (numbers,
/// strings, booleans); `None` for tables, arrays or a path that is not there.
fn value_at(text: &str, path: &str) -> Option<String> {
    let doc: toml::Table = toml::from_str(text).ok()?;
    let mut parts = path.split('.');
    let mut v = doc.get(parts.next()?)?;
    for p in parts {
        v = match v {
            toml::Value::Table(t) => t.get(p)?,
            toml::Value::Array(a) => a.get(p.parse::<usize>().ok()?)?,
            _ => return None,
        };
    }
    match v {
        toml::Value::Float(x) => Some(x.to_string()),
        toml::Value::Integer(i) => Some(i.to_string()),
        toml::Value::String(s) => Some(format!("{s:?}")),
        toml::Value::Boolean(b) => Some(b.to_string()),
        _ => None,
    }
}

fn cfg_err(e: ConfigError, prefix: &str) -> (String, String) {
    let name = match e.param {
        Param::GaussLambda => "inner.lambda",
        Param::A => "inner.a",
        Param::B => "inner.b",
        Param::Alpha => "inner.alpha",
        Param::Delta => "sign.delta",
        p => p.name(),
    };
    let key = if prefix.is_empty() {
        name.to_string()
    } else {
        format!("{prefix}.{name}")
    };
    let msg = match e.constraint {
        Constraint::SumPositive => "a + b must be > 0".to_string(),
        c => format!(
            "{} {}",
            name.rsplit('.').next().unwrap_or(name),
            c.describe()
        ),
    };
    (key, msg)
}

fn signal(spec: &SignalSpec, key: &str, t_end: f64) -> Result<Signal, (String, String)> {
    let fin = |field: &str, v: f64| -> Result<f64, (String, String)> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err((format!("{key}.{field}"), format!("{field} must be finite")))
        }
    };
    Ok(match spec {
        SignalSpec::Sine {
            amplitude,
            omega,
            phase,
        } => Signal::Sine {
            amplitude: fin("amplitude", *amplitude)?,
            omega: fin("omega", *omega)?,
            phase: fin("phase", *phase)?,
        },
        SignalSpec::Constant { value } => Signal::Constant(fin("value", *value)?),
        SignalSpec::Step { t0, before, after } => Signal::Step {
            t0: fin("t0", *t0)?,
            before: fin("before", *before)?,
            after: fin("after", *after)?,
        },
        SignalSpec::Random { bound, tau, seed } => {
            let b = fin("bound", *bound)?;
            let tau = fin("tau", *tau)?;
            if b < 0.0 {
                return Err((format!("{key}.bound"), "bound must be >= 0".into()));
            }
            if tau <= 0.0 {
                return Err((format!("{key}.tau"), "tau must be > 0".into()));
            }
            Signal::Random(RandomSignal::new(b, tau, t_end, *seed))
        }
        SignalSpec::Sum { parts } => Signal::Sum(
            parts
                .iter()
                .enumerate()
                .map(|(i, p)| signal(p, &format!("{key}.parts.{i}"), t_end))
                .collect::<Result<_, _>>()?,
        ),
        SignalSpec::None => Signal::Constant(0.0),
    })
}

impl Scenario {
    /// Parses and validates TOML text.
    pub fn from_text(text: &str, source_name: &str) -> Result<Self, ScenarioError> {
        let file = ScenarioFile::parse(text, source_name)?;
        Self::from_file(file, Some(text), source_name)
    }

    /// Validates a parsed file; `text` (when given) locates errors by line.
    pub fn from_file(
        file: ScenarioFile,
        text: Option<&str>,
        source_name: &str,
    ) -> Result<Self, ScenarioError> {
        let mk = |(key, message): (String, String)| {
            // Say what was written, when the message does not already.
            let message = match text.and_then(|t| value_at(t, &key)) {
                Some(v) if !message.contains("got ") => {
                    // A rule that compares with a sibling key names its value too.
                    let sibling = ["rho_inf", "eps0"]
                        .into_iter()
                        .filter(|s| message.contains(s) && !key.ends_with(s))
                        .find_map(|s| {
                            let path = match key.rsplit_once('.') {
                                Some((head, _)) => format!("{head}.{s}"),
                                None => s.to_string(),
                            };
                            text.and_then(|t| value_at(t, &path))
                                .map(|w| format!(", {s} = {w}"))
                        })
                        .unwrap_or_default();
                    format!("{message} (got {v}{sibling})")
                }
                _ => message,
            };
            ScenarioError {
                source_name: source_name.into(),
                line: text.and_then(|t| line_of(t, &key)),
                key: Some(key),
                message,
            }
        };
        Self::validate(file).map_err(mk)
    }

    fn validate(file: ScenarioFile) -> Result<Self, (String, String)> {
        let sim = SimConfig {
            t_end: file.sim.t_end,
            dt: file.sim.dt,
            integrator: file.sim.integrator,
        };
        sim.validate().map_err(|e| {
            let key = match &e {
                SimError::NotFinite { field, .. } | SimError::NotPositive { field, .. } => {
                    format!("sim.{field}")
                }
                SimError::StepLongerThanHorizon { .. } => "sim.dt".into(),
                SimError::TooManySteps { .. } | SimError::NotWholeSteps { .. } => "sim.dt".into(),
            };
            (key, e.to_string())
        })?;
        let ppf = ExpPpf::new(ExpPpfConfig {
            rho0: file.ppf.rho0,
            rho_inf: file.ppf.rho_inf,
            lambda: file.ppf.lambda,
        })
        .map_err(|e| cfg_err(e, "ppf"))?;
        let plant = match &file.plant {
            PlantSpec::Integrator => BuiltPlant::Integrator(Integrator1),
            PlantSpec::Oscillator { wn, zeta } => BuiltPlant::Oscillator(
                OscillatorPlant::new(*wn, *zeta).map_err(|e| cfg_err(e, "plant"))?,
            ),
            PlantSpec::FirstOrder { f, g, params, .. } => BuiltPlant::Expr(Box::new(
                crate::expr::ExprPlant::new(Order::First, f, g, params)?,
            )),
            PlantSpec::SecondOrder { f, g, params, .. } => BuiltPlant::Expr(Box::new(
                crate::expr::ExprPlant::new(Order::Second, f, g, params)?,
            )),
        };
        let g_min = file.plant.g_min();
        if !(g_min.is_finite() && g_min > 0.0) {
            return Err((
                "plant.g_min".into(),
                format!("g_min must be finite and > 0, got {g_min}"),
            ));
        }
        let order = plant.order();
        let dim = match order {
            Order::First => 1,
            Order::Second => 2,
        };
        if file.initial.is_empty() {
            return Err((
                "initial".into(),
                "at least one initial condition is needed".into(),
            ));
        }
        let mut initial = Vec::new();
        for (i, x) in file.initial.iter().enumerate() {
            if x.len() != dim {
                return Err((
                    format!("initial.{i}"),
                    format!(
                        "initial condition {i} has {} values; a {} plant needs {dim}",
                        x.len(),
                        if dim == 1 {
                            "first-order"
                        } else {
                            "second-order"
                        }
                    ),
                ));
            }
            if x.iter().any(|v| !v.is_finite()) {
                return Err((
                    format!("initial.{i}"),
                    format!("initial condition {i} must be finite"),
                ));
            }
            let e1 = x.first().copied().unwrap_or(0.0);
            if !file.allow_infeasible_initial && e1.abs() >= ppf.rho0() {
                return Err((
                    format!("initial.{i}"),
                    format!(
                        "initial condition {i}: |e1(0)| = {} must be < rho0 = {} (inside the envelope); set allow_infeasible_initial = true to keep it as a reported, unsimulated case",
                        e1.abs(),
                        ppf.rho0()
                    ),
                ));
            }
            let x0 = [e1, x.get(1).copied().unwrap_or(0.0)];
            if let BuiltPlant::Expr(p) = &plant {
                let (fv, gv) = p.model(0.0, &x0);
                if !fv.is_finite() {
                    return Err((
                        "plant.f".into(),
                        format!("f is not finite ({fv}) at initial condition {i}, t = 0"),
                    ));
                }
                if !gv.is_finite() {
                    return Err((
                        "plant.g".into(),
                        format!("g is not finite ({gv}) at initial condition {i}, t = 0"),
                    ));
                }
                if !(gv.abs() >= g_min) {
                    return Err((
                        "plant.g".into(),
                        format!(
                            "|g| = {} at initial condition {i}, t = 0 is below plant.g_min = {g_min}: the input has no effect there",
                            gv.abs()
                        ),
                    ));
                }
            }
            initial.push(x0);
        }
        let disturbance = signal(&file.disturbance, "disturbance", sim.t_end)?;
        let d_max = disturbance.bound();
        if file.controllers.is_empty() {
            return Err((
                "controllers".into(),
                "at least one controller is needed".into(),
            ));
        }
        let mut controllers = Vec::new();
        for (key, spec) in &file.controllers {
            let prefix = format!("controllers.{key}");
            let kind = spec.law.kind();
            if kind.second_order() != (order == Order::Second) {
                return Err((
                    format!("{prefix}.law"),
                    format!(
                        "law `{}` needs a {} plant",
                        kind.name(),
                        if kind.second_order() {
                            "second-order"
                        } else {
                            "first-order"
                        }
                    ),
                ));
            }
            if kind.second_order() && spec.c.is_none() {
                return Err((
                    format!("{prefix}.c"),
                    "c is required for second-order laws".into(),
                ));
            }
            if !kind.second_order() && spec.c.is_some() {
                return Err((
                    format!("{prefix}.c"),
                    "c (the surface slope) is not used by first_order_ppf, whose surface is xi itself; remove it".into(),
                ));
            }
            if let K0Spec::Guideline { guideline } = spec.gain.k0
                && !(guideline.is_finite() && guideline > 0.0)
            {
                return Err((
                    format!("{prefix}.gain.k0.guideline"),
                    "guideline must be finite and > 0".into(),
                ));
            }
            // Build once with a valid k0 and the first feasible x0 to check the rules.
            let x0 = initial
                .iter()
                .find(|x| x[0].abs() < ppf.rho0())
                .copied()
                .unwrap_or([0.0, 0.0]);
            let probe = ScenarioParts {
                ppf,
                d_max,
                order,
                g_min,
            };
            probe.law(spec, x0).map_err(|e| {
                let (k, m) = cfg_err(e, &prefix);
                let k = k
                    .replace(&format!("{prefix}.k0"), &format!("{prefix}.gain.k0"))
                    .replace(&format!("{prefix}.k1"), &format!("{prefix}.gain.k1"))
                    .replace(&format!("{prefix}.gamma"), &format!("{prefix}.gain.gamma"))
                    .replace(&format!("{prefix}.eps0"), &format!("{prefix}.gain.eps0"))
                    .replace(&format!("{prefix}.eps"), &format!("{prefix}.gain.eps"))
                    .replace(&format!("{prefix}.inner"), &format!("{prefix}.gain.inner"));
                (k, m)
            })?;
            controllers.push(ControllerDef {
                key: key.clone(),
                label: spec.label.clone().unwrap_or_else(|| key.clone()),
                spec: spec.clone(),
            });
        }
        Ok(Self {
            file,
            plant,
            initial,
            disturbance,
            d_max,
            ppf,
            sim,
            controllers,
        })
    }

    /// The plant order.
    pub fn order(&self) -> Order {
        self.plant.order()
    }

    fn parts(&self) -> ScenarioParts {
        ScenarioParts {
            ppf: self.ppf,
            d_max: self.d_max,
            order: self.order(),
            g_min: self.file.plant.g_min(),
        }
    }

    /// Whether x0 is inside the envelope at t = 0.
    pub fn feasible(&self, x0: &State) -> bool {
        x0[0].abs() < self.ppf.rho0()
    }

    /// k0 for controller `spec` from initial state x0 (resolving the guideline).
    pub fn k0(&self, spec: &ControllerSpec, x0: State) -> f64 {
        self.parts().k0(spec, x0)
    }

    /// Builds controller `spec` for a run from x0.
    pub fn law(
        &self,
        spec: &ControllerSpec,
        x0: State,
    ) -> Result<Law<f64, ExpPpf<f64>>, ConfigError> {
        self.parts().law(spec, x0)
    }

    /// Runs controller `def` from x0, feeding `rec`; returns why it ended.
    pub fn run_into<R: Recorder>(
        &self,
        def: &ControllerDef,
        x0: State,
        rec: &mut R,
    ) -> Result<Stop, ConfigError> {
        let law = self.law(&def.spec, x0)?;
        Ok(self.simulate(&law, &self.disturbance, x0, rec))
    }

    /// Simulates `law` on this scenario's plant and horizon with disturbance `signal`.
    /// The plant and a sine disturbance are resolved to their concrete types before
    /// the loop (static dispatch in the hot loop, the same results as dynamic).
    pub fn simulate<C: Controller<f64>, R: Recorder>(
        &self,
        law: &C,
        signal: &Signal,
        x0: State,
        rec: &mut R,
    ) -> Stop {
        let sim = &self.sim;
        match &self.plant {
            BuiltPlant::Oscillator(p) => simulate_signal_into(p, law, signal, x0, sim, rec),
            BuiltPlant::Integrator(p) => simulate_signal_into(p, law, signal, x0, sim, rec),
            BuiltPlant::Expr(p) => simulate_signal_into(p.as_ref(), law, signal, x0, sim, rec),
        }
    }

    /// Runs controller `def` from x0 and returns its trace, metrics and stop reason.
    pub fn run(&self, def: &ControllerDef, x0: State) -> Result<RunResult, ConfigError> {
        let mut trace = Trace::default();
        let stop = self.run_into(def, x0, &mut trace)?;
        let m = metrics(&trace, def.spec.gain.eps);
        Ok(RunResult {
            trace,
            metrics: m,
            stop,
        })
    }

    /// The controller with this key.
    pub fn controller(&self, key: &str) -> Option<&ControllerDef> {
        self.controllers.iter().find(|c| c.key == key)
    }
}

/// A run's trace, metrics and stop reason.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// The trace.
    pub trace: Trace,
    /// Its metrics.
    pub metrics: Metrics,
    /// Why it ended.
    pub stop: Stop,
}

#[derive(Clone, Copy)]
struct ScenarioParts {
    ppf: ExpPpf<f64>,
    d_max: f64,
    order: Order,
    g_min: f64,
}

impl ScenarioParts {
    fn k0(&self, spec: &ControllerSpec, x0: State) -> f64 {
        match spec.gain.k0 {
            K0Spec::Value(v) => v,
            K0Spec::Guideline { guideline } => {
                let dbar = match self.order {
                    Order::First => {
                        let xi0 = xi_from_x(x0[0], self.ppf.rho0())
                            .map(f64::abs)
                            .unwrap_or(0.0);
                        dbar_xi(xi0, self.d_max, self.ppf.rho_inf())
                    }
                    Order::Second => self.d_max,
                };
                guideline * dbar
            }
        }
    }

    fn law(&self, spec: &ControllerSpec, x0: State) -> Result<Law<f64, ExpPpf<f64>>, ConfigError> {
        let g = &spec.gain;
        let inner = match g.inner {
            InnerSpec::MixedPower { a, b, alpha } => InnerLaw::MixedPower { a, b, alpha },
            InnerSpec::Gaussian { lambda } => InnerLaw::Gaussian { lambda },
        };
        let gain = HybridGainConfig {
            k0: self.k0(spec, x0),
            k1: g.k1,
            gamma: g.gamma,
            eps0: g.eps0,
            eps: g.eps,
            inner,
        };
        let mut lc = LawConfig::new(gain)
            .with_sign(spec.sign.build())
            .with_u_max(spec.u_max);
        lc.g_min = self.g_min;
        Law::new(spec.law.kind(), self.ppf, spec.c.unwrap_or(1.0), lc)
    }
}
