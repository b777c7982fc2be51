//! Command-line parsing and dispatch.

use clap::{Parser, Subcommand};
use std::path::PathBuf;

use crate::{reproduce, scenario};

/// Prescribed-performance sliding-mode control: the PPF-aware HG-FTSMC of Shivam,
/// Kumari and Fontes, reproduced, checked and tuned.
#[derive(Parser, Debug)]
#[command(name = "ppsmc", version, about, long_about = None)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run the paper's experiments (Fig. 1, Fig. 2, Table I) and write a report.
    Reproduce {
        /// Output folder.
        #[arg(long, default_value = "results")]
        out: PathBuf,
    },
}

/// An error with the exit code it maps to: 2 for invalid input, 1 otherwise.
#[derive(Debug)]
pub struct Failure {
    /// Exit code.
    pub code: u8,
    /// What went wrong.
    pub error: anyhow::Error,
}

impl<E: Into<anyhow::Error>> From<E> for Failure {
    fn from(e: E) -> Self {
        let error = e.into();
        let code = if error.downcast_ref::<scenario::ScenarioError>().is_some() {
            2
        } else {
            1
        };
        Self { code, error }
    }
}

/// Runs a parsed command line; the error carries the exit code.
pub fn run(cli: Cli) -> Result<u8, Failure> {
    match cli.command {
        Command::Reproduce { out } => {
            reproduce::run(&out)?;
            Ok(0)
        }
    }
}
