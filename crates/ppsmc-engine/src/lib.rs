//! The ppsmc engines as a library: scenario files into validated models, the theory's
//! conditions and bounds as typed data, Monte Carlo, sweeps, tuning and the paper's
//! experiments. Nothing here prints, exits or parses command-line arguments; the
//! `ppsmc` binary renders what these functions return.
//!
//! Layers (dependencies point one way): `ppsmc` (binary) and the Python module ->
//! `ppsmc-engine` -> `ppsmc-sim` -> `ppsmc-core`. See `docs/architecture.md`.

pub mod analysis;
pub mod api;
pub mod budget;
pub mod deploy_theory;
pub mod error;
pub mod falsify;
pub mod lanes_batch;
pub mod montecarlo;
pub mod output;
pub mod reproduce;
pub mod robot;
pub mod run;
pub mod scenario;
pub mod sweep;
pub mod tune;

pub use error::Error;
pub use sweep::{NoProgress, Progress};
