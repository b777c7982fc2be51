//! Golden outputs: every shipped scenario and sweep, `reproduce`, `check` (text and
//! JSON) and a quick `tune`, compared byte for byte with the files recorded in
//! `tests/golden/` by `tests/golden/record.sh`. A refactor must leave them unchanged;
//! an intended change re-records them and says why in the commit.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn golden(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(rel)
}

fn ppsmc(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ppsmc"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("ppsmc runs")
}

/// Compares `got` with the golden file, naming the first differing line.
fn same(rel: &str, got: &[u8]) -> Option<String> {
    let want = std::fs::read(golden(rel)).unwrap_or_default();
    if want == got {
        return None;
    }
    let (w, g) = (String::from_utf8_lossy(&want), String::from_utf8_lossy(got));
    let line = w
        .lines()
        .zip(g.lines())
        .position(|(a, b)| a != b)
        .unwrap_or_else(|| w.lines().count().min(g.lines().count()));
    Some(format!(
        "{rel}: differs at line {}:\n  golden: {}\n  now:    {}",
        line + 1,
        w.lines().nth(line).unwrap_or("<end>"),
        g.lines().nth(line).unwrap_or("<end>")
    ))
}

fn scenarios() -> Vec<PathBuf> {
    let mut v = Vec::new();
    for dir in ["scenarios", "scenarios/examples"] {
        let mut files: Vec<PathBuf> = std::fs::read_dir(root().join(dir))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        files.sort();
        v.extend(
            files
                .into_iter()
                .map(|p| Path::new(dir).join(p.file_name().unwrap())),
        );
    }
    v
}

fn check_all(diffs: Vec<String>) {
    assert!(diffs.is_empty(), "{}", diffs.join("\n\n"));
}

#[test]
fn reproduce_matches_the_golden_tables_and_report() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let o = ppsmc(&["reproduce", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let diffs = ["table1.json", "table1.md", "report.md"]
        .iter()
        .filter_map(|f| {
            same(
                &format!("reproduce/{f}"),
                &std::fs::read(out.join(f)).unwrap(),
            )
        })
        .collect();
    check_all(diffs);
}

#[test]
fn run_and_check_match_the_golden_outputs_on_every_shipped_scenario() {
    let dir = tempfile::tempdir().unwrap();
    let mut diffs = Vec::new();
    for s in scenarios() {
        let name = s.file_stem().unwrap().to_str().unwrap().to_string();
        let path = s.to_str().unwrap();
        let out = dir.path().join(&name);
        let o = ppsmc(&["run", path, "--out", out.to_str().unwrap()]);
        assert!(
            o.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let m = std::fs::read(out.join("metrics.json")).unwrap();
        diffs.extend(same(&format!("run/{name}.metrics.json"), &m));
        let j = ppsmc(&["check", path, "--json"]);
        diffs.extend(same(&format!("check/{name}.json"), &j.stdout));
        let code = format!("{}\n", j.status.code().unwrap_or(-1));
        diffs.extend(same(&format!("check/{name}.exit"), code.as_bytes()));
        let t = ppsmc(&["check", path]);
        diffs.extend(same(&format!("check/{name}.txt"), &t.stdout));
    }
    check_all(diffs);
}

#[test]
fn shipped_sweeps_match_the_golden_runs_and_summaries() {
    let dir = tempfile::tempdir().unwrap();
    let mut diffs = Vec::new();
    for s in ["c-lambda", "c-line", "certified-monte-carlo"] {
        let out = dir.path().join(s);
        let file = format!("scenarios/sweeps/{s}.toml");
        let o = ppsmc(&["sweep", &file, "--out", out.to_str().unwrap(), "--quiet"]);
        assert!(
            o.status.success(),
            "{s}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        for f in ["runs.csv", "summary.json", "sweep.json"] {
            let got = std::fs::read(out.join(f)).unwrap();
            diffs.extend(same(&format!("sweep/{s}/{f}"), &got));
        }
    }
    check_all(diffs);
}

#[test]
fn quick_tune_writes_the_golden_design() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("quick.toml");
    let o = ppsmc(&[
        "tune",
        "paper-second-order",
        "--budget",
        "quick",
        "--robust-runs",
        "200",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    check_all(
        same("tune/quick.toml", &std::fs::read(out).unwrap())
            .into_iter()
            .collect(),
    );
}
