//! Writing result files (the engine's atomic writer, with `anyhow` errors for the
//! commands); [`fmt3`] is the table formatter of [`crate::format`].

use anyhow::Result;
use std::path::Path;

pub use ppsmc_engine::output::TableMetrics;

/// See [`ppsmc_engine::output::create_out_dir`].
pub fn create_out_dir(dir: &Path) -> Result<()> {
    Ok(ppsmc_engine::output::create_out_dir(dir)?)
}

/// See [`ppsmc_engine::output::write_atomic`].
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    Ok(ppsmc_engine::output::write_atomic(path, bytes)?)
}

/// See [`ppsmc_engine::output::write_trace`].
pub fn write_trace(path: &Path, trace: &ppsmc_sim::trace::Trace) -> Result<()> {
    Ok(ppsmc_engine::output::write_trace(path, trace)?)
}

/// See [`ppsmc_engine::output::write_json`].
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    Ok(ppsmc_engine::output::write_json(path, value)?)
}

pub use crate::format::fmt3;
