//! Validation: a [`ScenarioFile`] into a [`Scenario`] that holds only built values.

use super::locate::{line_of, value_at};
use super::{ControllerSpec, K0Spec, PlantSpec, ScenarioError, ScenarioFile, SignalSpec};
use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::*;

/// A plant built from a scenario.
#[derive(Clone)]
pub enum BuiltPlant {
    /// x' = u + d.
    Integrator(Integrator1),
    /// The oscillator.
    Oscillator(OscillatorPlant),
    /// Expressions.
    Expr(Box<super::expr::ExprPlant>),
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
#[derive(Clone)]
pub struct Scenario {
    /// Its name (`name`).
    pub name: String,
    /// What it is (`description`, may be empty).
    pub description: String,
    /// The initial conditions as written, one per entry of `initial` (first-order ones
    /// have one value); `initial` holds them as states.
    pub initial_written: Vec<Vec<f64>>,
    /// |g| below which a run stops (`plant.g_min`).
    pub g_min: f64,
    /// Names and units of the variables for figures (`[labels]`).
    pub labels: super::Labels,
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
    /// The deployed-loop stages (ideal by default).
    pub deploy: super::deploy::DeploySetup,
    /// The plant as written (Monte Carlo draws of its parameters rebuild it).
    pub plant_spec: PlantSpec,
    /// The uncertainty box (`[uncertainty]`): ranges of plant parameters and of the
    /// controller period that the analysis, `tune`'s robustness check and `falsify`
    /// cover (empty: the plant as written).
    pub uncertainty: super::uncertainty::Uncertainty,
    /// The disturbance bound the analysis uses in place of `d_max` (d_eff under model
    /// mismatch, set by the analysis on its own copy; `None`: `d_max`). The laws'
    /// guideline gains always use `d_max`.
    pub d_analysis: Option<f64>,
}

/// The key path, relative to its table, of the scenario key that sets `param`: the
/// hybrid gain's parameters live under `gain` (the inner law's under `gain.inner`), the
/// sign's under `sign`.
fn param_path(param: Param) -> &'static str {
    match param {
        Param::K0 => "gain.k0",
        Param::K1 => "gain.k1",
        Param::Gamma => "gain.gamma",
        Param::Eps => "gain.eps",
        Param::Eps0 => "gain.eps0",
        Param::GaussLambda => "gain.inner.lambda",
        Param::A => "gain.inner.a",
        Param::B => "gain.inner.b",
        Param::Alpha => "gain.inner.alpha",
        Param::Delta => "sign.delta",
        p => p.name(),
    }
}

/// A core validation error as (key path, message); `prefix` is the table the failing
/// config came from (`ppf`, `plant`, `controllers.NAME`).
pub(crate) fn cfg_err(e: ConfigError, prefix: &str) -> (String, String) {
    let path = param_path(e.param);
    // Outside a controller the gain's parameters cannot occur; keep the bare name.
    let path = if prefix.starts_with("controllers.") {
        path
    } else {
        path.rsplit('.').next().unwrap_or(path)
    };
    let key = if prefix.is_empty() {
        path.to_string()
    } else {
        format!("{prefix}.{path}")
    };
    let msg = match e.constraint {
        Constraint::SumPositive => "a + b must be > 0".to_string(),
        c => format!(
            "{} {}",
            path.rsplit('.').next().unwrap_or(path),
            c.describe()
        ),
    };
    (key, msg)
}

pub(crate) fn signal(spec: &SignalSpec, key: &str, t_end: f64) -> Result<Signal, (String, String)> {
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
            let knots = RandomSignal::knots_for(tau, t_end);
            if !(knots <= RandomSignal::MAX_KNOTS as f64) {
                return Err((
                    format!("{key}.tau"),
                    format!(
                        "tau = {tau} s gives {knots:e} knots over t_end = {t_end} s; at most {} (2^34) knots per random signal: use a larger tau",
                        RandomSignal::MAX_KNOTS
                    ),
                ));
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
        SignalSpec::PiecewiseConstant { times, levels } => piecewise(times, levels, key)?,
        SignalSpec::None => Signal::Constant(0.0),
    })
}

