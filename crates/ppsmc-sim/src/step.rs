//! Step-response metrics with the definitions of python-control's `step_info` (0.10,
//! `RiseTimeLimits = (0.1, 0.9)`, `SettlingTimeThreshold = 0.02`, given a time series),
//! which follow MATLAB's `stepinfo`.
//!
//! A regulation run drives e1 from e1(0) to 0. The response handed to the definitions is
//!
//! > y(t_k) = e1(0) - e1(t_k), computed as `e1[0] - e1[k]`, with y(0) = 0, and the final
//! > value yfinal = y(t_K), the last sample of the run,
//!
//! as `step_info(y, T)` takes it by default for a time series (python-control ignores
//! the initial value: its thresholds are fractions of yfinal, which is why y starts at
//! 0). For a run that stopped early t_K = t_stop: the response and every step metric
//! cover 0..t_stop only. All times are grid times t_k (no interpolation, as
//! python-control). With sgn = sign(yfinal):
//!
//! - rise time: t_hi - t_lo, the first grid times with sgn (y - 0.9 yfinal) >= 0 and
//!   sgn (y - 0.1 yfinal) >= 0;
//! - settling time (2 %): t_{j+1} for j the last sample with |y / yfinal - 1| >= 0.02
//!   (t_0 when there is none);
//! - overshoot, %: 100 |(max_k sgn y_k - |yfinal|) / yfinal| when positive, else 0;
//! - peak time: the first grid time of max_k |y_k|;
//!
//! and, beyond python-control:
//!
//! - settling time to the final envelope: t_{j+1} for j the last sample with
//!   |e1| >= rho_inf (t_0 when there is none; `None` when the last sample is outside),
//!   an absolute band around the reference 0, not around yfinal;
//! - steady-state error: e1(t_K) (reference 0 minus the output; = e1(0) - yfinal).
//!
//! With yfinal = 0 (e1(t_K) = e1(0)) or not finite, the metrics relative to yfinal (rise
//! and settling time, overshoot) are `None`.
//!
//! Rise time and the 2 % settling time need yfinal, known only at the end: they are
//! computed from a whole trace ([`step_info`]). Overshoot, peak time, the settling time
//! to rho_inf and the steady-state error are computed online by [`StepAcc`] (sweeps keep
//! no trace), with the same arithmetic as the trace, so the values are identical.

use crate::trace::{Exit, Recorder, Row, Trace};
use serde::{Deserialize, Serialize};

/// python-control's `RiseTimeLimits`.
pub const RISE_TIME_LIMITS: (f64, f64) = (0.1, 0.9);
/// python-control's `SettlingTimeThreshold`.
pub const SETTLING_TIME_THRESHOLD: f64 = 0.02;

/// The step-response metrics computable online (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct OnlineStep {
    /// Overshoot of y over yfinal, % (python-control's `Overshoot`).
    pub overshoot: Option<f64>,
    /// First grid time of max |y|, s (python-control's `PeakTime`).
    pub peak_time: Option<f64>,
    /// Settling time into the final envelope |e1| < rho_inf, s.
    pub settling_time_rho_inf: Option<f64>,
    /// e1 at the last sample (= e1(0) - yfinal).
    pub steady_state_error: Option<f64>,
}

/// Every step-response metric (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct StepInfo {
    /// 10 % to 90 % rise time of y, s (python-control's `RiseTime`).
    pub rise_time: Option<f64>,
    /// Settling time into |y / yfinal - 1| < 2 %, s (python-control's `SettlingTime`).
    pub settling_time: Option<f64>,
    /// The online part.
    #[serde(flatten)]
    pub online: OnlineStep,
}

/// The online accumulator of [`OnlineStep`]; feed it rows in time order (compose it:
/// `(MetricsAcc, StepAcc)`).
#[derive(Debug, Clone)]
pub struct StepAcc {
    pub(crate) rho_inf: f64,
    pub(crate) e0: Option<f64>,
    pub(crate) last_e1: f64,
    pub(crate) y_max: f64,
    pub(crate) y_min: f64,
    pub(crate) peak: f64,
    pub(crate) peak_time: Option<f64>,
    pub(crate) settled_rho_inf: Option<f64>,
}

