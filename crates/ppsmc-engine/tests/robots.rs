//! Robot scenarios: every shipped barrier design keeps every joint inside its envelope
//! (from the shipped initial conditions, under the shipped disturbances); the
//! mismatch scenario differs from its exact-model twin; bad files are refused with the
//! key (and line) named.

use ppsmc_engine::robot::{RobotScenario, is_robot_text, run_robot};
use std::path::{Path, PathBuf};

fn robots_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/robots")
}

fn shipped() -> Vec<(String, String)> {
    let mut v: Vec<(String, String)> = std::fs::read_dir(robots_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| {
            let name = p.file_stem().unwrap().to_str().unwrap().to_string();
            (name, std::fs::read_to_string(&p).unwrap())
        })
        .collect();
    v.sort();
    v
}

#[test]
fn every_shipped_barrier_design_keeps_every_joint_inside_its_envelope() {
    let files = shipped();
    let names: Vec<&str> = files.iter().map(|(n, _)| n.as_str()).collect();
    for want in [
        "two-link-regulation",
        "two-link-tracking",
        "two-link-payload",
        "quadrotor-attitude",
    ] {
        assert!(names.contains(&want), "{want} missing from {names:?}");
    }
    let mut barrier_runs = 0;
    for (name, text) in &files {
        assert!(is_robot_text(text), "{name}");
        let scn = RobotScenario::from_text(text, name).unwrap();
        let out = run_robot(&scn);
        for (key, r) in &out.metrics.runs {
            for (j, m) in &r.joints {
                assert!(
                    m.j_peak.is_finite() && m.j_u.is_finite() && m.iae.is_finite(),
                    "{name} {key} {j}: {m:?}"
                );
            }
            if r.law != "ppf_barrier" {
                continue;
            }
            barrier_runs += 1;
            assert!(
                r.stop.stop.completed(),
                "{name} {key}: {}",
                r.stop_description
            );
            assert!(r.all_inside, "{name} {key}");
            for (j, m) in &r.joints {
                assert!(
                    m.j_peak < 1.0 && m.j_viol == 0.0 && !m.exited,
                    "{name} {key} joint {j}: J_peak = {}",
                    m.j_peak
                );
            }
            // With the exact model (no [model]) the shipped gains exceed the effective
            // disturbance each joint saw (measured along the run).
            if !text.contains("\n[model]") {
                for (j, e) in &r.effective {
                    assert!(e.holds_along_run, "{name} {key} joint {j}: {e:?}");
                    // The arm's exact bound on M^-1 d covers what the run measured
                    // (no torque saturation in these runs), and the design meets it.
                    if let Some(b) = e.bound {
                        assert_eq!(r.joints[j].saturated_fraction, 0.0, "{name} {key} {j}");
                        assert!(e.delta_peak <= b * (1.0 + 1e-9), "{name} {key} {j}: {e:?}");
                        assert!(
                            e.delta_peak >= 0.5 * b,
                            "{name} {key} {j}: the bound is tight: {e:?}"
                        );
                        assert_eq!(e.holds_for_bound, Some(true), "{name} {key} {j}: {e:?}");
                    }
                }
            }
            let worst = r.joints.values().map(|m| m.j_peak).fold(0.0, f64::max);
            assert_eq!(r.worst.j_peak, worst, "{name} {key}: worst joint");
        }
    }
    assert!(barrier_runs >= 5, "{barrier_runs} barrier runs");
}

#[test]
fn the_payload_enters_the_loop_and_the_baseline_leaves_the_envelope() {
    let text = std::fs::read_to_string(robots_dir().join("two-link-payload.toml")).unwrap();
    let with = run_robot(&RobotScenario::from_text(&text, "payload").unwrap());
    // The same file with the model equal to the plant (no [model]: default = plant).
    let start = text.find("\n[model]\n").unwrap();
    let end = start + text[start..].find("\n[sim]\n").unwrap();
    let exact_text = format!("{}{}", &text[..start], &text[end..]);
    let exact = run_robot(&RobotScenario::from_text(&exact_text, "exact").unwrap());
    let peak = |o: &ppsmc_engine::robot::RobotOutput, k: &str| o.metrics.runs[k].worst.j_peak;
    assert!(
        (peak(&with, "barrier") - peak(&exact, "barrier")).abs() > 1e-3,
        "the nominal model changes the run"
    );
    // Without the barrier the mismatch drives joint 2 out of its envelope.
    let base = &with.metrics.runs["baseline"];
    assert!(
        !base.all_inside && base.worst.j_peak > 1.0,
        "{:?}",
        base.worst
    );
    assert_eq!(base.worst_joint, "q2");
}

