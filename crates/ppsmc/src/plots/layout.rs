//! Data to coordinates: value extents, axis ranges that plotters can always tick,
//! tick-label formatting, lines split at non-finite values and decimated, legend
//! placement, and the word wrap of the notes box.

use std::ops::Range;

use plotters::prelude::SeriesLabelPosition;

use super::Series;
use super::canvas::{LEGEND_PX, NOTE_PX, text_width};
use crate::format;

/// At most this many points per drawn line (min/max decimation keeps the peaks).
const MAX_POINTS: usize = 4000;

/// Running min/max of finite values.
#[derive(Debug, Clone, Copy)]
pub(super) struct Extent {
    /// The smallest finite value added.
    pub(super) lo: f64,
    /// The largest finite value added.
    pub(super) hi: f64,
}

impl Extent {
    pub(super) fn new() -> Self {
        Self {
            lo: f64::INFINITY,
            hi: f64::NEG_INFINITY,
        }
    }
    pub(super) fn add(&mut self, v: f64) {
        if v.is_finite() {
            self.lo = self.lo.min(v);
            self.hi = self.hi.max(v);
        }
    }
    pub(super) fn add_all<'v>(&mut self, vs: impl IntoIterator<Item = &'v f64>) {
        for v in vs {
            self.add(*v);
        }
    }
    pub(super) fn is_empty(&self) -> bool {
        self.lo > self.hi
    }
    /// The range widened by `frac` of its span on both sides (a degenerate or empty range
    /// gets a sensible width).
    pub(super) fn padded(&self, frac: f64) -> (f64, f64) {
        if self.is_empty() {
            return (0.0, 1.0);
        }
        let span = self.hi - self.lo;
        if span <= 1e-12 * self.lo.abs().max(self.hi.abs()).max(1e-300) {
            let w = (self.lo.abs() * 0.1).max(0.5);
            return (self.lo - w, self.hi + w);
        }
        (self.lo - frac * span, self.hi + frac * span)
    }
}

/// The finite (x, y) pairs of two columns (pulled into ±[`AXIS_LIMIT`]), split into runs
/// wherever a value is not finite, each run decimated to at most [`MAX_POINTS`] points.
pub(super) fn segments<'v>(
    xs: impl IntoIterator<Item = &'v f64>,
    ys: impl IntoIterator<Item = f64>,
) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for (&x, y) in xs.into_iter().zip(ys) {
        if x.is_finite() && y.is_finite() {
            cur.push((clamp_coord(x), clamp_coord(y)));
        } else if !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out.into_iter().map(|s| decimate(s, MAX_POINTS)).collect()
}

/// Keeps, per bucket of consecutive points, the first, the lowest, the highest and the
/// last (in their original order), so peaks survive and the path order is kept.
pub(super) fn decimate(points: Vec<(f64, f64)>, max_points: usize) -> Vec<(f64, f64)> {
    if points.len() <= max_points {
        return points;
    }
    let buckets = (max_points / 4).max(1);
    let n = points.len();
    let mut out = Vec::with_capacity(max_points);
    for b in 0..buckets {
        let lo = b * n / buckets;
        let hi = ((b + 1) * n / buckets).clamp(lo + 1, n);
        let slice = &points[lo..hi];
        let (mut imin, mut imax) = (0, 0);
        for (k, p) in slice.iter().enumerate() {
            if p.1 < slice[imin].1 {
                imin = k;
            }
            if p.1 > slice[imax].1 {
                imax = k;
            }
        }
        let mut idx = [0, imin, imax, slice.len() - 1];
        idx.sort_unstable();
        let mut last = usize::MAX;
        for k in idx {
            if k != last {
                out.push(slice[k]);
                last = k;
            }
        }
    }
    out
}

