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
    succeeded(&o);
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

/// Asserts that a command exited 0, showing its stderr otherwise.
fn succeeded(o: &Output) {
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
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
    // The cells (the header names a column `settling_time_rho_inf`).
    let cells = text.split_once('\n').map_or("", |(_, rows)| rows);
    assert!(!cells.contains("NaN") && !cells.contains("inf"));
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
    succeeded(&o);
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

// ---------------------------------------------------------------------------------------
// Defects found by a black-box review
// ---------------------------------------------------------------------------------------

/// A first-order base (the paper's, short) whose first initial condition is 1.0 and
/// whose second, -0.5, must never be used by a sweep.
const FO_BASE: &str = r#"name = "fobase"
allow_infeasible_initial = true
initial = [[1.0], [-0.5]]

[plant]
kind = "integrator"

[disturbance]
kind = "sine"
amplitude = 0.25
omega = 10.0

[ppf]
rho0 = 4.0
rho_inf = 0.05
lambda = 4.0

[sim]
t_end = 0.05
dt = 0.001

[controllers.ppf]
law = "first_order_ppf"
gain = { k0 = { guideline = 1.001 }, k1 = 1.9, gamma = 0.7, eps0 = 0.6, eps = 0.2, inner = { kind = "mixed_power", a = 0.2, b = 0.5, alpha = 1.5 } }
"#;

fn setup_fo(sweep: &str) -> Setup {
    let dir = tempfile::tempdir().expect("temp dir");
    std::fs::write(dir.path().join("fobase.toml"), FO_BASE).expect("write");
    let p = dir.path().join("fo.toml");
    std::fs::write(&p, sweep).expect("write");
    Setup { dir, sweep: p }
}

fn run_sweep(s: &Setup, out: &str, extra: &[&str]) -> (Output, PathBuf) {
    let out = s.dir.path().join(out);
    let o = bin()
        .arg("sweep")
        .arg(&s.sweep)
        .arg("--out")
        .arg(&out)
        .args(extra)
        .output()
        .expect("runs");
    (o, out)
}

fn rows(p: &Path) -> (String, Vec<Vec<String>>) {
    let text = String::from_utf8_lossy(&read(p)).to_string();
    let mut lines = text.lines();
    let h = lines.next().expect("header").to_string();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (h, rows)
}

#[test]
fn a_sweep_starts_from_the_first_initial_condition_and_reports_an_infeasible_one() {
    let s = setup_fo(
        "base = \"fobase.toml\"\ncontroller = \"ppf\"\n[grid]\n\"initial.0.0\" = [1.0, 5.0]\n",
    );
    let (o, out) = run_sweep(&s, "fo5", &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(
        err.contains("1 of 2 runs start outside the envelope"),
        "{err}"
    );
    let (h, r) = rows(&out.join("runs.csv"));
    assert_eq!(r.len(), 2);
    let c = |name: &str| col(&h, name);
    // Grid point 0: e1(0) = 1.0, simulated.
    assert_eq!(r[0][c("e1_0")], "1.0");
    assert_eq!(r[0][c("stop")], "horizon");
    assert!(r[0][c("J_u")].parse::<f64>().is_ok());
    // Grid point 1: e1(0) = 5.0 is outside rho0 = 4: not run, never -0.5.
    assert_eq!(r[1][c("initial.0.0")], "5.0");
    assert_eq!(
        r[1][c("e1_0")],
        "5.0",
        "the grid's initial condition, not -0.5"
    );
    assert_eq!(r[1][c("stop")], "infeasible_initial");
    for m in [
        "J_u",
        "J_peak",
        "J_viol",
        "IAE",
        "ISE",
        "peak_u",
        "chattering",
        "saturated_fraction",
        "violation_intervals",
        "stop_t",
    ] {
        assert_eq!(r[1][c(m)], "", "{m} of a run that was not simulated");
    }
    let text = String::from_utf8_lossy(&read(&out.join("summary.json"))).to_string();
    assert!(!text.contains("NaN") && !text.contains("nan"), "{text}");
    let sm: serde_json::Value = serde_json::from_str(&text).expect("JSON");
    assert_eq!(sm["overall"]["runs"], 2);
    assert_eq!(sm["overall"]["completed"], 1);
    assert_eq!(sm["overall"]["stops"]["infeasible_initial"], 1);
    assert_eq!(
        sm["grid"][1]["metrics"]["J_u"]["median"],
        serde_json::Value::Null
    );
    // The sweep's summary is built from the records as simulated; `merge` builds it
    // from the rows parsed back: the same bytes, the run not simulated included.
    let merged = s.dir.path().join("fo5-merged");
    let o = bin()
        .arg("merge")
        .arg(&out)
        .arg("--out")
        .arg(&merged)
        .output()
        .expect("runs");
    succeeded(&o);
    for f in ["runs.csv", "summary.json"] {
        assert_eq!(read(&merged.join(f)), read(&out.join(f)), "{f} after merge");
    }

    // The second initial condition is never used: a grid on it is refused.
    let s = setup_fo(
        "base = \"fobase.toml\"\ncontroller = \"ppf\"\n[grid]\n\"initial.1.0\" = [0.5, -0.5]\n",
    );
    let (o, _) = run_sweep(&s, "fo1", &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("initial.1.0"), "{err}");
    assert!(err.contains("only initial.0 is used"), "{err}");
    assert!(err.contains("fo.toml"), "{err}");

    // Monte Carlo perturbs the first initial condition (e1 drawn inside the envelope).
    let s = setup_fo(
        "base = \"fobase.toml\"\ncontroller = \"ppf\"\n[grid]\n\"initial.0.0\" = [5.0]\n\
         [monte_carlo]\nruns = 2\ninitial = { x = [-0.25, 0.25] }\n",
    );
    let (o, out) = run_sweep(&s, "fomc", &[]);
    succeeded(&o);
    let (h, r) = rows(&out.join("runs.csv"));
    for row in &r {
        assert!(row[col(&h, "e1_0")].parse::<f64>().expect("e1_0").abs() <= 0.25);
        assert_eq!(row[col(&h, "stop")], "horizon");
    }
}

/// Two shards of a tiny second-order sweep (4 runs).
fn two_shards() -> (Setup, PathBuf, PathBuf) {
    let s = setup(
        "base = \"base.toml\"\ncontroller = \"ppf\"\n[grid]\n\"controllers.ppf.c\" = [0.8, 3.0]\n\
         [monte_carlo]\nruns = 2\nseed = 3\ndisturbance = { kind = \"sine\", omega = [5.0, 20.0] }\n",
    );
    std::fs::write(
        s.dir.path().join("base.toml"),
        concat!(paper_second_order!("tiny", "0.05"), paper_ppf_controller!()),
    )
    .expect("write");
    let a = sweep(&s, "sh0", &["--shard", "0/2"]);
    let b = sweep(&s, "sh1", &["--shard", "1/2"]);
    (s, a, b)
}

fn merge(dirs: &[&Path], out: &Path) -> Output {
    bin()
        .arg("merge")
        .args(dirs)
        .arg("--out")
        .arg(out)
        .output()
        .expect("runs")
}

#[test]
fn merge_refuses_a_non_finite_number_naming_the_file_the_run_and_the_column() {
    let (s, a, b) = two_shards();
    let csv = b.join("runs.csv");
    let (h, r) = rows(&csv);
    let ju = col(&h, "J_u");
    let text = String::from_utf8_lossy(&read(&csv)).to_string();
    let mut out_lines: Vec<String> = vec![h.clone()];
    for (k, row) in r.iter().enumerate() {
        let mut row = row.clone();
        if k == 0 {
            row[ju] = "nan".into();
        }
        out_lines.push(row.join(","));
    }
    assert!(text.lines().count() == out_lines.len());
    std::fs::write(&csv, out_lines.join("\n") + "\n").expect("write");
    let merged = s.dir.path().join("m");
    let o = merge(&[a.as_path(), b.as_path()], &merged);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(&csv.display().to_string()), "{err}");
    assert!(err.contains("run 1:"), "{err}");
    assert!(err.contains("J_u"), "{err}");
    assert!(err.contains("nan only for stop non_finite"), "{err}");
    assert!(!merged.join("runs.csv").exists());
}

#[test]
fn merge_refuses_an_out_folder_that_is_one_of_the_shards() {
    let (s, a, b) = two_shards();
    let before = read(&a.join("runs.csv"));
    // The same folder written another way (trailing `/.`) is still refused.
    let o = merge(&[a.as_path(), b.as_path()], &a.join("."));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("is the input shard folder"), "{err}");
    assert_eq!(read(&a.join("runs.csv")), before, "shard 0 untouched");
    let o = merge(&[a.as_path(), b.as_path()], &b);
    assert_eq!(o.status.code(), Some(2));
    // A fresh folder is fine.
    let o = merge(&[a.as_path(), b.as_path()], &s.dir.path().join("fresh"));
    succeeded(&o);
}

