//! `ppsmc check` and `ppsmc tune`: each condition where it holds and where it fails, the
//! residual radius against a closed form, the reaching time against T_out on random
//! feasible first-order designs, and a tuned design on the paper's second-order plant.

#[macro_use]
mod common;
use common::{barrier, bin, first_order, second_order};

use ppsmc::check::{self, BoundStatus, CheckReport, Condition, Design};
use ppsmc::scenario::{self, Scenario};
use ppsmc::tune::{self, Budget, Objective, TuneOptions};
use ppsmc_core::prelude::*;
use proptest::prelude::*;

fn cond<'a>(rep: &'a CheckReport, name: &str) -> &'a Condition {
    rep.condition(name, None)
        .unwrap_or_else(|| panic!("no condition {name} in {:#?}", rep.conditions))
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
