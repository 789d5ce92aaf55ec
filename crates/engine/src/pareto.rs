//! Pareto fronts of comfort against road holding (MISSION §11): per law, the map's cells
//! that no other cell beats in both; for the passive car, the exact front, refined between
//! the grid's cells by the ε-constraint method.
//!
//! The pair: `rms_h1` against `roadhold` on the white road (the study's), `acc_w_rms`
//! against `tyre_load_rms` on a physical one, with `travel_rms` beside each point there.
//! A map's constraints apply: only feasible cells (points) take part.
//!
//! The exact front ([`exact_front`]): both objectives' refined optima (as `refined.csv`'s),
//! then ε-levels between their road holdings, each `min comfort s.t. road holding ≤ ε`
//! solved as a 1-D problem: comfort's optimum lies outside the level's feasible set, so
//! the level's optimum lies on its edge, which rays from the road holding's optimum trace
//! (the set is star-shaped about it: road holding grows along every ray from its
//! minimum); Brent's root on each ray (to 1e-13 of the box) and Brent's minimisation over
//! the rays' angle (to 1e-9 rad, in every valley of a 32-ray scan). No penalty and no
//! simplex: road holding is a max over frequency of `|H2 − 1|` with two peaks that tie
//! along a curve through its optimum, a kink where the front runs and where a simplex
//! with a barrier stalls; a root and a 1-D minimum are found through kinks. Listed are
//! the non-dominated points of everything evaluated (the grid's cells and every point
//! where the searches computed both objectives) that match or beat a solved level or an
//! optimum, so that each is as close to the true front as the level it stands for: a
//! point the searches passed on the way but did not solve for is not listed.
//!
//! A simulated front ([`simulated_front`], any law; `map --refine`): ε-constraint searches
//! (Nelder–Mead with an extreme barrier: the estimates are noisy, the front is as good as
//! the map's roads allow) on the law's estimates over the map's roads (common random numbers, the burn-in
//! the map's cells used, as `refine`'s), from the best feasible cell of the law's map for
//! each level, with a smaller budget; the front is the non-dominated set of the map's front
//! cells and every point the searches evaluated, each with its estimate and standard error
//! over the map's roads (pareto.csv's `_se` columns; 0 for the exact front's points). Like the map's cells, those values are the least of many noisy ones, so biased
//! low along the front by about a standard error.

use rayon::prelude::*;
use ridemap_control::Control;
use ridemap_model::PeakSearch;
use ridemap_optimize::{BatchProblem, NelderMead};

use crate::error::SimError;
use crate::map::MapResult;
use crate::objectives::{LIFT_OFF, Objective, PerObjective, SAG, TRAVEL_RMS};
use crate::optima::TRAVEL_SIGMAS;
use crate::plan::Planner;
use crate::refine::{PointValue, RefineSpec, estimates_at, refine_from};
use crate::simulate::prepare;
use crate::spec::{BurnIn, LawRun, MapSpec, SimParams};
use crate::stats::{Estimate, ObjectiveEstimate};

/// The comfort and road-holding objectives of a road's family (its estimator's pair).
pub fn pair(spec: &MapSpec) -> (&'static Objective, &'static Objective) {
    Planner::new(&*spec.road).estimator().pair()
}

/// Whether the road's estimator reports `travel_rms` (a physical road's), which fronts
/// give beside each point.
fn reports_travel(spec: &MapSpec) -> bool {
    Planner::new(&*spec.road).estimator().objectives().iter().any(|o| o.name == TRAVEL_RMS.name)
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
    let physical = reports_travel(spec);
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

/// The exact values the front's searches read at a point: the pair, and whether the
/// map's constraints admit it (with the largest constraint margin, `value / limit − 1`).
#[derive(Debug, Clone, Copy)]
struct Sample {
    ks: f64,
    cs: f64,
    comfort: f64,
    road: f64,
    feasible: bool,
}

/// The exact passive car on a map's settings, read point by point.
struct Probe<'a> {
    spec: &'a MapSpec,
    c: &'a Objective,
    r: &'a Objective,
    search: PeakSearch,
    /// The grid's box in `(ln k_s, ln c_s)`: `lo` and `hi − lo`.
    lo: [f64; 2],
    width: [f64; 2],
}

