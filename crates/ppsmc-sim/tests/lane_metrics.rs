//! `LaneMetrics` against one scalar `MetricsAcc` per lane fed the same rows, for any
//! caller: lanes that are not recorded at the first call, that miss calls and come
//! back, that exit and stop (and are not recorded after), rows inside and outside the
//! envelope, saturated or not. The simulator's loop only drops lanes (tests/lanes.rs);
//! this covers the rest of the recorder's contract. Bit for bit: the Debug text of the
//! metrics must be equal.
use ppsmc_core::lanes::law::LaneOutput;
use ppsmc_core::lanes::{F64x, Mask};
use ppsmc_sim::lanes::{LaneMetrics, LaneRecorder, LaneRows};
use ppsmc_sim::metrics::MetricsAcc;
use ppsmc_sim::prelude::{Exit, Recorder, Stop};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const N: usize = 4;

fn lanes(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> F64x<N> {
    F64x(core::array::from_fn(|_| rng.random_range(lo..hi)))
}

fn mask(rng: &mut ChaCha8Rng, p: f64) -> Mask<N> {
    let mut m = Mask::splat(false);
    for l in 0..N {
        m.set(l, rng.random_bool(p));
    }
    m
}

/// One random sequence of calls; `regular`: every lane recorded from the first call
/// until it ends (the simulator's pattern), else lanes come and go at random; `walk`:
/// |e1|/rho a random walk per lane (long stretches outside the envelope, entered and
/// left many times), else drawn afresh at every row.
fn compare(seed: u64, regular: bool, walk: bool) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let eps = [0.01, 0.02, 0.05, 0.1];
    let mut soa = LaneMetrics::<N>::new(eps);
    let mut one: Vec<MetricsAcc> = eps.iter().map(|&e| MetricsAcc::new(e)).collect();
    let mut ended = [false; N];
    let dt = 1e-3;
    let mut walked = lanes(&mut rng, 0.8, 1.2);
    for k in 0..400 {
        let t = k as f64 * dt;
        let rho = lanes(&mut rng, 0.5, 1.0);
        // |e1| up to 1.2 rho: some rows outside the envelope.
        let ratio = if walk {
            walked = (walked + lanes(&mut rng, -0.05, 0.05))
                .max(F64x::splat(0.7))
                .min(F64x::splat(1.3));
            walked
        } else {
            lanes(&mut rng, -1.2, 1.2)
        };
        let x = [ratio * rho, lanes(&mut rng, -1.0, 1.0)];
        let u = lanes(&mut rng, -5.0, 5.0);
        let out = LaneOutput {
            u,
            u_unsat: u,
            s: lanes(&mut rng, -0.2, 0.2),
            xi: F64x::splat(0.0),
            rho,
            rho_dot: F64x::splat(0.0),
            gain: F64x::splat(1.0),
            inner: mask(&mut rng, 0.5),
            saturated: mask(&mut rng, 0.3),
            fail: Mask::splat(false),
        };
        let mut active = if regular {
            Mask::splat(true)
        } else {
            mask(&mut rng, 0.7)
        };
        for (l, e) in ended.iter_mut().enumerate() {
            if *e {
                active.set(l, false);
            } else if k > 50 && rng.random_bool(0.005) {
                // Ends as a refused step does: an exit sample, then the stop.
                let exit = Exit {
                    t,
                    x: [x[0].lane(l), x[1].lane(l)],
                    rho: rho.lane(l),
                    d: 0.0,
                };
                let stop = Stop::EnvelopeLeft { t, ratio: 1.5 };
                soa.exit(l, &exit);
                soa.stopped(l, &stop);
                one[l].exit(&exit);
                one[l].stopped(&stop);
                *e = true;
                active.set(l, false);
            } else if regular && k > 50 && rng.random_bool(0.003) {
                // Ends without a call (a non-finite state): no longer recorded.
                *e = true;
                active.set(l, false);
            }
        }
        let rows = LaneRows {
            t,
            x: &x,
            out: &out,
            has_xi: false,
            d: F64x::splat(0.0),
        };
        soa.record(&rows, active);
        for (l, a) in one.iter_mut().enumerate() {
            if active.test(l) {
                a.record(&rows.row(l));
            }
        }
    }
    let got = soa.finish();
    for (l, (m, a)) in got.iter().zip(one).enumerate() {
        assert_eq!(
            format!("{m:?}"),
            format!("{:?}", a.finish()),
            "seed {seed} regular {regular} lane {l}"
        );
    }
}

#[test]
fn lane_metrics_equal_scalar_accumulators_for_any_caller() {
    for seed in 0..40 {
        for walk in [false, true] {
            compare(seed, true, walk);
            compare(seed, false, walk);
        }
    }
}
