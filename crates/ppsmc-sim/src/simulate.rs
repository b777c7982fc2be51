//! Fixed-step closed-loop simulation on the grid t_k = k dt.
//!
//! N = round(T / dt) steps; t_k is computed as k dt (no drift from summing dt). The
//! controller is evaluated once per step at t_k and its command is held over
//! [t_k, t_{k+1}) (zero-order hold); the disturbance is read wherever the integrator
//! needs it, in time order on the grid ([`Disturbance::on_grid`]: t_k for Euler, the
//! half-step grid for RK4). The physical state is integrated, never only xi.

use crate::disturbance::{Disturbance, GridSignal};
use crate::plant::{Plant, State};
use crate::trace::{Exit, Recorder, Row, Trace};
use ppsmc_core::law::{ControlOutput, Controller, LawState, LawVisitor, Measurement};
use ppsmc_core::ppf::PerformanceFunction;
use ppsmc_core::{Real, StepError};
use serde::{Deserialize, Serialize};

/// Fixed-step integration method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Forward Euler (order 1), the paper's default.
    #[default]
    Euler,
    /// Classical Runge-Kutta (order 4) with the input held over the step.
    Rk4,
}

impl Integrator {
    /// The name used in scenario files.
    pub const fn name(self) -> &'static str {
        match self {
            Integrator::Euler => "euler",
            Integrator::Rk4 => "rk4",
        }
    }
}

/// A simulation setting that breaks a rule.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// A value is NaN or infinite.
    #[error("sim.{field} must be finite, got {value}")]
    NotFinite {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A value must be > 0.
    #[error("sim.{field} must be > 0, got {value}")]
    NotPositive {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// dt > t_end.
    #[error("sim.dt = {dt} must not exceed sim.t_end = {t_end}")]
    StepLongerThanHorizon {
        /// dt.
        dt: f64,
        /// t_end.
        t_end: f64,
    },
    /// t_end is not a whole number of steps dt.
    #[error(
        "sim.t_end = {t_end} is not a whole number of steps sim.dt = {dt} (t_end / dt = {ratio}); the grid t_k = k dt would end at {end} instead"
    )]
    NotWholeSteps {
        /// t_end.
        t_end: f64,
        /// dt.
        dt: f64,
        /// t_end / dt.
        ratio: f64,
        /// Where the grid would end, round(t_end / dt) dt.
        end: f64,
    },
    /// Too many steps for one run.
    #[error("sim.t_end / sim.dt = {steps:e} steps exceeds the limit of {limit:e}")]
    TooManySteps {
        /// Steps asked for.
        steps: f64,
        /// The limit.
        limit: usize,
    },
}

/// The simulation horizon and method.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    /// Horizon T, s (default 10).
    pub t_end: f64,
    /// Step dt, s (default 1e-3).
    pub dt: f64,
    /// Integration method (default Euler).
    pub integrator: Integrator,
}

impl Default for SimConfig {
    /// The paper's T = 10 s, dt = 1e-3 s, forward Euler.
    fn default() -> Self {
        Self {
            t_end: 10.0,
            dt: 1e-3,
            integrator: Integrator::Euler,
        }
    }
}

/// Upper limit on steps of one run (10^9).
pub const MAX_STEPS: usize = 1_000_000_000;

impl SimConfig {
    /// Checks t_end > 0, dt > 0, dt <= t_end, all finite, at most [`MAX_STEPS`] steps,
    /// and t_end a whole number of steps (within 1e-9 of a step).
    pub fn validate(&self) -> Result<(), SimError> {
        for (field, value) in [("t_end", self.t_end), ("dt", self.dt)] {
            if !value.is_finite() {
                return Err(SimError::NotFinite { field, value });
            }
            if value <= 0.0 {
                return Err(SimError::NotPositive { field, value });
            }
        }
        if self.dt > self.t_end {
            return Err(SimError::StepLongerThanHorizon {
                dt: self.dt,
                t_end: self.t_end,
            });
        }
        let ratio = self.t_end / self.dt;
        let steps = ratio.round();
        if steps > MAX_STEPS as f64 {
            return Err(SimError::TooManySteps {
                steps,
                limit: MAX_STEPS,
            });
        }
        // Whole to within 1e-9 of a step (rounding of decimal inputs such as 10 / 1e-3).
        if (ratio - steps).abs() > 1e-9 * steps.max(1.0) {
            return Err(SimError::NotWholeSteps {
                t_end: self.t_end,
                dt: self.dt,
                ratio,
                end: steps * self.dt,
            });
        }
        Ok(())
    }
    /// N = round(t_end / dt).
    pub fn steps(&self) -> usize {
        (self.t_end / self.dt).round() as usize
    }
}

