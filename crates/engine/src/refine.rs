//! The continuous optimum of one objective (MISSION §11): Nelder–Mead over
//! `(ln k_s, ln c_s)` inside a map's grid box, started from the map's best cell.
//!
//! - **Exact** (`exact`, the passive car): the objective is the exact value
//!   ([`crate::exact::PassiveSolution`]); the start map is the exact map of the grid. Nelder–Mead's
//!   point is then polished by nested golden sections (inner over ln c_s, outer over
//!   ln k_s), which converge on a minimax's ridge (the roadhold optimum, where two peaks
//!   tie) where the simplex stalls about 1e-6 above the optimum.
//! - **Simulated** (any law): the objective is the estimate over the map's roads — common
//!   random numbers: every point sees the same `runs` roads, with the burn-in the start
//!   map used, so the objective is a deterministic function of the point and the search
//!   converges on it; every Nelder–Mead batch (up to four candidates) runs as one batch of
//!   lanes. At the optimum found, a final evaluation with `final_runs` roads (the map's
//!   and more) gives the value and its standard error. No variance reduction.
//! - Constraints ([`crate::optima::Constraints`], a physical road's): an infeasible point counts as
//!   infinitely bad (an extreme barrier); the start is the best feasible cell.
//!
//! Simulated time is counted as the kernel does its work, per point and run: burn-in and
//! duration, so the start map's and the search's are comparable with a map's.

use rayon::prelude::*;
use ridemap_control::Control;
use ridemap_model::PeakSearch;
use ridemap_optimize::{BatchProblem, NelderMead, Termination};

use crate::error::{SimError, invalid};
use crate::map::MapResult;
use crate::objectives::{Objective, PerObjective};
use crate::optima::{exact_optima, optima};

use crate::plan::Planner;
use crate::simulate::{estimate_cells, prepare, simulate};
use crate::spec::{BurnIn, LawRun, MapSpec, SimParams};
use crate::stats::ObjectiveEstimate;

/// What to refine.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct RefineSpec {
    /// The settings; its grid is the start map and the search's box, its constraints
    /// apply.
    pub map: MapSpec,
    /// The law and its run duration.
    pub law: LawRun,
    /// The objective (a minimised one of the road's family).
    pub objective: &'static Objective,
    /// Exact values of the passive car instead of simulation.
    pub exact: bool,
    /// Roads of the final evaluation. By default, 4 × the map's runs.
    pub final_runs: Option<usize>,
    /// The solver. By default, [`RefineSpec::default_solver`] for the mode.
    pub solver: Option<NelderMead>,
    /// Octave-band limits on the body's transmissibility `|H1| = |x_s / z|` (exact mode
    /// only). By default, none.
    pub octave_limits: Vec<OctaveLimit>,
}

/// A limit on the body's transmissibility `|H1(f)| = |x_s / z|` over one octave band
/// `[f_c/√2, f_c √2]` (Shirahatti et al.'s form of a ride requirement): `max |H1| ≤ max_gain`
/// there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OctaveLimit {
    /// The band's centre frequency `f_c`, Hz.
    pub centre_hz: f64,
    /// The most `|H1|` may be in the band.
    pub max_gain: f64,
}

impl OctaveLimit {
    /// The largest `|H1|` of `car` in the band `[f_c/√2, f_c·√2]`: the car's peak search
    /// over the band ([`ridemap_model::QuarterCar::peak_h1`]: every local maximum refined, each lightly
    /// damped mode inside the band sampled across its resonance, the band's edges
    /// candidates too).
    pub fn band_max(&self, car: &ridemap_model::QuarterCar) -> f64 {
        let (lo, hi) =
            (self.centre_hz / std::f64::consts::SQRT_2, self.centre_hz * std::f64::consts::SQRT_2);
        car.peak_h1(&PeakSearch { min_hz: lo, max_hz: hi, ..PeakSearch::default() }).value
    }

