//! Recorders of N lanes: [`LaneRecorder`] takes the rows of every active lane at once.
//! [`PerLane`] hands each lane's row to its own scalar [`Recorder`]; [`LaneMetrics`]
//! and [`LaneStep`] are [`MetricsAcc`] and [`StepAcc`] in structure-of-arrays form:
//! the per-row work in lanes, with the scalar accumulator's operations in its order
//! (selected per lane by the active mask), and the rare parts (the envelope's outside:
//! exit, violation intervals, J_viol, time outside; the exit sample) through the scalar
//! accumulator of the lane itself, so that `finish` gives the scalar accumulator's
//! bits (tests/lanes.rs).

use crate::metrics::{Metrics, MetricsAcc};
use crate::simulate::Stop;
use crate::step::{OnlineStep, StepAcc};
use crate::trace::{Exit, Recorder, Row};
use core::ops::Not;
use ppsmc_core::gain::Region;
use ppsmc_core::lanes::law::LaneOutput;
use ppsmc_core::lanes::{F64x, Mask};

/// The rows of N lanes at grid time t.
#[derive(Debug, Clone, Copy)]
pub struct LaneRows<'a, const N: usize> {
    /// t, s.
    pub t: f64,
    /// The state [e1, e2] per lane.
    pub x: &'a [F64x<N>; 2],
    /// The law's output per lane.
    pub out: &'a LaneOutput<N>,
    /// Whether xi is part of the row (the barrier law).
    pub has_xi: bool,
    /// d(t) per lane.
    pub d: F64x<N>,
}

impl<const N: usize> LaneRows<'_, N> {
    /// Lane l's row (as `simulate::row`).
    #[inline(always)]
    pub fn row(&self, l: usize) -> Row {
        let o = self.out;
        Row {
            t: self.t,
            e1: self.x[0].lane(l),
            e2: self.x[1].lane(l),
            u: o.u.lane(l),
            u_unsat: o.u_unsat.lane(l),
            s: o.s.lane(l),
            xi: self.has_xi.then(|| o.xi.lane(l)),
            rho: o.rho.lane(l),
            gain: o.gain.lane(l),
            region: if o.inner.test(l) {
                Region::Inner
            } else {
                Region::Outer
            },
            saturated: o.saturated.test(l),
            d: self.d.lane(l),
        }
    }
}

/// Takes the rows of N lanes in time order (the lane form of [`Recorder`]).
pub trait LaneRecorder<const N: usize> {
    /// The rows of the lanes set in `active`.
    fn record(&mut self, rows: &LaneRows<N>, active: Mask<N>);
    /// Lane l's exit sample (see [`Recorder::exit`]).
    fn exit(&mut self, l: usize, exit: &Exit);
    /// Why lane l ended early (see [`Recorder::stopped`]).
    fn stopped(&mut self, l: usize, stop: &Stop);
    /// A hint: lane l takes up to `n` rows.
    fn reserve(&mut self, _l: usize, _n: usize) {}
}

/// One scalar recorder per lane (lanes past the slice are not recorded).
#[derive(Debug)]
pub struct PerLane<'a, R>(pub &'a mut [R]);

impl<R: Recorder, const N: usize> LaneRecorder<N> for PerLane<'_, R> {
    #[inline(always)]
    fn record(&mut self, rows: &LaneRows<N>, active: Mask<N>) {
        for (l, r) in self.0.iter_mut().enumerate() {
            if active.test(l) {
                r.record(&rows.row(l));
            }
        }
    }
    fn exit(&mut self, l: usize, exit: &Exit) {
        if let Some(r) = self.0.get_mut(l) {
            r.exit(exit);
        }
    }
    fn stopped(&mut self, l: usize, stop: &Stop) {
        if let Some(r) = self.0.get_mut(l) {
            r.stopped(stop);
        }
    }
    fn reserve(&mut self, l: usize, n: usize) {
        if let Some(r) = self.0.get_mut(l) {
            r.reserve(n);
        }
    }
}

impl<A: LaneRecorder<N>, B: LaneRecorder<N>, const N: usize> LaneRecorder<N> for (A, B) {
    #[inline(always)]
    fn record(&mut self, rows: &LaneRows<N>, active: Mask<N>) {
        self.0.record(rows, active);
        self.1.record(rows, active);
    }
    fn exit(&mut self, l: usize, exit: &Exit) {
        self.0.exit(l, exit);
        self.1.exit(l, exit);
    }
    fn stopped(&mut self, l: usize, stop: &Stop) {
        self.0.stopped(l, stop);
        self.1.stopped(l, stop);
    }
    fn reserve(&mut self, l: usize, n: usize) {
        self.0.reserve(l, n);
        self.1.reserve(l, n);
    }
}

