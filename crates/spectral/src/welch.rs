use std::f64::consts::PI;
use std::sync::Arc;

use num_complex::Complex64;
use rustfft::{Fft, FftPlanner};
use thiserror::Error;

/// Why a spectrum could not be estimated.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SpectralError {
    /// The record is shorter than one segment.
    #[error("record of {len} samples is shorter than one segment of {segment_len}")]
    TooShort {
        /// Samples in the record.
        len: usize,
        /// Samples per segment.
        segment_len: usize,
    },
    /// A parameter is out of range.
    #[error("`{field}` = {value} is out of range: {allowed}")]
    InvalidParameter {
        /// The parameter's name.
        field: &'static str,
        /// The rejected value.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
    /// Two records of different lengths were given for a cross-spectrum.
    #[error("records differ in length: {0} and {1}")]
    LengthMismatch(usize, usize),
}

/// Taper applied to each segment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Window {
    /// Periodic Hann window. Low leakage; the usual choice.
    #[default]
    Hann,
    /// No taper.
    Rectangular,
}

/// Welch's averaged, windowed periodogram.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Welch {
    /// Samples per segment. By default, 4096.
    pub segment_len: usize,
    /// Fraction of a segment shared with the next, in [0, 1). By default, 0.5.
    pub overlap: f64,
    /// Segment taper. By default, [`Window::Hann`].
    pub window: Window,
}

impl Default for Welch {
    fn default() -> Self {
        Self { segment_len: 4096, overlap: 0.5, window: Window::Hann }
    }
}

/// A one-sided spectrum per rad/s on the bins `w_k = 2π k / (L dt)`, `k = 0..=L/2`.
#[derive(Debug, Clone, PartialEq)]
pub struct Spectrum<T> {
    /// Bin spacing in rad/s.
    pub dw: f64,
    /// Spectral values, one per bin.
    pub values: Vec<T>,
    /// Number of segments averaged.
    pub segments: usize,
}

impl<T: Copy> Spectrum<T> {
    /// Angular frequency of bin `k`, rad/s.
    pub fn w(&self, k: usize) -> f64 {
        self.dw * k as f64
    }
    /// Frequency of bin `k`, Hz.
    pub fn hz(&self, k: usize) -> f64 {
        self.w(k) / (2.0 * PI)
    }
}

impl Spectrum<f64> {
    /// `∫ G dw` over the bins, trapezoid-free rectangle rule (the periodogram's own
    /// Parseval sum): the mean square the spectrum accounts for.
    pub fn integral(&self) -> f64 {
        self.values.iter().sum::<f64>() * self.dw
    }
}

impl Welch {
    fn check(&self) -> Result<(), SpectralError> {
        if self.segment_len < 2 {
            return Err(SpectralError::InvalidParameter {
                field: "segment_len",
                value: self.segment_len as f64,
                allowed: "must be at least 2",
            });
        }
        if !(0.0..1.0).contains(&self.overlap) {
            return Err(SpectralError::InvalidParameter {
                field: "overlap",
                value: self.overlap,
                allowed: "must be in [0, 1)",
            });
        }
        Ok(())
    }

    fn window_values(&self) -> Vec<f64> {
        let l = self.segment_len;
        match self.window {
            Window::Hann => {
                (0..l).map(|i| 0.5 - 0.5 * (2.0 * PI * i as f64 / l as f64).cos()).collect()
            }
            Window::Rectangular => vec![1.0; l],
        }
    }

    fn hop(&self) -> usize {
        (((1.0 - self.overlap) * self.segment_len as f64).round() as usize).max(1)
    }

    /// One-sided auto-spectrum of `x` (per rad/s).
    ///
    /// # Errors
    /// [`SpectralError::TooShort`] when `x` holds less than one segment.
    pub fn psd(&self, x: &[f64], dt: f64) -> Result<Spectrum<f64>, SpectralError> {
        let s = self.csd(x, x, dt)?;
        Ok(Spectrum {
            dw: s.dw,
            values: s.values.iter().map(|c| c.re).collect(),
            segments: s.segments,
        })
    }

