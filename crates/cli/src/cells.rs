//! Every objective of a map cell from one pass over the roads: time-domain mean squares
//! and a Welch transfer estimate on records decimated on the fly.
//!
//! Decimation: the kernel records triangular averages of `x_s`, `x_u` over `2D` steps,
//! one every `D` (a boxcar of `D` convolved with one of `D + 1`: two multiply-adds per step
//! and lane); the shared road goes through a proper anti-alias decimator
//! (`ridemap_spectral::DecimatorDesign`, ≥ 80 dB against aliasing into the passband),
//! once per run. The cheap filter lets a little out-of-band *response* alias in, which is
//! uncorrelated with the decimated road and so adds variance, not bias, to
//! `H = G_zx / G_zz`. The two filters' passband responses and the time offset between the
//! records are known exactly and divided out: `H = Ĥ · F(f) / B(f) · e^{−jwτ}`.
//!
//! Tasks are batches of lanes; a task runs all its roads in order, so pooled spectra are
//! summed in a fixed order and the bits do not depend on the thread count.

use std::f64::consts::PI;

use num_complex::Complex64;
use rayon::prelude::*;
use ridemap_control::{Control, DamperLaw, Groundhook, Passive, Skyhook};
use ridemap_integrators::{IntegratorError, LANES, LaneBatch, Plant};
use ridemap_model::QuarterCarParams;
use ridemap_roads::WhiteRoad;
use ridemap_spectral::{Decimator, DecimatorDesign, Spectrum, TransferEstimate, Welch};

use crate::engine::{SimError, SimParams, mean_se, prepare};

/// How the transfer functions are estimated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpectralSettings {
    /// Decimation factor from the simulation step to the spectral records. By default,
    /// 200 (dt = 1e-4 s → 50 Hz records).
    pub decimation: usize,
    /// Longest Welch segment in decimated samples; the segment used is the largest power
    /// of two within 2/3 of a run's record (so each run gives at least two
    /// half-overlapping segments), up to this. Resolution matters more than averaging
    /// here: for a passive car the coherence is ~1, so even few segments give a precise
    /// `H`, while a resonance narrower than a few bins is smoothed by the window. By
    /// default, 32768 (655 s at 50 Hz: 0.0015 Hz bins); a 600 s run uses 16384
    /// (0.0031 Hz bins, 40 for the 0.1 Hz body mode of k_s = 100 N/m).
    pub segment_len: usize,
    /// Highest frequency used, as a fraction of the records' Nyquist frequency. By
    /// default, 0.8 (20 Hz at 50 Hz records; the decimator's passband).
    pub band: f64,
}

impl Default for SpectralSettings {
    fn default() -> Self {
        Self { decimation: 200, segment_len: 32768, band: 0.8 }
    }
}

/// An estimate with its standard error over runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The value (from spectra pooled over all runs for spectral objectives; the mean
    /// over runs for mean squares).
    pub value: f64,
    /// Standard error: sd of the per-run values / √runs.
    pub se: f64,
}

/// Every objective of one cell.
#[derive(Debug, Clone, PartialEq)]
pub struct CellEstimate {
    /// Suspension stiffness, N/m.
    pub ks: f64,
    /// Nominal damping, N·s/m.
    pub cs: f64,
    /// `E[x_s²] / S`, rad/s.
    pub ms_disp: Estimate,
    /// `E[a_s²] / S`, rad/s⁵.
    pub ms_acc: Estimate,
    /// `∫₀^{w_max} |Ĥ1|² dw`, rad/s.
    pub rms_h1: Estimate,
    /// `max |Ĥ2 − 1|`.
    pub roadhold: Estimate,
    /// Where that peak lies, Hz.
    pub roadhold_hz: Estimate,
    /// Where `|Ĥ1|` peaks, Hz.
    pub peak_hz: Estimate,
    /// Mean coherence z → x_s over the band (1 for a linear system).
    pub coherence: f64,
    /// Per-run values `[rms_h1, roadhold, roadhold_hz, peak_hz, ms_disp, ms_acc]`, in run
    /// order: run `r` of every cell and controller saw the same road, so ratios between
    /// them are paired comparisons.
    pub per_run: Vec<[f64; 6]>,
}

/// The result of [`estimate_cells`].
#[derive(Debug, Clone, PartialEq)]
pub struct CellsInfo {
    /// One estimate per point, in order.
    pub cells: Vec<CellEstimate>,
    /// Burn-in used, s.
    pub burn_in: f64,
    /// Highest frequency in the spectral objectives, Hz.
    pub max_hz: f64,
    /// Welch bin spacing used, Hz.
    pub resolution_hz: f64,
    /// Burn-in steps before the records.
    pub burn_steps: u64,
    /// Recorded (and accumulated) steps per run.
    pub steps: u64,
    /// Where the threads' time went.
    pub timing: Timing,
}

