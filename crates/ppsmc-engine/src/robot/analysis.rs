//! `ppsmc check ROBOT.toml`: the per-joint conditions after computed-torque decoupling
//! (docs/robots.md, "Checking, tuning and falsifying a robot").
//!
//! Joint i's law runs on (e_i, e_i') with f = 0, g = 1, so e_i'' = u_i + delta_i with
//! the effective disturbance delta_i = e_i'' - u_i. With a bound |delta_i| <= D_i the
//! joint is the scalar second-order loop of [`crate::analysis`] with d_max = D_i: every
//! condition and certificate (S, Xi, P, U) of that loop holds for the joint. The scalar
//! analysis has no plant kind for the double integrator; it runs on the oscillator with
//! wn = [`STAND_IN_WN`], zeta = 0, whose drift |wn^2 e1| <= 1e-300 |e1| lies below half
//! an ulp of every command bound it enters (the law cancels it, so the sliding
//! dynamics are the joint's exactly; the command bound is rounded up one ulp for it).
//!
//! D_i:
//! - exact model (`[model]` absent or equal to `[robot]`): delta = M^-1 d while the
//!   torque limit does not act, and D_i = sup_q sum_j |(M^-1)_ij| d_max,j (exact:
//!   [`super::theory`]);
//! - mismatch: delta = M^-1 (M_hat - M) v + M^-1 ((C_hat - C) q' + (G_hat - G) + d),
//!   bounded over the workspace box the certificates allow (q within q_d +- P rho0,
//!   q' within q_d' +- E2, |v_j| <= sup |q_d''| + U_j) by interval arithmetic
//!   ([`super::workspace`]). The box depends on D through the certificates: a
//!   fixed-point iteration (start from the exact-model bound of the plant; certify
//!   with D, bound delta over the certified box, grow D x 1.1 until the bound sup is
//!   <= D) that either closes or is reported as not closed, D unbounded. When it
//!   closes, every trajectory stays in the box certified under D, on which
//!   |delta| <= sup: the conditions are evaluated with D = sup.
//!
//! The torque limit: |tau_i| <= sum_j |M_hat_ij| V_j + |C_hat q'|_i + |G_hat|_i over the
//! same box; when <= u_max,i the limit never acts and the certificates hold under it
//! (`u_bound_within_limit`); otherwise that condition fails with the numbers. The
//! non-PPF baseline has no command bound: its torque is verified by simulation only.
//! The reference's ranges (q_d, q_d', q_d'') are sampled on [`REF_SAMPLES`] points of
//! the horizon (exact for steps).

use super::build::{JointSetup, RobotController, RobotScenario, RobotSetups};
use super::workspace::{ArmBox, arm_bounds};
use super::{PerJoint, RobotControllerSpec, RobotFile, RobotOutput, run_robot};
use crate::analysis::{self, Condition, ConditionId, Facts, Relation, next_up};
use crate::scenario::{
    ControllerSpec, GainSpec, K0Spec, PlantSpec, Scenario, ScenarioError, ScenarioFile, SignalSpec,
};
use indexmap::IndexMap;
use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::*;
use ppsmc_sim::robot::TwoLinkArm;
use serde::Serialize;

/// The natural frequency of the oscillator that stands in for the double integrator.
pub const STAND_IN_WN: f64 = 1e-150;

/// Iterations of the mismatch fixed point.
pub const MAX_ITERATIONS: usize = 40;

/// Growth of D between iterations.
const GROWTH: f64 = 1.1;

/// Points of the horizon at which the references are sampled.
pub const REF_SAMPLES: usize = 2001;

/// One joint's certificate from one initial condition.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct JointCert {
    /// Index of the initial condition.
    pub initial: usize,
    /// (e_i(0), e_i'(0)).
    pub e0: [f64; 2],
    /// S: sup |s_i| (infinite: not bounded).
    pub s: f64,
    /// Xi: sup |xi_i| (barrier law).
    pub xi: f64,
    /// P: sup |e_i|/rho_i (>= 1: the envelope is not certified).
    pub peak: f64,
    /// sup |e_i| over the horizon (P rho0; the non-PPF baseline: max(|e_i(0)|, S/c)).
    pub e1: f64,
    /// sup |e_i'|.
    pub e2: f64,
    /// U: sup |u_i| (the law's output).
    pub u: f64,
}

