//! Pareto fronts of comfort against road holding (MISSION §11): per law, the map's cells
//! that no other cell beats in both; for the passive car, the exact front, refined between
//! the grid's cells by the ε-constraint method.
//!
//! The pair: `rms_h1` against `roadhold` on the white road (the study's), `acc_w_rms`
//! against `tyre_load_rms` on a physical one, with `travel_rms` beside each point there.
//! A map's constraints apply: only feasible cells (points) take part.
//!
//! The exact front: for levels `ε` spread evenly between the road-holding values at the
//! front's two ends, minimise the exact comfort subject to `road holding ≤ ε` (an extreme
//! barrier, [`NelderMead`] over `(ln k_s, ln c_s)` in the grid's box, from the best
//! feasible cell of the exact grid), plus each objective's own minimum; the non-dominated
//! points of all of them.
//!
//! A simulated front ([`simulated_front`], any law; `map --refine`): the same ε-constraint
//! searches on the law's estimates over the map's roads (common random numbers, the burn-in
//! the map's cells used, as `refine`'s), from the best feasible cell of the law's map for
//! each level, with a smaller budget; the front is the non-dominated set of the map's front
//! cells and every point the searches evaluated, each with its estimate over the map's
//! roads. Like the map's cells, those values are the least of many noisy ones, so biased
//! low along the front by about a standard error.

use rayon::prelude::*;
use ridemap_control::Control;
use ridemap_model::PeakSearch;
use ridemap_optimize::{BatchProblem, NelderMead};

use crate::error::SimError;
use crate::exact::PassiveSolution;
use crate::map::MapResult;
use crate::objectives::{
    ACC_W_RMS, Objective, PerObjective, RMS_H1, ROADHOLD, TRAVEL_RMS, TYRE_LOAD_RMS,
};
use crate::optima::Constraints;
use crate::refine::estimates_at;
use crate::simulate::{Estimate, ObjectiveEstimate, prepare};
use crate::spec::{BurnIn, LawRun, MapSpec, SimParams};

/// The comfort and road-holding objectives of a road's family.
pub fn pair(spec: &MapSpec) -> (&'static Objective, &'static Objective) {
    if spec.road.physical() { (&ACC_W_RMS, &TYRE_LOAD_RMS) } else { (&RMS_H1, &ROADHOLD) }
}

/// One point of a front.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrontPoint {
    /// Stiffness, N/m.
    pub ks: f64,
    /// Damping, N·s/m.
    pub cs: f64,
    /// The comfort objective (standard error 0 when exact).
    pub comfort: Estimate,
    /// The road-holding objective.
    pub road: Estimate,
    /// `travel_rms` there, m (a physical road).
    pub travel: Option<f64>,
}

/// One law's front, sorted by comfort (best first).
#[derive(Debug, Clone, PartialEq)]
pub struct Front {
    /// The law.
    pub law: Control,
    /// Whether from exact values (the passive car).
    pub exact: bool,
    /// Whether refined between the grid's cells.
    pub refined: bool,
    /// The points.
    pub points: Vec<FrontPoint>,
}

/// The indices of the non-dominated points of `(a, b)` pairs (both minimised), sorted by
/// `a`: a point is dominated when another is no worse in both and better in one. Pairs
/// with a non-finite value never take part.
pub fn non_dominated(values: &[(f64, f64)]) -> Vec<usize> {
    let mut idx: Vec<usize> =
        (0..values.len()).filter(|&i| values[i].0.is_finite() && values[i].1.is_finite()).collect();
    idx.sort_by(|&i, &j| {
        values[i].0.total_cmp(&values[j].0).then(values[i].1.total_cmp(&values[j].1))
    });
    let mut out = Vec::new();
    let mut best_b = f64::INFINITY;
    for i in idx {
        if values[i].1 < best_b {
            best_b = values[i].1;
            out.push(i);
        }
    }
    out
}

