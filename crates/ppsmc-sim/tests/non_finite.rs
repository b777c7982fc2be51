//! A state that overflows ends the run the same way whether the loop tests it after the
//! step (any controller) or leaves the test to a law that refuses non-finite
//! measurements (`Controller::REJECTS_NON_FINITE`, the built-in laws).

use ppsmc_core::prelude::*;
use ppsmc_sim::prelude::*;

/// A controller that forwards to a law but does not declare that it refuses non-finite
/// measurements, so the loop tests the state after every step itself.
struct Plain<C>(C);

impl<C: Controller<f64>> Controller<f64> for Plain<C> {
    fn step(
        &self,
        state: &mut LawState<f64>,
        m: &Measurement<f64>,
    ) -> Result<ControlOutput<f64>, StepError> {
        self.0.step(state, m)
    }
}

/// Counts the recorder calls at the end of a run.
#[derive(Default)]
struct Ends {
    exits: usize,
    stops: usize,
}

impl Recorder for Ends {
    fn record(&mut self, _row: &Row) {}
    fn exit(&mut self, _exit: &Exit) {
        self.exits += 1;
    }
    fn stopped(&mut self, _stop: &Stop) {
        self.stops += 1;
    }
}

fn run<C: Controller<f64>>(
    law: &C,
    plant: &impl Plant,
    x0: State,
    integrator: Integrator,
) -> (Stop, Trace, Ends) {
    let cfg = SimConfig {
        integrator,
        ..SimConfig::default()
    };
    let mut rec = (Trace::default(), Ends::default());
    let stop = simulate_signal_into(plant, law, &Signal::paper(), x0, &cfg, &mut rec);
    (stop, rec.0, rec.1)
}

#[test]
fn an_overflowing_state_stops_the_run_where_the_loops_own_test_stops_it() {
    const { assert!(<Law<f64, ExpPpf<f64>> as Controller<f64>>::REJECTS_NON_FINITE) };
    const { assert!(!<Plain<Law<f64, ExpPpf<f64>>> as Controller<f64>>::REJECTS_NON_FINITE) };
    let law = ppsmc_core::paper::law::<f64>(LawKind::NonPpf).unwrap();
    // f = -c e2 cancels the law's -c e2, so the command stays finite while
    // e1 = 1.79e308 grows by about dt e2 = 1e304 a step until it overflows (after
    // about 70 steps); s = e2 + c e1 stays below the largest f64.
    let plant = FnPlant::new(Order::Second, |_t: f64, x: &State| (-0.8 * x[1], 1.0));
    let x0 = [1.79e308, 1e307];
    for integrator in [Integrator::Euler, Integrator::Rk4] {
        let (stop, trace, ends) = run(&law, &plant, x0, integrator);
        let (stop_p, trace_p, ends_p) = run(&Plain(law), &plant, x0, integrator);
        let Stop::NonFinite { t } = stop else {
            panic!("{integrator:?}: expected a non-finite stop, got {stop:?}");
        };
        assert!(
            (0.01..0.2).contains(&t),
            "{integrator:?}: stopped at t = {t}"
        );
        assert_eq!(stop, stop_p, "{integrator:?}");
        assert_eq!(trace, trace_p, "{integrator:?}");
        // The stop at a non-finite state is not told to the recorder, either way.
        assert_eq!((ends.exits, ends.stops), (0, 0), "{integrator:?}");
        assert_eq!((ends_p.exits, ends_p.stops), (0, 0), "{integrator:?}");
        let rows: Vec<Row> = trace.rows().collect();
        let last = rows.last().expect("rows before the stop");
        assert_eq!(
            last.t + 1e-3,
            t,
            "{integrator:?}: the stop is one step after the last row"
        );
        assert!(rows.iter().all(|r| r.e1.is_finite() && r.u.is_finite()));
    }
}

#[test]
fn a_model_that_overflows_at_a_finite_state_ends_the_run_the_same_way_either_way() {
    let law = ppsmc_core::paper::law::<f64>(LawKind::NonPpf).unwrap();
    // f overflows once t > 0.05 while the state stays finite: the law refuses the
    // measurement (a non-finite input), and the recorder is told the stop.
    let plant = FnPlant::new(Order::Second, |t: f64, x: &State| {
        (if t > 0.05 { f64::MAX * 2.0 } else { -x[0] }, 1.0)
    });
    for integrator in [Integrator::Euler, Integrator::Rk4] {
        let (stop, trace, ends) = run(&law, &plant, ppsmc_core::paper::E0, integrator);
        let (stop_p, trace_p, ends_p) = run(&Plain(law), &plant, ppsmc_core::paper::E0, integrator);
        let Stop::NonFinite { t } = stop else {
            panic!("{integrator:?}: expected a non-finite stop, got {stop:?}");
        };
        assert!(
            (t - 0.051).abs() < 1e-12,
            "{integrator:?}: stopped at t = {t}"
        );
        assert_eq!(stop, stop_p);
        assert_eq!(trace, trace_p);
        // Euler meets the overflow in the model at t = 0.051 (told to the recorder);
        // RK4 already in its stage at t = 0.0505 of the step from 0.05, which makes the
        // new state non-finite (not told).
        let told = usize::from(integrator == Integrator::Euler);
        assert_eq!((ends.exits, ends.stops), (0, told), "{integrator:?}");
        assert_eq!((ends_p.exits, ends_p.stops), (0, told), "{integrator:?}");
    }
}
