//! `ppsmc run` refuses what it cannot do honestly: a horizon that is not a whole number
//! of steps, more steps than it can keep as traces, files that would overwrite each
//! other, and a scenario with nothing to simulate; an empty name does not write into
//! results/ itself.

#[macro_use]
mod common;

use common::bin;
use std::path::Path;

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Runs `ppsmc run FILE --out DIR/out`; returns (exit code, stderr).
fn run(dir: &Path, text: &str) -> (i32, String) {
    let f = write(dir, "s.toml", text);
    let out = bin()
        .args([
            "run",
            f.to_str().unwrap(),
            "--out",
            dir.join("out").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn horizon_must_be_a_whole_number_of_steps() {
    let dir = tempfile::tempdir().unwrap();
    let text = concat!(
        paper_second_order!("half", "0.5006"),
        paper_ppf_controller!()
    );
    let (code, err) = run(dir.path(), text);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("key `sim.dt`"), "{err}");
    assert!(err.contains("not a whole number of steps"), "{err}");
    assert!(err.contains("would end at 0.501 instead"), "{err}");
    assert!(!dir.path().join("out").exists(), "nothing is written");
}

#[test]
fn run_keeps_at_most_two_million_steps() {
    let dir = tempfile::tempdir().unwrap();
    let text = concat!(
        paper_second_order!("long", "2000.001"),
        paper_ppf_controller!()
    );
    let (code, err) = run(dir.path(), text);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("2000001 steps"), "{err}");
    assert!(err.contains("at most 2000000 steps"), "{err}");
    assert!(err.contains("ppsmc sweep"), "{err}");
}

#[test]
fn duplicate_initial_conditions_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let text = concat!(paper_second_order!("dup", "0.1"), paper_ppf_controller!()).replace(
        "initial = [[2.0, -0.3]]",
        "initial = [[1.0, 0.0], [2.0, -0.3], [1.0, 0.0]]",
    );
    let (code, err) = run(dir.path(), &text);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("initial conditions 0 and 2 are the same"),
        "{err}"
    );
}

#[test]
fn controller_keys_that_share_a_trace_file_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let one = paper_ppf_controller!();
    let text = format!(
        "{}{}{}",
        paper_second_order!("keys", "0.1"),
        one.replace("[controllers.ppf]", "[controllers.\"a b\"]"),
        one.replace("[controllers.ppf]", "[controllers.a_b]"),
    );
    let (code, err) = run(dir.path(), &text);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("would both write trace_a_b.csv"), "{err}");
}

#[test]
fn nothing_inside_the_envelope_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        "allow_infeasible_initial = true\n{}",
        concat!(
            paper_second_order!("outside", "0.1"),
            paper_ppf_controller!()
        )
        .replace("initial = [[2.0, -0.3]]", "initial = [[3.0, 0.0]]")
    );
    let (code, err) = run(dir.path(), &text);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("no initial condition is inside the envelope"),
        "{err}"
    );
}

#[test]
fn empty_name_writes_into_its_own_folder() {
    let dir = tempfile::tempdir().unwrap();
    let text = concat!(paper_second_order!("", "0.05"), paper_ppf_controller!());
    let f = write(dir.path(), "s.toml", text);
    let out = bin()
        .current_dir(dir.path())
        .args(["run", f.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(dir.path().join("results/scenario/metrics.json").exists());
    assert!(!dir.path().join("results/metrics.json").exists());
}

/// A shipped scenario file's text, by its path under `scenarios/`.
fn shipped(path: &str) -> String {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/");
    std::fs::read_to_string(format!("{root}{path}")).unwrap()
}

/// `text` with its line that starts with `prefix` replaced by `line`.
fn with_line(text: &str, prefix: &str, line: &str) -> String {
    let old = text.lines().find(|l| l.starts_with(prefix)).unwrap();
    text.replace(old, line)
}

/// A pendulum expression plant (scenarios/examples) with one more `[plant.params]` entry.
fn pendulum_with_param(name: &str) -> String {
    shipped("examples/pendulum.toml")
        .replace("grav = 9.81", &format!("grav = 9.81\n{name} = 1.0"))
        .replace("t_end = 10.0", "t_end = 0.05")
}

#[test]
fn parameter_names_that_shadow_variables_or_functions_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["e1", "t", "sin", "exp", "\"2x\""] {
        let (code, err) = run(dir.path(), &pendulum_with_param(name));
        assert_eq!(code, 2, "{name}: {err}");
        assert!(err.contains("cannot name a parameter"), "{name}: {err}");
    }
    let (code, err) = run(dir.path(), &pendulum_with_param("gain_2"));
    assert_eq!(code, 0, "{err}");
}

#[test]
fn a_non_finite_input_gain_is_named_as_such() {
    let dir = tempfile::tempdir().unwrap();
    let text = with_line(&pendulum_with_param("gain_2"), "g = ", "g = \"sqrt(-1)\"");
    let (code, err) = run(dir.path(), &text);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("g is not finite (NaN)"), "{err}");
}

