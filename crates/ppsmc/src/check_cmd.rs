//! `ppsmc check`: renders the analysis of [`ppsmc_engine::analysis`] (the conditions and
//! bounds of the paper's theory next to a simulation) as text or JSON.
//!
//! The report types here ([`CheckReport`], [`Condition`], [`Bound`]) are the engine's
//! typed results with their explanations for humans (`detail`, `premises`) rendered;
//! `--json` is their serialisation.
//!
//! # Exit code
//!
//! - 0: every condition holds and no bound is `broken`;
//! - 1: at least one condition fails, or at least one bound is `broken` (premises met and
//!   exceeded by the simulation). Bounds that are `not_applicable` or `no_bound` never
//!   decide the exit code;
//! - 2: invalid input: bad command-line arguments, or the scenario does not load
//!   (unknown name, unreadable file, bad TOML, invalid parameters, a controller that
//!   cannot be built from them). Any other error is printed on stderr and exits 1.

use crate::cli::Failure;
use crate::scenario;
use anyhow::Context;

pub use ppsmc_report::check::*;

/// `ppsmc check SCENARIO [--json]`: prints the report; the exit code is 0 when every
/// condition holds and no bound is broken (premises met and exceeded), 1 otherwise;
/// bounds whose premises fail (n/a) never count; invalid input is 2. See the module
/// docs, "Exit code".
pub fn run(scenario: &str, json: bool) -> Result<u8, Failure> {
    let scn = scenario::load(scenario)?;
    let rep = {
        let _spinner = crate::progress::Spinner::new("checking: bounds and simulations");
        evaluate(&scn)?
    };
    if json {
        let text = serde_json::to_string_pretty(&rep).context("serialising the report")?;
        println!("{text}");
    } else {
        print!("{}", render(&rep));
    }
    Ok(rep.exit_code())
}
