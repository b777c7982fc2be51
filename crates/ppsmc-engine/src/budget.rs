//! Resource limits: the peak memory and the disk space a `run` or a `sweep` will take,
//! estimated before anything is simulated, and refused (an input error, exit code 2)
//! above a limit, with the estimate and the flag that raises the limit.
//!
//! The estimates are upper-leaning sums of the large terms, from per-item sizes
//! measured on this code (a `ppsmc run` of 800,000 trace rows peaks at 123 MB resident
//! and writes 152 MB: about 150 B of memory and 190 B of CSV per row):
//!
//! - `run`: trace rows (feasible initial conditions x controllers x (steps + 1)), each
//!   [`TRACE_ROW_MEMORY`] in memory (every trace is held until the figure is drawn)
//!   and [`TRACE_ROW_DISK`] on disk; plus the knots of random disturbances.
//! - `sweep`: per grid point a validated scenario ([`POINT_MEMORY`]) and the knots of
//!   its random disturbances that the runs reach; per run held one [`Record`] and its
//!   `runs.csv` row ([`csv_row_bytes`]); per worker thread the knots of a drawn random
//!   disturbance; per trace asked for, its rows; the summary's groups.
//!
//! A random disturbance's knots are made in chunks of [`RandomSignal::CHUNK`] as a run
//! reaches them, so a signal costs `8 B x min(knots, (steps + 1) x CHUNK)`.
//!
//! [`Record`]: crate::sweep::Record

use crate::scenario::{Scenario, ScenarioError};
use ppsmc_sim::prelude::{RandomSignal, Signal};

/// Bytes of memory per trace row held by `ppsmc run` (measured: ~141 B).
pub const TRACE_ROW_MEMORY: u64 = 150;
/// Bytes of CSV per trace row (measured: ~190 B).
pub const TRACE_ROW_DISK: u64 = 200;
/// Bytes of memory per validated grid point of a sweep (its scenario, controller and
/// summary entry).
pub const POINT_MEMORY: u64 = 8 << 10;
/// Whether `ppsmc sweep` holds every run's record until the summary: no, the records
/// stream through chunk files and a one-pass summary (`sweep::run`), so the estimate
/// has no per-run memory term (`merge` still holds the merged rows).
pub const SWEEP_HOLDS_RECORDS: bool = false;
/// Default `--max-memory`: 4 GiB.
pub const DEFAULT_MAX_MEMORY: u64 = 4 << 30;
/// Default `--max-disk`: 10 GiB.
pub const DEFAULT_MAX_DISK: u64 = 10 << 30;

/// The limits a command runs under.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Peak memory, bytes (`--max-memory`).
    pub memory: u64,
    /// Disk space written, bytes (`--max-disk`).
    pub disk: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            memory: DEFAULT_MAX_MEMORY,
            disk: DEFAULT_MAX_DISK,
        }
    }
}

/// The estimated peak memory and disk space of a command, with the terms that make
/// them up (in words, for the message).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Estimate {
    /// Peak memory, bytes.
    pub memory: u64,
    /// Disk written, bytes.
    pub disk: u64,
    /// The memory terms: (what, bytes).
    pub memory_terms: Vec<(String, u64)>,
    /// The disk terms: (what, bytes).
    pub disk_terms: Vec<(String, u64)>,
}

impl Estimate {
    /// Adds `bytes` of memory for `what` (saturating).
    pub fn memory(&mut self, what: impl Into<String>, bytes: f64) {
        let b = to_bytes(bytes);
        self.memory = self.memory.saturating_add(b);
        if b > 0 {
            self.memory_terms.push((what.into(), b));
        }
    }
    /// Adds `bytes` of disk for `what` (saturating).
    pub fn disk(&mut self, what: impl Into<String>, bytes: f64) {
        let b = to_bytes(bytes);
        self.disk = self.disk.saturating_add(b);
        if b > 0 {
            self.disk_terms.push((what.into(), b));
        }
    }

    /// Refuses the estimate above `limits`: an input error naming `source`, the
    /// estimate, its largest terms and the flag that raises the limit.
    pub fn check(&self, limits: &Limits, source: &str) -> Result<(), ScenarioError> {
        let over = |kind: &str, est: u64, lim: u64, terms: &[(String, u64)], flag: &str| {
            let mut t: Vec<&(String, u64)> = terms.iter().collect();
            t.sort_by_key(|x| std::cmp::Reverse(x.1));
            let parts: Vec<String> = t
                .iter()
                .take(3)
                .map(|(w, b)| format!("{} for {w}", size(*b)))
                .collect();
            ScenarioError {
                source_name: source.to_string(),
                key: None,
                line: None,
                message: format!(
                    "estimated peak {kind} {} ({}) is above the limit {}; nothing was run. \
                     Raise the limit with {flag} {} if the machine has it, or make the \
                     run smaller",
                    size(est),
                    parts.join(", "),
                    size(lim),
                    suggest(est.saturating_add(est / 10))
                ),
            }
        };
        if self.memory > limits.memory {
            let t = &self.memory_terms;
            return Err(over(
                "memory",
                self.memory,
                limits.memory,
                t,
                "--max-memory",
            ));
        }
        if self.disk > limits.disk {
            let t = &self.disk_terms;
            return Err(over("disk use", self.disk, limits.disk, t, "--max-disk"));
        }
        Ok(())
    }
}

fn to_bytes(b: f64) -> u64 {
    if b.is_nan() || b <= 0.0 {
        0
    } else if b >= u64::MAX as f64 {
        u64::MAX
    } else {
        b.ceil() as u64
    }
}

