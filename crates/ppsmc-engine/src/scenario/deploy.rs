//! The keys of the deployed loop (issue 12): `[model]`, `[control]`, `[sensor]`,
//! `[estimator]`, `[actuator]` and `[reference]`, validated into a [`DeploySetup`].
//! With every key at its default the setup is ideal and runs go through the ideal loop
//! (`simulate_into`) unchanged. Semantics: `docs/deployment.md`.

use super::PlantSpec;
use super::build::{BuiltPlant, Scenario, build_plant_in};
use super::expr::ExprReference;
use indexmap::IndexMap;
use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::*;
use serde::{Deserialize, Serialize};

/// `[control]`: the controller's period and delay.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Default, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ControlSpec {
    /// Controller period ts, s: a whole multiple of `sim.dt` (default `sim.dt`). The
    /// controller samples at t_k = k ts and its command is held until the next one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ts: Option<f64>,
    /// Whole periods between sampling and applying (default 0): the command computed
    /// at t_k is applied from t_k + delay ts; u = 0 before the first one.
    #[serde(default)]
    pub delay: usize,
}

/// `[sensor]`: what the controller measures.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Default, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// Seed of the noise generators (default 0; ChaCha8, one stream per channel).
    #[serde(default)]
    pub seed: u64,
    /// The position channel (y, or x for first-order plants).
    #[serde(default)]
    pub position: Channel,
    /// The velocity channel (y'); not used when `[estimator]` estimates it.
    #[serde(default)]
    pub velocity: Channel,
}

/// `[estimator]`: e2 estimated from the sampled e1 instead of measured.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum EstimatorSpec {
    /// Levant's robust exact differentiator, discretised as in Livne & Levant (2014).
    Levant {
        /// Order n: 1 (needs |e1''| <= L) or 2 (needs |e1'''| <= L); default 1.
        #[serde(default = "one_u8")]
        order: u8,
        /// L > 0: the bound on |e1^(n+1)| (unit of e1 per s^(n+1)).
        lipschitz: f64,
        /// Levant's recursive-form lambdas, highest first, n + 1 values (default
        /// Levant 2003: [1.5, 1.1] for n = 1, [2, 1.5, 1.1] for n = 2).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        lambda: Option<Vec<f64>>,
    },
    /// A linear high-gain observer with a double pole at -1/eps.
    HighGain {
        /// eps > 0, s.
        eps: f64,
    },
}

fn one_u8() -> u8 {
    1
}

/// `[reference]`: y tracks r(t) with e1 = y - r, e2 = y' - r'.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ReferenceSpec {
    /// `before` until t0, then `after` (r' = r'' = 0).
    Step {
        /// Switching time, s.
        t0: f64,
        /// r before t0 (default 0).
        #[serde(default)]
        before: f64,
        /// r from t0.
        after: f64,
    },
    /// offset + amplitude sin(omega t + phase).
    Sine {
        /// Amplitude (unit of y).
        amplitude: f64,
        /// Angular frequency, rad/s.
        omega: f64,
        /// Phase, rad (default 0).
        #[serde(default)]
        phase: f64,
        /// Offset (default 0).
        #[serde(default)]
        offset: f64,
    },
    /// A smooth move from `from` to `to` over [t0, t1] (quintic: r', r'' zero at both
    /// ends).
    PointToPoint {
        /// Start, s.
        t0: f64,
        /// End, s (> t0).
        t1: f64,
        /// r up to t0 (default 0).
        #[serde(default)]
        from: f64,
        /// r from t1.
        to: f64,
    },
    /// Expressions in `t` for r, r' and r''.
    Expr {
        /// r(t).
        r: String,
        /// r'(t).
        dr: String,
        /// r''(t).
        ddr: String,
        /// Named constants usable in the expressions.
        #[serde(default)]
        params: IndexMap<String, f64>,
    },
}

/// A built reference.
#[derive(Debug, Clone)]
pub enum BuiltReference {
    /// A built-in signal (r = 0 by default).
    Signal(RefSignal),
    /// Expressions.
    Expr(Box<ExprReference>),
}

impl Reference for BuiltReference {
    #[inline]
    fn eval(&self, t: f64) -> [f64; 3] {
        match self {
            BuiltReference::Signal(s) => s.eval(t),
            BuiltReference::Expr(e) => e.eval(t),
        }
    }
}

/// The deployed-loop stages of a scenario, validated.
#[derive(Clone)]
pub struct DeploySetup {
    /// The controller's model (None: the plant itself).
    pub model: Option<BuiltPlant>,
    /// The reference.
    pub reference: BuiltReference,
    /// The sensor.
    pub sensor: SensorConfig,
    /// The velocity estimator.
    pub estimator: Option<Estimator<f64>>,
    /// The actuator dynamics.
    pub actuator: ActuatorConfig,
    /// ts / dt.
    pub hold: usize,
    /// Delay in periods.
    pub delay: usize,
}

