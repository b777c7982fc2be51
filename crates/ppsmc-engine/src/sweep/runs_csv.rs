//! The `runs.csv` format, through the `csv` crate: the header, one row per [`Record`]
//! (numbers in Rust's shortest round-trip form, a non-finite metric of a simulated run
//! `inf`, `-inf` or `nan`, an absent value empty, fields quoted only when they hold
//! `,`, `"`, `\r` or `\n`, rows ended by `\n`), parsing a row back for `merge` (errors
//! name the column), and `shard.json` with the SHA-256 of the rows as written.

use super::file::{Manifest, McDisturbance};
use super::grid::grid_indices;
use super::record::{Record, StopCode};
use crate::error::{Error, Result};
use crate::montecarlo::DisturbanceDraw;
use std::path::{Path, PathBuf};

/// A number for CSV: shortest round-trip form, empty when not finite.
pub(crate) fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v:?}")
    } else {
        String::new()
    }
}

fn opt(v: Option<f64>) -> String {
    v.map(num).unwrap_or_default()
}

/// A metric for CSV: shortest round-trip form, `inf`, `-inf` or `nan` when not finite
/// (an empty cell is an absent value, never a non-finite one).
pub(crate) fn token(v: f64) -> String {
    if v.is_nan() {
        "nan".into()
    } else if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.into()
    } else {
        format!("{v:?}")
    }
}

fn int(v: Option<u64>) -> String {
    v.map(|v| v.to_string()).unwrap_or_default()
}

/// Which disturbance columns runs.csv has.
#[derive(Clone, Copy, PartialEq)]
enum DistCols {
    None,
    Sine,
    Random,
}

fn dist_cols(m: &Manifest) -> DistCols {
    match m.monte_carlo.as_ref().and_then(|mc| mc.disturbance) {
        Some(McDisturbance::Sine { .. }) => DistCols::Sine,
        Some(McDisturbance::Random { .. }) => DistCols::Random,
        None => DistCols::None,
    }
}

const METRIC_COLS: [&str; 22] = [
    "e1_0",
    "e2_0",
    "J_u",
    "J_peak",
    "J_viol",
    "IAE",
    "ISE",
    "peak_u",
    "reaching_time",
    "chattering",
    "saturated_fraction",
    "violation_intervals",
    "first_violation_t",
    "exited",
    "left_envelope_at",
    "time_outside",
    "overshoot",
    "peak_time",
    "settling_time_rho_inf",
    "steady_state_error",
    "stop",
    "stop_t",
];

/// The column names of runs.csv.
pub(super) fn header(m: &Manifest) -> Vec<String> {
    let mut cols: Vec<String> = vec!["index".into(), "grid_point".into(), "mc_run".into()];
    cols.extend(m.axes.iter().map(|a| a.key.clone()));
    cols.push("seed".into());
    match dist_cols(m) {
        DistCols::Sine => cols.extend(["d_amplitude", "d_omega", "d_phase"].map(String::from)),
        DistCols::Random => cols.extend(["d_bound", "d_tau", "d_seed"].map(String::from)),
        DistCols::None => {}
    }
    cols.extend(param_cols(m));
    cols.extend(METRIC_COLS.map(String::from));
    cols
}

/// The columns of the drawn plant parameters, `plant.params.NAME` (none without
/// `[monte_carlo.plant.params]`).
fn param_cols(m: &Manifest) -> Vec<String> {
    m.monte_carlo
        .as_ref()
        .and_then(|mc| mc.plant.as_ref())
        .map(|pl| {
            pl.params
                .keys()
                .map(|k| format!("plant.params.{k}"))
                .collect()
        })
        .unwrap_or_default()
}

