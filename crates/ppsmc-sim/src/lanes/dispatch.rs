//! Which instruction set steps the lanes, picked at run time: the release binary stays
//! baseline x86-64 and the lane loop ([`run_batch`], `#[inline(always)]`) is compiled
//! three times, for SSE2 (the baseline), AVX2 and AVX-512F, behind
//! `#[target_feature]`; [`Isa::detect`] takes the widest this CPU has (in optimised
//! builds). `PPSMC_ISA`
//! (`scalar`, `sse2`, `avx2`, `avx512`) forces one (for tests and benchmarks;
//! `scalar` runs each lane through the scalar loop). The copies differ only in the
//! vector width LLVM uses: every operation is the same IEEE operation (no fused
//! multiply-add is enabled or written), so every path gives the same bits.
//! [`simulate_wide_avx512`] is the one loop compiled for AVX-512F alone (Euler, the
//! disturbance read in lanes): for batches wider than the other paths can afford to
//! compile (16 lanes), and `None` wherever it cannot run.
//!
//! The only `unsafe` of the crate is here: calling a `#[target_feature]` function,
//! which is sound once the feature is detected.
#![allow(unsafe_code)]

use super::record::{LaneRecorder, PerLane};
use super::{Batch, run_batch};
use crate::simulate::Stop;
use crate::trace::Recorder;

/// An instruction-set path of the lanes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Isa {
    /// No lanes: each run through the scalar loop.
    Scalar,
    /// Lanes in baseline x86-64 (SSE2) or the target's baseline elsewhere.
    Sse2,
    /// Lanes compiled for AVX2.
    Avx2,
    /// Lanes compiled for AVX-512F.
    Avx512,
}

/// A `PPSMC_ISA` value that is unknown or that this CPU cannot run.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum IsaError {
    /// Not one of the names.
    #[error("PPSMC_ISA = `{0}`: expected one of scalar, sse2, avx2, avx512")]
    Unknown(String),
    /// The CPU lacks the instruction set.
    #[error("PPSMC_ISA = `{0}`: this CPU does not support {0} (supported here: {1})")]
    Unsupported(String, String),
}

impl Isa {
    /// Every path, narrowest first.
    pub const ALL: [Isa; 4] = [Isa::Scalar, Isa::Sse2, Isa::Avx2, Isa::Avx512];

    /// The `PPSMC_ISA` name.
    pub const fn name(self) -> &'static str {
        match self {
            Isa::Scalar => "scalar",
            Isa::Sse2 => "sse2",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
        }
    }

    /// Whether this CPU runs the path.
    pub fn supported(self) -> bool {
        match self {
            Isa::Scalar | Isa::Sse2 => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
            #[cfg(not(target_arch = "x86_64"))]
            Isa::Avx2 | Isa::Avx512 => false,
        }
    }

    /// The widest lanes path this CPU runs; in a build with debug assertions (the
    /// unoptimised test builds, where the lanes' array loops run about 25 times slower
    /// than the scalar loop) the scalar loop, unless `PPSMC_ISA` asks for lanes.
    pub fn detect() -> Isa {
        if cfg!(debug_assertions) {
            return Isa::Scalar;
        }
        [Isa::Avx512, Isa::Avx2]
            .into_iter()
            .find(|i| i.supported())
            .unwrap_or(Isa::Sse2)
    }

    /// The path named `s`, if this CPU runs it.
    pub fn parse(s: &str) -> Result<Isa, IsaError> {
        let isa = Isa::ALL
            .into_iter()
            .find(|i| i.name() == s.trim())
            .ok_or_else(|| IsaError::Unknown(s.to_string()))?;
        if !isa.supported() {
            let here: Vec<&str> = Isa::ALL
                .into_iter()
                .filter(|i| i.supported())
                .map(Isa::name)
                .collect();
            return Err(IsaError::Unsupported(isa.name().into(), here.join(", ")));
        }
        Ok(isa)
    }

    /// `PPSMC_ISA` when set (checked), else [`Isa::detect`].
    pub fn from_env() -> Result<Isa, IsaError> {
        match std::env::var("PPSMC_ISA") {
            Ok(v) if !v.is_empty() => Isa::parse(&v),
            _ => Ok(Isa::detect()),
        }
    }
}

/// Runs the batch on path `isa` (which must be [`Isa::supported`]; an unsupported one
/// falls back to SSE2), feeding lane l's rows to `recs[l]` for the live lanes; returns
/// each lane's stop (lanes past the live ones: [`Stop::Horizon`], not simulated).
pub fn simulate_lanes<const N: usize, R: Recorder>(
    isa: Isa,
    batch: &Batch<N>,
    recs: &mut [R],
) -> [Stop; N] {
    if isa == Isa::Scalar {
        return batch.simulate_scalar(recs);
    }
    simulate_lanes_into(isa, batch, &mut PerLane(recs))
}

