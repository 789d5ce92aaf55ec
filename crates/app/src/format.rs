//! Numbers for people: significant figures, plain notation where it reads well.

/// `v` to `digits` significant figures: plain notation for magnitudes in [1e-3, 1e6),
/// scientific otherwise; non-finite values as Rust prints them.
pub fn sig(v: f64, digits: usize) -> String {
    let digits = digits.max(1);
    if !v.is_finite() {
        return v.to_string();
    }
    if v == 0.0 {
        return "0".into();
    }
    let mag = v.abs().log10().floor() as i32;
    if (-3..6).contains(&mag) {
        let decimals = (digits as i32 - 1 - mag).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.prec$e}", prec = digits - 1)
    }
}

/// `n` in superscript digits, with a superscript minus: `10` + `superscript(-3)` reads 10⁻³.
fn superscript(n: i32) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let plain = n.unsigned_abs().to_string();
    let digits = plain.bytes().map(|c| DIGITS[usize::from(c - b'0')]);
    (n < 0).then_some('⁻').into_iter().chain(digits).collect()
}

/// A log axis's tick: `10ⁿ` at a power of ten, `m·10ⁿ` between (m to one figure), for
/// figures ready for a paper (not `1e2`).
pub fn power_of_ten(v: f64) -> String {
    if !v.is_finite() || v <= 0.0 {
        return tick(v, 3);
    }
    let (n, m) = decade(v);
    if m == 1.0 || m == 10.0 {
        format!("10{}", superscript(n + i32::from(m == 10.0)))
    } else {
        format!("{}·10{}", sig(m, 2).trim_end_matches(".0"), superscript(n))
    }
}

/// Positive `v` as `m · 10ⁿ` with `m` in [1, 10], snapped to a whole number within 1e-6.
fn decade(v: f64) -> (i32, f64) {
    let n = v.log10().floor() as i32;
    let m = v / 10f64.powi(n);
    (n, if (m.round() - m).abs() < 1e-6 * m { m.round() } else { m })
}

/// Whether positive `v` is 1, 2 or 5 times a power of ten: the log-axis ticks worth a label.
pub fn one_two_five(v: f64) -> bool {
    v.is_finite() && v > 0.0 && [1.0, 2.0, 5.0, 10.0].contains(&decade(v).1)
}

/// A linear axis's tick (a colour bar's): [`sig`], with a true minus sign (U+2212) and
/// scientific notation as `1.2·10⁻³`.
pub fn tick(v: f64, digits: usize) -> String {
    let s = sig(v, digits);
    let s = match s.split_once('e') {
        Some((m, e)) => format!("{m}·10{}", superscript(e.parse().unwrap_or(0))),
        None => s,
    };
    s.replacen('-', "−", 1)
}

#[cfg(test)]
mod tests {
    use super::{power_of_ten, sig, tick};

    #[test]
    fn ticks_for_papers() {
        assert_eq!(power_of_ten(100.0), "10²");
        assert_eq!(power_of_ten(1e5), "10⁵");
        assert_eq!(power_of_ten(1e-3), "10⁻³");
        assert_eq!(power_of_ten(2000.0), "2·10³");
        assert_eq!(power_of_ten(1.0), "10⁰");
        assert_eq!(power_of_ten(99.99999999), "10²");
        assert_eq!(tick(-0.5, 2), "−0.50");
        assert_eq!(tick(0.000123456, 3), "1.23·10⁻⁴");
        assert_eq!(tick(-1.5e7, 2), "−1.5·10⁷");
        assert_eq!(tick(12.5, 3), "12.5");
    }

    #[test]
    fn significant_figures() {
        assert_eq!(sig(8.501306800246681, 6), "8.50131");
        assert_eq!(sig(10055609.765610209, 6), "1.00556e7");
        assert_eq!(sig(0.000123456, 3), "1.23e-4");
        assert_eq!(sig(123456.7, 3), "123457");
        assert_eq!(sig(-0.5, 2), "-0.50");
        assert_eq!(sig(0.0, 4), "0");
    }
}
