//! The barrier-surface PPF-aware law (s = e2 + c xi, the design `ppsmc tune` found for the
//! paper's plant: `scenarios/paper-second-order-certified.toml`) as firmware would run it:
//! f32, a fixed 1 kHz rate, measurements read from a fixed-size ring buffer (as a DMA or
//! an ADC interrupt would fill it), no allocation and no panicking path.
//!
//! ```sh
//! cargo run --release -p ppsmc-core --example embedded_1khz
//! ```
//!
//! Everything under `mod firmware` uses only `core` and `ppsmc_core` (built without std
//! in CI: `cargo build -p ppsmc-core --no-default-features`); it holds no heap value and
//! the module denies clippy's `indexing_slicing`, `unwrap_used`, `expect_used`, `panic`
//! and `arithmetic_side_effects`, so `cargo clippy -p ppsmc-core --examples -- -D warnings`
//! rejects any index, unwrap or overflowing integer operation in it. The command is
//! checked at run time too: a failed step (a non-finite sample) returns the safe output
//! 0 and counts a fault instead of panicking. `main` stands in for the hardware: an f64
//! model of the paper's oscillator driven by the command, with d(t) = 0.25 sin(10 t).
//!
//! The compiled tick can be inspected too: `Task::on_tick` is `#[inline(never)]`, and
//! `objdump -d -C target/release/examples/embedded_1khz | awk '/Task::on_tick.*>:$/,/^$/'`
//! shows calls to `expf`, `powf`, `tanhf` and statrs's `erf_inv`/`erfc_inv` only (the
//! law step is inlined; the inverse erf computes in f64 and calls only `log`), none to
//! `core::panicking`.
//!
//! The step costs, per call, for these settings (exponential PPF, Gaussian inner gain,
//! smoothed sign, saturation): one `expf` for rho(t) and rho'(t); xi = erfinv(e1/rho)
//! through statrs's rational inverse erf (in f64: one `log`, one `sqrt`) and one `expf`
//! for chi = dxi/d(e1/rho); in the tube |s| <= eps a degree-4 polynomial for G_in's
//! e^{-s^2/2} while s^2/2 < 1/1024 (always for eps <= 0.044, as here; one `expf` beyond),
//! outside it one `powf` for G_out; a few divisions (e1/rho, the smoothed sign, the
//! division by g) and a few dozen additions, multiplications and comparisons (the
//! finiteness checks of the inputs included). The firmware's own model
//! f(e1, e2) = -2 zeta wn e2 - wn^2 e1 adds four more. (The paper's as-written law,
//! `PpfAsWritten`, is cheaper but leaves the envelope with the paper's c = 0.8: J_peak
//! 1.304 in `ppsmc reproduce`.)

use ppsmc_core::prelude::*;

#[deny(
    clippy::indexing_slicing,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::arithmetic_side_effects
)]
mod firmware {
    use ppsmc_core::prelude::*;

    /// The control period, s (1 kHz).
    pub const DT: f32 = 1e-3;

    /// One sensor sample: the tracking error and its rate.
    #[derive(Debug, Clone, Copy, Default)]
    pub struct Sample {
        /// e1.
        pub e1: f32,
        /// e2 = e1'.
        pub e2: f32,
    }

    /// A fixed-size ring of the latest samples (written by the sampling interrupt).
    pub struct Ring<const N: usize> {
        buf: [Sample; N],
        next: usize,
        filled: bool,
    }

    impl<const N: usize> Ring<N> {
        /// An empty ring.
        pub const fn new() -> Self {
            Self {
                buf: [Sample { e1: 0.0, e2: 0.0 }; N],
                next: 0,
                filled: false,
            }
        }
        /// Stores a sample, overwriting the oldest.
        pub fn push(&mut self, s: Sample) {
            if let Some(slot) = self.buf.get_mut(self.next) {
                *slot = s;
            }
            let n = self.next.wrapping_add(1);
            self.next = if n >= N { 0 } else { n };
            self.filled = true;
        }
        /// The newest sample, if any was stored.
        pub fn latest(&self) -> Option<Sample> {
            if !self.filled {
                return None;
            }
            let i = if self.next == 0 {
                N.wrapping_sub(1)
            } else {
                self.next.wrapping_sub(1)
            };
            self.buf.get(i).copied()
        }
    }

    /// The controller task: the law, the known plant model and the tick counter.
    pub struct Task {
        law: PpfBarrier<f32, ExpPpf<f32>>,
        model: Oscillator<f32>,
        state: LawState<f32>,
        tick: u32,
        /// Steps that failed (non-finite sample) and returned the safe output.
        pub faults: u32,
    }

