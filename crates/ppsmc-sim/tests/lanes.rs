//! The lane simulator against the scalar loop, bit for bit: random batches of 4 and 8
//! runs (random x0, sine or constant disturbances, plant parameters, gains, c, PPF),
//! the three second-order laws, Euler and RK4, on every instruction-set path this CPU
//! runs; the batches include runs that leave the envelope (the barrier law stops
//! there) at different steps and partial batches. The metrics (`MetricsAcc`,
//! `StepAcc`) and the stop of each lane must print exactly as the scalar loop's, and a
//! traced lane's rows must be the scalar trace's bits.

mod common;

use ppsmc_core::prelude::*;
use ppsmc_sim::lanes::{
    Batch, Isa, LaneMetrics, LaneRun, LaneSignal, LaneStep, simulate_lanes, simulate_lanes_into,
};
use ppsmc_sim::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_run(rng: &mut ChaCha8Rng, kind: LawKind, sine: bool, wild: bool) -> LaneRun {
    let rho_inf = rng.random_range(0.2..0.5);
    let rho0 = rho_inf + rng.random_range(1.0..2.5);
    let law = common::random_law(rng, kind, rho0, rho_inf);
    // Wild runs: a large disturbance and a start near the boundary moving out.
    let amp = if wild {
        rng.random_range(2.0..20.0)
    } else {
        rng.random_range(0.0..0.5)
    };
    let signal = if sine {
        LaneSignal::Sine(Sine {
            amplitude: amp,
            omega: rng.random_range(1.0..30.0),
            phase: rng.random_range(0.0..std::f64::consts::TAU),
        })
    } else {
        LaneSignal::Constant(amp * if rng.random_bool(0.5) { 1.0 } else { -1.0 })
    };
    let r = if wild {
        0.97
    } else {
        rng.random_range(-0.9..0.9)
    };
    let e1: f64 = r * rho0;
    let e2 = if wild {
        e1.signum() * 2.0
    } else {
        rng.random_range(-1.0..1.0)
    };
    LaneRun {
        plant: OscillatorPlant::new(rng.random_range(1.0..3.0), rng.random_range(0.0..0.5))
            .unwrap(),
        law,
        signal,
        x0: [e1, e2],
    }
}

type Acc = (MetricsAcc, StepAcc);

fn rho_inf(run: &LaneRun) -> f64 {
    match &run.law {
        Law::PpfAsWritten(l) => l.ppf().rho_inf(),
        Law::NonPpf(l) => l.ppf().rho_inf(),
        Law::PpfBarrier(l) => l.ppf().rho_inf(),
        Law::FirstOrderPpf(l) => l.ppf().rho_inf(),
    }
}

fn acc(run: &LaneRun) -> Acc {
    (MetricsAcc::new(0.01), StepAcc::new(rho_inf(run)))
}

fn report((m, s): Acc, stop: &Stop) -> String {
    format!("{:?} {:?} {stop:?}", m.finish(), s.finish())
}

fn check<const N: usize>(seed: u64, kind: LawKind, integrator: Integrator) -> usize {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let sine = rng.random_bool(0.8);
    let live = if rng.random_bool(0.25) {
        rng.random_range(1..N)
    } else {
        N
    };
    let runs: Vec<LaneRun> = (0..live)
        .map(|_| {
            let wild = rng.random_bool(0.3);
            random_run(&mut rng, kind, sine, wild)
        })
        .collect();
    let cfg = SimConfig {
        t_end: 1.5,
        dt: 1e-3,
        integrator,
    };
    let batch = Batch::<N>::new(&runs, &cfg).expect("one shape");
    let want: Vec<String> = runs
        .iter()
        .map(|r| {
            let mut a = acc(r);
            let stop = r.simulate_scalar(&cfg, &mut a);
            report(a, &stop)
        })
        .collect();
    let mut early = 0;
    for isa in Isa::ALL.into_iter().filter(|i| i.supported()) {
        let mut recs: Vec<Acc> = runs.iter().map(acc).collect();
        let stops = simulate_lanes(isa, &batch, &mut recs);
        for (l, a) in recs.into_iter().enumerate() {
            let got = report(a, &stops[l]);
            assert_eq!(
                got, want[l],
                "seed {seed} {kind:?} {integrator:?} {isa:?} lane {l}"
            );
            early += usize::from(!stops[l].completed());
        }
        // The structure-of-arrays accumulators give the same bits.
        let ri: [f64; N] = core::array::from_fn(|l| runs.get(l).map_or(0.3, rho_inf));
        let mut soa = (LaneMetrics::<N>::new([0.01; N]), LaneStep::<N>::new(ri));
        let stops = simulate_lanes_into(isa, &batch, &mut soa);
        let (m, s) = (soa.0.finish(), soa.1.finish());
        for l in 0..live {
            let got = format!("{:?} {:?} {:?}", m[l], s[l], stops[l]);
            assert_eq!(
                got, want[l],
                "seed {seed} {kind:?} {integrator:?} {isa:?} SoA lane {l}"
            );
        }
    }
    early
}

