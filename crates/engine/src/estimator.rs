//! The one estimation pipeline's interface (rustfft's shape: plan once, then run): a
//! [`CellEstimator`], which [`crate::plan::Planner`] picks once from the road's family —
//! the white road's spectral estimator ([`crate::cells::SpectralEstimator`]) or the
//! physical road's time-domain one ([`crate::physical::PhysicalEstimator`]) — owns its
//! objective set and kernel outputs, the rounding of its runs to whole records and their
//! validation, its memory estimate, its precision classes, and makes the per-law
//! [`CellJob`] that runs cells (`run`, `run_precise`; each job's `run_one` fills a named
//! per-run accumulator). What they give: every objective of a cell with its standard
//! error, time-domain estimates at points, and where the threads' time went.

use ridemap_control::Control;
use ridemap_integrators::{LANES, OutputSet, Scheme};
use ridemap_model::{PeakSearch, QuarterCar};
use ridemap_roads::RoadModel;

use crate::error::SimError;
use crate::exact::{Exact, PassiveSolution, Transient};
use crate::objectives::{Family, Objective, ObjectiveSet, PerObjective};
use crate::prepare::Prepared;
use crate::spec::{MapSpec, Precision, SimParams, SpectralSpec, Vehicle};
use crate::stats::ObjectiveEstimate;

/// The cell estimator of one road family: see the module docs. Stateless: the planner
/// hands out a `&'static` one, and every setting comes with the call (`spectral` is read by
/// the white road's estimator only).
pub trait CellEstimator: Send + Sync + std::fmt::Debug {
    /// The registry's family of its objectives and kernel outputs: what the exact values
    /// on its roads are computed for ([`crate::exact`]).
    fn family(&self) -> Family;

    /// The objectives it estimates, in column order.
    fn objectives(&self) -> ObjectiveSet {
        self.family().objectives()
    }

    /// The kernel outputs its time-domain objectives read.
    fn outputs(&self) -> OutputSet {
        self.family().outputs()
    }