/// One joint of one controller.
#[derive(Debug, Clone)]
pub struct JointAnalysis {
    /// The joint's name.
    pub joint: String,
    /// The bound D_i on |delta_i| the conditions use (infinite: none).
    pub delta_bound: f64,
    /// The joint's scalar conditions (k0_outer, ..., envelope_certificate per x0).
    pub conditions: Vec<Condition>,
    /// Per initial condition.
    pub certs: Vec<JointCert>,
    /// sup |v_i| = sup |q_d,i''| + max U over the initial conditions.
    pub v: f64,
}

/// How D was found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeltaFacts {
    /// "exact" (exact model, theory.rs), "interval" (mismatch, fixed point) or "none"
    /// (no bound derived for this robot).
    pub method: &'static str,
    /// Iterations of the fixed point (0 for the exact model).
    pub iterations: usize,
    /// Whether it closed (true for the exact model).
    pub closed: bool,
    /// The workspace box of the last iteration (the arm), when one was formed.
    pub workspace: Option<ArmBox>,
    /// sup |tau_i| over the box (None: no bound).
    pub torque_bound: Vec<Option<f64>>,
    /// The fixed point's iterations: the D used and the sup |delta_i| over the box its
    /// certificates give (None: a certificate did not bound the state under that D).
    pub history: Vec<FixedPointStep>,
}

/// One iteration of the mismatch fixed point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FixedPointStep {
    /// The D_i the joints were certified with.
    pub d: Vec<f64>,
    /// sup |delta_i| over the certified workspace box (None: no box).
    pub sup_delta: Option<Vec<f64>>,
}

/// The analysis of one controller.
#[derive(Debug, Clone)]
pub struct ControllerCheck {
    /// Its key.
    pub key: String,
    /// The law.
    pub law: LawKind,
    /// Per joint.
    pub joints: Vec<JointAnalysis>,
    /// The torque-limit condition per joint (PPF-aware laws with u_max).
    pub torque: Vec<Condition>,
    /// How D was found.
    pub delta: DeltaFacts,
}

/// A bound of the check next to what the simulation measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Measured {
    /// The controller's key.
    pub controller: String,
    /// The initial condition.
    pub initial: usize,
    /// The joint.
    pub joint: String,
    /// `delta` (sup |delta_i|), `tau` (sup |tau_unsat,i|) or `J_peak` (sup |e_i|/rho_i).
    pub quantity: &'static str,
    /// The bound (None: none).
    pub bound: Option<f64>,
    /// What the simulation measured (on its grid).
    pub simulated: f64,
    /// Whether a premise fails in this run (the torque limit acted), so that the bound
    /// says nothing.
    pub not_applicable: bool,
    /// simulated > bound while the premises hold.
    pub broken: bool,
}

/// `ppsmc check` of a robot scenario.
#[derive(Debug, Clone)]
pub struct RobotCheck {
    /// The scenario's name.
    pub scenario: String,
    /// `robot.kind`.
    pub robot: &'static str,
    /// The joints' names.
    pub joints: Vec<String>,
    /// Whether the model is the plant.
    pub exact_model: bool,
    /// Per controller.
    pub controllers: Vec<ControllerCheck>,
    /// The bounds next to the simulation (empty without simulation).
    pub measured: Vec<Measured>,
    /// What the bounds assume, and what is verified by simulation only.
    pub assumptions: Vec<String>,
}

impl RobotCheck {
    /// Every condition (joints' then torque), in order.
    pub fn conditions(&self) -> impl Iterator<Item = &Condition> {
        self.controllers.iter().flat_map(|c| {
            c.joints
                .iter()
                .flat_map(|j| j.conditions.iter())
                .chain(c.torque.iter())
        })
    }
    /// 0 when every condition holds and no bound is broken, 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        let ok = self.controllers.iter().all(|c| c.delta.method != "none")
            && self.conditions().all(|c| c.holds)
            && self.measured.iter().all(|m| !m.broken);
        u8::from(!ok)
    }
}

