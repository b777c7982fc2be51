//! f64 kernels of the functions on the laws' path: the inverse error functions (the
//! rational approximations of Boost, as statrs 0.19 has them, evaluated in Estrin's
//! form), the exponential (range reduction by ln 2 and a degree-13 Taylor polynomial in
//! Estrin's form), the logarithm (fdlibm's reduction and polynomial) and the power
//! e^(y ln x) of the gains. Estrin's form evaluates the same polynomial as
//! Horner's rule with about half the dependent operations (log2 of the degree levels of
//! independent products), which is what the simulation loop waits for: the loop is
//! bound by the chain e1 -> xi -> chi -> u -> e1, not by the number of operations.
//! The rounding differs from Horner's in the last bit or so; the accuracy is the same
//! (tests/transform.rs bounds the margin form near the boundary in ulps).
//!
//! No branches beyond the range selection of the rational approximations, no tables,
//! no calls: the compiler keeps the loop's values in registers around them. Every
//! kernel is written once over [`Arith`], so the SIMD lanes run the scalar code's
//! operations in its order and give its bits. Nothing here calls the system's math
//! library: the rare arguments outside a kernel's range (overflow, subnormals, zero)
//! go to the `libm` crate (pure Rust), and the square root is IEEE's. The system
//! library picks its code by CPU features at run time (FMA or not), so its last bits
//! can differ between machines; these cannot, and sharded sweeps merged from
//! different CPUs stay byte-identical.

// The coefficients are Boost's, digit for digit (as statrs has them).
#![allow(clippy::excessive_precision, clippy::unreadable_literal)]

use crate::lanes::{Arith, F64x, SHIFT};
use core::ops::Not;

/// The polynomial c[0] + c[1] z + ... + c[N-1] z^(N-1) in Estrin's form: pairs
/// (c[2i] + c[2i+1] z), combined with z^2, z^4 and z^8 (written out for the sizes the
/// kernels use; any other size falls back to Horner's rule). Generic over [`Arith`]:
/// the scalar kernels and the lanes evaluate the same expression tree.
#[inline(always)]
pub(crate) fn estrin<A: Arith, const N: usize>(z: A, c: &[f64; N]) -> A {
    let k = A::splat;
    let z2 = z * z;
    let z4 = z2 * z2;
    // The first eight coefficients go through `low8_of`, a function marked
    // inline(always): a closure here was outlined, losing the caller's instruction set
    // and passing the lanes through memory.
    match *c.as_slice() {
        [c0, c1, c2, c3, c4, c5, c6] => {
            ((k(c0) + k(c1) * z) + z2 * (k(c2) + k(c3) * z))
                + z4 * ((k(c4) + k(c5) * z) + z2 * k(c6))
        }
        [c0, c1, c2, c3, c4, c5, c6, c7] => low8_of(z, z2, z4, [c0, c1, c2, c3, c4, c5, c6, c7]),
        [c0, c1, c2, c3, c4, c5, c6, c7, c8] => {
            low8_of(z, z2, z4, [c0, c1, c2, c3, c4, c5, c6, c7]) + (z4 * z4) * k(c8)
        }
        [c0, c1, c2, c3, c4, c5, c6, c7, c8, c9] => {
            low8_of(z, z2, z4, [c0, c1, c2, c3, c4, c5, c6, c7]) + (z4 * z4) * (k(c8) + k(c9) * z)
        }
        [c0, c1, c2, c3, c4, c5, c6, c7, c8, c9, c10] => {
            low8_of(z, z2, z4, [c0, c1, c2, c3, c4, c5, c6, c7])
                + (z4 * z4) * ((k(c8) + k(c9) * z) + z2 * k(c10))
        }
        [c0, c1, c2, c3, c4, c5, c6, c7, c8, c9, c10, c11] => {
            low8_of(z, z2, z4, [c0, c1, c2, c3, c4, c5, c6, c7])
                + (z4 * z4) * ((k(c8) + k(c9) * z) + z2 * (k(c10) + k(c11) * z))
        }
        [c0, c1, c2, c3, c4, c5, c6, c7, c8, c9, c10, c11, c12, c13] => {
            low8_of(z, z2, z4, [c0, c1, c2, c3, c4, c5, c6, c7])
                + (z4 * z4)
                    * (((k(c8) + k(c9) * z) + z2 * (k(c10) + k(c11) * z))
                        + z4 * (k(c12) + k(c13) * z))
        }
        _ => c.iter().rev().fold(k(0.0), |acc, v| acc * z + k(*v)),
    }
}