    impl Task {
        /// The tuned barrier design for the paper's plant: PPF (2.5, 0.35, 1.4),
        /// c = 4.468, k0 = 1.1814, k1 = 6.0234, gamma = 0.7, eps0 = 0.3, eps = 0.0035885,
        /// Gaussian Lambda = 10.802, smoothed sign delta = 0.01, u_max = 6.097 (the
        /// paper's matched peak), for the oscillator wn = 2, zeta = 0.15.
        /// Built once at start-up; a configuration error is returned, not panicked.
        pub fn paper() -> Result<Self, ConfigError> {
            let ppf = ExpPpf::new(ExpPpfConfig {
                rho0: 2.5,
                rho_inf: 0.35,
                lambda: 1.4,
            })?;
            let gain = HybridGainConfig {
                k0: 1.1814,
                k1: 6.0234,
                gamma: 0.7,
                eps0: 0.3,
                eps: 0.0035885,
                inner: InnerLaw::Gaussian { lambda: 10.802 },
            };
            let lc = LawConfig::new(gain)
                .with_sign(SignFn::Smooth { delta: 0.01 })
                .with_u_max(Some(6.097));
            Ok(Self {
                law: PpfBarrier::new(ppf, 4.468, lc)?,
                model: Oscillator::new(2.0, 0.15)?,
                state: LawState::default(),
                tick: 0,
                faults: 0,
            })
        }

        /// One 1 kHz tick: reads the newest sample and returns the command to apply
        /// until the next tick. Never panics and never allocates; with no sample yet, or
        /// after a failed step, it returns the safe output 0.
        #[inline(never)]
        pub fn on_tick<const N: usize>(&mut self, ring: &Ring<N>) -> f32 {
            // t = k dt from the tick count, exact at 1 kHz for 2^24 ticks (4.6 hours);
            // a longer mission would wrap the count at a multiple of the PPF's settling
            // time, where rho(t) = rho_inf to f32 precision.
            let t = self.tick as f32 * DT;
            self.tick = self.tick.wrapping_add(1);
            let Some(s) = ring.latest() else {
                return 0.0;
            };
            let m =
                Measurement::second_order(t, s.e1, s.e2).with_model(self.model.f(s.e1, s.e2), 1.0);
            match self.law.step(&mut self.state, &m) {
                Ok(out) => out.u,
                Err(_) => {
                    self.faults = self.faults.wrapping_add(1);
                    0.0
                }
            }
        }

        /// Time of the first tick inside the tube |s| <= eps, if reached.
        pub fn tube_entry(&self) -> Option<f32> {
            self.state.tube_entry
        }
    }
}

fn main() -> Result<(), ConfigError> {
    use firmware::{DT, Ring, Sample, Task};
    use std::time::Instant;

    static_assertions();
    let mut task = Task::paper()?;
    let mut ring: Ring<8> = Ring::new();
    // The "hardware": the paper's oscillator in f64, forward Euler at the control rate
    // with the command held over each period.
    let (wn, zeta) = (2.0f64, 0.15f64);
    let mut x = [2.0f64, -0.3f64];
    let ppf = ExpPpf::new(ExpPpfConfig {
        rho0: 2.5f64,
        rho_inf: 0.35,
        lambda: 1.4,
    })?;
    let (mut j_u, mut j_peak, mut u_prev, mut peak_u) = (0.0f64, 0.0f64, None::<f64>, 0.0f64);
    let mut tick_ns = Vec::with_capacity(10_001);
    let dt = f64::from(DT);
    for k in 0..=10_000u32 {
        let t = f64::from(k) * dt;
        ring.push(Sample {
            e1: x[0] as f32,
            e2: x[1] as f32,
        });
        let t0 = Instant::now();
        let u = f64::from(task.on_tick(&ring));
        tick_ns.push(t0.elapsed().as_nanos() as u64);
        j_peak = j_peak.max(x[0].abs() / ppf.rho(t));
        peak_u = peak_u.max(u.abs());
        if let Some(p) = u_prev {
            j_u += 0.5 * dt * (p * p + u * u);
        }
        u_prev = Some(u);
        let d = 0.25 * (10.0 * t).sin();
        let a = -2.0 * zeta * wn * x[1] - wn * wn * x[0] + u + d;
        x = [x[0] + dt * x[1], x[1] + dt * a];
    }
    tick_ns.sort_unstable();
    let q = |p: f64| tick_ns[((tick_ns.len() - 1) as f64 * p) as usize];
    println!(
        "barrier-surface PPF-aware law (tuned), f32, 1 kHz, 10 s (10^4 ticks), ring of 8 samples"
    );
    println!(
        "  J_u = {j_u:.3}  J_peak = {j_peak:.3}  peak |u| = {peak_u:.3}  tube entry = {:?} s  faults = {}",
        task.tube_entry(),
        task.faults
    );
    println!(
        "  tick cost (host clock, including the timer read): median {} ns, p99 {} ns, max {} ns of the 1 ms budget",
        q(0.5),
        q(0.99),
        q(1.0)
    );
    Ok(())
}

/// The task's memory is fixed at compile time.
fn static_assertions() {
    println!(
        "  sizes: task {} B, ring of 8 samples {} B",
        std::mem::size_of::<firmware::Task>(),
        std::mem::size_of::<firmware::Ring<8>>()
    );
}
