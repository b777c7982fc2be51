//! Merging shard folders into the files of the unsharded sweep, after checking every
//! row against the sweep's definition.
//!
//! # What is checked
//!
//! - `sweep.json` of every shard: the same sweep (the sweep is rebuilt from the first
//!   shard's `sweep.json` and its base scenario, built in or kept in `shard.json`; the
//!   fingerprint is recomputed, never trusted, and every shard's definition must equal
//!   the rebuilt one), all N shards, each once;
//! - `shard.json`: the SHA-256 of the shard's rows as ppsmc wrote them
//!   ([`runs_csv::rows_hash`](super::runs_csv)); the rows read back and written again
//!   must hash to it, so a file that differs only in row order, CRLF line ends or a
//!   final newline merges byte-identically and any edited cell is refused;
//! - every row ([`super::verify::check_row`]): its grid point and axis values, its seed
//!   and draws recomputed, `infeasible_initial` exactly when e1(0) is outside the
//!   envelope, every metric of a simulated run present, no impossible value;
//! - `--verify N`: N runs chosen with a generator seeded by the fingerprint are
//!   simulated again and must match bit for bit.
//!
//! A trace `trace_<i>.csv` is taken only from the shard that owns run i.

use super::FORMAT;
use super::file::Manifest;
use super::load::Sweep;
use super::record::Record;
use super::run::finish;
use super::runs_csv::{RowWriter, SHARD_FORMAT, ShardFile, header, line_at, parse_row, reader};
use super::summary::Summary;
use super::verify;
use crate::error::{Error, Result};
use crate::output::{create_out_dir, write_atomic};
use crate::scenario::ScenarioError;
use std::path::{Path, PathBuf};

/// Runs re-simulated by default by `merge` (`--verify`).
pub const DEFAULT_VERIFY: u64 = 8;

/// What a merge wrote.
#[derive(Debug, Clone)]
pub struct MergeReport {
    /// `sweep.json` as written (shard 0/1).
    pub manifest: Manifest,
    /// `summary.json` as written.
    pub summary: Summary,
    /// The runs re-simulated and found identical.
    pub verified: Vec<u64>,
}

/// A merge input error (exit code 2), naming the folder or file.
fn merge_err(dir: &Path, message: impl Into<String>) -> Error {
    ScenarioError {
        source_name: dir.display().to_string(),
        key: None,
        line: None,
        message: message.into(),
    }
    .into()
}

/// Rows: (index, the record).
type Rows = Vec<(u64, Record)>;

/// Joins shard folders into `out`: the same `runs.csv`, `summary.json` and `sweep.json`
/// as the unsharded sweep (the caller draws the figure), re-simulating
/// [`DEFAULT_VERIFY`] runs. See [`merge_verified`].
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<MergeReport> {
    merge_verified(dirs, out, DEFAULT_VERIFY)
}

/// [`merge`], re-simulating `verify` runs (module docs); every refusal is an input error
/// (exit code 2) naming the shard folder, the run and the column.
pub fn merge_verified(dirs: &[PathBuf], out: &Path, verify: u64) -> Result<MergeReport> {
    merge_into(dirs, out, out, verify)
}

