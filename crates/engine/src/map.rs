//! A whole response map: every law of a [`MapSpec`] over its grid, common random numbers
//! across cells and laws (run `r` of every cell sees road `(seed, r)`), the exact passive
//! objectives per cell, and the optional control variate.

use std::time::Instant;

use ridemap_control::Control;
use ridemap_model::PeakSearch;
use ridemap_optimize::Grid;

use rayon::prelude::*;

use crate::cells::{CellEstimate, Timing, batch_lanes};
use crate::error::{SimError, invalid};
use crate::estimator::{CellEstimator, CellJob};
use crate::exact::Transient;
use crate::objectives::{ObjectiveSet, PerObjective};
use crate::parallel::Parallelism;
use crate::plan::Planner;
use crate::precision;
use crate::prepare::{Gains, check_law, check_transient, design_gains, with_gains};
use crate::spec::{LawRun, MapSpec, Precision, VarianceReduction};
use crate::variance::{self, PassiveReference};

/// One law's map.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerMap {
    /// The law.
    pub control: Control,
    /// Simulated time per run, s.
    pub duration: f64,
    /// Burn-in used, s.
    pub burn_in: f64,
    /// One estimate per cell, in grid order.
    pub cells: Vec<CellEstimate>,
    /// Highest frequency of the spectral objectives, Hz (the study's objectives only).
    pub max_hz: Option<f64>,
    /// Welch bin spacing, Hz (the study's objectives only).
    pub resolution_hz: Option<f64>,
    /// Burn-in steps and recorded steps per run.
    pub steps: (u64, u64),
    /// Where the threads' time went.
    pub timing: Timing,
    /// When the control variate was applied (semi-active maps): the passive scheme's
    /// exact answers it used, per cell.
    pub reference: Option<Vec<PassiveReference>>,
    /// The worst start-up bias of the time-domain estimates where it exceeds
    /// `prepare::WARN_BIAS` (runs short against the slowest cell's settling).
    pub transient: Option<Transient>,
    /// A precision-targeted map's plan for the law (each cell's run length, burn-in and
    /// computed bias), computed once for the writers.
    pub plan: Option<precision::Plan>,
}

/// A whole response map.
#[derive(Debug, Clone)]
pub struct MapResult {
    /// The settings it was made with.
    pub spec: MapSpec,
    /// Exact passive objectives per cell, in grid order.
    pub exact: Vec<PerObjective<f64>>,
    /// One map per requested law, in the order requested.
    pub maps: Vec<ControllerMap>,
    /// Passive maps over the same roads at a semi-active map's duration where no
    /// requested passive map has it (run for the control variate; not written).
    pub companions: Vec<ControllerMap>,
    /// Threads the work was spread over.
    pub threads: usize,
    /// Wall time of the whole evaluation, s.
    pub seconds: f64,
}

impl MapResult {
    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.spec.grid
    }

    /// The objectives of the map, in column order (those of its road's family).
    pub fn objectives(&self) -> ObjectiveSet {
        Planner::new(&*self.spec.road).estimator().objectives()
    }

    /// The passive maps a law's map is compared with: the mapped passive one and the
    /// control variate's companions.
    pub fn passive_maps(&self) -> impl Iterator<Item = &ControllerMap> {
        self.maps.iter().filter(|m| m.control == Control::Passive).chain(&self.companions)
    }
}