impl Default for DeploySetup {
    fn default() -> Self {
        Self {
            model: None,
            reference: BuiltReference::Signal(RefSignal::Zero),
            sensor: SensorConfig::default(),
            estimator: None,
            actuator: ActuatorConfig::default(),
            hold: 1,
            delay: 0,
        }
    }
}

impl DeploySetup {
    /// Whether every stage is at its default: runs then take the ideal loop.
    pub fn is_ideal(&self) -> bool {
        self.model.is_none()
            && matches!(self.reference, BuiltReference::Signal(RefSignal::Zero))
            && self.sensor.is_exact()
            && self.estimator.is_none()
            && self.actuator.is_ideal()
            && self.hold == 1
            && self.delay == 0
    }

    /// The controller period ts for steps of dt.
    pub fn ts(&self, dt: f64) -> f64 {
        self.hold as f64 * dt
    }

    /// The stages as the simulator takes them, with `plant` as the model by default.
    pub fn deployment<'a>(
        &'a self,
        plant: &'a BuiltPlant,
    ) -> Deployment<&'a BuiltPlant, &'a BuiltReference> {
        Deployment {
            model: self.model.as_ref().unwrap_or(plant),
            reference: &self.reference,
            sensor: self.sensor,
            estimator: self.estimator,
            actuator: self.actuator,
            hold: self.hold,
            delay: self.delay,
        }
    }
}

/// The deployed-loop keys of a scenario file, as written.
pub(crate) struct DeployKeys<'a> {
    pub model: Option<&'a PlantSpec>,
    pub control: Option<&'a ControlSpec>,
    pub sensor: Option<&'a SensorSpec>,
    pub estimator: Option<&'a EstimatorSpec>,
    pub actuator: Option<&'a ActuatorConfig>,
    pub reference: Option<&'a ReferenceSpec>,
}

/// The most periods of delay accepted.
pub const MAX_DELAY: usize = 10_000;

type KeyErr = (String, String);

fn err(key: &str, message: impl Into<String>) -> KeyErr {
    (key.to_string(), message.into())
}

fn finite(key: &str, v: f64) -> Result<f64, KeyErr> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(err(key, format!("{} must be finite", leaf(key))))
    }
}

fn non_negative(key: &str, v: f64) -> Result<f64, KeyErr> {
    if finite(key, v)? >= 0.0 {
        Ok(v)
    } else {
        Err(err(key, format!("{} must be >= 0, got {v}", leaf(key))))
    }
}

fn positive(key: &str, v: f64) -> Result<f64, KeyErr> {
    if finite(key, v)? > 0.0 {
        Ok(v)
    } else {
        Err(err(key, format!("{} must be > 0, got {v}", leaf(key))))
    }
}

fn leaf(key: &str) -> &str {
    key.rsplit('.').next().unwrap_or(key)
}

/// Validates the deployed-loop keys for a plant of `order` on the grid of `sim`.
pub(crate) fn build(
    keys: &DeployKeys<'_>,
    order: Order,
    sim: &SimConfig,
) -> Result<DeploySetup, KeyErr> {
    let (hold, delay) = control(keys.control, sim)?;
    let model = match keys.model {
        None => None,
        Some(spec) => {
            let m = build_plant_in(spec, "model")?;
            if m.order() != order {
                return Err(err(
                    "model.kind",
                    "the model must have the plant's order (a first-order model for a first-order plant, a second-order one otherwise)",
                ));
            }
            Some(m)
        }
    };
    let sensor = match keys.sensor {
        None => SensorConfig::default(),
        Some(s) => SensorConfig {
            position: channel(&s.position, "sensor.position")?,
            velocity: channel(&s.velocity, "sensor.velocity")?,
            seed: s.seed,
        },
    };
    let ts = hold as f64 * sim.dt;
    let estimator = match keys.estimator {
        None => None,
        Some(spec) => {
            if order == Order::First {
                return Err(err(
                    "estimator",
                    "a first-order plant has no e2 to estimate; remove [estimator]",
                ));
            }
            if !sensor.velocity.is_exact() {
                return Err(err(
                    "sensor.velocity",
                    "the velocity channel is not read when [estimator] estimates e2; remove sensor.velocity",
                ));
            }
            Some(estimator(spec, ts)?)
        }
    };
    let actuator = match keys.actuator {
        None => ActuatorConfig::default(),
        Some(a) => {
            if let Some(r) = a.rate_limit {
                positive("actuator.rate_limit", r)?;
            }
            non_negative("actuator.time_constant", a.time_constant)?;
            *a
        }
    };
    let reference = match keys.reference {
        None => BuiltReference::Signal(RefSignal::Zero),
        Some(spec) => reference(spec)?,
    };
    Ok(DeploySetup {
        model,
        reference,
        sensor,
        estimator,
        actuator,
        hold,
        delay,
    })
}