/// [`MetricsAcc`] of N lanes (structure of arrays; module docs).
#[derive(Debug, Clone)]
pub struct LaneMetrics<const N: usize> {
    /// The scalar accumulators: the outside's state always, everything once detached.
    accs: [MetricsAcc; N],
    /// Lanes whose scalar accumulator holds the whole state (after an exit or a stop).
    detached: Mask<N>,
    eps: F64x<N>,
    started: Mask<N>,
    prev_t: F64x<N>,
    prev_a: F64x<N>,
    prev_sq: F64x<N>,
    prev_u: F64x<N>,
    prev_v: F64x<N>,
    first_t: F64x<N>,
    j_peak: F64x<N>,
    peak_u: F64x<N>,
    j_u: F64x<N>,
    iae: F64x<N>,
    ise: F64x<N>,
    tv: F64x<N>,
    reached: Mask<N>,
    reach_t: F64x<N>,
    n: [u64; N],
    n_sat: [u64; N],
    last_sat: Mask<N>,
    /// Lanes with a violation interval open (mirrors the scalar accumulator's; its end
    /// is the lane's `prev_t`).
    open: Mask<N>,
    /// J_viol and the time outside per lane (the scalar accumulator's copies are
    /// brought up to date before each call of its `outside` and on detaching).
    j_viol: F64x<N>,
    t_out: F64x<N>,
}

impl<const N: usize> LaneMetrics<N> {
    /// The accumulators of N lanes, lane l's tube |s| <= eps[l].
    pub fn new(eps: [f64; N]) -> Self {
        let z = F64x::splat(0.0);
        let no = Mask::splat(false);
        Self {
            accs: eps.map(MetricsAcc::new),
            detached: no,
            eps: F64x(eps),
            started: no,
            prev_t: z,
            prev_a: z,
            prev_sq: z,
            prev_u: z,
            prev_v: z,
            first_t: z,
            j_peak: z,
            peak_u: z,
            j_u: z,
            iae: z,
            ise: z,
            tv: z,
            reached: no,
            reach_t: z,
            n: [0; N],
            n_sat: [0; N],
            last_sat: no,
            open: no,
            j_viol: z,
            t_out: z,
        }
    }

    /// Writes lane l's lane state into its scalar accumulator.
    fn sync(&mut self, l: usize) {
        let Some(a) = self.accs.get_mut(l) else {
            return;
        };
        a.started = self.started.test(l);
        a.prev_t = self.prev_t.lane(l);
        a.prev_a = self.prev_a.lane(l);
        a.prev_sq = self.prev_sq.lane(l);
        a.prev_u = self.prev_u.lane(l);
        a.prev_v = self.prev_v.lane(l);
        a.first_t = self.first_t.lane(l);
        a.m.j_peak = self.j_peak.lane(l);
        a.m.peak_u = self.peak_u.lane(l);
        a.m.j_u = self.j_u.lane(l);
        a.m.iae = self.iae.lane(l);
        a.m.ise = self.ise.lane(l);
        a.tv = self.tv.lane(l);
        a.m.reaching_time = self.reached.test(l).then(|| self.reach_t.lane(l));
        a.n = self.n.get(l).copied().unwrap_or(0);
        a.n_sat = self.n_sat.get(l).copied().unwrap_or(0);
        a.last_saturated = self.last_sat.test(l);
        self.sync_outside(l);
    }

    /// Brings lane l's scalar accumulator's outside state up to date: J_viol, the time
    /// outside, and the open interval's end (the last row's t, as `MetricsAcc::outside`
    /// left it or a steady row outside would have).
    fn sync_outside(&mut self, l: usize) {
        let Some(a) = self.accs.get_mut(l) else {
            return;
        };
        a.m.j_viol = self.j_viol.lane(l);
        a.m.time_outside = self.t_out.lane(l);
        if let Some(iv) = &mut a.open_violation {
            iv[1] = self.prev_t.lane(l);
        }
    }

