//! Per-joint prescribed performance for Euler-Lagrange systems with N degrees of
//! freedom,
//!
//! M(q) q'' + C(q, q') q' + G(q) = tau + d,
//!
//! by computed torque: tau = M_hat(q) v + C_hat(q, q') q' + G_hat(q) with
//! v_i = q_d''_i + u_i, u_i being the output of a scalar law ([`Law`]) run on joint i
//! with e1 = q_i - q_d,i, e2 = q'_i - q_d',i and the decoupled model f_i = 0, g_i = 1.
//! With an exact model (M_hat = M, ...) the error dynamics are N scalar double
//! integrators e_i'' = u_i + (M^-1 d)_i, each with the sliding dynamics of its law
//! (s_i' = -G_i sgn(s_i) + (M^-1 d)_i). With a nominal model the mismatch enters each
//! joint's effective disturbance: e'' = M^-1 M_hat v + M^-1 (d + dC + dG) - q_d''
//! (docs/robots.md).
//!
//! The actuator limit is on the torque: tau_i is clipped to |tau_i| <= tau_max,i after
//! the computed torque (the per-joint laws themselves run unsaturated).
//!
//! Linear algebra: small fixed-size routines on `[[T; N]; N]` ([`mat_vec`],
//! [`cholesky_solve`]): the controller needs only a matrix-vector product, and the plant
//! (in the simulator) one symmetric positive definite solve per derivative; both are a
//! few lines over const-generic arrays, need no dependency, keep the summation order
//! fixed (so results are reproducible bit for bit), and stay `no_std` and
//! allocation-free like the rest of the crate.

use crate::Real;
use crate::error::{ConfigError, StepError};
use crate::law::{ControlOutput, Controller, Law, LawState, Measurement};
use crate::ppf::PerformanceFunction;

/// The rigid-body terms of an Euler-Lagrange system with N degrees of freedom: the
/// mass matrix M(q), the Coriolis and centrifugal torque C(q, q') q' and the gravity
/// torque G(q). The plant (in the simulator) and the controller's nominal model both
/// implement it.
pub trait RigidBody<T: Real, const N: usize> {
    /// M(q), symmetric positive definite.
    fn mass(&self, q: &[T; N]) -> [[T; N]; N];
    /// C(q, q') q'.
    fn coriolis(&self, q: &[T; N], qd: &[T; N]) -> [T; N];
    /// G(q).
    fn gravity(&self, q: &[T; N]) -> [T; N];
}

impl<T: Real, const N: usize, B: RigidBody<T, N> + ?Sized> RigidBody<T, N> for &B {
    #[inline]
    fn mass(&self, q: &[T; N]) -> [[T; N]; N] {
        (**self).mass(q)
    }
    #[inline]
    fn coriolis(&self, q: &[T; N], qd: &[T; N]) -> [T; N] {
        (**self).coriolis(q, qd)
    }
    #[inline]
    fn gravity(&self, q: &[T; N]) -> [T; N] {
        (**self).gravity(q)
    }
}

/// Entry (i, j) of `m` (zero outside; every caller stays inside).
#[inline(always)]
fn at<T: Real, const N: usize>(m: &[[T; N]; N], i: usize, j: usize) -> T {
    m.get(i)
        .and_then(|r| r.get(j))
        .copied()
        .unwrap_or_else(T::zero)
}

/// m x, summed in the order j = 0, 1, ..., N - 1 from 0.
#[inline]
pub fn mat_vec<T: Real, const N: usize>(m: &[[T; N]; N], x: &[T; N]) -> [T; N] {
    let mut out = [T::zero(); N];
    for (o, row) in out.iter_mut().zip(m) {
        *o = row
            .iter()
            .zip(x)
            .fold(T::zero(), |acc, (a, b)| acc + *a * *b);
    }
    out
}

