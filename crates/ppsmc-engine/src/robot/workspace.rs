//! Rigorous bounds over a workspace box of the two-link arm (docs/robots.md,
//! "Checking, tuning and falsifying a robot"): with the plant M, C, G and the model
//! M_hat, C_hat, G_hat, computed torque tau = M_hat v + C_hat q' + G_hat leaves joint i
//! the effective disturbance
//!
//! delta = M^-1 (M_hat - M) v + M^-1 ((C_hat - C) q' + (G_hat - G) + d),
//!
//! and asks for |tau_i| <= sum_j |M_hat_ij| |v_j| + |C_hat q'|_i + |G_hat|_i. Both are
//! bounded over a box of q, q', |v_j| <= V_j and |d_j| <= d_max,j with the outward-rounded
//! interval arithmetic of [`crate::analysis::Iv`], on a grid of sub-boxes of (q1, q2)
//! (the sup over the box is the largest of the sub-boxes' enclosures).
//!
//! The arm's terms, with c = cos q2 (docs of `ppsmc_sim::robot::arm`):
//! M = [[a0 + 2 a1 c, a2 + a1 c], [a2 + a1 c, a2]], det M = a0 a2 - a2^2 - a1^2 c^2,
//! C q' = -a1 sin q2 (2 q1' q2' + q2'^2, -q1'^2), G = (w0 cos q1 + w1 cos(q1 + q2),
//! w1 cos(q1 + q2)).

use crate::analysis::Iv;
use ppsmc_sim::robot::TwoLinkArm;
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// Sub-boxes per axis of (q1, q2).
pub const SPLITS: usize = 64;

/// Absolute widening of a libm sin or cos value (a few ulps of 1).
const TRIG_WIDEN: f64 = 1e-15;

/// The arm's coefficients a0, a1, a2 (inertia) and w0, w1 (gravity), computed as the
/// plant computes them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmCoeffs {
    /// a0, a1, a2.
    pub a: [f64; 3],
    /// w0, w1.
    pub w: [f64; 2],
}

impl ArmCoeffs {
    /// The coefficients of `arm` (payload folded into link 2).
    pub fn of(arm: &TwoLinkArm) -> Self {
        let p = arm.params();
        let (m2, lc2, i2) = arm.link2();
        Self {
            a: [
                p.m1 * p.lc1 * p.lc1 + m2 * (p.l1 * p.l1 + lc2 * lc2) + p.i1 + i2,
                m2 * p.l1 * lc2,
                m2 * lc2 * lc2 + i2,
            ],
            w: [(p.m1 * p.lc1 + m2 * p.l1) * p.gravity, m2 * lc2 * p.gravity],
        }
    }
}

/// The box: q_i, q'_i intervals, |v_i| <= v_i, |d_i| <= d_i.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ArmBox {
    /// q1, q2 ranges, rad.
    pub q: [[f64; 2]; 2],
    /// q1', q2' ranges, rad/s.
    pub qd: [[f64; 2]; 2],
    /// sup |v_i| (outer-loop acceleration), rad/s^2.
    pub v: [f64; 2],
    /// sup |d_i|, N m.
    pub d: [f64; 2],
}

/// An interval extremum test: whether (k + offset) pi lies in x for an even or odd k.
fn trig(x: Iv, f: fn(f64) -> f64, offset: f64) -> Iv {
    if !(x.lo.is_finite() && x.hi.is_finite()) || x.hi - x.lo >= TAU {
        return Iv::new(-1.0, 1.0);
    }
    let (a, b) = (f(x.lo), f(x.hi));
    let (mut lo, mut hi) = (a.min(b), a.max(b));
    // Critical points (k + offset) pi, with a margin for the rounding of pi.
    let m = 1e-9;
    let k0 = ((x.lo - m) / PI - offset).ceil() as i64;
    let k1 = ((x.hi + m) / PI - offset).floor() as i64;
    for k in k0..=k1 {
        let v = f((k as f64 + offset) * PI);
        if v > 0.0 {
            hi = 1.0;
        } else {
            lo = -1.0;
        }
    }
    Iv::new((lo - TRIG_WIDEN).max(-1.0), (hi + TRIG_WIDEN).min(1.0))
}

/// cos over an interval (maxima at 2k pi, minima at (2k + 1) pi).
pub fn cos_iv(x: Iv) -> Iv {
    trig(x, f64::cos, 0.0)
}

/// sin over an interval (extrema at (k + 1/2) pi).
pub fn sin_iv(x: Iv) -> Iv {
    trig(x, f64::sin, FRAC_PI_2 / PI)
}