    /// Checks the limit, naming the field.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] naming `octave_limits`.
    pub fn validate(&self) -> Result<(), SimError> {
        if !(self.centre_hz.is_finite() && self.centre_hz > 0.0 && self.centre_hz <= 1000.0) {
            return Err(invalid(
                "octave_limits",
                self.centre_hz,
                "a band's centre must be finite, > 0 and ≤ 1000 Hz",
            ));
        }
        if !(self.max_gain.is_finite() && self.max_gain > 0.0) {
            return Err(invalid(
                "octave_limits",
                self.max_gain,
                "a band's gain limit must be finite and > 0",
            ));
        }
        Ok(())
    }
}

impl RefineSpec {
    /// The spec for `law` and `objective` on `map`'s settings.
    pub fn new(map: MapSpec, law: LawRun, objective: &'static Objective, exact: bool) -> Self {
        Self {
            map,
            law,
            objective,
            exact,
            final_runs: None,
            solver: None,
            octave_limits: Vec::new(),
        }
    }

    /// The solver by mode: exact, tight (x to 1e-9 in ln k_s and ln c_s, values to 1e-12,
    /// three restarts); simulated, to 1e-3 in ln (0.1 % in the parameters) and 1e-6 in
    /// value, one restart, at most 240 points.
    pub fn default_solver(exact: bool) -> NelderMead {
        let mut nm = NelderMead::default();
        if exact {
            (nm.x_tol, nm.f_tol, nm.restarts, nm.max_evaluations) = (1e-9, 1e-12, 3, 4000);
        } else {
            (nm.x_tol, nm.f_tol, nm.restarts, nm.max_evaluations) = (1e-3, 1e-6, 1, 240);
        }
        nm
    }
}

/// A point's value and standard error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointValue {
    /// Stiffness, N/m.
    pub ks: f64,
    /// Damping, N·s/m.
    pub cs: f64,
    /// The objective there.
    pub value: f64,
    /// Its standard error (0 for an exact value).
    pub se: f64,
}

/// What [`refine`] found and what it cost.
#[derive(Debug, Clone, PartialEq)]
pub struct Refined {
    /// The law.
    pub law: Control,
    /// The objective.
    pub objective: &'static Objective,
    /// Whether the values are exact.
    pub exact: bool,
    /// The refined optimum (simulated: the final evaluation's value and standard error).
    pub optimum: PointValue,
    /// The search's own value there (simulated: over the map's roads).
    pub search_value: f64,
    /// The best cell of the start map.
    pub start: PointValue,
    /// The start map's cells.
    pub start_cells: usize,
    /// Points the search evaluated (beyond the start map), candidates included.
    pub evaluations: usize,
    /// Batches of points the search evaluated.
    pub batches: usize,
    /// Nelder–Mead iterations and restarts.
    pub iterations: usize,
    /// Restarts.
    pub restarts: usize,
    /// Why it stopped.
    pub termination: Termination,
    /// Whether the optimum lies on the grid box's edge, within ten of the solver's `x_tol`
    /// (the objective may fall further outside it).
    pub on_boundary: bool,
    /// Roads of the final evaluation (simulated), or 0.
    pub final_runs: usize,
    /// Burn-in per run, s (simulated).
    pub burn_in: f64,
    /// Simulated time of the start map, the search and the final evaluation (point × run ×
    /// (burn-in + duration)), s; 0 when exact.
    pub simulated_s: [f64; 3],
}

/// How a batch of points is evaluated.
struct Evaluator<'a> {
    spec: &'a RefineSpec,
    params: SimParams,
    search: PeakSearch,
}