/// Thread-seconds (summed over worker threads) of the parts of [`estimate_cells`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Timing {
    /// The kernel, with the road samples it is fed, s.
    pub simulate_s: f64,
    /// Each run's road through the anti-alias decimator (with its own road draw), s.
    pub decimate_s: f64,
    /// Records taken, Welch spectra, transfer estimates and objectives, s.
    pub spectral_s: f64,
}

impl Timing {
    /// Spectral estimation and decimation as a fraction of all three.
    pub fn spectral_fraction(&self) -> f64 {
        (self.decimate_s + self.spectral_s) / (self.simulate_s + self.decimate_s + self.spectral_s)
    }
}

/// Nanoseconds accumulated from worker threads.
#[derive(Default)]
struct Clock(std::sync::atomic::AtomicU64);

impl Clock {
    fn time<T>(&self, f: impl FnOnce() -> T) -> T {
        let t0 = std::time::Instant::now();
        let out = f();
        self.0.fetch_add(t0.elapsed().as_nanos() as u64, std::sync::atomic::Ordering::Relaxed);
        out
    }

    fn seconds(&self) -> f64 {
        self.0.load(std::sync::atomic::Ordering::Relaxed) as f64 * 1e-9
    }
}

/// Every objective at every point, `params.runs` roads each.
///
/// # Errors
/// Invalid settings, an unstable point (checked before any work), a record too short for
/// one Welch segment, or a blow-up (naming the point).
pub fn estimate_cells(
    car: QuarterCarParams,
    points: &[(f64, f64)],
    params: &SimParams,
    spec: &SpectralSettings,
) -> Result<CellsInfo, SimError> {
    estimate_cells_with_progress(car, points, params, spec, &|_| {})
}

/// As [`estimate_cells`], calling `progress(lane_steps)` from the worker threads as each
/// batch finishes a run (burn-in included).
///
/// # Errors
/// As [`estimate_cells`].
pub fn estimate_cells_with_progress(
    car: QuarterCarParams,
    points: &[(f64, f64)],
    params: &SimParams,
    spec: &SpectralSettings,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<CellsInfo, SimError> {
    let burn_in = prepare(car, points, params)?;
    let design = DecimatorDesign::new(spec.decimation, spec.band)?;
    let d = spec.decimation as u64;
    // Whole decimation blocks, so the road's decimator and the records stay aligned.
    let burn_steps = ((burn_in / params.dt).round() as u64).div_ceil(d) * d;
    let steps = ((params.duration / params.dt).round() as u64) / d * d;
    // The triangular average needs two blocks for its first output.
    let samples = (steps / d) as usize - 1;
    const MIN_SEGMENT: usize = 256;
    let segment_len = (1usize << (samples * 2 / 3).max(1).ilog2()).min(spec.segment_len);
    if segment_len < MIN_SEGMENT {
        return Err(SimError::InvalidSetting {
            field: "duration",
            value: params.duration.to_string(),
            allowed: format!(
                "must be ≥ {} s so that each run holds spectral segments of {MIN_SEGMENT} samples",
                2.0 * MIN_SEGMENT as f64 * spec.decimation as f64 * params.dt
            ),
        });
    }
    let threads = rayon::current_num_threads().max(1);
    let per = points.len().div_ceil(4 * threads).div_ceil(LANES).clamp(1, 8) * LANES;
    let batches: Vec<&[(f64, f64)]> = points.chunks(per).collect();
    let correction = decimation_correction(&design, params.dt, spec.decimation, segment_len);
    let road = WhiteRoad::new(params.sigma, params.dt)?;
    let (simulate, decimate, spectral) = (Clock::default(), Clock::default(), Clock::default());
    let roads: Vec<Vec<f64>> = (0..params.runs)
        .into_par_iter()
        .map(|r| {
            decimate
                .time(|| decimated_road(&road, params.seed, r, &design, burn_steps, steps, samples))
        })
        .collect();
    let job = BatchJob {
        car,
        params,
        spec,
        burn_steps,
        steps,
        samples,
        segment_len,
        correction: &correction,
        roads: &roads,
        progress,
        simulate: &simulate,
        spectral: &spectral,
    };
    let results: Vec<Result<Vec<CellEstimate>, SimError>> =
        batches.par_iter().map(|b| job.run(b)).collect();
    let mut cells = Vec::with_capacity(points.len());
    for r in results {
        cells.extend(r?);
    }
    let dt_d = params.dt * spec.decimation as f64;
    Ok(CellsInfo {
        cells,
        burn_in: burn_steps as f64 * params.dt,
        max_hz: spec.band * 0.5 / dt_d,
        resolution_hz: 1.0 / (segment_len as f64 * dt_d),
        burn_steps,
        steps,
        timing: Timing {
            simulate_s: simulate.seconds(),
            decimate_s: decimate.seconds(),
            spectral_s: spectral.seconds(),
        },
    })
}

/// The factors `F(f) / B(f) · e^{−jwτ}` that turn a raw transfer estimate between the
/// decimated road and the kernel's triangular-average records into the car's response
/// (see the module docs), on the bins `k / (L dt_d)`, `k = 0..=L/2`: Welch segments of
/// `L` samples, or whole records of `L` samples.
pub fn decimation_correction(
    design: &DecimatorDesign,
    dt: f64,
    decimation: usize,
    segment_len: usize,
) -> Vec<Complex64> {
    let d = decimation as f64;
    // x output m is centred on step (m+1)D − ½ of the recording, states taken before
    // their step's road sample acts; z output m is the road at step mD delayed by the
    // decimator, and a held sample acts half a step late: τ = (D − 1 + delay) dt.
    let tau = (d - 1.0 + design.delay_input_samples()) * dt;
    let boxcar =
        |f: f64, n: f64| if f == 0.0 { 1.0 } else { (PI * f * n).sin() / (n * (PI * f).sin()) };
    let dw = 2.0 * PI / (segment_len as f64 * d * dt);
    (0..=segment_len / 2)
        .map(|k| {
            let w = dw * k as f64;
            let f = w / (2.0 * PI) * dt;
            let tri = boxcar(f, d) * boxcar(f, d + 1.0);
            design.response(f) / tri * Complex64::from_polar(1.0, -w * tau)
        })
        .collect()
}

struct BatchJob<'a> {
    car: QuarterCarParams,
    params: &'a SimParams,
    spec: &'a SpectralSettings,
    burn_steps: u64,
    steps: u64,
    samples: usize,
    segment_len: usize,
    correction: &'a [Complex64],
    /// Each run's road through the anti-alias decimator, over the recorded window: the
    /// same for every batch, so decimated once per run.
    roads: &'a [Vec<f64>],
    progress: &'a (dyn Fn(u64) + Sync),
    simulate: &'a Clock,
    spectral: &'a Clock,
}