/// A limit as a flag value (no space): `512MiB`, `7GiB`, rounded up.
pub fn suggest(b: u64) -> String {
    if b < 1 << 30 {
        format!("{}MiB", b.div_ceil(1 << 20).max(1))
    } else {
        format!("{}GiB", b.div_ceil(1 << 30))
    }
}

/// A byte count in words: `512 B`, `3.2 MiB`, `7.0 GiB`, `1.2e6 TiB`.
pub fn size(b: u64) -> String {
    const UNITS: [&str; 4] = ["KiB", "MiB", "GiB", "TiB"];
    if b < 1024 {
        return format!("{b} B");
    }
    let mut v = b as f64;
    let mut unit = "B";
    for u in UNITS {
        v /= 1024.0;
        unit = u;
        if v < 1024.0 {
            break;
        }
    }
    if v >= 1e4 {
        format!("{v:.1e} {unit}")
    } else {
        format!("{v:.1} {unit}")
    }
}

/// Parses a size: a number with an optional unit `B`, `K`/`KB`/`KiB`, `M`..., `G`...,
/// `T`... (powers of 1024; case-insensitive), e.g. `4GiB`, `500M`, `1e9`.
pub fn parse_size(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let split = t
        .find(|c: char| c.is_ascii_alphabetic() && c != 'e' && c != 'E')
        .unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let v: f64 = num
        .trim()
        .parse()
        .map_err(|_| format!("`{s}`: expected a size such as 4GiB, 500MiB or 1e9"))?;
    let mult = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 1u64,
        "k" | "kb" | "kib" => 1 << 10,
        "m" | "mb" | "mib" => 1 << 20,
        "g" | "gb" | "gib" => 1 << 30,
        "t" | "tb" | "tib" => 1 << 40,
        u => return Err(format!("`{s}`: unknown unit `{u}` (B, KiB, MiB, GiB, TiB)")),
    };
    let b = v * mult as f64;
    if !(b.is_finite() && b >= 0.0) {
        return Err(format!("`{s}`: a size is a finite number >= 0"));
    }
    Ok(to_bytes(b))
}

/// The memory the random parts of `d` take over a run of `steps` steps (module docs),
/// and the number of random parts.
pub fn random_knot_bytes(d: &Signal, steps: u64) -> (f64, u64) {
    match d {
        Signal::Random(r) => {
            let reached = (steps as f64 + 1.0) * RandomSignal::CHUNK as f64;
            (8.0 * (r.knots() as f64).min(reached), 1)
        }
        Signal::Sum(parts) => parts
            .iter()
            .map(|p| random_knot_bytes(p, steps))
            .fold((0.0, 0), |(b, n), (pb, pn)| (b + pb, n + pn)),
        _ => (0.0, 0),
    }
}

/// The estimate of `ppsmc run` on a validated scenario.
pub fn estimate_run(scn: &Scenario) -> Estimate {
    let mut e = Estimate::default();
    let ics = scn.initial.iter().filter(|x| scn.feasible(x)).count() as f64;
    let ctrls = scn.controllers.len() as f64;
    let steps = scn.sim.steps() as f64;
    let rows = ics * ctrls * (steps + 1.0);
    let what = format!(
        "{rows:.0} trace rows ({ics} initial conditions x {ctrls} controllers x {} steps)",
        steps + 1.0
    );
    e.memory(&what, rows * TRACE_ROW_MEMORY as f64);
    e.disk(&what, rows * TRACE_ROW_DISK as f64);
    let (knots, parts) = random_knot_bytes(&scn.disturbance, scn.sim.steps() as u64);
    e.memory(
        format!("the knots of {parts} random disturbance part(s)"),
        knots,
    );
    e
}

/// The bytes of one `runs.csv` row with `columns` columns (about 10 B per cell
/// measured; 12 B counted, plus the line end).
pub fn csv_row_bytes(columns: usize) -> f64 {
    12.0 * columns as f64 + 1.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_and_print() {
        assert_eq!(parse_size("4GiB"), Ok(4 << 30));
        assert_eq!(parse_size("500m"), Ok(500 << 20));
        assert_eq!(parse_size("1e9"), Ok(1_000_000_000));
        assert_eq!(parse_size(" 2 KB "), Ok(2048));
        assert!(parse_size("-1G").is_err() && parse_size("4 parsecs").is_err());
        assert!(parse_size("1e400").is_err());
        assert_eq!(size(512), "512 B");
        assert_eq!(size(3 << 20), "3.0 MiB");
        assert_eq!(size(u64::MAX), "1.7e7 TiB");
    }

    #[test]
    fn the_estimate_of_a_run_counts_its_trace_rows() {
        let scn = crate::scenario::load("paper-second-order").ok();
        let Some(scn) = scn else {
            panic!("built-in scenario");
        };
        let e = estimate_run(&scn);
        // One initial condition, the scenario's controllers, t_end / dt + 1 rows each.
        let rows = (scn.controllers.len() * (scn.sim.steps() + 1)) as u64;
        assert_eq!(e.memory, rows * TRACE_ROW_MEMORY);
        assert_eq!(e.disk, rows * TRACE_ROW_DISK);
        let small = Limits {
            memory: e.memory - 1,
            disk: u64::MAX,
        };
        let err = e
            .check(&small, "s")
            .err()
            .map(|e| e.message)
            .unwrap_or_default();
        assert!(
            err.contains("--max-memory") && err.contains("trace rows"),
            "{err}"
        );
        assert!(e.check(&Limits::default(), "s").is_ok());
    }
}
