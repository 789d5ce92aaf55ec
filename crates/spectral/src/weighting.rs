//! The ISO 2631-1 frequency weighting `Wk`, band-limited: the continuous filter, a
//! state-space realisation of it, and a digital cascade of biquads for streaming.
//!
//! # Conventions
//! - Frequencies in the API are in Hz (`hz`, `fs_hz`); internally `ω = 2π f` in rad/s.
//! - `p = jω` is the Laplace variable on the imaginary axis; `response(hz)` is `H(j 2π hz)`,
//!   so a delay `d` has phase `−ω d`, as elsewhere in the crate. A negative `hz` gives the
//!   complex conjugate.
//! - The state space ([`WeightingStateSpace`]) has time in seconds: `x' = A x + B u`,
//!   `y = C x + D u`, rates in rad/s.
//!
//! # Contents
//! `Wk` is the standard's weighting for vertical whole-body acceleration: gain about 0.5
//! from 0.8 to 2 Hz, about 1 from 4 to 10 Hz, falling as `1/f` above 12.5 Hz, band-limited
//! to 0.4–100 Hz by second-order Butterworth filters. [`Weighting`] documents the filter,
//! its parameters and the standard's Table 3; [`DigitalWeighting`] the digital design, its
//! accuracy and the streaming recursion ([`WeightingState`]).

use std::f64::consts::{FRAC_1_SQRT_2, PI};

use num_complex::Complex64;

use crate::error::SpectralError;

/// The Annex A parameters: frequencies in Hz.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Parameters {
    f1: f64,
    f2: f64,
    f3: f64,
    f4: f64,
    q4: f64,
    f5: f64,
    f6: f64,
    q5: f64,
    q6: f64,
}

impl Parameters {
    /// `Wk`, ISO 2631-1:1997 Table A.2.
    const WK: Parameters = Parameters {
        f1: 0.4,
        f2: 100.0,
        f3: 12.5,
        f4: 12.5,
        q4: 0.63,
        f5: 2.37,
        f6: 3.35,
        q5: 0.91,
        q6: 0.91,
    };
}

/// A second-order section `(b2 p² + b1 p + b0) / (p² + (ω/q) p + ω²)`, `p` in rad/s.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Section {
    /// Numerator `[b0, b1, b2]`.
    num: [f64; 3],
    /// Natural frequency of the poles, rad/s; also the pre-warping frequency.
    w: f64,
    /// Quality factor of the poles.
    q: f64,
}

impl Section {
    fn den(&self) -> [f64; 3] {
        [self.w * self.w, self.w / self.q, 1.0]
    }

    fn response(&self, p: Complex64) -> Complex64 {
        let [b0, b1, b2] = self.num;
        let [a0, a1, a2] = self.den();
        (b0 + p * (b1 + p * b2)) / (a0 + p * (a1 + p * a2))
    }

    /// A realisation with states scaled by `ω`, so its entries are of order `ω` (not
    /// `ω²` as in the companion form): `x1' = ω x2`, `x2' = −ω x1 − (ω/q) x2 + ω u`, which
    /// gives `X1 = ω² U / den`, `X2 = ω p U / den`; the output
    /// `y = c1 x1 + c2 x2 + b2 u` then carries the numerator's remainder after `b2 · den`.
    fn state_space(&self) -> ([[f64; 2]; 2], [f64; 2], [f64; 2], f64) {
        let [b0, b1, b2] = self.num;
        let (w, q) = (self.w, self.q);
        let (r0, r1) = (b0 - b2 * w * w, b1 - b2 * w / q);
        ([[0.0, w], [-w, -w / q]], [0.0, w], [r0 / (w * w), r1 / w], b2)
    }

    /// The bilinear transform `p = K (z − 1)/(z + 1)` with `K = ω / tan(ω / (2 fs))`.
    fn biquad(&self, fs: f64) -> Biquad {
        let k = self.w / (self.w / (2.0 * fs)).tan();
        let kk = k * k;
        let [b0, b1, b2] = self.num;
        let [a0, a1, _] = self.den();
        // Multiplied through by (z + 1)² = (u + 2)², with u = z − 1:
        // numerator (b2 K² + b1 K + b0) u² + (2 b1 K + 4 b0) u + 4 b0, likewise the
        // denominator; all divided by the denominator's u² (equally z²) coefficient.
        let d0 = kk + a1 * k + a0;
        Biquad {
            b: [
                (b2 * kk + b1 * k + b0) / d0,
                2.0 * (b0 - b2 * kk) / d0,
                (b2 * kk - b1 * k + b0) / d0,
            ],
            a: [2.0 * (a0 - kk) / d0, (kk - a1 * k + a0) / d0],
            num_u: [4.0 * b0 / d0, (2.0 * b1 * k + 4.0 * b0) / d0, (b2 * kk + b1 * k + b0) / d0],
            den_u: [4.0 * a0 / d0, (2.0 * a1 * k + 4.0 * a0) / d0],
        }
    }
}

