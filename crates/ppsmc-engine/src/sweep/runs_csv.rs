//! The `runs.csv` format: its header, one row per [`Record`], and parsing a row back
//! (for `merge`).

use super::file::{Manifest, McDisturbance};
use super::grid::grid_indices;
use super::record::{Record, StopCode};
use crate::error::{Error, Result};
use crate::montecarlo::DisturbanceDraw;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A number for CSV: shortest round-trip form, empty when not finite.
pub(super) fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v:?}")
    } else {
        String::new()
    }
}

fn opt(v: Option<f64>) -> String {
    v.map(num).unwrap_or_default()
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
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

const METRIC_COLS: [&str; 15] = [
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
    "stop",
    "stop_t",
];

/// The header of runs.csv.
pub(super) fn header(m: &Manifest) -> String {
    let mut cols: Vec<String> = vec!["index".into(), "grid_point".into(), "mc_run".into()];
    cols.extend(m.axes.iter().map(|a| csv_field(&a.key)));
    cols.push("seed".into());
    match dist_cols(m) {
        DistCols::Sine => cols.extend(["d_amplitude", "d_omega", "d_phase"].map(String::from)),
        DistCols::Random => cols.extend(["d_bound", "d_tau", "d_seed"].map(String::from)),
        DistCols::None => {}
    }
    cols.extend(METRIC_COLS.map(String::from));
    cols.join(",")
}

pub(super) fn row(m: &Manifest, r: &Record) -> String {
    let mut s = String::with_capacity(256);
    let _ = write!(s, "{},{},{}", r.index, r.grid, r.mc);
    for (a, &i) in m.axes.iter().zip(&grid_indices(&m.axes, r.grid)) {
        let _ = write!(s, ",{}", num(a.values.get(i).copied().unwrap_or(f64::NAN)));
    }
    let _ = write!(s, ",{}", r.seed.map(|v| v.to_string()).unwrap_or_default());
    match (dist_cols(m), r.dist) {
        (
            DistCols::Sine,
            Some(DisturbanceDraw::Sine {
                amplitude: a,
                omega: w,
                phase: p,
            }),
        ) => {
            let _ = write!(s, ",{},{},{}", num(a), num(w), num(p));
        }
        (
            DistCols::Random,
            Some(DisturbanceDraw::Random {
                bound: b,
                tau: t,
                seed: sd,
            }),
        ) => {
            let _ = write!(s, ",{},{},{sd}", num(b), num(t));
        }
        (DistCols::None, _) => {}
        _ => s.push_str(",,,"),
    }
    let _ = write!(
        s,
        ",{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
        num(r.x0[0]),
        num(r.x0[1]),
        num(r.j_u),
        num(r.j_peak),
        num(r.j_viol),
        num(r.iae),
        num(r.ise),
        num(r.peak_u),
        opt(r.reaching_time),
        num(r.chattering),
        num(r.saturated_fraction),
        r.violations.map(|v| v.to_string()).unwrap_or_default(),
        opt(r.first_violation),
        r.stop.name(),
        opt(r.stop_t)
    );
    s
}

/// Splits one CSV line (numbers and words, and quoted header fields) into fields.
fn split_csv(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            ('"', _) => quoted = !quoted,
            (',', false) => out.push(std::mem::take(&mut cur)),
            (c, _) => cur.push(c),
        }
    }
    out.push(cur);
    out
}

/// A finite number of a `runs.csv` cell; `None` when empty. `nan`, `inf` and the like
/// are refused: `runs.csv` writes an absent value as an empty cell.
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

