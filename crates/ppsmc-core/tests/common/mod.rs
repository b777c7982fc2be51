//! Helpers shared by the integration tests (each test file is its own crate, so not
//! every file uses every helper).
#![allow(dead_code, unused_macros)]

use ppsmc_core::Real;
use ppsmc_core::gain::HybridGain;

/// Runs a generic test body `fn body<T: Real>()` once for `f32` and once for `f64`,
/// as two `#[test]`s in a module named `$name`.
macro_rules! both {
    ($name:ident, $body:ident) => {
        mod $name {
            #[test]
            fn f32() {
                super::$body::<f32>();
            }
            #[test]
            fn f64() {
                super::$body::<f64>();
            }
        }
    };
}

/// `true` for `f32`, `false` for `f64`.
pub fn is_f32<T: Real>() -> bool {
    T::epsilon() > T::lit(1e-10)
}

/// Machine epsilon of `T` as `f64`.
pub fn eps_of<T: Real>() -> f64 {
    T::epsilon().to_f64_exact()
}

/// |a - b| in units of the last place of `b` (in `T`), computed in `f64`.
pub fn ulps<T: Real>(a: T, b: T) -> f64 {
    let (a, b) = (a.to_f64_exact(), b.to_f64_exact());
    let tiny = T::min_positive_value().to_f64_exact();
    (a - b).abs() / (eps_of::<T>() * b.abs().max(tiny))
}

/// |a - b| / |b|, in `f64`.
pub fn rel<T: Real>(a: T, b: T) -> f64 {
    let (a, b) = (a.to_f64_exact(), b.to_f64_exact());
    (a - b).abs() / b.abs()
}

/// Asserts |got - want| <= tol, with a message.
#[track_caller]
pub fn assert_close(got: f64, want: f64, tol: f64, what: &str) {
    assert!(
        (got - want).abs() <= tol,
        "{what}: got {got:.17e}, want {want:.17e}, |diff| = {:.3e} > tol {tol:.3e}",
        (got - want).abs()
    );
}

/// One classical RK4 step of size `h` (may be negative) for y' = rhs(y), y in R^2.
pub fn rk4_2(y: [f64; 2], h: f64, rhs: impl Fn([f64; 2]) -> [f64; 2]) -> [f64; 2] {
    let add = |y: [f64; 2], k: [f64; 2], s: f64| [y[0] + s * k[0], y[1] + s * k[1]];
    let k1 = rhs(y);
    let k2 = rhs(add(y, k1, h / 2.0));
    let k3 = rhs(add(y, k2, h / 2.0));
    let k4 = rhs(add(y, k3, h));
    [
        y[0] + h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
        y[1] + h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
    ]
}

/// One classical RK4 step of size `h` for the scalar y' = rhs(y).
pub fn rk4_1(y: f64, h: f64, rhs: impl Fn(f64) -> f64) -> f64 {
    let k1 = rhs(y);
    let k2 = rhs(y + h / 2.0 * k1);
    let k3 = rhs(y + h / 2.0 * k2);
    let k4 = rhs(y + h * k3);
    y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
}

/// The paper's first-order gain (Fig. 1): k1 = 1.9, eps0 = 0.6, gamma = 0.7, eps = 0.2,
/// mixed-power inner law a = 0.2, b = 0.5, alpha = 1.5; k0 = 9 (> dbar_xi(xi0) = 8.5875).
pub fn first_order_gain<T: Real>() -> HybridGain<T> {
    ppsmc_core::paper::first_order_gain(T::lit(9.0))
        .build()
        .unwrap()
}
