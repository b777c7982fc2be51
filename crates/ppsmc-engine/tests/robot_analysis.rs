//! The robot check, tune and falsify (docs/robots.md, "Checking, tuning and falsifying
//! a robot"): every bound against the simulation, the failing conditions with their
//! numbers, the mismatch fixed point, the tuned file passing check, and falsify on a
//! certified box and on a design that leaves.

use ppsmc_engine::robot::{
    self, RobotCheck, RobotFalsifyOptions, RobotScenario, check_robot, falsify_robot,
    reproducing_robot_file, robot_conditions, run_robot, tune_robot,
};
use ppsmc_engine::tune::{Budget, Objective, TuneOptions};
use ppsmc_sim::robot::{TwoLinkArm, TwoLinkArmParams};

fn path(name: &str) -> String {
    format!(
        "{}/../../scenarios/robots/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    )
}

fn text(name: &str) -> String {
    std::fs::read_to_string(path(name)).unwrap()
}

/// The regulation file with its controllers replaced by one barrier design whose
/// per-joint gains `ppsmc tune --budget quick` found (inputs of the tests below).
fn certified_text() -> String {
    let base = text("two-link-regulation");
    let head = &base[..base.find("[controllers.barrier]").unwrap()];
    format!(
        "{head}[controllers.tuned]
law = \"ppf_barrier\"
c = [2.4917, 2.4917]
u_max = [80.0, 40.0]
sign = {{ kind = \"smooth\", delta = 0.002 }}
gain = [
    {{ k0 = 4.5384, k1 = 4.005, gamma = 0.7, eps0 = 0.3, eps = 0.023631, inner = {{ kind = \"gaussian\", lambda = 3.3824 }} }},
    {{ k0 = 13.121, k1 = 4.005, gamma = 0.7, eps0 = 0.3, eps = 0.01491, inner = {{ kind = \"gaussian\", lambda = 10.216 }} }},
]
"
    )
}

fn measured<'a>(chk: &'a RobotCheck, ctl: &str, q: &str, joint: &str) -> Vec<&'a robot::Measured> {
    chk.measured
        .iter()
        .filter(|m| m.controller == ctl && m.quantity == q && m.joint == joint)
        .collect()
}

/// The shipped regulation design: the delta bound is the exact theory bound, every
/// bound holds in every run, P is tight within 6 % and the delta bound within a factor
/// 1.45 of the simulation; the failing conditions are named with their numbers.
#[test]
fn regulation_bounds_hold_in_simulation_and_failures_are_named() {
    let scn = robot::load(&path("two-link-regulation")).unwrap();
    let chk = check_robot(&scn).unwrap();
    let arm = TwoLinkArm::new(TwoLinkArmParams::default()).unwrap();
    let exact = robot::theory::arm_effective_bound(&arm, [1.0, 0.5]);
    let barrier = &chk.controllers[0];
    assert_eq!(barrier.delta.method, "exact");
    for (j, e) in barrier.joints.iter().zip(exact) {
        assert_eq!(j.delta_bound, e);
    }
    // 3.857 and 11.14 from the closed form's end points (q2 = 0 for both rows).
    assert!((exact[0] - 3.857_142_857).abs() < 1e-6, "{exact:?}");
    assert!((exact[1] - 11.142_857_142).abs() < 1e-6, "{exact:?}");
    assert!(!chk.measured.is_empty());
    for m in &chk.measured {
        if let Some(b) = m.bound {
            assert!(m.simulated <= b, "{m:?}");
            assert!(!m.not_applicable, "no saturation along these runs: {m:?}");
        }
    }
    for joint in ["q1", "q2"] {
        for m in measured(&chk, "barrier", "J_peak", joint) {
            let b = m.bound.unwrap();
            assert!(b < 1.06 * m.simulated, "P tight: {m:?}");
        }
        for m in measured(&chk, "barrier", "delta", joint) {
            assert!(m.bound.unwrap() < 1.45 * m.simulated, "delta tight: {m:?}");
        }
        let tau = measured(&chk, "barrier", "tau", joint);
        let sim = tau.iter().map(|m| m.simulated).fold(0.0, f64::max);
        assert!(
            tau[0].bound.unwrap() < 2.2 * sim,
            "tau within 2.2x: {tau:?}"
        );
    }
    // What fails: the inner tube (G_in(eps) sigma(eps) = 2.089 < D_1) and the torque
    // bound of joint 1 (83.09 > 80).
    assert_eq!(chk.exit_code(), 1);
    let failing: Vec<_> = chk.conditions().filter(|c| !c.holds).collect();
    let inner = failing
        .iter()
        .find(|c| c.name() == "inner_tube" && c.controller.as_deref() == Some("barrier/q1"))
        .unwrap();
    assert!((inner.lhs.value.unwrap() - 2.0888).abs() < 1e-3);
    assert_eq!(inner.rhs.value, Some(exact[0]));
    let torque = failing
        .iter()
        .find(|c| {
            c.name() == "u_bound_within_limit" && c.controller.as_deref() == Some("barrier/q1")
        })
        .unwrap();
    let t = torque.lhs.value.unwrap();
    assert!(t > 80.0 && t < 90.0, "{t}");
    assert!(
        chk.conditions()
            .filter(|c| c.name() == "envelope_certificate")
            .all(|c| c.holds)
    );
}

/// The tuned design (gains as `tune` found them): every condition holds, check exits 0,
/// every bound holds in simulation.
#[test]
fn the_certified_design_passes_check() {
    let scn = RobotScenario::from_text(&certified_text(), "certified").unwrap();
    let chk = check_robot(&scn).unwrap();
    let failing: Vec<_> = chk
        .conditions()
        .filter(|c| !c.holds)
        .map(|c| c.name())
        .collect();
    assert!(failing.is_empty(), "{failing:?}");
    assert_eq!(chk.exit_code(), 0);
    assert!(chk.measured.iter().all(|m| !m.broken && m.bound.is_some()));
}

/// The payload file: the fixed point does not close for its gains (k0 = 8), and the
/// simulation confirms why: the measured sup |delta_2| is far above k0, so no
/// certificate with that k0 can hold.
#[test]
fn payload_fixed_point_does_not_close_and_simulation_agrees() {
    let scn = robot::load(&path("two-link-payload")).unwrap();
    let chk = check_robot(&scn).unwrap();
    assert_eq!(chk.exit_code(), 1);
    let c = &chk.controllers[0];
    assert_eq!(c.delta.method, "interval");
    assert!(!c.delta.closed);
    assert!(!c.delta.history.is_empty());
    assert!(c.joints.iter().all(|j| j.delta_bound.is_infinite()));
    let d2 = measured(&chk, "barrier", "delta", "q2")[0].simulated;
    assert!(d2 > 3.0 * 8.0, "{d2}");
}

/// A small mismatch (a 2 g payload the model ignores) on the certified design: the
/// fixed point closes, and the simulated sup |delta_i| and sup |tau_i| stay below the
/// interval bounds, which exceed the exact-model bounds (the mismatch adds to them).
/// (20 g already does not close: the arm's M^-1 amplifies the mismatch up to ~14x.)
#[test]
fn small_mismatch_closes_and_bounds_hold() {
    let t = certified_text().replace(
        "gravity = 9.81\n\n[sim]",
        "gravity = 9.81\npayload = 0.002\n\n[model]\nkind = \"two_link_arm\"\n\n[sim]",
    );
    let scn = RobotScenario::from_text(&t, "mismatch").unwrap();
    let chk = check_robot(&scn).unwrap();
    let c = &chk.controllers[0];
    assert_eq!(c.delta.method, "interval");
    assert!(c.delta.closed, "{:?}", c.delta.history);
    let arm = TwoLinkArm::new(TwoLinkArmParams {
        payload: 0.002,
        ..TwoLinkArmParams::default()
    })
    .unwrap();
    let exact = robot::theory::arm_effective_bound(&arm, [1.0, 0.5]);
    for (j, e) in c.joints.iter().zip(exact) {
        assert!(j.delta_bound > e, "{} {e}", j.delta_bound);
    }
    for m in &chk.measured {
        assert!(!m.broken, "{m:?}");
        if let Some(b) = m.bound {
            assert!(m.simulated <= b, "{m:?}");
        }
    }
}

/// `tune` on the shipped regulation file: the tuned file loads, keeps the law, and
/// passes check (conditions only here; the simulated comparison is in the test above).
#[test]
fn tuned_file_passes_check() {
    let scn = robot::load(&path("two-link-regulation")).unwrap();
    let mut o = TuneOptions::with_budget(Budget::Quick, Objective::Iae);
    o.robust_runs = 0;
    let res = tune_robot(&scn, &o).unwrap();
    assert!(res.joints.iter().all(|j| j.met_limit));
    let text = toml::to_string(&res.file).unwrap();
    let tuned = RobotScenario::from_text(&text, "tuned").unwrap();
    let chk = robot_conditions(&tuned).unwrap();
    let failing: Vec<_> = chk
        .conditions()
        .filter(|c| !c.holds)
        .map(|c| c.name())
        .collect();
    assert!(failing.is_empty(), "{failing:?}");
    assert_eq!(
        tuned.file.controllers["tuned"].law,
        scn.file.controllers["barrier"].law
    );
}

/// Falsify on a box of initial conditions whose corners check certifies (joint i's
/// certificate depends on (e_i(0), e_i'(0)) only, so 4 robot initial conditions give
/// every joint its 4 corners; the static certificate S, Xi, P is monotone in the
/// initial errors, so the corners bound the box): no exit, and the worst J_peak stays
/// below the largest certified P.
#[test]
fn falsify_finds_no_exit_inside_a_certified_box() {
    let base = certified_text();
    let (e, de) = (0.03, 0.05);
    // Joint errors around IC #0: e(0) = (-0.8, 0.5), e'(0) = 0.
    let mut corners = String::new();
    for q in [-e, e] {
        for w in [-de, de] {
            corners += &format!("[[initial]]\nq = [{q}, {q}]\nqd = [{w}, {w}]\n\n");
        }
    }
    let start = base.find("[[initial]]").unwrap();
    let end = base.find("# e_i = q_i").unwrap();
    let boxed = format!("{}{corners}{}", &base[..start], &base[end..]);
    let scn = RobotScenario::from_text(&boxed, "box").unwrap();
    let chk = robot_conditions(&scn).unwrap();
    assert_eq!(chk.exit_code(), 0, "the box's corners are certified");
    let p_max = chk.controllers[0]
        .joints
        .iter()
        .flat_map(|j| j.certs.iter().map(|c| c.peak))
        .fold(0.0, f64::max);
    let o = RobotFalsifyOptions {
        budget: 200,
        seed: 3,
        e_box: Some(vec![[-0.8 - e, -0.8 + e], [0.5 - e, 0.5 + e]]),
        de_box: Some(vec![[-de, de], [-de, de]]),
        ..Default::default()
    };
    let rep = falsify_robot(&scn, &o).unwrap();
    assert!(!rep.worst.left_envelope, "{:?}", rep.worst);
    assert!(rep.monte_carlo.exits == 0);
    let worst = rep.worst.j_peak.iter().fold(0.0_f64, |a, v| a.max(*v));
    assert!(worst <= p_max, "{worst} {p_max}");
    assert!(
        worst > 0.5,
        "the search reaches the box's hard cases: {worst}"
    );
}

/// Falsify on the payload file's non-PPF baseline: an exit within 40 simulations, and
/// worst.toml reproduces the worst J_peak bit for bit with `run`.
#[test]
fn falsify_finds_the_payload_baseline_exit_and_worst_toml_reproduces_it() {
    let scn = robot::load(&path("two-link-payload")).unwrap();
    let o = RobotFalsifyOptions {
        controller: Some("baseline".into()),
        budget: 40,
        seed: 1,
        ..Default::default()
    };
    let rep = falsify_robot(&scn, &o).unwrap();
    assert!(rep.worst.left_envelope);
    assert!(rep.evaluations <= 2 * o.budget);
    let worst = reproducing_robot_file(&scn.file, &rep);
    let text = toml::to_string(&worst).unwrap();
    let wscn = RobotScenario::from_text(&text, "worst.toml").unwrap();
    let out = run_robot(&wscn);
    let j: Vec<f64> = out.runs[0].joints.iter().map(|m| m.j_peak).collect();
    assert_eq!(j, rep.worst.j_peak);
    // Same seed, same result.
    assert_eq!(falsify_robot(&scn, &o).unwrap(), rep);
}
