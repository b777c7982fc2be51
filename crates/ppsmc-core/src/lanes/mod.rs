//! N runs side by side: a lane value type [`F64x`] (N f64 lanes, N = 4 or 8), lane
//! masks [`Mask`] and a branch-free [`F64x::select`], and the arithmetic trait
//! [`Arith`] implemented by `f64` and by the lane type, over which the crate's
//! polynomial and exponential kernels are written once (see `kernels.rs`): the scalar
//! laws and the lanes evaluate them with the same operations in the same order, so
//! every lane gives the bits of the scalar law.
//!
//! Every element-wise operation is a plain loop over the array, inlined: LLVM
//! vectorises it for whatever target features the enclosing function has (SSE2 on
//! baseline x86-64, AVX2 or AVX-512F in the simulator's dispatched copies). No fused
//! multiply-add is ever used (no `mul_add`; Rust does not contract `a * b + c`), so the
//! results are the same on every instruction set.
//!
//! - [`law`]: the lane step of the three second-order laws ([`law::LaneLaw`]).
//! - [`ppf`]: the exponential performance function stepped on a fixed grid for N lanes.

pub mod law;
pub mod ppf;

use core::ops::{Add, Div, Mul, Neg, Not, Sub};

/// The arithmetic the shared kernels need: `f64` and [`F64x`] implement it with the
/// IEEE operations (element-wise for the lanes).
pub trait Arith:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// The constant `v` (in every lane).
    fn splat(v: f64) -> Self;
    /// 2^n for x = n + 1.5 2^52 with n an integer, |n| <= 1022 (the exponential's
    /// scale, built from the bits of x).
    fn pow2_of_shifted(x: Self) -> Self;
    /// For a positive normal x: (k, f) with x = 2^k (1 + f) and 1 + f in
    /// [sqrt(2)/2, sqrt(2)), k exact as an f64 (the logarithm's reduction, from the
    /// bits of x, as fdlibm's `log` splits it).
    fn log_split(x: Self) -> (Self, Self);
    /// The correctly rounded square root (IEEE 754, the same bits on every path).
    fn sqrt(self) -> Self;
}

/// 1.5 2^52: adding it rounds an f64 of magnitude < 2^51 to an integer, held in the
/// low bits of the sum.
pub(crate) const SHIFT: f64 = 6_755_399_441_055_744.0;

#[inline(always)]
fn pow2_bits(x: f64) -> f64 {
    let k = (x.to_bits() as i64).wrapping_sub(SHIFT.to_bits() as i64);
    f64::from_bits((k.wrapping_add(1023) as u64) << 52)
}

/// [`Arith::log_split`] of one f64: the bits of x moved so that the mantissa lands in
/// [sqrt(2)/2, sqrt(2)) (fdlibm's offset 0x3fe6a09e of the high word), the exponent
/// read as an f64 by adding it to the bits of 1.5 2^52 (exact: integer operations and
/// one exact subtraction, which vectorise on every instruction set).
#[inline(always)]
fn log_split_bits(x: f64) -> (f64, f64) {
    const OFFSET: u64 = 0x3ff0_0000_0000_0000 - 0x3fe6_a09e_0000_0000;
    let ix = x.to_bits().wrapping_add(OFFSET);
    let k = f64::from_bits(SHIFT.to_bits().wrapping_add(ix >> 52)) - (SHIFT + 1023.0);
    let m = f64::from_bits((ix & 0x000f_ffff_ffff_ffff).wrapping_add(0x3fe6_a09e_0000_0000));
    (k, m - 1.0)
}

impl Arith for f64 {
    #[inline(always)]
    fn splat(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn pow2_of_shifted(x: Self) -> Self {
        pow2_bits(x)
    }
    #[inline(always)]
    fn log_split(x: Self) -> (Self, Self) {
        log_split_bits(x)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        libm::sqrt(self)
    }
}

/// N f64 lanes (N = 4 or 8 in the simulator).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(32))]
pub struct F64x<const N: usize>(pub [f64; N]);

/// N lane flags: all bits set (true) or clear (false) per lane.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(C, align(32))]
pub struct Mask<const N: usize>(pub [u64; N]);

macro_rules! lane_binop {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const N: usize> $tr for F64x<N> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                let mut r = self.0;
                for (a, b) in r.iter_mut().zip(o.0) {
                    *a $op b;
                }
                F64x(r)
            }
        }
    };
}
lane_binop!(Add, add, +=);
lane_binop!(Sub, sub, -=);
lane_binop!(Mul, mul, *=);
lane_binop!(Div, div, /=);

