//! The deployed loop's theory against simulation: the sample-period condition for the
//! tube (holds below the bound: no period jumps across the tube; well above it runs
//! show the jumps), and the sampled mismatch bound along a run with a 20 % inertia
//! mismatch (the actual term never exceeds it).

use ppsmc_core::paper;
use ppsmc_core::prelude::*;
use ppsmc_engine::deploy_theory::{
    StateBox, gain_sup, mismatch_at, mismatch_bound, tube_crossings, tube_ts_bound,
};
use ppsmc_engine::scenario;
use ppsmc_sim::prelude::*;

/// The paper's non-PPF law (s = e2 + c e1) with a hard sign and no limit, so that at
/// each sample s' = -G sgn(s) + d exactly (exact model).
fn law() -> Law<f64, ExpPpf<f64>> {
    let lc = LawConfig::new(paper::gain()).with_sign(SignFn::Hard);
    Law::new(LawKind::NonPpf, paper::ppf().unwrap(), paper::C, lc).unwrap()
}

fn run(hold: usize, cfg: &SimConfig) -> Trace {
    let plant = OscillatorPlant::new(2.0, 0.15).unwrap();
    let dep = Deployment {
        model: plant,
        reference: RefSignal::Zero,
        sensor: SensorConfig::default(),
        estimator: None,
        actuator: ActuatorConfig::default(),
        hold,
        delay: 0,
    };
    let mut trace = Trace::default();
    let ppf = paper::ppf::<f64>().unwrap();
    let stop = simulate_deployed_into(
        &plant,
        &dep,
        &law(),
        &ppf,
        &Signal::paper(),
        paper::E0,
        cfg,
        &mut trace,
    );
    assert!(stop.completed(), "{stop:?}");
    trace
}

#[test]
fn the_ts_condition_holds_below_its_bound_and_the_tube_is_crossed_well_above_it() {
    let cfg = SimConfig {
        t_end: 10.0,
        dt: 1e-4,
        integrator: Integrator::Euler,
    };
    let (wn, zeta, c) = (2.0, 0.15, paper::C);
    let eps = paper::gain::<f64>().eps;
    let g_max = gain_sup(&paper::gain(), 1.0, 1001).unwrap();
    // Lambda = sup |d/dt (f + c e2)| with u held = sup |-wn^2 e2 + (c - 2 zeta wn) e2'|,
    // e2' = f + u + d: bounded with the ranges of |e1|, |e2|, |u| of a fine-sampled run
    // (times 1.5), the set the trajectories stay in.
    let fine = run(1, &cfg);
    let max = |f: &dyn Fn(&Row) -> f64| fine.rows().map(|r| f(&r).abs()).fold(0.0, f64::max);
    let (e1m, e2m, um) = (
        1.5 * max(&|r| r.e1),
        1.5 * max(&|r| r.e2),
        1.5 * max(&|r| r.u),
    );
    let acc = wn * wn * e1m + 2.0 * zeta * wn * e2m + um + paper::D_MAX;
    let lambda = wn * wn * e2m + (c - 2.0 * zeta * wn).abs() * acc;
    let bound = tube_ts_bound(g_max, paper::D_MAX, lambda, eps);
    assert!(bound.ts_max > 1e-3 && bound.ts_max < 1e-2, "{bound:?}");
    // Below the bound (0.9 ts_max rounded down to whole steps): no period jumps across.
    let below = ((0.9 * bound.ts_max / cfg.dt).floor() as usize).max(1);
    assert!(bound.holds(below as f64 * cfg.dt));
    let n_below = tube_crossings(&run(below, &cfg), below, eps);
    assert_eq!(
        n_below,
        0,
        "ts = {} s: {n_below} crossings",
        below as f64 * cfg.dt
    );
    // Well above it (5 ts_max): the sampled s jumps across the tube.
    let above = (5.0 * bound.ts_max / cfg.dt).round() as usize;
    assert!(!bound.holds(above as f64 * cfg.dt));
    let n_above = tube_crossings(&run(above, &cfg), above, eps);
    assert!(
        n_above > 10,
        "ts = {} s: {n_above} crossings",
        above as f64 * cfg.dt
    );
    println!(
        "{bound:?}: ts = {} s: {n_below} crossings; ts = {} s: {n_above}",
        below as f64 * cfg.dt,
        above as f64 * cfg.dt
    );
}

#[test]
fn the_mismatch_term_along_a_run_never_exceeds_the_sampled_bound() {
    // certified-{1,2,5,10}ms: plant inertia M = 1.2 against the model's 1. The term
    // (1/M - 1)(f_nom + u) is affine in (e1, e2, u), so the grid's vertices attain its
    // sup over the box of the run's states.
    for ms in [1, 2, 5, 10] {
        let path = format!(
            "{}/../../scenarios/deploy/certified-{ms}ms.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        let scn = scenario::load(&path).unwrap();
        let def = &scn.controllers[0];
        let run = scn.run(def, scn.initial[0]).unwrap();
        let model = scn.deploy.model.as_ref().unwrap();
        let range = |f: &dyn Fn(&Row) -> f64| {
            run.trace
                .rows()
                .map(|r| f(&r))
                .fold([f64::INFINITY, f64::NEG_INFINITY], |a, v| {
                    [a[0].min(v), a[1].max(v)]
                })
        };
        let bx = StateBox {
            x0: range(&|r| r.e1),
            x1: range(&|r| r.e2),
        };
        let u_max = def.spec.u_max.unwrap();
        let b = mismatch_bound(&scn.plant, model, &bx, u_max, scn.d_max, &[0.0], 9);
        assert_eq!(b.method, "sampled");
        assert!(
            b.d_eff > scn.d_max && b.sup_mismatch > 0.5,
            "{ms} ms: {b:?}"
        );
        let mut worst: f64 = 0.0;
        for r in run.trace.rows() {
            worst = worst.max(mismatch_at(&scn.plant, model, r.t, &[r.e1, r.e2], r.u));
        }
        assert!(
            worst <= b.sup_mismatch * (1.0 + 1e-12),
            "{ms} ms: {worst} > {b:?}"
        );
        assert!(worst > 0.3 * b.sup_mismatch, "{ms} ms: {worst} vs {b:?}");
        println!("{ms} ms: {b:?}; along the run: {worst}");
    }
}