impl Evaluator<'_> {
    /// `(value, se, feasible)` per point, with `runs` roads.
    fn values(
        &self,
        points: &[(f64, f64)],
        runs: usize,
    ) -> Result<Vec<(f64, f64, bool)>, SimError> {
        let (o, c) = (self.spec.objective, self.spec.map.constraints);
        let map = &self.spec.map;
        if self.spec.exact {
            return map.parallelism.install(|| {
                points
                    .par_iter()
                    .map(|&(ks, cs)| {
                        // Only the objective and what the constraints read: the solution
                        // computes each on demand.
                        let car = map.vehicle.at(ks, cs).build()?;
                        let sol = Planner::new(&*map.road).estimator().passive(
                            car,
                            &*map.road,
                            &self.search,
                        );
                        let read = c
                            .reads()
                            .into_iter()
                            .map(|x| Ok((x.name, sol.value(x)?)))
                            .collect::<Result<Vec<_>, SimError>>()?;
                        let of = |x: &Objective| {
                            read.iter().find(|(n, _)| *n == x.name).map_or(f64::NAN, |r| r.1)
                        };
                        let bands =
                            self.spec.octave_limits.iter().all(|l| l.band_max(&car) <= l.max_gain);
                        Ok((sol.value(o)?, 0.0, c.admits(of) && bands))
                    })
                    .collect::<Result<Vec<_>, SimError>>()
            })?;
        }
        let params = SimParams { runs, ..self.params.clone() };
        Ok(estimates_at(map, &params, points)?
            .iter()
            .map(|e| (e[o].value, e[o].se, c.admits(|x| e[x].value)))
            .collect())
    }

    /// Point × run × (burn-in + duration) of `points` points and `runs` roads, s.
    fn cost(&self, points: usize, runs: usize) -> f64 {
        if self.spec.exact {
            return 0.0;
        }
        let per = match self.params.burn_in {
            BurnIn::Seconds(b) => b + self.params.duration,
            BurnIn::Auto => self.params.duration,
        };
        points as f64 * runs as f64 * per
    }
}

struct Search<'a, 'e> {
    eval: &'e Evaluator<'a>,
    runs: usize,
    /// Coordinates whose point is known exactly: `(ln v, v)` (the start, the box's edges),
    /// so that `exp(ln v)`'s rounding does not move them off the map's cells.
    known: [Vec<(f64, f64)>; 2],
}

impl Search<'_, '_> {
    fn point(&self, x: [f64; 2]) -> (f64, f64) {
        let at = |i: usize| {
            self.known[i].iter().find(|(l, _)| *l == x[i]).map_or(x[i].exp(), |&(_, v)| v)
        };
        (at(0), at(1))
    }
}

impl BatchProblem<2> for Search<'_, '_> {
    type Error = SimError;
    fn evaluate(&mut self, points: &[[f64; 2]]) -> Result<Vec<f64>, SimError> {
        let pts: Vec<(f64, f64)> = points.iter().map(|&p| self.point(p)).collect();
        Ok(self
            .eval
            .values(&pts, self.runs)?
            .into_iter()
            .map(|(v, _, ok)| if ok { v } else { f64::INFINITY })
            .collect())
    }
}

/// The continuous optimum of `spec.objective` for `spec.law`, from the best cell of a
/// start map over `spec.map`'s grid.
///
/// # Errors
/// Invalid settings (an objective that is not minimised or not of the road's family;
/// `exact` for a semi-active law; `final_runs` < 2); no feasible cell in the start map;
/// the engine's errors at any evaluated point (an unstable point, a blow-up).
pub fn refine(spec: &RefineSpec) -> Result<Refined, SimError> {
    let (eval, final_runs) = prepare_search(spec)?;
    let map = &spec.map;
    let cells = map.grid.cells();
    let start_values = eval.values(&cells, map.runs)?;
    let best = (0..cells.len())
        .filter(|&i| start_values[i].2 && start_values[i].0.is_finite())
        .min_by(|&a, &b| start_values[a].0.total_cmp(&start_values[b].0))
        .ok_or_else(|| {
            invalid(
                "constraints",
                map.constraints.describe(),
                "admit no cell of the start map: loosen them or widen the grid",
            )
        })?;
    let start = PointValue {
        ks: cells[best].0,
        cs: cells[best].1,
        value: start_values[best].0,
        se: start_values[best].1,
    };
    let start_cost = eval.cost(cells.len(), map.runs);
    search(spec, &eval, final_runs, start, cells.len(), start_cost)
}

/// As [`refine`], from a start found elsewhere (a map's best cell, which `start`
/// describes as the map reported it): no start map is simulated.
///
/// # Errors
/// As [`refine`].
pub fn refine_from(spec: &RefineSpec, start: PointValue) -> Result<Refined, SimError> {
    let (eval, final_runs) = prepare_search(spec)?;
    search(spec, &eval, final_runs, start, 0, 0.0)
}

