use std::f64::consts::PI;

use crate::QuarterCar;

/// How to search a frequency response for its peak: a log-spaced scan, then golden-section
/// refinement in ln w around the best scan point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeakSearch {
    /// Lowest frequency scanned, Hz. By default, 1e-3 Hz.
    pub min_hz: f64,
    /// Highest frequency scanned, Hz. By default, 1e3 Hz.
    pub max_hz: f64,
    /// Number of log-spaced scan points. By default, 2000.
    pub scan_points: usize,
    /// Refinement stops when the bracket in ln w is narrower than this. By default, 1e-10.
    pub tol_ln_w: f64,
}

impl Default for PeakSearch {
    fn default() -> Self {
        Self { min_hz: 1e-3, max_hz: 1e3, scan_points: 2000, tol_ln_w: 1e-10 }
    }
}

/// A peak of a frequency response.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peak {
    /// The peak value (dimensionless gain).
    pub value: f64,
    /// Where it lies, Hz. 0 when the response is largest at the low end of the scan
    /// (a monotonically decreasing response peaks at w = 0).
    pub hz: f64,
}

impl PeakSearch {
    /// The maximum of `f(w)` (w in rad/s) over the scan range.
    pub fn run(&self, f: impl Fn(f64) -> f64) -> Peak {
        let (l0, l1) = ((2.0 * PI * self.min_hz).ln(), (2.0 * PI * self.max_hz).ln());
        let n = self.scan_points.max(3);
        let h = (l1 - l0) / (n - 1) as f64;
        let g = |u: f64| f(u.exp());
        let (mut best, mut best_v) = (0, f64::NEG_INFINITY);
        for i in 0..n {
            let v = g(l0 + i as f64 * h);
            if v > best_v {
                (best, best_v) = (i, v);
            }
        }
        if best == 0 {
            return Peak { value: best_v.max(f(0.0)), hz: 0.0 };
        }
        let (mut a, mut b) =
            (l0 + (best as f64 - 1.0) * h, l0 + ((best + 1).min(n - 1)) as f64 * h);
        let r = 0.5 * (5f64.sqrt() - 1.0);
        let (mut c, mut d) = (b - r * (b - a), a + r * (b - a));
        let (mut gc, mut gd) = (g(c), g(d));
        while b - a > self.tol_ln_w {
            if gc > gd {
                b = d;
                (d, gd) = (c, gc);
                c = b - r * (b - a);
                gc = g(c);
            } else {
                a = c;
                (c, gc) = (d, gd);
                d = a + r * (b - a);
                gd = g(d);
            }
        }
        let u = 0.5 * (a + b);
        let v = g(u);
        if v >= best_v {
            Peak { value: v, hz: u.exp() / (2.0 * PI) }
        } else {
            Peak { value: best_v, hz: (l0 + best as f64 * h).exp() / (2.0 * PI) }
        }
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
    /// and its frequency `roadhold_hz`.
    pub fn roadhold(&self, search: &PeakSearch) -> Peak {
        search.run(|w| (self.h2(w) - 1.0).norm())
    }

    /// The peak of |H1(w)| and its frequency `peak_hz`.
    pub fn peak_h1(&self, search: &PeakSearch) -> Peak {
        search.run(|w| self.h1(w).norm())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
