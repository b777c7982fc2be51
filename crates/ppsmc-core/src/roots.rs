//! The one root finder: bisection of a bracket, and the doubling that finds a bracket.
//!
//! Every search of the workspace for a point where a monotone quantity crosses a level
//! (the theory's residual radii, the analysis's r* and barrier root, the tuner's
//! smallest actuator limit) halves a bracket with [`bisect`]; [`first_ge`] and
//! [`last_le`] are its two readings for a function g.

use crate::Real;

/// Halves the bracket [lo, hi] at most `max_iter` times: the midpoint (lo + hi) / 2
/// replaces hi when `upper(mid)` is true and lo otherwise. Stops early when the midpoint
/// is no longer strictly inside the bracket (it cannot shrink any more: full
/// precision). Returns the final bracket (lo, hi).
pub fn bisect<T: Real, F: FnMut(T) -> bool>(
    mut lo: T,
    mut hi: T,
    max_iter: usize,
    mut upper: F,
) -> (T, T) {
    for _ in 0..max_iter {
        let mid = (lo + hi) / T::lit(2.0);
        if !(mid > lo && mid < hi) {
            break;
        }
        if upper(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    (lo, hi)
}

/// For g(lo) < 0 <= g(hi) (g increasing across the bracket): the upper end of the final
/// bracket of [`bisect`] with `g >= 0` as the upper side, i.e. the smallest point found
/// with g >= 0 (to rounding).
pub fn first_ge<T: Real, F: Fn(T) -> T>(g: F, lo: T, hi: T, max_iter: usize) -> T {
    bisect(lo, hi, max_iter, |x| g(x) >= T::zero()).1
}

/// For g(lo) <= 0 < g(hi): the lower end of the final bracket of [`bisect`] with
/// `g > 0` as the upper side, i.e. the largest point found with g <= 0.
pub fn last_le<T: Real, F: Fn(T) -> T>(g: F, lo: T, hi: T, max_iter: usize) -> T {
    bisect(lo, hi, max_iter, |x| g(x) > T::zero()).0
}

/// The first of start, 2 start, 4 start, ... at which `done` holds, doubling at most
/// `max_doublings` times; `None` when it never holds or the point stops being finite.
pub fn double_until<T: Real, F: FnMut(T) -> bool>(
    start: T,
    max_doublings: usize,
    mut done: F,
) -> Option<T> {
    let mut x = start;
    let mut n = 0;
    while !done(x) {
        x = x * T::lit(2.0);
        n += 1;
        if n > max_doublings || !x.is_finite() {
            return None;
        }
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The loops these functions replaced, as they were written.
    fn old_first_ge<F: Fn(f64) -> f64>(g: F, mut lo: f64, mut hi: f64) -> f64 {
        for _ in 0..400 {
            let mid = (lo + hi) / 2.0;
            if mid <= lo || mid >= hi {
                break;
            }
            if g(mid) >= 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        hi
    }

    fn old_last_le<F: Fn(f64) -> f64>(g: F, mut lo: f64, mut hi: f64) -> f64 {
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if !(mid > lo && mid < hi) {
                break;
            }
            if g(mid) > 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        lo
    }

    #[test]
    fn bit_identical_to_the_loops_it_replaced() {
        let cases: [(f64, f64, f64); 5] = [
            (2.0, 0.0, 3.0),
            (1e-300, 0.0, 1.0),
            (0.7, 0.25, 0.5),
            (123.456, 64.0, 128.0),
            (0.0, -1.0, 1.0),
        ];
        for (root, lo, hi) in cases {
            let g = |x: f64| x * x * x - root * root * root;
            let a = first_ge(g, lo, hi, 400);
            assert_eq!(a.to_bits(), old_first_ge(g, lo, hi).to_bits());
            let b = last_le(g, lo, hi, 200);
            assert_eq!(b.to_bits(), old_last_le(g, lo, hi).to_bits());
        }
    }

    #[test]
    fn brackets_the_root_to_full_precision() {
        let g = |x: f64| x * x - 2.0;
        let (lo, hi) = bisect(1.0, 2.0, 400, |x| g(x) >= 0.0);
        assert!(g(lo) < 0.0 && g(hi) >= 0.0);
        assert_eq!(lo.next_up_compat(), hi);
        assert!((hi - core::f64::consts::SQRT_2).abs() <= 2.0 * f64::EPSILON);
    }

    #[test]
    fn stops_after_max_iter() {
        let mut calls = 0;
        let (lo, hi) = bisect(0.0_f64, 1.0, 4, |x| {
            calls += 1;
            x > 0.3
        });
        assert_eq!(calls, 4);
        assert_eq!((lo, hi), (0.25, 0.3125));
    }

    #[test]
    fn doubling_finds_a_bracket_or_gives_up() {
        assert_eq!(double_until(1.0_f64, 2000, |x| x >= 100.0), Some(128.0));
        assert_eq!(double_until(1.0_f64, 3, |x| x >= 100.0), None);
        assert_eq!(double_until(1.0_f64, 2000, |_| false), None);
        assert_eq!(double_until(5.0_f64, 0, |_| true), Some(5.0));
    }

    trait NextUp {
        fn next_up_compat(self) -> Self;
    }
    impl NextUp for f64 {
        fn next_up_compat(self) -> Self {
            f64::from_bits(self.to_bits() + 1)
        }
    }
}
