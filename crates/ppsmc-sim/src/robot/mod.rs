//! Plants with N degrees of freedom in Euler-Lagrange form,
//! M(q) q'' + C(q, q') q' + G(q) = tau + d, behind [`RigidBody`] (from `ppsmc-core`,
//! which the controller's nominal model implements too): the two-link planar arm
//! ([`arm`]), the quadrotor's attitude ([`quad`]), and the closed loop with the
//! per-joint computed-torque controller ([`simulate_robot_into`], RK4 or Euler on the
//! grid t_k = k dt). Models, sources and what is proved: `docs/robots.md`.

pub mod arm;
pub mod quad;
mod run;

pub use arm::{TwoLinkArm, TwoLinkArmParams};
pub use ppsmc_core::multi::RigidBody;
pub use quad::{QuadrotorAttitude, QuadrotorParams};
pub use run::{JointRecorder, RobotStop, simulate_robot_into};

use ppsmc_core::multi::{cholesky, cholesky_solve, factored_solve};

/// A parameter of a robot model that breaks a rule.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field} {message}")]
pub struct ParamError {
    /// The parameter's name, as in scenario files.
    pub field: &'static str,
    /// What is wrong, e.g. `must be > 0, got -1`.
    pub message: String,
}

/// Checks `v` > 0 and finite (`allow_zero`: >= 0).
pub(crate) fn check(field: &'static str, v: f64, allow_zero: bool) -> Result<f64, ParamError> {
    let ok = v.is_finite() && (v > 0.0 || (allow_zero && v == 0.0));
    if ok {
        Ok(v)
    } else {
        let rel = if allow_zero { ">= 0" } else { "> 0" };
        Err(ParamError {
            field,
            message: format!("must be finite and {rel}, got {v}"),
        })
    }
}

/// A plant with N degrees of freedom and its energy (for conservation checks).
pub trait RobotPlant<const N: usize>: RigidBody<f64, N> {
    /// The potential energy V(q), J (0 for the attitude).
    fn potential(&self, q: &[f64; N]) -> f64;
    /// The total energy 1/2 q'^T M(q) q' + V(q), J.
    fn energy(&self, q: &[f64; N], qd: &[f64; N]) -> f64 {
        ppsmc_core::multi::kinetic_energy(self, q, qd) + self.potential(q)
    }
}

/// q'' = M(q)^-1 (f - C(q, q') q' - G(q)) for the generalised force f = tau + d;
/// `None` when M(q) is not positive definite (the attitude model at pitch +-90 deg).
#[inline]
pub fn acceleration<B: RigidBody<f64, N> + ?Sized, const N: usize>(
    body: &B,
    q: &[f64; N],
    qd: &[f64; N],
    f: &[f64; N],
) -> Option<[f64; N]> {
    cholesky_solve(&body.mass(q), &net_force(body, q, qd, f))
}

/// f - C(q, q') q' - G(q), the right-hand side of [`acceleration`].
#[inline]
fn net_force<B: RigidBody<f64, N> + ?Sized, const N: usize>(
    body: &B,
    q: &[f64; N],
    qd: &[f64; N],
    f: &[f64; N],
) -> [f64; N] {
    let c = body.coriolis(q, qd);
    let g = body.gravity(q);
    let mut b = [0.0; N];
    for (bi, ((fi, ci), gi)) in b.iter_mut().zip(f.iter().zip(&c).zip(&g)) {
        *bi = fi - ci - gi;
    }
    b
}

/// A state (q, q').
pub type JointVec<const N: usize> = ([f64; N], [f64; N]);

/// x + h k, component by component.
#[inline(always)]
fn add<const N: usize>(x: &JointVec<N>, h: f64, k: &JointVec<N>) -> JointVec<N> {
    let mut out = *x;
    for (o, v) in out.0.iter_mut().zip(&k.0) {
        *o += h * v;
    }
    for (o, v) in out.1.iter_mut().zip(&k.1) {
        *o += h * v;
    }
    out
}

/// The state derivative (q', q'') for torque tau and disturbance d.
#[inline(always)]
fn deriv<B: RigidBody<f64, N> + ?Sized, const N: usize>(
    body: &B,
    x: &JointVec<N>,
    tau: &[f64; N],
    d: &[f64; N],
) -> Option<JointVec<N>> {
    let mut f = [0.0; N];
    for (fi, (t, di)) in f.iter_mut().zip(tau.iter().zip(d)) {
        *fi = t + di;
    }
    Some((x.1, acceleration(body, &x.0, &x.1, &f)?))
}

/// One forward-Euler step with tau and d held: q + dt q', and q' + dt q'' with the
/// torque's part of q'' added last, (q' + dt M^-1 (d - C q' - G)) + dt M^-1 tau, as the
/// scalar simulator adds the command last (`Plant::euler_of`); so a decoupled robot is
/// N scalar loops bit for bit (tests/robot_decoupled.rs).
pub fn euler_step<B: RigidBody<f64, N> + ?Sized, const N: usize>(
    body: &B,
    x: &JointVec<N>,
    tau: &[f64; N],
    d: &[f64; N],
    dt: f64,
) -> Option<JointVec<N>> {
    // One factorisation of M(q) for both parts (the bits of two `cholesky_solve`s).
    let l = cholesky(&body.mass(&x.0))?;
    let drift = factored_solve(&l, &net_force(body, &x.0, &x.1, d))?;
    let by_tau = factored_solve(&l, tau)?;
    let mut out = *x;
    for (o, v) in out.0.iter_mut().zip(&x.1) {
        *o += dt * v;
    }
    for (o, (a, b)) in out.1.iter_mut().zip(drift.iter().zip(&by_tau)) {
        *o = (*o + dt * a) + dt * b;
    }
    Some(out)
}

/// One classical RK4 step with tau held; `d` = [d(t), d(t + dt/2), d(t + dt)] per
/// stage (the same stages and arithmetic, component by component, as the scalar
/// simulator's RK4).
pub fn rk4_step<B: RigidBody<f64, N> + ?Sized, const N: usize>(
    body: &B,
    x: &JointVec<N>,
    tau: &[f64; N],
    d: [&[f64; N]; 3],
    dt: f64,
) -> Option<JointVec<N>> {
    let h2 = 0.5 * dt;
    let [d0, d_mid, d_end] = d;
    let k1 = deriv(body, x, tau, d0)?;
    let k2 = deriv(body, &add(x, h2, &k1), tau, d_mid)?;
    let k3 = deriv(body, &add(x, h2, &k2), tau, d_mid)?;
    let k4 = deriv(body, &add(x, dt, &k3), tau, d_end)?;
    let mut out = *x;
    let comb = |o: &mut f64, a: f64, b: f64, c: f64, e: f64| {
        *o += dt / 6.0 * (a + 2.0 * b + 2.0 * c + e);
    };
    for (i, o) in out.0.iter_mut().enumerate() {
        let g = |k: &JointVec<N>| k.0.get(i).copied().unwrap_or(0.0);
        comb(o, g(&k1), g(&k2), g(&k3), g(&k4));
    }
    for (i, o) in out.1.iter_mut().enumerate() {
        let g = |k: &JointVec<N>| k.1.get(i).copied().unwrap_or(0.0);
        comb(o, g(&k1), g(&k2), g(&k3), g(&k4));
    }
    Some(out)
}
