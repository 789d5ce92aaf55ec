//! The study's two summary tables (MISSION §7): for each law, the value at the minimum of
//! each minimised objective as a percentage of the passive value at the same
//! `(k_s, c_s)` (a paired comparison over the common roads), and where each minimum lies;
//! on a physical road also the minima over the cells that meet the design's
//! [`Constraints`] (MISSION §10: sag, working space, lift-off).

use ridemap_control::Control;
use ridemap_optimize::Optimum;

use crate::cells::CellEstimate;
use crate::map::MapResult;
use crate::objectives::{Objective, ObjectiveSet};
use crate::stats::{Estimate, mean_se};

pub use crate::constraints::{Constraints, TRAVEL_SIGMAS};

impl Constraints {
    /// Whether a cell's estimates meet every constraint.
    pub fn feasible(&self, cell: &CellEstimate) -> bool {
        self.admits(|o| cell.get(o).value)
    }
}

/// One optimum: where a law's objective is smallest, and how it compares with the
/// passive damper at the same (k_s, c_s).
#[derive(Debug, Clone, PartialEq)]
pub struct OptimumRow {
    /// The law.
    pub control: Control,
    /// The objective.
    pub objective: &'static Objective,
    /// Position of the minimum, N/m.
    pub k_s: f64,
    /// Position of the minimum, N·s/m.
    pub c_s: f64,
    /// The minimum and its standard error.
    pub value: Estimate,
    /// The passive value at the same point, when passive was simulated (mapped, or run
    /// as the control variate's companion): from a passive map of the same duration over
    /// the same roads when there is one (always with the control variate), else from the
    /// passive map (Groundhook's longer runs against the passive 600 s ones by default:
    /// then the pairing covers the first 600 s of each road only).
    pub passive: Option<Estimate>,
    /// Whether the minimum is over the cells that meet the map's constraints only.
    pub constrained: bool,
    /// `100 · value / passive` and its standard error from the per-run ratios: run `r` of
    /// both saw the same road, so the ratio is a paired comparison. For a map corrected by
    /// the control variate, `100 · value / exact passive` (the scheme's exact answer the
    /// correction used) and the corrected value's standard error.
    pub percent: Option<Estimate>,
}

/// The minimised objectives of `set`, in column order.
pub fn minimised(set: ObjectiveSet) -> impl Iterator<Item = &'static Objective> {
    set.iter().copied().filter(|o| o.minimised)
}

/// Every law × minimised objective: the unconstrained minima, then (where the map has
/// constraints) the minima over each law's feasible cells.
pub fn optima(result: &MapResult) -> Vec<OptimumRow> {
    let mut rows = optima_where(result, false);
    if !result.spec.constraints.is_empty() {
        rows.extend(optima_where(result, true));
    }
    rows
}

fn optima_where(result: &MapResult, constrained: bool) -> Vec<OptimumRow> {
    let constraints = result.spec.constraints;
    let passive_maps: Vec<_> = result.passive_maps().collect();
    let mut rows = Vec::new();
    for m in &result.maps {
        let passive = passive_maps
            .iter()
            .find(|p| p.duration == m.duration)
            .or(passive_maps.first())
            .copied();
        for o in minimised(result.objectives()) {
            let values: Vec<f64> = m.cells.iter().map(|c| c.get(o).value).collect();
            let admitted = |i: usize| !constrained || constraints.feasible(&m.cells[i]);
            let Ok(Some(opt)) = result.grid().argmin_where(&values, admitted) else { continue };
            let cell = m.cells[opt.index].get(o);
            let value = cell.estimate();
            let p = passive.map(|p| p.cells[opt.index].get(o));
            let corrected = m.reference.as_ref().and_then(|r| r[opt.index].0[o]);
            let percent = match corrected {
                Some(e) => {
                    Some(Estimate { value: 100.0 * value.value / e, se: 100.0 * value.se / e })
                }
                None => p.map(|p| {
                    let (_, se) = mean_se(cell.per_run.iter().zip(&p.per_run).map(|(x, y)| x / y));
                    Estimate { value: 100.0 * value.value / p.value, se: 100.0 * se }
                }),
            };
            rows.push(OptimumRow {
                control: m.control,
                objective: o,
                k_s: opt.ks,
                c_s: opt.cs,
                value,
                passive: p.map(|p| p.estimate()),
                constrained,
                percent,
            });
        }
    }
    rows
}

/// Where each minimised objective's exact passive map is smallest: over every cell, or
/// (`constrained`) over the cells whose exact values meet the map's constraints.
pub fn exact_optima(result: &MapResult, constrained: bool) -> Vec<(&'static Objective, Optimum)> {
    let c = result.spec.constraints;
    minimised(result.objectives())
        .filter_map(|o| {
            let values: Vec<f64> = result.exact.iter().map(|e| e[o]).collect();
            let admitted = |i: usize| !constrained || c.feasible_exact(&result.exact[i]);
            result.grid().argmin_where(&values, admitted).ok().flatten().map(|opt| (o, opt))
        })
        .collect()
}