/// The Cholesky factor L (lower triangular, M = L L^T) of a symmetric matrix, or `None`
/// when it is not positive definite (a pivot <= 0 or not finite). Only the lower
/// triangle of `m` is read.
pub fn cholesky<T: Real, const N: usize>(m: &[[T; N]; N]) -> Option<[[T; N]; N]> {
    let mut l = [[T::zero(); N]; N];
    for j in 0..N {
        let mut d = at(m, j, j);
        for k in 0..j {
            let v = at(&l, j, k);
            d = d - v * v;
        }
        if !(d > T::zero()) || !d.is_finite() {
            return None;
        }
        let djj = d.sqrt();
        *l.get_mut(j)?.get_mut(j)? = djj;
        for i in j + 1..N {
            let mut s = at(m, i, j);
            for k in 0..j {
                s = s - at(&l, i, k) * at(&l, j, k);
            }
            *l.get_mut(i)?.get_mut(j)? = s / djj;
        }
    }
    Some(l)
}

/// x with M x = b for symmetric positive definite M (Cholesky, then forward and back
/// substitution); `None` when M is not positive definite.
pub fn cholesky_solve<T: Real, const N: usize>(m: &[[T; N]; N], b: &[T; N]) -> Option<[T; N]> {
    factored_solve(&cholesky(m)?, b)
}

/// x with L L^T x = b for a Cholesky factor L from [`cholesky`] (forward and back
/// substitution), so that one factorisation serves several right-hand sides.
pub fn factored_solve<T: Real, const N: usize>(l: &[[T; N]; N], b: &[T; N]) -> Option<[T; N]> {
    let mut y = [T::zero(); N];
    for i in 0..N {
        let mut s = *b.get(i)?;
        for k in 0..i {
            s = s - at(l, i, k) * *y.get(k)?;
        }
        *y.get_mut(i)? = s / at(l, i, i);
    }
    let mut x = [T::zero(); N];
    for i in (0..N).rev() {
        let mut s = *y.get(i)?;
        for k in i + 1..N {
            s = s - at(l, k, i) * *x.get(k)?;
        }
        *x.get_mut(i)? = s / at(l, i, i);
    }
    Some(x)
}

/// Why a computed-torque step failed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MultiStepError {
    /// Joint `joint`'s law refused its sample (outside its envelope, a non-finite value).
    Joint {
        /// The joint (0-based).
        joint: usize,
        /// The law's error.
        error: StepError,
    },
    /// The computed torque of joint `joint` is not finite (the nominal model gave a
    /// non-finite term).
    NonFiniteTorque {
        /// The joint (0-based).
        joint: usize,
    },
}

/// What the law is given at time t: the joint positions and velocities and the
/// references `[q_d, q_d', q_d'']` per joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointMeasurement<T, const N: usize> {
    /// Time, s.
    pub t: T,
    /// q.
    pub q: [T; N],
    /// q'.
    pub qd: [T; N],
    /// `[q_d, q_d', q_d'']` per joint.
    pub reference: [[T; 3]; N],
}

/// The command of one computed-torque step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointOutput<T, const N: usize> {
    /// The applied torque (after the limit).
    pub tau: [T; N],
    /// The computed torque before the limit.
    pub tau_unsat: [T; N],
    /// Whether joint i's torque was limited.
    pub saturated: [bool; N],
    /// The outer-loop acceleration v = q_d'' + u.
    pub v: [T; N],
    /// Each joint's law output (u, s, xi, rho, gain, ...).
    pub joints: [ControlOutput<T>; N],
}

/// The running state of the N per-joint laws.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointState<T, const N: usize> {
    /// One law state per joint.
    pub joints: [LawState<T>; N],
}

impl<T: Real, const N: usize> Default for JointState<T, N> {
    fn default() -> Self {
        Self {
            joints: [LawState::default(); N],
        }
    }
}

/// Per-joint prescribed-performance laws with computed torque on a nominal model `B`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComputedTorque<T, P, B, const N: usize> {
    laws: [Law<T, P>; N],
    model: B,
    tau_max: [Option<T>; N],
}

