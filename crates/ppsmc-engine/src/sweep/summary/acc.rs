//! One-pass aggregates of a metric with memory independent of the number of runs: exact
//! count, sum (the mean), min and max; the median exact while a group holds at most
//! [`EXACT_CAP`] values, then from a DDSketch-style logarithmic histogram with relative
//! error at most [`SKETCH_ALPHA`] (Masson, Rim and Lee, "DDSketch", VLDB 2019), its
//! buckets capped at [`MAX_BUCKETS`] per sign (beyond, the smallest magnitudes are
//! merged, which only the lowest quantiles would feel).

use super::{Agg, NonFinite};
use std::collections::BTreeMap;

/// Values kept exactly per group and metric (the median is exact up to this count).
pub const EXACT_CAP: usize = 4096;
/// Relative error of the sketch's median beyond [`EXACT_CAP`] values.
pub const SKETCH_ALPHA: f64 = 0.01;
/// Buckets per sign of a sketch.
pub const MAX_BUCKETS: usize = 2048;

/// A logarithmic histogram: bucket k of sign s holds the values with
/// `gamma^(k-1) < |x| <= gamma^k`, gamma = (1 + a) / (1 - a).
#[derive(Debug, Clone, Default)]
struct Sketch {
    pos: BTreeMap<i32, u64>,
    neg: BTreeMap<i32, u64>,
    zero: u64,
}

fn ln_gamma() -> f64 {
    // libm (pure Rust): the same buckets on every CPU, so merged shards agree.
    libm::log((1.0 + SKETCH_ALPHA) / (1.0 - SKETCH_ALPHA))
}

impl Sketch {
    fn add(&mut self, x: f64) {
        let a = x.abs();
        if a < f64::MIN_POSITIVE {
            self.zero += 1;
            return;
        }
        let k = (libm::log(a) / ln_gamma()).ceil() as i32;
        let store = if x > 0.0 {
            &mut self.pos
        } else {
            &mut self.neg
        };
        *store.entry(k).or_default() += 1;
        if store.len() > MAX_BUCKETS
            && let Some((k0, c0)) = store.pop_first()
            && let Some(mut next) = store.first_entry()
        {
            debug_assert!(k0 < *next.key());
            *next.get_mut() += c0;
        }
    }

    /// The representative of bucket k: within a relative `SKETCH_ALPHA` of every value
    /// in it.
    fn value(k: i32) -> f64 {
        let g = libm::exp(ln_gamma());
        2.0 * libm::exp(f64::from(k) * ln_gamma()) / (g + 1.0)
    }

    /// The value of rank `rank` (0-based) in increasing order.
    fn at_rank(&self, rank: u64) -> Option<f64> {
        let mut seen = 0;
        for (&k, &c) in self.neg.iter().rev() {
            seen += c;
            if rank < seen {
                return Some(-Self::value(k));
            }
        }
        seen += self.zero;
        if rank < seen {
            return Some(0.0);
        }
        for (&k, &c) in &self.pos {
            seen += c;
            if rank < seen {
                return Some(Self::value(k));
            }
        }
        None
    }
}

/// The streaming aggregate of one metric over one group of runs.
#[derive(Debug, Clone, Default)]
pub(super) struct MetricAcc {
    n: u64,
    sum: f64,
    min: f64,
    max: f64,
    exact: Vec<f64>,
    sketch: Option<Sketch>,
    non_finite: NonFinite,
    exact_only: bool,
}

impl MetricAcc {
    /// An aggregate that never switches to the sketch.
    pub(super) fn exact() -> Self {
        Self {
            exact_only: true,
            ..Self::default()
        }
    }

    /// Adds one value (a non-finite one is counted, not aggregated).
    pub(super) fn push(&mut self, v: f64) {
        if !v.is_finite() {
            let nf = &mut self.non_finite;
            if v.is_nan() {
                nf.nan += 1;
            } else if v > 0.0 {
                nf.inf += 1;
            } else {
                nf.neg_inf += 1;
            }
            return;
        }
        if self.n == 0 {
            (self.min, self.max) = (v, v);
        } else {
            self.min = self.min.min(v);
            self.max = self.max.max(v);
        }
        self.n += 1;
        self.sum += v;
        match &mut self.sketch {
            Some(s) => s.add(v),
            None if self.exact_only || self.exact.len() < EXACT_CAP => self.exact.push(v),
            None => {
                let mut s = Sketch::default();
                for x in self.exact.drain(..).chain([v]) {
                    s.add(x);
                }
                self.exact = Vec::new();
                self.sketch = Some(s);
            }
        }
    }

    /// Whether the median came from the sketch.
    pub(super) fn sketched(&self) -> bool {
        self.sketch.is_some()
    }

    /// The aggregates: those of [`Agg::of`] while exact.
    pub(super) fn finish(mut self) -> Agg {
        let non_finite = self.non_finite;
        if self.n == 0 {
            return Agg {
                non_finite,
                ..Agg::default()
            };
        }
        let median = match &self.sketch {
            Some(s) => s.at_rank((self.n - 1) / 2),
            None => {
                self.exact.sort_by(f64::total_cmp);
                exact_median(&self.exact)
            }
        };
        Agg {
            min: Some(self.min),
            median,
            mean: Some(self.sum / self.n as f64),
            max: Some(self.max),
            non_finite,
        }
    }
}

