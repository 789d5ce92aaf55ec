//! How a setting is read from text, once for every front end: a TOML file's value (serde),
//! a flag's (clap, with the `clap` feature) and a Python keyword's go through the same
//! parsers, so a bad value is named the same way wherever it was written: the field, the
//! value and the allowed range (`` `integrator` = eular is out of range: must be `euler` or
//! `rk4` ``). Past these parsers a setting is a typed value, never a string.

use std::fmt::Display;

use ridemap_engine::control::Control;
use ridemap_engine::integrators::Scheme;
use ridemap_engine::{BurnIn, SimError, Targets, VarianceReduction, invalid};
use serde::de::Error as _;
use serde::{Deserialize, Deserializer, Serializer};

/// A setting chosen by name from a fixed list: the field it is read for, the names, and
/// the range an error states.
pub trait Named: Sized + Copy {
    /// The setting's key (TOML) and flag (`--` and `-` for `_`).
    const FIELD: &'static str;
    /// The value called `name`.
    fn from_name(name: &str) -> Option<Self>;
    /// Its name, as written.
    fn name_of(self) -> &'static str;
    /// The allowed values, as an error states them.
    fn allowed() -> String;
}

impl Named for Scheme {
    const FIELD: &'static str = "integrator";
    fn from_name(name: &str) -> Option<Self> {
        name.parse().ok()
    }
    fn name_of(self) -> &'static str {
        self.name()
    }
    fn allowed() -> String {
        "must be `euler` or `rk4`".into()
    }
}

impl Named for Control {
    const FIELD: &'static str = "controllers";
    fn from_name(name: &str) -> Option<Self> {
        name.parse().ok()
    }
    fn name_of(self) -> &'static str {
        self.name()
    }
    fn allowed() -> String {
        format!("each must be {}", Control::names())
    }
}

/// The variance reductions by name.
const VARIANCE_REDUCTIONS: [(&str, VarianceReduction); 2] =
    [("none", VarianceReduction::None), ("control-variate", VarianceReduction::ControlVariate)];

impl Named for VarianceReduction {
    const FIELD: &'static str = "variance_reduction";
    fn from_name(name: &str) -> Option<Self> {
        VARIANCE_REDUCTIONS.iter().find(|(n, _)| *n == name).map(|p| p.1)
    }
    fn name_of(self) -> &'static str {
        VARIANCE_REDUCTIONS.iter().find(|p| p.1 == self).map_or("none", |p| p.0)
    }
    fn allowed() -> String {
        "must be `none` or `control-variate`".into()
    }
}

impl Named for Targets {
    const FIELD: &'static str = "precision_objectives";
    fn from_name(name: &str) -> Option<Self> {
        [Targets::Study, Targets::Minimised].into_iter().find(|t| t.name() == name)
    }
    fn name_of(self) -> &'static str {
        self.name()
    }
    fn allowed() -> String {
        "must be `study` or `all`".into()
    }
}

/// The value named `text` of setting `T`.
///
/// # Errors
/// [`SimError::InvalidSetting`] naming `T::FIELD`, the text and the allowed values.
pub fn parse<T: Named>(text: &str) -> Result<T, SimError> {
    T::from_name(text.trim()).ok_or_else(|| invalid(T::FIELD, text, T::allowed()))
}

/// [`parse`] as a flag's value parser.
///
/// # Errors
/// The message of [`parse`]'s error.
pub fn flag<T: Named>(text: &str) -> Result<T, String> {
    parse(text).map_err(|e| e.to_string())
}

/// serde of a [`Named`] setting: its name.
pub mod one {
    use super::*;

    /// Writes the name.
    ///
    /// # Errors
    /// The serializer's.
    pub fn serialize<T: Named, S: Serializer>(v: &T, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(v.name_of())
    }

    /// Reads a name.
    ///
    /// # Errors
    /// Not text, or not one of the names (the message of [`parse`]).
    pub fn deserialize<'de, T: Named, D: Deserializer<'de>>(d: D) -> Result<T, D::Error> {
        let text = String::deserialize(d)?;
        parse(&text).map_err(D::Error::custom)
    }
}

/// serde of a list of [`Named`] settings: their names.
pub mod list {
    use super::*;

    /// Writes the names.
    ///
    /// # Errors
    /// The serializer's.
    pub fn serialize<T: Named, S: Serializer>(v: &[T], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(v.iter().map(|x| x.name_of()))
    }

