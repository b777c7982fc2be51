//! The words and layouts of ppsmc's reports, shared by the `ppsmc` command and the
//! Python module: [`check`] explains the engine's typed analysis (the `detail` and
//! `premises` texts, the text report and the `check --json` layout) and [`format`] holds
//! the display formats of numbers. The engine itself returns typed data only.

pub mod check;
pub mod format;
