use std::f64::consts::PI;

use num_complex::Complex64;

use crate::{Mode, ModelError, QuarterCar};

/// How to search a frequency response for its largest value over a band
/// `[min_hz, max_hz]` (by default, every frequency): samples in ln w, then a
/// golden-section refinement of **every** local maximum of the samples, and the largest
/// value found.
///
/// The samples: a log-spaced scan over a window, plus, for each lightly damped mode that
/// the caller names ([`PeakSearch::run_with_modes`]), a dense run of samples across its
/// resonance (a mode of damping ratio ζ has a peak of relative width about 2ζ, which a
/// scan of fixed spacing steps over). The window is the modes' span and three decades
/// beyond on either side, or, without modes, 1e-3–1e3 Hz; either is clipped to the band,
/// and is extended by further decades (up to 1e-12 Hz and 1e12 Hz) while the response
/// still rises at a window edge that is not the band's. With `min_hz = 0`, `f(0)` is a
/// candidate too (a response largest at DC peaks at 0 Hz).
///
/// Every value reported is `f` evaluated at the reported frequency: never an
/// interpolation, so never above the true maximum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeakSearch {
    /// Lowest frequency searched, Hz. By default, 0 (DC included).
    pub min_hz: f64,
    /// Highest frequency searched, Hz. By default, `f64::INFINITY` (every frequency).
    pub max_hz: f64,
    /// Number of log-spaced points of the window's scan. By default, 2000.
    pub scan_points: usize,
    /// Refinement stops when a local maximum's bracket in ln w has shrunk to this fraction
    /// of its starting width (or stops shrinking in floating point). By default, 1e-10.
    pub tol_ln_w: f64,
}

impl Default for PeakSearch {
    fn default() -> Self {
        Self { min_hz: 0.0, max_hz: f64::INFINITY, scan_points: 2000, tol_ln_w: 1e-10 }
    }
}

/// A peak of a frequency response.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peak {
    /// The peak value (dimensionless gain).
    pub value: f64,
    /// Where it lies, Hz. 0 when the response is largest at DC (a monotonically
    /// decreasing response peaks at w = 0).
    pub hz: f64,
}

/// The relative accuracy [`QuarterCar::try_roadhold`] and [`QuarterCar::try_peak_h1`]
/// guarantee.
pub const PEAK_ACCURACY: f64 = 1e-9;

/// The window's scan without modes, Hz.
const WINDOW_HZ: (f64, f64) = (1e-3, 1e3);
/// How far beyond the modes' span the window reaches, as a ratio of frequencies.
const BEYOND_MODES: f64 = 1e3;
/// The furthest an edge extension goes, Hz.
const EXTEND_HZ: (f64, f64) = (1e-12, 1e12);
/// Modes at least this damped are left to the scan (their peaks are broad).
const DENSE_BELOW_DAMPING: f64 = 0.2;
/// A lightly damped mode's samples: this many, spanning ±`MODE_SPAN` ζ in ln w around
/// ln |λ| (the peak lies within about ζ² of it).
const MODE_SAMPLES: usize = 129;
const MODE_SPAN: f64 = 16.0;

impl PeakSearch {
    /// The maximum of `f(w)` (w in rad/s) over the band: the window's scan (1e-3–1e3 Hz
    /// within the band, extended while `f` rises at an open edge) and every local maximum
    /// refined. A peak sharper than the scan's spacing (about 0.7 % in frequency) that
    /// lies away from the samples can be missed: name the system's modes with
    /// [`PeakSearch::run_with_modes`] where they are known.
    pub fn run(&self, f: impl Fn(f64) -> f64) -> Peak {
        self.run_with_modes(f, &[])
    }

