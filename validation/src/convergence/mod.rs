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

use std::sync::LazyLock;

use anyhow::{Context, Result, bail};
use rayon::prelude::*;
use ridemap_engine::cells::{RunSpectra, decimation_correction};
use ridemap_engine::control::{Bounds, Control};
use ridemap_engine::drive::{BLOCK, Feed, drive};
use ridemap_engine::exact::scheme_expectation;
use ridemap_engine::integrators::{LANES, LaneBatch, Mode, Plant, Scheme};
use ridemap_engine::objectives::{
    Estimand, OBJECTIVES, Objective, PEAK_HZ, RMS_H1, ROADHOLD, Response, ResponseEstimate,
};
use ridemap_engine::plan::Planner;
use ridemap_engine::roads::{RoadModel, SampleStream};
use ridemap_engine::spec::{SpectralPlan, study_road};
use ridemap_engine::spectral::{Decimator, PaperEstimate, Smoothed, Welch, real_pair_dft};
use ridemap_engine::study::NINE_POINTS;
use ridemap_engine::{SimParams, SpectralSpec, Vehicle, simulate::prepare};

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
        let dt_d = plan().dt_d;
        for &d in &self.durations {
            // Whole decimation blocks (0.02 s at dt = 1e-4) and at least two 512-sample
            // Welch segments.
            let blocks = d / dt_d;
            if (blocks - blocks.round()).abs() > 1e-9 || d < 20.0 {
                bail!("`durations` holds {d} s: each must be a multiple of {dt_d} s and ≥ 20 s");
            }
        }
        Ok(())
    }
}

/// The laws, in table order: the study's three (its protocol and tables are about them; a
/// new law in the registry does not change this study).
pub const CONTROLS: &[Control] = &[Control::Passive, Control::Skyhook, Control::Groundhook];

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

/// A study metric as one estimator reads it: the registry's objective it reads, and the
/// objective of the study it estimates (`ms_disp` estimates `rms_h1` for a linear car).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metric {
    /// The objective read.
    pub objective: &'static Objective,
    /// The study's metric it estimates.
    pub estimates: &'static Objective,
}

impl Metric {
    /// The interface name of the objective read.
    pub fn name(self) -> &'static str {
        self.objective.name
    }

    /// Whether it is a peak's frequency (left out where the exact peak is at 0 Hz, and out
    /// of the cheapest-setting criteria).
    pub fn is_peak_hz(self) -> bool {
        matches!(self.objective.estimand, Estimand::PeakHz { .. })
    }

    /// Whether it estimates the study's comfort objective `rms_h1`.
    pub fn estimates_rms_h1(self) -> bool {
        *self.estimates == RMS_H1
    }
}

/// The study's metrics (MISSION §8: RMS, roadhold, peak frequency).
pub const STUDY_METRICS: [&Objective; 3] = [&RMS_H1, &ROADHOLD, &PEAK_HZ];

/// Every (estimator, metric) pair estimated, in table order: for each study metric, the
/// paper and Welch estimators, and for a band integral the registry's time-domain
/// objective of the same output (`rms_h1` → `ms_disp`).
pub fn series() -> &'static [(Estimator, Metric)] {
    static SERIES: LazyLock<Vec<(Estimator, Metric)>> = LazyLock::new(|| {
        let mut out = Vec::new();
        for m in STUDY_METRICS {
            let read = |objective| Metric { objective, estimates: m };
            out.push((Estimator::Paper, read(m)));
            out.push((Estimator::Welch, read(m)));
            if let Estimand::BandIntegralSq { response, .. } = m.estimand {
                let twin = OBJECTIVES
                    .iter()
                    .find(|o| o.output().is_some() && o.output() == response.output());
                if let Some(&twin) = twin {
                    out.push((Estimator::TimeDomain, read(twin)));
                }
            }
        }
        out
    });
    &SERIES
}

/// The estimators of [`series`], in order of first appearance.
pub fn estimators() -> Vec<Estimator> {
    let mut out: Vec<Estimator> = Vec::new();
    for &(e, _) in series() {
        if !out.contains(&e) {
            out.push(e);
        }
    }
    out
}

/// The metric of [`series`] whose objective is called `name` (as the tables spell it).
///
/// # Panics
/// For a name no series reads.
pub fn metric_named(name: &str) -> Metric {
    series().iter().map(|&(_, m)| m).find(|m| m.name() == name).expect("a metric of the series")
}

