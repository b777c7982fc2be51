//! The one float bound of the crate: [`Real`], implemented for `f32` and `f64`.

use core::fmt::{Debug, Display};
use num_traits::{Float, FloatConst};

/// A real scalar: every item of the crate is generic over it, so the same controller
/// runs in `f32` on a microcontroller and in `f64` on a desktop.
///
/// The special functions come from `libm` (erf, erfc) and the crate's f64 kernels (the
/// inverse error functions: statrs' rational approximations in Estrin's form, evaluated
/// in `f64` and rounded for `f32`; the power and logarithm of the gains and of erfinv).
pub trait Real: Float + FloatConst + Debug + Display + Default + Send + Sync + 'static {
    /// Converts an `f64` constant (rounded to nearest for `f32`).
    fn lit(x: f64) -> Self;
    /// Converts to `f64` (exact for both implementations).
    fn to_f64_exact(self) -> f64;
    /// The error function erf(x).
    fn erf(self) -> Self;
    /// The complementary error function erfc(x) = 1 - erf(x), accurate for large x.
    fn erfc(self) -> Self;
    /// The inverse error function on (-1, 1).
    fn erf_inv(self) -> Self;
    /// The inverse complementary error function on (0, 2).
    fn erfc_inv(self) -> Self;
    /// self^y as the laws compute it: in `f64` the crate's kernel (e^(y ln x), inline,
    /// the same bits on every CPU and in every SIMD lane; within a few ulps of the
    /// correctly rounded power), in `f32` libm's `powf`.
    fn pow_kernel(self, y: Self) -> Self;
    /// ln(self) as the kernels compute it: in `f64` fdlibm's algorithm inline (within
    /// about an ulp; the same bits on every CPU and lane), in `f32` libm's `logf`.
    fn ln_kernel(self) -> Self;
    /// e^self as the laws compute it: in `f64` the crate's inline kernel (within 2 ulps;
    /// the same bits on every CPU and lane), in `f32` libm's `expf`.
    fn exp_kernel(self) -> Self;
    /// tanh(self) from `libm` (pure Rust: the same bits on every CPU, unlike the
    /// system library's, which picks code by CPU features at run time).
    fn tanh_kernel(self) -> Self;
}

impl Real for f64 {
    #[inline]
    fn lit(x: f64) -> Self {
        x
    }
    #[inline]
    fn to_f64_exact(self) -> f64 {
        self
    }
    #[inline]
    fn erf(self) -> Self {
        libm::erf(self)
    }
    #[inline]
    fn erfc(self) -> Self {
        libm::erfc(self)
    }
    #[inline]
    fn erf_inv(self) -> Self {
        crate::kernels::erf_inv(self)
    }
    #[inline]
    fn erfc_inv(self) -> Self {
        crate::kernels::erfc_inv(self)
    }
    #[inline(always)]
    fn pow_kernel(self, y: Self) -> Self {
        crate::kernels::pow(self, y)
    }
    #[inline(always)]
    fn ln_kernel(self) -> Self {
        crate::kernels::ln(self)
    }
    #[inline(always)]
    fn exp_kernel(self) -> Self {
        crate::kernels::exp(self)
    }
    #[inline]
    fn tanh_kernel(self) -> Self {
        libm::tanh(self)
    }
}

impl Real for f32 {
    #[inline]
    fn lit(x: f64) -> Self {
        x as f32
    }
    #[inline]
    fn to_f64_exact(self) -> f64 {
        f64::from(self)
    }
    #[inline]
    fn erf(self) -> Self {
        libm::erff(self)
    }
    #[inline]
    fn erfc(self) -> Self {
        libm::erfcf(self)
    }
    #[inline]
    fn erf_inv(self) -> Self {
        crate::kernels::erf_inv(f64::from(self)) as f32
    }
    #[inline]
    fn erfc_inv(self) -> Self {
        crate::kernels::erfc_inv(f64::from(self)) as f32
    }
    #[inline]
    fn pow_kernel(self, y: Self) -> Self {
        libm::powf(self, y)
    }
    #[inline]
    fn ln_kernel(self) -> Self {
        libm::logf(self)
    }
    #[inline]
    fn exp_kernel(self) -> Self {
        libm::expf(self)
    }
    #[inline]
    fn tanh_kernel(self) -> Self {
        libm::tanhf(self)
    }
}
