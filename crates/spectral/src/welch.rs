use std::f64::consts::PI;
use std::sync::Arc;

use num_complex::Complex64;
use rustfft::Fft;

use crate::error::{SpectralError, check_dt};
use crate::spectrum::Spectrum;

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

/// Unscaled per-bin sums over the segments of an input `z` and outputs `x`.
struct Sums {
    zz: Vec<f64>,
    zx: Vec<Vec<Complex64>>,
    xx: Vec<Vec<f64>>,
    segments: usize,
}

/// A segment length's window and FFT plan, built once per thread: estimating many
/// records of one length (a map's cells) would otherwise spend its time planning and
/// evaluating cosines. A few lengths are kept, because a study that estimates nested
/// prefixes of one record alternates between them.
struct Plan {
    len: usize,
    window: Window,
    values: Arc<Vec<f64>>,
    fft: Arc<dyn Fft<f64>>,
}

/// Plans kept per thread.
const PLANS: usize = 8;

thread_local! {
    static PLAN: std::cell::RefCell<Vec<Plan>> = const { std::cell::RefCell::new(Vec::new()) };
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

    fn plan(&self) -> (Arc<Vec<f64>>, Arc<dyn Fft<f64>>) {
        PLAN.with(|cell| {
            let mut cache = cell.borrow_mut();
            if let Some(p) =
                cache.iter().find(|p| p.len == self.segment_len && p.window == self.window)
            {
                return (p.values.clone(), p.fft.clone());
            }
            let values = Arc::new(self.window_values());
            let fft = crate::fft::forward(self.segment_len);
            if cache.len() == PLANS {
                cache.remove(0);
            }
            cache.push(Plan {
                len: self.segment_len,
                window: self.window,
                values: values.clone(),
                fft: fft.clone(),
            });
            (values, fft)
        })
    }

    fn hop(&self) -> usize {
        (((1.0 - self.overlap) * self.segment_len as f64).round() as usize).max(1)
    }

    /// One-sided auto-spectrum of `x` (per rad/s).
    ///
    /// # Errors
    /// [`SpectralError::TooShort`] when `x` holds less than one segment;
    /// [`SpectralError::InvalidParameter`] for a bad parameter or `dt`.
    pub fn psd(&self, x: &[f64], dt: f64) -> Result<Spectrum<f64>, SpectralError> {
        let s = self.sums(x, &[], dt)?;
        Ok(self.scaled(s.zz, self.scale(s.segments, dt), s.segments, dt))
    }

    /// One-sided cross-spectrum `G_xy = conj(X) Y` scaling (per rad/s).
    ///
    /// # Errors
    /// [`SpectralError::TooShort`], [`SpectralError::LengthMismatch`] or
    /// [`SpectralError::InvalidParameter`].
    pub fn csd(&self, x: &[f64], y: &[f64], dt: f64) -> Result<Spectrum<Complex64>, SpectralError> {
        if std::ptr::eq(x, y) {
            // One FFT per segment instead of two; `conj(X) X` is real anyway.
            let s = self.psd(x, dt)?;
            let values = s.values.iter().map(|&g| Complex64::new(g, 0.0)).collect();
            return Ok(Spectrum { dw: s.dw, values, segments: s.segments });
        }
        let mut s = self.sums(x, &[y], dt)?;
        let zx = s.zx.pop().expect("one output");
        Ok(self.scaled(zx, self.scale(s.segments, dt), s.segments, dt))
    }

    /// `(G_zz, G_zx, G_xx)` of an input `z` and output `x` from one pass (two FFTs per
    /// segment), equal to [`Welch::psd`] and [`Welch::csd`] called separately up to
    /// round-off.
    /// Use it to accumulate runs with [`Spectrum::accumulate`] before
    /// [`crate::TransferEstimate::from_spectra`].
    ///
    /// # Errors
    /// As [`Welch::csd`].
    #[allow(clippy::type_complexity)]
    pub fn spectra(
        &self,
        z: &[f64],
        x: &[f64],
        dt: f64,
    ) -> Result<(Spectrum<f64>, Spectrum<Complex64>, Spectrum<f64>), SpectralError> {
        let (zz, mut outs) = self.spectra_many(z, &[x], dt)?;
        let (zx, xx) = outs.pop().expect("one output");
        Ok((zz, zx, xx))
    }

    /// `G_zz` and, for every output `x_j`, `(G_zx_j, G_x_jx_j)` from one pass: the input's
    /// FFT is taken once per segment and shared, and outputs go two to a complex FFT, so
    /// `n` outputs cost `1 + ⌈n/2⌉` FFTs per segment. Equal to [`Welch::spectra`] on each
    /// pair up to round-off (the two-for-one split adds and subtracts bins).
    ///
    /// # Errors
    /// As [`Welch::csd`].
    #[allow(clippy::type_complexity)]
    pub fn spectra_many(
        &self,
        z: &[f64],
        xs: &[&[f64]],
        dt: f64,
    ) -> Result<(Spectrum<f64>, Vec<(Spectrum<Complex64>, Spectrum<f64>)>), SpectralError> {
        let s = self.sums(z, xs, dt)?;
        let (n, c) = (s.segments, self.scale(s.segments, dt));
        let outs =
            s.zx.into_iter()
                .zip(s.xx)
                .map(|(zx, xx)| (self.scaled(zx, c, n, dt), self.scaled(xx, c, n, dt)))
                .collect();
        Ok((self.scaled(s.zz, c, n, dt), outs))
    }

    fn sums(&self, z: &[f64], xs: &[&[f64]], dt: f64) -> Result<Sums, SpectralError> {
        self.check()?;
        check_dt(dt)?;
        for x in xs {
            if x.len() != z.len() {
                return Err(SpectralError::LengthMismatch(z.len(), x.len()));
            }
        }
        let l = self.segment_len;
        if z.len() < l {
            return Err(SpectralError::TooShort { len: z.len(), segment_len: l });
        }
        let (win, fft) = self.plan();
        let nb = l / 2 + 1;
        let mut s = Sums {
            zz: vec![0.0; nb],
            zx: vec![vec![Complex64::default(); nb]; xs.len()],
            xx: vec![vec![0.0; nb]; xs.len()],
            segments: 0,
        };
        let (mut bz, mut bx) = (vec![Complex64::default(); l], vec![Complex64::default(); l]);
        let mut scratch = vec![Complex64::default(); fft.get_inplace_scratch_len()];
        let hop = self.hop();
        let mut start = 0;
        while start + l <= z.len() {
            for i in 0..l {
                bz[i] = Complex64::new(z[start + i] * win[i], 0.0);
            }
            fft.process_with_scratch(&mut bz, &mut scratch);
            for k in 0..nb {
                s.zz[k] += bz[k].norm_sqr();
            }
            // Two real outputs share one complex FFT: with c = FFT(x + j y),
            // X_k = (c_k + conj(c_{L−k})) / 2 and Y_k = (c_k − conj(c_{L−k})) / (2j).
            for (pair, chunk) in xs.chunks(2).enumerate() {
                for i in 0..l {
                    let re = chunk[0][start + i] * win[i];
                    let im = chunk.get(1).map_or(0.0, |y| y[start + i] * win[i]);
                    bx[i] = Complex64::new(re, im);
                }
                fft.process_with_scratch(&mut bx, &mut scratch);
                for k in 0..nb {
                    let (c, m) = (bx[k], bx[(l - k) % l].conj());
                    let x = 0.5 * (c + m);
                    s.zx[2 * pair][k] += bz[k].conj() * x;
                    s.xx[2 * pair][k] += x.norm_sqr();
                    if chunk.len() == 2 {
                        let y = Complex64::new(0.0, -0.5) * (c - m);
                        s.zx[2 * pair + 1][k] += bz[k].conj() * y;
                        s.xx[2 * pair + 1][k] += y.norm_sqr();
                    }
                }
            }
            s.segments += 1;
            start += hop;
        }
        Ok(s)
    }

    /// The one-sided per-rad/s scale of the crate docs for `segments` segments: the
    /// interior bins' factor `dt / (π L U S)`.
    fn scale(&self, segments: usize, dt: f64) -> f64 {
        let l = self.segment_len;
        let (win, _) = self.plan();
        let u = win.iter().map(|v| v * v).sum::<f64>() / l as f64;
        dt / (PI * l as f64 * u * segments as f64)
    }

    /// Applies `scale` (from [`Welch::scale`]; halved at DC and Nyquist) to per-bin sums,
    /// in place (a study estimates thousands of spectra; fresh buffers cost page faults).
    fn scaled<T>(&self, mut sums: Vec<T>, scale: f64, segments: usize, dt: f64) -> Spectrum<T>
    where
        T: Copy + std::ops::Mul<f64, Output = T>,
    {
        let l = self.segment_len;
        for (k, a) in sums.iter_mut().enumerate() {
            let edge = k == 0 || (l.is_multiple_of(2) && k == l / 2);
            *a = *a * if edge { 0.5 * scale } else { scale };
        }
        Spectrum { dw: 2.0 * PI / (l as f64 * dt), values: sums, segments }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testsignal::gaussian;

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

    /// The one-pass spectra equal the separate calls to round-off, for one output and for
    /// two sharing a complex FFT (and an odd third on its own).
    #[test]
    fn spectra_equal_separate_calls() {
        let dt = 1e-2;
        let z = gaussian(20_000, 3);
        let x: Vec<f64> = z.iter().zip(gaussian(20_000, 4)).map(|(a, b)| a + 0.5 * b).collect();
        let y: Vec<f64> = z.iter().zip(gaussian(20_000, 5)).map(|(a, b)| 0.3 * a - b).collect();
        let welch = Welch { segment_len: 256, ..Welch::default() };
        let close = |a: &[f64], b: &[f64]| {
            let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            a.iter().zip(b).all(|(u, v)| (u - v).abs() <= 1e-12 * scale)
        };
        let (gzz, gzx, gxx) = welch.spectra(&z, &x, dt).unwrap();
        assert_eq!(gzz, welch.psd(&z, dt).unwrap());
        let sep = welch.csd(&z, &x, dt).unwrap();
        let re = |s: &Spectrum<Complex64>| {
            s.values.iter().flat_map(|c| [c.re, c.im]).collect::<Vec<_>>()
        };
        assert!(close(&re(&gzx), &re(&sep)));
        assert!(close(&gxx.values, &welch.psd(&x, dt).unwrap().values));
        let (_, many) = welch.spectra_many(&z, &[&x, &y, &x], dt).unwrap();
        assert!(close(&re(&many[0].0), &re(&sep)));
        assert!(close(&re(&many[1].0), &re(&welch.csd(&z, &y, dt).unwrap())));
        assert!(close(&many[1].1.values, &welch.psd(&y, dt).unwrap().values));
        assert!(close(&re(&many[2].0), &re(&sep)));
    }

    /// With no overlap and records a whole number of segments long, the segments of two
    /// records are exactly those of their concatenation, so accumulating the two spectra
    /// must reproduce the spectrum of the concatenation (to rounding).
    #[test]
    fn accumulating_runs_averages_all_their_segments() {
        let dt = 1e-3;
        let welch = Welch { segment_len: 128, overlap: 0.0, ..Welch::default() };
        let (a, b) = (gaussian(128 * 3, 11), gaussian(128 * 5, 12));
        let whole = welch.psd(&[a.clone(), b.clone()].concat(), dt).unwrap();
        let mut acc = Spectrum { dw: 0.0, values: Vec::new(), segments: 0 };
        acc.accumulate(&welch.psd(&a, dt).unwrap()).unwrap();
        acc.accumulate(&welch.psd(&b, dt).unwrap()).unwrap();
        assert_eq!(acc.segments, 8);
        assert_eq!(acc.dw, whole.dw);
        for (g, w) in acc.values.iter().zip(&whole.values) {
            assert!((g - w).abs() <= 1e-12 * w.abs(), "{g} vs {w}");
        }
        let cross = welch.csd(&a, &a.iter().map(|v| -v).collect::<Vec<_>>(), dt).unwrap();
        let mut c2 = cross.clone();
        c2.accumulate(&cross).unwrap();
        assert_eq!(c2.segments, 6);
        let other = Welch { segment_len: 64, ..welch }.psd(&a, dt).unwrap();
        let err = acc.accumulate(&other).unwrap_err();
        assert!(err.to_string().contains("`dw`"), "{err}");
    }

    #[test]
    fn bad_parameters_are_named() {
        let w = Welch { overlap: 1.0, ..Welch::default() };
        assert!(w.psd(&[0.0; 10_000], 1.0).unwrap_err().to_string().contains("`overlap` = 1"));
        let w = Welch::default();
        assert!(matches!(w.psd(&[0.0; 10], 1.0), Err(SpectralError::TooShort { .. })));
        assert!(w.psd(&[0.0; 10_000], 0.0).unwrap_err().to_string().contains("`dt` = 0"));
    }
}
