//! Spectral estimation for sampled signals.
//!
//! # Conventions
//! - Signals are real, sampled every `dt` seconds.
//! - Spectra are **one-sided** and **per rad/s**: a PSD `G(w)` integrates over
//!   `w ∈ [0, π/dt]` (rad/s) to the signal's mean square. For discrete white noise of
//!   variance σ², `G = σ² dt / π`.
//! - Frequencies are given both in rad/s (`w`) and Hz (`hz`).
//! - FFTs are unnormalised (RustFFT); the scaling is applied here: for a segment of `L`
//!   samples with window `v` and `U = Σ v² / L`, `G(w_k) = 2 dt |X_k|² / (2π L U)` for
//!   `0 < k < L/2` (the DC and Nyquist bins are not doubled).
//! - A cross-spectrum `G_zx` is `conj(Z) X`, so a transfer estimate `G_zx / G_zz` runs
//!   from `z` (input) to `x` (output), with `e^{−j w t}` phase convention: a delay `d`
//!   has phase `−w d`.
//!
//! # Contents
//! - [`Welch`]: auto- and cross-spectra ([`Spectrum`]); [`Spectrum::accumulate`]
//!   averages runs segment-weighted.
//! - [`TransferEstimate`], [`Transfer`]: the H1 transfer estimate and coherence, band
//!   integrals of `|H|²` and peaks.
//! - [`PaperEstimate`], [`Smoothed`]: the published study's full-record FFT-ratio
//!   estimator and its smoothed magnitude, kept for comparison.
//! - [`real_pair_dft`]: the unnormalised DFTs of two real records from one complex FFT.
//! - [`DecimatorDesign`], [`Decimator`]: anti-alias filtering and downsampling by an
//!   integer factor, streaming, bit-identical whatever the block size and instruction set.
//! - [`Weighting`], [`DigitalWeighting`]: ISO 2631-1 `Wk`, continuous and as streaming biquads.
//!
//! The crate knows nothing about suspensions.

mod bins;
mod decimate;
mod error;
mod fft;
mod fir;
mod paper;
mod spectrum;
#[cfg(test)]
mod testsignal;
mod transfer;
mod weighting;
mod welch;

pub use decimate::{Decimator, DecimatorDesign, MAX_FACTOR};
pub use error::SpectralError;
pub use fft::real_pair_dft;
pub use paper::{PaperEstimate, Smoothed};
pub use spectrum::Spectrum;
pub use transfer::{Transfer, TransferEstimate};
pub use weighting::{DigitalWeighting, Weighting, WeightingState, WeightingStateSpace};
pub use welch::{Welch, Window};