/// The cells of run `r`'s row.
pub(super) fn cells(m: &Manifest, r: &Record) -> Vec<String> {
    let mut c = Vec::with_capacity(METRIC_COLS.len() + m.axes.len() + 7);
    c.extend([r.index, r.grid, r.mc].map(|v| v.to_string()));
    for (a, &i) in m.axes.iter().zip(&grid_indices(&m.axes, r.grid)) {
        c.push(num(a.values.get(i).copied().unwrap_or(f64::NAN)));
    }
    c.push(int(r.seed));
    match (dist_cols(m), r.dist) {
        (
            DistCols::Sine,
            Some(DisturbanceDraw::Sine {
                amplitude,
                omega,
                phase,
            }),
        ) => c.extend([amplitude, omega, phase].map(num)),
        (DistCols::Random, Some(DisturbanceDraw::Random { bound, tau, seed })) => {
            c.extend([num(bound), num(tau), seed.to_string()]);
        }
        (DistCols::None, _) => {}
        _ => c.extend(["", "", ""].map(String::from)),
    }
    c.extend(r.params.iter().map(|v| num(*v)));
    c.extend([r.x0[0], r.x0[1]].map(num));
    // A run that was not simulated has no metrics (empty cells); a simulated run's
    // non-finite metric is a token.
    let simulated = r.stop != StopCode::InfeasibleInitial;
    let met = |v: f64| if simulated { token(v) } else { String::new() };
    let o = |v: Option<f64>| v.map(met).unwrap_or_default();
    c.extend([r.j_u, r.j_peak, r.j_viol, r.iae, r.ise, r.peak_u].map(met));
    c.push(o(r.reaching_time));
    c.extend([r.chattering, r.saturated_fraction].map(met));
    c.push(int(r.violations));
    c.push(o(r.first_violation));
    c.push(int(r.exited.map(u64::from)));
    c.push(o(r.left_envelope_at));
    c.push(met(r.time_outside));
    let st = &r.step;
    for v in [
        st.overshoot,
        st.peak_time,
        st.settling_time_rho_inf,
        st.steady_state_error,
    ] {
        c.push(o(v));
    }
    c.push(r.stop.name().to_string());
    c.push(opt(r.stop_t));
    c
}

/// The CSV writer of runs.csv (`\n` line ends, quotes only where needed).
fn csv_writer<W: std::io::Write>(w: W) -> csv::Writer<W> {
    csv::WriterBuilder::new()
        .buffer_capacity(1 << 20)
        .terminator(csv::Terminator::Any(b'\n'))
        .quote_style(csv::QuoteStyle::Necessary)
        .from_writer(w)
}

/// A writer that hashes (SHA-256) every byte it passes on.
pub(super) struct HashWriter<W> {
    w: W,
    h: sha2::Sha256,
}

impl<W: std::io::Write> std::io::Write for HashWriter<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.w.write(buf)?;
        sha2::Digest::update(&mut self.h, buf.get(..n).unwrap_or_default());
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.w.flush()
    }
}

/// The SHA-256 of `runs.csv` as the sweep writes it (header, then one row per record in
/// index order, each ended by `\n`), hex: the rows hash of `shard.json`. A file that
/// differs only in row order, line ends or a final newline has the same rows hash.
pub(super) fn rows_hash<'r>(m: &Manifest, recs: impl Iterator<Item = &'r Record>) -> String {
    let mut w = csv_writer(HashWriter {
        w: std::io::sink(),
        h: sha2::Sha256::default(),
    });
    let mut ok = w.write_record(header(m)).is_ok();
    for r in recs {
        ok &= w.write_record(cells(m, r)).is_ok();
    }
    match w.into_inner() {
        Ok(hw) if ok => hex(&sha2::Digest::finalize(hw.h)),
        _ => String::new(),
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// `shard.json`: what `merge` needs beside `sweep.json` to check a shard folder.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct ShardFile {
    /// [`SHARD_FORMAT`].
    pub format: String,
    /// The sweep's fingerprint (as in `sweep.json`).
    pub fingerprint: String,
    /// `[K, N]`.
    pub shard: [u64; 2],
    /// Rows of `runs.csv`.
    pub rows: u64,
    /// SHA-256 of `runs.csv` as written (see the module docs of `merge`), hex.
    pub rows_sha256: String,
    /// The base scenario's source name and text, when the base is a file (a built-in
    /// base is compiled in).
    pub base: Option<BaseText>,
}

/// A base scenario file's name and text.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct BaseText {
    /// Its path as the sweep named it.
    pub source: String,
    /// Its text.
    pub text: String,
}

