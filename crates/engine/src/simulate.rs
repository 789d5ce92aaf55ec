//! Time-domain estimates at some points: grid points as lanes over shared roads, runs in
//! parallel, the mean squares of the registry's time-domain objectives with standard
//! errors over runs.

use ridemap_integrators::N_OUTPUTS;

use crate::cells::{CellsInfo, cells_here};
use crate::error::SimError;
use crate::estimator::simulate_memory_of;
pub use crate::estimator::{PointEstimate, SchemeBias, SimInfo, WARN_SCHEME_BIAS};
pub use crate::physical::road_settling;
use crate::plan::Planner;
use crate::prepare::{self as rule, Prepared};
pub use crate::prepare::{MAX_BIAS, WARN_BIAS, check_transient};
use crate::spec::{SimParams, SpectralSpec, Vehicle};
pub use crate::stats::{Estimate, ObjectiveEstimate, mean_se};

/// Checks the settings and every point's stability (before any work) and returns the
/// burn-in in seconds: the fixed one, or for [`crate::BurnIn::Auto`] the longest settling
/// time over the points (covariance within 1e-3 of stationary; on a physical road also the
/// road filter's and the Wk filter's own: the estimator's), at most 10 % of the duration.
///
/// # Errors
/// Invalid settings or parameters; an unstable scheme at a point; a design that fails.
pub fn prepare(
    vehicle: Vehicle,
    points: &[(f64, f64)],
    params: &SimParams,
) -> Result<f64, SimError> {
    prepare_law(vehicle, points, params).map(|p| p.burn_in)
}

/// [`prepare`], with the feedback gains the law reads at every point, designed once here
/// for its batches.
///
/// # Errors
/// As [`prepare`].
pub fn prepare_law(
    vehicle: Vehicle,
    points: &[(f64, f64)],
    params: &SimParams,
) -> Result<Prepared, SimError> {
    let estimator = Planner::new(&*params.road).estimator();
    rule::law(vehicle, points, params, estimator.settling(&*params.road))
}

/// Simulates every point `(k_s, c_s)` of `vehicle` over `params.runs` roads and returns
/// the time-domain estimates (every objective of a physical road; the white road's
/// time-domain ones), on `params.parallelism`'s threads.
///
/// # Errors
/// Invalid settings or parameters; an unstable scheme at a point (checked before any
/// work); a non-finite state after a run (naming the point).
pub fn simulate(
    vehicle: Vehicle,
    points: &[(f64, f64)],
    params: &SimParams,
) -> Result<SimInfo, SimError> {
    let estimator = Planner::new(&*params.road).estimator();
    let prepared = rule::law(vehicle, points, params, estimator.settling(&*params.road))?;
    estimator.simulate(vehicle, points, params, &prepared)
}

/// Every objective at every point, `params.runs` roads each, on `params.parallelism`'s
/// threads.
///
/// # Errors
/// Invalid settings, an unstable point (checked before any work), a record too short for
/// one Welch segment, or a blow-up (naming the point).
pub fn estimate_cells(
    vehicle: Vehicle,
    points: &[(f64, f64)],
    params: &SimParams,
    spec: &SpectralSpec,
) -> Result<CellsInfo, SimError> {
    estimate_cells_with_progress(vehicle, points, params, spec, &|_| {})
}

/// As [`estimate_cells`], calling `progress(lane_steps)` from the worker threads as each
/// batch finishes a run (burn-in included).
///
/// # Errors
/// As [`estimate_cells`].
pub fn estimate_cells_with_progress(
    vehicle: Vehicle,
    points: &[(f64, f64)],
    params: &SimParams,
    spec: &SpectralSpec,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<CellsInfo, SimError> {
    params.validate()?;
    params.parallelism.install(|| {
        let prepared = prepare_law(vehicle, points, params)?;
        cells_here(vehicle, points, params, spec, progress, &prepared)
    })?
}

/// The memory [`simulate`] needs for `points` points, bytes (an estimate within a small
/// factor): a batch and its sums per task, every run's values per point, and the
/// estimator's own (a physical road's records).
pub fn memory_bytes(points: usize, params: &SimParams) -> f64 {
    let lanes = points.div_ceil(ridemap_integrators::LANES) * ridemap_integrators::LANES;
    let extra = Planner::new(&*params.road)
        .estimator()
        .simulate_memory(lanes.min(crate::estimator::SIMULATE_LANES));
    simulate_memory_of(points, params.runs, N_OUTPUTS, extra)
}
