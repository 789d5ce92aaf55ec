//! Every objective of the physical ride study (MISSION §10) at some cells from one pass
//! over the roads: the kernel's time-domain sums of the body acceleration, the suspension
//! travel and the tyre deflection, and the ISO 2631-1 Wk-weighted body acceleration from
//! records.
//!
//! The weighted acceleration: the kernel records triangular averages `X_m` of `x_s` over
//! `2D` steps, one every `D` steps (`D` the largest whole factor keeping [`RECORD_HZ`]),
//! from the start of each run. Their second differences `(X_{m+1} − 2 X_m + X_{m−1}) / T²`
//! (`T = D dt`) are the body acceleration smoothed by the same triangle (for Euler exactly:
//! the step-level second difference of `x_s` is `dt² a_s`), response
//! `B_D(f) B_{D+1}(f) sinc²(π f T)`. They go through the digital Wk filter
//! (`ridemap_spectral::DigitalWeighting`) from the start of the run, so that its own
//! start-up has died out within the burn-in, and the squares of its output after the
//! burn-in are averaged. The two approximations together bias a_w² by about −0.1 % for
//! passenger cars at 1 kHz (the test below computes it by quadrature; at 500 Hz it would
//! be −0.4 %). The chunks' lanes are filtered side by side, records taken from the batch
//! every [`CHUNK`] steps, so memory does not grow with the run.
//!
//! Tasks are batches of lanes; a task runs its roads in order, so the bits do not depend
//! on the thread count.

use std::time::Instant;

use rayon::prelude::*;
use ridemap_integrators::outputs::{BODY_ACCELERATION, TRAVEL, TYRE_DEFLECTION};
use ridemap_integrators::{IntegratorError, LANES, Mode, OutputSet, QuadraticOutput};
use ridemap_roads::RoadModel;
use ridemap_spectral::{DigitalWeighting, Weighting, WeightingState};

use crate::drive::{BLOCK, SharedRoad, drive_one, lane_batch};
use crate::error::{SimError, invalid};
use crate::estimator::{
    CellEstimate, CellEstimator, CellJob, PointEstimate, SIMULATE_LANES, SimInfo, Timing,
};
use crate::objectives::{
    ACC_W_RMS, Estimand, Family, Objective, PHYSICAL, PerObjective, Scale, TYRE_LOAD_RMS,
    lift_off_estimate, rms_estimate, sag,
};
use crate::prepare::{Prepared, check_transient};
use crate::sampling::sample;
use crate::spec::{MapSpec, Precision, SimParams, SpectralSpec, Vehicle};
use crate::stats::ObjectiveEstimate;

/// The lowest rate of the `x_s` records the weighted acceleration is computed from, Hz.
pub const RECORD_HZ: f64 = 1000.0;

/// The lowest record rate the digital Wk filter is accurate at, Hz: four times its 100 Hz
/// band limit.
pub const MIN_RECORD_HZ: f64 = 400.0;

/// The shortest run on a physical road, s: a few seconds of weighted records after the Wk
/// filter's start-up.
pub const MIN_DURATION: f64 = 10.0;

/// Steps between takes of the records (a whole number of road blocks).
pub const CHUNK: u64 = 20 * BLOCK as u64;

/// The records' decimation at time step `dt`: the largest whole factor keeping
/// [`RECORD_HZ`], at least 1.
///
/// # Errors
/// [`SimError::InvalidSetting`] naming `dt` when even every step is recorded below
/// [`MIN_RECORD_HZ`].
pub fn record_factor(dt: f64) -> Result<usize, SimError> {
    if !(dt.is_finite() && dt > 0.0 && dt <= 1.0 / MIN_RECORD_HZ) {
        return Err(invalid(
            "dt",
            dt,
            format!(
                "must be in (0, {}] s on a physical road, so that the Wk-weighted acceleration \
                 is filtered at ≥ {MIN_RECORD_HZ} Hz",
                1.0 / MIN_RECORD_HZ
            ),
        ));
    }
    let exact = 1.0 / (dt * RECORD_HZ);
    let d =
        if (exact - exact.round()).abs() <= 1e-9 * exact { exact.round() } else { exact.floor() };
    Ok((d as usize).max(1))
}