    /// The passive `car`'s exact values on `road` (one of its roads) for its objectives,
    /// peaks found by `search`.
    fn passive<'a>(
        &self,
        car: QuarterCar,
        road: &'a dyn RoadModel,
        search: &'a PeakSearch,
    ) -> PassiveSolution<'a> {
        PassiveSolution::new(car, road, self.family(), search)
    }

    /// What is known exactly of `control` for `car` on `road` (one of its roads), for its
    /// objectives: the values `simulate` shows beside its estimates.
    ///
    /// # Errors
    /// As [`Exact::new`].
    fn exact<'a>(
        &self,
        control: Control,
        car: QuarterCar,
        road: &'a dyn RoadModel,
        search: &'a PeakSearch,
    ) -> Result<Exact<'a>, SimError> {
        Exact::new(control, car, road, self.family(), search)
    }

    /// Checks the settings in `given` (name, value as written) that only some roads read —
    /// a road's speed, cut-off, Gd(n0) and waviness, the constraints on the physical
    /// objectives — against its roads: the white road's estimator reads none of them.
    /// `road` is the road model as written; `note` ends the error's text.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] naming the first setting in `given` that does not
    /// apply.
    fn check_applies(
        &self,
        given: &[(&str, String)],
        road: &str,
        note: &str,
    ) -> Result<(), SimError>;

    /// The heading of a table of its values on `road`: the road where the values depend
    /// on it, what they are and their units; for `exact` values how they are computed,
    /// else estimates ± one standard error over runs. Ends with a blank line.
    fn heading(&self, road: &dyn RoadModel, exact: bool) -> String;

    /// Whether it reads transfer functions (Welch spectra): the white road's study set.
    fn spectral(&self) -> bool;

    /// The comfort and road-holding objectives its fronts and precision targets pair.
    fn pair(&self) -> (&'static Objective, &'static Objective);

    /// The start-up beyond the car's that its burn-in must cover on `road` (the road's
    /// filter, a weighting filter), s; `None` when there is none.
    fn settling(&self, road: &dyn RoadModel) -> Option<f64>;

    /// Checks the time step (`dt`) for its records.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] naming `dt` (or a spectral setting).
    fn check_dt(&self, dt: f64, spectral: &SpectralSpec) -> Result<(), SimError>;

    /// Checks a run's `duration` (its setting called `field`) at `dt`.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] naming `field`.
    fn check_duration(
        &self,
        dt: f64,
        duration: f64,
        spectral: &SpectralSpec,
        field: &str,
    ) -> Result<(), SimError>;

    /// Burn-in steps and accumulated steps per run of `duration` s after a burn-in of
    /// `burn_in` s, rounded to its whole records.
    ///
    /// # Errors
    /// As [`CellEstimator::check_duration`].
    fn steps(
        &self,
        dt: f64,
        duration: f64,
        burn_in: f64,
        spectral: &SpectralSpec,
    ) -> Result<(u64, u64), SimError>;

    /// The spectral band of runs of `duration`: `(highest frequency, bin spacing)`, Hz;
    /// `None` where no transfer function is estimated.
    ///
    /// # Errors
    /// As [`CellEstimator::check_duration`].
    fn band(
        &self,
        dt: f64,
        duration: f64,
        spectral: &SpectralSpec,
    ) -> Result<Option<(f64, f64)>, SimError>;

    /// A precision-targeted cell's `(record length, settling)`, s, from the car's own
    /// settling `settle`, its narrowest mode's half-power `bandwidth` (Hz) and `precision`.
    fn precision_needs(
        &self,
        road: &dyn RoadModel,
        settle: f64,
        bandwidth: f64,
        precision: &Precision,
    ) -> (f64, f64);

    /// The classes of run length of a precision-targeted law of `duration` s: halved while
    /// a run still holds its records, longest first, s.
    ///
    /// # Errors
    /// As [`CellEstimator::check_dt`].
    fn classes(
        &self,
        dt: f64,
        duration: f64,
        spectral: &SpectralSpec,
    ) -> Result<Vec<f64>, SimError>;

    /// The memory a map of `spec` needs at its peak, bytes, from the lanes of a batch, the
    /// threads and the cells' per-run values (`values`, bytes).
    ///
    /// # Errors
    /// As [`CellEstimator::check_dt`].
    fn map_memory(
        &self,
        spec: &MapSpec,
        lanes: f64,
        threads: f64,
        values: f64,
    ) -> Result<f64, SimError>;

    /// The memory [`CellEstimator::simulate`] needs beyond the runs' values for `lanes`
    /// lanes per task, bytes.
    fn simulate_memory(&self, lanes: usize) -> f64;

    /// The job of one law's cells (`params`, a burn-in of `burn_in` s): what every batch of
    /// them shares.
    ///
    /// # Errors
    /// Invalid settings (the records' plan).
    fn job(
        &self,
        vehicle: Vehicle,
        params: &SimParams,
        spectral: &SpectralSpec,
        burn_in: f64,
    ) -> Result<Box<dyn CellJob>, SimError>;

    /// Time-domain estimates at `points`, the law `prepared` over them, on
    /// `params.parallelism`'s threads: runs × batches of [`SIMULATE_LANES`] in parallel.
    ///
    /// # Errors
    /// Invalid settings; a start-up transient too large; a blow-up (naming the point).
    fn simulate(
        &self,
        vehicle: Vehicle,
        points: &[(f64, f64)],
        params: &SimParams,
        prepared: &Prepared,
    ) -> Result<SimInfo, SimError>;
}

/// One law's cells at one run length, as a [`CellEstimator`] made it.
pub trait CellJob: Send + Sync {
    /// Burn-in steps and accumulated steps per run.
    fn steps(&self) -> (u64, u64);

