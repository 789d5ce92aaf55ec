use std::f64::consts::PI;
use std::ops::{Add, Mul};

use crate::error::{SpectralError, check_same_dw};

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

impl<T> Spectrum<T>
where
    T: Copy + Add<Output = T> + Mul<f64, Output = T>,
{
    /// Folds `other` into `self` as the segment-weighted mean, so that combining the
    /// spectra of several records (runs) gives the average over all their segments, as
    /// if one Welch estimate had seen them all.
    ///
    /// A spectrum of zero segments carries no information: accumulating into one adopts
    /// `other`, and accumulating one changes nothing. That lets an accumulator start from
    /// `Spectrum { dw: 0.0, values: Vec::new(), segments: 0 }`.
    ///
    /// # Errors
    /// [`SpectralError::Mismatch`] naming `dw` (relative difference above 1e-9) or `bins`.
    pub fn accumulate(&mut self, other: &Spectrum<T>) -> Result<(), SpectralError> {
        if other.segments == 0 {
            return Ok(());
        }
        if self.segments == 0 {
            self.clone_from_other(other);
            return Ok(());
        }
        check_same_dw(self.dw, other.dw)?;
        if self.values.len() != other.values.len() {
            return Err(SpectralError::Mismatch {
                field: "bins",
                left: self.values.len() as f64,
                right: other.values.len() as f64,
            });
        }
        let total = self.segments + other.segments;
        let (a, b) = (self.segments as f64 / total as f64, other.segments as f64 / total as f64);
        for (s, &o) in self.values.iter_mut().zip(&other.values) {
            *s = *s * a + o * b;
        }
        self.segments = total;
        Ok(())
    }

    fn clone_from_other(&mut self, other: &Spectrum<T>) {
        self.dw = other.dw;
        self.values.clear();
        self.values.extend_from_slice(&other.values);
        self.segments = other.segments;
    }
}

impl Spectrum<f64> {
    /// `∫ G dw` over the bins, trapezoid-free rectangle rule (the periodogram's own
    /// Parseval sum): the mean square the spectrum accounts for.
    pub fn integral(&self) -> f64 {
        self.values.iter().sum::<f64>() * self.dw
    }
}
