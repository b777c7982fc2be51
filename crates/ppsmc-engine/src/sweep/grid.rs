//! The grid: axis values (lists, `linspace`, `logspace`), grid point indices, and the
//! edit of the base scenario at one grid point.

use super::file::Axis;
use crate::scenario::{self, Scenario, ScenarioError, ScenarioFile};
use serde::Deserialize as _;

/// Where errors point: the sweep file's text and name.
pub(crate) struct Ctx<'a> {
    pub(crate) text: &'a str,
    pub(crate) source: &'a str,
}

impl Ctx<'_> {
    pub(crate) fn err(&self, parts: &[&str], message: impl Into<String>) -> ScenarioError {
        ScenarioError {
            source_name: self.source.into(),
            key: Some(
                parts
                    .iter()
                    .map(|p| {
                        if p.contains('.') || p.contains(' ') {
                            format!("\"{p}\"")
                        } else {
                            (*p).to_string()
                        }
                    })
                    .collect::<Vec<_>>()
                    .join("."),
            ),
            line: scenario::line_of_parts(self.text, parts),
            message: message.into(),
        }
    }
}

pub(crate) fn axis_values(
    ctx: &Ctx<'_>,
    key: &str,
    v: &toml::Value,
) -> Result<Vec<f64>, ScenarioError> {
    let num = |v: &toml::Value| match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    };
    let bad = |m: &str| ctx.err(&["grid", key], m.to_string());
    let values = match v {
        toml::Value::Array(a) => a
            .iter()
            .map(|x| num(x).ok_or_else(|| bad("grid values must be numbers")))
            .collect::<Result<Vec<_>, _>>()?,
        toml::Value::Table(t) if t.len() == 1 => {
            let (kind, spec) = t.iter().next().ok_or_else(|| bad("empty table"))?;
            let arr = spec.as_array().filter(|a| a.len() == 3);
            let Some(arr) = arr else {
                return Err(bad(&format!("{kind} takes [lo, hi, n]")));
            };
            let lo = arr.first().and_then(num);
            let hi = arr.get(1).and_then(num);
            let n = arr.get(2).and_then(toml::Value::as_integer);
            let (Some(lo), Some(hi), Some(n)) = (lo, hi, n) else {
                return Err(bad(&format!(
                    "{kind} takes [lo, hi, n] with numbers lo, hi and an integer n"
                )));
            };
            if !(1..=1_000_000).contains(&n) {
                return Err(bad("n must be between 1 and 1000000"));
            }
            let n = n as usize;
            let overflow = match kind.as_str() {
                "linspace" => !(hi - lo).is_finite(),
                _ => !(hi / lo).is_finite(),
            };
            if overflow && n > 2 && lo.is_finite() && hi.is_finite() {
                return Err(bad(&format!(
                    "{kind} [{lo:e}, {hi:e}, {n}]: the points between the ends overflow (hi - lo \
                     or hi / lo is not finite); use a narrower range"
                )));
            }
            let frac = |i: usize| {
                if n == 1 {
                    0.0
                } else {
                    i as f64 / (n - 1) as f64
                }
            };
            match kind.as_str() {
                "linspace" => (0..n)
                    .map(|i| {
                        if i + 1 == n && n > 1 {
                            hi
                        } else {
                            lo + (hi - lo) * frac(i)
                        }
                    })
                    .collect(),
                "logspace" => {
                    if !(lo > 0.0 && hi > 0.0) {
                        return Err(bad("logspace needs lo > 0 and hi > 0"));
                    }
                    let ratio = hi / lo;
                    (0..n)
                        .map(|i| {
                            if i == 0 {
                                lo
                            } else if i + 1 == n {
                                hi
                            } else {
                                snap_power_of_ten(lo * libm::pow(ratio, frac(i)))
                            }
                        })
                        .collect()
                }
                other => {
                    return Err(bad(&format!(
                        "unknown axis kind `{other}`; use a list, {{ linspace = [lo, hi, n] }} or {{ logspace = [lo, hi, n] }}"
                    )));
                }
            }
        }
        _ => {
            return Err(bad(
                "an axis is a list of numbers, { linspace = [lo, hi, n] } or { logspace = [lo, hi, n] }",
            ));
        }
    };
    if values.is_empty() {
        return Err(bad("an axis needs at least one value"));
    }
    if let Some(v) = values.iter().find(|v| !v.is_finite()) {
        return Err(bad(&format!("grid values must be finite, got {v}")));
    }
    Ok(values)
}

