//! Preparing a law over some points, before any simulation: the settings checked, every
//! point's stability, the feedback gains the law reads designed (once per law and point,
//! here: the batches take them), the burn-in rule, and the start-up transient's check.

use ridemap_control::{Bounds, Control};
use ridemap_integrators::{OutputSet, Scheme, stability};
use ridemap_model::QuarterCar;
use ridemap_roads::RoadModel;

use crate::error::{SimError, invalid};
use crate::exact::{Transient, feedback_matrix, lqr_feedback};
use crate::spec::{BurnIn, SimParams, Vehicle};

/// A start-up bias above this is reported with the results.
pub const WARN_BIAS: f64 = 0.01;

/// A start-up bias above this refuses the run: the estimate would measure the start from
/// rest, not the car (below it the run goes on, and the bias is reported).
pub const MAX_BIAS: f64 = 0.9;

/// The worst start-up transient of runs of `steps` after `burn_steps` over the kernel
/// outputs in `outputs` (see [`crate::exact::worst_transient`]): `Some` above
/// [`WARN_BIAS`].
///
/// # Errors
/// [`SimError::InvalidSetting`] naming `field` (the run length) above [`MAX_BIAS`], with
/// the duration that would let the slowest point settle; a Stein equation that cannot be
/// solved.
pub fn check_transient(
    vehicle: Vehicle,
    points: &[(f64, f64)],
    params: &SimParams,
    outputs: OutputSet,
    burn_steps: u64,
    steps: u64,
    field: &str,
) -> Result<Option<Transient>, SimError> {
    let worst = crate::exact::worst_transient(
        vehicle,
        points,
        params.scheme,
        params.dt,
        &*params.road,
        outputs,
        burn_steps,
        steps,
    )?;
    match worst {
        Some(t) if t.bias.abs() > MAX_BIAS => Err(invalid(
            field,
            params.duration,
            format!(
                "must be ≥ {:.3e} s: at (k_s, c_s) = ({}, {}) the car starts from rest and settles \
                 in {:.3e} s, so a run this short would estimate {} {:+.0} % off its long-run value",
                10.0 * t.settling_s,
                t.ks,
                t.cs,
                t.settling_s,
                t.output,
                100.0 * t.bias
            ),
        )),
        Some(t) if t.bias.abs() > WARN_BIAS => Ok(Some(t)),
        _ => Ok(None),
    }
}

/// The feedback gains a law reads at each of some points (see [`lqr_feedback`]), in the
/// points' order; `None` for a law without them.
pub type Gains = Option<Vec<[f64; 5]>>;

/// A law prepared over some points: its burn-in and the gains its batches read.
#[derive(Debug, Clone, PartialEq)]
pub struct Prepared {
    /// Burn-in, s (see [`prepare`]).
    pub burn_in: f64,
    /// Each point's feedback gains, for the laws that read them.
    pub gains: Gains,
}

/// The feedback gains `law` reads at the point of `car`, designed for `road` (see
/// [`lqr_feedback`]); `None` for a law without them.
///
/// # Errors
/// A design that fails.
pub(crate) fn design_gains(
    car: &QuarterCar,
    law: Control,
    road: &dyn RoadModel,
) -> Result<Option<[f64; 5]>, SimError> {
    law.needs_gains().then(|| lqr_feedback(car, road)).transpose()
}

/// The feedback gains `law` reads at every point of `pts`, designed for `road`; `None` for
/// a law without them.
///
/// # Errors
/// A point whose car is invalid, or a design that fails.
pub(crate) fn gains_at(
    vehicle: Vehicle,
    pts: &[(f64, f64)],
    law: Control,
    road: &dyn RoadModel,
) -> Result<Gains, SimError> {
    if !law.needs_gains() {
        return Ok(None);
    }
    pts.iter()
        .map(|&(ks, cs)| lqr_feedback(&vehicle.at(ks, cs).build()?, road))
        .collect::<Result<Vec<_>, SimError>>()
        .map(Some)
}

