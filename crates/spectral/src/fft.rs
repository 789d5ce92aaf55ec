//! Forward FFTs with plans cached per thread, and unnormalised whole-record DFTs of real
//! signals.

use std::sync::Arc;

use num_complex::Complex64;
use rustfft::{Fft, FftPlanner};

thread_local! {
    // rustfft's planner keeps every plan it made; one per thread avoids a lock.
    static PLANNER: std::cell::RefCell<FftPlanner<f64>> = std::cell::RefCell::new(FftPlanner::new());
}

/// The forward plan for `len` points, made once per thread.
pub(crate) fn forward(len: usize) -> Arc<dyn Fft<f64>> {
    PLANNER.with(|p| p.borrow_mut().plan_fft_forward(len))
}

/// Unnormalised DFTs `X_k = Σ_n x_n e^{−2πjkn/N}` of two real records of one length `N`,
/// bins `k = 0..=N/2`, from one complex FFT of `x + j y`:
/// `X_k = (c_k + conj(c_{N−k})) / 2`, `Y_k = (c_k − conj(c_{N−k})) / (2j)`.
///
/// # Panics
/// If the records differ in length or are empty.
pub fn real_pair_dft(x: &[f64], y: &[f64]) -> (Vec<Complex64>, Vec<Complex64>) {
    assert_eq!(x.len(), y.len(), "records of one length");
    assert!(!x.is_empty(), "a record of at least one sample");
    let n = x.len();
    let mut c: Vec<Complex64> = x.iter().zip(y).map(|(&a, &b)| Complex64::new(a, b)).collect();
    forward(n).process(&mut c);
    (0..=n / 2)
        .map(|k| {
            let (a, m) = (c[k], c[(n - k) % n].conj());
            (0.5 * (a + m), Complex64::new(0.0, -0.5) * (a - m))
        })
        .unzip()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against the DFT's definition, summed directly, on an odd and an even length.
    #[test]
    fn pair_split_equals_direct_sums() {
        for n in [9usize, 16] {
            let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin() + 0.1 * i as f64).collect();
            let y: Vec<f64> = (0..n).map(|i| (i as f64 * 1.9).cos() - 0.3).collect();
            let (xf, yf) = real_pair_dft(&x, &y);
            assert_eq!(xf.len(), n / 2 + 1);
            for k in 0..=n / 2 {
                let dft = |v: &[f64]| -> Complex64 {
                    v.iter()
                        .enumerate()
                        .map(|(i, &s)| {
                            let ph = -2.0 * std::f64::consts::PI * (k * i) as f64 / n as f64;
                            s * Complex64::from_polar(1.0, ph)
                        })
                        .sum()
                };
                assert!((xf[k] - dft(&x)).norm() < 1e-12, "x bin {k} of {n}");
                assert!((yf[k] - dft(&y)).norm() < 1e-12, "y bin {k} of {n}");
            }
        }
    }
}
