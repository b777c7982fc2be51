//! Matched disturbances d(t) with a known bound |d| <= d_max (`eq:disturbance`).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A disturbance signal: its value at t and a bound that holds for all t.
pub trait Disturbance {
    /// d(t).
    fn value(&self, t: f64) -> f64;
    /// A bound d_max with |d(t)| <= d_max for all t.
    fn bound(&self) -> f64;
    /// The values d(t_k) on the simulation grid t_k = k dt, k = 0, 1, 2, ..., one per
    /// call of [`GridSignal::next_value`]. The default evaluates `value(k dt)`; a sine
    /// overrides it with a rotation that costs a few multiplications instead of a
    /// `sin` (see [`SineGrid`]).
    fn on_grid(&self, dt: f64) -> impl GridSignal + '_ {
        Sampled { d: self, dt, k: 0 }
    }
}

/// A disturbance read in time order on a fixed grid (see [`Disturbance::on_grid`]).
pub trait GridSignal {
    /// d(t_k) for the next k (starting at k = 0).
    fn next_value(&mut self) -> f64;
}

/// The default grid reader: `value(k dt)`.
#[derive(Debug, Clone)]
pub struct Sampled<'a, D: ?Sized> {
    d: &'a D,
    dt: f64,
    k: u64,
}

impl<D: Disturbance + ?Sized> GridSignal for Sampled<'_, D> {
    #[inline(always)]
    fn next_value(&mut self) -> f64 {
        let t = self.k as f64 * self.dt;
        self.k += 1;
        self.d.value(t)
    }
}

/// The built-in disturbances.
#[derive(Debug, Clone, PartialEq)]
pub enum Signal {
    /// amplitude sin(omega t + phase); omega in rad/s, phase in rad.
    Sine {
        /// Amplitude (>= 0).
        amplitude: f64,
        /// Angular frequency, rad/s.
        omega: f64,
        /// Phase, rad.
        phase: f64,
    },
    /// A constant value.
    Constant(f64),
    /// `before` for t < t0, `after` from t0 on.
    Step {
        /// Switching time, s.
        t0: f64,
        /// Value before t0.
        before: f64,
        /// Value from t0.
        after: f64,
    },
    /// The sum of the parts.
    Sum(Vec<Signal>),
    /// A seeded random signal bounded by construction: knots every `tau` seconds with
    /// values uniform in [-bound, bound], joined linearly.
    Random(RandomSignal),
    /// Piecewise constant: `levels[0]` before `times[0]`, `levels[i]` on
    /// [times[i-1], times[i]), the last level after the last time (`times` increasing,
    /// one fewer than `levels`); bang-bang when every level is +-d_max.
    Piecewise(Piecewise),
}

/// A piecewise-constant signal (see [`Signal::Piecewise`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Piecewise {
    /// Switching times, s, increasing.
    pub times: Vec<f64>,
    /// The levels, one more than the times.
    pub levels: Vec<f64>,
}

impl Piecewise {
    /// The level at t (0 when there is none).
    pub fn value(&self, t: f64) -> f64 {
        let i = self.times.partition_point(|&ti| ti <= t);
        self.levels.get(i).copied().unwrap_or(0.0)
    }
    /// max |level|.
    pub fn bound(&self) -> f64 {
        self.levels.iter().fold(0.0, |a, l| a.max(l.abs()))
    }
}

impl Signal {
    /// The paper's disturbance d(t) = 0.25 sin(10 t).
    pub fn paper() -> Self {
        Signal::Sine {
            amplitude: 0.25,
            omega: 10.0,
            phase: 0.0,
        }
    }
}