/// Format tag of `shard.json`.
pub const SHARD_FORMAT: &str = "ppsmc-shard-1";

/// `runs.csv` streamed row by row into a temporary file of the output folder (created
/// exclusively, with a random name), renamed to `runs.csv` by [`RowWriter::finish`],
/// which also writes `shard.json` with the rows' hash.
pub(super) struct RowWriter<'a> {
    m: &'a Manifest,
    path: PathBuf,
    w: csv::Writer<HashWriter<tempfile::NamedTempFile>>,
    rows: u64,
}

impl<'a> RowWriter<'a> {
    /// A new `out/runs.csv` with its header written.
    pub(super) fn create(out: &Path, m: &'a Manifest) -> Result<Self> {
        let tmp = tempfile::Builder::new()
            .prefix(".runs.csv.")
            .suffix(".tmp")
            .tempfile_in(out)
            .map_err(|e| Error::io(out, e))?;
        let mut w = Self {
            m,
            path: out.join("runs.csv"),
            w: csv_writer(HashWriter {
                w: tmp,
                h: sha2::Sha256::default(),
            }),
            rows: 0,
        };
        let h = header(m);
        w.record(&h)?;
        Ok(w)
    }

    fn record(&mut self, cells: &[String]) -> Result<()> {
        let path = &self.path;
        self.w
            .write_record(cells)
            .map_err(|e| Error::io(path, std::io::Error::other(e)))
    }

    /// Appends the row of `r`.
    pub(super) fn write(&mut self, r: &Record) -> Result<()> {
        let c = cells(self.m, r);
        self.rows += 1;
        self.record(&c)
    }

    /// Flushes and renames the file to `runs.csv`; writes `shard.json`.
    pub(super) fn finish(self) -> Result<()> {
        let path = self.path;
        let hw = self
            .w
            .into_inner()
            .map_err(|e| Error::io(&path, std::io::Error::other(e.error().to_string())))?;
        hw.w.persist(&path).map_err(|e| Error::io(&path, e.error))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        write_shard_file(dir, self.m, self.rows, hw.h)
    }
}

/// Writes `dir/shard.json` for `rows` rows of `runs.csv` whose bytes went through
/// `hash` (a [`HashWriter`]'s).
pub(super) fn write_shard_file(
    dir: &Path,
    m: &Manifest,
    rows: u64,
    hash: sha2::Sha256,
) -> Result<()> {
    let shard = ShardFile {
        format: SHARD_FORMAT.into(),
        fingerprint: m.fingerprint.clone(),
        shard: m.shard,
        rows,
        rows_sha256: hex(&sha2::Digest::finalize(hash)),
        base: m.base_text.as_ref().map(|(text, source)| BaseText {
            source: source.clone(),
            text: text.clone(),
        }),
    };
    crate::output::write_json(&dir.join("shard.json"), &shard)
}

impl<W> HashWriter<W> {
    /// A writer hashing what it passes on to `w`.
    pub(super) fn new(w: W) -> Self {
        Self {
            w,
            h: sha2::Sha256::default(),
        }
    }
    /// The inner writer and the hash so far.
    pub(super) fn into_parts(self) -> (W, sha2::Sha256) {
        (self.w, self.h)
    }
}

/// A reader of runs.csv text: every record, the header included, of any length (a row
/// cut short is refused by [`parse_row`], naming the missing column).
pub(super) fn reader(text: &str) -> csv::Reader<&[u8]> {
    reader_of(text.as_bytes())
}

