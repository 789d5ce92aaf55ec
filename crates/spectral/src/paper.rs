//! The published study's transfer estimator, kept to compare with the study, not for
//! accuracy.

use std::f64::consts::PI;

use crate::bins;
use crate::error::{SpectralError, check_dt};
use crate::fft::real_pair_dft;

/// The study's estimate of `|H|` from input `z` to output `x`: per run, the FFT of the
/// whole record of each (no window, no segments) and the ratio `|X_k / Z_k|`; the
/// ratio's magnitude averaged over the runs; then smoothed along frequency.
///
/// # Why it is only for comparison
/// A full-record ratio has one degree of freedom per bin. Whatever in `X_k` is not
/// `H_k Z_k` — the record-end mismatch (the response's state left at the end of a
/// record that started from rest) and any output not linearly explained by the input —
/// is divided by `Z_k`, whose magnitude is Rayleigh-distributed, so the relative error
/// `u_k` has a tail `P(|u| > t) ∝ t⁻²`: finite mean, unbounded variance. Averaging
/// magnitudes then raises `|H|` by `E|1 + u| − 1 ≈ (c²/4)(ln(1/c²) + 4.2)` for an error
/// of relative variance `c²` — about `τ/n` for the record end of a response with a
/// memory of `τ` samples, `(1 − γ²)/γ²` for unexplained output at coherence `γ²` — and
/// more runs do not reduce it. [`crate::Transfer`] (H1: averaging `G_zx` and `G_zz` over
/// windowed segments before dividing) has neither problem.
///
/// # Smoothing
/// A centred moving average over a fixed relative bandwidth, `bandwidth_octaves` wide
/// in log-frequency: bin `k` is the mean of the bins with `w_j / w_k` in
/// `[2^(−b/2), 2^(b/2)]`, narrowed symmetrically near the Nyquist bin so it stays
/// centred; the DC bin is left alone. Chosen because the study's quantities are read on
/// log-frequency axes and because a resonance's width is proportional to its frequency
/// (`2ζ w_n`): a constant-relative smoother lowers a peak of damping ratio `ζ` by the
/// same fraction wherever it sits, `(b ln 2)² / (24 ζ²)` to leading order in
/// `b ln 2 / ζ` — for the default 1/6 octave 0.9 % at ζ = 0.25, 2.2 % at ζ = 0.16; for
/// lighter damping the formula overstates it (at ζ = 0.05, 14 % against 22 %). The same
/// lowering applies to `∫|H|²` near a peak, so compare band integrals and peaks with the
/// study's, not with the exact values. Below about `1/(b ln 2)` bins from DC (8.7 for
/// 1/6 octave) the window holds one bin, so the lowest bins are not smoothed at all:
/// the price of a constant relative bandwidth on a linear bin grid.
#[derive(Debug, Clone, PartialEq)]
pub struct PaperEstimate {
    /// Full width of the smoothing window in octaves; 0 disables smoothing. Must be
    /// finite and in [0, 10]. By default, 1/6 octave.
    pub bandwidth_octaves: f64,
    sum_ratio: Vec<f64>,
    runs: usize,
    dw: f64,
}

impl Default for PaperEstimate {
    fn default() -> Self {
        Self { bandwidth_octaves: 1.0 / 6.0, sum_ratio: Vec::new(), runs: 0, dw: 0.0 }
    }
}

impl PaperEstimate {
    /// An empty estimate smoothing over `bandwidth_octaves`.
    ///
    /// # Errors
    /// [`SpectralError::InvalidParameter`] naming `bandwidth_octaves`.
    pub fn new(bandwidth_octaves: f64) -> Result<Self, SpectralError> {
        let p = Self { bandwidth_octaves, ..Self::default() };
        p.check()?;
        Ok(p)
    }