/// Entry i of a per-joint value.
pub(crate) fn nth<T: Clone>(v: &PerJoint<T>, i: usize) -> Option<T> {
    match v {
        PerJoint::One(x) => Some(x.clone()),
        PerJoint::Each(v) => v.get(i).cloned(),
    }
}

/// Joint i's scalar scenario: the stand-in double integrator, joint i's PPF and law
/// (no actuator limit: the limit is on the torque), the joints' initial errors, and
/// d_max = D_i (`d_analysis` = D_i under mismatch, so that it is named d_eff); with
/// the scalar file it was built from.
pub fn joint_scenario(
    file: &RobotFile,
    spec: &RobotControllerSpec,
    i: usize,
    e0: &[[f64; 2]],
    d: f64,
    mismatch: bool,
) -> Result<(Scenario, ScenarioFile), ScenarioError> {
    let name = format!("{}-joint-{}", file.name, i + 1);
    let missing = |key: &str| ScenarioError {
        source_name: name.clone(),
        key: Some(key.into()),
        line: None,
        message: format!("no value for joint {}", i + 1),
    };
    let ppf = nth(&file.ppf, i).ok_or_else(|| missing("ppf"))?;
    let g = nth(&spec.gain, i).ok_or_else(|| missing("gain"))?;
    let sign = nth(&spec.sign, i).ok_or_else(|| missing("sign"))?;
    let c = nth(&spec.c, i).ok_or_else(|| missing("c"))?;
    let ctl = ControllerSpec {
        law: spec.law,
        label: None,
        c: Some(c),
        gain: GainSpec {
            k0: K0Spec::Value(g.k0),
            k1: g.k1,
            gamma: g.gamma,
            eps0: g.eps0,
            eps: g.eps,
            inner: g.inner,
        },
        sign,
        u_max: None,
    };
    let finite = d.is_finite();
    let f = ScenarioFile {
        name: name.clone(),
        description: String::new(),
        allow_infeasible_initial: false,
        plant: PlantSpec::Oscillator {
            wn: STAND_IN_WN,
            zeta: 0.0,
        },
        initial: e0.iter().map(|x| x.to_vec()).collect(),
        disturbance: SignalSpec::Constant {
            value: if finite { d } else { 0.0 },
        },
        ppf,
        sim: SimConfig {
            t_end: file.sim.t_end,
            dt: file.sim.dt,
            integrator: file.sim.integrator,
        },
        controllers: IndexMap::from([("joint".to_string(), ctl)]),
        labels: Default::default(),
        model: None,
        control: None,
        sensor: None,
        estimator: None,
        actuator: None,
        reference: None,
        uncertainty: None,
    };
    let mut scn = Scenario::from_file(f.clone(), None, &name)?;
    if mismatch || !finite {
        scn.d_analysis = Some(d);
    }
    Ok((scn, f))
}

/// The ranges of a reference over the horizon: [min q_d, max q_d], [min q_d', max q_d'],
/// sup |q_d''| (sampled on [`REF_SAMPLES`] points).
fn reference_ranges(
    r: &impl ppsmc_sim::stages::Reference,
    t_end: f64,
) -> ([f64; 2], [f64; 2], f64) {
    let mut q = [f64::INFINITY, f64::NEG_INFINITY];
    let mut qd = q;
    let mut acc = 0.0_f64;
    for k in 0..REF_SAMPLES {
        let t = t_end * k as f64 / (REF_SAMPLES - 1) as f64;
        let [a, b, c] = r.eval(t);
        q = [q[0].min(a), q[1].max(a)];
        qd = [qd[0].min(b), qd[1].max(b)];
        acc = acc.max(c.abs());
    }
    (q, qd, acc)
}

/// Joint i's initial errors (e_i(0), e_i'(0)), one per initial condition.
pub(crate) fn initial_errors<B, const N: usize>(s: &JointSetup<B, N>, i: usize) -> Vec<[f64; 2]> {
    let r0 = s.reference[i].eval(0.0);
    s.initial
        .iter()
        .map(|(q, qd)| [q[i] - r0[0], qd[i] - r0[1]])
        .collect()
}

