//! `ppsmc run` on robot scenarios (a top-level `[robot]` table): every shipped file runs
//! and writes metrics.json (per joint and worst joint), one trace per run with
//! per-joint columns and the figure; a bad file exits 2 naming the key; `ppsmc list`
//! shows the folder.

#[macro_use]
mod common;
use common::bin;

use std::path::{Path, PathBuf};

fn robots() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/robots");
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_shipped_robot_scenario_runs_and_writes_its_files() {
    let files = robots();
    assert!(files.len() >= 4);
    for f in &files {
        let dir = tempfile::tempdir().unwrap();
        let o = bin()
            .arg("run")
            .arg(f)
            .arg("--out")
            .arg(dir.path())
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}: {}",
            f.display(),
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(stdout.contains("worst joint"), "{stdout}");
        let text = std::fs::read_to_string(dir.path().join("metrics.json")).unwrap();
        assert!(
            !text.contains("NaN") && !text.contains("Infinity"),
            "{}",
            f.display()
        );
        let json: serde_json::Value = serde_json::from_str(&text).unwrap();
        let joints = json["joints"].as_array().unwrap().len();
        assert!(joints == 2 || joints == 3);
        let runs = json["runs"].as_object().unwrap();
        assert!(!runs.is_empty());
        for (key, r) in runs {
            assert_eq!(r["joints"].as_object().unwrap().len(), joints, "{key}");
            let worst = r["worst_joint"].as_str().unwrap();
            assert_eq!(r["worst"], r["joints"][worst], "{key}");
            let csv_name = format!("trace_{key}.csv").replace(
                |c: char| !c.is_ascii_alphanumeric() && !"._-@=,+".contains(c),
                "_",
            );
            let csv = std::fs::read_to_string(dir.path().join(&csv_name)).unwrap();
            let header = csv.lines().next().unwrap();
            assert_eq!(header.split(',').count(), 1 + 9 * joints, "{header}");
            // t = 0 .. t_end on the grid (every run of the shipped files completes).
            assert!(csv.lines().count() > 1000, "{csv_name}");
        }
        for ext in ["png", "svg"] {
            let meta = std::fs::metadata(dir.path().join(format!("figure.{ext}"))).unwrap();
            assert!(meta.len() > 10_000, "figure.{ext}");
        }
    }
}

#[test]
fn a_bad_robot_file_exits_2_naming_the_key() {
    let f = &robots()[0];
    let text = std::fs::read_to_string(f).unwrap();
    let bad = text.replacen("[robot]", "[robot]\nwheels = 4", 1);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, bad).unwrap();
    let o = bin()
        .arg("run")
        .arg(&path)
        .arg("--out")
        .arg(dir.path().join("o"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("wheels") && err.contains("bad.toml:"), "{err}");
}

#[test]
fn list_shows_the_robot_scenarios() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let o = bin().arg("list").current_dir(&root).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("scenarios/robots"), "{text}");
    for name in [
        "two-link-regulation",
        "two-link-tracking",
        "two-link-payload",
        "quadrotor-attitude",
    ] {
        assert!(text.contains(name), "{name}: {text}");
    }
}
