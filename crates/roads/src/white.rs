//! The study's road (MISSION §4): Gaussian white displacement, one independent sample
//! per time step, held over the step.
//!
//! A road of standard deviation `sigma` (m) sampled every `dt` (s) has two-sided PSD
//! `sigma² dt / (2π)` per rad/s over `|w| < π/dt`, so its one-sided PSD is
//! `S = sigma² dt / π` (m² per rad/s), flat up to the Nyquist frequency `π/dt` rad/s: the
//! reference PSD. As a continuous white noise (the band limit aside) its intensity is
//! `π S`, i.e. `π` per unit reference PSD; as samples, their variance `sigma²` is `π / dt`
//! per unit reference PSD.

use std::f64::consts::PI;

use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::{RoadError, RoadModel, SampleStream, ShapingFilter, substream};

/// Gaussian white road displacement, held over each time step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WhiteRoad {
    sigma: f64,
}

impl WhiteRoad {
    /// A road of standard deviation `sigma` (m) per sample.
    ///
    /// # Errors
    /// [`RoadError::InvalidParameter`] naming `sigma`.
    pub fn new(sigma: f64) -> Result<Self, RoadError> {
        positive("sigma", sigma, "m")?;
        Ok(Self { sigma })
    }

    /// Standard deviation of one sample, m.
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// The sample stream of run `run` for seed `seed`.
    pub fn white_stream(&self, seed: u64, run: u64) -> WhiteStream {
        WhiteStream { rng: substream(seed, run), sigma: self.sigma }
    }
}

fn positive(field: &'static str, value: f64, unit: &'static str) -> Result<(), RoadError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(RoadError::InvalidParameter { field, value, unit })
    }
}

impl RoadModel for WhiteRoad {
    fn name(&self) -> String {
        "white".into()
    }

    fn check(&self, dt: f64) -> Result<(), RoadError> {
        positive("dt", dt, "s")
    }

    fn describe(&self) -> String {
        let study = if self.sigma == 0.01 { " (the study's)" } else { "" };
        format!("white displacement, {} m per sample{study}", self.sigma)
    }

    fn stream(&self, seed: u64, run: u64, _dt: f64) -> Box<dyn SampleStream> {
        Box::new(self.white_stream(seed, run))
    }

    /// `S` below the Nyquist frequency, zero above (a sampled sequence has no power beyond
    /// it).
    fn one_sided_psd(&self, w: f64, dt: f64) -> f64 {
        if w.abs() < PI / dt { self.reference_psd(dt) } else { 0.0 }
    }

    /// `S = sigma² dt / π`.
    fn reference_psd(&self, dt: f64) -> f64 {
        self.sigma * self.sigma * dt / PI
    }

    fn continuous(&self) -> ShapingFilter {
        ShapingFilter { a: vec![], b: vec![], c: vec![], d: vec![1.0], noise: PI }
    }

    fn discrete(&self, dt: f64) -> ShapingFilter {
        ShapingFilter { a: vec![], b: vec![], c: vec![], d: vec![1.0], noise: PI / dt }
    }
}

/// The samples of one white road realisation, in order.
#[derive(Debug, Clone)]
pub struct WhiteStream {
    rng: Xoshiro256PlusPlus,
    sigma: f64,
}

impl WhiteStream {
    /// The next sample (m).
    #[inline]
    pub fn next_sample(&mut self) -> f64 {
        let n: f64 = StandardNormal.sample(&mut self.rng);
        self.sigma * n
    }
}

impl SampleStream for WhiteStream {
    fn fill(&mut self, out: &mut [f64]) {
        for z in out {
            *z = self.next_sample();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_parameters_by_name() {
        assert!(WhiteRoad::new(0.0).unwrap_err().to_string().contains("`sigma` = 0"));
        let road = WhiteRoad::new(1.0).unwrap();
        assert!(road.check(f64::NAN).unwrap_err().to_string().contains("`dt` = NaN"));
    }

    #[test]
    fn streams_are_keyed_and_reproducible() {
        let road = WhiteRoad::new(1.0).unwrap();
        let draw = |seed, run| {
            let mut v = vec![0.0; 16];
            road.stream(seed, run, 1e-3).fill(&mut v);
            v
        };
        assert_eq!(draw(7, 3), draw(7, 3));
        assert_ne!(draw(7, 3), draw(7, 4));
        assert_ne!(draw(7, 3), draw(8, 3));
        // fill and next_sample draw the same sequence.
        let mut s = road.white_stream(7, 3);
        let one: Vec<f64> = (0..16).map(|_| s.next_sample()).collect();
        assert_eq!(one, draw(7, 3));
    }

    /// Sample mean and variance within their standard errors (z < 5).
    #[test]
    fn samples_have_the_stated_moments() {
        let road = WhiteRoad::new(0.02).unwrap();
        let n = 1_000_000;
        let mut v = vec![0.0; n];
        road.stream(1, 0, 1e-4).fill(&mut v);
        let mean = v.iter().sum::<f64>() / n as f64;
        let var = v.iter().map(|x| x * x).sum::<f64>() / n as f64;
        let s2 = 0.02f64.powi(2);
        assert!(mean.abs() < 5.0 * 0.02 / (n as f64).sqrt());
        // var of a sample mean of x² is 2 σ⁴ / n for a Gaussian.
        assert!((var - s2).abs() < 5.0 * (2.0 / n as f64).sqrt() * s2);
    }

    /// The filters' noise per unit reference PSD is the sample variance and the continuous
    /// intensity over `S`: `sigma² / S = π / dt` and `π S / S = π`.
    #[test]
    fn filters_are_scaled_per_unit_reference_psd() {
        let (road, dt) = (WhiteRoad::new(0.03).unwrap(), 2e-4);
        let s = road.reference_psd(dt);
        let d = road.discrete(dt);
        assert!((d.noise * s / 0.03f64.powi(2) - 1.0).abs() < 1e-15);
        assert_eq!((d.states(), d.d.clone()), (0, vec![1.0]));
        // Two-sided PSD of a white intensity q is q / 2π: one-sided q / π = S.
        assert!((road.continuous().noise * s / PI / s - 1.0).abs() < 1e-15);
    }
}
