//! N runs of one scenario shape stepped together in lanes: the paper's second-order
//! oscillator, the exponential PPF, one of the three second-order laws ([`LaneLaw`]);
//! per lane any x0, disturbance, plant parameters, law gains and PPF. Euler and RK4.
//!
//! The disturbance: when every lane has a sine (or every lane a constant) it is read in
//! lanes ([`LaneSignal`]); otherwise (a random signal, a sum of sines, a piecewise
//! constant, a mix; [`Batch::of_signals`]) each lane reads its own [`Signal`] on the grid
//! with the scalar loop's own reader at the same grid times, so its values are the
//! scalar loop's by construction.
//!
//! Each lane follows [`simulate_into`](crate::simulate::simulate_into)'s loop operation
//! for operation (the measurement, the law through [`LaneLaw`], the plant's
//! (f + d) + g u, the integrator (Euler's step as `Plant::euler_of`, the command last),
//! the disturbance grid with its rotation and anchors),
//! and its rows go to its own [`Recorder`] exactly as the scalar loop sends them, so
//! every lane's [`Metrics`](crate::metrics::Metrics) and [`Stop`] are the scalar loop's
//! bits (tests/lanes.rs).
//!
//! A run that stops early (the envelope left by the barrier law, a non-finite value)
//! leaves its lane idle until the batch ends: its state is set to 0 so that it takes
//! the cheap paths, and nothing more is recorded for it. Refilling lanes from a queue
//! would need per-lane time and memo state (the lanes share t, the PPF memo's
//! decisions and the disturbance grid's anchors); the sweeps that use lanes rarely stop
//! early (the as-written and baseline laws are defined outside the envelope), so idle
//! lanes are rare (none of the 100,000 runs of `scale-100k.toml` stops early).
//!
//! [`dispatch`] picks the instruction set at run time.

pub mod dispatch;
pub mod record;

use crate::disturbance::{Disturbance, GridSignal, Signal, Sine, SineGrid};
use crate::plant::{OscillatorPlant, State};
use crate::simulate::{Integrator, SimConfig, Stop, finite2};
use crate::trace::{Exit, Recorder};
use core::ops::Not;
use ppsmc_core::StepError;
use ppsmc_core::lanes::law::{LaneKind, LaneLaw, LaneMeasurement};
use ppsmc_core::lanes::ppf::LanePpf;
use ppsmc_core::lanes::{F64x, Mask};
use ppsmc_core::law::Law;
use ppsmc_core::ppf::ExpPpf;

pub use dispatch::{Isa, IsaError, simulate_lanes, simulate_lanes_into, simulate_wide_avx512};
pub use record::{LaneMetrics, LaneRecorder, LaneRows, LaneStep, PerLane};

/// The disturbances lanes can run: a sine or a constant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LaneSignal {
    /// amplitude sin(omega t + phase), read on the grid by rotation as [`Sine::grid`].
    Sine(Sine),
    /// A constant.
    Constant(f64),
}

impl LaneSignal {
    /// The signal when lanes can run it.
    pub fn of(s: &Signal) -> Option<Self> {
        match s {
            Signal::Constant(c) => Some(LaneSignal::Constant(*c)),
            _ => s.as_sine().map(LaneSignal::Sine),
        }
    }
    /// The signal as a [`Signal`].
    pub fn signal(&self) -> Signal {
        match *self {
            LaneSignal::Sine(s) => Signal::Sine {
                amplitude: s.amplitude,
                omega: s.omega,
                phase: s.phase,
            },
            LaneSignal::Constant(c) => Signal::Constant(c),
        }
    }
}

/// One run for a lane; its disturbance a [`LaneSignal`] (the default) or any
/// [`Signal`] (`LaneRun<Signal>`, for [`Batch::of_signals`]).
#[derive(Debug, Clone, Copy)]
pub struct LaneRun<S = LaneSignal> {
    /// The plant.
    pub plant: OscillatorPlant,
    /// The law (second order).
    pub law: Law<f64, ExpPpf<f64>>,
    /// The disturbance.
    pub signal: S,
    /// The initial state.
    pub x0: State,
}