/// Checks that `scheme` at `dt` is stable at the point of `car` for `law`: at every damping
/// coefficient the law can select, and for an active law (feedback, not semi-active) on its
/// closed loop with its `gains` at the point (from [`design_gains`]).
///
/// # Errors
/// An unstable scheme, naming the point.
pub(crate) fn check_law(
    car: &QuarterCar,
    law: Control,
    bounds: Bounds,
    scheme: Scheme,
    dt: f64,
    gains: Option<&[f64; 5]>,
) -> Result<(), SimError> {
    stability::check(car, law, bounds, scheme, dt)?;
    if let Some(g) = gains
        && !law.is_semi_active()
    {
        let a = feedback_matrix(car, g);
        stability::check_closed_loop(&a, (car.ks(), car.cs()), scheme, dt)?;
    }
    Ok(())
}

/// Checks the settings and every point's stability (before any work), designs the gains
/// the law reads at every point (once, here), and finds the burn-in in seconds: the fixed
/// one, or for [`BurnIn::Auto`] the longest settling time over the points (covariance
/// within 1e-3 of stationary), with the estimator's own start-up `extra` where it has one
/// (a physical road's filter and the Wk filter: [`crate::estimator::CellEstimator::settling`]),
/// at most 10 % of the duration. [`crate::simulate::prepare_law`] asks the planner for
/// `extra`.
///
/// # Errors
/// Invalid settings or parameters; an unstable scheme at a point; a design that fails.
pub(crate) fn law(
    vehicle: Vehicle,
    points: &[(f64, f64)],
    params: &SimParams,
    extra: Option<f64>,
) -> Result<Prepared, SimError> {
    let mut gains = params.control.needs_gains().then(|| Vec::with_capacity(points.len()));
    let burn_in = points_burn_in(vehicle, points, params, extra, |car| {
        let g = design_gains(car, params.control, &*params.road)?;
        if let (Some(all), Some(g)) = (&mut gains, g) {
            all.push(g);
        }
        Ok(g)
    })?;
    Ok(Prepared { burn_in, gains })
}

/// [`law`]'s burn-in with the gains already designed at every point (`gains[i]` at
/// `points[i]`).
///
/// # Errors
/// As [`law`].
pub(crate) fn with_gains(
    vehicle: Vehicle,
    points: &[(f64, f64)],
    params: &SimParams,
    gains: Option<&[[f64; 5]]>,
    extra: Option<f64>,
) -> Result<f64, SimError> {
    let mut i = 0;
    points_burn_in(vehicle, points, params, extra, |_| {
        let g = gains.map(|g| g[i]);
        i += 1;
        Ok(g)
    })
}

/// [`law`]'s checks and burn-in, `gains(car)` each point's gains in order.
fn points_burn_in(
    vehicle: Vehicle,
    points: &[(f64, f64)],
    params: &SimParams,
    extra: Option<f64>,
    mut gains: impl FnMut(&QuarterCar) -> Result<Option<[f64; 5]>, SimError>,
) -> Result<f64, SimError> {
    params.validate()?;
    let mut settle: f64 = 0.0;
    for &(ks, cs) in points {
        let c = vehicle.at(ks, cs).build()?;
        let g = gains(&c)?;
        check_law(&c, params.control, params.bounds, params.scheme, params.dt, g.as_ref())?;
        if params.burn_in == BurnIn::Auto {
            settle = settle.max(c.settling_time(1e-3, 0.5, 0.1 * params.duration)?);
        }
    }
    if params.burn_in == BurnIn::Auto
        && let Some(extra) = extra
    {
        settle = settle.max(extra).min(0.1 * params.duration);
    }
    Ok(match params.burn_in {
        BurnIn::Seconds(b) => b,
        BurnIn::Auto => settle,
    })
}