/// A map's checks and memory, here rather than in [`crate::spec`] since they ask the
/// road's cell estimator (its records' rules).
impl MapSpec {
    /// Checks every setting, naming the first bad one with its value and allowed range.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] or a component's own error.
    pub fn validate(&self) -> Result<(), SimError> {
        if self.laws.is_empty() {
            return Err(invalid(
                "controllers",
                "[]",
                format!("must name at least one of {}", Control::names()),
            ));
        }
        if self.variance_reduction == VarianceReduction::ControlVariate && self.runs < 3 {
            return Err(invalid(
                "runs",
                self.runs,
                "must be ≥ 3 with the control variate (its fitted slope leaves n − 2 degrees of freedom)",
            ));
        }
        let estimator = Planner::new(&*self.road).estimator();
        if let Some(p) = &self.precision {
            p.validate()?;
            if self.variance_reduction == VarianceReduction::ControlVariate {
                return Err(invalid(
                    "precision",
                    p.target,
                    "cannot be combined with the control variate (it pairs every law's runs)",
                ));
            }
        }
        self.constraints.validate()?;
        let set = estimator.objectives();
        if self.constraints.reads().iter().any(|o| !set.iter().any(|x| x.name == o.name)) {
            return Err(invalid(
                "constraints",
                self.constraints.describe(),
                format!(
                    "apply to a physical road (such as iso8608:C), whose objectives are in \
                     physical units; the {} road's are per unit road PSD",
                    self.road.name()
                ),
            ));
        }
        estimator.check_dt(self.dt, &self.spectral)?;
        for (i, run) in self.laws.iter().enumerate() {
            if self.laws[..i].iter().any(|r| r.law == run.law) {
                return Err(invalid("controllers", run.law, "must name each law at most once"));
            }
            let field = format!("duration of {}", run.law);
            if !(run.duration.is_finite() && run.duration > 0.0) {
                return Err(invalid(field, run.duration, "must be finite and > 0 s"));
            }
            // The time-domain checks, and the spectral records' length, named for the law.
            self.sim_params(*run).validate().map_err(|e| match e {
                SimError::InvalidSetting { field: f, value, allowed } if f == "duration" => {
                    SimError::InvalidSetting { field: field.clone(), value, allowed }
                }
                other => other,
            })?;
            estimator.check_duration(self.dt, run.duration, &self.spectral, &field)?;
        }
        self.vehicle.validate()?;
        Ok(())
    }

    /// The memory a run of this map needs at its peak, bytes (an estimate within a small
    /// factor): per thread, one batch's records (taken into per-lane vectors) and pooled
    /// spectra; every run's decimated road; every cell's per-run values.
    ///
    /// # Errors
    /// As [`SpectralSpec::plan`] and [`SpectralPlan::records`].
    pub fn memory_bytes(&self) -> Result<f64, SimError> {
        let cells = (self.grid.ks.len() * self.grid.cs.len()) as f64;
        let threads = match self.parallelism {
            Parallelism::Threads(n) => n,
            Parallelism::Global => rayon::current_num_threads(),
        } as f64;
        let lanes = ((cells / (4.0 * threads)).ceil() / 16.0).ceil().clamp(1.0, 8.0) * 16.0;
        let values = 2.0 * (self.laws.len() as f64 + 1.0) * cells * 8.0 * self.runs as f64 * 8.0;
        Planner::new(&*self.road).estimator().map_memory(self, lanes, threads, values)
    }
}

