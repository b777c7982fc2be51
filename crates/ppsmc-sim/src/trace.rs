//! Simulation records: one [`Row`] per grid point, collected by a [`Recorder`] (a full
//! [`Trace`], or only running metrics for sweeps).

use ppsmc_core::gain::Region;

/// One grid point t_k of a run: the state, the command held over [t_k, t_k + dt) and the
/// controller's diagnostics.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Row {
    /// t_k = k dt, s.
    pub t: f64,
    /// x (first order) or e1.
    pub e1: f64,
    /// e2 (0 for first-order plants).
    pub e2: f64,
    /// The command applied.
    pub u: f64,
    /// The command before saturation.
    pub u_unsat: f64,
    /// The sliding variable (xi for the first-order law, s otherwise).
    pub s: f64,
    /// xi when the law computed it.
    pub xi: Option<f64>,
    /// rho(t_k).
    pub rho: f64,
    /// G_hyb.
    pub gain: f64,
    /// Gain region.
    pub region: Region,
    /// Whether the command was saturated.
    pub saturated: bool,
    /// d(t_k).
    pub d: f64,
}

/// The sample at which a law that needs xi found the state on or outside the envelope,
/// so that no command could be computed there: the run stops at it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exit {
    /// Time, s.
    pub t: f64,
    /// The state.
    pub x: [f64; 2],
    /// rho(t).
    pub rho: f64,
    /// d(t).
    pub d: f64,
}

impl Exit {
    /// The exit sample as a row, with the last row's command and diagnostics (u, s,
    /// gain, region, saturation) held: the actuator applied that command over the last
    /// step. xi is absent.
    pub fn row(&self, last: &Row) -> Row {
        Row {
            t: self.t,
            e1: self.x[0],
            e2: self.x[1],
            xi: None,
            rho: self.rho,
            d: self.d,
            ..*last
        }
    }
}

/// Something that takes the rows of a run in time order.
///
/// The end of a run cannot be dropped by accident: [`exit`](Self::exit) and
/// [`stopped`](Self::stopped) have no default, so every recorder says what it does with
/// the exit sample and the stop. Extend a recorder by composition: the pair `(A, B)`
/// feeds both (e.g. `(MetricsAcc, MyProbe)`), so the metrics always see every sample.
pub trait Recorder {
    /// Whether the one-run loop feeding this recorder may take its AVX2 copy
    /// ([`one_run_isa`](crate::lanes::dispatch::one_run_isa); the same bits). Off by
    /// default: each recorder that opts in adds a second compiled copy of every loop it
    /// is used with, so only the hot recorders of sweeps and benchmarks do.
    const WIDE: bool = false;
    /// Takes one row.
    fn record(&mut self, row: &Row);
    /// Reserves room for `n` rows (a hint; the default does nothing).
    fn reserve(&mut self, _n: usize) {}
    /// Told the sample at which the state left the envelope, after the last row and
    /// before [`stopped`](Self::stopped). Recorders that keep the last row record
    /// [`Exit::row`], so that the run's metrics count its last step (J_peak >= 1,
    /// J_viol > 0, a violation interval, u^2 over the step).
    fn exit(&mut self, exit: &Exit);
    /// Told why a run ended early, after its last row.
    fn stopped(&mut self, stop: &crate::simulate::Stop);
}

impl<A: Recorder, B: Recorder> Recorder for (A, B) {
    const WIDE: bool = A::WIDE && B::WIDE;
    #[inline]
    fn record(&mut self, row: &Row) {
        self.0.record(row);
        self.1.record(row);
    }
    fn reserve(&mut self, n: usize) {
        self.0.reserve(n);
        self.1.reserve(n);
    }
    fn exit(&mut self, exit: &Exit) {
        self.0.exit(exit);
        self.1.exit(exit);
    }
    fn stopped(&mut self, stop: &crate::simulate::Stop) {
        self.0.stopped(stop);
        self.1.stopped(stop);
    }
}

impl<R: Recorder + ?Sized> Recorder for &mut R {
    const WIDE: bool = R::WIDE;
    #[inline]
    fn record(&mut self, row: &Row) {
        (**self).record(row);
    }
    fn reserve(&mut self, n: usize) {
        (**self).reserve(n);
    }
    fn exit(&mut self, exit: &Exit) {
        (**self).exit(exit);
    }
    fn stopped(&mut self, stop: &crate::simulate::Stop) {
        (**self).stopped(stop);
    }
}

/// Records nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct Discard;

impl Recorder for Discard {
    #[inline]
    fn record(&mut self, _row: &Row) {}
    fn exit(&mut self, _exit: &Exit) {}
    fn stopped(&mut self, _stop: &crate::simulate::Stop) {}
}

/// A whole run as flat columns, one entry per grid point.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trace {
    /// t_k, s.
    pub t: Vec<f64>,
    /// x or e1.
    pub e1: Vec<f64>,
    /// e2.
    pub e2: Vec<f64>,
    /// u applied.
    pub u: Vec<f64>,
    /// u before saturation.
    pub u_unsat: Vec<f64>,
    /// Sliding variable (xi or s).
    pub s: Vec<f64>,
    /// xi where computed.
    pub xi: Vec<Option<f64>>,
    /// rho(t).
    pub rho: Vec<f64>,
    /// G_hyb.
    pub gain: Vec<f64>,
    /// Gain region (0 inner, 1 outer).
    pub region: Vec<u8>,
    /// Saturated flag.
    pub saturated: Vec<bool>,
    /// d(t).
    pub d: Vec<f64>,
}