/// (ts / dt, delay) from `[control]`.
fn control(spec: Option<&ControlSpec>, sim: &SimConfig) -> Result<(usize, usize), KeyErr> {
    let Some(c) = spec else {
        return Ok((1, 0));
    };
    let hold = match c.ts {
        None => 1,
        Some(ts) => {
            positive("control.ts", ts)?;
            if ts > sim.t_end {
                return Err(err(
                    "control.ts",
                    format!("ts = {ts} must not exceed sim.t_end = {}", sim.t_end),
                ));
            }
            let ratio = ts / sim.dt;
            let n = ratio.round();
            if n < 1.0 || (ratio - n).abs() > 1e-9 * n.max(1.0) {
                return Err(err(
                    "control.ts",
                    format!(
                        "ts = {ts} must be a whole multiple of sim.dt = {} (ts / dt = {ratio})",
                        sim.dt
                    ),
                ));
            }
            n as usize
        }
    };
    if c.delay > MAX_DELAY {
        return Err(err(
            "control.delay",
            format!("delay must be at most {MAX_DELAY} periods, got {}", c.delay),
        ));
    }
    Ok((hold, c.delay))
}

fn channel(c: &Channel, key: &str) -> Result<Channel, KeyErr> {
    match c.noise {
        Noise::None => {}
        Noise::Gaussian { std } => {
            non_negative(&format!("{key}.noise.std"), std)?;
        }
        Noise::Uniform { bound } => {
            non_negative(&format!("{key}.noise.bound"), bound)?;
        }
    }
    non_negative(&format!("{key}.quantum"), c.quantum)?;
    finite(&format!("{key}.bias"), c.bias)?;
    Ok(*c)
}

fn estimator(spec: &EstimatorSpec, ts: f64) -> Result<Estimator<f64>, KeyErr> {
    match spec {
        EstimatorSpec::Levant {
            order,
            lipschitz,
            lambda,
        } => {
            let n = match order {
                1 => DiffOrder::First,
                2 => DiffOrder::Second,
                _ => {
                    return Err(err(
                        "estimator.order",
                        format!("order must be 1 or 2, got {order}"),
                    ));
                }
            };
            positive("estimator.lipschitz", *lipschitz)?;
            let mut cfg = DifferentiatorConfig::levant(n, *lipschitz, ts);
            if let Some(l) = lambda {
                let want = usize::from(*order) + 1;
                if l.len() != want {
                    return Err(err(
                        "estimator.lambda",
                        format!(
                            "an order-{order} differentiator takes {want} lambdas (highest first), got {}",
                            l.len()
                        ),
                    ));
                }
                for (slot, v) in cfg.lambda.iter_mut().zip(l) {
                    *slot = positive("estimator.lambda", *v)?;
                }
            }
            cfg.build()
                .map(Estimator::Levant)
                .map_err(|e| err("estimator", e.to_string()))
        }
        EstimatorSpec::HighGain { eps } => {
            positive("estimator.eps", *eps)?;
            HighGainObserver::new(*eps, ts)
                .map(Estimator::HighGain)
                .map_err(|e| err("estimator", e.to_string()))
        }
    }
}

pub(crate) fn reference(spec: &ReferenceSpec) -> Result<BuiltReference, KeyErr> {
    let f = |name: &str, v: f64| finite(&format!("reference.{name}"), v);
    Ok(BuiltReference::Signal(match spec {
        ReferenceSpec::Step { t0, before, after } => RefSignal::Step {
            t0: f("t0", *t0)?,
            before: f("before", *before)?,
            after: f("after", *after)?,
        },
        ReferenceSpec::Sine {
            amplitude,
            omega,
            phase,
            offset,
        } => RefSignal::Sine {
            amplitude: f("amplitude", *amplitude)?,
            omega: f("omega", *omega)?,
            phase: f("phase", *phase)?,
            offset: f("offset", *offset)?,
        },
        ReferenceSpec::PointToPoint { t0, t1, from, to } => {
            if !(f("t1", *t1)? > f("t0", *t0)?) {
                return Err(err(
                    "reference.t1",
                    format!("t1 must be > t0 = {t0}, got {t1}"),
                ));
            }
            RefSignal::PointToPoint {
                t0: *t0,
                t1: *t1,
                from: f("from", *from)?,
                to: f("to", *to)?,
            }
        }
        ReferenceSpec::Expr { r, dr, ddr, params } => {
            let e = ExprReference::new(r, dr, ddr, params)?;
            let v = e.eval(0.0);
            for (k, name) in v.iter().zip(["r", "dr", "ddr"]) {
                if !k.is_finite() {
                    return Err(err(
                        &format!("reference.{name}"),
                        format!("{name} is not finite ({k}) at t = 0"),
                    ));
                }
            }
            return Ok(BuiltReference::Expr(Box::new(e)));
        }
    }))
}

