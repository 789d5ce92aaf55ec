//! Linear-phase low-pass FIR filters: Kaiser-windowed sinc, lengthened until a dense
//! check of the realised response meets the targets.

use std::f64::consts::PI;

use num_complex::Complex64;
use rustfft::FftPlanner;

/// Longest filter we agree to design; beyond it the transition band asked for is too
/// narrow to be a sensible anti-alias filter.
pub(crate) const MAX_TAPS: usize = 1 << 21;

/// Bands of a low-pass in cycles per sample, `0 < pass_edge < stop_edge ≤ 0.5`, and the
/// tolerances it must meet.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LowPassSpec {
    pub pass_edge: f64,
    pub stop_edge: f64,
    /// Largest `|H|` allowed on `[stop_edge, 0.5]`.
    pub max_stop: f64,
    /// Largest `||H| − 1|` allowed on the passband, and largest `|H| − 1` anywhere.
    pub max_dev: f64,
}

/// What a dense check of a filter's amplitude response found.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Measured {
    pub dev: f64,
    pub stop: f64,
}

impl LowPassSpec {
    /// Kaiser's length estimate for attenuation `atten_db`.
    pub(crate) fn kaiser_length(&self, atten_db: f64) -> usize {
        let n = (atten_db - 7.95) / (14.36 * (self.stop_edge - self.pass_edge));
        odd(n.ceil().max(1.0) as usize + 1)
    }

    /// The shortest Kaiser-windowed sinc we find that meets the spec: for a few window
    /// shapes around Kaiser's `β` for the target attenuation, the shortest passing odd
    /// length is bracketed from Kaiser's estimate and found by bisection.
    pub(crate) fn design(&self) -> Vec<f64> {
        let target_db = -20.0 * self.max_stop.log10();
        let estimate = self.kaiser_length(target_db + 1.0);
        // The β search pays off on short filters (the first stages, where most of the
        // cost is); on long ones one shape with a margin is enough, and the length is
        // only resolved to 0.5 % because every check costs an FFT of 8 L points.
        let (margins, resolution): (&[f64], usize) = if estimate < 4096 {
            (&[0.5, 1.0, 2.0, 3.0, 4.0], 2)
        } else {
            (&[2.0], estimate / 200)
        };
        let mut best: Option<Vec<f64>> = None;
        for &margin in margins {
            let beta = kaiser_beta(target_db + margin);
            let cutoff = 0.5 * (self.pass_edge + self.stop_edge);
            let attempt = |len: usize| {
                let taps = windowed_sinc(len, cutoff, beta);
                let m = self.measure(&taps);
                (m.stop <= self.max_stop && m.dev <= self.max_dev).then_some(taps)
            };
            let limit = best.as_ref().map_or(usize::MAX, Vec::len);
            // Bracket: `fail` is a length too short (or 1), `kept` meets the spec.
            let mut fail = 1;
            let mut len = odd(estimate * 7 / 8).max(3);
            let first_pass = loop {
                if len >= limit {
                    break None;
                }
                match attempt(len) {
                    Some(taps) => break Some(taps),
                    None => {
                        fail = len;
                        len = odd(len + (len / 16).max(2));
                    }
                }
            };
            let Some(mut kept) = first_pass else { continue };
            if fail == 1 {
                // Kaiser's estimate was generous: step down until a length fails.
                loop {
                    let shorter = odd(kept.len() * 15 / 16).min(kept.len() - 2);
                    if shorter < 3 {
                        break;
                    }
                    match attempt(shorter) {
                        Some(taps) => kept = taps,
                        None => {
                            fail = shorter;
                            break;
                        }
                    }
                }
            }
            while kept.len() - fail > resolution.max(2) {
                let mid = odd((fail + kept.len()) / 2);
                let mid = if mid >= kept.len() { kept.len() - 2 } else { mid };
                match attempt(mid) {
                    Some(taps) => kept = taps,
                    None => fail = mid,
                }
            }
            if best.as_ref().is_none_or(|b| kept.len() < b.len()) {
                best = Some(kept);
            }
        }
        best.expect("some window shape meets the spec at some length")
    }

