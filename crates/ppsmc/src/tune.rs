//! The paths of `ppsmc tune` that other modules and the tests use: the engine's tuning
//! ([`ppsmc_engine::tune`]) and the command's rendering ([`crate::tune_cmd`]).

pub use crate::tune_cmd::{gains_line, robustness_text, run, tuned_text};
pub use ppsmc_engine::tune::{
    Budget, LawSummary, Objective, RobustRun, RobustnessOptions, RobustnessReport, TuneOptions,
    TuneOutcome, robustness, robustness_spec, tune,
};