    fn check(&self) -> Result<(), SpectralError> {
        if (0.0..=10.0).contains(&self.bandwidth_octaves) {
            Ok(())
        } else {
            Err(SpectralError::InvalidParameter {
                field: "bandwidth_octaves",
                value: self.bandwidth_octaves,
                allowed: "must be in [0, 10]",
            })
        }
    }

    /// Runs added so far.
    pub fn runs(&self) -> usize {
        self.runs
    }

    /// Adds one run: input record `z`, output record `x`, both sampled every `dt`.
    /// Every run must give the bins of the first (the same count and spacing `dw`; the
    /// same length and `dt` do).
    ///
    /// # Errors
    /// [`SpectralError::LengthMismatch`] when `z` and `x` differ in length,
    /// [`SpectralError::TooShort`] below 2 samples, [`SpectralError::Mismatch`] naming
    /// `bins` or `dw` against the first run, [`SpectralError::InvalidParameter`] for `dt`
    /// or `bandwidth_octaves`.
    pub fn add_run(&mut self, z: &[f64], x: &[f64], dt: f64) -> Result<(), SpectralError> {
        check_dt(dt)?;
        if z.len() != x.len() {
            return Err(SpectralError::LengthMismatch(z.len(), x.len()));
        }
        let n = z.len();
        if n < 2 {
            return Err(SpectralError::TooShort { len: n, segment_len: 2 });
        }
        let (zf, xf) = real_pair_dft(z, x);
        let ratio: Vec<f64> =
            zf.iter().zip(&xf).map(|(z, x)| (x.norm_sqr() / z.norm_sqr()).sqrt()).collect();
        self.add_magnitudes(&ratio, 2.0 * PI / (n as f64 * dt))
    }

    /// Adds one run's unsmoothed magnitudes `|H(w_k)|` on the bins `w_k = k dw` (rad/s),
    /// for ratios formed by the caller — e.g. from [`real_pair_dft`] of its records,
    /// corrected for known filters, or `|H − 1|` for a relative response. Every run must
    /// have the bins of the first.
    ///
    /// # Errors
    /// [`SpectralError::TooShort`] below 2 bins, [`SpectralError::Mismatch`] naming `bins`
    /// or `dw` against the first run, [`SpectralError::InvalidParameter`] for a `dw` that
    /// is not finite and positive, or a bad `bandwidth_octaves`.
    pub fn add_magnitudes(&mut self, mags: &[f64], dw: f64) -> Result<(), SpectralError> {
        self.check()?;
        if !(dw.is_finite() && dw > 0.0) {
            return Err(SpectralError::InvalidParameter {
                field: "dw",
                value: dw,
                allowed: "must be finite and > 0",
            });
        }
        if mags.len() < 2 {
            return Err(SpectralError::TooShort { len: mags.len(), segment_len: 2 });
        }
        if self.runs > 0 {
            if mags.len() != self.sum_ratio.len() {
                return Err(SpectralError::Mismatch {
                    field: "bins",
                    left: self.sum_ratio.len() as f64,
                    right: mags.len() as f64,
                });
            }
            if dw != self.dw {
                return Err(SpectralError::Mismatch { field: "dw", left: self.dw, right: dw });
            }
        } else {
            self.dw = dw;
            self.sum_ratio = vec![0.0; mags.len()];
        }
        for (s, m) in self.sum_ratio.iter_mut().zip(mags) {
            *s += m;
        }
        self.runs += 1;
        Ok(())
    }

    /// `(dw, |H|)`: the smoothed magnitude averaged over the runs added so far, on the
    /// bins `w_k = k dw`, `k = 0..=n/2`. Empty (with `dw = 0`) before the first run.
    pub fn magnitude(&self) -> (f64, Vec<f64>) {
        if self.runs == 0 {
            return (0.0, Vec::new());
        }
        (self.dw, smooth_mean(&self.sum_ratio, self.runs as f64, self.bandwidth_octaves))
    }