impl Probe<'_> {
    /// The point at `u` in the unit square of the box.
    fn point(&self, u: [f64; 2]) -> (f64, f64) {
        ((self.lo[0] + u[0] * self.width[0]).exp(), (self.lo[1] + u[1] * self.width[1]).exp())
    }

    /// The road holding's and the constraints' worst margin at a point: `max(r / ε − 1,
    /// value / limit − 1 …)`, ≤ 0 where the point meets the level and the constraints.
    fn margin(&self, (ks, cs): (f64, f64), eps: f64) -> Result<f64, SimError> {
        let car = self.spec.vehicle.at(ks, cs).build()?;
        let sol =
            Planner::new(&*self.spec.road).estimator().passive(car, &*self.spec.road, &self.search);
        let mut m = sol.value(self.r)? / eps - 1.0;
        let k = &self.spec.constraints;
        if let Some(l) = k.max_sag {
            m = m.max(sol.value(&SAG)? / l - 1.0);
        }
        if let Some(l) = k.max_travel {
            m = m.max(TRAVEL_SIGMAS * sol.value(&TRAVEL_RMS)? / l - 1.0);
        }
        if let Some(l) = k.max_lift_off {
            m = m.max(sol.value(&LIFT_OFF)? / l - 1.0);
        }
        // NaN counts as outside.
        Ok(if m.is_nan() { f64::INFINITY } else { m })
    }

    /// Both objectives and the constraints at a point.
    fn sample(&self, (ks, cs): (f64, f64)) -> Result<Sample, SimError> {
        let car = self.spec.vehicle.at(ks, cs).build()?;
        let sol =
            Planner::new(&*self.spec.road).estimator().passive(car, &*self.spec.road, &self.search);
        let read = self
            .spec
            .constraints
            .reads()
            .into_iter()
            .map(|x| Ok((x.name, sol.value(x)?)))
            .collect::<Result<Vec<_>, SimError>>()?;
        let of = |x: &Objective| read.iter().find(|(n, _)| *n == x.name).map_or(f64::NAN, |r| r.1);
        let (comfort, road) = (sol.value(self.c)?, sol.value(self.r)?);
        let feasible = self.spec.constraints.admits(of) && comfort.is_finite() && road.is_finite();
        Ok(Sample { ks, cs, comfort, road, feasible })
    }
}

/// Directions of a level's first scan around the centre.
const RAY_SCAN: usize = 32;
/// The ray's root and the angle's minimum to this, in the box's unit square and in
/// radians.
const RAY_TOL: f64 = 1e-13;
const ANGLE_TOL: f64 = 1e-9;
/// A grid cell is on the front when its level's solution beats its comfort by no more than
/// this (relative): the level's own accuracy.
const CELL_TOL: f64 = 1e-9;
/// The first scan's rays to this only (they only find the valleys).
const SCAN_TOL: f64 = 1e-7;

