//! `ppsmc sweep` on a robot sweep (its base is a robot scenario): a run's runs.csv row
//! equals `ppsmc run` of the same scenario (the row's initial state and payload written
//! into the base, the payload-free model kept) to the printed precision (the shortest
//! round-trip form, so exactly), per joint and for the worst joint, including a run
//! that one joint's envelope stopped; the files are byte-identical for any thread
//! count and a run's draws do not depend on the number of runs; bad sweeps exit 2
//! naming the key.

#[macro_use]
mod common;
use common::bin;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

fn robots() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/robots")
}

fn sweep(file: &Path, out: &Path, extra: &[&str]) -> String {
    let o = bin()
        .arg("sweep")
        .arg(file)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    stdout
}

/// runs.csv as rows of column -> cell.
fn rows(csv: &str) -> Vec<HashMap<String, String>> {
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines
        .map(|l| {
            head.iter()
                .zip(l.split(','))
                .map(|(h, c)| (h.to_string(), c.to_string()))
                .collect()
        })
        .collect()
}

fn f(row: &HashMap<String, String>, col: &str) -> f64 {
    row[col]
        .parse()
        .unwrap_or_else(|_| panic!("{col}: {:?}", row[col]))
}

/// two-link-regulation.toml with only the barrier controller, one initial condition
/// (q0, qd0), a tip payload on the plant and the payload-free arm as the model.
fn scenario_of(row: &HashMap<String, String>) -> String {
    let base = std::fs::read_to_string(robots().join("two-link-regulation.toml")).unwrap();
    let start = base.find("[robot]\n").unwrap();
    let end = base.find("[sim]").unwrap();
    let robot = &base[start..end];
    let ic_start = base.find("[[initial]]").unwrap();
    let ic_end = base.find("# e_i = q_i").unwrap();
    let ctl_end = base.find("[controllers.baseline]").unwrap();
    let ic = format!(
        "[[initial]]\nq = [{:?}, {:?}]\nqd = [{:?}, {:?}]\n\n",
        f(row, "q0_q1"),
        f(row, "q0_q2"),
        f(row, "qd0_q1"),
        f(row, "qd0_q2")
    );
    format!(
        "{}{}\npayload = {:?}\n\n{}{}{}{}",
        &base[..start],
        robot.trim_end(),
        f(row, "robot.payload"),
        robot.replace("[robot]", "[model]"),
        &base[end..ic_start],
        ic,
        &base[ic_end..ctl_end]
    )
}

#[test]
fn a_robot_sweep_row_equals_ppsmc_run_of_the_same_scenario() {
    let dir = tempfile::tempdir().unwrap();
    let file = robots().join("sweeps/two-link-payload-mc.toml");
    let out = dir.path().join("sw");
    let stdout = sweep(&file, &out, &["--threads", "2"]);
    assert!(
        stdout.contains("Robot sweep `two-link-payload-mc`: 200 runs"),
        "{stdout}"
    );
    let csv = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    let rs = rows(&csv);
    assert_eq!(rs.len(), 200);
    for c in [
        "j1_J_peak",
        "j2_J_peak",
        "worst_J_peak",
        "j1_peak_tau",
        "j2_peak_tau",
        "stop_joint",
    ] {
        assert!(rs[0].contains_key(c), "{c}");
    }
    // Every draw inside its range; the payloads differ from run to run.
    for r in &rs {
        let p = f(r, "robot.payload");
        assert!((0.0..=0.3).contains(&p), "{p}");
        assert!((-0.3..=1.6).contains(&f(r, "q0_q1")) && (-1.4..=0.4).contains(&f(r, "q0_q2")));
    }
    assert_ne!(rs[0]["robot.payload"], rs[1]["robot.payload"]);
    // Run 0 and every run that a joint's envelope stopped.
    let mut picked: Vec<&HashMap<String, String>> = vec![&rs[0]];
    picked.extend(rs.iter().filter(|r| r["stop"] == "envelope_left").take(2));
    assert!(picked.len() >= 2, "the shipped sweep has a stopped run");
    for row in picked {
        let scn = dir.path().join(format!("run{}.toml", row["index"]));
        std::fs::write(&scn, scenario_of(row)).unwrap();
        let rdir = dir.path().join(format!("run{}", row["index"]));
        let o = bin()
            .arg("run")
            .arg(&scn)
            .arg("--out")
            .arg(&rdir)
            .output()
            .unwrap();
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        let m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(rdir.join("metrics.json")).unwrap())
                .unwrap();
        let run = &m["runs"]["barrier"];
        for (k, joint) in ["q1", "q2"].iter().enumerate() {
            let jm = &run["joints"][joint];
            for (col, key) in [
                ("J_u", "J_u"),
                ("J_peak", "J_peak"),
                ("J_viol", "J_viol"),
                ("IAE", "IAE"),
                ("ISE", "ISE"),
                ("peak_tau", "peak_u"),
                ("saturated_fraction", "saturated_fraction"),
            ] {
                let want = jm[key].as_f64().unwrap();
                let got = f(row, &format!("j{}_{col}", k + 1));
                assert_eq!(got, want, "run {} joint {joint} {col}", row["index"]);
            }
        }
        let worst = run["worst_joint"].as_str().unwrap();
        assert_eq!(row["worst_joint"], worst);
        assert_eq!(
            f(row, "worst_J_peak"),
            run["worst"]["J_peak"].as_f64().unwrap()
        );
        assert_eq!(row["stop"], run["stop"]["reason"].as_str().unwrap());
        let joint = run["stop"]["joint"].as_u64().map(|j| format!("q{}", j + 1));
        assert_eq!(row["stop_joint"], joint.unwrap_or_default());
        if row["stop"] == "envelope_left" {
            assert_eq!(f(row, "stop_t"), run["stop"]["t"].as_f64().unwrap());
            assert!(f(row, "worst_J_peak") >= 1.0 && row["all_inside"] == "0");
        }
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let done = rs.iter().filter(|r| r["stop"] == "horizon").count() as u64;
    assert_eq!(summary["completed"].as_u64(), Some(done));
    let max = rs
        .iter()
        .filter(|r| r["stop"] == "horizon")
        .map(|r| f(r, "worst_J_peak"))
        .fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(
        summary["metrics"]["worst_J_peak"]["max"].as_f64(),
        Some(max)
    );
}