impl LaneRun {
    /// This run through the scalar loop ([`simulate_signal_into`](crate::simulate::simulate_signal_into)).
    pub fn simulate_scalar<R: Recorder>(&self, cfg: &SimConfig, rec: &mut R) -> Stop {
        self.any().simulate_scalar(cfg, rec)
    }

    /// The run with its disturbance as a [`Signal`].
    pub fn any(&self) -> LaneRun<Signal> {
        LaneRun {
            plant: self.plant,
            law: self.law,
            signal: self.signal.signal(),
            x0: self.x0,
        }
    }
}

impl LaneRun<Signal> {
    /// This run through the scalar loop ([`simulate_signal_into`](crate::simulate::simulate_signal_into)).
    pub fn simulate_scalar<R: Recorder>(&self, cfg: &SimConfig, rec: &mut R) -> Stop {
        crate::simulate::simulate_signal_into(
            &self.plant,
            &self.law,
            &self.signal,
            self.x0,
            cfg,
            rec,
        )
    }
}

/// The disturbance of N lanes read on the grid (a source of one value per lane per
/// grid point, in time order).
trait LaneSource<const N: usize> {
    /// d(t_k) of every lane for the next k.
    fn next_value(&mut self) -> F64x<N>;
}

/// One lane's grid reader, as the scalar loop reads its signal
/// ([`simulate_signal_into`](crate::simulate::simulate_signal_into): a sine through
/// [`Sine`]'s reader, any other signal through [`Signal`]'s); 0 for a lane past the
/// live ones.
enum OneGrid<G> {
    Sine(SineGrid),
    Other(G),
    Zero,
}

/// Each lane's own grid reader (module docs).
struct PerLaneGrid<G, const N: usize>([OneGrid<G>; N]);

impl<G: GridSignal, const N: usize> LaneSource<N> for PerLaneGrid<G, N> {
    #[inline(always)]
    fn next_value(&mut self) -> F64x<N> {
        let mut v = [0.0; N];
        for (v, g) in v.iter_mut().zip(&mut self.0) {
            *v = match g {
                OneGrid::Sine(s) => s.next_value(),
                OneGrid::Other(o) => o.next_value(),
                OneGrid::Zero => 0.0,
            };
        }
        F64x(v)
    }
}

/// The grid readers of the first `live` of `runs` with step `dt`.
fn lane_grids<const N: usize>(
    runs: &[LaneRun<Signal>; N],
    live: usize,
    dt: f64,
) -> PerLaneGrid<impl GridSignal + '_, N> {
    let mut l = 0;
    PerLaneGrid(runs.each_ref().map(|r| {
        l += 1;
        if l > live {
            OneGrid::Zero
        } else {
            match r.signal.as_sine() {
                Some(s) => OneGrid::Sine(s.grid(dt)),
                None => OneGrid::Other(r.signal.on_grid(dt)),
            }
        }
    }))
}

/// The disturbance of N lanes on the grid (all sines or all constants).
#[derive(Debug, Clone, Copy)]
enum LaneGrid<const N: usize> {
    Sine {
        amp: F64x<N>,
        omega: F64x<N>,
        phase: F64x<N>,
        s: F64x<N>,
        c: F64x<N>,
        sd: F64x<N>,
        cd: F64x<N>,
        dt: f64,
        k: u64,
    },
    Constant(F64x<N>),
}

impl<const N: usize> LaneGrid<N> {
    /// The lanes' grid of `sig` (all sines or all constants; `None` otherwise).
    fn of(sig: &[Signal; N], dt: f64) -> Option<Self> {
        let mut lane = [LaneSignal::Constant(0.0); N];
        for (l, s) in lane.iter_mut().zip(sig) {
            *l = LaneSignal::of(s)?;
        }
        Self::new(&lane, dt)
    }

