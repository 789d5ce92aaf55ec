//! Normality of a sample whose mean and standard deviation are estimated from the sample
//! itself: the Kolmogorov–Smirnov statistic against the fitted normal, with the Lilliefors
//! correction. Fitting the parameters pulls the empirical distribution towards the
//! reference, so the plain KS p-value is far too large; the null distribution of the
//! statistic is instead simulated (Lilliefors' own method) from standard normal samples of
//! the same size, drawn from one seeded road stream, so the p-value is reproducible.
//!
//! The convergence study tests thousands of samples of one size, so the null is
//! simulated once per size ([`LillieforsNull`]) and each test is a lookup.

use ridemap_engine::roads::{SampleStream, WhiteRoad};
use statrs::distribution::{ContinuousCDF, Normal};

/// The outcome of a test ([`lilliefors`], [`LillieforsNull::test`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lilliefors {
    /// `sup |F_n(x) − Φ((x − x̄) / s)|`.
    pub statistic: f64,
    /// Fraction of simulated normal samples with a statistic at least as large
    /// (`(k + 1) / (sims + 1)`, never 0).
    pub p_value: f64,
}

/// The KS distance between the sample's empirical distribution and the normal with the
/// sample's mean and (n − 1) standard deviation.
pub fn ks_fitted(x: &[f64]) -> f64 {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let sd = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let normal = Normal::new(mean, sd).expect("a positive standard deviation");
    let mut sorted = x.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            let f = normal.cdf(v);
            (f - i as f64 / n).max((i + 1) as f64 / n - f)
        })
        .fold(0.0, f64::max)
}

/// The simulated null distribution of [`ks_fitted`] for samples of one size.
#[derive(Debug, Clone, PartialEq)]
pub struct LillieforsNull {
    n: usize,
    sorted: Vec<f64>,
}

impl LillieforsNull {
    /// `sims` standard normal samples of `n` values, from seed `seed`.
    ///
    /// # Panics
    /// If `n < 3`.
    pub fn simulate(n: usize, sims: usize, seed: u64) -> Self {
        assert!(n >= 3, "a normality test needs at least 3 values");
        // Consecutive samples of one stream: a stream per simulation would cost a jump
        // each, and jumps to far substreams are not free (8 s for 20 000).
        let mut stream = WhiteRoad::new(1.0).expect("a unit sigma").white_stream(seed, 0);
        let mut buf = vec![0.0; n];
        let mut sorted: Vec<f64> = (0..sims)
            .map(|_| {
                stream.fill(&mut buf);
                ks_fitted(&buf)
            })
            .collect();
        sorted.sort_by(f64::total_cmp);
        Self { n, sorted }
    }

    /// The test of `x` (of the null's size) against this null.
    ///
    /// # Panics
    /// If `x` has another size or zero spread.
    pub fn test(&self, x: &[f64]) -> Lilliefors {
        assert_eq!(x.len(), self.n, "the null was simulated for another sample size");
        let statistic = ks_fitted(x);
        let below = self.sorted.partition_point(|&d| d < statistic);
        let exceed = self.sorted.len() - below;
        Lilliefors { statistic, p_value: (exceed + 1) as f64 / (self.sorted.len() + 1) as f64 }
    }
}

/// Lilliefors-corrected KS test of `x` for normality, with `sims` simulated null samples
/// from seed `seed`.
///
/// # Panics
/// If `x` has fewer than 3 values or zero spread.
pub fn lilliefors(x: &[f64], sims: usize, seed: u64) -> Lilliefors {
    LillieforsNull::simulate(x.len(), sims, seed).test(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Lilliefors' published 5 % critical value for n = 30 is 0.161 (asymptotically
    /// 0.886 / √n = 0.162); the simulated null's 95th percentile must agree within its
    /// Monte Carlo error.
    #[test]
    fn simulated_null_matches_the_published_critical_value() {
        let d = LillieforsNull::simulate(30, 4000, 99).sorted;
        let q95 = d[(0.95 * d.len() as f64) as usize];
        assert!((q95 - 0.161).abs() < 0.006, "{q95}");
    }

    /// Normal samples pass about as often as the level says; exponential samples of 60
    /// (the study's repetition count) are rejected.
    #[test]
    fn detects_non_normal_samples() {
        let road = WhiteRoad::new(1.0).unwrap();
        let mut normal = vec![0.0; 60];
        let mut rejected = 0;
        for i in 0..20 {
            road.white_stream(7, i).fill(&mut normal);
            if lilliefors(&normal, 300, 1).p_value < 0.05 {
                rejected += 1;
            }
        }
        // Binomial(20, 0.05): P(X ≥ 6) < 0.003.
        assert!(rejected < 6, "{rejected} of 20 normal samples rejected");
        let mut u = vec![0.0; 120];
        road.white_stream(8, 0).fill(&mut u);
        // -ln(Φ(z)) of a normal z is exponential-like: strongly skewed.
        let std = Normal::new(0.0, 1.0).unwrap();
        let expo: Vec<f64> = u.iter().take(60).map(|&z| -std.cdf(z).ln()).collect();
        assert!(lilliefors(&expo, 300, 1).p_value < 0.01);
    }
}