    /// Detaches lane l: its scalar accumulator takes over.
    fn detach(&mut self, l: usize) -> Option<&mut MetricsAcc> {
        if !self.detached.test(l) {
            self.sync(l);
            self.detached.set(l, true);
            // The scalar accumulator holds the interval now; a stale bit would keep the
            // steady-outside path of `record` running for the rest of the batch.
            self.open.set(l, false);
        }
        self.accs.get_mut(l)
    }

    /// The metrics of every lane.
    pub fn finish(mut self) -> [Metrics; N] {
        for l in 0..N {
            self.detach(l);
        }
        self.accs.map(MetricsAcc::finish)
    }

    /// The envelope's part of the rows where it changes (the first at or outside it, the
    /// first back inside), per lane through the scalar accumulator
    /// (`MetricsAcc::outside`).
    #[cold]
    #[inline(never)]
    fn outside(&mut self, t: f64, v: F64x<N>, cold: Mask<N>, fresh: Mask<N>) {
        for l in 0..N {
            if !cold.test(l) {
                continue;
            }
            self.sync_outside(l);
            let Some(a) = self.accs.get_mut(l) else {
                continue;
            };
            a.prev_v = self.prev_v.lane(l);
            let h = (!fresh.test(l)).then(|| t - self.prev_t.lane(l));
            a.outside(t, v.lane(l), h);
            self.open.set(l, a.open_violation.is_some());
            self.j_viol.set(l, a.m.j_viol);
            self.t_out.set(l, a.m.time_outside);
        }
    }
}

impl<const N: usize> LaneRecorder<N> for LaneMetrics<N> {
    /// `MetricsAcc::record` per active lane, in lanes.
    #[inline(always)]
    fn record(&mut self, rows: &LaneRows<N>, active: Mask<N>) {
        let act = active.and(self.detached.not());
        let (o, e1, t) = (rows.out, rows.x[0], F64x::splat(rows.t));
        let (rho, u) = (o.rho, o.u);
        let a = e1.abs();
        let up = act.and(a.ge(self.j_peak * rho));
        // The division only on the (rare) steps where some lane may raise its peak.
        if up.any() {
            self.j_peak = F64x::select(up, self.j_peak.max(a / rho), self.j_peak);
        }
        let ua = u.abs();
        self.peak_u = F64x::select(act.and(ua.gt(self.peak_u)), ua, self.peak_u);
        let reach = act.and(self.reached.not()).and(o.s.abs().le(self.eps));
        self.reached = self.reached.or(reach);
        self.reach_t = F64x::select(reach, t, self.reach_t);
        // The masks' lanes are all ones or all zeros, so `& 1` is the lane's 0 or 1 (a
        // vector addition, not a test per lane).
        let counts = self.n.iter_mut().zip(self.n_sat.iter_mut());
        for ((n, ns), (on, sat)) in counts.zip(act.0.into_iter().zip(o.saturated.0)) {
            *n += on & 1;
            *ns += on & sat & 1;
        }
        self.last_sat = Mask::select(act, o.saturated, self.last_sat);
        let sq = e1 * e1;
        let v = a - rho;
        let st = act.and(self.started);
        let dt = t - self.prev_t;
        let h = F64x::splat(0.5) * dt;
        let pu = self.prev_u;
        self.j_u = F64x::select(st, self.j_u + h * (pu * pu + u * u), self.j_u);
        self.iae = F64x::select(st, self.iae + h * (self.prev_a + a), self.iae);
        self.ise = F64x::select(st, self.ise + h * (self.prev_sq + sq), self.ise);
        self.tv = F64x::select(st, self.tv + (u - pu).abs(), self.tv);
        let fresh = act.and(self.started.not());
        let zero = F64x::splat(0.0);
        let out = v.ge(zero);
        // A row strictly outside after one strictly outside (the interval open, the exit
        // past) only extends the interval (its end is prev_t) and adds to J_viol and the
        // time outside: `MetricsAcc::outside`'s operations for that case, in lanes.
        // Skipped while no lane has an interval open (runs inside the envelope).
        let mut steady = Mask::splat(false);
        if self.open.any() {
            steady = st.and(self.open).and(v.gt(zero));
            self.j_viol = F64x::select(steady, self.j_viol + h * (self.prev_v + v), self.j_viol);
            self.t_out = F64x::select(steady, self.t_out + dt, self.t_out);
        }
        let cold = st
            .and(out.or(self.open))
            .and(steady.not())
            .or(fresh.and(out));
        if cold.any() {
            self.outside(rows.t, v, cold, fresh);
        }
        self.started = self.started.or(fresh);
        self.first_t = F64x::select(fresh, t, self.first_t);
        self.prev_t = F64x::select(act, t, self.prev_t);
        self.prev_a = F64x::select(act, a, self.prev_a);
        self.prev_sq = F64x::select(act, sq, self.prev_sq);
        self.prev_u = F64x::select(act, u, self.prev_u);
        self.prev_v = F64x::select(act, v, self.prev_v);
    }
    fn exit(&mut self, l: usize, exit: &Exit) {
        if let Some(a) = self.detach(l) {
            a.exit(exit);
        }
    }
    fn stopped(&mut self, l: usize, stop: &Stop) {
        if let Some(a) = self.detach(l) {
            a.stopped(stop);
        }
    }
}