/// [`merge_verified`] writing into `out` (e.g. a [`crate::output::ResultFolder`]'s
/// temporary folder) for the final folder `target` (which must not be a shard folder).
pub fn merge_into(dirs: &[PathBuf], target: &Path, out: &Path, verify: u64) -> Result<MergeReport> {
    if dirs.is_empty() {
        return Err(merge_err(target, "no shard folders given"));
    }
    refuse_shard_as_out(dirs, target)?;
    let mut manifests: Vec<Manifest> = Vec::new();
    let mut lines: Rows = Vec::new();
    let mut sweep: Option<Sweep> = None;
    for d in dirs {
        let m = read_manifest(d, dirs, &manifests)?;
        let sf = read_shard_file(d, &m)?;
        let sw = match sweep.take() {
            Some(sw) => sw,
            None => rebuild(d, &m, &sf)?,
        };
        same_definition(d, &m, &sw.manifest)?;
        let rows = read_rows(d, &m, &sw, &sf)?;
        lines.extend(rows);
        manifests.push(m);
        sweep = Some(sw);
    }
    let (Some(first), Some(sweep)) = (manifests.first(), sweep) else {
        return Err(merge_err(out, "no shard folders given"));
    };
    check_coverage(out, &manifests, &mut lines)?;
    let mut verified = Vec::new();
    for i in verify::chosen_runs(&sweep.manifest.fingerprint, first.runs_total, verify) {
        let Some((_, rec)) = lines.get(i as usize) else {
            continue;
        };
        let owner = owner_dir(dirs, &manifests, i);
        verify::resimulate(&sweep, rec)
            .map_err(|e| merge_err(&owner.join("runs.csv"), format!("run {i}: {e}")))?;
        verified.push(i);
    }
    let mut m = first.clone();
    m.shard = [0, 1];
    m.runs_in_shard = m.runs_total;
    m.base_text = sweep.manifest.base_text.clone();
    let recs: Vec<Record> = lines.into_iter().map(|(_, r)| r).collect();
    create_out_dir(out)?;
    // Each row written again as the unsharded sweep writes it.
    let mut w = RowWriter::create(out, &m)?;
    for r in &recs {
        w.write(r)?;
    }
    w.finish()?;
    for &i in &m.traces {
        // Only the shard that ran run i has its trace.
        let p = owner_dir(dirs, &manifests, i).join(format!("trace_{i}.csv"));
        if p.exists() {
            let bytes = std::fs::read(&p).map_err(|e| Error::io(&p, e))?;
            write_atomic(&out.join(format!("trace_{i}.csv")), &bytes)?;
        }
    }
    let summary = finish(out, &m, &recs)?;
    Ok(MergeReport {
        manifest: m,
        summary,
        verified,
    })
}

/// The folder of the shard that owns run `i`.
fn owner_dir(dirs: &[PathBuf], manifests: &[Manifest], i: u64) -> PathBuf {
    manifests
        .iter()
        .zip(dirs)
        .find(|(m, _)| m.shard[1] > 0 && i % m.shard[1] == m.shard[0])
        .map(|(_, d)| d.clone())
        .unwrap_or_default()
}

/// The `shard.json` of shard folder `d`.
fn read_shard_file(d: &Path, m: &Manifest) -> Result<ShardFile> {
    let p = d.join("shard.json");
    let text = std::fs::read_to_string(&p).map_err(|e| {
        merge_err(
            d,
            format!(
                "cannot read shard.json ({e}): it holds the hash of the shard's rows; a \
                 shard folder written by an older ppsmc must be run again"
            ),
        )
    })?;
    let sf: ShardFile =
        serde_json::from_str(&text).map_err(|e| merge_err(&p, format!("shard.json: {e}")))?;
    if sf.format != SHARD_FORMAT {
        return Err(merge_err(
            &p,
            format!("format `{}`, expected `{SHARD_FORMAT}`", sf.format),
        ));
    }
    if sf.shard != m.shard || sf.fingerprint != m.fingerprint {
        return Err(merge_err(
            &p,
            format!(
                "shard.json is of shard {}/{} of sweep {}, sweep.json of shard {}/{} of {}",
                sf.shard[0], sf.shard[1], sf.fingerprint, m.shard[0], m.shard[1], m.fingerprint
            ),
        ));
    }
    Ok(sf)
}

/// The sweep that the first shard's `sweep.json` defines, rebuilt and revalidated.
fn rebuild(d: &Path, m: &Manifest, sf: &ShardFile) -> Result<Sweep> {
    let base = sf.base.as_ref().map(|b| (b.text.clone(), b.source.clone()));
    let src = d.join("sweep.json").display().to_string();
    Sweep::from_manifest(m, base, &src)
        .map_err(|e| merge_err(d, format!("sweep.json does not define a valid sweep: {e}")))
}