fn pt(x: f64) -> Iv {
    Iv::point(x)
}

fn sym(x: f64) -> Iv {
    Iv::new(-x, x)
}

/// The bounds of one sub-box: (sup |delta_i|, sup |tau_i|).
fn sub_box(p: &ArmCoeffs, m: &ArmCoeffs, q1: Iv, q2: Iv, b: &ArmBox) -> ([f64; 2], [f64; 2]) {
    let (c, s) = (cos_iv(q2), sin_iv(q2));
    let (c1, c12) = (cos_iv(q1), cos_iv(q1 + q2));
    let [a0, a1, a2] = p.a;
    let [h0, h1, h2] = m.a;
    let det = pt(a0) * pt(a2) - pt(a2) * pt(a2) - pt(a1) * pt(a1) * c.sqr();
    let (m11, m12, m22) = (pt(a0) + c * pt(2.0 * a1), pt(a2) + c * pt(a1), pt(a2));
    // M^-1 = adj(M) / det.
    let inv = [[m22 / det, -m12 / det], [-m12 / det, m11 / det]];
    let (da0, da1, da2) = (pt(h0) - pt(a0), pt(h1) - pt(a1), pt(h2) - pt(a2));
    let dm = [
        [da0 + c * da1 * pt(2.0), da2 + c * da1],
        [da2 + c * da1, da2],
    ];
    let mh = [
        [pt(h0) + c * pt(2.0 * h1), pt(h2) + c * pt(h1)],
        [pt(h2) + c * pt(h1), pt(h2)],
    ];
    let (w1, w2) = (
        Iv::new(b.qd[0][0], b.qd[0][1]),
        Iv::new(b.qd[1][0], b.qd[1][1]),
    );
    let quad = [w1 * w2 * pt(2.0) + w2.sqr(), -w1.sqr()];
    // (C_hat - C) q' = -(a1_hat - a1) sin q2 quad; C_hat q' = -a1_hat sin q2 quad.
    let dh = -(da1 * s);
    let hh = -(pt(h1) * s);
    let dg = [
        (pt(m.w[0]) - pt(p.w[0])) * c1 + (pt(m.w[1]) - pt(p.w[1])) * c12,
        (pt(m.w[1]) - pt(p.w[1])) * c12,
    ];
    let gh = [pt(m.w[0]) * c1 + pt(m.w[1]) * c12, pt(m.w[1]) * c12];
    let v = [sym(b.v[0]), sym(b.v[1])];
    let rhs: [Iv; 2] = core::array::from_fn(|j| dh * quad[j] + dg[j] + sym(b.d[j]));
    let mut delta = [0.0; 2];
    let mut tau = [0.0; 2];
    for i in 0..2 {
        let mut acc = pt(0.0);
        for j in 0..2 {
            // (M^-1 dM)_ij v_j + (M^-1)_ij rhs_j.
            let a = inv[i][0] * dm[0][j] + inv[i][1] * dm[1][j];
            acc = acc + a * v[j] + inv[i][j] * rhs[j];
        }
        delta[i] = acc.mag();
        let t = mh[i][0] * v[0] + mh[i][1] * v[1] + hh * quad[i] + gh[i];
        tau[i] = t.mag();
    }
    (delta, tau)
}

