use std::f64::consts::PI;

use num_complex::Complex64;

use crate::bins;
use crate::error::{SpectralError, check_same_dw};
use crate::spectrum::Spectrum;
use crate::welch::Welch;

/// The H1 transfer estimator `H = G_zx / G_zz` from an input `z` to an output `x`.
///
/// H1 is unbiased by noise on the output that is uncorrelated with the input (it only
/// lowers the coherence), which is why it is the estimator for a response to a
/// recorded input. To combine runs, accumulate each spectrum with
/// [`Spectrum::accumulate`] (from [`Welch::spectra`]) and call
/// [`TransferEstimate::from_spectra`] once on the sums: that averages all segments of all
/// runs before dividing, rather than averaging per-run ratios.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TransferEstimate;

/// A transfer-function estimate on the bins `w_k = k dw`, `k = 0..=L/2`.
#[derive(Debug, Clone, PartialEq)]
pub struct Transfer {
    /// Bin spacing in rad/s.
    pub dw: f64,
    /// `H(w_k) = G_zx / G_zz`. NaN where `G_zz = 0`.
    pub h: Vec<Complex64>,
    /// Magnitude-squared coherence `|G_zx|² / (G_zz G_xx)`, in [0, 1]. NaN where a PSD is 0.
    pub coherence: Vec<f64>,
    /// Number of segments averaged.
    pub segments: usize,
}

impl TransferEstimate {
    /// `H` and the coherence from the three one-sided spectra of an input `z` and output
    /// `x`, with `gzx = conj(Z) X` as [`Welch::csd`]`(z, x)` gives it.
    ///
    /// # Errors
    /// [`SpectralError::Mismatch`] naming `dw`, `bins` or `segments` when the spectra were
    /// not taken on the same bins from the same segments.
    pub fn from_spectra(
        gzz: &Spectrum<f64>,
        gzx: &Spectrum<Complex64>,
        gxx: &Spectrum<f64>,
    ) -> Result<Transfer, SpectralError> {
        for (dw, len, segments) in
            [(gzx.dw, gzx.values.len(), gzx.segments), (gxx.dw, gxx.values.len(), gxx.segments)]
        {
            check_same_dw(gzz.dw, dw)?;
            if len != gzz.values.len() {
                return Err(SpectralError::Mismatch {
                    field: "bins",
                    left: gzz.values.len() as f64,
                    right: len as f64,
                });
            }
            if segments != gzz.segments {
                return Err(SpectralError::Mismatch {
                    field: "segments",
                    left: gzz.segments as f64,
                    right: segments as f64,
                });
            }
        }
        let h = gzx.values.iter().zip(&gzz.values).map(|(c, &g)| c / g).collect();
        let coherence = gzz
            .values
            .iter()
            .zip(&gzx.values)
            .zip(&gxx.values)
            .map(|((&zz, c), &xx)| c.norm_sqr() / (zz * xx))
            .collect();
        Ok(Transfer { dw: gzz.dw, h, coherence, segments: gzz.segments })
    }
}

impl Welch {
    /// H1 transfer estimate from input `z` to output `x` of one record.
    ///
    /// # Errors
    /// As [`Welch::csd`].
    pub fn transfer(&self, z: &[f64], x: &[f64], dt: f64) -> Result<Transfer, SpectralError> {
        let (gzz, gzx, gxx) = self.spectra(z, x, dt)?;
        TransferEstimate::from_spectra(&gzz, &gzx, &gxx)
    }
}

impl Transfer {
    /// Angular frequency of bin `k`, rad/s.
    pub fn w(&self, k: usize) -> f64 {
        self.dw * k as f64
    }

    /// Frequency of bin `k`, Hz.
    pub fn hz(&self, k: usize) -> f64 {
        self.w(k) / (2.0 * PI)
    }

