//! One recorder protocol: runs that leave the envelope give the same metrics in `run`,
//! `check --json` and `sweep` (first- and second-order laws). Before the engines shared
//! one accumulator, `check` dropped the exit sample: on the first-order case below it
//! reported J_viol = 0 and IAE = 0.30403-like values where `run` had J_viol > 0.

#[macro_use]
mod common;
use common::{bin, succeeded};

use serde_json::Value;
use std::path::Path;

/// Integrator plant, constant d = 3 against |u| <= 0.5: x leaves the envelope.
const FIRST_ORDER: &str = r#"name = "fo-exit"
initial = [[0.5]]
[plant]
kind = "integrator"
[disturbance]
kind = "constant"
value = 3.0
[ppf]
rho0 = 2.5
rho_inf = 0.35
lambda = 1.4
[controllers.ppf]
law = "first_order_ppf"
gain = { k0 = 1.0, k1 = 1.0, gamma = 0.7, eps0 = 0.3, eps = 0.05, inner = { kind = "gaussian", lambda = 0.9 } }
u_max = 0.5
"#;

/// The paper's oscillator with the barrier law (which needs xi, so it stops at the
/// exit) started near the boundary and held to |u| <= 1.
const SECOND_ORDER: &str = r#"name = "so-exit"
initial = [[2.3, 1.0]]
[plant]
kind = "oscillator"
wn = 2.0
zeta = 0.15
[disturbance]
kind = "sine"
amplitude = 0.25
omega = 10.0
[ppf]
rho0 = 2.5
rho_inf = 0.35
lambda = 1.4
[controllers.ppf]
law = "ppf_barrier"
c = 3.0
gain = { k0 = 1.2, k1 = 5.0, gamma = 0.7, eps0 = 0.3, eps = 0.03, inner = { kind = "gaussian", lambda = 1.3 } }
u_max = 1.0
"#;

const SWEEP: &str = r#"name = "one"
base = "base.toml"
controller = "ppf"
[grid]
"ppf.lambda" = [1.4]  # the base's own value: one run of the base
"#;

fn json(bytes: &[u8]) -> Value {
    serde_json::from_slice(bytes).expect("JSON")
}

fn num(v: &Value, key: &str) -> f64 {
    v.get(key)
        .and_then(Value::as_f64)
        .unwrap_or_else(|| panic!("{key} missing in {v}"))
}

/// runs.csv's first row as header -> cell.
fn first_row(path: &Path) -> std::collections::HashMap<String, String> {
    let text = std::fs::read_to_string(path).expect("runs.csv");
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().expect("header").split(',').collect();
    let row: Vec<&str> = lines.next().expect("row").split(',').collect();
    head.iter()
        .zip(row)
        .map(|(h, c)| (h.to_string(), c.to_string()))
        .collect()
}

fn same_metrics(scenario: &str) {
    let dir = tempfile::tempdir().expect("temp dir");
    let base = dir.path().join("base.toml");
    std::fs::write(&base, scenario).expect("write");
    std::fs::write(dir.path().join("sweep.toml"), SWEEP).expect("write");

    let out = dir.path().join("run");
    let o = bin()
        .arg("run")
        .arg(&base)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    succeeded(&o);
    let file = json(&std::fs::read(out.join("metrics.json")).unwrap());
    let run = &file["controllers"]["ppf"];
    assert_eq!(run["stop"]["reason"], "envelope_left", "{run}");
    assert!(num(run, "J_viol") > 0.0, "the exit sample counts: {run}");
    assert!(num(run, "J_peak") > 1.0, "{run}");
    // The stop is a first-class metric: exited, when, and for how long outside.
    assert_eq!(run["exited"], true, "{run}");
    let t_stop = num(&run["stop"], "t");
    assert_eq!(num(run, "left_envelope_at"), t_stop, "{run}");
    assert_eq!(num(run, "duration"), t_stop, "{run}");
    assert!(num(run, "time_outside") > 0.0, "{run}");
    let words = run["stop_description"].as_str().unwrap_or_default();
    assert!(
        words.contains(&format!("metrics cover 0..{t_stop} s only")),
        "{words}"
    );

    let o = bin()
        .arg("check")
        .arg(&base)
        .arg("--json")
        .output()
        .unwrap();
    let check = json(&o.stdout);
    let chk = &check["runs"][0];
    for key in ["J_u", "J_peak", "J_viol", "IAE", "peak_u"] {
        assert_eq!(num(chk, key), num(run, key), "check vs run: {key}");
    }

    let sw = dir.path().join("sweep");
    let o = bin()
        .arg("sweep")
        .arg(dir.path().join("sweep.toml"))
        .arg("--out")
        .arg(&sw)
        .arg("--quiet")
        .output()
        .unwrap();
    succeeded(&o);
    let row = first_row(&sw.join("runs.csv"));
    assert_eq!(row["stop"], "envelope_left");
    assert_eq!(row["exited"], "1");
    for key in [
        "J_u",
        "J_peak",
        "J_viol",
        "IAE",
        "ISE",
        "peak_u",
        "left_envelope_at",
        "time_outside",
        "overshoot",
        "peak_time",
        "steady_state_error",
    ] {
        let cell: f64 = row[key].parse().expect("number");
        assert_eq!(cell, num(run, key), "sweep vs run: {key}");
    }
    // Outside rho_inf at the stop: never settled into the final envelope.
    assert_eq!(run["settling_time_rho_inf"], Value::Null, "{run}");
    assert_eq!(row["settling_time_rho_inf"], "");
}

#[test]
fn first_order_exit_gives_the_same_metrics_in_run_check_and_sweep() {
    same_metrics(FIRST_ORDER);
}

#[test]
fn second_order_exit_gives_the_same_metrics_in_run_check_and_sweep() {
    same_metrics(SECOND_ORDER);
}