/// Why a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum Stop {
    /// The horizon was reached.
    Horizon,
    /// The state left the envelope at t and the law needs xi, so it cannot continue.
    EnvelopeLeft {
        /// Time, s.
        t: f64,
        /// |e1| / rho there.
        ratio: f64,
    },
    /// A state or command value became non-finite at t.
    NonFinite {
        /// Time, s.
        t: f64,
    },
    /// |g| fell below the law's tolerance at t.
    InputGainTooSmall {
        /// Time, s.
        t: f64,
        /// g there.
        g: f64,
    },
}

impl Stop {
    /// Whether the run covered the whole horizon.
    pub fn completed(&self) -> bool {
        matches!(self, Stop::Horizon)
    }
    /// A one-line description.
    pub fn describe(&self) -> String {
        match self {
            Stop::Horizon => "horizon reached".into(),
            Stop::EnvelopeLeft { t, ratio } => format!(
                "left the envelope at t = {t:.4} s (|e|/rho = {ratio:.4}); the law needs xi and cannot continue"
            ),
            Stop::NonFinite { t } => format!("a value became non-finite at t = {t:.4} s"),
            Stop::InputGainTooSmall { t, g } => {
                format!("input gain |g| = {g:.3e} too small at t = {t:.4} s")
            }
        }
    }
    pub(crate) fn from_step(e: StepError, t: f64) -> Self {
        match e {
            StepError::OutsideEnvelope { ratio, .. } => Stop::EnvelopeLeft { t, ratio },
            StepError::InputGainTooSmall { g } => Stop::InputGainTooSmall { t, g },
            StepError::NonFiniteInput | StepError::NonFiniteOutput => Stop::NonFinite { t },
        }
    }
}

/// A run's trace and why it ended.
#[derive(Debug, Clone, PartialEq)]
pub struct SimResult {
    /// The rows at t_0 .. t_K (K = N when the horizon was reached).
    pub trace: Trace,
    /// Why it ended.
    pub stop: Stop,
}

/// The trace row of grid point t: state x, the law's output, xi, d(t).
#[inline]
fn row(t: f64, x: &State, out: &ControlOutput<f64>, xi: Option<f64>, d: f64) -> Row {
    Row {
        t,
        e1: x[0],
        e2: x[1],
        u: out.u,
        u_unsat: out.u_unsat,
        s: out.s,
        xi,
        rho: out.rho,
        gain: out.gain,
        region: out.region,
        saturated: out.saturated,
        d,
    }
}

/// What the law is given at grid point t: the exact state and the plant's own model
/// (f, g) there.
#[inline(always)]
fn measure(t: f64, x: &State, (f, g): (f64, f64)) -> Measurement<f64> {
    Measurement {
        t,
        e1: x[0],
        e2: x[1],
        f,
        g,
    }
}

/// Whether both components are finite (v 0 is NaN exactly for an infinite or NaN v).
#[inline(always)]
pub(crate) fn finite2(x: &State) -> bool {
    x[0] * 0.0 + x[1] * 0.0 == 0.0
}

#[inline]
fn add(x: &State, h: f64, k: &State) -> State {
    [x[0] + h * k[0], x[1] + h * k[1]]
}

/// One RK4 step of x' = f(t, x) over [t, t + h].
#[inline]
fn rk4<F: Fn(f64, &State) -> State>(t: f64, x: &State, h: f64, f: F) -> State {
    let k1 = f(t, x);
    let k2 = f(t + 0.5 * h, &add(x, 0.5 * h, &k1));
    let k3 = f(t + 0.5 * h, &add(x, 0.5 * h, &k2));
    let k4 = f(t + h, &add(x, h, &k3));
    [
        x[0] + h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
        x[1] + h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
    ]
}

/// Advances the plant by one step with u held, d(t) given at t (used by Euler).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn advance<P: Plant, D: Disturbance>(
    integrator: Integrator,
    plant: &P,
    dist: &D,
    t: f64,
    x: &State,
    u: f64,
    d_t: f64,
    dt: f64,
) -> State {
    match integrator {
        Integrator::Euler => euler_step(plant, t, x, u, d_t, dt),
        Integrator::Rk4 => {
            let d = [d_t, dist.value(t + 0.5 * dt), dist.value(t + dt)];
            rk4_step(plant, t, x, u, d, dt)
        }
    }
}

