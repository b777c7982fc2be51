//! Robot scenario files (issue 14): a multi-DOF Euler-Lagrange plant (`[robot]`), the
//! controller's nominal model (`[model]`, default: the plant), per-joint performance
//! functions, references and disturbances, and per-joint prescribed-performance laws
//! with computed torque (`[controllers.NAME]`). A file is a robot scenario when it has
//! a top-level `[robot]` table ([`is_robot_text`]). Semantics: `docs/robots.md`.
//!
//! Every per-joint key takes one value for every joint or an array with one value per
//! joint: `c = 2.0` or `c = [2.0, 3.0]`; `[ppf]` or `[[ppf]]`.

mod analysis;
mod build;
pub mod expr;
mod falsify;
mod run;
pub mod sweep;
mod sweep_out;
pub mod theory;
mod tune;
pub mod workspace;

pub use analysis::{
    ControllerCheck, DeltaFacts, FixedPointStep, JointAnalysis, JointCert, Measured, RobotCheck,
    check_robot, joint_scenario, robot_conditions,
};
pub use build::{JointSetup, RobotController, RobotScenario, RobotSetups};
pub use falsify::{
    RobotCase, RobotFalsifyOptions, RobotFalsifyReport, RobotMonteCarlo, falsify_robot,
    reproducing_robot_file,
};
pub use run::{RobotMetricsFile, RobotOutput, RobotRun, RobotRunMetrics, run_robot};
pub use sweep::{RobotSweep, is_robot_sweep};
pub use sweep_out::{RobotSummary, RobotSweepReport, run_robot_sweep, runs_csv};
pub use tune::{JointTune, ROUNDS, RobotTune, RobotTuneError, tune_robot};

use crate::scenario::{ReferenceSpec, ScenarioError, SignalSpec, locate_error};
use indexmap::IndexMap;
use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::Integrator;
use ppsmc_sim::robot::{QuadrotorParams, TwoLinkArmParams};
use serde::{Deserialize, Serialize};

/// A robot scenario file as written.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotFile {
    /// Scenario name (names the default output folder `results/<name>`).
    pub name: String,
    /// What the scenario is.
    #[serde(default)]
    pub description: String,
    /// The plant.
    pub robot: RobotSpec,
    /// The controller's nominal model (default: the plant), same form as `[robot]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<RobotSpec>,
    /// Horizon, step and integrator (default RK4).
    #[serde(default)]
    pub sim: RobotSim,
    /// Initial conditions, one run each: `[[initial]]` with `q` (and `qd`, default 0).
    pub initial: Vec<InitialSpec>,
    /// The performance function of each joint's error e_i = q_i - q_d,i.
    pub ppf: PerJoint<ExpPpfConfig<f64>>,
    /// The reference q_d,i(t) of each joint (default 0: regulation to q = 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<PerJoint<ReferenceSpec>>,
    /// The disturbance torque d_i(t) of each joint (default none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub disturbance: Option<PerJoint<SignalSpec>>,
    /// The controllers (at least one), compared on the same plant.
    pub controllers: IndexMap<String, RobotControllerSpec>,
}

/// The plant or the nominal model.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum RobotSpec {
    /// The two-link planar arm (Spong, Hutchinson & Vidyasagar 2006), 2 joints.
    TwoLinkArm(TwoLinkArmParams),
    /// A quadrotor's attitude in ZYX Euler angles (roll, pitch, yaw), 3 joints.
    QuadrotorAttitude(QuadrotorParams),
    /// M, C and G as expression matrices (`joints` = 1 to 3), [`expr`].
    Expression(expr::ExprRobotSpec),
}

impl RobotSpec {
    /// The name used in files (`kind = ...`).
    pub fn kind(&self) -> &'static str {
        match self {
            RobotSpec::TwoLinkArm(_) => "two_link_arm",
            RobotSpec::QuadrotorAttitude(_) => "quadrotor_attitude",
            RobotSpec::Expression(_) => "expression",
        }
    }
    /// The joints' names.
    pub fn joint_names(&self) -> &'static [&'static str] {
        match self {
            RobotSpec::TwoLinkArm(_) => &["q1", "q2"],
            RobotSpec::QuadrotorAttitude(_) => &["roll", "pitch", "yaw"],
            RobotSpec::Expression(e) => {
                const Q: [&str; expr::MAX_JOINTS] = ["q1", "q2", "q3"];
                Q.get(..e.joints).unwrap_or(&Q)
            }
        }
    }
}

/// `[sim]` of a robot scenario: as for scalar scenarios, but RK4 by default.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct RobotSim {
    /// Horizon T, s (default 5).
    pub t_end: f64,
    /// Step dt, s (default 1e-3).
    pub dt: f64,
    /// Integration method (default rk4).
    pub integrator: Integrator,
}

