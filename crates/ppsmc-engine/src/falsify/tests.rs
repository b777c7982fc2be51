//! Falsification against certification and against Monte Carlo.

use super::*;
use crate::analysis::{certified_set, command_bound};
use crate::scenario;

fn quiet(_: usize, _: usize) {}

/// The paper's as-written law leaves the envelope; a small budget finds an exit.
#[test]
fn finds_an_exit_of_the_as_written_law() {
    let scn = scenario::load("paper-second-order").unwrap();
    let opts = FalsifyOptions {
        controller: Some("ppf".into()),
        budget: 40,
        ..FalsifyOptions::default()
    };
    let rep = falsify(&scn, &opts, &quiet).unwrap();
    assert!(
        rep.worst.left_envelope && rep.worst.robustness < 0.0,
        "{:?}",
        rep.worst
    );
    assert!(rep.evaluations <= opts.budget && rep.evaluations > opts.budget / 2);
    // Deterministic for a seed.
    assert_eq!(falsify(&scn, &opts, &quiet).unwrap(), rep);
}

/// On the certified design with |e1(0)| <= 0.9 rho0 the search finds a worse case
/// than uniform Monte Carlo with the same budget.
#[test]
fn beats_monte_carlo_on_the_certified_design() {
    let scn = scenario::load("paper-second-order-certified").unwrap();
    let opts = FalsifyOptions {
        budget: 200,
        ..FalsifyOptions::default()
    };
    let rep = falsify(&scn, &opts, &quiet).unwrap();
    eprintln!(
        "falsify J_peak {} exit {:?} ({:?}), Monte Carlo {} exit {:?} ({} exits)",
        rep.worst.j_peak,
        rep.worst.exit_t,
        rep.worst.family,
        rep.monte_carlo.worst.j_peak,
        rep.monte_carlo.worst.exit_t,
        rep.monte_carlo.exits
    );
    assert!(rep.worst.severity > rep.monte_carlo.worst.severity);
    // The search leaves the envelope where 200 uniform runs do not.
    assert!(rep.worst.left_envelope && rep.monte_carlo.exits == 0);
}

/// Falsifies `scn` (controller 0) inside its certified set around [2, -0.3] under
/// `u_max`: no exit, J_peak within the tube's P, the command within the limit.
fn no_exit_inside_certified_set(scn: &Scenario, u_max: f64) {
    // The analysis's scenario: d_eff and the model under mismatch, else `scn`.
    let (eff, _) = crate::analysis::deployed::effective(scn, &scn.controllers[0]).unwrap();
    let d = Design::new(&eff, &scn.controllers[0], scn.initial[0]).unwrap();
    let x0 = [2.0, -0.3];
    let r = certified_set(&eff, &d, x0, u_max).unwrap().radius.unwrap();
    let (e1, e2) = ([x0[0] - r, x0[0] + r], [x0[1] - r, x0[1] + r]);
    let b = command_bound(&eff, &d, (e1[0], e1[1]), (e2[0], e2[1]), None).unwrap();
    let opts = FalsifyOptions {
        budget: 200,
        e1: Some(e1),
        e2: Some(e2),
        ..FalsifyOptions::default()
    };
    let rep = falsify(scn, &opts, &quiet).unwrap();
    assert!(
        !rep.worst.left_envelope && rep.worst.j_peak <= b.peak,
        "{:?} {b:?}",
        rep.worst
    );
    assert!(rep.worst.peak_u <= u_max && b.upper <= u_max * (1.0 + crate::analysis::REL_TOL));
}

/// Where `check` certifies a set under the actuator limit (the certified design with
/// u_max = 9), the search inside that set finds no exit.
#[test]
fn finds_no_exit_inside_a_certified_set() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/paper-second-order-certified.toml"
    ))
    .unwrap()
    .replace("u_max = 6.097", "u_max = 9.0");
    no_exit_inside_certified_set(&Scenario::from_text(&text, "u9.toml").unwrap(), 9.0);
}

/// The shipped design that `check` certifies at u_max = 6.097: no exit inside its set.
#[test]
fn finds_no_exit_inside_the_shipped_certified_set() {
    let scn = scenario::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/examples/paper-second-order-tube-certified.toml"
    ))
    .unwrap();
    no_exit_inside_certified_set(&scn, 6.097);
}

/// The design `check` certifies under a +-10 % inertia mismatch (d_eff) at u_max = 30:
/// the search over its certified set and the box of M finds no exit.
#[test]
fn finds_no_exit_inside_the_certified_set_over_the_uncertainty_box() {
    let scn = scenario::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/deploy/mass-uncertain-certified.toml"
    ))
    .unwrap();
    no_exit_inside_certified_set(&scn, 30.0);
    // The search does move M over its range.
    let rep = falsify(
        &scn,
        &FalsifyOptions {
            budget: 40,
            ..FalsifyOptions::default()
        },
        &quiet,
    )
    .unwrap();
    let ms: Vec<f64> = rep.families.iter().map(|c| c.params[0].1).collect();
    assert!(ms.iter().all(|m| (0.9..=1.1).contains(m)), "{ms:?}");
}

