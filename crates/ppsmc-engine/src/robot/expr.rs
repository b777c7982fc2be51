//! Expression robots (`[robot] kind = "expression"`): M(q), C(q, q') and G(q) written
//! as expression matrices in q1..qN, qd1..qdN and the names of `[robot.params]`,
//! parsed once (exmex, as the scalar expression plants of [`crate::scenario::expr`])
//! and evaluated per derivative without allocation.
//!
//! The rigid body implements [`RigidBody`] here, in the engine, not in `ppsmc-sim`:
//! the expressions are std-only (exmex), and the simulator stays free of the parser;
//! the closed loop (`ppsmc_sim::robot::simulate_robot_into`) is generic over the body,
//! so an expression robot runs through the same code as the built-in ones.

use crate::scenario::did_you_mean;
use crate::scenario::expr::{Ex, check_param_name, parse_checked};
use exmex::prelude::*;
use indexmap::IndexMap;
use ppsmc_core::multi::cholesky;
use ppsmc_sim::robot::RigidBody;
use serde::{Deserialize, Serialize};

type KeyErr = (String, String);

/// The most joints an expression robot may have (each N is its own compiled loop).
pub const MAX_JOINTS: usize = 3;

/// The most variables (joint positions and rates, parameters) one expression may use.
const MAX_VARS: usize = 24;

/// `[robot]` (or `[model]`) with `kind = "expression"`, as written.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ExprRobotSpec {
    /// The number of joints N (1 to [`MAX_JOINTS`]).
    pub joints: usize,
    /// Named constants usable in every expression.
    #[serde(default, skip_serializing_if = "IndexMap::is_empty")]
    pub params: IndexMap<String, f64>,
    /// M(q): N rows of N expressions in q1..qN (symmetric positive definite).
    #[serde(rename = "M")]
    pub m: Vec<Vec<String>>,
    /// C(q, q'): N rows of N expressions in q1..qN, qd1..qdN (default zero); the
    /// Coriolis torque is C(q, q') q'.
    #[serde(rename = "C", default, skip_serializing_if = "Option::is_none")]
    pub c: Option<Vec<Vec<String>>>,
    /// G(q): N expressions in q1..qN (default zero).
    #[serde(rename = "G", default, skip_serializing_if = "Option::is_none")]
    pub g: Option<Vec<String>>,
}

/// Where a variable's value comes from.
#[derive(Debug, Clone, Copy)]
enum Src {
    Q(usize),
    Qd(usize),
    Param(f64),
}

/// One parsed entry with the source of each variable.
#[derive(Debug, Clone)]
struct Entry {
    /// Boxed: a parsed expression keeps its nodes inline and is kilobytes large.
    expr: Box<Ex>,
    sources: Vec<Src>,
}

impl Entry {
    /// Parses `text` (key `key`); `rates`: whether qd1..qdN may appear.
    fn new(
        text: &str,
        key: &str,
        table: &str,
        n: usize,
        rates: bool,
        params: &IndexMap<String, f64>,
    ) -> Result<Self, KeyErr> {
        let expr = parse_checked(text, key)?;
        let q_names: Vec<String> = (1..=n).map(|i| format!("q{i}")).collect();
        let qd_names: Vec<String> = (1..=n).map(|i| format!("qd{i}")).collect();
        let mut sources = Vec::new();
        for name in expr.var_names() {
            let q = q_names.iter().position(|v| v == name);
            let qd = qd_names.iter().position(|v| v == name);
            let src = match (q, qd, params.get(name)) {
                (_, _, Some(v)) if v.is_finite() => Src::Param(*v),
                (_, _, Some(_)) => {
                    return Err((
                        format!("{table}.params.{name}"),
                        format!("parameter {name} must be finite"),
                    ));
                }
                (Some(i), _, None) => Src::Q(i),
                (_, Some(i), None) if rates => Src::Qd(i),
                _ if name == "pi" => Src::Param(std::f64::consts::PI),
                _ => {
                    return Err(unknown(
                        name, text, key, table, rates, &q_names, &qd_names, params,
                    ));
                }
            };
            sources.push(src);
        }
        if sources.len() > MAX_VARS {
            return Err((
                key.to_string(),
                format!("at most {MAX_VARS} variables per expression"),
            ));
        }
        Ok(Self {
            expr: Box::new(expr),
            sources,
        })
    }

