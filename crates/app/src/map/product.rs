//! A map's computed product: what its writers read, computed once from the assembled map.
//!
//! [`MapProduct::new`] does every piece of numerical work the files need beyond the map
//! itself — the optima, the refined optima (Nelder–Mead; with `refine`, simulations), the
//! exact optima, the Pareto fronts (the map's or, with `refine`, simulated; the passive
//! car's exact front), the ideal active suspension at the optima, and the named grids of
//! `map.nc` — and only what the chosen formats read. The writers ([`super::WRITERS`]) are
//! then pure functions of it: they format and write, they compute nothing.
//!
//! What a product holds depends on the map's objectives, not on asking the road: a map
//! whose objectives are read from spectra (the white road's) has a coherence column and the
//! white active reference; one with the weighted acceleration and the travel (a physical
//! road's) has the comfort table, `travel_rms` beside the fronts' points and the LQR car's
//! cost.

use ridemap_engine::cells::CellEstimate;
use ridemap_engine::control::Control;
use ridemap_engine::exact::{ActiveSolution, WhiteActive, active_cost, active_lqr, active_white};
use ridemap_engine::objectives::{
    ACC_RMS, ACC_W_RMS, LIFT_OFF, MS_ACC, Objective, ObjectiveSet, RMS_H1, SAG, TRAVEL_RMS,
    TYRE_LOAD_RMS,
};
use ridemap_engine::optima::{OptimumRow, exact_optima, optima};
use ridemap_engine::optimize::Optimum;
use ridemap_engine::pareto::{
    Front, exact_front, exact_front_from, map_fronts, pair, simulated_front,
};
use ridemap_engine::refine::{RefinedRow, refine_map};
use ridemap_engine::{ControllerMap, Estimate, MapResult, ObjectiveEstimate, SimError};

use crate::map::dataset::{MapDataset, dataset};
use crate::map::write::Formats;
use crate::map::{MapConfig, Provenance};
use crate::run::{Message, Observer};

/// ε-levels of the passive car's exact front (between its two refined optima).
const EXACT_LEVELS: usize = 32;

/// A map with everything its chosen writers read, computed.
#[derive(Debug)]
pub struct MapProduct<'a> {
    /// The assembled map.
    pub result: &'a MapResult,
    /// The settings it was made from (the manifest's `config`).
    pub config: &'a MapConfig,
    /// Where it came from.
    pub provenance: &'a Provenance,
    /// The formats to write (the manifest always among them).
    pub formats: Formats,
    /// The map's objectives, in column order.
    pub objectives: ObjectiveSet,
    /// Whether the map's objectives include ones read from spectra (then its cells have a
    /// coherence).
    pub spectral: bool,
    /// The map as named grids (`map.nc`), when a chosen format reads it.
    pub dataset: Option<MapDataset>,
    /// The optima, refinements, fronts and the active reference, when a chosen format
    /// reads them.
    pub analysis: Option<Analysis>,
}

