//! Writing result files: atomically (temp file then rename), never a half-written file.

use anyhow::{Context, Result};
use ppsmc_sim::metrics::Metrics;
use serde::Serialize;
use std::path::Path;

/// Creates the output folder `dir` (and its parents). A path that exists and is not a
/// folder is a usage error (exit 2, naming `--out`), not an I/O failure.
pub fn create_out_dir(dir: &Path) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        return Err(crate::scenario::ScenarioError {
            source_name: "--out".into(),
            key: None,
            line: None,
            message: format!(
                "{} exists and is not a folder; give a folder (it is created if missing)",
                dir.display()
            ),
        }
        .into());
    }
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))
}

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    std::fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming to {}", path.display()))?;
    Ok(())
}

/// Writes a trace as CSV atomically.
pub fn write_trace(path: &Path, trace: &ppsmc_sim::trace::Trace) -> Result<()> {
    let mut buf = Vec::with_capacity(trace.len() * 160);
    trace.write_csv(&mut buf)?;
    write_atomic(path, &buf)
}

/// Writes pretty JSON atomically.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    let mut s = serde_json::to_string_pretty(value)?;
    s.push('\n');
    write_atomic(path, s.as_bytes())
}

/// Formats a float for tables: 3 decimals, or scientific when tiny/huge.
pub fn fmt3(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() < 1e-3 || v.abs() >= 1e6 {
        format!("{v:.3e}")
    } else {
        format!("{v:.3}")
    }
}

/// The metrics of Table I (and peak |u|, violation intervals) as JSON, the `M` of
/// table1.json and metrics.json.
#[derive(Debug, Clone, Serialize)]
pub struct TableMetrics {
    /// See [`Metrics`].
    #[serde(rename = "J_u")]
    pub j_u: f64,
    /// See [`Metrics`].
    #[serde(rename = "J_peak")]
    pub j_peak: f64,
    /// See [`Metrics`].
    #[serde(rename = "J_viol")]
    pub j_viol: f64,
    /// See [`Metrics`].
    #[serde(rename = "IAE")]
    pub iae: f64,
    /// See [`Metrics`].
    #[serde(rename = "ISE")]
    pub ise: f64,
    /// See [`Metrics`].
    pub peak_u: f64,
    /// See [`Metrics`].
    pub violation_intervals: Vec<[f64; 2]>,
}

impl From<&Metrics> for TableMetrics {
    fn from(m: &Metrics) -> Self {
        Self {
            j_u: m.j_u,
            j_peak: m.j_peak,
            j_viol: m.j_viol,
            iae: m.iae,
            ise: m.ise,
            peak_u: m.peak_u,
            violation_intervals: m.violation_intervals.clone(),
        }
    }
}
