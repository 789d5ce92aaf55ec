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

use std::cell::OnceCell;
use std::f64::consts::PI;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use num_complex::Complex64;
use rayon::prelude::*;
use ridemap_control::Control;
use ridemap_integrators::{IntegratorError, LANES, LaneBatch, Mode, N_OUTPUTS, Scheme, stationary};
use ridemap_model::QuarterCar;
use ridemap_roads::RoadModel;
use ridemap_spectral::{Decimator, DecimatorDesign, Spectrum, Transfer, TransferEstimate, Welch};

use crate::drive::{SharedRoad, drive_one, for_each_block, lane_batch};
use crate::error::SimError;
pub use crate::estimator::{CellEstimate, Timing};
use crate::estimator::{
    CellEstimator, CellJob, PointEstimate, SIMULATE_LANES, SchemeBias, SimInfo, WARN_SCHEME_BIAS,
};
use crate::objectives::{
    Family, Objective, PerObjective, RMS_H1, ROADHOLD, Response, ResponseEstimate, STUDY,
};
use crate::prepare::{Prepared, check_transient};
use crate::sampling::{room, sample};
use crate::spec::{MapSpec, Precision, SimParams, SpectralPlan, SpectralSpec, Vehicle};
use crate::stats::{ObjectiveEstimate, mean_se};

/// The result of [`crate::simulate::estimate_cells`].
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

/// Nanoseconds accumulated from worker threads.
#[derive(Default)]
struct Clock(AtomicU64);

impl Clock {
    fn time<T>(&self, f: impl FnOnce() -> T) -> T {
        let t0 = Instant::now();
        let out = f();
        self.add(t0);
        out
    }

    fn add(&self, since: Instant) {
        self.0.fetch_add(since.elapsed().as_nanos() as u64, Ordering::Relaxed);
    }

    fn add_seconds(&self, seconds: f64) {
        self.0.fetch_add((seconds * 1e9).round() as u64, Ordering::Relaxed);
    }

    fn seconds(&self) -> f64 {
        self.0.load(Ordering::Relaxed) as f64 * 1e-9
    }
}

/// Every objective at `points` (the white road's study set), on the current thread pool,
/// the law prepared over them (`prepared`, as [`crate::prepare::prepare_law`] gives it):
/// what [`crate::simulate::estimate_cells`] runs.
///
/// # Errors
/// A record too short for one Welch segment, or a blow-up (naming the point).
pub(crate) fn cells_here(
    vehicle: Vehicle,
    points: &[(f64, f64)],
    params: &SimParams,
    spec: &SpectralSpec,
    progress: &(dyn Fn(u64) + Sync),
    prepared: &Prepared,
) -> Result<CellsInfo, SimError> {
    let job = LawJob::new(vehicle, params, spec, prepared.burn_in)?;
    let lanes = batch_lanes(points.len());
    let batches: Vec<&[(f64, f64)]> = points.chunks(lanes).collect();
    let results: Vec<Result<(Vec<CellEstimate>, Timing), SimError>> = batches
        .par_iter()
        .enumerate()
        .map(|(k, b)| {
            let gains = prepared.gains.as_deref().map(|g| &g[k * lanes..][..b.len()]);
            job.run(b, gains, progress)
        })
        .collect();
    let mut cells = Vec::with_capacity(points.len());
    for r in results {
        cells.extend(r?.0);
    }
    Ok(job.info(cells))
}

/// Welch bins per half-power bandwidth of the narrowest mode for `target`.
pub fn bins_per_bandwidth(target: f64) -> f64 {
    (2.0 / target.sqrt()).max(4.0)
}

/// The white road's cell estimator (the study's objectives): time-domain mean squares and
/// Welch transfer estimates from one pass (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SpectralEstimator;

impl CellEstimator for SpectralEstimator {
    fn family(&self) -> Family {
        Family::Study
    }

