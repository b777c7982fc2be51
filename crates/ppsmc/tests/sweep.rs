//! `ppsmc sweep` and `ppsmc merge`: byte-identical results for any thread count and
//! sharding, merge equal to the unsharded sweep, draws inside their ranges, metrics equal
//! to `ppsmc run`'s, and invalid sweeps exit 2 naming the key.

#[macro_use]
mod common;
use common::bin;

use std::path::{Path, PathBuf};
use std::process::Output;

/// A short-horizon copy of the paper's second-order scenario (fast in debug builds).
const BASE: &str = concat!(paper_second_order!("short", "0.5"), paper_ppf_controller!());

const SWEEP: &str = r#"name = "t"
base = "base.toml"
controller = "ppf"
traces = [3]

[grid]
"controllers.ppf.c" = [0.8, 3.0]
"ppf.lambda" = { linspace = [1.0, 2.0, 3] }

[monte_carlo]
runs = 5
seed = 11
disturbance = { kind = "sine", omega = [5.0, 20.0] }
initial = { e1 = { envelope = 0.9 }, e2 = [-0.5, 0.5] }
"#;

struct Setup {
    dir: tempfile::TempDir,
    sweep: PathBuf,
}

fn setup(sweep: &str) -> Setup {
    let dir = tempfile::tempdir().expect("temp dir");
    std::fs::write(dir.path().join("base.toml"), BASE).expect("write");
    let p = dir.path().join("sweep.toml");
    std::fs::write(&p, sweep).expect("write");
    Setup { dir, sweep: p }
}