    fn new(sig: &[LaneSignal; N], dt: f64) -> Option<Self> {
        if let Some(c) = each(sig, |s| match s {
            LaneSignal::Constant(c) => Some(*c),
            LaneSignal::Sine(_) => None,
        }) {
            return Some(LaneGrid::Constant(c));
        }
        let part = |f: fn(&Sine) -> f64| {
            each(sig, |s| match s {
                LaneSignal::Sine(x) => Some(f(x)),
                LaneSignal::Constant(_) => None,
            })
        };
        let (amp, omega, phase) = (
            part(|s| s.amplitude)?,
            part(|s| s.omega)?,
            part(|s| s.phase)?,
        );
        let (mut sd, mut cd) = (F64x::splat(0.0), F64x::splat(0.0));
        for l in 0..N {
            let (a, b) = libm::sincos(omega.lane(l) * dt);
            sd.set(l, a);
            cd.set(l, b);
        }
        Some(LaneGrid::Sine {
            amp,
            omega,
            phase,
            s: F64x::splat(0.0),
            c: F64x::splat(1.0),
            sd,
            cd,
            dt,
            k: 0,
        })
    }
}

impl<const N: usize> LaneSource<N> for LaneGrid<N> {
    /// d(t_k) of every lane for the next k, as `SineGrid::next_value`.
    #[inline(always)]
    fn next_value(&mut self) -> F64x<N> {
        match self {
            LaneGrid::Constant(c) => *c,
            LaneGrid::Sine {
                amp,
                omega,
                phase,
                s,
                c,
                sd,
                cd,
                dt,
                k,
            } => {
                if *k % crate::disturbance::SineGrid::ANCHOR == 0 {
                    let t = *k as f64 * *dt;
                    for l in 0..N {
                        let (a, b) = libm::sincos(omega.lane(l) * t + phase.lane(l));
                        s.set(l, a);
                        c.set(l, b);
                    }
                } else {
                    let (s0, c0) = (*s, *c);
                    *s = s0 * *cd + c0 * *sd;
                    *c = c0 * *cd - s0 * *sd;
                }
                *k += 1;
                *amp * *s
            }
        }
    }
}

/// The lanes' values of `f`, or `None` if one lane has none.
fn each<T, const N: usize>(v: &[T; N], f: impl Fn(&T) -> Option<f64>) -> Option<F64x<N>> {
    let mut r = [0.0; N];
    for (r, x) in r.iter_mut().zip(v) {
        *r = f(x)?;
    }
    Some(F64x(r))
}

/// N runs ready to step together (see [`Batch::new`]).
#[derive(Debug, Clone)]
pub struct Batch<const N: usize> {
    runs: [LaneRun<Signal>; N],
    live: usize,
    law: LaneLaw<N>,
    ppf: LanePpf<N>,
    /// The disturbance in lanes; `None`: each lane reads its own (module docs).
    grid: Option<LaneGrid<N>>,
    /// The disturbance grid's step (dt, or dt/2 for RK4).
    dt_grid: f64,
    /// -2 zeta wn and wn^2 per lane (the oscillator's f = a e2 - b e1, as
    /// `Oscillator::f` forms it).
    a: F64x<N>,
    b: F64x<N>,
    cfg: SimConfig,
}

impl<const N: usize> Batch<N> {
    /// The batch of `runs` (1 ..= N; the lanes past them repeat the first run and are
    /// not recorded); `None` when the runs cannot share lanes: their laws differ in
    /// shape (`same_shape`) or a law is not second order. Sines in every lane (or
    /// constants in every lane) are read in lanes, any other mix lane by lane.
    pub fn new(runs: &[LaneRun], cfg: &SimConfig) -> Option<Self> {
        let any: Vec<LaneRun<Signal>> = runs.iter().map(LaneRun::any).collect();
        Self::of_signals(&any, cfg)
    }

    /// [`Batch::new`] for runs with any [`Signal`]: the lanes whose signals are not all
    /// sines or all constants read each lane's own signal with the scalar loop's reader
    /// (module docs).
    pub fn of_signals(runs: &[LaneRun<Signal>], cfg: &SimConfig) -> Option<Self> {
        let first = runs.first()?;
        if runs.len() > N {
            return None;
        }
        let all: [LaneRun<Signal>; N] =
            core::array::from_fn(|l| runs.get(l).unwrap_or(first).clone());
        let (law, ppf) = LaneLaw::new(&all.each_ref().map(|r| r.law))?;
        let dt_grid = if cfg.integrator == Integrator::Rk4 {
            0.5 * cfg.dt
        } else {
            cfg.dt
        };
        let grid = LaneGrid::of(&all.each_ref().map(|r| r.signal.clone()), dt_grid);
        let osc = all.each_ref().map(|r| r.plant.0);
        Some(Self {
            runs: all,
            live: runs.len(),
            law,
            ppf,
            grid,
            dt_grid,
            a: F64x(osc.map(|o| -2.0 * o.zeta() * o.wn())),
            b: F64x(osc.map(|o| o.wn() * o.wn())),
            cfg: *cfg,
        })
    }

