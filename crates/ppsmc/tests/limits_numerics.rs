//! Resource limits (refused at once with the estimate and the flag that raises the
//! limit, exit 2) and honest numerics (range overflow and tau refused naming the key;
//! non-finite metrics written as tokens and counted apart in summary.json).

mod common;

use common::bin;
use std::path::Path;
use std::process::Output;
use std::time::{Duration, Instant};

const BASE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../scenarios/paper-second-order.toml"
);

fn base() -> String {
    std::fs::read_to_string(BASE).expect("base scenario")
}

/// Runs `ppsmc ARGS` in `dir`, returning the output and the wall time.
fn ppsmc(dir: &Path, args: &[&str]) -> (Output, Duration) {
    let t0 = Instant::now();
    let o = bin().current_dir(dir).args(args).output().expect("runs");
    (o, t0.elapsed())
}

/// Exit 2, stderr containing every one of `says`, no output folder, within 10 s (a
/// debug build; the runs refused would take hours or exhaust the machine).
fn refused(dir: &Path, args: &[&str], says: &[&str]) {
    let (o, t) = ppsmc(dir, args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    for s in says {
        assert!(err.contains(s), "{args:?}: `{s}` not in: {err}");
    }
    assert!(!dir.join("out").exists(), "{args:?} wrote its folder");
    assert!(t < Duration::from_secs(10), "{args:?} took {t:?}");
}

#[test]
fn runs_that_would_exhaust_memory_or_disk_are_refused_with_the_estimate() {
    let d = tempfile::tempdir().expect("temp dir");
    let w = d.path();
    for (name, runs) in [("e9", "1000000000"), ("e12", "1000000000000")] {
        let f = format!("{name}.toml");
        std::fs::write(
            w.join(&f),
            format!("base = \"paper-second-order\"\ncontroller = \"ppf\"\n[monte_carlo]\nruns = {runs}\n"),
        )
        .expect("write");
        // The records stream through chunk files (no per-run memory): the disk refuses,
        // 1e9 rows of about 360 B in runs.csv and as many in the saved chunks.
        refused(
            w,
            &["sweep", &f, "--out", "out"],
            &["estimated peak disk use", "rows of runs.csv", "--max-disk"],
        );
    }
    // Ten initial conditions over t_end = 2000 s: 40 M trace rows.
    let ics = (0..10)
        .map(|k| format!("[{}, 0.0]", 2.0 - 0.1 * f64::from(k)))
        .collect::<Vec<_>>()
        .join(", ");
    let ten = base()
        .replace("initial = [[2.0, -0.3]]", &format!("initial = [{ics}]"))
        .replace("t_end = 10.0", "t_end = 2000.0");
    std::fs::write(w.join("ten.toml"), ten).expect("write");
    refused(
        w,
        &["run", "ten.toml", "--out", "out"],
        &[
            "40000020 trace rows",
            "10 initial conditions x 2 controllers",
            "--max-memory 7GiB",
        ],
    );
    // 40 summed random disturbances with tau = 1e-9 s.
    let b = base();
    let i = b.find("[disturbance]").expect("section");
    let j = i + b[i..].find("\n[ppf]").expect("next section");
    let parts: String = (0..40)
        .map(|k| {
            format!(
                "[[disturbance.parts]]\nkind = \"random\"\nbound = 0.005\ntau = 1e-9\nseed = {k}\n"
            )
        })
        .collect();
    let forty = format!(
        "{}[disturbance]\nkind = \"sum\"\n{parts}{}",
        &b[..i],
        &b[j..]
    );
    std::fs::write(w.join("forty.toml"), forty).expect("write");
    refused(
        w,
        &["run", "forty.toml", "--out", "out"],
        &["knots of 40 random disturbance part(s)", "--max-memory"],
    );
    // A bad size is a usage error.
    let (o, _) = ppsmc(w, &["run", "ten.toml", "--max-memory", "lots"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn an_overflowing_range_and_a_too_short_default_tau_are_refused_naming_the_key() {
    let d = tempfile::tempdir().expect("temp dir");
    let w = d.path();
    std::fs::write(
        w.join("e2.toml"),
        "base = \"paper-second-order\"\ncontroller = \"ppf\"\n[monte_carlo]\nruns = 2\n\
         initial = { e2 = [-1e308, 1e308] }\n",
    )
    .expect("write");
    refused(
        w,
        &["sweep", "e2.toml", "--out", "out"],
        &["monte_carlo.initial.e2", "overflows"],
    );
    std::fs::write(
        w.join("grid.toml"),
        "base = \"paper-second-order\"\ncontroller = \"ppf\"\n[grid]\n\
         \"initial.0.1\" = { linspace = [-1e308, 1e308, 3] }\n",
    )
    .expect("write");
    refused(
        w,
        &["sweep", "grid.toml", "--out", "out"],
        &[
            "`grid.\"initial.0.1\"`",
            "linspace [-1e308, 1e308, 3]",
            "overflow",
        ],
    );
    // The default tau (0.05 s) is below 1e-6 t_end when t_end = 1e5 s.
    std::fs::write(
        w.join("long.toml"),
        base()
            .replace("t_end = 10.0", "t_end = 100000.0")
            .replace("dt = 0.001", "dt = 1.0"),
    )
    .expect("write");
    std::fs::write(
        w.join("tau.toml"),
        "base = \"long.toml\"\ncontroller = \"ppf\"\n[monte_carlo]\nruns = 2\n\
         disturbance = { kind = \"random\" }\n",
    )
    .expect("write");
    refused(
        w,
        &["sweep", "tau.toml", "--out", "out"],
        &["monte_carlo.disturbance.tau", "the default tau is 0.05 s"],
    );
    // A scenario's random disturbance with more than 2^34 knots.
    std::fs::write(
        w.join("knots.toml"),
        base().replace(
            "[disturbance]\nkind = \"sine\"\namplitude = 0.25\nomega = 10.0",
            "[disturbance]\nkind = \"random\"\nbound = 0.25\ntau = 1e-12",
        ),
    )
    .expect("write");
    refused(
        w,
        &["run", "knots.toml", "--out", "out"],
        &["disturbance.tau", "17179869184 (2^34) knots"],
    );
}

#[test]
fn a_run_that_overflows_is_written_with_tokens_and_left_out_of_the_statistics() {
    // u_max = 1e200 and a huge k0: u^2 overflows to inf in J_u while the state stays
    // finite for a while, or the run stops non_finite: either way no empty cell, no
    // zero in the statistics.
    let d = tempfile::tempdir().expect("temp dir");
    let w = d.path();
    let scn = base()
        .replace("u_max = 6.097", "u_max = 1e300")
        .replace("k0 = 0.8,", "k0 = 1e200,");
    std::fs::write(w.join("hot.toml"), scn).expect("write");
    std::fs::write(
        w.join("s.toml"),
        "base = \"hot.toml\"\ncontroller = \"ppf\"\n[grid]\n\"controllers.ppf.c\" = [0.8, 3.5]\n",
    )
    .expect("write");
    let (o, _) = ppsmc(w, &["sweep", "s.toml", "--out", "out", "--quiet"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let csv = std::fs::read_to_string(w.join("out/runs.csv")).expect("runs.csv");
    let head: Vec<&str> = csv.lines().next().expect("header").split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).expect("column");
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(w.join("out/summary.json")).expect("summary"),
    )
    .expect("json");
    let mut horizon_inf = 0;
    for row in csv.lines().skip(1) {
        let c: Vec<&str> = row.split(',').collect();
        let (ju, stop) = (c[col("J_u")], c[col("stop")]);
        assert!(!ju.is_empty() && !c[col("J_peak")].is_empty(), "{row}");
        assert!(
            ju == "inf" || ju.parse::<f64>().is_ok_and(f64::is_finite),
            "{ju}"
        );
        horizon_inf += usize::from(ju == "inf" && stop == "horizon");
    }
    let overall = &summary["overall"];
    let completed = overall["completed"].as_u64().expect("completed");
    let not_listed = overall
        .get("not_completed")
        .map_or(0, |v| v.as_array().map_or(0, Vec::len));
    assert_eq!(completed as usize + not_listed, 2, "{overall}");
    let ju = &overall["metrics"]["J_u"];
    assert_eq!(
        ju.get("non_finite")
            .map_or(0, |n| n["inf"].as_u64().unwrap_or(0)) as usize,
        horizon_inf,
        "{ju}"
    );
    assert_eq!(horizon_inf, 2, "{csv}");
    assert_eq!(summary["worst_case"]["J_u"]["value"], "inf");
    assert_eq!(ju["max"], serde_json::Value::Null, "no finite J_u: {ju}");
}
