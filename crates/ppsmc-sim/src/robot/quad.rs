//! A quadrotor's attitude as an Euler-Lagrange system in the ZYX Euler angles
//! eta = (roll phi, pitch theta, yaw psi) (Castillo, Lozano & Dzul, *Modelling and
//! Control of Mini-Flying Machines*, Springer 2005, Ch. 3; Mahony, Kumar & Corke,
//! "Multirotor aerial vehicles", IEEE Robotics & Automation Magazine 19(3), 2012).
//!
//! The body rates are omega = W(eta) eta' with
//! W = [[1, 0, -sin theta], [0, cos phi, sin phi cos theta], [0, -sin phi, cos phi cos theta]];
//! Euler's equation J omega' + omega x J omega = tau_b (J diagonal) becomes, with
//! omega' = W eta'' + W' eta' and the generalised torque tau = W^T tau_b,
//!
//! M(eta) eta'' + C(eta, eta') eta' = tau,  M = W^T J W,  C eta' = W^T (J W' eta' + omega x J omega),
//!
//! and G = 0. The body torque to apply is tau_b = W^-T tau. M is singular at
//! theta = +-90 deg (the Euler angles' gimbal lock), where a run stops (`non_finite`).

use super::{ParamError, RigidBody, RobotPlant, check};
use serde::{Deserialize, Serialize};

/// The principal inertias, kg m^2 (as written in scenario files).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(default, deny_unknown_fields)]
pub struct QuadrotorParams {
    /// Roll inertia Ix, kg m^2 (> 0).
    pub ix: f64,
    /// Pitch inertia Iy, kg m^2 (> 0).
    pub iy: f64,
    /// Yaw inertia Iz, kg m^2 (> 0).
    pub iz: f64,
}

impl Default for QuadrotorParams {
    /// A small quadrotor: Ix = Iy = 7.5e-3, Iz = 1.3e-2 kg m^2.
    fn default() -> Self {
        Self {
            ix: 7.5e-3,
            iy: 7.5e-3,
            iz: 1.3e-2,
        }
    }
}

/// The validated attitude model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadrotorAttitude {
    j: [f64; 3],
}

impl QuadrotorAttitude {
    /// Validates the inertias (> 0, finite).
    pub fn new(p: QuadrotorParams) -> Result<Self, ParamError> {
        Ok(Self {
            j: [
                check("ix", p.ix, false)?,
                check("iy", p.iy, false)?,
                check("iz", p.iz, false)?,
            ],
        })
    }
    /// W(eta): omega = W eta'.
    #[inline]
    pub fn w(eta: &[f64; 3]) -> [[f64; 3]; 3] {
        let (sp, cp) = libm::sincos(eta[0]);
        let (st, ct) = libm::sincos(eta[1]);
        [[1.0, 0.0, -st], [0.0, cp, sp * ct], [0.0, -sp, cp * ct]]
    }
    /// The body rates omega = W(eta) eta'.
    pub fn body_rates(eta: &[f64; 3], etad: &[f64; 3]) -> [f64; 3] {
        ppsmc_core::multi::mat_vec(&Self::w(eta), etad)
    }
}

/// W^T x.
#[inline]
fn wt_times(w: &[[f64; 3]; 3], x: &[f64; 3]) -> [f64; 3] {
    let mut out = [0.0; 3];
    for (j, o) in out.iter_mut().enumerate() {
        *o = w[0][j] * x[0] + w[1][j] * x[1] + w[2][j] * x[2];
    }
    out
}

impl RigidBody<f64, 3> for QuadrotorAttitude {
    #[inline]
    fn mass(&self, eta: &[f64; 3]) -> [[f64; 3]; 3] {
        let w = Self::w(eta);
        let mut m = [[0.0; 3]; 3];
        for (i, row) in m.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = (0..3).map(|k| w[k][i] * self.j[k] * w[k][j]).sum();
            }
        }
        m
    }
    #[inline]
    fn coriolis(&self, eta: &[f64; 3], etad: &[f64; 3]) -> [f64; 3] {
        let (sp, cp) = libm::sincos(eta[0]);
        let (st, ct) = libm::sincos(eta[1]);
        let (dp, dt) = (etad[0], etad[1]);
        let wdot = [
            [0.0, 0.0, -ct * dt],
            [0.0, -sp * dp, cp * ct * dp - sp * st * dt],
            [0.0, -cp * dp, -sp * ct * dp - cp * st * dt],
        ];
        let om = Self::body_rates(eta, etad);
        let wd_eta = ppsmc_core::multi::mat_vec(&wdot, etad);
        let jo = [self.j[0] * om[0], self.j[1] * om[1], self.j[2] * om[2]];
        let cross = [
            om[1] * jo[2] - om[2] * jo[1],
            om[2] * jo[0] - om[0] * jo[2],
            om[0] * jo[1] - om[1] * jo[0],
        ];
        let inner = [
            self.j[0] * wd_eta[0] + cross[0],
            self.j[1] * wd_eta[1] + cross[1],
            self.j[2] * wd_eta[2] + cross[2],
        ];
        wt_times(&Self::w(eta), &inner)
    }
    #[inline]
    fn gravity(&self, _eta: &[f64; 3]) -> [f64; 3] {
        [0.0; 3]
    }
}

impl RobotPlant<3> for QuadrotorAttitude {
    fn potential(&self, _q: &[f64; 3]) -> f64 {
        0.0
    }
}
