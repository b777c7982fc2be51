//! The disturbance families of the search: parameters in the unit cube -> a signal as
//! a scenario file writes it, and the sliding-aligned fixed point.

use super::{Case, Problem, SEGMENTS, SINES, fold};
use crate::scenario::SignalSpec;
use ppsmc_sim::disturbance::Piecewise;
use ppsmc_sim::prelude::*;
use serde::Serialize;

/// Segments shorter than this are merged into the previous level (sliding-aligned).
const MIN_SEGMENT: f64 = 0.01;

/// At most this many levels in a sliding-aligned signal.
const MAX_LEVELS: usize = 400;

/// Where a case comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Family {
    /// A sum of sines with free frequencies and phases.
    MultiSine,
    /// Piecewise-constant levels of free durations.
    BangBang,
    /// +-d_max sgn(s(t)) on the run's own sliding variable.
    SlidingAligned,
    /// Uniform Monte Carlo.
    Uniform,
}

impl Family {
    /// The name in outputs.
    pub fn name(self) -> &'static str {
        match self {
            Family::MultiSine => "multi_sine",
            Family::BangBang => "bang_bang",
            Family::SlidingAligned => "sliding_aligned",
            Family::Uniform => "uniform",
        }
    }
    /// Parameters of the disturbance.
    pub(crate) fn dims(self) -> usize {
        match self {
            Family::MultiSine => 3 * SINES,
            Family::BangBang => 2 * SEGMENTS,
            _ => 0,
        }
    }
    /// The signal of parameters `u` (folded into [0, 1]) bounded by d_max.
    pub(crate) fn spec(self, u: &[f64], d_max: f64, t_end: f64) -> SignalSpec {
        let at = |i: usize| fold(u.get(i).copied().unwrap_or(0.5));
        match self {
            Family::MultiSine => {
                let w: Vec<f64> = (0..SINES).map(|i| 0.01 + at(3 * i)).collect();
                let total: f64 = w.iter().sum();
                SignalSpec::Sum {
                    parts: (0..SINES)
                        .map(|i| SignalSpec::Sine {
                            amplitude: d_max * w.get(i).copied().unwrap_or(0.0) / total,
                            omega: 0.5 * 80.0_f64.powf(at(3 * i + 1)),
                            phase: std::f64::consts::TAU * at(3 * i + 2),
                        })
                        .collect(),
                }
            }
            Family::BangBang => {
                let mut times = Vec::new();
                let mut t = 0.0;
                for i in 0..SEGMENTS - 1 {
                    t += 0.02 + 0.98 * at(SEGMENTS + i);
                    if t >= t_end {
                        break;
                    }
                    times.push(t);
                }
                let levels = (0..=times.len())
                    .map(|i| d_max * (3.0 * (2.0 * at(i) - 1.0)).clamp(-1.0, 1.0))
                    .collect();
                SignalSpec::PiecewiseConstant { times, levels }
            }
            _ => SignalSpec::None,
        }
    }
}

/// The simulator's signal of a spec written by the search or Monte Carlo.
pub(super) fn signal_of(spec: &SignalSpec, t_end: f64) -> Signal {
    match spec {
        SignalSpec::Sine {
            amplitude,
            omega,
            phase,
        } => Signal::Sine {
            amplitude: *amplitude,
            omega: *omega,
            phase: *phase,
        },
        SignalSpec::Constant { value } => Signal::Constant(*value),
        SignalSpec::Step { t0, before, after } => Signal::Step {
            t0: *t0,
            before: *before,
            after: *after,
        },
        SignalSpec::Random { bound, tau, seed } => {
            Signal::Random(RandomSignal::new(*bound, *tau, t_end, *seed))
        }
        SignalSpec::Sum { parts } => {
            Signal::Sum(parts.iter().map(|p| signal_of(p, t_end)).collect())
        }
        SignalSpec::PiecewiseConstant { times, levels } => Signal::Piecewise(Piecewise {
            times: times.clone(),
            levels: levels.clone(),
        }),
        SignalSpec::None => Signal::Constant(0.0),
    }
}

/// +-d_max sgn(s) along a trace (segments shorter than [`MIN_SEGMENT`] merged, at most
/// [`MAX_LEVELS`] levels).
fn aligned_signal(trace: &Trace, sign: f64, d_max: f64) -> SignalSpec {
    let mut times = Vec::new();
    let mut levels = vec![sign * d_max];
    let mut last_switch = f64::NEG_INFINITY;
    for (t, s) in trace.t.iter().zip(&trace.s) {
        let want = if *s > 0.0 {
            sign * d_max
        } else if *s < 0.0 {
            -sign * d_max
        } else {
            continue;
        };
        let cur = levels.last().copied().unwrap_or(want);
        if times.is_empty() && *t == 0.0 {
            levels = vec![want];
            continue;
        }
        if want != cur && *t - last_switch >= MIN_SEGMENT && levels.len() < MAX_LEVELS {
            times.push(*t);
            levels.push(want);
            last_switch = *t;
        }
    }
    SignalSpec::PiecewiseConstant { times, levels }
}

/// The sliding-aligned family from the best initial condition so far: for each sign,
/// d = +-d_max sgn(s) on the previous run's s, iterated (at most `budget` runs).
pub(super) fn aligned(
    pb: &Problem<'_>,
    seed: &Case,
    budget: usize,
    tick: &(dyn Fn() + Sync),
) -> Case {
    let start = super::Start::of(seed, pb.scn.sim.dt);
    let d_max = pb.scn.d_max;
    let mut best: Option<Case> = None;
    for sign in [1.0, -1.0] {
        let mut spec = SignalSpec::Constant {
            value: sign * d_max,
        };
        for _ in 0..budget / 2 {
            let mut trace = Trace::default();
            let case = pb.run(
                Family::SlidingAligned,
                &start,
                spec.clone(),
                Some(&mut trace),
            );
            tick();
            let next = aligned_signal(&trace, sign, d_max);
            if best.as_ref().is_none_or(|b| case.severity > b.severity) {
                best = Some(case);
            }
            if next == spec {
                break;
            }
            spec = next;
        }
    }
    best.unwrap_or_else(|| seed.clone())
}