/// The continuous ISO 2631-1 weighting `Wk`, band-limited.
///
/// # What it is
/// ISO 2631-1:1997 weights vertical (z-axis) whole-body acceleration of a seated,
/// standing or recumbent person by `Wk` before taking the r.m.s. (`a_w`) used for health,
/// comfort and perception. `Wk` passes acceleration with gain about 1 from 4 to 10 Hz
/// and about 0.48–0.53 from 0.8 to 2 Hz (an upward step between 2 and 4 Hz), and falls as
/// `1/f` (acceleration to velocity) above 12.5 Hz; the band-limiting restricts it to
/// 0.4–100 Hz. Here it is the filter from input
/// acceleration to weighted acceleration (both in the same units, e.g. m/s²).
///
/// # The filter (ISO 2631-1:1997 Annex A)
/// `Wk(p) = Hh(p) · Hl(p) · Ht(p) · Hs(p)` with `ω_i = 2π f_i`:
/// - high-pass `Hh = 1 / (1 + √2 ω1/p + (ω1/p)²)`, `f1 = 0.4` Hz (Butterworth, Q1 = 1/√2);
/// - low-pass `Hl = 1 / (1 + √2 p/ω2 + (p/ω2)²)`, `f2 = 100` Hz (Butterworth, Q2 = 1/√2);
/// - acceleration–velocity transition
///   `Ht = (1 + p/ω3) / (1 + p/(Q4 ω4) + (p/ω4)²)`, `f3 = f4 = 12.5` Hz, `Q4 = 0.63`;
/// - upward step `Hs = (1 + p/(Q5 ω5) + (p/ω5)²) / (1 + p/(Q6 ω6) + (p/ω6)²) · (ω5/ω6)²`,
///   `f5 = 2.37` Hz, `f6 = 3.35` Hz, `Q5 = Q6 = 0.91`.
///
/// The factor `(ω5/ω6)²` belongs in `Hs`: it makes the step's gain `(ω5/ω6)² ≈ 0.50` below
/// `f5` and 1 above `f6`, and only with it does the product reproduce the standard's
/// Table 3 (0.482 at 1 Hz, not 0.964). With it, `Hs = (p² + ω5 p/Q5 + ω5²) /
/// (p² + ω6 p/Q6 + ω6²)`, monic over monic.
///
/// `Wk` is strictly proper, of relative degree 3 (`Hl` contributes 2, `Ht` 1, `Hh` and `Hs`
/// 0): its state space has `D = 0`. It has 8 poles and 5 finite zeros (a double zero at
/// `p = 0`, one at `−ω3`, and the pair of `Hs`).
///
/// # Table 3
/// The standard tabulates `|Wk|` at one-third-octave bands; the values are those of the
/// formula at the **nominal** band centres (1.25, 1.6, 2, 2.5, 3.15, … Hz), not at the
/// exact base-10 centres `10^(n/10)` Hz, which differ from the nominal by up to 0.95 % and
/// would move the tabulated 3-figure values by up to 14 units in the last digit. At the
/// printed parameters every tabulated value from 0.1 to 400 Hz is reproduced to within
/// half a unit in its last digit plus the first-order effect of rounding the printed
/// shape parameters (`Q4`, `f5`, `f6`, `Q5`, `Q6`, printed to 2–3 figures); a parameter
/// point inside those parameters' rounding intervals reproduces every value to within
/// half a unit (see the tests).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weighting {
    /// `Hh`, `Hl`, `Ht`, `Hs`, in that order.
    sections: [Section; 4],
}

/// A state-space realisation `x' = A x + B u`, `y = C x + D u` (time in seconds) of a
/// [`Weighting`], from input acceleration `u` to weighted acceleration `y`.
///
/// It is the cascade of the sections `Hh, Hl, Ht, Hs`, two states each, in that order:
/// `A` is block lower triangular (section `k`'s rows touch only the states of sections
/// `≤ k`), with entries of the order of the sections' frequencies in rad/s (at most
/// `√2 ω2 ≈ 889`), not their squares.
#[derive(Debug, Clone, PartialEq)]
pub struct WeightingStateSpace {
    /// `A`, `n × n`, row-major; `n = b.len()` (8 for `Wk`).
    pub a: Vec<f64>,
    /// `B`, length `n`.
    pub b: Vec<f64>,
    /// `C`, length `n`.
    pub c: Vec<f64>,
    /// `D`: 0 for `Wk`, which is strictly proper.
    pub d: f64,
}

impl Weighting {
    /// The band-limited `Wk` of ISO 2631-1:1997 with the Annex A parameters.
    pub fn wk() -> Weighting {
        Weighting::from_parameters(&Parameters::WK)
    }

    fn from_parameters(p: &Parameters) -> Weighting {
        let w = |f: f64| 2.0 * PI * f;
        let (w1, w2, w3, w4, w5, w6) = (w(p.f1), w(p.f2), w(p.f3), w(p.f4), w(p.f5), w(p.f6));
        Weighting {
            sections: [
                Section { num: [0.0, 0.0, 1.0], w: w1, q: FRAC_1_SQRT_2 },
                Section { num: [w2 * w2, 0.0, 0.0], w: w2, q: FRAC_1_SQRT_2 },
                Section { num: [w4 * w4, w4 * w4 / w3, 0.0], w: w4, q: p.q4 },
                Section { num: [w5 * w5, w5 / p.q5, 1.0], w: w6, q: p.q6 },
            ],
        }
    }

    /// `Wk(j 2π hz)`, `hz` in Hz.
    pub fn response(&self, hz: f64) -> Complex64 {
        let p = Complex64::new(0.0, 2.0 * PI * hz);
        self.sections.iter().map(|s| s.response(p)).product()
    }

    /// `|Wk(j 2π hz)|`, `hz` in Hz.
    pub fn magnitude(&self, hz: f64) -> f64 {
        self.response(hz).norm()
    }

    /// The cascade realisation described at [`WeightingStateSpace`].
    pub fn state_space(&self) -> WeightingStateSpace {
        let n = 2 * self.sections.len();
        let (mut a, mut b) = (vec![0.0; n * n], vec![0.0; n]);
        // The output of the sections so far, as `c · x + d u`.
        let (mut c, mut d) = (vec![0.0; n], 1.0);
        for (k, s) in self.sections.iter().enumerate() {
            let (ak, bk, ck, dk) = s.state_space();
            let i = 2 * k;
            for r in 0..2 {
                let row = &mut a[(i + r) * n..(i + r + 1) * n];
                for (col, &cj) in row.iter_mut().zip(&c) {
                    *col += bk[r] * cj;
                }
                row[i] += ak[r][0];
                row[i + 1] += ak[r][1];
                b[i + r] = bk[r] * d;
            }
            for cj in &mut c {
                *cj *= dk;
            }
            c[i] += ck[0];
            c[i + 1] += ck[1];
            d *= dk;
        }
        WeightingStateSpace { a, b, c, d }
    }

