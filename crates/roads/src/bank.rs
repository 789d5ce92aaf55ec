//! A road of any waviness `w` (MISSION §10) as a bank of independent first-order
//! (Ornstein–Uhlenbeck) processes, whose summed spectrum follows a power law.
//!
//! # The model
//! The ISO 8608 spectrum `Gd(n0) (n/n0)^-w` with the cut-off `n_c` is, per rad/s at speed
//! `V`, `S(ω) = C (ω² + α²)^(−w/2)` with `C = Gd(n0) n0^w (2πV)^(w−1)` and `α = 2π n_c V`
//! (at `w = 2` the first-order road of [`crate::Iso8608Road`]). A power law other than
//! `ω⁻²` has no finite-state realisation; a sum of Lorentzians with poles spread evenly in
//! `log ω` follows one as closely as their density allows:
//! - `w < 2`: the road is `z = Σ u_k`, `u_k' = −p_k u_k + ε_k`, the `ε_k` independent
//!   white noises of intensities `g_k`: `S(ω) = Σ g_k / (π (ω² + p_k²))`, fitted to
//!   `C (ω² + α²)^(−w/2)`; a cut-off `n_c > 0` is needed (the lowest pole is `α`).
//! - `w > 2`: the road's velocity is such a sum, `z' = −α z + Σ u_k`, so
//!   `S(ω) = Σ g_k / (π (ω² + p_k²)) / (ω² + α²)`, the sum fitted to
//!   `C (ω² + α_b²)^(1 − w/2)` with `α_b = α`, or `2π · 0.011 · V` without a cut-off (the
//!   lower end of ISO 8608's range: the velocity's spectrum flattens there, and the
//!   displacement is then a random walk below it, as the `w = 2` road without a cut-off).
//!
//! Poles `p_k = α_b 10^(k/3)` (three per decade) from `α_b` to a decade above
//! [`Bank::FIT_HZ`]; weights `g_k ≥ 0` by non-negative least squares on the relative error
//! over `0 … FIT_HZ` (the multiplicative ISRA iteration, started from the continuous
//! approximation `g_k ∝ p_k^(2−β)`): within 1 % of the formula from 0 to 100 Hz for every
//! allowed `w` and speed (tested), the largest deviation at the cut-off's knee. Above
//! `FIT_HZ` the spectrum falls faster than the power law (a tyre envelopes what is shorter
//! than its contact patch). Every exact value (the PSD formulas, the Lyapunov solutions)
//! is that of this rational road, exactly.
//!
//! # The samples
//! The exact discretisation at `dt = h`, started at rest: `u_k ← φ_k u_k + η_k`,
//! `φ_k = e^{−p_k h}`, `Var η_k = g_k h E(2 p_k h)` with `E(x) = (1 − e^{−x}) / x`; for
//! `w > 2` also `z ← a z + Σ K_k(h) u_k + ζ`, `a = e^{−α h}`, with the kernel
//! `K_k(τ) = ∫₀^τ e^{−α(τ−s)} e^{−p_k s} ds = τ e^{−ατ} φ₁((α − p_k) τ)`,
//! `φ₁(x) = (e^x − 1)/x`, and `Cov(η_k, ζ) = g_k ∫₀^h e^{−p_k τ} K_k(τ) dτ`,
//! `Var ζ = Σ_k g_k ∫₀^h K_k(τ)² dτ` (Gauss–Legendre on pieces no longer than `1/(2 p_k)`:
//! positive integrands, no cancellation). The noise vector is drawn through the
//! covariance's Cholesky factor, an arrow (each `η_k` alone, `ζ` reading all).

use std::f64::consts::PI;

use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::{SampleStream, ShapingFilter, substream};

/// The bank's poles, weights and structure.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Bank {
    /// `p_k`, 1/s, ascending.
    poles: Vec<f64>,
    /// `g_k`, the intensities of the `ε_k`.
    weights: Vec<f64>,
    /// The displacement's own cut-off pole `α` (1/s), read only when `integrated`.
    alpha: f64,
    /// `w > 2`: the bank is the road's velocity.
    integrated: bool,
}

