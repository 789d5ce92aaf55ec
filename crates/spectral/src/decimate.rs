//! Anti-alias low-pass filtering and downsampling by an integer factor, as a cascade of
//! linear-phase FIR stages that compute only the samples they keep.

use std::sync::Arc;

use crate::error::SpectralError;
use crate::fir::{self, LowPassSpec};

/// Largest factor accepted.
/// The largest decimation factor a [`DecimatorDesign`] takes.
pub const MAX_FACTOR: usize = 10_000;

/// Stopband target of the cascade: 80 dB with 10 % in hand, for the dense check's
/// sampling (up to 2 % below the true lobe maxima) and for the gain (≤ 1 + ripple) of
/// the stages that are not in their stopband at a given frequency.
const CASCADE_STOP: f64 = 0.9e-4;

/// Passband ripple allowed for the whole cascade, amplitude.
const CASCADE_RIPPLE: f64 = 1e-3;

/// The filters of a decimator by `factor`: stages of small factors, each a
/// Kaiser-windowed sinc of odd length, so the whole is linear-phase with an integer
/// delay.
///
/// # Specification
/// With `f_out = f_in / factor` and `f_p = passband · f_out / 2`:
/// - the amplitude stays within 0.1 % of 1 on `[0, f_p]`;
/// - everything that aliases onto `[0, f_p]` — input frequencies within `f_p` of a
///   nonzero multiple of `f_out` — is attenuated by at least 80 dB;
/// - `(f_p, f_out / 2]` of the output is a transition band and may hold aliases.
///
/// Each stage `i` (factor `M_i`, input rate `F_{i−1}`, output rate `F_i`) passes
/// `[0, f_p]` and stops `[F_i − f_p, F_{i−1}/2]`. That suffices: a frequency that aliases
/// onto `[0, f_p]` at the end lies, at the first stage whose output rate has a multiple
/// within `f_p` of it, in that stage's stopband. Every stage is checked on a dense grid
/// and lengthened until its share of the budget is met (stopband 0.9·10⁻⁴ divided by the
/// other stages' peak gain; ripple at most min(10⁻⁴, 0.9·10⁻³ / stages)).
///
/// The factorisation minimises the estimated multiply-adds per input sample (Kaiser's
/// length formula, plus one per stage input sample for the bookkeeping). A wide first
/// stage costs about 5 taps per input sample whatever its factor; the narrow final
/// transition then costs little because it runs at a low rate, and a factor-2 last stage
/// has the widest relative transition `(1 − passband)/2`.
///
/// # Measured (passband 0.8)
/// | factor | stages      | taps per stage | taps per input sample | ripple   | worst alias |
/// |--------|-------------|----------------|-----------------------|----------|-------------|
/// | 100    | 10 · 5 · 2  | 61, 45, 53     | 7.53                  | 1.2·10⁻⁴ | −81.4 dB    |
/// | 50     | 5 · 5 · 2   | 31, 45, 53     | 9.06                  | 1.2·10⁻⁴ | −81.4 dB    |
/// | 1000   | 50 · 10 · 2 | 277, 87, 53    | 5.77                  | 1.9·10⁻⁴ | −81.5 dB    |
///
/// Ripple and alias levels are of [`DecimatorDesign::response`] on a grid of 8 points
/// per ripple lobe of the stage longest in input samples. Each output costs one dot
/// product per stage (nothing is computed for the discarded samples), so the cost per
/// input sample is [`DecimatorDesign::taps_per_input_sample`] multiply-adds plus one
/// copy per stage input (blocks are filtered stage by stage).
///
/// A large prime factor cannot be split and makes one long stage (factor 9973: about
/// 25 taps per input sample).
#[derive(Debug, Clone, PartialEq)]
pub struct DecimatorDesign {
    factor: usize,
    passband: f64,
    stages: Vec<Stage>,
}

/// One stage of the cascade.
#[derive(Debug, Clone, PartialEq)]
struct Stage {
    factor: usize,
    /// Input samples of the cascade per input sample of this stage.
    stride: usize,
    /// Symmetric, odd length, unit DC gain.
    taps: Arc<[f64]>,
}

