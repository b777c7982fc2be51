//! `runs.csv` and the summary, built while the sweep runs: one writer thread takes the
//! chunks in run order as the workers finish them, saves each in `OUT.partial/`,
//! appends its rows to `runs.csv` (hashing them for `shard.json`) and its records to
//! the summary. So the workers never wait for the disk (before, they stood idle while
//! each chunk was saved, and again while every chunk was read back and parsed at the
//! end), and no chunk of this run is read back: the rows appended are the bytes saved.
//! A chunk saved by an earlier run (`--resume`) is read once, when its check passes.
//!
//! The summary takes the records as they were simulated rather than as parsed back
//! from their rows; the two are the same values (every number is written in its
//! shortest round-trip form), which the resume test checks byte for byte (a resumed
//! sweep's summary is built from parsed rows).

use super::chunks::Partial;
use super::file::Manifest;
use super::record::{Record, StopCode};
use super::runs_csv::{self, HashWriter};
use super::summary::{Summary, SummaryAcc};
use crate::error::{Error, Result};
use std::fs::File;
use std::io::{BufWriter, Write as _};
use std::path::{Path, PathBuf};

/// A chunk for the writer, in run order.
pub(super) enum Chunk {
    /// Chunk `c`, simulated now: save it, then add it.
    Computed(u64, Vec<Record>),
    /// A chunk saved by an earlier run that passed its check: its records and rows.
    Loaded(Vec<Record>, String),
}

/// `runs.csv` being written and the summary being accumulated, chunk by chunk.
pub(super) struct Assembler<'m> {
    m: &'m Manifest,
    partial: &'m Partial,
    path: PathBuf,
    w: HashWriter<BufWriter<File>>,
    acc: SummaryAcc<'m>,
    rows: u64,
    infeasible: u64,
}

impl<'m> Assembler<'m> {
    /// Starts `runs.csv` (its header) in the fresh result folder `out`, the chunks
    /// being saved in `partial`.
    pub(super) fn create(m: &'m Manifest, partial: &'m Partial, out: &Path) -> Result<Self> {
        let path = out.join("runs.csv");
        // A fresh file (exclusive: never through a link) in the fresh result folder.
        let file = File::create_new(&path).map_err(|e| Error::io(&path, e))?;
        let mut w = HashWriter::new(BufWriter::with_capacity(1 << 20, file));
        let head = super::chunks::csv_text(&path, std::iter::once(runs_csv::header(m)))?;
        w.write_all(head.as_bytes())
            .map_err(|e| Error::io(&path, e))?;
        Ok(Self {
            m,
            partial,
            path,
            w,
            acc: SummaryAcc::new(m),
            rows: 0,
            infeasible: 0,
        })
    }

    /// Adds the next chunk in run order (saving it first when it was just simulated).
    pub(super) fn add(&mut self, chunk: Chunk) -> Result<()> {
        let (recs, rows) = match chunk {
            Chunk::Computed(c, recs) => {
                let rows = self.partial.write(self.m, c, &recs)?;
                (recs, rows)
            }
            Chunk::Loaded(recs, rows) => (recs, rows),
        };
        self.w
            .write_all(rows.as_bytes())
            .map_err(|e| Error::io(&self.path, e))?;
        for r in &recs {
            self.acc.push(r);
            self.rows += 1;
            self.infeasible += u64::from(r.stop == StopCode::InfeasibleInitial);
        }
        Ok(())
    }

    /// Ends `runs.csv`, writes `shard.json` beside it; returns the summary and the
    /// number of infeasible initial conditions.
    pub(super) fn finish(self, out: &Path) -> Result<(Summary, u64)> {
        let (buf, hash) = self.w.into_parts();
        buf.into_inner()
            .map_err(|e| Error::io(&self.path, e.into_error()))?;
        runs_csv::write_shard_file(out, self.m, self.rows, hash)?;
        Ok((self.acc.finish(), self.infeasible))
    }
}