/// One Euler step with u and d held.
#[inline(always)]
fn euler_step<P: Plant>(plant: &P, t: f64, x: &State, u: f64, d: f64, dt: f64) -> State {
    plant.euler_of(x, plant.model(t, x), u, d, dt)
}

/// One RK4 step with u held; d = [d(t), d(t + dt/2), d(t + dt)].
#[inline(always)]
fn rk4_step<P: Plant>(plant: &P, t: f64, x: &State, u: f64, d: [f64; 3], dt: f64) -> State {
    let k1 = plant.deriv(t, x, u, d[0]);
    rk4_from(plant, t, x, k1, u, [d[1], d[2]], dt)
}

/// The RK4 step of [`rk4_step`] from its first slope k1 = x'(t);
/// d = [d(t + dt/2), d(t + dt)].
#[inline(always)]
fn rk4_from<P: Plant>(
    plant: &P,
    t: f64,
    x: &State,
    k1: State,
    u: f64,
    d: [f64; 2],
    dt: f64,
) -> State {
    let h2 = 0.5 * dt;
    let k2 = plant.deriv(t + h2, &add(x, h2, &k1), u, d[0]);
    let k3 = plant.deriv(t + h2, &add(x, h2, &k2), u, d[0]);
    let k4 = plant.deriv(t + dt, &add(x, dt, &k3), u, d[1]);
    [
        x[0] + dt / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
        x[1] + dt / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
    ]
}

/// Ends a run at t where the law refused the sample: tells `rec` the exit sample (the
/// state x, the law's rho, d) when the state was outside the envelope, then the stop.
#[inline(always)]
pub(crate) fn refused<R: Recorder>(rec: &mut R, e: StepError, t: f64, x: State, d: f64) -> Stop {
    if let StepError::OutsideEnvelope { rho, .. } = e {
        rec.exit(&Exit { t, x, rho, d });
    }
    let stop = Stop::from_step(e, t);
    rec.stopped(&stop);
    stop
}

/// One step of the plant from (t, x) with u held and d = d(t): RK4 reads d(t + dt/2)
/// and d(t + dt) from the half-step grid, Euler reads d(t + dt); returns the next state
/// and d(t + dt).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn step_plant<P: Plant, G: GridSignal>(
    plant: &P,
    rk4: bool,
    t: f64,
    x: &State,
    u: f64,
    d: f64,
    d_grid: &mut G,
    dt: f64,
) -> (State, f64) {
    if rk4 {
        let d_mid = d_grid.next_value();
        let d_end = d_grid.next_value();
        (rk4_step(plant, t, x, u, [d, d_mid, d_end], dt), d_end)
    } else {
        (euler_step(plant, t, x, u, d, dt), d_grid.next_value())
    }
}

/// [`step_plant`] from (t, x) whose model (f, g) = `plant.model(t, x)` is known (the
/// loop evaluated it for the law): the first derivative of the step is formed from it
/// rather than from a second evaluation, with the same arithmetic.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn step_plant_from<P: Plant, G: GridSignal>(
    plant: &P,
    rk4: bool,
    t: f64,
    x: &State,
    model: (f64, f64),
    u: f64,
    d: f64,
    d_grid: &mut G,
    dt: f64,
) -> (State, f64) {
    if rk4 {
        let k1 = plant.deriv_of(x, model, u, d);
        let d_mid = d_grid.next_value();
        let d_end = d_grid.next_value();
        (rk4_from(plant, t, x, k1, u, [d_mid, d_end], dt), d_end)
    } else {
        (plant.euler_of(x, model, u, d, dt), d_grid.next_value())
    }
}

/// Runs the closed loop from x0 over the horizon, feeding every row to `rec`.
/// Returns why the run ended; no non-finite value is ever recorded.
pub fn simulate_into<P, C, D, R>(
    plant: &P,
    law: &C,
    dist: &D,
    x0: State,
    cfg: &SimConfig,
    rec: &mut R,
) -> Stop
where
    P: Plant,
    C: Controller<f64>,
    D: Disturbance,
    R: Recorder,
{
    // The path matters only to recorders that opt in (`Recorder::WIDE`, tested in the
    // visitor); reading it is one atomic load per run.
    let isa = crate::lanes::dispatch::one_run_isa();
    simulate_into_on(isa, plant, law, dist, x0, cfg, rec)
}

