//! A whole response map: every law of a [`MapSpec`] over its grid, common random numbers
//! across cells and laws (run `r` of every cell sees road `(seed, r)`), the exact passive
//! objectives per cell, and the optional control variate.

use std::time::Instant;

use ridemap_control::Control;
use ridemap_integrators::stability;
use ridemap_model::PeakSearch;
use ridemap_optimize::Grid;

use crate::cells::{CellEstimate, Timing, cells_here};
use crate::error::SimError;
use crate::exact::PassiveSolution;
use crate::exact::Transient;
use crate::objectives::PerObjective;
use crate::simulate::{check_transient, prepare};
use crate::spec::{LawRun, MapSpec, VarianceReduction};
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
    /// Highest frequency of the spectral objectives, Hz.
    pub max_hz: f64,
    /// Welch bin spacing, Hz.
    pub resolution_hz: f64,
    /// Wall time, s.
    pub seconds: f64,
    /// Burn-in steps and recorded steps per run.
    pub steps: (u64, u64),
    /// Where the threads' time went.
    pub timing: Timing,
    /// When the control variate was applied (semi-active maps): the passive scheme's
    /// exact answers it used, per cell.
    pub reference: Option<Vec<PassiveReference>>,
    /// The worst start-up bias of the time-domain estimates where it exceeds
    /// `simulate::WARN_BIAS` (runs short against the slowest cell's settling).
    pub transient: Option<Transient>,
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

    /// The passive maps a law's map is compared with: the mapped passive one and the
    /// control variate's companions.
    pub fn passive_maps(&self) -> impl Iterator<Item = &ControllerMap> {
        self.maps.iter().filter(|m| m.control == Control::Passive).chain(&self.companions)
    }
}

/// Evaluates every law of `spec` over its grid, on `spec.parallelism`'s threads. Every
/// cell's stability is checked for every law before any simulation starts.
/// `start(total)` is called once with the lane-steps to do (burn-in included), then
/// `progress(done)` from the worker threads as batches finish their runs.
///
/// # Errors
/// Invalid settings, an unstable cell (named), or a blow-up (named).
pub fn evaluate(
    spec: &MapSpec,
    start: impl FnOnce(u64) + Send,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<MapResult, SimError> {
    spec.validate()?;
    spec.parallelism.install(|| evaluate_here(spec, start, progress))?
}

/// The control variate's passive companions, as law runs.
fn companion_runs(durations: &[f64]) -> Vec<LawRun> {
    durations.iter().map(|&duration| LawRun { law: Control::Passive, duration }).collect()
}

fn evaluate_here(
    spec: &MapSpec,
    start: impl FnOnce(u64),
    progress: &(dyn Fn(u64) + Sync),
) -> Result<MapResult, SimError> {
    let t0 = Instant::now();
    let cells = spec.grid.cells();
    let search = PeakSearch::default();
    let mut exact = Vec::with_capacity(cells.len());
    for &(ks, cs) in &cells {
        let c = spec.vehicle.at(ks, cs).build()?;
        for run in &spec.laws {
            stability::check(&c, run.law, spec.bounds, spec.scheme, spec.dt)?;
        }
        exact.push(PassiveSolution::new(c, &*spec.road, &search).values()?);
    }
    let control_variate = spec.variance_reduction == VarianceReduction::ControlVariate;
    // Semi-active maps whose duration no passive map shares need a passive companion on
    // the same roads for the control variate.
    let passive_duration = spec.laws.iter().find(|r| r.law == Control::Passive).map(|r| r.duration);
    let mut companions: Vec<f64> = Vec::new();
    if control_variate {
        for r in spec.laws.iter().filter(|r| r.law.is_semi_active()) {
            if passive_duration != Some(r.duration) && !companions.contains(&r.duration) {
                companions.push(r.duration);
            }
        }
    }
    // The automatic burn-in is at most 10 % of a run.
    let total: f64 =
        (spec.laws.iter().map(|r| r.duration).sum::<f64>() + companions.iter().sum::<f64>()) * 1.1
            / spec.dt
            * (cells.len() * spec.runs) as f64;
    start(total as u64);
    // Every law's burn-in and start-up transient, checked before any simulation.
    let plan = spec.spectral.plan(spec.dt)?;
    let mut checked = Vec::new();
    for &run in spec.laws.iter().chain(&companion_runs(&companions)) {
        let params = spec.sim_params(run);
        let burn_in = prepare(spec.vehicle, &cells, &params)?;
        let (steps, _, _) = plan.records(run.duration, spec.dt, "duration")?;
        let field = format!("duration of {}", run.law);
        let transient = check_transient(
            spec.vehicle,
            &cells,
            &params,
            plan.burn_steps(burn_in, spec.dt),
            steps,
            &field,
        )?;
        checked.push((run, burn_in, transient));
    }
    let prepared = |run: LawRun| {
        checked.iter().find(|(r, _, _)| *r == run).map(|&(_, b, t)| (b, t)).expect("checked")
    };
    let run_one = |run: LawRun| -> Result<ControllerMap, SimError> {
        let t = Instant::now();
        let params = spec.sim_params(run);
        let (burn_in, transient) = prepared(run);
        let info =
            cells_here(spec.vehicle, &cells, &params, &spec.spectral, progress, Some(burn_in))?;
        Ok(ControllerMap {
            control: run.law,
            duration: run.duration,
            burn_in: info.burn_in,
            cells: info.cells,
            max_hz: info.max_hz,
            resolution_hz: info.resolution_hz,
            seconds: t.elapsed().as_secs_f64(),
            steps: (info.burn_steps, info.steps),
            timing: info.timing,
            reference: None,
            transient,
        })
    };
    let mut maps = Vec::with_capacity(spec.laws.len());
    for &run in &spec.laws {
        maps.push(run_one(run)?);
    }
    let mut companion_maps = Vec::with_capacity(companions.len());
    for run in companion_runs(&companions) {
        companion_maps.push(run_one(run)?);
    }
    if control_variate {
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
                spec.vehicle,
                &cells,
                spec.scheme,
                spec.dt,
                &*spec.road,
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
        spec: spec.clone(),
        exact,
        maps,
        companions: companion_maps,
        threads: rayon::current_num_threads(),
        seconds: t0.elapsed().as_secs_f64(),
    })
}
