//! Road inputs: models of the road under the tyre, their seeded sample streams, and their
//! spectra and state-space forms for exact answers.
//!
//! # Conventions
//! - A road is sampled every `dt` seconds and each sample is **held** over its step.
//! - PSDs are **one-sided**, in m² per rad/s.
//! - Every run draws its own road from a Xoshiro256++ stream keyed by `(seed, run)`
//!   ([`substream`]): the generator seeded from `seed` (SplitMix64) and jumped
//!   `run · 2^128` steps, so runs never overlap and a run's road does not depend on which
//!   thread draws it.
//! - Objectives "per unit road PSD" are divided by the model's
//!   [`RoadModel::reference_psd`] (the white road's flat level). A physical road
//!   ([`RoadModel::physical`], the ISO 8608 road) has reference PSD 1: its objectives are
//!   absolute, in physical units.
//! - A [`ShapingFilter`] describes the road as the output of a linear filter driven by
//!   white noise, in continuous time (for the exact values of the continuous car) and in
//!   discrete time (what the stream does, for the exact expectation of a scheme); its
//!   noise is scaled **per unit reference PSD**, so that mean squares computed from it are
//!   already normalised.
//!
//! # Adding a road model
//! One file with a type implementing [`RoadModel`] (and its stream; its
//! [`RoadModel::describe`], and [`RoadModel::physical`] if its objectives are absolute), its
//! `mod`/`pub use` here, and its entries in the registry `ROADS` (read by [`by_name`] and
//! [`names`]; one per name, as the ISO 8608 classes have one each); a model with
//! parameters of its own adds them to [`RoadSettings`] with their defaults. The white road
//! ([`WhiteRoad`], MISSION §4) is the first; the ISO 8608 road classes at a vehicle speed
//! ([`Iso8608Road`], MISSION §10) the second.
//!
//! The crate knows nothing about suspensions.

use std::fmt::Debug;
use std::sync::Arc;

use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::SeedableRng;
use thiserror::Error;

mod bank;
mod iso8608;
mod white;

pub use bank::BankStream;
pub use iso8608::{Iso8608Road, Iso8608Stream};
pub use white::{WhiteRoad, WhiteStream};

/// Why a road could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RoadError {
    /// A parameter is non-finite or not strictly positive.
    #[error("`{field}` = {value} is out of range: it must be finite and > 0 ({unit})")]
    InvalidParameter {
        /// The parameter's name.
        field: &'static str,
        /// The rejected value.
        value: f64,
        /// Its unit.
        unit: &'static str,
    },
    /// A parameter is outside the range the model can take.
    #[error("`{field}` = {value} is out of range: {allowed}")]
    OutOfRange {
        /// The parameter's name.
        field: &'static str,
        /// The rejected value.
        value: f64,
        /// What it may be, with its unit.
        allowed: String,
    },
    /// A parameter the model needs has no value.
    #[error("`{field}` is not set: {needed}")]
    Missing {
        /// The parameter's name.
        field: &'static str,
        /// Which model needs it, its unit, and the alternatives.
        needed: &'static str,
    },
    /// A parameter that the chosen model does not take (it would be ignored).
    #[error("`{field}` = {value} does not apply to road `{road}`: {why}")]
    NotApplicable {
        /// The parameter's name.
        field: &'static str,
        /// The value given.
        value: f64,
        /// The road model's name.
        road: String,
        /// Why, and what to choose instead.
        why: String,
    },
    /// No road model has this name.
    #[error("`road` = {0} is out of range: {allowed}", allowed = allowed())]
    Unknown(String),
}

fn allowed() -> String {
    format!("expected one of {}", names().join(", "))
}

