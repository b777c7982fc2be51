//! Plants given as expressions in a scenario file (parsed once with `exmex`, evaluated
//! per step without allocation).

use exmex::prelude::*;
use exmex::{FlatEx, FloatOpsFactory, MatchLiteral, literal_matcher_from_pattern};
use indexmap::IndexMap;
use ppsmc_sim::plant::{Order, Plant, State};

/// The most variables (state, t and parameters) one expression may use.
const MAX_VARS: usize = 16;

/// The longest expression accepted, in characters (a plant model, not a program:
/// an expression of 100,000 terms once took minutes to parse).
pub const MAX_EXPR_CHARS: usize = 4096;

// Number literals with an optional exponent (`1e-3`, `2.5E4`), which exmex's default
// matcher does not read.
literal_matcher_from_pattern!(
    NumberWithExponent,
    r"^(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][+-]?[0-9]+)?"
);

/// An expression as parsed here: float operators and [`NumberWithExponent`] literals.
pub(crate) type Ex = FlatEx<f64, FloatOpsFactory<f64>, NumberWithExponent>;

fn parse(text: &str) -> exmex::ExResult<Ex> {
    Ex::parse(text)
}

#[derive(Debug, Clone, Copy)]
enum Source {
    X0,
    X1,
    T,
    Param(f64),
}

/// One parsed expression with the source of each of its variables.
#[derive(Debug, Clone)]
struct Compiled {
    expr: Ex,
    sources: Vec<Source>,
}

/// The functions of the expression language named in error messages (a test checks
/// that each parses).
const FUNCTIONS: [&str; 23] = [
    "sin", "cos", "tan", "asin", "acos", "atan", "sinh", "cosh", "tanh", "exp", "ln", "log",
    "log2", "log10", "sqrt", "cbrt", "abs", "signum", "floor", "ceil", "round", "trunc", "fract",
];

/// The first name in `text` written as a call, `name(`, that the expression language
/// does not know as a function.
fn unknown_function(text: &str) -> Option<String> {
    let chars: Vec<char> = text.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        let c = chars.get(i).copied()?;
        if c.is_ascii_alphabetic() || c == '_' {
            let start = i;
            while chars
                .get(i)
                .is_some_and(|c| c.is_ascii_alphanumeric() || *c == '_')
            {
                i += 1;
            }
            let name: String = chars.get(start..i)?.iter().collect();
            let mut j = i;
            while chars.get(j).is_some_and(|c| c.is_whitespace()) {
                j += 1;
            }
            if chars.get(j) == Some(&'(') && parse(&format!("{name}(1)")).is_err() {
                return Some(name);
            }
        } else {
            i += 1;
        }
    }
    None
}

/// Checks that `name` can name a parameter of `[TABLE.params]`: an identifier, not one
/// of `reserved` (the state variables) and not an expression function.
pub(crate) fn check_param_name(
    table: &str,
    name: &str,
    reserved: &[&str],
) -> Result<(), (String, String)> {
    let identifier = name
        .chars()
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    // A function name (sin, exp, ...) does not parse as a lone variable.
    let variable = parse(name).is_ok_and(|e| e.var_names().len() == 1 && e.var_names()[0] == *name);
    if reserved.contains(&name) || !identifier || !variable {
        return Err((
            format!("{table}.params.{name}"),
            format!(
                "`{name}` cannot name a parameter: names are identifiers (letters, digits, _; not starting with a digit) other than {} and the expression functions (sin, exp, ...)",
                reserved.join(", ")
            ),
        ));
    }
    Ok(())
}