/// Every mapped law's front from its cells, and the passive car's exact front over the
/// exact grid (not refined).
pub fn map_fronts(result: &MapResult) -> Vec<Front> {
    let spec = &result.spec;
    let (c, r) = pair(spec);
    let physical = spec.road.physical();
    let mut fronts = Vec::new();
    for m in &result.maps {
        let feasible: Vec<bool> =
            m.cells.iter().map(|cell| spec.constraints.feasible(cell)).collect();
        let values: Vec<(f64, f64)> = m
            .cells
            .iter()
            .zip(&feasible)
            .map(
                |(cell, &ok)| {
                    if ok { (cell.get(c).value, cell.get(r).value) } else { (f64::NAN, f64::NAN) }
                },
            )
            .collect();
        let points = non_dominated(&values)
            .into_iter()
            .map(|i| {
                let cell = &m.cells[i];
                FrontPoint {
                    ks: cell.ks,
                    cs: cell.cs,
                    comfort: cell.get(c).estimate(),
                    road: cell.get(r).estimate(),
                    travel: physical.then(|| cell.get(&TRAVEL_RMS).value),
                }
            })
            .collect();
        fronts.push(Front { law: m.control, exact: false, refined: false, points });
    }
    let cells = spec.grid.cells();
    let values: Vec<(f64, f64)> =
        result
            .exact
            .iter()
            .map(|e| {
                if spec.constraints.feasible_exact(e) { (e[c], e[r]) } else { (f64::NAN, f64::NAN) }
            })
            .collect();
    let points = non_dominated(&values)
        .into_iter()
        .map(|i| exact_point(cells[i], &result.exact[i], c, r, physical))
        .collect();
    fronts.push(Front { law: Control::Passive, exact: true, refined: false, points });
    fronts
}

fn exact_point(
    (ks, cs): (f64, f64),
    e: &PerObjective<f64>,
    c: &Objective,
    r: &Objective,
    physical: bool,
) -> FrontPoint {
    FrontPoint {
        ks,
        cs,
        comfort: Estimate { value: e[c], se: 0.0 },
        road: Estimate { value: e[r], se: 0.0 },
        travel: physical.then(|| e[&TRAVEL_RMS]),
    }
}

/// Exact values at points, in order.
fn exact_values(spec: &MapSpec, pts: &[(f64, f64)]) -> Result<Vec<PerObjective<f64>>, SimError> {
    let search = PeakSearch::default();
    spec.parallelism.install(|| {
        pts.par_iter()
            .map(|&(ks, cs)| {
                let car = spec.vehicle.at(ks, cs).build()?;
                PassiveSolution::new(car, &*spec.road, &search).values()
            })
            .collect::<Result<Vec<_>, SimError>>()
    })?
}

/// Minimise `c` subject to `r ≤ eps` and the map's constraints, on exact values.
struct Level<'a> {
    spec: &'a MapSpec,
    c: &'a Objective,
    r: &'a Objective,
    eps: f64,
    constraints: Constraints,
    /// Every point evaluated, with its values, for the front.
    seen: Vec<((f64, f64), PerObjective<f64>)>,
}

impl BatchProblem<2> for Level<'_> {
    type Error = SimError;
    fn evaluate(&mut self, points: &[[f64; 2]]) -> Result<Vec<f64>, SimError> {
        let pts: Vec<(f64, f64)> = points.iter().map(|p| (p[0].exp(), p[1].exp())).collect();
        let vals = exact_values(self.spec, &pts)?;
        let out = vals
            .iter()
            .map(|v| {
                if v[self.r] <= self.eps && self.constraints.feasible_exact(v) {
                    v[self.c]
                } else {
                    f64::INFINITY
                }
            })
            .collect();
        self.seen.extend(pts.into_iter().zip(vals));
        Ok(out)
    }
}

/// The grid's box in `(ln k_s, ln c_s)`, `(lo, hi)`, and its smaller cell spacing there
/// (the searches' initial step).
fn log_box(spec: &MapSpec) -> ([f64; 2], [f64; 2], f64) {
    let g = spec.grid;
    let lo = [g.ks.at(0).ln(), g.cs.at(0).ln()];
    let hi = [g.ks.at(g.ks.len() - 1).ln(), g.cs.at(g.cs.len() - 1).ln()];
    let step =
        ((hi[0] - lo[0]) / (g.ks.len() - 1) as f64).min((hi[1] - lo[1]) / (g.cs.len() - 1) as f64);
    (lo, hi, step)
}

