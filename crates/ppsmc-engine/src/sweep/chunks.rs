//! A sweep's saved chunks: the persistent folder `DIR.partial/` beside the output folder
//! `DIR`, which `--resume` reads and a successful sweep removes.
//!
//! - `partial.json`: the sweep's fingerprint, the shard, its runs and the chunk size;
//!   a resume with another sweep, shard or ppsmc version is refused (exit 2: rerun
//!   without `--resume` to start over).
//! - `chunk_NNNNNN.csv`: chunk `c` holds the shard's runs `c * C .. (c + 1) * C` (C
//!   runs per chunk, [`chunk_runs`]) as `runs.csv` rows, after one line
//!   `# ppsmc chunk c runs n sha256 H`, H being the SHA-256 of the fingerprint, the
//!   shard, `c` and the rows; each is written atomically (random temporary name, then a
//!   rename). A chunk that is missing, cut, edited, or copied from another sweep fails
//!   that check and is simulated again (runs are deterministic, so this is always safe).

use super::file::Manifest;
use super::record::Record;
use super::runs_csv::{cells, parse_row, reader};
use crate::error::{Error, Result};
use crate::output::{json_text, sha256_hex, write_atomic};
use crate::scenario::ScenarioError;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// CSV lines of `rows` as `runs.csv` writes them (`\n` line ends, quotes only where
/// needed); `path` names the file in errors.
pub(super) fn csv_text(path: &Path, rows: impl Iterator<Item = Vec<String>>) -> Result<String> {
    let mut w = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .quote_style(csv::QuoteStyle::Necessary)
        .from_writer(Vec::new());
    for r in rows {
        w.write_record(r)
            .map_err(|e| Error::io(path, std::io::Error::other(e)))?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| Error::io(path, std::io::Error::other(e.to_string())))?;
    String::from_utf8(bytes).map_err(|e| Error::io(path, std::io::Error::other(e)))
}

/// Format tag of `partial.json`.
const PARTIAL_FORMAT: &str = "ppsmc-partial-1";

/// Runs per chunk for a shard of `in_shard` runs: about 1/32 of the shard (so about
/// as many parallel batches as before chunks were saved), at least 64 and at most 4096 (a pure function of the shard, so a resume finds the same
/// chunks).
pub(super) fn chunk_runs(in_shard: u64) -> u64 {
    in_shard.div_ceil(32).clamp(64, 4096)
}

/// `partial.json`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
struct PartialInfo {
    format: String,
    ppsmc_version: String,
    fingerprint: String,
    shard: [u64; 2],
    runs_in_shard: u64,
    chunk_runs: u64,
}

/// The open partial folder of one sweep shard.
pub(super) struct Partial {
    dir: PathBuf,
    info: PartialInfo,
}

fn partial_err(dir: &Path, message: String) -> Error {
    ScenarioError {
        source_name: dir.display().to_string(),
        key: None,
        line: None,
        message,
    }
    .into()
}

impl Partial {
    /// Opens `dir` for the shard of `m`: a fresh folder (an old one of ppsmc is removed
    /// first), or with `resume` the existing one after checking that it is this sweep's.
    pub(super) fn open(dir: &Path, m: &Manifest, resume: bool) -> Result<Self> {
        let info = PartialInfo {
            format: PARTIAL_FORMAT.into(),
            ppsmc_version: env!("CARGO_PKG_VERSION").into(),
            fingerprint: m.fingerprint.clone(),
            shard: m.shard,
            runs_in_shard: m.runs_in_shard,
            chunk_runs: chunk_runs(m.runs_in_shard),
        };
        let me = Self {
            dir: dir.to_path_buf(),
            info,
        };
        match std::fs::symlink_metadata(dir) {
            Err(_) => me.create()?,
            Ok(meta) if !meta.is_dir() || meta.file_type().is_symlink() => {
                return Err(partial_err(
                    dir,
                    "exists and is not a folder of saved sweep chunks; remove it".into(),
                ));
            }
            Ok(_) => {
                let found = me.read_info();
                match (resume, found) {
                    (true, Some(f)) if f == me.info => me.tidy(),
                    (true, Some(f)) => return Err(me.foreign(&f)),
                    (_, None) => {
                        return Err(partial_err(
                            dir,
                            "is not a folder of saved ppsmc sweep chunks (no readable \
                             partial.json); remove it"
                                .into(),
                        ));
                    }
                    (false, Some(_)) => {
                        std::fs::remove_dir_all(dir).map_err(|e| Error::io(dir, e))?;
                        me.create()?;
                    }
                }
            }
        }
        Ok(me)
    }

    fn create(&self) -> Result<()> {
        std::fs::create_dir(&self.dir).map_err(|e| Error::io(&self.dir, e))?;
        write_atomic(
            &self.dir.join("partial.json"),
            json_text(&self.info)?.as_bytes(),
        )
    }