    /// The runs that are recorded.
    pub fn live(&self) -> usize {
        self.live
    }

    /// Whether the disturbance is read in lanes (every lane a sine, or every lane a
    /// constant) rather than lane by lane.
    pub fn grid_in_lanes(&self) -> bool {
        self.grid.is_some()
    }

    /// Every live run through the scalar loop (the `scalar` path).
    pub fn simulate_scalar<R: Recorder>(&self, recs: &mut [R]) -> [Stop; N] {
        let mut stops = [Stop::Horizon; N];
        for ((run, rec), stop) in self.runs.iter().zip(recs.iter_mut()).zip(&mut stops) {
            *stop = run.simulate_scalar(&self.cfg, rec);
        }
        stops
    }

    /// f(e1, e2) of every lane.
    #[inline(always)]
    fn f(&self, x: &[F64x<N>; 2]) -> F64x<N> {
        self.a * x[1] - self.b * x[0]
    }

    /// The state derivative [e2, (f + d) + g u] with g = 1.
    #[inline(always)]
    fn deriv(&self, x: &[F64x<N>; 2], u: F64x<N>, d: F64x<N>) -> [F64x<N>; 2] {
        [x[1], (self.f(x) + d) + F64x::splat(1.0) * u]
    }

    /// One step of the plant (Euler or RK4 as `simulate::step_plant`); returns the
    /// next state and d(t + dt).
    #[inline(always)]
    fn step_plant<const RK4: bool, G: LaneSource<N>>(
        &self,
        grid: &mut G,
        x: &[F64x<N>; 2],
        u: F64x<N>,
        d: F64x<N>,
    ) -> ([F64x<N>; 2], F64x<N>) {
        let dt = F64x::splat(self.cfg.dt);
        let add =
            |x: &[F64x<N>; 2], h: F64x<N>, k: &[F64x<N>; 2]| [x[0] + h * k[0], x[1] + h * k[1]];
        if RK4 {
            let d_mid = grid.next_value();
            let d_end = grid.next_value();
            let h2 = F64x::splat(0.5 * self.cfg.dt);
            let k1 = self.deriv(x, u, d);
            let k2 = self.deriv(&add(x, h2, &k1), u, d_mid);
            let k3 = self.deriv(&add(x, h2, &k2), u, d_mid);
            let k4 = self.deriv(&add(x, dt, &k3), u, d_end);
            let two = F64x::splat(2.0);
            let w = F64x::splat(self.cfg.dt / 6.0);
            let x1 = [
                x[0] + w * (((k1[0] + two * k2[0]) + two * k3[0]) + k4[0]),
                x[1] + w * (((k1[1] + two * k2[1]) + two * k3[1]) + k4[1]),
            ];
            (x1, d_end)
        } else {
            // Plant::euler_of with g = 1: (e2 + dt (f + d)) + (dt 1) u, dt 1 = dt.
            let x1 = [x[0] + dt * x[1], (x[1] + dt * (self.f(x) + d)) + dt * u];
            (x1, grid.next_value())
        }
    }
}

/// The lanes' loop (the body every instruction-set copy inlines).
#[inline(always)]
pub(crate) fn run_batch<const N: usize, R: LaneRecorder<N>>(
    b: &Batch<N>,
    rec: &mut R,
) -> [Stop; N] {
    let rk4 = b.cfg.integrator == Integrator::Rk4;
    match b.grid {
        Some(g) if rk4 => run_loop::<N, true, R, _>(b, rec, g),
        Some(g) => run_loop::<N, false, R, _>(b, rec, g),
        None => {
            let g = lane_grids(&b.runs, b.live, b.dt_grid);
            if rk4 {
                run_loop::<N, true, R, _>(b, rec, g)
            } else {
                run_loop::<N, false, R, _>(b, rec, g)
            }
        }
    }
}