/// Checks `spec` and pins the simulation settings (the burn-in the map's cells share).
fn prepare_search(spec: &RefineSpec) -> Result<(Evaluator<'_>, usize), SimError> {
    let (map, o) = (&spec.map, spec.objective);
    map.validate()?;
    map.constraints.validate()?;
    let set = Planner::new(&*map.road).estimator().objectives();
    if !o.minimised || !set.iter().any(|x| x.name == o.name) {
        let names: Vec<&str> = set.iter().filter(|o| o.minimised).map(|o| o.name).collect();
        return Err(invalid("objective", o.name, format!("must be one of {}", names.join(", "))));
    }
    if spec.exact && spec.law.law != Control::Passive {
        return Err(invalid(
            "control",
            spec.law.law,
            "must be passive with --exact (exact values are the passive car's)",
        ));
    }
    for l in &spec.octave_limits {
        l.validate()?;
    }
    if !spec.octave_limits.is_empty() && !spec.exact {
        return Err(invalid(
            "octave_limits",
            format!("{} bands", spec.octave_limits.len()),
            "apply with --exact only (the passive car's exact transmissibility)",
        ));
    }
    let final_runs = spec.final_runs.unwrap_or(4 * map.runs);
    if !spec.exact && final_runs < 2 {
        return Err(invalid("final_runs", final_runs, "must be a whole number ≥ 2"));
    }
    let mut params = map.sim_params(spec.law);
    let burn_in = if spec.exact { 0.0 } else { prepare(map.vehicle, &map.grid.cells(), &params)? };
    params.burn_in = BurnIn::Seconds(burn_in);
    Ok((Evaluator { spec, params, search: PeakSearch::default() }, final_runs))
}

fn search(
    spec: &RefineSpec,
    eval: &Evaluator<'_>,
    final_runs: usize,
    start: PointValue,
    start_cells: usize,
    start_cost: f64,
) -> Result<Refined, SimError> {
    let map = &spec.map;
    let (ks, cs) = (map.grid.ks, map.grid.cs);
    let lo = [ks.at(0).ln(), cs.at(0).ln()];
    let hi = [ks.at(ks.len() - 1).ln(), cs.at(cs.len() - 1).ln()];
    let spacing =
        ((hi[0] - lo[0]) / (ks.len() - 1) as f64).min((hi[1] - lo[1]) / (cs.len() - 1) as f64);
    let mut solver = spec.solver.unwrap_or_else(|| RefineSpec::default_solver(spec.exact));
    solver.step = spacing;
    let known = [
        vec![(start.ks.ln(), start.ks), (lo[0], ks.at(0)), (hi[0], ks.at(ks.len() - 1))],
        vec![(start.cs.ln(), start.cs), (lo[1], cs.at(0)), (hi[1], cs.at(cs.len() - 1))],
    ];
    let mut problem = Search { eval, runs: map.runs, known };
    let mut info = solver.minimize(&mut problem, [start.ks.ln(), start.cs.ln()], lo, hi)?;
    if spec.exact {
        // Nelder–Mead stalls on a kink (the roadhold minimax lies where two peaks tie, a
        // ridge across which the objective is V-shaped): 1e-6 above the optimum there.
        let (x, value, evaluations) =
            polish(&mut problem, info.x, info.value, lo, hi, 0.025 * spacing)?;
        if value < info.value {
            (info.x, info.value) = (x, value);
        }
        info.evaluations += evaluations;
        info.batches += evaluations;
    }
    let point = problem.point(info.x);
    let optimum = if spec.exact {
        PointValue { ks: point.0, cs: point.1, value: info.value, se: 0.0 }
    } else {
        let (v, se, _) = eval.values(&[point], final_runs)?[0];
        PointValue { ks: point.0, cs: point.1, value: v, se }
    };
    // Within ten tolerances of the edge: the search approaches an edge from inside.
    let near = 10.0 * solver.x_tol;
    let edge = |x: f64, a: f64, b: f64| (x - a).abs() <= near || (x - b).abs() <= near;
    let burn_in = match eval.params.burn_in {
        BurnIn::Seconds(b) => b,
        BurnIn::Auto => 0.0,
    };
    Ok(Refined {
        law: spec.law.law,
        objective: spec.objective,
        exact: spec.exact,
        optimum,
        search_value: info.value,
        start,
        start_cells,
        evaluations: info.evaluations,
        batches: info.batches,
        iterations: info.iterations,
        restarts: info.restarts,
        termination: info.termination,
        on_boundary: edge(info.x[0], lo[0], hi[0]) || edge(info.x[1], lo[1], hi[1]),
        final_runs: if spec.exact { 0 } else { final_runs },
        burn_in,
        simulated_s: [
            start_cost,
            eval.cost(info.evaluations, map.runs),
            if spec.exact { 0.0 } else { eval.cost(1, final_runs) },
        ],
    })
}