/// (c0 + c1 z) + z^2 (c2 + c3 z) + z^4 ((c4 + c5 z) + z^2 (c6 + c7 z)). Always inlined
/// when optimised; a call in debug builds, where every inlined copy in every arm of
/// every `estrin` would get its own stack slots (the lane tests' threads overflowed).
#[cfg_attr(not(debug_assertions), inline(always))]
#[cfg_attr(debug_assertions, inline(never))]
fn low8_of<A: Arith>(z: A, z2: A, z4: A, c: [f64; 8]) -> A {
    let k = A::splat;
    ((k(c[0]) + k(c[1]) * z) + z2 * (k(c[2]) + k(c[3]) * z))
        + z4 * ((k(c[4]) + k(c[5]) * z) + z2 * (k(c[6]) + k(c[7]) * z))
}

/// The central range p <= 1/2 of [`erf_inv_impl`] (before the factor s), for f64 and
/// lanes alike.
#[inline(always)]
pub(crate) fn erf_inv_central<A: Arith>(p: A) -> A {
    let y = A::splat(0.0891314744949340820313);
    let g = p * (p + A::splat(10.0));
    let r = estrin(p, &AN) / estrin(p, &AD);
    g * y + g * r
}

/// Boost's erf_inv_impl(p, q, s) (statrs 0.19): erfinv of p = 1 - q, times s. The
/// logarithms are the crate's [`ln`] (statrs calls the library's), so every CPU and
/// every lane gives the same bits.
#[inline(always)]
pub(crate) fn erf_inv_impl(p: f64, q: f64, s: f64) -> f64 {
    let result = if p <= 0.5 {
        erf_inv_central(p)
    } else if q >= 0.25 {
        erf_inv_mid(q, ln(q))
    } else {
        tail(q)
    };
    s * result
}

/// The range p > 1/2, q >= 1/4 of [`erf_inv_impl`] given ln q.
#[inline(always)]
pub(crate) fn erf_inv_mid<A: Arith>(q: A, ln_q: A) -> A {
    let g = (A::splat(-2.0) * ln_q).sqrt();
    let xs = q - A::splat(0.25);
    let r = estrin(xs, &BN) / estrin(xs, &BD);
    g / (A::splat(2.249481201171875) + r)
}

/// One range of the tail: y x + R(x - x0) x, R = N / D.
#[inline(always)]
fn tail_range<A: Arith, const P: usize, const Q: usize>(
    x: A,
    x0: f64,
    y: f64,
    n: &[f64; P],
    d: &[f64; Q],
) -> A {
    let xs = x - A::splat(x0);
    let r = estrin(xs, n) / estrin(xs, d);
    A::splat(y) * x + r * x
}

/// The upper ends of the tail's five ranges of x = sqrt(-ln q) (the last open).
const TAIL_UPPER: [f64; 5] = [3.0, 6.0, 18.0, 44.0, f64::INFINITY];

/// Range `j` of the tail at x: y x + R(x - x0) x with that range's x0, y and R (the
/// tail's coefficients by index, for f64 and lanes).
#[inline(always)]
fn tail_at<A: Arith>(j: usize, x: A) -> A {
    match j {
        0 => tail_range(x, 1.125, 0.807220458984375, &CN, &CD),
        1 => tail_range(x, 3.0, 0.93995571136474609375, &DN, &DD),
        2 => tail_range(x, 6.0, 0.98362827301025390625, &EN, &ED),
        3 => tail_range(x, 18.0, 0.99714565277099609375, &FN, &FD),
        _ => tail_range(x, 44.0, 0.99941349029541015625, &GN, &GD),
    }
}

/// The tail q < 1/4 of [`erf_inv_impl`] (the margin form near the envelope's boundary).
#[inline(never)]
fn tail(q: f64) -> f64 {
    let x = Arith::sqrt(-ln(q));
    let j = TAIL_UPPER.iter().position(|u| x < *u).unwrap_or(4);
    tail_at(j, x)
}