    /// Reads names.
    ///
    /// # Errors
    /// Not a list of text, or a name that is not one of the names.
    pub fn deserialize<'de, T: Named, D: Deserializer<'de>>(d: D) -> Result<Vec<T>, D::Error> {
        let names = Vec::<String>::deserialize(d)?;
        names.iter().map(|n| parse(n).map_err(D::Error::custom)).collect()
    }
}

/// A relative precision target: a fraction in (0, 1], written `20%`, `0.2` or a number.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fraction(pub f64);

impl Fraction {
    /// The field a precision is read for.
    pub const FIELD: &'static str = "precision";

    /// The fraction written as `text` (`20%`, `0.2`).
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] naming `precision`.
    pub fn parse(text: &str) -> Result<Self, SimError> {
        let t = text.trim();
        let v = match t.strip_suffix('%') {
            Some(p) => p.trim().parse::<f64>().map(|p| p / 100.0),
            None => t.parse::<f64>(),
        };
        match v {
            Ok(v) => Self::new(v, &text),
            Err(_) => Err(Self::bad(&text)),
        }
    }

    fn new(v: f64, text: &dyn Display) -> Result<Self, SimError> {
        if v.is_finite() && v > 0.0 && v <= 1.0 { Ok(Self(v)) } else { Err(Self::bad(text)) }
    }

    fn bad(text: &dyn Display) -> SimError {
        invalid(Self::FIELD, text, "must be a relative half-width in (0, 1], e.g. 20% or 0.2")
    }

    /// [`Fraction::parse`] as a flag's value parser.
    ///
    /// # Errors
    /// The message of [`Fraction::parse`]'s error.
    pub fn flag(text: &str) -> Result<Self, String> {
        Self::parse(text).map_err(|e| e.to_string())
    }
}

impl serde::Serialize for Fraction {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_f64(self.0)
    }
}

impl<'de> Deserialize<'de> for Fraction {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Written {
            Number(f64),
            Text(String),
        }
        match Written::deserialize(d)? {
            Written::Number(v) => Fraction::new(v, &v),
            Written::Text(t) => Fraction::parse(&t),
        }
        .map_err(D::Error::custom)
    }
}

/// serde of a law setting named `control` (one law: `simulate`'s, `optimize`'s), where a
/// map's list is `controllers`.
pub mod law {
    use super::*;

    /// Writes the law's name.
    ///
    /// # Errors
    /// The serializer's.
    pub fn serialize<S: Serializer>(v: &Control, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(v.name())
    }

    /// Reads a law's name.
    ///
    /// # Errors
    /// Not text, or not a law (named as `control`).
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Control, D::Error> {
        let text = String::deserialize(d)?;
        parse_law(&text).map_err(D::Error::custom)
    }
}

/// The law named `text`, for a setting named `control`.
///
/// # Errors
/// [`SimError::InvalidSetting`] naming `control` and every law.
pub fn parse_law(text: &str) -> Result<Control, SimError> {
    Control::from_name(text.trim())
        .ok_or_else(|| invalid("control", text, format!("must be {}", Control::names())))
}

/// [`parse_law`] as a flag's value parser.
///
/// # Errors
/// The message of [`parse_law`]'s error.
pub fn law_flag(text: &str) -> Result<Control, String> {
    parse_law(text).map_err(|e| e.to_string())
}

/// A burn-in as written: `auto` or a number of seconds ≥ 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BurnInSetting(pub BurnIn);

impl BurnInSetting {
    /// The burn-in written as `text`.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] naming `burn-in`.
    pub fn parse(text: &str) -> Result<Self, SimError> {
        match text.trim() {
            "auto" => Ok(Self(BurnIn::Auto)),
            t => t
                .parse::<f64>()
                .map(|v| Self(BurnIn::Seconds(v)))
                .map_err(|_| invalid("burn-in", text, "a number of seconds ≥ 0, or `auto`")),
        }
    }

    /// [`BurnInSetting::parse`] as a flag's value parser.
    ///
    /// # Errors
    /// The message of [`BurnInSetting::parse`]'s error.
    pub fn flag(text: &str) -> Result<Self, String> {
        Self::parse(text).map_err(|e| e.to_string())
    }
}

impl serde::Serialize for BurnInSetting {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self.0 {
            BurnIn::Auto => s.serialize_str("auto"),
            BurnIn::Seconds(v) => s.serialize_f64(v),
        }
    }
}