/// Golden-section search for the minimum of `f` over `[a, b]`: the best point evaluated,
/// its value and the evaluations made; to 1e-11 of the bracket's width. A V-shaped
/// (kinked) unimodal function is minimised as well as a smooth one.
fn golden<E>(
    mut f: impl FnMut(f64) -> Result<f64, E>,
    mut a: f64,
    mut b: f64,
) -> Result<(f64, f64, usize), E> {
    let r = 0.5 * (5f64.sqrt() - 1.0);
    let stop = 1e-11 * (b - a);
    let (mut c, mut d) = (b - r * (b - a), a + r * (b - a));
    let (mut fc, mut fd) = (f(c)?, f(d)?);
    let mut n = 2;
    let mut best = if fc <= fd { (c, fc) } else { (d, fd) };
    while b - a > stop && a < c && c < d && d < b && n < 200 {
        if fc <= fd {
            b = d;
            (d, fd) = (c, fc);
            c = b - r * (b - a);
            fc = f(c)?;
            if fc < best.1 {
                best = (c, fc);
            }
        } else {
            a = c;
            (c, fc) = (d, fd);
            d = a + r * (b - a);
            fd = f(d)?;
            if fd < best.1 {
                best = (d, fd);
            }
        }
        n += 1;
    }
    Ok((best.0, best.1, n))
}

/// The exact search's polish of Nelder–Mead's point `x` (value `fx`): nested golden
/// sections in the box of half-width `half` around it (clipped to `[lo, hi]`), the inner
/// over ln c_s for each ln k_s, the outer over ln k_s of the inner minimum, recentred while
/// the outer minimum lies at its bracket's edge (up to 8 times). The inner minimum of a
/// minimax over a ridge that crosses the c_s direction is the ridge itself, smooth along
/// ln k_s, so the nested search converges where the simplex stalls. The best point, its
/// value, and the evaluations made.
fn polish<P: BatchProblem<2, Error = SimError>>(
    problem: &mut P,
    x: [f64; 2],
    fx: f64,
    lo: [f64; 2],
    hi: [f64; 2],
    half: f64,
) -> Result<([f64; 2], f64, usize), SimError> {
    let mut best = (x, fx);
    let mut evaluations = 0;
    for _ in 0..8 {
        let centre = best.0;
        let (a0, b0) = ((centre[0] - half).max(lo[0]), (centre[0] + half).min(hi[0]));
        let (a1, b1) = ((centre[1] - half).max(lo[1]), (centre[1] + half).min(hi[1]));
        if !(a0 < b0 && a1 < b1) {
            break;
        }
        let mut inner_best = best;
        let (u, _, n) = golden(
            |u| {
                let (v, value, n) =
                    golden(|v| Ok::<f64, SimError>(problem.evaluate(&[[u, v]])?[0]), a1, b1)?;
                evaluations += n;
                if value < inner_best.1 {
                    inner_best = ([u, v], value);
                }
                Ok::<f64, SimError>(value)
            },
            a0,
            b0,
        )?;
        let _ = n;
        best = inner_best;
        // Recentre while the outer minimum is at an edge that is not the box's.
        let at_edge = |x: f64, a: f64, b: f64, l: f64, h: f64| {
            ((x - a).abs() < 0.01 * half && a > l) || ((b - x).abs() < 0.01 * half && b < h)
        };
        if !at_edge(u, a0, b0, lo[0], hi[0]) && !at_edge(best.0[1], a1, b1, lo[1], hi[1]) {
            break;
        }
    }
    Ok((best.0, best.1, evaluations))
}