/// Run `r`'s road decimated by `design`, the `samples` outputs aligned with the kernel's
/// records (which start after `burn_steps`, a multiple of the factor): `steps` is the
/// number of recorded steps, the road is drawn for `burn_steps + steps`.
pub fn decimated_road(
    road: &WhiteRoad,
    seed: u64,
    r: usize,
    design: &DecimatorDesign,
    burn_steps: u64,
    steps: u64,
    samples: usize,
) -> Vec<f64> {
    let mut stream = road.stream(seed, r as u64);
    let mut dec = Decimator::new(design);
    let total = burn_steps + steps;
    let mut zd = Vec::with_capacity(total as usize / design.factor() + 1);
    let mut buf = vec![0.0; BLOCK];
    let mut left = total;
    while left > 0 {
        let n = left.min(BLOCK as u64) as usize;
        stream.fill(&mut buf[..n]);
        dec.process(&buf[..n], &mut zd);
        left -= n as u64;
    }
    let skip = (burn_steps / design.factor() as u64) as usize;
    zd[skip..skip + samples].to_vec()
}

/// One lane's Welch spectra between the decimated road and its records, of one run or
/// pooled over runs ([`RunSpectra::accumulate`]).
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpectra {
    zz: Spectrum<f64>,
    zs: Spectrum<Complex64>,
    ss: Spectrum<f64>,
    zu: Spectrum<Complex64>,
    uu: Spectrum<f64>,
}

impl RunSpectra {
    /// Spectra of the road `z` against the records `x_s`, `x_u` (one length, sampled
    /// every `dt_d`).
    ///
    /// # Errors
    /// As [`Welch::spectra_many`].
    pub fn new(
        welch: &Welch,
        z: &[f64],
        xs: &[f64],
        xu: &[f64],
        dt_d: f64,
    ) -> Result<Self, SimError> {
        let (zz, mut outs) = welch.spectra_many(z, &[xs, xu], dt_d)?;
        let (zu, uu) = outs.pop().expect("two outputs");
        let (zs, ss) = outs.pop().expect("two outputs");
        Ok(Self { zz, zs, ss, zu, uu })
    }