impl Disturbance for Signal {
    #[inline]
    fn value(&self, t: f64) -> f64 {
        match self {
            Signal::Sine {
                amplitude,
                omega,
                phase,
            } => Sine {
                amplitude: *amplitude,
                omega: *omega,
                phase: *phase,
            }
            .value(t),
            Signal::Constant(c) => *c,
            Signal::Step { t0, before, after } => {
                if t < *t0 {
                    *before
                } else {
                    *after
                }
            }
            Signal::Sum(parts) => sum_value(parts, t),
            Signal::Random(r) => r.value(t),
            Signal::Piecewise(p) => p.value(t),
        }
    }
    fn bound(&self) -> f64 {
        match self {
            Signal::Sine { amplitude, .. } => amplitude.abs(),
            Signal::Constant(c) => c.abs(),
            Signal::Step { before, after, .. } => before.abs().max(after.abs()),
            Signal::Sum(parts) => parts.iter().map(Disturbance::bound).sum(),
            Signal::Random(r) => r.bound,
            Signal::Piecewise(p) => p.bound(),
        }
    }
    fn on_grid(&self, dt: f64) -> impl GridSignal + '_ {
        match self.as_sine() {
            Some(sine) => SignalGrid::Sine(sine.grid(dt)),
            None => SignalGrid::Value(Sampled { d: self, dt, k: 0 }),
        }
    }
}

/// [`Signal`]'s grid reader: a rotation for a sine, `value(k dt)` otherwise.
#[derive(Debug, Clone)]
pub enum SignalGrid<'a> {
    /// A sine.
    Sine(SineGrid),
    /// Any other signal.
    Value(Sampled<'a, Signal>),
}

impl GridSignal for SignalGrid<'_> {
    #[inline(always)]
    fn next_value(&mut self) -> f64 {
        match self {
            SignalGrid::Sine(g) => g.next_value(),
            SignalGrid::Value(g) => g.next_value(),
        }
    }
}

impl Signal {
    /// The signal as a [`Sine`] when it is one.
    pub fn as_sine(&self) -> Option<Sine> {
        match *self {
            Signal::Sine {
                amplitude,
                omega,
                phase,
            } => Some(Sine {
                amplitude,
                omega,
                phase,
            }),
            _ => None,
        }
    }
}

/// d(t) = amplitude sin(omega t + phase) as its own type: the simulator runs a
/// [`Signal::Sine`] through it so that the loop needs no match on the signal's kind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sine {
    /// Amplitude.
    pub amplitude: f64,
    /// Angular frequency, rad/s.
    pub omega: f64,
    /// Phase, rad.
    pub phase: f64,
}

impl Disturbance for Sine {
    #[inline]
    fn value(&self, t: f64) -> f64 {
        self.amplitude * libm::sin(self.omega * t + self.phase)
    }
    fn bound(&self) -> f64 {
        self.amplitude.abs()
    }
    fn on_grid(&self, dt: f64) -> impl GridSignal + '_ {
        self.grid(dt)
    }
}

impl Sine {
    /// The grid reader of this sine with step `dt`.
    pub fn grid(&self, dt: f64) -> SineGrid {
        let (sd, cd) = libm::sincos(self.omega * dt);
        SineGrid {
            sine: *self,
            dt,
            k: 0,
            s: 0.0,
            c: 1.0,
            sd,
            cd,
        }
    }
}

/// A sine read on the grid t_k = k dt by rotation: (sin, cos) of the phase
/// theta_k = omega t_k + phase advance by the fixed rotation through omega dt (four
/// multiplications), and every [`SineGrid::ANCHOR`] steps they are recomputed exactly
/// from theta_k with `libm::sincos`, so that rounding cannot build up. At the anchors the
/// value is bit-identical to [`Sine::value`]; between them it differs by at most a few
/// ulps times the steps since the anchor (a test bounds it by 1e-13 |amplitude|).
#[derive(Debug, Clone)]
pub struct SineGrid {
    sine: Sine,
    dt: f64,
    k: u64,
    s: f64,
    c: f64,
    sd: f64,
    cd: f64,
}

impl SineGrid {
    /// Steps between exact evaluations (a power of two).
    pub const ANCHOR: u64 = 64;
}