/// The discrete step at one `dt`.
#[derive(Debug, Clone)]
struct Step {
    phi: Vec<f64>,
    /// `sqrt(Var η_k)`.
    d: Vec<f64>,
    /// `K_k(h)`, the displacement's reading of `u_k` (integrated only).
    reads: Vec<f64>,
    /// The Cholesky border `Cov(η_k, ζ) / d_k` (integrated only).
    border: Vec<f64>,
    /// The Cholesky corner `λ` (integrated only).
    corner: f64,
    /// `e^{−α h}`.
    a: f64,
}

/// `(e^x − 1) / x`, 1 at 0.
fn phi1(x: f64) -> f64 {
    if x == 0.0 { 1.0 } else { x.exp_m1() / x }
}

/// `(1 − e^{−x}) / x`, 1 at 0.
fn e1(x: f64) -> f64 {
    phi1(-x)
}

/// `∫₀^h f` by 16-point Gauss–Legendre on `pieces` equal pieces.
fn integrate(f: impl Fn(f64) -> f64, h: f64, pieces: usize) -> f64 {
    // Nodes and weights on [−1, 1] (positive half; symmetric).
    const X: [f64; 8] = [
        0.095_012_509_837_637_44,
        0.281_603_550_779_258_9,
        0.458_016_777_657_227_4,
        0.617_876_244_402_643_8,
        0.755_404_408_355_003,
        0.865_631_202_387_831_8,
        0.944_575_023_073_232_6,
        0.989_400_934_991_649_9,
    ];
    const W: [f64; 8] = [
        0.189_450_610_455_068_5,
        0.182_603_415_044_923_6,
        0.169_156_519_395_002_5,
        0.149_595_988_816_576_7,
        0.124_628_971_255_533_9,
        0.095_158_511_682_492_78,
        0.062_253_523_938_647_89,
        0.027_152_459_411_754_1,
    ];
    let len = h / pieces as f64;
    let mut total = 0.0;
    for i in 0..pieces {
        let mid = (i as f64 + 0.5) * len;
        let half = 0.5 * len;
        for (x, w) in X.iter().zip(W) {
            total += w * half * (f(mid - half * x) + f(mid + half * x));
        }
    }
    total
}

impl Bank {
    /// The fit's upper frequency, Hz.
    pub(crate) const FIT_HZ: f64 = 300.0;
    /// Poles per decade.
    const PER_DECADE: f64 = 3.0;
    /// Decades of poles above `FIT_HZ`.
    const ABOVE: f64 = 1.0;

    /// The bank whose sum follows `level (ω² + α_b²)^(−β/2)` (per rad/s, one-sided), the
    /// road's velocity when `integrated` (then `alpha` is the displacement's cut-off pole).
    pub(crate) fn fit(level: f64, beta: f64, alpha_b: f64, alpha: f64, integrated: bool) -> Self {
        // In x = ω / α_b: Σ g̃_k / (x² + p̃_k²) ≈ (x² + 1)^(−β/2); then
        // g_k = π level α_b^(2−β) g̃_k, p_k = α_b p̃_k.
        let top = 2.0 * PI * Self::FIT_HZ / alpha_b;
        let count = ((top.log10() + Self::ABOVE) * Self::PER_DECADE).ceil() as usize + 1;
        let poles: Vec<f64> = (0..count).map(|k| 10f64.powf(k as f64 / Self::PER_DECADE)).collect();
        let target = |x: f64| (x * x + 1.0).powf(-0.5 * beta);
        // Fit points: 0, then 30 per decade from 0.1 to `top`.
        let n_fit = ((top.log10() + 1.0) * 30.0).ceil() as usize;
        let xs: Vec<f64> = std::iter::once(0.0)
            .chain(
                (0..=n_fit)
                    .map(|i| 10f64.powf(-1.0 + (top.log10() + 1.0) * i as f64 / n_fit as f64)),
            )
            .collect();
        // Rows of relative error: A[i][k] = 1 / ((x_i² + p_k²) T(x_i)), b = 1.
        let rows: Vec<Vec<f64>> = xs
            .iter()
            .map(|&x| poles.iter().map(|&p| 1.0 / ((x * x + p * p) * target(x))).collect())
            .collect();
        let k = poles.len();
        let mut ata = vec![0.0; k * k];
        let mut atb = vec![0.0; k];
        for r in &rows {
            for i in 0..k {
                atb[i] += r[i];
                for j in 0..k {
                    ata[i * k + j] += r[i] * r[j];
                }
            }
        }
        let gamma = 2.0 - beta;
        let spacing = 10f64.powf(1.0 / Self::PER_DECADE).ln();
        let mut g: Vec<f64> = poles
            .iter()
            .map(|&p| p.powf(gamma) * 2.0 * (0.5 * PI * gamma).sin() * spacing / PI)
            .collect();
        for _ in 0..5000 {
            let next: Vec<f64> = (0..k)
                .map(|i| {
                    let ag: f64 = (0..k).map(|j| ata[i * k + j] * g[j]).sum();
                    g[i] * atb[i] / ag
                })
                .collect();
            g = next;
        }
        let scale = PI * level * alpha_b.powf(2.0 - beta);
        Self {
            poles: poles.iter().map(|p| p * alpha_b).collect(),
            weights: g.iter().map(|v| v * scale).collect(),
            alpha,
            integrated,
        }
    }