#[test]
fn c_on_the_first_order_law_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let text = shipped("paper-first-order.toml");
    let at = text.find("law = \"first_order_ppf\"").unwrap();
    let text = format!("{}c = 1.0\n{}", &text[..at], &text[at..]);
    let (code, err) = run(dir.path(), &text);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("c (the surface slope) is not used by first_order_ppf"),
        "{err}"
    );
}

#[test]
fn bad_values_are_shown_with_what_they_are_compared_with() {
    let dir = tempfile::tempdir().unwrap();
    let text = concat!(paper_second_order!("v", "0.1"), paper_ppf_controller!())
        .replace("rho_inf = 0.35", "rho_inf = 3.0");
    let (code, err) = run(dir.path(), &text);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("rho0 must be > rho_inf (got 2.5, rho_inf = 3)"),
        "{err}"
    );
}

#[test]
fn an_out_path_that_is_a_file_is_a_usage_error() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "afile", "x");
    for args in [
        vec!["run", "paper-second-order", "--out"],
        vec!["reproduce", "--out"],
    ] {
        let mut a = args.clone();
        a.push(file.to_str().unwrap());
        let out = bin().args(&a).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("exists and is not a folder"), "{err}");
    }
}

#[test]
fn an_unknown_function_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let text = with_line(
        &pendulum_with_param("gain_2"),
        "f = ",
        "f = \"foo(e1) + e2\"",
    );
    let (code, err) = run(dir.path(), &text);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("unknown function `foo`"), "{err}");
}

#[test]
fn a_folder_of_other_files_is_not_replaced_and_a_result_folder_keeps_no_stale_trace() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("trace_old.csv"), "t\n0\n").unwrap();
    let text = concat!(paper_second_order!("st", "0.05"), paper_ppf_controller!());
    let f = write(dir.path(), "s.toml", text);
    let run = || {
        bin()
            .args(["run", f.to_str().unwrap(), "--out", out.to_str().unwrap()])
            .output()
            .unwrap()
    };
    // No manifest.json: not a ppsmc result folder, so it is not replaced (exit 2).
    let r = run();
    assert_eq!(r.status.code(), Some(2));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("no ppsmc manifest.json"), "{err}");
    assert!(out.join("trace_old.csv").exists(), "it is not removed");
    // A result folder is replaced whole: a file planted in it does not survive.
    std::fs::remove_dir_all(&out).unwrap();
    assert!(run().status.success());
    std::fs::write(out.join("trace_old.csv"), "t\n0\n").unwrap();
    assert!(run().status.success());
    assert!(!out.join("trace_old.csv").exists());
    assert!(out.join("trace_ppf.csv").exists());
}

#[test]
fn a_negative_u_max_is_parsed_and_refused_by_name() {
    let o = common::bin()
        .args([
            "tune",
            "paper-second-order",
            "--u-max",
            "-1",
            "--budget",
            "quick",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--u-max must be a finite number > 0, got -1"),
        "{err}"
    );
}

#[cfg(unix)]
#[test]
fn devices_are_refused_at_once_as_scenario_and_sweep_files() {
    for cmd in ["run", "check", "sweep"] {
        let o = common::bin().args([cmd, "/dev/zero"]).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{cmd}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("is not a regular file"), "{cmd}: {err}");
    }
}