    /// The smoothed magnitude averaged over the runs added so far, for evaluating several
    /// statistics from one smoothing.
    pub fn smoothed(&self) -> Smoothed {
        let (dw, values) = self.magnitude();
        Smoothed { dw, values }
    }

    /// `∫₀^{w_max} |H|² dw` of the smoothed magnitude; see [`Smoothed::band_integral_sq`].
    pub fn band_integral_sq(&self, w_max: f64) -> f64 {
        self.smoothed().band_integral_sq(w_max)
    }

    /// The largest smoothed magnitude in a range; see [`Smoothed::peak`].
    pub fn peak(&self, w_min: f64, w_max: f64) -> (f64, f64) {
        self.smoothed().peak(w_min, w_max)
    }
}

/// A [`PaperEstimate`]'s smoothed magnitude `|H(w_k)|` on the bins `w_k = k dw`.
#[derive(Debug, Clone, PartialEq)]
pub struct Smoothed {
    /// Bin spacing, rad/s.
    pub dw: f64,
    /// `|H|` per bin.
    pub values: Vec<f64>,
}

impl Smoothed {
    /// `∫₀^{w_max} |H|² dw`, by the trapezoid rule over the bins (the last partial
    /// interval interpolated linearly). The DC bin is used as estimated, as the study
    /// did.
    pub fn band_integral_sq(&self, w_max: f64) -> f64 {
        let sq: Vec<f64> = self.values.iter().map(|v| v * v).collect();
        bins::trapezoid(&sq, self.dw, w_max)
    }

    /// `(|H|, w)` at the largest magnitude with `w_min ≤ w ≤ w_max` (rad/s), refined by
    /// the parabola through the three bins around it; `(NaN, NaN)` if no bin lies in the
    /// range.
    pub fn peak(&self, w_min: f64, w_max: f64) -> (f64, f64) {
        bins::peak(&self.values, self.dw, w_min, w_max)
    }
}

/// The centred log-frequency moving average described on [`PaperEstimate`], of
/// `sum / runs`: the mean is taken inside the prefix sums, the same bits as forming it
/// first.
fn smooth_mean(sum: &[f64], runs: f64, octaves: f64) -> Vec<f64> {
    if octaves.is_nan() || octaves <= 0.0 || sum.len() < 3 {
        return sum.iter().map(|s| s / runs).collect();
    }
    let mut prefix = Vec::with_capacity(sum.len() + 1);
    let mut acc = 0.0;
    prefix.push(acc);
    for &s in sum {
        acc += s / runs;
        prefix.push(acc);
    }
    let windows = windows(sum.len(), octaves);
    let mut out = Vec::with_capacity(sum.len());
    out.push(sum[0] / runs);
    out.extend(windows.iter().map(|&(lo, end)| {
        let (lo, end) = (lo as usize, end as usize);
        (prefix[end] - prefix[lo]) / (end - lo) as f64
    }));
    out
}

/// How many window tables a thread keeps (one per record length in use).
const WINDOW_TABLES: usize = 8;

/// One record length's smoothing windows.
struct WindowTable {
    len: usize,
    octaves: u64,
    /// `(lo, hi + 1)` of bins `1..len`.
    bounds: std::rc::Rc<[(u32, u32)]>,
}

thread_local! {
    // The bounds take a ceil and a floor per bin and are the same for every run and
    // estimate of one record length: made once per thread and length.
    static WINDOWS: std::cell::RefCell<Vec<WindowTable>> =
        const { std::cell::RefCell::new(Vec::new()) };
}

