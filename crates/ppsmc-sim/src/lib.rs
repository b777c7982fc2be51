//! # ppsmc-sim
//!
//! Plants, disturbances, fixed-step integrators, traces and metrics for the controllers
//! of `ppsmc-core`. The simulator uses the core's types directly: it has no copy of any
//! law.
//!
//! ```
//! use ppsmc_sim::prelude::*;
//! use ppsmc_core::prelude::*;
//! let ppf = ExpPpf::new(ExpPpfConfig { rho0: 2.5, rho_inf: 0.35, lambda: 1.4 }).unwrap();
//! let gain = HybridGainConfig { k0: 0.8, k1: 1.6, gamma: 0.7, eps0: 0.3, eps: 0.01,
//!     inner: InnerLaw::Gaussian { lambda: 0.9 } };
//! let law = NonPpf::new(ppf, 0.8, LawConfig::new(gain)).unwrap();
//! let plant = OscillatorPlant::new(2.0, 0.15).unwrap();
//! let run = simulate(&plant, &law, &Signal::paper(), [2.0, -0.3], &SimConfig::default());
//! assert!(run.stop.completed());
//! assert_eq!(run.trace.len(), 10_001);
//! ```

pub mod deployed;
pub mod disturbance;
pub mod lanes;
pub mod metrics;
pub mod plant;
pub mod robot;
pub mod simulate;
pub mod stages;
pub mod step;
pub mod trace;

/// The items most runs need.
pub mod prelude {
    pub use crate::deployed::{Deployment, simulate_deployed_into};
    pub use crate::disturbance::{Disturbance, GridSignal, RandomSignal, Signal, Sine};
    pub use crate::metrics::{Metrics, MetricsAcc, metrics};
    pub use crate::plant::{FnPlant, Integrator1, Order, OscillatorPlant, Plant, State};
    pub use crate::simulate::{
        Integrator, SimConfig, SimError, SimResult, Stop, simulate, simulate_into,
        simulate_signal_into, simulate_xi_clamped,
    };
    pub use crate::stages::{
        Actuator, ActuatorConfig, Channel, Noise, RefSignal, Reference, Sensor, SensorConfig,
    };
    pub use crate::step::{OnlineStep, StepAcc, StepInfo, step_info};
    pub use crate::trace::{Discard, Exit, Recorder, Row, Trace};
}
