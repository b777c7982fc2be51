//! The stages of a deployed loop around the plant: the reference r(t), the sensor
//! (noise, quantization, bias per channel) and the actuator (rate limit and first-order
//! lag). Used by [`crate::deployed`].

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// A reference r(t) with its first two derivatives.
pub trait Reference {
    /// `[r(t), r'(t), r''(t)]`.
    fn eval(&self, t: f64) -> [f64; 3];
}

/// The built-in references.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum RefSignal {
    /// r = 0 (regulation).
    #[default]
    Zero,
    /// `before` until t0, then `after` (r' = r'' = 0: the jump is not differentiated).
    Step {
        /// Switching time, s.
        t0: f64,
        /// r before t0.
        before: f64,
        /// r from t0.
        after: f64,
    },
    /// offset + amplitude sin(omega t + phase).
    Sine {
        /// Amplitude.
        amplitude: f64,
        /// Angular frequency, rad/s.
        omega: f64,
        /// Phase, rad.
        phase: f64,
        /// Offset.
        offset: f64,
    },
    /// From `from` to `to` over [t0, t1] along the quintic 10 s^3 - 15 s^4 + 6 s^5,
    /// s = (t - t0)/(t1 - t0): r', r'' are continuous and 0 at both ends.
    PointToPoint {
        /// Start time, s.
        t0: f64,
        /// End time, s (> t0).
        t1: f64,
        /// r up to t0.
        from: f64,
        /// r from t1.
        to: f64,
    },
}

impl Reference for RefSignal {
    #[inline]
    fn eval(&self, t: f64) -> [f64; 3] {
        match *self {
            RefSignal::Zero => [0.0; 3],
            RefSignal::Step { t0, before, after } => {
                [if t < t0 { before } else { after }, 0.0, 0.0]
            }
            RefSignal::Sine {
                amplitude,
                omega,
                phase,
                offset,
            } => {
                let (s, c) = libm::sincos(omega * t + phase);
                [
                    offset + amplitude * s,
                    amplitude * omega * c,
                    -amplitude * omega * omega * s,
                ]
            }
            RefSignal::PointToPoint { t0, t1, from, to } => {
                let span = t1 - t0;
                let s = ((t - t0) / span).clamp(0.0, 1.0);
                let dr = to - from;
                let (s2, s3) = (s * s, s * s * s);
                [
                    from + dr * s3 * (10.0 - 15.0 * s + 6.0 * s2),
                    dr * 30.0 * s2 * (1.0 - 2.0 * s + s2) / span,
                    dr * 60.0 * s * (1.0 - 3.0 * s + 2.0 * s2) / (span * span),
                ]
            }
        }
    }
}

impl<R: Reference + ?Sized> Reference for &R {
    #[inline]
    fn eval(&self, t: f64) -> [f64; 3] {
        (**self).eval(t)
    }
}

/// Measurement noise of one sensor channel.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Noise {
    /// No noise.
    #[default]
    None,
    /// Gaussian, zero mean.
    Gaussian {
        /// Standard deviation (>= 0, unit of the channel).
        std: f64,
    },
    /// Uniform on [-bound, bound].
    Uniform {
        /// The bound (>= 0, unit of the channel).
        bound: f64,
    },
}

/// One sensor channel: the measured value is q round((v + bias + noise) / q) (q the
/// quantum; no rounding when q = 0).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(default, deny_unknown_fields)]
pub struct Channel {
    /// The noise (default none).
    pub noise: Noise,
    /// Quantization step q >= 0, e.g. an encoder's resolution (default 0: none).
    pub quantum: f64,
    /// A constant bias added before quantization (default 0).
    pub bias: f64,
}

impl Channel {
    /// Whether the channel measures exactly.
    pub fn is_exact(&self) -> bool {
        self.noise == Noise::None && self.quantum == 0.0 && self.bias == 0.0
    }
}

/// The sensor: a position channel (y, or x for first-order plants) and a velocity
/// channel (y', used only when no estimator is configured), each with its own seeded
/// noise stream.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorConfig {
    /// The position channel.
    pub position: Channel,
    /// The velocity channel.
    pub velocity: Channel,
    /// Seed of the noise generators (ChaCha8; stream 0 for position, 1 for velocity).
    pub seed: u64,
}