impl DecimatorDesign {
    /// The passband to use unless there is a reason not to: 80 % of the output Nyquist
    /// frequency.
    pub const DEFAULT_PASSBAND: f64 = 0.8;

    /// Designs a decimator by `factor` (1 is a pass-through) keeping the fraction
    /// `passband` of the output Nyquist frequency flat.
    ///
    /// # Errors
    /// [`SpectralError::InvalidParameter`] naming `factor` (must be in 1..=10000) or
    /// `passband` (must be in (0, 1), and leave a transition band wide enough for stages
    /// of at most 2²¹ taps).
    pub fn new(factor: usize, passband: f64) -> Result<DecimatorDesign, SpectralError> {
        if !(1..=MAX_FACTOR).contains(&factor) {
            return Err(SpectralError::InvalidParameter {
                field: "factor",
                value: factor as f64,
                allowed: "must be in 1..=10000",
            });
        }
        if !(passband > 0.0 && passband < 1.0) {
            return Err(SpectralError::InvalidParameter {
                field: "passband",
                value: passband,
                allowed: "must be in (0, 1)",
            });
        }
        let plan = plan(factor, passband);
        let specs: Vec<(usize, usize, LowPassSpec)> = {
            let n = plan.len();
            let max_dev = (CASCADE_RIPPLE / n.max(1) as f64 * 0.9).min(1e-4);
            let max_stop = CASCADE_STOP / (1.0 + max_dev).powi(n as i32 - 1);
            let mut stride = 1;
            plan.iter()
                .map(|&m| {
                    let spec = stage_spec(factor, passband, stride, m, max_stop, max_dev);
                    let item = (m, stride, spec);
                    stride *= m;
                    item
                })
                .collect()
        };
        if specs.iter().any(|(_, _, s)| s.kaiser_length(80.0) > fir::MAX_TAPS) {
            return Err(SpectralError::InvalidParameter {
                field: "passband",
                value: passband,
                allowed: "must be in (0, 1), far enough below 1 that no stage needs \
                          more than 2^21 taps",
            });
        }
        let stages = specs
            .into_iter()
            .map(|(factor, stride, spec)| Stage { factor, stride, taps: spec.design().into() })
            .collect();
        Ok(DecimatorDesign { factor, passband, stages })
    }

    /// The overall decimation factor.
    pub fn factor(&self) -> usize {
        self.factor
    }

    /// The fraction of the output Nyquist frequency kept flat.
    pub fn passband(&self) -> f64 {
        self.passband
    }

    /// The factors of the stages, first stage first.
    pub fn stage_factors(&self) -> Vec<usize> {
        self.stages.iter().map(|s| s.factor).collect()
    }

    /// Group delay of the cascade in input samples (an integer: every stage has odd
    /// length). Output `m` is the filtered input at sample `m · factor`, so a passband
    /// sinusoid `sin(2π f n)` comes out as `sin(2π f (m · factor − delay))`.
    pub fn delay_input_samples(&self) -> f64 {
        self.stages.iter().map(|s| ((s.taps.len() - 1) / 2 * s.stride) as f64).sum()
    }

    /// Amplitude response (≥ 0) at `f`, a fraction of the input sample rate in
    /// `[0, 0.5]`: what a sinusoid at `f` is multiplied by on its way to the output,
    /// at whatever frequency it lands there.
    pub fn response(&self, f: f64) -> f64 {
        self.stages
            .iter()
            .map(|s| fir::amplitude(&s.taps, (f * s.stride as f64).fract()).abs())
            .product()
    }

    /// Multiply-adds per input sample: `Σ taps_i / (stride_i · factor_i)`.
    pub fn taps_per_input_sample(&self) -> f64 {
        self.stages.iter().map(|s| s.taps.len() as f64 / (s.stride * s.factor) as f64).sum()
    }
}

/// The band edges of the stage of factor `m` whose input is every `stride`-th sample.
fn stage_spec(
    factor: usize,
    passband: f64,
    stride: usize,
    m: usize,
    max_stop: f64,
    max_dev: f64,
) -> LowPassSpec {
    let pass_edge = passband * stride as f64 / (2.0 * factor as f64);
    LowPassSpec { pass_edge, stop_edge: 1.0 / m as f64 - pass_edge, max_stop, max_dev }
}

