//! The engines' error type: input errors (a command maps them to exit code 2) apart
//! from failures while running (exit code 1).

use crate::scenario::ScenarioError;
use std::path::PathBuf;

/// What went wrong in an engine.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Invalid input: a scenario, sweep or option that breaks a rule (exit code 2).
    #[error(transparent)]
    Input(#[from] ScenarioError),
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A run or computation could not be completed (exit code 1).
    #[error("{0}")]
    Failed(String),
}

impl Error {
    /// Whether the error is the user's input (exit code 2) rather than a failure (1).
    pub fn is_input(&self) -> bool {
        matches!(self, Error::Input(_))
    }
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}

/// The engines' result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