/// [`reader`] over any byte source (a file, read in pieces).
pub(super) fn reader_of<R: std::io::Read>(r: R) -> csv::Reader<R> {
    csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(r)
}

/// The 1-based line of `text` on which the record that the reader placed at byte
/// `byte` starts (the reader may place it before the line ends and blank lines that
/// precede it).
pub(super) fn line_at(text: &str, byte: u64) -> u64 {
    let start = usize::try_from(byte).unwrap_or(usize::MAX).min(text.len());
    let rest = text.get(start..).unwrap_or_default();
    let skip = rest.len() - rest.trim_start_matches(['\r', '\n']).len();
    let before = text.get(..start + skip).unwrap_or_default();
    before.matches('\n').count() as u64 + 1
}

/// A finite number of a `runs.csv` cell; `None` when empty. `nan`, `inf` and the like
/// are refused (a parameter or a draw is always finite; metrics take [`metric_cell`]).
fn finite_cell(s: &str, what: &str) -> Result<Option<f64>, String> {
    if s.is_empty() {
        return Ok(None);
    }
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(Some(v)),
        Ok(_) => Err(format!(
            "column {what}: `{s}` is not a finite number (an absent value is an empty cell)"
        )),
        Err(_) => Err(format!("column {what}: `{s}` is not a number")),
    }
}

/// The cells of one row, in order, each taken once and named in errors.
struct Cells<'r> {
    it: csv::StringRecordIter<'r>,
}

impl<'r> Cells<'r> {
    fn next(&mut self, what: &str) -> Result<&'r str, String> {
        self.it
            .next()
            .ok_or_else(|| format!("missing column {what}"))
    }
    fn int(&mut self, what: &str) -> Result<u64, String> {
        let s = self.next(what)?;
        s.parse::<u64>()
            .map_err(|_| format!("column {what}: `{s}` is not a non-negative integer"))
    }
    fn opt_int(&mut self, what: &str) -> Result<Option<u64>, String> {
        match self.next(what)? {
            "" => Ok(None),
            s => s
                .parse::<u64>()
                .map(Some)
                .map_err(|_| format!("column {what}: `{s}` is not a non-negative integer")),
        }
    }
    /// A finite number, NaN when empty.
    fn flt(&mut self, what: &str) -> Result<f64, String> {
        finite_cell(self.next(what)?, what).map(|v| v.unwrap_or(f64::NAN))
    }
    /// A metric: a number or `inf`, `-inf`, `nan`; NaN when empty.
    fn met(&mut self, what: &str) -> Result<f64, String> {
        self.opt(what).map(|v| v.unwrap_or(f64::NAN))
    }
    /// An optional metric: a number or a token; `None` when empty.
    fn opt(&mut self, what: &str) -> Result<Option<f64>, String> {
        metric_cell(self.next(what)?, what)
    }
}

/// A metric cell: a number in Rust's form, or exactly `inf`, `-inf` or `nan` (what
/// [`token`] writes); `None` when empty.
fn metric_cell(s: &str, what: &str) -> Result<Option<f64>, String> {
    match s {
        "" => Ok(None),
        "inf" => Ok(Some(f64::INFINITY)),
        "-inf" => Ok(Some(f64::NEG_INFINITY)),
        "nan" => Ok(Some(f64::NAN)),
        _ => finite_cell(s, what),
    }
}

