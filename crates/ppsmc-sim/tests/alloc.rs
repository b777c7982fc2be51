//! No allocation in the controller step or the integrator step: a counting global
//! allocator around 10^4 steps of the paper's second-order loop.
//!
//! The counter is per thread, so the test harness (other tests, its output capture)
//! cannot disturb the count of the thread under test.
// A `GlobalAlloc` implementation is `unsafe impl` by definition; it only forwards to
// the system allocator.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::*;
use ppsmc_sim::simulate::advance;

struct Counting;

thread_local! {
    static ALLOCS: Cell<u64> = const { Cell::new(0) };
}

fn bump() {
    // `try_with`: the thread-local may already be gone while a thread shuts down.
    let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: every method forwards to `System` with the caller's arguments unchanged;
// the only addition is a thread-local counter, which does not allocate.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump();
        // SAFETY: forwarded unchanged; the caller upholds `alloc`'s contract.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        bump();
        // SAFETY: as above.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump();
        // SAFETY: as above.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    ALLOCS.with(Cell::get)
}

/// Allocations made by `f` on this thread.
fn count<R>(f: impl FnOnce() -> R) -> (u64, R) {
    let before = allocations();
    let r = f();
    (allocations() - before, r)
}

fn paper_law(kind: LawKind) -> Law<f64, ExpPpf<f64>> {
    ppsmc_core::paper::law(kind).unwrap()
}

const KINDS: [LawKind; 3] = [LawKind::NonPpf, LawKind::PpfAsWritten, LawKind::PpfBarrier];

#[test]
fn the_counter_sees_allocations() {
    let (n, v) = count(|| vec![1u8; 64]);
    assert!(n >= 1, "the counting allocator saw {n} allocations");
    drop(v);
}

/// 10^4 controller steps and 10^4 integrator steps, by hand, for each law and integrator.
#[test]
fn controller_and_integrator_steps_do_not_allocate() {
    let plant = OscillatorPlant::new(2.0, 0.15).unwrap();
    let dist = Signal::paper();
    let dt = 1e-3;
    for kind in KINDS {
        let law = paper_law(kind);
        for integrator in [Integrator::Euler, Integrator::Rk4] {
            let (n, (steps, x)) = count(|| {
                let mut st = LawState::default();
                let mut x = [2.0, -0.3];
                let mut steps = 0u32;
                for k in 0..10_000u32 {
                    let t = f64::from(k) * dt;
                    let (f, g) = plant.model(t, &x);
                    let m = Measurement::second_order(t, x[0], x[1]).with_model(f, g);
                    let Ok(out) = law.step(&mut st, &m) else {
                        break;
                    };
                    let d = dist.value(t);
                    x = advance(integrator, &plant, &dist, t, &x, out.u, d, dt);
                    steps += 1;
                }
                (steps, x)
            });
            assert_eq!(steps, 10_000, "{}: the run stopped early", kind.name());
            assert!(x[0].is_finite() && x[1].is_finite());
            assert_eq!(
                n,
                0,
                "{} with {}: {n} allocations in 10^4 steps",
                kind.name(),
                integrator.name()
            );
        }
    }
}

/// The library's own loop, `simulate_into`, with the `Discard` recorder and with the
/// online metrics (whose only heap use is the list of violation intervals).
#[test]
fn simulate_into_does_not_allocate_per_step() {
    let plant = OscillatorPlant::new(2.0, 0.15).unwrap();
    let dist = Signal::paper();
    for kind in KINDS {
        let law = paper_law(kind);
        for integrator in [Integrator::Euler, Integrator::Rk4] {
            let cfg = SimConfig {
                integrator,
                ..SimConfig::default()
            };
            assert_eq!(cfg.steps(), 10_000);
            let (n, stop) =
                count(|| simulate_into(&plant, &law, &dist, [2.0, -0.3], &cfg, &mut Discard));
            assert!(stop.completed(), "{}: {stop:?}", kind.name());
            assert_eq!(
                n,
                0,
                "{} with {} into Discard: {n} allocations",
                kind.name(),
                integrator.name()
            );

            let mut acc = MetricsAcc::new(0.01);
            let (n, _) = count(|| simulate_into(&plant, &law, &dist, [2.0, -0.3], &cfg, &mut acc));
            let m = acc.finish();
            // At most the growth of the violation-interval list (one interval per run
            // here); independent of the number of steps.
            assert!(
                n <= 4,
                "{} with {} into MetricsAcc: {n} allocations ({} violation intervals)",
                kind.name(),
                integrator.name(),
                m.violation_intervals.len()
            );
        }
    }
}
