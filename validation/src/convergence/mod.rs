//! `convergence`: how many runs of what length an answer needs (MISSION §8).
//!
//! The study's nine points are estimated `R` times independently (repetition `r` draws
//! roads `(seed, r · max_runs + i)`, `i < max_runs`, shared by the nine points and the
//! three controllers: common random numbers). For every controller, estimator, metric,
//! run count and duration the estimates' coefficient of variation is taken at the worst
//! of the nine points, whose `R` estimates are tested for normality (Kolmogorov–Smirnov
//! against the fitted normal, Lilliefors-corrected by a simulated null).
//!
//! # Reuse (nested prefixes)
//! A repetition is one pass of `max_runs` runs of the longest duration. The estimate
//! from `n` runs of `d` seconds uses the first `n` runs and the first `d` seconds of each
//! record: the kernel's records and sums are causal, and the road's decimator is too, so
//! a prefix is bit for bit what a shorter simulation on the same roads would give. Every
//! cell of a repetition therefore costs nothing beyond the one pass; cells of one
//! repetition are correlated (they share roads), cells of different repetitions are
//! independent, which is all the statistics over repetitions need.
//!
//! # Estimators
//! - `paper`: the study's full-record FFT ratio (`ridemap_spectral::PaperEstimate`),
//!   magnitudes averaged over runs, 1/6-octave smoothing; `|H1|` for `rms_h1` and
//!   `peak_hz`, `|H2 − 1|` for `roadhold` (the complex ratio is corrected for the
//!   decimation filters before the magnitude is taken).
//! - `welch`: the map's estimator (Welch spectra pooled over runs, `H = G_zx / G_zz`), on
//!   records of `50 d` samples (the map's have one fewer; the segment lengths agree for
//!   every duration of both protocols).
//! - `time-domain`: the mean square of `x_s` accumulated at the full rate (`ms_disp`; for
//!   the linear passive car it estimates `rms_h1` as well).

mod report;
mod stats;

use std::f64::consts::PI;

use anyhow::{Context, Result, bail};
use rayon::prelude::*;
use ridemap::cells::{RunSpectra, decimation_correction};
use ridemap::control::{Bounds, Control, DamperLaw, Groundhook, Passive, Skyhook};
use ridemap::engine::{self, SimParams};
use ridemap::integrators::{LANES, LaneBatch, Plant, Scheme, stationary};
use ridemap::model::QuarterCarParams;
use ridemap::roads::WhiteRoad;
use ridemap::spectral::{Decimator, DecimatorDesign, PaperEstimate, Welch, real_pair_dft};

use crate::reference::SchemeReference;

pub use report::{Snapshot, write_outputs};
pub use stats::{Cell, Cheapest, Reduction};

/// What is simulated.
#[derive(Debug, Clone, PartialEq)]
pub struct Protocol {
    /// A name for the printed report (`full` or `quick`).
    pub name: &'static str,
    /// Independent repetitions of every cell. In `full()`, 60, the study's; in `quick()`, 32.
    pub reps: usize,
    /// Run counts of the tables, ascending; the largest is simulated. In both protocols,
    /// 3, 7, 11, 20 (the study's).
    pub runs: Vec<usize>,
    /// Durations after the burn-in, s, ascending; the longest is simulated. In `full()`,
    /// 50, 150, 300, 600, 1200 (the study's 50, 150, 600 for the passive damper and
    /// 600, 1200 for the semi-active laws, and 300 between).
    pub durations: Vec<f64>,
    /// Road seed. In both protocols, 1.
    pub seed: u64,
    /// Simulated samples of the Lilliefors null. In `full()`, 20 000; in `quick()`, 2 000.
    pub null_sims: usize,
}

impl Protocol {
    /// The study's protocol, extended by a 300 s column and every duration for every law.
    pub fn full() -> Self {
        Self {
            name: "full",
            reps: 60,
            runs: vec![3, 7, 11, 20],
            durations: vec![50.0, 150.0, 300.0, 600.0, 1200.0],
            seed: 1,
            null_sims: 20_000,
        }
    }

    /// Fewer repetitions and shorter records, for the snapshot test: the same tables.
    pub fn quick() -> Self {
        Self {
            name: "quick",
            reps: 32,
            runs: vec![3, 7, 11, 20],
            durations: vec![20.0, 40.0, 80.0, 160.0],
            seed: 1,
            null_sims: 2_000,
        }
    }