/// The settings a road model may read, with the study's defaults. Each model reads only
/// its own: `sigma` the white road; `speed`, `cutoff` and `waviness` the ISO 8608 roads;
/// `gd0` only `iso8608` (a class `iso8608:A` … `iso8608:H` has its own `Gd(n0)` and refuses
/// a `gd0`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoadSettings {
    /// Standard deviation of the white road's samples, m. By default, 0.01 m.
    pub sigma: f64,
    /// Vehicle speed over an ISO 8608 road, m/s. By default, 80 km/h (200/9 m/s).
    pub speed: f64,
    /// An ISO 8608 road's low-frequency cut-off `n_c`, cycle/m (0: none, a random walk).
    /// By default, 0.011 cycle/m: the lower end of ISO 8608's classification range
    /// (0.011 … 2.83 cycle/m), so the road keeps the standard's spectrum wherever the
    /// standard defines it and is stationary.
    pub cutoff: f64,
    /// `Gd(n0)` of the custom ISO 8608 road `iso8608`, m³. By default, none (required by
    /// `iso8608`).
    pub gd0: Option<f64>,
    /// ISO 8608 waviness `w`. By default, 2, the only value the ISO roads can take.
    pub waviness: f64,
}

impl Default for RoadSettings {
    fn default() -> Self {
        Self { sigma: 0.01, speed: 200.0 / 9.0, cutoff: 0.011, gd0: None, waviness: 2.0 }
    }
}

/// A road model's constructor from the settings.
type Build = fn(&RoadSettings) -> Result<Arc<dyn RoadModel>, RoadError>;

/// The ISO 8608 class `Iso8608Road::CLASSES[I]` from the settings.
fn iso_class<const I: usize>(s: &RoadSettings) -> Result<Arc<dyn RoadModel>, RoadError> {
    let (letter, gd0) = Iso8608Road::CLASSES[I];
    if let Some(value) = s.gd0 {
        return Err(RoadError::NotApplicable {
            field: "gd0",
            value,
            road: format!("iso8608:{letter}"),
            why: format!(
                "the class fixes Gd(n0) = {gd0:e} m³; for a measured road, give road `iso8608` \
                 with gd0, or leave gd0 out"
            ),
        });
    }
    Ok(Arc::new(Iso8608Road::build(Some(letter), None, s.waviness, s.speed, s.cutoff)?))
}

/// The custom ISO 8608 road `iso8608`, of the settings' `gd0`.
fn iso_custom(s: &RoadSettings) -> Result<Arc<dyn RoadModel>, RoadError> {
    let gd0 = s.gd0.ok_or(RoadError::Missing {
        field: "gd0",
        needed: "road `iso8608` needs Gd(n0) (m³), or choose a class iso8608:A … iso8608:H",
    })?;
    Ok(Arc::new(Iso8608Road::custom(gd0, s.waviness, s.speed, s.cutoff)?))
}

/// The road models by name, in the order `--help` lists them: the registry.
const ROADS: [(&str, Build); 10] = [
    ("white", |s| Ok(Arc::new(WhiteRoad::new(s.sigma)?))),
    ("iso8608:A", iso_class::<0>),
    ("iso8608:B", iso_class::<1>),
    ("iso8608:C", iso_class::<2>),
    ("iso8608:D", iso_class::<3>),
    ("iso8608:E", iso_class::<4>),
    ("iso8608:F", iso_class::<5>),
    ("iso8608:G", iso_class::<6>),
    ("iso8608:H", iso_class::<7>),
    ("iso8608", iso_custom),
];

/// Every road model's name, as [`by_name`] takes it: `white`, `iso8608:A` … `iso8608:H`,
/// `iso8608`.
pub fn names() -> Vec<&'static str> {
    ROADS.iter().map(|(n, _)| *n).collect()
}

/// The road model called `name` (one of [`names`]; an ISO 8608 class letter in either
/// case) with `settings`.
///
/// # Errors
/// [`RoadError::Unknown`] for another name, [`RoadError::Missing`] naming `gd0` for
/// `iso8608` without it, or the model's own parameter errors.
pub fn by_name(name: &str, settings: &RoadSettings) -> Result<Arc<dyn RoadModel>, RoadError> {
    let key = match name.split_once(':') {
        Some(("iso8608", letter)) => format!("iso8608:{}", letter.to_ascii_uppercase()),
        _ => name.to_string(),
    };
    let (_, build) = ROADS
        .iter()
        .find(|(n, _)| *n == key)
        .ok_or_else(|| RoadError::Unknown(name.to_string()))?;
    build(settings)
}