/// Runs the batch on path `isa` into a [`LaneRecorder`] (such as
/// [`LaneMetrics`](super::LaneMetrics)); [`Isa::Scalar`] and an unsupported path take
/// the baseline lanes.
pub fn simulate_lanes_into<const N: usize, R: LaneRecorder<N>>(
    isa: Isa,
    batch: &Batch<N>,
    rec: &mut R,
) -> [Stop; N] {
    match isa {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 if isa.supported() => {
            // SAFETY: the CPU has AVX2 (checked just above).
            unsafe { run_avx2(batch, rec) }
        }
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 if isa.supported() => {
            // SAFETY: the CPU has AVX-512F (checked just above).
            unsafe { run_avx512(batch, rec) }
        }
        _ => run_batch(batch, rec),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn run_avx2<const N: usize, R: LaneRecorder<N>>(batch: &Batch<N>, rec: &mut R) -> [Stop; N] {
    run_batch(batch, rec)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn run_avx512<const N: usize, R: LaneRecorder<N>>(batch: &Batch<N>, rec: &mut R) -> [Stop; N] {
    run_batch(batch, rec)
}

/// Runs an Euler batch whose disturbance is read in lanes on AVX-512F, where this CPU
/// has it; `None` (nothing run) on any other CPU or batch. The loop is compiled for
/// AVX-512F only, so a wide batch (16 lanes: two 512-bit registers a value) costs one
/// loop copy, not [`simulate_lanes_into`]'s twelve. The same bits as every other path.
pub fn simulate_wide_avx512<const N: usize, R: LaneRecorder<N>>(
    batch: &Batch<N>,
    rec: &mut R,
) -> Option<[Stop; N]> {
    #[cfg(target_arch = "x86_64")]
    if Isa::Avx512.supported() {
        // SAFETY: the CPU has AVX-512F (checked just above).
        return unsafe { run_wide_avx512(batch, rec) };
    }
    let _ = (batch, rec);
    None
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn run_wide_avx512<const N: usize, R: LaneRecorder<N>>(
    batch: &Batch<N>,
    rec: &mut R,
) -> Option<[Stop; N]> {
    super::run_euler_in_lanes(batch, rec)
}

/// The instruction set of the one-run loop ([`crate::simulate::simulate_into`]) for the
/// recorders that opt in ([`Recorder::WIDE`], such as the online metrics): AVX2 where
/// [`Isa::from_env`] picks AVX2 or AVX-512F (no fused multiply-add: the same IEEE
/// operations, so the same bits), else the baseline ([`Isa::Sse2`]). Scalar code gains
/// from AVX2 its three-operand instructions (no register copies: about 15 % fewer
/// instructions per step), not wider vectors. `PPSMC_ISA=scalar` or `sse2` forces the
/// baseline; an unknown or unsupported `PPSMC_ISA` (an error where lanes are asked
/// for) leaves the detected path. Read once per process.
pub fn one_run_isa() -> Isa {
    static ONE_RUN: std::sync::OnceLock<Isa> = std::sync::OnceLock::new();
    *ONE_RUN.get_or_init(|| {
        let isa = Isa::from_env().unwrap_or_else(|_| Isa::detect());
        match isa {
            Isa::Avx2 | Isa::Avx512 => Isa::Avx2,
            Isa::Scalar | Isa::Sse2 => Isa::Sse2,
        }
    })
}

/// The one-run loop's AVX2 copy where the CPU has AVX2, else the baseline copy (the
/// caller asked for AVX2 or AVX-512F).
#[inline]
pub(crate) fn run_one<P, C, D, R>(lp: crate::simulate::Loop<'_, P, D, R>, law: &C) -> Stop
where
    P: crate::plant::Plant,
    C: ppsmc_core::law::Controller<f64>,
    D: crate::disturbance::Disturbance,
    R: Recorder,
{
    #[cfg(target_arch = "x86_64")]
    if Isa::Avx2.supported() {
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { run_one_avx2(lp, law) };
    }
    lp.run(law)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn run_one_avx2<P, C, D, R>(lp: crate::simulate::Loop<'_, P, D, R>, law: &C) -> Stop
where
    P: crate::plant::Plant,
    C: ppsmc_core::law::Controller<f64>,
    D: crate::disturbance::Disturbance,
    R: Recorder,
{
    lp.run(law)
}