    /// Number of first-order states in the bank.
    pub(crate) fn len(&self) -> usize {
        self.poles.len()
    }

    /// The road's continuous one-sided PSD per rad/s.
    pub(crate) fn continuous_psd(&self, w: f64) -> f64 {
        let sum: f64 =
            self.poles.iter().zip(&self.weights).map(|(p, g)| g / (PI * (w * w + p * p))).sum();
        if self.integrated { sum / (w * w + self.alpha * self.alpha) } else { sum }
    }

    fn step(&self, h: f64) -> Step {
        let phi = self.poles.iter().map(|p| (-p * h).exp()).collect();
        let var: Vec<f64> =
            self.poles.iter().zip(&self.weights).map(|(p, g)| g * h * e1(2.0 * p * h)).collect();
        let d: Vec<f64> = var.iter().map(|v| v.sqrt()).collect();
        let a = (-self.alpha * h).exp();
        if !self.integrated {
            return Step { phi, d, reads: vec![], border: vec![], corner: 0.0, a };
        }
        let alpha = self.alpha;
        let mut reads = Vec::with_capacity(self.len());
        let mut border = Vec::with_capacity(self.len());
        let mut corner = 0.0;
        for (k, (&p, &g)) in self.poles.iter().zip(&self.weights).enumerate() {
            let kernel = |t: f64| t * (-alpha * t).exp() * phi1((alpha - p) * t);
            let pieces = ((2.0 * p * h).ceil() as usize).clamp(1, 100_000);
            let i1 = integrate(|t| (-p * t).exp() * kernel(t), h, pieces);
            let i2 = integrate(|t| kernel(t).powi(2), h, pieces);
            reads.push(kernel(h));
            border.push(g * i1 / d[k]);
            // Σ_k g_k (I2 − I1² / I0): each term a Cauchy–Schwarz gap, ≥ 1/4 of g I2.
            corner += g * (i2 - i1 * i1 / (h * e1(2.0 * p * h)));
        }
        Step { phi, d, reads, border, corner: corner.max(0.0).sqrt(), a }
    }

    /// The sample sequence's one-sided PSD per rad/s at `dt = h`, `|w| < π/h`.
    pub(crate) fn sample_psd(&self, w: f64, h: f64) -> f64 {
        let s = self.step(h);
        // |q − c|² with q = e^{jwh}: (1 − c)² + 4 c sin²(wh/2).
        let sin2 = (0.5 * w * h).sin().powi(2);
        let gap = |c: f64| (1.0 - c) * (1.0 - c) + 4.0 * c * sin2;
        let (cw, sw) = ((w * h).cos(), (w * h).sin());
        if !self.integrated {
            let sum: f64 = s.phi.iter().zip(&s.d).map(|(f, d)| d * d / gap(*f)).sum();
            return h * sum / PI;
        }
        // Z (q − a) = Σ_k (K_k d_k / (q − φ_k) + l_k) ε_k + λ ε_z.
        let mut sum = s.corner * s.corner;
        for k in 0..self.len() {
            // 1 / (q − φ) = (cos − φ − j sin) / gap(φ).
            let g = gap(s.phi[k]);
            let (re, im) = ((cw - s.phi[k]) / g, -sw / g);
            let c = s.reads[k] * s.d[k];
            let (tr, ti) = (c * re + s.border[k], c * im);
            sum += tr * tr + ti * ti;
        }
        h * sum / (PI * gap(s.a))
    }

