//! Outward-rounded interval arithmetic on f64, enough for the command bound: every
//! operation computes its endpoints in round-to-nearest and then widens them by one ulp
//! ([`next_down`] / [`next_up`]), which encloses the exact result of + - * / because each
//! correctly rounded endpoint is within half an ulp. The transcendental functions used
//! (exp, erf, powf) are monotone on the arguments given; their endpoints come from the
//! platform's libm (error below a few ulps) and are widened by [`LIBM_ULPS`] ulps.
//!
//! No maintained interval crate fits: `inari` needs x86-64 target features (and the
//! workspace builds on stable for any target), so this module is small on purpose and
//! tested for enclosure against dense point evaluation.

use ppsmc_core::Real;
use std::ops::{Mul, Neg};

/// The ulps added on each side of a libm result.
pub const LIBM_ULPS: u32 = 4;

/// A closed interval [lo, hi] (lo <= hi; infinite endpoints allowed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Iv {
    /// Lower endpoint.
    pub lo: f64,
    /// Upper endpoint.
    pub hi: f64,
}

/// The next double above x (x for +inf and NaN; the MSRV predates `f64::next_up`).
pub fn next_up(x: f64) -> f64 {
    if x.is_nan() || x == f64::INFINITY {
        return x;
    }
    if x == 0.0 {
        return f64::from_bits(1);
    }
    let b = x.to_bits();
    f64::from_bits(if x > 0.0 { b + 1 } else { b - 1 })
}

/// The next double below x.
pub fn next_down(x: f64) -> f64 {
    -next_up(-x)
}

fn down(x: f64, n: u32) -> f64 {
    (0..n).fold(x, |a, _| next_down(a))
}

fn up(x: f64, n: u32) -> f64 {
    (0..n).fold(x, |a, _| next_up(a))
}

impl Iv {
    /// [lo, hi] as given (no widening).
    pub fn new(lo: f64, hi: f64) -> Self {
        Self {
            lo: lo.min(hi),
            hi: hi.max(lo),
        }
    }
    /// The point interval [x, x].
    pub fn point(x: f64) -> Self {
        Self { lo: x, hi: x }
    }
    fn out(lo: f64, hi: f64) -> Self {
        if lo.is_nan() || hi.is_nan() {
            return Self::new(f64::NEG_INFINITY, f64::INFINITY);
        }
        Self {
            lo: next_down(lo),
            hi: next_up(hi),
        }
    }
    /// Midpoint.
    pub fn mid(self) -> f64 {
        0.5 * self.lo + 0.5 * self.hi
    }
    /// Width.
    pub fn width(self) -> f64 {
        self.hi - self.lo
    }
    /// max |x| over the interval.
    pub fn mag(self) -> f64 {
        self.lo.abs().max(self.hi.abs())
    }
    /// The convex hull of both.
    pub fn hull(self, o: Self) -> Self {
        Self::new(self.lo.min(o.lo), self.hi.max(o.hi))
    }
    /// The two halves.
    pub fn split(self) -> (Self, Self) {
        let m = self.mid();
        (Self::new(self.lo, m), Self::new(m, self.hi))
    }
    /// Whether x lies inside.
    pub fn contains(self, x: f64) -> bool {
        self.lo <= x && x <= self.hi
    }
    /// Product with a constant.
    pub fn scale(self, k: f64) -> Self {
        self.mul(Self::point(k))
    }
    /// |x| (exact).
    pub fn abs(self) -> Self {
        if self.lo >= 0.0 {
            self
        } else if self.hi <= 0.0 {
            self.neg()
        } else {
            Self::new(0.0, self.mag())
        }
    }
    /// x^2 (tighter than x * x when the interval contains 0).
    pub fn sqr(self) -> Self {
        let a = self.abs();
        Self::out(a.lo * a.lo, a.hi * a.hi).max0()
    }
    fn max0(self) -> Self {
        Self::new(self.lo.max(0.0), self.hi.max(0.0))
    }
    /// A monotone nondecreasing function applied to the endpoints, widened by libm ulps.
    pub fn mono_up(self, f: impl Fn(f64) -> f64) -> Self {
        self.mono_up_ulps(f, LIBM_ULPS)
    }
    /// A monotone nondecreasing function applied to the endpoints, widened by `n` ulps
    /// (for a composite of a few correctly rounded or libm operations).
    pub fn mono_up_ulps(self, f: impl Fn(f64) -> f64, n: u32) -> Self {
        let (lo, hi) = (f(self.lo), f(self.hi));
        if lo.is_nan() || hi.is_nan() {
            return Self::new(f64::NEG_INFINITY, f64::INFINITY);
        }
        Self::new(down(lo, n), up(hi, n))
    }
    /// e^x.
    pub fn exp(self) -> Self {
        self.mono_up(f64::exp).max0()
    }
    /// erf(x), clamped to [-1, 1].
    pub fn erf(self) -> Self {
        let e = self.mono_up(Real::erf);
        Self::new(e.lo.max(-1.0), e.hi.min(1.0))
    }
    /// x^p for x >= 0 (the part below 0 is dropped) and p > 0.
    pub fn powf(self, p: f64) -> Self {
        let a = self.max0();
        a.mono_up(|x| x.powf(p)).max0()
    }
    /// max(self, o) elementwise.
    pub fn max(self, o: Self) -> Self {
        Self::new(self.lo.max(o.lo), self.hi.max(o.hi))
    }
}

