//! Metrics of a run (the paper's Table I and more), computed online from rows so that
//! sweeps need no trace.
//!
//! All integrals use the trapezoid rule on the simulation grid:
//! int_0^T y dt ~= sum_k (t_{k+1} - t_k) (y_k + y_{k+1}) / 2.
//!
//! A run that stops early (the envelope left by a law that needs xi, a non-finite value,
//! |g| too small) ends at t_stop: every metric covers 0..t_stop only (`duration` says
//! how long), which is why [`Metrics::exited`], [`Metrics::left_envelope_at`] and
//! [`Metrics::time_outside`] are reported beside J_viol: a run that leaves the envelope
//! and stops at once has a tiny J_viol.
//!
//! The envelope is the open set |e1| < rho (the initial state must be in it, and the
//! laws that need xi stop on or outside it). The step-response metrics (rise and
//! settling times, overshoot, ...) are in [`crate::step`].

use crate::trace::{Exit, Recorder, Row, Trace};
use ppsmc_core::gain::Region;
use serde::{Deserialize, Serialize};

/// The metrics of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Metrics {
    /// J_u = int u^2 dt (applied u).
    #[serde(rename = "J_u")]
    pub j_u: f64,
    /// J_peak = max_k |e1(t_k)| / rho(t_k); for a run stopped because the state left the
    /// envelope (a law that needs xi), also the |e1|/rho (>= 1) at which it stopped.
    #[serde(rename = "J_peak")]
    pub j_peak: f64,
    /// J_viol = int max(0, |e1| - rho) dt.
    #[serde(rename = "J_viol")]
    pub j_viol: f64,
    /// IAE = int |e1| dt.
    #[serde(rename = "IAE")]
    pub iae: f64,
    /// ISE = int e1^2 dt.
    #[serde(rename = "ISE")]
    pub ise: f64,
    /// max_k |u(t_k)| (applied).
    pub peak_u: f64,
    /// Maximal intervals [t0, t1] of grid points with |e1| > rho (t0 the first such grid
    /// point, t1 the last).
    pub violation_intervals: Vec<[f64; 2]>,
    /// First grid time with |s| <= eps (the tube; s is xi for the first-order law), if
    /// the run reached it.
    pub reaching_time: Option<f64>,
    /// Chattering index: total variation sum_k |u_{k+1} - u_k| divided by the run's
    /// duration (units of u per second).
    pub chattering: f64,
    /// Fraction of steps with a saturated command.
    pub saturated_fraction: f64,
    /// The duration covered by the rows, s (t_stop for a run that stopped early: every
    /// metric covers 0..t_stop).
    pub duration: f64,
    /// Whether the run left the envelope: some sample had |e1| >= rho (the exit sample of
    /// a run stopped at the envelope is one), or the run stopped at the envelope.
    pub exited: bool,
    /// The first grid time with |e1| >= rho (the exit time of a run stopped at the
    /// envelope), s; `None` if the run never left the envelope.
    pub left_envelope_at: Option<f64>,
    /// Total time with |e1| > rho, s: the measure of {t : v(t) > 0} for v = |e1| - rho
    /// interpolated linearly between grid points (a step with v > 0 at both ends counts
    /// whole, one with a sign change the fraction h v+ / (v+ - v-)).
    pub time_outside: f64,
}

/// Online accumulator of [`Metrics`]; feed it rows in time order.
///
/// The per-row work is kept to what every row needs (the integrals of u^2, |e1|, e1^2,
/// the peaks and the total variation); everything about the envelope's outside (the
/// exit, the violation intervals, J_viol, the time outside) runs only on rows at or
/// outside the envelope and the first row back, out of line. The sums are formed in
/// the same order as the plain formulas, so the results are the same bits.
#[derive(Debug, Clone)]
pub struct MetricsAcc {
    pub(crate) eps: f64,
    /// Whether a row has been seen (the `prev_*` fields hold it).
    pub(crate) started: bool,
    /// The previous row's t, |e1|, e1^2, u and |e1| - rho.
    pub(crate) prev_t: f64,
    pub(crate) prev_a: f64,
    pub(crate) prev_sq: f64,
    pub(crate) prev_u: f64,
    pub(crate) prev_v: f64,
    pub(crate) first_t: f64,
    pub(crate) m: Metrics,
    pub(crate) tv: f64,
    pub(crate) n: u64,
    pub(crate) n_sat: u64,
    /// Whether the last row's command was saturated (held by [`Recorder::exit`]).
    pub(crate) last_saturated: bool,
    pub(crate) open_violation: Option<[f64; 2]>,
}

impl MetricsAcc {
    /// An accumulator whose reaching time is measured for the tube |s| <= eps.
    pub fn new(eps: f64) -> Self {
        Self {
            eps,
            started: false,
            prev_t: 0.0,
            prev_a: 0.0,
            prev_sq: 0.0,
            prev_u: 0.0,
            prev_v: 0.0,
            first_t: 0.0,
            m: Metrics::default(),
            tv: 0.0,
            n: 0,
            n_sat: 0,
            last_saturated: false,
            open_violation: None,
        }
    }

    /// The metrics of the rows seen so far.
    pub fn finish(mut self) -> Metrics {
        if let Some(iv) = self.open_violation.take() {
            self.m.violation_intervals.push(iv);
        }
        if self.started {
            self.m.duration = self.prev_t - self.first_t;
        }
        let dur = self.m.duration;
        self.m.chattering = if dur > 0.0 { self.tv / dur } else { 0.0 };
        self.m.saturated_fraction = if self.n > 0 {
            self.n_sat as f64 / self.n as f64
        } else {
            0.0
        };
        self.m
    }

