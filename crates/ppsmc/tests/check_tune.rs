//! `ppsmc check` and `ppsmc tune`: each condition where it holds and where it fails, the
//! residual radius against a closed form, the reaching time against T_out on random
//! feasible first-order designs, and a tuned design on the paper's second-order plant.

#[macro_use]
mod common;
use common::bin;

use ppsmc::check::{self, BoundStatus, CheckReport, Condition, Design};
use ppsmc::scenario::{self, Scenario};
use ppsmc::tune::{self, Budget, Objective, TuneOptions};
use ppsmc_core::prelude::*;
use proptest::prelude::*;
use std::path::Path;

/// The paper's second-order plant, PPF and disturbance with the given controllers.
fn second_order(controllers: &str, t_end: f64) -> Scenario {
    let text = format!(
        concat!(
            paper_second_order!("test-second-order", "{t_end}"),
            "{controllers}\n"
        ),
        t_end = t_end,
        controllers = controllers
    );
    Scenario::from_text(&text, "test").unwrap_or_else(|e| panic!("{e}"))
}

/// The paper's first-order plant and PPF from x0 = 3 with the given controllers.
fn first_order(controllers: &str, t_end: f64) -> Scenario {
    let text = format!(
        r#"
name = "test-first-order"
initial = [[3.0]]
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
t_end = {t_end}
dt = 0.001
{controllers}
"#
    );
    Scenario::from_text(&text, "test").unwrap_or_else(|e| panic!("{e}"))
}

fn cond<'a>(rep: &'a CheckReport, name: &str) -> &'a Condition {
    rep.condition(name, None)
        .unwrap_or_else(|| panic!("no condition {name} in {:#?}", rep.conditions))
}

fn barrier(k0: f64, k1: f64, lambda: f64, u_max: f64) -> String {
    format!(
        r#"[controllers.b]
law = "ppf_barrier"
c = 3.0
u_max = {u_max}
sign = {{ kind = "smooth", delta = 0.01 }}
gain = {{ k0 = {k0}, k1 = {k1}, gamma = 0.7, eps0 = 0.3, eps = 0.01, inner = {{ kind = "gaussian", lambda = {lambda} }} }}
"#
    )
}

#[test]
fn paper_first_order_reports_items_1_2_5() {
    let scn = scenario::load("paper-first-order").unwrap();
    let rep = check::evaluate(&scn).unwrap();
    assert_eq!(rep.exit_code(), 1);
    let feas: Vec<&Condition> = rep
        .conditions
        .iter()
        .filter(|c| c.name == "initial_feasible")
        .collect();
    assert_eq!(feas.len(), 3);
    assert!(feas[0].holds);
    assert!(
        !feas[1].holds && !feas[2].holds,
        "x0 = 4, 4.5 are infeasible"
    );
    let k0 = cond(&rep, "k0_outer");
    assert!(k0.holds);
    assert!((k0.rhs.unwrap() - 8.5875).abs() < 5e-4, "{k0:?}");
    assert!(k0.detail.contains("0.8134"));
    let inner = cond(&rep, "inner_tube");
    assert!(!inner.holds);
    assert!((inner.lhs.unwrap() - 0.1095).abs() < 5e-5);
    assert!((inner.rhs.unwrap() - 4.612).abs() < 5e-4);
    let res = cond(&rep, "residual_in_tube");
    assert!(!res.holds && res.lhs.unwrap() > 0.2);
    let tin = cond(&rep, "t_in_within_horizon");
    assert!(!tin.holds);
    assert!((tin.lhs.unwrap() - 20.67).abs() < 5e-3);
    // The first-order envelope is certified by k0_outer alone.
    assert!(cond(&rep, "envelope_certificate").holds);
    let t_out = rep.bound("T_out", None).unwrap();
    assert!(!t_out.broken && t_out.simulated.unwrap() <= t_out.bound.unwrap());
}

