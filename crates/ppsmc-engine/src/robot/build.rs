//! Validation: a [`RobotFile`] into a [`RobotScenario`] holding only built values.

use super::expr::{ExprBody, ExprRobotSpec, MAX_JOINTS};
use super::{InitialSpec, PerJoint, RobotControllerSpec, RobotFile, RobotSpec};
use crate::scenario::deploy::{BuiltReference, reference};
use crate::scenario::{ScenarioError, cfg_err, line_of, signal};
use ppsmc_core::multi::ComputedTorque;
use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::*;
use ppsmc_sim::robot::{JointVec, ParamError, QuadrotorAttitude, RigidBody, TwoLinkArm};

pub(crate) type KeyErr = (String, String);

/// One validated controller of a robot scenario.
#[derive(Debug, Clone)]
pub struct RobotController<B, const N: usize> {
    /// Its key in `[controllers]`.
    pub key: String,
    /// Label for tables and legends.
    pub label: String,
    /// The law run on every joint.
    pub law: LawKind,
    /// The tube half-width eps of each joint's gain (for the reaching time).
    pub eps: [f64; N],
    /// Each joint's switching gain at the tube's edge, k0_i |sgn_i(eps_i)|: outside
    /// the tube the law's switching term is at least this (G >= k0 and every sign
    /// function grows with |s|).
    pub switching: [f64; N],
    /// The per-joint laws with computed torque on the nominal model.
    pub ctl: ComputedTorque<f64, ExpPpf<f64>, B, N>,
}

/// The built parts of a robot scenario with N joints on a plant of type `B`.
pub struct JointSetup<B, const N: usize> {
    /// The plant.
    pub plant: B,
    /// The controller's nominal model.
    pub model: B,
    /// The performance function of each joint.
    pub ppf: [ExpPpf<f64>; N],
    /// The reference of each joint.
    pub reference: [BuiltReference; N],
    /// The disturbance torque of each joint.
    pub disturbance: [Signal; N],
    /// Initial states (q(0), q'(0)).
    pub initial: Vec<JointVec<N>>,
    /// The controllers.
    pub controllers: Vec<RobotController<B, N>>,
    /// Each joint's bound sup |(M^-1 d)_i| over the workspace when the model is exact
    /// (computed for the two-link arm: [`super::theory`]); `None` otherwise.
    pub effective_bound: Option<[f64; N]>,
}

/// The setups of the built-in robots.
pub enum RobotSetups {
    /// The two-link arm.
    Arm(JointSetup<TwoLinkArm, 2>),
    /// The quadrotor attitude.
    Quad(JointSetup<QuadrotorAttitude, 3>),
    /// An expression robot with one joint.
    Expr1(JointSetup<ExprBody<1>, 1>),
    /// An expression robot with two joints.
    Expr2(JointSetup<ExprBody<2>, 2>),
    /// An expression robot with three joints.
    Expr3(JointSetup<ExprBody<3>, 3>),
}

/// A validated robot scenario.
pub struct RobotScenario {
    /// Its name.
    pub name: String,
    /// What it is.
    pub description: String,
    /// `robot.kind`.
    pub kind: &'static str,
    /// The joints' names.
    pub joint_names: Vec<String>,
    /// Horizon and method.
    pub sim: SimConfig,
    /// The built parts.
    pub setups: RobotSetups,
    /// The file as parsed.
    pub file: RobotFile,
}

impl RobotScenario {
    /// Parses and validates TOML text; errors name the key and its line.
    pub fn from_text(text: &str, source_name: &str) -> Result<Self, ScenarioError> {
        let file = RobotFile::parse(text, source_name)?;
        Self::validate(file).map_err(|(key, message)| {
            super::error_at(
                source_name,
                Some(key.clone()),
                line_of(text, &key),
                &message,
            )
        })
    }

    pub(crate) fn validate(file: RobotFile) -> Result<Self, KeyErr> {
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
                _ => "sim.dt".into(),
            };
            (key, e.to_string())
        })?;
        if sim.steps() > crate::run::MAX_TRACE_STEPS {
            return Err((
                "sim.dt".into(),
                format!(
                    "sim.t_end / sim.dt = {} steps exceeds the {} steps a traced run may have",
                    sim.steps(),
                    crate::run::MAX_TRACE_STEPS
                ),
            ));
        }
        let model_spec = file.model.clone().unwrap_or_else(|| file.robot.clone());
        if model_spec.kind() != file.robot.kind() {
            return Err((
                "model.kind".into(),
                format!(
                    "the model must be of the plant's kind `{}`, got `{}`",
                    file.robot.kind(),
                    model_spec.kind()
                ),
            ));
        }
        let setups = match (&file.robot, &model_spec) {
            (RobotSpec::TwoLinkArm(p), RobotSpec::TwoLinkArm(m)) => {
                let (p, m) = (*p, *m);
                let mut s = joint_setup(
                    &file,
                    TwoLinkArm::new(p).map_err(param("robot"))?,
                    TwoLinkArm::new(m).map_err(param("model"))?,
                    sim.t_end,
                )?;
                if p == m {
                    let d = s.disturbance.each_ref().map(Disturbance::bound);
                    s.effective_bound = Some(super::theory::arm_effective_bound(&s.plant, d));
                }
                RobotSetups::Arm(s)
            }
            (RobotSpec::QuadrotorAttitude(p), RobotSpec::QuadrotorAttitude(m)) => {
                RobotSetups::Quad(joint_setup(
                    &file,
                    QuadrotorAttitude::new(*p).map_err(param("robot"))?,
                    QuadrotorAttitude::new(*m).map_err(param("model"))?,
                    sim.t_end,
                )?)
            }
            (RobotSpec::Expression(p), RobotSpec::Expression(m)) => expr_setups(&file, p, m, &sim)?,
            _ => {
                return Err((
                    "model.kind".into(),
                    "the model must be of the plant's kind".into(),
                ));
            }
        };
        Ok(Self {
            name: file.name.clone(),
            description: file.description.clone(),
            kind: file.robot.kind(),
            joint_names: file
                .robot
                .joint_names()
                .iter()
                .map(|s| s.to_string())
                .collect(),
            sim,
            setups,
            file,
        })
    }
}