impl GridSignal for SineGrid {
    #[inline(always)]
    fn next_value(&mut self) -> f64 {
        if self.k % Self::ANCHOR == 0 {
            let t = self.k as f64 * self.dt;
            (self.s, self.c) = libm::sincos(self.sine.omega * t + self.sine.phase);
        } else {
            let (s, c) = (self.s, self.c);
            self.s = s * self.cd + c * self.sd;
            self.c = c * self.cd - s * self.sd;
        }
        self.k += 1;
        self.sine.amplitude * self.s
    }
}

/// Kept out of line so that the recursive `Sum` arm does not stop `Signal::value` from
/// being inlined into the simulation loop.
#[inline(never)]
fn sum_value(parts: &[Signal], t: f64) -> f64 {
    parts.iter().map(|p| p.value(t)).sum()
}

/// A seeded, bounded random signal (piecewise linear between random knots).
///
/// Knot k is `bound (2 u_k - 1)`, u_k the k-th `f64` of ChaCha8 seeded with the seed.
/// The knots are generated in chunks of [`RandomSignal::CHUNK`] on first use (the
/// generator jumps to a chunk's first word), so a long horizon costs memory only for
/// the part a run reaches, and every knot up to the horizon exists: the signal never
/// holds a value it was not drawn to hold (at most [`RandomSignal::MAX_KNOTS`] knots;
/// scenario and sweep files with more are refused at load).
#[derive(Debug, Clone)]
pub struct RandomSignal {
    bound: f64,
    tau: f64,
    seed: u64,
    n: u64,
    chunks: Box<[std::sync::OnceLock<Box<[f64]>>]>,
}

impl PartialEq for RandomSignal {
    fn eq(&self, o: &Self) -> bool {
        (self.bound, self.tau, self.seed, self.n) == (o.bound, o.tau, o.seed, o.n)
    }
}

impl RandomSignal {
    /// Knots per chunk generated at once (2^16: 512 KiB).
    pub const CHUNK: u64 = 1 << 16;
    /// At most this many knots (2^34, about 1.7e10); more are cut to this many (the
    /// loaders refuse such a signal first, naming the key).
    pub const MAX_KNOTS: u64 = 1 << 34;

    /// The number of knots over `[0, t_end]`: `ceil(t_end / tau) + 2` (infinite or above
    /// [`Self::MAX_KNOTS`] when `tau` is too small for the horizon).
    pub fn knots_for(tau: f64, t_end: f64) -> f64 {
        (t_end.max(0.0) / tau).ceil() + 2.0
    }

    /// Knots every `tau` s over [0, t_end] (plus one), values uniform in [-bound, bound]
    /// drawn from ChaCha8 seeded with `seed`. The same seed gives the same signal on
    /// every machine. `tau` and `t_end` must be > 0 and `bound` >= 0.
    pub fn new(bound: f64, tau: f64, t_end: f64, seed: u64) -> Self {
        let tau = if tau > 0.0 && tau.is_finite() {
            tau
        } else {
            0.1
        };
        let bound = if bound.is_finite() { bound.abs() } else { 0.0 };
        let k = Self::knots_for(tau, t_end);
        let n = if k.is_finite() && k < Self::MAX_KNOTS as f64 {
            k as u64
        } else {
            Self::MAX_KNOTS
        };
        let chunks = (0..n.div_ceil(Self::CHUNK))
            .map(|_| std::sync::OnceLock::new())
            .collect();
        Self {
            bound,
            tau,
            seed,
            n,
            chunks,
        }
    }

    /// The number of knots.
    pub fn knots(&self) -> u64 {
        self.n
    }