#[test]
fn paper_second_order_reports_item_3() {
    let scn = scenario::load("paper-second-order").unwrap();
    let rep = check::evaluate(&scn).unwrap();
    let si = cond(&rep, "surface_invariance");
    assert!(!si.holds);
    assert_eq!(si.lhs, Some(0.8));
    assert!((si.rhs.unwrap() - 3.01).abs() < 1e-12);
    assert!(
        !rep.condition("envelope_certificate", Some("ppf"))
            .unwrap()
            .holds
    );
    let run = rep.runs.iter().find(|r| r.controller == "ppf").unwrap();
    assert!(run.j_viol > 0.0, "the as-written law leaves the envelope");
    assert!(rep.condition("k0_outer", Some("ppf")).unwrap().holds);
    assert!(rep.condition("inner_tube", Some("ppf")).unwrap().holds);
    assert!(
        rep.condition("residual_in_tube", Some("ppf"))
            .unwrap()
            .holds
    );
}

#[test]
fn as_written_conditions_hold_with_a_large_c() {
    // c = 20: c - sup(-rho') = 16.99 > S = |s(0)| = |-0.3 + 0.8 c| = 15.7.
    let scn = second_order(
        r#"[controllers.p]
law = "ppf_as_written"
c = 20.0
gain = { k0 = 0.8, k1 = 1.6, gamma = 0.7, eps0 = 0.3, eps = 0.01, inner = { kind = "gaussian", lambda = 0.9 } }
"#,
        2.0,
    );
    let rep = check::evaluate(&scn).unwrap();
    assert!(cond(&rep, "surface_invariance").holds);
    let env = cond(&rep, "envelope_certificate");
    assert!(env.holds, "{env:?}");
    let run = &rep.runs[0];
    assert_eq!(run.j_viol, 0.0);
    assert!(run.j_peak <= env.lhs.unwrap() + 1e-9);
}

#[test]
fn outer_conditions_hold_and_fail() {
    let ok = check::evaluate(&second_order(&barrier(0.8, 1.6, 0.9, 6.097), 1.0)).unwrap();
    assert!(cond(&ok, "k0_outer").holds);
    assert!(cond(&ok, "outer_boundary_layer").holds);
    // k0 = 0.3 > d_max, but with sigma(eps) = 1/2 the outer law cannot hold d_max at eps.
    let bl = check::evaluate(&second_order(&barrier(0.3, 1.6, 0.9, 6.097), 1.0)).unwrap();
    assert!(cond(&bl, "k0_outer").holds);
    let c = cond(&bl, "outer_boundary_layer");
    assert!(!c.holds && c.margin.unwrap() < 0.0);
    let k0 = check::evaluate(&second_order(&barrier(0.2, 1.6, 0.9, 6.097), 1.0)).unwrap();
    let c = cond(&k0, "k0_outer");
    assert!(!c.holds);
    assert!((c.margin.unwrap() + 0.05).abs() < 1e-12);
    // First order: k0 below dbar_xi(xi0) = 8.5875.
    let fo = first_order(
        r#"[controllers.f]
law = "first_order_ppf"
gain = { k0 = 5.0, k1 = 1.9, gamma = 0.7, eps0 = 0.6, eps = 0.2, inner = { kind = "mixed_power", a = 0.2, b = 0.5, alpha = 1.5 } }
"#,
        1.0,
    );
    let rep = check::evaluate(&fo).unwrap();
    assert!(!cond(&rep, "k0_outer").holds);
    assert!(!cond(&rep, "envelope_certificate").holds);
}