/// One ε-level: `min comfort s.t. road ≤ ε` and the constraints, in the box, as a 1-D
/// problem. The feasible set is taken as star-shaped about the road holding's optimum
/// `centre` (road holding grows along every ray from its minimum, as a minimax of
/// resonances does), so that its edge is `centre + ρ(θ) (cos θ, sin θ)` in the box's unit
/// square, `ρ(θ)` the ray's last feasible point (Brent's root of the worst margin, or
/// the box's edge); since comfort's own optimum lies outside (ε is below its road
/// holding), the level's optimum lies on that edge: the least comfort over `θ`, from a
/// scan of [`RAY_SCAN`] directions and Brent's minimisation in each scanned valley.
/// Returns the level's best point and every point where both objectives were computed.
fn solve_level(
    probe: &Probe<'_>,
    centre: [f64; 2],
    centre_sample: Sample,
    eps: f64,
) -> Result<(Sample, Vec<Sample>), SimError> {
    let mut seen: Vec<Sample> = Vec::new();
    // A constrained road-holding optimum lies on its constraint (margin 0 to the last bit
    // where the exact search polished it): a root at the ray's start would end every ray
    // there, so the centre counts as just inside.
    let inside = probe.margin((centre_sample.ks, centre_sample.cs), eps)?.min(-f64::EPSILON);
    let edge = |theta: f64, tol: f64, seen: &mut Vec<Sample>| -> Result<f64, SimError> {
        let d = [theta.cos(), theta.sin()];
        // Where the ray leaves the unit square.
        let mut exit = f64::INFINITY;
        for i in 0..2 {
            if d[i] > 1e-15 {
                exit = exit.min((1.0 - centre[i]) / d[i]);
            } else if d[i] < -1e-15 {
                exit = exit.min(-centre[i] / d[i]);
            }
        }
        let exit = exit.max(0.0);
        let at = |rho: f64| {
            [(centre[0] + rho * d[0]).clamp(0.0, 1.0), (centre[1] + rho * d[1]).clamp(0.0, 1.0)]
        };
        let rho = if exit == 0.0 {
            0.0
        } else {
            let top = probe.margin(probe.point(at(exit)), eps)?;
            if top <= 0.0 {
                exit
            } else {
                let f = |rho: f64| probe.margin(probe.point(at(rho)), eps);
                last_inside(f, inside, exit, top, tol)?
            }
        };
        let s = if rho == 0.0 { centre_sample } else { probe.sample(probe.point(at(rho)))? };
        seen.push(s);
        // A point outside (rounding at the root) never wins.
        Ok(if s.feasible && s.road <= eps { s.comfort } else { f64::INFINITY })
    };
    let step = std::f64::consts::TAU / RAY_SCAN as f64;
    let phi: Vec<f64> = (0..RAY_SCAN)
        .map(|i| edge(i as f64 * step, SCAN_TOL, &mut seen))
        .collect::<Result<_, _>>()?;
    for i in 0..RAY_SCAN {
        let (prev, next) = (phi[(i + RAY_SCAN - 1) % RAY_SCAN], phi[(i + 1) % RAY_SCAN]);
        if phi[i].is_finite() && phi[i] < prev && phi[i] <= next {
            let t = i as f64 * step;
            brent_min(|x| edge(x, RAY_TOL, &mut seen), t - step, t, t + step, phi[i], ANGLE_TOL)?;
        }
    }
    let best = seen
        .iter()
        .filter(|s| s.feasible && s.road <= eps)
        .min_by(|a, b| a.comfort.total_cmp(&b.comfort).then(a.road.total_cmp(&b.road)))
        .copied()
        .unwrap_or(centre_sample);
    Ok((best, seen))
}

/// The last point of `[0, hi]` where `f ≤ 0`, to `tol`: Brent's root-finder on a bracket
/// with `f(0) = f_0 ≤ 0 < f(hi) = f_hi`, returning the furthest point it found inside
/// (the inside end of the final bracket, or beyond).
fn last_inside(
    mut f: impl FnMut(f64) -> Result<f64, SimError>,
    f_0: f64,
    hi: f64,
    f_hi: f64,
    tol: f64,
) -> Result<f64, SimError> {
    // Brent (1973), zero: b the best estimate, a the previous one, c such that the root lies
    // between b and c.
    let (mut a, mut fa) = (0.0, f_0);
    let (mut b, mut fb) = (hi, f_hi);
    let (mut c, mut fc) = (a, fa);
    let mut inside = 0.0f64;
    let (mut d, mut e) = (b - a, b - a);
    for _ in 0..200 {
        if (fb > 0.0) == (fc > 0.0) {
            (c, fc) = (a, fa);
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            (a, fa) = (b, fb);
            (b, fb) = (c, fc);
            (c, fc) = (a, fa);
        }
        let t = 2.0 * f64::EPSILON * b.abs() + 0.5 * tol;
        let m = 0.5 * (c - b);
        if m.abs() <= t || fb == 0.0 {
            break;
        }
        if e.abs() < t || fa.abs() <= fb.abs() {
            d = m;
            e = m;
        } else {
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * m * s;
                q = 1.0 - s;
            } else {
                let (qq, r) = (fa / fc, fb / fc);
                p = s * (2.0 * m * qq * (qq - r) - (b - a) * (r - 1.0));
                q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * m * q - (t * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = m;
                e = m;
            }
        }
        (a, fa) = (b, fb);
        b += if d.abs() > t { d } else { t.copysign(m) };
        fb = f(b)?;
        if fb <= 0.0 {
            inside = inside.max(b);
        }
    }
    // The bracket's inside end: b or c, whichever has f ≤ 0 (the other is outside).
    let end = if fb <= 0.0 { b } else { c };
    Ok(if end < hi { inside.max(end) } else { inside })
}

