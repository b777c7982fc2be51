//! The two-link planar arm with revolute joints (the "planar elbow manipulator" of
//! Spong, Hutchinson & Vidyasagar, *Robot Modeling and Control*, Wiley 2006, Ch. 7;
//! the same model is in Siciliano, Sciavicco, Villani & Oriolo, *Robotics: Modelling,
//! Planning and Control*, Springer 2009, Sec. 7.3.2).
//!
//! q1 is the angle of link 1 from the horizontal, q2 that of link 2 relative to link 1;
//! gravity acts along -y. With the centre-of-mass offsets lc1, lc2 and the inertias
//! I1, I2 about the centres of mass:
//!
//! - M11 = m1 lc1^2 + m2 (l1^2 + lc2^2 + 2 l1 lc2 cos q2) + I1 + I2,
//!   M12 = M21 = m2 (lc2^2 + l1 lc2 cos q2) + I2, M22 = m2 lc2^2 + I2;
//! - with h = -m2 l1 lc2 sin q2: (C q')_1 = h (2 q1' q2' + q2'^2), (C q')_2 = -h q1'^2;
//! - G1 = (m1 lc1 + m2 l1) g cos q1 + m2 lc2 g cos(q1 + q2), G2 = m2 lc2 g cos(q1 + q2);
//! - V = (m1 lc1 + m2 l1) g sin q1 + m2 lc2 g sin(q1 + q2).
//!
//! A payload is a point mass at the tip of link 2: it is folded into link 2's mass,
//! centre of mass and inertia (parallel-axis theorem) before the formulas above.

use super::{ParamError, RigidBody, RobotPlant, check};
use serde::{Deserialize, Serialize};

/// The arm's parameters as written in scenario files (SI units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(default, deny_unknown_fields)]
pub struct TwoLinkArmParams {
    /// Mass of link 1, kg (> 0).
    pub m1: f64,
    /// Mass of link 2, kg (> 0).
    pub m2: f64,
    /// Length of link 1, m (> 0).
    pub l1: f64,
    /// Length of link 2, m (> 0).
    pub l2: f64,
    /// Distance from joint 1 to link 1's centre of mass, m (>= 0).
    pub lc1: f64,
    /// Distance from joint 2 to link 2's centre of mass, m (>= 0).
    pub lc2: f64,
    /// Inertia of link 1 about its centre of mass, kg m^2 (>= 0).
    pub i1: f64,
    /// Inertia of link 2 about its centre of mass, kg m^2 (>= 0).
    pub i2: f64,
    /// Gravity, m/s^2 (>= 0; 0 for an arm moving in a horizontal plane).
    pub gravity: f64,
    /// A point mass at the tip of link 2, kg (>= 0, default 0).
    pub payload: f64,
}

impl Default for TwoLinkArmParams {
    /// Two uniform 1 kg, 1 m rods (lc = l/2, I = m l^2 / 12), g = 9.81, no payload.
    fn default() -> Self {
        Self {
            m1: 1.0,
            m2: 1.0,
            l1: 1.0,
            l2: 1.0,
            lc1: 0.5,
            lc2: 0.5,
            i1: 1.0 / 12.0,
            i2: 1.0 / 12.0,
            gravity: 9.81,
            payload: 0.0,
        }
    }
}

/// The validated arm (payload folded into link 2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwoLinkArm {
    params: TwoLinkArmParams,
    /// Link 2 with the payload: mass, centre-of-mass offset, inertia.
    m2: f64,
    lc2: f64,
    i2: f64,
    /// m1 lc1^2 + m2 (l1^2 + lc2^2) + I1 + I2, m2 l1 lc2, m2 lc2^2 + I2.
    a: [f64; 3],
    /// (m1 lc1 + m2 l1) g, m2 lc2 g.
    w: [f64; 2],
}

impl TwoLinkArm {
    /// Validates the parameters (masses and lengths > 0, offsets in [0, l], inertias,
    /// gravity and payload >= 0, all finite).
    pub fn new(p: TwoLinkArmParams) -> Result<Self, ParamError> {
        let (m1, m2) = (check("m1", p.m1, false)?, check("m2", p.m2, false)?);
        let (l1, l2) = (check("l1", p.l1, false)?, check("l2", p.l2, false)?);
        let (lc1, lc2) = (check("lc1", p.lc1, true)?, check("lc2", p.lc2, true)?);
        for (field, lc, l) in [("lc1", lc1, l1), ("lc2", lc2, l2)] {
            if lc > l {
                return Err(ParamError {
                    field,
                    message: format!("must not exceed the link's length {l}, got {lc}"),
                });
            }
        }
        let (i1, i2) = (check("i1", p.i1, true)?, check("i2", p.i2, true)?);
        let g = check("gravity", p.gravity, true)?;
        let mp = check("payload", p.payload, true)?;
        let m2e = m2 + mp;
        let lc2e = (m2 * lc2 + mp * l2) / m2e;
        let i2e = i2 + m2 * (lc2e - lc2).powi(2) + mp * (l2 - lc2e).powi(2);
        Ok(Self {
            params: p,
            m2: m2e,
            lc2: lc2e,
            i2: i2e,
            a: [
                m1 * lc1 * lc1 + m2e * (l1 * l1 + lc2e * lc2e) + i1 + i2e,
                m2e * l1 * lc2e,
                m2e * lc2e * lc2e + i2e,
            ],
            w: [(m1 * lc1 + m2e * l1) * g, m2e * lc2e * g],
        })
    }
    /// The parameters as given.
    pub fn params(&self) -> &TwoLinkArmParams {
        &self.params
    }
    /// Link 2 with the payload folded in: (mass, centre-of-mass offset, inertia).
    pub fn link2(&self) -> (f64, f64, f64) {
        (self.m2, self.lc2, self.i2)
    }
}

impl RigidBody<f64, 2> for TwoLinkArm {
    #[inline]
    fn mass(&self, q: &[f64; 2]) -> [[f64; 2]; 2] {
        let [a0, a1, a2] = self.a;
        let c2 = libm::cos(q[1]);
        let m12 = a2 + a1 * c2;
        [[a0 + 2.0 * a1 * c2, m12], [m12, a2]]
    }
    #[inline]
    fn coriolis(&self, q: &[f64; 2], qd: &[f64; 2]) -> [f64; 2] {
        let h = -self.a[1] * libm::sin(q[1]);
        [
            h * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]),
            -h * qd[0] * qd[0],
        ]
    }
    #[inline]
    fn gravity(&self, q: &[f64; 2]) -> [f64; 2] {
        let c12 = libm::cos(q[0] + q[1]);
        [
            self.w[0] * libm::cos(q[0]) + self.w[1] * c12,
            self.w[1] * c12,
        ]
    }
}

impl RobotPlant<2> for TwoLinkArm {
    fn potential(&self, q: &[f64; 2]) -> f64 {
        self.w[0] * libm::sin(q[0]) + self.w[1] * libm::sin(q[0] + q[1])
    }
}