/// The stage factors of least estimated cost, by dynamic programming over the divisors
/// of `factor`, each a decimation done so far.
fn plan(factor: usize, passband: f64) -> Vec<usize> {
    let divisors: Vec<usize> = (1..=factor).filter(|d| factor.is_multiple_of(*d)).collect();
    // best[i]: (cost per cascade input sample, next stage factor) from divisors[i] onward.
    let mut best = vec![(0.0, 0); divisors.len()];
    for i in (0..divisors.len() - 1).rev() {
        let done = divisors[i];
        best[i] = (f64::INFINITY, 0);
        for (j, &later) in divisors.iter().enumerate().skip(i + 1) {
            if !later.is_multiple_of(done) {
                continue;
            }
            let m = later / done;
            let spec = stage_spec(factor, passband, done, m, CASCADE_STOP, 1e-4);
            let taps = spec.kaiser_length(-20.0 * CASCADE_STOP.log10()) as f64;
            let cost = (taps / m as f64 + 1.0) / done as f64 + best[j].0;
            if cost < best[i].0 {
                best[i] = (cost, m);
            }
        }
    }
    let mut stages = Vec::new();
    let mut i = 0;
    while i + 1 < divisors.len() {
        let m = best[i].1;
        stages.push(m);
        i = divisors.iter().position(|&d| d == divisors[i] * m).expect("m divides the rest");
    }
    stages
}

/// Streaming state of a decimator; starts from zeros.
#[derive(Debug, Clone)]
pub struct Decimator {
    stages: Vec<StageState>,
}

#[derive(Debug, Clone)]
struct StageState {
    factor: usize,
    /// The taps in reverse, so that they line up with a time-ordered window.
    reversed: Arc<[f64]>,
    /// The inputs in time order: the last `L − 1` of earlier blocks (zeros at the start),
    /// then the current block, so that every output's window is one contiguous slice.
    window: Vec<f64>,
    /// Inputs since the last output; an output is due when it is 0.
    phase: usize,
}

impl StageState {
    /// Appends the outputs due within `input` to `out`.
    #[inline(always)]
    fn process(&mut self, input: &[f64], out: &mut Vec<f64>) {
        let len = self.reversed.len();
        let base = self.window.len();
        self.window.extend_from_slice(input);
        // The first due input of the block, then every `factor`-th.
        let mut i = (self.factor - self.phase) % self.factor;
        while i < input.len() {
            let n = base + i;
            out.push(dot_newest_first(&self.reversed, &self.window[n + 1 - len..=n]));
            i += self.factor;
        }
        self.phase = (self.phase + input.len()) % self.factor;
        let keep = self.window.len() - (len - 1);
        self.window.drain(..keep);
    }
}

/// `Σ_j a[j] · w[L−1−j]` — taps `a` (given reversed, `r[m] = a[L−1−m]`) against a
/// time-ordered window, newest sample first — in a fixed order: four running sums over
/// the taps in fours from the newest sample, the leftover oldest taps summed last. The
/// result depends only on the data, never on how the input was split into blocks; the
/// fours are read back to front so that they are whole vectors.
#[inline(always)]
fn dot_newest_first(r: &[f64], w: &[f64]) -> f64 {
    let n = r.len();
    let old = n % 4;
    // acc[t] sums the products whose tap index is ≡ 3 − t (mod 4).
    let mut acc = [0.0; 4];
    for (x, y) in r[old..].rchunks_exact(4).zip(w[old..].rchunks_exact(4)) {
        for t in 0..4 {
            acc[t] += x[t] * y[t];
        }
    }
    let tail: f64 = (0..old).rev().map(|m| r[m] * w[m]).sum();
    (acc[3] + acc[2]) + (acc[1] + acc[0]) + tail
}

impl Decimator {
    /// A decimator in the zero state.
    pub fn new(design: &DecimatorDesign) -> Decimator {
        let stages = design
            .stages
            .iter()
            .map(|s| StageState {
                factor: s.factor,
                reversed: s.taps.iter().rev().copied().collect(),
                window: vec![0.0; s.taps.len() - 1],
                phase: 0,
            })
            .collect();
        Decimator { stages }
    }

