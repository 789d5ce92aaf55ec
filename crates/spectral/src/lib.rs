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
//!
//! The crate knows nothing about suspensions.

mod welch;

pub use welch::{SpectralError, Spectrum, Welch, Window};