    /// As [`PeakSearch::run`], for the response of a system whose modes (eigenvalues)
    /// are `modes`: the window spans them and three decades beyond, and each lightly
    /// damped one (ζ < 0.2) is sampled across its resonance, 129 points over ±16 ζ in
    /// ln w, so that its peak is bracketed however sharp it is.
    pub fn run_with_modes(&self, f: impl Fn(f64) -> f64, modes: &[Mode]) -> Peak {
        let band = (2.0 * PI * self.min_hz.max(0.0), 2.0 * PI * self.max_hz);
        let mags: Vec<f64> = modes
            .iter()
            .map(|m| m.eigenvalue.norm())
            .filter(|m| m.is_finite() && *m > 0.0)
            .collect();
        let (mut lo, mut hi) = if mags.is_empty() {
            (2.0 * PI * WINDOW_HZ.0, 2.0 * PI * WINDOW_HZ.1)
        } else {
            let lo = mags.iter().copied().fold(f64::INFINITY, f64::min) / BEYOND_MODES;
            (lo, mags.iter().copied().fold(0.0, f64::max) * BEYOND_MODES)
        };
        (lo, hi) = (lo.max(band.0), hi.min(band.1));
        if lo.partial_cmp(&hi) != Some(std::cmp::Ordering::Less) {
            // The band lies outside the window: scan the band itself.
            lo = if band.0 > 0.0 { band.0 } else { band.1 * 1e-6 };
            hi = if band.1.is_finite() { band.1 } else { band.0 * 1e6 };
        }
        if !(lo > 0.0 && lo < hi && hi.is_finite()) {
            // A single frequency.
            let w = band.0;
            return Peak { value: f(w), hz: w / (2.0 * PI) };
        }
        let g = |u: f64| f(u.exp());
        let n = self.scan_points.max(3);
        let (l0, l1) = (lo.ln(), hi.ln());
        let h = (l1 - l0) / (n - 1) as f64;
        // (ln w, f) samples, in order of ln w.
        let mut s: Vec<(f64, f64)> = (0..n)
            .map(|i| {
                let u = if i == n - 1 { l1 } else { l0 + i as f64 * h };
                (u, g(u))
            })
            .collect();
        for m in modes {
            let mag = m.eigenvalue.norm();
            let z = m.damping_ratio;
            if !(z < DENSE_BELOW_DAMPING && mag.is_finite() && mag > 0.0) {
                continue;
            }
            let (c, half) = (mag.ln(), (MODE_SPAN * z).max(1e-14));
            let k = (MODE_SAMPLES - 1) as f64;
            for i in 0..MODE_SAMPLES {
                let u = c - half + 2.0 * half * i as f64 / k;
                if u > l0 && u < l1 {
                    s.push((u, g(u)));
                }
            }
        }
        s.sort_by(|a, b| a.0.total_cmp(&b.0));
        s.dedup_by(|a, b| a.0 == b.0);
        // Extend an open edge while f still rises towards it.
        let (ext_lo, ext_hi) =
            ((2.0 * PI * EXTEND_HZ.0).max(band.0).ln(), (2.0 * PI * EXTEND_HZ.1).min(band.1).ln());
        let step = h.max(1e-3);
        while s.len() >= 2 && s[s.len() - 1].1 > s[s.len() - 2].1 && s[s.len() - 1].0 < ext_hi {
            let top = s[s.len() - 1].0;
            let end = (top + 3.0 * std::f64::consts::LN_10).min(ext_hi);
            let k = ((end - top) / step).ceil().max(1.0) as usize;
            for i in 1..=k {
                let u = if i == k { end } else { top + (end - top) * i as f64 / k as f64 };
                s.push((u, g(u)));
            }
        }
        while s.len() >= 2 && s[0].1 > s[1].1 && s[0].0 > ext_lo {
            let bottom = s[0].0;
            let end = (bottom - 3.0 * std::f64::consts::LN_10).max(ext_lo);
            let k = ((bottom - end) / step).ceil().max(1.0) as usize;
            let mut more: Vec<(f64, f64)> = (0..k)
                .map(|i| {
                    let u = if i == 0 { end } else { end + (bottom - end) * i as f64 / k as f64 };
                    (u, g(u))
                })
                .collect();
            more.append(&mut s);
            s = more;
        }
        let mut best = Peak { value: f64::NEG_INFINITY, hz: f64::NAN };
        let mut keep = |value: f64, u: f64| {
            if value > best.value {
                best = Peak { value, hz: u.exp() / (2.0 * PI) };
            }
        };
        let last = s.len() - 1;
        for i in 0..=last {
            let v = s[i].1;
            let rises = i == 0 || v > s[i - 1].1;
            let falls = i == last || v >= s[i + 1].1;
            if !(rises && falls) {
                continue;
            }
            keep(v, s[i].0);
            let (a, b) = (s[i.saturating_sub(1)].0, s[(i + 1).min(last)].0);
            if a < b {
                let (u, gu) = self.golden(&g, a, b);
                keep(gu, u);
            }
        }
        if band.0 == 0.0 {
            let v0 = f(0.0);
            if v0 >= best.value {
                best = Peak { value: v0, hz: 0.0 };
            }
        }
        best
    }