    fn check_applies(
        &self,
        given: &[(&str, String)],
        road: &str,
        note: &str,
    ) -> Result<(), SimError> {
        match given.first() {
            Some((field, value)) => Err(crate::invalid(
                *field,
                value,
                format!(
                    "applies to a physical road only (road = {road}): choose one such as \
                     --road iso8608:C{note}"
                ),
            )),
            None => Ok(()),
        }
    }

    fn heading(&self, _: &dyn RoadModel, exact: bool) -> String {
        if exact {
            "Exact (state space + Lyapunov); mean squares per unit one-sided road PSD in rad/s.\n\n"
                .into()
        } else {
            "Time-domain mean squares per unit one-sided road PSD in rad/s, ± one standard error \
             over runs.\n\n"
                .into()
        }
    }

    fn spectral(&self) -> bool {
        true
    }

    fn pair(&self) -> (&'static Objective, &'static Objective) {
        (&RMS_H1, &ROADHOLD)
    }

    fn settling(&self, _: &dyn RoadModel) -> Option<f64> {
        None
    }

    fn check_dt(&self, dt: f64, spectral: &SpectralSpec) -> Result<(), SimError> {
        spectral.plan(dt).map(|_| ())
    }

    fn check_duration(
        &self,
        dt: f64,
        duration: f64,
        spectral: &SpectralSpec,
        field: &str,
    ) -> Result<(), SimError> {
        spectral.plan(dt)?.records(duration, dt, field).map(|_| ())
    }

    fn steps(
        &self,
        dt: f64,
        duration: f64,
        burn_in: f64,
        spectral: &SpectralSpec,
    ) -> Result<(u64, u64), SimError> {
        let plan = spectral.plan(dt)?;
        let (steps, _, _) = plan.records(duration, dt, "duration")?;
        Ok((plan.burn_steps(burn_in, dt), steps))
    }

    fn band(
        &self,
        dt: f64,
        duration: f64,
        spectral: &SpectralSpec,
    ) -> Result<Option<(f64, f64)>, SimError> {
        let plan = spectral.plan(dt)?;
        let (_, _, segment) = plan.records(duration, dt, "duration")?;
        Ok(Some((plan.max_hz(), 1.0 / (segment as f64 * plan.dt_d))))
    }

    fn precision_needs(
        &self,
        _: &dyn RoadModel,
        settle: f64,
        bandwidth: f64,
        precision: &Precision,
    ) -> (f64, f64) {
        let segment = bins_per_bandwidth(precision.target) / bandwidth;
        (1.5 * segment, settle)
    }

    fn classes(
        &self,
        dt: f64,
        duration: f64,
        spectral: &SpectralSpec,
    ) -> Result<Vec<f64>, SimError> {
        let plan = spectral.plan(dt)?;
        let mut out = vec![duration];
        loop {
            let next = out.last().expect("one class") / 2.0;
            if plan.records(next, dt, "duration").is_err() {
                return Ok(out);
            }
            out.push(next);
        }
    }

    fn map_memory(
        &self,
        spec: &MapSpec,
        lanes: f64,
        threads: f64,
        values: f64,
    ) -> Result<f64, SimError> {
        let plan = spec.spectral.plan(spec.dt)?;
        let mut peak: f64 = 0.0;
        for run in &spec.laws {
            let (_, samples, segment) = plan.records(run.duration, spec.dt, "duration")?;
            let (samples, segment) = (samples as f64, segment as f64);
            let records = 2.0 * lanes * 2.0 * (samples + 1.0) * 8.0;
            let spectra = lanes * 5.0 * (segment / 2.0 + 1.0) * 16.0;
            let roads = spec.runs as f64 * samples * 8.0;
            peak = peak.max(threads * (records + spectra) + roads);
        }
        Ok(peak + values)
    }

    fn simulate_memory(&self, _: usize) -> f64 {
        0.0
    }

    fn job(
        &self,
        vehicle: Vehicle,
        params: &SimParams,
        spectral: &SpectralSpec,
        burn_in: f64,
    ) -> Result<Box<dyn CellJob>, SimError> {
        Ok(Box::new(LawJob::new(vehicle, params, spectral, burn_in)?))
    }