/// [`simulate_into`] with the one-run loop on instruction-set path `isa` for a recorder
/// that opts in ([`Recorder::WIDE`]): [`Isa::Avx2`](crate::lanes::Isa::Avx2) or
/// [`Isa::Avx512`](crate::lanes::Isa::Avx512) take the loop's AVX2 copy where the CPU
/// has AVX2, any other path the baseline copy; the same bits either way (tests compare
/// them). For tests and benchmarks; [`simulate_into`] picks
/// [`one_run_isa`](crate::lanes::dispatch::one_run_isa).
pub fn simulate_into_on<P, C, D, R>(
    isa: crate::lanes::Isa,
    plant: &P,
    law: &C,
    dist: &D,
    x0: State,
    cfg: &SimConfig,
    rec: &mut R,
) -> Stop
where
    P: Plant,
    C: Controller<f64>,
    D: Disturbance,
    R: Recorder,
{
    // Once per law of a `Law` (no match on the variant in the loop).
    law.visit(Loop {
        plant,
        dist,
        x0,
        cfg,
        rec,
        isa,
    })
}

/// The loop of [`simulate_into`], run with the concrete law ([`Controller::visit`]).
pub(crate) struct Loop<'a, P, D, R> {
    plant: &'a P,
    dist: &'a D,
    x0: State,
    cfg: &'a SimConfig,
    rec: &'a mut R,
    isa: crate::lanes::Isa,
}

impl<P: Plant, D: Disturbance, R: Recorder> LawVisitor<f64> for Loop<'_, P, D, R> {
    type Output = Stop;
    #[inline]
    fn visit<C: Controller<f64>>(self, law: &C) -> Stop {
        // A recorder that opts in (`Recorder::WIDE`) may take the loop's AVX2 copy.
        if R::WIDE
            && matches!(
                self.isa,
                crate::lanes::Isa::Avx2 | crate::lanes::Isa::Avx512
            )
        {
            return crate::lanes::dispatch::run_one(self, law);
        }
        self.run(law)
    }
}

impl<P: Plant, D: Disturbance, R: Recorder> Loop<'_, P, D, R> {
    /// The loop for this law; the integrator is a constant of each copy of the loop (no
    /// test per step). Always inlined, so that a `#[target_feature]` caller compiles
    /// the whole loop for its instruction set.
    #[inline(always)]
    pub(crate) fn run<C: Controller<f64>>(self, law: &C) -> Stop {
        if self.cfg.integrator == Integrator::Rk4 {
            run_loop::<true, P, C, D, R>(self, law)
        } else {
            run_loop::<false, P, C, D, R>(self, law)
        }
    }
}