/// Parses one `runs.csv` row of sweep `m`; errors name the column.
pub(super) fn parse_row(m: &Manifest, row: &csv::StringRecord) -> Result<Record, String> {
    let mut c = Cells { it: row.iter() };
    let index = c.int("index")?;
    let grid = c.int("grid_point")?;
    let mc = c.int("mc_run")?;
    let rpp = m.runs_per_point.max(1);
    if grid != index / rpp || mc != index % rpp {
        return Err(format!(
            "columns grid_point, mc_run: {grid}, {mc} should be {}, {} for this run",
            index / rpp,
            index % rpp
        ));
    }
    for (a, vi) in m.axes.iter().zip(grid_indices(&m.axes, grid)) {
        let cell = c.next(&a.key)?;
        let want = a.values.get(vi).copied().unwrap_or(f64::NAN);
        if finite_cell(cell, &a.key)? != Some(want) {
            return Err(format!(
                "column {}: `{cell}` is not the value {} of grid point {grid}",
                a.key,
                num(want)
            ));
        }
    }
    let seed = c.opt_int("seed")?;
    let dist = match dist_cols(m) {
        DistCols::Sine => Some(DisturbanceDraw::Sine {
            amplitude: c.flt("d_amplitude")?,
            omega: c.flt("d_omega")?,
            phase: c.flt("d_phase")?,
        }),
        DistCols::Random => Some(DisturbanceDraw::Random {
            bound: c.flt("d_bound")?,
            tau: c.flt("d_tau")?,
            seed: c.int("d_seed")?,
        }),
        DistCols::None => None,
    };
    let params = param_cols(m)
        .iter()
        .map(|k| c.flt(k))
        .collect::<Result<Vec<f64>, String>>()?;
    let x0 = [c.flt("e1_0")?, c.flt("e2_0")?];
    // The run's parameters, then its cells in order.
    let mut rec = Record::infeasible(index, grid, mc, seed, dist, x0);
    rec.params = params;
    rec.j_u = c.met("J_u")?;
    rec.j_peak = c.met("J_peak")?;
    rec.j_viol = c.met("J_viol")?;
    rec.iae = c.met("IAE")?;
    rec.ise = c.met("ISE")?;
    rec.peak_u = c.met("peak_u")?;
    rec.reaching_time = c.opt("reaching_time")?;
    rec.chattering = c.met("chattering")?;
    rec.saturated_fraction = c.met("saturated_fraction")?;
    rec.violations = c.opt_int("violation_intervals")?;
    rec.first_violation = c.opt("first_violation_t")?;
    rec.exited = match c.opt_int("exited")? {
        None => None,
        Some(0) => Some(false),
        Some(1) => Some(true),
        Some(v) => return Err(format!("column exited: `{v}` is not 0 or 1")),
    };
    rec.left_envelope_at = c.opt("left_envelope_at")?;
    rec.time_outside = c.met("time_outside")?;
    rec.step.overshoot = c.opt("overshoot")?;
    rec.step.peak_time = c.opt("peak_time")?;
    rec.step.settling_time_rho_inf = c.opt("settling_time_rho_inf")?;
    rec.step.steady_state_error = c.opt("steady_state_error")?;
    let s = c.next("stop")?;
    rec.stop = StopCode::parse(s).ok_or_else(|| format!("column stop: `{s}` is not a stop"))?;
    rec.stop_t = c.opt("stop_t")?;
    if c.it.next().is_some() {
        return Err("too many columns".into());
    }
    Ok(rec)
}
#[cfg(test)]
mod tests {
    use super::super::FORMAT;
    use super::super::file::{Axis, PlotSpec};
    use super::*;

    fn test_manifest() -> Manifest {
        Manifest {
            format: FORMAT.into(),
            name: "t".into(),
            description: String::new(),
            base: "b".into(),
            scenario: "b".into(),
            base_fingerprint: String::new(),
            controller: "c".into(),
            axes: vec![Axis {
                key: "ppf.lambda".into(),
                values: vec![1.0, 2.0],
            }],
            monte_carlo: None,
            traces: vec![],
            plot: PlotSpec::default(),
            grid_points: 2,
            runs_per_point: 1,
            runs_total: 2,
            d_max: 0.25,
            fingerprint: String::new(),
            shard: [0, 1],
            runs_in_shard: 2,
            base_text: None,
        }
    }