#[test]
fn lanes_equal_the_scalar_loop_on_every_path() {
    let mut early = 0;
    let mut seed = 0;
    for kind in [LawKind::PpfAsWritten, LawKind::NonPpf, LawKind::PpfBarrier] {
        for integrator in [Integrator::Euler, Integrator::Rk4] {
            for _ in 0..3 {
                seed += 1;
                early += check::<4>(seed, kind, integrator);
                early += check::<8>(seed + 100, kind, integrator);
            }
        }
    }
    // Some runs stopped early (the barrier law at the envelope), at different steps.
    assert!(early > 0, "no run stopped early");
}

/// 16 lanes on AVX-512F (`simulate_wide_avx512`: Euler, the disturbance read in lanes)
/// against the scalar loop, bit for bit, full and partial batches of the three laws;
/// on a CPU without AVX-512F, and for an RK4 batch, it runs nothing and says so. In a
/// thread with a large stack: the unoptimised 16-lane loop's frame overflows a test
/// thread's 2 MiB (`ppsmc bench` runs its 16-lane case in optimised builds only).
#[test]
fn sixteen_lanes_on_avx512_equal_the_scalar_loop() {
    std::thread::Builder::new()
        .stack_size(256 << 20)
        .spawn(sixteen_lanes)
        .unwrap()
        .join()
        .unwrap();
}

fn sixteen_lanes() {
    let mut rng = ChaCha8Rng::seed_from_u64(1616);
    let mut ran = 0;
    for kind in [LawKind::PpfAsWritten, LawKind::NonPpf, LawKind::PpfBarrier] {
        for live in [16, 11] {
            let sine = live == 16;
            let runs: Vec<LaneRun> = (0..live)
                .map(|_| {
                    let wild = rng.random_bool(0.3);
                    random_run(&mut rng, kind, sine, wild)
                })
                .collect();
            let mut cfg = SimConfig {
                t_end: 1.5,
                dt: 1e-3,
                integrator: Integrator::Rk4,
            };
            let rk4 = Batch::<16>::new(&runs, &cfg).expect("one shape");
            let mut soa = LaneMetrics::<16>::new([0.01; 16]);
            assert!(ppsmc_sim::lanes::simulate_wide_avx512(&rk4, &mut soa).is_none());
            cfg.integrator = Integrator::Euler;
            let batch = Batch::<16>::new(&runs, &cfg).expect("one shape");
            let ri: [f64; 16] = core::array::from_fn(|l| runs.get(l).map_or(0.3, rho_inf));
            let mut soa = (LaneMetrics::<16>::new([0.01; 16]), LaneStep::<16>::new(ri));
            let Some(stops) = ppsmc_sim::lanes::simulate_wide_avx512(&batch, &mut soa) else {
                assert!(!Isa::Avx512.supported(), "AVX-512F here, but nothing ran");
                eprintln!("no AVX-512F on this CPU: the 16-lane path is not tested here");
                return;
            };
            let (m, s) = (soa.0.finish(), soa.1.finish());
            for (l, r) in runs.iter().enumerate() {
                let mut a = acc(r);
                let stop = r.simulate_scalar(&cfg, &mut a);
                let got = format!("{:?} {:?} {:?}", m[l], s[l], stops[l]);
                assert_eq!(got, report(a, &stop), "{kind:?} live {live} lane {l}");
                ran += 1;
            }
        }
    }
    assert_eq!(ran, 3 * (16 + 11));
}