/// The joints' scalar analyses of controller `ctl` with bounds `d`.
fn joint_analyses<B, const N: usize>(
    scn: &RobotScenario,
    s: &JointSetup<B, N>,
    key: &str,
    d: &[f64; N],
    mismatch: bool,
) -> Result<Vec<JointAnalysis>, crate::Error> {
    let spec = &scn.file.controllers[key];
    let mut out = Vec::with_capacity(N);
    for (i, di) in d.iter().enumerate() {
        let e0 = initial_errors(s, i);
        let (jscn, _) = joint_scenario(&scn.file, spec, i, &e0, *di, mismatch)?;
        let def = &jscn.controllers[0];
        let a = analysis::analyse_controller(&jscn, def)?;
        let joint = scn.joint_names[i].clone();
        let conditions = a
            .conditions
            .into_iter()
            .map(|mut c| {
                c.controller = Some(format!("{key}/{joint}"));
                c
            })
            .collect();
        let (_, _, acc) = reference_ranges(&s.reference[i], scn.sim.t_end);
        let mut certs = Vec::new();
        let mut u_max = 0.0_f64;
        for (k, p) in a.points.iter().enumerate() {
            let bx = analysis::deployed::error_box(&jscn, &p.design, p.x0, &p.cert);
            let [e1, e2, u] = bx.unwrap_or([f64::INFINITY; 3]);
            // One ulp for the stand-in's drift (see the module docs).
            let u = if u.is_finite() {
                next_up(u)
            } else {
                f64::INFINITY
            };
            u_max = u_max.max(u);
            certs.push(JointCert {
                initial: k,
                e0: p.x0,
                s: p.cert.s_bound,
                xi: p.cert.xi_bound,
                peak: p.cert.peak,
                e1,
                e2,
                u,
            });
        }
        out.push(JointAnalysis {
            joint,
            delta_bound: *di,
            conditions,
            certs,
            v: acc + u_max,
        });
    }
    Ok(out)
}

/// The arm's workspace box of the joints' certificates, or None when one is unbounded.
fn arm_box(s: &JointSetup<TwoLinkArm, 2>, joints: &[JointAnalysis], t_end: f64) -> Option<ArmBox> {
    let mut b = ArmBox {
        q: [[0.0; 2]; 2],
        qd: [[0.0; 2]; 2],
        v: [0.0; 2],
        d: s.disturbance.each_ref().map(Disturbance::bound),
    };
    for (i, j) in joints.iter().enumerate().take(2) {
        let (q, qd, _) = reference_ranges(&s.reference[i], t_end);
        let e1 = j.certs.iter().map(|c| c.e1).fold(0.0, f64::max);
        let e2 = j.certs.iter().map(|c| c.e2).fold(0.0, f64::max);
        if !(e1.is_finite() && e2.is_finite() && j.v.is_finite()) {
            return None;
        }
        b.q[i] = [q[0] - e1, q[1] + e1];
        b.qd[i] = [qd[0] - e2, qd[1] + e2];
        b.v[i] = j.v;
    }
    Some(b)
}

/// The torque-limit condition of joint i.
fn torque_condition(key: &str, joint: &str, bound: Option<f64>, u_max: f64) -> Condition {
    let mut c = Condition::new(
        ConditionId::UBoundWithinLimit,
        "docs/robots.md (computed torque: |tau_i| <= sum_j |M_hat_ij| V_j + |C_hat q'|_i + |G_hat|_i over the workspace box)",
        ("T (bound on |tau_i|)", bound.unwrap_or(f64::INFINITY)),
        Relation::Le,
        ("u_max", u_max),
        Facts::None,
    );
    c.controller = Some(format!("{key}/{joint}"));
    c
}