impl Scenario {
    /// [`Scenario::simulate`] through the deployed loop (`simulate_deployed_into`),
    /// whatever the stages: with all at their defaults it gives the ideal loop's rows.
    pub fn simulate_deployed<C, R>(&self, law: &C, signal: &Signal, x0: State, rec: &mut R) -> Stop
    where
        C: Controller<f64>,
        R: Recorder,
    {
        self.simulate_deployed_on(&self.plant, law, signal, x0, rec)
    }

    /// The deployed loop on `plant` (e.g. one with drawn parameters) while the
    /// controller keeps this scenario's model (`[model]`, else the scenario's own plant).
    pub fn simulate_deployed_on<C, R>(
        &self,
        plant: &BuiltPlant,
        law: &C,
        signal: &Signal,
        x0: State,
        rec: &mut R,
    ) -> Stop
    where
        C: Controller<f64>,
        R: Recorder,
    {
        self.simulate_varied(plant, self.deploy.hold, law, signal, x0, rec)
    }

    /// [`Scenario::simulate_deployed_on`] with the controller period `hold` steps of dt
    /// (a draw of `[uncertainty] ts`).
    pub fn simulate_varied<C, R>(
        &self,
        plant: &BuiltPlant,
        hold: usize,
        law: &C,
        signal: &Signal,
        x0: State,
        rec: &mut R,
    ) -> Stop
    where
        C: Controller<f64>,
        R: Recorder,
    {
        let (sim, ppf) = (&self.sim, &self.ppf);
        let mut dep = self.deploy.deployment(&self.plant);
        dep.hold = hold.max(1);
        match signal.as_sine() {
            Some(s) => simulate_deployed_into(plant, &dep, law, ppf, &s, x0, sim, rec),
            None => simulate_deployed_into(plant, &dep, law, ppf, signal, x0, sim, rec),
        }
    }

    /// Simulates `law` at a point of the uncertainty box: the plant with `params`
    /// replaced and the controller period `hold` (steps of dt; `None`: the scenario's),
    /// the controller keeping its model. Without an `[uncertainty]` box it is
    /// [`Scenario::simulate`]. A plant that cannot be built with `params` stops the run
    /// at once as non-finite.
    pub fn simulate_in_box<C, R>(
        &self,
        (params, hold): (&[(String, f64)], Option<usize>),
        law: &C,
        signal: &Signal,
        x0: State,
        rec: &mut R,
    ) -> Stop
    where
        C: Controller<f64>,
        R: Recorder,
    {
        if self.uncertainty.is_empty() {
            return self.simulate(law, signal, x0, rec);
        }
        match self.plant_with(params) {
            Ok(plant) => {
                let h = hold.unwrap_or(self.deploy.hold);
                self.simulate_varied(&plant, h, law, signal, x0, rec)
            }
            Err(_) => Stop::NonFinite { t: 0.0 },
        }
    }

    /// This scenario's plant with the parameters `params` (name, value) replaced: only
    /// expression plants have named parameters; an unknown name is an error.
    pub fn plant_with(&self, params: &[(String, f64)]) -> Result<BuiltPlant, String> {
        if params.is_empty() {
            return Ok(self.plant.clone());
        }
        let mut spec = self.plant_spec.clone();
        let table = match &mut spec {
            PlantSpec::FirstOrder { params, .. } | PlantSpec::SecondOrder { params, .. } => params,
            PlantSpec::Integrator | PlantSpec::Oscillator { .. } => {
                return Err(
                    "only expression plants (first_order, second_order) have named parameters"
                        .into(),
                );
            }
        };
        for (name, v) in params {
            match table.get_mut(name) {
                Some(slot) => *slot = *v,
                None => {
                    return Err(format!(
                        "the plant has no parameter `{name}` in [plant.params]"
                    ));
                }
            }
        }
        build_plant_in(&spec, "plant").map_err(|(k, m)| format!("{k}: {m}"))
    }
}
