//! `ppsmc check`'s bounds and reports: broken, not applicable and no-bound statuses,
//! what failing conditions say, and the JSON layout (split from check_tune.rs).

#[macro_use]
mod common;
use common::{barrier, bin, first_order, second_order};

use ppsmc::check::{self, BoundStatus};
use ppsmc::scenario::{self, Scenario};
use std::path::Path;

/// The paper's second-order plant and PPF with a constant disturbance d = d_max = 0.25,
/// which always opposes |s| decreasing from above, and a hard-sign barrier law with a
/// wide Gaussian tube (eps = 1.5): G_in(eps) = 0.41 is far below G_in(0) = 1.25, which
/// the Gaussian T_in bound uses. Every condition holds and every premise of the bounds
/// holds (hard sign, k0 > d_max, u_max = 1e6 never reached), yet the simulated settling
/// time exceeds T_in: a real broken bound.
const HARD_SIGN_WIDE_GAUSSIAN: &str = r#"
name = "hard-sign-wide-gaussian"
initial = [[2.0, -0.3]]
[plant]
kind = "oscillator"
wn = 2.0
zeta = 0.15
[disturbance]
kind = "constant"
value = 0.25
[ppf]
rho0 = 2.5
rho_inf = 0.35
lambda = 1.4
[sim]
t_end = 10.0
dt = 0.001
[controllers.b]
law = "ppf_barrier"
c = 3.0
u_max = 1e6
sign = { kind = "hard" }
gain = { k0 = 0.8, k1 = 1.6, gamma = 0.7, eps0 = 2.0, eps = 1.5, inner = { kind = "gaussian", lambda = 1.0 } }
"#;

fn check_file(text: &str, json: bool) -> (Option<i32>, String) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scenario.toml");
    std::fs::write(&path, text).unwrap();
    let mut cmd = bin();
    cmd.arg("check").arg(&path);
    if json {
        cmd.arg("--json");
    }
    let out = cmd.output().unwrap();
    (
        out.status.code(),
        String::from_utf8(out.stdout).expect("UTF-8 report"),
    )
}

#[test]
fn bound_with_unmet_premises_is_not_applicable_and_does_not_fail() {
    // The smoothed sign with the Gaussian corollary: every condition holds (u_max = 1e6
    // lets u_bound_within_limit hold), and the simulation exceeds the T_in bound, whose
    // premises include the hard sign. Before, this was BROKEN and check exited 1.
    let scn = second_order(&barrier(0.8, 1.6, 0.9, 1e6), 10.0);
    let rep = check::evaluate(&scn).unwrap();
    for c in &rep.conditions {
        assert!(c.holds, "{c:?}");
    }
    let t_in = rep.bound("T_in_gauss", None).unwrap();
    assert!(t_in.exceeded, "the simulation is past the bound: {t_in:?}");
    assert_eq!(t_in.status, BoundStatus::NotApplicable);
    assert!(!t_in.broken && !t_in.premises_met);
    assert_eq!(t_in.premises_not_met, vec!["hard sign".to_string()]);
    assert!(t_in.premises.contains("hard sign (no: smoothed sign"));
    // Every time bound shares the premise; none is broken.
    for b in rep.bounds.iter().filter(|b| b.unit == "s") {
        assert_eq!(b.status, BoundStatus::NotApplicable, "{b:?}");
    }
    assert_eq!(rep.broken().count(), 0);
    assert_eq!(rep.exit_code(), 0);

    // The same through the CLI, as text and as JSON.
    let text = format!(
        concat!(paper_second_order!("smooth-sign-gaussian", "10.0"), "{}\n"),
        barrier(0.8, 1.6, 0.9, 1e6)
    );
    let (code, out) = check_file(&text, false);
    assert_eq!(code, Some(0), "{out}");
    assert!(out.contains("n/a    T_in_gauss "), "{out}");
    assert!(out.contains("n/a (premises not met: hard sign)"), "{out}");
    assert!(!out.lines().any(|l| l.starts_with("  BROKEN")), "{out}");
    assert!(out.contains("0 broken"), "{out}");
    assert!(out.contains("Exit code 0"), "{out}");
    let (code, out) = check_file(&text, true);
    assert_eq!(code, Some(0));
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let b = json_bound(&v, "T_in_gauss");
    assert_eq!(b["status"], "not_applicable");
    assert_eq!(b["broken"], false);
    assert_eq!(b["exceeded"], true);
    assert_eq!(b["premises_met"], false);
    assert_eq!(b["premises_not_met"], serde_json::json!(["hard sign"]));
}