/// The windows `[lo, hi]` of bins `1..len` as `(lo, hi + 1)`.
fn windows(len: usize, octaves: f64) -> std::rc::Rc<[(u32, u32)]> {
    WINDOWS.with(|cell| {
        let mut cache = cell.borrow_mut();
        if let Some(t) = cache.iter().find(|t| t.len == len && t.octaves == octaves.to_bits()) {
            return t.bounds.clone();
        }
        let last = (len - 1) as f64;
        let half = 2f64.powf(0.5 * octaves);
        let bounds: std::rc::Rc<[(u32, u32)]> = (1..len)
            .map(|k| {
                let kf = k as f64;
                let r = half.min(last / kf);
                // A hair of slack so a bin exactly on the window's edge is counted on both
                // sides despite rounding.
                let lo = ((kf / r) * (1.0 - 1e-12)).ceil().max(1.0) as usize;
                let hi = ((kf * r) * (1.0 + 1e-12)).floor().min(last) as usize;
                (lo as u32, (hi + 1) as u32)
            })
            .collect();
        if cache.len() == WINDOW_TABLES {
            cache.remove(0);
        }
        cache.push(WindowTable { len, octaves: octaves.to_bits(), bounds: bounds.clone() });
        bounds
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testsignal::{first_order, gaussian, resonator};
    use num_complex::Complex64;

    const DT: f64 = 0.01;

    fn smooth(v: &[f64], octaves: f64) -> Vec<f64> {
        smooth_mean(v, 1.0, octaves)
    }

    /// Jackknife over runs: the estimate's standard error from its leave-one-out
    /// values. The statistics here (a band integral of the squared run-mean, a peak of
    /// it) are smooth nonlinear functions of the runs, which is what the jackknife is for.
    fn jackknife(runs: &[PaperEstimate], stat: impl Fn(&PaperEstimate) -> f64) -> f64 {
        let mut total = runs[0].clone();
        for r in &runs[1..] {
            total.runs += 1;
            total.sum_ratio.iter_mut().zip(&r.sum_ratio).for_each(|(s, v)| *s += v);
        }
        let loo: Vec<f64> = runs
            .iter()
            .map(|r| {
                let mut e = total.clone();
                e.runs -= 1;
                e.sum_ratio.iter_mut().zip(&r.sum_ratio).for_each(|(s, v)| *s -= v);
                stat(&e)
            })
            .collect();
        let n = loo.len() as f64;
        let m = loo.iter().sum::<f64>() / n;
        ((n - 1.0) / n * loo.iter().map(|v| (v - m).powi(2)).sum::<f64>()).sqrt()
    }

    fn one_run(z: &[f64], x: &[f64]) -> PaperEstimate {
        let mut e = PaperEstimate::default();
        e.add_run(z, x, DT).unwrap();
        e
    }

    fn combined(runs: &[PaperEstimate]) -> PaperEstimate {
        let mut e = runs[0].clone();
        for r in &runs[1..] {
            e.runs += 1;
            e.sum_ratio.iter_mut().zip(&r.sum_ratio).for_each(|(s, v)| *s += v);
        }
        e
    }

    /// Where `X_k = H_k Z_k` holds exactly — a FIR applied circularly — the estimator
    /// returns `|H|` to rounding, averaging runs changes nothing, and with smoothing
    /// off the trapezoid over `[0, π/dt]` of `|H|²`, a cosine polynomial of low degree,
    /// is exactly `(π/dt) Σ b²` (Parseval).
    #[test]
    fn exact_ratio_is_recovered_when_the_record_is_periodic() {
        let b = [0.5, 0.3, -0.2];
        let n = 1000;
        let mut est = PaperEstimate::new(0.0).unwrap();
        for seed in [1, 2] {
            let z = gaussian(n, seed);
            let x: Vec<f64> = (0..n)
                .map(|i| b.iter().enumerate().map(|(j, bj)| bj * z[(i + n - j) % n]).sum())
                .collect();
            est.add_run(&z, &x, DT).unwrap();
        }
        let (dw, m) = est.magnitude();
        assert_eq!((m.len(), est.runs()), (n / 2 + 1, 2));
        assert!((dw - 2.0 * PI / (n as f64 * DT)).abs() < 1e-12);
        let exact: Vec<f64> = (0..m.len())
            .map(|k| {
                let om = k as f64 * dw * DT;
                b.iter()
                    .enumerate()
                    .map(|(j, bj)| bj * Complex64::from_polar(1.0, -om * j as f64))
                    .sum::<Complex64>()
                    .norm()
            })
            .collect();
        for (g, e) in m.iter().zip(&exact) {
            assert!((g - e).abs() < 1e-9, "{g} vs {e}");
        }
        let parseval = PI / DT * b.iter().map(|v| v * v).sum::<f64>();
        assert!((est.band_integral_sq(PI / DT) / parseval - 1.0).abs() < 1e-9);
        est.bandwidth_octaves = 1.0 / 6.0;
        assert_eq!(est.magnitude().1, smooth(&m, 1.0 / 6.0));
    }

    /// The cached windows give the bits of the windows computed bin by bin, over more
    /// record lengths than a thread keeps (so tables are evicted and rebuilt), and the mean
    /// taken inside the smoothing is the mean taken before it.
    #[test]
    fn cached_windows_match_the_direct_computation() {
        fn direct(v: &[f64], octaves: f64) -> Vec<f64> {
            let mut prefix = vec![0.0];
            for &x in v {
                prefix.push(prefix.last().copied().unwrap_or(0.0) + x);
            }
            let last = (v.len() - 1) as f64;
            let half = 2f64.powf(0.5 * octaves);
            (0..v.len())
                .map(|k| {
                    if k == 0 {
                        return v[0];
                    }
                    let kf = k as f64;
                    let r = half.min(last / kf);
                    let lo = ((kf / r) * (1.0 - 1e-12)).ceil().max(1.0) as usize;
                    let hi = ((kf * r) * (1.0 + 1e-12)).floor().min(last) as usize;
                    (prefix[hi + 1] - prefix[lo]) / (hi + 1 - lo) as f64
                })
                .collect()
        }
        for round in 0..2 {
            for len in (3..3 + 2 * WINDOW_TABLES).map(|i| 37 * i + round) {
                let sum = gaussian(len, len as u64);
                for octaves in [1.0 / 6.0, 1.0] {
                    let mean: Vec<f64> = sum.iter().map(|s| s / 7.0).collect();
                    assert_eq!(smooth_mean(&sum, 7.0, octaves), direct(&mean, octaves));
                    assert_eq!(smooth(&sum, octaves), direct(&sum, octaves));
                }
            }
        }
    }

    /// The window of bin `k` is `[k/r, k r]` with `r = 2^(b/2)`, narrowed symmetrically
    /// (in log-frequency) at the top: on `v_k = k` its mean is the window's midpoint.
    #[test]
    fn smoothing_window_is_centred_in_log_frequency() {
        let v: Vec<f64> = (0..=200).map(f64::from).collect();
        let s = smooth(&v, 1.0);
        // k = 100: bins 71..=141 (100/√2 = 70.7, 100·√2 = 141.4).
        assert_eq!(s[100], (71.0 + 141.0) / 2.0);
        // k = 190: r = 200/190, bins 181..=200.
        assert_eq!(s[190], (181.0 + 200.0) / 2.0);
        assert_eq!((s[0], s[1], s[200]), (0.0, 1.0, 200.0));
        assert_eq!(smooth(&[3.0; 50], 2.0), vec![3.0; 50]);
        assert_eq!(smooth(&v, 0.0), v);
    }

    const A: f64 = 0.9;
    const RUNS: u64 = 20;
    const N: usize = 1 << 15;

    fn h_first_order(w: f64) -> f64 {
        ((1.0 - A) / (Complex64::new(1.0, 0.0) - A * Complex64::from_polar(1.0, -w * DT))).norm()
    }

    /// Smoothing, then the trapezoid, applied to the exact `|H|` on the estimate's bins:
    /// what the estimator would return without statistical error.
    fn reference(dw: f64, bins: usize, h: impl Fn(f64) -> f64) -> Vec<f64> {
        smooth(&(0..bins).map(|k| h(k as f64 * dw)).collect::<Vec<_>>(), 1.0 / 6.0)
    }

    /// `E|1 + u| − 1` for `u = c / ζ`, `ζ` standard complex normal: the upward bias of an
    /// averaged ratio magnitude whose relative error is `u`. Averaging `|1 + ρ e^{iφ}|`
    /// over the phase leaves `ρ²/4` for small `ρ = c/|ζ|`; over `|ζ|² ~ Exp(1)` that
    /// integrates to `(c²/4)(ln(1/c²) + C)` — the `ln` because `E 1/|ζ|²` diverges — and
    /// the exact phase average integrated numerically gives `C = 4.19` for `c² ≤ 10⁻²`.
    fn ratio_bias(c2: f64) -> f64 {
        0.25 * c2 * ((1.0 / c2).ln() + 4.19)
    }

    /// Records simulated from rest, as a simulation records them, so each run's ratio
    /// carries the record-end error. For `x_n = a x_{n−1} + (1 − a) z_n` the DFT gives
    /// exactly `X_k = H_k (Z_k − a x_{n−1} / (1 − a))`: a relative error `u = c / ζ` with
    /// `c² = a² / ((1 − a²) n)` (the variance of `a x_{n−1} / (1 − a)` over that of `Z_k`)
    /// at every bin, so `|Ĥ|` is high by [`ratio_bias`] (4·10⁻⁴ here) and `|Ĥ|²` twice that.
    ///
    /// The band integral then equals that of the smoothed exact `|H|`, raised by that
    /// bias, within 5 jackknife standard errors; the smoothed exact one is within 0.5 %
    /// of the closed form (a first-order low-pass has no peak for the smoother to
    /// flatten).
    #[test]
    fn band_integral_sq_of_a_first_order_filter() {
        let runs: Vec<PaperEstimate> = (0..RUNS)
            .map(|r| {
                let z = gaussian(N, 1000 + r);
                one_run(&z, &first_order(&z, A))
            })
            .collect();
        let est = combined(&runs);
        let (dw, m) = est.magnitude();
        let sq: Vec<f64> = reference(dw, m.len(), h_first_order).iter().map(|v| v * v).collect();
        let bias = 2.0 * ratio_bias(A * A / ((1.0 - A * A) * N as f64));
        for frac in [0.1, 0.5, 1.0] {
            let w_max = frac * PI / DT;
            let exact = 2.0 * (1.0 - A) / ((1.0 + A) * DT)
                * ((1.0 + A) / (1.0 - A) * (0.5 * w_max * DT).tan()).atan();
            let want = bins::trapezoid(&sq, dw, w_max);
            let got = est.band_integral_sq(w_max);
            let se = jackknife(&runs, |e| e.band_integral_sq(w_max));
            let biased = want * (1.0 + bias);
            assert!((got - biased).abs() <= 5.0 * se, "{frac}: {got} vs {biased} ± {se}");
            assert!((want / exact - 1.0).abs() < 5e-3, "{frac}: {want} vs {exact}");
        }
    }

    /// The resonator `x_n = a₁ x_{n−1} + a₂ x_{n−2} + z_n`, `a₁ = 2r cos θ`, `a₂ = −r²`
    /// (peak where `cos(w dt) = (1 + r²) cos θ / (2r)`). Its record-end error is
    /// `X_k = H_k (Z_k − α x_{n−1} − a₂ x_{n−2})` with `α = a₁ + a₂ e^{−jΩ}`, so
    /// `c² = var(x) (|α|² + a₂² + 2 a₂ Re α ρ₁) / n` with the AR(2) variance and lag-one
    /// correlation `ρ₁ = a₁ / (1 − a₂)`. The estimate's peak equals the peak of the
    /// smoothed exact `|H|`, raised by [`ratio_bias`], within 5 jackknife standard
    /// errors, and lies at its frequency within 5 of them.
    ///
    /// The smoothing itself lowers the peak by `κ B² / 24`, `B = b ln 2` and `κ` the
    /// curvature `−|H|''/|H|` in ln w at the peak (`1/ζ²` for a light resonance: the
    /// documented `(b ln 2)² / (24 ζ²)`), to 5 %: the moving average's next term is
    /// `0.11 κ B²` (2 % here) and the window, about 230 bins wide, is a whole number of
    /// them.
    #[test]
    fn peak_of_a_resonator() {
        let (r, theta): (f64, f64) = (0.9, 0.4);
        let (a1, a2) = (2.0 * r * theta.cos(), -r * r);
        let h = |w: f64| {
            1.0 / (Complex64::new(1.0, 0.0)
                - a1 * Complex64::from_polar(1.0, -w * DT)
                - a2 * Complex64::from_polar(1.0, -2.0 * w * DT))
            .norm()
        };
        let runs: Vec<PaperEstimate> = (0..RUNS)
            .map(|run| {
                let z = gaussian(N, 5000 + run);
                one_run(&z, &resonator(&z, r, theta))
            })
            .collect();
        let est = combined(&runs);
        let (lo, hi) = (0.1 / DT, 0.8 / DT);
        let (dw, m) = est.magnitude();
        let (p_ref, w_ref) = bins::peak(&reference(dw, m.len(), h), dw, lo, hi);
        let var_x = (1.0 - a2) / ((1.0 + a2) * ((1.0 - a2).powi(2) - a1 * a1));
        let alpha = a1 + a2 * Complex64::from_polar(1.0, -w_ref * DT);
        let rho1 = a1 / (1.0 - a2);
        let c2 = var_x * (alpha.norm_sqr() + a2 * a2 + 2.0 * a2 * alpha.re * rho1) / N as f64;
        let biased = p_ref * (1.0 + ratio_bias(c2));
        let (p, w) = est.peak(lo, hi);
        let se_p = jackknife(&runs, |e| e.peak(lo, hi).0);
        let se_w = jackknife(&runs, |e| e.peak(lo, hi).1);
        assert!((p - biased).abs() <= 5.0 * se_p, "{p} vs {biased} ± {se_p}");
        assert!((w - w_ref).abs() <= 5.0 * se_w, "{w} vs {w_ref} ± {se_w}");

        let w0 = ((1.0 + r * r) * theta.cos() / (2.0 * r)).acos() / DT;
        let step = 1e-3 * w0;
        let kappa = -w0 * w0 * (h(w0 + step) - 2.0 * h(w0) + h(w0 - step)) / (step * step * h(w0));
        let b = est.bandwidth_octaves * 2f64.ln();
        let predicted = kappa * b * b / 24.0;
        let lowered = 1.0 - p_ref / h(w0);
        assert!((lowered / predicted - 1.0).abs() <= 0.05, "{lowered} vs {predicted}");
    }

    #[test]
    fn bad_input_is_named() {
        let z = gaussian(64, 3);
        let mut e = PaperEstimate::default();
        assert!(matches!(e.add_run(&z, &z[..10], DT), Err(SpectralError::LengthMismatch(64, 10))));
        assert!(matches!(e.add_run(&z[..1], &z[..1], DT), Err(SpectralError::TooShort { .. })));
        assert!(e.add_run(&z, &z, -1.0).unwrap_err().to_string().contains("`dt` = -1"));
        e.add_run(&z, &z, DT).unwrap();
        assert!(e.add_run(&z[..32], &z[..32], DT).unwrap_err().to_string().contains("`bins`"));
        assert!(e.add_run(&z, &z, 2.0 * DT).unwrap_err().to_string().contains("`dw`"));
        assert!(PaperEstimate::new(-1.0).unwrap_err().to_string().contains("`bandwidth_octaves`"));
        assert_eq!(PaperEstimate::default().magnitude(), (0.0, Vec::new()));
        assert!(PaperEstimate::default().peak(0.0, 1.0).0.is_nan());
    }
}