    /// Golden-section search for a maximum of `g` in `[a, b]`: the best point evaluated.
    fn golden(&self, g: &impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> (f64, f64) {
        let r = 0.5 * (5f64.sqrt() - 1.0);
        let stop = self.tol_ln_w * (b - a);
        let (mut c, mut d) = (b - r * (b - a), a + r * (b - a));
        let (mut gc, mut gd) = (g(c), g(d));
        let mut best = if gc >= gd { (c, gc) } else { (d, gd) };
        for _ in 0..200 {
            if !(b - a > stop && a < c && c < d && d < b) {
                break;
            }
            if gc > gd {
                b = d;
                (d, gd) = (c, gc);
                c = b - r * (b - a);
                gc = g(c);
                if gc > best.1 {
                    best = (c, gc);
                }
            } else {
                a = c;
                (c, gc) = (d, gd);
                d = a + r * (b - a);
                gd = g(d);
                if gd > best.1 {
                    best = (d, gd);
                }
            }
        }
        best
    }
}

impl PeakSearch {
    /// Full width (Hz) between the half-power points `f = peak / √2` on either side of
    /// `peak`, found by stepping out in ratios of 1e-4; `f64::INFINITY` when the response
    /// does not fall that far within a factor of 4 of the peak frequency on either side (a
    /// broad peak), or the peak is at 0 Hz.
    pub fn half_power_width(&self, f: impl Fn(f64) -> f64, peak: Peak) -> f64 {
        if peak.hz <= 0.0 {
            return f64::INFINITY;
        }
        let level = peak.value / std::f64::consts::SQRT_2;
        let w0 = 2.0 * PI * peak.hz;
        let side = |up: bool| {
            let mut r = 1.0f64;
            while r < 4.0 {
                r *= 1.0 + 1e-4;
                let w = if up { w0 * r } else { w0 / r };
                if f(w) < level {
                    return Some(w);
                }
            }
            None
        };
        match (side(false), side(true)) {
            (Some(lo), Some(hi)) => (hi - lo) / (2.0 * PI),
            _ => f64::INFINITY,
        }
    }
}

impl QuarterCar {
    /// `roadhold`: the peak over w of |H2(w) − 1|, tyre deflection over road height,
    /// and its frequency `roadhold_hz`, over `search`'s band (see [`PeakSearch`]; the
    /// car's modes bracket its resonances).
    pub fn roadhold(&self, search: &PeakSearch) -> Peak {
        search.run_with_modes(|w| (self.h2(w) - 1.0).norm(), &self.resonances())
    }

    /// The peak of |H1(w)| and its frequency `peak_hz`, over `search`'s band (as
    /// [`QuarterCar::roadhold`]).
    pub fn peak_h1(&self, search: &PeakSearch) -> Peak {
        search.run_with_modes(|w| self.h1(w).norm(), &self.resonances())
    }