    /// Chunk `c` of the knots: the generator advanced to word `2 c CHUNK` (each `f64`
    /// takes one `u64`, two words).
    #[cold]
    fn chunk(&self, c: u64) -> Box<[f64]> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_word_pos(u128::from(2 * c * Self::CHUNK));
        let len = (self.n - c * Self::CHUNK).min(Self::CHUNK);
        (0..len)
            .map(|_| self.bound * (2.0 * rng.random::<f64>() - 1.0))
            .collect()
    }

    /// Knot `i` (none past the last).
    #[inline]
    fn knot(&self, i: u64) -> Option<f64> {
        if i >= self.n {
            return None;
        }
        let c = i / Self::CHUNK;
        let chunk = self.chunks.get(c as usize)?.get_or_init(|| self.chunk(c));
        chunk.get((i % Self::CHUNK) as usize).copied()
    }

    /// d(t), linear between knots; held at the last knot past the end (after t_end +
    /// tau, beyond every horizon the signal was built for).
    #[inline]
    pub fn value(&self, t: f64) -> f64 {
        let p = (t.max(0.0)) / self.tau;
        let f = p.floor();
        let i = if f < self.n as f64 { f as u64 } else { self.n };
        let w = p - f;
        match (self.knot(i), self.knot(i + 1)) {
            (Some(a), Some(b)) => a + w * (b - a),
            (Some(a), None) => a,
            _ => self
                .n
                .checked_sub(1)
                .and_then(|l| self.knot(l))
                .unwrap_or(0.0),
        }
    }
}

#[cfg(test)]
mod random_tests {
    use super::*;

    /// The knots as the signal drew them before chunks: one generator, in order.
    fn sequential(bound: f64, n: usize, seed: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| bound * (2.0 * rng.random::<f64>() - 1.0))
            .collect()
    }

    #[test]
    fn chunked_knots_are_the_sequential_generator_s_bit_for_bit() {
        let n = 3 * RandomSignal::CHUNK as usize + 17;
        let tau = 1e-3;
        let r = RandomSignal::new(0.5, tau, (n - 2) as f64 * tau, 9);
        assert_eq!(r.knots(), n as u64);
        let want = sequential(0.5, n, 9);
        // Read the chunks out of order: each one is generated from its own jump.
        for i in [
            n - 1,
            5,
            2 * RandomSignal::CHUNK as usize + 3,
            0,
            RandomSignal::CHUNK as usize,
        ] {
            assert_eq!(r.knot(i as u64), Some(want[i]), "knot {i}");
        }
        assert_eq!(r.value(5.0 * tau), want[5]);
        assert_eq!(r.knot(n as u64), None);
    }

    #[test]
    fn a_signal_past_ten_million_knots_keeps_varying() {
        // tau = 1e-6 over 20 s: 2e7 knots (the signal used to hold its value after 1e7).
        let r = RandomSignal::new(1.0, 1e-6, 20.0, 3);
        assert_eq!(r.knots(), 20_000_002);
        let late: Vec<f64> = (0..5).map(|k| r.value(15.0 + k as f64 * 1e-6)).collect();
        assert!(late.windows(2).all(|w| w[0] != w[1]), "{late:?}");
        assert!(late.iter().all(|v| v.abs() <= 1.0));
        // Far past the horizon the last knot is held (no panic, no index overflow).
        assert_eq!(r.value(1e300), r.value(1e299));
        assert!(RandomSignal::new(1.0, 1e-300, 1e300, 1).knots() == RandomSignal::MAX_KNOTS);
    }
}

impl<D: Disturbance + ?Sized> Disturbance for &D {
    fn value(&self, t: f64) -> f64 {
        (**self).value(t)
    }
    fn bound(&self) -> f64 {
        (**self).bound()
    }
    fn on_grid(&self, dt: f64) -> impl GridSignal + '_ {
        (**self).on_grid(dt)
    }
}

#[cfg(test)]
mod piecewise_tests {
    use super::*;

    #[test]
    fn piecewise_levels_and_bound() {
        let p = Signal::Piecewise(Piecewise {
            times: vec![1.0, 2.5],
            levels: vec![0.25, -0.25, 0.1],
        });
        let v: Vec<f64> = [0.0, 0.99, 1.0, 2.0, 2.5, 9.0]
            .iter()
            .map(|&t| p.value(t))
            .collect();
        assert_eq!(v, [0.25, 0.25, -0.25, -0.25, 0.1, 0.1]);
        assert_eq!(p.bound(), 0.25);
    }
}
