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
//!   [`RoadModel::reference_psd`] (the white road's flat level).
//! - A [`ShapingFilter`] describes the road as the output of a linear filter driven by
//!   white noise, in continuous time (for the exact values of the continuous car) and in
//!   discrete time (what the stream does, for the exact expectation of a scheme); its
//!   noise is scaled **per unit reference PSD**, so that mean squares computed from it are
//!   already normalised.
//!
//! # Adding a road model
//! One file with a type implementing [`RoadModel`] (and its stream), its `mod`/`pub use`
//! here, and one entry in the registry `ROADS` (read by [`by_name`] and [`names`]); a model
//! with parameters of its own adds them to [`RoadSettings`]. The white road ([`WhiteRoad`],
//! MISSION §4) is the first.
//!
//! The crate knows nothing about suspensions.

use std::fmt::Debug;
use std::sync::Arc;

use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::SeedableRng;
use thiserror::Error;

mod white;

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
    /// No road model has this name.
    #[error("`road` = {0} is out of range: {allowed}", allowed = allowed())]
    Unknown(String),
}

fn allowed() -> String {
    format!("expected one of {}", names().join(", "))
}

/// The settings a road model may read, with the study's defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoadSettings {
    /// Standard deviation of the white road's samples, m. By default, 0.01 m.
    pub sigma: f64,
}

impl Default for RoadSettings {
    fn default() -> Self {
        Self { sigma: 0.01 }
    }
}

/// A road model's constructor from the settings.
type Build = fn(&RoadSettings) -> Result<Arc<dyn RoadModel>, RoadError>;

/// The road models by name, in the order `--help` lists them: the registry.
const ROADS: [(&str, Build); 1] = [("white", |s| Ok(Arc::new(WhiteRoad::new(s.sigma)?)))];

/// Every road model's name, as [`by_name`] takes it.
pub fn names() -> Vec<&'static str> {
    ROADS.iter().map(|(n, _)| *n).collect()
}

/// The road model called `name` (one of [`names`]) with `settings`.
///
/// # Errors
/// [`RoadError::Unknown`] for another name, or the model's own parameter errors.
pub fn by_name(name: &str, settings: &RoadSettings) -> Result<Arc<dyn RoadModel>, RoadError> {
    let (_, build) = ROADS
        .iter()
        .find(|(n, _)| *n == name)
        .ok_or_else(|| RoadError::Unknown(name.to_string()))?;
    build(settings)
}

/// A model of the road: what the tyre rolls over, one sample per time step.
pub trait RoadModel: Debug + Send + Sync {
    /// The model's name, as [`by_name`] takes it.
    fn name(&self) -> String;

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
/// time) or `ξ_{n+1} = A ξ_n + B ε_n` (discrete time) driven by one scalar white noise `ε`
/// of intensity `noise` (continuous: `E[ε(t) ε(t+τ)] = noise · δ(τ)`; discrete: the
/// variance of `ε_n`), per unit of the model's reference PSD. A white road has no states and
/// `D = 1`. With one noise the discrete form's covariance input `B Bᵀ` has rank one: exact
/// for a first-order filter (the ISO 8608 cut-off road), not for the exact discretisation
/// of a filter of two or more states, which would need a noise covariance instead.
#[derive(Debug, Clone, PartialEq)]
pub struct ShapingFilter {
    /// `A`, `n × n`, row-major.
    pub a: Vec<f64>,
    /// `B`, `n`.
    pub b: Vec<f64>,
    /// `C`, `n`.
    pub c: Vec<f64>,
    /// `D`.
    pub d: f64,
    /// The noise's intensity (continuous) or variance (discrete), per unit reference PSD.
    pub noise: f64,
}

impl ShapingFilter {
    /// Number of filter states.
    pub fn states(&self) -> usize {
        self.b.len()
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
        assert_eq!(e, "`road` = cobbles is out of range: expected one of white");
        assert_eq!(names(), ["white"]);
        assert!(by_name("white", &RoadSettings { sigma: 0.0 }).is_err());
    }
}