    /// Every objective of the cells `pts` (`gains[i]` the law's feedback gains at
    /// `pts[i]`), every run, calling `progress(lane_steps)` after each, with the thread
    /// time this batch took.
    ///
    /// # Errors
    /// A blow-up (naming the point), a record too short.
    fn run(
        &self,
        pts: &[(f64, f64)],
        gains: Option<&[[f64; 5]]>,
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<(Vec<CellEstimate>, Timing), SimError>;

    /// [`CellJob::run`] to `precision` (see [`Precision`]): each cell's runs until every
    /// targeted objective's 95 % half-width is within the target (after its computed
    /// `bias`), or the most runs.
    ///
    /// # Errors
    /// As [`CellJob::run`].
    fn run_precise(
        &self,
        pts: &[(f64, f64)],
        gains: Option<&[[f64; 5]]>,
        bias: &[&PerObjective<f64>],
        precision: &Precision,
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<(Vec<CellEstimate>, Timing), SimError>;

    /// The thread time spent on work the job shares between batches (each run's
    /// decimated road), s.
    fn shared_s(&self) -> f64;
}

/// Lanes per task of [`CellEstimator::simulate`].
pub const SIMULATE_LANES: usize = 8 * LANES;

/// The memory of time-domain estimates at `points` points over `runs` runs, bytes (an
/// estimate within a small factor): a batch and its sums per task, every run's values
/// per point; `extra` the estimator's own per task.
pub(crate) fn simulate_memory_of(points: usize, runs: usize, outputs: usize, extra: f64) -> f64 {
    let lanes = points.div_ceil(LANES) * LANES;
    let per_run = lanes as f64 * (8.0 * outputs as f64 + 8.0) + points as f64 * 8.0 * 4.0;
    runs as f64 * per_run + lanes.min(SIMULATE_LANES) as f64 * 300.0 * 4.0 + extra
}

/// Every objective of one cell.
#[derive(Debug, Clone, PartialEq)]
pub struct CellEstimate {
    /// Suspension stiffness, N/m.
    pub ks: f64,
    /// Nominal damping, N·s/m.
    pub cs: f64,
    /// Every objective of the road's family.
    pub objectives: PerObjective<ObjectiveEstimate>,
    /// Mean coherence z → x_s over the band (1 for a linear system), where transfer
    /// functions were estimated (the study's objectives).
    pub coherence: Option<f64>,
}

impl CellEstimate {
    /// The estimate of `o`.
    pub fn get(&self, o: &Objective) -> &ObjectiveEstimate {
        &self.objectives[o]
    }
}

/// Thread-seconds (summed over worker threads) of the parts of a cell estimator's work.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Timing {
    /// The kernel, with the road samples it is fed, s.
    pub simulate_s: f64,
    /// Each run's road through the anti-alias decimator (with its own road draw), s.
    pub decimate_s: f64,
    /// Records taken, Welch spectra, transfer estimates and objectives, s.
    pub spectral_s: f64,
}

impl Timing {
    /// Spectral estimation and decimation as a fraction of all three.
    pub fn spectral_fraction(&self) -> f64 {
        (self.decimate_s + self.spectral_s) / (self.simulate_s + self.decimate_s + self.spectral_s)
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

/// The result of [`crate::simulate::simulate`].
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
    /// Where the start from rest biases the estimates by more than [`crate::prepare::WARN_BIAS`]
    /// (at most [`crate::prepare::MAX_BIAS`]: beyond, the run is refused).
    pub transient: Option<Transient>,
    /// Where the scheme's own bias (the passive car on the white road, whose long-run
    /// mean squares under the scheme are exact) is more than [`WARN_SCHEME_BIAS`]: the
    /// worst point's.
    pub scheme_bias: Option<SchemeBias>,
}

/// A scheme's own bias above this, relative, is reported with the results.
pub const WARN_SCHEME_BIAS: f64 = 0.05;

/// A scheme's own bias at one point: the long-run mean square the discretised passive car
/// converges to ([`ridemap_integrators::stationary::mean_squares`], the discrete Lyapunov equation) against the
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