/// A burn-in of `seconds` in steps of `dt`, rounded up to whole record blocks.
pub fn burn_steps(seconds: f64, dt: f64, factor: usize) -> u64 {
    let d = factor as u64;
    ((seconds / dt).round() as u64).div_ceil(d) * d
}

/// The accumulated steps of a run of `duration` s: whole record blocks.
pub fn run_steps(duration: f64, dt: f64, factor: usize) -> u64 {
    let d = factor as u64;
    ((duration / dt).round() as u64) / d * d
}

/// How long the Wk filter takes to forget its start from rest: its slowest pole's share of
/// a stationary covariance down to `rel_tol`, s.
pub fn weighting_settling(rel_tol: f64) -> f64 {
    // The 0.4 Hz Butterworth high-pass is the slowest section: poles at real part
    // −ω₁ / √2 (its Q is 1/√2).
    let sigma = 2.0 * std::f64::consts::PI * 0.4 / std::f64::consts::SQRT_2;
    (1.0 / rel_tol).ln() / (2.0 * sigma)
}

/// How long a road's shaping filter takes from rest to a stationary covariance within
/// `rel_tol`, s: `ln(1/tol) / (2α)` for its slowest pole `α` (the filters' `A` are
/// triangular: their poles are the diagonal; 0 for a filter without states, and pure
/// integrators, which in the car's relative coordinates need no settling, are skipped).
pub fn road_settling(road: &dyn RoadModel, rel_tol: f64) -> f64 {
    let f = road.continuous();
    let n = f.states();
    (0..n)
        .map(|i| f.a[i * n + i])
        .filter(|&a| a < 0.0)
        .map(|a| (1.0 / rel_tol).ln() / (2.0 * -a))
        .fold(0.0, f64::max)
}

/// The shortest run of a precision-targeted cell on a physical road, s: shorter runs' mean
/// squares are too skewed for a first stage of a few runs to judge their spread (measured,
/// class C at 80 km/h: 18.75 s runs' intervals covered 91.1 %, 75 s runs' 97.7 %).
pub const PHYSICAL_MIN_RUN: f64 = 60.0;

/// The physical road's cell estimator (MISSION §10): every physical objective from one
/// time-domain pass (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PhysicalEstimator;

/// A run of `duration` s (the setting `field`) long enough for the weighted records.
fn check_min_duration(duration: f64, field: &str) -> Result<(), SimError> {
    if duration < MIN_DURATION {
        return Err(invalid(
            field,
            duration,
            format!("must be ≥ {MIN_DURATION} s on a physical road"),
        ));
    }
    Ok(())
}

impl CellEstimator for PhysicalEstimator {
    fn family(&self) -> Family {
        Family::Physical
    }

    fn check_applies(&self, _: &[(&str, String)], _: &str, _: &str) -> Result<(), SimError> {
        // Its roads read every road setting, its objectives every constraint.
        Ok(())
    }

    fn heading(&self, road: &dyn RoadModel, exact: bool) -> String {
        let values = if exact {
            "Exact (state space of the car, the road filter and the Wk filter + Lyapunov); RMS \
             values in SI units."
        } else {
            "RMS values in SI units, ± one standard error over runs."
        };
        format!("Road: {}.\n{values}\n\n", road.describe())
    }

    fn spectral(&self) -> bool {
        false
    }

    fn pair(&self) -> (&'static Objective, &'static Objective) {
        (&ACC_W_RMS, &TYRE_LOAD_RMS)
    }

    fn settling(&self, road: &dyn RoadModel) -> Option<f64> {
        Some(road_settling(road, 1e-3).max(weighting_settling(1e-3)))
    }