    /// One row as written (without its line end).
    fn row(m: &Manifest, r: &Record) -> String {
        let mut w = csv_writer(Vec::new());
        assert!(w.write_record(cells(m, r)).is_ok());
        let bytes = w.into_inner().unwrap_or_default();
        let text = String::from_utf8(bytes).unwrap_or_default();
        text.strip_suffix('\n').unwrap_or(&text).to_string()
    }

    /// Parses one line as `merge` does.
    fn parse_line(m: &Manifest, line: &str) -> Result<Record, String> {
        let rec = reader(line).records().next();
        match rec {
            Some(Ok(rec)) => parse_row(m, &rec),
            _ => Err("no record".into()),
        }
    }

    #[test]
    fn csv_numbers_round_trip() {
        for v in [0.1, 1e-300, 123456789.125, -2.5e17, 0.0] {
            assert_eq!(num(v).parse::<f64>().ok(), Some(v));
        }
        assert_eq!(num(f64::NAN), "");
    }
    #[test]
    fn runs_csv_rows_refuse_non_finite_numbers_and_round_trip_unsimulated_runs() {
        let m = test_manifest();
        let rec = Record::infeasible(1, 1, 0, None, None, [5.0, 0.0]);
        let line = row(&m, &rec);
        assert_eq!(
            line,
            "1,1,0,2.0,,5.0,0.0,,,,,,,,,,,,,,,,,,,infeasible_initial,"
        );
        let back = parse_line(&m, &line).map(|r| (r.stop, r.x0, r.violations));
        assert_eq!(back, Ok((StopCode::InfeasibleInitial, [5.0, 0.0], None)));
        let nan = line.replacen(",,,,,,,,,,,,", ",NaN,,,,,,,,,,,", 1);
        let e = parse_line(&m, &nan).err().unwrap_or_default();
        assert!(
            e.contains("column J_u") && e.contains("not a finite"),
            "{e}"
        );
        let bad_axis = line.replacen("1,1,0,2.0,", "1,1,0,inf,", 1);
        let e = parse_line(&m, &bad_axis).err().unwrap_or_default();
        assert!(e.contains("column ppf.lambda"), "{e}");
        let cut = &line[..line.len() - 25];
        assert!(parse_line(&m, cut).is_err_and(|e| e.starts_with("missing column")));
    }

    #[test]
    fn header_fields_are_quoted_as_before_and_read_back() {
        let mut m = test_manifest();
        m.axes[0].key = "a,\"b\"".into();
        let mut w = csv_writer(Vec::new());
        assert!(w.write_record(header(&m)).is_ok());
        let text = String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default();
        assert!(
            text.starts_with("index,grid_point,mc_run,\"a,\"\"b\"\"\",seed,e1_0,"),
            "{text}"
        );
        assert!(text.ends_with(",stop,stop_t\n"), "{text}");
        let back = reader(&text).records().next().and_then(Result::ok);
        assert_eq!(
            back.map(|r| r.iter().map(String::from).collect::<Vec<_>>()),
            Some(header(&m))
        );
    }

    #[test]
    fn a_file_with_crlf_line_ends_and_blank_lines_reads_row_by_row() {
        let m = test_manifest();
        let rec = Record::infeasible(1, 1, 0, None, None, [5.0, 0.0]);
        let text = format!("{}\r\n\r\n{}\r\n", header(&m).join(","), row(&m, &rec));
        let rows: Vec<_> = reader(&text).records().filter_map(Result::ok).collect();
        assert_eq!(rows.len(), 2);
        let line = rows[1].position().map(|p| line_at(&text, p.byte()));
        assert_eq!(line, Some(3));
        let unix = format!("{}\n{}\n", header(&m).join(","), row(&m, &rec));
        let first = reader(&unix).records().nth(1).and_then(Result::ok);
        assert_eq!(
            first.and_then(|r| r.position().map(|p| line_at(&unix, p.byte()))),
            Some(2)
        );
        let back = parse_row(&m, &rows[1]).map(|r| row(&m, &r));
        assert_eq!(back, Ok(row(&m, &rec)));
    }
}