    /// The envelope's part of a row at or outside the envelope (v = |e1| - rho >= 0), or
    /// of the first row back inside (the previous v > 0, or a violation interval open):
    /// the exit time, the violation intervals, J_viol and the time outside. `h` is the
    /// step from the previous row (`None` for the first row).
    #[cold]
    #[inline(never)]
    pub(crate) fn outside(&mut self, t: f64, v: f64, h: Option<f64>) {
        let m = &mut self.m;
        if v >= 0.0 && !m.exited {
            m.exited = true;
            m.left_envelope_at = Some(t);
        }
        if v > 0.0 {
            match &mut self.open_violation {
                Some(iv) => iv[1] = t,
                None => self.open_violation = Some([t, t]),
            }
        } else if let Some(iv) = self.open_violation.take() {
            m.violation_intervals.push(iv);
        }
        if let Some(dt) = h {
            let (pex, ex) = (self.prev_v.max(0.0), v.max(0.0));
            m.j_viol += 0.5 * dt * (pex + ex);
            m.time_outside += time_positive(dt, self.prev_v, v);
        }
    }
}

impl Recorder for MetricsAcc {
    const WIDE: bool = true;
    #[inline(always)]
    fn record(&mut self, r: &Row) {
        let a = r.e1.abs();
        // max(J_peak, a / rho) without the division on most rows: fl(a / rho) > J_peak
        // implies a >= fl(J_peak rho) (rounding is monotone), so the test skips only
        // rows that cannot raise the peak.
        if a >= self.m.j_peak * r.rho {
            self.m.j_peak = self.m.j_peak.max(a / r.rho);
        }
        let ua = r.u.abs();
        if ua > self.m.peak_u {
            self.m.peak_u = ua;
        }
        if self.m.reaching_time.is_none() && r.s.abs() <= self.eps {
            self.m.reaching_time = Some(r.t);
        }
        self.n += 1;
        // A branch on the (rare) saturated rows, not an addition of the flag on every
        // row (which the compiler pairs with n's in a vector addition).
        if r.saturated {
            self.n_sat += 1;
        }
        self.last_saturated = r.saturated;
        let sq = r.e1 * r.e1;
        let v = a - r.rho;
        if self.started {
            let dt = r.t - self.prev_t;
            let h = 0.5 * dt;
            let pu = self.prev_u;
            self.m.j_u += h * (pu * pu + r.u * r.u);
            self.m.iae += h * (self.prev_a + a);
            self.m.ise += h * (self.prev_sq + sq);
            self.tv += (r.u - pu).abs();
            // Rows strictly inside after a row strictly inside add nothing outside
            // (J_viol and the time outside grow by exactly 0 there); a previous row
            // strictly outside (v > 0) left a violation interval open. A row strictly
            // outside after one strictly outside (the exit past) is `outside`'s case
            // (true, true), inline: the interval's end moves, prev_v > 0 and v > 0 are
            // their own max(0, .), the time outside grows by the whole step.
            if v >= 0.0 || self.open_violation.is_some() {
                match &mut self.open_violation {
                    Some(iv) if v > 0.0 => {
                        iv[1] = r.t;
                        self.m.j_viol += h * (self.prev_v + v);
                        self.m.time_outside += dt;
                    }
                    _ => self.outside(r.t, v, Some(dt)),
                }
            }
        } else {
            self.started = true;
            self.first_t = r.t;
            if v >= 0.0 {
                self.outside(r.t, v, None);
            }
        }
        self.prev_t = r.t;
        self.prev_a = a;
        self.prev_sq = sq;
        self.prev_u = r.u;
        self.prev_v = v;
    }
    /// The exit sample with the last applied command held (see [`Exit::row`]); its s is
    /// not known, and does not count for the reaching time. Out of line: it runs once,
    /// and a second inlined copy of `record` would weigh on the hot loop's code.
    #[inline(never)]
    fn exit(&mut self, exit: &Exit) {
        if !self.started {
            return;
        }
        let u = self.prev_u;
        self.record(&Row {
            t: exit.t,
            e1: exit.x[0],
            e2: exit.x[1],
            u,
            u_unsat: u,
            s: f64::INFINITY,
            xi: None,
            rho: exit.rho,
            gain: 0.0,
            region: Region::Outer,
            saturated: self.last_saturated,
            d: exit.d,
        });
    }
    fn stopped(&mut self, stop: &crate::simulate::Stop) {
        if let crate::simulate::Stop::EnvelopeLeft { t, ratio } = stop {
            self.m.j_peak = self.m.j_peak.max(*ratio);
            if !self.m.exited {
                self.m.exited = true;
                self.m.left_envelope_at = Some(*t);
            }
        }
    }
}

/// The time in a step of length `h` during which the linear interpolation of v from
/// `v0` to `v1` is > 0.
#[inline]
fn time_positive(h: f64, v0: f64, v1: f64) -> f64 {
    match (v0 > 0.0, v1 > 0.0) {
        (true, true) => h,
        (false, false) => 0.0,
        (true, false) => h * v0 / (v0 - v1),
        (false, true) => h * v1 / (v1 - v0),
    }
}

/// The metrics of a whole trace (the same computation as the online accumulator).
pub fn metrics(trace: &Trace, eps: f64) -> Metrics {
    let mut acc = MetricsAcc::new(eps);
    for r in trace.rows() {
        acc.record(&r);
    }
    acc.finish()
}
