//! Deterministic test signals, so the tests need no RNG crate.

use std::f64::consts::PI;

/// N(0,1) samples from a small LCG + Box–Muller (one normal per pair of uniforms).
pub(crate) fn gaussian(n: usize, mut state: u64) -> Vec<f64> {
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

/// Mean and standard error of the mean of independent replicates.
pub(crate) fn mean_se(r: &[f64]) -> (f64, f64) {
    let n = r.len() as f64;
    let m = r.iter().sum::<f64>() / n;
    let sd = (r.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    (m, sd / n.sqrt())
}

/// `x_n = a x_{n−1} + (1 − a) z_n`, from rest.
pub(crate) fn first_order(z: &[f64], a: f64) -> Vec<f64> {
    let mut prev = 0.0;
    z.iter()
        .map(|&v| {
            prev = a * prev + (1.0 - a) * v;
            prev
        })
        .collect()
}

/// `x_n = 2r cos θ x_{n−1} − r² x_{n−2} + z_n`, from rest.
pub(crate) fn resonator(z: &[f64], r: f64, theta: f64) -> Vec<f64> {
    let (a1, a2) = (2.0 * r * theta.cos(), -r * r);
    let (mut x1, mut x2) = (0.0, 0.0);
    z.iter()
        .map(|&v| {
            let x = a1 * x1 + a2 * x2 + v;
            (x2, x1) = (x1, x);
            x
        })
        .collect()
}