impl Trace {
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.t.len()
    }
    /// Whether the trace has no rows.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
    /// Row k, if present.
    pub fn row(&self, k: usize) -> Option<Row> {
        Some(Row {
            t: *self.t.get(k)?,
            e1: *self.e1.get(k)?,
            e2: *self.e2.get(k)?,
            u: *self.u.get(k)?,
            u_unsat: *self.u_unsat.get(k)?,
            s: *self.s.get(k)?,
            xi: *self.xi.get(k)?,
            rho: *self.rho.get(k)?,
            gain: *self.gain.get(k)?,
            region: if *self.region.get(k)? == 0 {
                Region::Inner
            } else {
                Region::Outer
            },
            saturated: *self.saturated.get(k)?,
            d: *self.d.get(k)?,
        })
    }
    /// All rows in order.
    pub fn rows(&self) -> impl Iterator<Item = Row> + '_ {
        (0..self.len()).filter_map(|k| self.row(k))
    }
    /// |e1| / rho per row.
    pub fn normalized(&self) -> Vec<f64> {
        self.e1
            .iter()
            .zip(&self.rho)
            .map(|(e, r)| e.abs() / r)
            .collect()
    }
    /// The column names of [`Trace::write_csv`].
    pub const CSV_HEADER: [&'static str; 13] = [
        "t",
        "e1",
        "e2",
        "u",
        "u_unsat",
        "s",
        "xi",
        "rho",
        "e1_over_rho",
        "gain",
        "region",
        "saturated",
        "d",
    ];
    /// Writes the trace as CSV (header row, one row per step; xi is empty where the law
    /// did not compute it). Values are printed with Rust's shortest round-trip format,
    /// except t, printed as the grid's decimal ([`csv_time`]: `0.018`, not
    /// `0.018000000000000002`).
    pub fn write_csv<W: std::io::Write>(&self, mut w: W) -> std::io::Result<()> {
        writeln!(w, "{}", Self::CSV_HEADER.join(","))?;
        for r in self.rows() {
            let xi = r.xi.map(csv_num).unwrap_or_default();
            writeln!(
                w,
                "{},{},{},{},{},{},{},{},{},{},{},{},{}",
                csv_time(r.t),
                csv_num(r.e1),
                csv_num(r.e2),
                csv_num(r.u),
                csv_num(r.u_unsat),
                csv_num(r.s),
                xi,
                csv_num(r.rho),
                csv_num(r.e1.abs() / r.rho),
                csv_num(r.gain),
                r.region.code(),
                u8::from(r.saturated),
                csv_num(r.d)
            )?;
        }
        Ok(())
    }
}

/// A grid time t_k = k dt for CSV: the shortest decimal within two ulps of `t` (so
/// 18 * 0.001 = 0.018000000000000002 prints `0.018`, the time the grid means); a value
/// with no such short form prints as [`csv_num`] does. The text reads back to within two
/// ulps of `t`.
pub fn csv_time(t: f64) -> String {
    if t.is_finite() && t != 0.0 {
        // Two ulps of |t| (the next float up, from its bits: t is finite and non-zero).
        let a = t.abs();
        let tol = 2.0 * (f64::from_bits(a.to_bits() + 1) - a);
        for p in 0..16 {
            let text = format!("{t:.p$e}");
            if let Ok(r) = text.parse::<f64>()
                && (r - t).abs() <= tol
            {
                return csv_num(r);
            }
        }
    }
    csv_num(t)
}

/// A number for CSV: the shortest text that reads back to the same f64, in exponent
/// form for |v| < 1e-5 or |v| >= 1e16 (where plain decimals run to hundreds of digits).
pub fn csv_num(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-5..1e16).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

impl Recorder for Trace {
    #[inline]
    fn record(&mut self, r: &Row) {
        self.t.push(r.t);
        self.e1.push(r.e1);
        self.e2.push(r.e2);
        self.u.push(r.u);
        self.u_unsat.push(r.u_unsat);
        self.s.push(r.s);
        self.xi.push(r.xi);
        self.rho.push(r.rho);
        self.gain.push(r.gain);
        self.region.push(r.region.code());
        self.saturated.push(r.saturated);
        self.d.push(r.d);
    }
    #[inline(never)]
    fn exit(&mut self, exit: &Exit) {
        if let Some(last) = self.len().checked_sub(1).and_then(|k| self.row(k)) {
            self.record(&exit.row(&last));
        }
    }
    /// The stop is the run's result, not a column: nothing to store.
    fn stopped(&mut self, _stop: &crate::simulate::Stop) {}
    fn reserve(&mut self, n: usize) {
        self.t.reserve(n);
        self.e1.reserve(n);
        self.e2.reserve(n);
        self.u.reserve(n);
        self.u_unsat.reserve(n);
        self.s.reserve(n);
        self.xi.reserve(n);
        self.rho.reserve(n);
        self.gain.reserve(n);
        self.region.reserve(n);
        self.saturated.reserve(n);
        self.d.reserve(n);
    }
}
