//! The sweep scale target: 100,000 runs of the paper's second-order scenario (10,000
//! steps each) in under 60 s with a peak resident set under 200 MB.
//!
//! `cargo bench -p ppsmc --bench sweep [-- --runs N] [-- --threads N]`
//!
//! Runs `scenarios/sweeps/scale-100k.toml` (with `--runs`, that many runs instead) into a
//! temporary folder, prints the wall time, the rate and the peak resident set (VmHWM of
//! this process), and exits 1 when a target is missed. Timing depends on the machine's
//! load: it is a benchmark to run by hand, not a test. The same figures for the binary:
//! `/usr/bin/time -v target/release/ppsmc sweep scenarios/sweeps/scale-100k.toml`.

use ppsmc::sweep_cmd::{SweepOptions, run_sweep};
use ppsmc_engine::sweep::Sweep;
use std::path::Path;
use std::process::ExitCode;

const TARGET_SECONDS: f64 = 60.0;
const TARGET_MB: f64 = 200.0;

/// Peak resident set of this process, MB (Linux; `None` elsewhere).
fn peak_rss_mb() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn arg(name: &str) -> Option<String> {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
}

fn main() -> ExitCode {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/sweeps/scale-100k.toml");
    let mut text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("cannot read {}: {e}", path.display());
            return ExitCode::from(2);
        }
    };
    let runs: u64 = arg("--runs")
        .and_then(|r| r.parse().ok())
        .unwrap_or(100_000);
    text = text.replace("runs = 100000", &format!("runs = {runs}"));
    let sweep = match Sweep::from_text(&text, &path.display().to_string(), path.parent(), "scale") {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    let out = match tempfile::tempdir() {
        Ok(d) => d,
        Err(e) => {
            eprintln!("cannot make a temporary folder: {e}");
            return ExitCode::from(2);
        }
    };
    let opts = SweepOptions {
        out: Some(out.path().to_path_buf()),
        shard: None,
        threads: arg("--threads").and_then(|t| t.parse().ok()),
        quiet: true,
        ..Default::default()
    };
    let r = match run_sweep(&sweep, &opts) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("sweep failed: {e:#}");
            return ExitCode::from(1);
        }
    };
    let rss = peak_rss_mb();
    let steps = runs as f64 * 10_000.0;
    println!(
        "sweep scale: {} runs x 10,000 steps in {:.2} s on {} threads ({:.0} runs/s, {:.1} ns per step per thread); peak RSS {}",
        r.runs,
        r.seconds,
        r.threads,
        r.runs as f64 / r.seconds,
        r.seconds * r.threads as f64 / steps * 1e9,
        rss.map(|m| format!("{m:.1} MB"))
            .unwrap_or("unknown".into())
    );
    let scaled = r.seconds * 100_000.0 / runs as f64;
    let time_ok = scaled < TARGET_SECONDS;
    let mem_ok = rss.is_none_or(|m| m < TARGET_MB);
    println!(
        "target (100,000 runs): < {TARGET_SECONDS} s {} ({scaled:.1} s{}), < {TARGET_MB} MB {}",
        if time_ok { "PASS" } else { "FAIL" },
        if runs == 100_000 {
            ""
        } else {
            ", extrapolated"
        },
        if mem_ok { "PASS" } else { "FAIL" }
    );
    if time_ok && mem_ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}