/// [`erf_inv_impl`]'s two outer ranges for the lanes in `far` (p > 1/2), given
/// ln q per lane: the middle range and the tail's ranges evaluated in lanes for the
/// ranges some lane needs, each lane taking its own (the scalar code's operations).
#[inline(always)]
pub(crate) fn erf_inv_far_lanes<const N: usize>(
    q: F64x<N>,
    far: crate::lanes::Mask<N>,
    mut mag: F64x<N>,
) -> F64x<N> {
    let quarter = F64x::splat(0.25);
    let mid = far.and(q.ge(quarter));
    let tail = far.and(mid.not());
    let ln_q = ln_lanes(F64x::select(far, q, quarter));
    if mid.any() {
        mag = F64x::select(mid, erf_inv_mid(q, ln_q), mag);
    }
    if tail.any() {
        let x = Arith::sqrt(-ln_q);
        // Range j takes the tail lanes below TAIL_UPPER[j] not taken by a lower range
        // (the scalar code's chain of tests).
        let mut taken = crate::lanes::Mask::splat(false);
        for (j, upper) in TAIL_UPPER.iter().enumerate() {
            let below = if j + 1 < TAIL_UPPER.len() {
                x.lt(F64x::splat(*upper))
            } else {
                crate::lanes::Mask::splat(true)
            };
            let here = tail.and(taken.not()).and(below);
            if here.any() {
                mag = F64x::select(here, tail_at(j, x), mag);
            }
            taken = taken.or(here);
        }
    }
    mag
}

/// The inverse error function on (-1, 1) (+-inf at +-1 and beyond, NaN for NaN).
#[inline(always)]
pub(crate) fn erf_inv(x: f64) -> f64 {
    if x == 0.0 {
        0.0
    } else if x >= 1.0 {
        f64::INFINITY
    } else if x <= -1.0 {
        f64::NEG_INFINITY
    } else if x < 0.0 {
        erf_inv_impl(-x, 1.0 + x, -1.0)
    } else if x > 0.0 {
        erf_inv_impl(x, 1.0 - x, 1.0)
    } else {
        f64::NAN
    }
}

/// The inverse complementary error function on (0, 2) (+inf at 0 and below, -inf at 2
/// and beyond, NaN for NaN).
#[inline(always)]
pub(crate) fn erfc_inv(x: f64) -> f64 {
    if x <= 0.0 {
        f64::INFINITY
    } else if x >= 2.0 {
        f64::NEG_INFINITY
    } else if x > 1.0 {
        erf_inv_impl(-1.0 + x, 2.0 - x, -1.0)
    } else if x > 0.0 {
        erf_inv_impl(1.0 - x, x, 1.0)
    } else {
        f64::NAN
    }
}

/// 1/k! for k = 2..=13: e^r = 1 + (r + r^2 Q(r)) for |r| <= ln(2)/2 to within 4e-18
/// relative (the degree-13 Taylor polynomial).
const EXP_TAYLOR_Q: [f64; 12] = [
    0.5,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5040.0,
    1.0 / 40320.0,
    1.0 / 362880.0,
    1.0 / 3628800.0,
    1.0 / 39916800.0,
    1.0 / 479001600.0,
    1.0 / 6227020800.0,
];

/// e^x: x = n ln 2 + r with n = round(x / ln 2) (by the 1.5 2^52 shift, no call) and
/// ln 2 split in two so that n ln2_hi is exact; e^r by [`EXP_TAYLOR_Q`]; times 2^n,
/// built from its bits (|n| <= 1022 for |x| < 708). For |x| >= 708 (overflow to +inf,
/// the subnormal range) and NaN, the library's `exp`.
///
/// For |x| < [`EXP_SMALL`] the reduction is skipped ([`exp_small`]): there n = 0, so it
/// gives the same bits without the reduction (a chain of five dependent operations
/// from x to r) and the final product by 2^n, which sat on the barrier law's critical
/// path (xi -> e^{xi^2} -> u; xi^2 < 0.23 in erfinv's central range).
#[inline(always)]
pub(crate) fn exp(x: f64) -> f64 {
    if x.abs() < EXP_SMALL {
        return exp_small(x);
    }
    if !(x.abs() < 708.0) {
        return exp_far(x);
    }
    exp_near(x)
}

/// The bound below which [`exp_near`]'s reduction is the identity: for |x| < 0.34,
/// |x log2(e)| < 0.491, so kf = x log2(e) + 1.5 2^52 rounds to 1.5 2^52, n = 0,
/// r = (x - 0 ln2_hi) - 0 ln2_lo = x exactly, and the result is multiplied by 2^0 = 1.
pub(crate) const EXP_SMALL: f64 = 0.34;

/// [`exp_near`] for |x| < [`EXP_SMALL`] (no test), for f64 and lanes alike: the same
/// operations with the reduction's exact identities left out, so the same bits
/// (tested bit for bit against [`exp_near`] below).
#[inline(always)]
pub(crate) fn exp_small<A: Arith>(x: A) -> A {
    A::splat(1.0) + (x + (x * x) * estrin(x, &EXP_TAYLOR_Q))
}