/// A piecewise-constant signal: finite values, increasing times, one more level.
fn piecewise(times: &[f64], levels: &[f64], key: &str) -> Result<Signal, (String, String)> {
    let finite = times.iter().chain(levels).all(|v| v.is_finite());
    if !finite || levels.len() != times.len() + 1 || times.windows(2).any(|w| !(w[0] < w[1])) {
        return Err((
            format!("{key}.times"),
            "times must be finite and increasing, with one more (finite) level".into(),
        ));
    }
    Ok(Signal::Piecewise(ppsmc_sim::disturbance::Piecewise {
        times: times.to_vec(),
        levels: levels.to_vec(),
    }))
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
        let sim = file.sim;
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
        let ppf = ExpPpf::new(file.ppf).map_err(|e| cfg_err(e, "ppf"))?;
        let plant = build_plant(&file.plant)?;
        let g_min = file.plant.g_min();
        if !(g_min.is_finite() && g_min > 0.0) {
            return Err((
                "plant.g_min".into(),
                format!("g_min must be finite and > 0, got {g_min}"),
            ));
        }
        let initial = initial_states(&file, &plant, &ppf, g_min)?;
        let disturbance = signal(&file.disturbance, "disturbance", sim.t_end)?;
        let d_max = disturbance.bound();
        let parts = ScenarioParts {
            ppf,
            d_max,
            order: plant.order(),
            g_min,
        };
        let controllers = controller_defs(&file, &parts, &initial)?;
        let deploy = super::deploy::build(
            &super::deploy::DeployKeys {
                model: file.model.as_ref(),
                control: file.control.as_ref(),
                sensor: file.sensor.as_ref(),
                estimator: file.estimator.as_ref(),
                actuator: file.actuator.as_ref(),
                reference: file.reference.as_ref(),
            },
            plant.order(),
            &sim,
        )?;
        let uncertainty = super::uncertainty::build(file.uncertainty.as_ref(), &file.plant, &sim)?;
        Ok(Self {
            name: file.name,
            description: file.description,
            initial_written: file.initial,
            g_min,
            labels: file.labels,
            plant,
            initial,
            disturbance,
            d_max,
            ppf,
            sim,
            controllers,
            deploy,
            uncertainty,
            d_analysis: None,
            plant_spec: file.plant,
        })
    }

    /// The plant order.
    pub fn order(&self) -> Order {
        self.plant.order()
    }

    /// The disturbance bound of the analysis: `d_analysis` (d_eff) when set, else
    /// `d_max`.
    pub fn d_bound(&self) -> f64 {
        self.d_analysis.unwrap_or(self.d_max)
    }

    /// The model the controller cancels (`[model]`, else the plant): what the analysis
    /// bounds the command with.
    pub fn model_plant(&self) -> &BuiltPlant {
        self.deploy.model.as_ref().unwrap_or(&self.plant)
    }

    fn parts(&self) -> ScenarioParts {
        ScenarioParts {
            ppf: self.ppf,
            d_max: self.d_max,
            order: self.order(),
            g_min: self.g_min,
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
        if !self.deploy.is_ideal() {
            return self.simulate_deployed(law, signal, x0, rec);
        }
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
        let inner = g.inner;
        let gain = HybridGainConfig {
            k0: self.k0(spec, x0),
            k1: g.k1,
            gamma: g.gamma,
            eps0: g.eps0,
            eps: g.eps,
            inner,
        };
        let mut lc = LawConfig::new(gain)
            .with_sign(spec.sign)
            .with_u_max(spec.u_max);
        lc.g_min = self.g_min;
        Law::new(spec.law, self.ppf, spec.c.unwrap_or(1.0), lc)
    }
}

/// The initial states of `file.initial`, each checked against the plant order, the
/// envelope (unless `allow_infeasible_initial`) and, for expression plants, f and g.
fn initial_states(
    file: &ScenarioFile,
    plant: &BuiltPlant,
    ppf: &ExpPpf<f64>,
    g_min: f64,
) -> Result<Vec<State>, (String, String)> {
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
        if let BuiltPlant::Expr(p) = plant {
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
    Ok(initial)
}

/// The controllers of `file`, each built once (with a valid k0 and the first feasible
/// initial state) so that every rule of the core is checked here.
fn controller_defs(
    file: &ScenarioFile,
    parts: &ScenarioParts,
    initial: &[State],
) -> Result<Vec<ControllerDef>, (String, String)> {
    let (order, ppf) = (parts.order, parts.ppf);
    if file.controllers.is_empty() {
        return Err((
            "controllers".into(),
            "at least one controller is needed".into(),
        ));
    }
    let mut controllers = Vec::new();
    for (key, spec) in &file.controllers {
        let prefix = format!("controllers.{key}");
        let kind = spec.law;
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
        parts.law(spec, x0).map_err(|e| cfg_err(e, &prefix))?;
        controllers.push(ControllerDef {
            key: key.clone(),
            label: spec.label.clone().unwrap_or_else(|| key.clone()),
            spec: spec.clone(),
        });
    }
    Ok(controllers)
}

/// The plant of a scenario file.
fn build_plant(spec: &PlantSpec) -> Result<BuiltPlant, (String, String)> {
    build_plant_in(spec, "plant")
}

/// A plant from `spec` written in table `table` (`plant` or `model`, naming keys in
/// errors).
pub(super) fn build_plant_in(
    spec: &PlantSpec,
    table: &str,
) -> Result<BuiltPlant, (String, String)> {
    use super::expr::ExprPlant;
    Ok(match spec {
        PlantSpec::Integrator => BuiltPlant::Integrator(Integrator1),
        PlantSpec::Oscillator { wn, zeta } => {
            BuiltPlant::Oscillator(OscillatorPlant::new(*wn, *zeta).map_err(|e| cfg_err(e, table))?)
        }
        PlantSpec::FirstOrder { f, g, params, .. } => BuiltPlant::Expr(Box::new(
            ExprPlant::in_table(table, Order::First, f, g, params)?,
        )),
        PlantSpec::SecondOrder { f, g, params, .. } => BuiltPlant::Expr(Box::new(
            ExprPlant::in_table(table, Order::Second, f, g, params)?,
        )),
    })
}
