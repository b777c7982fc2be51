//! One seeded Monte Carlo sampler: per-run generators (ChaCha8), uniform draws, initial
//! states in a box or a fraction of the envelope, and sine or random disturbances.
//!
//! A [`Sampler`] turns one seed into one independent generator per run: run `r` gets a
//! [`Draws`] whose values depend only on the seed and `r`, so runs can be spread over
//! threads in any order and any run can be replayed alone. Two seedings:
//!
//! - [`Sampler::new`] (the sweep's): run `r` is ChaCha8 seeded with
//!   [`run_seed`]`(seed, r)` = `splitmix64(seed ^ splitmix64(r))`;
//! - [`Sampler::sequential`]: run `r` is ChaCha8 seeded with `seed + r` (wrapping), the
//!   seeding of `ppsmc tune`'s robustness check.
//!
//! Every draw takes one `f64` (or one `u64`) from the generator, in the order of the
//! calls, so a caller that draws the same values in the same order gets the same
//! numbers. A uniform draw in `[lo, hi]` is `lo + (hi - lo) u` ([`Draws::uniform`]); a
//! symmetric one in `[-h, h]` is `h (2u - 1)` ([`Draws::symmetric`]; not bit-identical to
//! `uniform([-h, h])`, so pick the one a result was recorded with). A fixed value given as
//! a [`Draw`] still takes its draw, so fixing one value does not shift the others.
//!
//! # Drawing a run
//!
//! An initial state in a box, or e1 in a fraction `f` of the envelope `|e1| < rho0`
//! (uniform in `[-f rho0, f rho0]`), and a disturbance bounded by the design bound
//! `d_max`: a sine `d_max sin(omega t + phase)` or a seeded random signal.
//!
//! ```
//! use ppsmc_engine::montecarlo::{Draw, Sampler};
//! let (rho0, d_max, t_end) = (2.5, 0.25, 10.0);
//! let sampler = Sampler::new(42);
//! let mut d = sampler.run(7); // run 7: the same numbers on every machine
//! let e1 = d.envelope(0.9, rho0); // uniform in [-0.9 rho0, 0.9 rho0]
//! let e2 = d.uniform([-0.5, 0.5]); // a box side
//! let sine = d.sine(
//!     Draw::Fixed(d_max),                          // amplitude d_max
//!     Draw::Uniform([1.0, 20.0]),                  // omega, rad/s
//!     Draw::Uniform([0.0, std::f64::consts::TAU]), // phase
//! );
//! assert!(e1.abs() <= 0.9 * rho0 && e2.abs() <= 0.5);
//! let signal = sine.signal(t_end); // a ppsmc_sim Signal for Scenario::simulate
//! # let _ = signal;
//! // A random signal bounded by d_max, knots every tau in [0.05, 0.5] s:
//! let random = sampler.run(8).random(Draw::Fixed(d_max), Draw::Uniform([0.05, 0.5]));
//! assert_eq!(sampler.run(8).random(Draw::Fixed(d_max), Draw::Uniform([0.05, 0.5])), random);
//! ```
//!
//! `ppsmc tune`'s robustness draws (run i: e1 = m rho0 (2u - 1), e2 = E (2u - 1), then
//! omega = 1 + 19 u and phase = 2 pi u, or tau = 0.05 + 0.45 u and a `u64` seed) are
//! `Sampler::sequential(seed).run(i)` with [`Draws::symmetric`] for the state and
//! [`Draws::affine`] / [`Draws::bits`] for the disturbance.

use ppsmc_sim::prelude::{RandomSignal, Signal};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// SplitMix64's finaliser.
pub fn splitmix64(z: u64) -> u64 {
    let mut z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of Monte Carlo draw `r` of a sweep with seed `seed`.
pub fn run_seed(seed: u64, r: u64) -> u64 {
    splitmix64(seed ^ splitmix64(r))
}

/// A number (fixed) or `[lo, hi]` (uniform), as a sweep file writes a Monte Carlo value.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(untagged, expecting = "a number, or [lo, hi] for a uniform draw")]
pub enum Draw {
    /// A fixed value.
    Fixed(f64),
    /// Uniform in [lo, hi].
    Uniform([f64; 2]),
}

impl Draw {
    /// `[lo, hi]` (`[v, v]` for a fixed value).
    pub fn range(self) -> [f64; 2] {
        match self {
            Draw::Fixed(v) => [v, v],
            Draw::Uniform(r) => r,
        }
    }
}

/// How a [`Sampler`] seeds the generator of run `r`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Seeding {
    /// [`run_seed`]`(seed, r)` (the sweep's).
    SplitMix,
    /// `seed + r`, wrapping (`ppsmc tune`'s robustness check).
    Sequential,
}

/// Per-run generators from one seed (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sampler {
    seed: u64,
    seeding: Seeding,
}

impl Sampler {
    /// Run `r` seeded with [`run_seed`]`(seed, r)`.
    pub fn new(seed: u64) -> Self {
        Self {
            seed,
            seeding: Seeding::SplitMix,
        }
    }

    /// Run `r` seeded with `seed + r` (wrapping).
    pub fn sequential(seed: u64) -> Self {
        Self {
            seed,
            seeding: Seeding::Sequential,
        }
    }

    /// The sampler's seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The generator seed of run `r`.
    pub fn run_seed(&self, r: u64) -> u64 {
        match self.seeding {
            Seeding::SplitMix => run_seed(self.seed, r),
            Seeding::Sequential => self.seed.wrapping_add(r),
        }
    }

    /// The draws of run `r`.
    pub fn run(&self, r: u64) -> Draws {
        Draws::from_seed(self.run_seed(r))
    }
}