/// The setup of an expression robot: `joints` dispatched to the const generic N.
fn expr_setups(
    file: &RobotFile,
    p: &ExprRobotSpec,
    m: &ExprRobotSpec,
    sim: &SimConfig,
) -> Result<RobotSetups, KeyErr> {
    if m.joints != p.joints {
        return Err((
            "model.joints".into(),
            format!(
                "the model must have the plant's {} joints, got {}",
                p.joints, m.joints
            ),
        ));
    }
    Ok(match p.joints {
        1 => RobotSetups::Expr1(expr_setup(file, p, m, sim)?),
        2 => RobotSetups::Expr2(expr_setup(file, p, m, sim)?),
        3 => RobotSetups::Expr3(expr_setup(file, p, m, sim)?),
        n => {
            return Err((
                "robot.joints".into(),
                format!("joints must be 1 to {MAX_JOINTS}, got {n}"),
            ));
        }
    })
}

fn expr_setup<const N: usize>(
    file: &RobotFile,
    p: &ExprRobotSpec,
    m: &ExprRobotSpec,
    sim: &SimConfig,
) -> Result<JointSetup<ExprBody<N>, N>, KeyErr> {
    let plant = ExprBody::<N>::new(p, "robot")?;
    let model = if file.model.is_some() {
        ExprBody::<N>::new(m, "model")?
    } else {
        plant.clone()
    };
    let s = joint_setup(file, plant, model, sim.t_end)?;
    for (k, (q, qd)) in s.initial.iter().enumerate() {
        s.plant.check_at(q, qd, k, "robot")?;
        if file.model.is_some() {
            s.model.check_at(q, qd, k, "model")?;
        }
    }
    Ok(s)
}

/// A model parameter's error, keyed in `table` (`robot` or `model`).
fn param(table: &'static str) -> impl Fn(ParamError) -> KeyErr {
    move |e| (format!("{table}.{}", e.field), e.to_string())
}

/// The key of joint i's entry of a per-joint key: `key` for one value, `key.i` for an
/// array.
fn joint_key<T>(v: &PerJoint<T>, key: &str, i: usize) -> String {
    match v {
        PerJoint::One(_) => key.to_string(),
        PerJoint::Each(_) => format!("{key}.{i}"),
    }
}

/// Re-roots an error key of `table` (`reference.t0`) at `root` (`reference.1.t0`).
fn reroot((key, msg): KeyErr, table: &str, root: &str) -> KeyErr {
    let key = match key.strip_prefix(table) {
        Some(rest) => format!("{root}{rest}"),
        None => key,
    };
    (key, msg)
}

fn joint_setup<B: RigidBody<f64, N> + Clone, const N: usize>(
    file: &RobotFile,
    plant: B,
    model: B,
    t_end: f64,
) -> Result<JointSetup<B, N>, KeyErr> {
    let ppf_cfg: [ExpPpfConfig<f64>; N] = file.ppf.joints("ppf")?;
    let mut ppf = Vec::with_capacity(N);
    for (i, c) in ppf_cfg.iter().enumerate() {
        let key = joint_key(&file.ppf, "ppf", i);
        ppf.push(ExpPpf::new(*c).map_err(|e| cfg_err(e, &key))?);
    }
    let ppf: [ExpPpf<f64>; N] = ppf
        .try_into()
        .map_err(|_| ("ppf".to_string(), String::new()))?;
    let zero_ref = PerJoint::One(crate::scenario::ReferenceSpec::Step {
        t0: 0.0,
        before: 0.0,
        after: 0.0,
    });
    let refs_spec = file.reference.as_ref().unwrap_or(&zero_ref);
    let mut refs = Vec::with_capacity(N);
    for (i, r) in refs_spec.joints::<N>("reference")?.iter().enumerate() {
        let root = joint_key(refs_spec, "reference", i);
        refs.push(reference(r).map_err(|e| reroot(e, "reference", &root))?);
    }
    let reference: [BuiltReference; N] = refs
        .try_into()
        .map_err(|_| ("reference".to_string(), String::new()))?;
    let none = PerJoint::One(crate::scenario::SignalSpec::None);
    let dist_spec = file.disturbance.as_ref().unwrap_or(&none);
    let mut dist = Vec::with_capacity(N);
    for (i, d) in dist_spec.joints::<N>("disturbance")?.iter().enumerate() {
        dist.push(signal(d, &joint_key(dist_spec, "disturbance", i), t_end)?);
    }
    let disturbance: [Signal; N] = dist
        .try_into()
        .map_err(|_| ("disturbance".to_string(), String::new()))?;
    let initial = file
        .initial
        .iter()
        .enumerate()
        .map(|(k, ic)| initial_state(ic, k, &ppf, &reference))
        .collect::<Result<Vec<_>, _>>()?;
    if initial.is_empty() {
        return Err((
            "initial".into(),
            "at least one [[initial]] is needed".into(),
        ));
    }
    if file.controllers.is_empty() {
        return Err((
            "controllers".into(),
            "at least one controller is needed".into(),
        ));
    }
    let controllers = file
        .controllers
        .iter()
        .map(|(key, spec)| controller(key, spec, &ppf, &model))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(JointSetup {
        plant,
        model,
        ppf,
        reference,
        disturbance,
        initial,
        controllers,
        effective_bound: None,
    })
}