    /// `∫₀^{w_max} |H|² dw` by the trapezoid rule over the bins (the last partial
    /// interval interpolated linearly; the integral stops at the last bin).
    ///
    /// `h_dc = Some(|H(0)|)` replaces the DC bin. Welch's DC bin is the poorest in the
    /// estimate: the window's main lobe there straddles zero, so it averages the
    /// response over `±2 dw` of both signs of frequency, it absorbs each segment's mean
    /// (a random offset for a mean-free process, a bias for a drifting one), and it has
    /// half the degrees of freedom of the other bins. A low-pass whose corner is a few
    /// bins from DC has much of its `∫|H|²` there, so when the static gain is known (a
    /// transmissibility of 1 at DC, say), pass it.
    pub fn band_integral_sq(&self, w_max: f64, h_dc: Option<f64>) -> f64 {
        self.band_integral_of(w_max, h_dc, |c| c.norm_sqr())
    }

    /// As [`Transfer::band_integral_sq`] for `∫₀^{w_max} f(H) dw`, with `f(H)` a squared
    /// magnitude of a function of `H` (`|H − 1|²`, say) and `h_dc` that function's
    /// magnitude at DC.
    pub fn band_integral_of(
        &self,
        w_max: f64,
        h_dc: Option<f64>,
        f: impl Fn(Complex64) -> f64,
    ) -> f64 {
        let mut v: Vec<f64> = self.h.iter().map(|&c| f(c)).collect();
        if let (Some(h0), Some(v0)) = (h_dc, v.first_mut()) {
            *v0 = h0 * h0;
        }
        bins::trapezoid(&v, self.dw, w_max)
    }