/// Brent's minimisation (1973, localmin) of `f` on `[a, b]` from `x` (`f(x) = fx`), to
/// `tol` in the argument; only the evaluations matter (the caller keeps them).
fn brent_min(
    mut f: impl FnMut(f64) -> Result<f64, SimError>,
    mut a: f64,
    x: f64,
    mut b: f64,
    fx: f64,
    tol: f64,
) -> Result<(), SimError> {
    let golden = 0.5 * (3.0 - 5f64.sqrt());
    let (mut x, mut w, mut v) = (x, x, x);
    let (mut fx, mut fw, mut fv) = (fx, fx, fx);
    let (mut d, mut e) = (0.0f64, 0.0f64);
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        let t = f64::EPSILON.sqrt() * x.abs() + tol / 3.0;
        if (x - m).abs() <= 2.0 * t - 0.5 * (b - a) {
            break;
        }
        let mut golden_step = true;
        if e.abs() > t {
            // A parabola through x, w, v.
            let r = (x - w) * (fx - fv);
            let mut q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            } else {
                q = -q;
            }
            if p.abs() < (0.5 * q * e).abs() && p > q * (a - x) && p < q * (b - x) {
                e = d;
                d = p / q;
                let u = x + d;
                if u - a < 2.0 * t || b - u < 2.0 * t {
                    d = if x < m { t } else { -t };
                }
                golden_step = false;
            }
        }
        if golden_step {
            e = if x < m { b - x } else { a - x };
            d = golden * e;
        }
        let u = if d.abs() >= t { x + d } else { x + t.copysign(d) };
        let fu = f(u)?;
        if fu <= fx {
            if u < x {
                b = x
            } else {
                a = x
            }
            (v, fv) = (w, fw);
            (w, fw) = (x, fx);
            (x, fx) = (u, fu);
        } else {
            if u < x {
                a = u
            } else {
                b = u
            }
            if fu <= fw || w == x {
                (v, fv) = (w, fw);
                (w, fw) = (u, fu);
            } else if fu <= fv || v == x || v == w {
                (v, fv) = (u, fu);
            }
        }
    }
    Ok(())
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

/// The passive car's exact front refined between the grid's cells (see the module docs):
/// both objectives' refined optima ([`refine_from`] from the exact grid's best feasible
/// cells, as `refined.csv`'s), then `levels` ε-levels between their road holdings, each
/// solved as a 1-D problem on its level's edge (half of them evenly in ε, the rest shared
/// out between the gaps the first half leaves by their length in the two objectives, each
/// scaled by its range); listed are the non-dominated points of everything evaluated (the
/// grid's cells, every point where the searches computed both objectives) that match or
/// beat a solved level or an optimum. Each of the grid's front cells has a level of its
/// own (at its road holding), so that the front is no worse anywhere than the grid's: a
/// cell is listed where its level finds nothing better. With no feasible cell, the grid's
/// exact front.
///
/// # Errors
/// A Lyapunov equation that cannot be solved at an evaluated point.
pub fn exact_front(result: &MapResult, levels: usize) -> Result<Front, SimError> {
    let spec = &result.spec;
    let (c, r) = pair(spec);
    let cells = spec.grid.cells();
    let mut ends = Vec::new();
    for o in [c, r] {
        let start = (0..cells.len())
            .filter(|&i| {
                spec.constraints.feasible_exact(&result.exact[i]) && result.exact[i][o].is_finite()
            })
            .min_by(|&a, &b| result.exact[a][o].total_cmp(&result.exact[b][o]));
        let Some(i) = start else {
            return Ok(Front {
                refined: true,
                ..map_fronts(result).pop().expect("the exact front")
            });
        };
        let law = spec.laws.iter().find(|l| l.law == Control::Passive).copied();
        let law = law.unwrap_or(LawRun { law: Control::Passive, duration: 1.0 });
        let rs = RefineSpec::new(spec.clone(), law, o, true);
        let start =
            PointValue { ks: cells[i].0, cs: cells[i].1, value: result.exact[i][o], se: 0.0 };
        ends.push(refine_from(&rs, start)?.optimum);
    }
    exact_front_from(result, levels, [ends[0], ends[1]])
}

