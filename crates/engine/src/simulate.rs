//! Time-domain estimates at some points: grid points as lanes over shared roads, runs in
//! parallel, the mean squares of the registry's time-domain objectives with standard
//! errors over runs.

use rayon::prelude::*;
use ridemap_control::Control;
use ridemap_integrators::{IntegratorError, LANES, Mode, N_OUTPUTS, Scheme, stationary};
use ridemap_model::QuarterCar;

use crate::cells::{CellsInfo, cells_here};
use crate::drive::{SharedRoad, drive_one, lane_batch};
use crate::error::{SimError, invalid};
use crate::exact::Transient;
use crate::objectives::{Objective, PerObjective, STUDY};
use crate::physical::{MIN_DURATION, PhysicalJob, PhysicalRun};
pub use crate::prepare::{MAX_BIAS, WARN_BIAS, check_transient, prepare, road_settling};
use crate::prepare::{Prepared, prepare_law};
use crate::spec::{SimParams, SpectralSpec, Vehicle};
pub use crate::stats::{Estimate, ObjectiveEstimate, mean_se};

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

/// Lanes per task of [`simulate`].
const BATCH_LANES: usize = 8 * LANES;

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
    let Prepared { burn_in, gains } = prepare_law(vehicle, points, params)?;
    if params.road.physical() {
        return simulate_physical(vehicle, points, params, burn_in, gains.as_deref());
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
        let gains = gains.as_deref().map(|g| &g[b * BATCH_LANES..][..batches[b].len()]);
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

/// [`simulate`] on a physical road: every physical objective, runs × batches in parallel.
fn simulate_physical(
    vehicle: Vehicle,
    points: &[(f64, f64)],
    params: &SimParams,
    burn_in: f64,
    gains: Option<&[[f64; 5]]>,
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
    let done: Vec<Result<Vec<PhysicalRun>, SimError>> = params.parallelism.install(|| {
        tasks
            .par_iter()
            .map(|&(b, r)| {
                let gains = gains.map(|g| &g[b * BATCH_LANES..][..batches[b].len()]);
                job.run_one(batches[b], gains, r).map(|(ms, _)| ms)
            })
            .collect()
    })?;
    let done: Vec<Vec<PhysicalRun>> = done.into_iter().collect::<Result<_, _>>()?;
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
