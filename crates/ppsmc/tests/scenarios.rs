//! `ppsmc run`: every shipped scenario runs; malformed scenarios exit 2 naming the key
//! and the line; expression plants equal the built-in ones; |g| below its tolerance
//! stops a run with its reason.

#[macro_use]
mod common;
use common::bin;

use ppsmc::scenario::Scenario;
use std::path::{Path, PathBuf};
use std::process::Output;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn run_file(path: &Path, out: &Path) -> Output {
    bin()
        .arg("run")
        .arg(path)
        .arg("--out")
        .arg(out)
        .output()
        .expect("the binary runs")
}

fn toml_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("scenario folder exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_shipped_scenario_runs_and_writes_its_files() {
    let mut files = toml_files(&repo().join("scenarios"));
    let examples = toml_files(&repo().join("scenarios/examples"));
    assert!(examples.len() >= 5, "the five example plants ship");
    files.extend(examples);
    for f in &files {
        let dir = tempfile::tempdir().expect("temp dir");
        let o = run_file(f, dir.path());
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}: {}",
            f.display(),
            String::from_utf8_lossy(&o.stderr)
        );
        let text = std::fs::read_to_string(dir.path().join("metrics.json")).expect("metrics.json");
        assert!(
            !text.contains("NaN") && !text.contains("Infinity"),
            "{}",
            f.display()
        );
        let json: serde_json::Value = serde_json::from_str(&text).expect("valid JSON");
        let ctrl = json["controllers"].as_object().expect("controllers");
        assert!(!ctrl.is_empty(), "{}", f.display());
        for (k, m) in ctrl {
            for name in ["J_u", "J_peak", "J_viol", "IAE", "ISE", "peak_u"] {
                let v = m[name].as_f64().unwrap_or(f64::NAN);
                assert!(
                    v.is_finite() && v >= 0.0,
                    "{} {k} {name} = {v}",
                    f.display()
                );
            }
            assert!(m["stop"]["reason"].is_string());
            assert!(
                dir.path()
                    .join(format!("trace_{}.csv", ppsmc::run_cmd::file_safe(k)))
                    .exists(),
                "{} trace of {k}",
                f.display()
            );
        }
        assert!(dir.path().join("figure.png").exists(), "{}", f.display());
        assert!(dir.path().join("figure.svg").exists(), "{}", f.display());
    }
}

#[test]
fn built_in_names_run_and_extra_initial_conditions_get_their_own_keys() {
    let dir = tempfile::tempdir().expect("temp dir");
    let o = bin()
        .args(["run", "paper-first-order", "--out"])
        .arg(dir.path())
        .output()
        .expect("runs");
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("metrics.json")).expect("metrics.json"),
    )
    .expect("JSON");
    assert_eq!(json["scenario"], "paper-first-order");
    // x0 = 3 is simulated; 4.0 and 4.5 are outside the envelope and only reported.
    assert!(json["controllers"]["ppf"].is_object());
    assert_eq!(json["infeasible_initial"].as_array().map(Vec::len), Some(2));

    let text = BASE.replace(
        "initial = [[2.0, -0.3]]",
        "initial = [[2.0, -0.3], [1.0, 0.5]]",
    );
    let f = dir.path().join("two.toml");
    std::fs::write(&f, text).expect("write");
    let out = dir.path().join("two");
    let o = run_file(&f, &out);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).expect("read"))
            .expect("JSON");
    assert!(json["controllers"]["ppf"].is_object());
    assert!(json["controllers"]["ppf@x0=1,0.5"].is_object());
    assert!(out.join("trace_ppf@x0=1,0.5.csv").exists());
}

/// A compact second-order scenario (1 s horizon) that the malformed cases edit.
const BASE: &str = concat!(paper_second_order!("base", "1.0"), paper_ppf_controller!());

/// An expression plant version of [`BASE`].
const EXPR: &str = r#"name = "expr"
initial = [[2.0, -0.3]]

[plant]
kind = "second_order"
f = "-2*zeta*wn*e2 - wn*wn*e1"
g = "1"

[plant.params]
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

[sim]
t_end = 1.0
dt = 0.001

[controllers.ppf]
law = "ppf_as_written"
c = 0.8
u_max = 6.097
sign = { kind = "smooth", delta = 0.01 }
gain = { k0 = 0.8, k1 = 1.6, gamma = 0.7, eps0 = 0.3, eps = 0.01, inner = { kind = "gaussian", lambda = 0.9 } }
"#;

