//! `ppsmc run` with an extreme envelope (rho0 = 1e308, whose ±rho axis span overflows to
//! infinity) finishes and writes its figure instead of spinning in the plotting library.

#[macro_use]
mod common;
use common::bin;

use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

/// The shipped pendulum scenario with `rho0` and `t_end` replaced.
fn pendulum_with(rho0: &str, t_end: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/examples/pendulum.toml");
    let text = std::fs::read_to_string(&path).expect("the pendulum example ships");
    assert!(text.contains("rho0 = 1.5\n") && text.contains("t_end = 10.0\n"));
    text.replace("rho0 = 1.5\n", &format!("rho0 = {rho0}\n"))
        .replace("t_end = 10.0\n", &format!("t_end = {t_end}\n"))
}

/// Runs `ppsmc run <toml> --out <out>`, killing it (and failing) after `limit`.
fn run_within(toml: &Path, out: &Path, limit: Duration) -> std::process::Output {
    let mut child = bin()
        .arg("run")
        .arg(toml)
        .arg("--out")
        .arg(out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary starts");
    let start = Instant::now();
    loop {
        if child.try_wait().expect("wait").is_some() {
            return child.wait_with_output().expect("output");
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("ppsmc run {} still running after {limit:?}", toml.display());
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn huge_envelope_run_finishes_with_a_figure() {
    for rho0 in ["1e308", "1.7e308", "1e307"] {
        let dir = tempfile::tempdir().expect("temp dir");
        let toml = dir.path().join("r.toml");
        std::fs::write(&toml, pendulum_with(rho0, "0.05")).expect("write scenario");
        let out = dir.path().join("o");
        let o = run_within(&toml, &out, Duration::from_secs(120));
        assert_eq!(
            o.status.code(),
            Some(0),
            "rho0 = {rho0}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(out.join("metrics.json").is_file());
        for name in ["figure.png", "figure.svg"] {
            let len = std::fs::metadata(out.join(name))
                .unwrap_or_else(|e| panic!("rho0 = {rho0}: {name}: {e}"))
                .len();
            assert!(len > 1000, "rho0 = {rho0}: {name} has {len} bytes");
        }
        // No tick label is a long decimal expansion of a huge number.
        let svg = std::fs::read_to_string(out.join("figure.svg")).expect("svg");
        // Text contents are the lines that are not tags.
        let longest = svg
            .lines()
            .filter(|l| !l.trim_start().starts_with('<'))
            .flat_map(|l| l.split(|c: char| !(c.is_ascii_digit() || c == '.')))
            .map(str::len)
            .max()
            .unwrap_or(0);
        assert!(
            longest < 10,
            "rho0 = {rho0}: a {longest}-character number in a label"
        );
        assert!(svg.contains("e30"), "rho0 = {rho0}: scientific tick labels");
    }
}
