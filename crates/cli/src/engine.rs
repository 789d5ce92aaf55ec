//! The simulation engine: grid points as lanes over shared roads, runs in parallel.

use rayon::prelude::*;
use ridemap_control::{Bounds, Control, ControlError, DamperLaw, Groundhook, Passive, Skyhook};
use ridemap_integrators::{IntegratorError, LANES, LaneBatch, Plant, Scheme, stability};
use ridemap_model::{ModelError, QuarterCarParams};
use ridemap_roads::{RoadError, WhiteRoad};
use thiserror::Error;

/// Why a simulation was refused or failed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimError {
    /// A setting is out of range.
    #[error("`{field}` = {value} is out of range: {allowed}")]
    InvalidSetting {
        /// The setting's name as the command line spells it.
        field: &'static str,
        /// The rejected value, as given.
        value: String,
        /// The allowed range.
        allowed: String,
    },
    /// A model parameter is invalid.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A road parameter is invalid.
    #[error(transparent)]
    Road(#[from] RoadError),
    /// Damper bounds are invalid.
    #[error(transparent)]
    Control(#[from] ControlError),
    /// The scheme is unstable at a point, or a run blew up.
    #[error(transparent)]
    Integrator(#[from] IntegratorError),
    /// A spectral setting is invalid.
    #[error(transparent)]
    Spectral(#[from] ridemap_spectral::SpectralError),
}

impl SimError {
    /// Whether the error is the user's input (exit code 2) rather than a failure during
    /// the run.
    pub fn is_input_error(&self) -> bool {
        !matches!(self, SimError::Integrator(IntegratorError::BlowUp { .. }))
    }
}

/// How long to let the start from rest die out before accumulating.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BurnIn {
    /// Until the passive state covariance of every point is within 1e-3 of stationary,
    /// at most 10 % of the duration.
    Auto,
    /// A fixed time, s.
    Seconds(f64),
}

/// How work is spread over threads. Results are the same bits either way.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Parallelism {
    /// On the calling thread.
    Sequential,
    /// On rayon's global pool (one thread per core unless `RAYON_NUM_THREADS` says).
    #[default]
    Rayon,
    /// On a dedicated rayon pool of this many threads.
    Threads(usize),
}

/// Settings of a time-domain simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimParams {
    /// Damper law. By default, passive.
    pub control: Control,
    /// Semi-active floor and ceiling. By default, 0.5 and 1.5.
    pub bounds: Bounds,
    /// Integrator. By default, forward Euler (the study's).
    pub scheme: Scheme,
    /// Time step, s. By default, 1e-4 s (the study's).
    pub dt: f64,
    /// Simulated time per run after the burn-in, s. By default, 600 s.
    pub duration: f64,
    /// Burn-in before accumulating. By default, [`BurnIn::Auto`].
    pub burn_in: BurnIn,
    /// Independent runs (roads). By default, 7 (the study's).
    pub runs: usize,
    /// Seed of the road streams. By default, 1.
    pub seed: u64,
    /// Road standard deviation per sample, m. Results are normalised by the road PSD,
    /// so it only matters for a nonlinear law that is not scale-invariant (none here).
    /// By default, 0.01 m.
    pub sigma: f64,
    /// Threads. By default, [`Parallelism::Rayon`] on the global pool.
    pub parallelism: Parallelism,
}

impl Default for SimParams {
    fn default() -> Self {
        Self {
            control: Control::Passive,
            bounds: Bounds::default(),
            scheme: Scheme::Euler,
            dt: 1e-4,
            duration: 600.0,
            burn_in: BurnIn::Auto,
            runs: 7,
            seed: 1,
            sigma: 0.01,
            parallelism: Parallelism::Rayon,
        }
    }
}

/// Time-domain estimates at one grid point.
#[derive(Debug, Clone, PartialEq)]
pub struct PointEstimate {
    /// Suspension stiffness, N/m.
    pub ks: f64,
    /// Nominal damping, N·s/m.
    pub cs: f64,
    /// `E[x_s²] / S`, rad/s.
    pub ms_disp: f64,
    /// Its standard error over runs.
    pub ms_disp_se: f64,
    /// `E[a_s²] / S`, rad/s⁵.
    pub ms_acc: f64,
    /// Its standard error over runs.
    pub ms_acc_se: f64,
    /// Per-run `(ms_disp, ms_acc)`, in run order.
    pub per_run: Vec<(f64, f64)>,
}

/// The result of [`simulate`].
#[derive(Debug, Clone, PartialEq)]
pub struct SimInfo {
    /// One estimate per requested point, in order.
    pub points: Vec<PointEstimate>,
    /// Burn-in used, s.
    pub burn_in: f64,
    /// Accumulated steps per run.
    pub steps: u64,
}

const BATCH_LANES: usize = 8 * LANES;
const BLOCK: usize = 8192;

fn invalid(field: &'static str, value: impl ToString, allowed: &str) -> SimError {
    SimError::InvalidSetting { field, value: value.to_string(), allowed: allowed.to_string() }
}

