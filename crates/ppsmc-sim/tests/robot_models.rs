//! The robot plants: the free arm and the free attitude conserve energy, RK4's energy
//! error shrinks as the fourth power of the step (Euler's as the first), the attitude
//! model satisfies Euler's rigid-body equation, and the mass matrices are symmetric
//! positive definite (property tests over random parameters and states).

use ppsmc_core::multi::{RigidBody, cholesky};
use ppsmc_sim::robot::{
    JointVec, QuadrotorAttitude, QuadrotorParams, RobotPlant, TwoLinkArm, TwoLinkArmParams,
    euler_step, rk4_step,
};
use proptest::prelude::*;

/// Integrates the free system (tau = 0, d = 0) over [0, t_end] with steps of dt and
/// returns max_k |E(t_k) - E(0)|.
fn energy_drift<const N: usize, P: RobotPlant<N>>(
    p: &P,
    x0: JointVec<N>,
    t_end: f64,
    dt: f64,
    rk4: bool,
) -> f64 {
    let zero = [0.0; N];
    let e0 = p.energy(&x0.0, &x0.1);
    let mut x = x0;
    let mut worst: f64 = 0.0;
    for _ in 0..(t_end / dt).round() as usize {
        x = if rk4 {
            rk4_step(p, &x, &zero, [&zero, &zero, &zero], dt)
        } else {
            euler_step(p, &x, &zero, &zero, dt)
        }
        .expect("positive definite mass matrix");
        worst = worst.max((p.energy(&x.0, &x.1) - e0).abs());
    }
    worst
}

/// Least-squares slope of log(err) against log(dt).
fn slope(dts: &[f64], errs: &[f64]) -> f64 {
    let xs: Vec<f64> = dts.iter().map(|v| v.ln()).collect();
    let ys: Vec<f64> = errs.iter().map(|v| v.ln()).collect();
    let n = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    sxy / sxx
}

fn arm() -> TwoLinkArm {
    TwoLinkArm::new(TwoLinkArmParams {
        payload: 0.2,
        ..TwoLinkArmParams::default()
    })
    .unwrap()
}

#[test]
fn the_free_arm_conserves_energy_and_rk4_converges_as_the_fourth_power() {
    let p = arm();
    let x0 = ([0.4, 1.0], [0.0, 1.5]);
    // Steps in RK4's asymptotic range for this motion (at 10 ms and more the ratios of
    // successive errors are still far from 16).
    let dts = [0.004, 0.002, 0.001, 0.0005];
    let rk4: Vec<f64> = dts
        .iter()
        .map(|dt| energy_drift(&p, x0, 2.0, *dt, true))
        .collect();
    // The swing is large (speeds of several rad/s): the energy is E0 ~ 10 J.
    assert!(p.energy(&x0.0, &x0.1).abs() > 1.0);
    assert!(rk4[3] < 1e-6, "RK4 drift at dt = 0.5 ms: {rk4:?}");
    let k = slope(&dts, &rk4);
    eprintln!("arm: RK4 energy drift {rk4:?}, fitted order {k:.3}");
    assert!(
        (k - 4.0).abs() < 0.3,
        "RK4 energy-error order {k} ({rk4:?})"
    );
    let eul: Vec<f64> = dts
        .iter()
        .map(|dt| energy_drift(&p, x0, 2.0, *dt, false))
        .collect();
    let k1 = slope(&dts, &eul);
    eprintln!("arm: Euler energy drift {eul:?}, fitted order {k1:.3}");
    assert!(
        (k1 - 1.0).abs() < 0.3,
        "Euler energy-error order {k1} ({eul:?})"
    );
}

#[test]
fn the_free_attitude_conserves_kinetic_energy_as_the_fourth_power() {
    let p = QuadrotorAttitude::new(QuadrotorParams::default()).unwrap();
    let x0 = ([0.3, -0.2, 0.1], [2.0, -1.0, 3.0]);
    let dts = [0.01, 0.005, 0.0025, 0.00125];
    let rk4: Vec<f64> = dts
        .iter()
        .map(|dt| energy_drift(&p, x0, 1.0, *dt, true))
        .collect();
    let k = slope(&dts, &rk4);
    eprintln!("attitude: RK4 energy drift {rk4:?}, fitted order {k:.3}");
    assert!(
        (k - 4.0).abs() < 0.3,
        "RK4 energy-error order {k} ({rk4:?})"
    );
}