/// The analysis of one arm controller (exact model or the mismatch fixed point).
fn arm_controller(
    scn: &RobotScenario,
    s: &JointSetup<TwoLinkArm, 2>,
    c: &RobotController<TwoLinkArm, 2>,
) -> Result<ControllerCheck, crate::Error> {
    let spec = &scn.file.controllers[&c.key];
    let dmax = s.disturbance.each_ref().map(Disturbance::bound);
    let exact = super::theory::arm_effective_bound(&s.plant, dmax);
    let mismatch = s.effective_bound.is_none();
    let mut d = exact;
    let mut facts = DeltaFacts {
        method: if mismatch { "interval" } else { "exact" },
        iterations: 0,
        closed: !mismatch,
        workspace: None,
        torque_bound: vec![None; 2],
        history: Vec::new(),
    };
    let mut joints = joint_analyses(scn, s, &c.key, &d, mismatch)?;
    if mismatch {
        for it in 1..=MAX_ITERATIONS {
            facts.iterations = it;
            let Some(b) = arm_box(s, &joints, scn.sim.t_end) else {
                facts.history.push(FixedPointStep {
                    d: d.to_vec(),
                    sup_delta: None,
                });
                break;
            };
            facts.workspace = Some(b);
            let (delta, _) = arm_bounds(&s.plant, &s.model, &b);
            facts.history.push(FixedPointStep {
                d: d.to_vec(),
                sup_delta: Some(delta.to_vec()),
            });
            if delta.iter().zip(&d).all(|(x, y)| x <= y) {
                // Every trajectory stays in the box certified under D, where
                // |delta| <= sup <= D: sup itself bounds delta (and certifies a
                // smaller box inside this one).
                facts.closed = true;
                d = delta;
                joints = joint_analyses(scn, s, &c.key, &d, mismatch)?;
                break;
            }
            for k in 0..2 {
                d[k] = d[k].max(delta[k]) * GROWTH;
            }
            if !d.iter().all(|x| x.is_finite()) {
                break;
            }
            joints = joint_analyses(scn, s, &c.key, &d, mismatch)?;
        }
        if !facts.closed {
            joints = joint_analyses(scn, s, &c.key, &[f64::INFINITY; 2], mismatch)?;
        }
    }
    let mut torque = Vec::new();
    if let Some(b) = arm_box(s, &joints, scn.sim.t_end) {
        facts.workspace = Some(b);
        if c.law != LawKind::NonPpf {
            let (_, tau) = arm_bounds(&s.plant, &s.model, &b);
            facts.torque_bound = tau.iter().map(|t| t.is_finite().then_some(*t)).collect();
        }
    }
    if c.law != LawKind::NonPpf
        && let Some(u) = &spec.u_max
    {
        for (i, j) in joints.iter().enumerate() {
            if let Some(limit) = nth(u, i) {
                let bound = facts.torque_bound.get(i).copied().flatten();
                torque.push(torque_condition(&c.key, &j.joint, bound, limit));
            }
        }
    }
    Ok(ControllerCheck {
        key: c.key.clone(),
        law: c.law,
        joints,
        torque,
        delta: facts,
    })
}

/// A controller of a robot without a derived bound on delta: the joints' conditions
/// with D unbounded (verified by simulation only).
fn unbounded_controller<B, const N: usize>(
    scn: &RobotScenario,
    s: &JointSetup<B, N>,
    c: &RobotController<B, N>,
) -> Result<ControllerCheck, crate::Error> {
    let joints = joint_analyses(scn, s, &c.key, &[f64::INFINITY; N], true)?;
    Ok(ControllerCheck {
        key: c.key.clone(),
        law: c.law,
        joints,
        torque: Vec::new(),
        delta: DeltaFacts {
            method: "none",
            iterations: 0,
            closed: false,
            workspace: None,
            torque_bound: vec![None; N],
            history: Vec::new(),
        },
    })
}

/// The controllers of a robot with no delta bound (every condition fails), and
/// whether the model is exact.
fn unbounded<B, const N: usize>(
    scn: &RobotScenario,
    s: &JointSetup<B, N>,
) -> Result<(Vec<ControllerCheck>, bool), crate::Error>
where
    B: ppsmc_core::multi::RigidBody<f64, N>,
{
    let controllers = s
        .controllers
        .iter()
        .map(|c| unbounded_controller(scn, s, c))
        .collect::<Result<Vec<_>, _>>()?;
    let exact = scn.file.model.is_none() || scn.file.model.as_ref() == Some(&scn.file.robot);
    Ok((controllers, exact))
}