/// [`exp`] for |x| < 708 (no test), for f64 and lanes alike: x = n ln 2 + r with
/// n = round(x / ln 2) by the 1.5 2^52 shift; e^r by [`EXP_TAYLOR_Q`]; times 2^n
/// built from the bits of the shifted sum.
#[inline(always)]
pub(crate) fn exp_near<A: Arith>(x: A) -> A {
    const LOG2E: f64 = core::f64::consts::LOG2_E;
    const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
    let k = A::splat;
    let kf = x * k(LOG2E) + k(SHIFT);
    let n = kf - k(SHIFT);
    let r = (x - n * k(LN2_HI)) - n * k(LN2_LO);
    // 1 + (e^r - 1): the small part first, so the one rounding of size 1 comes last.
    let p = k(1.0) + (r + (r * r) * estrin(r, &EXP_TAYLOR_Q));
    // |n| <= 1022: 2^n is a normal number; n is the low bits of kf.
    p * A::pow2_of_shifted(kf)
}

/// [`exp`] for N lanes: [`exp_near`] in every lane, and the library's for the lanes
/// with |x| >= 708 or NaN (one call each, rare).
#[inline(always)]
pub(crate) fn exp_lanes<const N: usize>(x: F64x<N>) -> F64x<N> {
    // Every lane below EXP_SMALL (NaN is not): the reduction is the identity in each.
    if x.abs().lt(F64x::splat(EXP_SMALL)).all() {
        return exp_small(x);
    }
    let far = x.abs().lt(F64x::splat(708.0)).not();
    let mut y = exp_near(F64x::select(far, F64x::splat(0.0), x));
    if far.any() {
        for l in 0..N {
            if far.test(l) {
                y.set(l, exp_far(x.lane(l)));
            }
        }
    }
    y
}

/// e^x for |x| >= 708 or NaN: the library's (rare: chi near overflow).
#[cold]
#[inline(never)]
fn exp_far(x: f64) -> f64 {
    libm::exp(x)
}

/// fdlibm's `log` polynomial (Lg1..Lg7 of e_log.c): ln(1 + f) = 2 atanh(s),
/// s = f / (2 + f), with R(z) = z (Lg1 + Lg2 z + ... + Lg7 z^6), z = s^2, within
/// 2^-58.45 of 2 atanh(s) - 2 s on the reduced range.
const LOG_LG: [f64; 7] = [
    6.666666666666735130e-01,
    3.999999999940941908e-01,
    2.857142874366239149e-01,
    2.222219843214978396e-01,
    1.818357216161805012e-01,
    1.531383769920937332e-01,
    1.479819860511658591e-01,
];

/// ln x for a positive normal finite x (no test), for f64 and lanes alike: fdlibm's
/// reduction x = 2^k (1 + f), 1 + f in [sqrt(2)/2, sqrt(2)), and its final sum (the
/// exact k ln2_hi last), R(z) in Estrin's form. Within about an ulp of the correctly
/// rounded ln (tests/kernels.rs).
#[inline(always)]
pub(crate) fn ln_near<A: Arith>(x: A) -> A {
    const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
    let c = A::splat;
    let (k, f) = A::log_split(x);
    let s = f / (c(2.0) + f);
    let z = s * s;
    let r = z * estrin(z, &LOG_LG);
    let hfsq = c(0.5) * f * f;
    k * c(LN2_HI) - ((hfsq - (s * (hfsq + r) + k * c(LN2_LO))) - f)
}

/// ln x in f64: [`ln_near`] for positive normal x, libm's `log` (pure Rust, the same
/// on every CPU) for 0, subnormals, negatives, infinities and NaN.
#[inline(always)]
pub(crate) fn ln(x: f64) -> f64 {
    if (f64::MIN_POSITIVE..f64::INFINITY).contains(&x) {
        ln_near(x)
    } else {
        ln_far(x)
    }
}

#[cold]
#[inline(never)]
fn ln_far(x: f64) -> f64 {
    libm::log(x)
}

/// The lanes holding a positive normal finite number (the kernels' own range).
#[inline(always)]
fn positive_normal<const N: usize>(x: F64x<N>) -> crate::lanes::Mask<N> {
    x.ge(F64x::splat(f64::MIN_POSITIVE))
        .and(x.lt(F64x::splat(f64::INFINITY)))
}