/// (case, base text, text replaced, replacement, key the message must name).
const MALFORMED: &[(&str, &str, &str, &str, &str)] = &[
    (
        "unknown top-level key",
        BASE,
        "name = \"base\"",
        "name = \"base\"\ncolour = 1",
        "colour",
    ),
    (
        "unknown controller key",
        BASE,
        "c = 0.8",
        "c = 0.8\ncolour = 1",
        "controllers.ppf.colour",
    ),
    (
        "unknown plant key",
        BASE,
        "zeta = 0.15",
        "zeta = 0.15\nmass = 1.0",
        "plant.mass",
    ),
    (
        "typo in a gain key",
        BASE,
        "gamma = 0.7",
        "gama = 0.7",
        "controllers.ppf.gain.gama",
    ),
    (
        "typo in a law name",
        BASE,
        "\"ppf_as_written\"",
        "\"ppf_as_writen\"",
        "controllers.ppf.law",
    ),
    (
        "typo in a plant kind",
        BASE,
        "\"oscillator\"",
        "\"oscilator\"",
        "plant.kind",
    ),
    (
        "unknown sign kind",
        BASE,
        "\"smooth\"",
        "\"smoth\"",
        "controllers.ppf.sign.kind",
    ),
    ("dt = 0", BASE, "dt = 0.001", "dt = 0.0", "sim.dt"),
    ("dt < 0", BASE, "dt = 0.001", "dt = -0.001", "sim.dt"),
    ("dt > t_end", BASE, "dt = 0.001", "dt = 2.0", "sim.dt"),
    (
        "t_end infinite",
        BASE,
        "t_end = 1.0",
        "t_end = inf",
        "sim.t_end",
    ),
    (
        "NaN lambda",
        BASE,
        "lambda = 1.4",
        "lambda = nan",
        "ppf.lambda",
    ),
    (
        "NaN disturbance amplitude",
        BASE,
        "amplitude = 0.25",
        "amplitude = nan",
        "disturbance.amplitude",
    ),
    (
        "rho0 <= rho_inf",
        BASE,
        "rho_inf = 0.35",
        "rho_inf = 2.5",
        "ppf.rho0",
    ),
    (
        "x0 outside the envelope",
        BASE,
        "[[2.0, -0.3]]",
        "[[2.6, -0.3]]",
        "initial.0",
    ),
    (
        "x0 of the wrong dimension",
        BASE,
        "[[2.0, -0.3]]",
        "[[2.0]]",
        "initial.0",
    ),
    (
        "gamma = 1",
        BASE,
        "gamma = 0.7",
        "gamma = 1.0",
        "controllers.ppf.gain.gamma",
    ),
    (
        "eps > eps0",
        BASE,
        "eps = 0.01",
        "eps = 0.5",
        "controllers.ppf.gain.eps",
    ),
    (
        "u_max = 0",
        BASE,
        "u_max = 6.097",
        "u_max = 0.0",
        "controllers.ppf.u_max",
    ),
    ("c < 0", BASE, "c = 0.8", "c = -0.8", "controllers.ppf.c"),
    (
        "c missing for a second-order law",
        BASE,
        "c = 0.8\n",
        "",
        "controllers.ppf.c",
    ),
    ("wrong type", BASE, "wn = 2.0", "wn = \"two\"", "plant.wn"),
    (
        "wrong type in a controller",
        BASE,
        "k1 = 1.6",
        "k1 = \"big\"",
        "controllers.ppf.gain.k1",
    ),
    ("missing key", BASE, "rho0 = 2.5\n", "", "ppf.rho0"),
    (
        "missing law",
        BASE,
        "law = \"ppf_as_written\"\n",
        "",
        "controllers.ppf.law",
    ),
    (
        "first-order law on a second-order plant",
        BASE,
        "\"ppf_as_written\"",
        "\"first_order_ppf\"",
        "controllers.ppf.law",
    ),
    (
        "unknown variable in an expression",
        EXPR,
        "wn*wn*e1",
        "wn*wn*e3",
        "plant.f",
    ),
    (
        "expression that does not parse",
        EXPR,
        "wn*wn*e1",
        "wn*wn*/e1",
        "plant.f",
    ),
    (
        "NaN parameter",
        EXPR,
        "wn = 2.0",
        "wn = nan",
        "plant.params.wn",
    ),
    (
        "g = 0 at the initial state",
        EXPR,
        "g = \"1\"",
        "g = \"e1 - 2\"",
        "plant.g",
    ),
    (
        "g_min = 0",
        EXPR,
        "g = \"1\"",
        "g = \"1\"\ng_min = 0.0",
        "plant.g_min",
    ),
];