impl<const N: usize> Neg for F64x<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(|a| -a)
    }
}

impl<const N: usize> Arith for F64x<N> {
    #[inline(always)]
    fn splat(v: f64) -> Self {
        F64x([v; N])
    }
    #[inline(always)]
    fn pow2_of_shifted(x: Self) -> Self {
        x.map(pow2_bits)
    }
    #[inline(always)]
    fn log_split(x: Self) -> (Self, Self) {
        let (mut k, mut f) = ([0.0; N], [0.0; N]);
        for ((k, f), x) in k.iter_mut().zip(f.iter_mut()).zip(x.0) {
            (*k, *f) = log_split_bits(x);
        }
        (F64x(k), F64x(f))
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        sqrt_lanes(self)
    }
}

/// The square root of every lane, two lanes per SSE2 `sqrtpd` on x86-64 (which the
/// compiler may widen under AVX), and `libm::sqrt` elsewhere and for an odd last lane.
/// The square root is correctly rounded by IEEE 754, so every path gives the same bits.
/// (libm's scalar sqrt, one lane at a time, was the largest cost of the barrier law's
/// middle range in lanes.)
#[inline(always)]
#[allow(unsafe_code)]
fn sqrt_lanes<const N: usize>(x: F64x<N>) -> F64x<N> {
    #[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
    {
        use core::arch::x86_64::{_mm_cvtsd_f64, _mm_set_pd, _mm_sqrt_pd, _mm_unpackhi_pd};
        let mut r = x.0;
        let mut pairs = r.chunks_exact_mut(2);
        for pair in &mut pairs {
            if let [a, b] = pair {
                // SAFETY: these SSE2 intrinsics take and return registers only (no
                // pointers), and this block is compiled only where SSE2 is enabled for
                // the whole crate (it is part of the x86-64 baseline).
                (*a, *b) = unsafe {
                    let v = _mm_sqrt_pd(_mm_set_pd(*b, *a));
                    (_mm_cvtsd_f64(v), _mm_cvtsd_f64(_mm_unpackhi_pd(v, v)))
                };
            }
        }
        for last in pairs.into_remainder() {
            *last = libm::sqrt(*last);
        }
        F64x(r)
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "sse2")))]
    {
        x.map(libm::sqrt)
    }
}

macro_rules! lane_cmp {
    ($f:ident, $op:tt) => {
        /// Element-wise comparison (false where either lane is NaN, as in scalar code).
        #[inline(always)]
        pub fn $f(self, o: Self) -> Mask<N> {
            let mut m = [0_u64; N];
            for ((r, a), b) in m.iter_mut().zip(self.0).zip(o.0) {
                *r = u64::from(a $op b).wrapping_neg();
            }
            Mask(m)
        }
    };
}

