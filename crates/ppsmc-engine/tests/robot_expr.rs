//! Expression robots (`[robot] kind = "expression"`): the shipped file that writes the
//! two-link arm's M, C and G as expressions reproduces the built-in arm's trajectories
//! (an independent implementation of the same model: closed-form constants in
//! `ppsmc_sim::robot::arm`, expressions parsed by exmex here) to 1e-12 relative, with
//! RK4 and Euler; decoupled 1- and 3-joint expression robots agree joint by joint;
//! bad files are refused with the key, the line and the constraint named.

use ppsmc_engine::robot::{RobotOutput, RobotScenario, run_robot};
use std::path::Path;

fn shipped(name: &str) -> String {
    let p =
        Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../scenarios/robots/{name}.toml"));
    std::fs::read_to_string(p).unwrap()
}

fn run(text: &str) -> RobotOutput {
    run_robot(&RobotScenario::from_text(text, "test.toml").unwrap())
}

/// The largest |a - b| over a column, relative to the column's largest |b| (a column
/// near zero everywhere is compared to 1e-12 absolute).
fn column_rel(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(1e-12_f64, |m, v| m.max(v.abs()));
    a.iter()
        .zip(b)
        .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()))
        / scale
}

fn assert_same_runs(got: &RobotOutput, want: &RobotOutput, tol: f64) -> f64 {
    assert_eq!(got.runs.len(), want.runs.len());
    let mut worst = 0.0_f64;
    for (g, w) in got.runs.iter().zip(&want.runs) {
        assert_eq!(g.key, w.key);
        assert_eq!(g.stop, w.stop, "{}", g.key);
        for (j, (tg, tw)) in g.traces.iter().zip(&w.traces).enumerate() {
            assert_eq!(tg.len(), tw.len());
            assert!(tw.len() > 1000, "{} joint {j}: {} rows", g.key, tw.len());
            for (name, a, b) in [
                ("e1", &tg.e1, &tw.e1),
                ("e2", &tg.e2, &tw.e2),
                ("tau", &tg.u, &tw.u),
                ("s", &tg.s, &tw.s),
            ] {
                let r = column_rel(a, b);
                worst = worst.max(r);
                assert!(
                    r <= tol,
                    "{} joint {j} {name}: relative difference {r:e}",
                    g.key
                );
            }
        }
        for (mg, mw) in g.joints.iter().zip(&w.joints) {
            for (a, b) in [(mg.j_peak, mw.j_peak), (mg.j_u, mw.j_u), (mg.iae, mw.iae)] {
                assert!((a - b).abs() <= tol * b.abs(), "{}: {a} vs {b}", g.key);
            }
        }
    }
    worst
}

#[test]
fn the_expression_arm_equals_the_built_in_arm_to_1e_12_with_rk4_and_euler() {
    let expr = shipped("two-link-expression");
    let builtin = shipped("two-link-regulation");
    let name =
        |t: &str, n: &str| t.replace("name = \"two-link-expression\"", &format!("name = \"{n}\""));
    let w = assert_same_runs(&run(&expr), &run(&builtin), 1e-12);
    eprintln!("RK4: largest relative difference {w:e}");
    let euler = |t: &str| t.replace("integrator = \"rk4\"", "integrator = \"euler\"");
    let w = assert_same_runs(
        &run(&euler(&name(&expr, "e"))),
        &run(&euler(&builtin)),
        1e-12,
    );
    eprintln!("Euler: largest relative difference {w:e}");
    // The comparison can fail: a 1 % heavier link 2 in the expressions is seen.
    let heavier = expr.replace("m2 = 1.0", "m2 = 1.01");
    let a = run(&heavier);
    let b = run(&builtin);
    let r = column_rel(&a.runs[0].traces[1].u, &b.runs[0].traces[1].u);
    assert!(r > 1e-4, "{r}");
}