    /// One-sided cross-spectrum `G_xy = conj(X) Y` scaling (per rad/s).
    ///
    /// # Errors
    /// [`SpectralError::TooShort`] or [`SpectralError::LengthMismatch`].
    pub fn csd(&self, x: &[f64], y: &[f64], dt: f64) -> Result<Spectrum<Complex64>, SpectralError> {
        self.check()?;
        if x.len() != y.len() {
            return Err(SpectralError::LengthMismatch(x.len(), y.len()));
        }
        let l = self.segment_len;
        if x.len() < l {
            return Err(SpectralError::TooShort { len: x.len(), segment_len: l });
        }
        let win = self.window_values();
        let u = win.iter().map(|v| v * v).sum::<f64>() / l as f64;
        let fft: Arc<dyn Fft<f64>> = FftPlanner::new().plan_fft_forward(l);
        let nb = l / 2 + 1;
        let mut acc = vec![Complex64::new(0.0, 0.0); nb];
        let (mut bx, mut by) = (vec![Complex64::default(); l], vec![Complex64::default(); l]);
        let same = std::ptr::eq(x, y);
        let hop = self.hop();
        let mut segments = 0;
        let mut start = 0;
        while start + l <= x.len() {
            for i in 0..l {
                bx[i] = Complex64::new(x[start + i] * win[i], 0.0);
            }
            fft.process(&mut bx);
            if !same {
                for i in 0..l {
                    by[i] = Complex64::new(y[start + i] * win[i], 0.0);
                }
                fft.process(&mut by);
            }
            let yy = if same { &bx } else { &by };
            for k in 0..nb {
                acc[k] += bx[k].conj() * yy[k];
            }
            segments += 1;
            start += hop;
        }
        let scale = dt / (PI * l as f64 * u * segments as f64);
        let values = acc
            .iter()
            .enumerate()
            .map(|(k, a)| {
                let edge = k == 0 || (l.is_multiple_of(2) && k == l / 2);
                a * if edge { 0.5 * scale } else { scale }
            })
            .collect();
        Ok(Spectrum { dw: 2.0 * PI / (l as f64 * dt), values, segments })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic N(0,1) samples from a small LCG + Box–Muller, so these tests need no
    /// RNG crate.
    fn gaussian(n: usize, mut state: u64) -> Vec<f64> {
        let mut next = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| {
                let (a, b) = (next(), next());
                (-2.0 * a.ln()).sqrt() * (2.0 * PI * b).cos()
            })
            .collect()
    }

    /// A sinusoid of amplitude A has mean square A²/2; Welch's Parseval sum recovers it
    /// and the peak sits in the bin of its frequency.
    #[test]
    fn sinusoid_power_and_frequency() {
        let dt = 1e-3;
        let (amp, f0) = (3.0, 50.0);
        let x: Vec<f64> =
            (0..100_000).map(|i| amp * (2.0 * PI * f0 * i as f64 * dt).sin()).collect();
        let s = Welch { segment_len: 1000, ..Welch::default() }.psd(&x, dt).unwrap();
        assert!((s.integral() / (amp * amp / 2.0) - 1.0).abs() < 1e-3, "{}", s.integral());
        let k = (0..s.values.len()).max_by(|&a, &b| s.values[a].total_cmp(&s.values[b])).unwrap();
        assert!((s.hz(k) - f0).abs() < 1e-9);
    }

    /// AR(1) `x_n = a x_{n-1} + e_n` has one-sided PSD `σ² dt / (π |1 − a e^{−jw dt}|²)`.
    /// Averaged over a band of bins the estimate is within 5 standard errors, the
    /// standard error taken from independent sub-records.
    #[test]
    fn ar1_matches_its_analytic_psd() {
        let (a, dt) = (0.9, 0.01);
        let e = gaussian(2_000_000, 42);
        let mut x = vec![0.0; e.len()];
        for i in 1..e.len() {
            x[i] = a * x[i - 1] + e[i];
        }
        let welch = Welch { segment_len: 512, ..Welch::default() };
        let chunks: Vec<Spectrum<f64>> =
            x.chunks(100_000).map(|c| welch.psd(c, dt).unwrap()).collect();
        for band in [(1usize, 8usize), (20, 60), (100, 250)] {
            let ratio = |s: &Spectrum<f64>| {
                (band.0..band.1)
                    .map(|k| {
                        let wd = s.w(k) * dt;
                        let g = dt / (PI * (1.0 + a * a - 2.0 * a * wd.cos()));
                        s.values[k] / g
                    })
                    .sum::<f64>()
                    / (band.1 - band.0) as f64
            };
            let r: Vec<f64> = chunks.iter().map(ratio).collect();
            let m = r.iter().sum::<f64>() / r.len() as f64;
            let sd = (r.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (r.len() - 1) as f64).sqrt();
            let se = sd / (r.len() as f64).sqrt();
            // Hann leakage bias near DC is second order in the PSD curvature: small
            // against the 5 se here except in the lowest bins, which we include anyway.
            assert!((m - 1.0).abs() < 5.0 * se, "band {band:?}: {m} ± {se}");
        }
    }

    #[test]
    fn cross_spectrum_of_a_delay_has_linear_phase() {
        let dt = 1e-3;
        let x = gaussian(200_000, 7);
        let d = 3;
        let y: Vec<f64> = (0..x.len()).map(|i| if i >= d { x[i - d] } else { 0.0 }).collect();
        let s = Welch { segment_len: 1024, ..Welch::default() }.csd(&x, &y, dt).unwrap();
        for k in [10, 100, 300] {
            let want = -(s.w(k) * d as f64 * dt);
            let got = s.values[k].arg();
            let diff = (got - want + PI).rem_euclid(2.0 * PI) - PI;
            assert!(diff.abs() < 0.1, "k={k}: {got} vs {want}");
        }
    }

    #[test]
    fn bad_parameters_are_named() {
        let w = Welch { overlap: 1.0, ..Welch::default() };
        assert!(w.psd(&[0.0; 10_000], 1.0).unwrap_err().to_string().contains("`overlap` = 1"));
        let w = Welch::default();
        assert!(matches!(w.psd(&[0.0; 10], 1.0), Err(SpectralError::TooShort { .. })));
    }
}
