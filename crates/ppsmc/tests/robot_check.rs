//! `ppsmc check|tune|falsify ROBOT.toml` (docs/robots.md, "Checking, tuning and
//! falsifying a robot"): exit codes, the JSON report, the tuned file passing check,
//! falsify's folder reproduced by `ppsmc run`, bad input exiting 2.

#[macro_use]
mod common;
use common::bin;

use std::path::PathBuf;

fn robot(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../scenarios/robots/{name}.toml"))
}

#[test]
fn check_json_names_the_failing_conditions_with_numbers() {
    let o = bin()
        .args(["check", "--json"])
        .arg(robot("two-link-regulation"))
        .output()
        .unwrap();
    common::exited(&o, 1);
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(!text.contains("NaN") && !text.contains("Infinity"));
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(json["exit_code"], 1);
    assert_eq!(json["exact_model"], true);
    let q1 = &json["controllers"][0]["joints"][0];
    assert_eq!(q1["joint"], "q1");
    let d = q1["delta_bound"].as_f64().unwrap();
    assert!((d - 3.857_142_857).abs() < 1e-6, "{d}");
    let conds = q1["conditions"].as_array().unwrap();
    let inner = conds.iter().find(|c| c["name"] == "inner_tube").unwrap();
    assert_eq!(inner["holds"], false);
    assert!((inner["lhs"].as_f64().unwrap() - 2.0888).abs() < 1e-3);
    assert_eq!(inner["rhs"].as_f64().unwrap(), d);
    let torque = json["controllers"][0]["torque"].as_array().unwrap();
    assert_eq!(torque.len(), 2);
    assert_eq!(torque[0]["holds"], false);
    assert_eq!(torque[1]["holds"], true);
    for m in json["measured"].as_array().unwrap() {
        assert_eq!(m["broken"], false, "{m}");
        if let Some(b) = m["bound"].as_f64() {
            assert!(m["simulated"].as_f64().unwrap() <= b, "{m}");
        }
    }
}

#[test]
fn tune_writes_a_file_that_check_passes_and_run_accepts() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tuned.toml");
    let o = bin()
        .args(["tune", "--budget", "quick", "--robust-runs", "0", "--out"])
        .arg(&out)
        .arg(robot("two-link-regulation"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        stdout.contains("joint q1") && stdout.contains("joint q2"),
        "{stdout}"
    );
    let c = bin().arg("check").arg(&out).output().unwrap();
    let text = String::from_utf8_lossy(&c.stdout);
    assert_eq!(c.status.code(), Some(0), "{text}");
    assert!(text.contains("0 bound(s) broken"), "{text}");
    let r = bin()
        .arg("run")
        .arg(&out)
        .arg("--out")
        .arg(dir.path().join("run"))
        .output()
        .unwrap();
    common::exited(&r, 0);
}

#[test]
fn falsify_writes_a_worst_case_that_run_reproduces() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("f");
    let o = bin()
        .args([
            "falsify",
            "--controller",
            "baseline",
            "--budget",
            "40",
            "--out",
        ])
        .arg(&out)
        .arg(robot("two-link-payload"))
        .output()
        .unwrap();
    common::exited(&o, 1);
    let rep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("falsify.json")).unwrap()).unwrap();
    assert_eq!(rep["worst"]["left_envelope"], true);
    let j = rep["worst"]["j_peak"].as_array().unwrap().clone();
    let run = dir.path().join("run");
    let r = bin()
        .arg("run")
        .arg(out.join("worst.toml"))
        .arg("--out")
        .arg(&run)
        .output()
        .unwrap();
    common::exited(&r, 0);
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("metrics.json")).unwrap()).unwrap();
    let joints = &m["runs"]["baseline"]["joints"];
    assert_eq!(joints["q1"]["J_peak"], j[0]);
    assert_eq!(joints["q2"]["J_peak"], j[1]);
}

/// Runs `ppsmc ARGS FILE`, asserts exit code 2 and returns stderr.
fn exits_2(args: &[&str], file: &std::path::Path) -> String {
    let o = bin().args(args).arg(file).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    err
}

#[test]
fn bad_robot_input_exits_2_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(robot("two-link-regulation"))
        .unwrap()
        .replacen("c = 3.0", "c = -3.0", 1);
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, text).unwrap();
    for cmd in ["check", "tune", "falsify"] {
        let err = exits_2(&[cmd], &bad);
        assert!(err.contains("controllers.barrier"), "{cmd}: {err}");
    }
    let good = robot("two-link-regulation");
    let err = exits_2(&["tune", "--u-max", "5"], &good);
    assert!(err.contains("--u-max"), "{err}");
    let err = exits_2(&["falsify", "--budget", "5"], &good);
    assert!(
        err.contains("--budget") && err.contains("at least 20"),
        "{err}"
    );
}