/// The random values of one run, drawn in order from one generator.
#[derive(Debug, Clone)]
pub struct Draws {
    seed: u64,
    rng: ChaCha8Rng,
}

impl Draws {
    /// A generator seeded with `seed` (ChaCha8, `seed_from_u64`).
    pub fn from_seed(seed: u64) -> Self {
        Self {
            seed,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// The generator's seed (the `seed` column of a sweep's `runs.csv`).
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// One value uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        self.rng.random::<f64>()
    }

    /// One `u64` (e.g. the seed of a random signal).
    pub fn bits(&mut self) -> u64 {
        self.rng.random::<u64>()
    }

    /// Uniform in `[lo, hi]`: `lo + (hi - lo) u`.
    pub fn uniform(&mut self, [lo, hi]: [f64; 2]) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// `lo + width u`.
    pub fn affine(&mut self, lo: f64, width: f64) -> f64 {
        lo + width * self.unit()
    }

    /// Uniform in `[-h, h]` as `h (2u - 1)`.
    pub fn symmetric(&mut self, h: f64) -> f64 {
        h * (2.0 * self.unit() - 1.0)
    }

    /// A [`Draw`]: uniform in its range (a fixed value takes its draw too).
    pub fn draw(&mut self, d: Draw) -> f64 {
        self.uniform(d.range())
    }

    /// e1 uniform in `[-f rho0, f rho0]`: a fraction `f` of the envelope.
    pub fn envelope(&mut self, f: f64, rho0: f64) -> f64 {
        self.uniform([-f * rho0, f * rho0])
    }

    /// A sine disturbance: amplitude, omega, phase, drawn in that order.
    pub fn sine(&mut self, amplitude: Draw, omega: Draw, phase: Draw) -> DisturbanceDraw {
        let amplitude = self.draw(amplitude);
        let omega = self.draw(omega);
        let phase = self.draw(phase);
        DisturbanceDraw::Sine {
            amplitude,
            omega,
            phase,
        }
    }

    /// A seeded random signal: bound, tau, then the signal's seed.
    pub fn random(&mut self, bound: Draw, tau: Draw) -> DisturbanceDraw {
        let bound = self.draw(bound);
        let tau = self.draw(tau);
        let seed = self.bits();
        DisturbanceDraw::Random { bound, tau, seed }
    }
}

/// The disturbance drawn for a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DisturbanceDraw {
    /// `amplitude sin(omega t + phase)`.
    Sine {
        /// Amplitude.
        amplitude: f64,
        /// rad/s.
        omega: f64,
        /// rad.
        phase: f64,
    },
    /// A seeded random signal: knots every `tau` s, uniform in `[-bound, bound]`.
    Random {
        /// |d| <= bound.
        bound: f64,
        /// Knot spacing, s.
        tau: f64,
        /// The signal's seed.
        seed: u64,
    },
}

impl DisturbanceDraw {
    /// The signal, over a horizon `t_end` (the random signal's knots cover it).
    pub fn signal(&self, t_end: f64) -> Signal {
        match *self {
            DisturbanceDraw::Sine {
                amplitude,
                omega,
                phase,
            } => Signal::Sine {
                amplitude,
                omega,
                phase,
            },
            DisturbanceDraw::Random { bound, tau, seed } => {
                Signal::Random(RandomSignal::new(bound, tau, t_end, seed))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_are_independent_of_order_and_replayable() {
        let s = Sampler::new(3);
        let late = s.run(5).unit();
        let _ = s.run(4).unit();
        assert_eq!(s.run(5).unit(), late);
        assert_eq!(s.run_seed(5), splitmix64(3 ^ splitmix64(5)));
        assert_eq!(Sampler::sequential(u64::MAX).run_seed(2), 1);
    }

    #[test]
    fn a_fixed_draw_takes_its_draw_and_ranges_hold() {
        let s = Sampler::new(9);
        let mut a = s.run(0);
        let mut b = s.run(0);
        assert_eq!(a.draw(Draw::Fixed(0.3)), 0.3);
        let _ = b.unit();
        assert_eq!(a.unit(), b.unit());
        for r in 0..200 {
            let mut d = s.run(r);
            assert!(d.envelope(0.9, 2.0).abs() <= 1.8);
            assert!(d.symmetric(0.5).abs() <= 0.5);
            assert!((1.0..=20.0).contains(&d.uniform([1.0, 20.0])));
        }
    }

    #[test]
    fn draws_are_the_generator_s_numbers_in_order() {
        // The sweep's draws, spelled out with the generator.
        let seed = run_seed(7, 3);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut d = Sampler::new(7).run(3);
        assert_eq!(d.seed(), seed);
        let want_a = 0.25 * rng.random::<f64>();
        assert_eq!(d.uniform([0.0, 0.25]), want_a);
        let want_e1 = -0.9 * 2.5 + (0.9 * 2.5 - -0.9 * 2.5) * rng.random::<f64>();
        assert_eq!(d.envelope(0.9, 2.5), want_e1);
        assert_eq!(d.bits(), rng.random::<u64>());
        // `ppsmc tune`'s robustness draws of run 4 with seed 1.
        let mut rng = ChaCha8Rng::seed_from_u64(1 + 4);
        let mut d = Sampler::sequential(1).run(4);
        let (m, rho0, e) = (0.8, 2.5, 0.3);
        assert_eq!(
            d.symmetric(m * rho0),
            m * rho0 * (2.0 * rng.random::<f64>() - 1.0)
        );
        assert_eq!(d.symmetric(e), e * (2.0 * rng.random::<f64>() - 1.0));
        assert_eq!(d.affine(1.0, 19.0), 1.0 + 19.0 * rng.random::<f64>());
        let tau = std::f64::consts::TAU;
        assert_eq!(d.affine(0.0, tau), tau * rng.random::<f64>());
    }
}
