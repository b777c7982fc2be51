//! Lanes whose disturbances are not all sines or all constants (random signals,
//! bang-bang piecewise constants, sums of sines, sines and constants mixed): each lane
//! reads its own signal with the scalar loop's reader, and its metrics, step response
//! and stop must print exactly as 8 scalar runs' (every instruction-set path this CPU
//! runs, Euler and RK4, the three second-order laws, runs that leave the envelope).

mod common;

use ppsmc_core::prelude::*;
use ppsmc_sim::lanes::{
    Batch, Isa, LaneMetrics, LaneRun, LaneStep, simulate_lanes, simulate_lanes_into,
};
use ppsmc_sim::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const N: usize = 8;
const T_END: f64 = 1.5;

/// Lane l's disturbance: random, bang-bang, multi-sine, sine, constant, step in turn.
fn signal(rng: &mut ChaCha8Rng, l: usize, amp: f64) -> Signal {
    match l % 6 {
        0 => Signal::Random(RandomSignal::new(
            amp,
            rng.random_range(0.05..0.45),
            T_END,
            rng.random(),
        )),
        1 => {
            let mut t = 0.0;
            let times: Vec<f64> = (0..11)
                .map(|_| {
                    t += rng.random_range(0.02..0.3);
                    t
                })
                .collect();
            let levels = (0..12)
                .map(|_| if rng.random_bool(0.5) { amp } else { -amp })
                .collect();
            Signal::Piecewise(ppsmc_sim::disturbance::Piecewise { times, levels })
        }
        2 => Signal::Sum(
            (0..3)
                .map(|_| Signal::Sine {
                    amplitude: amp / 3.0,
                    omega: rng.random_range(0.5..40.0),
                    phase: rng.random_range(0.0..std::f64::consts::TAU),
                })
                .collect(),
        ),
        3 => Signal::Sine {
            amplitude: amp,
            omega: rng.random_range(1.0..30.0),
            phase: rng.random_range(0.0..std::f64::consts::TAU),
        },
        4 => Signal::Constant(-amp),
        _ => Signal::Step {
            t0: rng.random_range(0.1..1.0),
            before: amp,
            after: -amp,
        },
    }
}

fn run(rng: &mut ChaCha8Rng, kind: LawKind, l: usize) -> LaneRun<Signal> {
    let rho0 = rng.random_range(1.2..2.5);
    let law = common::random_law(rng, kind, rho0, 0.3);
    // One run in four is wild (a large disturbance from near the boundary): the
    // barrier law stops it when it leaves the envelope.
    let wild = rng.random_bool(0.25);
    let amp = if wild {
        15.0
    } else {
        rng.random_range(0.1..0.6)
    };
    let e1 = if wild {
        1.1
    } else {
        rng.random_range(-0.9..0.9)
    };
    LaneRun {
        plant: OscillatorPlant::new(rng.random_range(1.0..3.0), rng.random_range(0.0..0.5))
            .unwrap(),
        law,
        signal: signal(rng, l, amp),
        x0: [
            e1,
            if wild {
                2.0
            } else {
                rng.random_range(-1.0..1.0)
            },
        ],
    }
}

fn acc() -> (MetricsAcc, StepAcc) {
    (MetricsAcc::new(0.01), StepAcc::new(0.3))
}

/// Checks one batch on every path; returns the runs that stopped early.
fn check(seed: u64, kind: LawKind, integrator: Integrator, live: usize) -> usize {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let runs: Vec<LaneRun<Signal>> = (0..live).map(|l| run(&mut rng, kind, l)).collect();
    let cfg = SimConfig {
        t_end: T_END,
        dt: 1e-3,
        integrator,
    };
    let batch = Batch::<N>::of_signals(&runs, &cfg).expect("one shape");
    assert!(!batch.grid_in_lanes(), "a mix is read lane by lane");
    let want: Vec<String> = runs
        .iter()
        .map(|r| {
            let (mut m, mut s) = acc();
            let stop = r.simulate_scalar(&cfg, &mut (&mut m, &mut s));
            format!("{:?} {:?} {stop:?}", m.finish(), s.finish())
        })
        .collect();
    // The runs differ from one another (so equal reports mean equal lanes).
    assert!(want.windows(2).all(|w| w[0] != w[1]), "{want:?}");
    let mut early = 0;
    for isa in Isa::ALL.into_iter().filter(|i| i.supported()) {
        let mut recs: Vec<(MetricsAcc, StepAcc)> = runs.iter().map(|_| acc()).collect();
        let stops = simulate_lanes(isa, &batch, &mut recs);
        for (l, (m, s)) in recs.into_iter().enumerate() {
            let got = format!("{:?} {:?} {:?}", m.finish(), s.finish(), stops[l]);
            assert_eq!(
                got, want[l],
                "seed {seed} {kind:?} {integrator:?} {isa:?} lane {l}"
            );
        }
        let mut soa = (
            LaneMetrics::<N>::new([0.01; N]),
            LaneStep::<N>::new([0.3; N]),
        );
        let stops = simulate_lanes_into(isa, &batch, &mut soa);
        let (m, s) = (soa.0.finish(), soa.1.finish());
        for l in 0..live {
            let got = format!("{:?} {:?} {:?}", m[l], s[l], stops[l]);
            assert_eq!(
                got, want[l],
                "SoA seed {seed} {kind:?} {integrator:?} {isa:?} lane {l}"
            );
            early += usize::from(!stops[l].completed());
        }
    }
    early
}

#[test]
fn per_lane_signals_equal_eight_scalar_runs_bit_for_bit() {
    let mut early = 0;
    for (seed, kind) in [
        (1, LawKind::PpfBarrier),
        (2, LawKind::PpfAsWritten),
        (3, LawKind::NonPpf),
        (4, LawKind::PpfBarrier),
    ] {
        for integrator in [Integrator::Euler, Integrator::Rk4] {
            early += check(seed, kind, integrator, N);
        }
    }
    // A partial batch (the lanes past the live ones are not recorded).
    early += check(9, LawKind::PpfBarrier, Integrator::Rk4, 5);
    // Some barrier runs left the envelope early, so idle lanes were exercised.
    assert!(early > 0, "no run stopped early");
}

#[test]
fn all_sines_or_all_constants_stay_in_lanes() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let cfg = SimConfig::default();
    let mk = |rng: &mut ChaCha8Rng, l| {
        let mut r = run(rng, LawKind::NonPpf, 3);
        if l % 2 == 1 {
            r.signal = Signal::Constant(0.1);
        }
        r
    };
    let sines: Vec<LaneRun<Signal>> = (0..N).map(|_| run(&mut rng, LawKind::NonPpf, 3)).collect();
    assert!(
        Batch::<N>::of_signals(&sines, &cfg)
            .unwrap()
            .grid_in_lanes()
    );
    let mixed: Vec<LaneRun<Signal>> = (0..N).map(|l| mk(&mut rng, l)).collect();
    assert!(
        !Batch::<N>::of_signals(&mixed, &cfg)
            .unwrap()
            .grid_in_lanes()
    );
}