    fn max_runs(&self) -> usize {
        self.runs.iter().copied().max().unwrap_or(0)
    }

    fn max_duration(&self) -> f64 {
        self.durations.iter().copied().fold(0.0, f64::max)
    }

    fn check(&self) -> Result<()> {
        let ascending = |v: &[f64]| v.windows(2).all(|w| w[0] < w[1]);
        if self.reps < 3 {
            bail!(
                "`reps` = {} is out of range: it must be ≥ 3 (a normality test needs 3)",
                self.reps
            );
        }
        if self.runs.is_empty() || self.runs[0] < 1 || !self.runs.windows(2).all(|w| w[0] < w[1]) {
            bail!("`runs` = {:?} is out of range: it must be ascending and ≥ 1", self.runs);
        }
        if self.durations.is_empty() || !ascending(&self.durations) {
            bail!("`durations` = {:?} is out of range: it must be ascending", self.durations);
        }
        for &d in &self.durations {
            // Whole decimation blocks (0.02 s at dt = 1e-4) and at least two 512-sample
            // Welch segments.
            let blocks = d / (DT * DECIMATION as f64);
            if (blocks - blocks.round()).abs() > 1e-9 || d < 20.0 {
                bail!(
                    "`durations` holds {d} s: each must be a multiple of {} s and ≥ 20 s",
                    DT * DECIMATION as f64
                );
            }
        }
        Ok(())
    }
}

/// The controllers, in table order.
pub const CONTROLS: [Control; 3] = [Control::Passive, Control::Skyhook, Control::Groundhook];

/// An estimator of the study's objectives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Estimator {
    /// The study's full-record FFT ratio.
    Paper,
    /// Welch cross-spectral transfer estimate (the map's).
    Welch,
    /// Mean squares accumulated in the time domain.
    TimeDomain,
}

impl Estimator {
    /// The name used in tables and CSV.
    pub fn name(self) -> &'static str {
        match self {
            Estimator::Paper => "paper",
            Estimator::Welch => "welch",
            Estimator::TimeDomain => "time-domain",
        }
    }
}

/// The metrics of the study (names as in MISSION §3).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Metric {
    /// `∫|H1|² dw`, rad/s.
    RmsH1,
    /// `max |H2 − 1|`.
    Roadhold,
    /// Where `|H1|` peaks, Hz.
    PeakHz,
    /// `E[x_s²] / S`, rad/s.
    MsDisp,
}

impl Metric {
    /// The interface name.
    pub fn name(self) -> &'static str {
        match self {
            Metric::RmsH1 => "rms_h1",
            Metric::Roadhold => "roadhold",
            Metric::PeakHz => "peak_hz",
            Metric::MsDisp => "ms_disp",
        }
    }
}

/// Every (estimator, metric) pair estimated, in table order.
pub const SERIES: [(Estimator, Metric); 7] = [
    (Estimator::Paper, Metric::RmsH1),
    (Estimator::Welch, Metric::RmsH1),
    (Estimator::TimeDomain, Metric::MsDisp),
    (Estimator::Paper, Metric::Roadhold),
    (Estimator::Welch, Metric::Roadhold),
    (Estimator::Paper, Metric::PeakHz),
    (Estimator::Welch, Metric::PeakHz),
];

/// The study's nine points `(k_s, c_s)`.
pub fn points() -> Vec<(f64, f64)> {
    let v = [1e3, 1e4, 1e5];
    v.iter().flat_map(|&ks| v.iter().map(move |&cs| (ks, cs))).collect()
}

const DT: f64 = 1e-4;
const DECIMATION: usize = 200;
const BAND: f64 = 0.8;
/// Steps per block of road: a block's lane rows (256 KB) and the streams' samples stay in a
/// core's L2 cache while three laws × nine chunks read them (8000 spilled it, ~3 % slower).
const BLOCK: usize = 2000;
const PAPER_OCTAVES: f64 = 1.0 / 6.0;