/// The closed loop of [`simulate_into`] for one concrete law and integrator (`RK4`).
#[inline(always)]
fn run_loop<const RK4: bool, P, C, D, R>(lp: Loop<'_, P, D, R>, law: &C) -> Stop
where
    P: Plant,
    C: Controller<f64>,
    D: Disturbance,
    R: Recorder,
{
    let Loop {
        plant,
        dist,
        x0,
        cfg,
        rec,
        isa: _,
    } = lp;
    let n = cfg.steps();
    let dt = cfg.dt;
    rec.reserve(n + 1);
    let mut x = x0;
    if !finite2(&x) {
        return Stop::NonFinite { t: 0.0 };
    }
    let mut st = LawState::default();
    // d is read on the grid in time order: at t_k for Euler, and on the half-step grid
    // (t_k, t_k + dt/2, t_{k+1}) for RK4; (2k) (dt/2) = k dt exactly, so both grids
    // share the points t_k.
    let mut d_grid = dist.on_grid(if RK4 { 0.5 * dt } else { dt });
    let mut d = d_grid.next_value();
    // k <= MAX_STEPS < 2^53: the signed conversion gives the same t = k dt as the
    // unsigned one, in one instruction instead of several on baseline x86-64.
    let n = n as i64;
    // Whether the law's next step tests the new state (see the two uses below).
    let law_tests_state = C::REJECTS_NON_FINITE && !RK4;
    let mut k: i64 = 0;
    loop {
        let t = k as f64 * dt;
        let model = plant.model(t, &x);
        let out = match law.step(&mut st, &measure(t, &x, model)) {
            Ok(o) => o,
            // The state the last step reached was not finite (k >= 1: x0 is): the run
            // ends at that step's end, as when the test below finds it.
            Err(_) if law_tests_state && !finite2(&x) => {
                return Stop::NonFinite {
                    t: (k - 1) as f64 * dt + dt,
                };
            }
            Err(e) => return refused(rec, e, t, x, d),
        };
        rec.record(&row(t, &x, &out, out.xi, d));
        if k == n {
            return Stop::Horizon;
        }
        (x, d) = step_plant_from(plant, RK4, t, &x, model, out.u, d, &mut d_grid, dt);
        // A law that refuses non-finite measurements tests the new state in its next
        // step (the arm above). RK4 keeps the test here: measured with callgrind, its
        // loop compiles to fewer instructions per step with it than without.
        if !law_tests_state && !finite2(&x) {
            return Stop::NonFinite { t: t + dt };
        }
        k += 1;
    }
}

/// [`simulate_into`] for a built-in [`Signal`], with a sine resolved to [`Sine`] before
/// the loop: the same arithmetic (so the same results) without a per-step match on the
/// signal's kind.
///
/// [`Signal`]: crate::disturbance::Signal
/// [`Sine`]: crate::disturbance::Sine
pub fn simulate_signal_into<P, C, R>(
    plant: &P,
    law: &C,
    signal: &crate::disturbance::Signal,
    x0: State,
    cfg: &SimConfig,
    rec: &mut R,
) -> Stop
where
    P: Plant,
    C: Controller<f64>,
    R: Recorder,
{
    match signal.as_sine() {
        Some(sine) => simulate_into(plant, law, &sine, x0, cfg, rec),
        None => simulate_into(plant, law, signal, x0, cfg, rec),
    }
}

/// Runs the closed loop and returns the whole trace.
pub fn simulate<P, C, D>(plant: &P, law: &C, dist: &D, x0: State, cfg: &SimConfig) -> SimResult
where
    P: Plant,
    C: Controller<f64>,
    D: Disturbance,
{
    let mut trace = Trace::default();
    let stop = simulate_into(plant, law, dist, x0, cfg, &mut trace);
    SimResult { trace, stop }
}

/// The `xi_clamped` reading of Table I (docs/paper-notes.md#claim-7): the second-order loop
/// simulated in the transformed coordinate z = (xi, e2), with
/// xi' = chi (e2 - rho' erf(xi)) (`eq:xi_dyn sos`), xi clamped to
/// |xi| <= erfinv(clamp) after every step, and e1 reported as rho erf(xi).
///
/// The clamp makes |e1| / rho <= clamp by construction: it hides, rather than prevents,
/// the violation that the physical state shows. It exists only to show how the paper's
/// PPF column can arise.
#[allow(clippy::too_many_arguments)]
pub fn simulate_xi_clamped<P, C, F, D, R>(
    plant: &P,
    law: &C,
    ppf: &F,
    dist: &D,
    x0: State,
    cfg: &SimConfig,
    clamp: f64,
    rec: &mut R,
) -> Stop
where
    P: Plant,
    C: Controller<f64>,
    F: PerformanceFunction<f64>,
    D: Disturbance,
    R: Recorder,
{
    use ppsmc_core::transform::{chi, psi, xi_from_x};
    let n = cfg.steps();
    let dt = cfg.dt;
    rec.reserve(n + 1);
    let xi_max = Real::erf_inv(clamp);
    let mut z = match xi_from_x(x0[0], ppf.rho(0.0)) {
        Ok(xi) => [xi.clamp(-xi_max, xi_max), x0[1]],
        Err(e) => {
            return Stop::EnvelopeLeft {
                t: 0.0,
                ratio: e.ratio,
            };
        }
    };
    let mut st = LawState::default();
    let phys = |t: f64, z: &State| [ppf.rho(t) * psi(z[0]), z[1]];
    for k in 0..=n {
        let t = k as f64 * dt;
        let x = phys(t, &z);
        let out = match law.step(&mut st, &measure(t, &x, plant.model(t, &x))) {
            Ok(o) => o,
            Err(e) => {
                let stop = Stop::from_step(e, t);
                rec.stopped(&stop);
                return stop;
            }
        };
        let d = dist.value(t);
        rec.record(&row(t, &x, &out, Some(z[0]), d));
        if k == n {
            break;
        }
        let u = out.u;
        let deriv = |tt: f64, zz: &State, dd: f64| {
            let (rho, rho_dot) = ppf.eval(tt);
            let xx = phys(tt, zz);
            let (ff, gg) = plant.model(tt, &xx);
            [
                chi(zz[0], rho) * (zz[1] - rho_dot * psi(zz[0])),
                ff + gg * u + dd,
            ]
        };
        z = match cfg.integrator {
            Integrator::Euler => add(&z, dt, &deriv(t, &z, d)),
            Integrator::Rk4 => rk4(t, &z, dt, |tt, zz| deriv(tt, zz, dist.value(tt))),
        };
        z[0] = z[0].clamp(-xi_max, xi_max);
        if !finite2(&z) {
            return Stop::NonFinite { t: t + dt };
        }
    }
    Stop::Horizon
}