fn initial_state<const N: usize>(
    ic: &InitialSpec,
    k: usize,
    ppf: &[ExpPpf<f64>; N],
    reference: &[BuiltReference; N],
) -> Result<JointVec<N>, KeyErr> {
    let arr = |v: &[f64], name: &str, default_zero: bool| -> Result<[f64; N], KeyErr> {
        let key = format!("initial.{k}.{name}");
        if v.is_empty() && default_zero {
            return Ok([0.0; N]);
        }
        if v.iter().any(|x| !x.is_finite()) {
            return Err((key, format!("{name} must be finite")));
        }
        v.try_into().map_err(|_| {
            (
                key,
                format!("{name} needs one value per joint ({N}), got {}", v.len()),
            )
        })
    };
    let q = arr(&ic.q, "q", false)?;
    let qd = arr(&ic.qd, "qd", true)?;
    for (i, ((qi, p), r)) in q.iter().zip(ppf).zip(reference).enumerate() {
        let e = qi - r.eval(0.0)[0];
        let rho0 = p.rho(0.0);
        if !(e.abs() < rho0) {
            return Err((
                format!("initial.{k}.q"),
                format!(
                    "joint {}: |q(0) - q_d(0)| = {} must be < rho0 = {rho0} (inside the envelope)",
                    i + 1,
                    e.abs()
                ),
            ));
        }
    }
    Ok((q, qd))
}

fn controller<B: RigidBody<f64, N> + Clone, const N: usize>(
    key: &str,
    spec: &RobotControllerSpec,
    ppf: &[ExpPpf<f64>; N],
    model: &B,
) -> Result<RobotController<B, N>, KeyErr> {
    let root = format!("controllers.{key}");
    if spec.law == LawKind::FirstOrderPpf {
        return Err((
            format!("{root}.law"),
            "first_order_ppf needs a first-order plant; a robot's joints are second order (use ppf_barrier, ppf_as_written or non_ppf)".into(),
        ));
    }
    let c: [f64; N] = spec.c.joints(&format!("{root}.c"))?;
    let gain: [HybridGainConfig<f64>; N] = spec.gain.joints(&format!("{root}.gain"))?;
    let sign: [SignFn<f64>; N] = spec.sign.joints(&format!("{root}.sign"))?;
    let u_max: [Option<f64>; N] = match &spec.u_max {
        None => [None; N],
        Some(u) => u.joints::<N>(&format!("{root}.u_max"))?.map(Some),
    };
    for (i, u) in u_max.iter().enumerate() {
        if let Some(u) = u
            && !(u.is_finite() && *u > 0.0)
        {
            return Err((
                format!("{root}.u_max"),
                format!("u_max must be finite and > 0, got {u} (joint {})", i + 1),
            ));
        }
    }
    let mut laws = Vec::with_capacity(N);
    for i in 0..N {
        let cfg = LawConfig::new(gain[i]).with_sign(sign[i]);
        let law = Law::new(spec.law, ppf[i], c[i], cfg).map_err(|e| {
            let (k, m) = cfg_err(e, &root);
            (k, format!("{m} (joint {})", i + 1))
        })?;
        laws.push(law);
    }
    let laws = laws.try_into().map_err(|_| (root.clone(), String::new()))?;
    let ctl = ComputedTorque::new(laws, model.clone(), u_max).map_err(|e| {
        (
            format!("{root}.u_max"),
            format!("u_max {}", e.constraint.describe()),
        )
    })?;
    Ok(RobotController {
        key: key.to_string(),
        label: spec.label.clone().unwrap_or_else(|| key.to_string()),
        law: spec.law,
        eps: gain.map(|g| g.eps),
        switching: core::array::from_fn(|i| gain[i].k0 * sign[i].eval(gain[i].eps).abs()),
        ctl,
    })
}