/// Every repetition's estimates: `values[rep][index(control, series, duration, runs, point)]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Study {
    /// The protocol run.
    pub protocol: Protocol,
    /// Burn-in before every record, s.
    pub burn_in: f64,
    /// Wall-clock time of the simulation and estimation, s.
    pub seconds: f64,
    /// Exact answers of the passive scheme per series, duration and point (the control
    /// variate's expectation); read through [`Study::exact`].
    exact: Vec<f64>,
    values: Vec<Vec<f64>>,
}

impl Study {
    fn index(&self, c: usize, s: usize, d: usize, n: usize, p: usize) -> usize {
        let (nd, nn) = (self.protocol.durations.len(), self.protocol.max_runs());
        (((c * SERIES.len() + s) * nd + d) * nn + (n - 1)) * 9 + p
    }

    /// The `R` estimates of one cell at one point: controller `c`, series `s`,
    /// duration index `d`, `n` runs, point `p`.
    pub fn sample(&self, c: usize, s: usize, d: usize, n: usize, p: usize) -> Vec<f64> {
        let i = self.index(c, s, d, n, p);
        self.values.iter().map(|v| v[i]).collect()
    }

    /// The passive scheme's exact answer for series `s`, duration index `d`, point `p`.
    pub fn exact(&self, s: usize, d: usize, p: usize) -> f64 {
        self.exact[(s * self.protocol.durations.len() + d) * 9 + p]
    }
}

/// Settings shared by every repetition.
struct Setup {
    protocol: Protocol,
    plant: Plant,
    bounds: Bounds,
    sigma: f64,
    design: DecimatorDesign,
    burn_steps: u64,
    /// Recorded steps at the end of each duration.
    steps: Vec<u64>,
    /// Welch segment length and correction per duration.
    welch: Vec<(Welch, Vec<num_complex::Complex64>)>,
    /// Whole-record correction per duration.
    paper: Vec<Vec<num_complex::Complex64>>,
    w_max: f64,
}

/// Runs the protocol, calling `progress(done, total)` after every run of every
/// repetition (from worker threads).
///
/// # Errors
/// An invalid protocol, an unstable point, or a blow-up (naming the point).
pub fn run(protocol: &Protocol, progress: &(dyn Fn(usize, usize) + Sync)) -> Result<Study> {
    protocol.check()?;
    let t0 = std::time::Instant::now();
    let car = QuarterCarParams::default();
    let pts = points();
    let sigma = SimParams::default().sigma;
    let longest = protocol.max_duration();
    let mut burn_in = 0.0f64;
    for control in CONTROLS {
        let params = SimParams { control, duration: longest, runs: 2, ..SimParams::default() };
        burn_in = burn_in.max(engine::prepare(car, &pts, &params)?);
    }
    let design = DecimatorDesign::new(DECIMATION, BAND)?;
    let d = DECIMATION as u64;
    let burn_steps = ((burn_in / DT).round() as u64).div_ceil(d) * d;
    let steps: Vec<u64> = protocol.durations.iter().map(|&s| (s / DT).round() as u64).collect();
    let dt_d = DT * DECIMATION as f64;
    let welch = steps
        .iter()
        .map(|&n| {
            let samples = (n / d) as usize;
            let segment_len = (1usize << (samples * 2 / 3).ilog2()).min(32768);
            let corr = decimation_correction(&design, DT, DECIMATION, segment_len);
            (Welch { segment_len, ..Welch::default() }, corr)
        })
        .collect();
    let paper = steps
        .iter()
        .map(|&n| decimation_correction(&design, DT, DECIMATION, (n / d) as usize))
        .collect();
    let ctx = Setup {
        protocol: protocol.clone(),
        plant: Plant { ms: car.ms, mu: car.mu, kt: car.kt },
        bounds: Bounds::default(),
        sigma,
        design,
        burn_steps,
        steps: steps.clone(),
        welch,
        paper,
        w_max: BAND * PI / dt_d,
    };
    let total = protocol.reps * protocol.max_runs();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let tick = || {
        let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        progress(k, total);
    };
    // Groups of at most LANES repetitions, at least one per thread; sizes as even as
    // possible.
    let threads = rayon::current_num_threads().max(1);
    let groups = protocol.reps.div_ceil(LANES).max(threads.min(protocol.reps));
    let bounds: Vec<std::ops::Range<usize>> = (0..groups)
        .map(|i| (i * protocol.reps / groups)..((i + 1) * protocol.reps / groups))
        .collect();
    let values: Vec<Vec<f64>> = bounds
        .into_par_iter()
        .map(|reps| ctx.group(reps, &pts, &tick))
        .collect::<Result<Vec<_>>>()?
        .into_iter()
        .flatten()
        .collect();
    let max_hz = BAND * 0.5 / dt_d;
    let mut exact = vec![0.0; SERIES.len() * steps.len() * 9];
    for (p, &(ks, cs)) in pts.iter().enumerate() {
        let qc = QuarterCarParams { ks, cs, ..car }.build()?;
        let r = SchemeReference::new(&qc, Scheme::Euler, DT, max_hz)?;
        for (di, &n) in steps.iter().enumerate() {
            let (ms, _) = stationary::estimator_expectation(&qc, Scheme::Euler, DT, burn_steps, n)?;
            for (s, (_, metric)) in SERIES.iter().enumerate() {
                exact[(s * steps.len() + di) * 9 + p] = match metric {
                    Metric::RmsH1 => r.band_rms_h1,
                    Metric::Roadhold => r.roadhold.value,
                    Metric::PeakHz => r.peak_h1.hz,
                    Metric::MsDisp => ms,
                };
            }
        }
    }
    Ok(Study {
        protocol: protocol.clone(),
        burn_in: burn_steps as f64 * DT,
        seconds: t0.elapsed().as_secs_f64(),
        exact,
        values,
    })
}