/// Corners a legend can take: (position, x from, x to, y from, y to) as fractions of the
/// plot, y upwards, for a legend of relative size (w, h).
fn corners(w: f64, h: f64) -> [(SeriesLabelPosition, f64, f64, f64, f64); 4] {
    [
        (SeriesLabelPosition::UpperRight, 1.0 - w, 1.0, 1.0 - h, 1.0),
        (SeriesLabelPosition::UpperLeft, 0.0, w, 1.0 - h, 1.0),
        (SeriesLabelPosition::LowerRight, 1.0 - w, 1.0, 0.0, h),
        (SeriesLabelPosition::LowerLeft, 0.0, w, 0.0, h),
    ]
}

/// How many data points (lines resampled finely enough that a long straight segment
/// counts too) fall under a legend in each corner.
fn corner_counts(
    data: &[&[(f64, f64)]],
    x: (f64, f64),
    y: (f64, f64),
    w: f64,
    h: f64,
) -> [usize; 4] {
    let boxes = corners(w, h);
    let mut counts = [0usize; 4];
    let mut hit = |fx: f64, fy: f64| {
        for (c, b) in boxes.iter().enumerate() {
            if fx >= b.1 && fx <= b.2 && fy >= b.3 && fy <= b.4 {
                counts[c] += 1;
            }
        }
    };
    let norm = |p: (f64, f64)| ((p.0 - x.0) / (x.1 - x.0), (p.1 - y.0) / (y.1 - y.0));
    for pts in data {
        let mut prev: Option<(f64, f64)> = None;
        for &p in pts.iter() {
            let q = norm(p);
            if let Some(o) = prev {
                let d = (q.0 - o.0).hypot(q.1 - o.1);
                let steps = ((d / 0.01).ceil() as usize).min(200);
                for k in 1..steps {
                    let f = k as f64 / steps as f64;
                    hit(o.0 + f * (q.0 - o.0), o.1 + f * (q.1 - o.1));
                }
            }
            hit(q.0, q.1);
            prev = Some(q);
        }
    }
    counts
}

/// Picks the legend corner that covers the fewest data points; if every corner covers
/// some, widens the y range upwards so that the legend sits above the data. Returns the
/// (possibly widened) y range and the corner.
pub(super) fn fit_legend(
    data: &[&[(f64, f64)]],
    labels: &[&str],
    plot_px: (f64, f64),
    x: (f64, f64),
    y: (f64, f64),
) -> ((f64, f64), SeriesLabelPosition) {
    let (w, h) = legend_fracs(labels, plot_px);
    let (w, h) = (w.clamp(0.05, 0.95), h.clamp(0.05, 0.6));
    let counts = corner_counts(data, x, y, w, h);
    let best = (0..4).min_by_key(|&c| counts[c]).unwrap_or(0);
    if counts[best] == 0 {
        return (y, corners(w, h)[best].0.clone());
    }
    let keep = 1.0 - h - 0.02;
    let hi = y.0 + (y.1 - y.0) / keep;
    let counts = corner_counts(data, x, (y.0, hi), w, h);
    let pos = if counts[1] < counts[0] {
        SeriesLabelPosition::UpperLeft
    } else {
        SeriesLabelPosition::UpperRight
    };
    ((y.0, hi), pos)
}

/// Estimated legend box size as fractions of a plot of `plot_px` pixels (the legend is
/// placed 10 px from the plot edge; the estimate includes that margin).
fn legend_fracs(labels: &[&str], plot_px: (f64, f64)) -> (f64, f64) {
    let widest = labels
        .iter()
        .map(|l| text_width(LEGEND_PX, l))
        .fold(0.0, f64::max);
    let w = widest + 70.0;
    let h = labels.len() as f64 * (LEGEND_PX + 4.0) + 26.0;
    (w / plot_px.0, h / plot_px.1)
}

/// No axis end lies beyond ±this, and no drawn coordinate either (see [`clamp_coord`]):
/// plotters' tick search needs a finite span (2e300 at most here), and an infinite one
/// (±1e308 data) makes it loop forever.
pub(super) const AXIS_LIMIT: f64 = 1e300;
/// The smallest axis span; a narrower range is widened around its middle.
pub(super) const MIN_AXIS_SPAN: f64 = 1e-200;