/// `v`, or the power of ten within 4 ulps of it (rounding noise of a logspace point).
pub(super) fn snap_power_of_ten(v: f64) -> f64 {
    if !(v.is_finite() && v > 0.0) {
        return v;
    }
    let k = libm::log10(v).round();
    // The double nearest 10^k, from its decimal text (powi would round twice).
    let Ok(p) = format!("1e{k}").parse::<f64>() else {
        return v;
    };
    if !(p.is_finite() && p > 0.0) {
        return v;
    }
    let ulp = f64::from_bits(p.to_bits() + 1) - p;
    if (v - p).abs() <= 4.0 * ulp { p } else { v }
}

/// Writes `v` at `path` (parts split at `.`, numbers index arrays) in a parsed scenario;
/// `Ok(true)` when the last key was not in the base and was added.
pub(crate) fn set_path(root: &mut toml::Table, key: &str, v: f64) -> Result<bool, String> {
    let parts: Vec<&str> = key.split('.').collect();
    let Some((last, init)) = parts.split_last() else {
        return Err("empty key path".into());
    };
    let mut cur: &mut toml::Value = root
        .get_mut(init.first().copied().unwrap_or(last))
        .ok_or_else(|| {
            format!(
                "the base scenario has no key `{}`",
                parts.first().unwrap_or(&"")
            )
        })?;
    if init.is_empty() {
        return set_leaf_value(cur, key, v).map(|()| false);
    }
    for (i, p) in init.iter().enumerate().skip(1) {
        let here = parts.get(..=i).unwrap_or(&[]).join(".");
        cur = match cur {
            toml::Value::Table(t) => t
                .get_mut(*p)
                .ok_or_else(|| format!("the base scenario has no key `{here}`"))?,
            toml::Value::Array(a) => p
                .parse::<usize>()
                .ok()
                .and_then(|i| a.get_mut(i))
                .ok_or_else(|| format!("`{here}`: no such array element"))?,
            _ => return Err(format!("`{here}`: not a table or array")),
        };
    }
    match cur {
        toml::Value::Table(t) => match t.get_mut(*last) {
            Some(leaf) => set_leaf_value(leaf, key, v).map(|()| false),
            None => {
                t.insert((*last).to_string(), toml::Value::Float(v));
                Ok(true)
            }
        },
        toml::Value::Array(a) => {
            let leaf = last
                .parse::<usize>()
                .ok()
                .and_then(|i| a.get_mut(i))
                .ok_or_else(|| format!("`{key}`: no such array element"))?;
            set_leaf_value(leaf, key, v).map(|()| false)
        }
        _ => Err(format!("`{}`: not a table or array", init.join("."))),
    }
}

fn set_leaf_value(leaf: &mut toml::Value, key: &str, v: f64) -> Result<(), String> {
    match leaf {
        toml::Value::Float(f) => {
            *f = v;
            Ok(())
        }
        toml::Value::Integer(i) => {
            if v.fract() == 0.0 && v.abs() < 9.0e15 {
                *i = v as i64;
            } else {
                *leaf = toml::Value::Float(v);
            }
            Ok(())
        }
        other => Err(format!(
            "`{key}` is not a number in the base scenario (it is a {})",
            other.type_str()
        )),
    }
}