impl StepAcc {
    /// An accumulator whose final envelope is |e1| < `rho_inf`.
    pub fn new(rho_inf: f64) -> Self {
        Self {
            rho_inf,
            e0: None,
            last_e1: 0.0,
            y_max: f64::NEG_INFINITY,
            y_min: f64::INFINITY,
            peak: f64::NEG_INFINITY,
            peak_time: None,
            settled_rho_inf: None,
        }
    }

    /// Takes the sample (t, e1).
    #[inline]
    pub fn sample(&mut self, t: f64, e1: f64) {
        let e0 = *self.e0.get_or_insert(e1);
        let y = e0 - e1;
        self.y_max = self.y_max.max(y);
        self.y_min = self.y_min.min(y);
        if y.abs() > self.peak {
            self.peak = y.abs();
            self.peak_time = Some(t);
        }
        if e1.abs() >= self.rho_inf {
            self.settled_rho_inf = None;
        } else if self.settled_rho_inf.is_none() {
            self.settled_rho_inf = Some(t);
        }
        self.last_e1 = e1;
    }

    /// yfinal = y(t_K), if a sample was taken.
    fn y_final(&self) -> Option<f64> {
        self.e0.map(|e0| e0 - self.last_e1)
    }

    /// The metrics of the samples seen so far.
    pub fn finish(&self) -> OnlineStep {
        let Some(yf) = self.y_final() else {
            return OnlineStep::default();
        };
        let overshoot = relative(yf).map(|sgn| {
            let y_os = if sgn > 0.0 { self.y_max } else { -self.y_min };
            let dy = y_os.abs() - yf.abs();
            if dy > 0.0 {
                (100.0 * dy / yf).abs()
            } else {
                0.0
            }
        });
        OnlineStep {
            overshoot,
            peak_time: self.peak_time,
            settling_time_rho_inf: self.settled_rho_inf,
            steady_state_error: Some(self.last_e1),
        }
    }
}

/// sign(yfinal) when the metrics relative to yfinal are defined (yfinal finite, != 0).
fn relative(yf: f64) -> Option<f64> {
    (yf.is_finite() && yf != 0.0).then(|| yf.signum())
}

impl Recorder for StepAcc {
    #[inline]
    fn record(&mut self, r: &Row) {
        self.sample(r.t, r.e1);
    }
    /// The exit sample is the response's last sample (as in the trace).
    fn exit(&mut self, exit: &Exit) {
        if self.e0.is_some() {
            self.sample(exit.t, exit.x[0]);
        }
    }
    fn stopped(&mut self, _stop: &crate::simulate::Stop) {}
}

/// Every step-response metric of a whole trace, with the final envelope |e1| < rho_inf.
pub fn step_info(trace: &Trace, rho_inf: f64) -> StepInfo {
    let mut acc = StepAcc::new(rho_inf);
    for (&t, &e1) in trace.t.iter().zip(&trace.e1) {
        acc.sample(t, e1);
    }
    let online = acc.finish();
    let (Some(e0), Some(yf)) = (trace.e1.first(), acc.y_final()) else {
        return StepInfo::default();
    };
    let Some(sgn) = relative(yf) else {
        return StepInfo {
            online,
            ..StepInfo::default()
        };
    };
    let y = trace.e1.iter().map(|e1| e0 - e1);
    let first_at = |limit: f64| {
        y.clone()
            .zip(&trace.t)
            .find(|(y, _)| sgn * (y - limit * yf) >= 0.0)
            .map(|(_, &t)| t)
    };
    let rise_time = match (first_at(RISE_TIME_LIMITS.0), first_at(RISE_TIME_LIMITS.1)) {
        (Some(lo), Some(hi)) => Some(hi - lo),
        _ => None,
    };
    let last_outside = y
        .clone()
        .rposition(|y| (y / yf - 1.0).abs() >= SETTLING_TIME_THRESHOLD);
    let settled = last_outside.map_or(0, |j| j + 1);
    StepInfo {
        rise_time,
        settling_time: trace.t.get(settled).copied(),
        online,
    }
}