/// The coordinate range of a chart axis, from the wanted `(lo, hi)`: every
/// `build_cartesian_2d` goes through here, so plotters always gets a finite range with a
/// finite, positive span. Ends beyond ±[`AXIS_LIMIT`] (or infinite) are clamped to it, a
/// NaN end is replaced by the other end (or the range is 0..1), and a range narrower than
/// [`MIN_AXIS_SPAN`] or 1e-12 of its magnitude is widened around its middle.
pub(super) fn axis_range((a, b): (f64, f64)) -> Range<f64> {
    let fix = |v: f64| (!v.is_nan()).then(|| v.clamp(-AXIS_LIMIT, AXIS_LIMIT));
    let (lo, hi) = match (fix(a), fix(b)) {
        (Some(a), Some(b)) => (a.min(b), a.max(b)),
        (Some(v), None) | (None, Some(v)) => (v, v),
        (None, None) => (0.0, 1.0),
    };
    let mag = lo.abs().max(hi.abs());
    if hi - lo >= (mag * 1e-12).max(MIN_AXIS_SPAN) {
        return lo..hi;
    }
    let mid = lo / 2.0 + hi / 2.0;
    let w = (mag * 0.1).max(0.5);
    (mid - w).max(-AXIS_LIMIT)..(mid + w).min(AXIS_LIMIT)
}

/// A value to draw, pulled into ±[`AXIS_LIMIT`] so that it lies inside an axis built by
/// [`axis_range`] from the data (plotters does not clip polygons, and a vertex millions of
/// plot heights away would make the fill sweep over billions of pixel rows).
pub(super) fn clamp_coord(v: f64) -> f64 {
    v.clamp(-AXIS_LIMIT, AXIS_LIMIT)
}

/// Tick-label formatter of an axis over `range` with at most `ticks` labels:
/// [`format::sig`] with enough significant digits to tell neighbouring ticks apart (at least
/// 4), and rounding noise around zero (e.g. `-1.4e-17` for the tick at 0) printed as `0`.
pub(super) fn tick_formatter(range: &Range<f64>, ticks: usize) -> impl Fn(&f64) -> String + use<> {
    let span = (range.end - range.start).abs();
    // Plotters' tick step is at least span / ticks.
    let step = span / ticks.max(1) as f64;
    let mag = range.start.abs().max(range.end.abs());
    let sig = if step > 0.0 && step.is_finite() && mag > 0.0 && mag.is_finite() {
        (mag.log10().floor() - step.log10().floor() + 1.0).clamp(4.0, 15.0) as usize
    } else {
        4
    };
    let zero = step * 1e-6;
    move |v: &f64| {
        let v = if v.abs() <= zero { 0.0 } else { *v };
        format::sig(v, sig)
    }
}

/// Greedy word wrap of each note to `width_px` pixels of [`NOTE_PX`] text; continuation
/// lines are indented.
pub(super) fn wrap_notes(notes: &[String], width_px: f64) -> Vec<String> {
    const INDENT: &str = "    ";
    let mut lines = Vec::new();
    for note in notes {
        let mut line = String::new();
        for word in note.split_whitespace() {
            let candidate = if line.is_empty() || line == INDENT {
                format!("{line}{word}")
            } else {
                format!("{line} {word}")
            };
            if line.trim().is_empty() || text_width(NOTE_PX, &candidate) <= width_px {
                line = candidate;
            } else {
                lines.push(std::mem::replace(&mut line, format!("{INDENT}{word}")));
            }
        }
        if !line.trim().is_empty() {
            lines.push(line);
        }
    }
    lines
}

pub(super) fn notes_box_height(lines: usize) -> u32 {
    if lines == 0 {
        0
    } else {
        (lines as f64 * (NOTE_PX * 1.45) + 60.0).ceil() as u32
    }
}

