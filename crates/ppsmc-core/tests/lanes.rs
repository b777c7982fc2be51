//! The lane step of the second-order laws against the scalar laws, bit for bit: N = 4
//! and 8 lanes of random laws (every sign function, both inner laws, with and without
//! saturation, random PPFs) stepped on a time grid (the PPF memo's fast path and its
//! anchors) over random states: inside, near and outside the envelope, inside and
//! around the tube |s| = eps, far out (saturated), and non-finite inputs.

#![allow(clippy::needless_range_loop)]

use ppsmc_core::lanes::F64x;
use ppsmc_core::lanes::law::{LaneLaw, LaneMeasurement};
use ppsmc_core::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_law(
    rng: &mut ChaCha8Rng,
    kind: LawKind,
    sign: u8,
    gauss: bool,
    sat: bool,
) -> Law<f64, ExpPpf<f64>> {
    let rho_inf = rng.random_range(0.1..0.5);
    let ppf = ExpPpf::new(ExpPpfConfig {
        rho0: rho_inf + rng.random_range(0.5..3.0),
        rho_inf,
        lambda: rng.random_range(0.3..3.0),
    })
    .unwrap();
    let eps0 = rng.random_range(0.1..0.5);
    let inner = if gauss {
        InnerLaw::Gaussian {
            lambda: rng.random_range(0.2..2.0),
        }
    } else {
        InnerLaw::MixedPower {
            a: rng.random_range(0.0..1.0),
            b: rng.random_range(0.1..1.0),
            alpha: rng.random_range(1.1..2.5),
        }
    };
    let gain = HybridGainConfig {
        k0: rng.random_range(0.1..2.0),
        k1: rng.random_range(0.0..2.0),
        gamma: rng.random_range(0.2..0.9),
        eps0,
        // A wide tube sometimes, so that z = s^2 passes 1/512 inside it.
        eps: if rng.random_bool(0.3) {
            eps0
        } else {
            rng.random_range(0.001..0.05)
        },
        inner,
    };
    let delta = rng.random_range(0.001..0.1);
    let sign = match sign {
        0 => SignFn::Hard,
        1 => SignFn::Smooth { delta },
        2 => SignFn::Saturation { delta },
        _ => SignFn::Tanh { delta },
    };
    let lc = LawConfig::new(gain)
        .with_sign(sign)
        .with_u_max(sat.then(|| rng.random_range(0.5..8.0)));
    Law::new(kind, ppf, rng.random_range(0.3..4.0), lc).unwrap()
}

fn ppf_of(law: &Law<f64, ExpPpf<f64>>) -> ExpPpf<f64> {
    match law {
        Law::PpfAsWritten(l) => *l.ppf(),
        Law::NonPpf(l) => *l.ppf(),
        Law::PpfBarrier(l) => *l.ppf(),
        Law::FirstOrderPpf(l) => *l.ppf(),
    }
}

/// A random e1 relative to rho: inside, just inside the boundary, outside, tiny.
fn random_ratio(rng: &mut ChaCha8Rng) -> f64 {
    let s = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
    s * match rng.random_range(0..6) {
        0 => rng.random_range(0.0..0.5),
        1 => rng.random_range(0.5..1.0),
        2 => 1.0 - 10f64.powf(-rng.random_range(1.0..15.0)),
        3 => rng.random_range(1.0..1.5),
        4 => 10f64.powf(-rng.random_range(1.0..12.0)),
        _ => rng.random_range(0.0..0.01),
    }
}

fn bits(x: f64) -> u64 {
    x.to_bits()
}

