//! `ppsmc bench --json --quick`: the layout the issue asks for (scalar cases with
//! `lanes: 1`, lane cases with 4 and 8), every case present once,
//! and figures that are consistent with each other (runs per second is the inverse of
//! seconds per run, and ns per step is seconds per run over the 10^4 steps).

mod common;

use common::bin;
use serde_json::Value;

#[test]
fn bench_json_has_every_case_with_consistent_figures() {
    let out = bin().args(["bench", "--json", "--quick"]).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).expect("bench --json prints JSON");
    let cases = v["cases"].as_array().expect("cases array");
    let mut seen = Vec::new();
    for c in cases {
        let obj = c.as_object().unwrap();
        let mut keys: Vec<&str> = obj.keys().map(String::as_str).collect();
        keys.sort_unstable();
        assert_eq!(
            keys,
            [
                "isa",
                "lanes",
                "law",
                "name",
                "ns_per_step",
                "runs_per_s",
                "threads"
            ]
        );
        let name = c["name"].as_str().unwrap().to_string();
        let law = c["law"].as_str().unwrap().to_string();
        let threads = c["threads"].as_u64().unwrap();
        let lanes = c["lanes"].as_u64().unwrap();
        let isa = c["isa"].as_str().unwrap();
        assert_eq!(
            lanes == 1,
            isa.starts_with("scalar"),
            "{name} {law}: lanes {lanes} on {isa}"
        );
        let ns = c["ns_per_step"].as_f64().unwrap();
        let rps = c["runs_per_s"].as_f64().unwrap();
        assert!(ns.is_finite() && ns > 0.0, "{name} {law}: ns_per_step {ns}");
        // runs/s = 1 / (seconds per run) and ns/step = seconds per run / 10^4 steps.
        let seconds_per_run = 1.0 / rps;
        assert!(
            (seconds_per_run * 1e9 / 1e4 - ns).abs() <= 1e-9 * ns,
            "{name} {law}: {ns} ns/step against {rps} runs/s"
        );
        seen.push((name, law, threads, lanes));
    }
    let threads_all = cases
        .iter()
        .filter_map(|c| c["threads"].as_u64())
        .max()
        .unwrap();
    for integrator in ["euler", "rk4"] {
        for law in ["non_ppf", "ppf_as_written", "ppf_barrier"] {
            for threads in [1, threads_all] {
                for lanes in [1, 4, 8] {
                    let want = (
                        format!("paper_second_order/{integrator}"),
                        law.to_string(),
                        threads,
                        lanes,
                    );
                    assert!(seen.contains(&want), "missing {want:?} in {seen:?}");
                }
            }
        }
    }
    assert_eq!(seen.len(), 36);
}

#[test]
fn bench_table_names_the_scenario() {
    let out = bin().args(["bench", "--quick"]).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("paper second-order scenario"), "{text}");
    assert!(text.contains("medians of 5 repeats"), "{text}");
    assert_eq!(
        text.lines()
            .filter(|l| l.starts_with("paper_second_order/"))
            .count(),
        36
    );
}