/// A model of the road: what the tyre rolls over, one sample per time step.
pub trait RoadModel: Debug + Send + Sync {
    /// The model's name, as [`by_name`] takes it.
    fn name(&self) -> String;

    /// A one-line human description with units, e.g. "ISO 8608 class C, Gd(n0) = 2.56e-4
    /// m³ at n0 = 0.1 cycle/m, w = 2, at 22.22 m/s (80.0 km/h), cut-off 0.011 cycle/m: road
    /// velocity white, q = 1.12e-3 m²/s". By default, the name.
    fn describe(&self) -> String {
        self.name()
    }

    /// Whether the model is a physical road whose reference PSD is 1: its objectives are
    /// then absolute, in physical units, and the study's per-unit-PSD objectives do not
    /// apply. By default, false (the white road: objectives per unit reference PSD).
    fn physical(&self) -> bool {
        false
    }

    /// Checks that the model can be sampled every `dt` seconds.
    ///
    /// # Errors
    /// [`RoadError::InvalidParameter`] naming `dt` or one of the model's parameters.
    fn check(&self, dt: f64) -> Result<(), RoadError>;

    /// The samples of run `run` for seed `seed`, one every `dt` seconds (m), starting with
    /// the discrete filter at rest (`ξ = 0`), as [`RoadModel::discrete`] assumes: the exact
    /// expectations of a run's estimators include the road's own start-up.
    fn stream(&self, seed: u64, run: u64, dt: f64) -> Box<dyn SampleStream>;

    /// One-sided PSD of the sample sequence at angular frequency `w` (rad/s), m² per rad/s,
    /// over `0 ≤ w < π/dt`.
    fn one_sided_psd(&self, w: f64, dt: f64) -> f64;

    /// The PSD level that objectives "per unit road PSD" are divided by, m² per rad/s.
    fn reference_psd(&self, dt: f64) -> f64;

    /// The road as a continuous-time filter of white noise, per unit reference PSD.
    fn continuous(&self) -> ShapingFilter;

    /// The samples as a discrete-time filter of white noise whose variance is the filter's
    /// `noise` (per unit reference PSD), at `dt`, started at rest.
    fn discrete(&self, dt: f64) -> ShapingFilter;
}

/// A stream of road samples, in order.
pub trait SampleStream: Send {
    /// Fills `out` with the next `out.len()` samples (m).
    fn fill(&mut self, out: &mut [f64]);
}

/// A road as the output `z = C ξ + D ε` of a linear filter `ξ' = A ξ + B ε` (continuous
/// time) or `ξ_{n+1} = A ξ_n + B ε_n` (discrete time) driven by `m` independent white
/// noises `ε`, each of intensity `noise` (continuous: `E[ε_i(t) ε_j(t+τ)] = noise · δ_ij
/// δ(τ)`; discrete: the variance of each `ε_{n,i}`), per unit of the model's reference PSD.
/// A white road has no states, one noise and `D = 1`; the first-order ISO 8608 road one
/// state and one noise; a road of another waviness a bank of states whose discrete form's
/// noise covariance `B Bᵀ` is full rank (`B` its Cholesky factor).
#[derive(Debug, Clone, PartialEq)]
pub struct ShapingFilter {
    /// `A`, `n × n`, row-major.
    pub a: Vec<f64>,
    /// `B`, `n × m`, row-major.
    pub b: Vec<f64>,
    /// `C`, `n`.
    pub c: Vec<f64>,
    /// `D`, `m`.
    pub d: Vec<f64>,
    /// The noises' intensity (continuous) or variance (discrete), per unit reference PSD.
    pub noise: f64,
}

impl ShapingFilter {
    /// Number of filter states `n`.
    pub fn states(&self) -> usize {
        self.c.len()
    }

    /// Number of noises `m`.
    pub fn inputs(&self) -> usize {
        self.d.len()
    }