#[test]
fn merge_of_a_runs_csv_cut_off_mid_row_names_the_input_file() {
    let (s, a, b) = two_shards();
    let csv = b.join("runs.csv");
    let text = String::from_utf8_lossy(&read(&csv)).to_string();
    // Cut the last row after its J_viol cell.
    let last_start = text.trim_end().rfind('\n').expect("two lines") + 1;
    let last = &text[last_start..];
    let h = text.lines().next().expect("header");
    let keep = col(h, "J_viol") + 1;
    let cut: Vec<&str> = last.trim_end().split(',').take(keep).collect();
    std::fs::write(&csv, format!("{}{}", &text[..last_start], cut.join(","))).expect("write");
    let o = merge(&[a.as_path(), b.as_path()], &s.dir.path().join("m2"));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&format!("{}: run 3: missing column IAE", csv.display())),
        "{err}"
    );
}

#[test]
fn a_scenario_file_given_to_sweep_gets_a_hint() {
    let s = setup(SWEEP);
    let o = bin()
        .arg("sweep")
        .arg(s.dir.path().join("base.toml"))
        .arg("--out")
        .arg(s.dir.path().join("out"))
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("looks like a scenario file"), "{err}");
    assert!(err.contains("`ppsmc run` runs scenarios"), "{err}");
    // A sweep file with a typo gets no such hint.
    let s = setup("base = \"base.toml\"\ncontroler = \"ppf\"\n");
    let o = bin().arg("sweep").arg(&s.sweep).output().expect("runs");
    assert_eq!(o.status.code(), Some(2));
    assert!(!String::from_utf8_lossy(&o.stderr).contains("scenario file"));
}