    /// The digital cascade at the sampling rate `fs_hz` (see [`DigitalWeighting`]).
    ///
    /// # Errors
    /// [`SpectralError::InvalidParameter`] naming `fs` unless it is in
    /// [[`DigitalWeighting::MIN_FS_HZ`], [`DigitalWeighting::MAX_FS_HZ`]].
    pub fn digital(&self, fs_hz: f64) -> Result<DigitalWeighting, SpectralError> {
        if !(DigitalWeighting::MIN_FS_HZ..=DigitalWeighting::MAX_FS_HZ).contains(&fs_hz) {
            return Err(SpectralError::InvalidParameter {
                field: "fs",
                value: fs_hz,
                allowed: "must be in [400, 100000] Hz: at least 4 × f2 (the 100 Hz band \
                          limit), at most 100 kHz",
            });
        }
        Ok(DigitalWeighting { fs: fs_hz, biquads: self.sections.map(|s| s.biquad(fs_hz)) })
    }
}

/// One biquad `(b0 + b1 z⁻¹ + b2 z⁻²) / (1 + a1 z⁻¹ + a2 z⁻²)`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Biquad {
    /// `[b0, b1, b2]`.
    b: [f64; 3],
    /// `[a1, a2]`.
    a: [f64; 2],
    /// The numerator `n2 u² + n1 u + n0` in `u = z − 1` (after multiplying by `z²`):
    /// `[n0, n1, n2]`, `n2 = b0`.
    num_u: [f64; 3],
    /// The denominator `u² + e1 u + e0`: `[e0, e1]`.
    den_u: [f64; 2],
}

impl Biquad {
    /// The response at `z = 1 + u`.
    fn response(&self, u: Complex64) -> Complex64 {
        let [n0, n1, n2] = self.num_u;
        let [e0, e1] = self.den_u;
        (n0 + u * (n1 + u * n2)) / (e0 + u * (e1 + u))
    }
}

/// The digital `Wk`: a cascade of four biquads from [`Weighting::digital`].
///
/// # Design
/// [`DigitalWeighting`] is the cascade `Hh, Hl, Ht, Hs` of four biquads, each the bilinear
/// transform `p = K_k (z − 1)/(z + 1)` of its section, pre-warped at the section's pole
/// frequency: `K_k = ω_k / tan(ω_k / (2 fs))` with `ω_k` = `ω1`, `ω2`, `ω4`, `ω6`. Each
/// section's poles (its corner or resonance) then land at exactly the analogue frequency;
/// the one that matters is `Hl`, whose 100 Hz corner would otherwise land 3.0 % low at
/// fs = 1 kHz (the other three sit at or below 12.5 Hz, where the warping is below
/// 0.06 %). The zeros of `Ht` (`ω3 = ω4`) and of `Hs` (`ω5`, a factor 0.71 below `ω6`)
/// share their section's pre-warping.
///
/// # Accuracy
/// The bilinear transform is an exact substitution, so at digital frequency `f` each
/// section `k` of the digital cascade has the analogue section's value at
/// `Ω_k = K_k tan(π f / fs) = ω · r_k(f)`, `r_k = [tan x / x] / [tan x_k / x_k]`,
/// `x = π f / fs`, `x_k = ω_k / (2 fs)`. The magnitude is therefore wrong only through the
/// frequency each section sees: by the mean-value theorem on `ln |H_k|` against `ln Ω`,
/// `|ln |H_digital(f)| − ln |Wk(f)|| ≤ Σ_k max |σ_k| · |ln r_k(f)|`, with `σ_k =
/// d ln|H_k| / d ln Ω` the section's log-log slope between `ω` and `Ω_k`. Below 80 Hz at
/// fs = 1 kHz, `r_k − 1` is within [−0.004 %, +2.2 %] for the three low sections and
/// within [−3.3 %, −1.2 %] for `Hl`. The sections that matter are `Ht` (slope near −1
/// above 12.5 Hz, seeing a frequency 2.2 % high at 80 Hz) and `Hl` (slope −0.58 at 80 Hz,
/// seeing one 1.2 % low), so the bound is 2.9 % at 80 Hz and smaller below; to first
/// order the two errors cancel in part, −2.1 % + 0.7 % ≈ −1.4 % at 80 Hz. Every `x²` term
/// scales as `1/fs²`: at 2 kHz the bound is about a quarter of that. The phase, too, is that of
/// the analogue sections at the warped frequencies.
///
/// Sampling rates must be in [400 Hz, 100 kHz]: at least 4 × f2, so the band limit is at
/// most half the Nyquist frequency; at most 100 kHz, where the 0.4 Hz poles lie within
/// 3·10⁻⁵ of `z = 1` and rounding the direct-form coefficients to `f64` moves the
/// high-pass corner by under 10⁻⁶ (relatively; this grows as `fs²`).
///
/// # Streaming
/// [`WeightingState::process`] runs the cascade in transposed direct form II: 5
/// multiplications and 4 additions per biquad, 20 and 16 per sample, no allocation, state
/// of 8 numbers per channel. [`DigitalWeighting::response`] evaluates the same biquads
/// about `z = 1` (in `z − 1`), which keeps its accuracy where the direct form's
/// polynomials nearly cancel (below the 0.4 Hz corner).
#[derive(Debug, Clone, PartialEq)]
pub struct DigitalWeighting {
    fs: f64,
    biquads: [Biquad; 4],
}