/// The optima of a map and what is computed from them.
#[derive(Debug)]
pub struct Analysis {
    /// Every law × minimised objective's best cell, unconstrained then constrained.
    pub optima: Vec<OptimumRow>,
    /// The passive car's exact map's best cells, over every cell.
    pub exact_optima: Vec<(&'static Objective, Optimum)>,
    /// The same over the cells whose exact values meet the constraints (none without).
    pub exact_optima_constrained: Vec<(&'static Objective, Optimum)>,
    /// The refined optima (the passive car's exact ones; with `refine`, every law's).
    pub refined: Vec<RefinedRow>,
    /// Every law's front of comfort against road holding (from its cells, or simulated
    /// with `refine`), then the passive car's exact front.
    pub fronts: Vec<Front>,
    /// Whether the fronts' points carry `travel_rms`.
    pub travel: bool,
    /// The comfort pair of the fronts: (comfort, road holding).
    pub pair: (&'static Objective, &'static Objective),
    /// Whether the map has the objectives of the comfort table (the weighted acceleration,
    /// travel, tyre load, lift-off and sag).
    pub comfort: bool,
    /// The ideal active suspension at each law's optimum.
    pub active: Active,
}

/// The ideal active suspension (`active-lqr`, exact) beside each law's optimum.
#[derive(Debug)]
pub enum Active {
    /// At each law's (constrained) comfort optimum's `k_s`, the LQR car's cost `J` beside
    /// the law's own (maps with the acceleration, tyre load and travel).
    Lqr(Vec<LqrRow>),
    /// At each law's `rms_h1` optimum's `k_s`, the LQR car's exact study objectives (maps
    /// with the study's spectral objectives).
    White(Vec<WhiteRow>),
}

/// One law's row of [`Active::Lqr`].
#[derive(Debug)]
pub struct LqrRow {
    /// The law.
    pub control: Control,
    /// The optimum's stiffness, N/m.
    pub k_s: f64,
    /// The law's `J` from its simulated values, (m/s²)², with its standard error over runs.
    pub j: Estimate,
    /// The law's exact `J` (the passive car at a grid cell).
    pub j_exact: Option<f64>,
    /// The LQR car with the same spring.
    pub lqr: ActiveSolution,
}

/// One law's row of [`Active::White`].
#[derive(Debug)]
pub struct WhiteRow {
    /// The law.
    pub control: Control,
    /// The optimum's stiffness, N/m.
    pub k_s: f64,
    /// The law's `rms_h1` there.
    pub rms_h1: Estimate,
    /// The law's `ms_acc` there.
    pub ms_acc: ObjectiveEstimate,
    /// The LQR car with the same spring.
    pub lqr: WhiteActive,
}

impl<'a> MapProduct<'a> {
    /// The product of `result` (made from `config`): everything the formats of `config`
    /// read, computed on the map's parallelism. The refinement's notes go to `observer`.
    ///
    /// # Errors
    /// A bad `formats` setting; the engine's errors of the refinement or the fronts.
    pub fn new(
        result: &'a MapResult,
        config: &'a MapConfig,
        provenance: &'a Provenance,
        observer: &dyn Observer,
    ) -> Result<Self, SimError> {
        let formats = config.formats()?;
        let objectives = result.objectives();
        let dataset = if formats.reads_dataset() { Some(dataset(result)?) } else { None };
        let analysis = if formats.reads_analysis() {
            Some(Analysis::new(result, config.refine, observer)?)
        } else {
            None
        };
        Ok(Self {
            result,
            config,
            provenance,
            formats,
            objectives,
            spectral: objectives.iter().any(|o| o.is_spectral()),
            dataset,
            analysis,
        })
    }

    /// The analysis, which a writer that reads it finds computed.
    ///
    /// # Errors
    /// [`SimError::Io`] when the product was made for formats that do not read it.
    pub fn analysis(&self) -> Result<&Analysis, SimError> {
        self.analysis.as_ref().ok_or_else(|| {
            SimError::Io("the map's product was made without its optima for this format".into())
        })
    }

    /// Whether the map has every one of `set`.
    pub fn has(&self, set: &[&Objective]) -> bool {
        has(self.objectives, set)
    }
}

fn has(objectives: ObjectiveSet, set: &[&Objective]) -> bool {
    set.iter().all(|o| objectives.iter().any(|x| x.name == o.name))
}

impl Analysis {
    /// The optima of `result`, refined (by simulation too with `refine`), its fronts and
    /// the active reference.
    ///
    /// # Errors
    /// The engine's errors of the refinement or the fronts.
    pub fn new(
        result: &MapResult,
        refine: bool,
        observer: &dyn Observer,
    ) -> Result<Self, SimError> {
        let spec = &result.spec;
        let rows = optima(result);
        if refine {
            observer.message(Message::Note(
                "refining every law's optima by simulation (--refine)".into(),
            ));
        }
        let refined = spec.parallelism.install(|| refine_map(result, refine))??;
        let mut fronts = map_fronts(result);
        fronts.pop();
        if refine {
            observer.message(Message::Note(
                "refining every law's Pareto front by simulation (--refine)".into(),
            ));
            for (front, law) in fronts.iter_mut().zip(&spec.laws) {
                *front = spec.parallelism.install(|| simulated_front(result, *law, 4))??;
            }
        }
        // The passive car's exact front, between the exact optima refined above (under the
        // map's constraints, as the front's).
        let (c, r) = pair(spec);
        let constrained = !spec.constraints.is_empty();
        let end = |o: &Objective| {
            refined
                .iter()
                .find(|row| {
                    row.constrained == constrained
                        && row.refined.exact
                        && row.refined.objective.name == o.name
                })
                .map(|row| row.refined.optimum)
        };
        let exact = match (end(c), end(r)) {
            (Some(a), Some(b)) => {
                spec.parallelism.install(|| exact_front_from(result, EXACT_LEVELS, [a, b]))
            }
            _ => spec.parallelism.install(|| exact_front(result, EXACT_LEVELS)),
        };
        fronts.push(exact??);
        let objectives = result.objectives();
        let lqr = [&ACC_RMS, &TYRE_LOAD_RMS, &TRAVEL_RMS];
        let active = if has(objectives, &lqr) {
            Active::Lqr(lqr_rows(result, &rows))
        } else if has(objectives, &[&RMS_H1, &MS_ACC]) {
            Active::White(white_rows(result, &rows))
        } else {
            Active::White(Vec::new())
        };
        Ok(Self {
            exact_optima: exact_optima(result, false),
            exact_optima_constrained: if constrained {
                exact_optima(result, true)
            } else {
                Vec::new()
            },
            optima: rows,
            refined,
            fronts,
            travel: has(objectives, &[&TRAVEL_RMS]),
            pair: (c, r),
            comfort: has(objectives, &[&ACC_W_RMS, &TRAVEL_RMS, &TYRE_LOAD_RMS, &LIFT_OFF, &SAG]),
            active,
        })
    }

    /// The exact optima, over every cell or the feasible ones.
    pub fn exact_optima(&self, constrained: bool) -> &[(&'static Objective, Optimum)] {
        if constrained { &self.exact_optima_constrained } else { &self.exact_optima }
    }
}

/// The law's (constrained) comfort optimum, the minimum of `acc_w_rms`.
pub(crate) fn comfort_row(
    rows: &[OptimumRow],
    law: Control,
    constrained: bool,
) -> Option<&OptimumRow> {
    rows.iter().find(|r| {
        r.control == law && r.objective.name == ACC_W_RMS.name && r.constrained == constrained
    })
}

/// The cell of `m` an optimum row lies at.
pub(crate) fn cell_at<'m>(m: &'m ControllerMap, r: &OptimumRow) -> Option<&'m CellEstimate> {
    m.cells.iter().find(|c| c.ks == r.k_s && c.cs == r.c_s)
}

/// At each law's (constrained) comfort optimum, the LQR car with its spring and the law's
/// `J` (simulated, and exact for the passive car).
fn lqr_rows(result: &MapResult, rows: &[OptimumRow]) -> Vec<LqrRow> {
    let constrained = !result.spec.constraints.is_empty();
    let v = result.spec.vehicle;
    let cells = result.spec.grid.cells();
    let mut out = Vec::new();
    for m in &result.maps {
        let Some(r) = comfort_row(rows, m.control, constrained) else { continue };
        let Some(cell) = cell_at(m, r) else { continue };
        let Ok(car) = v.at(r.k_s, r.c_s).build() else { continue };
        let Ok(lqr) = active_lqr(&car, &*result.spec.road) else { continue };
        let scale = car.kt() / ((car.ms() + car.mu()) * 9.81);
        let j_of = |acc: f64, tyre: f64, travel: f64| {
            active_cost(&car, acc.powi(2), (tyre / scale).powi(2), travel.powi(2))
        };
        let (acc, tyre, travel) =
            (cell.get(&ACC_RMS), cell.get(&TYRE_LOAD_RMS), cell.get(&TRAVEL_RMS));
        // The objectives' values are the square roots of the runs' mean mean squares, so J of
        // the values is the mean of the runs' J; its standard error is their spread's.
        let j = j_of(acc.value, tyre.value, travel.value);
        let per_run = (0..acc.per_run.len().min(tyre.per_run.len()).min(travel.per_run.len()))
            .map(|k| j_of(acc.per_run[k], tyre.per_run[k], travel.per_run[k]));
        let (_, j_se) = ridemap_engine::mean_se(per_run);
        let j_exact = (m.control == Control::Passive)
            .then(|| cells.iter().position(|&(ks, cs)| ks == r.k_s && cs == r.c_s))
            .flatten()
            .map(|i| {
                let e = &result.exact[i];
                j_of(e[&ACC_RMS], e[&TYRE_LOAD_RMS], e[&TRAVEL_RMS])
            });
        out.push(LqrRow {
            control: m.control,
            k_s: r.k_s,
            j: Estimate { value: j, se: j_se },
            j_exact,
            lqr,
        });
    }
    out
}

/// At each law's `rms_h1` optimum, the LQR car with its spring on the white road.
fn white_rows(result: &MapResult, rows: &[OptimumRow]) -> Vec<WhiteRow> {
    let search = ridemap_engine::model::PeakSearch::default();
    let mut out = Vec::new();
    for m in &result.maps {
        let Some(r) = rows
            .iter()
            .find(|r| r.control == m.control && r.objective.name == RMS_H1.name && !r.constrained)
        else {
            continue;
        };
        let Some(cell) = cell_at(m, r) else { continue };
        let Ok(car) = result.spec.vehicle.at(r.k_s, r.c_s).build() else { continue };
        let Ok(lqr) = active_white(&car, &search) else { continue };
        out.push(WhiteRow {
            control: m.control,
            k_s: r.k_s,
            rms_h1: r.value,
            ms_acc: cell.get(&MS_ACC).clone(),
            lqr,
        });
    }
    out
}

/// A precision-targeted law's plan over the map's cells (the engine's, made once).
pub(crate) fn precision_plan(
    result: &MapResult,
    m: &ControllerMap,
) -> Result<ridemap_engine::precision::Plan, SimError> {
    debug_assert!(result.spec.precision.is_some(), "a precision-targeted map");
    m.plan.clone().ok_or_else(|| {
        ridemap_engine::invalid("precision", m.control, "must be set for a precision map's plan")
    })
}

/// Each cell's run length, s: its precision class's, or the law's.
pub(crate) fn cell_durations(result: &MapResult, m: &ControllerMap) -> Result<Vec<f64>, SimError> {
    if result.spec.precision.is_none() {
        return Ok(vec![m.duration; m.cells.len()]);
    }
    let plan = precision_plan(result, m)?;
    Ok((0..m.cells.len()).map(|i| plan.duration(i)).collect())
}

/// The runs a cell took (every objective has one value per run).
pub(crate) fn cell_runs(cell: &CellEstimate) -> usize {
    cell.objectives.iter().next().map_or(0, |(_, e)| e.per_run.len())
}