/// The study's nine points `(k_s, c_s)`.
pub fn points() -> Vec<(f64, f64)> {
    NINE_POINTS.to_vec()
}

const DT: f64 = 1e-4;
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
        (((c * series().len() + s) * nd + d) * nn + (n - 1)) * 9 + p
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

/// The map's spectral settings at the study's time step: records at 50 Hz, a 20 Hz band.
fn plan() -> SpectralPlan {
    SpectralSpec::default().plan(DT).expect("the study's spectral settings")
}

/// Settings shared by every repetition.
struct Setup {
    protocol: Protocol,
    plant: Plant,
    bounds: Bounds,
    road: std::sync::Arc<dyn RoadModel>,
    plan: SpectralPlan,
    burn_steps: u64,
    /// Recorded steps at the end of each duration.
    steps: Vec<u64>,
    /// Welch segment length and correction per duration.
    welch: Vec<(Welch, Vec<num_complex::Complex64>)>,
    /// Whole-record correction per duration.
    paper: Vec<Vec<num_complex::Complex64>>,
}

/// Runs the protocol, calling `progress(done, total)` after every run of every
/// repetition (from worker threads).
///
/// # Errors
/// An invalid protocol, an unstable point, or a blow-up (naming the point).
pub fn run(protocol: &Protocol, progress: &(dyn Fn(usize, usize) + Sync)) -> Result<Study> {
    protocol.check()?;
    let t0 = std::time::Instant::now();
    let car = Vehicle::default();
    let pts = points();
    let road = study_road();
    let longest = protocol.max_duration();
    let mut burn_in = 0.0f64;
    for &control in CONTROLS {
        let params = SimParams { control, duration: longest, runs: 2, ..SimParams::default() };
        burn_in = burn_in.max(prepare(car, &pts, &params)?);
    }
    let plan = plan();
    let d = plan.decimation as u64;
    let burn_steps = plan.burn_steps(burn_in, DT);
    let steps: Vec<u64> = protocol.durations.iter().map(|&s| (s / DT).round() as u64).collect();
    let welch = steps
        .iter()
        .map(|&n| {
            let segment_len = plan.segment_len((n / d) as usize);
            let corr = decimation_correction(&plan.design, DT, segment_len);
            (Welch { segment_len, ..Welch::default() }, corr)
        })
        .collect();
    let paper =
        steps.iter().map(|&n| decimation_correction(&plan.design, DT, (n / d) as usize)).collect();
    let ctx = Setup {
        protocol: protocol.clone(),
        plant: car.plant(),
        bounds: Bounds::default(),
        road: road.clone(),
        plan: plan.clone(),
        burn_steps,
        steps: steps.clone(),
        welch,
        paper,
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
    let mut exact = vec![0.0; series().len() * steps.len() * 9];
    let outputs = Planner::new(&*road).estimator().outputs();
    for (p, &(ks, cs)) in pts.iter().enumerate() {
        let qc = car.at(ks, cs).build()?;
        let r = SchemeReference::new(&qc, Scheme::Euler, DT, plan.max_hz())?;
        for (di, &n) in steps.iter().enumerate() {
            let sums = scheme_expectation(&qc, Scheme::Euler, DT, &*road, outputs, burn_steps, n)?;
            for (s, (_, metric)) in series().iter().enumerate() {
                exact[(s * steps.len() + di) * 9 + p] =
                    r.value(metric.objective, &sums).context("an exact answer for every series")?;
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
    ms_sum: Vec<[f64; ridemap_engine::integrators::N_OUTPUTS]>,
}

/// The paper estimator's smoothed magnitudes of `|H1|` and `|H2 − 1|`, read by the
/// registry's spectral objectives. The study used the DC bin as estimated, so a known DC
/// value is not substituted.
struct PaperView {
    h1: Smoothed,
    road: Smoothed,
}

impl PaperView {
    fn of(&self, r: Response) -> &Smoothed {
        if r.on_wheel() { &self.road } else { &self.h1 }
    }
}

impl ResponseEstimate for PaperView {
    fn band_integral_sq(&self, r: Response, w_max: f64, _dc: Option<f64>) -> f64 {
        self.of(r).band_integral_sq(w_max)
    }

    fn peak(&self, r: Response, w_min: f64, w_max: f64) -> (f64, f64) {
        self.of(r).peak(w_min, w_max)
    }

    fn dw(&self, r: Response) -> f64 {
        self.of(r).dw
    }
}

/// The road rows of a group of repetitions: lane `l` of every chunk sees repetition
/// `l`'s road (padding lanes repetition 0's), each road decimated on the way.
struct GroupFeed<'a> {
    streams: Vec<Box<dyn SampleStream>>,
    decs: Vec<Decimator>,
    zd: &'a mut [Vec<f64>],
    bufs: &'a mut [Vec<f64>],
    rows: &'a mut [[f64; LANES]],
}

impl Feed for GroupFeed<'_> {
    type Row = [f64; LANES];
    fn next(&mut self, k: usize) -> &[[f64; LANES]] {
        let g = self.streams.len();
        for slot in 0..g {
            self.streams[slot].fill(&mut self.bufs[slot][..k]);
            self.decs[slot].process(&self.bufs[slot][..k], &mut self.zd[slot]);
        }
        for (t, row) in self.rows[..k].iter_mut().enumerate() {
            for (l, z) in row.iter_mut().enumerate() {
                *z = self.bufs[if l < g { l } else { 0 }][t];
            }
        }
        &self.rows[..k]
    }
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
        let ns = series().len();
        let mut out = vec![vec![f64::NAN; CONTROLS.len() * ns * nd * nn * 9]; g];
        let s = self.road.reference_psd(DT);
        let d = self.plan.decimation as u64;
        let (dt_d, w_max) = (self.plan.dt_d, self.plan.w_max());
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
                                ms_sum: vec![[0.0; ridemap_engine::integrators::N_OUTPUTS]; np],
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
                b.record_every(self.plan.decimation);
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
            for b in &mut batches {
                b.reset();
            }
            for z in &mut zd {
                z.clear();
            }
            let mut feed = GroupFeed {
                streams: reps
                    .clone()
                    .map(|r| self.road.stream(pr.seed, (r * nn + run) as u64, DT))
                    .collect(),
                decs: (0..g).map(|_| Decimator::new(&self.plan.design)).collect(),
                zd: &mut zd,
                bufs: &mut bufs,
                rows: &mut rows,
            };
            drive(&mut feed, &mut batches, CONTROLS, Scheme::Euler, self.burn_steps, Mode::STEP);
            let mut pos = 0;
            for (di, &end) in self.steps.iter().enumerate() {
                drive(&mut feed, &mut batches, CONTROLS, Scheme::Euler, end - pos, Mode::RECORD);
                pos = end;
                for (c, b) in batches.iter().enumerate() {
                    for (slot, acc) in acc.iter_mut().enumerate() {
                        for p in 0..np {
                            let sums = b.sums(lane(p, slot));
                            for (a, s_k) in acc[c][di].ms_sum[p].iter_mut().zip(sums) {
                                *a += s_k / (end as f64 * s);
                            }
                        }
                    }
                }
            }
            // One more block, so that the triangular records reach the last duration's end.
            drive(&mut feed, &mut batches, CONTROLS, Scheme::Euler, d, Mode::RECORD);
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
                        for p in 0..np {
                            let welch = a.welch[p]
                                .as_ref()
                                .expect("a run was added")
                                .responses(&self.welch[di].1)?;
                            let view = PaperView {
                                h1: a.paper_h1[p].smoothed(),
                                road: a.paper_road[p].smoothed(),
                            };
                            for (si, (est, metric)) in series().iter().enumerate() {
                                let o = metric.objective;
                                let v = match est {
                                    Estimator::Paper => o.spectral_value(&view, w_max),
                                    Estimator::Welch => o.spectral_value(&welch, w_max),
                                    Estimator::TimeDomain => o
                                        .output()
                                        .and_then(|q| q.index())
                                        .map(|k| a.ms_sum[p][k] / n as f64),
                                }
                                .context("every series reads its estimator")?;
                                if !v.is_finite() {
                                    let (ks, cs) = pts[p];
                                    bail!(
                                        "{} {} {} is not finite at (k_s, c_s) = ({ks}, {cs}), repetition {}",
                                        CONTROLS[c].name(),
                                        est.name(),
                                        metric.name(),
                                        reps.start + slot
                                    );
                                }
                                out[slot][(((c * ns + si) * nd + di) * nn + run) * 9 + p] = v;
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