impl DigitalWeighting {
    /// The lowest sampling rate accepted, Hz: 4 × f2.
    pub const MIN_FS_HZ: f64 = 400.0;
    /// The highest sampling rate accepted, Hz.
    pub const MAX_FS_HZ: f64 = 100_000.0;

    /// The sampling rate, Hz.
    pub fn fs_hz(&self) -> f64 {
        self.fs
    }

    /// The digital frequency response `H(e^{j 2π hz / fs})`, `hz` in Hz.
    pub fn response(&self, hz: f64) -> Complex64 {
        let theta = 2.0 * PI * hz / self.fs;
        let half = (0.5 * theta).sin();
        // e^{jθ} − 1, without cancellation for small θ.
        let u = Complex64::new(-2.0 * half * half, theta.sin());
        self.biquads.iter().map(|q| q.response(u)).product()
    }

    /// A filter state at rest, for one channel.
    pub fn state(&self) -> WeightingState {
        WeightingState::default()
    }
}

/// The state of one channel of a [`DigitalWeighting`]: transposed direct form II, two
/// numbers per biquad. [`Default`] is at rest.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WeightingState {
    s: [[f64; 2]; 4],
}

impl WeightingState {
    /// Filters one sample `x` (input acceleration) and returns the weighted
    /// acceleration. Use the same `w` for every sample of a channel.
    #[inline]
    pub fn process(&mut self, w: &DigitalWeighting, x: f64) -> f64 {
        let mut v = x;
        for (q, s) in w.biquads.iter().zip(self.s.iter_mut()) {
            let y = q.b[0] * v + s[0];
            s[0] = q.b[1] * v - q.a[0] * y + s[1];
            s[1] = q.b[2] * v - q.a[1] * y;
            v = y;
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fft;
    use crate::testsignal::gaussian;

    /// ISO 2631-1:1997 Table 3, `Wk`: nominal band centre (Hz) and factor × 1000.
    const TABLE3: [(f64, f64); 37] = [
        (0.1, 31.2),
        (0.125, 48.6),
        (0.16, 79.0),
        (0.2, 121.0),
        (0.25, 182.0),
        (0.315, 263.0),
        (0.4, 352.0),
        (0.5, 418.0),
        (0.63, 459.0),
        (0.8, 477.0),
        (1.0, 482.0),
        (1.25, 484.0),
        (1.6, 494.0),
        (2.0, 531.0),
        (2.5, 631.0),
        (3.15, 804.0),
        (4.0, 967.0),
        (5.0, 1039.0),
        (6.3, 1054.0),
        (8.0, 1036.0),
        (10.0, 988.0),
        (12.5, 902.0),
        (16.0, 768.0),
        (20.0, 636.0),
        (25.0, 513.0),
        (31.5, 405.0),
        (40.0, 314.0),
        (50.0, 246.0),
        (63.0, 186.0),
        (80.0, 132.0),
        (100.0, 88.7),
        (125.0, 54.0),
        (160.0, 28.5),
        (200.0, 15.2),
        (250.0, 7.90),
        (315.0, 3.98),
        (400.0, 1.95),
    ];

    /// Half a unit in the last printed digit of a Table 3 entry (× 1000): three
    /// significant figures, or a whole number from 1000 up.
    fn half_unit(v: f64) -> f64 {
        if v >= 1000.0 { 0.5 } else { 0.5 * 10f64.powf(v.log10().floor() - 2.0) }
    }

    fn rel(a: Complex64, b: Complex64) -> f64 {
        (a - b).norm() / b.norm()
    }

    /// The first-order effect on `|Wk(hz)|` of rounding the printed shape parameters
    /// `Q4, f5, f6, Q5, Q6` (each printed to a last digit of 0.01: half a unit is 0.005):
    /// `Σ |∂|Wk|/∂θ| · 0.005`, by central differences. `f1`, `f2` (the band limits) and
    /// `f3 = f4 = 12.5` Hz (a preferred band centre) are definitions, taken as exact.
    fn parameter_rounding_effect(hz: f64) -> f64 {
        let p0 = Parameters::WK;
        let fields: [fn(&mut Parameters) -> &mut f64; 5] =
            [|p| &mut p.q4, |p| &mut p.f5, |p| &mut p.f6, |p| &mut p.q5, |p| &mut p.q6];
        let h = 1e-6;
        fields
            .iter()
            .map(|field| {
                let (mut up, mut down) = (p0, p0);
                *field(&mut up) += h;
                *field(&mut down) -= h;
                let d = (Weighting::from_parameters(&up).magnitude(hz)
                    - Weighting::from_parameters(&down).magnitude(hz))
                    / (2.0 * h);
                d.abs() * 0.005
            })
            .sum()
    }

    #[test]
    fn table3_is_reproduced_at_the_nominal_centres() {
        let wk = Weighting::wk();
        let (mut worst_units, mut worst_ratio, mut over_half) = (0.0f64, 0.0f64, Vec::new());
        for &(hz, v) in &TABLE3 {
            let got = 1000.0 * wk.magnitude(hz);
            let half = half_unit(v);
            let tol = half + 1000.0 * parameter_rounding_effect(hz);
            let dev = got - v;
            assert!(dev.abs() <= tol, "{hz} Hz: {got:.4} against {v} (tolerance {tol:.4})");
            worst_units = worst_units.max(dev.abs() / (2.0 * half));
            worst_ratio = worst_ratio.max(dev.abs() / tol);
            if dev.abs() > half {
                over_half.push(format!("{hz} Hz: {got:.3} for {v}"));
            }
        }
        println!(
            "Table 3 at nominal centres: worst |dev| {worst_units:.3} units of the last digit, \
             {worst_ratio:.3} of the tolerance; beyond half a unit: {over_half:?}"
        );
    }

    /// The table is not the formula at the exact base-10 centres: one entry beyond the
    /// same tolerance rules them out, and many are (e.g. 0.16 Hz, where the nominal centre
    /// is 0.95 % above the exact one, by 14 units).
    #[test]
    fn table3_is_not_at_the_exact_centres() {
        let wk = Weighting::wk();
        let misses = TABLE3
            .iter()
            .enumerate()
            .filter(|&(i, &(_, v))| {
                let exact = 10f64.powf((i as f64 - 10.0) / 10.0);
                let dev = 1000.0 * wk.magnitude(exact) - v;
                dev.abs() > half_unit(v) + 1000.0 * parameter_rounding_effect(exact)
            })
            .count();
        println!("at the exact centres {misses} of 37 entries miss the tolerance");
        assert!(misses > 0);
    }

    #[test]
    fn spot_values() {
        let wk = Weighting::wk();
        for (hz, v) in [(1.0, 0.482), (6.3, 1.054), (16.0, 0.769)] {
            let got = wk.magnitude(hz);
            assert!((got - v).abs() <= 0.0005, "{hz} Hz: {got}");
        }
    }

    #[test]
    fn hs_steps_from_its_gain_factor_to_one() {
        let hs = Weighting::wk().sections[3];
        let (w5, w6) = (2.0 * PI * 2.37, 2.0 * PI * 3.35);
        assert!((hs.response(Complex64::new(0.0, 0.0)).re - (w5 / w6).powi(2)).abs() < 1e-15);
        assert!((hs.response(Complex64::new(0.0, 1e9)).norm() - 1.0).abs() < 1e-12);
    }

    /// `x = M⁻¹ r` by Gaussian elimination with partial pivoting; `m` is `n × n`,
    /// row-major.
    fn solve(mut m: Vec<Complex64>, mut r: Vec<Complex64>) -> Vec<Complex64> {
        let n = r.len();
        for col in 0..n {
            let piv = (col..n)
                .max_by(|&i, &j| m[i * n + col].norm().total_cmp(&m[j * n + col].norm()))
                .unwrap();
            if piv != col {
                for j in 0..n {
                    m.swap(col * n + j, piv * n + j);
                }
                r.swap(col, piv);
            }
            for i in col + 1..n {
                let f = m[i * n + col] / m[col * n + col];
                for j in col..n {
                    let v = m[col * n + j];
                    m[i * n + j] -= f * v;
                }
                let v = r[col];
                r[i] -= f * v;
            }
        }
        for i in (0..n).rev() {
            let s: Complex64 = (i + 1..n).map(|j| m[i * n + j] * r[j]).sum();
            r[i] = (r[i] - s) / m[i * n + i];
        }
        r
    }

    #[test]
    fn state_space_realises_the_response() {
        let wk = Weighting::wk();
        let ss = wk.state_space();
        let n = ss.b.len();
        assert_eq!((n, ss.a.len(), ss.c.len(), ss.d), (8, 64, 8, 0.0));
        for i in 0..n {
            for j in 0..n {
                if j / 2 > i / 2 {
                    assert_eq!(ss.a[i * n + j], 0.0, "A is block lower triangular");
                }
            }
        }
        let biggest = ss.a.iter().chain(&ss.b).chain(&ss.c).fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(biggest < 1000.0, "entries of order ω, not ω²: {biggest}");
        let mut worst = 0.0f64;
        for i in 0..=400 {
            let hz = 10f64.powf(-2.0 + 5.0 * i as f64 / 400.0);
            let w = 2.0 * PI * hz;
            let m = (0..n * n)
                .map(|k| {
                    let diag = if k / n == k % n {
                        Complex64::new(0.0, w)
                    } else {
                        Complex64::new(0.0, 0.0)
                    };
                    diag - ss.a[k]
                })
                .collect();
            let x = solve(m, ss.b.iter().map(|&v| Complex64::new(v, 0.0)).collect());
            let h: Complex64 = x.iter().zip(&ss.c).map(|(x, &c)| x * c).sum::<Complex64>() + ss.d;
            let e = rel(h, wk.response(hz));
            worst = worst.max(e);
            assert!(e <= 1e-12, "{hz} Hz: {h} against {}", wk.response(hz));
        }
        println!("state space against response, 0.01 Hz to 1 kHz: worst relative {worst:.2e}");
    }

    /// The digital cascade is the analogue sections at the warped frequencies
    /// `Ω_k = K_k tan(π f / fs)`, exactly (the bilinear transform is a substitution); this
    /// checks the biquad coefficients and their `z − 1` form.
    #[test]
    fn digital_response_is_the_sections_at_warped_frequencies() {
        let wk = Weighting::wk();
        for fs in [400.0, 1000.0, 2000.0, 48_000.0, 100_000.0] {
            let d = wk.digital(fs).unwrap();
            let mut worst = 0.0f64;
            for i in 0..=600 {
                let hz = 10f64.powf(-2.0 + i as f64 / 600.0 * ((0.49 * fs).log10() + 2.0));
                let x = PI * hz / fs;
                let want: Complex64 = wk
                    .sections
                    .iter()
                    .map(|s| {
                        let k = s.w / (s.w / (2.0 * fs)).tan();
                        s.response(Complex64::new(0.0, k * x.tan()))
                    })
                    .product();
                let e = rel(d.response(hz), want);
                worst = worst.max(e);
                assert!(e <= 1e-12, "fs {fs}, {hz} Hz: {} against {want}", d.response(hz));
            }
            println!("fs {fs}: digital against warped sections, worst relative {worst:.2e}");
        }
    }

    /// The log-log slope `d ln|H| / d ln Ω = Re(p N'/N − p D'/D)` of a section at `p = jΩ`.
    fn slope(s: &Section, omega: f64) -> f64 {
        let p = Complex64::new(0.0, omega);
        let [b0, b1, b2] = s.num;
        let [a0, a1, _] = s.den();
        let n = (2.0 * b2 * p * p + b1 * p) / (b0 + p * (b1 + p * b2));
        let d = (2.0 * p * p + a1 * p) / (a0 + p * (a1 + p));
        (n - d).re
    }

    /// The bound of the module docs on `| |H_digital| / |Wk| − 1 |` at `hz`:
    /// `exp(Σ_k max|σ_k| · |ln r_k|) − 1`, the maximum of the slope `σ_k` over the
    /// interval between `ω` and `Ω_k` taken on 65 points (the interval is under 4 % wide,
    /// across which `σ_k` changes by far less than the bound's own size).
    fn warping_bound(wk: &Weighting, fs: f64, hz: f64) -> f64 {
        let x = PI * hz / fs;
        let omega = 2.0 * PI * hz;
        let b: f64 = wk
            .sections
            .iter()
            .map(|s| {
                let xk = s.w / (2.0 * fs);
                let ln_r = ((x.tan() / x) / (xk.tan() / xk)).ln();
                let max_slope = (0..=64)
                    .map(|i| slope(s, omega * (ln_r * i as f64 / 64.0).exp()).abs())
                    .fold(0.0, f64::max);
                max_slope * ln_r.abs()
            })
            .sum();
        b.exp() - 1.0
    }

    #[test]
    fn digital_magnitude_is_within_the_warping_bound() {
        let wk = Weighting::wk();
        for fs in [1000.0, 2000.0, 400.0] {
            let d = wk.digital(fs).unwrap();
            let (mut worst80, mut worst100, mut bound80, mut at80) = (0.0f64, 0.0f64, 0.0f64, 0.0);
            for i in 1..=10_000 {
                let hz = 0.01 * i as f64;
                let e = (d.response(hz).norm() / wk.magnitude(hz) - 1.0).abs();
                let bound = warping_bound(&wk, fs, hz);
                assert!(e <= bound + 1e-12, "fs {fs}, {hz} Hz: error {e:.3e}, bound {bound:.3e}");
                if hz <= 80.0 {
                    if e > worst80 {
                        (worst80, at80) = (e, hz);
                    }
                    bound80 = bound80.max(bound);
                }
                worst100 = worst100.max(e);
            }
            println!(
                "fs {fs}: worst |rel magnitude error| up to 80 Hz {worst80:.4e} (at {at80} Hz; \
                 bound there up to {bound80:.4e}), up to 100 Hz {worst100:.4e}"
            );
        }
    }

    /// The impulse response from `process`, `len` samples.
    fn impulse_response(d: &DigitalWeighting, len: usize) -> Vec<f64> {
        let mut st = d.state();
        (0..len).map(|n| st.process(d, if n == 0 { 1.0 } else { 0.0 })).collect()
    }

    const EPS: f64 = f64::EPSILON;

    /// A first-order bound on the rounding error `process` makes, as `‖e‖_∞` for an
    /// input with `|x_n| ≤ 1` and as `‖e‖₁` for one with `Σ|x_n| ≤ 1` (an impulse).
    ///
    /// Per sample, biquad `k` computes `y = b0 v + s0` (2 roundings, operands ≤ m),
    /// `s0 = b1 v − a1 y + s1` (4 roundings, operands ≤ 2m, 2m, 4m, m) and
    /// `s1 = b2 v − a2 y` (3, operands ≤ m, m, 2m), with `|b1|, |a1| ≤ 2`, the other
    /// coefficients ≤ 1 (asserted) and `m = max(|v|, |y|, |s0|, |s1|)` at that sample. An
    /// error in `y` acts as one in `s0`, so `s0` takes ≤ `11 ε m` and `s1` ≤ `3 ε m` per
    /// sample; each reaches the output through the ℓ1 gain `G_{k,slot}` from that state.
    /// Bounding `m` (for either input) by `S_k`, the sum of the ℓ1 gains from the input
    /// to `v`, `y`, `s0` and `s1`: `‖e‖ ≤ ε Σ_k S_k (11 G_{k,0} + 3 G_{k,1})`.
    fn recursion_rounding(d: &DigitalWeighting) -> f64 {
        let len = 1 << 18;
        for q in &d.biquads {
            assert!(q.b[1].abs() <= 2.0 && q.a[0].abs() <= 2.0);
            assert!(q.b[0].abs() <= 1.0 && q.b[2].abs() <= 1.0 && q.a[1].abs() <= 1.0);
        }
        let mut s = [0.0f64; 4];
        let mut st = d.state();
        for n in 0..len {
            // The recursion of `process`, keeping the internal signals' ℓ1 norms.
            let mut v = if n == 0 { 1.0 } else { 0.0 };
            for (k, (q, z)) in d.biquads.iter().zip(st.s.iter_mut()).enumerate() {
                let y = q.b[0] * v + z[0];
                z[0] = q.b[1] * v - q.a[0] * y + z[1];
                z[1] = q.b[2] * v - q.a[1] * y;
                s[k] += v.abs() + y.abs() + z[0].abs() + z[1].abs();
                v = y;
            }
        }
        let gain = |k: usize, slot: usize| {
            let mut st = d.state();
            st.s[k][slot] = 1.0;
            (0..len).map(|_| st.process(d, 0.0).abs()).sum::<f64>()
        };
        EPS * (0..4).map(|k| s[k] * (11.0 * gain(k, 0) + 3.0 * gain(k, 1))).sum::<f64>()
    }

    /// A first-order bound on `|H̃ − H|` at `hz`, `H̃` the response of the direct-form
    /// coefficients as stored and `H` = [`DigitalWeighting::response`] (from the `u = z − 1`
    /// coefficients), both against the design they round (the same `K` and `K²` in both).
    ///
    /// Every coefficient is a sum of terms over `d0` (times 2 for `b1`, `a1`), with at
    /// most 8 roundings, so it is within `8 ε` of the exact value relative to the sum of
    /// its terms' magnitudes over `d0`: for `a1`, `a2` those are at most 2 and 1, for `b0`,
    /// `b1`, `b2` (all analogue coefficients being ≥ 0) `n2`, `2 n2`, `n2`. So the direct
    /// form's `z² N(z)` moves by `≤ 32 ε n2`, its `z² D(z)` by `≤ 24 ε`. The `u` forms'
    /// coefficients are sums of non-negative terms (relative error `≤ 8 ε`) and are
    /// evaluated by Horner's rule (a few roundings more): `ΔN_u ≤ 16 ε (n0 + n1|u| +
    /// n2|u|²)`, likewise `ΔD_u`. Then, with `|N_k(z)| = |z² N_k(z)|` on `|z| = 1`,
    /// `|ΔH| ≤ Σ_k |H_{j≠k}| (ΔN_k + |H_k| ΔD_k) / |D_k|`.
    fn coefficient_rounding(d: &DigitalWeighting, hz: f64) -> f64 {
        let theta = 2.0 * PI * hz / d.fs;
        let half = (0.5 * theta).sin();
        let u = Complex64::new(-2.0 * half * half, theta.sin());
        let r = u.norm();
        // Per section: |N|, |D|, ΔN, ΔD.
        let parts: Vec<[f64; 4]> = d
            .biquads
            .iter()
            .map(|q| {
                let [n0, n1, n2] = q.num_u;
                let [e0, e1] = q.den_u;
                let dn = 32.0 * EPS * n2 + 16.0 * EPS * (n0 + r * (n1 + r * n2));
                let dd = 24.0 * EPS + 16.0 * EPS * (e0 + r * (e1 + r));
                [(n0 + u * (n1 + u * n2)).norm(), (e0 + u * (e1 + u)).norm(), dn, dd]
            })
            .collect();
        (0..4)
            .map(|k| {
                let other: f64 =
                    (0..4).filter(|&j| j != k).map(|j| parts[j][0] / parts[j][1]).product();
                let [n, den, dn, dd] = parts[k];
                other * (dn + n / den * dd) / den
            })
            .sum()
    }

    /// `process` on a unit impulse: its DFT equals `response` at the bins, an independent
    /// check of the recursion. After 2¹⁵ samples at 1 kHz (33 s) the slowest mode (the
    /// high-pass, decay rate ω1/√2 = 1.78 s⁻¹) is down by e⁻⁵⁸ (at 400 Hz, by e⁻¹⁴⁶), so
    /// truncation and time aliasing are far below rounding. Allowed: the recursion's
    /// rounding (`‖δh‖₁` bounds every bin), the coefficients' rounding, and the FFT's
    /// (`≤ 5 ε log₂N √N ‖h‖₂` on any bin).
    #[test]
    fn impulse_response_dft_is_the_response() {
        let wk = Weighting::wk();
        for fs in [1000.0, 400.0] {
            let d = wk.digital(fs).unwrap();
            let n = 1 << 15;
            let h = impulse_response(&d, n);
            let fft_err = 5.0
                * EPS
                * (n as f64).log2()
                * (n as f64).sqrt()
                * h.iter().map(|v| v * v).sum::<f64>().sqrt();
            let rec = recursion_rounding(&d);
            let mut x: Vec<Complex64> = h.iter().map(|&v| Complex64::new(v, 0.0)).collect();
            fft::forward(n).process(&mut x);
            let (mut worst, mut worst_ratio) = (0.0f64, 0.0f64);
            for (k, xk) in x.iter().enumerate().take(n / 2 + 1) {
                let hz = k as f64 * fs / n as f64;
                let e = (xk - d.response(hz)).norm();
                let tol = rec + coefficient_rounding(&d, hz) + fft_err;
                worst = worst.max(e);
                worst_ratio = worst_ratio.max(e / tol);
                assert!(
                    e <= tol,
                    "fs {fs}, bin {k}: {xk} against {} (tol {tol:e})",
                    d.response(hz)
                );
            }
            println!(
                "fs {fs}: impulse-response DFT against response, worst |difference| \
                 {worst:.2e}, {worst_ratio:.3} of the allowance (recursion bound {rec:.2e})"
            );
        }
    }

    /// A sinusoid started at rest: after `n0` samples the output differs from the steady
    /// state `Im(H̃ e^{jωn})` by `|Σ_{m>n} h_m x_{n−m}| ≤ T(n0) = Σ_{m>n0} |h_m|` (the
    /// missing past input). Projected onto sin and cos over whole periods, `Re H̃` and
    /// `Im H̃` are then recovered to within `2 (T(n0) + R)` each, `R` the recursion's
    /// rounding, and `H̃` is within the coefficients' rounding of `H`. Also allowed: the
    /// projection sums' rounding (`2 ε len ‖h‖₁`) and the rounding of the phase `ω n`
    /// (`ε ω n ≤ ε ω (n0 + len)` per sample, on the input and the projection alike:
    /// `2 (‖h‖₁ + 1)` times that).
    #[test]
    fn sinusoid_has_the_predicted_amplitude_and_phase() {
        let wk = Weighting::wk();
        let fs = 1000.0;
        let d = wk.digital(fs).unwrap();
        let (n0, len) = (30_000, 10_000);
        let h = impulse_response(&d, 1 << 17);
        let tail: f64 = h[n0 + 1..].iter().map(|v| v.abs()).sum();
        let l1: f64 = h.iter().map(|v| v.abs()).sum();
        let rec = recursion_rounding(&d);
        for hz in [0.5, 1.0, 2.5, 6.3, 16.0, 40.0, 80.0, 100.0] {
            let w = 2.0 * PI * hz / fs;
            let mut st = d.state();
            let (mut s, mut c) = (0.0, 0.0);
            for n in 0..n0 + len {
                let y = st.process(&d, (w * n as f64).sin());
                if n >= n0 {
                    s += y * (w * n as f64).sin();
                    c += y * (w * n as f64).cos();
                }
            }
            let got = Complex64::new(2.0 * s / len as f64, 2.0 * c / len as f64);
            let want = d.response(hz);
            let tol = 4.0 * (tail + rec)
                + coefficient_rounding(&d, hz)
                + 2.0 * EPS * len as f64 * l1
                + 2.0 * (l1 + 1.0) * EPS * w * (n0 + len) as f64;
            let e = (got - want).norm();
            assert!(e <= tol, "{hz} Hz: {got} against {want} (tolerance {tol:e})");
            println!(
                "{hz} Hz: amplitude {:.12} against |H| {:.12}, |difference| {e:.2e} \
                 (allowed {tol:.2e})",
                got.norm(),
                want.norm(),
            );
        }
    }

    /// `(1/π) ∫_0^π g(θ) dθ` by the trapezoid rule on `m` intervals (spectrally accurate
    /// for a smooth periodic `g`: for `|H|²` the error falls as `e^{−m δ}`, `δ ≈ 1.8·10⁻³`
    /// the slowest poles' distance from the unit circle at 1 kHz, so `e^{−470}` here).
    fn mean_over_band(m: usize, g: impl Fn(f64) -> f64) -> f64 {
        let sum: f64 = (0..=m)
            .map(|i| {
                let v = g(PI * i as f64 / m as f64);
                if i == 0 || i == m { 0.5 * v } else { v }
            })
            .sum();
        sum / m as f64
    }

    /// Parseval: `Σ h_n² = (1/π) ∫_0^π |H(e^{jθ})|² dθ`, to within rounding: the recursion's
    /// (`2 max|h| ‖δh‖₁`), the coefficients' (`2 max|H| max|ΔH|`) and the two sums' (`N ε`
    /// times the sum each). The filtered mean square of unit white noise is then that, within
    /// a standard error of `sqrt((2/N)(1/π) ∫_0^π |H|⁴ dθ)` for Gaussian noise (`var(y²)`
    /// summed over the autocovariance: `Σ_k R_k² = (1/π) ∫_0^π |H|⁴`); we allow 5 of them.
    #[test]
    fn white_noise_mean_square_is_the_band_integral() {
        let wk = Weighting::wk();
        let fs = 1000.0;
        let d = wk.digital(fs).unwrap();
        let m = 1 << 18;
        let h2 = |theta: f64| d.response(theta * fs / (2.0 * PI)).norm_sqr();
        let energy = mean_over_band(m, h2);
        let fourth = mean_over_band(m, |t| h2(t).powi(2));
        let nh = 1 << 17;
        let h = impulse_response(&d, nh);
        let sum_h2: f64 = h.iter().map(|v| v * v).sum();
        let max_h = h.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let max_coef = (0..=2000)
            .map(|i| coefficient_rounding(&d, 0.5 * fs * i as f64 / 2000.0))
            .fold(0.0, f64::max);
        let peak =
            (0..=2000).map(|i| d.response(0.5 * fs * i as f64 / 2000.0).norm()).fold(0.0, f64::max);
        let tol = 2.0 * max_h * recursion_rounding(&d)
            + 2.0 * peak * max_coef
            + (nh + m) as f64 * EPS * sum_h2;
        assert!(
            (sum_h2 - energy).abs() <= tol,
            "Σh² {sum_h2} against ∫|H|² {energy} (tol {tol:e})"
        );
        println!("Parseval: Σh² − ∫|H|² = {:.2e} (allowed {tol:.2e})", sum_h2 - energy);

        let (n0, len) = (30_000, 1 << 20);
        let x = gaussian(n0 + len, 20_260_101);
        let mut st = d.state();
        let ms: f64 = x
            .iter()
            .enumerate()
            .map(|(n, &v)| {
                let y = st.process(&d, v);
                if n >= n0 { y * y } else { 0.0 }
            })
            .sum::<f64>()
            / len as f64;
        let se = (2.0 * fourth / len as f64).sqrt();
        println!(
            "white noise: mean square {ms:.6} against ∫|H|² {energy:.6} (Σh² {sum_h2:.6}), \
             {:.2} standard errors",
            (ms - energy) / se
        );
        assert!((ms - energy).abs() <= 5.0 * se);
    }

    #[test]
    fn sampling_rates_out_of_range_are_refused() {
        let wk = Weighting::wk();
        for fs in [399.9, 0.0, -1000.0, f64::NAN, f64::INFINITY, 100_001.0] {
            match wk.digital(fs) {
                Err(SpectralError::InvalidParameter { field: "fs", .. }) => {}
                other => panic!("fs {fs}: {other:?}"),
            }
        }
        let e = wk.digital(100.0).unwrap_err().to_string();
        assert!(e.contains("`fs`") && e.contains("400"), "{e}");
        assert!(wk.digital(400.0).is_ok() && wk.digital(100_000.0).is_ok());
    }

    #[test]
    fn state_is_per_channel_and_starts_at_rest() {
        let d = Weighting::wk().digital(1000.0).unwrap();
        let x = gaussian(2000, 3);
        let (mut a, mut b) = (d.state(), d.state());
        let ya: Vec<f64> = x.iter().map(|&v| a.process(&d, v)).collect();
        let mut c = WeightingState::default();
        for (&v, &y) in x.iter().zip(&ya) {
            assert_eq!(c.process(&d, v), y);
            assert_eq!(b.process(&d, 2.0 * v), 2.0 * y);
        }
    }
}