/// [`StepAcc`] of N lanes (structure of arrays; module docs).
#[derive(Debug, Clone, Copy)]
pub struct LaneStep<const N: usize> {
    rho_inf: F64x<N>,
    has_e0: Mask<N>,
    e0: F64x<N>,
    last_e1: F64x<N>,
    y_max: F64x<N>,
    y_min: F64x<N>,
    peak: F64x<N>,
    has_peak: Mask<N>,
    peak_time: F64x<N>,
    settled: Mask<N>,
    settled_at: F64x<N>,
}

impl<const N: usize> LaneStep<N> {
    /// The accumulators of N lanes, lane l's final envelope |e1| < rho_inf[l].
    pub fn new(rho_inf: [f64; N]) -> Self {
        let (z, no) = (F64x::splat(0.0), Mask::splat(false));
        Self {
            rho_inf: F64x(rho_inf),
            has_e0: no,
            e0: z,
            last_e1: z,
            y_max: F64x::splat(f64::NEG_INFINITY),
            y_min: F64x::splat(f64::INFINITY),
            peak: F64x::splat(f64::NEG_INFINITY),
            has_peak: no,
            peak_time: z,
            settled: no,
            settled_at: z,
        }
    }

    /// `StepAcc::sample` for the lanes in `act`.
    #[inline(always)]
    fn sample(&mut self, t: f64, e1: F64x<N>, act: Mask<N>) {
        let t = F64x::splat(t);
        let first = act.and(self.has_e0.not());
        self.e0 = F64x::select(first, e1, self.e0);
        self.has_e0 = self.has_e0.or(first);
        let y = self.e0 - e1;
        self.y_max = F64x::select(act, self.y_max.max(y), self.y_max);
        self.y_min = F64x::select(act, self.y_min.min(y), self.y_min);
        let ay = y.abs();
        let up = act.and(ay.gt(self.peak));
        self.peak = F64x::select(up, ay, self.peak);
        self.peak_time = F64x::select(up, t, self.peak_time);
        self.has_peak = self.has_peak.or(up);
        let out = e1.abs().ge(self.rho_inf);
        self.settled = self.settled.and(act.and(out).not());
        let enter = act.and(out.not()).and(self.settled.not());
        self.settled_at = F64x::select(enter, t, self.settled_at);
        self.settled = self.settled.or(enter);
        self.last_e1 = F64x::select(act, e1, self.last_e1);
    }

    /// The step metrics of every lane.
    pub fn finish(&self) -> [OnlineStep; N] {
        core::array::from_fn(|l| {
            StepAcc {
                rho_inf: self.rho_inf.lane(l),
                e0: self.has_e0.test(l).then(|| self.e0.lane(l)),
                last_e1: self.last_e1.lane(l),
                y_max: self.y_max.lane(l),
                y_min: self.y_min.lane(l),
                peak: self.peak.lane(l),
                peak_time: self.has_peak.test(l).then(|| self.peak_time.lane(l)),
                settled_rho_inf: self.settled.test(l).then(|| self.settled_at.lane(l)),
            }
            .finish()
        })
    }
}

impl<const N: usize> LaneRecorder<N> for LaneStep<N> {
    #[inline(always)]
    fn record(&mut self, rows: &LaneRows<N>, active: Mask<N>) {
        self.sample(rows.t, rows.x[0], active);
    }
    /// The exit sample is the response's last sample (as `StepAcc::exit`).
    fn exit(&mut self, l: usize, exit: &Exit) {
        let mut only = Mask::splat(false);
        only.set(l, self.has_e0.test(l));
        self.sample(exit.t, F64x::splat(exit.x[0]), only);
    }
    fn stopped(&mut self, _l: usize, _stop: &Stop) {}
}