impl std::ops::Add for Iv {
    type Output = Iv;
    fn add(self, o: Self) -> Self {
        Self::out(self.lo + o.lo, self.hi + o.hi)
    }
}

impl std::ops::Sub for Iv {
    type Output = Iv;
    fn sub(self, o: Self) -> Self {
        Self::out(self.lo - o.hi, self.hi - o.lo)
    }
}

impl std::ops::Mul for Iv {
    type Output = Iv;
    fn mul(self, o: Self) -> Self {
        let p = [
            self.lo * o.lo,
            self.lo * o.hi,
            self.hi * o.lo,
            self.hi * o.hi,
        ];
        // 0 * inf is NaN: an unbounded factor gives an unbounded product.
        if p.iter().any(|x| x.is_nan()) {
            return Self::new(f64::NEG_INFINITY, f64::INFINITY);
        }
        let lo = p.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = p.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Self::out(lo, hi)
    }
}

impl std::ops::Div for Iv {
    type Output = Iv;
    fn div(self, o: Self) -> Self {
        if o.lo <= 0.0 && o.hi >= 0.0 {
            return Self::new(f64::NEG_INFINITY, f64::INFINITY);
        }
        let q = [
            self.lo / o.lo,
            self.lo / o.hi,
            self.hi / o.lo,
            self.hi / o.hi,
        ];
        let lo = q.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Self::out(lo, hi)
    }
}

impl std::ops::Neg for Iv {
    type Output = Iv;
    fn neg(self) -> Self {
        Self::new(-self.hi, -self.lo)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every operation encloses the point results on a dense grid of its arguments.
    #[test]
    fn operations_enclose_point_values() {
        let boxes = [
            Iv::new(-2.0, 3.0),
            Iv::new(0.1, 0.7),
            Iv::new(-1.3, -0.2),
            Iv::new(1e-300, 1e-3),
        ];
        let pts = |b: Iv| {
            (0..=40).map(move |i| (b.lo + b.width() * f64::from(i) / 40.0).clamp(b.lo, b.hi))
        };
        for a in boxes {
            for b in boxes {
                let (s, d, m, q) = (a + b, a - b, a * b, a / b);
                for x in pts(a) {
                    assert!(a.exp().contains(x.exp()) && a.erf().contains(Real::erf(x)));
                    assert!(a.sqr().contains(x * x) && a.abs().contains(x.abs()));
                    if x >= 0.0 {
                        assert!(a.powf(0.7).contains(x.powf(0.7)));
                    }
                    for y in pts(b) {
                        assert!(s.contains(x + y) && d.contains(x - y) && m.contains(x * y));
                        if y != 0.0 {
                            assert!(q.contains(x / y), "{x} / {y} not in {q:?}");
                        }
                    }
                }
            }
        }
    }

    /// Rounding is outward: 0.1 + 0.2 encloses the exact decimal sum, whose nearest
    /// double (0.30000000000000004) lies inside while the interval stays one ulp wide
    /// on each side.
    #[test]
    fn rounding_is_outward_and_tight() {
        let s = Iv::point(0.1) + Iv::point(0.2);
        assert!(s.lo < 0.1 + 0.2 && s.hi > 0.1 + 0.2);
        assert_eq!(next_up(next_up(s.lo)), s.hi);
        assert_eq!(next_up(-f64::from_bits(1)), -0.0);
        assert_eq!(next_down(1.0), 1.0 - f64::EPSILON / 2.0);
        assert_eq!(next_up(f64::MAX), f64::INFINITY);
        assert_eq!((Iv::new(-1.0, 2.0) / Iv::new(-1.0, 1.0)).hi, f64::INFINITY);
        assert_eq!(Iv::new(-3.0, 2.0).sqr().lo, 0.0);
    }
}