/// The time span of all series (no margin: the curves start and end at the frame), as a
/// drawable axis range (see [`axis_range`]).
pub(super) fn time_range(series: &[Series<'_>]) -> (f64, f64) {
    let mut t = Extent::new();
    for s in series {
        t.add_all(&s.trace.t);
    }
    let r = axis_range(t.padded(0.0));
    (r.start, r.end)
}

/// The y extent of a set of lines.
pub(super) fn extent_of(segs: &[Vec<(f64, f64)>]) -> Extent {
    let mut e = Extent::new();
    for seg in segs {
        e.add_all(seg.iter().map(|p| &p.1));
    }
    e
}

#[cfg(test)]
mod tests {
    use super::*;
    use plotters::coord::types::RangedCoordf64;

    #[test]
    fn decimation_keeps_extremes_and_order() {
        let pts: Vec<(f64, f64)> = (0..10_000)
            .map(|k| (k as f64, if k == 5_003 { 9.0 } else { 0.0 }))
            .collect();
        let d = decimate(pts, 400);
        assert!(d.len() <= 400);
        assert!(d.iter().any(|p| p.1 == 9.0));
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0));
    }

    #[test]
    fn tick_labels_are_short_and_never_negative_zero() {
        // Tick labels: rounding noise at zero reads 0; huge ticks are short.
        let f = tick_formatter(&(-0.5..0.5), 8);
        assert_eq!(f(&-1.3877787807814457e-17), "0");
        assert_eq!(f(&-0.0), "0");
        assert_eq!(f(&-0.2), "-0.2");
        let f = tick_formatter(&(-1e300..1e300), 8);
        assert_eq!(f(&-5e299), "-5e299");
        assert_eq!(f(&0.0), "0");
        for v in [1.97e199, 1e90, -3.3e120] {
            assert!(f(&v).len() <= 10, "{}", f(&v));
        }
        // A narrow axis far from zero still tells its ticks apart.
        let f = tick_formatter(&(1000.0..1001.0), 8);
        assert_eq!(f(&1000.2), "1000.2");
        assert_eq!(f(&1000.4), "1000.4");
    }

    #[test]
    fn axis_ranges_are_finite_and_plotters_finds_ticks() {
        use plotters::coord::ranged1d::Ranged;
        let m = f64::MAX;
        let cases = [
            (-1.06e308, 1.06e308),
            (-1e308, 1e308),
            (f64::NEG_INFINITY, f64::INFINITY),
            (-m, m),
            (m, m),
            (-m, -m),
            (f64::NAN, f64::NAN),
            (f64::NAN, 3.0),
            (0.0, f64::INFINITY),
            (1e300, 1e300),
            (0.0, 0.0),
            (1e-310, 2e-310),
            (1e-300, 3e-300),
            (1e20, 1e20 + 1.0),
            (5.0, -5.0),
            (-0.5, 0.5),
        ];
        for (a, b) in cases {
            let r = axis_range((a, b));
            let span = r.end - r.start;
            assert!(
                r.start.is_finite() && r.end.is_finite() && span.is_finite() && span > 0.0,
                "({a:e}, {b:e}) -> {r:?}"
            );
            assert!(r.start >= -AXIS_LIMIT && r.end <= AXIS_LIMIT, "{r:?}");
            let inside = |v: f64| (-AXIS_LIMIT..=AXIS_LIMIT).contains(&v);
            if inside(a)
                && inside(b)
                && (b - a).abs() > MIN_AXIS_SPAN.max(1e-9 * a.abs().max(b.abs()))
            {
                assert_eq!(r, a.min(b)..a.max(b), "a drawable range is kept");
            }
            let ticks = RangedCoordf64::from(r.clone()).key_points(8);
            assert!(!ticks.is_empty() && ticks.len() <= 8, "{r:?}: {ticks:?}");
            assert!(ticks.iter().all(|t| t.is_finite()), "{r:?}: {ticks:?}");
        }
        assert_eq!(axis_range((-0.5, 2.0)), -0.5..2.0);
    }
}
