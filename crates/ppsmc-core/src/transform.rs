//! The erf transformation of `eq:ppf_transform` and the factors of `eq: chi defined`.
//!
//! x = rho erf(xi), xi = erfinv(x / rho), finite only while |x| < rho.

use crate::Real;

/// The state is on or outside the envelope, |x| >= rho: xi is not finite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutsideEnvelope {
    /// |x| / rho (>= 1, or NaN-free +inf when rho underflows).
    pub ratio: f64,
}

/// xi = erfinv(x / rho) (`eq:ppf_transform`). Returns an error, never NaN or infinity,
/// when |x| >= rho or an input is not finite.
///
/// For |x| >= rho/2 it uses the margin form xi = sign(x) erfc_inv(m), m = (rho - |x|) / rho,
/// with rho - |x| formed first (exact there), which keeps full relative precision near
/// the boundary where erf_inv(x / rho) loses digits (docs/paper-notes.md#default-xi-from-x). For |x| < rho/2 it
/// uses erf_inv(x / rho) directly: there the margin form would lose relative precision
/// instead (m is close to 1, and xi ~ (sqrt(pi)/2)(1 - m) cancels).
#[inline(always)]
pub fn xi_from_x<T: Real>(x: T, rho: T) -> Result<T, OutsideEnvelope> {
    let ax = x.abs();
    let gap = rho - ax;
    if !(gap > T::zero()) || !rho.is_finite() || !x.is_finite() {
        let ratio = (ax / rho).to_f64_exact();
        return Err(OutsideEnvelope {
            ratio: if ratio.is_finite() { ratio } else { f64::MAX },
        });
    }
    if T::epsilon() < T::lit(1e-10) {
        return xi_f64(x.to_f64_exact(), rho.to_f64_exact(), gap.to_f64_exact()).map(T::lit);
    }
    if ax < rho / T::lit(2.0) {
        // |x / rho| < 1/2: erf_inv is finite and relatively accurate there.
        return Ok((x / rho).erf_inv());
    }
    let m = gap / rho;
    // m in (0, 1/2]; erfc_inv(m) is finite and > 0 there.
    let mag = m.erfc_inv();
    if !mag.is_finite() {
        return Err(OutsideEnvelope { ratio: 1.0 });
    }
    Ok(if x < T::zero() { -mag } else { mag })
}

/// [`xi_from_x`] in f64 for 0 < gap = rho - |x| (finite x, rho): the same two forms,
/// through one inlined copy of the inverse error function's kernel, erfinv(p) with
/// p = |x| / rho and q = 1 - p, or in the margin form p = 1 - m and q = m (what
/// erf_inv and erfc_inv do inside).
#[inline(always)]
fn xi_f64(x: f64, rho: f64, gap: f64) -> Result<f64, OutsideEnvelope> {
    let ax = x.abs();
    let margin = !(ax < rho / 2.0);
    let (p, q) = if margin {
        let m = gap / rho;
        (1.0 - m, m)
    } else {
        let y = ax / rho;
        (y, 1.0 - y)
    };
    // p = 0 (x = 0) gives 0, as erf_inv(0) does.
    let mag = crate::kernels::erf_inv_impl(p, q, 1.0);
    if margin && !mag.is_finite() {
        return Err(OutsideEnvelope { ratio: 1.0 });
    }
    Ok(if x < 0.0 { -mag } else { mag })
}

/// Psi(xi) = erf(xi) (the paper's Psi).
#[inline]
pub fn psi<T: Real>(xi: T) -> T {
    xi.erf()
}

/// Psi'(xi) = (2 / sqrt(pi)) e^{-xi^2}.
#[inline]
pub fn psi_prime<T: Real>(xi: T) -> T {
    T::FRAC_2_SQRT_PI() * (-xi * xi).exp_kernel()
}

/// chi(t, xi) = 1 / (rho Psi'(xi)) = (sqrt(pi) / 2) e^{xi^2} / rho (`eq: chi defined`).
/// It overflows to +inf only for |xi| beyond about 26.6 (f64) or 9.4 (f32); use
/// [`inv_chi`] where the reciprocal is wanted.
#[inline]
pub fn chi<T: Real>(xi: T, rho: T) -> T {
    (T::PI().sqrt() / T::lit(2.0)) * exp(xi * xi) / rho
}

/// k sqrt(pi) / (2 rho): with [`exp_sq`], k chi(xi, rho) = chi_scale(k, rho)
/// exp_sq(xi), the factor of rho apart from the factor of xi (the barrier law forms the
/// first from rho before xi is known).
#[inline(always)]
pub(crate) fn chi_scale<T: Real>(k: T, rho: T) -> T {
    k * (T::PI().sqrt() / T::lit(2.0)) / rho
}

/// e^{xi^2}, as [`chi`] computes it.
#[inline(always)]
pub(crate) fn exp_sq<T: Real>(xi: T) -> T {
    exp(xi * xi)
}

/// e^x: in f64 the crate's inline kernel (no call on the barrier law's path; within an
/// ulp or so of `exp`), in f32 libm's ([`Real::exp_kernel`]).
#[inline(always)]
fn exp<T: Real>(x: T) -> T {
    x.exp_kernel()
}

/// 1 / chi = (2 / sqrt(pi)) rho e^{-xi^2}, computed directly so it never overflows
/// (it underflows to 0 far outside any reachable xi).
#[inline]
pub fn inv_chi<T: Real>(xi: T, rho: T) -> T {
    T::FRAC_2_SQRT_PI() * rho * (-xi * xi).exp_kernel()
}

/// The scaled disturbance bound dbar_xi(xi0) = (sqrt(pi)/2) e^{xi0^2} d_max / rho_inf
/// (`eq:dbar_xi`, `eq: dbar zero`): the worst |chi d| while |xi| <= xi0.
#[inline]
pub fn dbar_xi<T: Real>(xi0: T, d_max: T, rho_inf: T) -> T {
    chi(xi0, rho_inf) * d_max
}