impl SensorConfig {
    /// Whether both channels measure exactly.
    pub fn is_exact(&self) -> bool {
        self.position.is_exact() && self.velocity.is_exact()
    }
}

/// A running sensor (its noise generators).
#[derive(Debug, Clone)]
pub struct Sensor {
    channels: [Channel; 2],
    rngs: [ChaCha8Rng; 2],
}

impl Sensor {
    /// A sensor at the start of its noise streams.
    pub fn new(cfg: &SensorConfig) -> Self {
        let rng = |stream: u64| {
            let mut r = ChaCha8Rng::seed_from_u64(cfg.seed);
            r.set_stream(stream);
            r
        };
        Self {
            channels: [cfg.position, cfg.velocity],
            rngs: [rng(0), rng(1)],
        }
    }

    /// Measures the true value `v` on channel `i` (0 position, 1 velocity).
    #[inline]
    pub fn measure(&mut self, i: usize, v: f64) -> f64 {
        let (Some(ch), Some(rng)) = (self.channels.get(i), self.rngs.get_mut(i)) else {
            return v;
        };
        let noise = match ch.noise {
            Noise::None => 0.0,
            Noise::Uniform { bound } => bound * (2.0 * rng.random::<f64>() - 1.0),
            Noise::Gaussian { std } => {
                // Box-Muller; 1 - U in (0, 1] keeps the logarithm finite.
                let u1: f64 = 1.0 - rng.random::<f64>();
                let u2: f64 = rng.random();
                std * libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(core::f64::consts::TAU * u2)
            }
        };
        let m = v + ch.bias + noise;
        if ch.quantum > 0.0 {
            ch.quantum * (m / ch.quantum).round()
        } else {
            m
        }
    }
}

/// Actuator dynamics after the law's saturation: a rate limit, then a first-order lag.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(default, deny_unknown_fields)]
pub struct ActuatorConfig {
    /// |du/dt| <= rate_limit, unit of u per s (> 0; default none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rate_limit: Option<f64>,
    /// Time constant tau >= 0 of the lag u_a' = (v - u_a)/tau, s (default 0: no lag).
    pub time_constant: f64,
}

impl Default for ActuatorConfig {
    fn default() -> Self {
        Self {
            rate_limit: None,
            time_constant: 0.0,
        }
    }
}

impl ActuatorConfig {
    /// Whether the actuator applies the command as given.
    pub fn is_ideal(&self) -> bool {
        self.rate_limit.is_none() && self.time_constant == 0.0
    }
}

/// A running actuator on the simulation grid dt.
#[derive(Debug, Clone, Copy)]
pub struct Actuator {
    max_step: f64,
    /// exp(-dt / tau) (0 without lag).
    a: f64,
    lag: bool,
    /// The rate-limited command v of the previous step.
    v: f64,
    /// The lag's output u_a at the current step.
    out: f64,
}

impl Actuator {
    /// An actuator at rest (u = 0) for steps of dt.
    pub fn new(cfg: &ActuatorConfig, dt: f64) -> Self {
        let lag = cfg.time_constant > 0.0;
        Self {
            max_step: cfg.rate_limit.map_or(f64::INFINITY, |r| r * dt),
            a: if lag {
                libm::exp(-dt / cfg.time_constant)
            } else {
                0.0
            },
            lag,
            v: 0.0,
            out: 0.0,
        }
    }

    /// The value applied over the step [t_k, t_k + dt) for the command u held there:
    /// v_k = v_{k-1} + clamp(u - v_{k-1}, -R dt, R dt) (v_{-1} = 0); without lag the
    /// output is v_k, with lag it is u_a(t_k), where u_a follows the exact solution of
    /// the lag for v held over each step: u_a(t_{k+1}) = a u_a(t_k) + (1 - a) v_k,
    /// a = exp(-dt / tau), u_a(0) = 0.
    #[inline]
    pub fn apply(&mut self, u: f64) -> f64 {
        self.v = if self.max_step.is_finite() {
            self.v + (u - self.v).clamp(-self.max_step, self.max_step)
        } else {
            u
        };
        if !self.lag {
            return self.v;
        }
        let now = self.out;
        self.out = self.a * self.out + (1.0 - self.a) * self.v;
        now
    }
}
