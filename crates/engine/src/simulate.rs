//! Time-domain estimates at some points: grid points as lanes over shared roads, runs in
//! parallel, the mean squares of the registry's time-domain objectives with standard
//! errors over runs.

use rayon::prelude::*;
use ridemap_integrators::{IntegratorError, LANES, LaneBatch, Mode, stability};

use crate::drive::{SharedRoad, drive};
use crate::error::SimError;
use crate::objectives::{Objective, PerObjective};
use crate::spec::{BurnIn, SimParams, Vehicle};

/// A value and its standard error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The value.
    pub value: f64,
    /// Its standard error.
    pub se: f64,
}

/// An estimate with its standard error over runs, and the runs' own values.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectiveEstimate {
    /// The value (from spectra pooled over all runs for spectral objectives; the mean
    /// over runs for mean squares).
    pub value: f64,
    /// Standard error: sd of the per-run values / √runs (after the control variate, that of
    /// the corrected values, for the degrees of freedom the fit leaves).
    pub se: f64,
    /// Each run's value, in run order: run `r` of every cell and law saw the same road,
    /// so ratios between them are paired comparisons.
    pub per_run: Vec<f64>,
}

impl ObjectiveEstimate {
    /// The value and its standard error.
    pub fn estimate(&self) -> Estimate {
        Estimate { value: self.value, se: self.se }
    }

    /// The mean of `per_run` with its standard error.
    pub fn mean_of(per_run: Vec<f64>) -> Self {
        let (value, se) = mean_se(per_run.iter().copied());
        Self { value, se, per_run }
    }
}

/// Time-domain estimates at one grid point.
#[derive(Debug, Clone, PartialEq)]
pub struct PointEstimate {
    /// Suspension stiffness, N/m.
    pub ks: f64,
    /// Nominal damping, N·s/m.
    pub cs: f64,
    /// Every time-domain objective of the registry (`None` for the spectral ones).
    pub estimates: PerObjective<Option<ObjectiveEstimate>>,
}

impl PointEstimate {
    /// The estimate of `o`, if it is a time-domain objective.
    pub fn get(&self, o: &Objective) -> Option<&ObjectiveEstimate> {
        self.estimates[o].as_ref()
    }
}

/// The result of [`simulate`].
#[derive(Debug, Clone, PartialEq)]
pub struct SimInfo {
    /// One estimate per requested point, in order.
    pub points: Vec<PointEstimate>,
    /// Burn-in used, s.
    pub burn_in: f64,
    /// Burn-in steps per run.
    pub burn_steps: u64,
    /// Accumulated steps per run.
    pub steps: u64,
}

/// Lanes per task of [`simulate`].
const BATCH_LANES: usize = 8 * LANES;

/// Checks the settings and every point's stability (before any work) and returns the
/// burn-in in seconds: the fixed one, or for [`BurnIn::Auto`] the longest settling time
/// over the points (covariance within 1e-3 of stationary), at most 10 % of the duration.
///
/// # Errors
/// Invalid settings or parameters; an unstable scheme at a point.
pub fn prepare(
    vehicle: Vehicle,
    points: &[(f64, f64)],
    params: &SimParams,
) -> Result<f64, SimError> {
    params.validate()?;
    let mut settle: f64 = 0.0;
    for &(ks, cs) in points {
        let c = vehicle.at(ks, cs).build()?;
        stability::check(&c, params.control, params.bounds, params.scheme, params.dt)?;
        if params.burn_in == BurnIn::Auto {
            settle = settle.max(c.settling_time(1e-3, 0.5, 0.1 * params.duration)?);
        }
    }
    Ok(match params.burn_in {
        BurnIn::Seconds(b) => b,
        BurnIn::Auto => settle,
    })
}

/// Simulates every point `(k_s, c_s)` of `vehicle` over `params.runs` roads and returns
/// the time-domain estimates, on `params.parallelism`'s threads.
///
/// # Errors
/// Invalid settings or parameters; an unstable scheme at a point (checked before any
/// work); a non-finite state after a run (naming the point).
pub fn simulate(
    vehicle: Vehicle,
    points: &[(f64, f64)],
    params: &SimParams,
) -> Result<SimInfo, SimError> {
    let burn_in = prepare(vehicle, points, params)?;
    let burn_steps = (burn_in / params.dt).round() as u64;
    let steps = (params.duration / params.dt).round() as u64;
    let batches: Vec<&[(f64, f64)]> = points.chunks(BATCH_LANES).collect();
    let tasks: Vec<(usize, usize)> =
        (0..batches.len()).flat_map(|b| (0..params.runs).map(move |r| (b, r))).collect();
    let run_task = |&(b, r): &(usize, usize)| {
        let mut batch = [LaneBatch::new(vehicle.plant(), batches[b], params.bounds, params.dt)];
        let mut feed = SharedRoad::new(&*params.road, params.seed, r, params.dt);
        let laws = [params.control];
        drive(&mut feed, &mut batch, &laws, params.scheme, burn_steps, Mode::STEP);
        drive(&mut feed, &mut batch, &laws, params.scheme, steps, Mode::ACCUMULATE);
        let [batch] = batch;
        batch
    };
    let done: Vec<LaneBatch> =
        params.parallelism.install(|| tasks.par_iter().map(run_task).collect())?;
    let norm = 1.0 / (steps as f64 * params.road.reference_psd(params.dt));
    let mut out = Vec::with_capacity(points.len());
    for (b, pts) in batches.iter().enumerate() {
        for (l, &(ks, cs)) in pts.iter().enumerate() {
            let runs = &done[b * params.runs..(b + 1) * params.runs];
            if runs.iter().any(|batch| batch.state(l).iter().any(|v| !v.is_finite())) {
                return Err(IntegratorError::BlowUp { ks, cs }.into());
            }
            let estimates = PerObjective::from_fn(|o| {
                let k = o.output()?.index().expect("an accumulated output");
                let per_run = runs.iter().map(|batch| batch.sums(l)[k] * norm).collect();
                Some(ObjectiveEstimate::mean_of(per_run))
            });
            out.push(PointEstimate { ks, cs, estimates });
        }
    }
    Ok(SimInfo { points: out, burn_in: burn_steps as f64 * params.dt, burn_steps, steps })
}

/// Mean and standard error of the mean (sample standard deviation / √n); NaN standard
/// error for fewer than two values.
pub fn mean_se(values: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let n = values.clone().count() as f64;
    let mean = values.clone().sum::<f64>() / n;
    let var = values.map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}