fn sweep(s: &Setup, out: &str, extra: &[&str]) -> PathBuf {
    let out = s.dir.path().join(out);
    let o = bin()
        .arg("sweep")
        .arg(&s.sweep)
        .arg("--out")
        .arg(&out)
        .args(extra)
        .output()
        .expect("runs");
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // No progress bar on a pipe.
    assert!(
        o.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn fail(args: &[&std::ffi::OsStr]) -> Output {
    let o = bin().args(args).output().expect("runs");
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

#[test]
fn runs_csv_is_byte_identical_for_any_threads_and_shards_and_merge_equals_the_single_run() {
    let s = setup(SWEEP);
    let one = sweep(&s, "one", &["--threads", "1"]);
    let two = sweep(&s, "two", &["--threads", "2"]);
    let csv = read(&one.join("runs.csv"));
    assert_eq!(csv, read(&two.join("runs.csv")));
    assert_eq!(
        read(&one.join("summary.json")),
        read(&two.join("summary.json"))
    );
    let text = String::from_utf8_lossy(&csv);
    assert_eq!(text.lines().count(), 1 + 2 * 3 * 5, "header + 30 runs");
    assert!(!text.contains("NaN") && !text.contains("inf"));
    assert!(one.join("summary.png").exists() && one.join("summary.svg").exists());
    assert!(one.join("trace_3.csv").exists());

    let mut shards = Vec::new();
    for k in 0..4 {
        shards.push(sweep(
            &s,
            &format!("shard{k}"),
            &["--shard", &format!("{k}/4"), "--threads", "1"],
        ));
    }
    // A shard holds only its own runs, in order.
    let s1 = String::from_utf8_lossy(&read(&shards[1].join("runs.csv"))).to_string();
    let idx: Vec<u64> = s1
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .next()
                .and_then(|v| v.parse().ok())
                .expect("index")
        })
        .collect();
    assert_eq!(idx, (0..30).filter(|i| i % 4 == 1).collect::<Vec<_>>());

    let merged = s.dir.path().join("merged");
    // Shards given in any order.
    let o = bin()
        .arg("merge")
        .args([&shards[2], &shards[0], &shards[3], &shards[1]])
        .arg("--out")
        .arg(&merged)
        .output()
        .expect("runs");
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    for f in ["runs.csv", "summary.json", "sweep.json", "trace_3.csv"] {
        assert_eq!(
            read(&merged.join(f)),
            read(&one.join(f)),
            "{f} differs after merge"
        );
    }
    assert!(merged.join("summary.png").exists());

    // Missing or repeated shards are refused.
    fail(&[
        "merge".as_ref(),
        shards[0].as_os_str(),
        shards[1].as_os_str(),
        shards[2].as_os_str(),
        "--out".as_ref(),
        s.dir.path().join("bad").as_os_str(),
    ]);
    fail(&[
        "merge".as_ref(),
        shards[0].as_os_str(),
        shards[0].as_os_str(),
        shards[1].as_os_str(),
        shards[2].as_os_str(),
        "--out".as_ref(),
        s.dir.path().join("bad").as_os_str(),
    ]);
    // A shard of another sweep is refused.
    let other = setup(&SWEEP.replace("seed = 11", "seed = 12"));
    let o0 = sweep(&other, "o0", &["--shard", "0/4"]);
    fail(&[
        "merge".as_ref(),
        o0.as_os_str(),
        shards[1].as_os_str(),
        shards[2].as_os_str(),
        shards[3].as_os_str(),
        "--out".as_ref(),
        s.dir.path().join("bad").as_os_str(),
    ]);
}

fn col(header: &str, name: &str) -> usize {
    header
        .split(',')
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

#[test]
fn monte_carlo_draws_stay_in_their_ranges_and_grid_points_share_draws() {
    let s = setup(SWEEP);
    let out = sweep(&s, "mc", &[]);
    let text = String::from_utf8_lossy(&read(&out.join("runs.csv"))).to_string();
    let mut lines = text.lines();
    let h = lines.next().expect("header");
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let f = |r: &Vec<&str>, c: &str| -> f64 { r[col(h, c)].parse().expect("number") };
    for r in &rows {
        assert!((0.0..=0.25).contains(&f(r, "d_amplitude")));
        assert!((5.0..=20.0).contains(&f(r, "d_omega")));
        assert!((0.0..=std::f64::consts::TAU).contains(&f(r, "d_phase")));
        assert!(f(r, "e1_0").abs() <= 0.9 * 2.5);
        assert!(f(r, "e2_0").abs() <= 0.5);
    }
    // Draw r is the same at every grid point (common random numbers).
    for r in &rows {
        let same = &rows[col_val(r, h, "mc_run")];
        assert_eq!(r[col(h, "seed")], same[col(h, "seed")]);
        assert_eq!(r[col(h, "d_phase")], same[col(h, "d_phase")]);
    }
    let summary: serde_json::Value =
        serde_json::from_str(&String::from_utf8_lossy(&read(&out.join("summary.json"))))
            .expect("JSON");
    assert_eq!(summary["overall"]["runs"], 30);
    assert_eq!(
        summary["axes"]["controllers.ppf.c"]
            .as_array()
            .map(Vec::len),
        Some(2)
    );
    assert_eq!(
        summary["axes"]["ppf.lambda"].as_array().map(Vec::len),
        Some(3)
    );
    assert_eq!(summary["grid"].as_array().map(Vec::len), Some(6));
    assert!(summary["worst_case"]["J_viol"]["index"].is_u64());
}

fn col_val(r: &[&str], h: &str, name: &str) -> usize {
    r[col(h, name)].parse().expect("index")
}

#[test]
fn a_one_point_sweep_gives_the_metrics_of_ppsmc_run() {
    let s = setup(
        "base = \"base.toml\"\ncontroller = \"ppf\"\n[grid]\n\"controllers.ppf.c\" = [0.8]\n",
    );
    let out = sweep(&s, "one", &[]);
    let run_out = s.dir.path().join("run");
    let o = bin()
        .arg("run")
        .arg(s.dir.path().join("base.toml"))
        .arg("--out")
        .arg(&run_out)
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(0));
    let m: serde_json::Value = serde_json::from_str(&String::from_utf8_lossy(&read(
        &run_out.join("metrics.json"),
    )))
    .expect("JSON");
    let text = String::from_utf8_lossy(&read(&out.join("runs.csv"))).to_string();
    let mut lines = text.lines();
    let h = lines.next().expect("header");
    let r: Vec<&str> = lines.next().expect("row").split(',').collect();
    for name in ["J_u", "J_peak", "J_viol", "IAE", "ISE", "peak_u"] {
        let a: f64 = r[col(h, name)].parse().expect("number");
        assert_eq!(Some(a), m["controllers"]["ppf"][name].as_f64(), "{name}");
    }
    assert_eq!(r[col(h, "seed")], "", "no Monte Carlo, no seed");
}

#[test]
fn invalid_sweeps_exit_2_naming_the_key() {
    let cases: &[(&str, &str, &str)] = &[
        ("unknown key", "controler = \"ppf\"\n", "controler"),
        (
            "no such controller",
            "controller = \"nope\"\n",
            "controller",
        ),
        (
            "grid key not in the base",
            "[grid]\n\"ppf.lambdaa\" = [1.0]\n",
            "ppf.lambdaa",
        ),
        (
            "grid key not a number",
            "[grid]\n\"controllers.ppf.law\" = [1.0]\n",
            "grid.\"controllers.ppf.law\"",
        ),
        (
            "grid value breaking a rule",
            "[grid]\n\"controllers.ppf.gain.gamma\" = [0.5, 1.0]\n",
            "controllers.ppf.gain.gamma",
        ),
        (
            "bad linspace",
            "[grid]\n\"ppf.lambda\" = { linspace = [1.0, 2.0] }\n",
            "grid.\"ppf.lambda\"",
        ),
        ("zero runs", "[monte_carlo]\nruns = 0\n", "monte_carlo.runs"),
        (
            "initial outside the envelope",
            "[monte_carlo]\nruns = 2\ninitial = { e1 = [-3.0, 1.0] }\n",
            "monte_carlo.initial.e1",
        ),
        (
            "negative amplitude",
            "[monte_carlo]\nruns = 2\ndisturbance = { kind = \"sine\", amplitude = [-1.0, 0.2] }\n",
            "monte_carlo.disturbance.amplitude",
        ),
        (
            "trace of a run that does not exist",
            "traces = [99]\n",
            "traces",
        ),
    ];
    for (case, extra, key) in cases {
        let text = if extra.starts_with("contro") {
            format!("base = \"base.toml\"\n{extra}")
        } else {
            format!("base = \"base.toml\"\ncontroller = \"ppf\"\n{extra}")
        };
        let s = setup(&text);
        let o = bin()
            .arg("sweep")
            .arg(&s.sweep)
            .arg("--out")
            .arg(s.dir.path().join("out"))
            .output()
            .expect("runs");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "case `{case}`: {err}");
        assert!(
            err.contains(key),
            "case `{case}`: should name `{key}`: {err}"
        );
    }
    // Bad --shard is a usage error (exit 2 from the argument parser).
    let s = setup(SWEEP);
    let o = bin()
        .arg("sweep")
        .arg(&s.sweep)
        .args(["--shard", "4/4"])
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(2));
}