/// [`ln`] for N lanes (the rare lanes outside the normal range one call each).
#[inline(always)]
pub(crate) fn ln_lanes<const N: usize>(x: F64x<N>) -> F64x<N> {
    let near = positive_normal(x);
    let mut y = ln_near(F64x::select(near, x, F64x::splat(1.0)));
    let far = near.not();
    if far.any() {
        for l in 0..N {
            if far.test(l) {
                y.set(l, ln_far(x.lane(l)));
            }
        }
    }
    y
}

/// x^y in f64 for the laws' gains: e^(y ln x) by [`ln_near`] and [`exp_near`] for a
/// positive normal x with |y ln x| < 708, libm's `pow` otherwise (0, subnormals,
/// negatives, non-finite values, overflow). The relative error is that of e^t at
/// t = y ln x carrying ln's rounding: within 2 + |y ln x| ulps (tests/kernels.rs
/// bounds it against the library's pow; for the gains, |t| < 10 or so, under 3e-15
/// relative); the same bits on every CPU and in every lane.
#[inline(always)]
pub(crate) fn pow(x: f64, y: f64) -> f64 {
    if (f64::MIN_POSITIVE..f64::INFINITY).contains(&x) {
        let t = y * ln_near(x);
        if t.abs() < 708.0 {
            return exp_near(t);
        }
    }
    pow_far(x, y)
}

#[cold]
#[inline(never)]
fn pow_far(x: f64, y: f64) -> f64 {
    libm::pow(x, y)
}

/// [`pow`] for N lanes (each lane its own x and y; the rare far lanes one call each).
#[inline(always)]
pub(crate) fn pow_lanes<const N: usize>(x: F64x<N>, y: F64x<N>) -> F64x<N> {
    let one = F64x::splat(1.0);
    let normal = positive_normal(x);
    let t = y * ln_near(F64x::select(normal, x, one));
    let near = normal.and(t.abs().lt(F64x::splat(708.0)));
    let mut r = exp_near(F64x::select(near, t, F64x::splat(0.0)));
    let far = near.not();
    if far.any() {
        for l in 0..N {
            if far.test(l) {
                r.set(l, pow_far(x.lane(l), y.lane(l)));
            }
        }
    }
    r
}