impl<const N: usize> F64x<N> {
    /// The value `v` in every lane.
    #[inline(always)]
    pub fn splat(v: f64) -> Self {
        F64x([v; N])
    }
    /// `f` applied to every lane.
    #[inline(always)]
    pub fn map(self, f: impl Fn(f64) -> f64) -> Self {
        let mut r = self.0;
        for a in &mut r {
            *a = f(*a);
        }
        F64x(r)
    }
    /// |x| (the sign bit cleared, as `f64::abs`).
    #[inline(always)]
    pub fn abs(self) -> Self {
        self.map(f64::abs)
    }
    /// Lane l of the value (lanes past N read as 0).
    #[inline(always)]
    pub fn lane(&self, l: usize) -> f64 {
        self.0.get(l).copied().unwrap_or(0.0)
    }
    /// Sets lane l (no effect past N).
    #[inline(always)]
    pub fn set(&mut self, l: usize, v: f64) {
        if let Some(a) = self.0.get_mut(l) {
            *a = v;
        }
    }
    /// `a` where the mask is set, `b` elsewhere, by bit operations (no branch).
    #[inline(always)]
    pub fn select(m: Mask<N>, a: Self, b: Self) -> Self {
        let mut r = [0.0; N];
        for (((r, m), a), b) in r.iter_mut().zip(m.0).zip(a.0).zip(b.0) {
            *r = f64::from_bits((a.to_bits() & m) | (b.to_bits() & !m));
        }
        F64x(r)
    }
    /// Whether every lane is finite (x 0 == 0 exactly for a finite x).
    #[inline(always)]
    pub fn finite(self) -> Mask<N> {
        (self * Self::splat(0.0)).eq(Self::splat(0.0))
    }
    /// The magnitude of `self` with the sign of `sign`, per lane (`f64::copysign`).
    #[inline(always)]
    pub fn copysign(self, sign: Self) -> Self {
        let mut r = self.0;
        for (a, s) in r.iter_mut().zip(sign.0) {
            *a = a.copysign(s);
        }
        F64x(r)
    }
    /// `f64::max` per lane (the non-NaN operand when one is NaN).
    #[inline(always)]
    pub fn max(self, o: Self) -> Self {
        let mut r = self.0;
        for (a, b) in r.iter_mut().zip(o.0) {
            *a = a.max(b);
        }
        F64x(r)
    }
    /// `f64::min` per lane.
    #[inline(always)]
    pub fn min(self, o: Self) -> Self {
        let mut r = self.0;
        for (a, b) in r.iter_mut().zip(o.0) {
            *a = a.min(b);
        }
        F64x(r)
    }
    lane_cmp!(lt, <);
    lane_cmp!(le, <=);
    lane_cmp!(gt, >);
    lane_cmp!(ge, >=);
    lane_cmp!(eq, ==);
}

impl<const N: usize> Not for Mask<N> {
    type Output = Self;
    /// The lanes not set.
    #[inline(always)]
    fn not(self) -> Self {
        let mut r = self.0;
        for a in &mut r {
            *a = !*a;
        }
        Mask(r)
    }
}

impl<const N: usize> Mask<N> {
    /// Every lane set to `v`.
    #[inline(always)]
    pub fn splat(v: bool) -> Self {
        Mask([u64::from(v).wrapping_neg(); N])
    }
    /// Lanes set in both.
    #[inline(always)]
    pub fn and(self, o: Self) -> Self {
        let mut r = self.0;
        for (a, b) in r.iter_mut().zip(o.0) {
            *a &= b;
        }
        Mask(r)
    }
    /// Lanes set in either.
    #[inline(always)]
    pub fn or(self, o: Self) -> Self {
        let mut r = self.0;
        for (a, b) in r.iter_mut().zip(o.0) {
            *a |= b;
        }
        Mask(r)
    }
    /// `a` where `m` is set, `b` elsewhere.
    #[inline(always)]
    pub fn select(m: Self, a: Self, b: Self) -> Self {
        let mut r = [0_u64; N];
        for (((r, m), a), b) in r.iter_mut().zip(m.0).zip(a.0).zip(b.0) {
            *r = (a & m) | (b & !m);
        }
        Mask(r)
    }
    /// Whether any lane is set.
    #[inline(always)]
    pub fn any(self) -> bool {
        self.0.iter().fold(0, |a, b| a | b) != 0
    }
    /// Whether every lane is set.
    #[inline(always)]
    pub fn all(self) -> bool {
        self.0.iter().fold(u64::MAX, |a, b| a & b) == u64::MAX
    }
    /// Whether lane l is set (false past N).
    #[inline(always)]
    pub fn test(&self, l: usize) -> bool {
        self.0.get(l).is_some_and(|&m| m != 0)
    }
    /// Sets lane l to `v` (no effect past N).
    #[inline(always)]
    pub fn set(&mut self, l: usize, v: bool) {
        if let Some(m) = self.0.get_mut(l) {
            *m = u64::from(v).wrapping_neg();
        }
    }
}