/// As [`exact_front`], from both objectives' refined optima found elsewhere (comfort's,
/// then road holding's: `refined.csv`'s exact rows under the map's constraints).
///
/// # Errors
/// As [`exact_front`].
pub fn exact_front_from(
    result: &MapResult,
    levels: usize,
    optima: [PointValue; 2],
) -> Result<Front, SimError> {
    let spec = &result.spec;
    let (c, r) = pair(spec);
    let physical = reports_travel(spec);
    let cells = spec.grid.cells();
    let g = spec.grid;
    let lo = [g.ks.at(0).ln(), g.cs.at(0).ln()];
    let width = [g.ks.at(g.ks.len() - 1).ln() - lo[0], g.cs.at(g.cs.len() - 1).ln() - lo[1]];
    let probe = Probe { spec, c, r, search: PeakSearch::default(), lo, width };
    // Everything evaluated, the grid's cells first; `certified` indexes the optima and the
    // solved levels.
    let mut all: Vec<Sample> = cells
        .iter()
        .zip(&result.exact)
        .map(|(&(ks, cs), e)| Sample {
            ks,
            cs,
            comfort: e[c],
            road: e[r],
            feasible: spec.constraints.feasible_exact(e) && e[c].is_finite() && e[r].is_finite(),
        })
        .collect();
    let mut certified: Vec<Sample> = Vec::new();
    let [comfort_end, road_end] =
        spec.parallelism.install(|| -> Result<[Sample; 2], SimError> {
            Ok([
                probe.sample((optima[0].ks, optima[0].cs))?,
                probe.sample((optima[1].ks, optima[1].cs))?,
            ])
        })??;
    for s in [comfort_end, road_end] {
        if s.feasible {
            certified.push(s);
        }
    }
    if comfort_end.feasible && road_end.feasible && comfort_end.road > road_end.road {
        let unit = |x: f64, i: usize| ((x.ln() - lo[i]) / width[i]).clamp(0.0, 1.0);
        let centre = [unit(road_end.ks, 0), unit(road_end.cs, 1)];
        let (top, bottom) = (comfort_end.road, road_end.road);
        let solve = |eps: &[f64]| -> Result<Vec<(Sample, Vec<Sample>)>, SimError> {
            spec.parallelism.install(|| {
                eps.par_iter().map(|&e| solve_level(&probe, centre, road_end, e)).collect()
            })?
        };
        // Half the levels evenly in ε, the rest where the front's steps are longest.
        let first = levels.div_ceil(2);
        let eps: Vec<f64> =
            (1..=first).map(|k| bottom + (top - bottom) * k as f64 / (first + 1) as f64).collect();
        let mut solved: Vec<(f64, Sample)> = Vec::new();
        for (e, (best, seen)) in eps.iter().zip(solve(&eps)?) {
            solved.push((*e, best));
            all.extend(seen);
        }
        solved.push((top, comfort_end));
        solved.push((bottom, road_end));
        solved.sort_by(|a, b| a.0.total_cmp(&b.0));
        let more = second_levels(&solved, levels - first);
        for (best, seen) in solve(&more)? {
            certified.push(best);
            all.extend(seen);
        }
        certified.extend(solved.iter().map(|s| s.1));
        // A level at each of the grid's front cells' own road holding: the cell is listed
        // where its level finds nothing better (to CELL_TOL), else what its level found
        // beats it.
        let grid_values: Vec<(f64, f64)> = all[..cells.len()]
            .iter()
            .map(|s| if s.feasible { (s.comfort, s.road) } else { (f64::NAN, f64::NAN) })
            .collect();
        let front_cells: Vec<usize> = non_dominated(&grid_values)
            .into_iter()
            .filter(|&i| all[i].road > bottom && all[i].road < top)
            .collect();
        let eps: Vec<f64> = front_cells.iter().map(|&i| all[i].road).collect();
        for (&i, (best, seen)) in front_cells.iter().zip(solve(&eps)?) {
            if best.comfort >= all[i].comfort * (1.0 - CELL_TOL) {
                certified.push(all[i]);
            }
            certified.push(best);
            all.extend(seen);
        }
    }
    all.extend(certified.iter().copied());
    let values: Vec<(f64, f64)> = all
        .iter()
        .map(|s| if s.feasible { (s.comfort, s.road) } else { (f64::NAN, f64::NAN) })
        .collect();
    let listed: Vec<usize> = non_dominated(&values)
        .into_iter()
        .filter(|&i| certified.iter().any(|q| all[i].comfort <= q.comfort && all[i].road <= q.road))
        .collect();
    let points = spec.parallelism.install(|| {
        listed
            .par_iter()
            .map(|&i| {
                let s = all[i];
                let e = match i < cells.len() {
                    true => result.exact[i].clone(),
                    false => {
                        let car = spec.vehicle.at(s.ks, s.cs).build()?;
                        Planner::new(&*spec.road)
                            .estimator()
                            .passive(car, &*spec.road, &probe.search)
                            .values()?
                    }
                };
                Ok(exact_point((s.ks, s.cs), &e, c, r, physical))
            })
            .collect::<Result<Vec<_>, SimError>>()
    })??;
    Ok(Front { law: Control::Passive, exact: true, refined: true, points })
}