pub(super) fn describe_point(axes: &[Axis], idx: &[usize]) -> String {
    axes.iter()
        .zip(idx)
        .map(|(a, &i)| {
            format!(
                "{} = {}",
                a.key,
                a.values.get(i).copied().unwrap_or(f64::NAN)
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Per-axis indices of grid point `g` (last axis fastest).
pub(crate) fn grid_indices(axes: &[Axis], mut g: u64) -> Vec<usize> {
    let mut idx = vec![0usize; axes.len()];
    for (a, slot) in axes.iter().zip(idx.iter_mut()).rev() {
        let n = a.values.len() as u64;
        *slot = (g % n) as usize;
        g /= n;
    }
    idx
}

/// A grid point's edited scenario that does not parse. The base parses alone, so the
/// grid's edit broke it: the error names the sweep file and the grid key (an added key
/// first: a key the base does not have and a scenario cannot have is a typo).
pub(super) fn grid_parse_error(
    ctx: &Ctx<'_>,
    axes: &[Axis],
    added: &[&Axis],
    base_source: &str,
    g: u64,
    point: &str,
    e: ScenarioError,
) -> ScenarioError {
    let ekey = e.key.clone().unwrap_or_default();
    let related = |a: &&Axis| {
        !ekey.is_empty()
            && (a.key == ekey
                || a.key.starts_with(&format!("{ekey}."))
                || ekey.starts_with(&format!("{}.", a.key)))
    };
    if let Some(a) = added.iter().find(|a| related(a)).or_else(|| added.first()) {
        return ctx.err(
            &["grid", &a.key],
            format!(
                "the base scenario {base_source} has no key `{}`, and a scenario cannot \
                 have it: {}",
                a.key, e.message
            ),
        );
    }
    match axes.iter().find(|a| related(a)) {
        Some(a) => ctx.err(
            &["grid", &a.key],
            format!(
                "at grid point {g} ({point}), the value does not fit the base scenario \
                 {base_source}: {}",
                e.message
            ),
        ),
        None => ctx.err(
            &["grid"],
            format!(
                "at grid point {g} ({point}), the edited base scenario {base_source} does \
                 not parse: {}{}",
                e.key.map(|k| format!("key `{k}`: ")).unwrap_or_default(),
                e.message
            ),
        ),
    }
}

/// The error of an edited tree that does not deserialise, with its key path: a tree
/// carries no positions, so the tree is written out and parsed again to locate the key
/// (on this error path only).
fn locate_edit_error(tree: &toml::Table, label: &str, e: &toml::de::Error) -> ScenarioError {
    let typed = || ScenarioError {
        source_name: label.to_string(),
        key: None,
        line: None,
        message: e.message().trim().to_string(),
    };
    match toml::to_string(tree) {
        Ok(text) => ScenarioFile::parse(&text, label)
            .err()
            .unwrap_or_else(typed),
        Err(_) => typed(),
    }
}

/// The validated scenario of grid point `g` (per-axis indices `idx`): the axes' values
/// written into the base's parsed tree, then validated as a scenario file.
pub(super) fn point_scenario(
    ctx: &Ctx<'_>,
    base_tree: &toml::Table,
    base_source: &str,
    axes: &[Axis],
    g: u64,
    idx: &[usize],
) -> Result<Scenario, ScenarioError> {
    let (tree, _) = edited_tree(ctx, base_tree, axes, idx)?;
    let point = describe_point(axes, idx);
    let label = format!("{base_source} at grid point {g} ({point})");
    // The edited tree is deserialised directly; the lines of the edited scenario are not
    // the user's, so none are given to the validation.
    let sf = match ScenarioFile::deserialize(toml::Value::Table(tree)) {
        Ok(sf) => sf,
        Err(e) => {
            let (tree, added) = edited_tree(ctx, base_tree, axes, idx)?;
            let e = locate_edit_error(&tree, &label, &e);
            return Err(grid_parse_error(
                ctx,
                axes,
                &added,
                base_source,
                g,
                &point,
                e,
            ));
        }
    };
    Scenario::from_file(sf, None, &label)
}

/// The base tree with the values of the grid point written in, and the axes whose last
/// key the base does not have (added by the edit).
fn edited_tree<'a>(
    ctx: &Ctx<'_>,
    base_tree: &toml::Table,
    axes: &'a [Axis],
    idx: &[usize],
) -> Result<(toml::Table, Vec<&'a Axis>), ScenarioError> {
    let mut tree = base_tree.clone();
    let mut added = Vec::new();
    for (a, &i) in axes.iter().zip(idx) {
        let v = a.values.get(i).copied().unwrap_or(f64::NAN);
        if set_path(&mut tree, &a.key, v).map_err(|m| ctx.err(&["grid", &a.key], m))? {
            added.push(a);
        }
    }
    Ok((tree, added))
}

#[cfg(test)]
mod tests {
    use super::super::runs_csv::num;
    use super::*;
    #[test]
    fn grid_indices_last_axis_fastest() {
        let axes = vec![
            Axis {
                key: "a".into(),
                values: vec![1.0, 2.0],
            },
            Axis {
                key: "b".into(),
                values: vec![1.0, 2.0, 3.0],
            },
        ];
        assert_eq!(grid_indices(&axes, 0), vec![0, 0]);
        assert_eq!(grid_indices(&axes, 1), vec![0, 1]);
        assert_eq!(grid_indices(&axes, 3), vec![1, 0]);
        assert_eq!(grid_indices(&axes, 5), vec![1, 2]);
    }

    fn axis(spec: &str) -> Vec<f64> {
        let v: toml::Value = toml::from_str::<toml::Table>(&format!("a = {spec}"))
            .ok()
            .and_then(|t| t.get("a").cloned())
            .unwrap_or(toml::Value::Boolean(false));
        let ctx = Ctx {
            text: "",
            source: "t",
        };
        axis_values(&ctx, "k", &v).unwrap_or_default()
    }

    #[test]
    fn logspace_points_are_exact_at_the_ends_and_at_powers_of_ten() {
        let v = axis("{ logspace = [0.1, 10, 5] }");
        assert_eq!(v.len(), 5);
        assert_eq!(v[0], 0.1);
        assert_eq!(v[2], 1.0, "not 1.0000000000000004");
        assert_eq!(v[4], 10.0);
        assert_eq!(num(v[2]), "1.0");
        assert!((v[1] - 10f64.powf(-0.5)).abs() < 1e-15);
        assert!((v[3] - 10f64.powf(0.5)).abs() < 1e-15);
        assert_eq!(
            axis("{ logspace = [1, 1000, 4] }"),
            vec![1.0, 10.0, 100.0, 1000.0]
        );
        assert_eq!(
            axis("{ logspace = [0.001, 1000, 7] }"),
            vec![0.001, 0.01, 0.1, 1.0, 10.0, 100.0, 1000.0]
        );
        // Values that are not near a power of ten are left alone.
        let w = axis("{ logspace = [2, 8, 3] }");
        assert!((w[1] - 4.0).abs() < 1e-14);
        assert_eq!(snap_power_of_ten(1.0000000000000004), 1.0);
        assert_eq!(snap_power_of_ten(1.000000000000002), 1.000000000000002);
        assert_eq!(snap_power_of_ten(0.30000000000000004), 0.30000000000000004);
    }

    #[test]
    fn set_path_edits_numbers_and_arrays() {
        let mut t: toml::Table = toml::from_str(
            "initial = [[2.0, -0.3]]\n[ppf]\nrho0 = 2\n[sim]\nintegrator = 'euler'\n",
        )
        .unwrap_or_default();
        assert!(set_path(&mut t, "ppf.rho0", 3.0).is_ok());
        assert!(set_path(&mut t, "initial.0.1", 0.5).is_ok());
        assert!(set_path(&mut t, "sim.integrator", 1.0).is_err());
        assert!(set_path(&mut t, "nope.x", 1.0).is_err());
        assert_eq!(set_path(&mut t, "ppf.lambdaa", 1.0), Ok(true), "added");
        assert_eq!(set_path(&mut t, "ppf.rho0", 2.0), Ok(false));
        assert_eq!(t["ppf"]["rho0"].as_integer(), Some(2));
        assert_eq!(t["initial"][0][1].as_float(), Some(0.5));
    }

    fn builtin_tree(name: &str) -> toml::Table {
        let text = scenario::BUILTIN
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, t)| *t)
            .unwrap_or_default();
        toml::from_str(text).unwrap_or_default()
    }

    #[test]
    fn an_edited_tree_deserialises_as_its_text_parses() {
        for (name, _) in scenario::BUILTIN {
            let mut t = builtin_tree(name);
            assert!(set_path(&mut t, "ppf.lambda", 1.7).is_ok());
            assert!(set_path(&mut t, "initial.0.0", 0.5).is_ok());
            let typed = ScenarioFile::deserialize(toml::Value::Table(t.clone())).ok();
            let text = toml::to_string(&t).unwrap_or_default();
            let parsed = ScenarioFile::parse(&text, name).ok();
            assert!(typed.is_some(), "{name}");
            assert_eq!(typed, parsed, "{name}");
        }
    }

    #[test]
    fn a_grid_value_of_the_wrong_type_names_its_key() {
        let mut base = builtin_tree("paper-second-order");
        let dist: toml::Table =
            toml::from_str("kind = 'random'\nbound = 0.25\nseed = 3\n").unwrap_or_default();
        base.insert("disturbance".into(), toml::Value::Table(dist));
        let text = "[grid]\n\"disturbance.seed\" = [1.5]\n";
        let ctx = Ctx {
            text,
            source: "s.toml",
        };
        let axes = vec![Axis {
            key: "disturbance.seed".into(),
            values: vec![1.5],
        }];
        let e = point_scenario(&ctx, &base, "b.toml", &axes, 0, &[0])
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(
            e.starts_with("s.toml:2: key `grid.\"disturbance.seed\"`: at grid point 0"),
            "{e}"
        );
        assert!(e.contains("does not fit the base scenario b.toml"), "{e}");
        assert!(e.contains("expected u64"), "{e}");
    }
}