#[test]
fn a_traced_lane_has_the_scalar_trace() {
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    for kind in [LawKind::PpfAsWritten, LawKind::PpfBarrier] {
        let runs: Vec<LaneRun> = (0..4)
            .map(|i| random_run(&mut rng, kind, true, i == 2))
            .collect();
        let cfg = SimConfig {
            t_end: 1.0,
            dt: 1e-3,
            integrator: Integrator::Rk4,
        };
        let batch = Batch::<4>::new(&runs, &cfg).unwrap();
        let isa = if Isa::Avx2.supported() {
            Isa::Avx2
        } else {
            Isa::Sse2
        };
        let mut lanes: Vec<Trace> = vec![Trace::default(); 4];
        let stops = simulate_lanes(isa, &batch, &mut lanes);
        for (l, r) in runs.iter().enumerate() {
            let mut t = Trace::default();
            let stop = r.simulate_scalar(&cfg, &mut t);
            assert_eq!(format!("{stop:?}"), format!("{:?}", stops[l]));
            assert_eq!(t.len(), lanes[l].len());
            for (a, b) in t.u.iter().zip(&lanes[l].u) {
                assert_eq!(a.to_bits(), b.to_bits());
            }
            for (a, b) in t.e1.iter().zip(&lanes[l].e1) {
                assert_eq!(a.to_bits(), b.to_bits());
            }
        }
    }
}

#[test]
fn isa_names_are_checked() {
    assert!(matches!(
        Isa::parse("avx9"),
        Err(ppsmc_sim::lanes::IsaError::Unknown(_))
    ));
    assert_eq!(Isa::parse("scalar"), Ok(Isa::Scalar));
    assert_eq!(Isa::parse("sse2"), Ok(Isa::Sse2));
    for i in Isa::ALL {
        assert_eq!(Isa::parse(i.name()).is_ok(), i.supported(), "{i:?}");
    }
}

/// The one-run loop's AVX2 copy (`Recorder::WIDE`, the online metrics) against its
/// baseline copy, bit for bit: random runs of the three laws (one in four started near
/// the boundary and driven out, so that some stop early), Euler and RK4, with the
/// disturbance as a `Signal` and as a `Sine`.
#[test]
fn the_one_run_loop_gives_the_same_bits_on_every_path() {
    use ppsmc_sim::simulate::simulate_into_on;
    let paths: Vec<Isa> = [Isa::Avx2, Isa::Avx512]
        .into_iter()
        .filter(|i| i.supported())
        .collect();
    if paths.is_empty() {
        eprintln!("no AVX2 here: only the baseline copy of the one-run loop runs");
    }
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let mut early = 0;
    for kind in [LawKind::PpfAsWritten, LawKind::NonPpf, LawKind::PpfBarrier] {
        for integrator in [Integrator::Euler, Integrator::Rk4] {
            for i in 0..4 {
                let run = random_run(&mut rng, kind, i % 2 == 0, i == 3).any();
                let cfg = SimConfig {
                    t_end: 1.5,
                    dt: 1e-3,
                    integrator,
                };
                let one = |isa: Isa, sine: bool| {
                    let mut m = MetricsAcc::new(0.01);
                    let stop = match run.signal.as_sine() {
                        Some(s) if sine => {
                            simulate_into_on(isa, &run.plant, &run.law, &s, run.x0, &cfg, &mut m)
                        }
                        _ => simulate_into_on(
                            isa,
                            &run.plant,
                            &run.law,
                            &run.signal,
                            run.x0,
                            &cfg,
                            &mut m,
                        ),
                    };
                    (format!("{:?} {stop:?}", m.finish()), stop.completed())
                };
                for sine in [false, true] {
                    let (want, done) = one(Isa::Sse2, sine);
                    early += usize::from(!done);
                    for &isa in &paths {
                        assert_eq!(
                            one(isa, sine).0,
                            want,
                            "{kind:?} {integrator:?} {isa:?} run {i}"
                        );
                    }
                }
            }
        }
    }
    assert!(
        early > 0,
        "no run left the envelope: the test misses the early stops"
    );
}