/// A map's optimum refined: which law, objective and constraint, from which cell.
#[derive(Debug, Clone, PartialEq)]
pub struct RefinedRow {
    /// Whether over the feasible points only (the map's constraints).
    pub constrained: bool,
    /// What the search found, `start` the map's best cell as the map reported it.
    pub refined: Refined,
}

/// The optima of a map refined from its best cells: the passive car's exact optima of
/// every minimised objective (from the exact map's best cells) always; with `simulated`,
/// every mapped law's too (from its map's best cells, on the map's roads, without variance
/// reduction). Constrained ones beside the others where the map has constraints.
///
/// # Errors
/// The engine's errors at an evaluated point.
pub fn refine_map(result: &MapResult, simulated: bool) -> Result<Vec<RefinedRow>, SimError> {
    let spec = &result.spec;
    let mut out = Vec::new();
    let constrained_too: &[bool] =
        if spec.constraints.is_empty() { &[false] } else { &[false, true] };
    for &constrained in constrained_too {
        let mut map = spec.clone();
        if !constrained {
            map.constraints = Default::default();
        }
        let passive = spec.laws.iter().find(|r| r.law == Control::Passive).copied();
        let exact_law = passive.unwrap_or(LawRun { law: Control::Passive, duration: 1.0 });
        for (o, cell) in exact_optima(result, constrained) {
            let rs = RefineSpec::new(map.clone(), exact_law, o, true);
            let start = PointValue { ks: cell.ks, cs: cell.cs, value: cell.value, se: 0.0 };
            out.push(RefinedRow { constrained, refined: refine_from(&rs, start)? });
        }
        if !simulated {
            continue;
        }
        for row in optima(result).into_iter().filter(|r| r.constrained == constrained) {
            let law = *spec.laws.iter().find(|r| r.law == row.control).expect("a mapped law");
            let rs = RefineSpec::new(map.clone(), law, row.objective, false);
            let start =
                PointValue { ks: row.k_s, cs: row.c_s, value: row.value.value, se: row.value.se };
            out.push(RefinedRow { constrained, refined: refine_from(&rs, start)? });
        }
    }
    Ok(out)
}

/// Every objective of the road's family at each point, simulated with `params` on `map`'s
/// settings: the map's cell estimates (Welch and time-domain) on the white road, the
/// physical objectives on a physical one.
///
/// # Errors
/// The engine's errors at a point.
pub(crate) fn estimates_at(
    map: &MapSpec,
    params: &SimParams,
    points: &[(f64, f64)],
) -> Result<Vec<PerObjective<ObjectiveEstimate>>, SimError> {
    let estimator = Planner::new(&*map.road).estimator();
    if !estimator.spectral() {
        // Every objective of the time-domain estimator is a time-domain one.
        let info = simulate(map.vehicle, points, params)?;
        return Ok(info
            .points
            .into_iter()
            .map(|p| {
                PerObjective::from_fn(estimator.objectives(), |o| {
                    p.estimates[o].clone().expect("every physical objective is time-domain")
                })
            })
            .collect());
    }
    let info = estimate_cells(map.vehicle, points, params, &map.spectral)?;
    Ok(info.cells.into_iter().map(|c| c.objectives).collect())
}

/// The exact objectives at a point, for callers that compare (the passive car).
///
/// # Errors
/// Invalid parameters, or a Lyapunov equation that cannot be solved.
pub fn exact_at(map: &MapSpec, ks: f64, cs: f64) -> Result<PerObjective<f64>, SimError> {
    let car = map.vehicle.at(ks, cs).build()?;
    Planner::new(&*map.road).estimator().passive(car, &*map.road, &PeakSearch::default()).values()
}
