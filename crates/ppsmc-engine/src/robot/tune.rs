//! `ppsmc tune ROBOT.toml`: per-joint tuning in decoupled coordinates (docs/robots.md,
//! "Checking, tuning and falsifying a robot").
//!
//! Joint i is the scalar loop of [`super::analysis`] (the stand-in double integrator
//! with d_max = D_i, the bound on |delta_i| of the template controller); the scalar
//! tune ([`crate::tune`]) finds its gains with the template's law only, at
//! |u_i| <= a command budget: the template's certified U_i at first. The tuned robot
//! file is then judged by the robot check; when its torque bound T_i exceeds u_max,i
//! every budget is scaled by min_i(u_max,i / T_i) (x 0.95) and the joints are tuned
//! again, at most [`ROUNDS`] rounds. Under model mismatch D_i depends on the gains:
//! each round takes D_i from the previous round's closed fixed point (twice the last
//! finite D when it did not close).

use super::analysis::{initial_errors, joint_scenario, nth, robot_conditions};
use super::build::{JointSetup, RobotScenario, RobotSetups};
use super::{PerJoint, RobotCheck, RobotControllerSpec, RobotFile};
use crate::tune::{TuneOptions, tune};
use indexmap::IndexMap;
use ppsmc_core::prelude::*;
use serde::Serialize;

/// Rounds of tuning at most.
pub const ROUNDS: usize = 3;

/// One joint's tuning in the last round.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointTune {
    /// The joint.
    pub joint: String,
    /// The bound on |delta_i| it was tuned for.
    pub d_bound: f64,
    /// The command budget |u_i| <= this (None: none).
    pub u_budget: Option<f64>,
    /// Whether the scalar tune found a design at the budget.
    pub met_limit: bool,
    /// Its objective (IAE or J_u of the scalar nominal runs).
    pub objective: f64,
    /// c, k0, k1, eps, inner law of the tuned joint.
    pub c: f64,
    /// The tuned gain.
    pub gain: HybridGainConfig<f64>,
}

/// The result of `tune` on a robot scenario.
#[derive(Debug, Clone)]
pub struct RobotTune {
    /// The template controller's key.
    pub template: String,
    /// The tuned file (one controller, `tuned`).
    pub file: RobotFile,
    /// The joints of the last round.
    pub joints: Vec<JointTune>,
    /// Rounds run.
    pub rounds: usize,
    /// The check of the tuned file (conditions only, no simulation).
    pub check: RobotCheck,
}

