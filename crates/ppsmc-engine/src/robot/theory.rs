//! The per-joint effective disturbance bound of the exact-model loop (docs/robots.md):
//! with M_hat = M and no torque limit, e'' = u + M^-1 d, so joint i's law sees
//! |delta_i| <= sup_q sum_j |(M(q)^-1)_ij| d_max,j.
//!
//! For the two-link arm M depends on q2 only, through c = cos q2 in [-1, 1]:
//! M^-1 = [[M22, -M12], [-M12, M11]] / det with M11 = a0 + 2 a1 c, M12 = a2 + a1 c,
//! M22 = a2 and det = a0 a2 - a2^2 - a1^2 c^2 > 0. Each row sum
//! f_i(c) = (sum_j |(adj M)_ij| d_j) / det is, on each side of the kink c* = -a2/a1
//! (where M12 changes sign), an affine function >= 0 over a concave positive one, hence
//! quasiconvex: its maximum over an interval is at an end. So the supremum over the
//! whole workspace is the largest of f_i at c = -1, c*, 1 (exact, not sampled).

use ppsmc_sim::robot::{RigidBody, TwoLinkArm};

/// sup over q of sum_j |(M(q)^-1)_ij| d_j for joint i = 1, 2 of the arm, with `d` the
/// disturbance bounds of the two joints.
pub fn arm_effective_bound(arm: &TwoLinkArm, d: [f64; 2]) -> [f64; 2] {
    let at = |c: f64| arm.mass(&[0.0, c.clamp(-1.0, 1.0).acos()]);
    let a2 = at(0.0)[1][1];
    let a1 = at(1.0)[0][1] - at(0.0)[0][1];
    let mut cs = vec![-1.0, 1.0];
    if a1 != 0.0 {
        let kink = -a2 / a1;
        if kink > -1.0 && kink < 1.0 {
            cs.push(kink);
        }
    }
    let mut out = [0.0_f64; 2];
    for c in cs {
        let m = at(c);
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        let rows = [
            (m[1][1].abs() * d[0] + m[0][1].abs() * d[1]) / det,
            (m[1][0].abs() * d[0] + m[0][0].abs() * d[1]) / det,
        ];
        for (o, r) in out.iter_mut().zip(rows) {
            *o = o.max(r);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use ppsmc_core::multi::cholesky_solve;
    use ppsmc_sim::robot::TwoLinkArmParams;

    /// The bound equals the supremum of a dense sampling of q2 (and of the sign
    /// patterns of d): the endpoints argument is exact.
    #[test]
    fn the_arm_bound_is_the_supremum_over_the_workspace() {
        for payload in [0.0, 0.3, 2.0] {
            let arm = TwoLinkArm::new(TwoLinkArmParams {
                payload,
                ..TwoLinkArmParams::default()
            })
            .unwrap();
            let d = [1.0, 0.5];
            let bound = arm_effective_bound(&arm, d);
            let mut seen = [0.0_f64; 2];
            for k in 0..=20_000 {
                let q2 = -std::f64::consts::PI + k as f64 * std::f64::consts::TAU / 20_000.0;
                let m = arm.mass(&[0.3, q2]);
                for s in [[1.0, 1.0], [1.0, -1.0], [-1.0, 1.0], [-1.0, -1.0]] {
                    let x = cholesky_solve(&m, &[s[0] * d[0], s[1] * d[1]]).unwrap();
                    for i in 0..2 {
                        seen[i] = seen[i].max(x[i].abs());
                    }
                }
            }
            for i in 0..2 {
                assert!(
                    seen[i] <= bound[i] * (1.0 + 1e-12),
                    "{payload} {i}: {seen:?} {bound:?}"
                );
                assert!(
                    seen[i] >= bound[i] * (1.0 - 1e-6),
                    "{payload} {i}: {seen:?} {bound:?}"
                );
            }
        }
    }
}