/// A decoupled robot: M = diag(2, 2, 2), G_i = 3 sin(q_i), C = 0.
fn decoupled(joints: usize, q0: &[f64]) -> String {
    let row = |i: usize| -> String {
        let cells: Vec<String> = (0..joints)
            .map(|j| {
                if i == j {
                    "\"a\"".to_string()
                } else {
                    "\"0\"".to_string()
                }
            })
            .collect();
        format!("[{}]", cells.join(", "))
    };
    let m: Vec<String> = (0..joints).map(row).collect();
    let g: Vec<String> = (1..=joints).map(|i| format!("\"b*sin(q{i})\"")).collect();
    let q: Vec<String> = q0.iter().map(|v| format!("{v}")).collect();
    format!(
        r#"name = "decoupled"
[robot]
kind = "expression"
joints = {joints}
M = [{}]
G = [{}]
[robot.params]
a = 2.0
b = 3.0
[sim]
t_end = 2.0
dt = 0.001
[[initial]]
q = [{}]
[ppf]
rho0 = 1.0
rho_inf = 0.05
lambda = 2.0
[disturbance]
kind = "sine"
amplitude = 0.5
omega = 4.0
[controllers.barrier]
law = "ppf_barrier"
c = 2.0
gain = {{ k0 = 1.0, k1 = 1.0, gamma = 0.7, eps0 = 0.3, eps = 0.01, inner = {{ kind = "gaussian", lambda = 2.0 }} }}
"#,
        m.join(", "),
        g.join(", "),
        q.join(", ")
    )
}

#[test]
fn a_decoupled_three_joint_expression_robot_equals_three_one_joint_robots() {
    let q0 = [0.4, -0.3, 0.6];
    let three = run(&decoupled(3, &q0));
    assert_eq!(three.metrics.joints, ["q1", "q2", "q3"]);
    for (i, q) in q0.iter().enumerate() {
        let one = run(&decoupled(1, &[*q]));
        let (a, b) = (&three.runs[0].traces[i], &one.runs[0].traces[0]);
        assert_eq!(a.len(), 2001);
        for (x, y) in [(&a.e1, &b.e1), (&a.u, &b.u), (&a.e2, &b.e2)] {
            let r = column_rel(x, y);
            assert!(r <= 1e-12, "joint {i}: {r:e}");
        }
        // Not a constant run: the joint moved towards 0 and the law worked.
        assert!(b.e1.last().unwrap().abs() < 0.05 && b.u.iter().any(|u| u.abs() > 0.5));
    }
}