/// Shard `d`'s `sweep.json` is the rebuilt definition `want` (shard fields apart), its
/// fingerprint the recomputed one.
fn same_definition(d: &Path, m: &Manifest, want: &Manifest) -> Result<()> {
    let as_value = |x: &Manifest| {
        let mut x = x.clone();
        x.shard = [0, 1];
        x.runs_in_shard = x.runs_total;
        serde_json::to_value(&x).unwrap_or_default()
    };
    let (got, exp) = (as_value(m), as_value(want));
    if let (Some(g), Some(e)) = (got.as_object(), exp.as_object()) {
        for (k, ev) in e {
            let gv = g.get(k).unwrap_or(&serde_json::Value::Null);
            if gv != ev {
                let what = if k == "fingerprint" {
                    "the fingerprint recomputed from the definition".to_string()
                } else {
                    format!("the value that the definition gives, {ev}")
                };
                return Err(merge_err(
                    &d.join("sweep.json"),
                    format!("field `{k}` is {gv}, not {what}"),
                ));
            }
        }
    }
    let runs = super::run::Shard {
        k: m.shard[0],
        n: m.shard[1],
    }
    .runs_of(m.runs_total);
    if m.runs_in_shard != runs {
        return Err(merge_err(
            &d.join("sweep.json"),
            format!(
                "field `runs_in_shard` is {}, but shard {}/{} of {} runs holds {runs}",
                m.runs_in_shard, m.shard[0], m.shard[1], m.runs_total
            ),
        ));
    }
    Ok(())
}