/// Evaluates every law of `spec` over its grid, on `spec.parallelism`'s threads. Every
/// cell's stability is checked for every law, and every law's start-up transient, before
/// any simulation starts. `start(total)` is called once with the lane-steps to do (burn-in
/// included), then `progress(done)` from the worker threads as batches finish their runs.
///
/// # Errors
/// Invalid settings, an unstable cell (named), or a blow-up (named).
pub fn evaluate(
    spec: &MapSpec,
    start: impl FnOnce(u64) + Send,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<MapResult, SimError> {
    spec.validate()?;
    spec.parallelism.install(|| {
        let t0 = Instant::now();
        let plan = MapPlan::new(spec)?;
        let units = plan.units();
        start(plan.lane_steps(&units));
        let results = plan.run_units(&units, progress, &|_| {})?;
        plan.assemble(results, t0.elapsed().as_secs_f64())
    })?
}

/// The work of one law run.
enum Job {
    /// Every cell the spec's runs.
    Fixed(Box<dyn CellJob>),
    /// A precision-targeted law: one job per class of run length (see
    /// [`crate::precision`]) that the map's cells use, and each map cell's class.
    Precise {
        classes: Vec<Option<Box<dyn CellJob>>>,
        class_of: Vec<usize>,
        /// Each map cell's computed bias ([`precision::Plan::bias`]).
        bias: Vec<PerObjective<f64>>,
        precision: Precision,
    },
}

impl Job {
    /// The cells `pts`, the map's cells from index `first`; `gains` the law's feedback
    /// gains at every map cell.
    fn run(
        &self,
        pts: &[(f64, f64)],
        first: usize,
        gains: Option<&[[f64; 5]]>,
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<(Vec<CellEstimate>, Timing), SimError> {
        let of_batch = gains.map(|g| &g[first..][..pts.len()]);
        match self {
            Job::Fixed(job) => job.run(pts, of_batch, progress),
            Job::Precise { classes, class_of, bias, precision } => {
                let mut out: Vec<Option<CellEstimate>> = pts.iter().map(|_| None).collect();
                let mut timing = Timing::default();
                for (k, job) in classes.iter().enumerate() {
                    let mine: Vec<usize> =
                        (0..pts.len()).filter(|&i| class_of[first + i] == k).collect();
                    let Some(job) = job.as_ref().filter(|_| !mine.is_empty()) else { continue };
                    let cells: Vec<(f64, f64)> = mine.iter().map(|&i| pts[i]).collect();
                    let gains =
                        gains.map(|g| mine.iter().map(|&i| g[first + i]).collect::<Vec<_>>());
                    let gains = gains.as_deref();
                    let bias: Vec<_> = mine.iter().map(|&i| &bias[first + i]).collect();
                    let (est, t) = job.run_precise(&cells, gains, &bias, precision, progress)?;
                    timing.simulate_s += t.simulate_s;
                    timing.spectral_s += t.spectral_s;
                    for (i, e) in mine.into_iter().zip(est) {
                        out[i] = Some(e);
                    }
                }
                Ok((out.into_iter().map(|e| e.expect("every cell has a class")).collect(), timing))
            }
        }
    }

    fn decimate_s(&self) -> f64 {
        match self {
            Job::Fixed(job) => job.shared_s(),
            Job::Precise { classes, .. } => classes.iter().flatten().map(|j| j.shared_s()).sum(),
        }
    }
}

/// One work unit of a map: a batch of cells (`batch`) of one law run (`run`, an index into
/// [`MapPlan::runs`]). The units of a map are the same whatever the machine and the threads,
/// and a unit's cells are the same bits whichever process computes them, so units can be
/// checkpointed, resumed and spread over machines.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct UnitId {
    /// Index of the law run.
    pub run: usize,
    /// Index of the batch of cells.
    pub batch: usize,
}

/// A computed work unit.
#[derive(Debug, Clone, PartialEq)]
pub struct UnitResult {
    /// Which unit.
    pub id: UnitId,
    /// Its cells' estimates, in grid order.
    pub cells: Vec<CellEstimate>,
    /// The threads' time it took.
    pub timing: Timing,
}

/// A map made ready to run in units: the checks done, the exact passive values computed,
/// every law run's burn-in pinned from the whole grid.
#[derive(Debug)]
pub struct MapPlan {
    spec: MapSpec,
    cells: Vec<(f64, f64)>,
    runs: Vec<LawRun>,
    /// Per run: the burn-in (s) and the start-up transient.
    prepared: Vec<(f64, Option<Transient>)>,
    /// Per run: the feedback gains its law reads at every cell, designed once.
    gains: Vec<Gains>,
    /// The road's cell estimator, planned once.
    estimator: &'static dyn CellEstimator,
    lanes: usize,
    exact: Vec<PerObjective<f64>>,
}

impl MapPlan {
    /// Checks `spec` (stability of every cell and law, start-up transients) and pins every
    /// setting a unit needs from the whole grid.
    ///
    /// # Errors
    /// As [`evaluate`], before any simulation.
    pub fn new(spec: &MapSpec) -> Result<Self, SimError> {
        spec.validate()?;
        let estimator = Planner::new(&*spec.road).estimator();
        let cells = spec.grid.cells();
        let search = PeakSearch::default();
        let mut exact = Vec::with_capacity(cells.len());
        // Each law's gains at every cell, designed once here for its checks and its runs.
        let mut law_gains: Vec<Gains> = spec
            .laws
            .iter()
            .map(|r| r.law.needs_gains().then(|| Vec::with_capacity(cells.len())))
            .collect();
        for &(ks, cs) in &cells {
            let c = spec.vehicle.at(ks, cs).build()?;
            for (run, all) in spec.laws.iter().zip(&mut law_gains) {
                let g = design_gains(&c, run.law, &*spec.road)?;
                check_law(&c, run.law, spec.bounds, spec.scheme, spec.dt, g.as_ref())?;
                if let (Some(all), Some(g)) = (all, g) {
                    all.push(g);
                }
            }
            exact.push(estimator.passive(c, &*spec.road, &search).values()?);
        }
        // Semi-active maps whose duration no passive map shares need a passive companion on
        // the same roads for the control variate.
        let passive_duration =
            spec.laws.iter().find(|r| r.law == Control::Passive).map(|r| r.duration);
        let mut runs = spec.laws.clone();
        if spec.variance_reduction == VarianceReduction::ControlVariate {
            for r in spec.laws.iter().filter(|r| r.law.is_semi_active()) {
                let companion = LawRun { law: Control::Passive, duration: r.duration };
                if passive_duration != Some(r.duration)
                    && !runs[spec.laws.len()..].contains(&companion)
                {
                    runs.push(companion);
                }
            }
        }
        // The companions are passive: no gains.
        let mut gains = law_gains;
        gains.resize(runs.len(), None);
        let mut prepared = Vec::with_capacity(runs.len());
        for (&run, gains) in runs.iter().zip(&gains) {
            let params = spec.sim_params(run);
            let extra = estimator.settling(&*spec.road);
            let burn_in = with_gains(spec.vehicle, &cells, &params, gains.as_deref(), extra)?;
            let (burn_steps, steps) =
                estimator.steps(spec.dt, run.duration, burn_in, &spec.spectral)?;
            let field = format!("duration of {}", run.law);
            // A precision-targeted law's classes each burn in for their cells' settling.
            let transient = match spec.precision {
                Some(_) => None,
                None => {
                    let outputs = estimator.outputs();
                    check_transient(
                        spec.vehicle,
                        &cells,
                        &params,
                        outputs,
                        burn_steps,
                        steps,
                        &field,
                    )?
                }
            };
            prepared.push((burn_in, transient));
        }
        Ok(Self {
            lanes: batch_lanes(cells.len()),
            spec: spec.clone(),
            cells,
            runs,
            prepared,
            gains,
            estimator,
            exact,
        })
    }

    /// The map's specification.
    pub fn spec(&self) -> &MapSpec {
        &self.spec
    }

    /// The law runs: the spec's laws in order, then the control variate's passive
    /// companions.
    pub fn runs(&self) -> &[LawRun] {
        &self.runs
    }

    /// Every unit of the map, in order (run, then batch).
    pub fn units(&self) -> Vec<UnitId> {
        let batches = self.cells.len().div_ceil(self.lanes);
        (0..self.runs.len())
            .flat_map(|run| (0..batches).map(move |batch| UnitId { run, batch }))
            .collect()
    }

    fn cells_of(&self, id: UnitId) -> &[(f64, f64)] {
        let start = id.batch * self.lanes;
        &self.cells[start..(start + self.lanes).min(self.cells.len())]
    }

    /// Lane-steps the units `ids` take (burn-in included; the burn-in's share estimated as
    /// at most 10 % of a run).
    pub fn lane_steps(&self, ids: &[UnitId]) -> u64 {
        ids.iter()
            .map(|&id| {
                let run = self.runs[id.run];
                let runs = self.spec.precision.map_or(self.spec.runs, |p| p.min_runs);
                (run.duration * 1.1 / self.spec.dt) as u64 * (self.cells_of(id).len() * runs) as u64
            })
            .sum()
    }

    /// A fingerprint of everything the units' bits depend on: units of two plans with the
    /// same fingerprint can be put together.
    pub fn fingerprint(&self) -> u64 {
        let s = &self.spec;
        let mut words: Vec<u64> =
            vec![self.cells.len() as u64, self.lanes as u64, s.runs as u64, s.seed];
        for &(ks, cs) in &self.cells {
            words.extend([ks.to_bits(), cs.to_bits()]);
        }
        for (run, (burn_in, _)) in self.runs.iter().zip(&self.prepared) {
            words.extend([run.law as u64, run.duration.to_bits(), burn_in.to_bits()]);
        }
        let v = s.vehicle;
        words.extend(
            [v.ms, v.mu, v.kt, s.dt, s.bounds.floor(), s.bounds.ceiling(), s.bounds.alpha()]
                .map(f64::to_bits),
        );
        words.extend([s.spectral.record_hz, s.spectral.band_hz].map(f64::to_bits));
        words.push(s.spectral.max_segment as u64);
        words.extend([s.scheme as u64, s.variance_reduction as u64]);
        if let Some(p) = s.precision {
            words.extend([p.target.to_bits(), p.min_runs as u64, p.max_runs as u64]);
            words.push(p.objectives as u64);
        }
        words.push(s.road.reference_psd(s.dt).to_bits());
        // The road's parameters (speed, cut-off, Gd(n0)) through its filters' bits.
        for f in [s.road.continuous(), s.road.discrete(s.dt)] {
            words.extend(f.a.iter().chain(&f.b).chain(&f.c).chain(&f.d).map(|v| v.to_bits()));
            words.push(f.noise.to_bits());
        }
        let text = format!("{}{}", s.road.name(), env!("CARGO_PKG_VERSION"));
        words.extend(text.bytes().map(u64::from));
        words.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &w| (h ^ w).wrapping_mul(0x1000_0000_01b3))
    }

    /// The job of a precision-targeted law: its classes of run length, each map cell's,
    /// and one job per class used, with the longest settling time of its cells as burn-in.
    fn precise_job(&self, run: LawRun, precision: Precision) -> Result<Job, SimError> {
        let spec = &self.spec;
        let plan = precision::plan(spec, run, &self.cells, &precision)?;
        let classes = plan
            .lengths
            .iter()
            .zip(&plan.burn_in)
            .map(|(&duration, b)| {
                b.map(|b| {
                    let params = spec.sim_params(LawRun { duration, ..run });
                    self.estimator.job(spec.vehicle, &params, &spec.spectral, b)
                })
                .transpose()
            })
            .collect::<Result<Vec<_>, SimError>>()?;
        Ok(Job::Precise { classes, class_of: plan.class_of, bias: plan.bias, precision })
    }

    /// Computes the units `ids` on the current threads, calling `done(result)` as each
    /// finishes (from worker threads) and `progress(lane_steps)` as batches finish runs.
    ///
    /// # Errors
    /// A blow-up (naming the point): the first in unit order.
    pub fn run_units(
        &self,
        ids: &[UnitId],
        progress: &(dyn Fn(u64) + Sync),
        done: &(dyn Fn(&UnitResult) + Sync),
    ) -> Result<Vec<UnitResult>, SimError> {
        // One job per run that has units here: its decimated roads are shared by them.
        let mut jobs: Vec<Option<Job>> = (0..self.runs.len()).map(|_| None).collect();
        for &id in ids {
            if jobs[id.run].is_none() {
                let params = self.spec.sim_params(self.runs[id.run]);
                let (burn_in, _) = self.prepared[id.run];
                let v = self.spec.vehicle;
                jobs[id.run] = Some(match self.spec.precision {
                    Some(p) => self.precise_job(self.runs[id.run], p)?,
                    None => {
                        Job::Fixed(self.estimator.job(v, &params, &self.spec.spectral, burn_in)?)
                    }
                });
            }
        }
        let results: Vec<Result<UnitResult, SimError>> = ids
            .par_iter()
            .map(|&id| {
                let job = jobs[id.run].as_ref().expect("a job per run");
                let gains = self.gains[id.run].as_deref();
                let (cells, timing) =
                    job.run(self.cells_of(id), id.batch * self.lanes, gains, progress)?;
                let r = UnitResult { id, cells, timing };
                done(&r);
                Ok(r)
            })
            .collect();
        let mut out = Vec::with_capacity(results.len());
        for r in results {
            out.push(r?);
        }
        // The roads' decimation belongs to the run, not to a unit: charged to its first unit.
        for (run, job) in jobs.iter().enumerate() {
            if let (Some(job), Some(first)) = (job, out.iter_mut().find(|u| u.id.run == run)) {
                first.timing.decimate_s = job.decimate_s();
            }
        }
        Ok(out)
    }

    /// Puts every unit of the map together: each law's cells in grid order, the control
    /// variate applied, `seconds` the wall time to report.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] naming the missing or repeated units.
    pub fn assemble(
        &self,
        mut results: Vec<UnitResult>,
        seconds: f64,
    ) -> Result<MapResult, SimError> {
        results.sort_by_key(|r| r.id);
        let want = self.units();
        let got: Vec<UnitId> = results.iter().map(|r| r.id).collect();
        if got != want {
            let missing = want.iter().filter(|u| !got.contains(u)).count();
            return Err(invalid(
                "units",
                format!("{} of {} (missing {missing})", got.len(), want.len()),
                "every unit of the map exactly once",
            ));
        }
        let mut maps: Vec<ControllerMap> = Vec::with_capacity(self.runs.len());
        let mut results = results.into_iter().peekable();
        for (index, (&run, &(burn_in, transient))) in
            self.runs.iter().zip(&self.prepared).enumerate()
        {
            let (dt, spectral) = (self.spec.dt, &self.spec.spectral);
            let (burn_steps, steps) = self.estimator.steps(dt, run.duration, burn_in, spectral)?;
            let band = self.estimator.band(dt, run.duration, spectral)?;
            let (max_hz, resolution_hz) = (band.map(|b| b.0), band.map(|b| b.1));
            let mut cells = Vec::with_capacity(self.cells.len());
            let mut timing = Timing::default();
            while let Some(r) = results.next_if(|r| r.id.run == index) {
                timing.simulate_s += r.timing.simulate_s;
                timing.decimate_s += r.timing.decimate_s;
                timing.spectral_s += r.timing.spectral_s;
                cells.extend(r.cells);
            }
            let plan = self
                .spec
                .precision
                .map(|p| precision::plan(&self.spec, run, &self.cells, &p))
                .transpose()?;
            maps.push(ControllerMap {
                plan,
                control: run.law,
                duration: run.duration,
                burn_in: burn_steps as f64 * self.spec.dt,
                cells,
                max_hz,
                resolution_hz,
                steps: (burn_steps, steps),
                timing,
                reference: None,
                transient,
            });
        }
        let companion_maps = maps.split_off(self.spec.laws.len());
        if self.spec.variance_reduction == VarianceReduction::ControlVariate {
            // Owned, since the semi-active maps beside them in `maps` are corrected in place.
            let passive: Vec<ControllerMap> = maps
                .iter()
                .filter(|m| m.control == Control::Passive)
                .chain(&companion_maps)
                .cloned()
                .collect();
            for m in maps.iter_mut().filter(|m| m.control.is_semi_active()) {
                let p = passive
                    .iter()
                    .find(|p| p.duration == m.duration)
                    .expect("a passive map of every semi-active duration");
                let (burn_steps, steps) = m.steps;
                let refs = variance::passive_references(
                    self.estimator,
                    self.spec.vehicle,
                    &self.cells,
                    self.spec.scheme,
                    self.spec.dt,
                    &*self.spec.road,
                    burn_steps,
                    steps,
                )?;
                for ((semi, pc), r) in m.cells.iter_mut().zip(&p.cells).zip(&refs) {
                    variance::apply(semi, pc, r);
                }
                m.reference = Some(refs);
            }
        }
        Ok(MapResult {
            spec: self.spec.clone(),
            exact: self.exact.clone(),
            maps,
            companions: companion_maps,
            threads: rayon::current_num_threads(),
            seconds,
        })
    }
}