const AN: [f64; 8] = [
    -0.000508781949658280665617,
    -0.00836874819741736770379,
    0.0334806625409744615033,
    -0.0126926147662974029034,
    -0.0365637971411762664006,
    0.0219878681111168899165,
    0.00822687874676915743155,
    -0.00538772965071242932965,
];
const AD: [f64; 10] = [
    1.0,
    -0.970005043303290640362,
    -1.56574558234175846809,
    1.56221558398423026363,
    0.662328840472002992063,
    -0.71228902341542847553,
    -0.0527396382340099713954,
    0.0795283687341571680018,
    -0.00233393759374190016776,
    0.000886216390456424707504,
];
const BN: [f64; 9] = [
    -0.202433508355938759655,
    0.105264680699391713268,
    8.37050328343119927838,
    17.6447298408374015486,
    -18.8510648058714251895,
    -44.6382324441786960818,
    17.445385985570866523,
    21.1294655448340526258,
    -3.67192254707729348546,
];
const BD: [f64; 9] = [
    1.0,
    6.24264124854247537712,
    3.9713437953343869095,
    -28.6608180499800029974,
    -20.1432634680485188801,
    48.5609213108739935468,
    10.8268667355460159008,
    -22.6436933413139721736,
    1.72114765761200282724,
];
const CN: [f64; 11] = [
    -0.131102781679951906451,
    -0.163794047193317060787,
    0.117030156341995252019,
    0.387079738972604337464,
    0.337785538912035898924,
    0.142869534408157156766,
    0.0290157910005329060432,
    0.00214558995388805277169,
    -0.679465575181126350155e-6,
    0.285225331782217055858e-7,
    -0.681149956853776992068e-9,
];
const CD: [f64; 8] = [
    1.0,
    3.46625407242567245975,
    5.38168345707006855425,
    4.77846592945843778382,
    2.59301921623620271374,
    0.848854343457902036425,
    0.152264338295331783612,
    0.01105924229346489121,
];
const DN: [f64; 9] = [
    -0.0350353787183177984712,
    -0.00222426529213447927281,
    0.0185573306514231072324,
    0.00950804701325919603619,
    0.00187123492819559223345,
    0.000157544617424960554631,
    0.460469890584317994083e-5,
    -0.230404776911882601748e-9,
    0.266339227425782031962e-11,
];
const DD: [f64; 7] = [
    1.0,
    1.3653349817554063097,
    0.762059164553623404043,
    0.220091105764131249824,
    0.0341589143670947727934,
    0.00263861676657015992959,
    0.764675292302794483503e-4,
];
const EN: [f64; 9] = [
    -0.0167431005076633737133,
    -0.00112951438745580278863,
    0.00105628862152492910091,
    0.000209386317487588078668,
    0.149624783758342370182e-4,
    0.449696789927706453732e-6,
    0.462596163522878599135e-8,
    -0.281128735628831791805e-13,
    0.99055709973310326855e-16,
];
const ED: [f64; 7] = [
    1.0,
    0.591429344886417493481,
    0.138151865749083321638,
    0.0160746087093676504695,
    0.000964011807005165528527,
    0.275335474764726041141e-4,
    0.282243172016108031869e-6,
];
const FN: [f64; 8] = [
    -0.0024978212791898131227,
    -0.779190719229053954292e-5,
    0.254723037413027451751e-4,
    0.162397777342510920873e-5,
    0.396341011304801168516e-7,
    0.411632831190944208473e-9,
    0.145596286718675035587e-11,
    -0.116765012397184275695e-17,
];
const FD: [f64; 7] = [
    1.0,
    0.207123112214422517181,
    0.0169410838120975906478,
    0.000690538265622684595676,
    0.145007359818232637924e-4,
    0.144437756628144157666e-6,
    0.509761276599778486139e-9,
];
const GN: [f64; 8] = [
    -0.000539042911019078575891,
    -0.28398759004727721098e-6,
    0.899465114892291446442e-6,
    0.229345859265920864296e-7,
    0.225561444863500149219e-9,
    0.947846627503022684216e-12,
    0.135880130108924861008e-14,
    -0.348890393399948882918e-21,
];
const GD: [f64; 7] = [
    1.0,
    0.0845746234001899436914,
    0.00282092984726264681981,
    0.468292921940894236786e-4,
    0.399968812193862100054e-6,
    0.161809290887904476097e-8,
    0.231558608310259605225e-11,
];

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use std::vec::Vec;

    /// Arguments below EXP_SMALL in magnitude: a grid, the edges and random bits.
    fn small_args() -> impl Iterator<Item = f64> {
        let edge = EXP_SMALL * (1.0 - f64::EPSILON);
        let grid = (-200_000..=200_000).map(move |i| f64::from(i) * (edge / 200_000.0));
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let random = core::iter::repeat_with(move || {
            // log-uniform magnitude from 2^-60 to EXP_SMALL, either sign.
            let mag = edge * libm::exp2(-60.0 * rng.random::<f64>());
            if rng.random::<bool>() { mag } else { -mag }
        })
        .take(200_000);
        let special = [0.0, -0.0, f64::MIN_POSITIVE, 5e-324, -5e-324, edge, -edge];
        grid.chain(random).chain(special)
    }

    #[test]
    fn exp_small_gives_exp_near_bits() {
        let mut n = 0;
        for x in small_args() {
            assert_eq!(exp_small(x).to_bits(), exp_near(x).to_bits(), "x = {x:e}");
            assert_eq!(exp(x).to_bits(), exp_near(x).to_bits(), "x = {x:e}");
            n += 1;
        }
        assert!(n > 400_000);
        // The reduction's n is 0 up to the bound and 1 from ln(2)/2 on (the bound has
        // room to spare, and the test above would see a wrong bound).
        let n_of = |x: f64| (x * core::f64::consts::LOG2_E + SHIFT) - SHIFT;
        assert_eq!(n_of(EXP_SMALL), 0.0);
        assert_eq!(n_of(-EXP_SMALL), 0.0);
        assert_eq!(n_of(0.35), 1.0);
    }

    #[test]
    fn exp_lanes_short_path_gives_scalar_bits() {
        let args: Vec<f64> = small_args().collect();
        for chunk in args.chunks_exact(8) {
            let x = F64x::<8>(chunk.try_into().unwrap());
            let y = exp_lanes(x);
            for (l, xl) in chunk.iter().enumerate() {
                assert_eq!(y.lane(l).to_bits(), exp(*xl).to_bits(), "x = {xl:e}");
            }
            // One lane past the bound takes the full path in every lane: the same bits.
            let mut mixed = x;
            mixed.set(3, 1.5);
            let y = exp_lanes(mixed);
            for l in 0..8 {
                assert_eq!(y.lane(l).to_bits(), exp(mixed.lane(l)).to_bits());
            }
        }
    }
}