    /// Worst passband deviation (with any overshoot elsewhere) and worst stopband gain,
    /// sampled at 8 points per `1/L` — a ripple lobe is about `1/L` wide, so the sampled
    /// maximum is within cos(π/16) ≈ 2 % of the true one, which `max_stop` must absorb —
    /// plus the exact values at both band edges, where the extremes sit.
    pub(crate) fn measure(&self, taps: &[f64]) -> Measured {
        let n = (8 * taps.len()).next_power_of_two().max(4096);
        let mut buf = vec![Complex64::default(); n];
        for (b, &t) in buf.iter_mut().zip(taps) {
            *b = Complex64::new(t, 0.0);
        }
        FftPlanner::new().plan_fft_forward(n).process(&mut buf);
        let edge_pass = amplitude(taps, self.pass_edge).abs();
        let edge_stop = amplitude(taps, self.stop_edge).abs();
        let mut m = Measured { dev: (edge_pass - 1.0).abs(), stop: edge_stop };
        for (j, b) in buf[..=n / 2].iter().enumerate() {
            let (nu, g) = (j as f64 / n as f64, b.norm());
            if nu >= self.stop_edge {
                m.stop = m.stop.max(g);
            } else if nu <= self.pass_edge {
                m.dev = m.dev.max((g - 1.0).abs());
            } else {
                m.dev = m.dev.max(g - 1.0);
            }
        }
        m
    }
}

/// Zero-phase amplitude of a symmetric odd-length filter at `nu` cycles per sample.
pub(crate) fn amplitude(taps: &[f64], nu: f64) -> f64 {
    let centre = (taps.len() - 1) / 2;
    let omega = 2.0 * PI * nu;
    taps.iter().enumerate().map(|(k, &h)| h * (omega * (k as f64 - centre as f64)).cos()).sum()
}

fn odd(n: usize) -> usize {
    n | 1
}

/// Kaiser's window shape for a stopband attenuation in dB (above 50 dB).
fn kaiser_beta(atten_db: f64) -> f64 {
    0.1102 * (atten_db - 8.7)
}

/// Sinc of cutoff `fc` (cycles/sample) under a Kaiser window, scaled to unit DC gain.
/// Taps are computed from the distance to the centre, so they are exactly symmetric and
/// the filter's delay is exactly `(len − 1)/2`.
fn windowed_sinc(len: usize, fc: f64, beta: f64) -> Vec<f64> {
    let centre = (len - 1) / 2;
    let i0_beta = bessel_i0(beta);
    let mut taps: Vec<f64> = (0..len)
        .map(|k| {
            let t = k.abs_diff(centre) as f64;
            let x = 2.0 * PI * fc * t;
            let sinc = if t == 0.0 { 1.0 } else { x.sin() / x };
            let r = if centre == 0 { 0.0 } else { t / centre as f64 };
            sinc * bessel_i0(beta * (1.0 - r * r).max(0.0).sqrt()) / i0_beta
        })
        .collect();
    let sum: f64 = taps.iter().sum();
    taps.iter_mut().for_each(|h| *h /= sum);
    taps
}

/// Modified Bessel function `I₀` by its power series, which converges for every `x`
/// and fast for the `x ≤ 15` a Kaiser window needs.
fn bessel_i0(x: f64) -> f64 {
    let q = 0.25 * x * x;
    let (mut term, mut sum) = (1.0, 1.0);
    for k in 1..200 {
        term *= q / (k * k) as f64;
        sum += term;
        if term < 1e-17 * sum {
            break;
        }
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bessel_i0_matches_tabulated_values() {
        // Abramowitz & Stegun, table 9.8: I₀(1), e^{-5} I₀(5), e^{-10} I₀(10).
        assert!((bessel_i0(1.0) - 1.266_065_878).abs() < 1e-9);
        assert!((bessel_i0(5.0) * (-5.0f64).exp() - 0.183_540_8).abs() < 1e-7);
        assert!((bessel_i0(10.0) * (-10.0f64).exp() - 0.127_833_4).abs() < 1e-7);
    }

    #[test]
    fn a_designed_low_pass_meets_its_spec_on_a_finer_grid() {
        let spec = LowPassSpec { pass_edge: 0.04, stop_edge: 0.1, max_stop: 1e-4, max_dev: 1e-4 };
        let taps = spec.design();
        assert_eq!(taps.len() % 2, 1);
        assert!(taps.iter().zip(taps.iter().rev()).all(|(a, b)| a == b));
        let n = 20_000;
        for j in 0..=n {
            let nu = 0.5 * j as f64 / n as f64;
            let a = amplitude(&taps, nu);
            if nu <= spec.pass_edge {
                assert!((a - 1.0).abs() <= 1e-4, "pass {nu}: {a}");
            } else if nu >= spec.stop_edge {
                assert!(a.abs() <= 1.0e-4 / 0.98, "stop {nu}: {a}");
            }
        }
    }
}