fn check<const N: usize>(seed: u64, kind: LawKind, sign: u8, gauss: bool, sat: bool) -> usize {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let laws: [Law<f64, ExpPpf<f64>>; N] =
        core::array::from_fn(|_| random_law(&mut rng, kind, sign, gauss, sat));
    let (lane_law, mut lane_ppf) = LaneLaw::new(&laws).expect("one shape");
    let mut states = [LawState::default(); N];
    let dt = 1e-3;
    let mut compared = 0;
    for k in 0..300 {
        let t = k as f64 * dt;
        let mut m = LaneMeasurement {
            t,
            e1: F64x([0.0; N]),
            e2: F64x([0.0; N]),
            f: F64x([0.0; N]),
            g: F64x([1.0; N]),
        };
        for l in 0..N {
            let rho = ppf_of(&laws[l]).rho(t);
            let e1 = rho * random_ratio(&mut rng);
            let c = match &laws[l] {
                Law::PpfAsWritten(x) => x.c() / rho,
                Law::NonPpf(x) => x.c(),
                Law::PpfBarrier(x) => x.c(),
                Law::FirstOrderPpf(_) => 1.0,
            };
            // e2 so that s = e2 + c (e1 or xi) lands near the tube's edge, or anywhere.
            let e2 = match rng.random_range(0..4) {
                0 => -c * e1 + rng.random_range(-0.05..0.05),
                1 => rng.random_range(-0.5..0.5),
                2 => rng.random_range(-50.0..50.0),
                _ => -c * e1,
            };
            m.e1.set(l, e1);
            m.e2.set(l, e2);
            m.f.set(l, rng.random_range(-5.0..5.0));
            match rng.random_range(0..200) {
                0 => m.g.set(l, 1e-12),
                1 => m.e2.set(l, f64::NAN),
                2 => m.f.set(l, f64::INFINITY),
                // An input gain other than 1 half the time, so that u = num / g is compared too.
                3..100 => m.g.set(l, rng.random_range(0.2..5.0)),
                _ => {}
            }
        }
        let out = lane_law.step(&mut lane_ppf, &m);
        for l in 0..N {
            let sm = Measurement {
                t,
                e1: m.e1.lane(l),
                e2: m.e2.lane(l),
                f: m.f.lane(l),
                g: m.g.lane(l),
            };
            // The scalar memo must see every call, as the lane memo does.
            let r = laws[l].step(&mut states[l], &sm);
            if matches!(
                r,
                Err(StepError::NonFiniteInput | StepError::InputGainTooSmall { .. })
            ) {
                // Keep the scalar memo in step: a failed input check skips eval_seq.
                let p = ppf_of(&laws[l]);
                let _ = p.eval_seq(&mut states[l].ppf, t);
            }
            match (r, lane_law.error(&m, &out, l)) {
                (Ok(o), None) => {
                    let ctx = format!("seed {seed} {kind:?} step {k} lane {l}: {sm:?}");
                    assert_eq!(bits(o.u), bits(out.u.lane(l)), "u {ctx}");
                    assert_eq!(bits(o.u_unsat), bits(out.u_unsat.lane(l)), "u_unsat {ctx}");
                    assert_eq!(bits(o.s), bits(out.s.lane(l)), "s {ctx}");
                    assert_eq!(bits(o.rho), bits(out.rho.lane(l)), "rho {ctx}");
                    assert_eq!(bits(o.rho_dot), bits(out.rho_dot.lane(l)), "rho' {ctx}");
                    assert_eq!(bits(o.gain), bits(out.gain.lane(l)), "gain {ctx}");
                    assert_eq!(o.region == Region::Inner, out.inner.test(l), "region {ctx}");
                    assert_eq!(o.saturated, out.saturated.test(l), "sat {ctx}");
                    if let Some(xi) = o.xi {
                        assert_eq!(bits(xi), bits(out.xi.lane(l)), "xi {ctx}");
                    }
                    compared += 1;
                }
                (Err(a), Some(b)) => assert_eq!(a, b, "seed {seed} step {k} lane {l}"),
                (a, b) => panic!("seed {seed} step {k} lane {l}: scalar {a:?}, lanes {b:?}"),
            }
        }
    }
    compared
}

#[test]
fn every_lane_equals_the_scalar_law_bit_for_bit() {
    let mut seed = 0;
    let mut total = 0;
    for kind in [LawKind::PpfAsWritten, LawKind::NonPpf, LawKind::PpfBarrier] {
        for sign in 0..4 {
            for gauss in [true, false] {
                for sat in [true, false] {
                    seed += 1;
                    total += check::<4>(seed, kind, sign, gauss, sat);
                    total += check::<8>(seed + 1000, kind, sign, gauss, sat);
                }
            }
        }
    }
    // 48 configurations x 12 lanes x 300 steps, most of them successful steps.
    assert!(total > 100_000, "{total} steps compared");
}

#[test]
fn laws_of_different_shapes_do_not_share_lanes() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let a = random_law(&mut rng, LawKind::NonPpf, 1, true, true);
    let b = random_law(&mut rng, LawKind::NonPpf, 2, true, true);
    let c = random_law(&mut rng, LawKind::PpfBarrier, 1, true, true);
    assert!(LaneLaw::new(&[a, a, a, b]).is_none());
    assert!(LaneLaw::new(&[a, c, a, a]).is_none());
    assert!(LaneLaw::new(&[a, a, a, a]).is_some());
}
