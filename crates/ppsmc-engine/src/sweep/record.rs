//! One run's parameters and metrics: a row of `runs.csv`.

use super::file::MetricName;
use crate::montecarlo::DisturbanceDraw;
use ppsmc_sim::prelude::{OnlineStep, State, Stop};

/// Why a run ended, as a `runs.csv` word.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum StopCode {
    /// `horizon`.
    Horizon,
    /// `envelope_left`.
    EnvelopeLeft,
    /// `non_finite`.
    NonFinite,
    /// `input_gain_too_small`.
    InputGainTooSmall,
    /// `infeasible_initial`: the initial state is outside the envelope; not simulated.
    InfeasibleInitial,
}

impl StopCode {
    /// Every stop, in order.
    pub const ALL: [StopCode; 5] = [
        StopCode::Horizon,
        StopCode::EnvelopeLeft,
        StopCode::NonFinite,
        StopCode::InputGainTooSmall,
        StopCode::InfeasibleInitial,
    ];

    /// The word.
    pub const fn name(self) -> &'static str {
        match self {
            StopCode::Horizon => "horizon",
            StopCode::EnvelopeLeft => "envelope_left",
            StopCode::NonFinite => "non_finite",
            StopCode::InputGainTooSmall => "input_gain_too_small",
            StopCode::InfeasibleInitial => "infeasible_initial",
        }
    }

    /// The stop of a word.
    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.name() == s)
    }

    /// The code of a simulation's stop, and the time it happened (none at the horizon).
    pub fn of(stop: &Stop) -> (Self, Option<f64>) {
        match *stop {
            Stop::Horizon => (StopCode::Horizon, None),
            Stop::EnvelopeLeft { t, .. } => (StopCode::EnvelopeLeft, Some(t)),
            Stop::NonFinite { t } => (StopCode::NonFinite, Some(t)),
            Stop::InputGainTooSmall { t, .. } => (StopCode::InputGainTooSmall, Some(t)),
        }
    }
}

/// One run's parameters and metrics (a metric of a run that was not simulated is NaN,
/// an empty cell in `runs.csv`).
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// Run index.
    pub index: u64,
    /// Grid point.
    pub grid: u64,
    /// Monte Carlo draw.
    pub mc: u64,
    /// The run's generator seed (none without `[monte_carlo]`).
    pub seed: Option<u64>,
    /// The disturbance drawn (none: the base's).
    pub dist: Option<DisturbanceDraw>,
    /// Initial state.
    pub x0: State,
    /// J_u.
    pub j_u: f64,
    /// J_peak.
    pub j_peak: f64,
    /// J_viol.
    pub j_viol: f64,
    /// IAE.
    pub iae: f64,
    /// ISE.
    pub ise: f64,
    /// peak |u|.
    pub peak_u: f64,
    /// First time the sliding variable is reached (none: never).
    pub reaching_time: Option<f64>,
    /// Chattering index.
    pub chattering: f64,
    /// Fraction of steps saturated.
    pub saturated_fraction: f64,
    /// Number of violation intervals (`None`: not simulated).
    pub violations: Option<u64>,
    /// Start of the first violation.
    pub first_violation: Option<f64>,
    /// Whether the run left the envelope (`None`: not simulated); see
    /// [`ppsmc_sim::metrics::Metrics::exited`].
    pub exited: Option<bool>,
    /// First time with |e1| >= rho (or the exit time), s.
    pub left_envelope_at: Option<f64>,
    /// Total time with |e1| > rho, s.
    pub time_outside: f64,
    /// The step-response metrics computable online: overshoot, peak time, settling
    /// time to rho_inf, steady-state error (rise and 2 % settling times need the whole
    /// response: not in sweeps; see [`ppsmc_sim::step`]).
    pub step: OnlineStep,
    /// Why it ended.
    pub stop: StopCode,
    /// When it ended early.
    pub stop_t: Option<f64>,
    /// The plant parameters drawn (`[monte_carlo.plant.params]`, in its order; empty
    /// without).
    pub params: Vec<f64>,
}

impl Record {
    /// A run that starts outside the envelope: its parameters, no metrics (they are
    /// written as empty cells), stop `infeasible_initial`.
    pub fn infeasible(
        index: u64,
        grid: u64,
        mc: u64,
        seed: Option<u64>,
        dist: Option<DisturbanceDraw>,
        x0: State,
    ) -> Self {
        Self {
            index,
            grid,
            mc,
            seed,
            dist,
            x0,
            j_u: f64::NAN,
            j_peak: f64::NAN,
            j_viol: f64::NAN,
            iae: f64::NAN,
            ise: f64::NAN,
            peak_u: f64::NAN,
            reaching_time: None,
            chattering: f64::NAN,
            saturated_fraction: f64::NAN,
            violations: None,
            first_violation: None,
            exited: None,
            left_envelope_at: None,
            time_outside: f64::NAN,
            step: OnlineStep::default(),
            stop: StopCode::InfeasibleInitial,
            stop_t: None,
            params: Vec::new(),
        }
    }

    /// Horizon reached with J_viol = 0.
    pub fn held(&self) -> bool {
        self.stop == StopCode::Horizon && self.j_viol == 0.0
    }

    /// The value of metric `m`.
    pub fn metric(&self, m: MetricName) -> f64 {
        match m {
            MetricName::JU => self.j_u,
            MetricName::JPeak => self.j_peak,
            MetricName::JViol => self.j_viol,
            MetricName::Iae => self.iae,
            MetricName::Ise => self.ise,
            MetricName::PeakU => self.peak_u,
        }
    }
}