/// The conditions of every controller of `scn`, without simulating.
pub fn robot_conditions(scn: &RobotScenario) -> Result<RobotCheck, crate::Error> {
    let (controllers, exact) = match &scn.setups {
        RobotSetups::Arm(s) => (
            s.controllers
                .iter()
                .map(|c| arm_controller(scn, s, c))
                .collect::<Result<Vec<_>, _>>()?,
            s.effective_bound.is_some(),
        ),
        RobotSetups::Quad(s) => unbounded(scn, s)?,
        RobotSetups::Expr1(s) => unbounded(scn, s)?,
        RobotSetups::Expr2(s) => unbounded(scn, s)?,
        RobotSetups::Expr3(s) => unbounded(scn, s)?,
    };
    let mut assumptions = vec![
        "each joint's certificate is the scalar second-order loop's (continuous time, unsaturated) with d_max = D_i, the bound on |delta_i|".to_string(),
        format!("the references' ranges are sampled on {REF_SAMPLES} points of the horizon (exact for steps)"),
    ];
    match &scn.setups {
        RobotSetups::Arm(s) if s.effective_bound.is_some() => assumptions.push(
            "exact model: D_i = sup_q sum_j |(M^-1)_ij| d_max,j (exact), valid while the torque limit does not act".into(),
        ),
        RobotSetups::Arm(_) => assumptions.push(
            "model mismatch: D_i bounds delta_i over the workspace box (q within q_d +- P rho0, q' within q_d' +- E2, |v| <= sup|q_d''| + U) by outward-rounded interval arithmetic on 64 x 64 sub-boxes of (q1, q2); the box is the certificates' under D (fixed point)".into(),
        ),
        RobotSetups::Quad(_) => assumptions.push(
            "quadrotor_attitude: no bound on delta is derived for this robot; D is unbounded, so no condition can hold: the envelope is verified by simulation only".into(),
        ),
        RobotSetups::Expr1(_) | RobotSetups::Expr2(_) | RobotSetups::Expr3(_) => assumptions.push(
            "expression robot: no bound on delta is derived for M, C, G given as expressions; D is unbounded, so no condition can hold: the envelope is verified by simulation only".into(),
        ),
    }
    assumptions.push("the non-PPF baseline has no envelope certificate and no command bound: its envelope and torque are verified by simulation only".into());
    Ok(RobotCheck {
        scenario: scn.name.clone(),
        robot: scn.kind,
        joints: scn.joint_names.clone(),
        exact_model: exact,
        controllers,
        measured: Vec::new(),
        assumptions,
    })
}

/// The bounds of `chk` next to the runs of `out`.
fn measured(chk: &RobotCheck, out: &RobotOutput) -> Vec<Measured> {
    let mut v = Vec::new();
    for r in &out.runs {
        let Some(c) = chk.controllers.get(r.controller) else {
            continue;
        };
        for (i, j) in c.joints.iter().enumerate() {
            let saturated = r.joints.iter().any(|m| m.saturated_fraction > 0.0);
            let cert = j.certs.get(r.initial);
            let tau = r.traces[i]
                .u_unsat
                .iter()
                .fold(0.0_f64, |a, x| a.max(x.abs()));
            let entries = [
                ("delta", fin(j.delta_bound), r.effective[i].delta_peak),
                ("tau", c.delta.torque_bound.get(i).copied().flatten(), tau),
                (
                    "J_peak",
                    cert.and_then(|x| (x.peak < 1.0).then_some(x.peak)),
                    r.joints[i].j_peak,
                ),
            ];
            for (quantity, bound, sim) in entries {
                let exceeded = bound.is_some_and(|b| sim > b);
                v.push(Measured {
                    controller: c.key.clone(),
                    initial: r.initial,
                    joint: j.joint.clone(),
                    quantity,
                    bound,
                    simulated: sim,
                    not_applicable: saturated,
                    broken: exceeded && !saturated,
                });
            }
        }
    }
    v
}

fn fin(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// `ppsmc check ROBOT.toml`: the conditions, and every bound next to a simulation of
/// every controller from every initial condition.
pub fn check_robot(scn: &RobotScenario) -> Result<RobotCheck, crate::Error> {
    let mut chk = robot_conditions(scn)?;
    let out = run_robot(scn);
    chk.measured = measured(&chk, &out);
    Ok(chk)
}