impl SimParams {
    /// Checks every setting, naming the first bad one.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`].
    pub fn validate(&self) -> Result<(), SimError> {
        if !(self.dt.is_finite() && self.dt > 0.0 && self.dt <= 0.1) {
            return Err(invalid("dt", self.dt, "must be in (0, 0.1] s"));
        }
        if !(self.duration.is_finite() && self.duration >= 100.0 * self.dt) {
            return Err(invalid("duration", self.duration, "must be finite and ≥ 100 dt"));
        }
        if let BurnIn::Seconds(b) = self.burn_in
            && !(b.is_finite() && b >= 0.0)
        {
            return Err(invalid("burn-in", b, "must be finite and ≥ 0 s (or `auto`)"));
        }
        if self.runs < 2 {
            return Err(invalid(
                "runs",
                self.runs,
                "must be ≥ 2 (a standard error needs two runs)",
            ));
        }
        let steps = (self.duration / self.dt).round();
        if steps > 1e12 {
            return Err(invalid("duration", self.duration, "must be at most 1e12 time steps"));
        }
        WhiteRoad::new(self.sigma, self.dt)?;
        Ok(())
    }
}

/// Checks the settings and every point's stability (before any work) and returns the
/// burn-in in seconds: the fixed one, or for [`BurnIn::Auto`] the longest settling time
/// over the points (covariance within 1e-3 of stationary), at most 10 % of the duration.
///
/// # Errors
/// Invalid settings or parameters; an unstable scheme at a point.
pub fn prepare(
    car: QuarterCarParams,
    points: &[(f64, f64)],
    params: &SimParams,
) -> Result<f64, SimError> {
    params.validate()?;
    let mut settle: f64 = 0.0;
    for &(ks, cs) in points {
        let c = QuarterCarParams { ks, cs, ..car }.build()?;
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

/// Simulates every point `(k_s, c_s)` of `car` (whose own `ks`, `cs` are ignored) over
/// `params.runs` roads and returns the time-domain estimates.
///
/// # Errors
/// Invalid settings or parameters; an unstable scheme at a point (checked before any
/// work); a non-finite state after a run (naming the point).
pub fn simulate(
    car: QuarterCarParams,
    points: &[(f64, f64)],
    params: &SimParams,
) -> Result<SimInfo, SimError> {
    let burn_in = prepare(car, points, params)?;
    let road = WhiteRoad::new(params.sigma, params.dt)?;
    let plant = Plant { ms: car.ms, mu: car.mu, kt: car.kt };
    let burn_steps = (burn_in / params.dt).round() as u64;
    let steps = (params.duration / params.dt).round() as u64;
    let batches: Vec<&[(f64, f64)]> = points.chunks(BATCH_LANES).collect();
    let tasks: Vec<(usize, usize)> =
        (0..batches.len()).flat_map(|b| (0..params.runs).map(move |r| (b, r))).collect();
    let run_task = |&(b, r): &(usize, usize)| {
        let mut batch = LaneBatch::new(plant, batches[b], params.bounds, params.dt);
        let mut stream = road.stream(params.seed, r as u64);
        match params.control {
            Control::Passive => {
                run::<Passive>(&mut batch, &mut stream, params.scheme, burn_steps, steps)
            }
            Control::Skyhook => {
                run::<Skyhook>(&mut batch, &mut stream, params.scheme, burn_steps, steps)
            }
            Control::Groundhook => {
                run::<Groundhook>(&mut batch, &mut stream, params.scheme, burn_steps, steps)
            }
        }
        batch
    };
    let done: Vec<LaneBatch> = match params.parallelism {
        Parallelism::Sequential => tasks.iter().map(run_task).collect(),
        Parallelism::Rayon => tasks.par_iter().map(run_task).collect(),
        Parallelism::Threads(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| invalid("threads", n, &e.to_string()))?
            .install(|| tasks.par_iter().map(run_task).collect()),
    };
    let norm = 1.0 / (steps as f64 * road.one_sided_psd());
    let mut out = Vec::with_capacity(points.len());
    for (b, pts) in batches.iter().enumerate() {
        for (l, &(ks, cs)) in pts.iter().enumerate() {
            let mut per_run = Vec::with_capacity(params.runs);
            for r in 0..params.runs {
                let batch = &done[b * params.runs + r];
                if batch.state(l).iter().any(|v| !v.is_finite()) {
                    return Err(IntegratorError::BlowUp { ks, cs }.into());
                }
                let (sx, sa) = batch.sums(l);
                per_run.push((sx * norm, sa * norm));
            }
            let (ms_disp, ms_disp_se) = mean_se(per_run.iter().map(|p| p.0));
            let (ms_acc, ms_acc_se) = mean_se(per_run.iter().map(|p| p.1));
            out.push(PointEstimate { ks, cs, ms_disp, ms_disp_se, ms_acc, ms_acc_se, per_run });
        }
    }
    Ok(SimInfo { points: out, burn_in: burn_steps as f64 * params.dt, steps })
}

fn run<L: DamperLaw>(
    batch: &mut LaneBatch,
    stream: &mut ridemap_roads::RoadStream,
    scheme: Scheme,
    burn_steps: u64,
    steps: u64,
) {
    let mut buf = vec![0.0; BLOCK];
    for (total, accumulate) in [(burn_steps, false), (steps, true)] {
        let mut left = total;
        while left > 0 {
            let n = left.min(BLOCK as u64) as usize;
            stream.fill(&mut buf[..n]);
            batch.advance::<L>(scheme, &buf[..n], accumulate);
            left -= n as u64;
        }
    }
}

/// Mean and standard error of the mean (sample standard deviation / √n).
pub fn mean_se(values: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let n = values.clone().count() as f64;
    let mean = values.clone().sum::<f64>() / n;
    let var = values.map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}