/// Parses one `runs.csv` row of sweep `m`; errors name the column.
pub(super) fn parse_row(m: &Manifest, line: &str) -> Result<Record, String> {
    let f = split_csv(line);
    let mut it = f.iter().map(String::as_str);
    let mut next = |what: &str| it.next().ok_or_else(|| format!("missing column {what}"));
    let int = |s: &str, what: &str| {
        s.parse::<u64>()
            .map_err(|_| format!("column {what}: `{s}` is not a non-negative integer"))
    };
    let flt = |s: &str, what: &str| finite_cell(s, what).map(|v| v.unwrap_or(f64::NAN));
    let optf = finite_cell;
    let index = int(next("index")?, "index")?;
    let grid = int(next("grid_point")?, "grid_point")?;
    let mc = int(next("mc_run")?, "mc_run")?;
    let rpp = m.runs_per_point.max(1);
    if grid != index / rpp || mc != index % rpp {
        return Err(format!(
            "columns grid_point, mc_run: {grid}, {mc} should be {}, {} for this run",
            index / rpp,
            index % rpp
        ));
    }
    for (a, vi) in m.axes.iter().zip(grid_indices(&m.axes, grid)) {
        let cell = next(&a.key)?;
        let want = a.values.get(vi).copied().unwrap_or(f64::NAN);
        if finite_cell(cell, &a.key)? != Some(want) {
            return Err(format!(
                "column {}: `{cell}` is not the value {} of grid point {grid}",
                a.key,
                num(want)
            ));
        }
    }
    let seed_s = next("seed")?;
    let seed = if seed_s.is_empty() {
        None
    } else {
        Some(int(seed_s, "seed")?)
    };
    let dist = match dist_cols(m) {
        DistCols::Sine => Some(DisturbanceDraw::Sine {
            amplitude: flt(next("d_amplitude")?, "d_amplitude")?,
            omega: flt(next("d_omega")?, "d_omega")?,
            phase: flt(next("d_phase")?, "d_phase")?,
        }),
        DistCols::Random => Some(DisturbanceDraw::Random {
            bound: flt(next("d_bound")?, "d_bound")?,
            tau: flt(next("d_tau")?, "d_tau")?,
            seed: int(next("d_seed")?, "d_seed")?,
        }),
        DistCols::None => None,
    };
    let x0 = [flt(next("e1_0")?, "e1_0")?, flt(next("e2_0")?, "e2_0")?];
    let j_u = flt(next("J_u")?, "J_u")?;
    let j_peak = flt(next("J_peak")?, "J_peak")?;
    let j_viol = flt(next("J_viol")?, "J_viol")?;
    let iae = flt(next("IAE")?, "IAE")?;
    let ise = flt(next("ISE")?, "ISE")?;
    let peak_u = flt(next("peak_u")?, "peak_u")?;
    let reaching_time = optf(next("reaching_time")?, "reaching_time")?;
    let chattering = flt(next("chattering")?, "chattering")?;
    let saturated_fraction = flt(next("saturated_fraction")?, "saturated_fraction")?;
    let violations = match next("violation_intervals")? {
        "" => None,
        v => Some(int(v, "violation_intervals")?),
    };
    let first_violation = optf(next("first_violation_t")?, "first_violation_t")?;
    let stop_s = next("stop")?;
    let stop =
        StopCode::parse(stop_s).ok_or_else(|| format!("column stop: `{stop_s}` is not a stop"))?;
    let stop_t = optf(next("stop_t")?, "stop_t")?;
    if it.next().is_some() {
        return Err("too many columns".into());
    }
    Ok(Record {
        index,
        grid,
        mc,
        seed,
        dist,
        x0,
        j_u,
        j_peak,
        j_viol,
        iae,
        ise,
        peak_u,
        reaching_time,
        chattering,
        saturated_fraction,
        violations,
        first_violation,
        stop,
        stop_t,
    })
}

/// `runs.csv` streamed row by row into a temporary file of the output folder (created
/// exclusively, with a random name), renamed to `runs.csv` by [`RowWriter::finish`].
pub(super) struct RowWriter<'a> {
    m: &'a Manifest,
    path: PathBuf,
    w: std::io::BufWriter<tempfile::NamedTempFile>,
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
            w: std::io::BufWriter::with_capacity(1 << 20, tmp),
        };
        let h = header(m);
        w.line(&h)?;
        Ok(w)
    }

    fn line(&mut self, s: &str) -> Result<()> {
        use std::io::Write as _;
        self.w
            .write_all(s.as_bytes())
            .and_then(|()| self.w.write_all(b"\n"))
            .map_err(|e| Error::io(&self.path, e))
    }

    /// Appends the row of `r`.
    pub(super) fn write(&mut self, r: &Record) -> Result<()> {
        let s = row(self.m, r);
        self.line(&s)
    }

    /// Flushes and renames the file to `runs.csv`.
    pub(super) fn finish(self) -> Result<()> {
        let path = self.path;
        let tmp = self
            .w
            .into_inner()
            .map_err(|e| Error::io(&path, e.into_error()))?;
        tmp.persist(&path).map_err(|e| Error::io(&path, e.error))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::FORMAT;
    use super::super::file::{Axis, PlotSpec};
    use super::*;
    #[test]
    fn csv_numbers_round_trip() {
        for v in [0.1, 1e-300, 123456789.125, -2.5e17, 0.0] {
            assert_eq!(num(v).parse::<f64>().ok(), Some(v));
        }
        assert_eq!(num(f64::NAN), "");
    }
    #[test]
    fn runs_csv_rows_refuse_non_finite_numbers_and_round_trip_unsimulated_runs() {
        let m = Manifest {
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
        };
        let rec = Record::infeasible(1, 1, 0, None, None, [5.0, 0.0]);
        let line = row(&m, &rec);
        assert_eq!(line, "1,1,0,2.0,,5.0,0.0,,,,,,,,,,,,infeasible_initial,");
        let back = parse_row(&m, &line).map(|r| (r.stop, r.x0, r.violations));
        assert_eq!(back, Ok((StopCode::InfeasibleInitial, [5.0, 0.0], None)));
        let nan = line.replacen(",,,,,,,,,,,,", ",nan,,,,,,,,,,,", 1);
        let e = parse_row(&m, &nan).err().unwrap_or_default();
        assert!(
            e.contains("column J_u") && e.contains("not a finite"),
            "{e}"
        );
        let bad_axis = line.replacen("1,1,0,2.0,", "1,1,0,inf,", 1);
        let e = parse_row(&m, &bad_axis).err().unwrap_or_default();
        assert!(e.contains("column ppf.lambda"), "{e}");
        let cut = &line[..line.len() - 25];
        assert!(parse_row(&m, cut).is_err_and(|e| e.starts_with("missing column")));
    }
}