/// Writing into a shard folder would overwrite that shard (a folder that does not
/// exist yet cannot be one of the shards).
fn refuse_shard_as_out(dirs: &[PathBuf], out: &Path) -> Result<()> {
    if let Ok(out_c) = std::fs::canonicalize(out) {
        for d in dirs {
            if std::fs::canonicalize(d).is_ok_and(|dc| dc == out_c) {
                return Err(merge_err(
                    out,
                    format!(
                        "the --out folder is the input shard folder {}: merging would \
                         overwrite that shard; choose another output folder",
                        d.display()
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The `sweep.json` of shard folder `d`, checked against the shards read before.
fn read_manifest(d: &Path, dirs: &[PathBuf], manifests: &[Manifest]) -> Result<Manifest> {
    let mt = std::fs::read_to_string(d.join("sweep.json")).map_err(|e| {
        merge_err(
            d,
            format!("cannot read sweep.json ({e}); is this a sweep folder?"),
        )
    })?;
    let m: Manifest =
        serde_json::from_str(&mt).map_err(|e| merge_err(d, format!("sweep.json: {e}")))?;
    if m.format != FORMAT {
        return Err(merge_err(
            d,
            format!("sweep.json has format `{}`, expected `{FORMAT}`", m.format),
        ));
    }
    if let Some(first) = manifests.first() {
        if m.fingerprint != first.fingerprint {
            return Err(merge_err(
                d,
                format!(
                    "a shard of a different sweep (fingerprint {} vs {} in {})",
                    m.fingerprint,
                    first.fingerprint,
                    dirs.first()
                        .map(|p| p.display().to_string())
                        .unwrap_or_default()
                ),
            ));
        }
        if m.shard[1] != first.shard[1] {
            return Err(merge_err(
                d,
                format!("shard of {} vs {}", m.shard[1], first.shard[1]),
            ));
        }
    }
    if manifests.iter().any(|o| o.shard == m.shard) {
        return Err(merge_err(
            d,
            format!("shard {}/{} given twice", m.shard[0], m.shard[1]),
        ));
    }
    Ok(m)
}

/// The rows of shard folder `d`'s `runs.csv`, each checked against its manifest `m` and
/// the sweep's definition, their hash against `shard.json`.
fn read_rows(d: &Path, m: &Manifest, sweep: &Sweep, sf: &ShardFile) -> Result<Rows> {
    let csv = d.join("runs.csv");
    let text = std::fs::read_to_string(&csv)
        .map_err(|e| merge_err(d, format!("cannot read runs.csv ({e})")))?;
    let mut records = reader(&text).into_records();
    let head = records.next().and_then(Result::ok);
    if head.is_none_or(|h| !h.iter().eq(header(m).iter().map(String::as_str))) {
        return Err(merge_err(d, "runs.csv has an unexpected header"));
    }
    let mut rows = Vec::new();
    for row in records {
        let row = row.map_err(|e| merge_err(&csv, e.to_string()))?;
        // The line number is only needed for an error message.
        let line = || row.position().map_or(0, |p| line_at(&text, p.byte()));
        let idx: u64 = row
            .get(0)
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| merge_err(d, format!("runs.csv line {}: bad index", line())))?;
        check_index(d, &csv, m, &line, idx)?;
        let rec = parse_row(m, &row)
            .and_then(|rec| verify::check_row(sweep, &rec, &row).map(|()| rec))
            .map_err(|e| merge_err(&csv, format!("run {idx}: {e} (line {})", line())))?;
        rows.push((idx, rec));
    }
    if rows.len() as u64 != m.runs_in_shard {
        return Err(merge_err(
            d,
            format!(
                "runs.csv has {} runs, sweep.json says {}",
                rows.len(),
                m.runs_in_shard
            ),
        ));
    }
    rows.sort_by_key(|(i, _)| *i);
    let hash = super::runs_csv::rows_hash(m, rows.iter().map(|(_, r)| r));
    if hash != sf.rows_sha256 || rows.len() as u64 != sf.rows {
        return Err(merge_err(
            &csv,
            format!(
                "the rows are not the ones this shard wrote: their SHA-256 is {hash}, \
                 shard.json has {} ({} rows); a cell was edited (a metric cannot be \
                 recomputed without simulating, so the hash guards it)",
                sf.rows_sha256, sf.rows
            ),
        ));
    }
    Ok(rows)
}

/// Run `idx` on line `line` belongs to the shard and to the sweep.
fn check_index(d: &Path, csv: &Path, m: &Manifest, line: &dyn Fn() -> u64, idx: u64) -> Result<()> {
    if idx % m.shard[1] != m.shard[0] {
        return Err(merge_err(
            d,
            format!(
                "runs.csv line {}: run {idx} is not in shard {}/{}",
                line(),
                m.shard[0],
                m.shard[1]
            ),
        ));
    }
    if idx >= m.runs_total {
        return Err(merge_err(
            csv,
            format!(
                "line {}: run {idx} does not exist (the sweep has {} runs)",
                line(),
                m.runs_total
            ),
        ));
    }
    Ok(())
}

/// Every shard is there and together they hold every run exactly once; sorts `lines`.
fn check_coverage(out: &Path, manifests: &[Manifest], lines: &mut Rows) -> Result<()> {
    let Some(first) = manifests.first() else {
        return Err(merge_err(out, "no shard folders given"));
    };
    let n = first.shard[1];
    if manifests.len() as u64 != n {
        let have: Vec<u64> = manifests.iter().map(|m| m.shard[0]).collect();
        let missing: Vec<String> = (0..n)
            .filter(|k| !have.contains(k))
            .map(|k| format!("{k}/{n}"))
            .collect();
        return Err(merge_err(
            out,
            format!("missing shards: {}", missing.join(", ")),
        ));
    }
    lines.sort_by_key(|(i, _)| *i);
    if let Some((pos, (i, _))) = lines.iter().enumerate().find(|(p, (i, _))| *i != *p as u64) {
        return Err(merge_err(
            out,
            format!("run {pos} is missing or duplicated (found run {i})"),
        ));
    }
    if lines.len() as u64 != first.runs_total {
        return Err(merge_err(
            out,
            format!("{} runs, the sweep has {}", lines.len(), first.runs_total),
        ));
    }
    Ok(())
}
