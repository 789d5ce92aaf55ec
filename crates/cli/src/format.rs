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

#[cfg(test)]
mod tests {
    use super::sig;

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