    /// [`RunSpectra::new`] for many lanes' records `(x_s, x_u)` over one road: the road's
    /// FFT is taken once per segment for all of them. The same bits as one call each.
    ///
    /// # Errors
    /// As [`Welch::spectra_many`].
    pub fn many(
        welch: &Welch,
        z: &[f64],
        records: &[(&[f64], &[f64])],
        dt_d: f64,
    ) -> Result<Vec<Self>, SimError> {
        let outputs: Vec<&[f64]> = records.iter().flat_map(|&(xs, xu)| [xs, xu]).collect();
        let (zz, outs) = welch.spectra_many(z, &outputs, dt_d)?;
        let mut it = outs.into_iter();
        let mut next = || it.next().expect("two outputs per record");
        Ok(records
            .iter()
            .map(|_| {
                let (zs, ss) = next();
                let (zu, uu) = next();
                Self { zz: zz.clone(), zs, ss, zu, uu }
            })
            .collect())
    }

    /// Pools another run's spectra into these (segment-weighted).
    ///
    /// # Errors
    /// When the bins differ.
    pub fn accumulate(&mut self, other: &RunSpectra) -> Result<(), SimError> {
        self.zz.accumulate(&other.zz)?;
        self.zs.accumulate(&other.zs)?;
        self.ss.accumulate(&other.ss)?;
        self.zu.accumulate(&other.zu)?;
        self.uu.accumulate(&other.uu)?;
        Ok(())
    }

    /// The spectral objectives, with `correction` from [`decimation_correction`] on these
    /// spectra's bins and the band up to `w_max` rad/s. Not checked for finiteness.
    ///
    /// # Errors
    /// When the spectra's bins are inconsistent.
    pub fn objectives(
        &self,
        correction: &[Complex64],
        w_max: f64,
    ) -> Result<SpectralObjectives, SimError> {
        let mut h1 = TransferEstimate::from_spectra(&self.zz, &self.zs, &self.ss)?;
        let mut h2 = TransferEstimate::from_spectra(&self.zz, &self.zu, &self.uu)?;
        for t in [&mut h1, &mut h2] {
            for (h, c) in t.h.iter_mut().zip(correction) {
                *h *= c;
            }
        }
        // Static gain: at w = 0 the body follows the road whatever the damper does.
        let rms_h1 = h1.band_integral_sq(w_max, Some(1.0));
        // |·| as √(norm²): hypot's care for overflow costs more than the rest of the search.
        let (roadhold, w_road) = h2.peak(h2.dw, w_max, |h| (h - 1.0).norm_sqr().sqrt());
        let (_, w_peak) = h1.peak(0.0, w_max, |h| h.norm_sqr().sqrt());
        let band: Vec<f64> = (1..h1.coherence.len())
            .filter(|&k| h1.w(k) <= w_max)
            .map(|k| h1.coherence[k])
            .collect();
        let coherence = band.iter().sum::<f64>() / band.len().max(1) as f64;
        Ok(SpectralObjectives {
            rms_h1,
            roadhold,
            roadhold_hz: w_road / (2.0 * PI),
            peak_hz: w_peak / (2.0 * PI),
            coherence,
        })
    }
}

/// The spectral objectives of one transfer pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpectralObjectives {
    /// `∫₀^{w_max} |Ĥ1|² dw`, rad/s.
    pub rms_h1: f64,
    /// `max |Ĥ2 − 1|`.
    pub roadhold: f64,
    /// Where that peak lies, Hz.
    pub roadhold_hz: f64,
    /// Where `|Ĥ1|` peaks, Hz.
    pub peak_hz: f64,
    /// Mean coherence z → x_s over the band.
    pub coherence: f64,
}

const BLOCK: usize = 8000;

