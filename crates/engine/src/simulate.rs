//! Time-domain estimates at some points: grid points as lanes over shared roads, runs in
//! parallel, the mean squares of the registry's time-domain objectives with standard
//! errors over runs.

use rayon::prelude::*;
use ridemap_control::{Bounds, Control};
use ridemap_integrators::{IntegratorError, LANES, Mode, N_OUTPUTS, Scheme, stability, stationary};
use ridemap_model::QuarterCar;
use ridemap_roads::RoadModel;

use crate::drive::{SharedRoad, drive, lane_batch};
use crate::error::{SimError, invalid};
use crate::exact::{Transient, feedback_matrix, lqr_feedback};
use crate::objectives::{Objective, PerObjective, STUDY};
use crate::physical::{MIN_DURATION, PhysicalJob};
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
    /// Where the start from rest biases the estimates by more than [`WARN_BIAS`] (at most
    /// [`MAX_BIAS`]: beyond, the run is refused).
    pub transient: Option<Transient>,
    /// Where the scheme's own bias (the passive car on the white road, whose long-run
    /// mean squares under the scheme are exact) is more than [`WARN_SCHEME_BIAS`]: the
    /// worst point's.
    pub scheme_bias: Option<SchemeBias>,
}

/// A start-up bias above this is reported with the results.
pub const WARN_BIAS: f64 = 0.01;

/// A start-up bias above this refuses the run: the estimate would measure the start from
/// rest, not the car (below it the run goes on, and the bias is reported).
pub const MAX_BIAS: f64 = 0.9;

/// A scheme's own bias above this, relative, is reported with the results.
pub const WARN_SCHEME_BIAS: f64 = 0.05;

/// A scheme's own bias at one point: the long-run mean square the discretised passive car
/// converges to ([`stationary::mean_squares`], the discrete Lyapunov equation) against the
/// car's continuous exact value. Time-domain estimates converge to the former; a step
/// well inside the stability limit can still be far too coarse for it (Euler's `ms_acc`
/// at k_s = 1e5, c_s = 1e4, dt = 4.75e-3 s: 3.3e11 against 1.03e8).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SchemeBias {
    /// The point, N/m.
    pub ks: f64,
    /// The point, N·s/m.
    pub cs: f64,
    /// The objective, `ms_disp` or `ms_acc`.
    pub objective: &'static str,
    /// The scheme.
    pub scheme: Scheme,
    /// Its step, s.
    pub dt: f64,
    /// The scheme's exact long-run value.
    pub scheme_value: f64,
    /// The car's exact (continuous) value.
    pub exact: f64,
    /// `scheme_value / exact − 1`.
    pub bias: f64,
    /// A step (two significant digits) at which this point's bias of both objectives is
    /// within [`WARN_SCHEME_BIAS`]; `None` if none down to 1e-9 s is.
    pub dt_within: Option<f64>,
}