impl Default for RobotSim {
    fn default() -> Self {
        Self {
            t_end: 5.0,
            dt: 1e-3,
            integrator: Integrator::Rk4,
        }
    }
}

/// One initial condition.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct InitialSpec {
    /// Joint positions q(0), one per joint (rad).
    pub q: Vec<f64>,
    /// Joint velocities q'(0) (default 0).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub qd: Vec<f64>,
}

/// One value for every joint, or one per joint. Parsed by shape (an array is one per
/// joint, anything else one for all), so that an error inside a value is reported as
/// that value's own error (an unknown field, a wrong type), with its key.
#[derive(Debug, Clone, Serialize, PartialEq)]
#[serde(untagged)]
pub enum PerJoint<T> {
    /// The same for every joint.
    One(T),
    /// One per joint.
    Each(Vec<T>),
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for PerJoint<T> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::{self, IntoDeserializer as _, value::MapAccessDeserializer};
        struct Shape<T>(std::marker::PhantomData<T>);
        impl<'de, T: Deserialize<'de>> de::Visitor<'de> for Shape<T> {
            type Value = PerJoint<T>;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("one value for every joint, or an array with one value per joint")
            }
            fn visit_seq<A: de::SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = seq.next_element()? {
                    v.push(x);
                }
                Ok(PerJoint::Each(v))
            }
            fn visit_map<A: de::MapAccess<'de>>(self, map: A) -> Result<Self::Value, A::Error> {
                T::deserialize(MapAccessDeserializer::new(map)).map(PerJoint::One)
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Self::Value, E> {
                T::deserialize(v.into_deserializer()).map(PerJoint::One)
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
                T::deserialize(v.into_deserializer()).map(PerJoint::One)
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
                T::deserialize(v.into_deserializer()).map(PerJoint::One)
            }
            fn visit_bool<E: de::Error>(self, v: bool) -> Result<Self::Value, E> {
                T::deserialize(v.into_deserializer()).map(PerJoint::One)
            }
        }
        d.deserialize_any(Shape(std::marker::PhantomData))
    }
}

impl<T: Default> Default for PerJoint<T> {
    fn default() -> Self {
        PerJoint::One(T::default())
    }
}

impl<T: Clone> PerJoint<T> {
    /// The N values, or an error naming `key` when an array has another length.
    pub fn joints<const N: usize>(&self, key: &str) -> Result<[T; N], (String, String)> {
        let v: Vec<T> = match self {
            PerJoint::One(x) => vec![x.clone(); N],
            PerJoint::Each(v) => v.clone(),
        };
        let len = v.len();
        v.try_into().map_err(|_| {
            (
                key.to_string(),
                format!("needs one value per joint ({N}), got {len}"),
            )
        })
    }
}

/// One controller: a scalar law on every joint, then computed torque on the model.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotControllerSpec {
    /// The law on each joint: `ppf_barrier`, `ppf_as_written` or `non_ppf`.
    pub law: LawKind,
    /// Label for tables and legends (default: the key).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    /// Surface slope c_i > 0, 1/s.
    pub c: PerJoint<f64>,
    /// The hybrid gain of each joint (k0 a number).
    pub gain: PerJoint<HybridGainConfig<f64>>,
    /// Sign function of each joint (default hard).
    #[serde(default)]
    pub sign: PerJoint<SignFn<f64>>,
    /// Torque limit |tau_i| <= u_max,i, N m (default none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub u_max: Option<PerJoint<f64>>,
}

/// Whether scenario text is a robot scenario: it parses as TOML with a top-level
/// `robot` key (text that does not parse is left to the scalar parser's messages).
pub fn is_robot_text(text: &str) -> bool {
    text.parse::<toml::Table>()
        .is_ok_and(|t| t.contains_key("robot"))
}

impl RobotFile {
    /// Parses TOML text; `source_name` is used in errors.
    pub fn parse(text: &str, source_name: &str) -> Result<Self, ScenarioError> {
        toml::from_str(text).map_err(|e| {
            let (key, line) = locate_error(text, &e);
            error_at(source_name, key, line, e.message().trim())
        })
    }
}

/// A robot scenario's error at `key` (and `line`) of `source_name`.
pub(crate) fn error_at(
    source_name: &str,
    key: Option<String>,
    line: Option<usize>,
    message: &str,
) -> ScenarioError {
    ScenarioError {
        source_name: source_name.into(),
        key,
        line,
        message: message.to_string(),
    }
}

/// Loads and validates a robot scenario file.
pub fn load(path: &str) -> Result<RobotScenario, ScenarioError> {
    let text = crate::scenario::read_text(path)?;
    RobotScenario::from_text(&text, path)
}