    /// `B[i][j]`.
    pub fn b_at(&self, i: usize, j: usize) -> f64 {
        self.b[i * self.inputs() + j]
    }
}

/// The Xoshiro256++ generator for `(seed, run)`: seeded from `seed`, jumped by
/// `run · 2^128` draws.
pub fn substream(seed: u64, run: u64) -> Xoshiro256PlusPlus {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    if run > 0 {
        rng.jump_ce(run, 128);
    }
    rng
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn models_by_name() {
        let w = by_name("white", &RoadSettings::default()).unwrap();
        assert_eq!(w.name(), "white");
        let e = by_name("cobbles", &RoadSettings::default()).unwrap_err().to_string();
        assert_eq!(
            e,
            "`road` = cobbles is out of range: expected one of white, iso8608:A, iso8608:B, \
             iso8608:C, iso8608:D, iso8608:E, iso8608:F, iso8608:G, iso8608:H, iso8608"
        );
        let mut want = vec!["white".to_string()];
        want.extend(Iso8608Road::CLASSES.iter().map(|(c, _)| format!("iso8608:{c}")));
        want.push("iso8608".into());
        assert_eq!(names(), want);
        let bad = RoadSettings { sigma: 0.0, ..RoadSettings::default() };
        assert!(by_name("white", &bad).is_err());
        assert!(!w.physical());
    }

    /// Issue 24 item 9: `gd0` with a class was ignored (the manifest recorded it, the
    /// summary described the class); it is refused, naming the class's own Gd(n0).
    #[test]
    fn a_class_refuses_a_gd0() {
        let s = RoadSettings { gd0: Some(1e-2), ..RoadSettings::default() };
        let e = by_name("iso8608:c", &s).unwrap_err().to_string();
        assert!(e.starts_with("`gd0` = 0.01 does not apply to road `iso8608:C`"), "{e}");
        assert!(e.contains("Gd(n0) = 2.56e-4 m³") && e.contains("road `iso8608`"), "{e}");
        assert_eq!(by_name("iso8608", &s).unwrap().name(), "iso8608");
    }

    /// Every class by its name (either case) is the class of the settings' speed and
    /// cut-off; `iso8608` needs `gd0`; the waviness is checked for a class too.
    #[test]
    fn iso_roads_by_name() {
        let s = RoadSettings::default();
        for (c, gd0) in Iso8608Road::CLASSES {
            for name in [format!("iso8608:{c}"), format!("iso8608:{}", c.to_ascii_lowercase())] {
                let r = by_name(&name, &s).unwrap();
                assert_eq!(r.name(), format!("iso8608:{c}"));
                let want = Iso8608Road::class(c, 200.0 / 9.0, 0.011).unwrap();
                assert_eq!(r.continuous(), want.continuous());
                assert_eq!(r.describe(), want.describe());
                assert!(r.describe().contains(&format!("{gd0:.2e} m³")));
                assert!(r.physical());
            }
        }
        let e = by_name("iso8608", &s).unwrap_err().to_string();
        assert_eq!(
            e,
            "`gd0` is not set: road `iso8608` needs Gd(n0) (m³), or choose a class \
             iso8608:A … iso8608:H"
        );
        let r = by_name("iso8608", &RoadSettings { gd0: Some(1e-4), ..s }).unwrap();
        assert_eq!(r.name(), "iso8608");
        let e = by_name("iso8608:c", &RoadSettings { waviness: 2.02, ..s }).unwrap_err();
        assert!(e.to_string().starts_with("`waviness` = 2.02 is out of range: must be"), "{e}");
        let r = by_name("iso8608:c", &RoadSettings { waviness: 2.5, ..s }).unwrap();
        assert!(r.describe().contains("w = 2.5"), "{}", r.describe());
        let e = by_name("iso8608:Z", &s).unwrap_err().to_string();
        assert!(e.starts_with("`road` = iso8608:Z is out of range: expected one of"), "{e}");
        assert!(by_name("ISO8608:C", &s).is_err());
    }
}