impl<T: Real, P: PerformanceFunction<T>, B: RigidBody<T, N>, const N: usize>
    ComputedTorque<T, P, B, N>
{
    /// The controller of the per-joint `laws` (each built with its own PPF, c, gain and
    /// sign; their own `u_max` should be `None`: the limit is `tau_max`, on the torque)
    /// on the nominal `model`; `tau_max[i]` > 0 when given.
    pub fn new(
        laws: [Law<T, P>; N],
        model: B,
        tau_max: [Option<T>; N],
    ) -> Result<Self, ConfigError> {
        for m in tau_max.iter().flatten() {
            crate::error::positive(crate::error::Param::UMax, *m)?;
        }
        Ok(Self {
            laws,
            model,
            tau_max,
        })
    }
    /// The per-joint laws.
    pub fn laws(&self) -> &[Law<T, P>; N] {
        &self.laws
    }
    /// The nominal model.
    pub fn model(&self) -> &B {
        &self.model
    }
    /// The per-joint torque limits.
    pub fn tau_max(&self) -> &[Option<T>; N] {
        &self.tau_max
    }

    /// One step: every joint's law on its own error (f = 0, g = 1), then
    /// tau = M_hat(q) (q_d'' + u) + C_hat(q, q') q' + G_hat(q), then the torque limit.
    pub fn step(
        &self,
        state: &mut JointState<T, N>,
        m: &JointMeasurement<T, N>,
    ) -> Result<JointOutput<T, N>, MultiStepError> {
        let mut joints = [ControlOutput::default(); N];
        let mut v = [T::zero(); N];
        let parts = joints
            .iter_mut()
            .zip(v.iter_mut())
            .zip(self.laws.iter().zip(state.joints.iter_mut()))
            .zip(m.q.iter().zip(&m.qd).zip(&m.reference));
        for (joint, (((out, vi), (law, st)), ((q, qd), r))) in parts.enumerate() {
            let [r0, r1, r2] = *r;
            let meas = Measurement::second_order(m.t, *q - r0, *qd - r1);
            *out = law
                .step(st, &meas)
                .map_err(|error| MultiStepError::Joint { joint, error })?;
            *vi = r2 + out.u;
        }
        let mv = mat_vec(&self.model.mass(&m.q), &v);
        let c = self.model.coriolis(&m.q, &m.qd);
        let g = self.model.gravity(&m.q);
        let mut tau_unsat = [T::zero(); N];
        let mut tau = [T::zero(); N];
        let mut saturated = [false; N];
        let each = tau_unsat
            .iter_mut()
            .zip(tau.iter_mut().zip(saturated.iter_mut()))
            .zip(mv.iter().zip(&c).zip(&g).zip(&self.tau_max));
        for (joint, ((tu, (ta, sat)), (((mvi, ci), gi), lim))) in each.enumerate() {
            *tu = *mvi + *ci + *gi;
            if !tu.is_finite() {
                return Err(MultiStepError::NonFiniteTorque { joint });
            }
            (*ta, *sat) = match lim {
                Some(l) if tu.abs() > *l => (l.copysign(*tu), true),
                _ => (*tu, false),
            };
        }
        Ok(JointOutput {
            tau,
            tau_unsat,
            saturated,
            v,
            joints,
        })
    }
}