/// `n` more levels between the solved ones `(ε, point)` (sorted by ε), each gap between
/// neighbours given a share of them by its length in the objectives (each scaled by its
/// range over the front), spread evenly in ε across the gap.
fn second_levels(solved: &[(f64, Sample)], n: usize) -> Vec<f64> {
    let (first, last) = (solved[0].1, solved[solved.len() - 1].1);
    let scale = [(first.comfort - last.comfort).abs(), (last.road - first.road).abs()];
    let gaps: Vec<f64> = solved
        .windows(2)
        .map(|w| {
            let dc = (w[1].1.comfort - w[0].1.comfort) / scale[0].max(f64::MIN_POSITIVE);
            let dr = (w[1].1.road - w[0].1.road) / scale[1].max(f64::MIN_POSITIVE);
            dc.hypot(dr)
        })
        .collect();
    let total: f64 = gaps.iter().sum();
    if total.is_nan() || total <= 0.0 || n == 0 {
        return Vec::new();
    }
    // Largest remainders.
    let exact: Vec<f64> = gaps.iter().map(|g| g / total * n as f64).collect();
    let mut share: Vec<usize> = exact.iter().map(|x| x.floor() as usize).collect();
    let mut order: Vec<usize> = (0..gaps.len()).collect();
    order.sort_by(|&a, &b| (exact[b] - exact[b].floor()).total_cmp(&(exact[a] - exact[a].floor())));
    let missing = n - share.iter().sum::<usize>();
    for &j in order.iter().take(missing) {
        share[j] += 1;
    }
    let mut eps = Vec::new();
    for (j, w) in solved.windows(2).enumerate() {
        let (a, b) = (w[0].0, w[1].0);
        eps.extend((1..=share[j]).map(|k| a + (b - a) * k as f64 / (share[j] + 1) as f64));
    }
    eps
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
        let physical = reports_travel(self.spec);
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