/// The median of sorted values (the mean of the two middle ones for an even count).
pub(super) fn exact_median(v: &[f64]) -> Option<f64> {
    let n = v.len();
    if n % 2 == 1 {
        v.get(n / 2).copied()
    } else {
        match (v.get((n / 2).wrapping_sub(1)), v.get(n / 2)) {
            (Some(a), Some(b)) => Some(0.5 * (a + b)),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_up_to_the_cap_then_within_the_sketch_s_relative_error() {
        // Values 1..=n in a scrambled order: the true median is (n + 1) / 2.
        for n in [EXACT_CAP as u64, 100_000] {
            let mut a = MetricAcc::default();
            for i in 0..n {
                a.push(((i * 7919) % n + 1) as f64);
            }
            let sketched = a.sketched();
            let agg = a.finish();
            let true_median = (n + 1) as f64 / 2.0;
            let med = agg.median.unwrap_or(f64::NAN);
            if sketched {
                // The sketch's median is the value of rank (n - 1) / 2, n/2 here,
                // within the relative error alpha.
                let rank_value = (n / 2) as f64;
                assert!(
                    ((med - rank_value) / rank_value).abs() <= SKETCH_ALPHA,
                    "{med}"
                );
            } else {
                assert_eq!(med, true_median);
            }
            assert_eq!(sketched, n > EXACT_CAP as u64);
            assert_eq!(agg.min, Some(1.0));
            assert_eq!(agg.max, Some(n as f64));
            assert_eq!(agg.mean, Some(true_median));
        }
    }

    #[test]
    fn non_finite_values_are_counted_apart_and_negative_values_sketch() {
        let mut a = MetricAcc::default();
        for v in [f64::INFINITY, f64::NAN, -1.0, f64::NEG_INFINITY] {
            a.push(v);
        }
        let agg = a.finish();
        assert_eq!(
            (agg.min, agg.max, agg.median),
            (Some(-1.0), Some(-1.0), Some(-1.0))
        );
        assert_eq!(
            (
                agg.non_finite.inf,
                agg.non_finite.neg_inf,
                agg.non_finite.nan
            ),
            (1, 1, 1)
        );
        let mut s = Sketch::default();
        for v in [-4.0, -2.0, 0.0, 3.0, 5.0] {
            s.add(v);
        }
        let got: Vec<f64> = (0..5).filter_map(|r| s.at_rank(r)).collect();
        for (g, w) in got.iter().zip([-4.0, -2.0, 0.0, 3.0, 5.0]) {
            assert!((g - w).abs() <= SKETCH_ALPHA * w.abs(), "{got:?}");
        }
    }

    /// A one-run-per-point record with J_u = `ju`, J_peak = `jp`, stopping with `stop`.
    fn rec(index: u64, ju: f64, jp: f64, stop: crate::sweep::StopCode) -> crate::sweep::Record {
        let mut r = crate::sweep::Record::infeasible(index, 0, index, None, None, [1.0, 0.0]);
        (r.j_u, r.j_peak, r.j_viol, r.iae, r.ise, r.peak_u) = (ju, jp, 0.0, 1.0, 1.0, 1.0);
        (r.chattering, r.saturated_fraction, r.time_outside) = (0.0, 0.0, 0.0);
        (r.violations, r.exited, r.stop) = (Some(0), Some(false), stop);
        r
    }

    #[test]
    fn statistics_cover_completed_runs_and_the_worst_case_every_simulated_run() {
        use crate::sweep::StopCode::{EnvelopeLeft, Horizon, InfeasibleInitial, NonFinite};
        let m = crate::sweep::Sweep::from_text(
            "base = \"paper-second-order\"\ncontroller = \"ppf\"\n[monte_carlo]\nruns = 6\n",
            "t.toml",
            None,
            "t",
        )
        .map(|s| s.manifest)
        .ok();
        let Some(m) = m else {
            panic!("sweep");
        };
        let recs = [
            rec(0, 2.0, 0.5, Horizon),
            rec(1, f64::INFINITY, 0.7, Horizon),
            rec(2, 0.0, 0.0, NonFinite), // stopped at its first step: zeros
            rec(3, 9.0, 1.5, EnvelopeLeft),
            rec(4, 4.0, 0.6, Horizon),
            rec(5, f64::NAN, f64::NAN, InfeasibleInitial),
        ];
        let mut acc = super::super::SummaryAcc::new(&m);
        for r in &recs {
            acc.push(r);
        }
        let s = acc.finish();
        let o = &s.overall;
        assert_eq!((o.runs, o.completed), (6, 3));
        assert_eq!(o.not_completed, vec![2, 3, 5]);
        let ju = o.metrics.get("J_u").copied().unwrap_or_default();
        // Runs 0 and 4 (finite), run 1 counted as inf; the zeros of run 2 are not in.
        assert_eq!(
            (ju.min, ju.median, ju.max, ju.mean),
            (Some(2.0), Some(3.0), Some(4.0), Some(3.0))
        );
        assert_eq!(ju.non_finite.inf, 1);
        let jp = o.metrics.get("J_peak").copied().unwrap_or_default();
        assert_eq!((jp.min, jp.max), (Some(0.5), Some(0.7)));
        // The worst cases: J_u = +inf (run 1), J_peak 1.5 of the run that left (run 3).
        let w = |k: &str| s.worst_case.get(k).map(|w| (w.value, w.index));
        assert_eq!(w("J_u"), Some((f64::INFINITY, 1)));
        assert_eq!(w("J_peak"), Some((1.5, 3)));
        let json = serde_json::to_string(&s).unwrap_or_default();
        assert!(
            json.contains("\"value\":\"inf\"") && json.contains("\"inf\":1"),
            "{json}"
        );
        assert!(
            !json.contains("median_method"),
            "every median exact: {json}"
        );
    }
}