/// The lanes' loop for an Euler batch whose disturbance is read in lanes (every lane a
/// sine or every lane a constant); `None` for any other batch. One loop copy instead of
/// [`run_batch`]'s four, for the wide batches compiled for one instruction set only.
#[inline(always)]
pub(crate) fn run_euler_in_lanes<const N: usize, R: LaneRecorder<N>>(
    b: &Batch<N>,
    rec: &mut R,
) -> Option<[Stop; N]> {
    match b.grid {
        Some(g) if b.cfg.integrator == Integrator::Euler => {
            Some(run_loop::<N, false, R, _>(b, rec, g))
        }
        _ => None,
    }
}

// Inlined into each instruction-set copy in optimised builds; a function of its own
// in unoptimised ones, whose frames (four loop copies inlined) would overflow a test
// thread's stack.
#[cfg_attr(not(debug_assertions), inline(always))]
#[cfg_attr(debug_assertions, inline(never))]
fn run_loop<const N: usize, const RK4: bool, R: LaneRecorder<N>, G: LaneSource<N>>(
    b: &Batch<N>,
    rec: &mut R,
    mut grid: G,
) -> [Stop; N] {
    let n = b.cfg.steps();
    let dt = b.cfg.dt;
    let live = b.live.min(N);
    let mut stops = [Stop::Horizon; N];
    let mut active = Mask::<N>::splat(false);
    let mut x = [F64x::splat(0.0); 2];
    for l in 0..live {
        rec.reserve(l, n + 1);
        let x0 = b.runs.get(l).map_or([0.0; 2], |r| r.x0);
        if finite2(&x0) {
            active.set(l, true);
            x[0].set(l, x0[0]);
            x[1].set(l, x0[1]);
        } else if let Some(s) = stops.get_mut(l) {
            *s = Stop::NonFinite { t: 0.0 };
        }
    }
    let barrier = b.law.kind() == LaneKind::PpfBarrier;
    let mut ppf = b.ppf;
    let mut d = grid.next_value();
    let n = n as i64;
    let mut k: i64 = 0;
    while active.any() {
        let t = k as f64 * dt;
        let m = LaneMeasurement {
            t,
            e1: x[0],
            e2: x[1],
            f: b.f(&x),
            g: F64x::splat(1.0),
        };
        let out = b.law.step(&mut ppf, &m);
        let stopped = out.fail.and(active);
        if stopped.any() {
            for (l, s) in stops.iter_mut().enumerate().take(live) {
                if let (true, Some(e)) = (stopped.test(l), b.law.error(&m, &out, l)) {
                    *s = refused(rec, l, e, t, [x[0].lane(l), x[1].lane(l)], d.lane(l));
                }
            }
            active = active.and(stopped.not());
        }
        let rows = LaneRows {
            t,
            x: &x,
            out: &out,
            has_xi: barrier,
            d,
        };
        rec.record(&rows, active);
        if k == n {
            break;
        }
        (x, d) = b.step_plant::<RK4, G>(&mut grid, &x, out.u, d);
        let bad = x[0].finite().and(x[1].finite()).not().and(active);
        if bad.any() {
            for (l, s) in stops.iter_mut().enumerate().take(live) {
                if bad.test(l) {
                    *s = Stop::NonFinite { t: t + dt };
                }
            }
            active = active.and(bad.not());
        }
        // Idle lanes hold 0 (cheap paths, no NaN).
        let zero = F64x::splat(0.0);
        x = [
            F64x::select(active, x[0], zero),
            F64x::select(active, x[1], zero),
        ];
        k += 1;
    }
    stops
}

/// Ends lane l at t where the law refused the sample (as `simulate::refused`): the exit
/// sample when the state was outside the envelope, then the stop.
#[cold]
fn refused<const N: usize, R: LaneRecorder<N>>(
    rec: &mut R,
    l: usize,
    e: StepError,
    t: f64,
    x: State,
    d: f64,
) -> Stop {
    if let StepError::OutsideEnvelope { rho, .. } = e {
        rec.exit(l, &Exit { t, x, rho, d });
    }
    let stop = Stop::from_step(e, t);
    rec.stopped(l, &stop);
    stop
}