#[test]
fn shipped_cart_pole_with_a_large_u_max_exits_0() {
    // cart-pole.toml fails only u_bound_within_limit (U = 537 > 30) and had a "broken"
    // T_in_gauss for its smoothed-sign non-PPF law. With u_max = 1000 for the barrier law
    // (its run never saturates either way) every condition holds and check exits 0.
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/examples/cart-pole.toml");
    let text = std::fs::read_to_string(path).unwrap();
    let marker = "law = \"ppf_barrier\"\nc = 4.0\nu_max = 30.0";
    assert!(text.contains(marker), "cart-pole.toml changed");
    let text = text.replace(marker, "law = \"ppf_barrier\"\nc = 4.0\nu_max = 1000.0");
    let scn = Scenario::from_text(&text, "cart-pole").unwrap();
    let rep = check::evaluate(&scn).unwrap();
    for c in &rep.conditions {
        assert!(c.holds, "{c:?}");
    }
    let t_in = rep.bound("T_in_gauss", Some("non_ppf")).unwrap();
    assert!(
        t_in.exceeded && t_in.status == BoundStatus::NotApplicable,
        "{t_in:?}"
    );
    assert_eq!(rep.exit_code(), 0);
    let (code, out) = check_file(&text, false);
    assert_eq!(code, Some(0), "{out}");
}

#[test]
fn bound_with_met_premises_that_the_simulation_exceeds_is_broken() {
    let scn = Scenario::from_text(HARD_SIGN_WIDE_GAUSSIAN, "test").unwrap();
    let rep = check::evaluate(&scn).unwrap();
    for c in &rep.conditions {
        assert!(c.holds, "{c:?}");
    }
    let t_in = rep.bound("T_in_gauss", None).unwrap();
    assert!(
        t_in.premises_met && t_in.premises_not_met.is_empty(),
        "{t_in:?}"
    );
    assert!(t_in.exceeded && t_in.broken, "{t_in:?}");
    assert_eq!(t_in.status, BoundStatus::Broken);
    assert!(t_in.simulated.unwrap() > t_in.bound.unwrap());
    assert_eq!(rep.exit_code(), 1, "a broken bound alone gives exit 1");
    // The reaching bounds hold.
    for n in ["T_A", "T_B", "T_out"] {
        assert_eq!(rep.bound(n, None).unwrap().status, BoundStatus::Ok, "{n}");
    }
    let text = HARD_SIGN_WIDE_GAUSSIAN;
    let (code, out) = check_file(text, false);
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains("BROKEN T_in_gauss "), "{out}");
    assert!(out.contains("broken: T_in_gauss [b]"), "{out}");
    assert!(out.contains("0 fail;"), "{out}");
    let (code, out) = check_file(text, true);
    assert_eq!(code, Some(1));
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let b = json_bound(&v, "T_in_gauss");
    assert_eq!(b["status"], "broken");
    assert_eq!(b["broken"], true);
}

#[test]
fn bound_without_a_value_is_no_bound() {
    // First order, k0 = 5 < dbar_xi(xi0) = 8.5875: no certificate (P infinite), the run
    // does not saturate (no u_max), so J_peak has its premises but no value.
    let fo = first_order(
        r#"[controllers.f]
law = "first_order_ppf"
gain = { k0 = 5.0, k1 = 1.9, gamma = 0.7, eps0 = 0.6, eps = 0.2, inner = { kind = "mixed_power", a = 0.2, b = 0.5, alpha = 1.5 } }
"#,
        1.0,
    );
    let rep = check::evaluate(&fo).unwrap();
    let j = rep.bound("J_peak", None).unwrap();
    assert!(j.bound.is_none() && j.premises_met, "{j:?}");
    assert_eq!(j.status, BoundStatus::NoBound);
    assert!(!j.broken);
    // The time bounds need k0 > dbar_xi(xi0), which fails.
    let t = rep.bound("T_out", None).unwrap();
    assert_eq!(t.status, BoundStatus::NotApplicable);
    assert_eq!(t.premises_not_met, vec!["k0 > dbar_xi(xi0)".to_string()]);
    // The exit code comes from the failing conditions.
    assert_eq!(rep.exit_code(), 1);
    assert!(rep.failed().any(|c| c.name == "k0_outer"));
}