/// Along a free motion, omega = W(eta) eta' must satisfy Euler's equation
/// J omega' + omega x J omega = 0; omega' by central differences of the RK4 solution
/// (an independent check of M and of the Coriolis term).
#[test]
fn the_attitude_model_satisfies_eulers_rigid_body_equation() {
    let j = [7.5e-3, 9.0e-3, 1.3e-2];
    let p = QuadrotorAttitude::new(QuadrotorParams {
        ix: j[0],
        iy: j[1],
        iz: j[2],
    })
    .unwrap();
    let zero = [0.0; 3];
    let dt = 1e-4;
    let mut x: JointVec<3> = ([0.4, -0.3, 0.2], [1.5, -2.0, 2.5]);
    let mut omegas = Vec::new();
    for _ in 0..2000 {
        omegas.push(QuadrotorAttitude::body_rates(&x.0, &x.1));
        x = rk4_step(&p, &x, &zero, [&zero, &zero, &zero], dt).unwrap();
    }
    let mut worst: f64 = 0.0;
    for w in omegas.windows(3) {
        let (a, o, b) = (w[0], w[1], w[2]);
        let jo = [j[0] * o[0], j[1] * o[1], j[2] * o[2]];
        let cross = [
            o[1] * jo[2] - o[2] * jo[1],
            o[2] * jo[0] - o[0] * jo[2],
            o[0] * jo[1] - o[1] * jo[0],
        ];
        for i in 0..3 {
            let wd = (b[i] - a[i]) / (2.0 * dt);
            worst = worst.max((j[i] * wd + cross[i]).abs());
        }
    }
    // |J omega'| is of the order of 1e-2 N m here; central differences err by O(dt^2).
    assert!(worst < 1e-8, "Euler's equation residual {worst:e} N m");
}

fn symmetric_pd<const N: usize>(m: &[[f64; N]; N]) -> bool {
    (0..N).all(|i| (0..N).all(|k| m[i][k] == m[k][i])) && cholesky(m).is_some()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]
    #[test]
    fn the_arm_mass_matrix_is_symmetric_positive_definite(
        m1 in 0.1f64..10.0, m2 in 0.1f64..10.0, l1 in 0.1f64..2.0, l2 in 0.1f64..2.0,
        f1 in 0.0f64..1.0, f2 in 0.0f64..1.0, payload in 0.0f64..5.0,
        q1 in -10.0f64..10.0, q2 in -10.0f64..10.0, w1 in -5.0f64..5.0, w2 in -5.0f64..5.0,
    ) {
        let p = TwoLinkArm::new(TwoLinkArmParams {
            m1, m2, l1, l2, lc1: f1 * l1, lc2: f2 * l2,
            i1: m1 * l1 * l1 / 12.0, i2: m2 * l2 * l2 / 12.0, gravity: 9.81, payload,
        }).unwrap();
        prop_assert!(symmetric_pd(&p.mass(&[q1, q2])));
        // Along a short closed-form-free run from there (free motion, RK4).
        let zero = [0.0; 2];
        let mut x = ([q1, q2], [w1, w2]);
        for _ in 0..50 {
            x = rk4_step(&p, &x, &zero, [&zero, &zero, &zero], 1e-3).unwrap();
            prop_assert!(symmetric_pd(&p.mass(&x.0)));
        }
    }

    #[test]
    fn the_attitude_mass_matrix_is_symmetric_positive_definite_away_from_gimbal_lock(
        ix in 1e-4f64..1.0, iy in 1e-4f64..1.0, iz in 1e-4f64..1.0,
        phi in -3.1f64..3.1, theta in -1.5f64..1.5, psi in -3.1f64..3.1,
    ) {
        let p = QuadrotorAttitude::new(QuadrotorParams { ix, iy, iz }).unwrap();
        let m = p.mass(&[phi, theta, psi]);
        // W^T J W is symmetric by construction, up to the rounding of the sums.
        let tol = 1e-15 * (ix + iy + iz);
        let asym = (0..9).map(|n| (m[n / 3][n % 3] - m[n % 3][n / 3]).abs()).fold(0.0, f64::max);
        prop_assert!(asym <= tol, "asymmetry {}", asym);
        prop_assert!(cholesky(&m).is_some());
    }
}

#[test]
fn bad_parameters_are_refused_naming_the_parameter() {
    let e = TwoLinkArm::new(TwoLinkArmParams {
        lc2: 1.5,
        ..TwoLinkArmParams::default()
    })
    .unwrap_err();
    assert_eq!(e.field, "lc2");
    let e = QuadrotorAttitude::new(QuadrotorParams {
        iy: -1.0,
        ..QuadrotorParams::default()
    })
    .unwrap_err();
    assert_eq!(e.field, "iy");
    assert!(e.to_string().contains("> 0"), "{e}");
}
