//! The closed loop of a robot and the per-joint computed-torque controller on the grid
//! t_k = k dt: the controller is evaluated at t_k on the exact state, its torque held
//! over [t_k, t_k + dt); the disturbance of each joint is read on the grid as in the
//! scalar simulator (t_k for Euler, the half-step grid for RK4).

use super::{JointVec, RigidBody, euler_step, rk4_step};
use crate::disturbance::{Disturbance, GridSignal};
use crate::simulate::{Integrator, SimConfig, Stop};
use crate::stages::Reference;
use crate::trace::{Exit, Recorder, Row};
use ppsmc_core::multi::{
    ComputedTorque, JointMeasurement, JointOutput, JointState, MultiStepError,
};
use ppsmc_core::ppf::PerformanceFunction;
use serde::{Deserialize, Serialize};

/// Why a robot run ended, and which joint ended it (`None` for the horizon, a
/// non-finite state or a singular mass matrix).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RobotStop {
    /// The reason, as for scalar runs.
    #[serde(flatten)]
    pub stop: Stop,
    /// The joint (0-based) whose law stopped the run.
    pub joint: Option<usize>,
}

impl RobotStop {
    fn all(stop: Stop) -> Self {
        Self { stop, joint: None }
    }
    /// A one-line description.
    pub fn describe(&self) -> String {
        match self.joint {
            Some(j) => format!("joint {}: {}", j + 1, self.stop.describe()),
            None => self.stop.describe(),
        }
    }
}

/// Takes the rows of a robot run, one [`Row`] per joint per grid point (e1 = q_i - q_d,i,
/// e2 = q'_i - q_d',i, u = the applied torque tau_i, u_unsat its value before the
/// limit, s, xi, rho, gain from joint i's law, d = d_i).
pub trait JointRecorder<const N: usize> {
    /// The rows of one grid point.
    fn record(&mut self, rows: &[Row; N]);
    /// Joint `joint` left its envelope at `exit` (its law needs xi): before `stopped`.
    fn exit(&mut self, joint: usize, exit: &Exit);
    /// Why the run ended early.
    fn stopped(&mut self, stop: &RobotStop);
    /// Whether [`effective`](Self::effective) should be called (it costs one more
    /// solve with the plant's mass matrix per step); default no.
    fn wants_effective(&self) -> bool {
        false
    }
    /// The effective disturbance each joint's law saw at the grid point just recorded:
    /// delta_i = e_i'' - u_i = (M^-1 (tau + d - C q' - G))_i - q_d,i'' - u_i, the
    /// right-hand side of e_i'' = u_i + delta_i (the plant's M, C, G; the applied
    /// torque). With an exact model and no torque limit delta = M^-1 d.
    fn effective(&mut self, _delta: &[f64; N]) {}
}

/// N scalar recorders, one per joint (`[MetricsAcc; N]`, `[Trace; N]`, or pairs of
/// them). An envelope stop is told only to the joint that caused it; any other stop to
/// every joint.
impl<R: Recorder, const N: usize> JointRecorder<N> for [R; N] {
    #[inline]
    fn record(&mut self, rows: &[Row; N]) {
        for (r, row) in self.iter_mut().zip(rows) {
            r.record(row);
        }
    }
    fn exit(&mut self, joint: usize, exit: &Exit) {
        if let Some(r) = self.get_mut(joint) {
            r.exit(exit);
        }
    }
    fn stopped(&mut self, stop: &RobotStop) {
        match stop.joint {
            Some(j) => {
                if let Some(r) = self.get_mut(j) {
                    r.stopped(&stop.stop);
                }
            }
            None => self.iter_mut().for_each(|r| r.stopped(&stop.stop)),
        }
    }
}

/// The rows of grid point t.
#[inline]
fn rows<const N: usize>(
    t: f64,
    x: &JointVec<N>,
    r: &[[f64; 3]; N],
    out: &JointOutput<f64, N>,
    d: &[f64; N],
) -> [Row; N] {
    core::array::from_fn(|i| {
        let g = |a: &[f64; N]| a.get(i).copied().unwrap_or(0.0);
        let ri = r.get(i).copied().unwrap_or([0.0; 3]);
        let o = out.joints.get(i).copied().unwrap_or_default();
        Row {
            t,
            e1: g(&x.0) - ri[0],
            e2: g(&x.1) - ri[1],
            u: g(&out.tau),
            u_unsat: g(&out.tau_unsat),
            s: o.s,
            xi: o.xi,
            rho: o.rho,
            gain: o.gain,
            region: o.region,
            saturated: out.saturated.get(i).copied().unwrap_or(false),
            d: g(d),
        }
    })
}

