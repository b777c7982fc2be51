//! The paths of `ppsmc check` that other modules and the tests use: the rendered report
//! of [`crate::check_cmd`] and the engine's analysis ([`ppsmc_engine::analysis`]).

pub use crate::check_cmd::{Bound, CheckReport, Condition, evaluate, num, render, run};
pub use ppsmc_engine::analysis::{
    BoundStatus, Certificate, Design, Relation, barrier_xi_root, certificate, x0_vec,
};