#[test]
fn malformed_scenarios_exit_2_naming_the_key_and_the_line() {
    assert!(MALFORMED.len() >= 15);
    let dir = tempfile::tempdir().expect("temp dir");
    for (i, (case, base, from, to, key)) in MALFORMED.iter().enumerate() {
        assert!(
            base.contains(from),
            "case `{case}`: `{from}` not in its base"
        );
        let text = base.replacen(from, to, 1);
        let f = dir.path().join(format!("bad{i}.toml"));
        std::fs::write(&f, &text).expect("write");
        let o = run_file(&f, &dir.path().join(format!("out{i}")));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "case `{case}`: {err}");
        assert!(
            err.contains(&format!("key `{key}`")),
            "case `{case}`: message should name `{key}`: {err}"
        );
        let name = format!("bad{i}.toml:");
        let after = err.split(&name).nth(1).unwrap_or("");
        assert!(
            after.starts_with(|c: char| c.is_ascii_digit()),
            "case `{case}`: message should give a line: {err}"
        );
        assert!(!err.contains("panicked"), "case `{case}`: {err}");
    }
}

#[test]
fn a_missing_file_exits_2_and_lists_the_built_in_names() {
    let o = bin()
        .args(["run", "/nonexistent/scenario.toml"])
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("paper-second-order"));
}

#[test]
fn an_expression_plant_equal_to_the_oscillator_gives_the_same_metrics() {
    let a = Scenario::from_text(BASE, "base").expect("valid");
    let b = Scenario::from_text(EXPR, "expr").expect("valid");
    let (da, db) = (&a.controllers[0], &b.controllers[0]);
    let x0 = a.initial[0];
    let ra = a.run(da, x0).expect("runs");
    let rb = b.run(db, x0).expect("runs");
    assert!(ra.stop.completed() && rb.stop.completed());
    assert_eq!(ra.trace.len(), rb.trace.len());
    let (ma, mb) = (&ra.metrics, &rb.metrics);
    for (name, x, y) in [
        ("J_u", ma.j_u, mb.j_u),
        ("J_peak", ma.j_peak, mb.j_peak),
        ("J_viol", ma.j_viol, mb.j_viol),
        ("IAE", ma.iae, mb.iae),
        ("ISE", ma.ise, mb.ise),
        ("peak_u", ma.peak_u, mb.peak_u),
    ] {
        assert!(
            (x - y).abs() <= 1e-12 * x.abs().max(1.0),
            "{name}: oscillator {x} vs expression {y}"
        );
    }
}

#[test]
fn a_first_order_expression_plant_equal_to_the_integrator_gives_the_same_metrics() {
    let fo = ppsmc::scenario::BUILTIN
        .iter()
        .find(|(n, _)| *n == "paper-first-order")
        .map(|(_, t)| *t)
        .expect("built in");
    let expr = fo.replace(
        "kind = \"integrator\"",
        "kind = \"first_order\"\nf = \"0*x\"\ng = \"1\"",
    );
    assert_ne!(fo, expr);
    let a = Scenario::from_text(fo, "a").expect("valid");
    let b = Scenario::from_text(&expr, "b").expect("valid");
    let x0 = a.initial[0];
    let ma = a.run(&a.controllers[0], x0).expect("runs").metrics;
    let mb = b.run(&b.controllers[0], x0).expect("runs").metrics;
    assert_eq!(ma.j_u, mb.j_u);
    assert_eq!(ma.iae, mb.iae);
    assert_eq!(ma.j_peak, mb.j_peak);
}

#[test]
fn input_gain_below_its_tolerance_stops_the_run_with_its_reason() {
    // g = 1 - t falls below g_min = 1e-3 just before t = 1.
    let text = r#"name = "fading-gain"
initial = [[1.0]]

[plant]
kind = "first_order"
f = "0"
g = "1 - t"
g_min = 1e-3

[disturbance]
kind = "none"

[ppf]
rho0 = 2.0
rho_inf = 0.1
lambda = 1.0

[sim]
t_end = 2.0
dt = 0.001

[controllers.ppf]
law = "first_order_ppf"
gain = { k0 = 1.0, k1 = 1.0, gamma = 0.7, eps0 = 0.6, eps = 0.2, inner = { kind = "mixed_power", a = 0.2, b = 0.5, alpha = 1.5 } }
"#;
    let dir = tempfile::tempdir().expect("temp dir");
    let f = dir.path().join("fade.toml");
    std::fs::write(&f, text).expect("write");
    let o = run_file(&f, &dir.path().join("out"));
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("out/metrics.json")).expect("read"),
    )
    .expect("JSON");
    let m = &json["controllers"]["ppf"];
    assert_eq!(m["stop"]["reason"], "input_gain_too_small");
    let t = m["stop"]["t"].as_f64().expect("t");
    assert!((0.99..=1.0).contains(&t), "stopped at t = {t}");
    assert!(
        m["stop_description"]
            .as_str()
            .is_some_and(|s| s.contains("g_min")),
        "{m}"
    );
    assert!(String::from_utf8_lossy(&o.stdout).contains("|g| too small"));
}