/// Parses the expression `text` of key `key`: at most [`MAX_EXPR_CHARS`] characters;
/// an unknown function is named with the list of known ones.
pub(crate) fn parse_checked(text: &str, key: &str) -> Result<Ex, (String, String)> {
    if text.chars().count() > MAX_EXPR_CHARS {
        return Err((
            key.to_string(),
            format!(
                "the expression has {} characters; at most {MAX_EXPR_CHARS} are accepted",
                text.chars().count()
            ),
        ));
    }
    parse(text).map_err(|e| {
        let message = match unknown_function(text) {
            Some(name) => format!(
                "unknown function `{name}` in `{text}` (functions: {})",
                FUNCTIONS.join(", ")
            ),
            None => format!("cannot parse expression `{text}`: {e}"),
        };
        (key.to_string(), message)
    })
}

impl Compiled {
    fn new(
        text: &str,
        key: &str,
        order: Order,
        params: &IndexMap<String, f64>,
    ) -> Result<Self, (String, String)> {
        let table = key.rsplit_once('.').map_or("plant", |(head, _)| head);
        for name in params.keys() {
            check_param_name(table, name, &["x", "e1", "e2", "t"])?;
        }
        let expr = parse_checked(text, key)?;
        let state_names: &[&str] = match (table, order) {
            ("reference", _) => &[],
            (_, Order::First) => &["x"],
            (_, Order::Second) => &["e1", "e2"],
        };
        let mut sources = Vec::new();
        for name in expr.var_names() {
            let state = !state_names.is_empty();
            let src = match (order, name.as_str()) {
                (Order::First, "x") | (Order::Second, "e1") if state => Source::X0,
                (Order::Second, "e2") if state => Source::X1,
                (_, "t") => Source::T,
                (_, "pi") if !params.contains_key("pi") => Source::Param(std::f64::consts::PI),
                _ => match params.get(name) {
                    Some(v) if v.is_finite() => Source::Param(*v),
                    Some(_) => {
                        return Err((
                            format!("{table}.params.{name}"),
                            format!("parameter {name} must be finite"),
                        ));
                    }
                    None => {
                        return Err((
                            key.to_string(),
                            format!(
                                "unknown variable `{name}` in `{text}`; use {}t, pi, or a name from [{table}.params]",
                                state_names
                                    .iter()
                                    .map(|n| format!("{n}, "))
                                    .collect::<String>()
                            ),
                        ));
                    }
                },
            };
            sources.push(src);
        }
        if sources.len() > MAX_VARS {
            return Err((
                key.to_string(),
                format!("at most {MAX_VARS} variables per expression"),
            ));
        }
        Ok(Self { expr, sources })
    }

    #[inline]
    fn eval(&self, t: f64, x: &State) -> f64 {
        let mut vals = [0.0; MAX_VARS];
        for (v, s) in vals.iter_mut().zip(&self.sources) {
            *v = match s {
                Source::X0 => x[0],
                Source::X1 => x[1],
                Source::T => t,
                Source::Param(p) => *p,
            };
        }
        let n = self.sources.len();
        // A failed evaluation becomes NaN, which the simulator reports as non-finite.
        self.expr
            .eval(vals.get(..n).unwrap_or(&[]))
            .unwrap_or(f64::NAN)
    }
}

/// A plant whose model f and input gain g are expressions.
#[derive(Debug, Clone)]
pub struct ExprPlant {
    order: Order,
    f: Compiled,
    g: Compiled,
}

impl ExprPlant {
    /// Parses f and g. Variables: `x` (first order) or `e1`, `e2` (second order), `t`,
    /// and the names in `params`.
    pub fn new(
        order: Order,
        f: &str,
        g: &str,
        params: &IndexMap<String, f64>,
    ) -> Result<Self, (String, String)> {
        Self::in_table("plant", order, f, g, params)
    }

    /// [`ExprPlant::new`] for the table `table` (`plant` or `model`), which names the
    /// keys in errors.
    pub fn in_table(
        table: &str,
        order: Order,
        f: &str,
        g: &str,
        params: &IndexMap<String, f64>,
    ) -> Result<Self, (String, String)> {
        Ok(Self {
            order,
            f: Compiled::new(f, &format!("{table}.f"), order, params)?,
            g: Compiled::new(g, &format!("{table}.g"), order, params)?,
        })
    }
}