/// `levels` road-holding levels `ε` spread evenly from the front's comfort end down to its
/// best road holding, then `∞` (comfort's own minimum); `None` for an empty front.
fn eps_levels(front: &Front, levels: usize) -> Option<Vec<f64>> {
    let (top, bottom) = (front.points.first()?.road.value, front.points.last()?.road.value);
    let mut eps: Vec<f64> =
        (0..levels).map(|k| top + (bottom - top) * (k as f64 + 0.5) / levels as f64).collect();
    eps.push(f64::INFINITY);
    Some(eps)
}

/// The passive car's exact front refined between the grid's cells: `levels` ε-constraint
/// searches and the two objectives' own minima, the non-dominated points of everything
/// they evaluated that meets the constraints (so the front is dense where the searches
/// went).
///
/// # Errors
/// A Lyapunov equation that cannot be solved at an evaluated point.
pub fn exact_front(result: &MapResult, levels: usize) -> Result<Front, SimError> {
    let spec = &result.spec;
    let (c, r) = pair(spec);
    let physical = spec.road.physical();
    let grid = map_fronts(result).pop().expect("the exact front");
    let cells = spec.grid.cells();
    let (lo, hi, step) = log_box(spec);
    let mut nm = NelderMead::default();
    (nm.step, nm.x_tol, nm.f_tol, nm.max_evaluations, nm.restarts) = (step, 1e-6, 1e-9, 800, 1);
    let Some(eps) = eps_levels(&grid, levels) else {
        return Ok(Front { refined: true, ..grid });
    };
    let mut seen: Vec<((f64, f64), PerObjective<f64>)> =
        cells.iter().copied().zip(result.exact.iter().cloned()).collect();
    for (k, &e) in eps.iter().enumerate() {
        // The best feasible cell for this level.
        let start = (0..cells.len())
            .filter(|&i| {
                result.exact[i][r] <= e && spec.constraints.feasible_exact(&result.exact[i])
            })
            .min_by(|&a, &b| result.exact[a][c].total_cmp(&result.exact[b][c]));
        let Some(start) = start else { continue };
        let mut level =
            Level { spec, c, r, eps: e, constraints: spec.constraints, seen: Vec::new() };
        let x0 = [cells[start].0.ln(), cells[start].1.ln()];
        nm.minimize(&mut level, x0, lo, hi)?;
        seen.extend(level.seen);
        // And the road holding's own minimum, once.
        if k == 0 {
            let mut own = Level {
                spec,
                c: r,
                r,
                eps: f64::INFINITY,
                constraints: spec.constraints,
                seen: Vec::new(),
            };
            let best = (0..cells.len())
                .filter(|&i| spec.constraints.feasible_exact(&result.exact[i]))
                .min_by(|&a, &b| result.exact[a][r].total_cmp(&result.exact[b][r]))
                .unwrap_or(start);
            nm.minimize(&mut own, [cells[best].0.ln(), cells[best].1.ln()], lo, hi)?;
            seen.extend(own.seen);
        }
    }
    let values: Vec<(f64, f64)> =
        seen.iter()
            .map(|(_, v)| {
                if spec.constraints.feasible_exact(v) { (v[c], v[r]) } else { (f64::NAN, f64::NAN) }
            })
            .collect();
    let points = non_dominated(&values)
        .into_iter()
        .map(|i| exact_point(seen[i].0, &seen[i].1, c, r, physical))
        .collect();
    Ok(Front { law: Control::Passive, exact: true, refined: true, points })
}

/// Minimise `minimise` (`c` or `r`) subject to `r ≤ eps` and the map's constraints, on a
/// law's estimates over the map's roads.
struct SimLevel<'a> {
    spec: &'a MapSpec,
    params: &'a SimParams,
    c: &'a Objective,
    r: &'a Objective,
    minimise: &'a Objective,
    eps: f64,
    /// Every point evaluated that meets the constraints, as a front point.
    seen: Vec<FrontPoint>,
}

