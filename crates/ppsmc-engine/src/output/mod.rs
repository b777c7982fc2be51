//! Writing result files: one atomic writer (an exclusively created temporary file with a
//! random name in the target's folder, then a rename), so a reader never sees a
//! half-written file and a planted link at a predictable name is never followed; and
//! whole result folders as one unit ([`ResultFolder`]: built aside, `manifest.json`
//! last, swapped in; under the lock [`OutLock`]).

mod folder;
mod lock;

pub use folder::{
    FOLDER_FORMAT, FileEntry, FolderManifest, MANIFEST, ResultFolder, abort_pending, beside,
    is_result_folder, sha256_hex,
};
pub use lock::OutLock;

use crate::error::{Error, Result};
use crate::scenario::ScenarioError;
use ppsmc_sim::metrics::Metrics;
use serde::Serialize;
use std::io::Write as _;
use std::path::Path;

/// Creates the output folder `dir` (and its parents). A path that exists and is not a
/// folder is a usage error (naming `--out`), not an I/O failure.
pub fn create_out_dir(dir: &Path) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        return Err(ScenarioError {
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
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))
}

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut builder = tempfile::Builder::new();
    builder.prefix(".ppsmc-").suffix(".tmp");
    // Result files get the umask's permissions like any other file (tempfile's default
    // is owner-only).
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt as _;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut tmp = builder.tempfile_in(dir).map_err(|e| Error::io(dir, e))?;
    tmp.write_all(bytes)
        .and_then(|()| tmp.flush())
        .map_err(|e| Error::io(tmp.path(), e))?;
    tmp.persist(path).map_err(|e| Error::io(path, e.error))?;
    Ok(())
}

/// Writes a trace as CSV atomically.
pub fn write_trace(path: &Path, trace: &ppsmc_sim::trace::Trace) -> Result<()> {
    let mut buf = Vec::with_capacity(trace.len() * 160);
    trace.write_csv(&mut buf).map_err(|e| Error::io(path, e))?;
    write_atomic(path, &buf)
}

/// Pretty JSON with a final newline, as every JSON output file is written.
pub fn json_text<T: Serialize>(value: &T) -> Result<String> {
    let mut s = serde_json::to_string_pretty(value)
        .map_err(|e| Error::Failed(format!("serialising JSON: {e}")))?;
    s.push('\n');
    Ok(s)
}

/// Writes pretty JSON atomically.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    write_atomic(path, json_text(value)?.as_bytes())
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