/// A reference given as expressions in `t` for r, r' and r'' (`[reference]` with
/// `kind = "expr"`).
#[derive(Debug, Clone)]
pub struct ExprReference {
    r: [Compiled; 3],
}

impl ExprReference {
    /// Parses r, r' (`dr`) and r'' (`ddr`): expressions in `t`, `pi` and the names in
    /// `params`.
    pub fn new(
        r: &str,
        dr: &str,
        ddr: &str,
        params: &IndexMap<String, f64>,
    ) -> Result<Self, (String, String)> {
        let c = |text: &str, key: &str| Compiled::new(text, key, Order::Second, params);
        Ok(Self {
            r: [
                c(r, "reference.r")?,
                c(dr, "reference.dr")?,
                c(ddr, "reference.ddr")?,
            ],
        })
    }
}

impl ppsmc_sim::stages::Reference for ExprReference {
    #[inline]
    fn eval(&self, t: f64) -> [f64; 3] {
        let x = [0.0; 2];
        [
            self.r[0].eval(t, &x),
            self.r[1].eval(t, &x),
            self.r[2].eval(t, &x),
        ]
    }
}

impl Plant for ExprPlant {
    fn order(&self) -> Order {
        self.order
    }
    #[inline]
    fn model(&self, t: f64, x: &State) -> (f64, f64) {
        (self.f.eval(t, x), self.g.eval(t, x))
    }
}

#[cfg(test)]
mod tests {
    use super::{ExprPlant, FUNCTIONS, MAX_EXPR_CHARS, parse, unknown_function};
    use indexmap::IndexMap;
    use ppsmc_sim::plant::{Order, Plant};

    #[test]
    fn every_listed_function_parses_and_unknown_calls_are_named() {
        for f in FUNCTIONS {
            assert!(parse(&format!("{f}(1)")).is_ok(), "{f}");
            assert_eq!(unknown_function(&format!("2*{f}(e1)")), None, "{f}");
        }
        assert_eq!(unknown_function("foo(e1)").as_deref(), Some("foo"));
        assert_eq!(
            unknown_function("sin(e1) + bar (e2)").as_deref(),
            Some("bar")
        );
        assert_eq!(unknown_function("e1*(e2+1)"), None);
    }

    fn value(f: &str, params: &IndexMap<String, f64>) -> Result<f64, String> {
        let p = ExprPlant::new(Order::Second, f, "1", params).map_err(|(_, m)| m)?;
        Ok(p.model(0.5, &[2.0, -1.0]).0)
    }

    #[test]
    fn scientific_notation_and_pi_read_as_numbers() {
        let none = IndexMap::new();
        for (f, want) in [
            ("1e-3*e1", 2e-3),
            ("2.5E2 + e2", 249.0),
            ("e1*1e+1", 20.0),
            (".5e1", 5.0),
            ("3.0e-2*t", 0.015),
            ("pi*e1", 2.0 * std::f64::consts::PI),
            ("sin(pi/2)", 1.0),
        ] {
            let got = value(f, &none).unwrap();
            assert!(
                (got - want).abs() <= 1e-15 * want.abs().max(1.0),
                "{f}: {got}"
            );
        }
        // A parameter named pi takes precedence.
        let mut p = IndexMap::new();
        p.insert("pi".to_string(), 3.0);
        assert_eq!(value("pi*e1", &p).unwrap(), 6.0);
    }

    #[test]
    fn expressions_longer_than_the_cap_are_refused_with_their_length() {
        let long = vec!["e1"; MAX_EXPR_CHARS / 3 + 1].join("+");
        let err = value(&long, &IndexMap::new()).unwrap_err();
        assert!(err.contains(&format!("at most {MAX_EXPR_CHARS}")), "{err}");
        assert!(value(&vec!["e1"; 100].join("+"), &IndexMap::new()).is_ok());
    }
}