/// The per-point accumulators of one repetition, controller and duration.
struct Accumulators {
    welch: Vec<Option<RunSpectra>>,
    paper_h1: Vec<PaperEstimate>,
    paper_road: Vec<PaperEstimate>,
    ms_sum: Vec<f64>,
}

impl Setup {
    /// A group of at most `LANES` repetitions, simulated together: lane `l` of chunk `p`
    /// is point `p` over repetition `reps.start + l`'s roads (padding lanes repeat the
    /// first), so that every chunk is full whatever the number of points. A lane's
    /// arithmetic does not depend on its neighbours, so the grouping changes no bit.
    fn group(
        &self,
        reps: std::ops::Range<usize>,
        pts: &[(f64, f64)],
        tick: &(dyn Fn() + Sync),
    ) -> Result<Vec<Vec<f64>>> {
        let pr = &self.protocol;
        let (nd, nn, np, g) = (pr.durations.len(), pr.max_runs(), pts.len(), reps.len());
        assert!(g <= LANES, "a group fills one chunk's lanes at most");
        let mut out = vec![vec![f64::NAN; CONTROLS.len() * SERIES.len() * nd * nn * 9]; g];
        let road = WhiteRoad::new(self.sigma, DT)?;
        let s = road.one_sided_psd();
        let d = DECIMATION as u64;
        let dt_d = DT * DECIMATION as f64;
        let lane_points: Vec<(f64, f64)> =
            pts.iter().flat_map(|&p| std::iter::repeat_n(p, LANES)).collect();
        let lane = |p: usize, slot: usize| p * LANES + slot;
        let paper = || PaperEstimate::new(PAPER_OCTAVES).expect("a valid bandwidth");
        // acc[slot][control][duration]
        let mut acc: Vec<Vec<Vec<Accumulators>>> = (0..g)
            .map(|_| {
                (0..CONTROLS.len())
                    .map(|_| {
                        (0..nd)
                            .map(|_| Accumulators {
                                welch: vec![None; np],
                                paper_h1: (0..np).map(|_| paper()).collect(),
                                paper_road: (0..np).map(|_| paper()).collect(),
                                ms_sum: vec![0.0; np],
                            })
                            .collect()
                    })
                    .collect()
            })
            .collect();
        let last = *self.steps.last().expect("durations");
        let outputs = ((last + d) / d) as usize;
        // Buffers of a run's records, reused run after run: allocating them afresh cost
        // page faults and growth copies of hundreds of megabytes per run.
        let mut batches: Vec<LaneBatch> = CONTROLS
            .iter()
            .map(|_| {
                let mut b = LaneBatch::new(self.plant, &lane_points, self.bounds, DT);
                b.record_every(DECIMATION);
                b.reserve_records(outputs);
                b
            })
            .collect();
        let mut records = Vec::new();
        let mut zd: Vec<Vec<f64>> = (0..g)
            .map(|_| Vec::with_capacity(((self.burn_steps + last) / d) as usize + 2))
            .collect();
        let mut bufs = vec![vec![0.0; BLOCK]; g];
        let mut rows = vec![[0.0; LANES]; BLOCK];
        let (mut h1, mut h2) = (Vec::new(), Vec::new());
        let mut road_factor: Vec<Vec<Vec<num_complex::Complex64>>> = vec![vec![Vec::new(); nd]; g];
        for run in 0..nn {
            let mut streams: Vec<_> =
                reps.clone().map(|r| road.stream(pr.seed, (r * nn + run) as u64)).collect();
            let mut decs: Vec<Decimator> = (0..g).map(|_| Decimator::new(&self.design)).collect();
            for b in &mut batches {
                b.reset();
            }
            for z in &mut zd {
                z.clear();
            }
            let mut feed = |n: u64, batches: &mut [LaneBatch], on: bool| {
                let mut left = n;
                while left > 0 {
                    let k = left.min(BLOCK as u64) as usize;
                    for slot in 0..g {
                        streams[slot].fill(&mut bufs[slot][..k]);
                        decs[slot].process(&bufs[slot][..k], &mut zd[slot]);
                    }
                    for (t, row) in rows[..k].iter_mut().enumerate() {
                        for (l, z) in row.iter_mut().enumerate() {
                            *z = bufs[if l < g { l } else { 0 }][t];
                        }
                    }
                    for (b, &c) in batches.iter_mut().zip(&CONTROLS) {
                        advance(b, c, &rows[..k], on);
                    }
                    left -= k as u64;
                }
            };
            feed(self.burn_steps, &mut batches, false);
            let mut pos = 0;
            for (di, &end) in self.steps.iter().enumerate() {
                feed(end - pos, &mut batches, true);
                pos = end;
                for (c, b) in batches.iter().enumerate() {
                    for (slot, acc) in acc.iter_mut().enumerate() {
                        for p in 0..np {
                            acc[c][di].ms_sum[p] += b.sums(lane(p, slot)).0 / (end as f64 * s);
                        }
                    }
                }
            }
            // One more block, so that the triangular records reach the last duration's end.
            feed(d, &mut batches, true);
            let skip = (self.burn_steps / d) as usize;
            // The paper estimator's road factor `conj(Z) c / |Z|²` per slot and duration,
            // shared by the three laws and nine points.
            for (slot, q) in road_factor.iter_mut().enumerate() {
                let z = &zd[slot][skip..];
                for ((q, &end), corr) in q.iter_mut().zip(&self.steps).zip(&self.paper) {
                    let m = (end / d) as usize;
                    let (zf, _) = real_pair_dft(&z[..m], &z[..m]);
                    q.clear();
                    q.extend(zf.iter().zip(corr).map(|(z, c)| z.conj() * c / z.norm_sqr()));
                }
            }
            for (c, b) in batches.iter_mut().enumerate() {
                if let Some(i) = b.first_non_finite() {
                    let (ks, cs) = lane_points[i];
                    bail!(
                        "{} blew up at (k_s, c_s) = ({ks}, {cs}) in repetition {}, run {run}",
                        CONTROLS[c].name(),
                        reps.start + i % LANES
                    );
                }
                b.take_records_into(&mut records);
                for slot in 0..g {
                    let z = &zd[slot][skip..];
                    for (di, &end) in self.steps.iter().enumerate() {
                        let m = (end / d) as usize;
                        let a = &mut acc[slot][c][di];
                        let lanes: Vec<(&[f64], &[f64])> = (0..np)
                            .map(|p| {
                                let (xs, xu) = &records[lane(p, slot)];
                                (&xs[..m], &xu[..m])
                            })
                            .collect();
                        let (welch, _) = &self.welch[di];
                        let spectra = RunSpectra::many(welch, &z[..m], &lanes, dt_d)?;
                        for (p, sp) in spectra.into_iter().enumerate() {
                            match &mut a.welch[p] {
                                None => a.welch[p] = Some(sp),
                                Some(acc) => acc.accumulate(&sp)?,
                            }
                        }
                        let q = &road_factor[slot][di];
                        let dw = 2.0 * PI / (m as f64 * dt_d);
                        for (p, &(xs, xu)) in lanes.iter().enumerate() {
                            let (sf, uf) = real_pair_dft(xs, xu);
                            // H = X conj(Z) c / |Z|²; magnitudes as √(norm²) (hypot is slow).
                            h1.clear();
                            h2.clear();
                            for k in 0..q.len() {
                                h1.push((sf[k] * q[k]).norm_sqr().sqrt());
                                h2.push((uf[k] * q[k] - 1.0).norm_sqr().sqrt());
                            }
                            a.paper_h1[p].add_magnitudes(&h1, dw)?;
                            a.paper_road[p].add_magnitudes(&h2, dw)?;
                        }
                    }
                }
            }
            let n = run + 1;
            for (slot, acc) in acc.iter().enumerate() {
                for (c, acc) in acc.iter().enumerate() {
                    for (di, a) in acc.iter().enumerate() {
                        let m = (self.steps[di] / d) as usize;
                        let dw = 2.0 * PI / (m as f64 * dt_d);
                        for p in 0..np {
                            let w = a.welch[p]
                                .as_ref()
                                .expect("a run was added")
                                .objectives(&self.welch[di].1, self.w_max)?;
                            let (road_value, _) = a.paper_road[p].peak(dw, self.w_max);
                            let h1 = a.paper_h1[p].smoothed();
                            let (_, w_peak) = h1.peak(0.0, self.w_max);
                            let values = [
                                h1.band_integral_sq(self.w_max),
                                w.rms_h1,
                                a.ms_sum[p] / n as f64,
                                road_value,
                                w.roadhold,
                                w_peak / (2.0 * PI),
                                w.peak_hz,
                            ];
                            for (si, v) in values.into_iter().enumerate() {
                                if !v.is_finite() {
                                    let (ks, cs) = pts[p];
                                    bail!(
                                        "{} {} {} is not finite at (k_s, c_s) = ({ks}, {cs}), repetition {}",
                                        CONTROLS[c].name(),
                                        SERIES[si].0.name(),
                                        SERIES[si].1.name(),
                                        reps.start + slot
                                    );
                                }
                                out[slot]
                                    [(((c * SERIES.len() + si) * nd + di) * nn + run) * 9 + p] = v;
                            }
                        }
                    }
                }
            }
            for _ in 0..g {
                tick();
            }
        }
        Ok(out)
    }
}