impl std::fmt::Display for SchemeBias {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let off = if self.bias.abs() <= 10.0 {
            format!("{:+.1} %", 100.0 * self.bias)
        } else {
            format!("{:.2e} times it", self.scheme_value / self.exact)
        };
        write!(
            f,
            "at (k_s, c_s) = ({}, {}) {} at dt = {} s has a bias of its own: its exact long-run \
             {} is {:.4e} against the car's exact {:.4e} ({off}), and the estimates measure \
             the scheme, not the car; ",
            self.ks, self.cs, self.scheme, self.dt, self.objective, self.scheme_value, self.exact,
        )?;
        let within = 100.0 * WARN_SCHEME_BIAS;
        match self.dt_within {
            Some(dt) => write!(f, "dt ≤ {dt:e} s keeps it within {within} %"),
            None => write!(f, "no step down to 1e-9 s keeps it within {within} %"),
        }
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
/// [`WARN_SCHEME_BIAS`]: for the passive car on the white road (the scheme's exact
/// long-run values are the discrete Lyapunov equation's); `None` for other laws and roads.
///
/// # Errors
/// A point's parameters that do not make a car.
pub fn worst_scheme_bias(
    vehicle: Vehicle,
    points: &[(f64, f64)],
    params: &SimParams,
) -> Result<Option<SchemeBias>, SimError> {
    if params.control != Control::Passive || params.road.physical() {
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

/// The worst start-up transient of runs of `steps` after `burn_steps` (see
/// [`crate::exact::worst_transient`]): `Some` above [`WARN_BIAS`].
///
/// # Errors
/// [`SimError::InvalidSetting`] naming `field` (the run length) above [`MAX_BIAS`], with
/// the duration that would let the slowest point settle; a Stein equation that cannot be
/// solved.
pub fn check_transient(
    vehicle: Vehicle,
    points: &[(f64, f64)],
    params: &SimParams,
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

/// Lanes per task of [`simulate`].
const BATCH_LANES: usize = 8 * LANES;

/// Checks the settings and every point's stability (before any work) and returns the
/// burn-in in seconds: the fixed one, or for [`BurnIn::Auto`] the longest settling time
/// over the points (covariance within 1e-3 of stationary; on a physical road also the
/// road filter's and the Wk filter's own), at most 10 % of the duration.
///
/// Checks that `scheme` at `dt` is stable at the point of `car` for `law`: at every damping
/// coefficient the law can select, and for an active law (feedback, not semi-active) on its
/// closed loop with the gains designed for `road`.
///
/// # Errors
/// An unstable scheme, naming the point; a design that fails.
pub(crate) fn check_law(
    car: &QuarterCar,
    law: Control,
    bounds: Bounds,
    scheme: Scheme,
    dt: f64,
    road: &dyn RoadModel,
) -> Result<(), SimError> {
    stability::check(car, law, bounds, scheme, dt)?;
    if law.needs_gains() && !law.is_semi_active() {
        let a = feedback_matrix(car, &lqr_feedback(car, road)?);
        stability::check_closed_loop(&a, (car.ks(), car.cs()), scheme, dt)?;
    }
    Ok(())
}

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
        check_law(&c, params.control, params.bounds, params.scheme, params.dt, &*params.road)?;
        if params.burn_in == BurnIn::Auto {
            settle = settle.max(c.settling_time(1e-3, 0.5, 0.1 * params.duration)?);
        }
    }
    if params.burn_in == BurnIn::Auto && params.road.physical() {
        let road = road_settling(&*params.road, 1e-3);
        let weighting = crate::physical::weighting_settling(1e-3);
        settle = settle.max(road).max(weighting).min(0.1 * params.duration);
    }
    Ok(match params.burn_in {
        BurnIn::Seconds(b) => b,
        BurnIn::Auto => settle,
    })
}

/// How long a road's shaping filter takes from rest to a stationary covariance within
/// `rel_tol`, s: `ln(1/tol) / (2α)` for its slowest pole `α` (the filters' `A` are
/// triangular: their poles are the diagonal; 0 for a filter without states, and pure
/// integrators, which in the car's relative coordinates need no settling, are skipped).
pub fn road_settling(road: &dyn ridemap_roads::RoadModel, rel_tol: f64) -> f64 {
    let f = road.continuous();
    let n = f.states();
    (0..n)
        .map(|i| f.a[i * n + i])
        .filter(|&a| a < 0.0)
        .map(|a| (1.0 / rel_tol).ln() / (2.0 * -a))
        .fold(0.0, f64::max)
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
    if params.road.physical() {
        return simulate_physical(vehicle, points, params, burn_in);
    }
    let burn_steps = (burn_in / params.dt).round() as u64;
    let steps = (params.duration / params.dt).round() as u64;
    let transient = check_transient(vehicle, points, params, burn_steps, steps, "duration")?;
    let scheme_bias = worst_scheme_bias(vehicle, points, params)?;
    let batches: Vec<&[(f64, f64)]> = points.chunks(BATCH_LANES).collect();
    let tasks: Vec<(usize, usize)> =
        (0..batches.len()).flat_map(|b| (0..params.runs).map(move |r| (b, r))).collect();
    // A task keeps what the estimates need of its batch: each lane's sums, and whether its
    // state stayed finite.
    let run_task = |&(b, r): &(usize, usize)| {
        let mut batch = [lane_batch(
            vehicle,
            batches[b],
            params.control,
            params.bounds,
            params.dt,
            &*params.road,
        )?];
        let mut feed = SharedRoad::new(&*params.road, params.seed, r, params.dt);
        let laws = [params.control];
        drive(&mut feed, &mut batch, &laws, params.scheme, burn_steps, Mode::STEP);
        drive(&mut feed, &mut batch, &laws, params.scheme, steps, Mode::ACCUMULATE);
        let [batch] = batch;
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

/// [`simulate`] on a physical road: every physical objective, runs × batches in parallel.
fn simulate_physical(
    vehicle: Vehicle,
    points: &[(f64, f64)],
    params: &SimParams,
    burn_in: f64,
) -> Result<SimInfo, SimError> {
    if params.duration < MIN_DURATION {
        return Err(invalid(
            "duration",
            params.duration,
            format!("must be ≥ {MIN_DURATION} s on a physical road"),
        ));
    }
    let job = PhysicalJob::new(vehicle, params, burn_in)?;
    let (burn_steps, steps) = job.steps();
    let transient = check_transient(vehicle, points, params, burn_steps, steps, "duration")?;
    let batches: Vec<&[(f64, f64)]> = points.chunks(BATCH_LANES).collect();
    let tasks: Vec<(usize, usize)> =
        (0..batches.len()).flat_map(|b| (0..params.runs).map(move |r| (b, r))).collect();
    let done: Vec<Result<Vec<[f64; 4]>, SimError>> = params.parallelism.install(|| {
        tasks.par_iter().map(|&(b, r)| job.run_one(batches[b], r).map(|(ms, _)| ms)).collect()
    })?;
    let done: Vec<Vec<[f64; 4]>> = done.into_iter().collect::<Result<_, _>>()?;
    let mut out = Vec::with_capacity(points.len());
    for (b, pts) in batches.iter().enumerate() {
        let runs = &done[b * params.runs..(b + 1) * params.runs];
        for c in job.cells(pts, runs)? {
            let estimates = PerObjective::from_fn(c.objectives.set(), |o| Some(c.get(o).clone()));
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

/// The memory [`simulate`] needs for `points` points, bytes (an estimate within a small
/// factor): a batch and its sums per task, every run's values per point.
pub fn memory_bytes(points: usize, params: &SimParams) -> f64 {
    // Per task and lane its sums and a flag (kept), per point and run its values.
    let lanes = points.div_ceil(LANES) * LANES;
    let per_run = lanes as f64 * (8.0 * N_OUTPUTS as f64 + 8.0) + points as f64 * 8.0 * 4.0;
    let mut bytes = params.runs as f64 * per_run + lanes.min(BATCH_LANES) as f64 * 300.0 * 4.0;
    if params.road.physical() {
        // Per task (one per thread at a time), one chunk's records of its lanes, twice
        // (the batch's and the lanes' copies).
        let records = crate::physical::CHUNK as f64 / 2.0;
        bytes += rayon::current_num_threads() as f64
            * lanes.min(BATCH_LANES) as f64
            * 4.0
            * records
            * 8.0;
    }
    bytes
}

/// Mean and standard error of the mean (sample standard deviation / √n); NaN standard
/// error for fewer than two values.
pub fn mean_se(values: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let n = values.clone().count() as f64;
    let mean = values.clone().sum::<f64>() / n;
    let var = values.map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}