impl BatchProblem<2> for SimLevel<'_> {
    type Error = SimError;
    fn evaluate(&mut self, points: &[[f64; 2]]) -> Result<Vec<f64>, SimError> {
        let pts: Vec<(f64, f64)> = points.iter().map(|p| (p[0].exp(), p[1].exp())).collect();
        let vals = estimates_at(self.spec, self.params, &pts)?;
        let physical = self.spec.road.physical();
        let mut out = Vec::with_capacity(pts.len());
        for (&(ks, cs), e) in pts.iter().zip(&vals) {
            let est = |o: &Objective| {
                let x: &ObjectiveEstimate = &e[o];
                Estimate { value: x.value, se: x.se }
            };
            let (comfort, road) = (est(self.c), est(self.r));
            let feasible = self.spec.constraints.admits(|x| e[x].value);
            if feasible {
                let travel = physical.then(|| e[&TRAVEL_RMS].value);
                self.seen.push(FrontPoint { ks, cs, comfort, road, travel });
            }
            let value = e[self.minimise].value;
            out.push(if feasible && road.value <= self.eps { value } else { f64::INFINITY });
        }
        Ok(out)
    }
}

/// The simulated Nelder–Mead of a front's searches: to 1e-2 in ln k_s and ln c_s (1 % in
/// the parameters) and 1e-4 in value, at most 60 points, no restart.
pub fn front_solver() -> NelderMead {
    let mut nm = NelderMead::default();
    (nm.x_tol, nm.f_tol, nm.max_evaluations, nm.restarts) = (1e-2, 1e-4, 60, 0);
    nm
}

/// `law`'s front refined between the map's cells by simulation: `levels` ε-constraint
/// searches and the road holding's own minimum on the law's estimates over the map's roads
/// (see the module docs), each with [`front_solver`].
///
/// # Errors
/// A law the map did not run; the engine's errors at an evaluated point (an unstable point,
/// a blow-up).
pub fn simulated_front(result: &MapResult, law: LawRun, levels: usize) -> Result<Front, SimError> {
    let spec = &result.spec;
    let (c, r) = pair(spec);
    let index = result
        .maps
        .iter()
        .position(|m| m.control == law.law)
        .ok_or_else(|| crate::error::invalid("control", law.law, "must be a mapped law"))?;
    let m = &result.maps[index];
    let grid = map_fronts(result).swap_remove(index);
    let cells = spec.grid.cells();
    let mut params = spec.sim_params(law);
    params.burn_in = BurnIn::Seconds(prepare(spec.vehicle, &cells, &params)?);
    let (lo, hi, step) = log_box(spec);
    let mut nm = front_solver();
    nm.step = step;
    let Some(eps) = eps_levels(&grid, levels) else {
        return Ok(Front { refined: true, ..grid });
    };
    let feasible: Vec<bool> = m.cells.iter().map(|cell| spec.constraints.feasible(cell)).collect();
    let mut seen = grid.points.clone();
    let mut searches: Vec<(&Objective, f64)> = eps.iter().map(|&e| (c, e)).collect();
    searches.push((r, f64::INFINITY));
    for (objective, e) in searches {
        let start = (0..cells.len())
            .filter(|&i| feasible[i] && m.cells[i].get(r).value <= e)
            .min_by(|&a, &b| {
                m.cells[a].get(objective).value.total_cmp(&m.cells[b].get(objective).value)
            });
        let Some(start) = start else { continue };
        let mut level =
            SimLevel { spec, params: &params, c, r, minimise: objective, eps: e, seen: Vec::new() };
        nm.minimize(&mut level, [cells[start].0.ln(), cells[start].1.ln()], lo, hi)?;
        seen.extend(level.seen);
    }
    let values: Vec<(f64, f64)> = seen.iter().map(|p| (p.comfort.value, p.road.value)).collect();
    let points = non_dominated(&values).into_iter().map(|i| seen[i]).collect();
    Ok(Front { law: law.law, exact: false, refined: true, points })
}