    /// The time-domain objectives only (the kernel's sums at every step, no records): the
    /// spectral ones are `None`.
    fn simulate(
        &self,
        vehicle: Vehicle,
        points: &[(f64, f64)],
        params: &SimParams,
        prepared: &Prepared,
    ) -> Result<SimInfo, SimError> {
        let burn_steps = (prepared.burn_in / params.dt).round() as u64;
        let steps = (params.duration / params.dt).round() as u64;
        let transient = check_transient(
            vehicle,
            points,
            params,
            self.outputs(),
            burn_steps,
            steps,
            "duration",
        )?;
        let scheme_bias = worst_scheme_bias(vehicle, points, params)?;
        let batches: Vec<&[(f64, f64)]> = points.chunks(SIMULATE_LANES).collect();
        let tasks: Vec<(usize, usize)> =
            (0..batches.len()).flat_map(|b| (0..params.runs).map(move |r| (b, r))).collect();
        // A task keeps what the estimates need of its batch: each lane's sums, and whether its
        // state stayed finite.
        let run_task = |&(b, r): &(usize, usize)| {
            let gains =
                prepared.gains.as_deref().map(|g| &g[b * SIMULATE_LANES..][..batches[b].len()]);
            let mut batch = lane_batch(vehicle, batches[b], params.bounds, params.dt, gains);
            let mut feed = SharedRoad::new(&*params.road, params.seed, r, params.dt);
            let law = params.control;
            drive_one(&mut feed, &mut batch, law, params.scheme, burn_steps, Mode::STEP);
            drive_one(&mut feed, &mut batch, law, params.scheme, steps, Mode::ACCUMULATE);
            Ok((0..batch.len())
                .map(|l| (batch.sums(l), batch.state(l).iter().all(|v| v.is_finite())))
                .collect::<Vec<_>>())
        };
        let done: Vec<Vec<([f64; N_OUTPUTS], bool)>> = params
            .parallelism
            .install(|| tasks.par_iter().map(run_task).collect::<Result<_, SimError>>())??;
        let norm = 1.0 / (steps as f64 * params.road.reference_psd(params.dt));
        let mut out = Vec::with_capacity(points.len());
        for (b, pts) in batches.iter().enumerate() {
            for (l, &(ks, cs)) in pts.iter().enumerate() {
                let runs = &done[b * params.runs..(b + 1) * params.runs];
                if runs.iter().any(|lanes| !lanes[l].1) {
                    return Err(IntegratorError::BlowUp { ks, cs }.into());
                }
                let estimates = PerObjective::from_fn(&STUDY, |o| {
                    let k = o.output()?.index().expect("an accumulated output");
                    let per_run = runs.iter().map(|lanes| lanes[l].0[k] * norm).collect();
                    Some(ObjectiveEstimate::mean_of(per_run))
                });
                out.push(PointEstimate { ks, cs, estimates });
            }
        }
        Ok(SimInfo {
            points: out,
            burn_in: burn_steps as f64 * params.dt,
            burn_steps,
            steps,
            transient,
            scheme_bias,
        })
    }
}

impl CellJob for LawJob {
    fn steps(&self) -> (u64, u64) {
        (self.burn_steps, self.steps)
    }