    #[inline]
    fn eval<const N: usize>(&self, q: &[f64; N], qd: &[f64; N]) -> f64 {
        let mut vals = [0.0; MAX_VARS];
        for (v, s) in vals.iter_mut().zip(&self.sources) {
            *v = match s {
                Src::Q(i) => q.get(*i).copied().unwrap_or(0.0),
                Src::Qd(i) => qd.get(*i).copied().unwrap_or(0.0),
                Src::Param(p) => *p,
            };
        }
        // A failed evaluation becomes NaN, which the simulator reports as non-finite.
        self.expr
            .eval(vals.get(..self.sources.len()).unwrap_or(&[]))
            .unwrap_or(f64::NAN)
    }
}

/// The error for an unknown variable: the names allowed in this matrix, and the
/// closest one.
#[allow(clippy::too_many_arguments)]
fn unknown(
    name: &str,
    text: &str,
    key: &str,
    table: &str,
    rates: bool,
    q_names: &[String],
    qd_names: &[String],
    params: &IndexMap<String, f64>,
) -> KeyErr {
    let mut allowed: Vec<&str> = q_names.iter().map(String::as_str).collect();
    if rates {
        allowed.extend(qd_names.iter().map(String::as_str));
    }
    let hint = did_you_mean(
        name,
        allowed
            .iter()
            .copied()
            .chain(params.keys().map(String::as_str)),
    )
    .map(|c| format!("did you mean `{c}`? "))
    .unwrap_or_default();
    let rate_note = if !rates && qd_names.iter().any(|v| v == name) {
        " (M and G depend on q only; joint rates belong in C)"
    } else {
        ""
    };
    (
        key.to_string(),
        format!(
            "unknown variable `{name}` in `{text}`{rate_note}; {hint}use {}, pi, or a name from [{table}.params]",
            allowed.join(", ")
        ),
    )
}

/// A validated expression robot with N joints. The parsed entries are shared (a
/// parsed expression keeps its nodes inline and is large; the controllers' copies of
/// the model and the stack frames stay small).
#[derive(Debug, Clone)]
pub struct ExprBody<const N: usize> {
    parts: std::sync::Arc<Parts<N>>,
}

#[derive(Debug)]
struct Parts<const N: usize> {
    m: [[Entry; N]; N],
    c: Option<[[Entry; N]; N]>,
    g: Option<[Entry; N]>,
}

/// The N x N matrix of key `key` (`robot.M`), each entry parsed.
fn matrix<const N: usize>(
    rows: &[Vec<String>],
    key: &str,
    table: &str,
    rates: bool,
    params: &IndexMap<String, f64>,
) -> Result<[[Entry; N]; N], KeyErr> {
    let shape = || {
        let got: Vec<String> = rows.iter().map(|r| r.len().to_string()).collect();
        (
            key.to_string(),
            format!(
                "must be {N} rows of {N} expressions (joints = {N}), got {} rows of [{}]",
                rows.len(),
                got.join(", ")
            ),
        )
    };
    if rows.len() != N || rows.iter().any(|r| r.len() != N) {
        return Err(shape());
    }
    let mut out = Vec::with_capacity(N);
    for (i, row) in rows.iter().enumerate() {
        let mut r = Vec::with_capacity(N);
        for (j, text) in row.iter().enumerate() {
            r.push(Entry::new(
                text,
                &format!("{key}.{i}.{j}"),
                table,
                N,
                rates,
                params,
            )?);
        }
        out.push(r.try_into().map_err(|_| shape())?);
    }
    out.try_into().map_err(|_| shape())
}