fn regulation() -> String {
    std::fs::read_to_string(robots_dir().join("two-link-regulation.toml")).unwrap()
}

/// The error of `text` (must be one) as (key, line, message).
fn error_of(text: &str) -> (Option<String>, Option<usize>, String) {
    let e = RobotScenario::from_text(text, "bad.toml")
        .err()
        .expect("an error");
    (e.key, e.line, e.message)
}

#[test]
fn scenario_errors_name_the_key_and_the_line() {
    let base = regulation();
    let cases: Vec<(String, &str, &str)> = vec![
        (base.replace("m2 = 1.0", "m2 = -1.0"), "robot.m2", "> 0"),
        (
            base.replace("lc1 = 0.5", "lc1 = 1.5"),
            "robot.lc1",
            "length",
        ),
        (
            base.replace("rho_inf = 0.02", "rho_inf = 0.0"),
            "ppf.rho_inf",
            "rho_inf",
        ),
        (
            base.replace(
                "u_max = [80.0, 40.0]\nsign",
                "u_max = [80.0, 40.0, 1.0]\nsign",
            ),
            "controllers.barrier.u_max",
            "one value per joint (2), got 3",
        ),
        (
            base.replace("c = 3.0", "c = -3.0"),
            "controllers.barrier.c",
            "c",
        ),
        (
            base.replace("law = \"ppf_barrier\"", "law = \"first_order_ppf\""),
            "controllers.barrier.law",
            "second order",
        ),
        (
            base.replace("q = [0.0, 0.0]", "q = [0.0, 0.0, 1.0]"),
            "initial.0.q",
            "one value per joint",
        ),
        (
            base.replace("q = [0.0, 0.0]", "q = [2.5, 0.0]"),
            "initial.0.q",
            "rho0",
        ),
        (base.replace("dt = 0.001", "dt = 0.0"), "sim.dt", "> 0"),
        (
            base.replace(
                "kind = \"step\"\nt0 = 0.0\nafter = -0.5",
                "kind = \"point_to_point\"\nt0 = 1.0\nt1 = 0.5\nto = -0.5",
            ),
            "reference.1.t1",
            "t1 must be > t0",
        ),
        (
            base.replace("[sim]", "[model]\nkind = \"quadrotor_attitude\"\n\n[sim]"),
            "model.kind",
            "two_link_arm",
        ),
        (
            base.replace("gravity = 9.81", "gravity = 9.81\nmass3 = 1.0"),
            "robot",
            "mass3",
        ),
        (
            base.replace("omega = 6.0", "omega = 6.0\nphse = 1.0"),
            "disturbance.0.phse",
            "unknown field",
        ),
        (
            base.replace("u_max = [80.0, 40.0]\nsign", "u_max = [80.0, -40.0]\nsign"),
            "controllers.barrier.u_max",
            "got -40 (joint 2)",
        ),
        (
            base.replace("c = 3.0", "c = \"x\""),
            "controllers.barrier.c",
            "invalid type",
        ),
        (
            base.replace("[controllers.barrier]", "[controllers.barrier]\ntypo = 1"),
            "controllers.barrier.typo",
            "unknown field",
        ),
    ];
    for (text, key, words) in cases {
        let (k, line, msg) = error_of(&text);
        let k = k.unwrap_or_default();
        assert!(k.starts_with(key), "key {k:?}, wanted {key:?} ({msg})");
        assert!(msg.contains(words), "{key}: {msg:?} lacks {words:?}");
        assert!(line.is_some(), "{key}: no line ({msg})");
    }
}

#[test]
fn per_joint_keys_broadcast_a_single_value() {
    let base = regulation();
    let broadcast = run_robot(&RobotScenario::from_text(&base, "b").unwrap());
    let arrays = base.replace("c = 3.0", "c = [3.0, 3.0]");
    let each = run_robot(&RobotScenario::from_text(&arrays, "e").unwrap());
    for (k, r) in &broadcast.metrics.runs {
        let other = &each.metrics.runs[k];
        assert_eq!(r.joints, other.joints, "{k}");
    }
    // Another value on joint 2 only changes joint 2 (and, through the coupled arm, joint 1).
    let changed = base.replace("c = 3.0", "c = [3.0, 5.0]");
    let ch = run_robot(&RobotScenario::from_text(&changed, "c").unwrap());
    assert_ne!(
        ch.metrics.runs["barrier"].joints["q2"],
        broadcast.metrics.runs["barrier"].joints["q2"]
    );
}

#[test]
fn a_scalar_scenario_is_not_a_robot_scenario() {
    let text = ppsmc_engine::scenario::builtin("paper-second-order").unwrap();
    assert!(!is_robot_text(text));
    assert!(!is_robot_text("not toml ["));
}
