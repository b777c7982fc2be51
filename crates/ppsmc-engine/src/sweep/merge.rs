//! Merging shard folders into the files of the unsharded sweep.

use super::FORMAT;
use super::file::Manifest;
use super::record::Record;
use super::run::finish;
use super::runs_csv::{RowWriter, header, line_at, parse_row, reader};
use super::summary::Summary;
use crate::error::{Error, Result};
use crate::output::{create_out_dir, write_atomic};
use crate::scenario::ScenarioError;
use std::path::{Path, PathBuf};

/// What a merge wrote.
#[derive(Debug, Clone)]
pub struct MergeReport {
    /// `sweep.json` as written (shard 0/1).
    pub manifest: Manifest,
    /// `summary.json` as written.
    pub summary: Summary,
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
/// as the unsharded sweep (the caller draws the figure). Trace files of the shards are
/// copied.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<MergeReport> {
    if dirs.is_empty() {
        return Err(merge_err(out, "no shard folders given"));
    }
    refuse_shard_as_out(dirs, out)?;
    let mut manifests: Vec<Manifest> = Vec::new();
    let mut lines: Rows = Vec::new();
    for d in dirs {
        let m = read_manifest(d, dirs, &manifests)?;
        let rows = read_rows(d, &m)?;
        lines.extend(rows);
        manifests.push(m);
    }
    let Some(first) = manifests.first() else {
        return Err(merge_err(out, "no shard folders given"));
    };
    check_coverage(out, &manifests, &mut lines)?;
    let mut m = first.clone();
    m.shard = [0, 1];
    m.runs_in_shard = m.runs_total;
    let recs: Vec<Record> = lines.into_iter().map(|(_, r)| r).collect();
    create_out_dir(out)?;
    // Each row written again as the unsharded sweep writes it.
    let mut w = RowWriter::create(out, &m)?;
    for r in &recs {
        w.write(r)?;
    }
    w.finish()?;
    for d in dirs {
        for &i in &m.traces {
            let p = d.join(format!("trace_{i}.csv"));
            if p.exists() {
                let bytes = std::fs::read(&p).map_err(|e| Error::io(&p, e))?;
                write_atomic(&out.join(format!("trace_{i}.csv")), &bytes)?;
            }
        }
    }
    let summary = finish(out, &m, &recs)?;
    Ok(MergeReport {
        manifest: m,
        summary,
    })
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

/// The rows of shard folder `d`'s `runs.csv`, each checked against its manifest `m`.
fn read_rows(d: &Path, m: &Manifest) -> Result<Rows> {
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
        let rec = parse_row(m, &row).map_err(|e| merge_err(&csv, format!("run {idx}: {e}")))?;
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