impl<const N: usize> ExprBody<N> {
    /// Parses M, C and G of `spec` (table `table`: `robot` or `model`), checking shapes,
    /// parameter names and variables.
    pub fn new(spec: &ExprRobotSpec, table: &str) -> Result<Self, KeyErr> {
        let mut reserved: Vec<String> = (1..=N).map(|i| format!("q{i}")).collect();
        reserved.extend((1..=N).map(|i| format!("qd{i}")));
        let reserved: Vec<&str> = reserved.iter().map(String::as_str).collect();
        for name in spec.params.keys() {
            check_param_name(table, name, &reserved)?;
        }
        let p = &spec.params;
        let m = matrix::<N>(&spec.m, &format!("{table}.M"), table, false, p)?;
        let c = match &spec.c {
            Some(rows) => Some(matrix::<N>(rows, &format!("{table}.C"), table, true, p)?),
            None => None,
        };
        let g = match &spec.g {
            None => None,
            Some(v) if v.len() != N => {
                return Err((
                    format!("{table}.G"),
                    format!("must be {N} expressions (joints = {N}), got {}", v.len()),
                ));
            }
            Some(v) => {
                let mut out = Vec::with_capacity(N);
                for (i, text) in v.iter().enumerate() {
                    let key = format!("{table}.G.{i}");
                    out.push(Entry::new(text, &key, table, N, false, p)?);
                }
                Some(
                    out.try_into()
                        .map_err(|_| (format!("{table}.G"), String::new()))?,
                )
            }
        };
        Ok(Self {
            parts: std::sync::Arc::new(Parts { m, c, g }),
        })
    }

    /// Checks M(q0) symmetric (to 1e-12 relative) and positive definite, and C, G
    /// finite, at the state (q0, qd0) of `initial.K`; the error is keyed at `table.M`
    /// (or `.C`, `.G`).
    pub fn check_at(
        &self,
        q: &[f64; N],
        qd: &[f64; N],
        k: usize,
        table: &str,
    ) -> Result<(), KeyErr> {
        let at = || format!("at initial.{k} (q = {q:?})");
        let m = self.mass(q);
        for (i, row) in m.iter().enumerate() {
            for (j, a) in row.iter().copied().enumerate() {
                let b = m.get(j).and_then(|r| r.get(i)).copied().unwrap_or(f64::NAN);
                if !a.is_finite() {
                    return Err((
                        format!("{table}.M.{i}.{j}"),
                        format!("M{}{} = {a} is not finite {}", i + 1, j + 1, at()),
                    ));
                }
                if (a - b).abs() > 1e-12 * a.abs().max(b.abs()).max(1e-300) {
                    return Err((
                        format!("{table}.M.{i}.{j}"),
                        format!(
                            "M must be symmetric: M{}{} = {a} but M{}{} = {b} {}",
                            i + 1,
                            j + 1,
                            j + 1,
                            i + 1,
                            at()
                        ),
                    ));
                }
            }
        }
        if cholesky(&m).is_none() {
            return Err((
                format!("{table}.M"),
                format!("M must be positive definite, but M = {m:?} is not {}", at()),
            ));
        }
        for (name, v) in [("C", self.coriolis(q, qd)), ("G", self.gravity(q))] {
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err((
                    format!("{table}.{name}"),
                    format!("({name} q')_{} is not finite {}", i + 1, at()),
                ));
            }
        }
        Ok(())
    }
}