/// sup |delta_i| and sup |tau_i| over `b` for `plant` under computed torque on `model`
/// (NaN-free: an unbounded enclosure is infinite).
pub fn arm_bounds(plant: &TwoLinkArm, model: &TwoLinkArm, b: &ArmBox) -> ([f64; 2], [f64; 2]) {
    let (p, m) = (ArmCoeffs::of(plant), ArmCoeffs::of(model));
    let piece = |r: [f64; 2], k: usize| {
        let h = (r[1] - r[0]) / SPLITS as f64;
        let lo = if k == 0 { r[0] } else { r[0] + h * k as f64 };
        let hi = if k + 1 == SPLITS {
            r[1]
        } else {
            r[0] + h * (k + 1) as f64
        };
        // Neighbouring pieces overlap by an ulp, so their union covers r.
        Iv::new(crate::analysis::next_down(lo), crate::analysis::next_up(hi))
    };
    let mut delta = [0.0_f64; 2];
    let mut tau = [0.0_f64; 2];
    for k1 in 0..SPLITS {
        for k2 in 0..SPLITS {
            let (d, t) = sub_box(&p, &m, piece(b.q[0], k1), piece(b.q[1], k2), b);
            for i in 0..2 {
                delta[i] = if d[i].is_nan() {
                    f64::INFINITY
                } else {
                    delta[i].max(d[i])
                };
                tau[i] = if t[i].is_nan() {
                    f64::INFINITY
                } else {
                    tau[i].max(t[i])
                };
            }
        }
    }
    (delta, tau)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ppsmc_core::multi::{RigidBody, cholesky_solve};
    use ppsmc_sim::robot::TwoLinkArmParams;

    #[test]
    fn trig_enclosures_hold_dense_samples() {
        for (lo, hi) in [
            (-0.3, 0.4),
            (1.0, 4.0),
            (-7.0, -6.0),
            (3.0, 3.2),
            (-1.7, 1.7),
        ] {
            let (c, s) = (cos_iv(Iv::new(lo, hi)), sin_iv(Iv::new(lo, hi)));
            let (mut cmin, mut cmax, mut smin, mut smax) = (9.0_f64, -9.0_f64, 9.0_f64, -9.0_f64);
            for k in 0..=10_000 {
                let x = lo + (hi - lo) * k as f64 / 10_000.0;
                (cmin, cmax) = (cmin.min(x.cos()), cmax.max(x.cos()));
                (smin, smax) = (smin.min(x.sin()), smax.max(x.sin()));
            }
            assert!(c.lo <= cmin && cmax <= c.hi, "{lo} {hi} {c:?}");
            assert!(s.lo <= smin && smax <= s.hi, "{lo} {hi} {s:?}");
            // Tight: within the sampling resolution and the widening.
            assert!(
                cmin - c.lo < 1e-6 && c.hi - cmax < 1e-6,
                "{c:?} {cmin} {cmax}"
            );
            assert!(
                smin - s.lo < 1e-6 && s.hi - smax < 1e-6,
                "{s:?} {smin} {smax}"
            );
        }
    }

    /// The enclosures hold the values at random points of the box, computed from the
    /// arm's own M, C, G (an independent evaluation: Cholesky solve of the plant), and
    /// are within a factor 1.3 of the largest sampled value.
    #[test]
    fn the_bounds_enclose_point_evaluations() {
        let plant = TwoLinkArm::new(TwoLinkArmParams {
            payload: 0.3,
            ..TwoLinkArmParams::default()
        })
        .unwrap();
        let model = TwoLinkArm::new(TwoLinkArmParams::default()).unwrap();
        let b = ArmBox {
            q: [[0.2, 1.1], [-1.0, 0.3]],
            qd: [[-0.5, 1.5], [-2.0, 0.4]],
            v: [3.0, 5.0],
            d: [1.0, 0.5],
        };
        let (delta, tau) = arm_bounds(&plant, &model, &b);
        let mut seen = [[0.0_f64; 2]; 2];
        let mut x = 0x2545_f491_u64;
        let mut unit = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..200_000 {
            let mut at = |r: [f64; 2]| r[0] + (r[1] - r[0]) * unit();
            let q = [at(b.q[0]), at(b.q[1])];
            let qd = [at(b.qd[0]), at(b.qd[1])];
            let v = [at([-b.v[0], b.v[0]]), at([-b.v[1], b.v[1]])];
            let d = [at([-b.d[0], b.d[0]]), at([-b.d[1], b.d[1]])];
            let mh = model.mass(&q);
            let (ch, gh) = (model.coriolis(&q, &qd), model.gravity(&q));
            let t: [f64; 2] =
                core::array::from_fn(|i| mh[i][0] * v[0] + mh[i][1] * v[1] + ch[i] + gh[i]);
            let (c, g) = (plant.coriolis(&q, &qd), plant.gravity(&q));
            let f = [t[0] + d[0] - c[0] - g[0], t[1] + d[1] - c[1] - g[1]];
            let acc = cholesky_solve(&plant.mass(&q), &f).unwrap();
            for i in 0..2 {
                seen[0][i] = seen[0][i].max((acc[i] - v[i]).abs());
                seen[1][i] = seen[1][i].max(t[i].abs());
            }
        }
        for i in 0..2 {
            assert!(seen[0][i] <= delta[i], "delta {i}: {seen:?} {delta:?}");
            assert!(seen[1][i] <= tau[i], "tau {i}: {seen:?} {tau:?}");
            assert!(delta[i] < 1.3 * seen[0][i], "delta {i}: {seen:?} {delta:?}");
            assert!(tau[i] < 1.3 * seen[1][i], "tau {i}: {seen:?} {tau:?}");
        }
    }
}