    fn read_info(&self) -> Option<PartialInfo> {
        let p = self.dir.join("partial.json");
        if !std::fs::symlink_metadata(&p).is_ok_and(|m| m.is_file()) {
            return None;
        }
        serde_json::from_str(&std::fs::read_to_string(p).ok()?).ok()
    }

    fn foreign(&self, f: &PartialInfo) -> Error {
        let what = if f.fingerprint != self.info.fingerprint {
            format!(
                "sweep fingerprint {}, this sweep's is {}",
                f.fingerprint, self.info.fingerprint
            )
        } else if f.shard != self.info.shard {
            format!(
                "shard {}/{}, this run's is {}/{}",
                f.shard[0], f.shard[1], self.info.shard[0], self.info.shard[1]
            )
        } else {
            format!(
                "written by ppsmc {} (chunks of {} runs), this is ppsmc {}",
                f.ppsmc_version, f.chunk_runs, self.info.ppsmc_version
            )
        };
        partial_err(
            &self.dir,
            format!(
                "the saved chunks are of another sweep ({what}); --resume continues only \
                 the same sweep: rerun without --resume to start over (this removes them)"
            ),
        )
    }

    /// Removes the temporary files a killed writer left.
    fn tidy(&self) {
        if let Ok(rd) = std::fs::read_dir(&self.dir) {
            for e in rd.flatten() {
                let n = e.file_name().to_string_lossy().into_owned();
                if n.starts_with(".ppsmc-") && n.ends_with(".tmp") {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
    }

    /// The folder.
    pub(super) fn dir(&self) -> &Path {
        &self.dir
    }

    /// Runs per chunk.
    pub(super) fn chunk_runs(&self) -> u64 {
        self.info.chunk_runs
    }

    /// Number of chunks.
    pub(super) fn chunks(&self) -> u64 {
        self.info.runs_in_shard.div_ceil(self.info.chunk_runs)
    }

    /// How many runs chunk `c` holds.
    pub(super) fn runs_in(&self, c: u64) -> u64 {
        let start = c * self.info.chunk_runs;
        self.info
            .runs_in_shard
            .saturating_sub(start)
            .min(self.info.chunk_runs)
    }

    /// Whether a file of chunk `c` is on disk (valid or not).
    pub(super) fn path_exists(&self, c: u64) -> bool {
        std::fs::symlink_metadata(self.path(c)).is_ok()
    }

    fn path(&self, c: u64) -> PathBuf {
        self.dir.join(format!("chunk_{c:06}.csv"))
    }

    fn hash(&self, c: u64, rows: &str) -> String {
        let i = &self.info;
        let mut text = format!("{} {}/{} {c}\n", i.fingerprint, i.shard[0], i.shard[1]);
        text.push_str(rows);
        sha256_hex(text.as_bytes())
    }

    /// Saves chunk `c`, the records of its runs in order; returns its rows as saved
    /// (`runs.csv` lines).
    pub(super) fn write(&self, m: &Manifest, c: u64, recs: &[Record]) -> Result<String> {
        let path = self.path(c);
        let rows = csv_text(&path, recs.iter().map(|r| cells(m, r)))?;
        let head = format!(
            "# ppsmc chunk {c} runs {} sha256 {}\n",
            recs.len(),
            self.hash(c, &rows)
        );
        write_atomic(&path, (head + &rows).as_bytes())?;
        Ok(rows)
    }

    /// The records of chunk `c` and its rows as text (`runs.csv` lines) if it is on
    /// disk and passes every check (its line, its hash, its run count and indices);
    /// `None` otherwise.
    pub(super) fn read(&self, m: &Manifest, c: u64) -> Option<(Vec<Record>, String)> {
        let path = self.path(c);
        if !std::fs::symlink_metadata(&path).is_ok_and(|t| t.is_file()) {
            return None;
        }
        let mut text = std::fs::read_to_string(&path).ok()?;
        let (head, rows) = text.split_once('\n')?;
        let n = self.runs_in(c);
        let want = format!("# ppsmc chunk {c} runs {n} sha256 {}", self.hash(c, rows));
        if head != want {
            return None;
        }
        let shard = m.shard;
        let first = shard[0] + c * self.info.chunk_runs * shard[1];
        let mut recs = Vec::with_capacity(n as usize);
        for (j, row) in reader(rows).records().enumerate() {
            let rec = parse_row(m, &row.ok()?).ok()?;
            if rec.index != first + j as u64 * shard[1] {
                return None;
            }
            recs.push(rec);
        }
        if recs.len() as u64 != n {
            return None;
        }
        let body = head.len() + 1;
        Some((recs, text.split_off(body)))
    }
}