    /// Every objective of the cells `pts`, calling `progress(lane_steps)` after each run,
    /// with the thread time this batch took (also added to the job's clocks).
    fn run(
        &self,
        pts: &[(f64, f64)],
        gains: Option<&[[f64; 5]]>,
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<(Vec<CellEstimate>, Timing), SimError> {
        let mut work = Work::new(self, pts, gains);
        let mut states: Vec<CellState> = pts.iter().map(|_| CellState::new(self)).collect();
        let all: Vec<usize> = (0..pts.len()).collect();
        for r in 0..self.params.runs {
            work.run(self, r, &all, &mut states, progress)?;
        }
        work.finish(self, states)
    }

    /// [`CellJob::run`] to `precision` (see [`Precision`]): each cell's runs until every
    /// targeted objective's 95 % half-width is within the target, or the most runs.
    /// `bias` holds each cell's computed bias of its estimates ([`crate::precision::Plan`]),
    /// which the half-width must leave room for.
    fn run_precise(
        &self,
        pts: &[(f64, f64)],
        gains: Option<&[[f64; 5]]>,
        bias: &[&PerObjective<f64>],
        precision: &Precision,
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<(Vec<CellEstimate>, Timing), SimError> {
        let work = Work::new(self, pts, gains);
        let states: Vec<CellState> = pts.iter().map(|_| CellState::new(self)).collect();
        let max = precision.max_runs.min(self.params.runs);
        let mut ctx = (work, states);
        sample(
            &mut ctx,
            pts.len(),
            precision,
            max,
            |(work, states), r, cells| work.run(self, r, cells, states, progress),
            |(work, states), i| {
                let t = Instant::now();
                let worst = self.worst_ratio(&states[i], pts[i], bias[i], precision);
                work.spectral.add(t);
                worst
            },
        )?;
        let (work, states) = ctx;
        work.finish(self, states)
    }

    fn shared_s(&self) -> f64 {
        self.timing().decimate_s
    }
}

/// One objective's value under a scheme against the exact one.
#[derive(Debug, Clone, Copy)]
struct Biased {
    objective: &'static str,
    scheme_value: f64,
    exact: f64,
    bias: f64,
}

/// Of `ms_disp` and `ms_acc`, the one with the larger relative bias of `scheme` at `dt`
/// for `car`; `None` where either cannot be solved (an unstable step, a car outside the
/// exact solution's range).
fn bias_at(car: &QuarterCar, scheme: Scheme, dt: f64) -> Option<Biased> {
    let exact = car.mean_squares().ok()?;
    let at = stationary::mean_squares(car, scheme, dt).ok()?;
    let of = |objective, scheme_value: f64, exact: f64| Biased {
        objective,
        scheme_value,
        exact,
        bias: scheme_value / exact - 1.0,
    };
    let (disp, acc) = (of("ms_disp", at.0, exact.0), of("ms_acc", at.1, exact.1));
    let worst = if acc.bias.abs() >= disp.bias.abs() { acc } else { disp };
    worst.bias.is_finite().then_some(worst)
}

/// The scheme's own bias at the point of `points` where it is largest, if above
/// [`WARN_SCHEME_BIAS`]: for the passive car on the white road, the spectral estimator's
/// (the scheme's exact long-run values are the discrete Lyapunov equation's); `None` for
/// other laws.
///
/// # Errors
/// A point's parameters that do not make a car.
pub(crate) fn worst_scheme_bias(
    vehicle: Vehicle,
    points: &[(f64, f64)],
    params: &SimParams,
) -> Result<Option<SchemeBias>, SimError> {
    if params.control != Control::Passive {
        return Ok(None);
    }
    let (scheme, dt) = (params.scheme, params.dt);
    let mut worst: Option<(QuarterCar, (f64, f64), Biased)> = None;
    for &(ks, cs) in points {
        let car = vehicle.at(ks, cs).build()?;
        if let Some(b) = bias_at(&car, scheme, dt)
            && worst.as_ref().is_none_or(|w| b.bias.abs() > w.2.bias.abs())
        {
            worst = Some((car, (ks, cs), b));
        }
    }
    let Some((car, (ks, cs), worst)) = worst else {
        return Ok(None);
    };
    if worst.bias.abs() <= WARN_SCHEME_BIAS {
        return Ok(None);
    }
    let good =
        |dt: f64| bias_at(&car, scheme, dt).is_some_and(|b| b.bias.abs() <= WARN_SCHEME_BIAS);
    // Halve to a step that does, bisect (in ln dt) to the edge, then the edge's two
    // significant digits, rounded down until they do.
    let mut lo = dt;
    while !good(lo) && lo > 1e-9 {
        lo /= 2.0;
    }
    let dt_within = if good(lo) {
        let mut hi = (2.0 * lo).min(dt);
        for _ in 0..30 {
            let mid = (lo * hi).sqrt();
            if good(mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let two_digits = |x: f64| format!("{x:.1e}").parse::<f64>().expect("a number");
        (0..100).map(|k| two_digits(lo * 0.97f64.powi(k))).find(|&x| good(x))
    } else {
        None
    };
    let Biased { objective, scheme_value, exact, bias } = worst;
    Ok(Some(SchemeBias { ks, cs, objective, scheme, dt, scheme_value, exact, bias, dt_within }))
}

/// Lanes per batch of a map's cells: a fixed function of the number of cells (not of the
/// threads), so that a map's work units are the same on every machine — up to eight chunks
/// of [`LANES`], about an eighth of the cells each.
pub fn batch_lanes(cells: usize) -> usize {
    cells.div_ceil(8).div_ceil(LANES).clamp(1, 8) * LANES
}

/// The factors `F(f) / B(f) · e^{−jwτ}` that turn a raw transfer estimate between the
/// decimated road and the kernel's triangular-average records into the car's response
/// (see the module docs), on the bins `k / (L dt_d)`, `k = 0..=L/2`: Welch segments of
/// `L` samples, or whole records of `L` samples, decimated by `design` from steps of `dt`.
pub fn decimation_correction(
    design: &DecimatorDesign,
    dt: f64,
    segment_len: usize,
) -> Vec<Complex64> {
    let d = design.factor() as f64;
    let tau = record_offset(design, dt);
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

/// The time `τ`, s, by which the decimated road lags the kernel's records, which
/// [`decimation_correction`] divides out as `e^{−jwτ}`: x output m is centred on step
/// (m+1)D − ½ of the recording, states taken before their step's road sample acts; z output
/// m is the road at step mD delayed by the decimator, and a held sample acts half a step
/// late: τ = (D − 1 + delay) dt. (A Welch segment's window then weighs the response at lag
/// `t` by its lag product at `t − τ`: see [`crate::precision::expected_transfers`].)
pub fn record_offset(design: &DecimatorDesign, dt: f64) -> f64 {
    (design.factor() as f64 - 1.0 + design.delay_input_samples()) * dt
}

/// A run's road decimated by `design`, the `samples` outputs aligned with the kernel's
/// records (which start after `burn_steps`, a multiple of the factor): `steps` is the
/// number of recorded steps, the road is drawn for `burn_steps + steps`.
fn decimated_road(
    mut feed: SharedRoad,
    design: &DecimatorDesign,
    burn_steps: u64,
    steps: u64,
    samples: usize,
) -> Vec<f64> {
    let mut dec = Decimator::new(design);
    let total = burn_steps + steps;
    let mut zd = Vec::with_capacity(total as usize / design.factor() + 1);
    for_each_block(&mut feed, total, |z| dec.process(z, &mut zd));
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

    /// The transfer estimates `H1`, `H2`, with `correction` from [`decimation_correction`]
    /// on these spectra's bins.
    ///
    /// # Errors
    /// When the spectra's bins are inconsistent.
    pub fn responses(&self, correction: &[Complex64]) -> Result<Responses, SimError> {
        let mut h1 = TransferEstimate::from_spectra(&self.zz, &self.zs, &self.ss)?;
        let mut h2 = TransferEstimate::from_spectra(&self.zz, &self.zu, &self.uu)?;
        for t in [&mut h1, &mut h2] {
            for (h, c) in t.h.iter_mut().zip(correction) {
                *h *= c;
            }
        }
        Ok(Responses { h1, h2, peaks: Default::default() })
    }
}

/// A peak search's range `(w_min, w_max)` and its result `(value, w)`.
type PeakFound = ((f64, f64), (f64, f64));

/// Estimated transfer functions from the road to the body (`H1`) and the wheel (`H2`),
/// read by the spectral objectives. A response's peak is searched once for the objectives
/// that share it (its value and its frequency).
#[derive(Debug, Clone)]
pub struct Responses {
    /// `x_s / z` with its coherence.
    pub h1: Transfer,
    /// `x_u / z` with its coherence.
    pub h2: Transfer,
    /// Per response: the search range asked and the peak found.
    peaks: [OnceCell<PeakFound>; 2],
}

impl Responses {
    fn base(&self, r: Response) -> &Transfer {
        if r.on_wheel() { &self.h2 } else { &self.h1 }
    }

    /// Mean coherence z → x_s over the band up to `w_max` (bins above DC).
    pub fn coherence(&self, w_max: f64) -> f64 {
        let h1 = &self.h1;
        let band: Vec<f64> = (1..h1.coherence.len())
            .filter(|&k| h1.w(k) <= w_max)
            .map(|k| h1.coherence[k])
            .collect();
        band.iter().sum::<f64>() / band.len().max(1) as f64
    }
}

impl ResponseEstimate for Responses {
    fn band_integral_sq(&self, r: Response, w_max: f64, dc: Option<f64>) -> f64 {
        self.base(r).band_integral_of(w_max, dc, |h| r.map(h).norm_sqr())
    }

    fn peak(&self, r: Response, w_min: f64, w_max: f64) -> (f64, f64) {
        // |·| as √(norm²): hypot's care for overflow costs more than the rest of the search.
        let search = || self.base(r).peak(w_min, w_max, |h| r.map(h).norm_sqr().sqrt());
        let (range, found) =
            *self.peaks[r.on_wheel() as usize].get_or_init(|| ((w_min, w_max), search()));
        if range == (w_min, w_max) { found } else { search() }
    }

    fn dw(&self, r: Response) -> f64 {
        self.base(r).dw
    }
}

/// What every batch of one law's cells shares: the settings, the records' plan, the
/// decimation correction and each run's decimated road (drawn and decimated once per run for
/// all batches), and where the threads' time went.
pub(crate) struct LawJob {
    vehicle: Vehicle,
    params: SimParams,
    plan: SpectralPlan,
    burn_steps: u64,
    steps: u64,
    samples: usize,
    segment_len: usize,
    correction: Vec<Complex64>,
    /// Each run's road through the anti-alias decimator, over the recorded window, made
    /// when a batch first needs it.
    roads: Vec<OnceLock<Vec<f64>>>,
    simulate: Clock,
    decimate: Clock,
    spectral: Clock,
}

impl LawJob {
    /// The shared part of one law's cells, `burn_in` as [`crate::prepare::prepare`] found it.
    pub(crate) fn new(
        vehicle: Vehicle,
        params: &SimParams,
        spec: &SpectralSpec,
        burn_in: f64,
    ) -> Result<Self, SimError> {
        let plan = spec.plan(params.dt)?;
        let burn_steps = plan.burn_steps(burn_in, params.dt);
        let (steps, samples, segment_len) = plan.records(params.duration, params.dt, "duration")?;
        let correction = decimation_correction(&plan.design, params.dt, segment_len);
        let decimate = Clock::default();
        let roads = (0..params.runs).map(|_| OnceLock::new()).collect();
        Ok(Self {
            vehicle,
            params: params.clone(),
            plan,
            burn_steps,
            steps,
            samples,
            segment_len,
            correction,
            roads,
            simulate: Clock::default(),
            decimate,
            spectral: Clock::default(),
        })
    }

    /// Run `r`'s decimated road (made on first use: the same bits whichever batch asks).
    fn road(&self, r: usize) -> &[f64] {
        self.roads[r].get_or_init(|| {
            let p = &self.params;
            self.decimate.time(|| {
                let feed = SharedRoad::new(&*p.road, p.seed, r, p.dt);
                decimated_road(feed, &self.plan.design, self.burn_steps, self.steps, self.samples)
            })
        })
    }

    /// Where the threads' time went so far.
    pub(crate) fn timing(&self) -> Timing {
        Timing {
            simulate_s: self.simulate.seconds(),
            decimate_s: self.decimate.seconds(),
            spectral_s: self.spectral.seconds(),
        }
    }

    /// The cells' estimates with this law's settings.
    pub(crate) fn info(&self, cells: Vec<CellEstimate>) -> CellsInfo {
        CellsInfo {
            cells,
            burn_in: self.burn_steps as f64 * self.params.dt,
            max_hz: self.plan.max_hz(),
            resolution_hz: 1.0 / (self.segment_len as f64 * self.plan.dt_d),
            burn_steps: self.burn_steps,
            steps: self.steps,
            timing: self.timing(),
        }
    }
}

impl LawJob {
    /// The largest ratio of Stein's half-width to what the target leaves it after the
    /// cell's computed `bias` ([`room`]) over the targeted objectives of
    /// a cell's runs so far (≤ 1: within the target).
    fn worst_ratio(
        &self,
        state: &CellState,
        (ks, cs): (f64, f64),
        bias: &PerObjective<f64>,
        precision: &Precision,
    ) -> Result<f64, SimError> {
        let w_max = self.plan.w_max();
        let all = state.pooled.as_ref().expect("runs ≥ 1").responses(&self.correction)?;
        let mut values = Vec::new();
        for (o, per_run) in state.per_run.iter().filter(|(o, _)| precision.objectives.covers(o)) {
            let value = if o.is_spectral() {
                spectral_value(o, &all, w_max, ks, cs)?
            } else {
                mean_se(per_run.iter().copied()).0
            };
            let b = bias.get(o).copied().unwrap_or(0.0);
            values.push(precision.half_width_of(per_run) / room(precision, value, b));
        }
        Ok(values.into_iter().fold(0.0, f64::max))
    }
}

/// One cell's runs so far: the pooled spectra and each objective's per-run values.
pub(crate) struct CellState {
    pooled: Option<RunSpectra>,
    per_run: PerObjective<Vec<f64>>,
}

impl CellState {
    fn new(job: &LawJob) -> Self {
        Self {
            pooled: None,
            per_run: PerObjective::from_fn(&STUDY, |_| Vec::with_capacity(job.params.runs)),
        }
    }
}

/// A batch's working memory: its lanes (re-pointed at the cells each run simulates, so
/// that chunks stay full), record buffers, and the thread time it took.
struct Work<'p> {
    pts: &'p [(f64, f64)],
    batch: LaneBatch,
    /// The cells the lanes hold now.
    lanes: Vec<usize>,
    /// Every point's feedback gains, for the laws that read them.
    gains: Option<&'p [[f64; 5]]>,
    records: Vec<(Vec<f64>, Vec<f64>)>,
    welch: Welch,
    simulate: Clock,
    spectral: Clock,
}

impl<'p> Work<'p> {
    /// The working memory of the cells `pts`, `gains[i]` the feedback gains at `pts[i]`.
    fn new(job: &LawJob, pts: &'p [(f64, f64)], gains: Option<&'p [[f64; 5]]>) -> Self {
        let p = &job.params;
        // One batch and one set of record buffers for every run: fresh ones cost growth
        // copies and page faults of tens of megabytes per run.
        let mut batch = lane_batch(job.vehicle, pts, p.bounds, p.dt, gains);
        batch.record_every(job.plan.decimation);
        batch.reserve_records((job.steps / job.plan.decimation as u64) as usize + 1);
        Self {
            pts,
            batch,
            lanes: (0..pts.len()).collect(),
            gains,
            records: Vec::new(),
            welch: Welch { segment_len: job.segment_len, ..Welch::default() },
            simulate: Clock::default(),
            spectral: Clock::default(),
        }
    }

    /// Run `r` of the cells `cells` (indices into the batch's points), added to their
    /// states.
    fn run(
        &mut self,
        job: &LawJob,
        r: usize,
        cells: &[usize],
        states: &mut [CellState],
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<(), SimError> {
        let p = &job.params;
        if self.lanes != cells {
            let pts: Vec<(f64, f64)> = cells.iter().map(|&i| self.pts[i]).collect();
            self.batch.repoint(&pts);
            if let Some(g) = self.gains {
                self.batch.set_gains(&cells.iter().map(|&i| g[i]).collect::<Vec<_>>());
            }
            self.lanes = cells.to_vec();
        }
        let dt_d = job.plan.dt_d;
        let w_max = job.plan.w_max();
        let norm = 1.0 / (job.steps as f64 * p.road.reference_psd(p.dt));
        self.batch.reset();
        let mut feed = SharedRoad::new(&*p.road, p.seed, r, p.dt);
        let t_simulate = Instant::now();
        drive_one(&mut feed, &mut self.batch, p.control, p.scheme, job.burn_steps, Mode::STEP);
        drive_one(&mut feed, &mut self.batch, p.control, p.scheme, job.steps, Mode::RECORD);
        self.simulate.add(t_simulate);
        progress((job.burn_steps + job.steps) * cells.len() as u64);
        let z = job.road(r);
        let t_spectral = Instant::now();
        let batch = &mut self.batch;
        batch.take_records_into(&mut self.records);
        if let Some(l) = batch.first_non_finite() {
            let (ks, cs) = self.pts[cells[l]];
            return Err(IntegratorError::BlowUp { ks, cs }.into());
        }
        let lanes: Vec<(&[f64], &[f64])> =
            self.records.iter().map(|(xs, xu)| (&xs[..job.samples], &xu[..job.samples])).collect();
        let spectra = RunSpectra::many(&self.welch, z, &lanes, dt_d)?;
        for ((l, &i), run_pool) in cells.iter().enumerate().zip(spectra) {
            let (ks, cs) = self.pts[i];
            let responses = run_pool.responses(&job.correction)?;
            let sums = batch.sums(l);
            let state = &mut states[i];
            for (o, values) in state.per_run.iter_mut() {
                let v = match o.output() {
                    Some(q) => sums[q.index().expect("an accumulated output")] * norm,
                    None => spectral_value(o, &responses, w_max, ks, cs)?,
                };
                values.push(v);
            }
            match &mut state.pooled {
                None => state.pooled = Some(run_pool),
                Some(acc) => acc.accumulate(&run_pool)?,
            }
        }
        self.spectral.add(t_spectral);
        Ok(())
    }

    /// The cells' estimates from their runs, with the thread time this batch took (also
    /// added to the job's clocks).
    fn finish(
        self,
        job: &LawJob,
        states: Vec<CellState>,
    ) -> Result<(Vec<CellEstimate>, Timing), SimError> {
        let t_spectral = Instant::now();
        let w_max = job.plan.w_max();
        let mut out = Vec::with_capacity(self.pts.len());
        for (&(ks, cs), state) in self.pts.iter().zip(states) {
            let all = state.pooled.as_ref().expect("runs ≥ 2").responses(&job.correction)?;
            let mut runs = state.per_run.into_iter();
            let objectives = PerObjective::try_from_fn(&STUDY, |o| {
                let per_run = runs.next().expect("one series per objective").1;
                Ok::<_, SimError>(if o.is_spectral() {
                    let value = spectral_value(o, &all, w_max, ks, cs)?;
                    ObjectiveEstimate { value, se: mean_se(per_run.iter().copied()).1, per_run }
                } else {
                    ObjectiveEstimate::mean_of(per_run)
                })
            })?;
            out.push(CellEstimate { ks, cs, objectives, coherence: Some(all.coherence(w_max)) });
        }
        self.spectral.add(t_spectral);
        let (simulate_s, spectral_s) = (self.simulate.seconds(), self.spectral.seconds());
        job.simulate.add_seconds(simulate_s);
        job.spectral.add_seconds(spectral_s);
        Ok((out, Timing { simulate_s, decimate_s: 0.0, spectral_s }))
    }
}

/// A spectral objective's value, a blow-up (naming the point) when it is not finite.
fn spectral_value(
    o: &Objective,
    responses: &Responses,
    w_max: f64,
    ks: f64,
    cs: f64,
) -> Result<f64, SimError> {
    let v = o.spectral_value(responses, w_max).expect("a spectral objective");
    if v.is_finite() { Ok(v) } else { Err(IntegratorError::BlowUp { ks, cs }.into()) }
}