impl<const N: usize> RigidBody<f64, N> for ExprBody<N> {
    #[inline]
    fn mass(&self, q: &[f64; N]) -> [[f64; N]; N] {
        let z = [0.0; N];
        self.parts
            .m
            .each_ref()
            .map(|r| r.each_ref().map(|e| e.eval(q, &z)))
    }
    #[inline]
    fn coriolis(&self, q: &[f64; N], qd: &[f64; N]) -> [f64; N] {
        let Some(c) = &self.parts.c else {
            return [0.0; N];
        };
        c.each_ref().map(|row| {
            row.iter()
                .zip(qd)
                .fold(0.0, |acc, (e, v)| acc + e.eval(q, qd) * v)
        })
    }
    #[inline]
    fn gravity(&self, q: &[f64; N]) -> [f64; N] {
        let z = [0.0; N];
        match &self.parts.g {
            Some(g) => g.each_ref().map(|e| e.eval(q, &z)),
            None => [0.0; N],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(m: &[&[&str]], c: Option<&[&[&str]]>, g: Option<&[&str]>) -> ExprRobotSpec {
        let rows = |r: &[&[&str]]| -> Vec<Vec<String>> {
            r.iter()
                .map(|x| x.iter().map(|s| s.to_string()).collect())
                .collect()
        };
        let mut params = IndexMap::new();
        params.insert("a".to_string(), 2.0);
        ExprRobotSpec {
            joints: m.len(),
            params,
            m: rows(m),
            c: c.map(rows),
            g: g.map(|v| v.iter().map(|s| s.to_string()).collect()),
        }
    }

    #[test]
    fn entries_evaluate_with_joints_rates_params_and_pi() {
        let s = spec(
            &[&["a + cos(q2)", "0.5"], &["0.5", "1"]],
            Some(&[&["qd2", "0"], &["-q1*qd1", "pi"]]),
            Some(&["a*sin(q1)", "q2^2"]),
        );
        let b = ExprBody::<2>::new(&s, "robot").unwrap();
        let (q, qd) = ([0.3, -0.7], [1.5, 2.0]);
        let m = b.mass(&q);
        assert!((m[0][0] - (2.0 + (-0.7f64).cos())).abs() < 1e-15);
        assert_eq!(m[0][1], 0.5);
        let c = b.coriolis(&q, &qd);
        assert!((c[0] - 2.0 * 1.5).abs() < 1e-15, "{c:?}");
        let want = -0.3 * 1.5 * 1.5 + std::f64::consts::PI * 2.0;
        assert!((c[1] - want).abs() < 1e-14, "{c:?}");
        let g = b.gravity(&q);
        assert!((g[0] - 2.0 * 0.3f64.sin()).abs() < 1e-15 && (g[1] - 0.49).abs() < 1e-15);
        b.check_at(&q, &qd, 0, "robot").unwrap();
    }

    #[test]
    fn bad_entries_are_named_with_their_key() {
        let e = ExprBody::<2>::new(&spec(&[&["1", "0"], &["0", "qd1"]], None, None), "robot")
            .unwrap_err();
        assert_eq!(e.0, "robot.M.1.1");
        assert!(
            e.1.contains("unknown variable `qd1`") && e.1.contains("joint rates belong in C"),
            "{}",
            e.1
        );
        let e = ExprBody::<2>::new(&spec(&[&["1", "0"], &["0", "aa"]], None, None), "model")
            .unwrap_err();
        assert!(e.1.contains("did you mean `a`?"), "{}", e.1);
        let e = ExprBody::<2>::new(
            &spec(&[&["1", "0"], &["0", "1"]], None, Some(&["0"])),
            "robot",
        )
        .unwrap_err();
        assert_eq!(e.0, "robot.G");
        assert!(
            e.1.contains("must be 2 expressions (joints = 2), got 1"),
            "{}",
            e.1
        );
        let b = ExprBody::<2>::new(&spec(&[&["1", "0.2"], &["0.3", "1"]], None, None), "robot")
            .unwrap();
        let e = b.check_at(&[0.0; 2], &[0.0; 2], 1, "robot").unwrap_err();
        assert_eq!(e.0, "robot.M.0.1");
        assert!(
            e.1.contains("symmetric") && e.1.contains("initial.1"),
            "{}",
            e.1
        );
        let b =
            ExprBody::<2>::new(&spec(&[&["1", "2"], &["2", "1"]], None, None), "robot").unwrap();
        let e = b.check_at(&[0.0; 2], &[0.0; 2], 0, "robot").unwrap_err();
        assert!(e.1.contains("positive definite"), "{}", e.1);
    }
}