/// The design `check` certifies under saturation (U > u_max, `saturated_envelope`): the
/// search inside its saturated certified set finds no exit and no J_peak above P_sat,
/// while the command does reach the limit.
#[test]
fn finds_no_exit_inside_the_saturated_certified_set() {
    let scn = scenario::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/examples/paper-second-order-saturated-certified.toml"
    ))
    .unwrap();
    let d = Design::new(&scn, &scn.controllers[0], scn.initial[0]).unwrap();
    let x0 = [2.0, -0.3];
    let u_max = 6.097;
    let r = crate::analysis::saturated_set(&scn, &d, x0, u_max)
        .unwrap()
        .radius
        .unwrap();
    let (e1, e2) = ([x0[0] - r, x0[0] + r], [x0[1] - r, x0[1] + r]);
    let p = crate::analysis::saturated_bound(&scn, &d, (e1[0], e1[1]), (e2[0], e2[1]), u_max)
        .unwrap()
        .peak;
    let opts = FalsifyOptions {
        budget: 300,
        e1: Some(e1),
        e2: Some(e2),
        ..FalsifyOptions::default()
    };
    let rep = falsify(&scn, &opts, &quiet).unwrap();
    assert!(
        !rep.worst.left_envelope && rep.worst.j_peak <= p && p < 1.0,
        "{:?} P_sat {p}",
        rep.worst
    );
    assert!(rep.worst.peak_u >= u_max * (1.0 - 1e-9), "{:?}", rep.worst);
}

/// The Monte Carlo with its runs in lanes gives the scalar loop's report, field by
/// field bit for bit (the search is the same in both: its evaluations are one at a
/// time).
#[test]
fn lanes_give_the_scalar_report_bit_for_bit() {
    let mut scn = scenario::load("paper-second-order").unwrap();
    scn.sim.t_end = 2.0;
    let opts = FalsifyOptions {
        controller: Some("ppf".into()),
        budget: 20,
        ..FalsifyOptions::default()
    };
    // One thread for the reference; every path on one thread and on all threads must
    // give its report (the searches are sequential, so their budget caps cut the same
    // evaluations whatever the thread count).
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let want = one.install(|| falsify_on(&scn, &opts, &quiet, Isa::Scalar).unwrap());
    assert_eq!(want.monte_carlo.runs, 20);
    assert!(want.monte_carlo.exits > 0 && want.monte_carlo.exits < 20);
    for isa in [Isa::Scalar, Isa::Sse2, Isa::Avx2, Isa::Avx512] {
        if isa.supported() {
            let got = one.install(|| falsify_on(&scn, &opts, &quiet, isa).unwrap());
            assert_eq!(format!("{got:?}"), format!("{want:?}"), "{isa:?}");
            let got = falsify_on(&scn, &opts, &quiet, isa).unwrap();
            assert_eq!(
                format!("{got:?}"),
                format!("{want:?}"),
                "{isa:?}, all threads"
            );
        }
    }
    // The uniform runs could take lanes (the paper's oscillator, the ideal loop).
    let pb = Problem {
        scn: &scn,
        def: &scn.controllers[1],
        e1: want.e1_box,
        e2: want.e2_box,
        second: true,
        eps: 0.01,
        isa: Isa::Sse2,
    };
    let st = Start {
        x0: [0.1, 0.0],
        params: Vec::new(),
        hold: None,
    };
    let spec = SignalSpec::Random {
        bound: 0.3,
        tau: 0.1,
        seed: 4,
    };
    let law = scn.law(&pb.def.spec, st.x0).unwrap();
    let signal = family::signal_of(&spec, scn.sim.t_end);
    assert!(lane_run_in_box(&scn, &law, &signal, st.x0).is_some());
    // run_all (lanes) and run (scalar) agree on a bang-bang and a multi-sine batch too.
    for fam in [Family::BangBang, Family::MultiSine] {
        let runs: Vec<(Start, SignalSpec)> = (0..9)
            .map(|k| {
                let u: Vec<f64> = (0..fam.dims())
                    .map(|j| ((k * 7 + j * 3) % 10) as f64 / 10.0)
                    .collect();
                let x = Start {
                    x0: [0.1 * k as f64 - 0.4, 0.2],
                    ..st.clone()
                };
                (x, fam.spec(&u, scn.d_max, scn.sim.t_end))
            })
            .collect();
        let lanes = pb.run_all(fam, runs.clone());
        for ((s, spec), got) in runs.into_iter().zip(lanes) {
            let want = pb.run(fam, &s, spec, None);
            assert_eq!(format!("{got:?}"), format!("{want:?}"), "{fam:?}");
        }
    }
}
