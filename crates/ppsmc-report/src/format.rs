//! The display formatters of the binary: how numbers read in text tables, reports and
//! figure labels. Data formats (CSV cells of traces, JSON) are not made here: they
//! keep every digit (see `ppsmc_sim` and `serde_json`).
//!
//! - [`fmt3`]: table cells (3 decimals; scientific when tiny or huge).
//! - [`sig`] and [`short`]: figure labels (significant digits, trailing zeros trimmed).
//! - [`num`]: the values of `check` and `tune` (5 significant digits, `none`, `inf`).
//! - [`fixed_or`]: an optional value with a fixed number of decimals, or a placeholder.
//! - [`intervals`]: time intervals `[t0, t1] s`.

/// A table cell: `0` for zero, 3 decimals (`6.097`, `44.500`), or scientific with 3
/// decimals (`1.000e-4`, `2.500e6`) when |v| < 1e-3 or |v| >= 1e6.
///
/// ```
/// use ppsmc_report::format::fmt3;
/// assert_eq!(fmt3(6.097), "6.097");
/// assert_eq!(fmt3(0.0), "0");
/// assert_eq!(fmt3(1e-4), "1.000e-4");
/// ```
pub fn fmt3(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() < 1e-3 || v.abs() >= 1e6 {
        format!("{v:.3e}")
    } else {
        format!("{v:.3}")
    }
}

/// A value in `ppsmc check` and `tune` text: 5 significant digits with trailing zeros
/// trimmed for 1e-3 <= |v| < 1e5 (`1094.3`, `0.0018133`), else scientific with 3
/// decimals (`2.500e-5`); "none" for no value, "inf" for an infinite one.
pub fn num(v: Option<f64>) -> String {
    match v {
        None => "none".into(),
        Some(v) if v.is_infinite() => "inf".into(),
        Some(0.0) => "0".into(),
        Some(v) if v.abs() >= 1e-3 && v.abs() < 1e5 => {
            let digits = (4 - v.abs().log10().floor() as i32).clamp(0, 7) as usize;
            let t = format!("{v:.digits$}");
            if t.contains('.') {
                t.trim_end_matches('0').trim_end_matches('.').to_string()
            } else {
                t
            }
        }
        Some(v) => format!("{v:.3e}"),
    }
}

/// A label with about `digits` significant digits (clamped to 2..=17): scientific with
/// `digits - 1` significant digits, trailing zeros trimmed (`1.5e90`, `1.97e199`,
/// `1e-4`), when |v| >= 1e5 or 0 < |v| < 1e-3; otherwise a decimal, trailing zeros
/// trimmed (`1.5`, `-2.25`, `1235`). Zero, of either sign, is `0`; a non-finite value
/// is `n/a`. The one number formatter of the figures (tick labels, heat-map cells,
/// legend values).
///
/// ```
/// use ppsmc_report::format::sig;
/// assert_eq!(sig(1234.56, 4), "1235");
/// assert_eq!(sig(123456.0, 4), "1.23e5");
/// assert_eq!(sig(-0.0, 4), "0");
/// ```
pub fn sig(v: f64, digits: usize) -> String {
    if !v.is_finite() {
        return "n/a".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let digits = digits.clamp(2, 17);
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        let s = format!("{v:.prec$e}", prec = digits - 2);
        return match s.split_once('e') {
            Some((mantissa, exp)) => format!("{}e{exp}", trim_decimals(mantissa)),
            None => s,
        };
    }
    let decimals = (digits as i32 - 1 - a.log10().floor() as i32).clamp(0, 17) as usize;
    trim_decimals(&format!("{v:.decimals$}")).to_string()
}

/// The shortest readable form of a value: [`sig`] with 4 significant digits
/// (`0.30000000000000004` reads `0.3`, `6.097` stays, `1e-5` is `1e-5`).
pub fn short(v: f64) -> String {
    sig(v, 4)
}

/// `"1.2500"` -> `"1.25"`, `"3.000"` -> `"3"`; a string without a decimal point is kept.
pub fn trim_decimals(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

/// `v` with `decimals` decimals, or `none` when there is no value
/// (`fixed_or(Some(9.44), 1, "-")` is `9.4`, `fixed_or(None, 1, "-")` is `-`).
pub fn fixed_or(v: Option<f64>, decimals: usize, none: &str) -> String {
    v.map_or_else(|| none.to_string(), |v| format!("{v:.decimals$}"))
}

/// Time intervals as `[t0, t1] s`, 3 decimals, joined by `, ` (empty for none).
///
/// ```
/// use ppsmc_report::format::intervals;
/// assert_eq!(intervals(&[[0.2411, 2.188], [3.0, 4.0]]), "[0.241, 2.188] s, [3.000, 4.000] s");
/// assert_eq!(intervals(&[]), "");
/// ```
pub fn intervals(iv: &[[f64; 2]]) -> String {
    iv.iter()
        .map(|[a, b]| format!("[{a:.3}, {b:.3}] s"))
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_numbers() {
        assert_eq!(short(0.30000000000000004), "0.3");
        assert_eq!(short(6.097), "6.097");
        assert_eq!(short(1234.56), "1235");
        assert_eq!(short(1e-5), "1e-5");
        assert_eq!(short(0.0), "0");
    }

    #[test]
    fn labels_are_short_and_never_negative_zero() {
        let cases = [
            (0.0, "0"),
            (-0.0, "0"),
            (1.5, "1.5"),
            (-2.25, "-2.25"),
            (123456.0, "1.23e5"),
            (1.97e199, "1.97e199"),
            (-1.5e90, "-1.5e90"),
            (0.0001, "1e-4"),
            (1e-300, "1e-300"),
            (99999.0, "99999"),
            (0.001, "0.001"),
            (f64::NAN, "n/a"),
        ];
        for (v, want) in cases {
            assert_eq!(short(v), want, "short({v:e})");
        }
    }

    #[test]
    fn table_cells() {
        assert_eq!(fmt3(44.50020083714066), "44.500");
        assert_eq!(fmt3(-0.0), "0");
        assert_eq!(fmt3(2.5e6), "2.500e6");
        assert_eq!(fixed_or(Some(12.04), 1, "-"), "12.0");
        assert_eq!(fixed_or(None, 1, "-"), "-");
    }
}
