//! The loop a user deploys: the controller samples a noisy, quantized sensor every ts,
//! estimates the velocity, uses its own nominal model (f_hat, g_hat), tracks a reference
//! r(t), and its command reaches the plant after a delay and through an actuator with
//! a rate limit and a lag. See `docs/deployment.md`.
//!
//! Semantics, on the integration grid t_k = k dt, with ts = `hold` dt:
//! - the plant state is physical, x = [y, y'] ([x, 0] for first-order plants), started
//!   at x(0) = e(0) + (r(0), r'(0)); the true errors are e1 = y - r, e2 = y' - r';
//! - the controller samples at t_j = j ts: y_m = sensor(y), e1_m = y_m - r(t_j);
//!   e2_m = estimator(e1_m) or sensor(y') - r'(t_j); with y_hat = (y_m, e2_m + r') the
//!   law gets f = f_hat(t_j, y_hat) - r''(t_j) (r' for first-order plants) and
//!   g = g_hat(t_j, y_hat): the core laws cancel f, so r'' enters there;
//! - the command computed at t_j is applied from t_j + delay ts until the next one is
//!   applied; u = 0 before the first; the actuator ([`Actuator`]) shapes it on the dt
//!   grid;
//! - rows (and so metrics) are on the dt grid from the true state and the applied
//!   command; rho is rho(t_k); s, xi, gain, region, u_unsat and saturation are the law's
//!   output behind the applied command (the last computed one before the first).
//!
//! A law that needs xi stops the run when the *measured* sample is outside the envelope;
//! the true state may leave the envelope between samples without stopping it (the
//! metrics see it: J_peak >= 1, J_viol > 0).

use crate::disturbance::{Disturbance, GridSignal};
use crate::plant::{Order, Plant, State};
use crate::simulate::{Integrator, SimConfig, Stop, finite2, refused, step_plant};
use crate::stages::{Actuator, ActuatorConfig, Reference, Sensor, SensorConfig};
use crate::trace::{Recorder, Row};
use ppsmc_core::estimator::{DiffState, Estimator};
use ppsmc_core::law::{ControlOutput, Controller, LawState, Measurement};
use ppsmc_core::ppf::{PerformanceFunction, PpfMemo};

/// The stages of a deployed loop. `model` is the controller's nominal model (only its
/// [`Plant::model`] is used); `reference` gives r, r', r''.
#[derive(Debug, Clone)]
pub struct Deployment<M, Rf> {
    /// The controller's model (f_hat, g_hat).
    pub model: M,
    /// The reference.
    pub reference: Rf,
    /// The sensor.
    pub sensor: SensorConfig,
    /// The velocity estimator (None: the velocity channel is measured).
    pub estimator: Option<Estimator<f64>>,
    /// The actuator.
    pub actuator: ActuatorConfig,
    /// ts / dt >= 1: integration steps per controller period.
    pub hold: usize,
    /// Whole controller periods between sampling and applying.
    pub delay: usize,
}

/// The command pipeline: a ring of the last delay + 1 computed outputs.
struct Pending {
    ring: Vec<Option<ControlOutput<f64>>>,
    latest: Option<ControlOutput<f64>>,
    applied: Option<ControlOutput<f64>>,
}

impl Pending {
    fn new(delay: usize) -> Self {
        Self {
            ring: vec![None; delay + 1],
            latest: None,
            applied: None,
        }
    }
    /// Stores the output computed at sample j; the one computed at j - delay becomes
    /// applied.
    #[inline]
    fn push(&mut self, j: usize, out: ControlOutput<f64>) {
        let n = self.ring.len();
        if let Some(slot) = self.ring.get_mut(j % n) {
            *slot = Some(out);
        }
        self.latest = Some(out);
        if let Some(Some(due)) = self.ring.get((j + 1) % n) {
            self.applied = Some(*due);
        }
    }
}