fn advance(b: &mut LaneBatch, control: Control, road: &[[f64; LANES]], on: bool) {
    fn go<L: DamperLaw>(b: &mut LaneBatch, road: &[[f64; LANES]], on: bool) {
        if on {
            b.advance_recording_per_lane::<L>(Scheme::Euler, road, true);
        } else {
            b.advance_per_lane::<L>(Scheme::Euler, road, false);
        }
    }
    match control {
        Control::Passive => go::<Passive>(b, road, on),
        Control::Skyhook => go::<Skyhook>(b, road, on),
        Control::Groundhook => go::<Groundhook>(b, road, on),
    }
}

/// Runs `protocol` with a progress bar on stderr (a line every 10 % when stderr is not
/// a terminal), then writes its outputs to `out_dir`.
///
/// # Errors
/// As [`run`], or when an output cannot be written.
pub fn run_and_write(protocol: &Protocol, out_dir: &std::path::Path) -> Result<(Study, Snapshot)> {
    use std::io::IsTerminal;
    let tty = std::io::stderr().is_terminal();
    let bar = indicatif::ProgressBar::new((protocol.reps * protocol.max_runs()) as u64);
    if tty {
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "convergence [{elapsed_precise}] {bar:40} {pos}/{len} runs (all 9 points × 3 laws) ETA {eta}",
            )
            .expect("a valid template"),
        );
    } else {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let progress = |done: usize, total: usize| {
        bar.set_position(done as u64);
        if !tty && (done * 10 / total != (done - 1) * 10 / total || done == total) {
            eprintln!("convergence: {done}/{total} runs ({} %)", 100 * done / total);
        }
    };
    let study = run(protocol, &progress)?;
    bar.finish_and_clear();
    let snapshot = write_outputs(&study, out_dir)
        .with_context(|| format!("writing the outputs to {}", out_dir.display()))?;
    Ok((study, snapshot))
}