    /// Feeds one input sample; returns an output on every `factor`-th call, the first
    /// call included.
    pub fn push(&mut self, x: f64) -> Option<f64> {
        let mut out = Vec::with_capacity(1);
        self.process(&[x], &mut out);
        out.pop()
    }

    /// Feeds a block and appends the outputs it produces to `out`, stage by stage over
    /// the whole block. The outputs do not depend on how the input is split into blocks,
    /// to the bit.
    pub fn process(&mut self, input: &[f64], out: &mut Vec<f64>) {
        // Compiled per instruction set and chosen at run time: the dot products are plain
        // multiplies and adds in a fixed order (no fusing), so every path gives the same
        // bits, the wider ones sooner.
        pulp::Arch::new().dispatch(Process { stages: &mut self.stages, input, out });
    }
}

struct Process<'a> {
    stages: &'a mut [StageState],
    input: &'a [f64],
    out: &'a mut Vec<f64>,
}

impl pulp::WithSimd for Process<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let Some((last, first)) = self.stages.split_last_mut() else {
            self.out.extend_from_slice(self.input);
            return;
        };
        let mut block = self.input.to_vec();
        let mut next = Vec::with_capacity(self.input.len() / 2 + 1);
        for s in first {
            next.clear();
            s.process(&block, &mut next);
            std::mem::swap(&mut block, &mut next);
        }
        last.process(&block, self.out);
    }
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;

    use super::*;
    use crate::testsignal::{gaussian, mean_se};
    use crate::{Spectrum, Welch};

    fn design(factor: usize) -> DecimatorDesign {
        DecimatorDesign::new(factor, DecimatorDesign::DEFAULT_PASSBAND).unwrap()
    }

    /// Output-sample index from which the zero start no longer shows: the cascade's
    /// impulse response spans twice its delay.
    fn settled(d: &DecimatorDesign) -> usize {
        (2.0 * d.delay_input_samples()) as usize / d.factor() + 2
    }

    fn decimate(d: &DecimatorDesign, x: &[f64]) -> Vec<f64> {
        let mut out = Vec::new();
        Decimator::new(d).process(x, &mut out);
        out
    }

    /// The run-time dispatched path (AVX-512 here) and the scalar path give the same bits.
    #[test]
    fn instruction_sets_give_identical_bits() {
        let d = design(100);
        let x = gaussian(20_011, 4);
        let dispatched = decimate(&d, &x);
        let mut dec = Decimator::new(&d);
        let mut scalar = Vec::new();
        pulp::Simd::vectorize(
            pulp::Scalar::new(),
            Process { stages: &mut dec.stages, input: &x, out: &mut scalar },
        );
        let bits = |v: &[f64]| v.iter().map(|y| y.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&dispatched), bits(&scalar));
    }

    /// The reversed-taps dot is the plain dot of the taps with the newest-first window,
    /// summed four ways in tap order with the leftover taps last: the same products in
    /// the same order, so the same bits, for every remainder of the length mod 4.
    #[test]
    fn reversed_dot_equals_the_newest_first_dot_bit_for_bit() {
        let x = gaussian(64, 9);
        for n in [1, 4, 5, 6, 7, 31, 32, 33] {
            let a = &x[..n];
            let w = &x[20..20 + n];
            let newest_first: Vec<f64> = w.iter().rev().copied().collect();
            let mut acc = [0.0; 4];
            let body = n / 4 * 4;
            for k in (0..body).step_by(4) {
                for i in 0..4 {
                    acc[i] += a[k + i] * newest_first[k + i];
                }
            }
            let tail: f64 = (body..n).map(|j| a[j] * newest_first[j]).sum();
            let plain = (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail;
            let reversed: Vec<f64> = a.iter().rev().copied().collect();
            assert_eq!(dot_newest_first(&reversed, w).to_bits(), plain.to_bits(), "n = {n}");
        }
    }

    /// A passband sinusoid comes out as `sin(2π f (m·factor − delay))` to 0.1 % of its
    /// amplitude, with exactly the amplitude `response(f)` says.
    #[test]
    fn passband_sinusoid_keeps_its_amplitude_and_the_stated_delay() {
        for factor in [100, 50, 7] {
            let d = design(factor);
            let f_p = d.passband() / (2.0 * factor as f64);
            let delay = d.delay_input_samples();
            assert_eq!(delay.fract(), 0.0);
            for f in [0.0, 0.1 * f_p, 0.5 * f_p, 0.97 * f_p, f_p] {
                let x: Vec<f64> =
                    (0..factor * 400).map(|n| (2.0 * PI * f * n as f64 + 0.3).sin()).collect();
                let y = decimate(&d, &x);
                let gain = d.response(f);
                assert!((gain - 1.0).abs() <= 1e-3, "factor {factor}, f {f}: gain {gain}");
                for (m, &v) in y.iter().enumerate().skip(settled(&d)) {
                    let t = (m * factor) as f64 - delay;
                    let ideal = (2.0 * PI * f * t + 0.3).sin();
                    assert!((v - ideal).abs() <= 1e-3, "factor {factor}, f {f}, m {m}");
                    assert!((v - gain * ideal).abs() <= 1e-9, "factor {factor}, f {f}, m {m}");
                }
            }
        }
    }

    /// Sinusoids that would alias onto the passband — within `f_p` of multiples of the
    /// output rate, near every stage's stopband edge — come out at most 10⁻⁴ (−80 dB) of
    /// their amplitude, and never above `response(f)`.
    #[test]
    fn aliasing_sinusoids_are_attenuated_80_db() {
        for factor in [100, 50] {
            let d = design(factor);
            let f_out = 1.0 / factor as f64;
            let f_p = d.passband() * f_out / 2.0;
            let mut freqs = Vec::new();
            for m in [1, 2, 5, 9, 10, 11, 25, factor / 2] {
                for off in [-1.0, -0.5, 0.0, 0.5, 1.0] {
                    let f = m as f64 * f_out + off * f_p;
                    if f <= 0.5 {
                        freqs.push(f);
                    }
                }
            }
            for f in freqs {
                let x: Vec<f64> =
                    (0..factor * 600).map(|n| (2.0 * PI * f * n as f64).cos()).collect();
                let y = decimate(&d, &x);
                let peak = y.iter().skip(settled(&d)).fold(0.0f64, |a, v| a.max(v.abs()));
                assert!(peak <= 1e-4, "factor {factor}, f {f}: {peak:e}");
                // 1e-11 absolute: the input's phase `2π f n` reaches 2·10⁵, whose ulp is
                // 3·10⁻¹¹, and that rounding is broadband noise the passband lets through.
                let gain = d.response(f);
                assert!(peak <= gain + 1e-11, "factor {factor}, f {f}: {peak:e} vs {gain:e}");
            }
        }
    }

    /// The cascade meets the spec on a grid fine enough for every stage's ripple (8
    /// points per lobe of the longest stage, in input-rate units): ripple ≤ 10⁻³ on the
    /// passband, ≤ 10⁻⁴ on every band that aliases onto it. This checks the argument that
    /// per-stage stopbands `[F_i − f_p, F_{i−1}/2]` cover all alias bands.
    #[test]
    fn response_meets_the_spec_on_a_dense_grid() {
        for factor in [100, 50, 24, 7, 2, 1000] {
            let d = design(factor);
            let f_p = d.passband() / (2.0 * factor as f64);
            let lobe = d.stages.iter().map(|s| 1.0 / (s.taps.len() * s.stride) as f64);
            let step = lobe.fold(f64::INFINITY, f64::min) / 8.0;
            let grid = |lo: f64, hi: f64| {
                let n = ((hi - lo) / step).ceil() as usize;
                (0..=n).map(move |j| lo + (hi - lo) * j as f64 / n as f64)
            };
            let ripple = grid(0.0, f_p).map(|f| (d.response(f) - 1.0).abs()).fold(0.0, f64::max);
            assert!(ripple <= 1e-3, "factor {factor}: ripple {ripple:e}");
            let mut stop = 0.0f64;
            for m in 1..=factor / 2 {
                let c = m as f64 / factor as f64;
                stop =
                    grid(c - f_p, (c + f_p).min(0.5)).map(|f| d.response(f)).fold(stop, f64::max);
            }
            assert!(stop <= 1e-4, "factor {factor}: stopband {stop:e}");
        }
    }

    /// Same bits whether the input comes as one block, as blocks of awkward sizes or one
    /// sample at a time.
    #[test]
    fn block_splitting_gives_identical_bits() {
        let d = design(100);
        let x = gaussian(37_001, 5);
        let whole = decimate(&d, &x);
        assert_eq!(whole.len(), x.len().div_ceil(100));
        let mut dec = Decimator::new(&d);
        let mut pieces = Vec::new();
        let mut rest: &[f64] = &x;
        for size in [1, 7, 99, 100, 101, 3333, 0, 12_345].into_iter().cycle() {
            if rest.is_empty() {
                break;
            }
            let (a, b) = rest.split_at(size.min(rest.len()));
            dec.process(a, &mut pieces);
            rest = b;
        }
        let mut dec = Decimator::new(&d);
        let single: Vec<f64> = x.iter().filter_map(|&v| dec.push(v)).collect();
        let bits = |v: &[f64]| v.iter().map(|y| y.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&whole), bits(&pieces));
        assert_eq!(bits(&whole), bits(&single));
    }

    /// White noise of variance σ² at `dt` has one-sided PSD `σ² dt / π` per rad/s; on
    /// the passband the decimated record (at `dt · factor`) has the same PSD, since the
    /// filter keeps `1/factor` of the variance and spreads it over a band `factor` times
    /// narrower. Band means of `G / (σ² dt / π)` over independent sub-records must be 1
    /// within 5 standard errors, plus `2 · 10⁻³` for the passband ripple of `|H|²`.
    #[test]
    fn white_noise_keeps_its_psd_over_the_passband() {
        let (factor, dt, sigma) = (50, 1e-3, 2.0);
        let d = design(factor);
        let x: Vec<f64> = gaussian(factor * 140_000, 77).iter().map(|v| sigma * v).collect();
        let y = decimate(&d, &x);
        let y = &y[settled(&d)..];
        let welch = Welch { segment_len: 256, ..Welch::default() };
        let dt_out = dt * factor as f64;
        let chunks: Vec<Spectrum<f64>> =
            y.chunks_exact(y.len() / 20).map(|c| welch.psd(c, dt_out).unwrap()).collect();
        let g_in = sigma * sigma * dt / PI;
        // The passband ends at bin 0.8 · 128; stop 2 bins short, the Hann main lobe's
        // half-width, so no bin sees the transition band.
        let top = (d.passband() * 128.0) as usize - 2;
        for band in [(1, 10), (10, 40), (40, 70), (70, top)] {
            let r: Vec<f64> = chunks
                .iter()
                .map(|s| s.values[band.0..band.1].iter().sum::<f64>() / (band.1 - band.0) as f64)
                .map(|g| g / g_in)
                .collect();
            let (m, se) = mean_se(&r);
            assert!((m - 1.0).abs() < 5.0 * se + 2e-3, "band {band:?}: {m} ± {se}");
        }
    }

    /// Keeps the table in the docs true: stages and cost.
    #[test]
    fn cost_is_a_handful_of_taps_per_input_sample() {
        for (factor, stages, stated) in
            [(100, vec![10, 5, 2], 7.53), (50, vec![5, 5, 2], 9.06), (1000, vec![50, 10, 2], 5.77)]
        {
            let d = design(factor);
            assert_eq!(d.stage_factors(), stages);
            let cost = d.taps_per_input_sample();
            assert!(cost <= stated + 0.005, "factor {factor}: {cost}");
        }
    }

    #[test]
    fn factor_one_is_a_pass_through() {
        let d = design(1);
        assert_eq!((d.delay_input_samples(), d.response(0.3)), (0.0, 1.0));
        let x = gaussian(100, 1);
        assert_eq!(decimate(&d, &x), x);
    }

    #[test]
    fn bad_parameters_are_named() {
        for (factor, passband, field) in [
            (0, 0.8, "`factor` = 0"),
            (10_001, 0.8, "`factor` = 10001"),
            (10, 0.0, "`passband` = 0"),
            (10, 1.0, "`passband` = 1"),
            (10, f64::NAN, "`passband` = NaN"),
            (9973, 0.9999, "`passband` = 0.9999"),
        ] {
            let err = DecimatorDesign::new(factor, passband).unwrap_err().to_string();
            assert!(err.contains(field), "{err}");
        }
    }
}