/// What can go wrong.
#[derive(Debug, thiserror::Error)]
pub enum RobotTuneError {
    /// Nothing to tune.
    #[error("scenario `{0}` has no PPF-aware controller to tune (ppf_barrier or ppf_as_written)")]
    NoTemplate(String),
    /// No finite bound on delta.
    #[error("no finite bound on the effective disturbance of joint {0}: {1}")]
    NoBound(String, &'static str),
}

impl From<RobotTuneError> for crate::Error {
    fn from(e: RobotTuneError) -> Self {
        crate::Error::Failed(e.to_string())
    }
}

/// D_i and the U_i of the controller `key` as the check gives them (None: unbounded).
fn bounds_of(chk: &RobotCheck, key: &str) -> Option<(Vec<f64>, Vec<f64>)> {
    let c = chk.controllers.iter().find(|c| c.key == key)?;
    let closed = c.joints.iter().all(|j| j.delta_bound.is_finite());
    let d: Vec<f64> = if closed {
        c.joints.iter().map(|j| j.delta_bound).collect()
    } else {
        let last = c
            .delta
            .history
            .iter()
            .rev()
            .find(|h| h.d.iter().all(|x| x.is_finite()))?;
        last.d.iter().map(|x| 2.0 * x).collect()
    };
    let u = c
        .joints
        .iter()
        .map(|j| j.certs.iter().map(|x| x.u).fold(0.0, f64::max))
        .collect();
    Some((d, u))
}

/// The tuned controller of joints `tuned` (c, gain) on the template `spec`.
fn tuned_spec(spec: &RobotControllerSpec, tuned: &[JointTune]) -> RobotControllerSpec {
    RobotControllerSpec {
        law: spec.law,
        label: Some(format!("{} (tuned per joint)", spec.law.name())),
        c: PerJoint::Each(tuned.iter().map(|j| j.c).collect()),
        gain: PerJoint::Each(tuned.iter().map(|j| j.gain).collect()),
        sign: spec.sign.clone(),
        u_max: spec.u_max.clone(),
    }
}

/// One round: every joint tuned at bound d_i and budget u_i.
fn round<B, const N: usize>(
    scn: &RobotScenario,
    s: &JointSetup<B, N>,
    spec: &RobotControllerSpec,
    (d, budget): (&[f64], &[Option<f64>]),
    o: &TuneOptions,
) -> Result<Vec<JointTune>, crate::Error> {
    let mismatch = s.effective_bound.is_none();
    let mut out = Vec::with_capacity(N);
    for i in 0..N {
        let e0 = initial_errors(s, i);
        let di = d.get(i).copied().unwrap_or(f64::INFINITY);
        if !di.is_finite() {
            return Err(
                RobotTuneError::NoBound(scn.joint_names[i].clone(), "D is unbounded").into(),
            );
        }
        let (jscn, jfile) = joint_scenario(&scn.file, spec, i, &e0, di, mismatch)?;
        let mut jo = o.clone();
        jo.u_max = budget.get(i).copied().flatten();
        jo.only_law = Some(spec.law);
        let t = tune(&jscn, &jfile, &jo)?;
        let tmpl_gain = nth(&spec.gain, i)
            .ok_or_else(|| crate::Error::Failed(format!("no gain for joint {}", i + 1)))?;
        let g = t.spec.gain;
        let k0 = match g.k0 {
            crate::scenario::K0Spec::Value(v) => v,
            crate::scenario::K0Spec::Guideline { guideline } => guideline * di,
        };
        out.push(JointTune {
            joint: scn.joint_names[i].clone(),
            d_bound: di,
            u_budget: jo.u_max,
            met_limit: t.met_limit,
            objective: t.objective_value,
            c: t.spec.c.unwrap_or_else(|| nth(&spec.c, i).unwrap_or(1.0)),
            gain: if t.met_limit {
                HybridGainConfig {
                    k0,
                    k1: g.k1,
                    gamma: g.gamma,
                    eps0: g.eps0,
                    eps: g.eps,
                    inner: g.inner,
                }
            } else {
                tmpl_gain
            },
        });
    }
    Ok(out)
}

/// The tuned file: the source with the one controller `tuned`.
fn tuned_file(src: &RobotFile, spec: RobotControllerSpec, template: &str) -> RobotFile {
    let mut f = src.clone();
    if !f.name.ends_with("-tuned") {
        f.name = format!("{}-tuned", src.name);
    }
    f.description = format!(
        "Tuned per joint by `ppsmc tune` from controller `{template}` of {}",
        src.name
    );
    f.controllers = IndexMap::from([("tuned".to_string(), spec)]);
    f
}

/// Tunes the first PPF-aware controller of `scn` per joint (see the module docs).
pub fn tune_robot(scn: &RobotScenario, o: &TuneOptions) -> Result<RobotTune, crate::Error> {
    let (key, spec) = scn
        .file
        .controllers
        .iter()
        .find(|(_, c)| c.law != LawKind::NonPpf)
        .ok_or_else(|| RobotTuneError::NoTemplate(scn.name.clone()))?;
    let chk = robot_conditions(scn)?;
    let (mut d, u) = bounds_of(&chk, key).ok_or(RobotTuneError::NoBound(
        "(any)".into(),
        "the template's fixed point gave none",
    ))?;
    let mut budget: Vec<Option<f64>> = u.iter().map(|x| x.is_finite().then_some(*x)).collect();
    let mut last = None;
    for r in 1..=ROUNDS {
        let joints = match &scn.setups {
            RobotSetups::Arm(s) => round(scn, s, spec, (&d, &budget), o)?,
            RobotSetups::Quad(s) => round(scn, s, spec, (&d, &budget), o)?,
            RobotSetups::Expr1(s) => round(scn, s, spec, (&d, &budget), o)?,
            RobotSetups::Expr2(s) => round(scn, s, spec, (&d, &budget), o)?,
            RobotSetups::Expr3(s) => round(scn, s, spec, (&d, &budget), o)?,
        };
        let file = tuned_file(&scn.file, tuned_spec(spec, &joints), key);
        let text = toml::to_string(&file).map_err(|e| crate::Error::Failed(e.to_string()))?;
        let tuned = RobotScenario::from_text(&text, &file.name)?;
        let check = robot_conditions(&tuned)?;
        let ok = check.exit_code() == 0;
        let c = check.controllers.first();
        // Scale the budgets down by the worst torque excess.
        let scale = c.map_or(1.0, |c| {
            c.torque
                .iter()
                .fold(1.0_f64, |a, t| match (t.lhs.value, t.rhs.value) {
                    (Some(l), Some(r)) if l > r => a.min(0.95 * r / l),
                    _ => a,
                })
        });
        let next = bounds_of(&check, "tuned");
        last = Some(RobotTune {
            template: key.clone(),
            file,
            joints,
            rounds: r,
            check,
        });
        if ok {
            break;
        }
        if let Some((dn, _)) = next {
            if scn_mismatch(scn) {
                d = dn;
            }
        }
        budget = budget.iter().map(|b| b.map(|x| x * scale)).collect();
    }
    last.ok_or_else(|| crate::Error::Failed("no tuning round ran".into()))
}

fn scn_mismatch(scn: &RobotScenario) -> bool {
    match &scn.setups {
        RobotSetups::Arm(s) => s.effective_bound.is_none(),
        _ => true,
    }
}