impl<'de> Deserialize<'de> for BurnInSetting {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Written {
            Number(f64),
            Text(String),
        }
        match Written::deserialize(d)? {
            Written::Number(v) => Ok(Self(BurnIn::Seconds(v))),
            Written::Text(t) => Self::parse(&t).map_err(D::Error::custom),
        }
    }
}

/// `base` with `keys` laid over it: a key replaces the value, a table (`[road]`) is laid
/// over key by key, and the result is read back as `T` (unknown keys and wrong types are
/// serde's errors). The one way a TOML file's keys and the Python package's keywords meet
/// a command's defaults.
///
/// # Errors
/// serde's message naming an unknown key or a value of the wrong type.
pub fn lay_over<T: serde::Serialize + serde::de::DeserializeOwned>(
    base: &T,
    keys: toml::Table,
) -> Result<T, String> {
    fn lay(base: &mut toml::Table, keys: toml::Table) {
        for (k, v) in keys {
            match (base.get_mut(&k), v) {
                (Some(toml::Value::Table(b)), toml::Value::Table(v)) => lay(b, v),
                (_, v) => {
                    base.insert(k, v);
                }
            }
        }
    }
    let mut table = toml::Table::try_from(base).map_err(|e| e.to_string())?;
    lay(&mut table, keys);
    toml::Value::Table(table).try_into().map_err(|e: toml::de::Error| e.to_string())
}

/// A parser of a whole-number flag that names the flag, the value and the range.
pub fn whole(field: &'static str, min: usize) -> impl Fn(&str) -> Result<usize, String> + Clone {
    move |s: &str| match s.trim().parse::<usize>() {
        Ok(v) if v >= min => Ok(v),
        _ => Err(format!("`{field}` = {s} is out of range: it must be a whole number ≥ {min}")),
    }
}

/// A parser of a number flag that names the flag, the value and its range where the text
/// is not a number (the range itself is checked with the other settings, which name it the
/// same way).
pub fn real(
    field: &'static str,
    range: &'static str,
) -> impl Fn(&str) -> Result<f64, String> + Clone {
    move |s: &str| {
        s.trim()
            .parse::<f64>()
            .map_err(|_| format!("`{field}` = {s} is out of range: it must be a number, {range}"))
    }
}

/// As [`real`], for a whole-number flag whose range is checked with the settings.
pub fn count<T: std::str::FromStr>(
    field: &'static str,
    range: &'static str,
) -> impl Fn(&str) -> Result<T, String> + Clone {
    move |s: &str| {
        s.trim().parse::<T>().map_err(|_| {
            format!("`{field}` = {s} is out of range: it must be a whole number {range}")
        })
    }
}

/// A parser of a seed: a whole number in [0, 2^64).
///
/// # Errors
/// The text is not such a number.
pub fn seed(s: &str) -> Result<u64, String> {
    s.trim().parse::<u64>().map_err(|_| {
        format!("`seed` = {s} is out of range: it must be a whole number in [0, 2^64)")
    })
}

/// A parser of a yes/no flag given bare (`--refine`) or with a value (`--refine=false`).
///
/// # Errors
/// Text other than true or false.
pub fn yes(field: &'static str) -> impl Fn(&str) -> Result<bool, String> + Clone {
    move |s: &str| match s.trim() {
        "true" => Ok(true),
        "false" => Ok(false),
        _ => Err(format!("`{field}` = {s} is out of range: it must be true or false")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_errors() {
        assert_eq!(parse::<Scheme>("rk4").unwrap(), Scheme::Rk4);
        let e = parse::<Scheme>("eular").unwrap_err().to_string();
        assert!(e.contains("`integrator` = eular") && e.contains("`euler` or `rk4`"), "{e}");
        for v in [VarianceReduction::None, VarianceReduction::ControlVariate] {
            assert_eq!(parse::<VarianceReduction>(v.name_of()).unwrap(), v);
        }
        let e = parse::<Control>("sky").unwrap_err().to_string();
        assert!(e.contains("`controllers` = sky") && e.contains("skyhook"), "{e}");
        assert_eq!(Fraction::parse("20%").unwrap(), Fraction(0.2));
        assert_eq!(Fraction::parse(" 0.05 ").unwrap(), Fraction(0.05));
        for bad in ["150%", "0", "fast", "-1%", "nan"] {
            let e = Fraction::parse(bad).unwrap_err().to_string();
            assert!(e.contains(&format!("`precision` = {bad}")), "{e}");
        }
    }
}
