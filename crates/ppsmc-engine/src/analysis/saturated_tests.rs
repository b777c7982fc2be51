//! Tests of the saturated loop's certificate against simulation.

use super::*;
use crate::analysis::{Probe, certified_set, command_bound};
use crate::scenario::{self, Scenario};

const U_MAX: f64 = 6.097;
const SINE: &str = "kind = \"sine\"\namplitude = 0.25\nomega = 10.0\nphase = 0.0";

/// The tube-certified example with `edits` applied.
fn variant(edits: &[(&str, &str)]) -> Scenario {
    crate::analysis::command::tests::variant_of(
        "examples/paper-second-order-tube-certified.toml",
        edits,
    )
}

fn design(scn: &Scenario) -> Design {
    Design::new(scn, &scn.controllers[0], scn.initial[0]).unwrap()
}

/// Peak |u_unsat| and J_peak of controller 0 from x0 (the run must complete).
fn simulate(scn: &Scenario, x0: [f64; 2]) -> (f64, f64) {
    let mut rec = (ppsmc_sim::prelude::MetricsAcc::new(0.01), Probe::default());
    let stop = scn.run_into(&scn.controllers[0], x0, &mut rec).unwrap();
    assert!(stop.completed(), "{stop:?}");
    (rec.1.peak_u_unsat, rec.0.finish().j_peak)
}

/// Disturbances with |d| <= 0.25: sines, constants, and bang-bang signals (the worst
/// case for sliding modes) switching early, where the command saturates.
fn disturbances() -> Vec<String> {
    let mut v = vec![
        SINE.to_string(),
        "kind = \"sine\"\namplitude = 0.25\nomega = 3.0\nphase = 3.1".into(),
        "kind = \"sine\"\namplitude = 0.25\nomega = 30.0\nphase = 1.0".into(),
        "kind = \"constant\"\nvalue = 0.25".into(),
        "kind = \"constant\"\nvalue = -0.25".into(),
    ];
    for (times, first) in [("[0.05, 0.3, 1.0]", 0.25), ("[0.1, 0.2, 0.6]", -0.25)] {
        v.push(format!(
            "kind = \"piecewise_constant\"\ntimes = {times}\nlevels = [{first}, {}, {first}, {}]",
            -first, -first
        ));
    }
    v
}

/// With k1 = 6 the unsaturated command reaches U = 7.59 > u_max: the "saturation never
/// acts" certificate fails, the saturated loop's certificate holds, and runs from the
/// saturated certified set's corners under every disturbance saturate (peak |u_unsat|
/// above u_max), keep the envelope and stay below its bound P.
#[test]
fn saturated_certificate_holds_where_saturation_acts() {
    let base = variant(&[("k1 = 3.2704", "k1 = 6.0")]);
    let d = design(&base);
    let x0 = base.initial[0];
    let x = [x0[0], x0[1]];
    assert!(certified_set(&base, &d, x, U_MAX).unwrap().radius.is_none());
    let set = saturated_set(&base, &d, x, U_MAX).unwrap();
    let r = set.radius.expect("certified under saturation");
    let p = saturated_bound(&base, &d, (x[0] - r, x[0] + r), (x[1] - r, x[1] + r), U_MAX)
        .unwrap()
        .peak;
    assert!(r > 0.0 && p < 1.0, "{set:?} {p}");
    let mut saturated_runs = 0;
    for dist in disturbances() {
        let scn = variant(&[("k1 = 3.2704", "k1 = 6.0"), (SINE, &dist)]);
        for (i, j) in [
            (-1.0, -1.0),
            (-1.0, 1.0),
            (1.0, -1.0),
            (1.0, 1.0),
            (0.0, 0.0),
        ] {
            let (u, jp) = simulate(&scn, [x[0] + i * r, x[1] + j * r]);
            assert!(jp <= p, "{dist} {i} {j}: J_peak {jp} > P {p}");
            saturated_runs += usize::from(u > U_MAX);
        }
    }
    eprintln!("saturated runs: {saturated_runs} of 35, r = {r}");
    assert_eq!(saturated_runs, 35, "every run saturates");
}

/// Where saturation never acts (U <= u_max) the saturated tube is the unsaturated one:
/// the same peak to 1e-12.
#[test]
fn saturated_tube_is_the_unsaturated_one_below_the_limit() {
    let scn = variant(&[]);
    let d = design(&scn);
    let x0 = scn.initial[0];
    let b = command_bound(&scn, &d, (x0[0], x0[0]), (x0[1], x0[1]), None).unwrap();
    assert!(b.upper <= U_MAX);
    let s = saturated_bound(&scn, &d, (x0[0], x0[0]), (x0[1], x0[1]), U_MAX).unwrap();
    assert!((s.peak - b.peak).abs() <= 1e-12 * b.peak, "{s:?} {b:?}");
}

/// Without a disturbance the saturated tube is one trajectory: its P is within 1 % of
/// the simulated J_peak of a run that saturates.
#[test]
fn saturated_bound_is_tight_without_disturbance() {
    let scn = variant(&[
        ("k1 = 3.2704", "k1 = 6.0"),
        ("amplitude = 0.25", "amplitude = 0.0"),
    ]);
    let d = design(&scn);
    let x0 = scn.initial[0];
    let s = saturated_bound(&scn, &d, (x0[0], x0[0]), (x0[1], x0[1]), U_MAX).unwrap();
    let (u, jp) = simulate(&scn, [x0[0], x0[1]]);
    assert!(u > U_MAX, "saturates: {u}");
    assert!(jp <= s.peak && s.peak <= jp * 1.01, "{s:?} {jp}");
}

/// The paper's certified design asks for more than u_max on the sliding surface itself
/// (u_eq > u_max early): the saturated tube is not bounded, so nothing is certified,
/// in line with falsify's exits from nearby corners.
#[test]
fn the_paper_design_is_not_certified_under_saturation() {
    let scn = scenario::load("paper-second-order-certified").unwrap();
    let d = design(&scn);
    let x0 = scn.initial[0];
    let s = saturated_set(&scn, &d, [x0[0], x0[1]], U_MAX).unwrap();
    assert!(s.radius.is_none() && !s.at_point.certified(), "{s:?}");
}