#[test]
fn failing_conditions_say_what_is_needed_and_what_was_found() {
    for name in ["paper-first-order", "paper-second-order"] {
        let scn = scenario::load(name).unwrap();
        let rep = check::evaluate(&scn).unwrap();
        let text = check::render(&rep);
        assert!(rep.failed().next().is_some(), "{name}");
        for c in rep.failed() {
            let sum = c.summary();
            let needs = format!(
                "needs {} {} {}, but ",
                c.lhs_name,
                c.relation.symbol(),
                c.rhs_name
            );
            assert!(sum.contains(&needs), "{sum}");
            let found = format!(
                "{} {} {}",
                check::num(c.lhs).replace("none", "unbounded"),
                c.relation.negated_symbol(),
                check::num(c.rhs).replace("none", "unbounded")
            );
            assert!(sum.contains(&found), "{sum} lacks {found}");
            // Never the required relation with the found values, as if it held.
            let claim = format!(
                "{} {} {}",
                check::num(c.lhs).replace("none", "unbounded"),
                c.relation.symbol(),
                check::num(c.rhs).replace("none", "unbounded")
            );
            assert!(!sum.contains(&claim), "{sum} claims {claim}");
            assert!(text.contains(&format!("  fails: {sum}")), "{name}: {sum}");
            // The list of conditions names both sides of what was found.
            assert!(
                c.statement(true).contains(&format!(
                    "but {} = {} {} {} = {}",
                    c.lhs_name,
                    check::num(c.lhs).replace("none", "unbounded"),
                    c.relation.negated_symbol(),
                    c.rhs_name,
                    check::num(c.rhs).replace("none", "unbounded")
                )),
                "{}",
                c.statement(true)
            );
        }
    }

    // Through the CLI: the paper's x0 = 4.5 lies outside rho0 = 4.
    let out = bin().args(["check", "paper-first-order"]).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains(
            "fails: initial_feasible x0 = 4.5: needs |e1(0)| < rho(0), but 4.5 >= 4 (short by 0.5)"
        ),
        "{text}"
    );
    assert!(
        text.contains(
            "fails: initial_feasible x0 = 4: needs |e1(0)| < rho(0), but 4 >= 4 (the two sides are equal, and the inequality is strict)"
        ),
        "{text}"
    );
    assert!(!text.contains("4.5 < 4"), "{text}");
    assert!(
        text.contains("FAIL initial_feasible [x0 = 4.5]: needs |e1(0)| < rho(0), but |e1(0)| = 4.5 >= rho(0) = 4 (short by 0.5)"),
        "{text}"
    );
    // A holding condition still reads as the relation with its values.
    assert!(
        text.contains("ok   initial_feasible [x0 = 3]: |e1(0)| = 3 < rho(0) = 4, margin 1"),
        "{text}"
    );
}

#[test]
fn json_bounds_carry_status_and_premises() {
    for name in ["paper-first-order", "paper-second-order"] {
        let out = bin().args(["check", name, "--json"]).output().unwrap();
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        for b in v["bounds"].as_array().unwrap() {
            let status = b["status"].as_str().unwrap();
            assert!(
                ["ok", "broken", "not_applicable", "no_bound"].contains(&status),
                "{b}"
            );
            assert_eq!(b["broken"].as_bool(), Some(status == "broken"), "{b}");
            let met = b["premises_met"].as_bool().unwrap();
            let not_met = b["premises_not_met"].as_array().unwrap();
            assert_eq!(met, not_met.is_empty(), "{b}");
            assert_eq!(met, status != "not_applicable", "{b}");
            assert!(b["exceeded"].is_boolean());
        }
    }
}

/// An inner-tube time whose residual target reaches eps is measured as 0 by
/// construction, so it is n/a rather than `ok`: the paper's first-order case (target
/// 0.2 = eps) and the certified design (target 0.0038 > eps 0.0036).
#[test]
fn inner_tube_times_with_a_target_at_eps_are_not_applicable() {
    for name in ["paper-first-order", "paper-second-order-certified"] {
        let rep = check::evaluate(&scenario::load(name).unwrap()).unwrap();
        let t_in: Vec<_> = rep
            .bounds
            .iter()
            .filter(|b| b.name.starts_with("T_in"))
            .collect();
        assert!(!t_in.is_empty(), "{name}");
        for b in t_in {
            assert_eq!(b.status, BoundStatus::NotApplicable, "{name} {}", b.name);
            assert!(
                b.premises_not_met
                    .iter()
                    .any(|p| p.contains("residual target below eps")),
                "{name} {}: {:?}",
                b.name,
                b.premises_not_met
            );
        }
    }
}

/// `check --json` carries the scenario's numbers that the text report's header prints.
#[test]
fn check_json_has_the_setup_of_the_header() {
    let out = bin()
        .args(["check", "paper-second-order", "--json"])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let s = &v["setup"];
    assert_eq!(s["controllers"], 2);
    assert_eq!(s["initial_conditions"], 1);
    assert_eq!(s["d_max"], 0.25);
    assert_eq!(s["rho0"], 2.5);
    assert_eq!(s["rho_inf"], 0.35);
    assert_eq!(s["lambda"], 1.4);
    assert!((s["sup_neg_rho_dot"].as_f64().unwrap() - 1.4 * (2.5 - 0.35)).abs() < 1e-12);
    assert_eq!(s["t_end"], 10.0);
    assert_eq!(s["dt"], 0.001);
}

/// The first bound named `name` in `check --json` output.
fn json_bound<'a>(v: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    v["bounds"]
        .as_array()
        .unwrap()
        .iter()
        .find(|b| b["name"] == name)
        .unwrap_or_else(|| panic!("no bound {name}"))
}