/// The error of `text` as displayed (file:line: key `K`: message).
fn error(text: &str) -> String {
    match RobotScenario::from_text(text, "bad.toml") {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_expression_robots_are_refused_naming_the_key_the_line_and_the_constraint() {
    let good = shipped("two-link-expression");
    let line = |needle: &str| {
        good.lines()
            .position(|l| l.contains(needle))
            .map(|i| i + 1)
            .unwrap()
    };
    // Shape of M.
    let e = error(&good.replace(
        "[\"m2*(lc2^2 + l1*lc2*cos(q2)) + i2\", \"m2*lc2^2 + i2\"],",
        "[\"m2*lc2^2 + i2\"],",
    ));
    assert!(
        e.contains("key `robot.M`")
            && e.contains("must be 2 rows of 2 expressions (joints = 2), got 2 rows of [2, 1]"),
        "{e}"
    );
    // Shape of G.
    let e = error(&good.replace("    \"m2*lc2*g*cos(q1 + q2)\",\n", ""));
    assert!(
        e.contains("key `robot.G`") && e.contains("must be 2 expressions (joints = 2), got 1"),
        "{e}"
    );
    // An unknown variable, with its line and the closest name.
    let bad = good.replace("\"m2*lc2^2 + i2\"]", "\"m2*lc_2^2 + i2\"]");
    let e = error(&bad);
    let l = line("\"m2*lc2^2 + i2\"]");
    assert!(
        e.starts_with(&format!(
            "bad.toml:{l}: key `robot.M.1.1`: unknown variable `lc_2`"
        )) && e.contains("did you mean `lc2`?"),
        "{e}"
    );
    // A joint rate in M.
    let e = error(&good.replace("\"m2*lc2^2 + i2\"]", "\"m2*lc2^2 + i2 + qd1\"]"));
    assert!(
        e.contains("`qd1`") && e.contains("M and G depend on q only"),
        "{e}"
    );
    // M not symmetric at the initial condition.
    let e = error(&good.replacen(
        "[\"m2*(lc2^2 + l1*lc2*cos(q2)) + i2\", \"m2*lc2^2 + i2\"]",
        "[\"m2*(lc2^2 + l1*lc2*cos(q2))\", \"m2*lc2^2 + i2\"]",
        1,
    ));
    assert!(
        e.contains("key `robot.M.0.1`")
            && e.contains("M must be symmetric")
            && e.contains("initial.0"),
        "{e}"
    );
    // M indefinite at the initial condition (M22 = -0.1).
    let e = error(&good.replace("\"m2*lc2^2 + i2\"]", "\"-0.1\"]"));
    assert!(
        e.contains("key `robot.M`") && e.contains("positive definite"),
        "{e}"
    );
    // Joints out of range, a model with other joints, a reserved parameter name.
    let e = error(&good.replace("joints = 2", "joints = 4"));
    assert!(
        e.contains("key `robot.joints`") && e.contains("joints must be 1 to 3, got 4"),
        "{e}"
    );
    let e = error(&good.replace("m1 = 1.0", "q1 = 1.0\nm1 = 1.0"));
    assert!(
        e.contains("key `robot.params.q1`") && e.contains("cannot name a parameter"),
        "{e}"
    );
    let model = "[model]\nkind = \"expression\"\njoints = 1\nM = [[\"1\"]]\n\n[sim]";
    let e = error(&good.replace("[sim]", model));
    assert!(
        e.contains("key `model.joints`") && e.contains("the plant's 2 joints, got 1"),
        "{e}"
    );
    // An unknown field of the expression table.
    let e = error(&good.replace("joints = 2", "joints = 2\nH = [\"0\", \"0\"]"));
    assert!(e.contains("unknown field `H`"), "{e}");
}

#[test]
fn a_nominal_expression_model_with_a_heavier_link_changes_the_torque() {
    let good = shipped("two-link-expression");
    let params = &good[good.find("\n[robot.params]").unwrap()..good.find("\n[sim]").unwrap()];
    let robot = &good[good.find("\n[robot]").unwrap()..good.find("\n[robot.params]").unwrap()];
    let model = format!(
        "{}{}",
        robot.replace("[robot]", "[model]"),
        params
            .replace("[robot.params]", "[model.params]")
            .replace("m2 = 1.0", "m2 = 1.3")
    );
    let text = good.replace("\n[sim]", &format!("{model}\n[sim]"));
    let a = run(&text);
    let b = run(&good);
    // At t = 0 both controllers see the same state q = q' = 0 and compute the same
    // v = q_d'' + u, so tau_hat = M_hat(0) v + G_hat(0) with each model: v from the
    // exact-model run, then the heavier model's torque in closed form.
    let arm = |m2: f64| {
        let (m1, l1, lc1, lc2, i1, i2, g) = (1.0, 1.0, 0.5, 0.5, 1.0 / 12.0, 1.0 / 12.0, 9.81);
        let m12 = m2 * (lc2 * lc2 + l1 * lc2) + i2;
        let mm = [
            [
                m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2) + i1 + i2,
                m12,
            ],
            [m12, m2 * lc2 * lc2 + i2],
        ];
        (mm, [(m1 * lc1 + m2 * l1) * g + m2 * lc2 * g, m2 * lc2 * g])
    };
    let tb = [
        b.runs[0].traces[0].u_unsat[0],
        b.runs[0].traces[1].u_unsat[0],
    ];
    let (m, g) = arm(1.0);
    let r = [tb[0] - g[0], tb[1] - g[1]];
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let v = [
        (m[1][1] * r[0] - m[0][1] * r[1]) / det,
        (m[0][0] * r[1] - m[1][0] * r[0]) / det,
    ];
    let (mh, gh) = arm(1.3);
    for i in 0..2 {
        let want = mh[i][0] * v[0] + mh[i][1] * v[1] + gh[i];
        let got = a.runs[0].traces[i].u_unsat[0];
        assert!(
            (got - want).abs() <= 1e-9 * want.abs(),
            "joint {i}: {got} vs {want}"
        );
        assert!((got - tb[i]).abs() > 1.0, "joint {i}: {got} vs {}", tb[i]);
    }
    assert!(a.runs[0].stop.stop.completed());
}