/// The kinetic energy 1/2 q'^T M(q) q' of a rigid body at (q, q').
pub fn kinetic_energy<T: Real, B: RigidBody<T, N> + ?Sized, const N: usize>(
    body: &B,
    q: &[T; N],
    qd: &[T; N],
) -> T {
    let mq = mat_vec(&body.mass(q), qd);
    T::lit(0.5) * mq.iter().zip(qd).fold(T::zero(), |a, (x, y)| a + *x * *y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gain::{HybridGainConfig, InnerLaw};
    use crate::law::{LawConfig, LawKind};
    use crate::ppf::{ExpPpf, ExpPpfConfig};

    /// M = [[2, 0.5], [0.5, 1]] + 0.1 cos(q1) I, C q' = (0.1 q2'^2, 0), G = (1, 0.5).
    struct Toy;

    impl<T: Real> RigidBody<T, 2> for Toy {
        fn mass(&self, q: &[T; 2]) -> [[T; 2]; 2] {
            let a = T::lit(0.1) * q[0].cos();
            [[T::lit(2.0) + a, T::lit(0.5)], [T::lit(0.5), T::one() + a]]
        }
        fn coriolis(&self, _q: &[T; 2], qd: &[T; 2]) -> [T; 2] {
            [T::lit(0.1) * qd[1] * qd[1], T::zero()]
        }
        fn gravity(&self, _q: &[T; 2]) -> [T; 2] {
            [T::one(), T::lit(0.5)]
        }
    }

    fn controller<T: Real>(u_max: Option<T>) -> ComputedTorque<T, ExpPpf<T>, Toy, 2> {
        let ppf = ExpPpf::new(ExpPpfConfig {
            rho0: T::lit(1.0),
            rho_inf: T::lit(0.1),
            lambda: T::one(),
        })
        .unwrap();
        let gain = HybridGainConfig {
            k0: T::one(),
            k1: T::one(),
            gamma: T::lit(0.7),
            eps0: T::lit(0.3),
            eps: T::lit(0.01),
            inner: InnerLaw::Gaussian { lambda: T::one() },
        };
        let law = Law::new(LawKind::PpfBarrier, ppf, T::lit(2.0), LawConfig::new(gain)).unwrap();
        ComputedTorque::new([law, law], Toy, [u_max, None]).unwrap()
    }

    /// tau = M (q_d'' + u) + C q' + G, in f32 and f64 alike; the limit clips joint 1.
    #[test]
    fn computed_torque_is_m_v_plus_c_plus_g_in_f32_and_f64() {
        let m = JointMeasurement {
            t: 0.5,
            q: [0.3, -0.2],
            qd: [0.1, 0.4],
            reference: [[0.2, 0.0, 1.5], [0.0, 0.3, -0.5]],
        };
        let out = controller::<f64>(None)
            .step(&mut JointState::default(), &m)
            .unwrap();
        let v = [1.5 + out.joints[0].u, -0.5 + out.joints[1].u];
        assert_eq!(out.v, v);
        let mm = Toy.mass(&m.q);
        for i in 0..2 {
            let want = mm[i][0] * v[0] + mm[i][1] * v[1] + [0.016, 0.0][i] + [1.0, 0.5][i];
            assert!(
                (out.tau[i] - want).abs() < 1e-12,
                "{i}: {} vs {want}",
                out.tau[i]
            );
        }
        let m32 = JointMeasurement {
            t: 0.5_f32,
            q: [0.3, -0.2],
            qd: [0.1, 0.4],
            reference: [[0.2, 0.0, 1.5], [0.0, 0.3, -0.5]],
        };
        let lim = 0.3_f32;
        let o32 = controller::<f32>(Some(lim))
            .step(&mut JointState::default(), &m32)
            .unwrap();
        assert!((f64::from(o32.tau_unsat[1]) - out.tau[1]).abs() < 1e-4);
        assert_eq!(o32.tau[0], lim.copysign(o32.tau_unsat[0]));
        assert!(o32.saturated[0] && !o32.saturated[1]);
        // A joint outside its envelope is named.
        let far = JointMeasurement { q: [0.3, 5.0], ..m };
        let e = controller::<f64>(None).step(&mut JointState::default(), &far);
        assert!(
            matches!(e, Err(MultiStepError::Joint { joint: 1, .. })),
            "{e:?}"
        );
    }

    #[test]
    fn cholesky_solves_a_known_system_and_refuses_an_indefinite_one() {
        let m = [[4.0_f64, 2.0, 0.4], [2.0, 5.0, 1.0], [0.4, 1.0, 3.0]];
        let x = [1.0, -2.0, 0.5];
        let b = mat_vec(&m, &x);
        let got = cholesky_solve(&m, &b).unwrap();
        for (g, w) in got.iter().zip(&x) {
            assert!((g - w).abs() < 1e-14, "{got:?}");
        }
        assert!(cholesky(&[[1.0_f64, 2.0], [2.0, 1.0]]).is_none());
        assert!(cholesky(&[[f64::NAN, 0.0], [0.0, 1.0]]).is_none());
        let f = cholesky_solve(&[[2.0_f32, 0.0], [0.0, 8.0]], &[1.0, 1.0]).unwrap();
        assert_eq!(f, [0.5, 0.125]);
    }
}