#[test]
fn inner_conditions_hold_and_fail() {
    let ok = check::evaluate(&second_order(&barrier(0.8, 1.6, 0.9, 6.097), 1.0)).unwrap();
    for n in ["inner_tube", "residual_in_tube", "t_in_within_horizon"] {
        assert!(cond(&ok, n).holds, "{n}");
    }
    // Lambda = 0.3: G_in(eps) sigma(eps) = 0.188 < d_max.
    let weak = check::evaluate(&second_order(&barrier(0.8, 1.6, 0.3, 6.097), 1.0)).unwrap();
    assert!(!cond(&weak, "inner_tube").holds);
    let r = cond(&weak, "residual_in_tube");
    assert!(!r.holds && r.lhs.is_none());
    // Lambda sqrt(pi/2) <= d_max: the Gaussian corollary gives no T_in.
    let none = check::evaluate(&second_order(&barrier(0.8, 1.6, 0.15, 6.097), 1.0)).unwrap();
    assert!(!cond(&none, "t_in_within_horizon").holds);
    // First order with a strong mixed-power inner law: everything holds.
    let fo = first_order(
        r#"[controllers.f]
law = "first_order_ppf"
gain = { k0 = { guideline = 1.2 }, k1 = 1.9, gamma = 0.7, eps0 = 0.6, eps = 0.2, inner = { kind = "mixed_power", a = 30.0, b = 30.0, alpha = 1.5 } }
"#,
        2.0,
    );
    let rep = check::evaluate(&fo).unwrap();
    for c in &rep.conditions {
        assert!(c.holds, "{c:?}");
    }
    for b in &rep.bounds {
        assert!(!b.broken, "{b:?}");
    }
    assert_eq!(rep.exit_code(), 0);
}

#[test]
fn envelope_and_u_bound_hold_and_fail() {
    let rep = check::evaluate(&second_order(&barrier(0.8, 1.6, 0.9, 6.097), 10.0)).unwrap();
    let env = cond(&rep, "envelope_certificate");
    assert!(env.holds && env.lhs.unwrap() < 1.0);
    // The certified command bound is conservative: it fails at the paper's limit ...
    let u = cond(&rep, "u_bound_within_limit");
    assert!(!u.holds && u.lhs.unwrap() > 6.097);
    assert!(u.detail.contains("verified by simulation only"));
    // ... and holds with a limit above it.
    let big = check::evaluate(&second_order(&barrier(0.8, 1.6, 0.9, 1e6), 10.0)).unwrap();
    assert!(cond(&big, "u_bound_within_limit").holds);
    // The simulation stays inside every certified bound, and no bound is broken: the
    // time bounds, whose premises include the hard sign, are not applicable here.
    for b in &big.bounds {
        assert!(!b.broken, "{b:?}");
    }
    for b in big.bounds.iter().filter(|b| b.unit.is_empty()) {
        assert_eq!(b.status, BoundStatus::Ok, "{b:?}");
    }
    // k0 + k1 <= d_max: |s| is not bounded, nothing is certified.
    let none = check::evaluate(&second_order(&barrier(0.1, 0.1, 0.9, 6.097), 1.0)).unwrap();
    let env = cond(&none, "envelope_certificate");
    assert!(!env.holds && env.lhs.is_none());
}

#[test]
fn residual_radius_matches_closed_form_for_b_zero() {
    // a r^gamma = dbar  =>  r = (dbar / a)^(1/gamma).
    let (a, gamma, dbar): (f64, f64, f64) = (2.0, 0.6, 0.7);
    let closed = (dbar / a).powf(1.0 / gamma);
    for (sign, delta) in [("hard", None), ("saturation", Some(0.01))] {
        let sign_toml = match delta {
            None => format!("{{ kind = \"{sign}\" }}"),
            Some(d) => format!("{{ kind = \"{sign}\", delta = {d} }}"),
        };
        let scn = second_order(
            &format!(
                r#"[controllers.b]
law = "ppf_barrier"
c = 3.0
sign = {sign_toml}
gain = {{ k0 = 1.0, k1 = 1.0, gamma = {gamma}, eps0 = 0.5, eps = 0.5, inner = {{ kind = "mixed_power", a = {a}, b = 0.0, alpha = 1.5 }} }}
"#
            ),
            0.1,
        );
        let def = &scn.controllers[0];
        let d = Design::new(&scn, def, scn.initial[0]).unwrap();
        let r = d.residual(dbar).unwrap();
        assert!(
            (r - closed).abs() < 1e-9 * closed.max(1.0),
            "{sign}: {r} vs {closed}"
        );
        let rep = check::evaluate(&scn).unwrap();
        let c = cond(&rep, "residual_in_tube");
        assert!(c.holds);
    }
}