    /// Largest `f(H)` over the bins with `w_min ≤ w_k ≤ w_max` (rad/s), refined by the
    /// parabola through the three bins around it (value against `w`). Returns
    /// `(value, w)` with `w` in rad/s; `(NaN, NaN)` if no bin lies in the range. When the
    /// largest bin in range is not a local maximum (the range cuts a slope) it is
    /// returned unrefined.
    pub fn peak(&self, w_min: f64, w_max: f64, f: impl Fn(Complex64) -> f64) -> (f64, f64) {
        let v: Vec<f64> = self.h.iter().map(|&c| f(c)).collect();
        bins::peak(&v, self.dw, w_min, w_max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bins;
    use crate::testsignal::{first_order, gaussian, mean_se, resonator};

    const DT: f64 = 0.01;

    fn impulse(filter: impl Fn(&[f64]) -> Vec<f64>, len: usize) -> Vec<f64> {
        let mut delta = vec![0.0; len];
        delta[0] = 1.0;
        filter(&delta)
    }

    /// Frequency response of impulse response `h` at `w` (rad/s), `e^{−j w t}` convention.
    fn response(h: &[f64], w: f64) -> Complex64 {
        h.iter().enumerate().map(|(d, &v)| v * Complex64::from_polar(1.0, -w * DT * d as f64)).sum()
    }

    /// The expectation of the Hann–Welch H1 estimate for white input through a filter of
    /// impulse response `h`, bin by bin: `E[conj(Z) X] / E[|Z|²] = Σ_d h_d ρ(d) e^{−jΩd}`
    /// with `ρ(d) = Σ_n v_n v_{n+d} / Σ_n v_n²` the window's lag product. This is the
    /// estimate's leakage bias in closed form, so a test can compare the estimate with
    /// its own expectation (to the standard error) and that with the exact `H`.
    fn expected_h1(h: &[f64], l: usize) -> Vec<Complex64> {
        let v: Vec<f64> =
            (0..l).map(|i| 0.5 - 0.5 * (2.0 * PI * i as f64 / l as f64).cos()).collect();
        let r0: f64 = v.iter().map(|x| x * x).sum();
        let g: Vec<f64> = (0..l.min(h.len()))
            .map(|d| h[d] * (0..l - d).map(|n| v[n] * v[n + d]).sum::<f64>() / r0)
            .collect();
        (0..=l / 2)
            .map(|k| {
                let om = 2.0 * PI * k as f64 / l as f64;
                g.iter()
                    .enumerate()
                    .map(|(d, &x)| x * Complex64::from_polar(1.0, -om * d as f64))
                    .sum()
            })
            .collect()
    }

    /// `|H''(w)|` by central differences of step `dw`.
    fn curvature(h: &[f64], w: f64, dw: f64) -> f64 {
        ((response(h, w + dw) - 2.0 * response(h, w) + response(h, w - dw)) / (dw * dw)).norm()
    }

    struct Chunked {
        full: Transfer,
        chunks: Vec<Transfer>,
    }

    /// The estimate of the whole record and of 20 independent sub-records, whose scatter
    /// gives the standard errors.
    fn estimate(z: &[f64], x: &[f64], welch: &Welch) -> Chunked {
        let n = z.len() / 20;
        Chunked {
            full: welch.transfer(z, x, DT).unwrap(),
            chunks: z
                .chunks_exact(n)
                .zip(x.chunks_exact(n))
                .map(|(a, b)| welch.transfer(a, b, DT).unwrap())
                .collect(),
        }
    }

    fn stat(chunks: &[Transfer], f: impl Fn(&Transfer) -> f64) -> (f64, f64) {
        mean_se(&chunks.iter().map(f).collect::<Vec<_>>())
    }

    const A: f64 = 0.9;
    const L: usize = 1024;

    fn first_order_case(noise: f64) -> (Chunked, Vec<f64>) {
        let z = gaussian(2_000_000, 2024);
        let mut x = first_order(&z, A);
        if noise > 0.0 {
            for (v, e) in x.iter_mut().zip(gaussian(z.len(), 99)) {
                *v += noise * e;
            }
        }
        let welch = Welch { segment_len: L, ..Welch::default() };
        (estimate(&z, &x, &welch), impulse(|s| first_order(s, A), 400))
    }

    /// H1 for the first-order low-pass: the estimate equals its expectation within 5
    /// standard errors (from 20 sub-records), and the expectation differs from the exact
    /// `H` by the leading leakage term `H'' dw² / 6` (the Hann periodogram kernel has a
    /// second moment of 1/3 bin²), allowed twice over for the higher terms.
    #[test]
    fn h1_matches_the_first_order_filter() {
        let (est, h) = first_order_case(0.0);
        let expected = expected_h1(&h, L);
        let dw = est.full.dw;
        for k in [1, 3, 10, 30, 100, 300, 511] {
            let (re, se_re) = stat(&est.chunks, |t| t.h[k].re);
            let (im, se_im) = stat(&est.chunks, |t| t.h[k].im);
            let e = expected[k];
            assert!((re - e.re).abs() <= 5.0 * se_re, "k={k}: re {re} ± {se_re} vs {}", e.re);
            assert!((im - e.im).abs() <= 5.0 * se_im, "k={k}: im {im} ± {se_im} vs {}", e.im);
            let exact = response(&h, est.full.w(k));
            let bias = 2.0 * curvature(&h, est.full.w(k), dw) * dw * dw / 6.0;
            assert!((e - exact).norm() <= bias, "k={k}: {e} vs {exact}, bound {bias:e}");
            assert!((est.full.h[k] - exact).norm() <= bias + 5.0 * se_re.hypot(se_im));
        }
    }

    /// Noise-free, the coherence falls short of 1 only by leakage, `1 − γ² ≈
    /// |H'/H|² dw² / 3` (the kernel's variance of `H` over `|H|²`), allowed twice over.
    /// With independent output noise of variance `σ_n²` (input variance 1) it is
    /// `|H|² / (|H|² + σ_n²)`; band means over 20 sub-records must match within 5
    /// standard errors plus the estimator's bias `(1 − γ²)² / n` (with `n` taken as half
    /// the segments, for their overlap) and the leakage allowance. H1 stays unbiased.
    #[test]
    fn coherence_is_one_without_noise_and_s_over_s_plus_n_with_it() {
        let (clean, h) = first_order_case(0.0);
        let dw = clean.full.dw;
        let leak = |k: usize| {
            let w = clean.full.w(k);
            let d = (response(&h, w + 0.5 * dw) - response(&h, w - 0.5 * dw)) / dw;
            2.0 * (d / response(&h, w)).norm_sqr() * dw * dw / 3.0
        };
        let worst = (0..=L / 2).map(leak).fold(0.0, f64::max);
        let lowest = clean.full.coherence.iter().copied().fold(1.0, f64::min);
        assert!(1.0 - lowest <= worst && lowest <= 1.0 + 1e-12, "{lowest} vs 1 − {worst:e}");

        let sn = 0.3;
        let (noisy, _) = first_order_case(sn);
        let n_eff = noisy.chunks[0].segments as f64 / 2.0;
        let model = |k: usize| {
            let s = response(&h, noisy.full.w(k)).norm_sqr();
            s / (s + sn * sn)
        };
        for band in [(1, 10), (10, 50), (50, 200), (200, 512)] {
            let (m, se) = stat(&noisy.chunks, |t| {
                (band.0..band.1).map(|k| t.coherence[k] - model(k)).sum::<f64>()
                    / (band.1 - band.0) as f64
            });
            let bias = (band.0..band.1)
                .map(|k| (1.0 - model(k)).powi(2) / n_eff + leak(k))
                .fold(0.0, f64::max);
            assert!(m.abs() <= 5.0 * se + bias, "band {band:?}: {m} ± {se}, bias {bias:e}");
        }
        let expected = expected_h1(&h, L);
        for k in [2, 20, 200] {
            let (re, se) = stat(&noisy.chunks, |t| t.h[k].re);
            assert!((re - expected[k].re).abs() <= 5.0 * se, "k={k}: {re} ± {se}");
        }
    }

    /// `∫₀^{w_max} |H|²` of the first-order low-pass in closed form:
    /// `2(1 − a) / ((1 + a) dt) · atan((1 + a)/(1 − a) · tan(w_max dt / 2))`.
    /// The estimate (DC bin set to the known `|H(0)| = 1`) equals the trapezoid of its
    /// expectation `|E Ĥ|²` within 5 standard errors; that expectation is within 0.5 % of
    /// the closed form (leakage plus the trapezoid rule).
    #[test]
    fn band_integral_sq_matches_the_closed_form() {
        let (est, h) = first_order_case(0.0);
        let expected = expected_h1(&h, L);
        let dw = est.full.dw;
        let mut e2: Vec<f64> = expected.iter().map(|c| c.norm_sqr()).collect();
        e2[0] = 1.0;
        for frac in [0.2, 0.5, 1.0] {
            let w_max = frac * PI / DT;
            let exact = 2.0 * (1.0 - A) / ((1.0 + A) * DT)
                * ((1.0 + A) / (1.0 - A) * (0.5 * w_max * DT).tan()).atan();
            let (m, se) = stat(&est.chunks, |t| t.band_integral_sq(w_max, Some(1.0)));
            let want = bins::trapezoid(&e2, dw, w_max);
            assert!((m - want).abs() <= 5.0 * se, "{frac}: {m} ± {se} vs {want}");
            assert!((want / exact - 1.0).abs() < 5e-3, "{frac}: {want} vs {exact}");
            let dc = est.full.h[0].norm_sqr() - 1.0;
            let moved = est.full.band_integral_sq(w_max, None)
                - est.full.band_integral_sq(w_max, Some(1.0));
            assert!((moved - 0.5 * dw * dc).abs() <= 1e-12 * exact);
        }
    }

    /// The resonator `x_n = 2r cos θ x_{n−1} − r² x_{n−2} + z_n` peaks where
    /// `cos(w dt) = (1 + r²) cos θ / (2r)`, at `1/|1 − 2r cos θ e^{−jw dt} + r² e^{−2jw dt}|`.
    /// The refined peak of the estimate equals the refined peak of the estimate's
    /// expectation within 5 standard errors (20 sub-records). That expectation is below
    /// the closed form by the leakage `|H''| dw² / 6` (allowed twice over; with the peak's
    /// half-width σ = (1 − r)/dt it is `dw²/(3σ²)`, 0.2 % here) and sits within 0.05 bins
    /// of the true frequency: the kernel is symmetric and the peak nearly so, the
    /// asymmetry from the mirror pole being of relative order `σ / w₀`.
    #[test]
    fn peak_finds_the_resonance() {
        let (r, theta, l) = (0.98, 0.4, 4096);
        let z = gaussian(2_000_000, 31);
        let x = resonator(&z, r, theta);
        let est = estimate(&z, &x, &Welch { segment_len: l, ..Welch::default() });
        let h = impulse(|s| resonator(s, r, theta), 3000);
        let w0 = ((1.0 + r * r) * theta.cos() / (2.0 * r)).acos() / DT;
        let p0 = 1.0
            / (Complex64::new(1.0, 0.0)
                - 2.0 * r * theta.cos() * Complex64::from_polar(1.0, -w0 * DT)
                + r * r * Complex64::from_polar(1.0, -2.0 * w0 * DT))
            .norm();
        let (lo, hi) = (0.2 / DT, 0.6 / DT);
        let expected: Vec<f64> = expected_h1(&h, l).iter().map(|c| c.norm()).collect();
        let (pe, we) = bins::peak(&expected, est.full.dw, lo, hi);
        let (pm, se_p) = stat(&est.chunks, |t| t.peak(lo, hi, |c| c.norm()).0);
        let (wm, se_w) = stat(&est.chunks, |t| t.peak(lo, hi, |c| c.norm()).1);
        assert!((pm - pe).abs() <= 5.0 * se_p, "peak {pm} ± {se_p} vs {pe}");
        assert!((wm - we).abs() <= 5.0 * se_w, "at {wm} ± {se_w} vs {we}");
        let dw = est.full.dw;
        let leakage = 2.0 * curvature(&h, w0, dw) * dw * dw / 6.0;
        assert!((pe - p0).abs() <= leakage, "{pe} vs {p0}, bound {leakage}");
        assert!((we - w0).abs() < 0.05 * dw, "{we} vs {w0}");
        // The whole record's standard error is about that of the mean of its 20 parts.
        let (pf, wf) = est.full.peak(lo, hi, |c| c.norm());
        assert!((pf - pe).abs() <= 5.0 * se_p && (wf - we).abs() <= 5.0 * se_w, "{pf} at {wf}");
    }

    #[test]
    fn mismatched_spectra_are_named() {
        let welch = Welch { segment_len: 64, ..Welch::default() };
        let z = gaussian(1000, 1);
        let (gzz, gzx, gxx) = welch.spectra(&z, &z, DT).unwrap();
        let other = Welch { segment_len: 32, ..welch }.psd(&z, DT).unwrap();
        let err = TransferEstimate::from_spectra(&gzz, &gzx, &other).unwrap_err();
        assert!(err.to_string().contains("`dw`"), "{err}");
        let mut more = gxx.clone();
        more.accumulate(&gxx).unwrap();
        let err = TransferEstimate::from_spectra(&gzz, &gzx, &more).unwrap_err();
        assert!(err.to_string().contains("`segments`"), "{err}");
        let t = TransferEstimate::from_spectra(&gzz, &gzx, &gxx).unwrap();
        assert!(t.h.iter().all(|c| (c - 1.0).norm() < 1e-12));
        assert!((t.hz(3) - t.w(3) / (2.0 * PI)).abs() < 1e-15);
    }
}