    /// The continuous filter: states `u_1 … u_K` (then `z` when integrated), one noise per
    /// `u_k` of unit intensity (`√g_k` in `B`).
    pub(crate) fn continuous(&self) -> ShapingFilter {
        let k = self.len();
        let n = if self.integrated { k + 1 } else { k };
        let mut a = vec![0.0; n * n];
        let mut b = vec![0.0; n * k];
        for i in 0..k {
            a[i * n + i] = -self.poles[i];
            b[i * k + i] = self.weights[i].sqrt();
        }
        let mut c = vec![1.0; k];
        if self.integrated {
            for j in 0..k {
                a[k * n + j] = 1.0;
            }
            a[k * n + k] = -self.alpha;
            c = vec![0.0; n];
            c[k] = 1.0;
        }
        ShapingFilter { a, b, c, d: vec![0.0; k], noise: 1.0 }
    }

    /// The exact discretisation at `dt = h`: `ξ ← Φ ξ + L ε`, `ε` standard normal, one per
    /// state.
    pub(crate) fn discrete(&self, h: f64) -> ShapingFilter {
        let s = self.step(h);
        let k = self.len();
        let n = if self.integrated { k + 1 } else { k };
        let mut a = vec![0.0; n * n];
        let mut b = vec![0.0; n * n];
        for i in 0..k {
            a[i * n + i] = s.phi[i];
            b[i * n + i] = s.d[i];
        }
        let mut c = vec![1.0; k];
        if self.integrated {
            for j in 0..k {
                a[k * n + j] = s.reads[j];
                b[k * n + j] = s.border[j];
            }
            a[k * n + k] = s.a;
            b[k * n + k] = s.corner;
            c = vec![0.0; n];
            c[k] = 1.0;
        }
        ShapingFilter { a, b, c, d: vec![0.0; n], noise: 1.0 }
    }

    /// The sample stream of run `run` for seed `seed` at `dt`, started at rest.
    pub(crate) fn stream(&self, seed: u64, run: u64, dt: f64) -> BankStream {
        let s = self.step(dt);
        BankStream {
            rng: substream(seed, run),
            u: vec![0.0; self.len()],
            z: 0.0,
            step: s,
            integrated: self.integrated,
            e: vec![0.0; self.len()],
        }
    }
}

/// The samples of one realisation of a bank road, in order.
#[derive(Debug, Clone)]
pub struct BankStream {
    rng: Xoshiro256PlusPlus,
    u: Vec<f64>,
    z: f64,
    step: Step,
    integrated: bool,
    e: Vec<f64>,
}

impl SampleStream for BankStream {
    fn fill(&mut self, out: &mut [f64]) {
        let s = &self.step;
        for o in out {
            for e in &mut self.e {
                *e = StandardNormal.sample(&mut self.rng);
            }
            if self.integrated {
                *o = self.z;
                let ez: f64 = StandardNormal.sample(&mut self.rng);
                let mut next = s.a * self.z + s.corner * ez;
                for k in 0..self.u.len() {
                    next += s.reads[k] * self.u[k] + s.border[k] * self.e[k];
                }
                self.z = next;
                for k in 0..self.u.len() {
                    self.u[k] = s.phi[k] * self.u[k] + s.d[k] * self.e[k];
                }
            } else {
                *o = self.u.iter().sum();
                for k in 0..self.u.len() {
                    self.u[k] = s.phi[k] * self.u[k] + s.d[k] * self.e[k];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The quadrature against closed forms where they have no cancellation.
    #[test]
    fn the_quadrature_is_exact_for_exponentials() {
        for (rate, h) in [(3.0, 0.1), (500.0, 1e-3), (0.01, 2.0)] {
            let got =
                integrate(|t: f64| (-rate * t).exp(), h, ((2.0 * rate * h).ceil() as usize).max(1));
            let want = h * e1(rate * h);
            assert!((got / want - 1.0).abs() < 1e-14, "{got} {want}");
        }
    }
}
