//! `ppsmc`: reproduce, check, tune, run, sweep and bench prescribed-performance
//! sliding-mode controllers. The binary is a thin wrapper around [`cli::run`].

pub mod bench;
pub mod check;
pub mod check_cmd;
pub mod cli;
pub mod falsify_cmd;
pub mod interrupt;
pub use ppsmc_report::format;
pub mod list;
pub mod output;
pub mod plots;
pub mod progress;
pub mod reproduce;
pub mod robot_analysis_cmd;
pub mod robot_cmd;
pub mod run_cmd;
pub mod sweep_cmd;
pub mod tune;
pub mod tune_cmd;

pub use ppsmc_engine::scenario;
pub mod reference;