/// The row at t_k: the true errors, the actuator's value, rho(t_k) and the diagnostics
/// of the applied output.
#[inline]
fn row(t: f64, e: &State, u: f64, p: &Pending, rho: f64, d: f64) -> Row {
    let (diag, on) = match (p.applied, p.latest) {
        (Some(o), _) => (o, true),
        (None, Some(o)) => (o, false),
        (None, None) => (ControlOutput::default(), false),
    };
    Row {
        t,
        e1: e[0],
        e2: e[1],
        u,
        u_unsat: if on { diag.u_unsat } else { 0.0 },
        s: diag.s,
        xi: diag.xi,
        rho,
        gain: diag.gain,
        region: diag.region,
        saturated: on && diag.saturated,
        d,
    }
}

/// The controller's side of the loop: sensor, estimator and model.
struct Sampler<'a, M, Rf> {
    dep: &'a Deployment<M, Rf>,
    sensor: Sensor,
    est: DiffState<f64>,
    second: bool,
}

impl<M: Plant, Rf: Reference> Sampler<'_, M, Rf> {
    /// The measurement the law gets at t from the true state x.
    #[inline]
    fn measure(&mut self, t: f64, x: &State) -> Measurement<f64> {
        let [r, r1, r2] = self.dep.reference.eval(t);
        let e1 = self.sensor.measure(0, x[0]) - r;
        let e2 = if !self.second {
            0.0
        } else if let Some(est) = &self.dep.estimator {
            est.step(&mut self.est, e1)[1]
        } else {
            self.sensor.measure(1, x[1]) - r1
        };
        let y_hat = [e1 + r, if self.second { e2 + r1 } else { 0.0 }];
        let (f, g) = self.dep.model.model(t, &y_hat);
        Measurement {
            t,
            e1,
            e2,
            f: f - if self.second { r2 } else { r1 },
            g,
        }
    }
}

/// Runs the deployed loop from the error state x0 over the horizon, feeding every row
/// to `rec`; `ppf` gives rho(t_k) for the rows. Returns why the run ended.
#[allow(clippy::too_many_arguments)]
pub fn simulate_deployed_into<
    P: Plant,
    M: Plant,
    Rf: Reference,
    C: Controller<f64>,
    F: PerformanceFunction<f64>,
    D: Disturbance,
    R: Recorder,
>(
    plant: &P,
    dep: &Deployment<M, Rf>,
    law: &C,
    ppf: &F,
    dist: &D,
    x0: State,
    cfg: &SimConfig,
    rec: &mut R,
) -> Stop {
    let n = cfg.steps();
    let dt = cfg.dt;
    let hold = dep.hold.max(1);
    rec.reserve(n + 1);
    let second = plant.order() == Order::Second;
    let r0 = dep.reference.eval(0.0);
    let mut x = [x0[0] + r0[0], if second { x0[1] + r0[1] } else { 0.0 }];
    if !finite2(&x) {
        return Stop::NonFinite { t: 0.0 };
    }
    let mut sampler = Sampler {
        dep,
        sensor: Sensor::new(&dep.sensor),
        est: DiffState::default(),
        second,
    };
    let mut st = LawState::default();
    let mut pending = Pending::new(dep.delay);
    let mut act = Actuator::new(&dep.actuator, dt);
    // rho(t_k) as the law computes it (the same memo arithmetic: identical at ts = dt).
    let mut memo = PpfMemo::default();
    let rk4 = cfg.integrator == Integrator::Rk4;
    let mut d_grid = dist.on_grid(if rk4 { 0.5 * dt } else { dt });
    let mut d = d_grid.next_value();
    for k in 0..=n {
        let t = k as f64 * dt;
        let r = dep.reference.eval(t);
        let e = [x[0] - r[0], if second { x[1] - r[1] } else { 0.0 }];
        let rho = ppf.eval_seq(&mut memo, t).0;
        if k % hold == 0 {
            let m = sampler.measure(t, &x);
            match law.step(&mut st, &m) {
                Ok(out) => pending.push(k / hold, out),
                Err(err) => return refused(rec, err, t, e, d),
            }
        }
        let u = act.apply(pending.applied.map_or(0.0, |o| o.u));
        rec.record(&row(t, &e, u, &pending, rho, d));
        if k == n {
            break;
        }
        (x, d) = step_plant(plant, rk4, t, &x, u, d, &mut d_grid, dt);
        if !finite2(&x) {
            return Stop::NonFinite { t: t + dt };
        }
    }
    Stop::Horizon
}
