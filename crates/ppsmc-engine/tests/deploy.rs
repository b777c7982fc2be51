//! The deployed loop through scenarios: with every new key at its default the deployed
//! loop gives the ideal loop's rows on every shipped scenario (so the dispatch cannot
//! change an output), the new keys are validated with their key paths, and the shipped
//! deployment scenarios load and run.

use ppsmc_engine::scenario::{self, Scenario};
use ppsmc_sim::prelude::*;
use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn toml_files(dir: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(repo().join(dir))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

fn load(path: &Path) -> Scenario {
    scenario::load(path.to_str().unwrap()).unwrap()
}

#[test]
fn the_deployed_loop_at_its_defaults_is_the_ideal_loop_on_every_shipped_scenario() {
    let mut files = toml_files("scenarios");
    files.extend(toml_files("scenarios/examples"));
    assert!(files.len() >= 8);
    for path in files {
        let scn = load(&path);
        assert!(scn.deploy.is_ideal(), "{}", path.display());
        for def in &scn.controllers {
            for x0 in scn.initial.iter().filter(|x| scn.feasible(x)) {
                let law = scn.law(&def.spec, *x0).unwrap();
                let (mut a, mut b) = (Trace::default(), Trace::default());
                let sa = scn.simulate(&law, &scn.disturbance, *x0, &mut a);
                let sb = scn.simulate_deployed(&law, &scn.disturbance, *x0, &mut b);
                let what = format!("{} {} {x0:?}", path.display(), def.key);
                assert_eq!(sa, sb, "{what}");
                assert_eq!(a.len(), b.len(), "{what}");
                for (ra, rb) in a.rows().zip(b.rows()) {
                    assert_eq!(ra, rb, "{what}");
                }
            }
        }
    }
}

#[test]
fn the_shipped_deployment_scenarios_load_and_are_not_ideal() {
    let files = toml_files("scenarios/deploy");
    assert!(files.len() >= 7, "{files:?}");
    for path in files {
        let scn = load(&path);
        assert!(!scn.deploy.is_ideal(), "{}", path.display());
    }
}

const BASE: &str = r#"
name = "t"
initial = [[1.0, 0.0]]
[plant]
kind = "oscillator"
wn = 2.0
zeta = 0.15
[disturbance]
kind = "none"
[ppf]
rho0 = 2.5
rho_inf = 0.35
lambda = 1.4
[sim]
t_end = 1.0
dt = 0.001
[controllers.a]
law = "non_ppf"
c = 1.0
gain = { k0 = 1.0, k1 = 1.0, gamma = 0.7, eps0 = 0.3, eps = 0.05, inner = { kind = "gaussian", lambda = 1.0 } }
"#;

fn error_of(extra: &str) -> scenario::ScenarioError {
    match Scenario::from_text(&format!("{BASE}{extra}"), "t.toml") {
        Ok(_) => panic!("accepted: {extra}"),
        Err(e) => e,
    }
}

#[test]
fn the_new_keys_are_validated_with_their_key_paths() {
    for (extra, key, words) in [
        (
            "[control]\nts = 0.0025\n",
            "control.ts",
            "whole multiple of sim.dt",
        ),
        ("[control]\nts = -1.0\n", "control.ts", "> 0"),
        ("[control]\nts = 2.0\n", "control.ts", "must not exceed"),
        ("[control]\ndelay = 20000\n", "control.delay", "at most"),
        (
            "[sensor]\nposition = { quantum = -1.0 }\n",
            "sensor.position.quantum",
            ">= 0",
        ),
        (
            "[sensor]\nposition = { noise = { kind = \"gaussian\", std = -0.1 } }\n",
            "sensor.position.noise.std",
            ">= 0",
        ),
        (
            "[estimator]\nkind = \"levant\"\norder = 3\nlipschitz = 1.0\n",
            "estimator.order",
            "1 or 2",
        ),
        (
            "[estimator]\nkind = \"levant\"\nlipschitz = 0.0\n",
            "estimator.lipschitz",
            "> 0",
        ),
        (
            "[estimator]\nkind = \"levant\"\nlipschitz = 1.0\nlambda = [1.0]\n",
            "estimator.lambda",
            "takes 2 lambdas",
        ),
        (
            "[estimator]\nkind = \"levant\"\nlipschitz = 1.0\n[sensor]\nvelocity = { bias = 0.1 }\n",
            "sensor.velocity",
            "not read",
        ),
        (
            "[actuator]\nrate_limit = 0.0\n",
            "actuator.rate_limit",
            "> 0",
        ),
        (
            "[actuator]\ntime_constant = -0.1\n",
            "actuator.time_constant",
            ">= 0",
        ),
        (
            "[reference]\nkind = \"point_to_point\"\nt0 = 1.0\nt1 = 1.0\nto = 1.0\n",
            "reference.t1",
            "> t0",
        ),
        (
            "[reference]\nkind = \"expr\"\nr = \"sin(t) + q\"\ndr = \"cos(t)\"\nddr = \"-sin(t)\"\n",
            "reference.r",
            "unknown variable `q`",
        ),
        (
            "[model]\nkind = \"integrator\"\n",
            "model.kind",
            "plant's order",
        ),
        (
            "[model]\nkind = \"second_order\"\nf = \"-k*e1\"\n",
            "model.f",
            "[model.params]",
        ),
    ] {
        let e = error_of(extra);
        assert_eq!(e.key.as_deref(), Some(key), "{extra}: {e}");
        assert!(e.message.contains(words), "{extra}: {e}");
    }
    let e = error_of("[sensor]\nposition = { quantm = 0.1 }\n");
    assert!(e.to_string().contains("quantm"), "{e}");
}

#[test]
fn a_first_order_plant_refuses_an_estimator() {
    let text = scenario::builtin("paper-first-order").unwrap();
    let e = Scenario::from_text(
        &format!("{text}\n[estimator]\nkind = \"high_gain\"\neps = 0.01\n"),
        "f.toml",
    )
    .err()
    .unwrap();
    assert_eq!(e.key.as_deref(), Some("estimator"), "{e}");
}

#[test]
fn sampling_holds_the_command_and_a_zero_reference_expression_is_regulation() {
    // ts = 5 dt: the applied command changes only every 5 steps.
    let scn = Scenario::from_text(&format!("{BASE}[control]\nts = 0.005\n"), "t").unwrap();
    let run = scn.run(&scn.controllers[0], scn.initial[0]).unwrap();
    let u: Vec<f64> = run.trace.rows().map(|r| r.u).collect();
    for (k, w) in u.windows(2).enumerate() {
        if (k + 1) % 5 != 0 {
            assert_eq!(w[0], w[1], "k {k}");
        }
    }
    // r = 0 written as expressions takes the deployed loop and gives the same rows.
    let ideal = Scenario::from_text(BASE, "t").unwrap();
    let zero = Scenario::from_text(
        &format!("{BASE}[reference]\nkind = \"expr\"\nr = \"0\"\ndr = \"0\"\nddr = \"0\"\n"),
        "t",
    )
    .unwrap();
    assert!(!zero.deploy.is_ideal());
    let a = ideal.run(&ideal.controllers[0], ideal.initial[0]).unwrap();
    let b = zero.run(&zero.controllers[0], zero.initial[0]).unwrap();
    assert_eq!(a.metrics, b.metrics);
}

fn mc_sweep(base: &str, draw: &str) -> Result<ppsmc_engine::sweep::Sweep, scenario::ScenarioError> {
    let base = repo().join(base);
    let text = format!(
        "base = {:?}\ncontroller = {:?}\n[monte_carlo]\nruns = 6\nseed = 3\nplant.params.M = {draw}\n",
        base.display().to_string(),
        if base.to_string_lossy().contains("certified") {
            "certified"
        } else {
            "barrier"
        },
    );
    ppsmc_engine::sweep::Sweep::from_text(&text, "mc.toml", None, "mc")
}

#[test]
fn monte_carlo_draws_plant_parameters_while_the_controller_keeps_its_model() {
    let sw = mc_sweep("scenarios/deploy/certified-10ms.toml", "[0.8, 1.5]").unwrap();
    let mut seen = Vec::new();
    for i in 0..6 {
        let rec = sw.run_one(i, None).unwrap();
        assert_eq!(rec.params.len(), 1);
        let m = rec.params[0];
        assert!((0.8..=1.5).contains(&m), "{m}");
        assert_eq!(sw.run_one(i, None).unwrap(), rec, "run {i} replays");
        seen.push(m);
    }
    seen.dedup();
    assert_eq!(seen.len(), 6);
    // The pendulum has no [model]: a drawn M equal to the nominal one leaves the plant
    // as the controller's model, so the run is the nominal run.
    let sw = mc_sweep("scenarios/examples/pendulum.toml", "1.0").unwrap();
    let rec = sw.run_one(0, None).unwrap();
    let scn = load(&repo().join("scenarios/examples/pendulum.toml"));
    let nominal = scn
        .run(scn.controller("barrier").unwrap(), scn.initial[0])
        .unwrap();
    assert_eq!(rec.params, vec![1.0]);
    assert_eq!(rec.j_peak, nominal.metrics.j_peak);
    assert_eq!(rec.iae, nominal.metrics.iae);
    // A name the plant does not have, and a built-in plant, are refused with the key.
    let e = mc_sweep("scenarios/examples/van-der-pol.toml", "[1, 2]").err();
    let e = e.expect("van-der-pol has no parameter M");
    assert_eq!(e.key.as_deref(), Some("monte_carlo.plant.params.M"), "{e}");
    assert!(e.message.contains("no parameter `M`"), "{e}");
    let e = ppsmc_engine::sweep::Sweep::from_text(
        "base = \"paper-second-order\"\ncontroller = \"non_ppf\"\n[monte_carlo]\nruns = 2\nplant.params.M = [1, 2]\n",
        "mc.toml",
        None,
        "mc",
    )
    .err()
    .unwrap();
    assert_eq!(e.key.as_deref(), Some("monte_carlo.plant.params.M"), "{e}");
    assert!(e.message.contains("expression plants"), "{e}");
}

#[test]
fn a_first_order_plant_tracks_with_r_prime_in_the_cancellation() {
    // x' = u + d tracking r = 0.5 sin(2 t): the law gets f = -r', so e' obeys the
    // regulation problem's dynamics up to the hold of r' over a step (O(dt)).
    let text = scenario::builtin("paper-first-order").unwrap();
    let reg = Scenario::from_text(text, "reg").unwrap();
    let trk = Scenario::from_text(
        &format!("{text}\n[reference]\nkind = \"sine\"\namplitude = 0.5\nomega = 2.0\n"),
        "trk",
    )
    .unwrap();
    let x0 = *reg.initial.iter().find(|x| reg.feasible(x)).unwrap();
    let def = &reg.controllers[0];
    let a = reg.run(def, x0).unwrap().metrics;
    let b = trk
        .run(trk.controller(&def.key).unwrap(), x0)
        .unwrap()
        .metrics;
    for (p, q, what) in [(a.j_peak, b.j_peak, "J_peak"), (a.iae, b.iae, "IAE")] {
        assert!((p - q).abs() <= 1e-3 * p.abs(), "{what}: {p} vs {q}");
    }
}