    fn check_dt(&self, dt: f64, _: &SpectralSpec) -> Result<(), SimError> {
        record_factor(dt).map(|_| ())
    }

    fn check_duration(
        &self,
        _: f64,
        duration: f64,
        _: &SpectralSpec,
        field: &str,
    ) -> Result<(), SimError> {
        // The weighted acceleration needs a few seconds of records after its filter's
        // start-up: at least 10 s per run.
        check_min_duration(duration, field)
    }

    fn steps(
        &self,
        dt: f64,
        duration: f64,
        burn_in: f64,
        _: &SpectralSpec,
    ) -> Result<(u64, u64), SimError> {
        let f = record_factor(dt)?;
        Ok((burn_steps(burn_in, dt, f), run_steps(duration, dt, f)))
    }

    fn band(&self, _: f64, _: f64, _: &SpectralSpec) -> Result<Option<(f64, f64)>, SimError> {
        Ok(None)
    }

    fn precision_needs(
        &self,
        road: &dyn RoadModel,
        settle: f64,
        _: f64,
        _: &Precision,
    ) -> (f64, f64) {
        // Time-domain objectives only: no resolution to hold, but the road's and the Wk
        // filter's start-up too, and runs at least as long as the burn-in they pay.
        let settle = settle.max(road_settling(road, 1e-3)).max(weighting_settling(1e-3));
        (settle.max(PHYSICAL_MIN_RUN), settle)
    }