    /// [`QuarterCar::roadhold`], checked: accurate to [`PEAK_ACCURACY`] relative.
    ///
    /// # Errors
    /// [`ModelError::InaccuratePeak`] naming the parameters, where the peak lies on a
    /// resonance too sharp to resolve in double precision (damping ratio below about
    /// 2e-11).
    pub fn try_roadhold(&self, search: &PeakSearch) -> Result<Peak, ModelError> {
        let modes = self.resonances();
        let peak = search.run_with_modes(|w| (self.h2(w) - 1.0).norm(), &modes);
        self.checked("roadhold", peak, &modes)
    }

    /// [`QuarterCar::peak_h1`], checked as [`QuarterCar::try_roadhold`].
    ///
    /// # Errors
    /// As [`QuarterCar::try_roadhold`].
    pub fn try_peak_h1(&self, search: &PeakSearch) -> Result<Peak, ModelError> {
        let modes = self.resonances();
        let peak = search.run_with_modes(|w| self.h1(w).norm(), &modes);
        self.checked("peak_h1", peak, &modes)
    }

    /// `peak` if it is accurate: its relative error at a resonance of damping ratio ζ,
    /// where the float resolution of ln w is `ε ≈ 2.2e-16 · max(1, |ln w|) / 2`, is about
    /// `(ε / ζ)²` (a value falls by that much a resolution step from the top).
    fn checked(
        &self,
        output: &'static str,
        peak: Peak,
        modes: &[Mode],
    ) -> Result<Peak, ModelError> {
        let u = (2.0 * PI * peak.hz).ln();
        for m in modes {
            let (z, c) = (m.damping_ratio, m.eigenvalue.norm().ln());
            if !(peak.hz > 0.0 && z < DENSE_BELOW_DAMPING && (u - c).abs() <= MODE_SPAN * z) {
                continue;
            }
            let eps = 0.5 * f64::EPSILON * u.abs().max(1.0);
            let bound = (eps / z).powi(2);
            if bound > PEAK_ACCURACY {
                let p = self.params();
                return Err(ModelError::InaccuratePeak {
                    output,
                    ks: p.ks,
                    cs: p.cs,
                    ms: p.ms,
                    mu: p.mu,
                    kt: p.kt,
                    damping_ratio: z,
                    bound,
                });
            }
        }
        Ok(peak)
    }