impl BatchJob<'_> {
    fn run(&self, pts: &[(f64, f64)]) -> Result<Vec<CellEstimate>, SimError> {
        let p = self.params;
        let plant = Plant { ms: self.car.ms, mu: self.car.mu, kt: self.car.kt };
        let road = WhiteRoad::new(p.sigma, p.dt)?;
        let welch = Welch { segment_len: self.segment_len, ..Welch::default() };
        let dt_d = p.dt * self.spec.decimation as f64;
        let mut pooled: Vec<Option<RunSpectra>> = (0..pts.len()).map(|_| None).collect();
        let mut per_run: Vec<Vec<([f64; 2], SpectralObjectives)>> =
            vec![Vec::with_capacity(p.runs); pts.len()];
        let norm = 1.0 / (self.steps as f64 * road.one_sided_psd());
        // One batch and one set of record buffers for every run: fresh ones cost growth
        // copies and page faults of tens of megabytes per run.
        let mut batch = LaneBatch::new(plant, pts, p.bounds, p.dt);
        batch.record_every(self.spec.decimation);
        batch.reserve_records((self.steps / self.spec.decimation as u64) as usize + 1);
        let mut records = Vec::new();
        for r in 0..p.runs {
            batch.reset();
            let mut stream = road.stream(p.seed, r as u64);
            self.simulate.time(|| match p.control {
                Control::Passive => self.advance::<Passive>(&mut batch, &mut stream),
                Control::Skyhook => self.advance::<Skyhook>(&mut batch, &mut stream),
                Control::Groundhook => self.advance::<Groundhook>(&mut batch, &mut stream),
            });
            (self.progress)((self.burn_steps + self.steps) * pts.len() as u64);
            let t_spectral = std::time::Instant::now();
            let z = &self.roads[r][..];
            batch.take_records_into(&mut records);
            if let Some(l) = batch.first_non_finite() {
                let (ks, cs) = pts[l];
                return Err(IntegratorError::BlowUp { ks, cs }.into());
            }
            let lanes: Vec<(&[f64], &[f64])> =
                records.iter().map(|(xs, xu)| (&xs[..self.samples], &xu[..self.samples])).collect();
            let spectra = RunSpectra::many(&welch, z, &lanes, dt_d)?;
            for ((l, &(ks, cs)), run_pool) in pts.iter().enumerate().zip(spectra) {
                let obj = self.objectives(&run_pool, ks, cs)?;
                let (sx, sa) = batch.sums(l);
                per_run[l].push(([sx * norm, sa * norm], obj));
                match &mut pooled[l] {
                    None => pooled[l] = Some(run_pool),
                    Some(acc) => acc.accumulate(&run_pool)?,
                }
            }
            self.spectral.0.fetch_add(
                t_spectral.elapsed().as_nanos() as u64,
                std::sync::atomic::Ordering::Relaxed,
            );
        }
        let t_spectral = std::time::Instant::now();
        let mut out = Vec::with_capacity(pts.len());
        for (l, &(ks, cs)) in pts.iter().enumerate() {
            let all = self.objectives(pooled[l].as_ref().expect("runs ≥ 2"), ks, cs)?;
            let runs = &per_run[l];
            let td = |k: usize| {
                let (m, se) = mean_se(runs.iter().map(|r| r.0[k]));
                Estimate { value: m, se }
            };
            let sp = |value: f64, f: fn(&SpectralObjectives) -> f64| Estimate {
                value,
                se: mean_se(runs.iter().map(|r| f(&r.1))).1,
            };
            out.push(CellEstimate {
                ks,
                cs,
                ms_disp: td(0),
                ms_acc: td(1),
                rms_h1: sp(all.rms_h1, |o| o.rms_h1),
                roadhold: sp(all.roadhold, |o| o.roadhold),
                roadhold_hz: sp(all.roadhold_hz, |o| o.roadhold_hz),
                peak_hz: sp(all.peak_hz, |o| o.peak_hz),
                coherence: all.coherence,
                per_run: runs
                    .iter()
                    .map(|(td, o)| [o.rms_h1, o.roadhold, o.roadhold_hz, o.peak_hz, td[0], td[1]])
                    .collect(),
            });
        }
        self.spectral.0.fetch_add(
            t_spectral.elapsed().as_nanos() as u64,
            std::sync::atomic::Ordering::Relaxed,
        );
        Ok(out)
    }

    fn advance<L: DamperLaw>(&self, batch: &mut LaneBatch, stream: &mut ridemap_roads::RoadStream) {
        let mut buf = vec![0.0; BLOCK];
        for (total, on) in [(self.burn_steps, false), (self.steps, true)] {
            let mut left = total;
            while left > 0 {
                let n = left.min(BLOCK as u64) as usize;
                stream.fill(&mut buf[..n]);
                if on {
                    batch.advance_recording::<L>(self.params.scheme, &buf[..n], true);
                } else {
                    batch.advance::<L>(self.params.scheme, &buf[..n], false);
                }
                left -= n as u64;
            }
        }
    }

    fn objectives(&self, s: &RunSpectra, ks: f64, cs: f64) -> Result<SpectralObjectives, SimError> {
        let w_max = self.spec.band * PI / (self.params.dt * self.spec.decimation as f64);
        let o = s.objectives(self.correction, w_max)?;
        if [o.rms_h1, o.roadhold, o.roadhold_hz, o.peak_hz].iter().all(|v| v.is_finite()) {
            Ok(o)
        } else {
            Err(IntegratorError::BlowUp { ks, cs }.into())
        }
    }
}
