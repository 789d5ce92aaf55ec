//! Road inputs: Gaussian white-noise displacement, one sample per time step, held over
//! the step (MISSION §4).
//!
//! # Conventions
//! - A road with standard deviation `sigma` (m) sampled every `dt` (s) has two-sided PSD
//!   `sigma² dt / (2π)` per rad/s over `|w| < π/dt`, so its **one-sided** PSD is
//!   `S = sigma² dt / π` (m² per rad/s), flat up to the Nyquist frequency `π/dt` rad/s.
//!   [`WhiteRoad::one_sided_psd`] returns `S`; dividing a mean square by it gives a
//!   quantity per unit one-sided road PSD in rad/s, as ridemap's objectives are.
//! - Every run draws its own road from a Xoshiro256++ stream keyed by `(seed, run)`: the
//!   generator seeded from `seed` (SplitMix64) and jumped `run · 2^128` steps, so runs
//!   never overlap and a run's road does not depend on which thread draws it.
//!
//! The crate knows nothing about suspensions.

use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::SeedableRng;
use thiserror::Error;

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
}

/// Gaussian white road displacement, held over each time step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WhiteRoad {
    sigma: f64,
    dt: f64,
}

impl WhiteRoad {
    /// A road of standard deviation `sigma` (m) sampled every `dt` (s).
    ///
    /// # Errors
    /// [`RoadError::InvalidParameter`] naming `sigma` or `dt`.
    pub fn new(sigma: f64, dt: f64) -> Result<Self, RoadError> {
        for (field, value, unit) in [("sigma", sigma, "m"), ("dt", dt, "s")] {
            if !(value.is_finite() && value > 0.0) {
                return Err(RoadError::InvalidParameter { field, value, unit });
            }
        }
        Ok(Self { sigma, dt })
    }

    /// Standard deviation of one sample, m.
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// Sample interval, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// One-sided PSD `S = sigma² dt / π` in m² per rad/s, flat over `0 ≤ w < π/dt`.
    pub fn one_sided_psd(&self) -> f64 {
        self.sigma * self.sigma * self.dt / std::f64::consts::PI
    }

    /// One-sided PSD at angular frequency `w` (rad/s): `S` below the Nyquist frequency,
    /// zero above (a sampled sequence has no power beyond it).
    pub fn one_sided_psd_at(&self, w: f64) -> f64 {
        if w.abs() < std::f64::consts::PI / self.dt { self.one_sided_psd() } else { 0.0 }
    }

    /// The sample stream of run `run` for seed `seed`.
    pub fn stream(&self, seed: u64, run: u64) -> RoadStream {
        RoadStream { rng: substream(seed, run), sigma: self.sigma }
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

/// The samples of one road realisation, in order.
#[derive(Debug, Clone)]
pub struct RoadStream {
    rng: Xoshiro256PlusPlus,
    sigma: f64,
}

impl RoadStream {
    /// Fills `out` with the next `out.len()` samples (m).
    pub fn fill(&mut self, out: &mut [f64]) {
        for z in out {
            let n: f64 = StandardNormal.sample(&mut self.rng);
            *z = self.sigma * n;
        }
    }

    /// The next sample (m).
    pub fn next_sample(&mut self) -> f64 {
        let n: f64 = StandardNormal.sample(&mut self.rng);
        self.sigma * n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_parameters_by_name() {
        assert!(WhiteRoad::new(0.0, 1e-4).unwrap_err().to_string().contains("`sigma` = 0"));
        assert!(WhiteRoad::new(1.0, f64::NAN).unwrap_err().to_string().contains("`dt` = NaN"));
    }

    #[test]
    fn streams_are_keyed_and_reproducible() {
        let road = WhiteRoad::new(1.0, 1e-3).unwrap();
        let draw = |seed, run| {
            let mut v = vec![0.0; 16];
            road.stream(seed, run).fill(&mut v);
            v
        };
        assert_eq!(draw(7, 3), draw(7, 3));
        assert_ne!(draw(7, 3), draw(7, 4));
        assert_ne!(draw(7, 3), draw(8, 3));
        // fill and next_sample draw the same sequence.
        let mut s = road.stream(7, 3);
        let one: Vec<f64> = (0..16).map(|_| s.next_sample()).collect();
        assert_eq!(one, draw(7, 3));
    }

    /// Sample mean and variance within their standard errors (z < 5).
    #[test]
    fn samples_have_the_stated_moments() {
        let road = WhiteRoad::new(0.02, 1e-4).unwrap();
        let n = 1_000_000;
        let mut v = vec![0.0; n];
        road.stream(1, 0).fill(&mut v);
        let mean = v.iter().sum::<f64>() / n as f64;
        let var = v.iter().map(|x| x * x).sum::<f64>() / n as f64;
        let s2 = 0.02f64.powi(2);
        assert!(mean.abs() < 5.0 * 0.02 / (n as f64).sqrt());
        // var of a sample mean of x² is 2 σ⁴ / n for a Gaussian.
        assert!((var - s2).abs() < 5.0 * (2.0 / n as f64).sqrt() * s2);
    }
}