#[test]
fn barrier_xi_root_solves_its_equation() {
    for (s, c, r) in [(2.4, 3.0, 3.01), (0.0, 1.0, 3.0), (0.5, 10.0, 0.1)] {
        let x = check::barrier_xi_root(s, c, r);
        assert!(x >= 0.0 && x <= (s + r) / c + 1e-12);
        let f = c * x - s - r * psi(x);
        assert!(f.abs() < 1e-9, "{s} {c} {r}: {x} -> {f}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, .. ProptestConfig::default() })]

    /// On feasible first-order designs (k0 > dbar_xi(max(xi0, eps)), hard sign) the
    /// simulated reaching time never exceeds T_out = T_A + T_B (one step of slack).
    #[test]
    fn reaching_time_within_t_out(
        rho0 in 1.0..5.0f64,
        inf_frac in 0.02..0.5f64,
        lambda in 0.5..5.0f64,
        ratio in -0.95..0.95f64,
        amp in 0.0..0.5f64,
        omega in 1.0..20.0f64,
        m in 1.01..3.0f64,
        k1 in 0.1..5.0f64,
        gamma in 0.3..0.9f64,
        eps0 in 0.1..1.0f64,
        eps_frac in 0.1..1.0f64,
        a in 0.1..5.0f64,
        b in 0.1..5.0f64,
    ) {
        let rho_inf = inf_frac * rho0;
        let eps = eps0 * eps_frac;
        let x0 = ratio * rho0;
        let xi0 = xi_from_x(x0, rho0).unwrap().abs();
        let dbar = dbar_xi(xi0.max(eps), amp, rho_inf);
        let k0 = (m * dbar).max(0.05);
        // The grid must resolve the tube: one step moves |xi| by at most dt (G + dbar).
        prop_assume!(1e-3 * (k0 + k1 + dbar) < eps / 4.0);
        let text = format!(
            r#"
name = "prop"
initial = [[{x0}]]
[plant]
kind = "integrator"
[disturbance]
kind = "sine"
amplitude = {amp}
omega = {omega}
[ppf]
rho0 = {rho0}
rho_inf = {rho_inf}
lambda = {lambda}
[sim]
t_end = 4.0
dt = 0.001
[controllers.f]
law = "first_order_ppf"
gain = {{ k0 = {k0}, k1 = {k1}, gamma = {gamma}, eps0 = {eps0}, eps = {eps}, inner = {{ kind = "mixed_power", a = {a}, b = {b}, alpha = 1.5 }} }}
"#
        );
        let scn = Scenario::from_text(&text, "prop").unwrap();
        let rep = check::evaluate(&scn).unwrap();
        prop_assert!(rep.condition("k0_outer", None).unwrap().holds);
        let t_out = rep.bound("T_out", None).unwrap();
        let bound = t_out.bound.unwrap();
        prop_assume!(bound < 3.5);
        let sim = t_out.simulated;
        prop_assert!(sim.is_some(), "never reached the tube; bound {bound}");
        prop_assert!(sim.unwrap() <= bound + 1e-3 + 1e-9, "{:?} > {bound}", sim);
        prop_assert!(!t_out.broken);
        prop_assert!(rep.runs[0].j_viol == 0.0);
    }
}

fn assert_design_ok(scn: &Scenario) {
    let def = &scn.controllers[0];
    let run = scn.run(def, scn.initial[0]).unwrap();
    assert!(run.stop.completed(), "{}", run.stop.describe());
    assert_eq!(run.metrics.j_viol, 0.0);
    assert!(run.metrics.j_peak < 1.0);
    assert!(
        run.metrics.peak_u <= 6.097 + 1e-12,
        "{}",
        run.metrics.peak_u
    );
}

#[test]
fn tune_paper_second_order_keeps_the_envelope_at_the_limit() {
    let (src, scn) = scenario::load_with_file("paper-second-order").unwrap();
    let mut o = TuneOptions::with_budget(Budget::Quick, Objective::Iae);
    o.robust_runs = 16;
    let res = tune::tune(&scn, &src, &o).unwrap();
    assert!(res.met_limit);
    assert_eq!(res.u_max, Some(6.097));
    assert_eq!(res.spec.u_max, Some(6.097));
    let m = &res.metrics[0];
    assert_eq!(m.j_viol, 0.0);
    assert!(m.peak_u <= 6.097);
    // The written scenario loads and reproduces the design.
    let text = tune::tuned_text(&scn, &o, &res).unwrap();
    let tuned = Scenario::from_text(&text, "tuned").unwrap();
    assert_eq!(tuned.name, "paper-second-order-certified");
    assert_eq!(tuned.controllers.len(), 1);
    assert_design_ok(&tuned);
    // Its tunable conditions hold.
    let rep = check::evaluate(&tuned).unwrap();
    for n in [
        "k0_outer",
        "outer_boundary_layer",
        "inner_tube",
        "residual_in_tube",
        "envelope_certificate",
    ] {
        assert!(cond(&rep, n).holds, "{n}");
    }
    let r = res.robustness.as_ref().unwrap();
    assert_eq!(r.runs, 16);
    assert!(r.worst_peak_u <= 6.097 + 1e-12);
}

#[test]
fn shipped_certified_scenario_keeps_the_envelope() {
    let scn = scenario::load("paper-second-order-certified").unwrap();
    assert_eq!(scn.controllers.len(), 1);
    assert_design_ok(&scn);
}

#[test]
fn robustness_is_deterministic_and_thread_independent() {
    let scn = scenario::load("paper-second-order-certified").unwrap();
    let def = &scn.controllers[0];
    let a = tune::robustness(&scn, def, 24, 7);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let b = pool.install(|| tune::robustness(&scn, def, 24, 7));
    assert_eq!(a.passed, b.passed);
    assert_eq!(a.worst_j_peak.to_bits(), b.worst_j_peak.to_bits());
    assert_eq!(a.worst_peak_u.to_bits(), b.worst_peak_u.to_bits());
    assert_eq!(a.runs, 24);
    assert!((a.e1_margin - 0.8).abs() < 1e-12 && (a.e2_range - 0.3).abs() < 1e-12);
    let c = tune::robustness(&scn, def, 24, 8);
    assert_ne!(a.worst_j_peak.to_bits(), c.worst_j_peak.to_bits());
}

#[test]
fn robustness_catches_a_design_that_leaves_the_envelope() {
    let scn = scenario::load("paper-second-order").unwrap();
    let def = scn.controller("ppf").unwrap();
    let r = tune::robustness(&scn, def, 8, 1);
    assert!(r.passed < r.runs);
    assert!(r.worst_j_peak > 1.0);
    assert!(!r.failures.is_empty());
}

#[test]
fn cli_check_exit_codes_and_json() {
    let out = bin()
        .args(["check", "paper-first-order", "--json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let conds = v["conditions"].as_array().unwrap();
    assert!(!conds.is_empty());
    for c in conds {
        for k in ["name", "holds", "lhs", "rhs", "detail"] {
            assert!(c.get(k).is_some(), "{k} missing in {c}");
        }
    }
    for b in v["bounds"].as_array().unwrap() {
        for k in ["name", "bound", "simulated"] {
            assert!(b.get(k).is_some(), "{k} missing in {b}");
        }
    }
    for c in conds {
        for k in ["lhs", "rhs", "margin"] {
            assert!(c[k].is_number() || c[k].is_null(), "{k} in {c}");
        }
    }
    assert!(!String::from_utf8(out.stdout).unwrap().contains("NaN"));

    let out = bin()
        .args(["check", "paper-second-order"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("FAIL surface_invariance"));
    assert!(text.contains("sup(-rho') = lambda (rho0 - rho_inf) = 3.01"));

    let out = bin()
        .args(["check", "/nonexistent/scenario.toml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn cli_tune_rejects_bad_limits_and_writes_a_loadable_file() {
    let out = bin()
        .args(["tune", "paper-second-order", "--u-max", "-1"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let out = bin()
        .args(["tune", "paper-second-order", "--objective", "nope"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tuned.toml");
    let out = bin()
        .args([
            "tune",
            "paper-second-order",
            "--budget",
            "quick",
            "--robust-runs",
            "8",
            "--objective",
            "ju",
            "--out",
        ])
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("chosen: law"));
    assert!(text.contains("robustness: 8 runs"));
    let scn = scenario::load(path.to_str().unwrap()).unwrap();
    assert_design_ok(&scn);
}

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