#[test]
fn a_grid_key_typo_is_blamed_on_the_sweep_file_and_the_grid_key() {
    let s = setup(
        "base = \"base.toml\"\ncontroller = \"ppf\"\n[grid]\n\"controllers.ppf.cc\" = [1.0]\n",
    );
    let o = bin()
        .arg("sweep")
        .arg(&s.sweep)
        .arg("--out")
        .arg(s.dir.path().join("out"))
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    let want = format!("{}:4: key `grid.\"controllers.ppf.cc\"`", s.sweep.display());
    assert!(err.contains(&want), "should start with {want}: {err}");
    assert!(err.contains("has no key `controllers.ppf.cc`"), "{err}");
    assert!(!err.contains("at grid point 0"), "{err}");
}

#[test]
fn a_sweep_of_one_run_says_so_and_logspace_axes_are_round() {
    let s = setup("base = \"base.toml\"\ncontroller = \"ppf\"\n[grid]\n");
    std::fs::write(
        s.dir.path().join("base.toml"),
        concat!(paper_second_order!("tiny", "0.05"), paper_ppf_controller!()),
    )
    .expect("write");
    let (o, out) = run_sweep(&s, "one", &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(
        err.starts_with("note:") && err.contains("one run") && err.lines().count() == 1,
        "{err}"
    );
    assert_eq!(rows(&out.join("runs.csv")).1.len(), 1);

    std::fs::write(
        &s.sweep,
        "base = \"base.toml\"\ncontroller = \"ppf\"\n[grid]\n\"controllers.ppf.c\" = { logspace = [0.1, 10, 5] }\n",
    )
    .expect("write");
    let out = sweep(&s, "log", &[]);
    let (h, r) = rows(&out.join("runs.csv"));
    let vals: Vec<&str> = r
        .iter()
        .map(|row| row[col(&h, "controllers.ppf.c")].as_str())
        .collect();
    assert_eq!(vals[0], "0.1");
    assert_eq!(vals[2], "1.0", "{vals:?}");
    assert_eq!(vals[4], "10.0");
    let m = String::from_utf8_lossy(&read(&out.join("sweep.json"))).to_string();
    assert!(!m.contains("1.0000000000000004"), "{m}");
}
