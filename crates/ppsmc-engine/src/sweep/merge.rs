//! Merging shard folders into the files of the unsharded sweep.

use super::FORMAT;
use super::file::Manifest;
use super::record::Record;
use super::run::finish;
use super::runs_csv::{header, parse_row};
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

/// One shard's rows: (index, the row as written, the record).
type Rows = Vec<(u64, String, Record)>;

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
    let head = header(&m);
    let mut buf =
        String::with_capacity(lines.iter().map(|(_, l, _)| l.len() + 1).sum::<usize>() + 256);
    buf.push_str(&head);
    buf.push('\n');
    let mut recs = Vec::with_capacity(lines.len());
    for (_, l, r) in lines {
        buf.push_str(&l);
        buf.push('\n');
        recs.push(r);
    }
    create_out_dir(out)?;
    write_atomic(&out.join("runs.csv"), buf.as_bytes())?;
    drop(buf);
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
    let mut it = text.lines();
    let h = it.next().unwrap_or_default().to_string();
    if h != header(m) {
        return Err(merge_err(d, "runs.csv has an unexpected header"));
    }
    let mut rows = Vec::new();
    for (ln, l) in it.enumerate() {
        if l.is_empty() {
            continue;
        }
        let idx: u64 = l
            .split(',')
            .next()
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| merge_err(d, format!("runs.csv line {}: bad index", ln + 2)))?;
        check_index(d, &csv, m, ln + 2, idx)?;
        let rec = parse_row(m, l).map_err(|e| merge_err(&csv, format!("run {idx}: {e}")))?;
        rows.push((idx, l.to_string(), rec));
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
fn check_index(d: &Path, csv: &Path, m: &Manifest, line: usize, idx: u64) -> Result<()> {
    if idx % m.shard[1] != m.shard[0] {
        return Err(merge_err(
            d,
            format!(
                "runs.csv line {line}: run {idx} is not in shard {}/{}",
                m.shard[0], m.shard[1]
            ),
        ));
    }
    if idx >= m.runs_total {
        return Err(merge_err(
            csv,
            format!(
                "line {line}: run {idx} does not exist (the sweep has {} runs)",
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
    lines.sort_by_key(|(i, _, _)| *i);
    if let Some((pos, (i, _, _))) = lines
        .iter()
        .enumerate()
        .find(|(p, (i, _, _))| *i != *p as u64)
    {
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