    /// The modes for a peak search: the eigenvalues of `A` polished by Newton's method on
    /// the characteristic polynomial (MISSION §2's `R` at w = −jλ), so that a lightly
    /// damped resonance is located to the polynomial's own accuracy rather than the
    /// eigenvalue solver's (`ε ‖A‖`, coarse beside a small mode of a stiff wheel). If the
    /// solver fails, the undamped modes (`c_s = 0`) polished the same way.
    fn resonances(&self) -> Vec<Mode> {
        let (ks, ku, c, xi) = self.scaled();
        let coef = [ks * ku, ku * c, ku + ks * xi + ks, (1.0 + xi) * c, xi];
        let p = |l: Complex64| {
            let (mut v, mut d) = (Complex64::new(0.0, 0.0), Complex64::new(0.0, 0.0));
            for &a in coef.iter().rev() {
                d = d * l + v;
                v = v * l + a;
            }
            (v, d)
        };
        let polish = |mut l: Complex64| {
            let mut r = p(l).0.norm();
            for _ in 0..30 {
                let (v, d) = p(l);
                if d.norm() == 0.0 {
                    break;
                }
                let next = l - v / d;
                let rn = p(next).0.norm();
                if rn.partial_cmp(&r) != Some(std::cmp::Ordering::Less) {
                    break;
                }
                (l, r) = (next, rn);
            }
            l
        };
        let starts: Vec<Complex64> = match self.modes() {
            Ok(m) => m.iter().map(|m| m.eigenvalue).collect(),
            Err(_) => {
                // ξ s² − (K_u + K_s ξ + K_s) s + K_s K_u = 0 in s = w².
                let b = coef[2];
                let disc = (b * b - 4.0 * xi * coef[0]).max(0.0).sqrt();
                [(b - disc) / (2.0 * xi), (b + disc) / (2.0 * xi)]
                    .iter()
                    .map(|s| Complex64::new(-1e-3 * s.sqrt(), s.sqrt()))
                    .collect()
            }
        };
        starts
            .into_iter()
            .map(|l| {
                let l = if l.im > 0.0 { polish(l) } else { l };
                let mag = l.norm();
                let damping_ratio = if l.im == 0.0 { 1.0 } else { -l.re / mag };
                Mode { eigenvalue: l, natural_hz: mag / (2.0 * PI), damping_ratio }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::QuarterCarParams;

    /// An independent reference for the quarter car's peaks, sharing no code with the
    /// search: `|H|² = N(s) / D(s)` in `s = w²`, from the equations of motion in the
    /// physical parameters (not the scaled closed form of `h1`, `h2`):
    /// `Δ = (k_u − M_u s)(k_s − M_s s) − k_s M_s s + j c_s w (k_u − (M_s + M_u) s)`,
    /// `H1 = k_u (k_s + j c_s w) / Δ`, `H2 − 1 = s ((M_s + M_u)(k_s + j c_s w) − M_s M_u s) / Δ`.
    /// Its stationary points are where `d ln(N/D) / ds = N'/N − D'/D` changes sign (a
    /// maximum where it falls through zero) on a log scan of s over 1e-24–1e24, bisected in ln s to the
    /// floating-point limit; the limits at DC and at infinity are candidates too. Every
    /// local maximum `(value, hz)`, and the largest.
    pub(crate) fn reference(p: QuarterCarParams, wheel: bool) -> (Peak, Vec<Peak>) {
        let QuarterCarParams { ms, mu, kt, ks, cs } = p;
        let m = ms + mu;
        // (value², d ln value² / ds) at s.
        let eval = |s: f64| {
            let re = (kt - mu * s) * (ks - ms * s) - ks * ms * s;
            let dre = -mu * (ks - ms * s) - ms * (kt - mu * s) - ks * ms;
            let im2 = cs * cs * s * (kt - m * s).powi(2);
            let dim2 = cs * cs * (kt - m * s).powi(2) - 2.0 * m * cs * cs * s * (kt - m * s);
            let (d, dd) = (re * re + im2, 2.0 * re * dre + dim2);
            let (n, dn) = if wheel {
                let a = (m * ks - ms * mu * s).powi(2) + m * m * cs * cs * s;
                let da = -2.0 * ms * mu * (m * ks - ms * mu * s) + m * m * cs * cs;
                (s * s * a, 2.0 * s * a + s * s * da)
            } else {
                (kt * kt * (ks * ks + cs * cs * s), kt * kt * cs * cs)
            };
            (n / d, dn / n - dd / d)
        };
        let (l0, l1, n) = ((1e-24f64).ln(), (1e24f64).ln(), 400_000);
        let at = |i: usize| l0 + (l1 - l0) * i as f64 / n as f64;
        let peak = |u: f64, v2: f64| Peak { value: v2.sqrt(), hz: (0.5 * u).exp() / (2.0 * PI) };
        let mut maxima = Vec::new();
        let mut prev = eval(at(0).exp()).1;
        for i in 1..=n {
            let slope = eval(at(i).exp()).1;
            if prev > 0.0 && slope <= 0.0 {
                let (mut a, mut b) = (at(i - 1), at(i));
                for _ in 0..200 {
                    let c = 0.5 * (a + b);
                    if c <= a || c >= b {
                        break;
                    }
                    if eval(c.exp()).1 > 0.0 {
                        a = c;
                    } else {
                        b = c;
                    }
                }
                let (va, vb) = (eval(a.exp()).0, eval(b.exp()).0);
                maxima.push(if va >= vb { peak(a, va) } else { peak(b, vb) });
            }
            prev = slope;
        }
        let limits = if wheel {
            [Peak { value: 0.0, hz: 0.0 }, Peak { value: 1.0, hz: f64::INFINITY }]
        } else {
            [Peak { value: 1.0, hz: 0.0 }, Peak { value: 0.0, hz: f64::INFINITY }]
        };
        let best = maxima
            .iter()
            .chain(&limits)
            .copied()
            .max_by(|a, b| a.value.total_cmp(&b.value))
            .expect("candidates");
        (best, maxima)
    }

    fn at(ks: f64, cs: f64) -> QuarterCarParams {
        QuarterCarParams { ks, cs, ..QuarterCarParams::default() }
    }

    /// Both peaks of a car against the reference: the value to `rel` relative, the
    /// frequency to 1e-6 (a flat peak fixes its value far better than its place).
    fn check(p: QuarterCarParams, rel: f64) -> usize {
        let c = p.build().unwrap();
        let s = PeakSearch::default();
        let mut refused = 0;
        for (wheel, got) in [(true, c.try_roadhold(&s)), (false, c.try_peak_h1(&s))] {
            let got = match got {
                Ok(got) => got,
                Err(e @ ModelError::InaccuratePeak { damping_ratio, .. }) => {
                    // Refused only where the resonance is too sharp, naming the car.
                    assert!(damping_ratio < 1e-10, "{p:?}: {e}");
                    assert!(e.to_string().contains(&format!("k_s = {} N/m", p.ks)), "{e}");
                    refused += 1;
                    continue;
                }
                Err(e) => panic!("{p:?}: {e}"),
            };
            let (want, _) = reference(p, wheel);
            let err = (got.value / want.value - 1.0).abs();
            assert!(err < rel, "{p:?} wheel={wheel}: {got:?} vs reference {want:?} ({err:.1e})");
            // A flat peak fixes its value far better than its place: the frequencies agree
            // to 1e-6, or the response at the reference's is the peak's value to 1e-12.
            if want.hz.is_finite() && want.hz > 0.0 && (got.hz / want.hz - 1.0).abs() >= 1e-6 {
                let w = 2.0 * PI * want.hz;
                let there = if wheel { (c.h2(w) - 1.0).norm() } else { c.h1(w).norm() };
                assert!((there / got.value - 1.0).abs() < 1e-12, "{p:?}: {got:?} vs {want:?}");
            }
        }
        refused
    }

    /// Issue 24 item 1: where |H2 − 1| has two near-tied peaks (≈2.7 Hz and ≈12 Hz), the
    /// search reported the lower one (by up to 1e-5). Two walks across the tie through
    /// the minimax optimum near (44530, 4347), where the peaks' lead changes by about
    /// 9e-6 per N/m of k_s and 2e-4 per N·s/m of c_s: 101 points of k_s 44527–44532 at
    /// c_s = 4347, 51 of c_s 4346.9–4347.1 at k_s = 44530 (the lead within ±3e-5), and a
    /// coarse walk of k_s 44000–45000: `roadhold` equals the reference's global maximum
    /// to 1e-9 everywhere, and the walks do cross the tie (each peak leads somewhere).
    #[test]
    fn roadhold_across_the_tie_line() {
        let mut leads = [false, false];
        let walks = (0..=100)
            .map(|i| at(44_527.0 + 0.05 * i as f64, 4347.0))
            .chain((0..=50).map(|i| at(44_530.0, 4346.9 + 0.004 * i as f64)))
            .chain((0..=40).map(|i| at(44_000.0 + 25.0 * i as f64, 4347.0)));
        for p in walks {
            let got = p.build().unwrap().roadhold(&PeakSearch::default());
            let (want, maxima) = reference(p, true);
            assert!(maxima.len() >= 2, "{p:?}: {maxima:?}");
            leads[usize::from(want.hz > 6.0)] = true;
            let err = (got.value / want.value - 1.0).abs();
            assert!(err < 1e-9, "{p:?}: {got:?} vs reference {want:?} ({err:.1e})");
            assert!((got.hz / want.hz - 1.0).abs() < 1e-6, "{p:?}: {got:?} vs {want:?}");
        }
        assert_eq!(leads, [true, true], "the walk crosses the tie");
    }

    /// Issue 24 item 8: a wheel mode above the old scan's 1 kHz (`k_u = 1e9`: 68.2 at
    /// 999.99 Hz for 158.1 at 1006.6 Hz; `M_u = 1e-3`), and a mode too sharp for the scan
    /// (`k_s = 0.1, c_s = 1e-6`: ζ ≈ 3e-10 at the wheel): exact to 1e-9.
    #[test]
    fn peaks_at_extreme_parameters() {
        for p in [
            QuarterCarParams { ks: 1e3, cs: 1e3, kt: 1e9, ..QuarterCarParams::default() },
            QuarterCarParams { mu: 1e-3, ..QuarterCarParams::default() },
            at(0.1, 1e-6),
            at(1e5, 1e-6),
            at(1e2, 1e7),
            QuarterCarParams { ks: 1e3, cs: 1e3, kt: 1e-3, ..QuarterCarParams::default() },
            QuarterCarParams { ks: 1e3, cs: 1e3, ms: 1e6, ..QuarterCarParams::default() },
        ] {
            assert_eq!(check(p, 1e-9), 0, "{p:?} answered");
        }
    }

    /// Random cars far beyond a passenger car's range (log-uniform M_s 1–1e4 kg, M_u
    /// 1e-3–1e3 kg, k_u 1e2–1e10 N/m, k_s 1e-1–1e7 N/m, c_s 1e-6–1e6 N·s/m): both peaks
    /// against the reference to 1e-9, or refused where a resonance is too sharp for double
    /// precision (ζ < 1e-10; a few of the 300).
    #[test]
    fn peaks_of_random_cars_match_the_reference() {
        let mut refused = 0;
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut log = |lo: f64, hi: f64| 10f64.powf(lo + (hi - lo) * uniform());
        for _ in 0..300 {
            let p = QuarterCarParams {
                ms: log(0.0, 4.0),
                mu: log(-3.0, 3.0),
                kt: log(2.0, 10.0),
                ks: log(-1.0, 7.0),
                cs: log(-6.0, 6.0),
            };
            refused += check(p, 1e-9);
        }
        assert!(refused < 30, "{refused} of 600 peaks refused");
        eprintln!("{refused} of 600 peaks refused");
    }

    /// A generic response with two resonances whose values are within 1e-6 of each other,
    /// the higher one the sharper (so a scan's best sample lies on the lower), and one
    /// above the scan's 1 kHz window: the search refines every local maximum and extends
    /// an edge where the response still rises.
    #[test]
    fn generic_search_refines_every_local_maximum() {
        // |1 / (1 − r² + 2jζ r)| peaks at r = sqrt(1 − 2ζ²) with 1 / (2ζ sqrt(1 − ζ²)).
        let res = |w: f64, w0: f64, z: f64| {
            let r = w / w0;
            1.0 / ((1.0 - r * r).powi(2) + (2.0 * z * r).powi(2)).sqrt()
        };
        let top = |z: f64| 1.0 / (2.0 * z * (1.0 - z * z).sqrt());
        let (z1, w1, z2, w2) = (0.3, 10.0, 0.05, 300.0);
        // The second, sharper resonance scaled so that its top is 1e-6 above the first's.
        let want = top(z1) * (1.0 + 1e-6);
        let k = want / top(z2);
        let f = |w: f64| res(w, w1, z1).max(k * res(w, w2, z2));
        let p = PeakSearch::default().run(f);
        assert!((p.value / want - 1.0).abs() < 1e-12, "{p:?} vs {want}");
        let f = |w: f64| res(w, 2.0 * PI * 5000.0, 0.01);
        let p = PeakSearch::default().run(f);
        assert!((p.value / top(0.01) - 1.0).abs() < 1e-12, "{p:?}");
        assert!((p.hz / (5000.0 * (1.0 - 2e-4f64).sqrt()) - 1.0).abs() < 1e-6, "{p:?}");
        // A band: the largest value within it.
        let band = PeakSearch { min_hz: 1.0, max_hz: 4.0, ..PeakSearch::default() };
        let p = band.run(|w| res(w, 2.0 * PI * 10.0, 0.1));
        assert!((p.value / res(2.0 * PI * 4.0, 2.0 * PI * 10.0, 0.1) - 1.0).abs() < 1e-15);
    }

    /// The search's cost stays a scan's: at most about 2.5 × the scan's points evaluated
    /// for a passenger car.
    #[test]
    fn evaluations_stay_bounded() {
        use std::cell::Cell;
        let c = QuarterCar::new(44_530.0, 4347.0).unwrap();
        let count = Cell::new(0usize);
        let s = PeakSearch::default();
        s.run_with_modes(
            |w| {
                count.set(count.get() + 1);
                (c.h2(w) - 1.0).norm()
            },
            &c.resonances(),
        );
        assert!(count.get() < 5 * s.scan_points / 2, "{} evaluations", count.get());
    }

    /// Against a brute-force scan 1000× denser than the default, over the map's corners
    /// and centre: the refined peak is never below the scan's best (to 1e-6 relative),
    /// and lies where the scan puts it.
    #[test]
    fn refined_peaks_match_dense_scan() {
        let dense = PeakSearch { scan_points: 2_000_000, tol_ln_w: 1.0, ..PeakSearch::default() };
        for ks in [1e2, 1e3, 1e4, 1e5] {
            for cs in [1e2, 1e3, 1e4, 1e5] {
                let c = QuarterCar::new(ks, cs).unwrap();
                for (fast, brute) in [
                    (c.roadhold(&PeakSearch::default()), c.roadhold(&dense)),
                    (c.peak_h1(&PeakSearch::default()), c.peak_h1(&dense)),
                ] {
                    let rel = (fast.value - brute.value) / brute.value;
                    assert!(rel > -1e-6 && rel < 1e-6, "ks={ks} cs={cs}: {fast:?} {brute:?}");
                    if brute.hz > 0.0 {
                        assert!((fast.hz / brute.hz - 1.0).abs() < 1e-3, "{fast:?} {brute:?}");
                    }
                }
            }
        }
    }

    /// A second-order resonance has half-power width 2ζ f₀ (to first order in ζ).
    #[test]
    fn half_power_width_of_a_resonance() {
        let (w0, z) = (10.0, 0.01);
        let f = |w: f64| {
            let r = w / w0;
            1.0 / ((1.0 - r * r).powi(2) + (2.0 * z * r).powi(2)).sqrt()
        };
        let s = PeakSearch::default();
        let width = s.half_power_width(f, s.run(f));
        let want = 2.0 * z * w0 / (2.0 * PI);
        assert!((width / want - 1.0).abs() < 0.01, "{width} vs {want}");
    }

    #[test]
    fn finds_a_known_resonance() {
        // 1 / |1 - (w/w0)² + 2jζ w/w0| peaks at w0 sqrt(1 - 2ζ²) with 1/(2ζ sqrt(1-ζ²)).
        let (w0, z) = (10.0, 0.05);
        let p = PeakSearch::default().run(|w| {
            let r = w / w0;
            1.0 / ((1.0 - r * r).powi(2) + (2.0 * z * r).powi(2)).sqrt()
        });
        let want_w = w0 * (1.0 - 2.0 * z * z).sqrt();
        assert!((p.hz * 2.0 * PI / want_w - 1.0).abs() < 1e-6);
        assert!((p.value * 2.0 * z * (1.0 - z * z).sqrt() - 1.0).abs() < 1e-9);
    }
}