    fn classes(&self, _: f64, duration: f64, _: &SpectralSpec) -> Result<Vec<f64>, SimError> {
        let mut out = vec![duration];
        loop {
            let next = out.last().expect("one class") / 2.0;
            if next < MIN_DURATION {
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
        // Per thread, one chunk's records of a batch, taken into per-lane vectors.
        let f = record_factor(spec.dt)? as f64;
        let records = 2.0 * lanes * 2.0 * (CHUNK as f64 / f + 1.0) * 8.0;
        Ok(threads * records + values)
    }

    fn simulate_memory(&self, lanes: usize) -> f64 {
        // Per task (one per thread at a time), one chunk's records of its lanes, twice
        // (the batch's and the lanes' copies).
        let records = CHUNK as f64 / 2.0;
        rayon::current_num_threads() as f64 * lanes as f64 * 4.0 * records * 8.0
    }

    fn job(
        &self,
        vehicle: Vehicle,
        params: &SimParams,
        _: &SpectralSpec,
        burn_in: f64,
    ) -> Result<Box<dyn CellJob>, SimError> {
        Ok(Box::new(PhysicalJob::new(vehicle, params, burn_in)?))
    }

    fn simulate(
        &self,
        vehicle: Vehicle,
        points: &[(f64, f64)],
        params: &SimParams,
        prepared: &Prepared,
    ) -> Result<SimInfo, SimError> {
        check_min_duration(params.duration, "duration")?;
        let job = PhysicalJob::new(vehicle, params, prepared.burn_in)?;
        let (burn_steps, steps) = job.steps();
        let transient = check_transient(
            vehicle,
            points,
            params,
            self.outputs(),
            burn_steps,
            steps,
            "duration",
        )?;
        let batches: Vec<&[(f64, f64)]> = points.chunks(SIMULATE_LANES).collect();
        let tasks: Vec<(usize, usize)> =
            (0..batches.len()).flat_map(|b| (0..params.runs).map(move |r| (b, r))).collect();
        let done: Vec<Result<Vec<PhysicalRun>, SimError>> = params.parallelism.install(|| {
            tasks
                .par_iter()
                .map(|&(b, r)| {
                    let gains = prepared
                        .gains
                        .as_deref()
                        .map(|g| &g[b * SIMULATE_LANES..][..batches[b].len()]);
                    job.run_one(batches[b], gains, r).map(|(ms, _)| ms)
                })
                .collect()
        })?;
        let done: Vec<Vec<PhysicalRun>> = done.into_iter().collect::<Result<_, _>>()?;
        let mut out = Vec::with_capacity(points.len());
        for (b, pts) in batches.iter().enumerate() {
            let runs = &done[b * params.runs..(b + 1) * params.runs];
            for c in job.cells(pts, runs)? {
                let estimates =
                    PerObjective::from_fn(c.objectives.set(), |o| Some(c.get(o).clone()));
                out.push(PointEstimate { ks: c.ks, cs: c.cs, estimates });
            }
        }
        Ok(SimInfo {
            points: out,
            burn_in: burn_steps as f64 * params.dt,
            burn_steps,
            steps,
            transient,
            scheme_bias: None,
        })
    }
}

impl CellJob for PhysicalJob {
    fn steps(&self) -> (u64, u64) {
        PhysicalJob::steps(self)
    }

    /// Every physical objective of the cells `pts`, calling `progress(lane_steps)` after
    /// each run, with the thread time this batch took.
    fn run(
        &self,
        pts: &[(f64, f64)],
        gains: Option<&[[f64; 5]]>,
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<(Vec<CellEstimate>, Timing), SimError> {
        let mut timing = Timing::default();
        let mut runs = Vec::with_capacity(self.params.runs);
        for r in 0..self.params.runs {
            let (ms, t) = self.run_one(pts, gains, r)?;
            timing.simulate_s += t.simulate_s;
            timing.spectral_s += t.spectral_s;
            progress((self.burn_steps + self.steps) * pts.len() as u64);
            runs.push(ms);
        }
        Ok((self.cells(pts, &runs)?, timing))
    }

    /// [`CellJob::run`] to `precision` (see [`Precision`]): each cell's runs until
    /// every targeted objective's half-width is within the target, or the most runs; the
    /// runs go one road at a time over the cells still short (full chunks).
    fn run_precise(
        &self,
        pts: &[(f64, f64)],
        gains: Option<&[[f64; 5]]>,
        _: &[&PerObjective<f64>],
        precision: &Precision,
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<(Vec<CellEstimate>, Timing), SimError> {
        let runs: Vec<Vec<PhysicalRun>> = pts.iter().map(|_| Vec::new()).collect();
        let max = precision.max_runs.min(self.params.runs);
        let one = |i: usize, runs: &[PhysicalRun]| -> Result<CellEstimate, SimError> {
            let per: Vec<Vec<PhysicalRun>> = runs.iter().map(|m| vec![*m]).collect();
            Ok(self.cells(&[pts[i]], &per)?.remove(0))
        };
        let mut ctx = (runs, Timing::default());
        sample(
            &mut ctx,
            pts.len(),
            precision,
            max,
            |(runs, timing), r, active| {
                let cells: Vec<(f64, f64)> = active.iter().map(|&i| pts[i]).collect();
                let gains = gains.map(|g| active.iter().map(|&i| g[i]).collect::<Vec<_>>());
                let (ms, t) = self.run_one(&cells, gains.as_deref(), r)?;
                timing.simulate_s += t.simulate_s;
                timing.spectral_s += t.spectral_s;
                progress((self.burn_steps + self.steps) * cells.len() as u64);
                for (&i, m) in active.iter().zip(ms) {
                    runs[i].push(m);
                }
                Ok(())
            },
            |(runs, _), i| {
                let est = one(i, &runs[i])?;
                Ok(precision
                    .worst_ratio(est.objectives.iter().map(|(o, e)| (o, e.value, &e.per_run[..]))))
            },
        )?;
        let (runs, timing) = ctx;
        let out = (0..pts.len()).map(|i| one(i, &runs[i])).collect::<Result<Vec<_>, _>>()?;
        Ok((out, timing))
    }

    fn shared_s(&self) -> f64 {
        0.0
    }
}

/// One chunk's weighted-acceleration pipeline, its [`LANES`] lanes side by side: the
/// lanes' filters are independent, so stepping them together hides each one's latency.
#[derive(Debug, Clone)]
struct ChunkWeighting {
    /// The last two records, `X_{m−1}`, `X_m`, per lane.
    last: [[f64; LANES]; 2],
    /// Records seen this run.
    seen: u64,
    filters: [WeightingState; LANES],
    sums: [f64; LANES],
    count: u64,
}

impl ChunkWeighting {
    fn new(w: &DigitalWeighting) -> Self {
        Self {
            last: [[0.0; LANES]; 2],
            seen: 0,
            filters: [w.state(); LANES],
            sums: [0.0; LANES],
            count: 0,
        }
    }

    /// Feeds record row `X_m` (`m = self.seen`): the accelerations at record `m − 1` go
    /// through the filters, their squares accumulated when that record is at or past
    /// `first`.
    #[inline]
    fn push(&mut self, x: &[f64; LANES], w: &DigitalWeighting, inv_t2: f64, first: u64) {
        if self.seen >= 2 {
            let accumulate = self.seen > first;
            for l in 0..LANES {
                let a = (x[l] - 2.0 * self.last[1][l] + self.last[0][l]) * inv_t2;
                let y = self.filters[l].process(w, a);
                if accumulate {
                    self.sums[l] += y * y;
                }
            }
            self.count += u64::from(accumulate);
        }
        self.last = [self.last[1], *x];
        self.seen += 1;
    }
}

/// One run's mean squares at one cell: what [`PhysicalJob::run_one`] gives per lane and
/// [`PhysicalJob::cells`] turns into the physical objectives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhysicalRun {
    /// `E[a_s²]`, the body acceleration's (the kernel's sums), (m/s²)².
    pub body_acceleration: f64,
    /// `E[(x_s − x_u)²]`, the suspension travel's, m².
    pub travel: f64,
    /// `E[(x_u − z)²]`, the tyre deflection's, m².
    pub tyre_deflection: f64,
    /// `E[a_w²]`, the Wk-weighted body acceleration's (from the records), (m/s²)².
    pub weighted_acceleration: f64,
}

impl PhysicalRun {
    /// The mean square of a kernel output this run accumulated, if it did.
    pub fn mean_square(&self, output: QuadraticOutput) -> Option<f64> {
        [
            (BODY_ACCELERATION, self.body_acceleration),
            (TRAVEL, self.travel),
            (TYRE_DEFLECTION, self.tyre_deflection),
        ]
        .into_iter()
        .find_map(|(o, ms)| (o == output).then_some(ms))
    }

    fn is_finite(&self) -> bool {
        [self.body_acceleration, self.travel, self.tyre_deflection, self.weighted_acceleration]
            .iter()
            .all(|v| v.is_finite())
    }
}

/// What every batch of one law's cells on a physical road shares.
#[derive(Debug)]
pub(crate) struct PhysicalJob {
    vehicle: Vehicle,
    params: SimParams,
    factor: usize,
    burn_steps: u64,
    steps: u64,
    weighting: DigitalWeighting,
}

impl PhysicalJob {
    /// The shared part of one law's cells, `burn_in` (s) as `prepare::prepare` found it.
    pub(crate) fn new(
        vehicle: Vehicle,
        params: &SimParams,
        burn_in: f64,
    ) -> Result<Self, SimError> {
        let factor = record_factor(params.dt)?;
        let fs = 1.0 / (factor as f64 * params.dt);
        let weighting = Weighting::wk().digital(fs).map_err(|e| {
            invalid("dt", params.dt, format!("must give records the Wk filter can take: {e}"))
        })?;
        Ok(Self {
            vehicle,
            params: params.clone(),
            factor,
            burn_steps: burn_steps(burn_in, params.dt, factor),
            steps: run_steps(params.duration, params.dt, factor),
            weighting,
        })
    }

    /// Burn-in steps and accumulated steps per run.
    pub(crate) fn steps(&self) -> (u64, u64) {
        (self.burn_steps, self.steps)
    }

    /// Run `r` of the cells `pts` (`gains[i]` the feedback gains at `pts[i]`): per lane the
    /// mean squares of `a_s`, travel, tyre deflection (the kernel's sums) and `a_w` (the
    /// weighted records), with the thread time.
    ///
    /// # Errors
    /// A blow-up, naming the first point whose state or mean squares are not finite.
    pub(crate) fn run_one(
        &self,
        pts: &[(f64, f64)],
        gains: Option<&[[f64; 5]]>,
        r: usize,
    ) -> Result<(Vec<PhysicalRun>, Timing), SimError> {
        let p = &self.params;
        let (mut simulate_s, mut weighting_s) = (0.0, 0.0);
        let mut batch = lane_batch(self.vehicle, pts, p.bounds, p.dt, gains);
        batch.set_outputs(OutputSet::Physical);
        batch.record_every(self.factor);
        batch.reserve_records((CHUNK / self.factor as u64) as usize + 1);
        let t = self.factor as f64 * p.dt;
        let inv_t2 = 1.0 / (t * t);
        let first = self.burn_steps / self.factor as u64;
        let mut chunks = vec![ChunkWeighting::new(&self.weighting); pts.len().div_ceil(LANES)];
        let mut feed = SharedRoad::new(&*p.road, p.seed, r, p.dt);
        let record_only = Mode { accumulate: false, record: true };
        for (total, mode) in [(self.burn_steps, record_only), (self.steps, Mode::RECORD)] {
            let mut left = total;
            while left > 0 {
                let n = left.min(CHUNK);
                let t0 = Instant::now();
                drive_one(&mut feed, &mut batch, p.control, p.scheme, n, mode);
                simulate_s += t0.elapsed().as_secs_f64();
                let t0 = Instant::now();
                batch.drain_body_records(|c, row| {
                    chunks[c].push(row, &self.weighting, inv_t2, first);
                });
                weighting_s += t0.elapsed().as_secs_f64();
                left -= n;
            }
        }
        let mut out = Vec::with_capacity(pts.len());
        let accumulated = |q: QuadraticOutput| q.index().expect("an accumulated output");
        let (acc, travel, tyre) =
            (accumulated(BODY_ACCELERATION), accumulated(TRAVEL), accumulated(TYRE_DEFLECTION));
        for l in 0..pts.len() {
            let sums = batch.sums(l);
            let per_step = self.steps as f64;
            let chunk = &chunks[l / LANES];
            let ms = PhysicalRun {
                body_acceleration: sums[acc] / per_step,
                travel: sums[travel] / per_step,
                tyre_deflection: sums[tyre] / per_step,
                weighted_acceleration: chunk.sums[l % LANES] / chunk.count.max(1) as f64,
            };
            if !ms.is_finite() || !batch.state(l).iter().all(|v| v.is_finite()) {
                let (ks, cs) = pts[l];
                return Err(IntegratorError::BlowUp { ks, cs }.into());
            }
            out.push(ms);
        }
        Ok((out, Timing { simulate_s, decimate_s: 0.0, spectral_s: weighting_s }))
    }

    /// The cells' estimates from every run's mean squares (`runs[r][lane]`, as
    /// [`PhysicalJob::run_one`] returns them).
    ///
    /// # Errors
    /// A parameter the model refuses.
    pub(crate) fn cells(
        &self,
        pts: &[(f64, f64)],
        runs: &[Vec<PhysicalRun>],
    ) -> Result<Vec<CellEstimate>, SimError> {
        let mut out = Vec::with_capacity(pts.len());
        for (l, &(ks, cs)) in pts.iter().enumerate() {
            let car = self.vehicle.at(ks, cs).build()?;
            let series = |ms: fn(&PhysicalRun) -> f64| -> Vec<f64> {
                runs.iter().map(|r| ms(&r[l])).collect()
            };
            let tyre = rms_estimate(&series(|r| r.tyre_deflection), Scale::TyreLoad.factor(&car));
            let objectives = PerObjective::try_from_fn(&PHYSICAL, |o| match o.estimand {
                Estimand::Rms { output, scale } => {
                    let per_run = runs
                        .iter()
                        .map(|r| r[l].mean_square(output).ok_or_else(|| not_estimated(o)))
                        .collect::<Result<Vec<f64>, SimError>>()?;
                    Ok(rms_estimate(&per_run, scale.factor(&car)))
                }
                Estimand::WeightedRms => {
                    Ok(rms_estimate(&series(|r| r.weighted_acceleration), 1.0))
                }
                Estimand::LiftOff => Ok(lift_off_estimate(&tyre)),
                Estimand::Sag => {
                    let v = sag(&car);
                    Ok(ObjectiveEstimate { value: v, se: 0.0, per_run: vec![v; runs.len()] })
                }
                Estimand::MeanSquare(_)
                | Estimand::BandIntegralSq { .. }
                | Estimand::PeakValue { .. }
                | Estimand::PeakHz { .. } => Err(not_estimated(o)),
            })?;
            out.push(CellEstimate { ks, cs, objectives, coherence: None });
        }
        Ok(out)
    }
}

/// The error for an objective of the physical set that the time-domain pass does not
/// estimate (a registry entry without its estimator).
fn not_estimated(o: &Objective) -> SimError {
    invalid(
        "objective",
        o.name,
        "must be one the physical road's time-domain pass estimates (the RMS of the body \
         acceleration, travel or tyre deflection, the Wk-weighted acceleration, lift-off, sag)",
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use ridemap_model::QuarterCar;
    use std::f64::consts::PI;

    /// `|estimated a_w / true a_w|²` at `hz`: the records' triangle `B_D B_{D+1}`, the second
    /// difference's `sinc²(π f T)` and the digital filter against the continuous Wk.
    fn pipeline_gain(hz: f64, dt: f64, factor: usize, w: &DigitalWeighting) -> f64 {
        let boxcar = |n: f64| {
            let x = PI * hz * dt;
            (x * n).sin() / (n * x.sin())
        };
        let d = factor as f64;
        let t = d * dt;
        let u = PI * hz * t;
        let records = boxcar(d) * boxcar(d + 1.0) * (u.sin() / u).powi(2);
        (records * w.response(hz).norm() / Weighting::wk().magnitude(hz)).powi(2)
    }

    /// The weighted acceleration's estimator is biased by the records and the digital
    /// filter by under 0.2 % in a_w² for passenger cars on a class C road at 80 km/h
    /// (dt = 1e-4 s: records at 1 kHz): `∫ gain · |Wk|² S_a df / ∫ |Wk|² S_a df − 1` by
    /// quadrature, `S_a` the continuous car's acceleration spectrum on the road.
    #[test]
    fn the_weighted_acceleration_pipeline_is_nearly_unbiased() {
        for dt in [1e-4, 2e-4] {
            let factor = record_factor(dt).unwrap();
            let w = Weighting::wk().digital(1.0 / (factor as f64 * dt)).unwrap();
            for (ks, cs) in [(2e4, 1500.0), (1e4, 800.0), (6e4, 4000.0)] {
                let car = QuarterCar::new(ks, cs).unwrap();
                let (mut num, mut den) = (0.0, 0.0);
                let n = 200_000;
                for i in 0..n {
                    // Log-spaced to the records' Nyquist frequency.
                    let hz = 0.01
                        * (0.5 / (factor as f64 * dt) / 0.01f64).powf((i as f64 + 0.5) / n as f64);
                    let om = 2.0 * PI * hz;
                    let s =
                        Weighting::wk().magnitude(hz).powi(2) * (om * car.h1(om)).norm_sqr() * hz;
                    num += pipeline_gain(hz, dt, factor, &w) * s;
                    den += s;
                }
                let bias = num / den - 1.0;
                eprintln!("dt {dt}: ({ks}, {cs}) a_w² bias {bias:+.2e}");
                assert!(bias.abs() < 2e-3, "({ks}, {cs}): {bias}");
            }
        }
    }
}