/// Ends a run whose controller refused the sample at t.
fn refused<R: JointRecorder<N>, const N: usize>(
    rec: &mut R,
    e: MultiStepError,
    t: f64,
    x: &JointVec<N>,
    r: &[[f64; 3]; N],
    d: &[f64; N],
) -> RobotStop {
    let stop = match e {
        MultiStepError::Joint { joint, error } => {
            if let ppsmc_core::StepError::OutsideEnvelope { rho, .. } = error {
                let g = |a: &[f64; N]| a.get(joint).copied().unwrap_or(0.0);
                let ri = r.get(joint).copied().unwrap_or([0.0; 3]);
                let exit = Exit {
                    t,
                    x: [g(&x.0) - ri[0], g(&x.1) - ri[1]],
                    rho,
                    d: g(d),
                };
                rec.exit(joint, &exit);
            }
            RobotStop {
                stop: Stop::from_step(error, t),
                joint: Some(joint),
            }
        }
        MultiStepError::NonFiniteTorque { joint } => RobotStop {
            stop: Stop::NonFinite { t },
            joint: Some(joint),
        },
    };
    rec.stopped(&stop);
    stop
}

fn finite<const N: usize>(x: &JointVec<N>) -> bool {
    x.0.iter().chain(&x.1).all(|v| v.is_finite())
}

/// Runs the closed loop of `plant` and `ctl` from x0 = (q(0), q'(0)) over the horizon
/// of `cfg`, with disturbance `dist[i]` on joint i and reference `reference[i]`,
/// feeding every grid point's rows to `rec`. A singular plant mass matrix or a
/// non-finite state ends the run with `non_finite`; no non-finite value is recorded.
pub fn simulate_robot_into<Pl, P, B, D, Rf, R, const N: usize>(
    plant: &Pl,
    ctl: &ComputedTorque<f64, P, B, N>,
    dist: &[D; N],
    reference: &[Rf; N],
    x0: JointVec<N>,
    cfg: &SimConfig,
    rec: &mut R,
) -> RobotStop
where
    Pl: RigidBody<f64, N> + ?Sized,
    P: PerformanceFunction<f64>,
    B: RigidBody<f64, N>,
    D: Disturbance,
    Rf: Reference,
    R: JointRecorder<N>,
{
    let n = cfg.steps();
    let dt = cfg.dt;
    let mut x = x0;
    let stop_at = |rec: &mut R, t: f64| {
        let s = RobotStop::all(Stop::NonFinite { t });
        rec.stopped(&s);
        s
    };
    if !finite(&x) {
        return stop_at(rec, 0.0);
    }
    let rk4 = cfg.integrator == Integrator::Rk4;
    let mut grids = dist
        .each_ref()
        .map(|d| d.on_grid(if rk4 { 0.5 * dt } else { dt }));
    let mut next = || grids.each_mut().map(|g| g.next_value());
    let mut d = next();
    let mut st = JointState::default();
    for k in 0..=n {
        let t = k as f64 * dt;
        let r = reference.each_ref().map(|r| r.eval(t));
        let m = JointMeasurement {
            t,
            q: x.0,
            qd: x.1,
            reference: r,
        };
        let out = match ctl.step(&mut st, &m) {
            Ok(o) => o,
            Err(e) => return refused(rec, e, t, &x, &r, &d),
        };
        rec.record(&rows(t, &x, &r, &out, &d));
        if rec.wants_effective() {
            let f: [f64; N] = core::array::from_fn(|i| {
                out.tau.get(i).copied().unwrap_or(0.0) + d.get(i).copied().unwrap_or(0.0)
            });
            if let Some(acc) = super::acceleration(plant, &x.0, &x.1, &f) {
                let delta = core::array::from_fn(|i| {
                    let u = out.joints.get(i).map_or(0.0, |o| o.u);
                    let r2 = r.get(i).map_or(0.0, |ri| ri[2]);
                    acc.get(i).copied().unwrap_or(0.0) - r2 - u
                });
                rec.effective(&delta);
            }
        }
        if k == n {
            break;
        }
        let stepped = if rk4 {
            let d_mid = next();
            let d_end = next();
            let s = rk4_step(plant, &x, &out.tau, [&d, &d_mid, &d_end], dt);
            d = d_end;
            s
        } else {
            let s = euler_step(plant, &x, &out.tau, &d, dt);
            d = next();
            s
        };
        match stepped {
            Some(v) if finite(&v) => x = v,
            _ => return stop_at(rec, t + dt),
        }
    }
    RobotStop::all(Stop::Horizon)
}