#[test]
fn robot_sweeps_are_the_same_for_any_thread_count_and_run_count() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(robots().join("sweeps/two-link-payload-mc.toml"))
        .unwrap()
        .replace("runs = 200", "runs = 6")
        .replace(
            "\"../two-link-regulation.toml\"",
            &format!("{:?}", robots().join("two-link-regulation.toml")),
        )
        .replace(
            "[monte_carlo]",
            "[grid]\n\"controllers.barrier.c\" = [2.0, 3.0]\n\n[monte_carlo]",
        );
    let file = dir.path().join("small.toml");
    std::fs::write(&file, text).unwrap();
    let a = dir.path().join("a");
    let b = dir.path().join("b");
    sweep(&file, &a, &["--threads", "1"]);
    sweep(&file, &b, &["--threads", "3"]);
    let ca = std::fs::read_to_string(a.join("runs.csv")).unwrap();
    assert_eq!(ca, std::fs::read_to_string(b.join("runs.csv")).unwrap());
    assert_eq!(
        std::fs::read(a.join("summary.json")).unwrap(),
        std::fs::read(b.join("summary.json")).unwrap()
    );
    let rs = rows(&ca);
    assert_eq!(rs.len(), 12);
    // Draw r is the same at both grid points (common random numbers), and c = 3 is the
    // base's value: those rows equal the shipped 200-run sweep's first six, which
    // the first test checks against `ppsmc run`.
    let full = dir.path().join("full");
    sweep(
        &robots().join("sweeps/two-link-payload-mc.toml"),
        &full,
        &[],
    );
    let fr = rows(&std::fs::read_to_string(full.join("runs.csv")).unwrap());
    for r in 0..6 {
        assert_eq!(rs[r]["seed"], rs[r + 6]["seed"]);
        assert_eq!(rs[r]["controllers.barrier.c"], "2.0");
        for col in [
            "robot.payload",
            "q0_q1",
            "j1_J_peak",
            "j2_peak_tau",
            "worst_J_peak",
            "stop",
        ] {
            assert_eq!(rs[r + 6][col], fr[r][col], "run {r} {col}");
        }
        assert_ne!(
            rs[r]["j1_J_peak"],
            rs[r + 6]["j1_J_peak"],
            "c moves the metrics"
        );
    }
}

#[test]
fn bad_robot_sweeps_exit_2_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let shipped = std::fs::read_to_string(robots().join("sweeps/two-link-payload-mc.toml"))
        .unwrap()
        .replace(
            "\"../two-link-regulation.toml\"",
            &format!("{:?}", robots().join("two-link-regulation.toml")),
        );
    for (edit, want) in [
        (
            shipped.replace("q = [[-0.3, 1.6], [-1.4, 0.4]]", "q = [[-0.3, 1.6]]"),
            "key `monte_carlo.initial.q`: needs one draw per joint (2), got 1",
        ),
        (
            shipped.replace("payload = [0.0, 0.3]", "payload = [-0.5, 0.3]"),
            "key `robot.payload`: payload must be finite and >= 0",
        ),
        (
            shipped.replace("controller = \"barrier\"", "controller = \"nope\""),
            "the base scenario has no controller `nope`; it has: barrier, baseline",
        ),
        (
            shipped.replace("runs = 200", "runs = 0"),
            "key `monte_carlo.runs`: runs must be >= 1",
        ),
    ] {
        let file = dir.path().join("bad.toml");
        std::fs::write(&file, &edit).unwrap();
        let o = bin()
            .arg("sweep")
            .arg(&file)
            .arg("--out")
            .arg(dir.path().join("o"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(want), "want {want}: {err}");
        assert!(!dir.path().join("o").exists());
    }
    let file = robots().join("sweeps/two-link-payload-mc.toml");
    let o = bin()
        .arg("sweep")
        .arg(&file)
        .args(["--shard", "1/2"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("--shard is not available for robot sweeps")
    );
}
