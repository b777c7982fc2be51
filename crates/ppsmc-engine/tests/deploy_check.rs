//! `check` on the deployed loop: the effective disturbance d_eff under model mismatch
//! (the fixed point on the certified box; the sampled sup against its closed form; the
//! actual mismatch term along simulated runs over the uncertainty box never above it,
//! and the states inside the box), the sample-period condition, and `tune`'s
//! robustness draws over the box.

use ppsmc_engine::analysis::{self, ConditionId};
use ppsmc_engine::deploy_theory::mismatch_at;
use ppsmc_engine::montecarlo::Sampler;
use ppsmc_engine::scenario::{self, Scenario};
use ppsmc_engine::tune::{RobustnessOptions, robustness_spec};
use ppsmc_sim::prelude::*;

fn load(name: &str) -> Scenario {
    let path = format!(
        "{}/../../scenarios/deploy/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    scenario::load(&path).unwrap()
}

#[test]
fn the_tuned_design_is_certified_with_d_eff_and_the_hand_picked_one_is_not() {
    let scn = load("mass-uncertain-certified");
    let rep = analysis::evaluate(&scn).unwrap();
    assert_eq!(rep.exit_code(), 0, "{:?}", rep.failed().collect::<Vec<_>>());
    let d = &rep.deployed[0];
    assert_eq!(d.bound_used, "d_eff");
    let m = d.mismatch.as_ref().unwrap();
    assert!(m.closed && m.plants == 3, "{m:?}");
    // Every condition that compares with the disturbance bound names d_eff.
    let k0 = rep.condition("k0_outer", Some("certified")).unwrap();
    assert_eq!(k0.rhs.name, "d_eff");
    assert_eq!(k0.rhs.value, Some(m.d_eff));
    // The sup is attained where the closed form says: the term is
    // (1/M - 1)(-(2 zeta wn e2 + wn^2 e1) + u), affine in (e1, e2, u) and largest at
    // M = 0.9 with every term at its bound of the box (regulation: y = e).
    let (wn, zeta) = (2.0, 0.15);
    let closed = (1.0 / 0.9 - 1.0) * (wn * wn * m.e1 + 2.0 * zeta * wn * m.e2 + m.u);
    assert!(
        (m.sup_mismatch - closed).abs() <= 1e-12 * closed,
        "{} vs {closed}",
        m.sup_mismatch
    );
    assert_eq!(m.d_eff, scn.d_max + m.sup_mismatch);

    let hand = load("mass-uncertain");
    let rep = analysis::evaluate(&hand).unwrap();
    assert_eq!(rep.exit_code(), 1);
    let k0 = rep.condition("k0_outer", Some("barrier")).unwrap();
    assert!(!k0.holds && k0.rhs.name == "d_eff" && k0.rhs.value.unwrap() > 5.0);
}

/// Along runs with M drawn from the uncertainty box and random disturbances
/// |d| <= d_max, from x0: the mismatch term stays below the sampled sup, the state
/// stays in the box it was taken over, and the envelope holds.
#[test]
fn along_runs_over_the_box_the_mismatch_and_the_state_stay_within_the_bounds() {
    let scn = load("mass-uncertain-certified");
    let def = &scn.controllers[0];
    let rep = analysis::evaluate(&scn).unwrap();
    let m = rep.deployed[0].mismatch.clone().unwrap();
    let model = scn.model_plant().clone();
    let sampler = Sampler::new(7);
    let law = scn.law(&def.spec, scn.initial[0]).unwrap();
    let (mut worst, mut e1_max, mut e2_max) = (0.0_f64, 0.0_f64, 0.0_f64);
    for i in 0..12 {
        let mut draws = sampler.run(i);
        let mass = draws.uniform([0.9, 1.1]);
        let plant = scn.plant_with(&[("M".to_string(), mass)]).unwrap();
        let signal = if i % 2 == 0 {
            Signal::Sine {
                amplitude: scn.d_max,
                omega: draws.affine(1.0, 19.0),
                phase: draws.affine(0.0, std::f64::consts::TAU),
            }
        } else {
            Signal::Random(RandomSignal::new(
                scn.d_max,
                draws.affine(0.05, 0.4),
                scn.sim.t_end,
                draws.bits(),
            ))
        };
        let mut trace = Trace::default();
        let stop = scn.simulate_deployed_on(&plant, &law, &signal, scn.initial[0], &mut trace);
        assert!(stop.completed(), "run {i} (M = {mass}): {stop:?}");
        for r in trace.rows() {
            worst = worst.max(mismatch_at(&plant, &model, r.t, &[r.e1, r.e2], r.u));
            e1_max = e1_max.max(r.e1.abs());
            e2_max = e2_max.max(r.e2.abs());
            assert!(
                r.e1.abs() < r.rho,
                "run {i}: left the envelope at t = {}",
                r.t
            );
        }
    }
    assert!(worst <= m.sup_mismatch, "{worst} > {}", m.sup_mismatch);
    assert!(
        e1_max <= m.e1 && e2_max <= m.e2,
        "{e1_max}, {e2_max} vs {m:?}"
    );
    // Not vacuous: the runs use a good part of the bound.
    assert!(
        worst > 0.2 * m.sup_mismatch,
        "{worst} vs {}",
        m.sup_mismatch
    );
    println!(
        "mismatch along the runs {worst:.4} <= sup {:.4}; |e1| {e1_max:.3} <= {:.3}, |e2| {e2_max:.3} <= {:.3}",
        m.sup_mismatch, m.e1, m.e2
    );
}

#[test]
fn sampled_scenarios_get_the_period_condition_and_say_what_is_not_covered() {
    let scn = load("certified-5ms");
    let rep = analysis::evaluate(&scn).unwrap();
    let ts = rep
        .conditions
        .iter()
        .find(|c| c.id == ConditionId::SamplePeriodTube)
        .unwrap();
    // eps = 3.6e-3 is far too thin a tube for a 5 ms period under d_eff.
    assert!(!ts.holds && ts.lhs.value == Some(0.005), "{ts:?}");
    let d = &rep.deployed[0];
    let f = d.sampling.unwrap();
    let m = f.ts_max.unwrap();
    // ts_max solves Lambda ts^2 / 2 + (G_max + d_eff) ts = 2 eps.
    let lhs = f.lambda * m * m / 2.0 + (f.g_max + f.d_eff) * m;
    assert!(
        (lhs - 2.0 * f.eps).abs() <= 1e-9 * f.eps,
        "{lhs} vs {}",
        2.0 * f.eps
    );
    for stage in ["sensor", "estimator", "delay", "sampling"] {
        assert!(
            d.not_covered.iter().any(|s| s.contains(stage)),
            "{stage}: {:?}",
            d.not_covered
        );
    }
    // An expression model has no Lipschitz constant here: n/a, said.
    let motor = load("dc-motor-2khz");
    let rep = analysis::evaluate(&motor).unwrap();
    assert!(
        rep.deployed
            .iter()
            .all(|d| d.sampling_not_covered.is_some())
    );
    assert!(
        !rep.conditions
            .iter()
            .any(|c| c.id == ConditionId::SamplePeriodTube)
    );
}

#[test]
fn robustness_draws_the_box_deterministically() {
    let scn = load("mass-uncertain-certified");
    let spec = &scn.controllers[0].spec;
    let o = RobustnessOptions::for_scenario(&scn, 16, 3);
    let a = robustness_spec(&scn, spec, &o);
    let b = robustness_spec(&scn, spec, &o);
    assert_eq!(a.worst_j_peak.to_bits(), b.worst_j_peak.to_bits());
    assert_eq!(a.passed, 16);
    let w = a.worst_run.unwrap();
    let (name, mass) = &w.params[0];
    assert!(name == "M" && (0.9..=1.1).contains(mass), "{:?}", w.params);
}
