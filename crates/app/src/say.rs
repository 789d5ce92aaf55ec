//! Messages to the user, written readably: the numbers of a message ([`readable`]) and
//! what a start-up transient does to a run's estimates ([`transient_text`]). Writing them
//! is the front end's (the command line's `say!`, Python's exceptions).

/// The longest number a message keeps as written; longer ones are rewritten.
const LONGEST: usize = 24;

/// `text` with every number longer than 24 characters written in scientific notation,
/// with the digits that identify it: Rust prints `1e308` as 309 digits and `1e-30` as 32,
/// which is how values reach messages through `{}`. Shorter numbers are left as written.
pub fn readable(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(start) = rest.find(|c: char| c.is_ascii_digit()) {
        // A number starts at a digit that does not continue a word (`x2`, `r0-b1`).
        let before = rest[..start].chars().next_back();
        let len = rest[start..]
            .find(|c: char| !(c.is_ascii_digit() || c == '.'))
            .unwrap_or(rest.len() - start);
        let mut token = &rest[start..start + len];
        // A trailing full stop ends the sentence, not the number.
        if token.ends_with('.') {
            token = &token[..token.len() - 1];
        }
        let end = start + token.len();
        let in_word = before.is_some_and(|c| c.is_alphanumeric() || c == '_');
        let after = rest[end..].chars().next();
        let exponent = after.is_some_and(|c| c == 'e' || c == 'E');
        out.push_str(&rest[..start]);
        match token.parse::<f64>() {
            Ok(v) if token.len() > LONGEST && !in_word && !exponent && v.is_finite() => {
                out.push_str(&format!("{v:e}"));
            }
            _ => out.push_str(token),
        }
        rest = &rest[end..];
    }
    out.push_str(rest);
    out
}

/// What a start-up transient does to the estimates, for a warning.
pub fn transient_text(t: &ridemap_engine::exact::Transient, duration: f64) -> String {
    format!(
        "at (k_s, c_s) = ({}, {}) the car settles from rest in {:.3e} s: runs of {duration} s \
         estimate {} {:+.1} % off its long-run value (exact for the passive car); runs of at \
         least {:.3e} s let it settle within their burn-in",
        t.ks,
        t.cs,
        t.settling_s,
        t.output,
        100.0 * t.bias,
        10.0 * t.settling_s
    )
}

#[cfg(test)]
mod tests {
    use super::readable;

    #[test]
    fn long_numbers_are_written_in_scientific_notation() {
        let big = format!("k_s = {} N/m, c_s = 100 N·s/m", 1e308);
        assert_eq!(readable(&big), "k_s = 1e308 N/m, c_s = 100 N·s/m");
        assert_eq!(readable(&format!("`ks` = {}.", 1e-30)), "`ks` = 1e-30.");
        assert_eq!(readable(&format!("{}", 1.2345e200)), "1.2345e200");
        assert_eq!(readable(&format!("-{}", 6.02e25)), "-6.02e25");
        // As written: short numbers, exponents, numbers inside words, version strings.
        for t in [
            "k_u = 0.0000000001 N/m",
            "`dt` = 4.75e-3 at 1e5",
            "r0-b1.json",
            "2.5e-3 s; 1.2.3",
            "x123456789012345678901234567890",
            "",
        ] {
            assert_eq!(readable(t), t);
        }
    }
}
